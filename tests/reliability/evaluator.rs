//! Reliability reproducers: `optimize --evaluator`. Nothing the command starts outlives the
//! run, whichever way the run ends (a normal end, a failed command, SIGINT twice, SIGTERM), and
//! an answer that is not one `evaluate` could give (a negative power, a v̄ that does not agree
//! with its v̄/P̄, a lift-off marked as none, an energy balance that does not close, a design
//! not echoed) fails the generation, naming the line and the field.

use super::support::{self, stickslip, BIN};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// Longer than any of these runs takes: a run still going after it is hung.
const HANG: Duration = Duration::from_secs(60);

/// An evaluator script. Each call adds a line to `calls` and its shell's pid to `pids`, then runs
/// the body given for its call (the last body for every later call).
struct Script {
    dir: PathBuf,
    command: String,
}

impl Script {
    fn new(dir: &Path, bodies: &[String]) -> Script {
        let (calls, pids) = (dir.join("calls"), dir.join("pids"));
        let mut text = format!(
            "n=0; [ -f {c} ] && n=$(wc -l < {c})\necho $n >> {c}; echo $$ >> {p}\ncase $n in\n",
            c = calls.display(),
            p = pids.display()
        );
        for (call, body) in bodies.iter().enumerate() {
            let pattern = if call + 1 == bodies.len() {
                "*".to_string()
            } else {
                call.to_string()
            };
            let body = body.replace("PIDS", &pids.display().to_string());
            text.push_str(&format!("{pattern}) {body} ;;\n"));
        }
        text.push_str("esac\n");
        let script = dir.join("evaluator.sh");
        std::fs::write(&script, text).unwrap();
        Script {
            dir: dir.to_path_buf(),
            command: format!("sh {}", script.display()),
        }
    }

    fn lines_of(&self, name: &str) -> Vec<u32> {
        let text = std::fs::read_to_string(self.dir.join(name)).unwrap_or_default();
        text.lines().filter_map(|l| l.trim().parse().ok()).collect()
    }

    /// Times the evaluator was called.
    fn calls(&self) -> usize {
        self.lines_of("calls").len()
    }

    /// Kills every process the calls started (a failing test leaves nothing running behind).
    fn kill_all(&self) {
        for pid in self.lines_of("pids") {
            let _ = Command::new("kill")
                .args(["-KILL", &pid.to_string()])
                .status();
        }
    }

    /// Asserts that no process the calls started still runs (ended processes may take a moment
    /// to go: SIGKILL is sent, not waited for).
    fn assert_nothing_left(&self) {
        let pids = self.lines_of("pids");
        assert!(!pids.is_empty(), "the evaluator never ran");
        for pid in pids {
            let gone = support::wait_for(Duration::from_secs(10), || !support::runs(pid));
            if !gone {
                self.kill_all();
                panic!("process {pid}, started by the evaluator, outlived the run");
            }
        }
    }
}

/// A job left in the background with the command's output, as a forgotten `&` leaves it.
const LEFT_BEHIND: &str = "sleep 600 & echo $! >> PIDS;";

/// The run every test here makes (16 designs, seed 3), to `generations`, into `out`.
fn optimize(generations: &str, out: &Path) -> stickslip_test_support::run::Run {
    stickslip()
        .args(["optimize", "--population", "16", "--seed", "3"])
        .args(["--generations", generations, "--out"])
        .arg(out)
}

/// Starts `optimize` (16 designs, `generations`) with the script as its evaluator; its stderr
/// goes to `dir/stderr`.
fn start(dir: &Path, script: &Script, generations: &str) -> Child {
    start_with(dir, script, generations, &[])
}

/// [`start`] with more options.
fn start_with(dir: &Path, script: &Script, generations: &str, extra: &[&str]) -> Child {
    let err = std::fs::File::create(dir.join("stderr")).unwrap();
    // Driven by hand: signalled while it runs, its stderr kept in a file.
    optimize(generations, &dir.join("out"))
        .args(["--evaluator", &script.command])
        .args(extra)
        .command()
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(err)
        .spawn()
        .unwrap()
}

/// Waits for the run to end (killing it and what the calls started when it hangs): its exit code and
/// stderr.
fn finish(dir: &Path, mut child: Child, script: &Script) -> (Option<i32>, String) {
    let ended = support::wait_for(HANG, || child.try_wait().unwrap().is_some());
    let err = std::fs::read_to_string(dir.join("stderr")).unwrap_or_default();
    if !ended {
        let _ = child.kill();
        let _ = child.wait();
        script.kill_all();
        panic!("optimize still runs after {HANG:?}: {err}");
    }
    (child.wait().unwrap().code(), err)
}

fn signal(child: &Child, name: &str) {
    // The run may have ended on an earlier signal: a failed `kill` is not a test failure.
    let _ = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status();
}

/// Waits until the evaluator has been called `calls` times.
fn wait_for_calls(script: &Script, child: &mut Child, calls: usize) {
    let called = support::wait_for(HANG, || script.calls() >= calls);
    if !called {
        let _ = child.kill();
        script.kill_all();
        panic!("the evaluator was not called {calls} times");
    }
}

