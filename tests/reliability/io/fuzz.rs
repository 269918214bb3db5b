//! Seeded fuzzing of every way a design comes in: preset TOML, `--set KEY=VALUE` and evaluate's
//! JSON lines. Thousands of cases run in-process through the library, a few hundred through the
//! binary. Never a panic; bad input is refused (exit 2, nothing written); what is accepted lies
//! in its allowed range; no output holds a non-finite figure.
//!
//! The generators keep *accepted* designs near the paper's (masses, drive and friction within a
//! factor of two or so), where today's engine is known to settle; corrupted values go anywhere.

use super::support::{self, code, names_in, stderr, stdout};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use stickslip::model::{preset, Design, PARAMS};

const SEED: u64 = 0x0057_15c4_5119;

/// Values that are wrong in some way: out of range, non-finite, not numbers, not TOML.
const CORRUPT: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "+inf",
    "1e308",
    "1e400",
    "-1e308",
    "-1",
    "0",
    "-0.0",
    "5e-324",
    "99999999999999999999",
    "0x7fffffffffffffff",
    "0b101",
    "1_000",
    "+1",
    ".5",
    "1.",
    "",
    "\"text\"",
    "'x'",
    "true",
    "[1, 2]",
    "{ a = 1 }",
    "1979-05-27",
    "0.5pi",
    "1e3e3",
    "--1",
];

/// A shrunk or stretched copy of a typical value: accepted, and within today's engine.
fn moderate(rng: &mut ChaCha8Rng, typical: f64) -> f64 {
    typical * rng.random_range(0.6..1.6)
}

/// A number or corrupt text, as it might be typed.
fn value_text(rng: &mut ChaCha8Rng) -> String {
    match rng.random_range(0..6) {
        0 => CORRUPT[rng.random_range(0..CORRUPT.len())].to_string(),
        1 => format!("{:e}", f64::from_bits(rng.random())),
        2 => format!("{}", rng.random::<i64>()),
        3 => format!("\"{}\"", "v".repeat(rng.random_range(100..20_000))),
        4 => format!(
            "{}",
            rng.random_range(-2.0..2.0) * 10f64.powi(rng.random_range(-12..16))
        ),
        _ => format!("{}", moderate(rng, 1.0)),
    }
}

/// A key as it might be typed: right, from another section, mistyped, huge or odd.
fn key_text(rng: &mut ChaCha8Rng) -> String {
    let known = PARAMS[rng.random_range(0..PARAMS.len())].key;
    match rng.random_range(0..6) {
        0 | 1 => known.to_string(),
        2 => format!("{known}x"),
        3 => "k".repeat(rng.random_range(81..50_000)),
        4 => format!("\"{known} \""),
        _ => "ключ".to_string(),
    }
}

/// A valid preset near one of the paper's designs, then 1–3 corruptions.
fn preset_text(rng: &mut ChaCha8Rng) -> String {
    let mut lines: Vec<String> = near_paper_preset(rng).lines().map(String::from).collect();
    for _ in 0..rng.random_range(1..4) {
        let i = rng.random_range(0..lines.len());
        let value_line = lines[i].contains(" = ") && !lines[i].starts_with("description");
        match rng.random_range(0..8) {
            0 | 1 if value_line => {
                let key = lines[i].split(" = ").next().unwrap().to_string();
                lines[i] = format!("{key} = {}", value_text(rng));
            }
            2 if value_line => {
                let value = lines[i].split(" = ").nth(1).unwrap().to_string();
                lines[i] = format!("{} = {value}", key_text(rng));
            }
            3 => lines[i] = format!("[{}]", key_text(rng).replace('"', "")),
            4 => lines.insert(1, format!("{} = {}", key_text(rng), value_text(rng))),
            5 => lines.insert(i, lines[i].clone()),
            6 => {
                lines.remove(i);
            }
            _ => {
                let line = &lines[i];
                let cut = line.char_indices().map(|(j, _)| j).nth(line.len() / 2);
                lines[i] = line[..cut.unwrap_or(0)].to_string();
            }
        }
        if lines.is_empty() {
            lines.push(String::new());
        }
    }
    lines.join("\n") + "\n"
}

