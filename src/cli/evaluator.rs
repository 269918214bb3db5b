//! `optimize --evaluator CMD`: a generation's designs go to an external command as JSON lines
//! (the `evaluate` format) and its results come back in order, so an existing engine (GNU
//! parallel over hosts, a Slurm step) spreads the work. See docs/robust.md.
//!
//! Each design is sent whole (every `[robot]`, `[drive]` and `[simulation]` key, SI numbers that
//! serde_json writes and reads back exactly), so the remote's own preset changes nothing and the
//! results are bit-identical to the in-process ones. The command's answers are checked line by
//! line, and anything that does not add up (an exit by signal, a missing, extra, malformed or
//! misplaced line, a key sent and not echoed, figures `evaluate` cannot give, a command that
//! stopped reading) fails the batch as a whole: the run stops with a checkpoint rather than go
//! on with made-up outcomes.
//!
//! The command leads a process group of its own ([`Group`]), ended with everything in it when
//! the shell exits, on an error, on a signal and while unwinding: nothing it started outlives
//! the batch, and a job it left in the background cannot hold the output open.
//!
//! A node that hangs or goes down need not end the run: past `--evaluator-timeout` the group is
//! ended and the batch fails, and a failed batch is run again, whole, up to
//! `--evaluator-retries` times. Every design's evaluation is deterministic, so whichever run
//! answers, the results are the same bits.

use crate::figures::Fig;
use crate::metrics::{self, Evaluation};
use crate::model::text::cut;
use crate::model::{Design, Section, PARAMS};
use crate::report;
use crate::study::evaluator::{Evaluated, Evaluator};
use serde::Deserialize;
use serde_json::{Map, Value};
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use super::process_group::Group;

/// Longest result line read, in bytes. `evaluate`'s lines are about 1 KB (2 KB with robust
/// figures), so a longer one is not a result, and an endless one cannot exhaust memory.
const MAX_LINE_BYTES: usize = 1 << 16;

/// An external command that reads design lines on stdin and writes `evaluate`'s result lines
/// on stdout, one per design, in order.
#[derive(Clone, Debug)]
pub struct External {
    command: String,
    /// How long one batch may take before its command is ended and the batch fails.
    timeout: Option<Duration>,
    /// How many times a failed batch is run again.
    retries: u32,
    /// Set by a signal: a batch that failed because the signal ended its command is not
    /// retried.
    stop: Option<Arc<AtomicBool>>,
}

impl External {
    /// The evaluator running `command` through `/bin/sh -c`, without a time limit or retries;
    /// an empty command is refused.
    pub fn new(command: &str) -> Result<Self, String> {
        if command.trim().is_empty() {
            return Err("--evaluator: the command is empty".into());
        }
        Ok(External {
            command: command.to_string(),
            timeout: None,
            retries: 0,
            stop: None,
        })
    }

    /// Ends a batch's command, failing the batch, once it has run for `timeout`.
    pub fn with_timeout(mut self, timeout: Option<Duration>) -> Self {
        self.timeout = timeout;
        self
    }

    /// Runs a failed batch again, the same designs in the same order, up to `retries` times,
    /// unless `stop` is set (a signal ended the command).
    pub fn with_retries(mut self, retries: u32, stop: Arc<AtomicBool>) -> Self {
        self.retries = retries;
        self.stop = Some(stop);
        self
    }

    fn stopped(&self) -> bool {
        self.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst))
    }
}

impl Evaluator for External {
    /// The batch's results from the first run of the command that gives them all. A result is
    /// the same whichever run gives it (each design's evaluation is deterministic), so a retry
    /// changes no number; each failure but the last is reported on stderr.
    fn evaluate(&self, designs: &[Design]) -> Result<Vec<Evaluated>, String> {
        if designs.is_empty() {
            return Ok(Vec::new());
        }
        let sent: Vec<Value> = designs.iter().map(design_line).collect();
        let name = cut(&self.command);
        let mut attempt = 0;
        loop {
            let error = match self.run(designs, &sent) {
                Ok(results) => return Ok(results),
                Err(e) => format!("--evaluator `{name}`: {e}"),
            };
            if attempt == self.retries || self.stopped() {
                let tries = match attempt {
                    0 => String::new(),
                    n => format!(" (failed {} times: the run and {n} retries)", n + 1),
                };
                return Err(format!("{error}{tries}"));
            }
            attempt += 1;
            eprintln!(
                "{error}; running the batch of {} designs again (retry {attempt} of {})",
                designs.len(),
                self.retries
            );
        }
    }
}

