//! Files that describe themselves: output folders record version, command line, seed and
//! settings; saved presets carry figures that re-evaluating them reproduces; `optimize` prints
//! text unless `--json`; input power is present wherever the figures go and obeys the energy
//! balance.

use crate::support::stickslip;
use std::path::Path;
use stickslip::model::{preset, Named};
use stickslip::{evaluate, Design};
use stickslip_test_support::run::Output;

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn json_file(path: &Path) -> serde_json::Value {
    let t = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&t).unwrap_or_else(|e| panic!("{}: not JSON: {e}", path.display()))
}

/// A small microrobot run into `out`; `extra` is appended.
fn small_optimize(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "optimize",
        "--population",
        "16",
        "--generations",
        "2",
        "--seed",
        "3",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let run = stickslip().args(&args).output();
    run.assert_success();
    run
}

#[test]
fn optimize_folder_records_version_command_line_seed_and_settings() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    small_optimize(&out, &["--set", "friction_coefficient=0.4"]);
    let p = json_file(&out.join("provenance.json"));
    assert_eq!(p["program"], "stickslip");
    assert_eq!(p["version"], env!("CARGO_PKG_VERSION"));
    let line: Vec<&str> = p["command_line"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap())
        .collect();
    assert_eq!(
        &line[1..],
        &[
            "optimize",
            "--population",
            "16",
            "--generations",
            "2",
            "--seed",
            "3",
            "--out",
            out.to_str().unwrap(),
            "--set",
            "friction_coefficient=0.4"
        ]
    );
    assert_eq!(p["seed"], 3);
    assert_eq!(p["problem"], "microrobot");
    assert_eq!(p["formulation"], "constrained");
    let s = &p["settings"];
    assert_eq!(s["seed"], 3.0);
    assert_eq!(s["population"], 16.0);
    assert_eq!(s["generations"], 2.0);
    assert_eq!(s["friction_coefficient"], 0.4);
    // The preset text is the same run's settings, readable with --preset.
    let d = preset::parse(p["preset"].as_str().unwrap(), "provenance").unwrap();
    assert_eq!(d.robot.friction_coefficient, 0.4);
    assert_eq!((d.optimizer.seed, d.optimizer.population), (3, 16));
    // summary.json carries the same record.
    let summary = json_file(&out.join("summary.json"));
    assert_eq!(summary["provenance"], p);
    assert_eq!(summary["seed"], 3);
}

