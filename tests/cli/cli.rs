//! The command line as a user meets it: outputs, exit codes and error messages.

use crate::support::stickslip;
use std::process::Stdio;

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn json(line: &str) -> serde_json::Value {
    serde_json::from_str(line).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"))
}

#[test]
fn simulate_json_reports_the_table4_design() {
    let out = stickslip().args(["simulate", "--json"]).output();
    out.assert_success();
    let v = json(out.stdout_text().trim());
    let speed = v["mean_velocity"].as_f64().unwrap();
    assert!((speed - 0.0776e-3).abs() < 0.01 * 0.0776e-3, "{speed}");
    assert!((v["mean_power"].as_f64().unwrap() - 0.0731e-3).abs() < 0.01 * 0.0731e-3);
    assert!((v["min_normal_force"].as_f64().unwrap() - 0.2956).abs() < 0.01 * 0.2956);
    assert_eq!(v["separated"], serde_json::Value::Bool(false));
}

#[test]
fn simulate_text_names_units() {
    let out = stickslip()
        .args([
            "simulate",
            "--set",
            "frequency=7000",
            "--set",
            "phase=0.5pi",
        ])
        .output();
    assert!(out.status.success());
    let s = out.stdout_text();
    for needle in [
        "mm/s",
        "mW",
        "least normal force",
        "sticking",
        "energy balance",
        "f 7 kHz",
        "phi 0.5 pi rad",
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
    let out = stickslip()
        .args([
            "simulate",
            "--preset",
            preset.to_str().unwrap(),
            "--trace",
            trace.to_str().unwrap(),
        ])
        .output();
    out.assert_exit(2);
    let err = out.stderr_text();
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
    let out = stickslip()
        .args(["simulate", "--preset", preset.to_str().unwrap()])
        .output();
    out.assert_exit(2);
    let err = out.stderr_text();
    assert!(
        err.contains("typo.toml:3:") && err.contains("unknown key `frequncy`"),
        "{err}"
    );
}

#[test]
fn bad_set_value_is_an_error() {
    let out = stickslip()
        .args(["simulate", "--set", "friction_coefficient=-0.1"])
        .output();
    out.assert_exit(2);
    let err = out.stderr_text();
    assert!(
        err.contains("friction_coefficient") && err.contains("[0.0001, 1.5]"),
        "{err}"
    );
    let out = stickslip()
        .args(["simulate", "--set", "frequency=fast"])
        .output();
    out.assert_exit(2);
    out.assert_stderr_contains("not a number");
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
        let out = stickslip()
            .args(["simulate", "--preset", path.to_str().unwrap()])
            .output();
        assert!(out.status.success(), "{file}: {}", out.stderr_text());
    }
}

#[test]
fn trace_writes_the_time_response() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("t.csv");
    let out = stickslip()
        .args([
            "simulate",
            "--trace",
            trace.to_str().unwrap(),
            "--trace-rate",
            "1e5",
            "--trace-duration",
            "1e-3",
        ])
        .output();
    out.assert_success();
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

    let bad = stickslip()
        .args([
            "simulate",
            "--trace",
            trace.to_str().unwrap(),
            "--trace-rate",
            "0",
        ])
        .output();
    bad.assert_exit(2);
    bad.assert_stderr_contains("--trace-rate");
}