/// What the command answered, line by line, before its exit was looked at.
struct Answers {
    results: Vec<Evaluated>,
    /// Lines that reported an `error` (the design failed, not the command).
    failed: usize,
}

impl External {
    /// Runs the command on the lines `sent` of `designs`: a thread writes them while this one
    /// reads the answers, so neither side waits on a full pipe however large the batch.
    fn run(&self, designs: &[Design], sent: &[Value]) -> Result<Vec<Evaluated>, String> {
        let mut input = String::new();
        for line in sent {
            input.push_str(&line.to_string());
            input.push('\n');
        }
        // The shell by its path (not the first `sh` on PATH), leading a process group of its
        // own: everything the command starts is ended with it, whichever way this run ends.
        let mut command = Command::new("/bin/sh");
        command
            .arg("-c")
            .arg(&self.command)
            .stderr(Stdio::inherit());
        let (mut group, mut stdin, stdout) = Group::spawn_piped(&mut command)
            .map_err(|e| format!("cannot start `/bin/sh -c`: {e}"))?;
        let watchdog = self.timeout.map(|limit| group.watch(limit));
        // Rust ignores SIGPIPE, so a command that exits early makes this write fail with EPIPE
        // instead of killing the process; dropping `stdin` at the end is the end of the input.
        let writer = std::thread::spawn(move || stdin.write_all(input.as_bytes()));
        // On an error the group is ended as `group` drops; the writer thread is left to end
        // with the pipe, not waited for.
        let answered = read_answers(BufReader::new(stdout), designs, sent).and_then(|answers| {
            let status = group
                .wait()
                .map_err(|e| format!("cannot wait for it: {e}"))?;
            check_exit(status, &answers, sent.len())?;
            Ok(answers)
        });
        // Whatever went wrong, a command ended at its limit failed for that.
        let answers = answered.map_err(|e| match (&watchdog, self.timeout) {
            (Some(w), Some(limit)) if w.fired() => format!(
                "it ran longer than --evaluator-timeout {} and was ended",
                short_duration(limit)
            ),
            _ => e,
        })?;
        drop(watchdog);
        let written = writer
            .join()
            .unwrap_or_else(|_| Err(std::io::Error::other("the writing thread panicked")));
        written.map_err(|e| format!("it did not read all {} designs: {e}", sent.len()))?;
        Ok(answers.results)
    }
}

/// A time limit as the option takes it: `2 s`, `0.5 s`.
fn short_duration(limit: Duration) -> String {
    format!(
        "{} s",
        crate::model::text::short_number(limit.as_secs_f64())
    )
}

/// Every key that decides a design's evaluation (`[robot]`, `[drive]`, `[simulation]`) with its
/// SI value. A key left to follow another or a default (an amplitude, a capacitance, a
/// waveform's entries) is sent as the value it follows, which is what the simulation uses, so
/// that a remote preset setting it cannot change the design ([`Design::resolved`]).
fn design_line(design: &Design) -> Value {
    let d = design.resolved();
    PARAMS
        .iter()
        .filter(|p| p.section != Section::Optimizer)
        .filter_map(|p| Some((p.key.to_string(), Value::from(p.get(&d)?))))
        .collect::<Map<String, Value>>()
        .into()
}

