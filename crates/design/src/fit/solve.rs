//! Bounded weighted least squares: a Latin hypercube of starts over the bounds, evaluated in
//! parallel, then Levenberg–Marquardt from the best few on central finite-difference Jacobians.
//!
//! Our own LM (on nalgebra) rather than a crate: it is a screen of code, it takes bounds by an
//! active set (a parameter on a bound whose descent points out of the box is held there), and
//! it evaluates each Jacobian's 2·p perturbed points and all their rows as one parallel batch.
//! Parameters are scaled to t ∈ [0, 1] over their bounds, so one step size and one tolerance
//! serve μ (0–1.5) and b (10–1000 N·s/m) alike. A budget of evaluations
//! ([`Settings::max_evaluations`]) can stop the search early, with the best point so far.

use super::data::Dataset;
use super::FitError;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use stickslip_engine::dynamics::CancelFlag;
use stickslip_engine::metrics::{evaluate, evaluate_cancellable};
use stickslip_engine::model::{Design, ParamSpec};

/// Finite-difference step as a share of each parameter's bound range. The steady-state
/// figures carry noise of about `settle_tolerance` (1e-5 relative by default) from where
/// settling stops; a step of 1e-3 of the range moves v̄ by about 1e-3 relative, a hundred
/// times that noise, while the central difference's own error stays of order 1e-6.
pub const FD_STEP: f64 = 1e-3;

/// How near a bound (as a share of the range) a fitted value counts as on it: far below the
/// finite-difference step, so a value there could not be told from the bound itself.
pub const AT_BOUND: f64 = 1e-6;

/// A free parameter and its bounds (SI).
#[derive(Clone, Copy, Debug)]
pub struct Free {
    /// The key.
    pub spec: &'static ParamSpec,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

impl Free {
    /// A free key bounded by its whole allowed range (`--bounds` narrows it).
    pub fn over_range(spec: &'static ParamSpec) -> Free {
        Free {
            spec,
            lo: spec.min,
            hi: spec.max,
        }
    }

    fn value(&self, t: f64) -> f64 {
        self.lo + t * (self.hi - self.lo)
    }
    fn t_of(&self, value: f64) -> f64 {
        ((value - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0)
    }
}

/// How hard to search.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    /// Seed of the Latin hypercube.
    pub seed: u64,
    /// Starts in the hypercube (the prior design is one more).
    pub starts: usize,
    /// How many of the best starts LM refines.
    pub refine: usize,
    /// LM iterations per start at most.
    pub max_iterations: usize,
    /// Simulator evaluations (one row of one point each) the search may spend; `None` for
    /// [`Settings::most_evaluations`], which no search with these settings can exceed.
    pub max_evaluations: Option<u64>,
}

impl Settings {
    /// Defaults for `p` free parameters: 10·p starts (at least 16), the best 3 refined, no
    /// budget below what the search can spend.
    pub fn for_parameters(p: usize, seed: u64) -> Settings {
        Settings {
            seed,
            starts: (10 * p).max(16),
            refine: 3,
            max_iterations: 40,
            max_evaluations: None,
        }
    }

    /// The most evaluations a search with these settings can spend on `p` free parameters and
    /// `rows` rows: the starts and the prior, then per refined start at most `max_iterations`
    /// Jacobians (2·p points) and trial steps: one accepted per iteration, and each rejected
    /// one raises λ tenfold from 1e-3 to past 1e8 (12 times) or undoes an accepted step's
    /// tenfold fall, so at most iterations + 13 rejected (one spare for rounding); then the
    /// final Jacobian. The default budget: a fit left to its own stopping rules never meets it.
    pub fn most_evaluations(&self, p: usize, rows: usize) -> u64 {
        let per_start = self.max_iterations * (2 * p + 2) + 13;
        let points = self.starts + 1 + self.refine.max(1) * per_start + 2 * p;
        (points as u64).saturating_mul(rows as u64)
    }

