//! The paper's sweeps (Sections 5 and 6): vary one or two keys around a fixed design and
//! evaluate every point, in order. Points run in chains of [`CHAIN`] neighbours along the last
//! axis, each starting from its own steady guess plus what the dynamics made of the
//! one before's (its steady state less its guess); the chains run in parallel.
//! Results are deterministic whatever the thread count or the sharding, since the chains are
//! fixed by the grid alone.

use crate::robust::{self, RobustError, RobustFigures, Uncertainty};
use rayon::prelude::*;
use std::ops::Range;
use stickslip_engine::dynamics::{steady_guess, Start, State};
use stickslip_engine::figures::Fig;
use stickslip_engine::metrics::{evaluate_keeping_state, EvalError, Evaluation};
use stickslip_engine::model::text::cut;
use stickslip_engine::model::{Design, KeyError, ValueError};

/// Why an axis, a part or a sweep.csv is refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SweepError {
    /// An unknown key, or a point's value its key refuses.
    #[error(transparent)]
    Key(#[from] KeyError),
    /// A range with an infinite or NaN end.
    #[error("the range of `{key}` must be finite")]
    RangeNotFinite {
        /// The key as given.
        key: String,
    },
    /// A range whose start is not below its end.
    #[error("the range of `{key}` is empty: --from {from} must be below --to {to}")]
    RangeEmpty {
        /// The key as given.
        key: String,
        /// Start.
        from: f64,
        /// End.
        to: f64,
    },
    /// Fewer than 2 steps.
    #[error("--steps {0}: a sweep needs at least 2 steps")]
    TooFewSteps(usize),
    /// More than [`MAX_STEPS`].
    #[error("--steps {0}: at most 100000")]
    TooManySteps(usize),
    /// A value the key's range refuses.
    #[error("`{key}` {error}")]
    Value {
        /// The key as given.
        key: String,
        /// Why.
        error: ValueError,
    },
    /// A list of no values.
    #[error("no values given for `{key}`")]
    NoValues {
        /// The key as given.
        key: String,
    },
    /// Not `I/N` with 1 ≤ I ≤ N ≤ [`MAX_SHARDS`].
    #[error(
        "--shard {}: must be I/N with 1 <= I <= N <= {MAX_SHARDS}, e.g. 2/4",
        cut(text)
    )]
    Shard {
        /// What was given.
        text: String,
    },
    /// A line of sweep.csv that [`to_csv`] does not write (line 1 is the header).
    #[error("line {line}: {message}")]
    Csv {
        /// The line.
        line: usize,
        /// What is wrong with it (and in which column).
        message: String,
    },
}

into_string!(SweepError);

/// Most steps of a linear axis.
pub const MAX_STEPS: usize = 100_000;

/// One swept axis: a preset key and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Preset key.
    pub key: String,
    /// Values in SI units.
    pub values: Vec<f64>,
}

impl Axis {
    /// `steps` evenly spaced values from `from` to `to` inclusive, checked against the key.
    pub fn linear(key: &str, from: f64, to: f64, steps: usize) -> Result<Self, SweepError> {
        let s = stickslip_engine::model::spec_or_error(key)?;
        let key = key.to_string();
        if !(from.is_finite() && to.is_finite()) {
            return Err(SweepError::RangeNotFinite { key });
        }
        if from >= to {
            return Err(SweepError::RangeEmpty { key, from, to });
        }
        if steps < 2 {
            return Err(SweepError::TooFewSteps(steps));
        }
        if steps > MAX_STEPS {
            return Err(SweepError::TooManySteps(steps));
        }
        let values: Vec<f64> = (0..steps)
            .map(|i| from + (to - from) * i as f64 / (steps - 1) as f64)
            .collect();
        for v in [from, to] {
            s.check(v).map_err(|error| SweepError::Value {
                key: key.clone(),
                error,
            })?;
        }
        Ok(Axis {
            key: s.key.to_string(),
            values,
        })
    }

