//! The explorer's costs: render time per frame at 120×40 with a 400-point front; the time from a
//! key press to the bytes that show it while the optimizer keeps both cores busy; the bytes
//! written to the terminal per second when nothing changes and while the front updates; and the
//! time from a key that changes the design to the frame that shows its new figures while the
//! optimizer and a sweep run.
//!
//! `cargo bench --bench explorer` (prints a table; takes about half a minute).

use ratatui::backend::{Backend, ClearType, CrosstermBackend, TestBackend, WindowSize};
use ratatui::buffer::Cell;
use ratatui::layout::{Position, Rect, Size};
use ratatui::symbols::Marker;
use ratatui::{Terminal, TerminalOptions, Viewport};
use std::io::Write;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use stickslip::app::workers::{OptimizerOptions, Workers};
use stickslip::app::{fixtures, App, Key, Msg};
use stickslip::tui::render::{draw, Theme};
use stickslip::tui::run_loop;
use stickslip::Design;
use stickslip_test_support::fixtures::buffer_text;

const THEME: Theme = Theme {
    marker: Marker::Braille,
    color: true,
};

/// Bytes written, and when a watched text first appeared in them.
#[derive(Default)]
struct Tap {
    bytes: u64,
    recent: Vec<u8>,
    watch: Option<(String, Instant)>,
    seen: Option<Duration>,
}

#[derive(Clone, Default)]
struct TapWriter(Arc<Mutex<Tap>>);

impl Write for TapWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let mut t = self.0.lock().unwrap();
        t.bytes += buf.len() as u64;
        t.recent.extend_from_slice(buf);
        if let Some((text, since)) = t.watch.clone() {
            if t.seen.is_none() && String::from_utf8_lossy(&t.recent).contains(&text) {
                t.seen = Some(since.elapsed());
            }
        }
        if t.recent.len() > 1 << 16 {
            let cut = t.recent.len() - (1 << 15);
            t.recent.drain(..cut);
        }
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Table 4 with its figures and steady orbit, and a synthetic front of 400 members (the
/// test-support module the snapshot tests use).
fn full_front_app() -> App {
    fixtures::fed_app(Design::table4(), "bench", 400)
}

/// The text watched for and since when, and how long it took to show.
type Watched = Arc<Mutex<(Option<(String, Instant)>, Option<Duration>)>>;

/// A test backend that, on each flush, looks for a watched text on the whole screen and notes
/// when it first showed (a terminal's bytes carry only the changed cells, so a number whose
/// leading digits stay put never shows whole in them).
struct Watch {
    inner: TestBackend,
    watch: Watched,
}

impl Backend for Watch {
    type Error = <TestBackend as Backend>::Error;
    fn draw<'a, I: Iterator<Item = (u16, u16, &'a Cell)>>(
        &mut self,
        c: I,
    ) -> Result<(), Self::Error> {
        self.inner.draw(c)
    }
    fn hide_cursor(&mut self) -> Result<(), Self::Error> {
        self.inner.hide_cursor()
    }
    fn show_cursor(&mut self) -> Result<(), Self::Error> {
        self.inner.show_cursor()
    }
    fn get_cursor_position(&mut self) -> Result<Position, Self::Error> {
        self.inner.get_cursor_position()
    }
    fn set_cursor_position<P: Into<Position>>(&mut self, p: P) -> Result<(), Self::Error> {
        self.inner.set_cursor_position(p)
    }
    fn clear(&mut self) -> Result<(), Self::Error> {
        self.inner.clear()
    }
    fn clear_region(&mut self, t: ClearType) -> Result<(), Self::Error> {
        self.inner.clear_region(t)
    }
    fn size(&self) -> Result<Size, Self::Error> {
        self.inner.size()
    }
    fn window_size(&mut self) -> Result<WindowSize, Self::Error> {
        self.inner.window_size()
    }
    fn flush(&mut self) -> Result<(), Self::Error> {
        let mut w = self.watch.lock().unwrap();
        if let (Some((text, since)), None) = (&w.0, w.1) {
            if buffer_text(self.inner.buffer()).contains(text.as_str()) {
                w.1 = Some(since.elapsed());
            }
        }
        self.inner.flush()
    }
}

