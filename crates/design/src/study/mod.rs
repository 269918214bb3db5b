//! A design study: which keys vary and within what bounds, which figures are maximised or
//! minimised, and which must stay above or below a bound. The paper's study (Table 2's four
//! variables, v̄ up and P̄ down, no separation) is the default; a preset's `[study]` section or
//! `--vary`, `--objective` and `--constraint` state another.

mod error;
pub mod evaluator;
pub mod problem;
mod toml_section;

use crate::robust::Uncertainty;
use std::f64::consts::PI;
use stickslip_engine::figures::{figure_or_error, Fig, Figure};
use stickslip_engine::model::text::short_number;
use stickslip_engine::model::{spec, spec_or_error, Design, OptimizerSettings, ParamSpec};
use stickslip_nsga2::Settings;

pub use error::StudyError;
pub use problem::{Formulation, StudyProblem};
pub use toml_section::from_preset;

/// A figure by name, or [`StudyError::UnknownFigure`].
fn figure_of(name: &str) -> Result<&'static Figure, StudyError> {
    figure_or_error(name).map_err(|message| StudyError::UnknownFigure {
        name: name.into(),
        message,
    })
}

/// Most variables a study may have.
pub const MAX_VARIABLES: usize = 12;
/// Most objectives a study may have (NSGA-II's crowding loses its meaning beyond three).
pub const MAX_OBJECTIVES: usize = 3;
/// Most constraints a study may have.
pub const MAX_CONSTRAINTS: usize = 16;

/// A key that varies, and its bounds (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Variable {
    /// The key.
    pub spec: &'static ParamSpec,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

impl Variable {
    /// A variable after checking that the key is a robot or drive key and that `lo < hi` lie in
    /// its range.
    pub fn new(key: &str, lo: f64, hi: f64) -> Result<Self, StudyError> {
        let spec = spec_or_error(key)?;
        let key = spec.key;
        if !spec.section.is_design() {
            let section = spec.section;
            return Err(StudyError::NotDesignKey { key, section });
        }
        for b in [lo, hi] {
            spec.check(b)
                .map_err(|error| StudyError::Bound { key, error })?;
        }
        if lo >= hi {
            return Err(StudyError::BoundsOrder { key, lo, hi });
        }
        Ok(Variable { spec, lo, hi })
    }

    /// Reads `KEY=LO..HI`, each bound with or without a unit of the key (`frequency=5kHz..20kHz`).
    pub fn parse(text: &str) -> Result<Self, StudyError> {
        let bad = || StudyError::NotVariable { text: text.into() };
        let (key, range) = text.split_once('=').ok_or_else(bad)?;
        let (lo, hi) = range.split_once("..").ok_or_else(bad)?;
        let key = key.trim();
        let spec = spec_or_error(key)?;
        Variable::new(key, spec.parse(lo)?, spec.parse(hi)?)
    }
}

/// Whether a figure is to be made large or small.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sense {
    /// Make it large.
    Max,
    /// Make it small.
    Min,
}

/// The statistics a robust study may name, as in [`crate::robust::Stats::get`].
pub const STATISTICS: [&str; 4] = ["mean", "sd", "p05", "p95"];

/// The name of the probability of lifting off: the mean of the `separated` figure (1 when
/// N_min ≤ 0) over the uncertainty's separation robots' steady states
/// ([`crate::robust::Uncertainty::separations`]).
pub const SEPARATION_PROBABILITY: &str = "separation_probability";

/// What an objective or constraint reads: a figure of the design itself (`mean_velocity`), or
/// a statistic of it over the uncertainty's samples (`mean_velocity.p05`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measure {
    /// The figure.
    pub figure: &'static Figure,
    /// `None` for the design's own value, else one of [`STATISTICS`].
    pub statistic: Option<&'static str>,
}

impl Measure {
    /// The design's own value of a figure.
    pub fn nominal(figure: &'static Figure) -> Self {
        Measure {
            figure,
            statistic: None,
        }
    }

