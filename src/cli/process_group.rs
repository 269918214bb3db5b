//! A command run as the leader of a process group of its own, so that it and everything it
//! starts (a pipeline's other commands, a job left in the background, GNU parallel's parts) end
//! together: signals go to the group's id, which stays valid while any member lives, even after
//! the shell that leads it has exited. A group is ended when the shell exits, when its
//! [`Group`] is dropped (on return, on error and while unwinding), and by [`end_all`], which a
//! signal handler calls before `process::exit` (that runs no destructor).

use std::os::unix::process::CommandExt;
use std::process::{ChildStdin, ChildStdout, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long a group's processes have to exit after SIGTERM (to remove a temporary file, to stop
/// their own children) before SIGKILL.
pub const GRACE: Duration = Duration::from_secs(1);

/// How often an ending group is looked at within the grace.
const POLL: Duration = Duration::from_millis(10);

/// The ids of the groups started and not yet dropped.
static RUNNING: Mutex<Vec<i32>> = Mutex::new(Vec::new());

/// A running group. A thread waits for its leader and ends the group when it exits.
pub struct Group {
    id: i32,
    leader: Option<JoinHandle<std::io::Result<ExitStatus>>>,
}

impl Group {
    /// Starts `command` as the leader of a new group, its stdin and stdout piped to the caller.
    pub fn spawn_piped(command: &mut Command) -> std::io::Result<(Group, ChildStdin, ChildStdout)> {
        command
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .process_group(0);
        // Listed before a signal handler can look: one that comes during the spawn waits.
        let mut running = lock();
        let mut child = command.spawn()?;
        let id = child.id() as i32;
        running.push(id);
        drop(running);
        let stdin = child.stdin.take().expect("stdin is piped");
        let stdout = child.stdout.take().expect("stdout is piped");
        let leader = std::thread::spawn(move || {
            let status = child.wait();
            // A job the leader left behind would hold the output open, and the reader with it.
            end(id);
            status
        });
        let group = Group {
            id,
            leader: Some(leader),
        };
        Ok((group, stdin, stdout))
    }

    /// A watchdog that ends the group (SIGTERM, then SIGKILL after [`GRACE`]) if it is still
    /// held after `limit`: a command that neither answers nor exits then fails its batch, its
    /// output closing as its processes end, instead of holding the run forever.
    pub fn watch(&self, limit: Duration) -> Watchdog {
        let (cancel, cancelled) = mpsc::channel::<()>();
        let fired = Arc::new(AtomicBool::new(false));
        let (flag, id) = (Arc::clone(&fired), self.id);
        std::thread::spawn(move || {
            if let Err(RecvTimeoutError::Timeout) = cancelled.recv_timeout(limit) {
                flag.store(true, Ordering::SeqCst);
                end(id);
            }
        });
        Watchdog {
            fired,
            _cancel: cancel,
        }
    }

    /// The leader's exit status, once it has exited and the rest of its group has been ended.
    pub fn wait(&mut self) -> std::io::Result<ExitStatus> {
        let leader = self
            .leader
            .take()
            .ok_or_else(|| std::io::Error::other("the command's exit was already taken"))?;
        leader
            .join()
            .unwrap_or_else(|_| Err(std::io::Error::other("the waiting thread panicked")))
    }
}

impl Drop for Group {
    /// Ends the group; the waiting thread then reaps the leader.
    fn drop(&mut self) {
        end(self.id);
        lock().retain(|&id| id != self.id);
    }
}

/// See [`Group::watch`]; dropped, it stands down.
pub struct Watchdog {
    fired: Arc<AtomicBool>,
    /// Dropped with the watchdog, which wakes its thread before the limit.
    _cancel: mpsc::Sender<()>,
}

impl Watchdog {
    /// Whether the limit passed and the group was ended.
    pub fn fired(&self) -> bool {
        self.fired.load(Ordering::SeqCst)
    }
}

/// Ends every group still running, and keeps the list locked until the guard returned is
/// dropped, so that none is started meanwhile: a caller about to exit holds it to the end.
pub fn end_all() -> MutexGuard<'static, Vec<i32>> {
    let running = lock();
    for &id in running.iter() {
        end(id);
    }
    running
}

fn lock() -> MutexGuard<'static, Vec<i32>> {
    RUNNING.lock().unwrap_or_else(PoisonError::into_inner)
}

/// SIGTERM to every process of group `id`, then SIGKILL to those left after [`GRACE`].
fn end(id: i32) {
    if !signal_group(id, libc::SIGTERM) {
        return;
    }
    let deadline = Instant::now() + GRACE;
    while Instant::now() < deadline {
        std::thread::sleep(POLL);
        if !runs(id) {
            return;
        }
    }
    signal_group(id, libc::SIGKILL);
}

