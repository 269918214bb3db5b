//! Studies of the user's own: `--vary`, `--objective`, `--constraint`, `--select` and the
//! preset's `[study]`. The default and paper studies reproduce the runs made before studies
//! existed, bit for bit; every feasible member meets its study when simulated again; bad studies
//! are refused with exit 2 and nothing written.

use crate::support::stickslip;
use std::collections::HashMap;
use std::path::Path;
use stickslip_test_support::run::Output;

fn optimize(dir: &Path, args: &[&str]) -> Output {
    let mut all = vec!["optimize", "--out", dir.to_str().unwrap()];
    all.extend_from_slice(args);
    stickslip().args(&all).output()
}

fn ok(out: &Output) {
    out.assert_success();
}

/// A CSV as rows of column → cell.
fn table(text: &str) -> Vec<HashMap<String, String>> {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            header
                .iter()
                .cloned()
                .zip(rec.iter().map(String::from))
                .collect()
        })
        .collect()
}

fn front(dir: &Path) -> Vec<HashMap<String, String>> {
    table(&std::fs::read_to_string(dir.join("front.csv")).unwrap())
}

fn number(cell: &str) -> f64 {
    cell.parse()
        .unwrap_or_else(|_| panic!("not a number: `{cell}`"))
}

/// The run before studies existed, made by that version with the same options, against this
/// version's: every shared column equal, the objective columns under their new names.
#[test]
fn the_default_and_paper_studies_reproduce_the_runs_before_studies() {
    for formulation in ["constrained", "paper"] {
        let dir = tempfile::tempdir().unwrap();
        let args = ["--population", "24", "--generations", "6", "--seed", "7"];
        let mut all = args.to_vec();
        all.extend(["--formulation", formulation]);
        ok(&optimize(dir.path(), &all));
        let pinned = format!("tests/data/pinned-front-{formulation}.csv");
        let before = table(&std::fs::read_to_string(pinned).unwrap());
        let now = front(dir.path());
        assert_eq!(before.len(), now.len());
        let renamed = [
            ("friction_power", "min_mean_power"),
            ("separation_penalty", "min_separation_penalty"),
        ];
        for (old, new) in before.iter().zip(&now) {
            for (column, cell) in old {
                let column = renamed
                    .iter()
                    .find(|(o, _)| o == column)
                    .map_or(column.as_str(), |(_, n)| n);
                assert_eq!(Some(cell), new.get(column), "{formulation}: {column}");
            }
        }
    }
}

