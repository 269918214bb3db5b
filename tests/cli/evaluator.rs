//! `optimize --evaluator CMD`: the designs go through an external command (`stickslip evaluate`
//! itself, GNU parallel) with results byte-identical to the in-process run, and an evaluator
//! that fails stops the run with exit 1, a message naming the problem and, past the initial
//! population, a checkpoint from which `--resume` finishes the run as if nothing had happened.

use crate::support::{stickslip, BIN};
use std::path::Path;
use std::process::Command;
use stickslip_test_support::run::Output;

/// The files of a run that hold its results (summary.json and provenance.json also hold the
/// time taken and the command line).
pub(crate) const RESULTS: [&str; 3] = ["front.csv", "history.csv", "selected.toml"];
/// A small run: 3 generations (of 16 designs unless said otherwise).
const SMALL: [&str; 3] = ["optimize", "--generations", "3"];
/// So few settling periods that some designs fail (`evaluate` then reports them as error lines
/// and exits 1), and enough that a design is still selected (at 2 none is).
const FAILING_DESIGNS: [&str; 2] = ["--set", "max_settle_periods=3"];

fn optimize(out: &Path, extra: &[&str], evaluator: Option<&str>) -> Output {
    let mut run = stickslip().args(SMALL).arg("--out").arg(out).args(extra);
    if !extra.contains(&"--population") {
        run = run.args(["--population", "16"]);
    }
    if let Some(e) = evaluator {
        run = run.args(["--evaluator", e]);
    }
    run.output()
}

fn ok(out: Output) -> Output {
    out.assert_success();
    out
}

pub(crate) fn assert_same_results(a: &Path, b: &Path) {
    for f in RESULTS {
        let (x, y) = (std::fs::read(a.join(f)), std::fs::read(b.join(f)));
        let (x, y) = (x.unwrap(), y.unwrap());
        assert!(
            x == y,
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

fn evaluate_command() -> String {
    format!("{BIN} evaluate")
}

pub(crate) fn has_gnu_parallel() -> bool {
    let version = Command::new("parallel").arg("--version").output();
    let found = version.is_ok_and(|v| String::from_utf8_lossy(&v.stdout).contains("GNU parallel"));
    if !found {
        eprintln!("GNU parallel is not installed (.ci/run installs it): skipped");
    }
    found
}

#[test]
fn through_evaluate_the_results_are_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    ok(optimize(&a, &[], None));
    ok(optimize(&b, &[], Some(&evaluate_command())));
    assert_same_results(&a, &b);
}

#[test]
fn failed_designs_come_back_as_failures_and_the_run_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let log = dir.path().join("evaluate.err");
    ok(optimize(&a, &FAILING_DESIGNS, None));
    let command = format!("{BIN} evaluate 2>>{}", log.display());
    ok(optimize(&b, &FAILING_DESIGNS, Some(&command)));
    let log = std::fs::read_to_string(&log).unwrap();
    assert!(log.contains("lines failed"), "no design failed: {log}");
    assert_same_results(&a, &b);
}

#[test]
fn a_robust_study_sends_every_sample_and_gives_the_same_files() {
    let dir = tempfile::tempdir().unwrap();
    let u = dir.path().join("u.toml");
    let uncertainty = "[uncertainty]\nfriction_coefficient = { uniform = [0.3, 0.7] }\n\
                       voltage_coefficient = { relative = 0.05 }\nsamples = 4\n";
    std::fs::write(&u, uncertainty).unwrap();
    let u = u.to_str().unwrap();
    // 32 designs × (1 + 4 samples) = 160 lines, over 64 KB each way: the pipes' buffers fill.
    let robust = ["--population", "32", "--robust", "--uncertainty", u];
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let sent = dir.path().join("sent.jsonl");
    ok(optimize(&a, &robust, None));
    let command = format!("tee -a {} | {BIN} evaluate", sent.display());
    ok(optimize(&b, &robust, Some(&command)));
    assert_same_results(&a, &b);
    let sent = std::fs::read_to_string(&sent).unwrap();
    let lines: Vec<serde_json::Value> = sent
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    // The initial population and three generations of offspring, each design with its samples.
    assert_eq!(lines.len(), 4 * 32 * 5);
    assert!(sent.len() > 4 * (1 << 16), "{} bytes", sent.len());
    let mu = |l: &serde_json::Value| l["friction_coefficient"].as_f64().unwrap();
    assert_eq!(mu(&lines[0]), 0.5, "the nominal design first");
    let samples: Vec<f64> = lines[1..5].iter().map(mu).collect();
    assert!(
        samples.iter().all(|m| (0.3..=0.7).contains(m)),
        "{samples:?}"
    );
    assert!(samples.windows(2).all(|w| w[0] != w[1]), "{samples:?}");
    // Every key that decides the evaluation is on each line, so the remote's preset cannot.
    for key in [
        "main_mass",
        "horizontal_amplitude",
        "steps_per_cycle",
        "energy_tolerance",
    ] {
        assert!(lines.iter().all(|l| l[key].is_number()), "{key} missing");
    }
}

#[test]
fn gnu_parallel_gives_the_same_files() {
    if !has_gnu_parallel() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&[&str], String); 2] = [
        (&[], format!("parallel --pipe -k -N 8 -S : {BIN} evaluate")),
        // Parts with failed designs make parallel exit with their number: not a failure.
        (
            &FAILING_DESIGNS,
            format!("parallel --pipe -k -N 4 -j 2 {BIN} evaluate 2>/dev/null"),
        ),
    ];
    for (i, (extra, command)) in cases.iter().enumerate() {
        let (a, b) = (
            dir.path().join(format!("a{i}")),
            dir.path().join(format!("b{i}")),
        );
        ok(optimize(&a, extra, None));
        ok(optimize(&b, extra, Some(command)));
        assert_same_results(&a, &b);
    }
}