    /// Reads `FIGURE`, `FIGURE.STATISTIC` or `separation_probability`.
    pub fn parse(text: &str) -> Result<Self, StudyError> {
        let t = text.trim();
        if t == SEPARATION_PROBABILITY {
            return Ok(Measure {
                figure: Fig::Separated.figure(),
                statistic: Some("mean"),
            });
        }
        let Some((name, stat)) = t.split_once('.') else {
            return Ok(Measure::nominal(figure_of(t)?));
        };
        let statistic = STATISTICS.into_iter().find(|s| *s == stat).ok_or_else(|| {
            StudyError::UnknownStatistic {
                text: t.into(),
                statistic: stat.into(),
            }
        })?;
        Ok(Measure {
            figure: figure_of(name)?,
            statistic: Some(statistic),
        })
    }

    /// The name [`Measure::parse`] reads back: `mean_velocity.p05`, `separation_probability`.
    pub fn key(&self) -> String {
        match self.statistic {
            None => self.figure.key.to_string(),
            Some("mean") if self.figure.id == Fig::Separated => SEPARATION_PROBABILITY.into(),
            Some(s) => format!("{}.{s}", self.figure.key),
        }
    }

    /// Whether it needs the uncertainty's samples.
    pub fn is_robust(&self) -> bool {
        self.statistic.is_some()
    }
}

/// A figure to maximise or minimise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Objective {
    /// Which way.
    pub sense: Sense,
    /// What.
    pub measure: Measure,
}

impl Objective {
    /// Reads `max mean_velocity` or `max:mean_velocity`.
    pub fn parse(text: &str) -> Result<Self, StudyError> {
        let t = text.trim();
        let (sense, name) = t
            .split_once([':', ' '])
            .ok_or_else(|| StudyError::NotObjective { text: t.into() })?;
        let sense = match sense {
            "max" => Sense::Max,
            "min" => Sense::Min,
            other => {
                return Err(StudyError::NotSense {
                    text: t.into(),
                    sense: other.into(),
                })
            }
        };
        Ok(Objective {
            sense,
            measure: Measure::parse(name)?,
        })
    }

    /// `max mean_velocity`.
    pub fn text(&self) -> String {
        let sense = match self.sense {
            Sense::Max => "max",
            Sense::Min => "min",
        };
        format!("{sense} {}", self.measure.key())
    }
}

/// Which side of its bound a constrained figure must stay.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Relation {
    /// `>=`.
    AtLeast,
    /// `<=`.
    AtMost,
}

/// The largest bound a constraint takes, in units of its violation scale. A design's violation
/// adds up to [`MAX_CONSTRAINTS`] + 2 terms (backward motion, each constrained figure's worst
/// shortfall, separation), each the difference of a bound and a figure divided by its scale; with
/// both below `f64::MAX / (2 · (MAX_CONSTRAINTS + 2))` in that scale, every term and their sum
/// stay finite. Real figures are many orders below it, so only a bound can come near it.
const LARGEST_SCALED_BOUND: f64 = f64::MAX / (2.0 * (MAX_CONSTRAINTS as f64 + 2.0));

/// A figure that must stay on one side of a bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constraint {
    /// What.
    pub measure: Measure,
    /// Which side.
    pub relation: Relation,
    /// The bound (SI).
    pub bound: f64,
}

