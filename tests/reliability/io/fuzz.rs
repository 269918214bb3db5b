//! Seeded fuzzing of every way input comes in: preset TOML, `--set KEY=VALUE`, evaluate's JSON
//! lines, study strings (`--vary`, `--objective`, `--constraint`, `--select`, `[study]`) and
//! fit's CSV data. Thousands of cases run in-process through the library, a few hundred through
//! the binary. Never a panic; bad input is refused (exit 2, nothing written); what is accepted
//! lies in its allowed range; no output holds a non-finite figure; no run takes over 30 s.
//!
//! Each test tallies its category ([`tally::Tally`]) and fails at its end listing what it
//! found. `STICKSLIP_FUZZ_SCALE=N` multiplies every count, with the same seeds, for a long run:
//! `STICKSLIP_FUZZ_SCALE=20 cargo test --release --test reliability fuzz -- --nocapture`
//! prints each category's figures.
//!
//! The generators keep *accepted* designs near the paper's (masses, drive and friction within a
//! factor of two or so) or in the verified region, where today's engine is known to settle;
//! corrupted values go anywhere.

mod fit;
mod study;
mod tally;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use stickslip::model::{preset, Design, PARAMS};
use tally::{cases, Defect, Tally};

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
    use stickslip_test_support::fixtures::{LOG_UNIFORM_KEYS, UNIFORM_KEYS};
    LOG_UNIFORM_KEYS
        .into_iter()
        .chain(UNIFORM_KEYS)
        .chain(["amplitude", "phase"])
}

/// A value anywhere in the key's allowed range.
fn anywhere_in_range(rng: &mut ChaCha8Rng, key: &str) -> f64 {
    stickslip_test_support::fixtures::draw(rng, key)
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
fn check_in_range(tally: &mut Tally, d: &Design, input: &str) {
    for p in PARAMS {
        if let Some(v) = d.get(p.key) {
            tally.check(p.check(v).is_ok(), Defect::Other, || {
                format!("{} = {v} accepted from {input:.300}", p.key)
            });
        }
    }
    tally.check(d.check_consistency().is_ok(), Defect::Other, || {
        format!("inconsistent from {input:.300}")
    });
}

/// A refusal is a short message, not an echo of the input.
fn check_short(tally: &mut Tally, message: &str, input: &str) {
    tally.check(message.len() < 800, Defect::Other, || {
        format!("a message of {} bytes for {input:.300}", message.len())
    });
}

/// Counts one input and runs `f` on it with a panic recorded against `input`: its value where
/// it was accepted, `Err(())` where it was refused (the message checked short), `None` after a
/// panic.
fn judge<T>(
    tally: &mut Tally,
    input: &str,
    f: impl FnOnce() -> Result<T, String>,
) -> Option<Result<T, ()>> {
    tally.inputs(1);
    Some(
        tally
            .guarded(input, f)?
            .map_err(|e| check_short(tally, &e, input)),
    )
}

#[test]
fn presets_and_assignments_in_process() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let mut presets = Tally::new("presets (in process)");
    let (mut accepted, mut refused) = (0, 0);
    for _ in 0..cases(6000) {
        let text = preset_text(&mut rng);
        presets.inputs(1);
        match presets.guarded(&text, || preset::parse(&text, "fuzz.toml")) {
            Some(Ok(d)) => {
                check_in_range(&mut presets, &d, &text);
                presets.accepted(1);
                accepted += 1;
            }
            Some(Err(e)) => {
                let e = e.to_string();
                presets.check(e.starts_with("fuzz.toml"), Defect::Other, || e.clone());
                check_short(&mut presets, &e, &text);
                refused += 1;
            }
            None => {}
        }
    }
    let mut sets = Tally::new("--set (in process)");
    for _ in 0..cases(6000) {
        let a = assignment_text(&mut rng);
        let mut d = Design::table4();
        sets.inputs(1);
        // As the command line does: every assignment, then the relations between keys.
        match sets.guarded(&a, || {
            (d.apply_assignment(&a).map_err(String::from)).and_then(|()| d.check_consistency())
        }) {
            Some(Ok(())) => {
                sets.accepted(1);
                check_in_range(&mut sets, &d, &a);
            }
            Some(Err(e)) => check_short(&mut sets, &e, &a),
            None => {}
        }
    }
    presets.finish();
    sets.finish();
    // The generator must exercise both sides, or the test says little.
    assert!(
        accepted > cases(300) && refused > cases(3000),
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
    let mut tally = Tally::new("presets and --set (binary)");
    let mut refused = 0;
    for case in 0..cases(250) {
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
        tally.inputs(1);
        let out = tally.run(Some(dir.path()), args, Some(b""), &input);
        let expected_code = if want.is_ok() { 0 } else { 2 };
        tally.check(out.code() == Some(expected_code), Defect::WrongExit, || {
            format!("{input:.300}: {:?} {}", out.code(), out.stderr_text())
        });
        tally.nothing_written(dir.path(), &["p.toml"], &input);
        check_short(&mut tally, &out.stderr_text(), &input);
        refused += usize::from(want.is_err());
        tally.accepted(usize::from(want.is_ok()));
    }
    tally.finish();
    let all = cases(250);
    assert!(
        (all / 5..all * 24 / 25).contains(&refused),
        "{refused} of {all} refused"
    );
}

#[test]
fn accepted_presets_simulate_to_finite_figures() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED ^ 2);
    let dir = tempfile::tempdir().unwrap();
    let mut tally = Tally::new("accepted presets (binary simulate)");
    for _ in 0..cases(40) {
        let text = near_paper_preset(&mut rng);
        std::fs::write(dir.path().join("p.toml"), &text).unwrap();
        tally.inputs(1);
        tally.accepted(1);
        let args = ["simulate", "--json", "--preset", "p.toml"];
        let out = tally.run(Some(dir.path()), &args, None, &text);
        if !tally.check(out.code() == Some(0), Defect::WrongExit, || {
            format!("{text}: {}", out.stderr_text())
        }) {
            continue;
        }
        let figures = json_of(&out.stdout_text()).and_then(|v| finite_figures(&v));
        tally.check(figures.is_ok(), Defect::NonFinite, || {
            format!("{figures:?} ({text:.200})")
        });
    }
    tally.finish();
}