/// Designs of front rows as `evaluate` JSON lines, on `--set` keys `base`.
fn evaluate_rows(
    rows: &[&HashMap<String, String>],
    keys: &[&str],
    set: &[&str],
) -> Vec<serde_json::Value> {
    let lines: Vec<String> = rows
        .iter()
        .map(|row| {
            let pairs: serde_json::Map<String, serde_json::Value> = keys
                .iter()
                .map(|k| (k.to_string(), number(&row[*k]).into()))
                .collect();
            serde_json::Value::Object(pairs).to_string()
        })
        .collect();
    let mut args = vec!["evaluate"];
    for s in set {
        args.extend(["--set", s]);
    }
    let out = stickslip()
        .args(&args)
        .stdin(lines.join("\n") + "\n")
        .output();
    ok(&out);
    out.assert_stdin_written();
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn the_readme_task_finds_feasible_members_faster_than_table4_that_meet_the_study() {
    let dir = tempfile::tempdir().unwrap();
    ok(&optimize(
        dir.path(),
        &[
            "--population",
            "40",
            "--generations",
            "12",
            "--seed",
            "1",
            "--constraint",
            "min_normal_force>=0.1N",
            "--constraint",
            "mean_power<=88uW",
            "--select",
            "max:mean_velocity",
        ],
    ));
    let table4_velocity = stickslip::evaluate(&stickslip::Design::table4())
        .unwrap()
        .mean_velocity;
    let rows = front(dir.path());
    let feasible: Vec<&HashMap<String, String>> =
        rows.iter().filter(|r| r["feasible"] == "true").collect();
    assert!(!feasible.is_empty());
    let keys = ["horizontal_mass", "vertical_mass", "frequency", "phase"];
    let again = evaluate_rows(&feasible, &keys, &[]);
    for (row, e) in feasible.iter().zip(&again) {
        let v = e["mean_velocity"].as_f64().unwrap();
        assert_eq!(
            v,
            number(&row["mean_velocity"]),
            "evaluate agrees with front.csv"
        );
        assert!(e["min_normal_force"].as_f64().unwrap() >= 0.1, "{e}");
        assert!(e["mean_power"].as_f64().unwrap() <= 88e-6, "{e}");
        assert_eq!(
            e["main_mass"],
            serde_json::Value::Null,
            "only the variables were sent"
        );
    }
    // Selected by v̄: row 1 is the fastest feasible member, and it beats Table 4.
    let fastest = feasible
        .iter()
        .map(|r| number(&r["mean_velocity"]))
        .fold(0.0, f64::max);
    assert_eq!(number(&rows[0]["mean_velocity"]), fastest);
    assert!(
        fastest > table4_velocity,
        "{fastest} vs Table 4 {table4_velocity}"
    );
    let selected = std::fs::read_to_string(dir.path().join("selected.toml")).unwrap();
    assert!(selected.contains("the largest mean_velocity"), "{selected}");
}

#[test]
fn a_study_of_amplitude_and_frequency_against_input_power_writes_its_columns() {
    let dir = tempfile::tempdir().unwrap();
    ok(&optimize(
        dir.path(),
        &[
            "--population",
            "16",
            "--generations",
            "3",
            "--seed",
            "2",
            "--vary",
            "frequency=5kHz..20kHz",
            "--vary",
            "amplitude=20..160",
            "--objective",
            "max:mean_velocity",
            "--objective",
            "min:input_power",
            "--set",
            "damping=200",
        ],
    ));
    let rows = front(dir.path());
    for column in [
        "frequency",
        "amplitude",
        "inverse_velocity",
        "min_input_power",
        "input_power",
    ] {
        assert!(
            rows[0].contains_key(column),
            "{column}: {:?}",
            rows[0].keys()
        );
    }
    assert!(!rows[0].contains_key("horizontal_mass"));
    let feasible: Vec<&HashMap<String, String>> =
        rows.iter().filter(|r| r["feasible"] == "true").collect();
    for row in &feasible {
        let (f, a) = (number(&row["frequency"]), number(&row["amplitude"]));
        assert!(
            (5e3..=2e4).contains(&f) && (20.0..=160.0).contains(&a),
            "{row:?}"
        );
        assert_eq!(number(&row["min_input_power"]), number(&row["input_power"]));
    }
    // Keys the study does not vary keep the preset's (and --set's) values.
    let again = evaluate_rows(&feasible, &["frequency", "amplitude"], &["damping=200"]);
    for (row, e) in feasible.iter().zip(&again) {
        assert_eq!(
            e["input_power"].as_f64().unwrap(),
            number(&row["input_power"])
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["study"]["objectives"][1], "min input_power");
    assert_eq!(summary["provenance"]["formulation"], "custom");
}

#[test]
fn a_preset_study_is_used_and_the_command_line_replaces_its_lists() {
    let dir = tempfile::tempdir().unwrap();
    let preset = dir.path().join("study.toml");
    std::fs::write(
        &preset,
        "[study]\nvariables = { amplitude = [\"20 V\", \"160 V\"] }\n\
         objectives = [\"max mean_velocity\"]\nconstraints = [\"mean_power <= 0.1 mW\"]\n",
    )
    .unwrap();
    let out_dir = dir.path().join("run");
    let p = preset.to_str().unwrap();
    ok(&optimize(
        &out_dir,
        &["--preset", p, "--population", "8", "--generations", "1"],
    ));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["study"]["variables"][0]["key"], "amplitude");
    assert_eq!(summary["study"]["constraints"][0], "mean_power <= 0.0001");
    let args = [
        "--preset",
        p,
        "--population",
        "8",
        "--generations",
        "1",
        "--vary",
        "frequency=5kHz..6kHz",
    ];
    ok(&optimize(&out_dir, &args));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["study"]["variables"][0]["key"], "frequency");
    assert_eq!(summary["study"]["objectives"].as_array().unwrap().len(), 1);
}

