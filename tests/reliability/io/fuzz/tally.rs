//! What a fuzz category found: its inputs and binary runs, and each kind of defect with the
//! first few examples. A category checks everything and fails at its end, listing what it found,
//! so that a long run gives the figures of all its cases rather than stopping at the first.

use crate::support::{self, stickslip};
use std::path::Path;
use std::time::Duration;
use stickslip_test_support::run::Output;

/// Each generator's case count is multiplied by `STICKSLIP_FUZZ_SCALE` (default 1, the suite's
/// counts). The seeds stay: a long run takes the same seeded streams further.
pub fn cases(n: usize) -> usize {
    n * scale()
}

fn scale() -> usize {
    match std::env::var("STICKSLIP_FUZZ_SCALE") {
        Err(_) => 1,
        Ok(s) => s
            .trim()
            .parse()
            .ok()
            .filter(|&n: &usize| n >= 1)
            .unwrap_or_else(|| panic!("STICKSLIP_FUZZ_SCALE={s}: a whole number from 1")),
    }
}

/// A run longer than this counts as slow (the bound a user is promised).
pub const SLOW_SECONDS: f64 = 30.0;

/// A run still going after this is killed as a hang (and counts as a wrong exit too).
const HANG: Duration = Duration::from_secs(300);

/// The kinds of defect, in the order the figures list them.
#[derive(Clone, Copy)]
pub enum Defect {
    /// A panic: exit 101, "panicked" on stderr, or caught in process.
    Panic,
    /// An exit code outside 0, 1, 2, or not the one the input calls for.
    WrongExit,
    /// A non-finite figure in an accepted result.
    NonFinite,
    /// A run over [`SLOW_SECONDS`].
    Slow,
    /// A file left behind by a run that failed.
    WrittenOnError,
    /// Any other broken promise: an out-of-range value accepted, a long message, a lost line.
    Other,
}

const NAMES: [&str; 6] = [
    "panics",
    "wrong exits",
    "non-finite figures with exit 0",
    "runs over 30 s",
    "files written on error",
    "other failures",
];

/// The figures of one category.
pub struct Tally {
    category: &'static str,
    inputs: usize,
    accepted: usize,
    runs: usize,
    slowest: f64,
    found: [usize; 6],
    examples: Vec<String>,
}

impl Tally {
    /// An empty tally.
    pub fn new(category: &'static str) -> Tally {
        Tally {
            category,
            inputs: 0,
            accepted: 0,
            runs: 0,
            slowest: 0.0,
            found: [0; 6],
            examples: Vec::new(),
        }
    }

    /// Counts `n` more inputs.
    pub fn inputs(&mut self, n: usize) {
        self.inputs += n;
    }

    /// Counts `n` inputs that were to be accepted.
    pub fn accepted(&mut self, n: usize) {
        self.accepted += n;
    }

    /// Records `defect` unless `ok`; says whether it was ok.
    pub fn check(&mut self, ok: bool, defect: Defect, what: impl FnOnce() -> String) -> bool {
        if !ok {
            self.found[defect as usize] += 1;
            if self.examples.len() < 8 {
                let text = what();
                let cut: String = text.chars().take(600).collect();
                self.examples
                    .push(format!("{}: {cut}", NAMES[defect as usize]));
            }
        }
        ok
    }

    /// `f()`, a panic in it recorded against `input`; `None` when it panicked.
    pub fn guarded<T>(&mut self, input: &str, f: impl FnOnce() -> T) -> Option<T> {
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
        self.check(result.is_ok(), Defect::Panic, || format!("{input:.400}"));
        result.ok()
    }

    /// Runs the binary in `dir` and records a panic, an exit outside 0/1/2 (a kill as a hang
    /// included) and a run over [`SLOW_SECONDS`], each against `input`.
    pub fn run(
        &mut self,
        dir: Option<&Path>,
        args: &[&str],
        stdin: Option<&[u8]>,
        input: &str,
    ) -> Output {
        let mut run = stickslip().args(args).timeout(HANG);
        if let Some(d) = dir {
            run = run.dir(d);
        }
        if let Some(bytes) = stdin {
            run = run.stdin(bytes);
        }
        let out = run.output_allowing_timeout();
        self.runs += 1;
        self.slowest = self.slowest.max(out.seconds);
        let err = out.stderr_text();
        let what = || format!("{input:.400} ({:?}): {err:.400}", out.code());
        let panicked = out.code() == Some(101) || err.contains("panicked");
        self.check(!panicked, Defect::Panic, what);
        let known = matches!(out.code(), Some(0..=2));
        self.check(known || panicked, Defect::WrongExit, what);
        self.check(out.seconds <= SLOW_SECONDS, Defect::Slow, || {
            format!(
                "{:.1} s (killed: {}): {input:.400}",
                out.seconds, out.timed_out
            )
        });
        out
    }

    /// After a failed run: records any name in `dir` other than `inputs`.
    pub fn nothing_written(&mut self, dir: &Path, inputs: &[&str], input: &str) {
        let names = support::names_in(dir);
        let extra: Vec<&String> = names
            .iter()
            .filter(|n| !inputs.contains(&n.as_str()))
            .collect();
        self.check(extra.is_empty(), Defect::WrittenOnError, || {
            format!("{extra:?} after {input:.400}")
        });
    }

    /// Prints the figures (seen with `--nocapture`) and fails listing the examples if any
    /// defect was found.
    pub fn finish(self) {
        let figures: Vec<String> = NAMES
            .iter()
            .zip(self.found)
            .map(|(name, n)| format!("{n} {name}"))
            .collect();
        eprintln!(
            "fuzz figures, {}: {} inputs ({} to be accepted), {} binary runs (slowest {:.2} s); {}",
            self.category,
            self.inputs,
            self.accepted,
            self.runs,
            self.slowest,
            figures.join(", ")
        );
        assert!(
            self.found.iter().all(|&n| n == 0),
            "{}: {}\n{}",
            self.category,
            figures.join(", "),
            self.examples.join("\n")
        );
    }
}