impl Constraint {
    /// Reads `FIGURE >= NUMBER` or `FIGURE <= NUMBER`, the number with or without a unit of the
    /// figure (`min_normal_force>=0.1N`, `mean_power <= 88uW`).
    pub fn parse(text: &str) -> Result<Self, StudyError> {
        let t = text.trim();
        let (name, relation, bound) = if let Some((n, b)) = t.split_once(">=") {
            (n, Relation::AtLeast, b)
        } else if let Some((n, b)) = t.split_once("<=") {
            (n, Relation::AtMost, b)
        } else {
            return Err(StudyError::NotConstraint { text: t.into() });
        };
        let measure = Measure::parse(name)?;
        let bound = (measure.figure.quantity)
            .parse(
                bound,
                stickslip_engine::model::units::Quantity::Number.display(),
            )
            .map_err(|error| StudyError::ConstraintBound {
                text: t.into(),
                error,
            })?;
        if !bound.is_finite() {
            return Err(StudyError::BoundNotFinite { text: t.into() });
        }
        let quantity = measure.figure.quantity;
        let scale = problem::least_violation_scale(quantity);
        if bound.abs() > LARGEST_SCALED_BOUND * scale {
            let si = |v: f64| format!("{} {}", short_number(v), quantity.si());
            return Err(StudyError::BoundTooLarge {
                text: t.into(),
                largest: si(LARGEST_SCALED_BOUND * scale).trim_end().into(),
                scale: si(scale).trim_end().into(),
            });
        }
        Ok(Constraint {
            measure,
            relation,
            bound,
        })
    }

    /// How far a value is on the wrong side (0 when met; 1 scale unit when undefined, as v̄/P̄
    /// of a design that does not move).
    pub fn shortfall(&self, value: f64) -> f64 {
        if value.is_nan() {
            return 1.0;
        }
        match self.relation {
            Relation::AtLeast => self.bound - value,
            Relation::AtMost => value - self.bound,
        }
        .max(0.0)
    }

    /// `min_normal_force >= 0.1`.
    pub fn text(&self) -> String {
        let op = match self.relation {
            Relation::AtLeast => ">=",
            Relation::AtMost => "<=",
        };
        format!("{} {op} {}", self.measure.key(), short_number(self.bound))
    }
}

/// A whole study.
#[derive(Clone, Debug, PartialEq)]
pub struct Study {
    /// What varies.
    pub variables: Vec<Variable>,
    /// What is optimised.
    pub objectives: Vec<Objective>,
    /// What must hold.
    pub constraints: Vec<Constraint>,
    /// Whether designs that lift off (N_min ≤ 0) are allowed; otherwise N_min ≥ 0 is a
    /// constraint. A lifted-off design is never selected either way: the model assumes contact.
    pub allow_separation: bool,
    /// How the one design is chosen among the acceptable front members: the largest or
    /// smallest of a figure; `None` is the paper's largest v̄/P̄.
    pub select: Option<Objective>,
}

/// The paper's four variables and their bounds (Table 2).
pub fn paper_variables() -> Vec<Variable> {
    [
        ("horizontal_mass", 0.010, 0.100),
        ("vertical_mass", 0.002, 0.020),
        ("frequency", 5000.0, 20000.0),
        ("phase", 0.0, PI),
    ]
    .into_iter()
    .map(|(k, lo, hi)| Variable::new(k, lo, hi).expect("the paper's bounds are in range"))
    .collect()
}

fn objectives(texts: &[&str]) -> Vec<Objective> {
    texts
        .iter()
        .map(|t| Objective::parse(t).expect("built-in objectives parse"))
        .collect()
}

impl Study {
    /// The default study: Table 2's variables, max v̄ and min P̄, no separation, and N_min at
    /// least the base's `normal_force_margin` when that is above zero.
    pub fn constrained(base: &Design) -> Self {
        let margin = base.optimizer.normal_force_margin;
        let constraints = (margin > 0.0)
            .then(|| Constraint::parse(&format!("min_normal_force >= {margin:?}")))
            .into_iter()
            .map(|c| c.expect("a margin in range parses"))
            .collect();
        Study {
            variables: paper_variables(),
            objectives: objectives(&["max mean_velocity", "min mean_power"]),
            constraints,
            allow_separation: false,
            select: None,
        }
    }

    /// The paper's own formulation: the separation penalty as a third objective.
    pub fn paper() -> Self {
        Study {
            variables: paper_variables(),
            objectives: objectives(&[
                "max mean_velocity",
                "min mean_power",
                "min separation_penalty",
            ]),
            constraints: Vec::new(),
            allow_separation: true,
            select: None,
        }
    }