/// Reads one answer per line sent, up to the end of the output; the first line that does not
/// fit (not an answer, answers another design, one too many) is the error.
fn read_answers<R: Read>(
    mut output: BufReader<R>,
    designs: &[Design],
    sent: &[Value],
) -> Result<Answers, String> {
    let n = sent.len();
    let mut answers = Answers {
        results: Vec::with_capacity(n),
        failed: 0,
    };
    let (mut buf, mut previous_line) = (Vec::new(), 0);
    loop {
        buf.clear();
        let limit = MAX_LINE_BYTES as u64 + 1;
        let read = Read::take(&mut output, limit)
            .read_until(b'\n', &mut buf)
            .map_err(|e| format!("cannot read its output: {e}"))?;
        if read == 0 {
            return Ok(answers);
        }
        let number = answers.results.len() + 1;
        let (Some(design), Some(line)) = (designs.get(number - 1), sent.get(number - 1)) else {
            let text = String::from_utf8_lossy(&buf);
            return Err(format!(
                "it printed more lines than the {n} designs sent; line {number}: `{}`",
                cut(text.trim_end())
            ));
        };
        if buf.len() > MAX_LINE_BYTES {
            return Err(format!(
                "result line {number} of {n} is longer than {MAX_LINE_BYTES} bytes"
            ));
        }
        let result = answer(&buf, design, line, &mut previous_line)
            .map_err(|e| format!("result line {number} of {n}: {e}"))?;
        answers.failed += usize::from(result.is_err());
        answers.results.push(result);
    }
}

/// One answer: `evaluate`'s object for `design` (sent as the line `sent`), either an `error`
/// (that design failed) or its evaluation, checked as the in-process one is and more (extra
/// keys, such as `robust`, are ignored).
fn answer(
    bytes: &[u8],
    design: &Design,
    sent: &Value,
    previous_line: &mut u64,
) -> Result<Evaluated, String> {
    let text = std::str::from_utf8(bytes).map_err(|_| "not UTF-8 text".to_string())?;
    let text = text.trim_end_matches(['\n', '\r']);
    let object: Value = serde_json::from_str::<Map<String, Value>>(text)
        .map_err(|e| format!("not a JSON object ({e}): `{}`", cut(text)))?
        .into();
    check_line_field(&object, previous_line)?;
    if let Some(error) = object.get("error") {
        let message = error
            .as_str()
            .map_or_else(|| error.to_string(), str::to_string);
        // `evaluate` echoes a line it could read: without the echo, the design itself was
        // refused (another version of stickslip, a damaged line), which no design here causes.
        if check_echo(&object, sent, &[])?.is_some() {
            return Err(format!(
                "it could not read the design sent: {}",
                cut(&message)
            ));
        }
        return Ok(Err(message));
    }
    let mut evaluation = Evaluation::deserialize(&object)
        .map_err(|e| format!("not an evaluation: {e}: `{}`", cut(text)))?;
    // The stacks' currents and voltages follow from the design sent, whatever the answer says.
    evaluation.set_load(&crate::electrical::load(design));
    check_evaluation(&object, &evaluation, design, sent)?;
    Ok(Ok(evaluation))
}

/// An evaluation answered is one `evaluate` gives for the line sent: every key sent is echoed
/// (the evaluation's own members, `window_periods`, aside), its figures pass
/// [`metrics::check_answer`], and `ratio`, when given, is v̄/P̄ (the one figure v̄ can be
/// checked against: it has no bound of its own).
fn check_evaluation(
    object: &Value,
    e: &Evaluation,
    design: &Design,
    sent: &Value,
) -> Result<(), String> {
    if let Some(key) = check_echo(object, sent, report::evaluation_keys(e))? {
        return Err(format!(
            "it does not echo the design sent: no `{key}` (`evaluate` echoes every key of the \
             line it answers)"
        ));
    }
    metrics::check_answer(e, design)?;
    let Some(ratio) = object.get(Fig::Ratio.key()) else {
        return Ok(());
    };
    let given = match ratio {
        Value::Null => None,
        number => Some(number.as_f64().ok_or_else(|| {
            format!(
                "`ratio` is {}, not a number or null",
                cut(&number.to_string())
            )
        })?),
    };
    if given.map(f64::to_bits) != e.ratio().map(f64::to_bits) {
        let shown = |r: Option<f64>| r.map_or("null".into(), |r| r.to_string());
        return Err(format!(
            "`ratio` is {}, but `mean_velocity` / `mean_power` is {} / {} = {}",
            shown(given),
            e.mean_velocity,
            e.mean_power,
            shown(e.ratio())
        ));
    }
    Ok(())
}

