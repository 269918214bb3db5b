//! Robust design: the figures of a design as distributions over what is not known about the
//! robot (friction, damping, piezo constant, masses), from a preset's `[uncertainty]` section.
//!
//! Every design of a run is evaluated on the same unit-cube samples (common random numbers,
//! a Latin hypercube unless the section asks for another [`Sampling`]), mapped through each key's distribution; a `relative` key is
//! centred on the design's own value, so it follows the design in a study. The samples are
//! evaluated in parallel and collected in order, so the statistics are bit-identical for any
//! thread count. A sample whose evaluation fails is counted and reported, never averaged. The
//! separation probability is counted apart, on [`SEPARATION_ROBOTS`] robots whose steady-state
//! lift-off needs no simulation (N reads the exactly known vertical oscillator alone), so that a
//! bound of 1 % is resolved rather than read as "none of 32 samples".
//!
//! A study wires it in per design: `robust::evaluate(&design, &uncertainty)` gives
//! [`RobustFigures`], whose [`RobustFigures::statistic`] reads `mean_velocity.p05` and friends.

pub mod sample;
pub mod section;

use rayon::prelude::*;
use serde_json::{json, Map, Value};
use stickslip_engine::dynamics::steady_min_normal_force;
use stickslip_engine::figures::{Fig, Figure};
use stickslip_engine::metrics::EvalError;
use stickslip_engine::model::preset::PresetError;
use stickslip_engine::model::{Design, KeyError, ParamSpec};

pub use sample::Sampling;
pub use section::{from_file, from_preset, to_toml};

/// Default number of samples per design.
pub const DEFAULT_SAMPLES: usize = 32;
/// Fewest and most samples per design.
pub const SAMPLES_RANGE: (usize, usize) = (2, 4096);
/// Default seed of the samples.
pub const DEFAULT_SEED: u64 = 1;

/// Robots the separation probability is counted on: scrambled Sobol' points of the
/// uncertainty, each judged by the steady state's least normal force without simulating
/// ([`steady_min_normal_force`]: N reads the vertical oscillator alone, whose periodic response
/// is exact). Counting among the 32 simulated samples, a bound of 1 % meant "none of 32 lifts
/// off", which the optimiser met with designs that lifted off on 1.6–2 % of fresh robots; 4096
/// points resolve 1 % to about a tenth of itself, at well under a millisecond a design.
pub const SEPARATION_ROBOTS: usize = 4096;

/// The figures summarised.
pub const ROBUST_FIGURES: [Fig; 4] = [
    Fig::MeanVelocity,
    Fig::MeanPower,
    Fig::InputPower,
    Fig::MinNormalForce,
];

/// How one key varies (SI values).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Distribution {
    /// Uniform over [lo, hi].
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// Normal with this mean and standard deviation, truncated to the key's range.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (> 0).
        sd: f64,
    },
    /// Normal around the design's own value with sd `share` × that value, truncated.
    Relative {
        /// Standard deviation as a share of the value (in (0, 1]).
        share: f64,
    },
}

/// One uncertain key and its distribution.
#[derive(Clone, Copy, Debug)]
pub struct Uncertain {
    /// The key.
    pub spec: &'static ParamSpec,
    /// How it varies.
    pub distribution: Distribution,
    /// Its line in the file it was read from, for errors.
    pub line: Option<usize>,
}

impl Uncertain {
    /// How the key's value follows a unit-interval sample, around the design `base`.
    fn mapping(&self, base: &Design) -> Result<Mapping, SampleError> {
        let s = self.spec;
        let (mean, sd) = match self.distribution {
            Distribution::Uniform { lo, hi } => return Ok(Mapping::Uniform { lo, hi }),
            Distribution::Normal { mean, sd } => (mean, sd),
            Distribution::Relative { share } => {
                let v = s
                    .get(base)
                    .ok_or(SampleError::RelativeUnset { key: s.key })?;
                (v, share * v.abs())
            }
        };
        if sd == 0.0 {
            return Ok(Mapping::Fixed(mean));
        }
        let (a, b) = (
            sample::normal_cdf((s.min - mean) / sd),
            sample::normal_cdf((s.max - mean) / sd),
        );
        Ok(Mapping::Normal {
            mean,
            sd,
            cdf: (a, b),
            range: (s.min, s.max),
        })
    }
}