/// One of the paper's designs with its robot and drive values moved a little.
fn near_paper_preset(rng: &mut ChaCha8Rng) -> String {
    use stickslip::model::Named;
    let which = [Named::Table1, Named::Table4, Named::Prototype][rng.random_range(0..3)];
    let mut d = Design::named(which);
    for key in robot_and_drive() {
        if rng.random_bool(0.5) {
            d.set(key, anywhere_in_range(rng, key)).unwrap();
        }
    }
    preset::to_toml(&d, "fuzz")
}

/// The robot and drive keys whose whole allowed range (the verified region) the fuzz draws from.
fn robot_and_drive() -> impl Iterator<Item = &'static str> {
    use stickslip::fixtures::{LOG_UNIFORM_KEYS, UNIFORM_KEYS};
    LOG_UNIFORM_KEYS
        .into_iter()
        .chain(UNIFORM_KEYS)
        .chain(["amplitude", "phase"])
}

/// A value anywhere in the key's allowed range.
fn anywhere_in_range(rng: &mut ChaCha8Rng, key: &str) -> f64 {
    stickslip::fixtures::draw(rng, key)
}

/// `KEY=VALUE` as it might be typed.
fn assignment_text(rng: &mut ChaCha8Rng) -> String {
    let key = match rng.random_range(0..4) {
        0 => {
            let p = &PARAMS[rng.random_range(0..PARAMS.len())];
            format!("{}.{}", p.section, p.key)
        }
        _ => key_text(rng),
    };
    let separator = ["=", "==", " = ", "", ":"][rng.random_range(0..5)];
    let value = match rng.random_range(0..3) {
        0 => format!("{}pi", rng.random_range(-3.0..3.0)),
        _ => value_text(rng),
    };
    format!("{key}{separator}{value}")
}

/// Every value of an accepted design lies in its allowed range, and the design is consistent.
fn assert_in_range(d: &Design, input: &str) {
    for p in PARAMS {
        if let Some(v) = d.get(p.key) {
            assert!(
                p.check(v).is_ok(),
                "{} = {v} accepted from {input:.300}",
                p.key
            );
        }
    }
    assert!(
        d.check_consistency().is_ok(),
        "inconsistent from {input:.300}"
    );
}

/// A refusal is a short message, not an echo of the input.
fn assert_short(message: &str, input: &str) {
    assert!(
        message.len() < 800,
        "{} bytes for {input:.300}",
        message.len()
    );
}

fn guarded<T>(input: &str, f: impl FnOnce() -> T) -> T {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        .unwrap_or_else(|_| panic!("panicked on {input:.500}"))
}

#[test]
fn presets_and_assignments_in_process() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let (mut accepted, mut refused) = (0, 0);
    for _ in 0..6000 {
        let text = preset_text(&mut rng);
        match guarded(&text, || preset::parse(&text, "fuzz.toml")) {
            Ok(d) => {
                assert_in_range(&d, &text);
                accepted += 1;
            }
            Err(e) => {
                assert!(e.to_string().starts_with("fuzz.toml"), "{e}");
                assert_short(&e.to_string(), &text);
                refused += 1;
            }
        }
    }
    for _ in 0..6000 {
        let a = assignment_text(&mut rng);
        let mut d = Design::table4();
        // As the command line does: every assignment, then the relations between keys.
        match guarded(&a, || {
            d.apply_assignment(&a).and_then(|()| d.check_consistency())
        }) {
            Ok(()) => assert_in_range(&d, &a),
            Err(e) => assert_short(&e, &a),
        }
    }
    // The generator must exercise both sides, or the test says little.
    assert!(
        accepted > 300 && refused > 3000,
        "{accepted} accepted, {refused} refused"
    );
}