/// The JSON value of a line of output.
fn json_of(text: &str) -> Result<serde_json::Value, String> {
    serde_json::from_str(text.trim()).map_err(|e| format!("not JSON ({e}): {text:.300}"))
}

/// Every figure of a result is a finite number. `ratio` alone may be null, and only when v̄ or
/// P̄ is not positive (the ratio is then undefined, not lost). The error names the figure.
fn finite_figures(v: &serde_json::Value) -> Result<(), String> {
    let obj = v.as_object().ok_or_else(|| format!("not an object: {v}"))?;
    for (key, figure) in obj {
        let finite = match figure {
            serde_json::Value::Number(n) => n.as_f64().is_some_and(f64::is_finite),
            serde_json::Value::Object(_) => {
                finite_figures(figure)?;
                true
            }
            serde_json::Value::Null if key == "ratio" => {
                let (speed, power) = (&obj["mean_velocity"], &obj["mean_power"]);
                let positive = |x: &serde_json::Value| x.as_f64().is_some_and(|x| x > 0.0);
                !(positive(speed) && positive(power))
            }
            // An echoed optional input left unset (`horizontal_amplitude`, a waveform's
            // entries, a capacitance), not a figure.
            serde_json::Value::Null if stickslip::model::spec(key).is_some() => true,
            serde_json::Value::Bool(_) | serde_json::Value::String(_) => true,
            _ => false,
        };
        if !finite {
            return Err(format!("{key} = {figure} in {v:.300}"));
        }
    }
    Ok(())
}

/// Every number anywhere in `v` is finite (JSON has no NaN, so a non-finite one would come out
/// as `null` where a number belongs, or not parse): the error names the first that is not.
fn finite_numbers(v: &serde_json::Value, path: &str) -> Result<(), String> {
    match v {
        serde_json::Value::Number(n) if !n.as_f64().is_some_and(f64::is_finite) => {
            Err(format!("{path} = {n}"))
        }
        serde_json::Value::Array(items) => items
            .iter()
            .enumerate()
            .try_for_each(|(i, x)| finite_numbers(x, &format!("{path}[{i}]"))),
        serde_json::Value::Object(o) => o
            .iter()
            .try_for_each(|(k, x)| finite_numbers(x, &format!("{path}.{k}"))),
        _ => Ok(()),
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
    let mut tally = Tally::new("evaluate lines (binary)");
    for _ in 0..cases(4) {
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
        tally.inputs(expect.len());
        tally.accepted(expect.iter().filter(|(_, bad)| !bad).count());
        check_batch(&mut tally, &input, &expect);
    }
    tally.finish();
}

fn check_batch(tally: &mut Tally, input: &[u8], expect: &[(usize, bool)]) {
    let dir = tempfile::tempdir().unwrap();
    let out = tally.run(
        Some(dir.path()),
        &["evaluate"],
        Some(input),
        "evaluate batch",
    );
    let any_bad = expect.iter().any(|(_, bad)| *bad);
    tally.check(
        out.code() == Some(if any_bad { 1 } else { 0 }),
        Defect::WrongExit,
        || format!("{:?}: {}", out.code(), out.stderr_text()),
    );
    tally.nothing_written(dir.path(), &[], "evaluate batch");
    let text = out.stdout_text();
    let lines: Vec<&str> = text.lines().collect();
    tally.check(lines.len() == expect.len(), Defect::Other, || {
        format!(
            "{} output lines for {} input lines",
            lines.len(),
            expect.len()
        )
    });
    for (l, &(n, bad)) in lines.iter().zip(expect) {
        check_line(tally, l, n, bad);
    }
}

/// One output line of evaluate: short, JSON, numbered, an error exactly when the input line was
/// bad, and finite figures otherwise.
fn check_line(tally: &mut Tally, l: &str, n: usize, bad: bool) {
    tally.check(l.len() < 4000, Defect::Other, || {
        format!("line {n}: {} bytes", l.len())
    });
    let v = match json_of(l) {
        Ok(v) => v,
        Err(e) => {
            tally.check(false, Defect::Other, || e);
            return;
        }
    };
    tally.check(v["line"] == n, Defect::Other, || format!("{l:.300}"));
    match v.get("error") {
        Some(e) => {
            tally.check(bad, Defect::Other, || {
                format!("line {n}: a good line failed: {e}")
            });
        }
        None => {
            tally.check(!bad, Defect::Other, || {
                format!("line {n}: a bad line was accepted: {l:.300}")
            });
            let figures = finite_figures(&v);
            tally.check(figures.is_ok(), Defect::NonFinite, || {
                format!("{figures:?}")
            });
        }
    }
}
