//! `optimize --evaluator CMD`: a generation's designs go to an external command as JSON lines
//! (the `evaluate` format) and its results come back in order, so an existing engine (GNU
//! parallel over hosts, a Slurm step) spreads the work. Owned by the scale-out work: see
//! docs/robust.md.

use crate::model::Design;
use crate::study::evaluator::{Evaluated, Evaluator};

/// An external command that reads design lines on stdin and writes `evaluate`'s result lines
/// on stdout, one per design, in order.
#[derive(Clone, Debug)]
pub struct External {
    command: String,
}

impl External {
    /// The evaluator running `command` through `sh -c`; an empty command is refused.
    pub fn new(command: &str) -> Result<Self, String> {
        if command.trim().is_empty() {
            return Err("--evaluator: the command is empty".into());
        }
        Ok(External {
            command: command.to_string(),
        })
    }
}

impl Evaluator for External {
    fn evaluate(&self, _designs: &[Design]) -> Result<Vec<Evaluated>, String> {
        Err(format!("`{}`: not written yet", self.command))
    }
}
