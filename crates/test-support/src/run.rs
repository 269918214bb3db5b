//! Running the stickslip binary as a user would, written once for every test binary: its
//! arguments, folder, environment and standard input, and a time limit past which the run is
//! killed and the test fails saying so (a hang fails one test instead of stalling the suite).
//!
//! The binary's path comes from the caller: `env!("CARGO_BIN_EXE_stickslip")` is defined only
//! in the root package's tests, so each test binary defines `stickslip()` with
//! [`stickslip_binary!`](crate::stickslip_binary).

use std::ffi::{OsStr, OsString};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long a run may take unless its test says otherwise: far past the longest run of the
/// suite on a loaded machine, so that reaching it means a hang.
pub const LIMIT: Duration = Duration::from_secs(600);

/// How long the pipes may stay open once the run has ended or been killed (a process the run
/// left behind may hold them): what was read by then is kept.
const GRACE: Duration = Duration::from_secs(2);

/// A run of the binary being set up: see [`Run::new`].
pub struct Run {
    program: OsString,
    shell_first: Option<String>,
    args: Vec<OsString>,
    dir: Option<PathBuf>,
    envs: Vec<(OsString, OsString)>,
    stdin: Input,
    stdout: Option<Stdio>,
    limit: Duration,
}

/// What the run reads on its standard input.
enum Input {
    /// Nothing: end of file at once.
    Closed,
    /// These bytes, written from a thread of their own.
    Bytes(Vec<u8>),
    /// What the test gives (a file, a pipe).
    From(Stdio),
}

impl Run {
    /// A run of `program` (the binary's path, or another program such as GNU parallel) with no
    /// arguments, in the current folder, with stdin closed, stdout and stderr captured and the
    /// time limit [`LIMIT`].
    pub fn new(program: impl AsRef<OsStr>) -> Run {
        Run {
            program: program.as_ref().to_os_string(),
            shell_first: None,
            args: Vec::new(),
            dir: None,
            envs: Vec::new(),
            stdin: Input::Closed,
            stdout: None,
            limit: LIMIT,
        }
    }

    /// Adds one argument.
    pub fn arg(mut self, arg: impl AsRef<OsStr>) -> Run {
        self.args.push(arg.as_ref().to_os_string());
        self
    }

    /// Adds arguments.
    pub fn args<I, S>(mut self, args: I) -> Run
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
    {
        self.args
            .extend(args.into_iter().map(|a| a.as_ref().to_os_string()));
        self
    }

    /// Runs in folder `dir`.
    pub fn dir(mut self, dir: impl AsRef<Path>) -> Run {
        self.dir = Some(dir.as_ref().to_path_buf());
        self
    }

    /// Sets an environment variable of the run.
    pub fn env(mut self, key: impl AsRef<OsStr>, value: impl AsRef<OsStr>) -> Run {
        self.envs
            .push((key.as_ref().to_os_string(), value.as_ref().to_os_string()));
        self
    }

    /// Gives `bytes` as standard input. They are written from a thread of their own while the
    /// output is read, so that a run that streams its answers, or never reads its input, cannot
    /// leave both sides waiting on a full pipe; a run that closes its stdin early is no failure
    /// here ([`Output::assert_stdin_written`] checks it took everything).
    pub fn stdin(mut self, bytes: impl AsRef<[u8]>) -> Run {
        self.stdin = Input::Bytes(bytes.as_ref().to_vec());
        self
    }

    /// Takes standard input from `stdin` (a file, a pipe) instead of bytes.
    pub fn stdin_from(mut self, stdin: Stdio) -> Run {
        self.stdin = Input::From(stdin);
        self
    }

    /// Sends standard output to `stdout` instead of capturing it ([`Output::stdout`] is then
    /// empty).
    pub fn stdout_to(mut self, stdout: Stdio) -> Run {
        self.stdout = Some(stdout);
        self
    }

    /// Runs `script` in `sh` first, which then `exec`s the binary (same pid, same arguments):
    /// limits set with `ulimit`, signals ignored with `trap`, a wait for a file.
    pub fn shell_first(mut self, script: impl Into<String>) -> Run {
        self.shell_first = Some(script.into());
        self
    }

    /// Kills the run after `limit` instead of [`LIMIT`].
    pub fn timeout(mut self, limit: Duration) -> Run {
        self.limit = limit;
        self
    }

    /// The command line, for messages: `PROGRAM ARGS` (the program's file name), in `DIR` when
    /// one is given.
    fn describe(&self) -> String {
        let name = Path::new(&self.program)
            .file_name()
            .unwrap_or(&self.program);
        let mut line = name.to_string_lossy().into_owned();
        for a in &self.args {
            line.push(' ');
            line.push_str(&a.to_string_lossy());
        }
        if let Some(d) = &self.dir {
            line.push_str(&format!(" (in {})", d.display()));
        }
        line
    }