    /// The least budget a fit can work with: one point and its Jacobian.
    pub fn least_evaluations(p: usize, rows: usize) -> u64 {
        ((1 + 2 * p) as u64).saturating_mul(rows as u64)
    }

    /// The budget in force for `p` free parameters and `rows` rows.
    pub fn budget(&self, p: usize, rows: usize) -> u64 {
        self.max_evaluations
            .unwrap_or_else(|| self.most_evaluations(p, rows))
    }
}

/// A fit problem: the base design, the data and the free parameters.
pub struct Problem<'a> {
    /// The design each row is set on (preset and `--set`).
    pub base: Design,
    /// The measured data.
    pub data: &'a Dataset,
    /// The free parameters.
    pub free: Vec<Free>,
    evaluations: AtomicU64,
    progress: &'a (dyn Fn(u64) + Sync),
    /// Evaluations the search may spend, the final Jacobian's included.
    budget: u64,
    /// Set when a batch was not run because the budget could not pay for it.
    budget_reached: AtomicBool,
    /// Stops each evaluation soon after it is set (the row then fails, and the search ends).
    cancel: Option<CancelFlag>,
}

/// What a point (values of the free parameters) gives: the model's figures per row and
/// series (row-major), or why a row failed.
pub type Outcome = Result<Vec<f64>, String>;

/// The result of the search, in the scaled coordinates and in SI.
#[derive(Clone, Debug)]
pub struct Solution {
    /// Fitted values (SI), in the order of the free parameters.
    pub values: Vec<f64>,
    /// The model's figures at the fit, row-major (row, series).
    pub model: Vec<f64>,
    /// Weighted residuals (model − measured)/σ, σ = sd or 1, same order.
    pub residuals: Vec<f64>,
    /// d residual / d parameter (SI) at the fit.
    pub jacobian: DMatrix<f64>,
    /// Which parameters ended on a bound: -1 lower, 1 upper, 0 inside.
    pub at_bound: Vec<i8>,
    /// Simulator evaluations spent (one row of one point each).
    pub evaluations: u64,
    /// The evaluation budget the search ran under.
    pub budget: u64,
    /// False when the search stopped at its budget: the values are then the best found so
    /// far, not where its own stopping rules would have ended.
    pub converged: bool,
}

impl<'a> Problem<'a> {
    /// A problem; `progress` is told each batch's evaluations as they finish. The budget is
    /// `settings`' ([`Settings::budget`]).
    pub fn new(
        base: Design,
        data: &'a Dataset,
        free: Vec<Free>,
        settings: &Settings,
        progress: &'a (dyn Fn(u64) + Sync),
    ) -> Self {
        let budget = settings.budget(free.len(), data.rows.len());
        Problem {
            base,
            data,
            free,
            evaluations: AtomicU64::new(0),
            progress,
            budget,
            budget_reached: AtomicBool::new(false),
            cancel: None,
        }
    }

    /// Stops each evaluation soon after `flag` is set: its row fails, so every later batch
    /// fails too and the search ends within a batch. Python's Ctrl-C sets it.
    pub fn with_cancel(mut self, flag: CancelFlag) -> Self {
        self.cancel = Some(flag);
        self
    }

    fn evaluate(&self, d: &Design) -> Result<stickslip_engine::metrics::Evaluation, String> {
        let e = match &self.cancel {
            Some(flag) => evaluate_cancellable(d, flag),
            None => evaluate(d),
        };
        e.map_err(|e| e.to_string())
    }

    /// How many of `points` more points the budget pays for, keeping back the final
    /// Jacobian's 2·p points; when fewer than all, the budget counts as reached. Checked
    /// between batches, whose sizes do not depend on the threads, so where a search stops
    /// does not either.
    fn affordable(&self, points: usize) -> usize {
        let rows = self.data.rows.len().max(1) as u64;
        let reserve = 2 * self.free.len() as u64 * rows;
        let left = self
            .budget
            .saturating_sub(self.evaluations())
            .saturating_sub(reserve);
        let n = points.min((left / rows) as usize);
        if n < points {
            self.budget_reached.store(true, Ordering::Relaxed);
        }
        n
    }

