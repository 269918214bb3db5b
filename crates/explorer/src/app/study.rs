//! The Study group of the Design panel: the bounds of the study's constraints a user tunes most
//! (N_min margin, a cap on the friction power P̄ and one on the input power P_in, a v̄ floor) as
//! editable fields. Editing one changes the explorer's [`Study`] at once, re-marks the front
//! (members that break it are drawn infeasible), and the optimizer goes on under it from its
//! population (`r` restarts it from a random one). The figures, units and relation come from
//! the figures table.

use super::FrontPoint;
use stickslip_design::study::{Constraint, Measure, Relation, Study};
use stickslip_engine::figures::{Fig, Figure};

/// One editable constraint bound: a figure and the side it must stay on.
#[derive(Clone, Copy, Debug)]
pub struct Limit {
    /// The figure.
    pub figure: Fig,
    /// Which side of the bound it must stay.
    pub relation: Relation,
}

/// The Study group's fields, in display order (v̄ last: ↑ from the first design field goes
/// there).
pub const LIMITS: [Limit; 4] = [
    Limit {
        figure: Fig::MinNormalForce,
        relation: Relation::AtLeast,
    },
    Limit {
        figure: Fig::MeanPower,
        relation: Relation::AtMost,
    },
    Limit {
        figure: Fig::InputPower,
        relation: Relation::AtMost,
    },
    Limit {
        figure: Fig::MeanVelocity,
        relation: Relation::AtLeast,
    },
];

impl Limit {
    /// The figure's line of the figures table.
    pub fn figure(&self) -> &'static Figure {
        self.figure.figure()
    }

    /// `Nmin>=`, as the panel shows it; the two powers as `P fric` and `P in`, so that a cap on
    /// the one is never read as a cap on the other.
    pub fn label(&self) -> String {
        let op = match self.relation {
            Relation::AtLeast => ">=",
            Relation::AtMost => "<=",
        };
        let short = match self.figure {
            Fig::MinNormalForce => "Nmin",
            Fig::MeanPower => "P fric",
            Fig::InputPower => "P in",
            _ => "v",
        };
        format!("{short}{op}")
    }

    /// The unit the bound is shown and typed in.
    pub fn unit(&self) -> &'static str {
        self.figure().quantity.display().symbol
    }

    fn is(&self, c: &Constraint) -> bool {
        c.measure == Measure::nominal(self.figure()) && c.relation == self.relation
    }

    /// The study's bound (SI), if it has this constraint.
    pub fn bound(&self, study: &Study) -> Option<f64> {
        study
            .constraints
            .iter()
            .find(|c| self.is(c))
            .map(|c| c.bound)
    }

    /// The study with this bound (or without the constraint for `None`).
    pub fn set(&self, study: &mut Study, bound: Option<f64>) {
        study.constraints.retain(|c| !self.is(c));
        if let Some(bound) = bound {
            study.constraints.push(Constraint {
                measure: Measure::nominal(self.figure()),
                relation: self.relation,
                bound,
            });
        }
    }

    /// A typed bound: `off` (or nothing) removes it; a number is in the shown unit or carries
    /// any unit of the figure.
    pub fn parse(&self, text: &str) -> Result<Option<f64>, String> {
        let t = text.trim();
        if t.is_empty() || t.eq_ignore_ascii_case("off") {
            return Ok(None);
        }
        let q = self.figure().quantity;
        let v = q.parse(t, q.display())?;
        if v.is_finite() {
            Ok(Some(v))
        } else {
            Err(format!("`{t}`: the bound must be finite"))
        }
    }

    /// Whether `c` can be part of a typed bound: of a value of the figure, or of `off`.
    pub fn admits(&self, c: char) -> bool {
        self.figure().quantity.admits(c) || "off".contains(c.to_ascii_lowercase())
    }

    /// `0.1000 N`, or `off`.
    pub fn show(&self, bound: Option<f64>) -> String {
        match bound {
            Some(b) => {
                let unit = self.figure().quantity.display();
                format!("{:.4} {}", unit.from_si(b), unit.symbol)
            }
            None => "off".to_string(),
        }
    }

    /// One step of 1 % (10 % large) away from or towards zero; an absent bound stays absent.
    pub fn step(&self, bound: Option<f64>, direction: f64, large: bool) -> Option<f64> {
        let factor = if large { 1.1 } else { 1.01 };
        bound.map(|b| {
            if direction > 0.0 {
                b * factor
            } else {
                b / factor
            }
        })
    }

    /// The member's value of the figure.
    pub fn value(&self, p: &FrontPoint) -> f64 {
        match self.figure {
            Fig::MinNormalForce => p.min_normal_force,
            Fig::MeanPower => p.power,
            Fig::InputPower => p.input_power,
            _ => p.velocity,
        }
    }
}

/// Whether a member meets every bound of the Study group the study has.
pub fn meets(study: &Study, p: &FrontPoint) -> bool {
    LIMITS.iter().all(|l| match l.bound(study) {
        Some(b) => {
            let c = Constraint {
                measure: Measure::nominal(l.figure()),
                relation: l.relation,
                bound: b,
            };
            c.shortfall(l.value(p)) == 0.0
        }
        None => true,
    })
}
