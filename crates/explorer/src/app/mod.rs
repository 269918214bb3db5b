//! The explorer's core: its state, the messages that change it and a pure `update`. It knows
//! nothing of terminals: keys arrive as [`Key`], worker results as messages, and what must happen
//! outside (restart the simulation, command the optimizer, save a file) leaves as [`Effect`]s.
//! The terminal face (`tui`) and the headless driver ([`workers::Headless`]) run the same core.

pub mod drive;
pub mod fields;
#[cfg(any(test, feature = "fixtures"))]
pub mod fixtures;
pub mod keymap;
pub mod study;
pub mod sweep;
#[cfg(test)]
mod tests;
pub mod workers;

use fields::{Field, FIELDS};
use keymap::Action;
use std::collections::VecDeque;
use std::time::{Duration, Instant};
use stickslip_design::robust::RobustFigures;
use stickslip_design::study::Study;
use stickslip_engine::metrics::Evaluation;
use stickslip_engine::model::Design;
use stickslip_engine::trace::Sample;
use study::{meets, LIMITS};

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
    /// Page up.
    PageUp,
    /// Page down.
    PageDown,
    /// Home.
    Home,
    /// End.
    End,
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
#[derive(Clone, Debug, PartialEq)]
pub struct FrontPoint {
    /// v̄ (m/s).
    pub velocity: f64,
    /// P̄, the friction power at the contacts (W).
    pub power: f64,
    /// P_in, the mean power the stacks deliver: what the amplifier must supply (W).
    pub input_power: f64,
    /// No separation and constraints met.
    pub acceptable: bool,
    /// On the first front.
    pub first_front: bool,
    /// N_min (N).
    pub min_normal_force: f64,
    /// The study's variables, in its order (SI).
    pub x: Vec<f64>,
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
    /// Acceptable members as the optimizer judged them, under the study it ran (the panels count
    /// them under the study as it is now: [`App::acceptable_count`]).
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
    /// Start again from a new random population around this design, on this study.
    Restart(Box<Design>, Box<Study>),
    /// Go on around this design under this (changed) study from these members' variables,
    /// evaluated anew, running or paused as before.
    Continue(Box<Design>, Box<Study>, Vec<Vec<f64>>),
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
        /// Stream the transient from rest rather than the steady-state orbit.
        from_rest: bool,
    },
    /// Command the optimizer.
    Optimizer(OptimizerCommand),
    /// Write the design as a preset.
    Save(Box<Design>),
    /// Sweep `key` over `values` around `design`, streaming [`Msg::SweepPoint`]s tagged
    /// `version`.
    Sweep {
        /// The design.
        design: Box<Design>,
        /// The key swept.
        key: &'static str,
        /// Its values (SI).
        values: Vec<f64>,
        /// Tag of this sweep.
        version: u64,
    },
    /// Compute the robust figures of `design` under the explorer's uncertainty (after its
    /// nominal figures came), streaming [`Msg::Robust`] tagged `version`.
    Robust {
        /// The design.
        design: Box<Design>,
        /// Tag of the design.
        version: u64,
    },
    /// Leave.
    Quit,
}

/// Messages into `update`.
#[derive(Clone, Debug)]
pub enum Msg {
    /// A key press.
    Key(Key),
    /// Text pasted into the terminal (bracketed paste): text for a field being typed, never
    /// keys, so that a `q` or an `s` in it does nothing.
    Paste(String),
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
    /// The clock, now: a status message older than [`MESSAGE_TIME`] gives way to the key bar.
    /// The event loop sends one after each batch of messages and at least every second.
    Tick(Instant),
    /// A preset was written (path) or could not be (message).
    Saved(Result<String, String>),
    /// The terminal changed size: nothing changes but the next frame.
    Resize,
    /// Which way v̄ and P̄ move for a +1 % step of each design field.
    Sensitivity {
        /// Tag of the design.
        version: u64,
        /// Per field of [`FIELDS`]: the relative change of (v̄, P̄), `None` where the stepped
        /// design failed or the field is at its upper bound.
        changes: Vec<Option<(f64, f64)>>,
    },
    /// The robust figures of a design, or why there are none.
    Robust {
        /// Tag of the design.
        version: u64,
        /// The figures, or the reason they failed.
        result: Result<RobustFigures, String>,
    },
    /// One point of a sweep.
    SweepPoint {
        /// Tag of the sweep.
        version: u64,
        /// Which point.
        index: usize,
        /// Its figures, or why the evaluation failed.
        result: Result<sweep::SweepPoint, String>,
    },
}