    /// Whether the budget pays for `points` more points (see [`Problem::affordable`]).
    fn affords(&self, points: usize) -> bool {
        self.affordable(points) == points
    }

    /// Whether the search has stopped at its budget.
    pub fn budget_reached(&self) -> bool {
        self.budget_reached.load(Ordering::Relaxed)
    }

    fn design(&self, i: usize, values: &[f64]) -> Design {
        let mut d = self.data.design(&self.base, i);
        for (f, &v) in self.free.iter().zip(values) {
            let _ = f.spec.set(&mut d, v);
        }
        d
    }

    /// The model's figures for several points (SI values of the free parameters), every row
    /// of every point evaluated in one parallel batch and returned in input order.
    pub fn outcomes(&self, points: &[Vec<f64>]) -> Vec<Outcome> {
        let rows = self.data.rows.len();
        let series = &self.data.measured;
        let cells: Vec<Result<Vec<f64>, String>> = (0..points.len() * rows)
            .into_par_iter()
            .map(|k| {
                let (p, i) = (k / rows, k % rows);
                let e = (self.evaluate(&self.design(i, &points[p])))
                    .map_err(|e| format!("row {}: {e}", i + 1))?;
                Ok(series.iter().map(|s| s.figure.of(&e)).collect())
            })
            .collect();
        let n = cells.len() as u64;
        self.evaluations.fetch_add(n, Ordering::Relaxed);
        (self.progress)(n);
        cells
            .chunks(rows.max(1))
            .map(|c| {
                c.iter()
                    .cloned()
                    .collect::<Result<Vec<_>, _>>()
                    .map(|v| v.concat())
            })
            .collect()
    }

    /// The model's figures at one point.
    pub fn outcome(&self, values: &[f64]) -> Outcome {
        self.outcomes(&[values.to_vec()]).remove(0)
    }

    /// Weighted residuals of the model's figures, row-major.
    pub fn residuals(&self, model: &[f64]) -> Vec<f64> {
        let m = self.data.measured.len();
        model
            .iter()
            .enumerate()
            .map(|(k, &y)| {
                let (i, s) = (k / m, k % m);
                let series = &self.data.measured[s];
                let sigma = series.sd.as_ref().map_or(1.0, |sd| sd[i]);
                (y - series.values[i]) / sigma
            })
            .collect()
    }

    fn values(&self, t: &[f64]) -> Vec<f64> {
        self.free.iter().zip(t).map(|(f, &t)| f.value(t)).collect()
    }

    /// Evaluations so far.
    pub fn evaluations(&self) -> u64 {
        self.evaluations.load(Ordering::Relaxed)
    }

