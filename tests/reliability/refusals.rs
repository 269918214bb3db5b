//! Reliability reproducers: input stickslip accepted although no run writes it or it cannot be
//! meant (issue 26). A merge part with a cell no run writes or of another version, a constraint
//! bound whose violation overflows, a key given under two of its names, an uncertainty that
//! cannot apply to its design: each is refused (exit 2) naming where, writing nothing. A run
//! whose whole initial population fails exits 1 with the reason.

use super::support::{names_in, stickslip};
use std::path::Path;

/// Runs `stickslip ARGS` in `dir` and asserts bad input: exit 2, no panic, every `needle` in
/// the message. Returns the message.
fn refused(dir: &Path, args: &[&str], stdin: Option<&[u8]>, needles: &[&str]) -> String {
    let mut run = stickslip().dir(dir).args(args);
    if let Some(bytes) = stdin {
        run = run.stdin(bytes);
    }
    let out = run.output();
    out.assert_no_panic();
    let err = out.stderr_text();
    assert_eq!(out.code(), Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in {err}");
    }
    err
}

/// Runs `stickslip ARGS` in `dir` and asserts exit 0.
fn ok(dir: &Path, args: &[&str]) -> String {
    let out = stickslip().dir(dir).args(args).output();
    assert_eq!(out.code(), Some(0), "{args:?}: {}", out.stderr_text());
    out.stdout_text()
}

/// Two parts `p1`, `p2` of a small two-axis sweep (8 points, with separated designs), and
/// `extra` options for each (an uncertainty).
fn two_parts(dir: &Path, extra: &[&str]) {
    for shard in ["1/2", "2/2"] {
        let out = format!("p{}", &shard[..1]);
        let mut args = vec![
            "sweep",
            "frequency-amplitude",
            "--steps",
            "4",
            "--amplitudes",
            "160,40",
            "--shard",
            shard,
            "--out",
            &out,
        ];
        args.extend_from_slice(extra);
        ok(dir, &args);
    }
}

/// Copies part `p1` to `q` with the cell of `column` on `line` of its sweep.csv set to `value`.
fn corrupt(dir: &Path, line: usize, column: &str, value: &str) {
    let q = dir.join("q");
    let _ = std::fs::remove_dir_all(&q);
    std::fs::create_dir(&q).unwrap();
    for name in ["shard.json", "provenance.json", "sweep.csv"] {
        std::fs::copy(dir.join("p1").join(name), q.join(name)).unwrap();
    }
    let csv = std::fs::read_to_string(q.join("sweep.csv")).unwrap();
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    let j = lines[0].split(',').position(|c| c == column).unwrap();
    let mut cells: Vec<&str> = lines[line - 1].split(',').collect();
    cells[j] = value;
    lines[line - 1] = cells.join(",");
    std::fs::write(q.join("sweep.csv"), lines.join("\n") + "\n").unwrap();
}

