//! The shared runner (stickslip_test_support::run) itself, on small shell programs: a run that
//! ignores its input while it writes a lot cannot leave both sides waiting, a hang is killed
//! at its limit and fails naming the command, and a started run dropped unfinished is killed.

use std::time::Duration;
use stickslip_test_support::run::Run;

/// A mebibyte: far more than a pipe holds, so that writing it blocks until the other side reads.
const MIB: usize = 1 << 20;

#[test]
fn a_run_that_never_reads_its_input_and_writes_a_lot_does_not_deadlock() {
    let out = Run::new("sh")
        .args([
            "-c",
            "head -c 1048576 /dev/zero; head -c 1048576 /dev/zero >&2",
        ])
        .stdin(vec![b'x'; MIB])
        .timeout(Duration::from_secs(60))
        .output();
    out.assert_success();
    assert_eq!((out.stdout.len(), out.stderr.len()), (MIB, MIB));
    assert!(
        !out.stdin_written,
        "the input was never read, so not all of it went in"
    );
}

#[test]
fn all_of_the_input_reaches_a_run_that_reads_it() {
    let out = Run::new("wc").arg("-c").stdin(vec![b'x'; MIB]).output();
    out.assert_success().assert_stdin_written();
    assert_eq!(out.stdout_text().trim(), MIB.to_string());
}

#[test]
fn a_run_past_its_limit_is_killed_and_reported() {
    let out = Run::new("sleep")
        .arg("60")
        .timeout(Duration::from_millis(200))
        .output_allowing_timeout();
    assert!(out.timed_out);
    assert_eq!(out.code(), None, "killed by a signal");
    assert!(out.seconds < 30.0, "{} s", out.seconds);
}

#[test]
#[should_panic(expected = "sleep 60: still running (or its output still open) after 0 s")]
fn a_hang_fails_its_test_naming_the_command() {
    Run::new("sleep")
        .arg("60")
        .timeout(Duration::from_millis(200))
        .output();
}

#[test]
fn folder_environment_and_a_shell_first_reach_the_program() {
    let dir = tempfile::tempdir().unwrap();
    let out = Run::new("sh")
        .args(["-c", "echo \"$(pwd) $GREETING $(ulimit -f)\""])
        .dir(dir.path())
        .env("GREETING", "hello")
        .shell_first("ulimit -f 64")
        .output();
    out.assert_success();
    let here = dir.path().canonicalize().unwrap();
    assert_eq!(out.stdout_text(), format!("{} hello 64\n", here.display()));
}

#[test]
fn a_started_run_dropped_unfinished_is_killed() {
    let running = Run::new("sleep").arg("60").spawn();
    let pid = running.id();
    drop(running);
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    assert!(stat.is_empty(), "process {pid} still exists: {stat}");
}

#[test]
fn the_exit_and_text_checks_name_the_command_and_show_stderr() {
    let failing = || {
        Run::new("sh")
            .args(["-c", "echo oops >&2; exit 3"])
            .output()
            .assert_exit(0);
    };
    let message = std::panic::catch_unwind(failing).unwrap_err();
    let text = message.downcast_ref::<String>().unwrap();
    assert!(
        text.contains("sh -c echo oops >&2; exit 3") && text.contains("oops"),
        "{text}"
    );
}
