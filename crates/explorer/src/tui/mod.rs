//! The terminal face of the explorer: terminal setup and teardown (also on error, panic,
//! Ctrl-C, SIGINT, SIGTERM and SIGHUP), an input thread, and the event loop that redraws only when something changed, at
//! most [`FRAME_INTERVAL`] apart. Only this module knows the terminal.

pub mod axis;
pub mod render;
#[cfg(test)]
mod tests;

use crate::app::workers::{OptimizerOptions, Workers};
use crate::app::{App, Key, Msg};
use ratatui::backend::{Backend, CrosstermBackend};
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use ratatui::crossterm::{cursor, execute, terminal};
use ratatui::Terminal;
use render::Theme;
use std::io::BufWriter;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};
use stickslip_design::robust::Uncertainty;
use stickslip_engine::model::Design;

/// Shortest time between two frames (about 30 frames/s).
pub const FRAME_INTERVAL: Duration = Duration::from_millis(33);

/// Options of the explorer.
#[derive(Clone, Debug)]
pub struct Options {
    /// Colours and plot marker.
    pub theme: Theme,
    /// The optimizer thread's settings.
    pub optimizer: OptimizerOptions,
    /// What is not known about the robot: with it the Figures panel adds the robust figures.
    pub uncertainty: Option<Uncertainty>,
}

/// Restores the terminal when dropped: on return, on error and while unwinding.
struct TerminalGuard;

impl TerminalGuard {
    fn enter() -> std::io::Result<Self> {
        terminal::enable_raw_mode()?;
        let guard = TerminalGuard;
        // Bracketed paste: pasted text comes as one event, not as keys that would act.
        execute!(
            std::io::stdout(),
            terminal::EnterAlternateScreen,
            cursor::Hide,
            event::EnableBracketedPaste
        )?;
        Ok(guard)
    }
}

fn restore_terminal() {
    let _ = terminal::disable_raw_mode();
    let _ = execute!(
        std::io::stdout(),
        event::DisableBracketedPaste,
        terminal::LeaveAlternateScreen,
        cursor::Show
    );
}

impl Drop for TerminalGuard {
    fn drop(&mut self) {
        restore_terminal();
    }
}

/// Maps a terminal key event to the explorer's keys.
pub fn map_key(k: KeyEvent) -> Option<Key> {
    if k.kind == KeyEventKind::Release {
        return None;
    }
    let shift = k.modifiers.contains(KeyModifiers::SHIFT);
    Some(match k.code {
        KeyCode::Char('c') if k.modifiers.contains(KeyModifiers::CONTROL) => Key::Interrupt,
        KeyCode::Char(c) => Key::Char(c),
        KeyCode::Up => Key::Up,
        KeyCode::Down => Key::Down,
        KeyCode::Left => Key::Left { large: shift },
        KeyCode::Right => Key::Right { large: shift },
        KeyCode::PageUp => Key::PageUp,
        KeyCode::PageDown => Key::PageDown,
        KeyCode::Home => Key::Home,
        KeyCode::End => Key::End,
        KeyCode::Enter => Key::Enter,
        KeyCode::Esc => Key::Esc,
        KeyCode::Tab => Key::Tab,
        KeyCode::BackTab => Key::BackTab,
        KeyCode::Backspace => Key::Backspace,
        _ => return None,
    })
}

/// Why the explorer could not run or draw: the terminal refused (its backend's error, or an
/// input/output error setting it up).
#[derive(Debug, thiserror::Error)]
pub enum TerminalError {
    /// Setting up or restoring the terminal, or reading the working folder.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// Drawing or flushing through the backend.
    #[error("the terminal: {0}")]
    Backend(Box<dyn std::error::Error + Send + Sync>),
}

impl TerminalError {
    fn backend(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        TerminalError::Backend(Box::new(e))
    }
}

/// Runs the explorer in the terminal until the user quits.
pub fn run(design: Design, source: &str, options: Options) -> Result<(), TerminalError> {
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        restore_terminal();
        default_hook(info);
    }));
    // Before the terminal changes: a signal from then on must restore it.
    install_signal_quit();
    let guard = TerminalGuard::enter()?;
    let backend = CrosstermBackend::new(BufWriter::with_capacity(1 << 16, std::io::stdout()));
    let mut term = Terminal::new(backend)?;
    term.clear()?;
    let save_dir = std::env::current_dir()?;
    let (app, effects) = App::new(design, source);
    let app = if options.optimizer.enabled {
        app
    } else {
        app.without_optimizer()
    };
    let app = match &options.optimizer.study {
        Some(study) => app.with_study(study.clone()),
        None => app,
    };
    let (workers, from_workers) = Workers::start(&design, options.optimizer.clone(), &save_dir);
    let (app, workers) = match options.uncertainty.clone() {
        Some(u) => (app.with_robust(u.samples), workers.with_uncertainty(u)),
        None => (app, workers),
    };
    for e in effects {
        workers.perform(e);
    }
    // Input thread: terminal events into the same channel as the workers' messages.
    let input = workers.sender();
    std::thread::Builder::new()
        .name("input".into())
        .spawn(move || loop {
            let msg = match event::read() {
                Ok(Event::Key(k)) => map_key(k).map(Msg::Key),
                Ok(Event::Paste(text)) => Some(Msg::Paste(text)),
                Ok(Event::Resize(..)) => Some(Msg::Resize),
                Ok(_) => None,
                Err(_) => return,
            };
            if let Some(m) = msg {
                if input.send(m).is_err() {
                    return;
                }
            }
        })?;
    quit_on_signal_to(workers.sender());
    let result = run_loop(&mut term, app, &workers, &from_workers, &options.theme);
    drop(term);
    drop(guard);
    // The terminal is back; a worker still busy after the grace ends with the process.
    let _ = workers.stop();
    result.map(|_| ())
}

