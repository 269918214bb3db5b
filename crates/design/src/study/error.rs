//! Why a study, or a part of one, is refused: one variant per refusal, each message written
//! once. The engine's refusals (a key, a value, an uncertainty's file and line, NSGA-II's
//! settings) are wrapped whole, so a caller can still match on them.

use super::{MAX_CONSTRAINTS, STATISTICS};
use stickslip_engine::model::preset::PresetError;
use stickslip_engine::model::text::{cut, short_number};
use stickslip_engine::model::{KeyError, Section, UnitError, ValueError};
use stickslip_nsga2::SettingsError;

/// Why a study, or a part of one, is refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StudyError {
    /// An unknown key, text that is no value of it, or a value its range refuses.
    #[error(transparent)]
    Key(#[from] KeyError),
    /// A key a study cannot vary.
    #[error("`{key}` is a [{section}] key; a study varies [robot] and [drive] keys")]
    NotDesignKey {
        /// The key.
        key: &'static str,
        /// Its section.
        section: Section,
    },
    /// A variable's bound outside its key's range.
    #[error("bound of `{key}` {error}")]
    Bound {
        /// The key.
        key: &'static str,
        /// Why.
        error: ValueError,
    },
    /// A variable's lower bound not below its upper.
    #[error(
        "`{key}`: the lower bound {} must be below the upper {}",
        short_number(*lo),
        short_number(*hi)
    )]
    BoundsOrder {
        /// The key.
        key: &'static str,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// Not `KEY=LO..HI`.
    #[error("`{}` is not KEY=LO..HI", cut(text))]
    NotVariable {
        /// What was given.
        text: String,
    },
    /// No such figure; the message (the engine's) lists the figures.
    #[error("{message}")]
    UnknownFigure {
        /// The name given.
        name: String,
        /// What the engine says of it.
        message: String,
    },
    /// A statistic not in [`STATISTICS`].
    #[error(
        "`{}`: unknown statistic `{}`; allowed: {}",
        cut(text),
        cut(statistic),
        STATISTICS.join(", ")
    )]
    UnknownStatistic {
        /// The measure as given.
        text: String,
        /// The statistic in it.
        statistic: String,
    },
    /// Not `max FIGURE` or `min FIGURE`.
    #[error("`{}` is not `max FIGURE` or `min FIGURE`", cut(text))]
    NotObjective {
        /// What was given.
        text: String,
    },
    /// A sense other than `max` or `min`.
    #[error("`{}`: `{}` is neither `max` nor `min`", cut(text), cut(sense))]
    NotSense {
        /// The objective as given.
        text: String,
        /// The sense in it.
        sense: String,
    },
    /// Not `FIGURE >= NUMBER` or `FIGURE <= NUMBER`.
    #[error("`{}` is not `FIGURE >= NUMBER` or `FIGURE <= NUMBER`", cut(text))]
    NotConstraint {
        /// What was given.
        text: String,
    },
    /// A constraint's bound that is no value of its figure.
    #[error("constraint `{}`: {error}", cut(text))]
    ConstraintBound {
        /// The constraint as given.
        text: String,
        /// Why.
        error: UnitError,
    },
    /// A constraint's bound that is not finite.
    #[error("constraint `{}`: the bound must be finite", cut(text))]
    BoundNotFinite {
        /// The constraint as given.
        text: String,
    },
    /// A constraint's bound so large that a design's violation would not be finite.
    #[error(
        "constraint `{}`: the bound must lie within ±{largest}, or a design's violation (its shortfall in units of {scale}) would not be finite",
        cut(text)
    )]
    BoundTooLarge {
        /// The constraint as given.
        text: String,
        /// The largest bound, with its SI unit.
        largest: String,
        /// The violation's scale, with its SI unit.
        scale: String,
    },
    /// Not one of [`super::Study::named`]'s names.
    #[error(
        "unknown formulation `{}`; allowed: constrained, paper, robust",
        cut(name)
    )]
    UnknownFormulation {
        /// The name given.
        name: String,
    },
    /// A statistic over samples, and no samples.
    #[error(
        "the study names `{measure}`, a statistic over samples, but there is no uncertainty: add an [uncertainty] section to the preset or give --uncertainty FILE"
    )]
    NoUncertainty {
        /// The first measure that needs them.
        measure: String,
    },
    /// An uncertainty that cannot be applied to the study's designs (its file and line).
    #[error(transparent)]
    Uncertainty(#[from] PresetError),
    /// Too few or too many variables or objectives.
    #[error("a study has 1 to {max} {what}, not {n}")]
    Count {
        /// `variables` or `objectives`.
        what: &'static str,
        /// The most allowed.
        max: usize,
        /// How many there are.
        n: usize,
    },
    /// More than [`MAX_CONSTRAINTS`] constraints.
    #[error("a study has at most {MAX_CONSTRAINTS} constraints, not {0}")]
    TooManyConstraints(usize),
    /// A key varied twice.
    #[error("variable `{0}` is given twice")]
    VariableTwice(&'static str),
    /// A measure optimised twice.
    #[error("objective `{0}` is given twice")]
    ObjectiveTwice(String),
    /// A `--vary`, `--objective`, `--constraint` or `--select` refused, with its text.
    #[error("--{option} {}: {error}", cut(text))]
    Option {
        /// The option's name.
        option: &'static str,
        /// What it was given.
        text: String,
        /// Why it is refused.
        error: Box<StudyError>,
    },
    /// An NSGA-II setting with no key in the preset's table (a defect, not an input).
    #[error("no spec for `{0}`")]
    NoSpec(&'static str),
    /// An NSGA-II setting outside its key's range.
    #[error("{key}: {error}")]
    Setting {
        /// The key.
        key: &'static str,
        /// Why.
        error: ValueError,
    },
    /// NSGA-II settings the algorithm cannot run with.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// An evaluator that failed as a whole (its own words: an external command's).
    #[error("{0}")]
    Evaluator(String),
    /// An evaluator that answered a batch with the wrong number of results.
    #[error("the evaluator gave {results} results for {designs} designs")]
    EvaluatorCount {
        /// Results given.
        results: usize,
        /// Designs asked for.
        designs: usize,
    },
}

into_string!(StudyError);

impl StudyError {
    /// This error as the refusal of `--option text`.
    pub(super) fn of_option(self, option: &'static str, text: &str) -> StudyError {
        StudyError::Option {
            option,
            text: text.into(),
            error: Box::new(self),
        }
    }
}
