//! The floors of the workspace, kept by the compiler and checked here: each crate may depend
//! only on the project crates below it (docs/architecture.md), so NSGA-II knows nothing of the
//! robot, the engine nothing of what uses it, and Python no terminal crate.

use std::collections::BTreeMap;
use std::process::Command;

/// Each workspace crate's direct dependencies (normal and build, not dev), by package name.
fn dependencies() -> BTreeMap<String, Vec<String>> {
    let out = Command::new(env!("CARGO"))
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let packages = meta["packages"].as_array().unwrap();
    packages
        .iter()
        .map(|p| {
            let deps = p["dependencies"].as_array().unwrap();
            let used = deps.iter().filter(|d| d["kind"].as_str() != Some("dev"));
            let names = used.map(|d| d["name"].as_str().unwrap().to_string());
            (p["name"].as_str().unwrap().to_string(), names.collect())
        })
        .collect()
}

/// The project crates a crate may use, floor by floor.
const ALLOWED: [(&str, &[&str]); 6] = [
    ("stickslip-engine", &[]),
    ("stickslip-nsga2", &[]),
    ("stickslip-design", &["stickslip-engine", "stickslip-nsga2"]),
    (
        "stickslip-explorer",
        &["stickslip-engine", "stickslip-nsga2", "stickslip-design"],
    ),
    (
        "stickslip-python",
        &["stickslip-engine", "stickslip-nsga2", "stickslip-design"],
    ),
    (
        "stickslip",
        &[
            "stickslip-engine",
            "stickslip-nsga2",
            "stickslip-design",
            "stickslip-explorer",
        ],
    ),
];

/// Crates of the terminal: only the explorer and the command line may use them.
const TERMINAL: [&str; 6] = [
    "ratatui",
    "crossterm",
    "clap",
    "indicatif",
    "ctrlc",
    "clap_complete",
];

/// What breaks the floors in a dependency graph: a project crate used from a floor not above
/// it, a terminal crate below the explorer, a crate without a floor.
fn violations(deps: &BTreeMap<String, Vec<String>>) -> Vec<String> {
    let mut found = Vec::new();
    for (name, allowed) in ALLOWED {
        let Some(used) = deps.get(name) else {
            found.push(format!("no crate `{name}` in the workspace"));
            continue;
        };
        for dep in used.iter().filter(|d| d.starts_with("stickslip")) {
            if !allowed.contains(&dep.as_str()) {
                found.push(format!(
                    "`{name}` depends on `{dep}`, above it or beside it"
                ));
            }
        }
        let terminal_allowed = ["stickslip-explorer", "stickslip"].contains(&name);
        for dep in used.iter().filter(|d| TERMINAL.contains(&d.as_str())) {
            if !terminal_allowed {
                found.push(format!("`{name}` uses the terminal crate `{dep}`"));
            }
        }
    }
    let project: Vec<&str> = ALLOWED.iter().map(|(n, _)| *n).collect();
    for name in deps.keys().filter(|n| !n.ends_with("test-support")) {
        if !project.contains(&name.as_str()) {
            found.push(format!("`{name}` has no floor"));
        }
    }
    found
}

#[test]
fn every_crate_depends_only_on_the_floors_below_it() {
    assert_eq!(violations(&dependencies()), Vec::<String>::new());
}

#[test]
fn the_check_sees_an_edge_that_runs_back_up_and_a_terminal_crate_below() {
    let mut deps = dependencies();
    deps.get_mut("stickslip-engine")
        .unwrap()
        .push("stickslip-design".into());
    deps.get_mut("stickslip-python")
        .unwrap()
        .push("ratatui".into());
    assert_eq!(
        violations(&deps),
        [
            "`stickslip-engine` depends on `stickslip-design`, above it or beside it",
            "`stickslip-python` uses the terminal crate `ratatui`",
        ]
    );
}

/// The Rust files of the workspace's crates, but for their tests (a file's `#[cfg(test)]`
/// module, which comes last, is cut off).
fn sources() -> Vec<(std::path::PathBuf, String)> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut stack: Vec<_> = ["src", "crates", "python/src"].map(|d| root.join(d)).into();
    let mut found = Vec::new();
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if path.is_dir() && name != "tests" && name != "target" {
                stack.push(path);
            } else if name.ends_with(".rs") {
                let text = std::fs::read_to_string(&path).unwrap();
                let code = text.split("#[cfg(test)]").next().unwrap().to_string();
                found.push((path, code));
            }
        }
    }
    found
}

#[test]
fn figures_are_named_by_their_type_outside_the_table() {
    let table = std::path::Path::new("crates/engine/src/figures.rs");
    let mut found = Vec::new();
    for (path, code) in sources() {
        if path.ends_with(table) {
            continue;
        }
        for f in stickslip::figures::FIGURES {
            let literal = format!("\"{}\"", f.key);
            for (n, line) in code.lines().enumerate() {
                if line.contains(&literal) && !line.trim_start().starts_with("//") {
                    found.push(format!("{}:{}: {}", path.display(), n + 1, line.trim()));
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "figure keys as strings (name them by `Fig`):\n{}",
        found.join("\n")
    );
}