/// Span choices of the sparklines (s).
pub const SPANS: [f64; 5] = [0.5e-3, 1e-3, 2e-3, 3e-3, 5e-3];
/// Samples kept per span.
pub const SAMPLES_PER_SPAN: usize = 240;
/// Changes `u` can undo.
pub const UNDO_DEPTH: usize = 200;
/// Members a page key moves through the front list.
pub const PAGE: usize = 10;
/// How long a status message stays before the key bar comes back.
pub const MESSAGE_TIME: Duration = Duration::from_secs(4);
/// Longest text a paste makes of a field being typed, in characters: far more than a value with
/// its unit takes, far less than a pasted page.
pub const PASTE_LIMIT: usize = 40;

/// How the front list is ordered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Order {
    /// Largest v̄/P̄ first (the paper's choice first).
    Ratio,
    /// Fastest first.
    Velocity,
    /// Least friction power P̄ first.
    Power,
    /// Least input power P_in first (what the amplifier delivers).
    InputPower,
    /// Largest N_min first.
    NormalForce,
}

impl Order {
    /// The next order `o` gives.
    pub fn next(self) -> Order {
        match self {
            Order::Ratio => Order::Velocity,
            Order::Velocity => Order::Power,
            Order::Power => Order::InputPower,
            Order::InputPower => Order::NormalForce,
            Order::NormalForce => Order::Ratio,
        }
    }

    /// As the front's title shows it: the two powers by name, so that neither is taken for
    /// the other.
    pub fn name(self) -> &'static str {
        match self {
            Order::Ratio => "v/P",
            Order::Velocity => "v",
            Order::Power => "P friction",
            Order::InputPower => "P input",
            Order::NormalForce => "Nmin",
        }
    }

    /// The order a study's `select` asks for, if the list can order by it (v̄/P̄ and v̄ up, P̄
    /// and P_in down, N_min up).
    pub fn of_select(select: &stickslip_design::study::Objective) -> Option<Order> {
        use stickslip_design::study::Sense::{Max, Min};
        if select.measure.is_robust() {
            return None;
        }
        use stickslip_engine::figures::Fig;
        match (select.sense, select.measure.figure.id) {
            (Max, Fig::Ratio) => Some(Order::Ratio),
            (Max, Fig::MeanVelocity) => Some(Order::Velocity),
            (Min, Fig::MeanPower) => Some(Order::Power),
            (Min, Fig::InputPower) => Some(Order::InputPower),
            (Max, Fig::MinNormalForce) => Some(Order::NormalForce),
            _ => None,
        }
    }

    /// The sort key, larger first.
    fn key(self, p: &FrontPoint) -> f64 {
        match self {
            Order::Ratio => p.velocity / p.power,
            Order::Velocity => p.velocity,
            Order::Power => -p.power,
            Order::InputPower => -p.input_power,
            Order::NormalForce => p.min_normal_force,
        }
    }
}

/// A design on screen and where it came from, as undo keeps it.
#[derive(Clone, Debug, PartialEq)]
pub struct Origin {
    /// The design.
    pub design: Design,
    /// Where it came from: the preset's name or the front member applied.
    pub source: String,
    /// Whether it was edited since.
    pub edited: bool,
}

/// The robust figures of the design on screen, when the explorer has an uncertainty.
#[derive(Clone, Debug, PartialEq)]
pub struct RobustPanel {
    /// Samples per design.
    pub samples: usize,
    /// The current design's robust figures; `None` while they are computed.
    pub result: Option<Result<RobustFigures, String>>,
}