#[test]
fn bad_studies_are_refused_with_the_text_and_what_is_allowed() {
    for (args, says) in [
        (
            vec!["--objective", "max:speed"],
            "unknown figure `speed`; figures: mean_velocity",
        ),
        (vec!["--vary", "frequncy=1..2"], "unknown key `frequncy`"),
        (vec!["--vary", "frequency=1kHz..60kHz"], "[1000, 50000] Hz"),
        (vec!["--vary", "frequency=9kHz..8kHz"], "must be below"),
        (vec!["--constraint", "mean_power < 1"], "`FIGURE >= NUMBER`"),
        (vec!["--constraint", "mean_power <= 1kg"], "W, mW"),
        (
            vec![
                "--objective",
                "max:mean_velocity",
                "--objective",
                "min:mean_power",
                "--objective",
                "min:input_power",
                "--objective",
                "max:ratio",
            ],
            "1 to 3 objectives, not 4",
        ),
        (
            vec!["--problem", "zdt1", "--vary", "frequency=5kHz..6kHz"],
            "microrobot only",
        ),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = optimize(&dir.path().join("o"), &args);
        let err = out.stderr_text();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!dir.path().join("o").exists(), "{args:?} wrote something");
    }
}

#[test]
fn a_resume_with_another_study_population_or_base_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let base = ["--population", "8", "--generations", "1", "--seed", "4"];
    let mut first = base.to_vec();
    first.extend(["--constraint", "min_normal_force>=0.05"]);
    ok(&optimize(dir.path(), &first));
    let checkpoint = std::fs::read(dir.path().join("checkpoint.json")).unwrap();
    for (args, says) in [
        (
            vec!["--constraint", "min_normal_force>=0.1"],
            "constraints [min_normal_force >= 0.05], not [min_normal_force >= 0.1]",
        ),
        (
            vec!["--objective", "max:mean_velocity"],
            "objectives [max mean_velocity, min mean_power], not [max mean_velocity]",
        ),
        (
            vec!["--formulation", "paper"],
            "formulation custom, not paper",
        ),
        (vec!["--population", "12"], "population 8, not 12"),
        (vec!["--set", "damping=100"], "damping 150, not 100"),
    ] {
        let mut all = vec!["--resume", "--generations", "2"];
        all.extend(args.iter());
        let out = optimize(dir.path(), &all);
        let err = out.stderr_text();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert_eq!(
            std::fs::read(dir.path().join("checkpoint.json")).unwrap(),
            checkpoint
        );
    }
    // The same study resumes.
    let mut same = vec![
        "--resume",
        "--generations",
        "2",
        "--constraint",
        "min_normal_force>=0.05",
    ];
    same.extend(["--population", "8"]);
    ok(&optimize(dir.path(), &same));
}

/// A change to a checkpoint, and what the refusal must say.
type Edit<'a> = (&'a dyn Fn(&mut serde_json::Value), &'a str);

#[test]
fn a_checkpoint_with_genes_outside_the_bounds_or_a_tiny_population_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    ok(&optimize(
        dir.path(),
        &["--population", "8", "--generations", "1", "--seed", "4"],
    ));
    let path = dir.path().join("checkpoint.json");
    let good: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let edits: [Edit; 2] = [
        (
            &|cp| cp["engine"]["population"][0]["x"][2] = 60000.0.into(),
            "is outside [5000, 20000]",
        ),
        (
            &|cp| {
                let pop = cp["engine"]["population"].as_array_mut().unwrap();
                pop.truncate(2);
                cp["engine"]["settings"]["population"] = 2.into();
            },
            "population",
        ),
    ];
    for (edit, says) in edits {
        let mut cp = good.clone();
        edit(&mut cp);
        std::fs::write(&path, cp.to_string()).unwrap();
        let out = optimize(dir.path(), &["--resume", "--generations", "2"]);
        let err = out.stderr_text();
        assert_eq!(out.status.code(), Some(2), "{says}: {err}");
        assert!(
            err.contains(says) && !err.contains("panicked"),
            "{says}: {err}"
        );
    }
}