#[test]
fn evaluate_keeps_order_and_reports_bad_lines() {
    let input = "{\"frequency\": 7000}\nnot json\n{\"frequncy\": 1}\n\n{\"main_mass\": -1}\n{\"frequency\": 9306, \"phase\": 1.0995574287564276}\n";
    let out = stickslip().args(["evaluate"]).stdin(input).output();
    assert_eq!(
        out.status.code(),
        Some(1),
        "a failed line makes the exit non-zero"
    );
    let lines: Vec<serde_json::Value> = out.stdout_text().lines().map(json).collect();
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
    out.assert_stderr_contains("3 of 5 lines failed");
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
        let out = stickslip()
            .arg("evaluate")
            .env("RAYON_NUM_THREADS", threads)
            .stdin(&input)
            .output();
        out.assert_stdin_written();
        out.stdout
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
        stickslip().args(&args).output()
    };
    let straight = go(&a, &["--generations", "8"]);
    straight.assert_success();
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
    resumed.assert_success();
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
    let run = stickslip()
        .args([
            "optimize",
            "--population",
            "16",
            "--generations",
            "2",
            "--out",
            out.to_str().unwrap(),
        ])
        .output();
    run.assert_success();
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
    let sim = stickslip()
        .args(["simulate", "--json", "--preset", selected.to_str().unwrap()])
        .output();
    sim.assert_success();
    let summary = json(&std::fs::read_to_string(out.join("summary.json")).unwrap());
    let v = json(sim.stdout_text().trim())["mean_velocity"]
        .as_f64()
        .unwrap();
    let chosen = summary["selected"]["mean_velocity"].as_f64().unwrap();
    assert!((v - chosen).abs() < 1e-9 * chosen.abs(), "{v} vs {chosen}");
}

#[test]
fn optimize_rejects_bad_options() {
    let out = stickslip().args(["optimize", "--problem", "zdt9"]).output();
    out.assert_exit(2);
    out.assert_stderr_contains("allowed microrobot, zdt1");
    let dir = tempfile::tempdir().unwrap();
    let out = stickslip()
        .args([
            "optimize",
            "--resume",
            "--out",
            dir.path().to_str().unwrap(),
        ])
        .output();
    out.assert_exit(2);
    out.assert_stderr_contains("--resume: cannot read");
}

#[test]
fn out_dash_is_refused_where_out_is_a_folder() {
    let dir = tempfile::tempdir().unwrap();
    for command in [
        &["sweep", "phase"][..],
        &["optimize"],
        &["fit", "--data", "d.csv", "--free", "damping"],
    ] {
        let args = [command, &["--out", "-"]].concat();
        let out = stickslip().dir(dir.path()).args(&args).stdin(b"").output();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(
            out.stderr_text().contains("--out takes a folder"),
            "{args:?}"
        );
        assert!(!dir.path().join("-").exists(), "{args:?} made a folder `-`");
    }
}

/// The JSON figures of `simulate --json` with these extra options.
fn simulate_json(args: &[&str], stdin: Option<&str>) -> serde_json::Value {
    let mut run = stickslip().args(args);
    if let Some(text) = stdin {
        run = run.stdin(text);
    }
    let out = run.output();
    assert!(out.status.success(), "{args:?}: {}", out.stderr_text());
    json(out.stdout_text().trim())
}

#[test]
fn design_options_before_the_subcommand_are_the_subcommand_s() {
    let after = simulate_json(
        &[
            "simulate",
            "--json",
            "--set",
            "frequency=7000",
            "--set",
            "phase=0.5pi",
        ],
        None,
    );
    assert_eq!(after["design"]["frequency"].as_f64(), Some(7000.0));
    let before = simulate_json(
        &[
            "--set",
            "frequency=7000",
            "simulate",
            "--json",
            "--set",
            "phase=0.5pi",
        ],
        None,
    );
    assert_eq!(
        before, after,
        "every --set applies, before or after the name"
    );
    let both_before = simulate_json(
        &[
            "--set=frequency=7000",
            "--set",
            "phase=0.5pi",
            "simulate",
            "--json",
        ],
        None,
    );
    assert_eq!(both_before, after);
    let default = simulate_json(&["simulate", "--json"], None);
    assert_ne!(default["mean_velocity"], after["mean_velocity"]);

    let dir = tempfile::tempdir().unwrap();
    let preset = dir.path().join("p.toml");
    std::fs::write(
        &preset,
        "[drive]\nfrequency = 7000\nphase = 1.5707963267948966\n",
    )
    .unwrap();
    let from_file = simulate_json(
        &["--preset", preset.to_str().unwrap(), "simulate", "--json"],
        None,
    );
    assert_eq!(from_file["mean_velocity"], after["mean_velocity"]);
}

