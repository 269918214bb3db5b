//! Running the binary as a user would, shared by the reliability tests.

#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::Duration;
use stickslip_test_support::run::{self, Run, Running};

stickslip_test_support::stickslip_binary!();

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
        let here = std::env::current_dir().expect("a current folder");
        Tmux::start_in(&here, name, args)
    }

    /// [`Tmux::start`] in the folder `dir` (where the explorer saves presets).
    pub fn start_in(dir: &Path, name: &str, args: &[&str]) -> Tmux {
        let socket = format!("stickslip-test-{}-{name}", std::process::id());
        let line = format!("{BIN} {}; echo EXITED $?; sleep 60", args.join(" "));
        let t = Tmux { socket };
        let dir = dir.to_str().expect("a UTF-8 folder");
        let ok = t
            .command(&[
                "new-session",
                "-d",
                "-s",
                "main",
                "-c",
                dir,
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

    /// Pastes `text` into the pane as a terminal does: bracketed (`paste-buffer -p`) when the
    /// program asked for bracketed paste, as plain typing otherwise.
    pub fn paste(&self, text: &str) {
        self.command(&["set-buffer", "-b", "test", "--", text]);
        self.command(&["paste-buffer", "-p", "-d", "-b", "test", "-t", "main"]);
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
    processes().find_map(|(pid, fields)| (fields.get(1)? == &parent.to_string()).then_some(pid))
}

/// Whether process `pid` runs (one that has ended but is not yet reaped, state Z, does not
/// count: an orphan waits for init to reap it).
pub fn runs(pid: u32) -> bool {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let state = stat
        .rsplit_once(')')
        .and_then(|(_, after)| after.split_whitespace().next());
    state.is_some_and(|s| s != "Z")
}

/// Every process in /proc with the fields of its `stat` from the state on (the name in
/// parentheses may hold spaces: fields are counted after its `)`).
fn processes() -> impl Iterator<Item = (u32, Vec<String>)> {
    let entries = std::fs::read_dir("/proc").into_iter().flatten().flatten();
    entries.filter_map(|e| {
        let pid: u32 = e.file_name().to_str()?.parse().ok()?;
        let stat = std::fs::read_to_string(e.path().join("stat")).ok()?;
        let after = stat.rsplit_once(')')?.1;
        Some((pid, after.split_whitespace().map(str::to_string).collect()))
    })
}

/// The write end of a pipe whose read end is already closed: a reader that has gone away, as
/// `stickslip … | true` gives once `true` has exited, but without the race of a shell pipeline.
pub fn closed_pipe() -> Stdio {
    let mut reader = Command::new("true")
        .stdin(Stdio::piped())
        .spawn()
        .expect("`true` starts");
    let write_end = reader.stdin.take().expect("piped stdin");
    reader.wait().expect("`true` exits");
    Stdio::from(write_end)
}

/// `/dev/full`: every write fails with "no space left on device".
pub fn full_disk() -> Stdio {
    Stdio::from(std::fs::File::create("/dev/full").expect("/dev/full opens"))
}

/// Runs `stickslip ARGS` in `dir` where a file may grow to at most `kib` KiB (`ulimit -f`, with
/// SIGXFSZ ignored so that the write fails with EFBIG instead of killing the process): a disk
/// that fills up part-way through a write.
pub fn run_with_file_limit(dir: &Path, kib: u32, args: &[&str]) -> run::Output {
    // POSIX sh counts `ulimit -f` in 512-byte blocks.
    let script = format!("trap '' XFSZ; ulimit -f {}", kib * 2);
    stickslip().dir(dir).shell_first(script).args(args).output()
}

/// The names in a folder, sorted.
pub fn names_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("folder lists")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// The lock file an output folder holds while a run writes it (docs/files.md).
pub const LOCK_FILE: &str = ".stickslip.lock";

/// The pid written into `dir`'s lock file by the run that holds (or last held) it.
pub fn lock_holder(dir: &Path) -> Option<u32> {
    let text = std::fs::read_to_string(dir.join(LOCK_FILE)).ok()?;
    text.strip_suffix('\n')?.parse().ok()
}

/// A file whose creation lets gated commands go on: a test starts a command, arranges the
/// folder while it waits, then opens the gate. Dropping the gate opens it too, so that no
/// waiting shell outlives a failed test.
pub struct Gate {
    path: std::path::PathBuf,
}

impl Gate {
    /// A closed gate at `dir/go`.
    pub fn new(dir: &Path) -> Gate {
        Gate {
            path: dir.join("go"),
        }
    }

    /// Shell text that waits until the gate is open, and exits should its folder be gone (a
    /// test's temporary folder removed before the waiting shell saw the gate open would
    /// otherwise leave it polling forever, holding the test runner's pipes).
    pub fn wait(&self) -> String {
        let folder = self.path.parent().unwrap_or(Path::new("."));
        format!(
            "while [ ! -e '{}' ]; do [ -d '{}' ] || exit 1; sleep 0.01; done",
            self.path.display(),
            folder.display()
        )
    }

    /// Starts `run` once the gate opens, with the pid of the returned run (the waiting shell
    /// `exec`s it), so that names holding the pid can be prepared first.
    pub fn start(&self, run: Run) -> Running {
        run.shell_first(self.wait()).spawn()
    }

    /// An `--evaluator` that answers once the gate is open: a run that holds its folder for
    /// as long as the test wants.
    pub fn evaluator(&self) -> String {
        format!("{}; exec {BIN} evaluate", self.wait())
    }

    /// Lets the waiting commands go on.
    pub fn open(&self) {
        std::fs::write(&self.path, b"").expect("the gate opens");
    }
}

impl Drop for Gate {
    fn drop(&mut self) {
        let _ = std::fs::write(&self.path, b"");
    }
}

/// Runs `stickslip ARGS` in `dir` with `stdin`, its address space capped at `mib` MiB (`ulimit
/// -v`): a read without bound fails at the cap instead of filling the machine's memory. Killed
/// as a hang after five minutes.
pub fn run_with_memory_limit(dir: &Path, mib: u32, args: &[&str], stdin: Stdio) -> run::Output {
    stickslip()
        .dir(dir)
        .shell_first(format!("ulimit -v {}", mib * 1024))
        .args(args)
        .stdin_from(stdin)
        .timeout(Duration::from_secs(300))
        .output()
}
