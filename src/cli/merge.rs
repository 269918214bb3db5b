//! `stickslip merge DIR... --out DIR`: joins the parts of a sweep run with `sweep --shard I/N`
//! (on one machine or many) into the sweep.csv and plots the unsharded run writes, byte for
//! byte. A part missing, given twice, from another sweep or another version, or holding a row no
//! run writes, is refused (exit 2), writing nothing.

mod check;

use super::sweep::{base_caption, identity, report, whole_files, write_outputs, SHARD_FILE};
use super::{check_out_folder, InputError};
use crate::model::text::{cut, short_number};
use crate::sweep::{from_csv, grid, part_positions, Axis, Row, Shard, SweepError};
use crate::Design;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Options of `merge`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// The folders of the parts (each written by `sweep ... --shard I/N --out DIR`).
    #[arg(required = true, value_name = "DIR")]
    parts: Vec<PathBuf>,
    /// Folder for the joined sweep.csv and the SVG plots.
    #[arg(long)]
    out: PathBuf,
}

/// One part as read from its folder.
struct Part {
    dir: PathBuf,
    shard: Shard,
    points: usize,
    /// Where the base design came from (`built-in Table 4`, a preset's path), for the plots.
    base: String,
    sweep: Value,
    rows: Vec<Row>,
}

pub(super) fn run(args: &Args) -> anyhow::Result<ExitCode> {
    check_out_folder(&args.out)?;
    let started = Instant::now();
    let parts = args
        .parts
        .iter()
        .map(|d| read_part(d))
        .collect::<Result<Vec<Part>, InputError>>()?;
    let (axes, design, size, chain) = sweep_of(&parts[0])?;
    let rows = join(&parts, &axes, chain)?;
    let banded = !parts[0].sweep["uncertainty"].is_null();
    let _lock = super::lock::hold(&args.out)?;
    let subtitle = base_caption(&parts[0].base, &design, &axes);
    let files = whole_files(&axes, &rows, size, banded, &subtitle)?;
    let written = write_outputs(&args.out, files)?;
    let extra = [("merged", Value::from(args.parts.len()))];
    crate::provenance::write(&args.out, &crate::provenance::record(None, &design, &extra))?;
    report(&rows, started.elapsed().as_secs_f64(), &written, false)
}

