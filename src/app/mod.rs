//! The explorer's core: its state, the messages that change it and a pure `update`. It knows
//! nothing of terminals: keys arrive as [`Key`], worker results as messages, and what must happen
//! outside (restart the simulation, command the optimizer, save a file) leaves as [`Effect`]s.
//! The terminal face (`tui`) and the headless driver ([`workers::Headless`]) run the same core.

pub mod fields;
pub mod workers;

use crate::metrics::Evaluation;
use crate::model::Design;
use crate::trace::Sample;
use fields::FIELDS;
use std::collections::VecDeque;

/// A key press, independent of the terminal library.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    /// A printable character.
    Char(char),
    /// Arrow up.
    Up,
    /// Arrow down.
    Down,
    /// Arrow left; `large` with Shift.
    Left {
        /// Shift held: a large step.
        large: bool,
    },
    /// Arrow right; `large` with Shift.
    Right {
        /// Shift held: a large step.
        large: bool,
    },
    /// Enter.
    Enter,
    /// Escape.
    Esc,
    /// Tab.
    Tab,
    /// Shift-Tab.
    BackTab,
    /// Backspace.
    Backspace,
    /// Ctrl-C.
    Interrupt,
}

/// Which panel keys act on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Focus {
    /// The design's parameters.
    Design,
    /// The Pareto front.
    Front,
}

/// A front member as the explorer shows it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrontPoint {
    /// v̄ (m/s).
    pub velocity: f64,
    /// P̄ (W).
    pub power: f64,
    /// No separation and constraints met.
    pub acceptable: bool,
    /// On the first front.
    pub first_front: bool,
    /// The variables: mh, mv, f, φ.
    pub x: [f64; 4],
}

/// What the optimizer thread reports after each generation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OptimizerView {
    /// Generations completed.
    pub generation: u64,
    /// Generations the run is set to.
    pub generations: u64,
    /// Evaluations so far.
    pub evaluations: u64,
    /// Recent evaluations per second.
    pub evaluations_per_second: f64,
    /// Size of the first front.
    pub front_size: usize,
    /// Acceptable members.
    pub acceptable: usize,
    /// Hypervolume of the feasible first front.
    pub hypervolume: f64,
    /// Whether it is stepping.
    pub running: bool,
    /// The population.
    pub points: Vec<FrontPoint>,
    /// Acceptable first-front points (indices into `points`), largest v̄/P̄ first.
    pub ranked: Vec<usize>,
}

/// Commands for the optimizer thread.
#[derive(Clone, Debug, PartialEq)]
pub enum OptimizerCommand {
    /// Stop stepping.
    Pause,
    /// Continue stepping.
    Resume,
    /// Start again from a new random population around this design.
    Restart(Box<Design>),
}

/// What `update` asks the outside world to do.
#[derive(Clone, Debug, PartialEq)]
pub enum Effect {
    /// Simulate this design from rest, streaming samples over `span` seconds; `version` tags
    /// the results so that stale ones are dropped.
    Simulate {
        /// The design.
        design: Box<Design>,
        /// Time span of the sparklines (s).
        span: f64,
        /// Tag of this design.
        version: u64,
    },
    /// Command the optimizer.
    Optimizer(OptimizerCommand),
    /// Write the design as a preset.
    Save(Box<Design>),
    /// Leave.
    Quit,
}

/// Messages into `update`.
#[derive(Clone, Debug)]
pub enum Msg {
    /// A key press.
    Key(Key),
    /// The figures of a design.
    Figures {
        /// Tag of the design.
        version: u64,
        /// The evaluation, or why it failed.
        result: Result<Evaluation, String>,
    },
    /// More samples of the running trace.
    Samples {
        /// Tag of the design.
        version: u64,
        /// New samples in time order.
        samples: Vec<Sample>,
    },
    /// A new optimizer report.
    Optimizer(OptimizerView),
    /// A preset was written (path) or could not be (message).
    Saved(Result<String, String>),
    /// The terminal changed size: nothing changes but the next frame.
    Resize,
}

/// Span choices of the sparklines (s).
pub const SPANS: [f64; 5] = [0.5e-3, 1e-3, 2e-3, 3e-3, 5e-3];
/// Samples kept per span.
pub const SAMPLES_PER_SPAN: usize = 240;

/// The explorer's state.
pub struct App {
    /// The design simulated and shown.
    pub design: Design,
    /// Where it came from.
    pub source: String,
    /// Focused panel.
    pub focus: Focus,
    /// Selected design field (index into [`FIELDS`]).
    pub field: usize,
    /// Text being typed into the selected field.
    pub editing: Option<String>,
    /// The last message and whether it is an error.
    pub message: Option<(String, bool)>,
    /// Figures of the current design (None while they are computed).
    pub figures: Option<Result<Evaluation, String>>,
    /// Recent samples, oldest first.
    pub samples: VecDeque<Sample>,
    /// Index into [`SPANS`].
    pub span_index: usize,
    /// The latest optimizer report.
    pub optimizer: OptimizerView,
    /// Position in `optimizer.ranked`.
    pub cursor: usize,
    /// Whether the user wants the optimizer running (its reports say whether it is).
    pub optimizer_wanted: bool,
    /// Sparklines frozen: new samples are dropped so the traces can be read.
    pub frozen: bool,
    /// Help shown.
    pub show_help: bool,
    /// Leaving.
    pub quitting: bool,
    /// Tag of the current design.
    pub version: u64,
    /// Counts changes that show on screen, so that the loop redraws only after one.
    pub revision: u64,
}

