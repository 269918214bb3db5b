//! Axis ranges and ticks at round values ("nice numbers": 1, 2, 2.5, 5 × 10^k, or those
//! multiples of π on a phase axis), labelled with just the digits they need.

use std::f64::consts::PI;

/// How an axis counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// Plain numbers.
    Linear,
    /// Radians, ticked and labelled in multiples of π.
    Pi,
}

/// The ticks of one axis: their values (in data units) and labels, and the power of ten
/// factored out of the labels (0 when none), which the axis label then shows.
#[derive(Clone, Debug, PartialEq)]
pub struct Ticks {
    /// Tick positions in data units, ascending.
    pub values: Vec<f64>,
    /// One label per tick, distinct.
    pub labels: Vec<String>,
    /// Labels read `value / 10^exponent`.
    pub exponent: i32,
}

/// Mantissas of the round steps, ascending.
const MANTISSAS: [f64; 4] = [1.0, 2.0, 2.5, 5.0];

/// Lower and upper bounds of an axis showing `values` (finite ones), padded by `pad` of the
/// span on each side. A flat or nearly flat set (spanning less than `least` of its magnitude)
/// gets a range of `least` of its magnitude around its middle, so it reads as flat rather than
/// as magnified noise; an empty or constant-zero one gets [−1, 1].
pub fn data_range(values: impl Iterator<Item = f64>, pad: f64, least: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !(lo.is_finite() && (hi - lo).is_finite()) {
        return (-1.0, 1.0);
    }
    let mid = 0.5 * (lo + hi);
    let least = least * mid.abs();
    if hi - lo < least || hi - lo == 0.0 {
        let half = if least > 0.0 { 0.5 * least } else { 1.0 };
        return (mid - half, mid + half);
    }
    let p = pad * (hi - lo);
    (lo - p, hi + p)
}

/// The ticks of the axis `range` drawn over `length_px` pixels: the smallest round step whose
/// ticks are at least `min_spacing_px` apart and leave room for their labels, whose extent
/// along the axis `extent` gives in pixels.
pub fn ticks(
    range: (f64, f64),
    scale: Scale,
    length_px: f64,
    min_spacing_px: f64,
    extent: &dyn Fn(&str) -> f64,
) -> Ticks {
    let (lo, hi) = range;
    let unit = if scale == Scale::Pi { PI } else { 1.0 };
    let raw = (hi - lo) * min_spacing_px / length_px.max(1.0) / unit;
    if !(raw.is_finite() && raw > 0.0) {
        return Ticks {
            values: Vec::new(),
            labels: Vec::new(),
            exponent: 0,
        };
    }
    let k0 = (raw.log10().floor() as i32).clamp(-320, 310) - 1;
    let mut last = None;
    for k in k0..k0 + 4 {
        for m in MANTISSAS {
            let step = m * 10f64.powi(k);
            if step < raw {
                continue;
            }
            let t = at_step(range, scale, step);
            let spacing = step * unit / (hi - lo) * length_px;
            if t.labels.iter().all(|l| extent(l) + 8.0 <= spacing) {
                return t;
            }
            last = Some(t);
        }
    }
    last.unwrap_or_else(|| at_step(range, scale, raw))
}

/// The multiples of `step` (of π on a phase axis) inside `range`, labelled.
fn at_step(range: (f64, f64), scale: Scale, step: f64) -> Ticks {
    let unit = if scale == Scale::Pi { PI } else { 1.0 };
    let first = (range.0 / unit / step - 1e-9).ceil() as i64;
    let last = (range.1 / unit / step + 1e-9).floor() as i64;
    let counts: Vec<i64> = (first..=last).collect();
    let values: Vec<f64> = counts.iter().map(|&i| i as f64 * step * unit).collect();
    match scale {
        Scale::Pi => Ticks {
            labels: counts.iter().map(|&i| pi_label(i as f64 * step)).collect(),
            values,
            exponent: 0,
        },
        Scale::Linear => linear_labels(values, step),
    }
}

