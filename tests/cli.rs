//! The command line as a user meets it: outputs, exit codes and error messages.

use std::io::Write;
use std::process::{Command, Output, Stdio};

fn stickslip(args: &[&str], stdin: Option<&str>) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_stickslip"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("binary starts");
    if let Some(text) = stdin {
        child
            .stdin
            .take()
            .unwrap()
            .write_all(text.as_bytes())
            .unwrap();
    } else {
        drop(child.stdin.take());
    }
    child.wait_with_output().unwrap()
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn json(line: &str) -> serde_json::Value {
    serde_json::from_str(line).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"))
}

#[test]
fn simulate_json_reports_the_table4_design() {
    let out = stickslip(&["simulate", "--json"], None);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v = json(text(&out.stdout).trim());
    let speed = v["mean_velocity"].as_f64().unwrap();
    assert!((speed - 0.0776e-3).abs() < 0.01 * 0.0776e-3, "{speed}");
    assert!((v["mean_power"].as_f64().unwrap() - 0.0731e-3).abs() < 0.01 * 0.0731e-3);
    assert!((v["min_normal_force"].as_f64().unwrap() - 0.2956).abs() < 0.01 * 0.2956);
    assert_eq!(v["separated"], serde_json::Value::Bool(false));
}

#[test]
fn simulate_text_names_units() {
    let out = stickslip(
        &[
            "simulate",
            "--set",
            "frequency=7000",
            "--set",
            "phase=0.5pi",
        ],
        None,
    );
    assert!(out.status.success());
    let s = text(&out.stdout);
    for needle in [
        "mm/s",
        "mW",
        "least normal force",
        "sticking",
        "energy balance",
        "f 7000 Hz",
        "phi 0.5000pi",
    ] {
        assert!(s.contains(needle), "missing {needle:?} in\n{s}");
    }
}

#[test]
fn bad_preset_names_file_line_key_and_range_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let preset = dir.path().join("bad.toml");
    std::fs::write(&preset, "[robot]\nmain_mass = 0.05\nvertical_mass = 0\n").unwrap();
    let trace = dir.path().join("trace.csv");
    let out = stickslip(
        &[
            "simulate",
            "--preset",
            preset.to_str().unwrap(),
            "--trace",
            trace.to_str().unwrap(),
        ],
        None,
    );
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("bad.toml:3:")
            && err.contains("vertical_mass")
            && err.contains("[0.0005, 0.05] kg"),
        "{err}"
    );
    assert!(!trace.exists(), "nothing may be written on bad input");
    assert!(out.stdout.is_empty());
}

#[test]
fn unknown_preset_key_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let preset = dir.path().join("typo.toml");
    std::fs::write(&preset, "[drive]\namplitude = 100\nfrequncy = 7000\n").unwrap();
    let out = stickslip(&["simulate", "--preset", preset.to_str().unwrap()], None);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("typo.toml:3:") && err.contains("unknown key `frequncy`"),
        "{err}"
    );
}

#[test]
fn bad_set_value_is_an_error() {
    let out = stickslip(&["simulate", "--set", "friction_coefficient=-0.1"], None);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("friction_coefficient") && err.contains("[0, 1.5]"),
        "{err}"
    );
    let out = stickslip(&["simulate", "--set", "frequency=fast"], None);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("not a number"));
}

#[test]
fn shipped_presets_are_the_named_designs() {
    use stickslip::model::{preset, Design, Named};
    for (file, which) in [
        ("table1-initial.toml", Named::Table1),
        ("table4-optimized.toml", Named::Table4),
        ("prototype.toml", Named::Prototype),
    ] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("presets")
            .join(file);
        assert_eq!(preset::load(&path).unwrap(), Design::named(which), "{file}");
        let out = stickslip(&["simulate", "--preset", path.to_str().unwrap()], None);
        assert!(out.status.success(), "{file}: {}", text(&out.stderr));
    }
}

#[test]
fn trace_writes_the_time_response() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("t.csv");
    let out = stickslip(
        &[
            "simulate",
            "--trace",
            trace.to_str().unwrap(),
            "--trace-rate",
            "1e5",
            "--trace-duration",
            "1e-3",
        ],
        None,
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = std::fs::read_to_string(&trace).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t_s,x_m,u_m,v_m,x_dot_m_per_s,u_dot_m_per_s,normal_force_n,main_contact,aux_contact"
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 101);
    assert!(rows[0].starts_with("0e0,0e0,0e0,"), "{}", rows[0]);
    let last: Vec<&str> = rows[100].split(',').collect();
    assert!((last[0].parse::<f64>().unwrap() - 1e-3).abs() < 1e-12);
    assert!(["stuck", "forward", "backward", "lifted"].contains(&last[7]));

    let bad = stickslip(
        &[
            "simulate",
            "--trace",
            trace.to_str().unwrap(),
            "--trace-rate",
            "0",
        ],
        None,
    );
    assert_eq!(bad.status.code(), Some(2));
    assert!(text(&bad.stderr).contains("--trace-rate"));
}