/// How long a signal waits for the loop to quit before it restores the terminal and exits by
/// itself: a safety net, since a handled SIGTERM no longer kills the process.
const SIGNAL_GRACE: Duration = Duration::from_secs(2);

/// Where a signal asks the loop to quit, once the loop exists; and whether one came before.
static QUIT_TO: std::sync::Mutex<Option<std::sync::mpsc::Sender<Msg>>> =
    std::sync::Mutex::new(None);
static QUIT_ASKED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// SIGINT from outside the terminal (kill -INT), SIGTERM and SIGHUP (the SSH connection
/// dropped) quit as Ctrl-C does, so the terminal is restored: raw mode off, the main screen
/// back, the cursor shown. Installed before the terminal is touched, so that a signal during
/// start-up is not the default kill; one that comes before the loop exists is passed on by
/// [`quit_on_signal_to`].
fn install_signal_quit() {
    let _ = ctrlc::set_handler(move || {
        QUIT_ASKED.store(true, std::sync::atomic::Ordering::SeqCst);
        let to_app = QUIT_TO.lock().ok().and_then(|t| t.clone());
        if let Some(tx) = to_app {
            let _ = tx.send(Msg::Key(Key::Interrupt));
        }
        // Normally the process has ended long before this sleep is over.
        std::thread::sleep(SIGNAL_GRACE);
        restore_terminal();
        std::process::exit(1);
    });
}

/// Signals from now on go to the loop through `to_app`; a signal that came earlier is sent now.
fn quit_on_signal_to(to_app: std::sync::mpsc::Sender<Msg>) {
    if let Ok(mut slot) = QUIT_TO.lock() {
        *slot = Some(to_app.clone());
    }
    if QUIT_ASKED.load(std::sync::atomic::Ordering::SeqCst) {
        let _ = to_app.send(Msg::Key(Key::Interrupt));
    }
}

/// What a run of the loop did, for benchmarks.
#[derive(Clone, Copy, Debug, Default)]
pub struct LoopStats {
    /// Frames drawn.
    pub frames: u64,
    /// Messages handled.
    pub messages: u64,
}

/// The event loop, generic over the backend so that tests and benchmarks run the real code:
/// wait for a message (key, worker result) with a timeout, update, and draw when something
/// changed and the last frame is at least [`FRAME_INTERVAL`] old; at once after a key or the
/// figures of a new design, which a user waits for (they come at the pace of keys, so the
/// frames they add are few).
pub fn run_loop<B: Backend>(
    term: &mut Terminal<B>,
    mut app: App,
    workers: &Workers,
    messages: &Receiver<Msg>,
    theme: &Theme,
) -> Result<(App, LoopStats), TerminalError>
where
    B::Error: Send + Sync + 'static,
{
    let mut stats = LoopStats::default();
    let (mut dirty, mut urgent) = (true, false);
    let mut last_draw = Instant::now() - FRAME_INTERVAL;
    loop {
        if dirty && (urgent || last_draw.elapsed() >= FRAME_INTERVAL) {
            (term.draw(|f| render::draw(f, &app, theme))).map_err(TerminalError::backend)?;
            stats.frames += 1;
            (dirty, urgent) = (false, false);
            last_draw = Instant::now();
        }
        let wait = if dirty {
            FRAME_INTERVAL.saturating_sub(last_draw.elapsed())
        } else {
            Duration::from_secs(1)
        };
        match messages.recv_timeout(wait) {
            Ok(first) => {
                let revision = app.revision;
                let mut next = Some(first);
                while let Some(msg) = next {
                    stats.messages += 1;
                    let waiting = app.figures.is_none();
                    urgent |= matches!(msg, Msg::Key(_));
                    for e in app.update(msg) {
                        workers.perform(e);
                    }
                    urgent |= waiting && app.figures.is_some();
                    next = messages.try_recv().ok();
                }
                dirty |= app.revision != revision;
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        // The clock, after each batch and at least every second (the wait above), so that a
        // status message gives way to the key bar.
        let revision = app.revision;
        app.update(Msg::Tick(Instant::now()));
        dirty |= app.revision != revision;
        if app.quitting {
            break;
        }
    }
    term.backend_mut().flush().map_err(TerminalError::backend)?;
    Ok((app, stats))
}