/// Key → the new design's nominal figures on screen, with the optimizer running and a sweep
/// restarted by every key (the sweep is of mh and the key steps mv, so the design leaves it).
fn key_to_figures() {
    let watch: Watched = Arc::new(Mutex::new((None, None)));
    let backend = Watch {
        inner: TestBackend::new(120, 40),
        watch: watch.clone(),
    };
    let mut term = Terminal::new(backend).unwrap();
    let design = Design::table4();
    let (app, effects) = App::new(design, "bench");
    let (workers, rx) = Workers::start(&design, OptimizerOptions::default(), &std::env::temp_dir());
    for e in effects {
        workers.perform(e);
    }
    let input = workers.sender();
    let handle = std::thread::spawn(move || {
        run_loop(&mut term, app, &workers, &rx, &THEME).unwrap();
        workers.stop();
    });
    // The same keys on a copy of the state give the design each key makes.
    let (mut shadow, _) = App::new(design, "bench");
    let press = |k: Key, shadow: &mut App| {
        shadow.update(Msg::Key(k));
        input.send(Msg::Key(k)).unwrap();
    };
    std::thread::sleep(Duration::from_secs(3));
    press(Key::Char('w'), &mut shadow);
    press(Key::Down, &mut shadow);
    let mut latencies = Vec::new();
    for i in 0..30 {
        let key = if i % 2 == 0 {
            Key::Right { large: false }
        } else {
            Key::Left { large: false }
        };
        let mut next = shadow.design;
        let f = &stickslip::app::fields::FIELDS[1];
        let direction = if i % 2 == 0 { 1.0 } else { -1.0 };
        next.set(f.key, f.step(next.get(f.key).unwrap(), direction, false))
            .unwrap();
        let v = stickslip::evaluate(&next).unwrap().mean_velocity;
        *watch.lock().unwrap() = (
            Some((format!("v    {:.5} mm/s", v * 1e3), Instant::now())),
            None,
        );
        press(key, &mut shadow);
        assert_eq!(shadow.design, next, "the bench steps mv");
        let deadline = Instant::now() + Duration::from_secs(2);
        while watch.lock().unwrap().1.is_none() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_micros(200));
        }
        latencies.push(watch.lock().unwrap().1.unwrap_or(Duration::from_secs(2)));
        std::thread::sleep(Duration::from_millis(250));
    }
    latencies.sort();
    println!(
        "key to the new design's figures with the optimizer running and a sweep restarted by the key: median {:.1} ms, max {:.1} ms (of {})",
        latencies[latencies.len() / 2].as_secs_f64() * 1e3,
        latencies.last().unwrap().as_secs_f64() * 1e3,
        latencies.len()
    );
    // The design was stepped and not saved: the first q asks, the second quits.
    input.send(Msg::Key(Key::Char('q'))).unwrap();
    input.send(Msg::Key(Key::Char('q'))).unwrap();
    handle.join().unwrap();
}

