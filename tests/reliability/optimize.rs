//! Reliability reproducers: optimize. Resume refuses what contradicts or damages the checkpoint
//! (exit 2, naming the file and what is wrong), a run folder holds one run's results, Ctrl-C
//! during the initial population is reported, write errors name their file, and the command
//! line keeps the presets' bounds.

use super::support::stickslip;
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};
use stickslip_test_support::run::Output;

/// `stickslip optimize --out DIR ARGS`.
fn optimize(dir: &Path, args: &[&str]) -> Output {
    let mut all = vec!["optimize", "--out", dir.to_str().unwrap()];
    all.extend_from_slice(args);
    stickslip().args(&all).output()
}

/// A short microrobot run, as the reproducer made it (two generations unless told).
const SMALL: [&str; 4] = ["--population", "16", "--seed", "3"];

fn small_run(dir: &Path, extra: &[&str]) {
    let mut args = SMALL.to_vec();
    args.extend_from_slice(extra);
    if !extra.contains(&"--generations") {
        args.extend_from_slice(&["--generations", "2"]);
    }
    let out = optimize(dir, &args);
    out.assert_exit(0);
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn checkpoint(dir: &Path) -> Value {
    serde_json::from_str(&read(&dir.join("checkpoint.json"))).unwrap()
}

fn write_checkpoint(dir: &Path, cp: &Value) {
    std::fs::write(dir.join("checkpoint.json"), cp.to_string()).unwrap();
}

/// Asserts a refused resume: exit 2, every `needle` in the message, the folder untouched.
fn assert_refused(dir: &Path, args: &[&str], needles: &[&str]) {
    let before = files_of(dir);
    let mut all = vec!["--resume"];
    all.extend_from_slice(args);
    let out = optimize(dir, &all);
    let err = out.stderr_text();
    assert_eq!(out.code(), Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(files_of(dir), before, "a refused resume wrote something");
}

/// Names and contents of the files of a folder, sorted, but for its lock file, which names the
/// last run that held the folder (a refused run too).
fn files_of(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file() && !p.ends_with(super::support::LOCK_FILE))
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect();
    files.sort();
    files
}

#[test]
fn resume_under_another_formulation_is_refused_both_ways() {
    for (made, asked) in [("constrained", "paper"), ("paper", "constrained")] {
        let dir = tempfile::tempdir().unwrap();
        small_run(dir.path(), &["--formulation", made]);
        let message = format!("formulation {made}, not {asked}");
        let args = ["--formulation", asked, "--generations", "3"];
        assert_refused(dir.path(), &args, &[&message]);
    }
}

#[test]
fn resume_lists_every_contradicting_option_and_preset_key() {
    let dir = tempfile::tempdir().unwrap();
    small_run(dir.path(), &[]);
    let args = [
        "--seed",
        "5",
        "--population",
        "20",
        "--mutation-rate",
        "0.5",
        "--set",
        "friction_coefficient=0.1",
        "--problem",
        "zdt1",
    ];
    let needles = [
        "the checkpoint was made with",
        "seed 3, not 5",
        "population 16, not 20",
        "mutation_rate 0.02, not 0.5",
        "friction_coefficient 0.5, not 0.1",
        "problem microrobot, not zdt1",
    ];
    assert_refused(dir.path(), &args, &needles);
}

#[test]
fn resume_with_agreeing_or_absent_options_matches_a_straight_run() {
    let (straight, resumed) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let set = ["--set", "friction_coefficient=0.4"];
    small_run(
        straight.path(),
        &[&set[..], &["--generations", "4"]].concat(),
    );
    small_run(resumed.path(), &set);
    // Some options repeated (they agree), the rest absent: both continue the saved run.
    let again = [&SMALL[..], &set, &["--generations", "3", "--resume"]].concat();
    optimize(resumed.path(), &again).assert_exit(0);
    let out = optimize(resumed.path(), &["--resume", "--generations", "4"]);
    out.assert_exit(0);
    for f in [
        "front.csv",
        "history.csv",
        "checkpoint.json",
        "selected.toml",
    ] {
        let (a, b) = (straight.path().join(f), resumed.path().join(f));
        assert_eq!(a.exists(), b.exists(), "{f}");
        if a.exists() && f != "checkpoint.json" {
            assert_eq!(read(&a), read(&b), "{f}");
        }
    }
    let (a, b) = (checkpoint(straight.path()), checkpoint(resumed.path()));
    assert_eq!(a["engine"], b["engine"]);
    assert_eq!(a["run"], b["run"]);
}

/// Runs a small run, edits its checkpoint, and expects the resume refused naming the file.
fn assert_edit_refused(edit: impl Fn(&mut Value), needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    small_run(dir.path(), &[]);
    let mut cp = checkpoint(dir.path());
    edit(&mut cp);
    write_checkpoint(dir.path(), &cp);
    let file = dir.path().join("checkpoint.json");
    let file = file.to_string_lossy();
    assert_refused(dir.path(), &["--generations", "4"], &[&file, needle]);
}

#[test]
fn a_gene_outside_its_bounds_is_refused_before_any_evaluation() {
    assert_edit_refused(
        |cp| cp["engine"]["population"][0]["x"][0] = 1.0.into(),
        "x[0]",
    );
    assert_edit_refused(
        |cp| cp["engine"]["population"][3]["x"][2] = (-5e3).into(),
        "x[2]",
    );
}

#[test]
fn impossible_settings_and_progress_are_refused() {
    assert_edit_refused(
        |cp| {
            cp["engine"]["settings"]["population"] = 0.into();
            cp["engine"]["population"] = Value::Array(Vec::new());
        },
        "population: must lie in [4, 1e6], got 0",
    );
    assert_edit_refused(
        |cp| cp["engine"]["settings"]["mutation_rate"] = 5.0.into(),
        "mutation_rate: must lie in [0, 1], got 5",
    );
    assert_edit_refused(
        |cp| cp["engine"]["generation"] = 1000.into(),
        "generation 1000",
    );
    assert_edit_refused(
        |cp| {
            let pop = cp["engine"]["population"].as_array_mut().unwrap();
            pop.pop();
        },
        "15 members",
    );
}

#[test]
fn outcomes_that_do_not_fit_the_problem_are_refused() {
    // The record's study has three objectives; the population two: the sorting panic.
    assert_edit_refused(
        |cp| {
            let study = &mut cp["run"]["study"];
            study["objectives"] = serde_json::json!([
                "max mean_velocity",
                "min mean_power",
                "min separation_penalty"
            ]);
            study["allow_separation"] = true.into();
            cp["run"]["formulation"] = "paper".into();
        },
        "objectives",
    );
    assert_edit_refused(
        |cp| cp["run"]["formulation"] = "paper".into(),
        "does not match its study",
    );
    assert_edit_refused(
        |cp| cp["engine"]["population"][1]["outcome"]["objectives"][0] = "inf".into(),
        "objectives",
    );
    assert_edit_refused(|cp| cp["run"]["problem"] = "zdt7".into(), "zdt7");
    assert_edit_refused(
        |cp| cp["run"]["base"]["robot"]["main_mass"] = (-1.0).into(),
        "main_mass",
    );
}

#[test]
fn an_old_checkpoint_is_refused_with_the_reason() {
    assert_edit_refused(
        |cp| {
            let obj = cp.as_object_mut().unwrap();
            obj.remove("format");
            obj.remove("run");
        },
        "predates the field `format`",
    );
    assert_edit_refused(|cp| cp["format"] = 1.into(), "format 1");
    assert_edit_refused(
        |cp| {
            cp.as_object_mut().unwrap().remove("run");
        },
        "missing field `run`",
    );
}

#[test]
fn a_new_run_leaves_no_result_of_the_previous_one() {
    let dir = tempfile::tempdir().unwrap();
    small_run(dir.path(), &[]);
    assert!(dir.path().join("selected.toml").exists());
    // No design keeps a normal force of 100 N: nothing is acceptable, nothing is selected.
    small_run(dir.path(), &["--set", "normal_force_margin=100"]);
    let summary: Value = serde_json::from_str(&read(&dir.path().join("summary.json"))).unwrap();
    assert_eq!(summary["acceptable"], 0);
    assert!(summary.get("selected").is_none());
    assert!(!dir.path().join("selected.toml").exists());
    let cp = checkpoint(dir.path());
    assert_eq!(cp["run"]["base"]["optimizer"]["normal_force_margin"], 100.0);
}

#[test]
fn ctrl_c_during_the_initial_population_is_reported_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    small_run(dir.path(), &[]);
    let before = files_of(dir.path());
    // Driven by hand: interrupted once its first line on stderr shows the handler is set.
    let mut child = stickslip()
        .args(["optimize", "--population", "200000", "--out"])
        .arg(dir.path())
        .command()
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The line comes after the handler is set and before the evaluation starts.
    let mut err = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    std::io::BufRead::read_line(&mut err, &mut line).unwrap();
    assert!(line.contains("initial population"), "{line}");
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{rest}");
    assert!(
        rest.contains("interrupted during the initial population: nothing written"),
        "{rest}"
    );
    assert_eq!(
        files_of(dir.path()),
        before,
        "the previous run's files changed"
    );
}

