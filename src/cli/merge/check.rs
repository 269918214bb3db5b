//! What `merge` checks of a part beyond the format of its files: that this program and version
//! wrote it, and that every row holds figures a run can give. A part that fails is refused
//! (exit 2) naming its file, line and column, so that a damaged or foreign part never reaches
//! the merged sweep.

use crate::cli::InputError;
use crate::figures::Fig;
use crate::model::text::{cut, short_number};
use crate::sweep::{point_design, Axis, Row, RowBand, RowFigures, BAND_FIGURES, BAND_STATS};
use crate::Design;
use serde_json::Value;
use std::path::Path;

/// How far above the weight on the main contact a row's N_min may lie: by rounding only. In
/// steady state the vertical part is a linear oscillator started on its periodic orbit, so
/// N = (M + mv)·g + mv·v̈ with v̈ of zero mean over the window's whole periods, and the least
/// of its 64 or more samples a period is at most the weight (N_min came out at most 2.6e-16 of
/// the weight above it over 2,984 random designs).
const WEIGHT_ROUNDING: f64 = 1e-9;

/// Refuses a part whose `provenance.json` (`file`, text `text`) is not of this program and
/// version, or not of the part's sweep (`sweep`, from shard.json): results of another version
/// may differ, and the merged sweep would mix them under one provenance.
pub(super) fn provenance(file: &Path, text: &str, sweep: &Value) -> Result<(), InputError> {
    let name = file.display();
    let record: Value =
        serde_json::from_str(text).map_err(|e| InputError(format!("{name}: not JSON: {e}")))?;
    let ours = [
        ("program", crate::provenance::PROGRAM),
        ("version", env!("CARGO_PKG_VERSION")),
    ];
    for (key, want) in ours {
        let found = record[key].as_str();
        if found != Some(want) {
            let found = found.map_or_else(|| "nothing".to_string(), |f| format!("`{}`", cut(f)));
            return Err(InputError(format!(
                "{name}: `{key}` is {found}, not `{want}`: the part was written by another version than this stickslip {}; run it again with this one",
                env!("CARGO_PKG_VERSION")
            )));
        }
    }
    if record["settings"] != sweep["settings"] {
        return Err(InputError(format!(
            "{name}: `settings` are not those of the part's shard.json: the file is of another run"
        )));
    }
    Ok(())
}

/// Refuses a row of `csv_file` (the rows of a part of the sweep of `axes` around `design`)
/// whose figures no run gives, naming its line and column.
pub(super) fn rows(
    csv_file: &Path,
    axes: &[Axis],
    design: &Design,
    rows: &[Row],
) -> Result<(), InputError> {
    for (i, row) in rows.iter().enumerate() {
        let Ok(figures) = &row.result else { continue };
        // As `from_csv` counts: the header is line 1.
        let line = i + 2;
        let at = |what: String| InputError(format!("{}:{line}: {what}", csv_file.display()));
        // The error of a swept value out of its key's range names the key, its column.
        let point = point_design(design, axes, &row.values).map_err(|e| at(e.to_string()))?;
        figures_hold(figures, &point)
            .map_err(|(column, what)| at(format!("column `{column}`: {what}")))?;
    }
    Ok(())
}

/// What every evaluated point's figures keep, whatever the design: `separated` is
/// N_min ≤ 0 (`metrics::measure` sets it so), friction power is never negative (the model's
/// |F·v| at each contact), N_min is at most the weight on the main contact, and the robust band,
/// where there is one, is a band. The error names the column.
fn figures_hold(f: &RowFigures, design: &Design) -> Result<(), (String, String)> {
    let bad = |column: &str, what: String| Err((column.to_string(), what));
    if f.separated != (f.min_normal_force <= 0.0) {
        return bad(
            Fig::Separated.key(),
            format!(
                "`{}` contradicts min_normal_force {} (a run writes true exactly when it is <= 0)",
                f.separated,
                short_number(f.min_normal_force)
            ),
        );
    }
    if f.mean_power < 0.0 {
        return bad(
            Fig::MeanPower.key(),
            format!(
                "{} W is negative: friction power never is",
                short_number(f.mean_power)
            ),
        );
    }
    let r = &design.robot;
    let weight = (r.main_mass + r.vertical_mass) * r.gravity;
    if f.min_normal_force > weight * (1.0 + WEIGHT_ROUNDING) {
        return bad(
            Fig::MinNormalForce.key(),
            format!(
                "{} N is above the weight (M + mv)·g = {} N, which the least normal force never exceeds",
                short_number(f.min_normal_force),
                short_number(weight)
            ),
        );
    }
    f.band.map_or(Ok(()), |b| band_holds(&b))
}

/// A robust band's statistics: p05 at most p95, friction power's never negative (statistics of
/// values that never are), a probability in [0, 1].
fn band_holds(b: &RowBand) -> Result<(), (String, String)> {
    let stat = |figure: Fig, s: &str| b.get(figure, s).unwrap_or(f64::NAN);
    for figure in BAND_FIGURES {
        let (p05, p95) = (stat(figure, "p05"), stat(figure, "p95"));
        let key = figure.key();
        if p05 > p95 {
            let what = format!(
                "{} is above {key}_p95 {}",
                short_number(p05),
                short_number(p95)
            );
            return Err((format!("{key}_p05"), what));
        }
    }
    let power = Fig::MeanPower.key();
    for s in BAND_STATS {
        let v = stat(Fig::MeanPower, s);
        if v < 0.0 {
            let what = format!("{} W is negative: friction power never is", short_number(v));
            return Err((format!("{power}_{s}"), what));
        }
    }
    let p = b.separation_probability;
    if !(0.0..=1.0).contains(&p) {
        let what = format!("{} is not a probability in [0, 1]", short_number(p));
        return Err(("separation_probability".into(), what));
    }
    Ok(())
}