#[test]
fn a_failing_evaluator_stops_the_initial_population_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    ok(optimize(&out, &[], None));
    let before: Vec<Vec<u8>> = RESULTS
        .iter()
        .map(|f| std::fs::read(out.join(f)).unwrap())
        .collect();
    let e = evaluate_command();
    let cases = [
        (
            "false".to_string(),
            "it exited with status 1 after 0 of 16 result lines",
        ),
        (
            format!("{e} | head -n -1"),
            "it gave 15 result lines for 16 designs",
        ),
        (
            format!("{e}; echo '{{}}'"),
            "it printed more lines than the 16 designs sent; line 17: `{}`",
        ),
        (
            "echo garbage".into(),
            "result line 1 of 16: not a JSON object (expected value at line 1 column 1): `garbage`",
        ),
        (
            "cat".into(),
            "result line 1 of 16: not an evaluation: invalid type",
        ),
        (
            format!("{e} | sed s/mean_power/mean_powder/"),
            "result line 1 of 16: not an evaluation: missing field `mean_power`",
        ),
        (
            format!("{e} | tac"),
            "result line 1 of 16: `line` 16 follows line 0: the answers are out of order",
        ),
        (
            format!("{e} | sed s/line/lane/ | tac"),
            "result line 1 of 16: it answers another design: `horizontal_mass` is",
        ),
        (
            format!("sed s/main_mass/main_mess/ | {e}"),
            "result line 1 of 16: it could not read the design sent: line 1: unknown key `main_mess`",
        ),
        (
            "kill -9 $$".into(),
            "it was killed by signal 9 after 0 of 16 result lines",
        ),
        (
            "head -c 70000 /dev/zero".into(),
            "result line 1 of 16 is longer than 65536 bytes",
        ),
    ];
    for (command, message) in cases {
        let failed = optimize(&out, &[], Some(&command));
        let text = failed.stderr_text();
        assert_eq!(failed.status.code(), Some(1), "{command}: {text}");
        // The message names the command (cut if long) and then the problem.
        let named = format!("--evaluator `{}", &command[..command.len().min(40)]);
        assert!(text.contains(&named), "{command}: {text}");
        assert!(text.contains(&format!("`: {message}")), "{command}: {text}");
        assert!(
            text.contains("the initial population: nothing written"),
            "{text}"
        );
        assert!(failed.stdout.is_empty(), "{command}");
        for (f, bytes) in RESULTS.iter().zip(&before) {
            assert!(
                std::fs::read(out.join(f)).unwrap() == *bytes,
                "{command} changed {f}"
            );
        }
    }
}