/// No temporary of an atomic write is left in the folder.
fn assert_no_temporaries(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp"), "temporary {name} left behind");
    }
}

#[test]
fn a_result_that_cannot_be_replaced_is_named() {
    for name in [
        "front.csv",
        "history.csv",
        "summary.json",
        "selected.toml",
        "checkpoint.json",
    ] {
        let dir = tempfile::tempdir().unwrap();
        // A non-empty folder in the file's place can be neither removed nor renamed over.
        std::fs::create_dir_all(dir.path().join(name).join("x")).unwrap();
        let out = optimize(dir.path(), &[&SMALL[..], &["--generations", "1"]].concat());
        assert_write_error_names(&out, dir.path(), name);
    }
}

/// A failed write: exit 1, the file's path in the message, no temporary left.
fn assert_write_error_names(out: &Output, dir: &Path, name: &str) {
    let path = dir.join(name);
    assert_eq!(out.code(), Some(1), "{name}: {}", out.stderr_text());
    out.assert_stderr_contains(&path.to_string_lossy());
    assert_no_temporaries(dir);
}

#[test]
fn a_write_error_on_resume_names_the_file() {
    for name in ["front.csv", "history.csv", "summary.json", "selected.toml"] {
        let dir = tempfile::tempdir().unwrap();
        small_run(dir.path(), &[]);
        std::fs::remove_file(dir.path().join(name)).unwrap();
        std::fs::create_dir_all(dir.path().join(name).join("x")).unwrap();
        let out = optimize(dir.path(), &["--resume", "--generations", "3"]);
        assert_write_error_names(&out, dir.path(), name);
    }
}