    /// Given values, checked against the key.
    pub fn list(key: &str, values: Vec<f64>) -> Result<Self, SweepError> {
        let s = stickslip_engine::model::spec_or_error(key)?;
        let key = key.to_string();
        if values.is_empty() {
            return Err(SweepError::NoValues { key });
        }
        for &v in &values {
            s.check(v).map_err(|error| SweepError::Value {
                key: key.clone(),
                error,
            })?;
        }
        Ok(Axis {
            key: s.key.to_string(),
            values,
        })
    }
}

/// One evaluated point: the swept values (in axis order) and the figures.
#[derive(Clone, Debug)]
pub struct Point {
    /// The values of the axes at this point.
    pub values: Vec<f64>,
    /// What the simulation gave, or why it failed.
    pub result: Result<Evaluation, String>,
}

/// The points of the grid of `axes`, the last axis varying fastest.
pub fn grid(axes: &[Axis]) -> Vec<Vec<f64>> {
    let mut grid: Vec<Vec<f64>> = vec![Vec::new()];
    for axis in axes {
        grid = grid
            .into_iter()
            .flat_map(|prefix| {
                axis.values.iter().map(move |&v| {
                    let mut p = prefix.clone();
                    p.push(v);
                    p
                })
            })
            .collect();
    }
    grid
}

/// Points of a warm-start chain: a run of consecutive points along the last axis, each
/// starting from the one before's steady state, carried as its deviation from the steady
/// guess ([`evaluate_warm`]); the first starts from the guess alone.
/// A fixed length, so that the chains, and with them every result, are the same whatever the
/// thread count or the parts a sweep is split into; 8 keeps 7 points in 8 warm and gives even a
/// one-axis sweep of 31 points 4 chains to run in parallel.
pub const CHAIN: usize = 8;

/// How the points of a sweep start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Starts {
    /// In chains of [`CHAIN`] points, each from its neighbour's steady state (as a deviation
    /// from the steady guess).
    Warm,
    /// Every point from the steady guess (`--cold`, the baseline): chains of one point.
    Cold,
}

impl Starts {
    /// Points per chain.
    pub fn chain(self) -> usize {
        match self {
            Starts::Warm => CHAIN,
            Starts::Cold => 1,
        }
    }
}

/// The chains of the grid of `axes` as ranges of grid positions, in grid order: runs of at
/// most `chain` consecutive points along the last axis, never across a line of it.
pub fn chains(axes: &[Axis], chain: usize) -> Vec<Range<usize>> {
    let line = axes.last().map_or(1, |a| a.values.len()).max(1);
    let total: usize = axes.iter().map(|a| a.values.len()).product();
    let chain = chain.max(1);
    (0..total)
        .step_by(line)
        .flat_map(|start| {
            (start..start + line)
                .step_by(chain)
                .map(move |s| s..(s + chain).min(start + line))
        })
        .collect()
}

/// The `index`-th (1-based) of `count` interleaved parts of a grid: the chains whose number
/// `c` has `c % count == index - 1`, so every part gets a share of slow and fast designs and
/// every chain is computed whole, as in the unsharded run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which part, 1 to `count`.
    pub index: usize,
    /// How many parts.
    pub count: usize,
}

/// Most parts a sweep is split into.
pub const MAX_SHARDS: usize = 100_000;

impl Shard {
    /// Reads `I/N` (1 ≤ I ≤ N ≤ [`MAX_SHARDS`]).
    pub fn parse(text: &str) -> Result<Shard, SweepError> {
        let parsed = text
            .split_once('/')
            .and_then(|(i, n)| Some((i.trim().parse().ok()?, n.trim().parse().ok()?)));
        match parsed {
            Some((index, count)) if 1 <= index && index <= count && count <= MAX_SHARDS => {
                Ok(Shard { index, count })
            }
            _ => Err(SweepError::Shard { text: text.into() }),
        }
    }