impl App {
    /// A new explorer on `design`; the effects start the workers.
    pub fn new(design: Design, source: &str) -> (Self, Vec<Effect>) {
        let app = App {
            design,
            source: source.to_string(),
            focus: Focus::Design,
            field: 0,
            editing: None,
            message: None,
            figures: None,
            samples: VecDeque::new(),
            span_index: 1,
            optimizer: OptimizerView {
                running: true,
                generations: design.optimizer.generations,
                ..OptimizerView::default()
            },
            cursor: 0,
            optimizer_wanted: true,
            frozen: false,
            show_help: false,
            quitting: false,
            version: 0,
            revision: 0,
        };
        let effects = vec![app.simulate_effect()];
        (app, effects)
    }

    /// The sparklines' span (s).
    pub fn span(&self) -> f64 {
        SPANS[self.span_index]
    }

    fn simulate_effect(&self) -> Effect {
        Effect::Simulate {
            design: Box::new(self.design),
            span: self.span(),
            version: self.version,
        }
    }

    /// The front point under the cursor.
    pub fn selected(&self) -> Option<&FrontPoint> {
        let i = *self.optimizer.ranked.get(self.cursor)?;
        self.optimizer.points.get(i)
    }

    fn say(&mut self, text: impl Into<String>, error: bool) {
        self.message = Some((text.into(), error));
    }

    /// A new design: restart the simulation with a new tag.
    fn design_changed(&mut self) -> Vec<Effect> {
        self.version += 1;
        self.figures = None;
        self.samples.clear();
        vec![self.simulate_effect()]
    }

    /// Applies a message; returns what must happen outside.
    pub fn update(&mut self, msg: Msg) -> Vec<Effect> {
        // Results of an older design, and samples while frozen, change nothing on screen.
        let ignored = match &msg {
            Msg::Figures { version, .. } => *version != self.version,
            Msg::Samples { version, .. } => *version != self.version || self.frozen,
            _ => false,
        };
        if ignored {
            return Vec::new();
        }
        self.revision += 1;
        match msg {
            Msg::Key(key) => self.key(key),
            Msg::Figures { result, .. } => {
                self.figures = Some(result);
                Vec::new()
            }
            Msg::Samples { samples, .. } => {
                self.samples.extend(samples);
                while self.samples.len() > SAMPLES_PER_SPAN {
                    self.samples.pop_front();
                }
                Vec::new()
            }
            Msg::Optimizer(view) => {
                // Keep the cursor on the same rank position, within bounds.
                self.optimizer = view;
                self.cursor = self
                    .cursor
                    .min(self.optimizer.ranked.len().saturating_sub(1));
                Vec::new()
            }
            Msg::Saved(Ok(path)) => {
                self.say(format!("saved the design to {path}"), false);
                Vec::new()
            }
            Msg::Saved(Err(e)) => {
                self.say(format!("could not save: {e}"), true);
                Vec::new()
            }
            Msg::Resize => Vec::new(),
        }
    }