    /// The command as set up (program, arguments, folder, environment; standard streams left
    /// as they are), for a test that drives the run itself: reads its output as it comes,
    /// signals it, or holds it open.
    pub fn command(self) -> Command {
        let mut command = match &self.shell_first {
            Some(script) => {
                let mut sh = Command::new("sh");
                sh.arg("-c")
                    .arg(format!("{script}; exec \"$0\" \"$@\""))
                    .arg(&self.program);
                sh
            }
            None => Command::new(&self.program),
        };
        command.args(&self.args).envs(self.envs.iter().cloned());
        if let Some(d) = &self.dir {
            command.current_dir(d);
        }
        command
    }

    /// Starts the run: stdin fed from a thread, stdout and stderr read as they come. For a test
    /// that acts while it runs (arranges a folder, sends a signal) before [`Running::finish`].
    pub fn spawn(mut self) -> Running {
        let what = self.describe();
        let limit = self.limit;
        let input = std::mem::replace(&mut self.stdin, Input::Closed);
        let stdout = self.stdout.take();
        let captured = stdout.is_none();
        let mut command = self.command();
        let bytes = match input {
            Input::Closed => {
                command.stdin(Stdio::null());
                None
            }
            Input::Bytes(b) => {
                command.stdin(Stdio::piped());
                Some(b)
            }
            Input::From(s) => {
                command.stdin(s);
                None
            }
        };
        command.stdout(stdout.unwrap_or_else(Stdio::piped));
        command.stderr(Stdio::piped());
        let started = Instant::now();
        let mut child = command
            .spawn()
            .unwrap_or_else(|e| panic!("{what}: does not start: {e}"));
        let writer = bytes.map(|b| feed(&mut child, b));
        let out = captured.then(|| Drain::start(child.stdout.take().expect("piped stdout")));
        let err = Some(Drain::start(child.stderr.take().expect("piped stderr")));
        Running {
            child: Some(child),
            what,
            started,
            limit,
            writer,
            out,
            err,
        }
    }

    /// Runs to the end and returns what it printed; a run past its time limit is killed and
    /// fails the test, naming the command and what it wrote to stderr.
    #[track_caller]
    pub fn output(self) -> Output {
        self.spawn().finish()
    }

    /// [`Run::output`] for a test that counts hangs itself: a run past its time limit is
    /// killed and returned with [`Output::timed_out`] set.
    pub fn output_allowing_timeout(self) -> Output {
        self.spawn().finish_allowing_timeout()
    }
}

/// A started run: see [`Run::spawn`]. Dropped before it is finished, it is killed, so that no
/// run outlives a failed test.
pub struct Running {
    child: Option<Child>,
    what: String,
    started: Instant,
    limit: Duration,
    writer: Option<JoinHandle<bool>>,
    out: Option<Drain>,
    err: Option<Drain>,
}

impl Running {
    /// The process id (the binary's: a [`Run::shell_first`] shell `exec`s it).
    pub fn id(&self) -> u32 {
        self.child.as_ref().expect("a run not yet finished").id()
    }

    /// Kills the run (SIGKILL) and reaps it: how it ended. [`Running::finish`] then returns at
    /// once.
    pub fn kill(&mut self) -> std::io::Result<ExitStatus> {
        let child = self.child.as_mut().expect("a run not yet finished");
        child.kill()?;
        child.wait()
    }

    /// Waits for the end and returns what the run printed; a run past its time limit is killed
    /// and fails the test, naming the command and what it wrote to stderr.
    #[track_caller]
    pub fn finish(self) -> Output {
        let out = self.finish_allowing_timeout();
        assert!(
            !out.timed_out,
            "{}: still running (or its output still open) after {:.0} s, killed as a hang; \
             stderr:\n{}",
            out.command,
            out.seconds,
            out.stderr_text()
        );
        out
    }