    /// Whether the `c`-th chain (0-based) is in this part.
    pub fn holds(&self, c: usize) -> bool {
        c % self.count == self.index - 1
    }
}

/// The chains of one part of the grid (all of them for `None`), in grid order.
pub fn part_chains(axes: &[Axis], chain: usize, shard: Option<Shard>) -> Vec<Range<usize>> {
    chains(axes, chain)
        .into_iter()
        .enumerate()
        .filter(|(c, _)| shard.is_none_or(|s| s.holds(*c)))
        .map(|(_, r)| r)
        .collect()
}

/// The grid positions of one part's points (all for `None`), in the order of its rows.
pub fn part_positions(axes: &[Axis], chain: usize, shard: Option<Shard>) -> Vec<usize> {
    part_chains(axes, chain, shard)
        .into_iter()
        .flatten()
        .collect()
}

/// Evaluates the grid of `axes` (the last axis varies fastest) around `base` with warm
/// starts; `progress` is called once per finished point, from any thread.
pub fn run(base: &Design, axes: &[Axis], progress: &(dyn Fn() + Sync)) -> Vec<Point> {
    let options = Options {
        shard: None,
        uncertainty: None,
        starts: Starts::Warm,
    };
    run_points(base, axes, &options, progress)
        .into_iter()
        .map(|(values, result)| Point {
            values,
            result: result.map(|(e, _)| e),
        })
        .collect()
}

/// What a sweep run computes besides its grid.
#[derive(Clone, Copy, Debug)]
pub struct Options<'a> {
    /// One part of the grid, or all of it.
    pub shard: Option<Shard>,
    /// The robust band of each point under this uncertainty.
    pub uncertainty: Option<&'a Uncertainty>,
    /// Warm chains or cold points.
    pub starts: Starts,
}

/// The rows of sweep.csv for one part of the grid, with the robust band of each point under
/// the options' uncertainty; a point whose robust figures fail is a failed row.
pub fn run_rows(
    base: &Design,
    axes: &[Axis],
    options: &Options,
    progress: &(dyn Fn() + Sync),
) -> Vec<Row> {
    run_points(base, axes, options, progress)
        .into_iter()
        .map(|(values, result)| Row {
            values,
            result: result.map(|(e, band)| RowFigures {
                band,
                ..RowFigures::of(&e)
            }),
        })
        .collect()
}

/// A point's evaluation and robust band, or why it failed.
type PointResult = Result<(Evaluation, Option<RowBand>), String>;

/// The part's points in grid order: its chains run in parallel, each chain's points in turn.
fn run_points(
    base: &Design,
    axes: &[Axis],
    options: &Options,
    progress: &(dyn Fn() + Sync),
) -> Vec<(Vec<f64>, PointResult)> {
    let grid = grid(axes);
    let chains = part_chains(axes, options.starts.chain(), options.shard);
    let done: Vec<Vec<(Vec<f64>, PointResult)>> = chains
        .into_par_iter()
        .map(|range| {
            let mut warm = Warm::default();
            grid[range]
                .iter()
                .map(|values| {
                    let result = point_design(base, axes, values)
                        .map_err(|e| e.to_string())
                        .and_then(|d| warm.evaluate(&d, options.uncertainty));
                    progress();
                    (values.clone(), result)
                })
                .collect()
        })
        .collect();
    done.into_iter().flatten().collect()
}

/// The steady states a chain's next point starts from: the nominal design's, and each robust
/// sample's (the same sample at the previous point; `None` where it failed or at the start).
#[derive(Default)]
struct Warm {
    nominal: Option<State>,
    samples: Vec<Option<State>>,
}