#[test]
fn an_option_the_subcommand_lacks_is_refused_naming_it() {
    let out = stickslip().args(["--marker", "dot", "simulate"]).output();
    out.assert_exit(2);
    let err = out.stderr_text();
    assert!(
        err.contains("'--marker'") && err.contains("stickslip simulate"),
        "{err}"
    );
    assert!(out.stdout.is_empty());
    // The explorer's own options still work without a subcommand (headless: not a terminal).
    let explorer = stickslip()
        .args(["--set", "frequency=7000", "--marker", "dot"])
        .output();
    explorer.assert_success();
    explorer.assert_stdout_contains("f 7 kHz");
}

#[test]
fn preset_dash_reads_stdin_and_names_it_in_errors() {
    let toml = "[drive]\nfrequency = 7000\nphase = 1.5707963267948966\n";
    let from_stdin = simulate_json(&["simulate", "--json", "--preset", "-"], Some(toml));
    assert_eq!(from_stdin["design"]["frequency"].as_f64(), Some(7000.0));
    let dir = tempfile::tempdir().unwrap();
    let preset = dir.path().join("p.toml");
    std::fs::write(&preset, toml).unwrap();
    let from_file = simulate_json(
        &["simulate", "--json", "--preset", preset.to_str().unwrap()],
        None,
    );
    assert_eq!(from_stdin, from_file);

    let bad = stickslip()
        .args(["simulate", "--preset", "-"])
        .stdin("[drive]\nfrequency = 7000\nbogus = 1\n")
        .output();
    bad.assert_exit(2);
    let err = bad.stderr_text();
    assert!(err.contains("<stdin>:3:") && err.contains("bogus"), "{err}");
    assert!(bad.stdout.is_empty());

    let range = stickslip()
        .args(["simulate", "--preset", "-"])
        .stdin("[robot]\nvertical_mass = 0\n")
        .output();
    range.assert_exit(2);
    let err = range.stderr_text();
    assert!(
        err.contains("<stdin>:2:") && err.contains("vertical_mass"),
        "{err}"
    );

    let binary = stickslip()
        .dir(dir.path())
        .args(["simulate", "--preset", "-"])
        .stdin(b"[drive]\n\xff\n")
        .output();
    binary.assert_exit(2);
    assert!(
        binary.stderr_text().contains("<stdin>:2: not UTF-8"),
        "{}",
        binary.stderr_text()
    );
}

#[test]
fn evaluate_refuses_a_preset_from_stdin_its_designs_use() {
    let out = stickslip()
        .args(["evaluate", "--preset", "-"])
        .stdin("{}\n")
        .output();
    out.assert_exit(2);
    out.assert_stderr_contains("--preset -: evaluate reads its designs from stdin");
    assert!(out.stdout.is_empty());
}

#[test]
fn trace_dash_writes_the_csv_to_stdout_and_the_figures_to_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let options = ["--trace-rate", "1e5", "--trace-duration", "1e-3"];
    let file_args = [&["simulate", "--trace", "t.csv"][..], &options].concat();
    let to_file = stickslip().dir(dir.path()).args(&file_args).output();
    to_file.assert_success();
    let csv = std::fs::read(dir.path().join("t.csv")).unwrap();

    let stdout_args = [&["simulate", "--trace", "-"][..], &options].concat();
    let to_stdout = stickslip().dir(dir.path()).args(&stdout_args).output();
    to_stdout.assert_success();
    assert_eq!(
        to_stdout.stdout, csv,
        "stdout holds exactly the CSV the file would"
    );
    let figures = to_stdout.stderr_text();
    assert!(figures.contains("mean velocity") && figures.contains("trace               stdout"));
    assert!(!dir.path().join("-").exists(), "no file named `-`");

    let json_args = [&["simulate", "--json", "--trace", "-"][..], &options].concat();
    let with_json = stickslip().dir(dir.path()).args(&json_args).output();
    assert_eq!(with_json.stdout, csv);
    assert!(json(with_json.stderr_text().trim())["mean_velocity"].is_number());
}

