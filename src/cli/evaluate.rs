//! `stickslip evaluate`: JSON lines in, JSON lines out, in input order, evaluated in parallel.
//!
//! Each input line is an object whose keys are preset keys (flat: `frequency`, `main_mass`, …);
//! missing keys come from the preset. A bad line gets an error object naming the line; the others
//! still run, and the exit code is 1 if any line failed.

use super::DesignArgs;
use crate::metrics;
use crate::model::{self, Design};
use crate::report;
use rayon::prelude::*;
use serde_json::{Map, Value};
use std::io::{BufRead, Write};
use std::process::ExitCode;

/// Options of `evaluate`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct Args {
    #[command(flatten)]
    design: DesignArgs,
}

pub(super) fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let base = args.design.design()?;
    let lines: Vec<String> = std::io::stdin().lock().lines().collect::<Result<_, _>>()?;
    let outputs: Vec<(bool, String)> = lines
        .par_iter()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            let (ok, obj) = evaluate_line(&base, i + 1, l);
            (ok, Value::Object(obj).to_string())
        })
        .collect();
    let mut out = std::io::stdout().lock();
    let mut failed = 0;
    for (ok, text) in &outputs {
        writeln!(out, "{text}")?;
        failed += usize::from(!ok);
    }
    out.flush()?;
    if failed > 0 {
        eprintln!("error: {failed} of {} lines failed", outputs.len());
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// One line: the echoed inputs with the results, or an error object.
fn evaluate_line(base: &Design, line: usize, text: &str) -> (bool, Map<String, Value>) {
    let mut out = Map::new();
    out.insert("line".into(), line.into());
    match design_of_line(base, text) {
        Err(message) => {
            out.insert("error".into(), format!("line {line}: {message}").into());
            (false, out)
        }
        Ok((design, inputs)) => {
            out.extend(inputs);
            match metrics::evaluate(&design) {
                Ok(e) => {
                    out.extend(report::evaluation_json(&e));
                    (true, out)
                }
                Err(e) => {
                    out.insert("error".into(), format!("line {line}: {e}").into());
                    (false, out)
                }
            }
        }
    }
}

fn design_of_line(base: &Design, text: &str) -> Result<(Design, Map<String, Value>), String> {
    let value: Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    let Value::Object(inputs) = value else {
        return Err("expected a JSON object of preset keys".into());
    };
    let mut design = *base;
    for (key, v) in &inputs {
        let number = v
            .as_f64()
            .ok_or_else(|| format!("key `{key}` must be a number, got {v}"))?;
        if model::spec(key).is_none() {
            return Err(model::unknown_key_message(key));
        }
        design.set(key, number)?;
    }
    design.check_consistency()?;
    Ok((design, inputs))
}