/// The explorer's state.
pub struct App {
    /// The design simulated and shown.
    pub design: Design,
    /// Where the current design came from and whether it was edited since.
    pub source: String,
    /// Whether the design was edited since it came from `source`.
    pub edited: bool,
    /// The study the optimizer runs (its Study group is edited in the Design panel).
    pub study: Study,
    /// The preset's design and name, for `R`.
    pub preset: (Design, String),
    /// Earlier designs, newest last, for `u`.
    pub history: Vec<Origin>,
    /// Focused panel.
    pub focus: Focus,
    /// Selected field: an index into [`App::fields`], then into [`LIMITS`] (the Study group).
    pub field: usize,
    /// Text being typed into the selected field.
    pub editing: Option<String>,
    /// The last message and whether it is an error.
    pub message: Option<(String, bool)>,
    /// When the first tick saw the message (it goes [`MESSAGE_TIME`] later).
    pub message_since: Option<Instant>,
    /// `q` was pressed on an unsaved design: the next key, if `q` too, quits.
    pub quit_asked: bool,
    /// The design last saved, once the save is confirmed.
    pub saved: Option<Design>,
    /// The design being saved.
    pub saving: Option<Design>,
    /// Figures of the current design (None while they are computed).
    pub figures: Option<Result<Evaluation, String>>,
    /// The robust figures (`None` without an uncertainty: nothing robust shows).
    pub robust: Option<RobustPanel>,
    /// Per design field, how v̄ and P̄ move for a +1 % step (relative), once computed.
    pub sensitivity: Option<Vec<Option<(f64, f64)>>>,
    /// Recent samples, oldest first.
    pub samples: VecDeque<Sample>,
    /// Index into [`SPANS`].
    pub span_index: usize,
    /// Traces show the transient from rest instead of the steady-state orbit.
    pub from_rest: bool,
    /// The preset design's (P̄ mW, v̄ mm/s) once its figures came, for the front's scatter.
    pub preset_point: Option<(f64, f64)>,
    /// The latest optimizer report.
    pub optimizer: OptimizerView,
    /// Whether there is an optimizer at all (`--no-optimizer`).
    pub optimizer_enabled: bool,
    /// The front list's order.
    pub order: Order,
    /// The ranked members (indices into `optimizer.points`) in `order`.
    pub ordered: Vec<usize>,
    /// Position in `ordered`.
    pub cursor: usize,
    /// Whether the user wants the optimizer running (its reports say whether it is).
    pub optimizer_wanted: bool,
    /// Sparklines frozen: new samples are dropped so the traces can be read.
    pub frozen: bool,
    /// The sweep panel, when open.
    pub sweep: Option<sweep::Sweep>,
    /// Tags sweeps.
    pub sweep_version: u64,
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
            edited: false,
            study: Study::constrained(&design),
            preset: (design, source.to_string()),
            history: Vec::new(),
            focus: Focus::Design,
            field: 0,
            editing: None,
            message: None,
            message_since: None,
            quit_asked: false,
            saved: None,
            saving: None,
            figures: None,
            robust: None,
            sensitivity: None,
            samples: VecDeque::new(),
            span_index: 1,
            from_rest: false,
            preset_point: None,
            optimizer: OptimizerView {
                running: true,
                generations: design.optimizer.generations,
                ..OptimizerView::default()
            },
            optimizer_enabled: true,
            order: Order::Ratio,
            ordered: Vec::new(),
            cursor: 0,
            optimizer_wanted: true,
            frozen: false,
            sweep: None,
            sweep_version: 0,
            show_help: false,
            quitting: false,
            version: 0,
            revision: 0,
        };
        let effects = vec![app.simulate_effect()];
        (app, effects)
    }

    /// The same explorer on `study` (the preset's `[study]` and `--vary`, `--objective`,
    /// `--constraint`); its `select` orders the front list where the list can order by it, and
    /// is named as not followed otherwise.
    pub fn with_study(mut self, study: Study) -> Self {
        if let Some(select) = &study.select {
            match Order::of_select(select) {
                Some(order) => self.order = order,
                None => self.say(
                    format!(
                        "the study selects {}: the front list orders by v/P, v, P friction, P \
                         input or Nmin (o)",
                        select.text()
                    ),
                    false,
                ),
            }
        }
        self.study = study;
        self
    }

    /// The same explorer with robust figures over `samples` samples per design (the preset's
    /// `[uncertainty]` or `--uncertainty FILE`; the workers hold the uncertainty itself).
    pub fn with_robust(mut self, samples: usize) -> Self {
        self.robust = Some(RobustPanel {
            samples,
            result: None,
        });
        self
    }

    /// Whether a member is acceptable under the study as it is now: as the optimizer judged
    /// it, and within the Study group's bounds (tightened since, perhaps).
    pub fn acceptable(&self, p: &FrontPoint) -> bool {
        p.acceptable && meets(&self.study, p)
    }

    /// How many members of the population are acceptable under the study as it is now: the
    /// count beside the list, which holds only such members.
    pub fn acceptable_count(&self) -> usize {
        let points = self.optimizer.points.iter();
        points.filter(|p| self.acceptable(p)).count()
    }

    /// Why the list is empty: no acceptable member at all, or none on the first front yet
    /// (a bound just changed re-marks the members before the optimizer has ranked them anew).
    pub fn no_member_text(&self) -> &'static str {
        if self.acceptable_count() == 0 {
            "no acceptable member yet"
        } else {
            "no acceptable member on the front yet"
        }
    }

    /// The same explorer without an optimizer (`--no-optimizer`): its panels say so.
    pub fn without_optimizer(mut self) -> Self {
        self.optimizer_enabled = false;
        self.optimizer.running = false;
        self.optimizer_wanted = false;
        self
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
            from_rest: self.from_rest,
        }
    }

    /// The front point under the cursor.
    pub fn selected(&self) -> Option<&FrontPoint> {
        let i = *self.ordered.get(self.cursor)?;
        self.optimizer.points.get(i)
    }

    /// The best v̄/P̄ member within the study's bounds as they are now.
    pub fn best(&self) -> Option<&FrontPoint> {
        let i = *self.ordered.get(self.best_position())?;
        self.optimizer.points.get(i)
    }

    /// The position of the best v̄/P̄ member in the list.
    fn best_position(&self) -> usize {
        let points = &self.optimizer.points;
        let ratio = |i: usize| points[i].velocity / points[i].power;
        (0..self.ordered.len())
            .max_by(|&a, &b| {
                ratio(self.ordered[a])
                    .total_cmp(&ratio(self.ordered[b]))
                    .then(b.cmp(&a))
            })
            .unwrap_or(0)
    }

    /// Sorts the ranked members into `order`. With `follow` (the same population, sorted
    /// anew) the cursor stays on its member; a new generation's indices name other members,
    /// so the cursor keeps its place in the list.
    fn reorder(&mut self, follow: bool) {
        let current = self.ordered.get(self.cursor).copied().filter(|_| follow);
        let points = &self.optimizer.points;
        let order = self.order;
        let study = &self.study;
        let mut ordered: Vec<usize> = self
            .optimizer
            .ranked
            .iter()
            .copied()
            .filter(|&i| meets(study, &points[i]))
            .collect();
        // Stable: ties keep their v̄/P̄ rank.
        ordered.sort_by(|&a, &b| order.key(&points[b]).total_cmp(&order.key(&points[a])));
        self.ordered = ordered;
        let found = current.and_then(|c| self.ordered.iter().position(|&i| i == c));
        self.cursor = found
            .unwrap_or(self.cursor)
            .min(self.ordered.len().saturating_sub(1));
    }

    fn say(&mut self, text: impl Into<String>, error: bool) {
        self.message = Some((text.into(), error));
        self.message_since = None;
    }

    /// Whether quitting would lose the design: it is neither the preset's nor the one saved
    /// last.
    pub fn unsaved(&self) -> bool {
        self.design != self.preset.0 && Some(self.design) != self.saved
    }

    /// The clock: the first tick after a message stamps it, one [`MESSAGE_TIME`] later clears
    /// it (and a pending "q again to quit" with it); the prompt of a value being typed stays.
    fn tick(&mut self, now: Instant) {
        if self.message.is_none() || self.editing.is_some() {
            return;
        }
        match self.message_since {
            None => self.message_since = Some(now),
            Some(since) if now.saturating_duration_since(since) >= MESSAGE_TIME => {
                self.message = None;
                self.message_since = None;
                self.quit_asked = false;
                self.revision += 1;
            }
            Some(_) => {}
        }
    }

    /// A new design: restart the simulation with a new tag, and the sweep when the design left
    /// it (a change of the swept field itself only moves its mark).
    fn design_changed(&mut self) -> Vec<Effect> {
        self.version += 1;
        self.figures = None;
        if let Some(r) = self.robust.as_mut() {
            r.result = None;
        }
        self.sensitivity = None;
        self.samples.clear();
        let mut effects = vec![self.simulate_effect()];
        if let Some(s) = &self.sweep {
            if !s.covers(&self.design) {
                effects.push(self.open_sweep(s.field));
            }
        }
        effects
    }

    /// Opens (or restarts) the sweep of a design field around the design.
    fn open_sweep(&mut self, field: Field) -> Effect {
        self.sweep_version += 1;
        let s = sweep::Sweep::new(field, self.design, self.sweep_version);
        let effect = Effect::Sweep {
            design: Box::new(self.design),
            key: field.key,
            values: s.values.clone(),
            version: s.version,
        };
        self.sweep = Some(s);
        effect
    }

    fn close_sweep(&mut self) {
        if self.sweep.take().is_some() {
            self.say("sweep closed", false);
        }
    }

    fn toggle_sweep(&mut self) -> Vec<Effect> {
        if self.sweep.is_some() {
            self.close_sweep();
            return Vec::new();
        }
        let Some(field) = self.selected_field() else {
            self.say("w sweeps a design field, not a study bound", true);
            return Vec::new();
        };
        if field.is_choice() {
            let text = format!("w sweeps a number: ←/→ cycle {}", field.label());
            self.say(text, true);
            return Vec::new();
        }
        self.say(
            ", . move along the sweep, Enter sets the field, w or Esc closes",
            false,
        );
        vec![self.open_sweep(field)]
    }

    /// Moves the sweep's selected point.
    fn sweep_move(&mut self, delta: isize) {
        if let Some(s) = self.sweep.as_mut() {
            let last = s.values.len() as isize - 1;
            s.selected = (s.selected as isize + delta).clamp(0, last) as usize;
        }
    }

    /// Sets the swept field to the selected point.
    fn sweep_apply(&mut self) -> Vec<Effect> {
        let Some(s) = &self.sweep else {
            return Vec::new();
        };
        let (f, value) = (s.field, s.values[s.selected]);
        if let Some(i) = self.fields().iter().position(|g| g.key == f.key) {
            self.field = i;
        }
        match self.with_value(&f, value) {
            Ok(design) => {
                self.say(
                    format!("{} set to {} from the sweep", f.label(), f.show(value)),
                    false,
                );
                self.set_design(design, None)
            }
            Err(e) => {
                self.say(e, true);
                Vec::new()
            }
        }
    }

    /// The design's fields in display order: [`FIELDS`], then the waveform fields its shapes
    /// read ([`fields::wave_fields`]), so that a sine design shows no rise, hold or Fourier row.
    pub fn fields(&self) -> Vec<Field> {
        let mut all = FIELDS.to_vec();
        all.extend(fields::wave_fields(&self.design));
        all
    }

    /// The design field selected, if the cursor is on one.
    pub fn selected_field(&self) -> Option<Field> {
        self.fields().get(self.field).copied()
    }

    /// The design with field `f` at `value`, if the key's range and the relations between keys
    /// (a trapezoid's 2·rise + hold <= 1) allow it: a design the explorer holds is one a preset
    /// may hold, so that `s` never writes a file that does not read back.
    fn with_value(&self, f: &Field, value: f64) -> Result<Design, String> {
        let mut design = self.design;
        design.set(f.key, value).map_err(|e| e.to_string())?;
        design.check_consistency()?;
        Ok(design)
    }

    /// Where the cursor is, by key or by bound: a change of shape adds or takes away rows, and
    /// the cursor stays on what it was on.
    fn selection(&self) -> Result<&'static str, usize> {
        let fields = self.fields();
        match fields.get(self.field) {
            Some(f) => Ok(f.key),
            None => Err(self.field - fields.len()),
        }
    }

    /// Puts the cursor back on `selection` among the fields of the design now; on a key that
    /// went, on the row where it was (the last field at most).
    fn reselect(&mut self, selection: Result<&'static str, usize>) {
        let fields = self.fields();
        self.field = match selection {
            Ok(key) => match fields.iter().position(|f| f.key == key) {
                Some(i) => i,
                None => self.field.min(fields.len() - 1),
            },
            Err(bound) => fields.len() + bound,
        };
    }

    /// Replaces the design, keeping the old one for undo.
    fn set_design(&mut self, design: Design, source: Option<String>) -> Vec<Effect> {
        let selection = self.selection();
        if self.history.len() >= UNDO_DEPTH {
            self.history.remove(0);
        }
        self.history.push(Origin {
            design: self.design,
            source: self.source.clone(),
            edited: self.edited,
        });
        self.design = design;
        self.reselect(selection);
        match source {
            Some(s) => {
                self.source = s;
                self.edited = false;
            }
            None => self.edited = true,
        }
        self.design_changed()
    }

    /// Applies a message; returns what must happen outside.
    pub fn update(&mut self, msg: Msg) -> Vec<Effect> {
        // Results of an older design, and samples while frozen, change nothing on screen.
        let ignored = match &msg {
            Msg::Figures { version, .. }
            | Msg::Sensitivity { version, .. }
            | Msg::Robust { version, .. } => *version != self.version,
            Msg::Samples { version, .. } => *version != self.version || self.frozen,
            _ => false,
        };
        if ignored {
            return Vec::new();
        }
        if let Msg::Tick(now) = msg {
            // Changes the screen only when it clears the message.
            self.tick(now);
            return Vec::new();
        }
        self.revision += 1;
        match msg {
            Msg::Key(key) => return self.key(key),
            Msg::Paste(text) => self.paste(&text),
            Msg::Figures { result, .. } => return self.figures_came(result),
            Msg::Robust { result, .. } => {
                if let Err(e) = &result {
                    self.say(format!("robust figures failed: {e}"), true);
                }
                if let Some(r) = self.robust.as_mut() {
                    r.result = Some(result);
                }
            }
            Msg::Samples { samples, .. } => {
                self.samples.extend(samples);
                while self.samples.len() > SAMPLES_PER_SPAN {
                    self.samples.pop_front();
                }
            }
            Msg::Optimizer(view) => {
                self.optimizer = view;
                self.reorder(false);
            }
            Msg::Saved(Ok(path)) => {
                self.saved = self.saving.take().or(self.saved);
                self.say(format!("saved the design to {path}"), false);
            }
            Msg::Saved(Err(e)) => {
                self.saving = None;
                self.say(format!("could not save: {e}"), true);
            }
            Msg::Resize | Msg::Tick(_) => {}
            Msg::Sensitivity { changes, .. } => self.sensitivity = Some(changes),
            Msg::SweepPoint {
                version,
                index,
                result,
            } => {
                let slot = self.sweep.as_mut().filter(|s| s.version == version);
                if let Some(r) = slot.and_then(|s| s.results.get_mut(index)) {
                    *r = Some(result);
                }
            }
        }
        Vec::new()
    }

    /// The nominal figures of the current design; then its robust figures are asked for, if
    /// there is an uncertainty and the design evaluated.
    fn figures_came(&mut self, result: Result<Evaluation, String>) -> Vec<Effect> {
        if let (Ok(e), true) = (&result, self.design == self.preset.0) {
            self.preset_point = Some((e.mean_power * 1e3, e.mean_velocity * 1e3));
        }
        let robust = (self.robust.is_some() && result.is_ok()).then(|| Effect::Robust {
            design: Box::new(self.design),
            version: self.version,
        });
        self.figures = Some(result);
        robust.into_iter().collect()
    }

    fn key(&mut self, key: Key) -> Vec<Effect> {
        if key == Key::Interrupt {
            self.quitting = true;
            return vec![Effect::Quit];
        }
        // A quit asked for holds for the next key only.
        let quit_asked = std::mem::take(&mut self.quit_asked);
        if self.editing.is_some() {
            return self.typing(key);
        }
        // The key that closes the help does nothing else: `?` then `q` must not quit.
        if self.show_help {
            self.show_help = false;
            return Vec::new();
        }
        match keymap::action(key, self.focus, self.sweep.is_some()) {
            Some(action) => self.act(action, quit_asked),
            None => Vec::new(),
        }
    }

    /// A key while a value is typed.
    fn typing(&mut self, key: Key) -> Vec<Effect> {
        let Some(text) = self.editing.as_mut() else {
            return Vec::new();
        };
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
        Vec::new()
    }

    /// Pasted text: into the field being typed, as far as the field can hold it (the
    /// characters of its values, up to [`PASTE_LIMIT`]); otherwise ignored, and said so.
    fn paste(&mut self, text: &str) {
        let Some(typed) = self.editing.as_ref() else {
            self.say(
                "paste ignored: pasted text is never read as keys; Enter on a field, then paste \
                 a value",
                true,
            );
            return;
        };
        let room = PASTE_LIMIT.saturating_sub(typed.chars().count());
        let kept: String = text
            .chars()
            .filter(|&c| self.admits(c))
            .take(room)
            .collect();
        let left_out = text.chars().count() - kept.chars().count();
        let label = self.selected_label();
        if kept.is_empty() {
            self.say(
                format!("paste ignored: nothing in it is part of a value of {label}"),
                true,
            );
            return;
        }
        if left_out > 0 {
            let text = format!(
                "pasted `{kept}`; {left_out} characters left out (not part of a value of \
                 {label}, or past {PASTE_LIMIT})"
            );
            self.say(text, false);
        }
        if let Some(typed) = self.editing.as_mut() {
            typed.push_str(&kept);
        }
    }

    /// Whether `c` can be part of what is typed into the selected field or bound.
    fn admits(&self, c: char) -> bool {
        match self.limit() {
            Some(l) => l.admits(c),
            None => self.selected_field().is_some_and(|f| f.admits(c)),
        }
    }

    /// The selected field's or bound's label.
    fn selected_label(&self) -> String {
        match self.limit() {
            Some(l) => l.label(),
            None => self
                .selected_field()
                .map_or(String::new(), |f| f.label().to_string()),
        }
    }

    /// `q`: quits, unless the design would be lost and this is the first `q`: then it asks.
    fn quit(&mut self, asked: bool) -> Vec<Effect> {
        if self.unsaved() && !asked {
            self.say("the design is not saved: q again to quit, s saves it", true);
            self.quit_asked = true;
            return Vec::new();
        }
        self.quitting = true;
        vec![Effect::Quit]
    }

    /// Does what a key's action says; `quit_asked` when the key before was a `q` that asked.
    fn act(&mut self, action: Action, quit_asked: bool) -> Vec<Effect> {
        match action {
            Action::Quit => return self.quit(quit_asked),
            Action::Help => self.show_help = true,
            Action::SwitchPanel => {
                self.focus = match self.focus {
                    Focus::Design => Focus::Front,
                    Focus::Front => Focus::Design,
                }
            }
            Action::Up => self.move_cursor(-1),
            Action::Down => self.move_cursor(1),
            Action::PageUp => self.move_cursor(-(PAGE as isize)),
            Action::PageDown => self.move_cursor(PAGE as isize),
            Action::First => self.move_cursor(isize::MIN / 2),
            Action::Last => self.move_cursor(isize::MAX / 2),
            Action::StepDown => return self.step_field(-1.0, false),
            Action::StepUp => return self.step_field(1.0, false),
            Action::BigStepDown => return self.step_field(-1.0, true),
            Action::BigStepUp => return self.step_field(1.0, true),
            Action::Type => self.start_typing(),
            Action::Apply => return self.apply_selected(),
            Action::Best => {
                self.cursor = self.best_position();
                self.focus = Focus::Front;
                if self.ordered.is_empty() {
                    self.say(self.no_member_text(), true);
                }
            }
            Action::Order => {
                self.order = self.order.next();
                self.reorder(true);
                self.say(format!("front ordered by {}", self.order.name()), false);
            }
            Action::Undo => return self.undo(),
            Action::Sweep => return self.toggle_sweep(),
            Action::CloseSweep => self.close_sweep(),
            Action::SweepLeft => self.sweep_move(-1),
            Action::SweepRight => self.sweep_move(1),
            Action::SweepSet => return self.sweep_apply(),
            Action::Reset => return self.reset(),
            Action::Pause | Action::Restart if !self.optimizer_enabled => {
                self.say("optimizer off (--no-optimizer)", true);
            }
            Action::Pause => return self.pause(),
            Action::Restart => {
                self.optimizer_wanted = true;
                self.cursor = 0;
                self.say("optimizer restarted around the current design", false);
                let (design, study) = (Box::new(self.design), Box::new(self.study.clone()));
                return vec![Effect::Optimizer(OptimizerCommand::Restart(design, study))];
            }
            Action::Save => {
                self.saving = Some(self.design);
                return vec![Effect::Save(Box::new(self.design))];
            }
            Action::Freeze => {
                self.frozen = !self.frozen;
                let text = if self.frozen {
                    "traces frozen (f to go on)"
                } else {
                    "traces live"
                };
                self.say(text, false);
            }
            Action::Transient => {
                self.from_rest = !self.from_rest;
                let text = if self.from_rest {
                    "traces: the transient from rest (x for the steady orbit)"
                } else {
                    "traces: the steady-state orbit (x for the transient from rest)"
                };
                self.say(text, false);
                return self.design_changed();
            }
            Action::SpanLonger | Action::SpanShorter => {
                let n = SPANS.len();
                let up = if action == Action::SpanLonger {
                    1
                } else {
                    n - 1
                };
                self.span_index = (self.span_index + up) % n;
                self.say(format!("trace span {:.1} ms", self.span() * 1e3), false);
                return self.design_changed();
            }
        }
        Vec::new()
    }

    fn pause(&mut self) -> Vec<Effect> {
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

    fn start_typing(&mut self) {
        self.editing = Some(String::new());
        let text = match self.limit() {
            Some(l) => format!(
                "type the bound {} in {} (or with a unit, or off), Enter to apply",
                l.label(),
                l.unit()
            ),
            None => match self.selected_field() {
                Some(f) if f.is_choice() => format!(
                    "type {}: {}, Enter to apply, Esc to cancel",
                    f.label(),
                    f.range_text()
                ),
                Some(f) => format!(
                    "type {} in {} (or with a unit), Enter to apply, Esc to cancel",
                    f.label(),
                    f.unit()
                ),
                None => String::new(),
            },
        };
        self.say(text, false);
    }

    fn undo(&mut self) -> Vec<Effect> {
        let Some(last) = self.history.pop() else {
            self.say("nothing to undo", true);
            return Vec::new();
        };
        let selection = self.selection();
        self.design = last.design;
        self.reselect(selection);
        self.source = last.source;
        self.edited = last.edited;
        self.say("undone: the design before the last change", false);
        self.design_changed()
    }

    fn reset(&mut self) -> Vec<Effect> {
        let (design, source) = self.preset.clone();
        self.say(format!("reset to {source}"), false);
        self.set_design(design, Some(source))
    }

    fn move_cursor(&mut self, delta: isize) {
        match self.focus {
            Focus::Design => {
                let n = (self.fields().len() + LIMITS.len()) as isize;
                let step = delta.clamp(-1, 1);
                self.field = ((self.field as isize + step).rem_euclid(n)) as usize;
            }
            Focus::Front => {
                let n = self.ordered.len();
                if n > 0 {
                    let to = (self.cursor as isize).saturating_add(delta);
                    self.cursor = to.clamp(0, n as isize - 1) as usize;
                }
            }
        }
    }

    /// The Study group's field selected, if the cursor is on one.
    pub fn limit(&self) -> Option<&'static study::Limit> {
        LIMITS.get(self.field.checked_sub(self.fields().len())?)
    }

    /// A new bound of the Study group: the front is re-marked at once, and the optimizer goes
    /// on under the new study from its current population (`r` starts afresh instead).
    fn set_limit(&mut self, l: &study::Limit, bound: Option<f64>) -> Vec<Effect> {
        let mut candidate = self.study.clone();
        l.set(&mut candidate, bound);
        if let Err(e) = candidate.check() {
            self.say(format!("refused: {e}"), true);
            return Vec::new();
        }
        self.study = candidate;
        self.reorder(true);
        let what = format!("{} {}: front re-marked", l.label(), l.show(bound));
        if !self.optimizer_enabled {
            self.say(what, false);
            return Vec::new();
        }
        self.say(format!("{what}; the optimizer goes on under it"), false);
        vec![Effect::Optimizer(self.continue_command())]
    }

    /// The command that carries the optimizer on under the study as it is: from the members
    /// of its last report, or from a random population when none came yet.
    fn continue_command(&self) -> OptimizerCommand {
        let (design, study) = (Box::new(self.design), Box::new(self.study.clone()));
        let seeds: Vec<Vec<f64>> = self.optimizer.points.iter().map(|p| p.x.clone()).collect();
        if seeds.is_empty() {
            OptimizerCommand::Restart(design, study)
        } else {
            OptimizerCommand::Continue(design, study, seeds)
        }
    }

    fn step_field(&mut self, direction: f64, large: bool) -> Vec<Effect> {
        if let Some(l) = self.limit() {
            return match l.step(l.bound(&self.study), direction, large) {
                Some(b) => self.set_limit(l, Some(b)),
                None => {
                    self.say(format!("{} is off: Enter to type a bound", l.label()), true);
                    Vec::new()
                }
            };
        }
        let Some(f) = self.selected_field() else {
            return Vec::new();
        };
        let current = fields::value_of(&self.design, f.key).unwrap_or(0.0);
        let next = f.step(current, direction, large);
        match self.with_value(&f, next) {
            Ok(design) => {
                self.message = None;
                if f.is_choice() {
                    let text = format!("{} {} (←/→: {})", f.label(), f.show(next), f.range_text());
                    self.say(text, false);
                }
                self.set_design(design, None)
            }
            Err(e) => {
                self.say(e, true);
                Vec::new()
            }
        }
    }

    fn apply_typed(&mut self, text: &str) -> Vec<Effect> {
        if let Some(l) = self.limit() {
            return match l.parse(text) {
                Ok(bound) => self.set_limit(l, bound),
                Err(e) => {
                    self.say(format!("refused: {e}; {} unchanged", l.label()), true);
                    Vec::new()
                }
            };
        }
        let Some(f) = self.selected_field() else {
            return Vec::new();
        };
        let checked = f
            .parse_text(text)
            .and_then(|value| Ok((self.with_value(&f, value)?, value)));
        match checked {
            Ok((candidate, value)) => {
                self.say(format!("{} set to {}", f.label(), f.show(value)), false);
                self.set_design(candidate, None)
            }
            Err(e) => {
                self.say(format!("refused: {e}; {} unchanged", f.label()), true);
                Vec::new()
            }
        }
    }

    fn apply_selected(&mut self) -> Vec<Effect> {
        let Some(p) = self.selected().cloned() else {
            self.say("no front member to apply yet", true);
            return Vec::new();
        };
        // The optimiser's variables, in its order; a member outside a key's range (it cannot be:
        // the bounds lie inside, a unit test checks) is refused rather than applied in part.
        let mut design = self.design;
        let keys = self.study.variables.iter().map(|v| v.spec.key);
        if let Err(e) = keys.zip(p.x).try_for_each(|(key, v)| design.set(key, v)) {
            self.say(format!("cannot apply that member: {e}"), true);
            return Vec::new();
        }
        let rank = format!("#{} by {}", self.cursor + 1, self.order.name());
        let source = format!("front {rank}, gen {}", self.optimizer.generation);
        self.say(
            format!("applied front member {rank} to the simulation"),
            false,
        );
        self.set_design(design, Some(source))
    }
}