impl Warm {
    /// Evaluates `design` (and its band under `uncertainty`) from the kept states, keeping the
    /// new ones.
    fn evaluate(&mut self, design: &Design, uncertainty: Option<&Uncertainty>) -> PointResult {
        let e = evaluate_warm(design, &mut self.nominal).map_err(|e| e.to_string())?;
        let Some(u) = uncertainty else {
            return Ok((e, None));
        };
        let designs = u
            .designs(design)
            .map_err(|e| format!("robust figures: {}", RobustError::Samples(e)))?;
        self.samples.resize(designs.len(), None);
        let results: Vec<Result<Evaluation, EvalError>> = designs
            .par_iter()
            .zip(self.samples.par_iter_mut())
            .map(|(d, state)| evaluate_warm(d, state))
            .collect();
        let separation = (u.separation_probability(design))
            .map_err(|e| format!("robust figures: {}", RobustError::Samples(e)))?;
        let band =
            robust::summarise(&results, separation).map_err(|e| format!("robust figures: {e}"))?;
        Ok((e, Some(RowBand::of(&band))))
    }
}

/// Evaluates `design` from the steady guess plus `deviation`, what the dynamics made of
/// the previous point's guess (the guess alone for `None`), and replaces `deviation` by this
/// point's, or by `None` when the evaluation fails. Carrying the deviation rather than the state
/// lets the guessed part follow the design: a phase step turns the whole orbit, which
/// the neighbour's state does not, and the guess does exactly.
fn evaluate_warm(design: &Design, deviation: &mut Option<State>) -> Result<Evaluation, EvalError> {
    let guess = steady_guess(design);
    let start = deviation.map_or(Start::SteadyGuess, |dz| Start::From(guess + dz));
    let result = evaluate_keeping_state(design, start);
    *deviation = result.as_ref().ok().map(|(_, z)| z - guess);
    result.map(|(e, _)| e)
}

/// `base` with the axes' keys set to a point's values.
pub fn point_design(base: &Design, axes: &[Axis], values: &[f64]) -> Result<Design, KeyError> {
    let mut d = *base;
    for (axis, &v) in axes.iter().zip(values) {
        d.set(&axis.key, v)?;
    }
    Ok(d)
}

/// The figures of the band around a sweep's curves.
pub const BAND_FIGURES: [Fig; 3] = [Fig::MeanVelocity, Fig::MeanPower, Fig::MinNormalForce];
/// The statistics of each band figure in sweep.csv, in column order.
pub const BAND_STATS: [&str; 3] = ["mean", "p05", "p95"];

/// A row's robust columns: [`BAND_STATS`] of each of [`BAND_FIGURES`], and the separation
/// probability.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowBand {
    /// `stats[figure][stat]`, SI.
    pub stats: [[f64; 3]; 3],
    /// Share of the sampled robots that lift off.
    pub separation_probability: f64,
}

impl RowBand {
    fn of(r: &RobustFigures) -> RowBand {
        let stats = BAND_FIGURES.map(|f| {
            let s = r.stats(f).expect("band figures are robust figures");
            BAND_STATS.map(|n| s.get(n).expect("band statistics are statistics"))
        });
        RowBand {
            stats,
            separation_probability: r.separation_probability,
        }
    }

    /// A figure's statistic by name.
    pub fn get(&self, figure: Fig, stat: &str) -> Option<f64> {
        let f = BAND_FIGURES.iter().position(|k| *k == figure)?;
        let s = BAND_STATS.iter().position(|k| *k == stat)?;
        Some(self.stats[f][s])
    }
}

/// The robust columns of a banded sweep.csv, after `error`.
pub fn band_columns() -> Vec<String> {
    let mut out: Vec<String> = BAND_FIGURES
        .iter()
        .flat_map(|f| BAND_STATS.iter().map(move |s| format!("{}_{s}", f.key())))
        .collect();
    out.push("separation_probability".into());
    out
}