/// Labels with one number of decimals, enough for the step; a power of ten is factored out
/// when the values are very large or very small.
fn linear_labels(values: Vec<f64>, step: f64) -> Ticks {
    let top = values.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let exponent = if top >= 1e5 || (top > 0.0 && top < 1e-3) {
        top.log10().floor() as i32
    } else {
        0
    };
    let factor = 10f64.powi(-exponent);
    let decimals = decimals_of(step * factor);
    let labels = values
        .iter()
        .map(|v| signed(&format!("{:.*}", decimals, (v * factor).abs()), *v))
        .collect();
    Ticks {
        values,
        labels,
        exponent,
    }
}

/// The fewest decimals that write `step` exactly (to 1e-6 of itself), at most 12.
fn decimals_of(step: f64) -> usize {
    (0..12)
        .find(|&d| {
            let scaled = step * 10f64.powi(d as i32);
            (scaled - scaled.round()).abs() <= 1e-6 * scaled
        })
        .unwrap_or(12)
}

/// `text` (the magnitude) with a typographic minus when `value` is negative and not zero at
/// the precision shown.
fn signed(text: &str, value: f64) -> String {
    let zero = text.chars().all(|c| c == '0' || c == '.');
    if value < 0.0 && !zero {
        format!("\u{2212}{text}")
    } else {
        text.to_string()
    }
}

/// `m`π written as a reader expects: 0, π, 2π, 0.25π, −1.5π.
fn pi_label(m: f64) -> String {
    let text = match m.abs() {
        a if a < 1e-9 => return "0".into(),
        a if (a - 1.0).abs() < 1e-9 => "π".to_string(),
        a => format!("{}π", trimmed(a)),
    };
    signed(&text, m)
}

/// `a` with at most 6 decimals and no trailing zeros.
fn trimmed(a: f64) -> String {
    let s = format!("{a:.6}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn narrow(_: &str) -> f64 {
        10.0
    }

    #[test]
    fn a_flat_set_gets_five_percent_of_its_value_and_round_ticks() {
        let (lo, hi) = data_range([0.295565, 0.2955651, 0.29556].into_iter(), 0.04, 0.05);
        let mid = 0.5 * (0.29556 + 0.2955651);
        assert!((hi - lo - 0.05 * mid).abs() < 1e-12 && (lo + hi - 2.0 * mid).abs() < 1e-12);
        let t = ticks((lo, hi), Scale::Linear, 470.0, 70.0, &narrow);
        assert_eq!(
            t.labels,
            ["0.2900", "0.2925", "0.2950", "0.2975", "0.3000", "0.3025"]
        );
        let t = ticks((lo, hi), Scale::Linear, 470.0, 100.0, &narrow);
        assert_eq!(t.labels, ["0.290", "0.295", "0.300"]);
    }

    #[test]
    fn steps_of_two_and_a_half_get_the_digit_they_need() {
        let t = at_step((-0.01, 0.08), Scale::Linear, 0.025);
        assert_eq!(t.labels, ["0.000", "0.025", "0.050", "0.075"]);
        let t = at_step((-0.051, 0.01), Scale::Linear, 0.025);
        assert_eq!(t.labels, ["\u{2212}0.050", "\u{2212}0.025", "0.000"]);
    }

    #[test]
    fn phase_ticks_are_multiples_of_pi() {
        let t = at_step((-0.1, 2.0 * PI + 0.1), Scale::Pi, 0.5);
        assert_eq!(t.labels, ["0", "0.5π", "π", "1.5π", "2π"]);
        assert!((t.values[4] - 2.0 * PI).abs() < 1e-12);
        assert_eq!(pi_label(-0.25), "\u{2212}0.25π");
    }

    #[test]
    fn huge_values_factor_out_a_power_of_ten() {
        let t = ticks((1e8, 1e11), Scale::Linear, 780.0, 90.0, &narrow);
        assert_eq!(t.exponent, 11);
        assert_eq!(t.labels.first().map(String::as_str), Some("0.2"));
    }

    #[test]
    fn wide_labels_take_a_larger_step() {
        let wide = |l: &str| 20.0 * l.chars().count() as f64;
        let t = ticks((0.0, 10.0), Scale::Linear, 200.0, 10.0, &wide);
        let gap = t.values[1] - t.values[0];
        assert!(gap >= 2.0, "{t:?}");
    }
}
