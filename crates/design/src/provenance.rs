//! `provenance.json`: what made an output folder — the program and its version, the command
//! line, the seed and every setting of the run (as preset keys and as a preset one can rerun
//! with `--preset`). It holds no timestamp, so the same command writes the same file.

use serde_json::{json, Map, Value};
use std::path::Path;
use stickslip_engine::files::write_atomic;
use stickslip_engine::model::preset::to_toml;
use stickslip_engine::model::{Design, PARAMS};

/// The program that writes the folders (this crate's own package name is another).
pub const PROGRAM: &str = "stickslip";

/// The file's name in every output folder.
pub const FILE: &str = "provenance.json";

/// The record of a run: `seed` is `None` for a run without randomness; `extra` adds what the
/// design does not hold (the problem of `optimize`, the swept axes of `sweep`).
pub fn record(seed: Option<u64>, design: &Design, extra: &[(&str, Value)]) -> Value {
    // args_os: a command line that is not UTF-8 is recorded (lossily), not a panic.
    let command_line: Vec<String> = std::env::args_os()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    let settings: Map<String, Value> = PARAMS
        .iter()
        .filter_map(|p| Some((p.key.to_string(), json!(design.get(p.key)?))))
        .collect();
    let mut out = json!({
        "program": PROGRAM,
        "version": env!("CARGO_PKG_VERSION"),
        "command_line": command_line,
        "seed": seed,
        "settings": settings,
        "preset": to_toml(design, "the settings of the run recorded in provenance.json"),
    });
    for (key, value) in extra {
        out[*key] = value.clone();
    }
    out
}

/// Writes `record` as `dir/provenance.json`, atomically; the error names the file. Should the
/// write fail, a provenance.json of an earlier run is removed: a folder never carries the record
/// of another run than its results'.
pub fn write(dir: &Path, record: &Value) -> std::io::Result<()> {
    let path = dir.join(FILE);
    let text = serde_json::to_string_pretty(record)? + "\n";
    write_atomic(&path, text.as_bytes()).inspect_err(|_| {
        let _ = std::fs::remove_file(&path);
    })
}