/// Fails on its third call, generation 2 (the first is the initial population), quietly
/// otherwise: an evaluator that goes down in the middle of a run.
fn flaky_evaluator(dir: &Path) -> String {
    let calls = dir.join("calls");
    let script = dir.join("flaky.sh");
    let text = format!(
        "n=$(cat {calls} 2>/dev/null || echo 0); n=$((n + 1)); echo $n > {calls}\n\
         if [ $n -eq 3 ]; then echo 'flaky: down' >&2; exit 3; fi\n\
         exec {BIN} evaluate\n",
        calls = calls.display()
    );
    std::fs::write(&script, text).unwrap();
    format!("sh {}", script.display())
}

#[test]
fn an_evaluator_failing_in_generation_2_leaves_a_checkpoint_and_resume_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    ok(optimize(&whole, &[], None));
    let out = dir.path().join("out");
    let flaky = flaky_evaluator(dir.path());
    let failed = optimize(&out, &[], Some(&flaky));
    let text = failed.stderr_text();
    assert_eq!(failed.status.code(), Some(1), "{text}");
    assert!(
        text.contains("flaky: down"),
        "the command's stderr is shown: {text}"
    );
    let message = format!("error: generation 2: evaluation failed: --evaluator `{flaky}`: it exited with status 3 after 0 of 16 result lines");
    assert!(text.contains(&message), "{text}");
    assert!(
        text.contains("stopped at generation 1; checkpoint written to"),
        "{text}"
    );
    // The outputs so far: the initial population and generation 1 (no regular checkpoint yet).
    let history = std::fs::read_to_string(out.join("history.csv")).unwrap();
    let generations: Vec<&str> = history
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(generations, ["0", "1"]);
    let checkpoint: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("checkpoint.json")).unwrap()).unwrap();
    assert_eq!(checkpoint["history"].as_array().map(Vec::len), Some(2));
    // Resumed in process, or with the evaluator back up: the uninterrupted run's files.
    let copy = dir.path().join("copy");
    std::fs::create_dir(&copy).unwrap();
    std::fs::copy(out.join("checkpoint.json"), copy.join("checkpoint.json")).unwrap();
    let resume = |dir: &Path, evaluator: Option<&str>| {
        let mut run = stickslip().args(["optimize", "--resume", "--out"]).arg(dir);
        if let Some(e) = evaluator {
            run = run.args(["--evaluator", e]);
        }
        ok(run.output())
    };
    resume(&out, None);
    assert_same_results(&whole, &out);
    resume(&copy, Some(&flaky));
    assert_same_results(&whole, &copy);
}

#[test]
fn a_time_limit_or_retries_out_of_range_or_without_an_evaluator_are_refused_writing_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let evaluate = evaluate_command();
    let cases: [(&[&str], &str); 7] = [
        (
            &["--evaluator-timeout", "0"],
            "--evaluator-timeout 0: must be more than 0 s",
        ),
        (
            &["--evaluator-timeout=-1s"],
            "--evaluator-timeout -1: must be more than 0 s",
        ),
        (
            &["--evaluator-timeout", "2e9s"],
            "at most 31536000 s (a year)",
        ),
        (
            &["--evaluator-timeout", "5parsecs"],
            "`parsecs` is not a unit of time",
        ),
        (&["--evaluator-retries", "101"], "101 is not in 0..=100"),
        (&["--evaluator-retries", "1.5"], "'--evaluator-retries <N>'"),
        (
            &["--evaluator", "", "--evaluator-retries", "1"],
            "--evaluator: the command is empty",
        ),
    ];
    for (extra, says) in cases {
        let mut run = stickslip().args(SMALL).arg("--out").arg(&out);
        if !extra.contains(&"--evaluator") {
            run = run.args(["--evaluator", &evaluate]);
        }
        let refused = run.args(extra).output();
        refused.assert_exit(2).assert_stderr_contains(says);
        assert!(!out.exists(), "{extra:?} wrote {}", out.display());
    }
    for option in [["--evaluator-timeout", "5s"], ["--evaluator-retries", "2"]] {
        let refused = stickslip()
            .args(SMALL)
            .args(option)
            .arg("--out")
            .arg(&out)
            .output();
        refused
            .assert_exit(2)
            .assert_stderr_contains("--evaluator <CMD>");
        assert!(!out.exists());
    }
}