    /// [`Running::finish`] without the failure: a run past its time limit is killed and
    /// returned with [`Output::timed_out`] set.
    pub fn finish_allowing_timeout(mut self) -> Output {
        let mut child = self.child.take().expect("a run finishes once");
        let (out, err) = (self.out.take(), self.err.take());
        let pipes_done = || {
            [&out, &err]
                .iter()
                .all(|d| d.as_ref().is_none_or(Drain::done))
        };
        let (status, timed_out) = wait(&mut child, self.started + self.limit, pipes_done);
        let seconds = self.started.elapsed().as_secs_f64();
        let writer = self.writer.take();
        let stdin_written = writer.is_none_or(|w| join_within(w, GRACE).unwrap_or(false));
        Output {
            command: std::mem::take(&mut self.what),
            status,
            stdout: out.map(Drain::finish).unwrap_or_default(),
            stderr: err.map(Drain::finish).unwrap_or_default(),
            stdin_written,
            seconds,
            timed_out,
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if let Some(child) = self.child.as_mut() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Writes `bytes` to the child's stdin from a thread and closes it; the thread says whether
/// all of it went in.
fn feed(child: &mut Child, bytes: Vec<u8>) -> JoinHandle<bool> {
    let mut input = child.stdin.take().expect("piped stdin");
    std::thread::spawn(move || input.write_all(&bytes).is_ok())
}

/// Waits until the child has exited and `pipes_done`, or until `deadline`, when it kills a
/// child still running: its exit status and whether the deadline passed.
fn wait(child: &mut Child, deadline: Instant, pipes_done: impl Fn() -> bool) -> (ExitStatus, bool) {
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("wait on the run") {
            if pipes_done() {
                return (status, false);
            }
            if Instant::now() >= deadline {
                return (status, true);
            }
        } else if Instant::now() >= deadline {
            let _ = child.kill();
            return (child.wait().expect("wait on the killed run"), true);
        }
        // Short runs are timed closely; long ones are not woken a thousand times a second.
        let pause = started.elapsed() / 100;
        std::thread::sleep(pause.clamp(Duration::from_millis(1), Duration::from_millis(20)));
    }
}

/// A pipe read to its end on a thread of its own, into a buffer that can be taken at any time.
struct Drain {
    bytes: Arc<Mutex<Vec<u8>>>,
    thread: JoinHandle<()>,
}

impl Drain {
    fn start(mut pipe: impl Read + Send + 'static) -> Drain {
        let bytes = Arc::new(Mutex::new(Vec::new()));
        let sink = Arc::clone(&bytes);
        let thread = std::thread::spawn(move || {
            let mut chunk = [0u8; 1 << 16];
            while let Ok(n @ 1..) = pipe.read(&mut chunk) {
                sink.lock()
                    .expect("drain buffer")
                    .extend_from_slice(&chunk[..n]);
            }
        });
        Drain { bytes, thread }
    }

    /// Whether the pipe has reached its end.
    fn done(&self) -> bool {
        self.thread.is_finished()
    }

    /// What was read, once the pipe ends or [`GRACE`] has passed.
    fn finish(self) -> Vec<u8> {
        join_within(self.thread, GRACE);
        std::mem::take(&mut *self.bytes.lock().expect("drain buffer"))
    }
}

/// The thread's result if it ends within `grace`; `None` leaves it running (it holds nothing
/// but a pipe a process left behind keeps open).
fn join_within<T>(thread: JoinHandle<T>, grace: Duration) -> Option<T> {
    let deadline = Instant::now() + grace;
    while !thread.is_finished() {
        if Instant::now() >= deadline {
            return None;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    thread.join().ok()
}

/// What a run printed and how it ended.
#[derive(Debug)]
pub struct Output {
    /// The command line, for messages.
    pub command: String,
    /// How it ended (killed at the time limit: by SIGKILL, no exit code).
    pub status: ExitStatus,
    /// Standard output (empty when sent elsewhere with [`Run::stdout_to`]).
    pub stdout: Vec<u8>,
    /// Standard error.
    pub stderr: Vec<u8>,
    /// Whether all of the bytes given with [`Run::stdin`] went into the pipe before it closed.
    pub stdin_written: bool,
    /// Wall time from start to exit.
    pub seconds: f64,
    /// Whether it was killed for running past its time limit.
    pub timed_out: bool,
}

impl Output {
    /// The exit code (`None` when ended by a signal).
    pub fn code(&self) -> Option<i32> {
        self.status.code()
    }

    /// Standard output as text.
    pub fn stdout_text(&self) -> String {
        String::from_utf8_lossy(&self.stdout).into_owned()
    }

    /// Standard error as text.
    pub fn stderr_text(&self) -> String {
        String::from_utf8_lossy(&self.stderr).into_owned()
    }

    /// Asserts the run exited 0, printing its stderr otherwise.
    #[track_caller]
    pub fn assert_success(&self) -> &Output {
        self.assert_exit(0)
    }

    /// Asserts the run exited with `code`, printing its stderr otherwise.
    #[track_caller]
    pub fn assert_exit(&self, code: i32) -> &Output {
        assert_eq!(
            self.code(),
            Some(code),
            "{}: exit code; stderr:\n{}",
            self.command,
            self.stderr_text()
        );
        self
    }

    /// Asserts stderr holds `part`, printing it otherwise.
    #[track_caller]
    pub fn assert_stderr_contains(&self, part: &str) -> &Output {
        let err = self.stderr_text();
        assert!(
            err.contains(part),
            "{}: stderr lacks {part:?}:\n{err}",
            self.command
        );
        self
    }

    /// Asserts stdout holds `part`, printing it otherwise.
    #[track_caller]
    pub fn assert_stdout_contains(&self, part: &str) -> &Output {
        let out = self.stdout_text();
        assert!(
            out.contains(part),
            "{}: stdout lacks {part:?}:\n{out}",
            self.command
        );
        self
    }

    /// Asserts the run did not panic: never exit 101, never "panicked" on stderr.
    #[track_caller]
    pub fn assert_no_panic(&self) -> &Output {
        let err = self.stderr_text();
        assert!(
            self.code() != Some(101) && !err.contains("panicked"),
            "{}: panicked ({:?}): {err}",
            self.command,
            self.code()
        );
        self
    }

    /// Asserts the run took all of the standard input it was given.
    #[track_caller]
    pub fn assert_stdin_written(&self) -> &Output {
        assert!(
            self.stdin_written,
            "{}: closed its stdin before reading all of it; stderr:\n{}",
            self.command,
            self.stderr_text()
        );
        self
    }
}