/// The figures of a sweep's row: what sweep.csv holds and the plots draw (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowFigures {
    /// v̄ (m/s).
    pub mean_velocity: f64,
    /// P̄ friction (W).
    pub mean_power: f64,
    /// N_min (N).
    pub min_normal_force: f64,
    /// Whether the robot lifts off.
    pub separated: bool,
    /// Drive periods the nominal design took to settle: fewer from a warm start.
    pub settle_periods: u64,
    /// The robust columns, in a sweep under uncertainty.
    pub band: Option<RowBand>,
}

impl RowFigures {
    fn of(e: &Evaluation) -> RowFigures {
        RowFigures {
            mean_velocity: e.mean_velocity,
            mean_power: e.mean_power,
            min_normal_force: e.min_normal_force,
            separated: e.separated,
            settle_periods: e.settle_periods,
            band: None,
        }
    }
}

/// One row of sweep.csv: the swept values and the figures, or why the point failed.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The values of the axes at this point.
    pub values: Vec<f64>,
    /// The figures, or why the simulation failed.
    pub result: Result<RowFigures, String>,
}

impl From<&Point> for Row {
    fn from(p: &Point) -> Row {
        Row {
            values: p.values.clone(),
            result: p.result.as_ref().map_err(String::clone).map(RowFigures::of),
        }
    }
}

/// The figure columns of sweep.csv, after the swept keys.
pub const FIGURE_COLUMNS: [&str; 6] = [
    Fig::MeanVelocity.key(),
    Fig::MeanPower.key(),
    Fig::MinNormalForce.key(),
    Fig::Separated.key(),
    "settle_periods",
    "error",
];

/// The sweep as CSV: the swept keys, then `mean_velocity`, `mean_power`, `min_normal_force`,
/// `separated` (SI units), `settle_periods` (drive periods the point took to settle), and
/// `error`: empty for an evaluated point; for a failed one, why it
/// failed, with the figures left empty (never NaN). Numbers are written in their shortest
/// exact form, so [`from_csv`] reads back the same values. A `banded` sweep (under
/// uncertainty) adds [`band_columns`], empty for a failed point.
pub fn to_csv(axes: &[Axis], rows: &[Row], banded: bool) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let header = header(axes, banded);
    w.write_record(&header)?;
    for p in rows {
        let mut row: Vec<String> = p.values.iter().map(|v| format!("{v:e}")).collect();
        match &p.result {
            Ok(e) => {
                row.extend([
                    format!("{:e}", e.mean_velocity),
                    format!("{:e}", e.mean_power),
                    format!("{:e}", e.min_normal_force),
                    e.separated.to_string(),
                    e.settle_periods.to_string(),
                    String::new(),
                ]);
                if let Some(b) = e.band.filter(|_| banded) {
                    row.extend(b.stats.iter().flatten().map(|v| format!("{v:e}")));
                    row.push(format!("{:e}", b.separation_probability));
                }
            }
            Err(why) => {
                row.extend(["", "", "", "", ""].map(String::from));
                row.push(why.clone());
            }
        }
        // A failed point's band cells are empty too.
        row.resize(header.len(), String::new());
        w.write_record(&row)?;
    }
    w.into_inner().map_err(|e| e.into_error().into())
}

/// The columns of sweep.csv.
fn header(axes: &[Axis], banded: bool) -> Vec<String> {
    let mut header: Vec<String> = axes.iter().map(|a| a.key.clone()).collect();
    header.extend(FIGURE_COLUMNS.map(String::from));
    if banded {
        header.extend(band_columns());
    }
    header
}