/// A key's value as a function of a unit-interval sample around one design: the
/// distribution's inverse CDF, its truncation worked out once for all the design's robots.
#[derive(Clone, Copy, Debug)]
enum Mapping {
    Uniform {
        lo: f64,
        hi: f64,
    },
    Fixed(f64),
    /// A normal truncated to `range`: Φ⁻¹ between the CDF's values `cdf` at the range's ends.
    Normal {
        mean: f64,
        sd: f64,
        cdf: (f64, f64),
        range: (f64, f64),
    },
}

impl Mapping {
    fn at(&self, u: f64) -> f64 {
        match *self {
            Mapping::Uniform { lo, hi } => lo + (hi - lo) * u,
            Mapping::Fixed(v) => v,
            Mapping::Normal {
                mean,
                sd,
                cdf: (a, b),
                range: (min, max),
            } => {
                let x = mean + sd * sample::normal_quantile(a + (b - a) * u);
                x.clamp(min, max)
            }
        }
    }
}

/// What is not known about a design: the uncertain keys and the shared samples.
#[derive(Clone, Debug)]
pub struct Uncertainty {
    /// The uncertain keys, in the order written.
    pub keys: Vec<Uncertain>,
    /// Samples per design.
    pub samples: usize,
    /// Seed of the samples.
    pub seed: u64,
    /// How the unit cube is sampled.
    pub sampling: Sampling,
    /// The file (or preset) it was read from, for errors; empty when made in code.
    pub source_name: String,
    unit: Vec<Vec<f64>>,
    /// The [`SEPARATION_ROBOTS`] points the separation probability is counted on.
    separation_unit: Vec<Vec<f64>>,
}

impl Uncertainty {
    /// The uncertainty of `keys`, with its Latin-hypercube samples drawn once for every design.
    pub fn new(keys: Vec<Uncertain>, samples: usize, seed: u64) -> Self {
        Self::sampled(keys, samples, seed, Sampling::default())
    }

    /// The uncertainty of `keys`, its samples drawn once, by `sampling`, for every design.
    pub fn sampled(keys: Vec<Uncertain>, samples: usize, seed: u64, sampling: Sampling) -> Self {
        let unit = sampling.points(samples, keys.len(), seed);
        let separation_unit = Sampling::Sobol.points(SEPARATION_ROBOTS, keys.len(), seed);
        Uncertainty {
            keys,
            samples,
            seed,
            sampling,
            source_name: String::new(),
            unit,
            separation_unit,
        }
    }

    /// Refuses an uncertainty whose samples cannot be drawn around `design`: a `relative` key
    /// that the design leaves unset (an amplitude that follows `amplitude`) has no value to be
    /// relative to, so every sample, and with it every robust figure, would fail. Checked when
    /// the uncertainty is read, against the designs it will be applied to; the error names the
    /// file and the key's line.
    pub fn check_design(&self, design: &Design) -> Result<(), PresetError> {
        let relative = |k: &&Uncertain| matches!(k.distribution, Distribution::Relative { .. });
        let Some(k) = (self.keys.iter().filter(relative)).find(|k| k.spec.get(design).is_none())
        else {
            return Ok(());
        };
        Err(PresetError {
            source_name: self.source_name.clone(),
            line: k.line,
            message: format!(
                "[uncertainty] `{key}` is relative, but the design does not set it (unset, it follows `amplitude`): set `{key}`, or give it {{ uniform = [lo, hi] }} or {{ normal = [mean, sd] }}",
                key = k.spec.key
            ),
        })
    }

