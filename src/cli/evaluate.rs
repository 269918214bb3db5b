//! `stickslip evaluate`: JSON lines in, JSON lines out, in input order, evaluated in parallel.
//!
//! Each input line is an object whose keys are preset keys (flat: `frequency`, `main_mass`, …);
//! missing keys come from the preset. A bad line (not JSON, not UTF-8, a repeated or unknown key,
//! a value out of range) gets an error object naming the line; the others still run, and the
//! exit code is 1 if any line failed. Results stream out chunk by chunk, so the first ones come
//! at once and memory stays bounded however long the input.

use super::{write_stdout, DesignArgs};
use crate::metrics;
use crate::model::text::cut;
use crate::model::{self, Design};
use crate::report;
use crate::robust::{self, Uncertainty};
use anyhow::Context;
use rayon::prelude::*;
use serde::de::{self, Deserialize, Deserializer, MapAccess, Visitor};
use serde_json::{Map, Value};
use std::io::{BufRead, BufReader, Read};
use std::process::ExitCode;

/// Lines evaluated together: enough to keep every core busy, few enough that results come out
/// soon and the chunk's text stays small.
const CHUNK_LINES: usize = 256;

/// Longest line read, in bytes; a longer line is an error for that line and is skipped, so one
/// endless line cannot exhaust memory.
const MAX_LINE_BYTES: usize = 1 << 20;

/// Options of `evaluate`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct Args {
    #[command(flatten)]
    design: DesignArgs,
    /// Add each line's robust figures under this file's `[uncertainty]` section (default: the
    /// preset's, if it has one).
    #[arg(long, value_name = "FILE")]
    uncertainty: Option<std::path::PathBuf>,
}

/// One input line: its 1-based number and its bytes, or why it was not read whole.
type Line = (usize, Result<Vec<u8>, String>);