/// The cell of `column` on `line` (1-based, the header is line 1) of a part's sweep.csv.
fn cell(dir: &Path, line: usize, column: &str) -> String {
    let csv = std::fs::read_to_string(dir.join("p1/sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    let j = lines[0].split(',').position(|c| c == column).unwrap();
    lines[line - 1].split(',').nth(j).unwrap().to_string()
}

/// Asserts that merging `q` (a corrupted copy of `p1`) with `p2` is refused naming the file,
/// the line and the column, and writes nothing.
fn assert_merge_refused(dir: &Path, line: usize, column: &str, says: &str) {
    let at = format!("q/sweep.csv:{line}: column `{column}`");
    let args = ["merge", "q", "p2", "--out", "merged"];
    refused(dir, &args, None, &[&at, says]);
    assert!(!dir.join("merged").exists(), "{column}: wrote the merge");
}

#[test]
fn merge_refuses_a_cell_no_run_writes_naming_the_part_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    two_parts(d, &[]);
    // The parts as written merge: the refusals below are the cells', not the parts'.
    ok(d, &["merge", "p1", "p2", "--out", "whole"]);
    // Part 1 is the 160 V line: line 2 at 5 kHz on the ground, line 5 at 20 kHz lifted off.
    assert_eq!(cell(d, 2, "separated"), "false");
    assert_eq!(cell(d, 5, "separated"), "true");
    let cases = [
        (2, "mean_velocity", "NaN", "`NaN` is not a finite number"),
        (2, "mean_power", "inf", "`inf` is not a finite number"),
        (
            2,
            "min_normal_force",
            "-inf",
            "`-inf` is not a finite number",
        ),
        (
            2,
            "min_normal_force",
            "1e300",
            "above the weight (M + mv)·g",
        ),
        (
            2,
            "mean_power",
            "-1e-9",
            "negative: friction power never is",
        ),
        (
            2,
            "separated",
            "true",
            "`true` contradicts min_normal_force",
        ),
        (
            5,
            "separated",
            "false",
            "`false` contradicts min_normal_force",
        ),
        (2, "separated", "yes", "`yes` is neither true nor false"),
        (
            2,
            "error",
            "not steady",
            "column `mean_velocity`: must be empty",
        ),
    ];
    for (line, column, value, says) in cases {
        corrupt(d, line, column, value);
        let column = if column == "error" {
            "mean_velocity"
        } else {
            column
        };
        assert_merge_refused(d, line, column, says);
    }
}

#[test]
fn merge_refuses_a_robust_band_no_run_writes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let u = "[uncertainty]\nfriction_coefficient = { uniform = [0.4, 0.6] }\nsamples = 4\n";
    std::fs::write(d.join("u.toml"), u).unwrap();
    two_parts(d, &["--uncertainty", "u.toml"]);
    ok(d, &["merge", "p1", "p2", "--out", "whole"]);
    let p95 = cell(d, 2, "mean_velocity_p95");
    assert!(p95.parse::<f64>().unwrap() < 1.0, "{p95}");
    let cases = [
        (
            "separation_probability",
            "1.5",
            "not a probability in [0, 1]",
        ),
        ("mean_power_p05", "-1e-6", "negative"),
        ("mean_velocity_p05", "1", "is above mean_velocity_p95"),
        ("min_normal_force_mean", "NaN", "not a finite number"),
    ];
    for (column, value, says) in cases {
        corrupt(d, 2, column, value);
        assert_merge_refused(d, 2, column, says);
    }
}

#[test]
fn merge_refuses_a_part_of_another_version_or_without_its_provenance() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    two_parts(d, &[]);
    let args = ["merge", "q", "p2", "--out", "merged"];
    // `q` a copy of `p1` (line 2 is on the ground already), which merges.
    corrupt(d, 2, "separated", "false");
    ok(d, &args);
    std::fs::remove_dir_all(d.join("merged")).unwrap();
    let file = d.join("q/provenance.json");
    let record = std::fs::read_to_string(&file).unwrap();
    let version = format!("\"version\": \"{}\"", env!("CARGO_PKG_VERSION"));
    assert!(record.contains(&version), "{record}");
    std::fs::write(&file, record.replace(&version, "\"version\": \"0.0.1\"")).unwrap();
    let says = ["q/provenance.json", "`version` is `0.0.1`, not"];
    refused(d, &args, None, &says);
    std::fs::write(&file, record.replace("\"stickslip\"", "\"other\"")).unwrap();
    refused(
        d,
        &args,
        None,
        &["q/provenance.json", "`program` is `other`"],
    );
    std::fs::remove_file(&file).unwrap();
    refused(d, &args, None, &["q/provenance.json: cannot read"]);
    assert!(!d.join("merged").exists());
}

#[test]
fn a_constraint_bound_whose_violation_overflows_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let bound = "input_power>=1.7976931348623157e308";
    let args = [
        "optimize",
        "--constraint",
        bound,
        "--population",
        "4",
        "--generations",
        "1",
        "--out",
        "o",
    ];
    refused(d, &args, None, &[bound, "would not be finite"]);
    let preset = "[study]\nconstraints = [\"mean_velocity <= -1e305\"]\n";
    std::fs::write(d.join("s.toml"), preset).unwrap();
    let args = ["optimize", "--preset", "s.toml", "--out", "o"];
    refused(d, &args, None, &["s.toml:2:", "mean_velocity <= -1e305"]);
    assert_eq!(names_in(d), ["s.toml"]);
}