/// `evaluate` numbers its answers from 1 by input line; an engine that splits the input (GNU
/// parallel's `--pipe -N`) starts each part at 1 again. Any other step is a line out of place.
fn check_line_field(object: &Value, previous: &mut u64) -> Result<(), String> {
    let Some(field) = object.get("line") else {
        return Ok(());
    };
    let line = field
        .as_u64()
        .ok_or_else(|| format!("`line` is {}, not a line number", cut(&field.to_string())))?;
    if line != 1 && line != *previous + 1 {
        return Err(format!(
            "`line` {line} follows line {previous}: the answers are out of order"
        ));
    }
    *previous = line;
    Ok(())
}

/// `evaluate` echoes each line's keys: an echoed value other than the one sent is the answer
/// for another line; where a `[robot]` or `[drive]` key differs, for another design (an engine
/// that does not keep the order: GNU parallel needs `-k`; `[simulation]` keys are the same for
/// every design of a run, so they tell none apart). Keys in `skip` are not echoes (the
/// evaluation's own `window_periods` replaces the echo). The first key sent that is not
/// echoed, if any.
fn check_echo(
    object: &Value,
    sent: &Value,
    skip: &[String],
) -> Result<Option<&'static str>, String> {
    let mut missing = None;
    let keys = PARAMS.iter().filter(|p| p.section != Section::Optimizer);
    for p in keys.filter(|p| !skip.iter().any(|s| s == p.key)) {
        let Some(value) = sent.get(p.key) else {
            continue;
        };
        let Some(echo) = object.get(p.key) else {
            missing = missing.or(Some(p.key));
            continue;
        };
        if echo.as_f64() == value.as_f64() {
            continue;
        }
        let echo = cut(&echo.to_string());
        return Err(if p.section.is_design() {
            format!(
                "it answers another design: `{}` is {echo}, the design sent has {value} \
                 (answers must come in the order sent; GNU parallel needs -k)",
                p.key
            )
        } else {
            format!(
                "`{}` is {echo}, not the {value} sent: the answer is for another line",
                p.key
            )
        });
    }
    Ok(missing)
}

/// Death by a signal fails the batch, and so does a non-zero exit, unless every line came back
/// and some reported a failed design: that is how `evaluate` exits (1) when a design fails, and
/// GNU parallel (the number of parts with one), and those designs are infeasible, not lost.
/// Then, fewer answers than designs fail it.
fn check_exit(status: ExitStatus, answers: &Answers, n: usize) -> Result<(), String> {
    let got = answers.results.len();
    let complete = got == n;
    match status.code() {
        None => Err(format!(
            "it was killed by {} after {got} of {n} result lines",
            signal_of(status)
        )),
        Some(0) => Ok(()),
        Some(_) if complete && answers.failed > 0 => Ok(()),
        Some(code) => Err(format!(
            "it exited with status {code} after {got} of {n} result lines"
        )),
    }?;
    if !complete {
        return Err(format!("it gave {got} result lines for {n} designs"));
    }
    Ok(())
}

/// The signal that ended a process, as people name it ("signal 9").
fn signal_of(status: ExitStatus) -> String {
    #[cfg(unix)]
    if let Some(signal) = std::os::unix::process::ExitStatusExt::signal(&status) {
        return format!("signal {signal}");
    }
    status.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::evaluate::design_of_line;

    /// A line read by `evaluate` on a remote whose preset differs in every key gives back the
    /// design sent, bit for bit: nothing is left to the remote's preset.
    #[test]
    fn a_design_line_sets_every_key_the_evaluation_reads() {
        let mut design = Design::table4();
        design.drive.vertical_amplitude = Some(37.5);
        design.robot.vertical_mass = 0.1 + 0.2 - 0.29; // a value with a long decimal expansion
        design.simulation.window_periods = 3.0;
        let mut remote = Design::table4();
        for p in PARAMS.iter().filter(|p| p.section != Section::Optimizer) {
            p.set(&mut remote, p.max).unwrap();
        }
        let line = design_line(&design).to_string();
        let (read, _) = design_of_line(&remote, line.as_bytes()).unwrap();
        let expected = design.resolved();
        assert_eq!(
            expected.drive.horizontal_amplitude,
            Some(design.drive.amplitude)
        );
        assert_eq!(read, expected);
        assert_eq!(read.drive.horizontal(), design.drive.horizontal());
    }
}