    /// The default study made robust (it needs an uncertainty): the largest p05 of v̄, the
    /// smallest mean P̄, separation in at most 1 % of the samples, and the design itself on the
    /// ground with the base's margin, as in [`Study::constrained`].
    pub fn robust(base: &Design) -> Self {
        let mut study = Study::constrained(base);
        study.objectives = objectives(&["max mean_velocity.p05", "min mean_power.mean"]);
        let bound = Constraint::parse("separation_probability <= 0.01");
        study
            .constraints
            .push(bound.expect("a built-in constraint parses"));
        study
    }

    /// A named study: `constrained` (the default), `paper` or `robust`.
    pub fn named(name: &str, base: &Design) -> Result<Self, StudyError> {
        match name {
            "constrained" => Ok(Study::constrained(base)),
            "paper" => Ok(Study::paper()),
            "robust" => Ok(Study::robust(base)),
            other => Err(StudyError::UnknownFormulation { name: other.into() }),
        }
    }

    /// Every objective, constraint and selection measure, in that order.
    pub fn measures(&self) -> impl Iterator<Item = Measure> + '_ {
        let objectives = self.objectives.iter().chain(&self.select);
        objectives
            .map(|o| o.measure)
            .chain(self.constraints.iter().map(|c| c.measure))
    }

    /// Whether it names a statistic over samples, and so needs an uncertainty.
    pub fn is_robust(&self) -> bool {
        self.measures().any(|m| m.is_robust())
    }

    /// Refuses a robust study without an uncertainty, naming the statistic that needs one, and
    /// one whose uncertainty cannot be applied to its designs ([`Uncertainty::check_design`]):
    /// `base` with the variables set, since those are the keys every design of the study sets.
    /// A study without statistics does not use its uncertainty, so it is not checked.
    pub fn check_uncertainty(
        &self,
        base: &Design,
        uncertainty: Option<&Uncertainty>,
    ) -> Result<(), StudyError> {
        let robust = self.measures().find(|m| m.is_robust());
        match (robust, uncertainty) {
            (Some(m), None) => Err(StudyError::NoUncertainty { measure: m.key() }),
            (Some(_), Some(u)) => {
                let mut design = *base;
                for v in &self.variables {
                    v.spec.set(&mut design, v.lo)?;
                }
                Ok(u.check_design(&design)?)
            }
            (None, _) => Ok(()),
        }
    }

    /// Checks the counts and that no key or objective figure repeats.
    pub fn check(&self) -> Result<(), StudyError> {
        let count = |what: &'static str, n: usize, max: usize| {
            if n == 0 || n > max {
                Err(StudyError::Count { what, max, n })
            } else {
                Ok(())
            }
        };
        count("variables", self.variables.len(), MAX_VARIABLES)?;
        count("objectives", self.objectives.len(), MAX_OBJECTIVES)?;
        if self.constraints.len() > MAX_CONSTRAINTS {
            return Err(StudyError::TooManyConstraints(self.constraints.len()));
        }
        for (i, v) in self.variables.iter().enumerate() {
            if self.variables[..i].iter().any(|w| w.spec.key == v.spec.key) {
                return Err(StudyError::VariableTwice(v.spec.key));
            }
        }
        for (i, o) in self.objectives.iter().enumerate() {
            if self.objectives[..i].iter().any(|p| p.measure == o.measure) {
                return Err(StudyError::ObjectiveTwice(o.measure.key()));
            }
        }
        Ok(())
    }

    /// The study for summaries: variables with bounds and units, objectives and constraints
    /// as text.
    pub fn describe(&self) -> serde_json::Value {
        serde_json::json!({
            "variables": self.variables.iter().map(|v| serde_json::json!({
                "key": v.spec.key, "lo": v.lo, "hi": v.hi, "unit": v.spec.unit,
            })).collect::<Vec<_>>(),
            "objectives": self.objectives.iter().map(Objective::text).collect::<Vec<_>>(),
            "constraints": self.constraints.iter().map(Constraint::text).collect::<Vec<_>>(),
            "allow_separation": self.allow_separation,
            "select": self.select.as_ref().map_or("max ratio".to_string(), Objective::text),
        })
    }
}