    fn key(&mut self, key: Key) -> Vec<Effect> {
        if key == Key::Interrupt {
            self.quitting = true;
            return vec![Effect::Quit];
        }
        if let Some(text) = self.editing.as_mut() {
            match key {
                // Any character: what cannot be read as a number is refused on Enter, quoted.
                Key::Char(c) => text.push(c),
                Key::Backspace => {
                    text.pop();
                }
                Key::Esc => {
                    self.editing = None;
                    self.say("edit cancelled", false);
                }
                Key::Enter => {
                    let text = self.editing.take().unwrap_or_default();
                    return self.apply_typed(&text);
                }
                _ => {}
            }
            return Vec::new();
        }
        if self.show_help {
            self.show_help = false;
            if matches!(key, Key::Char('?') | Key::Esc) {
                return Vec::new();
            }
        }
        match key {
            Key::Char('q') => {
                self.quitting = true;
                vec![Effect::Quit]
            }
            Key::Char('?') => {
                self.show_help = true;
                Vec::new()
            }
            Key::Tab | Key::BackTab => {
                self.focus = match self.focus {
                    Focus::Design => Focus::Front,
                    Focus::Front => Focus::Design,
                };
                Vec::new()
            }
            Key::Up | Key::Char('k') => {
                self.move_cursor(-1);
                Vec::new()
            }
            Key::Down | Key::Char('j') => {
                self.move_cursor(1);
                Vec::new()
            }
            Key::Left { large } => self.step_field(-1.0, large),
            Key::Right { large } => self.step_field(1.0, large),
            Key::Char('h') => self.step_field(-1.0, false),
            Key::Char('l') => self.step_field(1.0, false),
            Key::Char('H') => self.step_field(-1.0, true),
            Key::Char('L') => self.step_field(1.0, true),
            Key::Enter if self.focus == Focus::Design => {
                self.editing = Some(String::new());
                let f = &FIELDS[self.field];
                self.say(
                    format!(
                        "type {} in {} (or with a unit), Enter to apply, Esc to cancel",
                        f.label(),
                        f.unit()
                    ),
                    false,
                );
                Vec::new()
            }
            Key::Enter | Key::Char('a') => self.apply_selected(),
            Key::Char('b') => {
                self.cursor = 0;
                self.focus = Focus::Front;
                if self.optimizer.ranked.is_empty() {
                    self.say("no acceptable front member yet", true);
                }
                Vec::new()
            }
            Key::Char(' ') | Key::Char('p') => {
                self.optimizer_wanted = !self.optimizer_wanted;
                let cmd = if self.optimizer_wanted {
                    self.say("optimizer resumed", false);
                    OptimizerCommand::Resume
                } else {
                    self.say("optimizer paused", false);
                    OptimizerCommand::Pause
                };
                vec![Effect::Optimizer(cmd)]
            }
            Key::Char('r') => {
                self.optimizer_wanted = true;
                self.cursor = 0;
                self.say("optimizer restarted around the current design", false);
                vec![Effect::Optimizer(OptimizerCommand::Restart(Box::new(
                    self.design,
                )))]
            }
            Key::Char('s') => vec![Effect::Save(Box::new(self.design))],
            Key::Char('f') => {
                self.frozen = !self.frozen;
                self.say(
                    if self.frozen {
                        "sparklines frozen (f to go on)"
                    } else {
                        "sparklines live"
                    },
                    false,
                );
                Vec::new()
            }
            Key::Char('t') | Key::Char('T') => {
                let n = SPANS.len();
                self.span_index = if key == Key::Char('t') {
                    (self.span_index + 1) % n
                } else {
                    (self.span_index + n - 1) % n
                };
                self.say(
                    format!("sparklines span {:.1} ms", self.span() * 1e3),
                    false,
                );
                self.samples.clear();
                self.version += 1;
                self.figures = None;
                vec![self.simulate_effect()]
            }
            _ => Vec::new(),
        }
    }

    fn move_cursor(&mut self, delta: isize) {
        match self.focus {
            Focus::Design => {
                let n = FIELDS.len() as isize;
                self.field = ((self.field as isize + delta).rem_euclid(n)) as usize;
            }
            Focus::Front => {
                let n = self.optimizer.ranked.len();
                if n > 0 {
                    self.cursor = (self.cursor as isize + delta).clamp(0, n as isize - 1) as usize;
                }
            }
        }
    }

    fn step_field(&mut self, direction: f64, large: bool) -> Vec<Effect> {
        if self.focus != Focus::Design {
            return Vec::new();
        }
        let f = &FIELDS[self.field];
        let current = self.design.get(f.key).unwrap_or(0.0);
        let next = f.step(current, direction, large);
        match self.design.set(f.key, next) {
            Ok(()) => {
                self.message = None;
                self.design_changed()
            }
            Err(e) => {
                self.say(e, true);
                Vec::new()
            }
        }
    }

    fn apply_typed(&mut self, text: &str) -> Vec<Effect> {
        let f = &FIELDS[self.field];
        let checked = f.parse_text(text).and_then(|value| {
            let mut candidate = self.design;
            candidate.set(f.key, value).map(|()| (candidate, value))
        });
        match checked {
            Ok((candidate, value)) => {
                self.design = candidate;
                self.say(format!("{} set to {}", f.label(), f.show(value)), false);
                self.design_changed()
            }
            Err(e) => {
                self.say(format!("refused: {e}; {} unchanged", f.label()), true);
                Vec::new()
            }
        }
    }

    fn apply_selected(&mut self) -> Vec<Effect> {
        let Some(p) = self.selected().copied() else {
            self.say("no front member to apply yet", true);
            return Vec::new();
        };
        // The optimiser's variables, in its order; a member outside a key's range (it cannot be:
        // the bounds lie inside, a unit test checks) is refused rather than applied in part.
        let mut design = self.design;
        let keys = crate::study::paper_variables()
            .into_iter()
            .map(|v| v.spec.key);
        if let Err(e) = keys.zip(p.x).try_for_each(|(key, v)| design.set(key, v)) {
            self.say(format!("cannot apply that member: {e}"), true);
            return Vec::new();
        }
        self.design = design;
        self.say(
            format!(
                "applied front member #{} by v/P to the simulation",
                self.cursor + 1
            ),
            false,
        );
        self.design_changed()
    }
}