#[test]
fn population_and_generations_keep_the_preset_bounds() {
    let range = |key: &str| stickslip::model::spec(key).unwrap().range_text();
    let max = |key: &str| format!("{}", stickslip::model::spec(key).unwrap().max + 1.0);
    for (option, key) in [
        ("--population", "population"),
        ("--generations", "generations"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out_dir = dir.path().join("out");
        let out = optimize(&out_dir, &[option, &max(key)]);
        assert_eq!(out.code(), Some(2), "{option}: {}", out.stderr_text());
        assert!(
            out.stderr_text().contains(&range(key)),
            "{}",
            out.stderr_text()
        );
        assert!(!out_dir.exists(), "bad input wrote {}", out_dir.display());
    }
}

#[test]
fn an_odd_population_is_rounded_up_and_said_so() {
    let dir = tempfile::tempdir().unwrap();
    let out = optimize(dir.path(), &["--population", "5", "--generations", "1"]);
    out.assert_exit(0);
    out.assert_stderr_contains("population 5 rounded up to 6: NSGA-II mates in pairs");
    let summary: Value = serde_json::from_str(&read(&dir.path().join("summary.json"))).unwrap();
    assert_eq!(summary["population"], 6);
    // Resuming with the odd number asks for the same run.
    let out = optimize(
        dir.path(),
        &["--population", "5", "--generations", "2", "--resume"],
    );
    out.assert_exit(0);
}

/// The text summary's selected line shows the study's own variables in their display units:
/// a study of frequency and amplitude printed `mh NaN g, mv NaN g, … phi NaNpi` before.
#[test]
fn the_text_summary_shows_the_studys_variables_never_nan() {
    let dir = tempfile::tempdir().unwrap();
    let study = [
        "--vary",
        "frequency=5kHz..20kHz",
        "--vary",
        "amplitude=20..160",
        "--objective",
        "max:mean_velocity",
        "--objective",
        "min:input_power",
    ];
    let mut args = SMALL.to_vec();
    args.extend_from_slice(&study);
    args.extend_from_slice(&["--generations", "2"]);
    let out = optimize(dir.path(), &args);
    out.assert_exit(0);
    let text = out.stdout_text();
    let selected = text
        .lines()
        .find(|l| l.starts_with("selected "))
        .unwrap_or_else(|| panic!("no selected line in\n{text}"));
    let summary: Value = serde_json::from_str(&read(&dir.path().join("summary.json"))).unwrap();
    let sel = &summary["selected"];
    let (f, v) = (
        sel["frequency"].as_f64().unwrap(),
        sel["amplitude"].as_f64().unwrap(),
    );
    let expected = format!("f {:.4} kHz, V {v:.4} V (selected.toml)", f / 1e3);
    assert!(selected.ends_with(&expected), "{selected} / {expected}");
    assert!(!text.contains("NaN"), "{text}");

    let dir = tempfile::tempdir().unwrap();
    small_run(dir.path(), &[]);
    let out = optimize(dir.path(), &["--resume", "--generations", "2"]);
    let text = out.stdout_text();
    let summary: Value = serde_json::from_str(&read(&dir.path().join("summary.json"))).unwrap();
    let sel = &summary["selected"];
    let g = |k: &str| sel[k].as_f64().unwrap();
    let expected = format!(
        "selected            mh {:.4} g, mv {:.4} g, f {:.4} kHz, phi {:.4} pi rad (selected.toml)",
        g("horizontal_mass") * 1e3,
        g("vertical_mass") * 1e3,
        g("frequency") / 1e3,
        g("phase") / std::f64::consts::PI
    );
    assert!(text.contains(&expected), "{text}\n{expected}");
}
