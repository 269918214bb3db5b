//! Measured data for `fit`: a CSV whose header names preset keys (each row's design) and
//! measured figures (with optional `_sd`), each optionally with a unit (`amplitude_V`,
//! `mean_velocity_mm_per_s`). Every value is held in SI; every refusal names the row, the line
//! and the column.

use super::FitError;
use stickslip_engine::figures::{figure, Fig, Figure};
use stickslip_engine::model::text::cut;
use stickslip_engine::model::units::{Quantity, Unit};
use stickslip_engine::model::{spec, Design, ParamSpec, Section};

/// The figures a rig can measure and a fit can compare with the model, in report order.
pub const MEASURABLE: [&str; 3] = [
    Fig::MeanVelocity.key(),
    Fig::MeanPower.key(),
    Fig::MinNormalForce.key(),
];

/// The suffix of a standard-deviation column (`mean_velocity_sd`).
pub const SD_SUFFIX: &str = "_sd";

/// How a header writes `/` in a unit (`mm_per_s` is `mm/s`), since `/` is awkward in a name.
pub const PER: &str = "_per_";

/// What a column holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Role {
    /// A preset key that sets each row's design.
    Input(&'static ParamSpec),
    /// A measured figure.
    Measured(&'static Figure),
    /// The standard deviation of a measured figure.
    Sd(&'static Figure),
}

/// One column: its header as written, what it holds and the unit of a bare cell.
#[derive(Clone, Debug)]
pub struct Column {
    /// The header as written.
    pub header: String,
    /// What it holds.
    pub role: Role,
    /// The unit a bare number in it is in (from the header; SI without one).
    pub unit: Unit,
}

/// One measured figure with each row's value and standard deviation (SI).
#[derive(Clone, Debug)]
pub struct Series {
    /// The figure.
    pub figure: &'static Figure,
    /// Measured value per row.
    pub values: Vec<f64>,
    /// Standard deviation per row, when the data give one.
    pub sd: Option<Vec<f64>>,
}

/// The data of a fit, checked.
#[derive(Clone, Debug)]
pub struct Dataset {
    /// Where it came from, for messages.
    pub source_name: String,
    /// The input keys, in column order.
    pub inputs: Vec<&'static ParamSpec>,
    /// Each row's input values (SI), in the order of `inputs`.
    pub rows: Vec<Vec<f64>>,
    /// The measured figures, in column order.
    pub measured: Vec<Series>,
}

impl Dataset {
    /// The design of row `i`: `base` with the row's inputs (checked when read).
    pub fn design(&self, base: &Design, i: usize) -> Design {
        let mut d = *base;
        for (p, &v) in self.inputs.iter().zip(&self.rows[i]) {
            let _ = p.set(&mut d, v);
        }
        d
    }

    /// Whether each measured figure comes with its standard deviation.
    pub fn has_sd(&self) -> bool {
        self.measured.iter().all(|s| s.sd.is_some())
    }
}

/// The unit a header's suffix names for `quantity` (`mm_per_s` → mm/s), if any.
fn header_unit(quantity: Quantity, suffix: &str) -> Option<Unit> {
    let symbol = suffix.replace(PER, "/");
    quantity
        .units()
        .iter()
        .copied()
        .find(|u| u.symbol == symbol)
}

/// What a header name (without a unit) is, if anything.
fn role_of(name: &str) -> Option<Role> {
    let measurable = |k: &str| MEASURABLE.contains(&k).then(|| figure(k)).flatten();
    if let Some(f) = measurable(name) {
        return Some(Role::Measured(f));
    }
    if let Some(f) = name.strip_suffix(SD_SUFFIX).and_then(measurable) {
        return Some(Role::Sd(f));
    }
    spec(name).map(Role::Input)
}

fn quantity_of(role: Role) -> Quantity {
    match role {
        Role::Input(p) => p.quantity,
        Role::Measured(f) | Role::Sd(f) => f.quantity,
    }
}

/// SI: what a bare number is without a unit in the header.
fn si() -> Unit {
    Quantity::Number.display()
}

/// Reads a header: the whole name, else `NAME_UNIT` split at the first `_` that leaves a known
/// name and one of its quantity's units.
pub fn column(header: &str) -> Result<Column, FitError> {
    let h = header.trim();
    if let Some(role) = role_of(h) {
        return Ok(Column {
            header: h.into(),
            role,
            unit: si(),
        });
    }
    for (i, _) in h.match_indices('_') {
        let Some(role) = role_of(&h[..i]) else {
            continue;
        };
        if let Some(unit) = header_unit(quantity_of(role), &h[i + 1..]) {
            return Ok(Column {
                header: h.into(),
                role,
                unit,
            });
        }
    }
    Err(FitError::UnknownColumn { header: h.into() })
}

/// A bad cell or row: the message names the row (1-based data row), its line and the column.
fn at(row: usize, line: u64, column: &str, message: &str) -> String {
    format!(
        "row {row} (line {line}), column `{}`: {message}",
        cut(column)
    )
}

/// Reads data from CSV text; `base` is the design the rows are set on, to check them.
pub fn read(text: &str, source_name: &str, base: &Design) -> Result<Dataset, FitError> {
    let named = |message: String| FitError::Data {
        source_name: source_name.into(),
        message,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        // A spreadsheet's byte-order mark is not part of the first column's name.
        .from_reader(text.trim_start_matches('\u{feff}').as_bytes());
    let headers = reader
        .headers()
        .map_err(|e| named(format!("cannot read the header: {e}")))?
        .clone();
    let columns = headers
        .iter()
        .map(column)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|m| named(format!("line 1: {m}")))?;
    check_columns(&columns).map_err(|m| named(format!("line 1: {m}")))?;
    let mut cells: Vec<Vec<f64>> = vec![Vec::new(); columns.len()];
    for (i, record) in reader.records().enumerate() {
        let record = record.map_err(|e| named(format!("row {}: {e}", i + 1)))?;
        let line = record.position().map_or(0, |p| p.line());
        let values = parse_row(&record, &columns, i + 1, line, base).map_err(named)?;
        for (c, v) in cells.iter_mut().zip(values) {
            c.push(v);
        }
    }
    if cells.first().is_none_or(Vec::is_empty) {
        return Err(named("no data rows".into()));
    }
    Ok(assemble(source_name, &columns, cells))
}

/// One record's values (SI), each checked: a number, finite, a key's range, an sd above 0.
fn parse_row(
    record: &csv::StringRecord,
    columns: &[Column],
    row: usize,
    line: u64,
    base: &Design,
) -> Result<Vec<f64>, String> {
    if record.len() != columns.len() {
        return Err(format!(
            "row {row} (line {line}): {} cells, the header has {}",
            record.len(),
            columns.len()
        ));
    }
    let mut design = *base;
    let mut out = Vec::with_capacity(columns.len());
    for (cell, c) in record.iter().zip(columns) {
        let bad = |m: &str| at(row, line, &c.header, m);
        let v = quantity_of(c.role)
            .parse(cell, c.unit)
            .map_err(|e| bad(&e.to_string()))?;
        if !v.is_finite() {
            return Err(bad(&format!("`{}` is not a finite number", cut(cell))));
        }
        match c.role {
            Role::Input(p) => p.set(&mut design, v).map_err(|e| bad(&e.to_string()))?,
            Role::Sd(_) if v <= 0.0 => {
                return Err(bad(&format!(
                    "a standard deviation must be above 0, got `{}`",
                    cut(cell)
                )))
            }
            _ => {}
        }
        out.push(v);
    }
    design
        .check_consistency()
        .map_err(|e| format!("row {row} (line {line}): {e}"))?;
    Ok(out)
}

/// Refuses repeated columns, no measured column, an sd without its figure, and several measured
/// figures without their sds (their units differ, so equal weights would mean nothing).
fn check_columns(columns: &[Column]) -> Result<(), String> {
    let key = |r: Role| match r {
        Role::Input(p) => p.key.to_string(),
        Role::Measured(f) => f.key.to_string(),
        Role::Sd(f) => format!("{}{SD_SUFFIX}", f.key),
    };
    for (i, c) in columns.iter().enumerate() {
        if let Some(d) = columns[..i].iter().find(|d| key(d.role) == key(c.role)) {
            return Err(format!(
                "columns `{}` and `{}` both give `{}`",
                cut(&d.header),
                cut(&c.header),
                key(c.role)
            ));
        }
    }
    check_measured(columns)
}

/// Refuses no measured column, an sd without its figure, and several figures without sds.
fn check_measured(columns: &[Column]) -> Result<(), String> {
    let measured: Vec<&Figure> = columns
        .iter()
        .filter_map(|c| match c.role {
            Role::Measured(f) => Some(f),
            _ => None,
        })
        .collect();
    if measured.is_empty() {
        return Err(format!(
            "no measurement column: give at least one of {} (SI, or with a unit: \
             mean_velocity_mm_per_s)",
            MEASURABLE.join(", ")
        ));
    }
    let has_sd = |f: &'static Figure| columns.iter().any(|c| c.role == Role::Sd(f));
    for c in columns {
        if let Role::Sd(f) = c.role {
            if !measured.contains(&f) {
                return Err(format!(
                    "`{}` without its measurement `{}`",
                    cut(&c.header),
                    f.key
                ));
            }
        }
    }
    if measured.len() > 1 && !measured.iter().all(|f| has_sd(f)) {
        return Err(format!(
            "several measured figures ({}) need each its `{SD_SUFFIX}` column: their units \
             differ, so they cannot share one weight",
            measured
                .iter()
                .map(|f| f.key)
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    Ok(())
}

/// The columns' values sorted into inputs and measured series.
fn assemble(source_name: &str, columns: &[Column], cells: Vec<Vec<f64>>) -> Dataset {
    let n = cells[0].len();
    let mut inputs = Vec::new();
    let mut input_cols = Vec::new();
    let mut measured: Vec<Series> = Vec::new();
    for (c, values) in columns.iter().zip(&cells) {
        if let Role::Input(p) = c.role {
            inputs.push(p);
            input_cols.push(values);
        }
        if let Role::Measured(f) = c.role {
            let sd = columns
                .iter()
                .zip(&cells)
                .find(|(s, _)| s.role == Role::Sd(f))
                .map(|(_, v)| v.clone());
            measured.push(Series {
                figure: f,
                values: values.clone(),
                sd,
            });
        }
    }
    let rows = (0..n)
        .map(|i| input_cols.iter().map(|c| c[i]).collect())
        .collect();
    Dataset {
        source_name: source_name.into(),
        inputs,
        rows,
        measured,
    }
}

/// Whether a key may be fitted: a real-valued key of the robot or its drive.
pub fn fittable(p: &ParamSpec) -> Result<(), FitError> {
    if !matches!(p.section, Section::Robot | Section::Drive) {
        return Err(FitError::NotFittable {
            key: p.key,
            section: p.section,
        });
    }
    if p.kind.is_whole() {
        return Err(FitError::Whole { key: p.key });
    }
    Ok(())
}
