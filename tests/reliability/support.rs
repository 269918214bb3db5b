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

/// Polls `done` every 20 ms until it holds or `timeout` passes; says whether it held. A hang
/// check, not a speed test: callers give generous timeouts.
pub fn wait_for(timeout: std::time::Duration, mut done: impl FnMut() -> bool) -> bool {
    let deadline = std::time::Instant::now() + timeout;
    loop {
        if done() {
            return true;
        }
        if std::time::Instant::now() >= deadline {
            return false;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// A tmux server of its own (its own socket, so a user's sessions are never touched) running
/// one 120x40 session; the server is killed on drop.
pub struct Tmux {
    socket: String,
}

impl Tmux {
    /// Whether tmux can be run at all (tests that need it skip, with a note, when not).
    pub fn available() -> bool {
        Command::new("tmux")
            .arg("-V")
            .output()
            .is_ok_and(|o| o.status.success())
    }

    /// Starts `stickslip ARGS` in a fresh session; when it ends the pane prints `EXITED <code>`
    /// and stays open, so the terminal it left behind can be inspected.
    pub fn start(name: &str, args: &[&str]) -> Tmux {
        let socket = format!("stickslip-test-{}-{name}", std::process::id());
        let line = format!(
            "{} {}; echo EXITED $?; sleep 60",
            env!("CARGO_BIN_EXE_stickslip"),
            args.join(" ")
        );
        let t = Tmux { socket };
        let ok = t
            .command(&[
                "new-session",
                "-d",
                "-s",
                "main",
                "-x",
                "120",
                "-y",
                "40",
                &line,
            ])
            .status
            .success();
        assert!(ok, "tmux starts a session");
        t
    }

    fn command(&self, args: &[&str]) -> Output {
        Command::new("tmux")
            .arg("-L")
            .arg(&self.socket)
            .args(args)
            .output()
            .expect("tmux runs")
    }

    /// A tmux format of the pane, e.g. `#{alternate_on}`.
    pub fn display(&self, format: &str) -> String {
        let out = self.command(&["display-message", "-p", "-t", "main", format]);
        String::from_utf8_lossy(&out.stdout).trim().to_string()
    }

    /// The pane's visible text.
    pub fn capture(&self) -> String {
        let out = self.command(&["capture-pane", "-p", "-t", "main"]);
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    /// Types keys into the pane (tmux key names).
    pub fn send_keys(&self, keys: &str) {
        self.command(&["send-keys", "-t", "main", keys]);
    }

    /// The pid of the program the pane's shell runs (its child), if it runs.
    pub fn program_pid(&self) -> Option<u32> {
        let shell: u32 = self.display("#{pane_pid}").parse().ok()?;
        child_of(shell)
    }

    /// The pane terminal's settings as `stty -a` prints them.
    pub fn stty(&self) -> String {
        let tty = self.display("#{pane_tty}");
        let out = Command::new("stty")
            .args(["-a", "-F", &tty])
            .output()
            .expect("stty runs");
        String::from_utf8_lossy(&out.stdout).into_owned()
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = self.command(&["kill-server"]);
    }
}

/// A child of `parent`, read from /proc (field 4 of `stat` is the parent's pid).
fn child_of(parent: u32) -> Option<u32> {
    std::fs::read_dir("/proc").ok()?.flatten().find_map(|e| {
        let pid: u32 = e.file_name().to_str()?.parse().ok()?;
        let stat = std::fs::read_to_string(e.path().join("stat")).ok()?;
        // The name in parentheses may hold spaces: fields are counted after its `)`.
        let after = stat.rsplit_once(')')?.1;
        let ppid: u32 = after.split_whitespace().nth(1)?.parse().ok()?;
        (ppid == parent).then_some(pid)
    })
}
