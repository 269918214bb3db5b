//! Running the binary as a user would, shared by the reliability tests.

#![allow(dead_code)]

use std::io::Write;
use std::path::Path;
use std::process::{Command, Output, Stdio};

/// Runs `stickslip ARGS` with `stdin` (closed when `None`) in the current folder.
pub fn run(args: &[&str], stdin: Option<&[u8]>) -> Output {
    run_in(None, args, stdin)
}

/// Runs `stickslip ARGS` in `dir` (the current folder when `None`).
pub fn run_in(dir: Option<&Path>, args: &[&str], stdin: Option<&[u8]>) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_stickslip"));
    cmd.args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if let Some(d) = dir {
        cmd.current_dir(d);
    }
    let mut child = cmd.spawn().expect("binary starts");
    let mut input = child.stdin.take().expect("piped stdin");
    if let Some(bytes) = stdin {
        // A child that exits early closes its end; that is not a test failure.
        let _ = input.write_all(bytes);
    }
    drop(input);
    child.wait_with_output().expect("binary runs")
}

/// Standard output as text.
pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Standard error as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The exit code (`None` when killed by a signal).
pub fn code(out: &Output) -> Option<i32> {
    out.status.code()
}