#[test]
fn trace_dash_into_a_closed_pipe_ends_quietly() {
    // Driven by hand: the test reads one line, then closes its end of the pipe.
    let mut child = stickslip()
        .args(["simulate", "--trace", "-", "--trace-duration", "0.1"])
        .command()
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    let mut stdout = std::io::BufReader::new(child.stdout.take().unwrap());
    std::io::BufRead::read_line(&mut stdout, &mut first).unwrap();
    assert!(first.starts_with("t_s,"), "{first}");
    drop(stdout);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(out.stderr.is_empty(), "{}", text(&out.stderr));
}

const SUBCOMMANDS: [&str; 9] = [
    "tui",
    "simulate",
    "evaluate",
    "optimize",
    "sweep",
    "plan",
    "preset",
    "completions",
    "man",
];

#[test]
fn completions_name_every_subcommand_and_the_design_options() {
    for shell in ["bash", "zsh", "fish"] {
        let out = stickslip().args(["completions", shell]).output();
        assert!(out.status.success(), "{shell}: {}", out.stderr_text());
        let script = out.stdout_text();
        for word in SUBCOMMANDS.iter().chain(&["preset", "trace"]) {
            assert!(script.contains(word), "{shell} script lacks {word}");
        }
    }
    assert!(
        text(&stickslip().args(["completions", "bash"]).output().stdout).contains("complete -F")
    );
    let bad = stickslip().args(["completions", "tcsh"]).output();
    bad.assert_exit(2);
    bad.assert_stderr_contains("tcsh");
}

#[test]
fn man_pages_for_the_program_and_each_subcommand() {
    let out = stickslip().args(["man"]).output();
    out.assert_success();
    let page = out.stdout_text();
    assert!(page.contains(".TH stickslip 1"), "{page}");
    for sub in SUBCOMMANDS {
        let reference = format!("stickslip\\-{sub}(1)");
        assert!(page.contains(&reference), "no {reference} in the page");
    }
    let simulate = text(&stickslip().args(["man", "simulate"]).output().stdout);
    assert!(simulate.contains(".TH stickslip-simulate 1"), "{simulate}");
    assert!(simulate.contains("\\-\\-trace") && simulate.contains("\\-\\-preset"));
    let bad = stickslip().args(["man", "bogus"]).output();
    bad.assert_exit(2);
    bad.assert_stderr_contains("unknown subcommand `bogus`; known: tui, simulate");
}

/// A key both echoed and measured (`window_periods`, the input counting orbits, the result
/// drive periods) is written once, as the result: every line parses as an object without a
/// repeated key.
#[test]
fn evaluate_writes_each_key_once() {
    let out = stickslip()
        .args(["evaluate"])
        .stdin("{\"window_periods\": 1}\n{}\n")
        .output();
    out.assert_success();
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().count(), 2);
    for line in text.lines() {
        assert_eq!(line.matches("\"window_periods\":").count(), 1, "{line}");
        let keys = line.matches("\":").count();
        let object: serde_json::Map<String, serde_json::Value> =
            serde_json::from_str(line).unwrap();
        assert!(object.len() + object_depth_keys(&object) == keys, "{line}");
    }
}

/// Keys of the objects nested in `object` (the energy balance).
fn object_depth_keys(object: &serde_json::Map<String, serde_json::Value>) -> usize {
    object
        .values()
        .filter_map(|v| v.as_object())
        .map(|o| o.len() + object_depth_keys(o))
        .sum()
}

/// What a newcomer types first: names they know, units, built-in designs, logs they can follow.
mod newcomer {
    use crate::support::stickslip;