pub(super) fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let (base, _, text) = args.design.load_with_text()?;
    let uncertainty =
        super::simulate::uncertainty(&args.design, &text, args.uncertainty.as_deref())?;
    let mut input = BufReader::with_capacity(1 << 16, std::io::stdin().lock());
    let (mut line_number, mut lines, mut failed) = (0, 0, 0);
    loop {
        let chunk = read_chunk(&mut input, &mut line_number).context("cannot read stdin")?;
        if chunk.is_empty() {
            break;
        }
        let outputs: Vec<(bool, String)> = chunk
            .par_iter()
            .map(|(n, bytes)| evaluate_line(&base, uncertainty.as_ref(), *n, bytes.as_deref()))
            .collect();
        let mut text = String::new();
        for (ok, line) in &outputs {
            text.push_str(line);
            text.push('\n');
            failed += usize::from(!ok);
        }
        lines += outputs.len();
        write_stdout(&text)?;
    }
    if failed > 0 {
        eprintln!("error: {failed} of {lines} lines failed");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// Up to [`CHUNK_LINES`] non-blank lines; empty at the end of the input. The chunk also ends
/// when the lines read so far are all that has arrived, so that a caller feeding one line at a
/// time gets each answer before it sends the next.
fn read_chunk<R: Read>(
    input: &mut BufReader<R>,
    line_number: &mut usize,
) -> std::io::Result<Vec<Line>> {
    let mut chunk = Vec::new();
    let mut buf = Vec::new();
    while chunk.len() < CHUNK_LINES && (chunk.is_empty() || !input.buffer().is_empty()) {
        let Some(whole) = read_line(input, &mut buf)? else {
            break;
        };
        *line_number += 1;
        if !whole {
            let message = format!("longer than {MAX_LINE_BYTES} bytes");
            chunk.push((*line_number, Err(message)));
        } else if !buf.trim_ascii().is_empty() {
            chunk.push((*line_number, Ok(std::mem::take(&mut buf))));
        }
    }
    Ok(chunk)
}

/// Reads one line into `buf` as bytes (text that is not UTF-8 is that line's error, not the
/// run's). `None` at the end of the input; `Some(false)` for a line too long, skipped to its end.
fn read_line(input: &mut impl BufRead, buf: &mut Vec<u8>) -> std::io::Result<Option<bool>> {
    buf.clear();
    let limit = MAX_LINE_BYTES as u64 + 1;
    if Read::take(&mut *input, limit).read_until(b'\n', buf)? == 0 {
        return Ok(None);
    }
    if buf.len() <= MAX_LINE_BYTES || buf.ends_with(b"\n") {
        return Ok(Some(true));
    }
    buf.clear();
    loop {
        let available = input.fill_buf()?;
        if available.is_empty() {
            break;
        }
        match available.iter().position(|&b| b == b'\n') {
            Some(i) => {
                input.consume(i + 1);
                break;
            }
            None => {
                let n = available.len();
                input.consume(n);
            }
        }
    }
    Ok(Some(false))
}

/// One line: the echoed inputs with the results (and the robust figures under
/// `uncertainty`), or an error object; as JSON text: the line number and inputs (in key order),
/// then the evaluation's members.
fn evaluate_line(
    base: &Design,
    uncertainty: Option<&Uncertainty>,
    line: usize,
    bytes: Result<&[u8], &String>,
) -> (bool, String) {
    let mut out = Map::new();
    out.insert("line".into(), line.into());
    let design = bytes
        .map_err(String::clone)
        .and_then(|b| design_of_line(base, b));
    let result = design.and_then(|(design, inputs)| {
        out.extend(inputs);
        // Each line's design is checked, since a line may set what the preset leaves unset.
        if let Some(u) = uncertainty {
            u.check_design(&design).map_err(|e| e.to_string())?;
        }
        let e = metrics::evaluate(&design).map_err(|e| e.to_string())?;
        let r = uncertainty
            .map(|u| robust::evaluate(&design, u))
            .transpose()
            .map_err(|e| format!("robust figures: {e}"))?;
        Ok((e, r))
    });
    match result {
        Ok((e, r)) => {
            // An echoed key the evaluation also writes (`window_periods`) is the evaluation's.
            out.retain(|key, _| !report::evaluation_keys(&e).contains(key));
            let mut text = Value::Object(out).to_string();
            let close = text.pop();
            debug_assert_eq!(close, Some('}'));
            text.push(',');
            text.push_str(&report::evaluation_members(&e));
            if let Some(r) = &r {
                text.push_str(",\"robust\":");
                text.push_str(&Value::from(robust::to_json(r)).to_string());
            }
            text.push('}');
            (true, text)
        }
        Err(message) => {
            out.insert("error".into(), format!("line {line}: {message}").into());
            (false, Value::Object(out).to_string())
        }
    }
}

/// The design of one input line: `base` with the line's keys set (numbers SI, strings with a
/// unit of their key), and the line's object for the echo.
pub fn design_of_line(base: &Design, bytes: &[u8]) -> Result<(Design, Map<String, Value>), String> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| format!("not UTF-8 text (byte {})", e.valid_up_to() + 1))?;
    let UniqueObject(inputs) = serde_json::from_str(text).map_err(json_error)?;
    let mut design = *base;
    let mut given = model::GivenKeys::default();
    for (key, v) in &inputs {
        let spec = given.add(key)?;
        let number = spec.value_of(v.as_f64(), v.as_str(), || {
            format!(
                "key `{key}` must be a number or a string with a unit, got {}",
                cut(&v.to_string())
            )
        })?;
        spec.set(&mut design, number)?;
    }
    design.check_consistency()?;
    Ok((design, inputs))
}

/// A JSON error in a line's terms: serde_json's "at line 1" is always 1 here, so only the column
/// is kept, after the (cut) description.
fn json_error(e: serde_json::Error) -> String {
    let text = e.to_string();
    let position = format!(" at line {} column {}", e.line(), e.column());
    let what = cut(text.strip_suffix(&position).unwrap_or(&text));
    let prefix = match e.classify() {
        serde_json::error::Category::Data => "",
        _ => "not JSON: ",
    };
    format!("{prefix}{what} (column {})", e.column())
}

/// A JSON object whose keys are all different. serde_json's maps silently keep the last of a
/// repeated key, which would evaluate a design other than the one the user may have meant.
struct UniqueObject(Map<String, Value>);

impl<'de> Deserialize<'de> for UniqueObject {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_map(UniqueObjectVisitor)
    }
}

struct UniqueObjectVisitor;

impl<'de> Visitor<'de> for UniqueObjectVisitor {
    type Value = UniqueObject;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a JSON object of preset keys")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<UniqueObject, A::Error> {
        let mut out = Map::new();
        while let Some(key) = map.next_key::<String>()? {
            if out.contains_key(&key) {
                let message = format!("duplicate key `{}`", cut(&key));
                return Err(de::Error::custom(message));
            }
            out.insert(key, map.next_value()?);
        }
        Ok(UniqueObject(out))
    }
}
