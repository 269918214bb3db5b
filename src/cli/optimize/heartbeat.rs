//! A line on a log every [`LOG_EVERY`] while a generation is being evaluated: a batch
//! scheduler's log (or `nohup`'s) shows the run alive and where it is even when one generation
//! takes minutes, which the lines written between generations cannot.

use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// The longest a log of a run goes without a line.
pub const LOG_EVERY: Duration = Duration::from_secs(10);

/// What the last line said and when it was written, shared with the thread that writes the
/// heartbeat.
struct Last {
    at: Instant,
    /// The generation being evaluated (0: the initial population), and how many there are.
    generation: u64,
    generations: u64,
}

/// The heartbeat's thread; dropped, it stops.
pub struct Heartbeat {
    last: Arc<Mutex<Last>>,
    _stop: Sender<()>,
}

impl Heartbeat {
    /// Starts writing `still evaluating generation G/N, S s since the last line` to stderr
    /// whenever no line was written for [`LOG_EVERY`], from generation `generation` of
    /// `generations` on.
    pub fn start(generation: u64, generations: u64) -> Heartbeat {
        let last = Arc::new(Mutex::new(Last {
            at: Instant::now(),
            generation,
            generations,
        }));
        let (stop, stopped) = mpsc::channel::<()>();
        let shared = Arc::clone(&last);
        std::thread::spawn(move || loop {
            let wait = lock(&shared).at + LOG_EVERY;
            let left = wait.saturating_duration_since(Instant::now());
            match stopped.recv_timeout(left) {
                Err(RecvTimeoutError::Timeout) => beat(&shared),
                _ => return,
            }
        });
        Heartbeat { last, _stop: stop }
    }

    /// Generation `generation` is the next to be evaluated.
    pub fn next(&self, generation: u64) {
        lock(&self.last).generation = generation;
    }

    /// A line was just written.
    pub fn logged(&self) {
        lock(&self.last).at = Instant::now();
    }
}

/// Writes the heartbeat line if [`LOG_EVERY`] has passed since the last line.
fn beat(shared: &Mutex<Last>) {
    let mut last = lock(shared);
    let quiet = last.at.elapsed();
    if quiet < LOG_EVERY {
        return;
    }
    let (g, n) = (last.generation, last.generations);
    let what = match g {
        0 => format!("the initial population (generation 0/{n})"),
        g => format!("generation {g}/{n}"),
    };
    eprintln!(
        "still evaluating {what}, {:.0} s since the last line",
        quiet.as_secs_f64()
    );
    last.at = Instant::now();
}

fn lock(last: &Mutex<Last>) -> std::sync::MutexGuard<'_, Last> {
    last.lock().unwrap_or_else(PoisonError::into_inner)
}