#[test]
fn sweep_folder_records_its_provenance() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let o = out.to_str().unwrap();
    let run = stickslip()
        .args(["sweep", "amplitude", "--steps", "2", "--out", o])
        .output();
    run.assert_success();
    let p = json_file(&out.join("provenance.json"));
    assert_eq!(p["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(p["command_line"][1], "sweep");
    assert_eq!(p["command_line"][2], "amplitude");
    assert!(p["seed"].is_null(), "{p}");
    assert_eq!(p["settings"]["frequency"], 9306.0);
}

/// The four figures of a preset's first comment line, as text: v̄, P̄ friction, P_in, N_min.
fn comment_figures(toml: &str) -> Vec<String> {
    let first = toml.lines().next().unwrap();
    assert!(first.starts_with("# v̄ "), "{first}");
    let words: Vec<&str> = first.split_whitespace().collect();
    // # v̄ X mm/s, P̄ friction X mW, P_in X mW, N_min X N
    [2, 6, 9, 12]
        .iter()
        .map(|&i| words[i].to_string())
        .collect()
}

/// v̄, P̄, P_in and N_min of an evaluation at the digits the comment shows.
fn shown(e: &stickslip::Evaluation) -> Vec<String> {
    [
        e.mean_velocity * 1e3,
        e.mean_power * 1e3,
        e.input_power * 1e3,
        e.min_normal_force,
    ]
    .iter()
    .map(|v| format!("{v:.6}"))
    .collect()
}

/// The significant digits of a TOML number as written (`0.014670308` has 8, `1.22e10` 3).
fn significant_digits(number: &str) -> usize {
    let mantissa = number.split(['e', 'E']).next().unwrap();
    let digits: String = mantissa.chars().filter(|c| c.is_ascii_digit()).collect();
    digits
        .trim_start_matches('0')
        .trim_end_matches('0')
        .len()
        .max(1)
}

#[test]
fn selected_preset_comment_figures_reproduce_when_simulated() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    small_optimize(&out, &[]);
    let path = out.join("selected.toml");
    let toml = std::fs::read_to_string(&path).unwrap();
    let figures = comment_figures(&toml);
    let from = toml.lines().nth(1).unwrap();
    assert!(
        from.starts_with("# from: optimize seed 3, generation 2 of population 16"),
        "{from}"
    );
    // Re-evaluated, the file gives the figures of its comment to the digits shown.
    let design = preset::load(&path).unwrap();
    assert_eq!(shown(&evaluate(&design).unwrap()), figures);
    // ... and through the command line, the same.
    let sim = stickslip()
        .args(["simulate", "--json", "--preset", path.to_str().unwrap()])
        .output();
    let v: serde_json::Value = serde_json::from_slice(&sim.stdout).unwrap();
    let mv = format!("{:.6}", v["mean_velocity"].as_f64().unwrap() * 1e3);
    assert_eq!(mv, figures[0]);
    // No value is written with more digits than the comment says were needed.
    let digits: usize = toml
        .lines()
        .nth(2)
        .and_then(|l| l.strip_prefix("# values at "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no digits line in {toml}"));
    assert!(digits <= 17);
    for line in toml
        .lines()
        .filter(|l| !l.starts_with('#') && l.contains(" = "))
    {
        let value = line.split(" = ").nth(1).unwrap();
        if value.starts_with('"') {
            continue;
        }
        assert!(significant_digits(value) <= digits, "{line} ({digits})");
    }
    // summary.json's selection is the design as written, with its figures.
    let summary = json_file(&out.join("summary.json"));
    let sel = &summary["selected"];
    assert_eq!(sel["frequency"].as_f64().unwrap(), design.drive.frequency);
    let e = evaluate(&design).unwrap();
    assert_eq!(sel["input_power"].as_f64().unwrap(), e.input_power);
}

#[test]
fn described_preset_rounds_a_long_design_and_keeps_its_figures() {
    let mut d = Design::table4();
    d.drive.frequency = 11352.817607604315;
    d.robot.horizontal_mass = 0.021375618273645;
    let exact = evaluate(&d).unwrap();
    let p = stickslip::report::described_preset(&d, "test", "a test");
    assert!(!p.text.contains("11352.817607604315"), "{}", p.text);
    assert_eq!(comment_figures(&p.text), shown(&exact));
    let back = preset::parse(&p.text, "t").unwrap();
    assert_eq!(back, p.design);
    assert_eq!(shown(&evaluate(&back).unwrap()), shown(&exact));
    assert!(p.text.lines().nth(1).unwrap().contains("from: a test"));
}

#[test]
fn optimize_prints_text_unless_json() {
    let dir = tempfile::tempdir().unwrap();
    // stdout is a pipe here: the text summary all the same, as simulate and plan print.
    let plain = small_optimize(&dir.path().join("a"), &[]);
    let t = plain.stdout_text();
    assert!(
        serde_json::from_str::<serde_json::Value>(&t).is_err(),
        "{t}"
    );
    assert!(
        t.starts_with("problem             microrobot (constrained)"),
        "{t}"
    );
    assert!(t.contains("P̄ friction") && t.contains("P_in"), "{t}");
    assert!(
        t.contains("selected.toml") && t.contains("provenance.json"),
        "{t}"
    );
    let json = small_optimize(&dir.path().join("b"), &["--json"]);
    let t = json.stdout_text();
    assert_eq!(t.lines().count(), 1, "{t}");
    let v: serde_json::Value = serde_json::from_str(&t).unwrap();
    let summary = json_file(&dir.path().join("b/summary.json"));
    assert_eq!(v, summary);
    assert!(v["selected"]["input_power"].as_f64().unwrap() > 0.0);
    // The text summary's selected frequency is summary.json's, in kHz.
    let khz = format!(
        "f {:.4} kHz",
        summary["selected"]["frequency"].as_f64().unwrap() * 1e-3
    );
    assert!(plain.stdout_text().contains(&khz), "{khz}");
}

/// The vertical stack drives a linear oscillator: in steady state its input is its damper's
/// heat, ½·b·ω²·A², with A the amplitude of mv in closed form. Computed here independently of
/// the simulation.
fn vertical_input_closed_form(d: &Design) -> f64 {
    let r = &d.robot;
    let w = d.drive.omega();
    let force = r.voltage_coefficient * d.drive.vertical();
    let stiff = r.stiffness - r.vertical_mass * w * w;
    let amplitude = force / (stiff * stiff + (r.damping * w).powi(2)).sqrt();
    0.5 * r.damping * w * w * amplitude * amplitude
}

#[test]
fn input_power_balances_friction_and_damping() {
    for which in [Named::Table4, Named::Table1, Named::Prototype] {
        let d = Design::named(which);
        let e = evaluate(&d).unwrap();
        let t = e.window_seconds;
        assert!(e.input_power > e.mean_power, "{which:?}: {e:?}");
        // The vertical share of the input against the closed form.
        let vertical = e.energy.input_vertical / t;
        let closed = vertical_input_closed_form(&d);
        assert!(
            (vertical - closed).abs() < 1e-4 * closed,
            "{which:?}: {vertical} vs {closed}"
        );
        // The horizontal stack pays the friction and its own damper: more than P̄.
        let horizontal = e.input_power - vertical;
        assert!(horizontal > e.mean_power, "{which:?}");
        // Input = friction + damper heat, to the energy tolerance.
        let damper = e.energy.damper / t;
        let closure = (e.input_power - e.mean_power - damper) / e.input_power;
        assert!(
            closure.abs() < d.simulation.energy_tolerance,
            "{which:?}: {closure}"
        );
        // The horizontal damper's heat (the total less the vertical closed form) is positive.
        assert!(damper - closed > 0.0, "{which:?}");
    }
}

#[test]
fn input_power_is_in_every_output() {
    let sim = stickslip().args(["simulate", "--json"]).output();
    let v: serde_json::Value = serde_json::from_slice(&sim.stdout).unwrap();
    let e = evaluate(&Design::table4()).unwrap();
    assert_eq!(v["input_power"].as_f64().unwrap(), e.input_power);
    let plain = text(&stickslip().args(["simulate"]).output().stdout);
    let line = format!("P_in input power    {:.6} mW", e.input_power * 1e3);
    assert!(plain.contains(&line), "{plain}");
    assert!(plain.contains("P̄ friction          0.073100 mW"), "{plain}");

    let out = stickslip()
        .arg("evaluate")
        .stdin(b"{\"frequency\": 7000}\n")
        .output();
    out.assert_stdin_written();
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut d = Design::table4();
    d.drive.frequency = 7000.0;
    assert_eq!(
        line["input_power"].as_f64().unwrap(),
        evaluate(&d).unwrap().input_power
    );

    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    small_optimize(&out, &[]);
    let front = std::fs::read_to_string(out.join("front.csv")).unwrap();
    let header: Vec<&str> = front.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|&c| c == name).unwrap();
    let (input, friction, failed) = (col("input_power"), col("mean_power"), col("failed"));
    for row in front.lines().skip(1) {
        let cells: Vec<&str> = row.split(',').collect();
        if cells[failed] == "true" {
            assert_eq!(cells[input], "", "{row}");
            continue;
        }
        let p_in: f64 = cells[input].parse().unwrap();
        let p: f64 = cells[friction].parse().unwrap();
        assert!(p_in > p && p > 0.0, "{row}");
    }
}
