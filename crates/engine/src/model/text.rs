//! How user text and numbers appear in messages: short enough to read, whatever was typed.

/// Longest piece of user text echoed in a message, in characters.
pub const ECHO_LIMIT: usize = 80;

/// User text as echoed in a message: cut at [`ECHO_LIMIT`] characters with "…", so that a key,
/// section or value of megabytes cannot flood the terminal.
pub fn cut(text: &str) -> String {
    match text.char_indices().nth(ECHO_LIMIT) {
        Some((end, _)) => format!("{}…", &text[..end]),
        None => text.to_string(),
    }
}

/// A number as shown in a message: plain in the everyday range, exponent form outside it (so
/// 1e308 is `1e308`, not 309 digits). Both forms are the shortest text that parses back exactly.
pub fn short_number(x: f64) -> String {
    let a = x.abs();
    if x.is_finite() && a != 0.0 && !(1e-4..1e6).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_text_is_cut_on_a_character_boundary() {
        assert_eq!(cut("phase"), "phase");
        let long = "é".repeat(200);
        let c = cut(&long);
        assert_eq!(c.chars().count(), ECHO_LIMIT + 1);
        assert!(c.ends_with('…'));
    }

    #[test]
    fn numbers_are_short_and_exact() {
        assert_eq!(short_number(1e308), "1e308");
        assert_eq!(short_number(1000.0), "1000");
        assert_eq!(short_number(0.0147), "0.0147");
        assert_eq!(short_number(-2.5e-9), "-2.5e-9");
        assert_eq!(short_number(0.0), "0");
        for x in [1e308, 0.0147, 9.007_199_254_740_992e15, 5e-324] {
            assert_eq!(short_number(x).parse::<f64>().unwrap(), x);
        }
    }
}