    fn run(args: &[&str]) -> stickslip_test_support::run::Output {
        stickslip().args(args).output()
    }

    fn refused(args: &[&str]) -> String {
        let out = run(args);
        out.assert_exit(2);
        out.stderr_text()
    }

    #[test]
    fn a_label_is_a_key_and_a_short_name_is_a_figure() {
        let by_label = run(&["simulate", "--json", "--set", "mu=0.4"]);
        let by_key = run(&["simulate", "--json", "--set", "friction_coefficient=0.4"]);
        by_label.assert_success();
        assert_eq!(by_label.stdout, by_key.stdout);
        let err = refused(&[
            "simulate",
            "--set",
            "mu=0.4",
            "--set",
            "friction_coefficient=0.5",
        ]);
        assert!(
            err.contains("given twice, as `mu` and as `friction_coefficient`"),
            "{err}"
        );
        let dir = tempfile::tempdir().unwrap();
        let args = [
            "optimize",
            "--constraint",
            "Nmin>=0.1N",
            "--population",
            "8",
        ];
        let out = stickslip()
            .dir(dir.path())
            .args(args)
            .args(["--generations", "1", "--json"])
            .output();
        out.assert_success();
        let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let constraints = &summary["study"]["constraints"];
        assert!(
            constraints.to_string().contains("min_normal_force"),
            "{constraints}"
        );
    }

    #[test]
    fn a_mistyped_name_gets_the_nearest_and_a_far_one_where_all_are_listed() {
        let err = refused(&["simulate", "--set", "frequncy=9kHz"]);
        assert!(
            err.contains("unknown key `frequncy`; did you mean `frequency`?"),
            "{err}"
        );
        let err = refused(&["simulate", "--set", "qqq=1"]);
        assert!(
            err.contains("listed") && err.contains("stickslip preset table4"),
            "{err}"
        );
        assert!(
            !err.contains("horizontal_amplitude"),
            "no list of every key: {err}"
        );
        let err = refused(&["optimize", "--objective", "max:mean_velocty"]);
        assert!(err.contains("did you mean `mean_velocity`?"), "{err}");
    }

    #[test]
    fn quantities_take_units_and_a_bare_number_is_si() {
        let dir = tempfile::tempdir().unwrap();
        let args = ["simulate", "--trace", "t.csv", "--trace-duration", "10ms"];
        stickslip()
            .dir(dir.path())
            .args(args)
            .output()
            .assert_success();
        let rows = std::fs::read_to_string(dir.path().join("t.csv"))
            .unwrap()
            .lines()
            .count();
        assert_eq!(
            rows,
            1 + 10_001,
            "10 ms at 1 MHz, ends included, and the header"
        );
        let si = run(&["plan", "--velocity", "5e-5", "--json"]);
        let unit = run(&["plan", "--velocity", "0.05mm/s", "--json"]);
        si.assert_success();
        let drive = |o: &stickslip_test_support::run::Output| {
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            ["amplitude", "frequency", "phase"].map(|k| v[k].as_f64().unwrap())
        };
        assert_eq!(drive(&si), drive(&unit));
        let err = refused(&["simulate", "--trace", "t.csv", "--trace-duration", "10kg"]);
        assert!(
            err.contains("--trace-duration 10kg: `10kg`: `kg` is not a unit of time"),
            "{err}"
        );
    }

    #[test]
    fn a_built_in_name_is_a_preset_where_no_file_has_it() {
        let named = run(&["simulate", "--json", "--preset", "table1"]);
        let printed = run(&["preset", "table1"]);
        let from_text = stickslip()
            .args(["simulate", "--json", "--preset", "-"])
            .stdin(printed.stdout_text())
            .output();
        named.assert_success();
        assert_eq!(named.stdout, from_text.stdout);
        assert_ne!(named.stdout, run(&["simulate", "--json"]).stdout);
    }

