//! The paper's sweeps (Sections 5 and 6): vary one or two keys around a fixed design and
//! evaluate every point in parallel, in order. Results are deterministic whatever the thread
//! count, since each point is an independent simulation.

use crate::metrics::{evaluate, Evaluation};
use crate::model::{spec, Design};
use rayon::prelude::*;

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
    pub fn linear(key: &str, from: f64, to: f64, steps: usize) -> Result<Self, String> {
        let s = spec(key).ok_or_else(|| crate::model::unknown_key_message(key))?;
        if !(from.is_finite() && to.is_finite()) {
            return Err(format!("the range of `{key}` must be finite"));
        }
        if from >= to {
            return Err(format!(
                "the range of `{key}` is empty: --from {from} must be below --to {to}"
            ));
        }
        if steps < 2 {
            return Err(format!("--steps {steps}: a sweep needs at least 2 steps"));
        }
        if steps > 100_000 {
            return Err(format!("--steps {steps}: at most 100000"));
        }
        let values: Vec<f64> = (0..steps)
            .map(|i| from + (to - from) * i as f64 / (steps - 1) as f64)
            .collect();
        for v in [from, to] {
            s.check(v).map_err(|e| format!("`{key}` {e}"))?;
        }
        Ok(Axis {
            key: s.key.to_string(),
            values,
        })
    }

    /// Given values, checked against the key.
    pub fn list(key: &str, values: Vec<f64>) -> Result<Self, String> {
        let s = spec(key).ok_or_else(|| crate::model::unknown_key_message(key))?;
        if values.is_empty() {
            return Err(format!("no values given for `{key}`"));
        }
        for &v in &values {
            s.check(v).map_err(|e| format!("`{key}` {e}"))?;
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

/// The `index`-th (1-based) of `count` interleaved parts of a grid: the points whose position
/// `k` has `k % count == index - 1`, so every part gets a share of slow and fast designs.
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
    pub fn parse(text: &str) -> Result<Shard, String> {
        let parsed = text
            .split_once('/')
            .and_then(|(i, n)| Some((i.trim().parse().ok()?, n.trim().parse().ok()?)));
        match parsed {
            Some((index, count)) if 1 <= index && index <= count && count <= MAX_SHARDS => {
                Ok(Shard { index, count })
            }
            _ => Err(format!(
                "--shard {}: must be I/N with 1 <= I <= N <= {MAX_SHARDS}, e.g. 2/4",
                crate::model::text::cut(text)
            )),
        }
    }

    /// Whether the grid's `k`-th point (0-based) is in this part.
    pub fn holds(&self, k: usize) -> bool {
        k % self.count == self.index - 1
    }

    /// How many of `total` points this part holds.
    pub fn len(&self, total: usize) -> usize {
        (total + self.count - self.index) / self.count
    }
}

/// Evaluates the grid of `axes` (the last axis varies fastest) around `base`, or only the
/// points of `shard`; `progress` is called once per finished point, from any thread.
pub fn run(base: &Design, axes: &[Axis], progress: &(dyn Fn() + Sync)) -> Vec<Point> {
    run_shard(base, axes, None, progress)
}

/// [`run`] on one part of the grid (all of it for `None`), in grid order.
pub fn run_shard(
    base: &Design,
    axes: &[Axis],
    shard: Option<Shard>,
    progress: &(dyn Fn() + Sync),
) -> Vec<Point> {
    let points: Vec<Vec<f64>> = grid(axes)
        .into_iter()
        .enumerate()
        .filter(|(k, _)| shard.is_none_or(|s| s.holds(*k)))
        .map(|(_, p)| p)
        .collect();
    points
        .into_par_iter()
        .map(|values| {
            let mut d = *base;
            let set: Result<(), String> = axes
                .iter()
                .zip(&values)
                .try_for_each(|(axis, &v)| d.set(&axis.key, v));
            let result = set.and_then(|()| evaluate(&d).map_err(|e| e.to_string()));
            progress();
            Point { values, result }
        })
        .collect()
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
            result: p
                .result
                .as_ref()
                .map_err(String::clone)
                .map(|e| RowFigures {
                    mean_velocity: e.mean_velocity,
                    mean_power: e.mean_power,
                    min_normal_force: e.min_normal_force,
                    separated: e.separated,
                }),
        }
    }
}

/// The figure columns of sweep.csv, after the swept keys.
pub const FIGURE_COLUMNS: [&str; 5] = [
    "mean_velocity",
    "mean_power",
    "min_normal_force",
    "separated",
    "error",
];

/// The sweep as CSV: the swept keys, then `mean_velocity`, `mean_power`, `min_normal_force`,
/// `separated` (SI units), and `error`: empty for an evaluated point; for a failed one, why it
/// failed, with the figures left empty (never NaN). Numbers are written in their shortest
/// exact form, so [`from_csv`] reads back the same values.
pub fn to_csv(axes: &[Axis], rows: &[Row]) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = axes.iter().map(|a| a.key.clone()).collect();
    header.extend(FIGURE_COLUMNS.map(String::from));
    w.write_record(&header)?;
    for p in rows {
        let mut row: Vec<String> = p.values.iter().map(|v| format!("{v:e}")).collect();
        match &p.result {
            Ok(e) => row.extend([
                format!("{:e}", e.mean_velocity),
                format!("{:e}", e.mean_power),
                format!("{:e}", e.min_normal_force),
                e.separated.to_string(),
                String::new(),
            ]),
            Err(why) => {
                row.extend(["", "", "", ""].map(String::from));
                row.push(why.clone());
            }
        }
        w.write_record(&row)?;
    }
    w.into_inner().map_err(|e| e.into_error().into())
}

/// The rows of a sweep.csv that [`to_csv`] wrote for `axes`; an error names the line.
pub fn from_csv(axes: &[Axis], bytes: &[u8]) -> Result<Vec<Row>, String> {
    let mut r = csv::Reader::from_reader(bytes);
    let mut expected: Vec<String> = axes.iter().map(|a| a.key.clone()).collect();
    expected.extend(FIGURE_COLUMNS.map(String::from));
    let header = r.headers().map_err(|e| format!("line 1: {e}"))?;
    if header.iter().ne(expected.iter().map(String::as_str)) {
        return Err(format!(
            "line 1: the columns are not {}",
            expected.join(",")
        ));
    }
    let n = axes.len();
    let mut rows = Vec::new();
    for (i, record) in r.records().enumerate() {
        let line = i + 2;
        let record = record.map_err(|e| format!("line {line}: {e}"))?;
        let number = |j: usize| -> Result<f64, String> {
            record[j].parse().map_err(|_| {
                format!(
                    "line {line}: `{}` is not a number",
                    crate::model::text::cut(&record[j])
                )
            })
        };
        if record.len() != n + FIGURE_COLUMNS.len() {
            return Err(format!(
                "line {line}: {} fields, expected {}",
                record.len(),
                n + 5
            ));
        }
        let values = (0..n).map(number).collect::<Result<Vec<f64>, String>>()?;
        let result = if record[n + 4].is_empty() {
            Ok(RowFigures {
                mean_velocity: number(n)?,
                mean_power: number(n + 1)?,
                min_normal_force: number(n + 2)?,
                separated: record[n + 3] == *"true",
            })
        } else {
            Err(record[n + 4].to_string())
        };
        rows.push(Row { values, result });
    }
    Ok(rows)
}