#[test]
fn a_key_given_under_two_of_its_names_is_refused_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let both = "as `friction_coefficient` and as `robot.friction_coefficient`";
    let line = b"{\"friction_coefficient\":0.5,\"robot.friction_coefficient\":1}\n";
    let out = stickslip().dir(d).args(["evaluate"]).stdin(line).output();
    out.assert_exit(1);
    let answer: serde_json::Value = serde_json::from_str(out.stdout_text().trim()).unwrap();
    let error = answer["error"].as_str().unwrap_or_default();
    assert!(error.contains(both), "{answer}");
    assert!(answer.get("mean_velocity").is_none(), "{answer}");
    let set = [
        "simulate",
        "--set",
        "friction_coefficient=0.5",
        "--set",
        "robot.friction_coefficient=1",
    ];
    refused(d, &set, None, &["--set robot.friction_coefficient=1", both]);
    let twice = ["simulate", "--set", "phase=1", "--set", "phase=2"];
    refused(d, &twice, None, &["key `phase` is given twice"]);
    let preset = "[robot]\nfriction_coefficient = 0.5\n\"robot.friction_coefficient\" = 1\n";
    std::fs::write(d.join("p.toml"), preset).unwrap();
    refused(
        d,
        &["simulate", "--preset", "p.toml"],
        None,
        &["p.toml:3:", both],
    );
    // One name each, and a --set over the preset's key, still read.
    ok(d, &["simulate", "--set", "robot.friction_coefficient=1"]);
    std::fs::write(d.join("p.toml"), "[robot]\nfriction_coefficient = 0.5\n").unwrap();
    ok(
        d,
        &[
            "simulate",
            "--preset",
            "p.toml",
            "--set",
            "friction_coefficient=1",
        ],
    );
}

/// An uncertainty relative to `vertical_amplitude`, which Table 4 leaves unset (it follows
/// `amplitude`), written to `dir/u.toml`; the key is on line 4.
fn relative_to_an_unset_key(dir: &Path) {
    let u = "[uncertainty]\nsamples = 4\nfriction_coefficient = { uniform = [0.4, 0.6] }\n\
             vertical_amplitude = { relative = 0.05 }\n";
    std::fs::write(dir.join("u.toml"), u).unwrap();
}

#[test]
fn an_uncertainty_relative_to_an_unset_key_is_refused_when_read() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    relative_to_an_unset_key(d);
    let says = ["u.toml:4:", "`vertical_amplitude` is relative"];
    let u = ["--uncertainty", "u.toml"];
    refused(d, &["simulate", u[0], u[1]], None, &says);
    let robust = ["optimize", "--robust", u[0], u[1], "--population", "4"];
    refused(d, &[&robust[..], &["--out", "o"]].concat(), None, &says);
    let sweep = [
        "sweep", "friction", "--steps", "3", u[0], u[1], "--out", "s",
    ];
    refused(d, &sweep, None, &says);
    assert_eq!(names_in(d), ["u.toml"], "a refused run wrote something");
    // evaluate checks each line's design: the line that sets the key runs.
    let lines = b"{\"frequency\":9000}\n{\"vertical_amplitude\":90}\n";
    let out = stickslip()
        .dir(d)
        .args(["evaluate", u[0], u[1]])
        .stdin(lines)
        .output();
    out.assert_exit(1);
    let answers: Vec<serde_json::Value> = (out.stdout_text().lines())
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let error = answers[0]["error"].as_str().unwrap_or_default();
    assert!(error.starts_with("line 1: u.toml:4:"), "{}", answers[0]);
    assert!(answers[0].get("mean_velocity").is_none(), "{}", answers[0]);
    assert!(answers[1]["robust"]["failed"] == 0, "{}", answers[1]);
    // A study that varies the key, a sweep along it and a design that sets it are fine.
    let vary = ["--vary", "vertical_amplitude=50..100", "--generations", "0"];
    ok(d, &[&robust[..], &vary, &["--out", "o"]].concat());
    let along = [
        "sweep",
        "key",
        "--key",
        "vertical_amplitude",
        "--from",
        "50",
    ];
    ok(
        d,
        &[&along[..], &["--to", "60", "--steps", "2", u[0], u[1]]].concat(),
    );
    ok(
        d,
        &["simulate", "--set", "vertical_amplitude=90", u[0], u[1]],
    );
}

#[test]
fn an_optimize_whose_whole_initial_population_fails_exits_1_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = [
        "optimize",
        "--set",
        "max_settle_periods=1",
        "--population",
        "8",
        "--generations",
        "2",
        "--out",
        "o",
    ];
    let out = stickslip().dir(d).args(args).output();
    out.assert_no_panic();
    let err = out.stderr_text();
    assert_eq!(out.code(), Some(1), "{err}");
    let says = "every design of the initial population failed (8 of 8)";
    assert!(err.contains(says), "{err}");
    assert!(
        err.contains("(8 of them): not steady after 1 periods"),
        "{err}"
    );
    assert!(err.contains("max_settle_periods"), "{err}");
    assert!(names_in(d).is_empty(), "wrote {:?}", names_in(d));
}