#[test]
fn what_an_evaluator_leaves_behind_ends_with_each_generation() {
    let dir = tempfile::tempdir().unwrap();
    let script = Script::new(dir.path(), &[format!("{LEFT_BEHIND} exec {BIN} evaluate")]);
    let child = start(dir.path(), &script, "2");
    let (code, err) = finish(dir.path(), child, &script);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(
        script.calls(),
        3,
        "the initial population and 2 generations"
    );
    script.assert_nothing_left();
}

#[test]
fn a_failing_evaluator_is_ended_with_all_it_started() {
    let dir = tempfile::tempdir().unwrap();
    let script = Script::new(dir.path(), &[format!("{LEFT_BEHIND} exit 3")]);
    let child = start(dir.path(), &script, "2");
    let (code, err) = finish(dir.path(), child, &script);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("it exited with status 3"), "{err}");
    script.assert_nothing_left();
}

#[test]
fn sigint_twice_ends_an_evaluator_that_ignores_sigterm() {
    let dir = tempfile::tempdir().unwrap();
    // It never answers, and only SIGKILL ends it.
    let script = Script::new(dir.path(), &[format!("trap '' TERM; {LEFT_BEHIND} wait")]);
    let mut child = start(dir.path(), &script, "2");
    wait_for_calls(&script, &mut child, 1);
    signal(&child, "INT");
    // Again, until it exits: two signals sent at once may arrive as one.
    support::wait_for(HANG, || {
        signal(&child, "INT");
        std::thread::sleep(Duration::from_millis(200));
        child.try_wait().unwrap().is_some()
    });
    let (code, err) = finish(dir.path(), child, &script);
    assert_eq!(code, Some(130), "{err}");
    script.assert_nothing_left();
}

#[test]
fn sigterm_ends_the_evaluator_and_leaves_a_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    // The initial population is evaluated; generation 1's call never answers.
    let bodies = [
        format!("{LEFT_BEHIND} exec {BIN} evaluate"),
        format!("{LEFT_BEHIND} wait"),
    ];
    let script = Script::new(dir.path(), &bodies);
    let mut child = start(dir.path(), &script, "5");
    wait_for_calls(&script, &mut child, 2);
    signal(&child, "TERM");
    let (code, err) = finish(dir.path(), child, &script);
    assert_eq!(code, Some(130), "{err}");
    assert!(err.contains("interrupted at generation 0"), "{err}");
    assert!(dir.path().join("out/checkpoint.json").is_file(), "{err}");
    script.assert_nothing_left();
}

/// `evaluate`'s answers with `sed` applied to them.
fn edited(script: &str) -> String {
    format!("{BIN} evaluate | sed '{script}'")
}