/// A study as plain text and numbers, for checkpoints and summaries: it reads back through the
/// same checks as the command line, so a damaged file is refused, never trusted.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StudyText {
    /// (key, lo, hi), SI.
    pub variables: Vec<(String, f64, f64)>,
    /// `max mean_velocity`, …
    pub objectives: Vec<String>,
    /// `min_normal_force >= 0.1`, …
    pub constraints: Vec<String>,
    /// See [`Study::allow_separation`].
    pub allow_separation: bool,
    /// See [`Study::select`].
    #[serde(default)]
    pub select: Option<String>,
}

impl From<&Study> for StudyText {
    fn from(s: &Study) -> Self {
        StudyText {
            variables: s
                .variables
                .iter()
                .map(|v| (v.spec.key.to_string(), v.lo, v.hi))
                .collect(),
            objectives: s.objectives.iter().map(Objective::text).collect(),
            constraints: s.constraints.iter().map(Constraint::text).collect(),
            allow_separation: s.allow_separation,
            select: s.select.as_ref().map(Objective::text),
        }
    }
}

impl StudyText {
    /// The study, checked as if typed.
    pub fn study(&self) -> Result<Study, StudyError> {
        let study = Study {
            variables: self
                .variables
                .iter()
                .map(|(k, lo, hi)| Variable::new(k, *lo, *hi))
                .collect::<Result<_, _>>()?,
            objectives: self
                .objectives
                .iter()
                .map(|t| Objective::parse(t))
                .collect::<Result<_, _>>()?,
            constraints: self
                .constraints
                .iter()
                .map(|t| Constraint::parse(t))
                .collect::<Result<_, _>>()?,
            allow_separation: self.allow_separation,
            select: self.select.as_deref().map(Objective::parse).transpose()?,
        };
        study.check()?;
        Ok(study)
    }
}

/// What the command line says about a study; each list given replaces the preset's.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// `--vary KEY=LO..HI`.
    pub vary: Vec<String>,
    /// `--objective max:FIGURE`.
    pub objectives: Vec<String>,
    /// `--constraint 'FIGURE>=NUMBER'`.
    pub constraints: Vec<String>,
    /// `--select max:FIGURE`.
    pub select: Option<String>,
}

impl Overrides {
    /// The study with these lists in place of its own; errors name the option and its text.
    pub fn apply(&self, mut study: Study) -> Result<Study, StudyError> {
        fn each<T>(
            option: &'static str,
            texts: &[String],
            parse: fn(&str) -> Result<T, StudyError>,
        ) -> Result<Option<Vec<T>>, StudyError> {
            if texts.is_empty() {
                return Ok(None);
            }
            let parsed: Result<Vec<T>, StudyError> = texts
                .iter()
                .map(|t| parse(t).map_err(|e| e.of_option(option, t)))
                .collect();
            parsed.map(Some)
        }
        if let Some(v) = each("vary", &self.vary, Variable::parse)? {
            study.variables = v;
        }
        if let Some(o) = each("objective", &self.objectives, Objective::parse)? {
            study.objectives = o;
        }
        if let Some(c) = each("constraint", &self.constraints, Constraint::parse)? {
            study.constraints = c;
        }
        if let Some(t) = &self.select {
            let select = Objective::parse(t).map_err(|e| e.of_option("select", t))?;
            study.select = Some(select);
        }
        study.check()?;
        Ok(study)
    }
}

/// NSGA-II's settings from a preset's `[optimizer]` (its `generations` is the caller's stop
/// rule, its `normal_force_margin` the study's).
pub fn nsga2_settings(o: &OptimizerSettings) -> Settings {
    Settings {
        population: o.population,
        mutation_rate: o.mutation_rate,
        crossover_rate: o.crossover_rate,
        crossover_eta: o.crossover_eta,
        mutation_eta: o.mutation_eta,
        seed: o.seed,
    }
}