    /// The sampled robots around `base`, in sample order.
    pub fn designs(&self, base: &Design) -> Result<Vec<Design>, SampleError> {
        let mappings = self.mappings(base)?;
        (self.unit.iter())
            .map(|row| self.robot(base, &mappings, row))
            .collect()
    }

    /// How each key's value follows its sample around `base`.
    fn mappings(&self, base: &Design) -> Result<Vec<Mapping>, SampleError> {
        self.keys.iter().map(|k| k.mapping(base)).collect()
    }

    /// The robot around `base` at a point `row` of the unit cube.
    fn robot(
        &self,
        base: &Design,
        mappings: &[Mapping],
        row: &[f64],
    ) -> Result<Design, SampleError> {
        let mut d = *base;
        for ((key, mapping), &u) in self.keys.iter().zip(mappings).zip(row) {
            key.spec.set(&mut d, mapping.at(u))?;
        }
        d.check_consistency().map_err(SampleError::Inconsistent)?;
        Ok(d)
    }

    /// Whether each of the [`SEPARATION_ROBOTS`] robots around `base` lifts off in the steady
    /// state (1) or not (0), as the `separated` figure reads: their mean is the separation
    /// probability.
    pub fn separations(&self, base: &Design) -> Result<Vec<f64>, SampleError> {
        let mappings = self.mappings(base)?;
        self.separation_unit
            .iter()
            .map(|row| {
                let robot = self.robot(base, &mappings, row)?;
                let lifts = steady_min_normal_force(&robot) <= 0.0;
                Ok(if lifts { 1.0 } else { 0.0 })
            })
            .collect()
    }

    /// The share of the [`SEPARATION_ROBOTS`] robots around `base` that lift off in the steady
    /// state.
    pub fn separation_probability(&self, base: &Design) -> Result<f64, SampleError> {
        let lifting: f64 = self.separations(base)?.iter().sum();
        Ok(lifting / SEPARATION_ROBOTS as f64)
    }
}

/// Mean, standard deviation and the 5th and 95th percentiles of a figure over the samples.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Stats {
    /// Sample mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1 in the denominator).
    pub sd: f64,
    /// 5th percentile (linear between order statistics, as numpy's default).
    pub p05: f64,
    /// 95th percentile.
    pub p95: f64,
}

impl Stats {
    /// The statistics of `values` (at least two, all finite).
    pub fn of(values: &[f64]) -> Stats {
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        Stats {
            mean,
            sd: var.sqrt(),
            p05: percentile(&sorted, 0.05),
            p95: percentile(&sorted, 0.95),
        }
    }

    /// A statistic by name: `mean`, `sd`, `p05` or `p95`.
    pub fn get(&self, name: &str) -> Option<f64> {
        match name {
            "mean" => Some(self.mean),
            "sd" => Some(self.sd),
            "p05" => Some(self.p05),
            "p95" => Some(self.p95),
            _ => None,
        }
    }
}

/// The `q`-quantile of sorted values, linear between order statistics (Hyndman–Fan type 7).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let (i, frac) = (h.floor() as usize, h.fract());
    match sorted.get(i + 1) {
        Some(next) => sorted[i] + frac * (next - sorted[i]),
        None => sorted[i],
    }
}

/// The robust figures of one design.
#[derive(Clone, Debug, PartialEq)]
pub struct RobustFigures {
    /// Samples drawn.
    pub samples: usize,
    /// Samples whose evaluation failed (left out of every statistic).
    pub failed: usize,
    /// Why the first failed sample failed.
    pub first_error: Option<String>,
    /// Statistics of each of [`ROBUST_FIGURES`], over the samples that evaluated.
    pub figures: Vec<(&'static Figure, Stats)>,
    /// Share of the [`SEPARATION_ROBOTS`] robots that lift off in the steady state (N_min ≤ 0).
    pub separation_probability: f64,
}

impl RobustFigures {
    /// The statistics of a figure.
    pub fn stats(&self, figure: Fig) -> Option<&Stats> {
        self.figures
            .iter()
            .find(|(f, _)| f.id == figure)
            .map(|(_, s)| s)
    }