#[test]
fn answers_that_do_not_add_up_fail_naming_the_line_and_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    // Table 4's answer for a line of no keys: figures without any echoed design.
    let table4 = stickslip().args(["evaluate"]).stdin(b"{}\n").output();
    let invented = table4.stdout_text();
    let invented = format!("while read -r l; do echo '{}'; done", invented.trim());
    let line1 = "result line 1 of 16: ";
    let cases = [
        (
            edited(r#"s/"mean_power":[^,]*/"mean_power":-0.001/"#),
            format!("{line1}`mean_power` is -0.001: it cannot be negative"),
        ),
        (
            edited(r#"3s/"mean_velocity":[^,]*/"mean_velocity":3/"#),
            "result line 3 of 16: `ratio` is".to_string(),
        ),
        (
            edited(r#"s/"min_normal_force":[^,]*/"min_normal_force":-0.35/"#),
            format!("{line1}`separated` is false, but `min_normal_force` is -0.35 N"),
        ),
        (
            edited(r#"s/"stored_change":[^,]*/"stored_change":1e-9/"#),
            format!("{line1}`energy.residual` is"),
        ),
        (
            edited(r#"s/"energy_tolerance":[^,]*/"energy_tolerance":0.1/"#),
            format!("{line1}`energy_tolerance` is 0.1, not the 0.001 sent"),
        ),
        (
            edited(r#"s/"main_mass":[^,]*,//"#),
            format!("{line1}it does not echo the design sent: no `main_mass`"),
        ),
        (
            invented,
            format!("{line1}it does not echo the design sent: no `main_mass`"),
        ),
    ];
    for (command, needle) in cases {
        let failed = stickslip()
            .args([
                "optimize",
                "--population",
                "16",
                "--generations",
                "1",
                "--out",
                out.to_str().unwrap(),
                "--evaluator",
                &command,
            ])
            .output();
        let err = failed.stderr_text();
        assert_eq!(failed.code(), Some(1), "{command}: {err}");
        assert!(err.contains(&needle), "{command}: `{needle}` not in {err}");
        assert!(
            err.contains("the initial population: nothing written"),
            "{err}"
        );
        assert!(!out.exists(), "{command} wrote {}", out.display());
    }
}

/// The files of a run that hold its results.
const RESULTS: [&str; 3] = ["front.csv", "history.csv", "selected.toml"];

/// Asserts that the run in `dir/out` gave the in-process run's result files, byte for byte.
fn assert_same_as_in_process(dir: &Path, generations: &str) {
    let whole = dir.join("whole");
    optimize(generations, &whole).output().assert_success();
    for f in RESULTS {
        let (a, b) = (
            std::fs::read(whole.join(f)),
            std::fs::read(dir.join("out").join(f)),
        );
        assert!(
            a.unwrap() == b.unwrap(),
            "{f} differs from the in-process run's"
        );
    }
}

/// The retry options of these tests: a generation of 16 designs takes well under a second
/// even on a loaded machine, so 5 s is a hang, and two retries leave room for one slow batch.
const RETRIES: [&str; 4] = ["--evaluator-timeout", "5s", "--evaluator-retries", "2"];

#[test]
fn an_evaluator_that_hangs_once_is_ended_and_its_batch_run_again_to_the_same_results() {
    let dir = tempfile::tempdir().unwrap();
    // Generation 1's first call never answers, and only SIGKILL ends it and its job.
    let evaluate = format!("exec {BIN} evaluate");
    let hang = format!("trap '' TERM; {LEFT_BEHIND} wait");
    let script = Script::new(dir.path(), &[evaluate.clone(), hang, evaluate]);
    let child = start_with(dir.path(), &script, "3", &RETRIES);
    let (code, err) = finish(dir.path(), child, &script);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("it ran longer than --evaluator-timeout 5 s and was ended; running the batch of 16 designs again (retry 1 of 2)"),
        "{err}"
    );
    assert_eq!(script.calls(), 5, "4 batches, one of them twice");
    script.assert_nothing_left();
    assert_same_as_in_process(dir.path(), "3");
}

#[test]
fn an_evaluator_that_fails_once_has_its_batch_run_again_to_the_same_results() {
    let dir = tempfile::tempdir().unwrap();
    let evaluate = format!("exec {BIN} evaluate");
    let fail = format!("{LEFT_BEHIND} exit 3");
    let script = Script::new(
        dir.path(),
        &[evaluate.clone(), evaluate.clone(), fail, evaluate],
    );
    let child = start_with(dir.path(), &script, "3", &RETRIES);
    let (code, err) = finish(dir.path(), child, &script);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("it exited with status 3 after 0 of 16 result lines; running the batch of 16 designs again (retry 1 of 2)"),
        "{err}"
    );
    assert_eq!(script.calls(), 5, "4 batches, one of them twice");
    script.assert_nothing_left();
    assert_same_as_in_process(dir.path(), "3");
}

#[test]
fn an_evaluator_that_always_fails_stops_after_its_retries_with_a_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let evaluate = format!("exec {BIN} evaluate");
    let script = Script::new(dir.path(), &[evaluate, format!("{LEFT_BEHIND} exit 3")]);
    let child = start_with(dir.path(), &script, "3", &RETRIES);
    let (code, err) = finish(dir.path(), child, &script);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("error: generation 1: evaluation failed: --evaluator `")
            && err.contains("it exited with status 3 after 0 of 16 result lines (failed 3 times: the run and 2 retries)"),
        "{err}"
    );
    assert!(
        err.contains("stopped at generation 0; checkpoint written to"),
        "{err}"
    );
    assert!(dir.path().join("out/checkpoint.json").is_file(), "{err}");
    assert_eq!(
        script.calls(),
        4,
        "the initial population, then generation 1 three times"
    );
    script.assert_nothing_left();
}

#[test]
fn a_slow_generation_still_gets_a_log_line_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    // Each call answers only once optimize has logged the line that says it is waiting, so
    // the test waits for the line instead of timing it; a run that never logs it hangs, and
    // the script gives up after 30 s so that the run ends and the test fails saying why.
    let log = dir.path().join("stderr");
    let wait_for = |line: &str| {
        format!(
            "i=0; until grep -q '^{line}' {log} || [ $i -ge 300 ]; do sleep 0.1; i=$((i+1)); done; \
             exec {BIN} evaluate",
            log = log.display()
        )
    };
    let bodies = [
        wait_for(
            "still evaluating the initial population (generation 0/1), [1-9][0-9][0-9]* s since",
        ),
        wait_for("still evaluating generation 1/1, [1-9][0-9][0-9]* s since the last line"),
    ];
    let script = Script::new(dir.path(), &bodies);
    let child = start(dir.path(), &script, "1");
    let (code, err) = finish(dir.path(), child, &script);
    assert_eq!(code, Some(0), "{err}");
    let lines: Vec<&str> = err.lines().collect();
    let at = |part: &str| lines.iter().position(|l| l.contains(part));
    let order = [
        at("evaluating the initial population of 16"),
        at("still evaluating the initial population (generation 0/1)"),
        at("still evaluating generation 1/1"),
        at("generation 1/1  front "),
    ];
    assert!(order.iter().all(Option::is_some), "{err}");
    assert!(order.windows(2).all(|w| w[0] < w[1]), "{err}");
}