/// What the command line should do with a preset's bytes and an assignment: Ok when accepted.
fn expected(dir: &std::path::Path, assignment: &str) -> Result<(), String> {
    let mut d = preset::load(&dir.join("p.toml")).map_err(|e| e.to_string())?;
    d.apply_assignment(assignment)?;
    d.check_consistency()
}

#[test]
fn presets_and_assignments_through_the_binary() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED ^ 1);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.toml");
    let mut refused = 0;
    for case in 0..250 {
        let corrupt = rng.random_bool(0.6);
        let text = if corrupt {
            preset_text(&mut rng)
        } else {
            near_paper_preset(&mut rng)
        };
        let mut bytes = text.into_bytes();
        if corrupt && case % 5 == 0 {
            let at = rng.random_range(0..bytes.len());
            bytes.insert(at, [0xff, 0xc3, 0x80][rng.random_range(0..3)]);
        }
        std::fs::write(&path, &bytes).unwrap();
        let set = if rng.random_bool(0.5) {
            assignment_text(&mut rng)
        } else {
            format!("frequency={}", moderate(&mut rng, 9306.0))
        };
        let input = format!("{} --set {set}", String::from_utf8_lossy(&bytes));
        let want = expected(dir.path(), &set);
        // Refused input: simulate with a trace must write nothing. Accepted input: evaluate
        // with no lines reads the design and evaluates nothing, which keeps the run fast.
        let args: &[&str] = match want {
            Err(_) => &[
                "simulate", "--preset", "p.toml", "--set", &set, "--trace", "t.csv",
            ],
            Ok(()) => &["evaluate", "--preset", "p.toml", "--set", &set],
        };
        let out = support::run_in(Some(dir.path()), args, Some(b""));
        support::assert_no_panic(&out, &input);
        let expected_code = if want.is_ok() { 0 } else { 2 };
        assert_eq!(
            code(&out),
            Some(expected_code),
            "{input:.300}: {}",
            stderr(&out)
        );
        assert_eq!(names_in(dir.path()), ["p.toml"], "{input:.300}");
        assert_short(&stderr(&out), &input);
        refused += usize::from(want.is_err());
    }
    assert!((50..240).contains(&refused), "{refused} of 250 refused");
}

#[test]
fn accepted_presets_simulate_to_finite_figures() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED ^ 2);
    let dir = tempfile::tempdir().unwrap();
    for _ in 0..40 {
        let text = near_paper_preset(&mut rng);
        std::fs::write(dir.path().join("p.toml"), &text).unwrap();
        let out = support::run_in(
            Some(dir.path()),
            &["simulate", "--json", "--preset", "p.toml"],
            None,
        );
        support::assert_no_panic(&out, &text);
        assert_eq!(code(&out), Some(0), "{text}: {}", stderr(&out));
        let v: serde_json::Value = serde_json::from_str(stdout(&out).trim()).unwrap();
        assert_finite_figures(&v, &text);
    }
}

/// Every figure of a result is a finite number. `ratio` alone may be null, and only when v̄ or
/// P̄ is not positive (the ratio is then undefined, not lost).
fn assert_finite_figures(v: &serde_json::Value, input: &str) {
    let obj = v.as_object().expect("an object");
    for (key, figure) in obj {
        match figure {
            serde_json::Value::Number(n) => {
                assert!(
                    n.as_f64().is_some_and(f64::is_finite),
                    "{key} in {v} ({input:.200})"
                )
            }
            serde_json::Value::Object(_) => assert_finite_figures(figure, input),
            serde_json::Value::Null if key == "ratio" => {
                let (speed, power) = (&obj["mean_velocity"], &obj["mean_power"]);
                let positive = |x: &serde_json::Value| x.as_f64().is_some_and(|x| x > 0.0);
                assert!(!(positive(speed) && positive(power)), "ratio lost in {v}");
            }
            // An echoed optional input left unset (`horizontal_amplitude`), not a figure.
            serde_json::Value::Null if key.ends_with("_amplitude") => {}
            serde_json::Value::Bool(_) | serde_json::Value::String(_) => {}
            other => panic!("{key} = {other} in {v} ({input:.200})"),
        }
    }
}