    /// A statistic as studies name it: `FIGURE.STAT` (`mean_velocity.p05`) or
    /// `separation_probability`.
    pub fn statistic(&self, name: &str) -> Option<f64> {
        if name == "separation_probability" {
            return Some(self.separation_probability);
        }
        let (figure, stat) = name.split_once('.')?;
        self.stats(stickslip_engine::figures::figure(figure)?.id)?
            .get(stat)
    }
}

/// Why the samples of an uncertainty cannot be placed around a design
/// ([`Uncertainty::designs`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SampleError {
    /// A `relative` key the design leaves unset: there is no value to be relative to.
    #[error("`{key}` is relative but the design does not set it")]
    RelativeUnset {
        /// The key.
        key: &'static str,
    },
    /// A sampled value the key refuses.
    #[error(transparent)]
    Key(#[from] KeyError),
    /// A sampled robot whose keys do not fit together (the engine's words).
    #[error("{0}")]
    Inconsistent(String),
}

/// Why a design has no robust figures.
#[derive(Debug, thiserror::Error)]
pub enum RobustError {
    /// The samples could not be placed around the design.
    #[error("uncertainty: {0}")]
    Samples(#[from] SampleError),
    /// Too few samples evaluated to give statistics.
    #[error("only {ok} of {samples} samples evaluated (first failure: {first})")]
    TooFew {
        /// Samples that evaluated.
        ok: usize,
        /// Samples drawn.
        samples: usize,
        /// Why the first failed.
        first: String,
    },
}

into_string!(SampleError, RobustError);

/// The robust figures of `design` under `uncertainty`, its samples evaluated in parallel.
pub fn evaluate(design: &Design, uncertainty: &Uncertainty) -> Result<RobustFigures, RobustError> {
    let designs = uncertainty.designs(design)?;
    let results: Vec<Result<stickslip_engine::Evaluation, EvalError>> = designs
        .par_iter()
        .map(stickslip_engine::metrics::evaluate)
        .collect();
    summarise(&results, uncertainty.separation_probability(design)?)
}

/// The statistics of evaluated samples, in sample order (so the sums are the same every run),
/// beside the separation probability ([`Uncertainty::separation_probability`]).
pub fn summarise(
    results: &[Result<stickslip_engine::Evaluation, EvalError>],
    separation_probability: f64,
) -> Result<RobustFigures, RobustError> {
    let ok: Vec<&stickslip_engine::Evaluation> =
        results.iter().filter_map(|r| r.as_ref().ok()).collect();
    let first_error = results
        .iter()
        .find_map(|r| r.as_ref().err())
        .map(|e| e.to_string());
    if ok.len() < SAMPLES_RANGE.0 {
        return Err(RobustError::TooFew {
            ok: ok.len(),
            samples: results.len(),
            first: first_error.unwrap_or_default(),
        });
    }
    let figures = ROBUST_FIGURES
        .iter()
        .map(|id| {
            let f = id.figure();
            let values: Vec<f64> = ok.iter().map(|e| f.of(e)).collect();
            (f, Stats::of(&values))
        })
        .collect();
    Ok(RobustFigures {
        samples: results.len(),
        failed: results.len() - ok.len(),
        first_error,
        figures,
        separation_probability,
    })
}

/// The `"robust"` JSON object: samples, failed, each figure's statistics (SI) and the
/// separation probability; `first_error` when a sample failed.
pub fn to_json(r: &RobustFigures) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert("samples".into(), r.samples.into());
    m.insert("failed".into(), r.failed.into());
    for (f, s) in &r.figures {
        m.insert(f.key.into(), json!(s));
    }
    m.insert(
        "separation_probability".into(),
        r.separation_probability.into(),
    );
    if let Some(e) = &r.first_error {
        m.insert("first_error".into(), e.clone().into());
    }
    m
}

/// The uncertainty as JSON: each key with its distribution (SI), the samples and the seed; what
/// a record of a run (a sweep part's shard.json) says it was.
pub fn describe(u: &Uncertainty) -> Value {
    let keys: Vec<Value> = u
        .keys
        .iter()
        .map(|k| match k.distribution {
            Distribution::Uniform { lo, hi } => json!({"key": k.spec.key, "uniform": [lo, hi]}),
            Distribution::Normal { mean, sd } => json!({"key": k.spec.key, "normal": [mean, sd]}),
            Distribution::Relative { share } => json!({"key": k.spec.key, "relative": share}),
        })
        .collect();
    let mut v = json!({"keys": keys, "samples": u.samples, "seed": u.seed});
    // Written only when it is not the default, so records of Latin-hypercube runs read as before.
    if u.sampling != Sampling::default() {
        v["sampling"] = u.sampling.name().into();
    }
    v
}

/// Text lines for `simulate`: each figure's mean ± sd and p05–p95 in its display unit.
pub fn to_text(r: &RobustFigures) -> String {
    let mut text = format!(
        "robust              {} samples ({} failed), separation probability {:.4} (steady state, {SEPARATION_ROBOTS} robots)\n",
        r.samples, r.failed, r.separation_probability
    );
    for (f, s) in &r.figures {
        let unit = f.quantity.display();
        let v = |x: f64| unit.from_si(x);
        // A combining mark (the bar of v̄) takes no column: pad by what shows.
        let marks = f
            .label
            .chars()
            .filter(|c| ('\u{300}'..='\u{36f}').contains(c));
        let width = 17 + marks.count();
        text += &format!(
            "  {:<width$} mean {:.6} sd {:.6} p05 {:.6} p95 {:.6} {}\n",
            f.label,
            v(s.mean),
            v(s.sd),
            v(s.p05),
            v(s.p95),
            unit.symbol
        );
    }
    if let Some(e) = &r.first_error {
        text += &format!("  first failed sample: {e}\n");
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate_like_numpy_and_sd_uses_n_minus_1() {
        let s = Stats::of(&[4.0, 1.0, 3.0, 2.0, 5.0]);
        assert_eq!(s.mean, 3.0);
        assert!((s.sd - 2.5f64.sqrt()).abs() < 1e-15);
        // numpy.percentile([1..5], 5) = 1.2, 95 → 4.8
        assert!((s.p05 - 1.2).abs() < 1e-12 && (s.p95 - 4.8).abs() < 1e-12);
    }

    #[test]
    fn relative_and_normal_samples_stay_in_range_and_follow_the_design() {
        let mv = stickslip_engine::model::spec("vertical_mass").unwrap();
        let mu = stickslip_engine::model::spec("friction_coefficient").unwrap();
        let keys = vec![
            Uncertain {
                spec: mv,
                distribution: Distribution::Relative { share: 0.05 },
                line: None,
            },
            Uncertain {
                spec: mu,
                distribution: Distribution::Normal { mean: 0.1, sd: 1.0 },
                line: None,
            },
        ];
        let u = Uncertainty::new(keys, 200, 3);
        let base = Design::table4();
        let designs = u.designs(&base).unwrap();
        let masses: Vec<f64> = designs.iter().map(|d| d.robot.vertical_mass).collect();
        let s = Stats::of(&masses);
        assert!(
            (s.mean / base.robot.vertical_mass - 1.0).abs() < 0.005,
            "{s:?}"
        );
        assert!(
            (s.sd / (0.05 * base.robot.vertical_mass) - 1.0).abs() < 0.05,
            "{s:?}"
        );
        assert!(designs
            .iter()
            .all(|d| (0.0..=1.5).contains(&d.robot.friction_coefficient)));
        let mut heavy = base;
        heavy.robot.vertical_mass *= 2.0;
        let moved = u.designs(&heavy).unwrap();
        let ratio = moved[7].robot.vertical_mass / designs[7].robot.vertical_mass;
        assert!((ratio - 2.0).abs() < 1e-12, "{ratio}");
    }
}