    /// The fit: starts, refinement, and the Jacobian at the best point.
    pub fn solve(&self, settings: &Settings) -> Result<Solution, FitError> {
        let (p, rows) = (self.free.len(), self.data.rows.len());
        let least = Settings::least_evaluations(p, rows);
        if self.budget < least {
            let budget = self.budget;
            return Err(FitError::Budget { budget, least });
        }
        let mut starts = self.starts(settings);
        starts.truncate(self.affordable(starts.len()));
        let points: Vec<Vec<f64>> = starts.iter().map(|t| self.values(t)).collect();
        let mut ranked: Vec<(f64, usize, Vec<f64>)> = Vec::new();
        let mut first_error = None;
        for (k, o) in self.outcomes(&points).into_iter().enumerate() {
            match o {
                Ok(model) => ranked.push((cost(&self.residuals(&model)), k, model)),
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut ranked = ranked.into_iter().take(settings.refine.max(1));
        let Some(first) = ranked.next() else {
            let first = first_error.unwrap_or_default();
            return Err(FitError::EveryStartFailed { first });
        };
        let refine = |(_, k, model): (f64, usize, Vec<f64>)| {
            let (t, model) = self.levenberg_marquardt(starts[k].clone(), model, settings)?;
            Ok((cost(&self.residuals(&model)), t, model))
        };
        // The least-cost refined start; until one is, why the last one failed.
        let mut best: Result<(f64, Vec<f64>, Vec<f64>), FitError> = refine(first);
        for start in ranked {
            if self.budget_reached() && best.is_ok() {
                break;
            }
            // A start whose Jacobian cannot be evaluated is given up; the others go on.
            let refined = refine(start);
            let better = match (&refined, &best) {
                (Ok(r), Ok(b)) => r.0 < b.0,
                (Err(_), Ok(_)) => false,
                (_, Err(_)) => true,
            };
            if better {
                best = refined;
            }
        }
        let (_, t, model) = best?;
        self.solution(&t, model)
    }

    /// The prior design's values (clamped into the bounds), then a seeded Latin hypercube.
    fn starts(&self, settings: &Settings) -> Vec<Vec<f64>> {
        let prior: Vec<f64> = self
            .free
            .iter()
            .map(|f| f.t_of(f.spec.get(&self.base).unwrap_or(f.lo)))
            .collect();
        let mut out = vec![prior];
        out.extend(latin_hypercube(
            settings.starts,
            self.free.len(),
            settings.seed,
        ));
        out
    }

    fn solution(&self, t: &[f64], model: Vec<f64>) -> Result<Solution, FitError> {
        let residuals = self.residuals(&model);
        let jt = self.jacobian(t, &residuals)?;
        let scale = DVector::from_iterator(self.free.len(), self.free.iter().map(|f| f.hi - f.lo));
        let jacobian = DMatrix::from_fn(jt.nrows(), jt.ncols(), |i, j| jt[(i, j)] / scale[j]);
        let at_bound = t
            .iter()
            .map(|&t| match t {
                t if t <= AT_BOUND => -1,
                t if t >= 1.0 - AT_BOUND => 1,
                _ => 0,
            })
            .collect();
        Ok(Solution {
            values: self.values(t),
            model,
            residuals,
            jacobian,
            at_bound,
            evaluations: self.evaluations(),
            budget: self.budget,
            converged: !self.budget_reached(),
        })
    }

    /// d residual / d t by central differences (one-sided at a bound or where one side fails),
    /// all perturbed points in one batch.
    fn jacobian(&self, t: &[f64], r: &[f64]) -> Result<DMatrix<f64>, FitError> {
        let p = t.len();
        let mut points = Vec::with_capacity(2 * p);
        let mut steps = Vec::with_capacity(p);
        for j in 0..p {
            let (lo, hi) = ((t[j] - FD_STEP).max(0.0), (t[j] + FD_STEP).min(1.0));
            for x in [lo, hi] {
                let mut q = t.to_vec();
                q[j] = x;
                points.push(self.values(&q));
            }
            steps.push((lo, hi));
        }
        let outcomes = self.outcomes(&points);
        let mut jac = DMatrix::zeros(r.len(), p);
        for j in 0..p {
            let (lo, hi) = steps[j];
            let side = |o: &Outcome| o.as_ref().ok().map(|m| self.residuals(m));
            let (down, up) = (side(&outcomes[2 * j]), side(&outcomes[2 * j + 1]));
            let (a, b, width) = match (down, up) {
                (Some(d), Some(u)) => (d, u, hi - lo),
                (None, Some(u)) => (r.to_vec(), u, hi - t[j]),
                (Some(d), None) => (d, r.to_vec(), t[j] - lo),
                (None, None) => {
                    return Err(FitError::BothSides {
                        key: self.free[j].spec.key,
                        value: self.free[j].value(t[j]),
                        why: outcomes[2 * j].clone().err().unwrap_or_default(),
                    });
                }
            };
            for i in 0..r.len() {
                jac[(i, j)] = (b[i] - a[i]) / width;
            }
        }
        Ok(jac)
    }

    /// Bounded LM from `t` (whose model figures are `model`): returns the end point and its
    /// figures. A step whose evaluation fails is rejected like one that does not descend.
    fn levenberg_marquardt(
        &self,
        mut t: Vec<f64>,
        mut model: Vec<f64>,
        settings: &Settings,
    ) -> Result<(Vec<f64>, Vec<f64>), FitError> {
        let mut r = self.residuals(&model);
        let mut c = cost(&r);
        let mut lambda = 1e-3;
        for _ in 0..settings.max_iterations {
            if !self.affords(2 * t.len()) {
                break;
            }
            let jac = self.jacobian(&t, &r)?;
            let g = jac.transpose() * DVector::from_column_slice(&r);
            let a = jac.transpose() * &jac;
            let free: Vec<usize> = (0..t.len())
                .filter(|&j| !((t[j] <= 0.0 && g[j] > 0.0) || (t[j] >= 1.0 && g[j] < 0.0)))
                .collect();
            if free.is_empty() {
                break;
            }
            let Some((next, next_model, next_cost)) = self.step(&t, &a, &g, &free, &mut lambda, c)
            else {
                break;
            };
            let moved = t
                .iter()
                .zip(&next)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let gain = c - next_cost;
            (t, model, c) = (next, next_model, next_cost);
            r = self.residuals(&model);
            if gain <= 1e-10 * c.max(f64::MIN_POSITIVE) || moved < 1e-7 {
                break;
            }
        }
        Ok((t, model))
    }

    /// One accepted LM step over the `free` coordinates, raising λ until the cost falls; `None`
    /// when no λ up to 1e8 gives a descent (a minimum, to the resolution of the model).
    fn step(
        &self,
        t: &[f64],
        a: &DMatrix<f64>,
        g: &DVector<f64>,
        free: &[usize],
        lambda: &mut f64,
        c: f64,
    ) -> Option<(Vec<f64>, Vec<f64>, f64)> {
        let n = free.len();
        let af = DMatrix::from_fn(n, n, |i, j| a[(free[i], free[j])]);
        let gf = DVector::from_fn(n, |i, _| g[free[i]]);
        let floor = 1e-12 * af.diagonal().max().max(f64::MIN_POSITIVE);
        while *lambda <= 1e8 {
            let mut m = af.clone();
            for i in 0..n {
                m[(i, i)] += *lambda * af[(i, i)].max(floor);
            }
            if let Some(delta) = m.cholesky().map(|ch| ch.solve(&(-&gf))) {
                let mut next = t.to_vec();
                for (i, &j) in free.iter().enumerate() {
                    next[j] = (t[j] + delta[i]).clamp(0.0, 1.0);
                }
                if !self.affords(1) {
                    return None;
                }
                if let Ok(model) = self.outcome(&self.values(&next)) {
                    let nc = cost(&self.residuals(&model));
                    if nc < c {
                        *lambda = (*lambda / 10.0).max(1e-9);
                        return Some((next, model, nc));
                    }
                }
            }
            *lambda *= 10.0;
        }
        None
    }
}

/// The sum of squared weighted residuals, χ².
pub fn cost(r: &[f64]) -> f64 {
    r.iter().map(|x| x * x).sum()
}

/// `n` points in [0, 1]^`dims`, one in each of `n` slices of every axis, seeded.
pub fn latin_hypercube(n: usize, dims: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = vec![vec![0.0; dims]; n];
    for d in 0..dims {
        let mut slots: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            slots.swap(i, rng.random_range(0..=i));
        }
        for (point, slot) in out.iter_mut().zip(slots) {
            point[d] = (slot as f64 + rng.random::<f64>()) / n as f64;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latin_hypercube_fills_each_slice_once_and_repeats_for_a_seed() {
        let a = latin_hypercube(10, 2, 7);
        for d in 0..2 {
            let mut slices: Vec<usize> = a.iter().map(|p| (p[d] * 10.0) as usize).collect();
            slices.sort_unstable();
            assert_eq!(slices, (0..10).collect::<Vec<_>>());
        }
        assert_eq!(a, latin_hypercube(10, 2, 7));
        assert_ne!(a, latin_hypercube(10, 2, 8));
    }
}