/// Reads a part's shard.json and sweep.csv; the error names the file.
fn read_part(dir: &Path) -> Result<Part, InputError> {
    let file = dir.join(SHARD_FILE);
    let name = cut(&file.display().to_string());
    let bad = |m: String| InputError(format!("{name}: {m}"));
    let text = crate::files::read_file(&file).map_err(|e| {
        bad(format!(
            "cannot read ({e}); is {} a part of `sweep --shard`?",
            dir.display()
        ))
    })?;
    let v: Value = serde_json::from_slice(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
    let count = |k: &str| {
        v[k].as_u64()
            .map(|n| n as usize)
            .ok_or_else(|| bad(format!("`{k}` must be a whole number")))
    };
    let shard = Shard::parse(&format!("{}/{}", count("shard")?, count("of")?))
        .map_err(|e| bad(e.to_string()))?;
    let csv_file = dir.join("sweep.csv");
    let bytes = crate::files::read_file(&csv_file)
        .map_err(|e| InputError(format!("{}: cannot read: {e}", csv_file.display())))?;
    let part = Part {
        dir: dir.to_path_buf(),
        shard,
        points: count("points")?,
        base: v["base"]
            .as_str()
            .ok_or_else(|| bad("`base` must be a string".into()))?
            .to_string(),
        sweep: v["sweep"].clone(),
        rows: Vec::new(),
    };
    let (axes, design, ..) = sweep_of(&part)?;
    let provenance_file = dir.join(crate::provenance::FILE);
    let provenance = std::fs::read_to_string(&provenance_file)
        .map_err(|e| InputError(format!("{}: cannot read: {e}", provenance_file.display())))?;
    check::provenance(&provenance_file, &provenance, &part.sweep)?;
    let banded = !part.sweep["uncertainty"].is_null();
    let rows = from_csv(&axes, &bytes, banded).map_err(|e| match e {
        SweepError::Csv { line, message } => {
            InputError(format!("{}:{line}: {message}", csv_file.display()))
        }
        other => InputError(format!("{}: {other}", csv_file.display())),
    })?;
    check::rows(&csv_file, &axes, &design, &rows)?;
    Ok(Part { rows, ..part })
}

/// What a part records of its sweep: the axes, the base design, the plot size and the points
/// per warm-start chain.
type SweepOf = (Vec<Axis>, Design, (u32, u32), usize);

/// The axes, base design, plot size and chain length a part records.
fn sweep_of(part: &Part) -> Result<SweepOf, InputError> {
    let bad = || {
        InputError(format!(
            "{}: `sweep` is damaged",
            part.dir.join(SHARD_FILE).display()
        ))
    };
    let axes = part.sweep["axes"]
        .as_array()
        .ok_or_else(bad)?
        .iter()
        .map(|a| {
            let values: Option<Vec<f64>> =
                a["values"].as_array()?.iter().map(Value::as_f64).collect();
            Axis::list(a["key"].as_str()?, values?).ok()
        })
        .collect::<Option<Vec<Axis>>>()
        .ok_or_else(bad)?;
    let mut design = Design::table4();
    for (key, value) in part.sweep["settings"].as_object().ok_or_else(bad)? {
        let v = value.as_f64().ok_or_else(bad)?;
        design.set(key, v).map_err(|_| bad())?;
    }
    let size = part.sweep["size"].as_array().ok_or_else(bad)?;
    let side = |i: usize| {
        size.get(i)
            .and_then(Value::as_u64)
            .and_then(|n| u32::try_from(n).ok())
    };
    let size = (side(0).ok_or_else(bad)?, side(1).ok_or_else(bad)?);
    let chain = part.sweep["chain"]
        .as_u64()
        .and_then(|n| usize::try_from(n).ok())
        .filter(|&n| n >= 1)
        .ok_or_else(bad)?;
    // The record must be what `sweep` writes for these, so nothing in it is ignored.
    if identity(&axes, &design, size, &part.sweep["uncertainty"], chain) != part.sweep {
        return Err(bad());
    }
    Ok((axes, design, size, chain))
}

/// The rows of the whole grid, in order, from parts that are exactly the N parts of one sweep.
fn join(parts: &[Part], axes: &[Axis], chain: usize) -> Result<Vec<Row>, InputError> {
    let first = &parts[0];
    let n = first.shard.count;
    let mut by_index: Vec<Option<&Part>> = vec![None; n];
    for p in parts {
        let name = p.dir.display();
        if p.sweep != first.sweep || p.shard.count != n || p.points != first.points {
            return Err(InputError(format!(
                "{name} is a part of another sweep than {} (axes, settings or part count differ)",
                first.dir.display()
            )));
        }
        let slot = &mut by_index[p.shard.index - 1];
        if let Some(other) = slot {
            return Err(InputError(format!(
                "part {}/{n} is given twice: {} and {name}",
                p.shard.index,
                other.dir.display()
            )));
        }
        *slot = Some(p);
    }
    let missing: Vec<String> = (1..=n)
        .filter(|i| by_index[i - 1].is_none())
        .map(|i| format!("{i}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(InputError(format!("parts missing: {}", missing.join(", "))));
    }
    let grid = grid(axes);
    if grid.len() != first.points {
        return Err(InputError(format!(
            "{}: the grid has {} points, not {}",
            first.dir.display(),
            grid.len(),
            first.points
        )));
    }
    // Each part's rows are its chains' points in order: place them at their grid positions.
    let mut rows: Vec<Option<(&Part, usize, &Row)>> = vec![None; grid.len()];
    for p in by_index.into_iter().flatten() {
        let positions = part_positions(axes, chain, Some(p.shard));
        if p.rows.len() != positions.len() {
            return Err(InputError(format!(
                "{}/sweep.csv: {} rows, part {}/{n} of {} points has {}",
                p.dir.display(),
                p.rows.len(),
                p.shard.index,
                grid.len(),
                positions.len()
            )));
        }
        for (j, (k, row)) in positions.into_iter().zip(&p.rows).enumerate() {
            rows[k] = Some((p, j, row));
        }
    }
    grid.iter()
        .zip(rows)
        .enumerate()
        .map(|(k, (values, slot))| {
            // The parts' positions partition the grid (tests/scaleout.rs); a gap is still an
            // error, never a panic.
            let Some((p, j, row)) = slot else {
                return Err(InputError(format!(
                    "no part holds the grid's point {}",
                    k + 1
                )));
            };
            if let Some(i) = (0..axes.len()).find(|&i| row.values[i] != values[i]) {
                // Line j + 2: the header is line 1.
                return Err(InputError(format!(
                    "{}/sweep.csv:{}: column `{}`: {} is not the grid's point {} ({})",
                    p.dir.display(),
                    j + 2,
                    axes[i].key,
                    short_number(row.values[i]),
                    k + 1,
                    short_number(values[i])
                )));
            }
            Ok(row.clone())
        })
        .collect()
}