/// Whether a process of group `id` still runs. An ended process not yet reaped (state Z) does
/// not: an orphan that `srun` leaves waits for init, which in a container may never reap it,
/// and waiting for it cost every generation the whole grace. Read from /proc (field 5 of
/// `stat` is the group); where there is none, any process of the group counts, zombies too.
fn runs(id: i32) -> bool {
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return signal_group(id, 0);
    };
    let group = id.to_string();
    entries.flatten().any(|e| {
        let stat = std::fs::read_to_string(e.path().join("stat")).unwrap_or_default();
        let Some((_, after)) = stat.rsplit_once(')') else {
            return false;
        };
        let fields: Vec<&str> = after.split_whitespace().collect();
        fields.get(2) == Some(&group.as_str()) && fields[0] != "Z"
    })
}

/// Sends `signal` to group `id` (0 only asks whether it has a process); false when it has none.
fn signal_group(id: i32, signal: libc::c_int) -> bool {
    // SAFETY: kill(2) takes plain integers and touches no memory of this process.
    unsafe { libc::kill(-id, signal) == 0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::BufRead;

    /// Whether a process of group `id` still runs five seconds on.
    fn left_running(id: i32) -> bool {
        (0..500).all(|_| {
            std::thread::sleep(POLL);
            runs(id)
        })
    }

    /// A shell that puts a long `sleep` in the background and prints its group's id.
    fn started() -> (Group, i32) {
        started_with("sleep 600 & echo $$; wait")
    }

    /// A shell running `script`, which prints its group's id first.
    fn started_with(script: &str) -> (Group, i32) {
        let mut command = Command::new("/bin/sh");
        command.args(["-c", script]);
        let (group, _stdin, stdout) = Group::spawn_piped(&mut command).unwrap();
        let mut line = String::new();
        std::io::BufReader::new(stdout)
            .read_line(&mut line)
            .unwrap();
        let id: i32 = line.trim().parse().unwrap();
        assert_eq!(id, group.id);
        (group, id)
    }

    #[test]
    fn dropping_the_group_ends_what_its_shell_started() {
        let (group, id) = started();
        drop(group);
        assert!(!left_running(id), "a process of the group is left");
    }

    #[test]
    fn unwinding_ends_the_group() {
        let mut id = 0;
        let unwound = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let (_group, started_id) = started();
            id = started_id;
            panic!("unwinding with the group running");
        }));
        assert!(unwound.is_err());
        assert!(
            id != 0 && !left_running(id),
            "a process of the group is left"
        );
    }

    #[test]
    fn a_background_job_ends_with_its_shell_and_so_does_the_output() {
        let mut command = Command::new("/bin/sh");
        // The job keeps the shell's stdout: the reader would wait for it for ten minutes.
        command.args(["-c", "sleep 600 & echo $$"]);
        let (mut group, _stdin, stdout) = Group::spawn_piped(&mut command).unwrap();
        let mut text = String::new();
        std::io::Read::read_to_string(&mut std::io::BufReader::new(stdout), &mut text).unwrap();
        let id: i32 = text.trim().parse().unwrap();
        assert!(group.wait().unwrap().success());
        assert!(!left_running(id), "the background job is left");
    }

    #[test]
    fn a_watchdog_ends_a_group_past_its_limit_and_one_dropped_in_time_does_not() {
        let (group, id) = started();
        let dog = group.watch(Duration::from_millis(50));
        assert!(!left_running(id), "the group outlived its limit");
        assert!(dog.fired(), "the group ended, but not by the watchdog");
        drop(group);
        let (group, id) = started_with("echo $$; sleep 1");
        drop(group.watch(Duration::from_millis(50)));
        std::thread::sleep(Duration::from_millis(200));
        assert!(
            signal_group(id, 0),
            "a watchdog stood down still ended the group"
        );
        drop(group);
    }

    /// An orphan that exits leaves a zombie in the group until init reaps it, which in a
    /// container may be never: ending the group does not wait the grace for it.
    #[test]
    fn ending_a_group_does_not_wait_for_its_zombies() {
        let (group, id) = started_with("echo $$; sh -c 'sleep 0.1 &'; sleep 0.5");
        std::thread::sleep(Duration::from_millis(300));
        let started = Instant::now();
        end(id);
        assert!(started.elapsed() < GRACE, "{:?}", started.elapsed());
        drop(group);
    }

    #[test]
    fn a_process_that_ignores_sigterm_is_killed_after_the_grace() {
        let (group, id) = started_with("trap '' TERM; sleep 600 & echo $$; wait");
        // This group alone: `end_all` would also end the groups of tests running beside this
        // one (a shell ended before its echo left another test reading nothing).
        end(id);
        assert!(!left_running(id), "a process of the group is left");
        drop(group);
    }
}