/// The rows of a sweep.csv that [`to_csv`] wrote for `axes` (`banded` or not); an error names
/// the line and the column. What `to_csv` never writes is refused, not read as something else:
/// a number that is not finite, a `separated` other than `true` or `false`, a failed point's
/// figure cells not empty.
pub fn from_csv(axes: &[Axis], bytes: &[u8], banded: bool) -> Result<Vec<Row>, SweepError> {
    let at = |line: usize, message: String| SweepError::Csv { line, message };
    let mut r = csv::Reader::from_reader(bytes);
    let expected = header(axes, banded);
    let found = r.headers().map_err(|e| at(1, e.to_string()))?;
    if found.iter().ne(expected.iter().map(String::as_str)) {
        let message = format!("the columns are not {}", expected.join(","));
        return Err(at(1, message));
    }
    let mut rows = Vec::new();
    for (i, record) in r.records().enumerate() {
        let line = i + 2;
        let record = record.map_err(|e| at(line, e.to_string()))?;
        if record.len() != expected.len() {
            let message = format!("{} fields, expected {}", record.len(), expected.len());
            return Err(at(line, message));
        }
        let cells = Cells {
            record: &record,
            header: &expected,
            line,
        };
        rows.push(cells.row(axes.len(), banded)?);
    }
    Ok(rows)
}

/// One record of sweep.csv, read cell by cell; an error names the line and the column.
struct Cells<'a> {
    record: &'a csv::StringRecord,
    header: &'a [String],
    line: usize,
}

impl Cells<'_> {
    /// `what` is wrong with the cell of column `j`.
    fn error(&self, j: usize, what: String) -> SweepError {
        SweepError::Csv {
            line: self.line,
            message: format!("column `{}`: {what}", self.header[j]),
        }
    }

    /// The row, its first `n` cells the swept values.
    fn row(&self, n: usize, banded: bool) -> Result<Row, SweepError> {
        let values = (0..n).map(|j| self.number(j)).collect::<Result<_, _>>()?;
        let why = &self.record[n + 5];
        let result = if why.is_empty() {
            Ok(self.figures(n, banded)?)
        } else {
            self.all_empty_but(n, n + 5)?;
            Err(why.to_string())
        };
        Ok(Row { values, result })
    }

    /// The figures of an evaluated point, whose figures start at column `n`, read in column
    /// order so that the first bad cell is the one named.
    fn figures(&self, n: usize, banded: bool) -> Result<RowFigures, SweepError> {
        let (mean_velocity, mean_power) = (self.number(n)?, self.number(n + 1)?);
        let (min_normal_force, separated) = (self.number(n + 2)?, self.flag(n + 3)?);
        let settle = &self.record[n + 4];
        let settle_periods = settle.parse().map_err(|_| {
            let what = format!("`{}` is not a number of periods", cut(settle));
            self.error(n + 4, what)
        })?;
        let band = if banded {
            let at = |f: usize, s: usize| self.number(n + 6 + 3 * f + s);
            let row = |f| Ok::<_, SweepError>([at(f, 0)?, at(f, 1)?, at(f, 2)?]);
            Some(RowBand {
                stats: [row(0)?, row(1)?, row(2)?],
                separation_probability: self.number(n + 15)?,
            })
        } else {
            None
        };
        Ok(RowFigures {
            mean_velocity,
            mean_power,
            min_normal_force,
            separated,
            settle_periods,
            band,
        })
    }

    /// A finite number: every number [`to_csv`] writes is one.
    fn number(&self, j: usize) -> Result<f64, SweepError> {
        let text = &self.record[j];
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(self.error(j, format!("`{}` is not a finite number", cut(text)))),
            Err(_) => Err(self.error(j, format!("`{}` is not a number", cut(text)))),
        }
    }

    /// `true` or `false`.
    fn flag(&self, j: usize) -> Result<bool, SweepError> {
        match &self.record[j] {
            "true" => Ok(true),
            "false" => Ok(false),
            other => Err(self.error(j, format!("`{}` is neither true nor false", cut(other)))),
        }
    }

    /// A failed point's cells after its swept values are empty, but for its `error` (column `why`).
    fn all_empty_but(&self, n: usize, why: usize) -> Result<(), SweepError> {
        match (n..self.record.len()).find(|&j| j != why && !self.record[j].is_empty()) {
            Some(j) => Err(self.error(
                j,
                "must be empty: the point failed (its `error` is set)".into(),
            )),
            None => Ok(()),
        }
    }
}