/// Checks NSGA-II settings given by a user against the preset's ranges of their keys (the
/// [`stickslip_engine::model::PARAMS`] table), then against what the algorithm needs.
pub fn check_settings(settings: &Settings) -> Result<(), StudyError> {
    for (key, value) in settings.fields() {
        let spec = spec(key).ok_or(StudyError::NoSpec(key))?;
        spec.check(value)
            .map_err(|error| StudyError::Setting { key, error })?;
    }
    Ok(settings.check()?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_parse_with_units_and_refuse_with_the_text() {
        let v = Variable::parse("frequency=5kHz..20kHz").unwrap();
        assert_eq!((v.lo, v.hi), (5e3, 2e4));
        let c = Constraint::parse("mean_power<=88uW").unwrap();
        assert_eq!((c.relation, c.bound), (Relation::AtMost, 88e-6));
        let c = Constraint::parse("horizontal_peak_current<=50mA").unwrap();
        assert_eq!((c.relation, c.bound), (Relation::AtMost, 0.05));
        let c = Constraint::parse("vertical_min_voltage>=-30V").unwrap();
        assert_eq!((c.relation, c.bound), (Relation::AtLeast, -30.0));
        let v = Variable::parse("horizontal_rise=0.5..0.98").unwrap();
        assert_eq!((v.lo, v.hi), (0.5, 0.98));
        assert_eq!(
            Constraint::parse(" min_normal_force >= 0.1N")
                .unwrap()
                .bound,
            0.1
        );
        let o = Objective::parse("max:mean_velocity").unwrap();
        assert_eq!(
            (o.sense, o.measure.key()),
            (Sense::Max, "mean_velocity".into())
        );
        for (bad, says) in [
            ("frequency=5..60kHz", "[1000, 50000] Hz"),
            ("frequency=20kHz..5kHz", "must be below"),
            ("seed=1..2", "a study varies [robot] and [drive] keys"),
            ("frequncy=1..2", "unknown key `frequncy`"),
            ("frequency=5kHz", "KEY=LO..HI"),
        ] {
            let e = Variable::parse(bad).unwrap_err().to_string();
            assert!(e.contains(says), "{bad}: {e}");
        }
        let e = Constraint::parse("min_normal_force > 0.1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`FIGURE >= NUMBER`"), "{e}");
        let e = Constraint::parse("mean_power <= 3kg")
            .unwrap_err()
            .to_string();
        assert!(e.contains("W, mW"), "{e}");
        let e = Objective::parse("most mean_velocity")
            .unwrap_err()
            .to_string();
        assert!(e.contains("neither `max` nor `min`"), "{e}");
        let e = Objective::parse("max speed").unwrap_err().to_string();
        assert!(e.contains("unknown figure `speed`"), "{e}");
    }

    #[test]
    fn overrides_replace_lists_and_the_result_is_checked() {
        let base = Study::constrained(&Design::table4());
        let o = Overrides {
            objectives: [
                "max:mean_velocity",
                "min:mean_power",
                "min:input_power",
                "max:ratio",
            ]
            .map(String::from)
            .to_vec(),
            ..Overrides::default()
        };
        assert!(o
            .apply(base.clone())
            .unwrap_err()
            .to_string()
            .contains("1 to 3 objectives"));
        let o = Overrides {
            vary: vec!["amplitude=20..160".into(), "frequency=5kHz..20kHz".into()],
            ..Overrides::default()
        };
        let s = o.apply(base.clone()).unwrap();
        assert_eq!(s.variables.len(), 2);
        assert_eq!(s.objectives, base.objectives);
        let o = Overrides {
            vary: vec!["amplitude=20..160".into(), "amplitude=30..40".into()],
            ..Overrides::default()
        };
        assert!(o.apply(base).unwrap_err().to_string().contains("twice"));
    }

    #[test]
    fn the_margin_becomes_the_default_studys_constraint() {
        assert!(Study::constrained(&Design::table4()).constraints.is_empty());
        let mut d = Design::table4();
        d.optimizer.normal_force_margin = 0.05;
        let s = Study::constrained(&d);
        assert_eq!(s.constraints[0].text(), "min_normal_force >= 0.05");
    }
}
