//! Who evaluates a study's designs. A generation's designs (and, under an uncertainty, every
//! sample of each) go to an [`Evaluator`] as one batch and come back in order, so the study's
//! outcomes are the same whoever computes them: [`InProcess`] on this machine's threads, or an
//! external command that spreads the batch over machines (the CLI's `--evaluator`).

use rayon::prelude::*;
use stickslip_engine::dynamics::CancelFlag;
use stickslip_engine::metrics::{evaluate, evaluate_cancellable, Evaluation};
use stickslip_engine::model::Design;

/// One design's evaluation, or why it failed (the design is then infeasible, the run goes on).
pub type Evaluated = Result<Evaluation, String>;

/// Evaluates batches of designs, in order.
pub trait Evaluator: Send + Sync {
    /// One result per design, in the designs' order. `Err` means the evaluator itself failed
    /// (a command that exited, a missing or malformed line): the run stops, it does not go on
    /// with made-up outcomes.
    fn evaluate(&self, designs: &[Design]) -> Result<Vec<Evaluated>, String>;
}

/// Evaluation on this process's rayon pool; it never fails as a whole.
#[derive(Clone, Debug, Default)]
pub struct InProcess {
    /// Stops each evaluation soon after it is set; the design then counts as failed.
    pub cancel: Option<CancelFlag>,
}

impl Evaluator for InProcess {
    fn evaluate(&self, designs: &[Design]) -> Result<Vec<Evaluated>, String> {
        let one = |d: &Design| {
            let result = match &self.cancel {
                Some(flag) => evaluate_cancellable(d, flag),
                None => evaluate(d),
            };
            result.map_err(|e| e.to_string())
        };
        Ok(designs.par_iter().map(one).collect())
    }
}