#[test]
fn evaluate_keeps_order_and_reports_bad_lines() {
    let input = "{\"frequency\": 7000}\nnot json\n{\"frequncy\": 1}\n\n{\"main_mass\": -1}\n{\"frequency\": 9306, \"phase\": 1.0995574287564276}\n";
    let out = stickslip(&["evaluate"], Some(input));
    assert_eq!(
        out.status.code(),
        Some(1),
        "a failed line makes the exit non-zero"
    );
    let lines: Vec<serde_json::Value> = text(&out.stdout).lines().map(json).collect();
    assert_eq!(lines.len(), 5, "one output per non-blank input line");
    let numbers: Vec<u64> = lines.iter().map(|l| l["line"].as_u64().unwrap()).collect();
    assert_eq!(numbers, [1, 2, 3, 5, 6]);
    assert_eq!(lines[0]["frequency"], 7000);
    assert!(lines[0]["mean_velocity"].as_f64().unwrap() > 0.0);
    assert!(lines[1]["error"]
        .as_str()
        .unwrap()
        .starts_with("line 2: not JSON"));
    assert!(lines[2]["error"]
        .as_str()
        .unwrap()
        .contains("unknown key `frequncy`"));
    let e = lines[3]["error"].as_str().unwrap();
    assert!(
        e.contains("line 5") && e.contains("main_mass") && e.contains("[0.01, 0.2] kg"),
        "{e}"
    );
    let v = lines[4]["mean_velocity"].as_f64().unwrap();
    assert!((v - 0.0776e-3).abs() < 0.01 * 0.0776e-3);
    assert!(text(&out.stderr).contains("3 of 5 lines failed"));
}

#[test]
fn evaluate_is_identical_on_one_and_two_threads() {
    let input: String = (0..16)
        .map(|i| {
            format!(
                "{{\"frequency\": {}, \"phase\": {}}}\n",
                5000 + 700 * i,
                0.2 * i as f64
            )
        })
        .collect();
    let run = |threads: &str| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_stickslip"))
            .arg("evaluate")
            .env("RAYON_NUM_THREADS", threads)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        child
            .stdin
            .take()
            .unwrap()
            .write_all(input.as_bytes())
            .unwrap();
        child.wait_with_output().unwrap().stdout
    };
    assert_eq!(run("1"), run("2"));
}

#[test]
fn optimize_writes_results_and_resumes_to_the_same_answer() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let go = |out: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "optimize",
            "--problem",
            "zdt1",
            "--population",
            "20",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        stickslip(&args, None)
    };
    let straight = go(&a, &["--generations", "8"]);
    assert!(straight.status.success(), "{}", text(&straight.stderr));
    for f in [
        "front.csv",
        "history.csv",
        "summary.json",
        "checkpoint.json",
    ] {
        assert!(a.join(f).exists(), "{f}");
    }
    assert!(go(&b, &["--generations", "4"]).status.success());
    let resumed = go(&b, &["--generations", "8", "--resume"]);
    assert!(resumed.status.success(), "{}", text(&resumed.stderr));
    let front = |d: &std::path::Path| std::fs::read_to_string(d.join("front.csv")).unwrap();
    assert_eq!(front(&a), front(&b));
    let history = std::fs::read_to_string(b.join("history.csv")).unwrap();
    assert_eq!(
        history.lines().count(),
        1 + 9,
        "header and generations 0..=8"
    );
    let summary = json(&std::fs::read_to_string(a.join("summary.json")).unwrap());
    assert_eq!(summary["generations"], 8);
    assert!(summary["igd"].as_f64().unwrap() > 0.0);
}

#[test]
fn optimize_microrobot_writes_a_selected_preset_that_simulates() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("robot");
    let run = stickslip(
        &[
            "optimize",
            "--population",
            "16",
            "--generations",
            "2",
            "--out",
            out.to_str().unwrap(),
        ],
        None,
    );
    assert!(run.status.success(), "{}", text(&run.stderr));
    let header = std::fs::read_to_string(out.join("front.csv")).unwrap();
    let header = header.lines().next().unwrap();
    for col in [
        "horizontal_mass",
        "vertical_mass",
        "frequency",
        "phase",
        "mean_velocity",
        "mean_power",
        "min_normal_force",
        "feasible",
        "rank",
        "ratio",
    ] {
        assert!(
            header.split(',').any(|c| c == col),
            "{col} missing in {header}"
        );
    }
    let selected = out.join("selected.toml");
    let sim = stickslip(
        &["simulate", "--json", "--preset", selected.to_str().unwrap()],
        None,
    );
    assert!(sim.status.success(), "{}", text(&sim.stderr));
    let summary = json(&std::fs::read_to_string(out.join("summary.json")).unwrap());
    let v = json(text(&sim.stdout).trim())["mean_velocity"]
        .as_f64()
        .unwrap();
    let chosen = summary["selected"]["mean_velocity"].as_f64().unwrap();
    assert!((v - chosen).abs() < 1e-9 * chosen.abs(), "{v} vs {chosen}");
}

#[test]
fn optimize_rejects_bad_options() {
    let out = stickslip(&["optimize", "--problem", "zdt9"], None);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("allowed microrobot, zdt1"));
    let dir = tempfile::tempdir().unwrap();
    let out = stickslip(
        &[
            "optimize",
            "--resume",
            "--out",
            dir.path().to_str().unwrap(),
        ],
        None,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("--resume: cannot read"));
}