    #[test]
    fn a_run_without_a_terminal_logs_its_progress_and_its_end() {
        let dir = tempfile::tempdir().unwrap();
        let args = ["optimize", "--population", "8", "--generations", "3"];
        let out = stickslip().dir(dir.path()).args(args).output();
        out.assert_success();
        let err = out.stderr_text();
        let lines: Vec<&str> = err
            .lines()
            .filter(|l| l.starts_with("generation "))
            .collect();
        assert_eq!(lines.len(), 2, "the first generation and the last: {err}");
        assert!(lines[0].starts_with("generation 1/3  front "), "{err}");
        assert!(lines[1].starts_with("generation 3/3  front "), "{err}");
        for l in &lines {
            assert!(
                l.contains("/s  hv ") && l.contains("best v/P") && l.contains("ETA"),
                "{l}"
            );
        }
    }

    #[test]
    fn sweep_json_is_one_object_with_the_counts_and_files() {
        let dir = tempfile::tempdir().unwrap();
        let args = ["sweep", "phase", "--steps", "5", "--json"];
        let out = stickslip().dir(dir.path()).args(args).output();
        out.assert_success();
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(
            (v["designs"].as_u64(), v["failed"].as_u64()),
            (Some(5), Some(0))
        );
        assert_eq!(v["wrote"].as_array().unwrap().len(), 4, "{v}");
    }

    #[test]
    fn plan_prints_its_drive_as_a_design_line_does() {
        let shown = run(&["plan", "--velocity", "0.05mm/s"]).stdout_text();
        let drive = shown
            .lines()
            .find(|l| l.starts_with("drive"))
            .unwrap()
            .to_string();
        assert!(
            drive.contains(" pi rad") && !drive.contains("pi ("),
            "{drive}"
        );
        let help = run(&["optimize", "--help"]).stdout_text();
        assert!(help.contains("--constraint <LIMIT>"), "{help}");
    }
}

/// The long options `stickslip ARGS --help` lists (its `Options:` lines), help and version
/// aside.
fn long_options(args: &[&str]) -> Vec<String> {
    let out = stickslip().args(args).arg("--help").output();
    out.assert_success();
    let help = out.stdout_text();
    let options = help.split("\nOptions:").nth(1).unwrap_or_default();
    options
        .lines()
        .filter_map(|l| l.split_whitespace().find(|w| w.starts_with("--")))
        .map(|w| w.trim_end_matches(',').to_string())
        .filter(|o| o != "--help" && o != "--version")
        .collect()
}

/// The options come from one source, the parser (`--help`, `stickslip man`), and docs/cli.md's
/// table of commands names each of them in a row of its command.
#[test]
fn the_command_reference_names_every_option_of_every_command() {
    let page =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/cli.md")).unwrap();
    let out = stickslip().arg("--help").output();
    let help = out.stdout_text();
    let commands = help
        .split("\nCommands:")
        .nth(1)
        .unwrap()
        .split("\n\n")
        .next()
        .unwrap();
    let names: Vec<&str> = commands
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|&c| c != "help")
        .collect();
    assert!(
        names.contains(&"optimize") && names.len() >= 10,
        "{names:?}"
    );
    let mut missing = Vec::new();
    for name in names {
        let rows: Vec<&str> = (page.lines())
            .filter(|l| l.starts_with("| "))
            .filter(|l| {
                [" ", "`", "]"]
                    .iter()
                    .any(|end| l.contains(&format!("`stickslip {name}{end}")))
            })
            .collect();
        if rows.is_empty() {
            missing.push(format!("{name}: no row"));
        }
        for option in long_options(&[name]) {
            if !rows.iter().any(|r| {
                r.contains(&format!("{option} "))
                    || r.contains(&format!("{option}]"))
                    || r.contains(&format!("{option}`"))
            }) {
                missing.push(format!("{name} {option}"));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "docs/cli.md's table of commands lacks: {}",
        missing.join(", ")
    );
}