/// One evaluate input line and whether it must be refused.
fn evaluate_line(rng: &mut ChaCha8Rng) -> (Vec<u8>, bool) {
    let mut good = Vec::new();
    for k in robot_and_drive() {
        if rng.random_bool(0.3) {
            let v = anywhere_in_range(rng, k);
            good.push(format!("\"{k}\": {v}"));
        }
    }
    let object = |fields: &[String]| format!("{{{}}}", fields.join(", "));
    match rng.random_range(0..10) {
        0..=4 => (object(&good).into_bytes(), false),
        5 | 6 => {
            let at = rng.random_range(0..=good.len());
            good.insert(at, bad_field(rng));
            (object(&good).into_bytes(), true)
        }
        7 => {
            let text = object(&good);
            (
                text.as_bytes()[..rng.random_range(0..text.len())].to_vec(),
                true,
            )
        }
        8 => (b"{\"frequency\": \xff\xfe7000}".to_vec(), true),
        _ => (
            ["5", "\"x\"", "[]", "null", "{bad"][rng.random_range(0..5)].into(),
            true,
        ),
    }
}

/// A `"key": value` that makes a line bad.
fn bad_field(rng: &mut ChaCha8Rng) -> String {
    match rng.random_range(0..6) {
        0 => format!(
            "\"frequency\": {}",
            ["1e308", "-1", "0", "1e400"][rng.random_range(0..4)]
        ),
        1 => format!(
            "\"phase\": {}",
            ["\"x\"", "null", "[1]", "{}", "true"][rng.random_range(0..5)]
        ),
        2 => format!("\"{}\": 1", "k".repeat(rng.random_range(81..20_000))),
        3 => "\"frequency\": 7000, \"frequency\": 8000".to_string(),
        4 => "\"nonsense\": 1".to_string(),
        _ => "\"min_settle_periods\": 50, \"max_settle_periods\": 10".to_string(),
    }
}

#[test]
fn evaluate_lines_in_batches() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED ^ 3);
    for _ in 0..4 {
        let mut input = Vec::new();
        let mut expect = Vec::new(); // (line number, refused)
        for n in 1..=500 {
            if rng.random_bool(0.03) {
                input.extend_from_slice(b"  \n");
                continue;
            }
            let (line, bad) = evaluate_line(&mut rng);
            // A truncated line that is empty is a blank line: skipped, not an error.
            if line.trim_ascii().is_empty() {
                input.extend_from_slice(b"\n");
                continue;
            }
            input.extend_from_slice(&line);
            input.push(b'\n');
            expect.push((n, bad));
        }
        check_batch(&input, &expect);
    }
}

fn check_batch(input: &[u8], expect: &[(usize, bool)]) {
    let out = support::run(&["evaluate"], Some(input));
    support::assert_no_panic(&out, "evaluate batch");
    let any_bad = expect.iter().any(|(_, bad)| *bad);
    assert_eq!(
        code(&out),
        Some(if any_bad { 1 } else { 0 }),
        "{}",
        stderr(&out)
    );
    let text = stdout(&out);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), expect.len(), "one output line per input line");
    for (l, (n, bad)) in lines.iter().zip(expect) {
        assert!(l.len() < 4000, "line {n}: {} bytes", l.len());
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        assert_eq!(v["line"], *n, "{l:.300}");
        match v.get("error") {
            Some(e) => assert!(*bad, "line {n}: a good line failed: {e}"),
            None => {
                assert!(!bad, "line {n}: a bad line was accepted: {l:.300}");
                assert_finite_figures(&v, l);
            }
        }
    }
}