fn main() {
    if std::env::args().any(|a| a == "figures") {
        return key_to_figures();
    }
    // 1. Render time.
    let app = full_front_app();
    let mut term = Terminal::new(TestBackend::new(120, 40)).unwrap();
    let n = 300;
    let t = Instant::now();
    for _ in 0..n {
        term.draw(|f| draw(f, &app, &THEME)).unwrap();
    }
    println!(
        "render 120x40 with {} front points: {:.3} ms per frame",
        app.optimizer.points.len(),
        t.elapsed().as_secs_f64() * 1e3 / n as f64
    );
    let mut swept = full_front_app();
    fixtures::open_sweep(&mut swept, 3);
    let t = Instant::now();
    for _ in 0..n {
        term.draw(|f| draw(f, &swept, &THEME)).unwrap();
    }
    println!(
        "render 120x40 with {} front points and the sweep panel open: {:.3} ms per frame",
        swept.optimizer.points.len(),
        t.elapsed().as_secs_f64() * 1e3 / n as f64
    );

    // 2 and 3. The real loop on a crossterm backend writing into a tap.
    let tap = TapWriter::default();
    let backend = CrosstermBackend::new(tap.clone());
    let mut term = Terminal::with_options(
        backend,
        TerminalOptions {
            viewport: Viewport::Fixed(Rect::new(0, 0, 120, 40)),
        },
    )
    .unwrap();
    let design = Design::table4();
    let dir = std::env::temp_dir();
    let (app, effects) = App::new(design, "bench");
    let (workers, rx) = Workers::start(&design, OptimizerOptions::default(), &dir);
    for e in effects {
        workers.perform(e);
    }
    let input = workers.sender();
    let handle = std::thread::spawn(move || {
        let (_app, stats) = run_loop(&mut term, app, &workers, &rx, &THEME).unwrap();
        workers.stop();
        stats
    });
    std::thread::sleep(Duration::from_secs(4));
    let bytes_at = |d: Duration| {
        let b0 = tap.0.lock().unwrap().bytes;
        std::thread::sleep(d);
        (tap.0.lock().unwrap().bytes - b0) as f64 / d.as_secs_f64()
    };
    println!(
        "bytes/s while the optimizer runs and the traces stream: {:.0}",
        bytes_at(Duration::from_secs(3))
    );
    // Key latency: open the help (its title is one run of text) and time the bytes that show it.
    let mut latencies = Vec::new();
    for _ in 0..20 {
        {
            let mut t = tap.0.lock().unwrap();
            t.watch = Some(("stickslip explorer keys".to_string(), Instant::now()));
            t.seen = None;
            t.recent.clear();
        }
        // A new sweep (of M) starts with each press, so one runs beside the optimizer.
        input.send(Msg::Key(Key::Char('w'))).unwrap();
        input.send(Msg::Key(Key::Char('w'))).unwrap();
        input.send(Msg::Key(Key::Char('?'))).unwrap();
        let deadline = Instant::now() + Duration::from_secs(2);
        while tap.0.lock().unwrap().seen.is_none() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_micros(200));
        }
        latencies.push(tap.0.lock().unwrap().seen.unwrap_or(Duration::from_secs(2)));
        input.send(Msg::Key(Key::Esc)).unwrap();
        std::thread::sleep(Duration::from_millis(150));
    }
    latencies.sort();
    println!(
        "key to frame with the optimizer on both cores and a sweep running: median {:.1} ms, max {:.1} ms (of {})",
        latencies[latencies.len() / 2].as_secs_f64() * 1e3,
        latencies.last().unwrap().as_secs_f64() * 1e3,
        latencies.len()
    );
    // Nothing changing: freeze the traces and pause the optimizer.
    input.send(Msg::Key(Key::Char('f'))).unwrap();
    input.send(Msg::Key(Key::Char(' '))).unwrap();
    std::thread::sleep(Duration::from_secs(1));
    println!(
        "bytes/s with traces frozen and the optimizer paused: {:.0}",
        bytes_at(Duration::from_secs(3))
    );
    input.send(Msg::Key(Key::Char(' '))).unwrap();
    std::thread::sleep(Duration::from_millis(500));
    println!(
        "bytes/s with traces frozen and the optimizer running: {:.0}",
        bytes_at(Duration::from_secs(3))
    );
    input.send(Msg::Key(Key::Char('q'))).unwrap();
    let stats = handle.join().unwrap();
    println!(
        "loop: {} frames for {} messages",
        stats.frames, stats.messages
    );
    // 4. Key to figures.
    key_to_figures();
}
