//! The explorer's worker threads and the code that carries out [`Effect`]s, shared by the
//! terminal face and the headless driver.
//!
//! - The simulation worker evaluates the current design (figures) and streams its time response
//!   from rest, a span's worth at once and then a few samples every tick, so the sparklines move.
//! - The optimizer worker owns an [`Nsga2`] on the microrobot problem, steps it one generation at
//!   a time (evaluations in parallel on rayon) and reports a view after each one.
//!
//! Both talk to the UI only through channels; the UI never waits on them.

use super::{App, Effect, FrontPoint, Msg, OptimizerCommand, OptimizerView, SAMPLES_PER_SPAN};
use crate::dynamics::Start;
use crate::metrics::evaluate;
use crate::model::preset::{to_toml, write_atomic};
use crate::model::Design;
use crate::optimize::microrobot::{self, Formulation, Microrobot};
use crate::optimize::{front_hypervolume, Nsga2, Settings};
use crate::trace::Tracer;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A job for the simulation worker.
pub struct SimulationJob {
    design: Design,
    span: f64,
    version: u64,
}

/// How often the simulation worker sends new samples.
const TICK: Duration = Duration::from_millis(50);
/// Wall-clock seconds over which one span of simulated time scrolls by.
const PLAYBACK_SECONDS: f64 = 3.0;

/// Starts the simulation worker; it ends when the job sender is dropped.
pub fn spawn_simulation(to_app: Sender<Msg>) -> (Sender<SimulationJob>, JoinHandle<()>) {
    let (tx, rx) = channel::<SimulationJob>();
    let handle = std::thread::Builder::new()
        .name("simulation".into())
        .spawn(move || simulation_loop(rx, to_app))
        .expect("thread starts");
    (tx, handle)
}

fn simulation_loop(rx: Receiver<SimulationJob>, to_app: Sender<Msg>) {
    let mut job = match rx.recv() {
        Ok(j) => j,
        Err(_) => return,
    };
    loop {
        let result = evaluate(&job.design).map_err(|e| e.to_string());
        if to_app
            .send(Msg::Figures {
                version: job.version,
                result,
            })
            .is_err()
        {
            return;
        }
        let interval = job.span / SAMPLES_PER_SPAN as f64;
        let mut tracer = Tracer::new(&job.design, Start::Rest, interval);
        let per_tick = ((SAMPLES_PER_SPAN as f64 * TICK.as_secs_f64() / PLAYBACK_SECONDS).ceil()
            as usize)
            .max(1);
        let mut batch = SAMPLES_PER_SPAN;
        let next = loop {
            let samples: Result<Vec<_>, _> = (0..batch).map(|_| tracer.next_sample()).collect();
            let Ok(samples) = samples else {
                break rx.recv().ok();
            };
            if to_app
                .send(Msg::Samples {
                    version: job.version,
                    samples,
                })
                .is_err()
            {
                return;
            }
            batch = per_tick;
            match rx.recv_timeout(TICK) {
                Ok(j) => break Some(j),
                Err(RecvTimeoutError::Timeout) => continue,
                Err(RecvTimeoutError::Disconnected) => return,
            }
        };
        // Skip to the newest job if several queued up.
        match next {
            Some(mut j) => {
                while let Ok(newer) = rx.try_recv() {
                    j = newer;
                }
                job = j;
            }
            None => return,
        }
    }
}

/// Settings of the explorer's optimizer.
#[derive(Clone, Copy, Debug)]
pub struct OptimizerOptions {
    /// Whether to run one at all (tests of other parts switch it off).
    pub enabled: bool,
    /// Population (default: the preset's).
    pub population: Option<usize>,
}

impl Default for OptimizerOptions {
    fn default() -> Self {
        OptimizerOptions {
            enabled: true,
            population: None,
        }
    }
}

/// Starts the optimizer worker; it ends when the command sender is dropped.
pub fn spawn_optimizer(
    design: Design,
    options: OptimizerOptions,
    to_app: Sender<Msg>,
) -> (Sender<OptimizerCommand>, JoinHandle<()>) {
    let (tx, rx) = channel::<OptimizerCommand>();
    let handle = std::thread::Builder::new()
        .name("optimizer".into())
        .spawn(move || optimizer_loop(design, options, rx, to_app))
        .expect("thread starts");
    (tx, handle)
}

fn new_engine(design: &Design, options: &OptimizerOptions) -> (Nsga2, u64) {
    let o = &design.optimizer;
    let settings = Settings {
        population: options.population.unwrap_or(o.population as usize),
        mutation_rate: o.mutation_rate,
        crossover_rate: o.crossover_rate,
        crossover_eta: o.crossover_eta,
        mutation_eta: o.mutation_eta,
        seed: o.seed as u64,
    };
    let problem = Arc::new(Microrobot::new(*design, Formulation::Constrained));
    (Nsga2::new(problem, settings), o.generations as u64)
}

/// The explorer's view of a microrobot run: its points, ranking by v̄/P̄ and status.
pub fn view_of(engine: &Nsga2, generations: u64, rate: f64, running: bool) -> OptimizerView {
    let pop = engine.population();
    let points = pop
        .iter()
        .map(|i| FrontPoint {
            velocity: i.outcome.extra[microrobot::extra::MEAN_VELOCITY],
            power: i.outcome.extra[microrobot::extra::MEAN_POWER],
            acceptable: microrobot::acceptable(i),
            first_front: i.rank == 0,
            x: [i.x[0], i.x[1], i.x[2], i.x[3]],
        })
        .collect();
    OptimizerView {
        generation: engine.generation(),
        generations,
        evaluations: engine.evaluations(),
        evaluations_per_second: rate,
        front_size: pop.iter().filter(|i| i.rank == 0).count(),
        acceptable: pop.iter().filter(|i| microrobot::acceptable(i)).count(),
        hypervolume: front_hypervolume(engine.problem().as_ref(), pop),
        running,
        points,
        ranked: microrobot::ranked_by_ratio(pop),
    }
}

fn optimizer_loop(
    design: Design,
    options: OptimizerOptions,
    rx: Receiver<OptimizerCommand>,
    to_app: Sender<Msg>,
) {
    let started = Instant::now();
    let (mut engine, mut generations) = new_engine(&design, &options);
    let mut rate = engine.evaluations() as f64 / started.elapsed().as_secs_f64().max(1e-9);
    let mut running = true;
    if to_app
        .send(Msg::Optimizer(view_of(&engine, generations, rate, running)))
        .is_err()
    {
        return;
    }
    loop {
        let idle = !running || engine.generation() >= generations;
        let command = if idle {
            match rx.recv() {
                Ok(c) => Some(c),
                Err(_) => return,
            }
        } else {
            match rx.try_recv() {
                Ok(c) => Some(c),
                Err(std::sync::mpsc::TryRecvError::Empty) => None,
                Err(std::sync::mpsc::TryRecvError::Disconnected) => return,
            }
        };
        let commanded = command.is_some();
        match command {
            Some(OptimizerCommand::Pause) => running = false,
            Some(OptimizerCommand::Resume) => running = true,
            Some(OptimizerCommand::Restart(d)) => {
                let t = Instant::now();
                (engine, generations) = new_engine(&d, &options);
                rate = engine.evaluations() as f64 / t.elapsed().as_secs_f64().max(1e-9);
                running = true;
            }
            None => {
                let (t, before) = (Instant::now(), engine.evaluations());
                engine.step();
                rate = (engine.evaluations() - before) as f64 / t.elapsed().as_secs_f64().max(1e-9);
            }
        }
        let report = || Msg::Optimizer(view_of(&engine, generations, rate, running));
        if (commanded || !idle) && to_app.send(report()).is_err() {
            return;
        }
    }
}

/// The channels to the workers, and where presets are saved.
pub struct Workers {
    simulation: Option<Sender<SimulationJob>>,
    optimizer: Option<Sender<OptimizerCommand>>,
    to_app: Sender<Msg>,
    save_dir: PathBuf,
    handles: Vec<JoinHandle<()>>,
}

impl Workers {
    /// Starts the workers for `design`; their messages arrive on the returned receiver.
    pub fn start(
        design: &Design,
        options: OptimizerOptions,
        save_dir: &Path,
    ) -> (Self, Receiver<Msg>) {
        let (to_app, from_workers) = channel();
        let (sim, h1) = spawn_simulation(to_app.clone());
        let mut handles = vec![h1];
        let optimizer = options.enabled.then(|| {
            let (opt, h2) = spawn_optimizer(*design, options, to_app.clone());
            handles.push(h2);
            opt
        });
        let workers = Workers {
            simulation: Some(sim),
            optimizer,
            to_app,
            save_dir: save_dir.to_path_buf(),
            handles,
        };
        (workers, from_workers)
    }

    /// A sender for messages into the UI (the terminal's input thread uses it too).
    pub fn sender(&self) -> Sender<Msg> {
        self.to_app.clone()
    }

    /// Carries out one effect.
    pub fn perform(&self, effect: Effect) {
        match effect {
            Effect::Simulate {
                design,
                span,
                version,
            } => {
                if let Some(s) = &self.simulation {
                    let _ = s.send(SimulationJob {
                        design: *design,
                        span,
                        version,
                    });
                }
            }
            Effect::Optimizer(cmd) => {
                if let Some(o) = &self.optimizer {
                    let _ = o.send(cmd);
                }
            }
            Effect::Save(design) => {
                let result = save_preset(&self.save_dir, &design);
                let _ = self.to_app.send(Msg::Saved(result));
            }
            Effect::Quit => {}
        }
    }

    /// Stops the workers and waits for them.
    pub fn stop(mut self) {
        self.simulation.take();
        self.optimizer.take();
        for h in self.handles.drain(..) {
            let _ = h.join();
        }
    }
}

/// Writes the design to the first free `stickslip-design[-N].toml` in `dir`.
pub fn save_preset(dir: &Path, design: &Design) -> Result<String, String> {
    let path = (1..1000)
        .map(|n| {
            let name = if n == 1 {
                "stickslip-design.toml".to_string()
            } else {
                format!("stickslip-design-{n}.toml")
            };
            dir.join(name)
        })
        .find(|p| !p.exists())
        .ok_or("no free file name")?;
    let text = to_toml(design, "saved from the stickslip explorer");
    write_atomic(&path, text.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path.display().to_string())
}

/// The explorer without a terminal: the same state, update function and workers. Tests and
/// benchmarks drive it with messages and render it into any ratatui backend.
pub struct Headless {
    /// The state.
    pub app: App,
    workers: Workers,
    from_workers: Receiver<Msg>,
}

impl Headless {
    /// Starts the explorer on `design` with its workers.
    pub fn new(design: Design, options: OptimizerOptions, save_dir: &Path) -> Self {
        let (app, effects) = App::new(design, "test");
        let (workers, from_workers) = Workers::start(&design, options, save_dir);
        for e in effects {
            workers.perform(e);
        }
        Headless {
            app,
            workers,
            from_workers,
        }
    }

    /// Applies a message and carries out its effects.
    pub fn send(&mut self, msg: Msg) {
        for e in self.app.update(msg) {
            self.workers.perform(e);
        }
    }

    /// A key press.
    pub fn key(&mut self, key: super::Key) {
        self.send(Msg::Key(key));
    }

    /// Applies worker messages until `done` holds or `timeout` passes; says whether it held.
    pub fn wait_until(&mut self, timeout: Duration, done: impl Fn(&App) -> bool) -> bool {
        let deadline = Instant::now() + timeout;
        while !done(&self.app) {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return false;
            }
            match self.from_workers.recv_timeout(left) {
                Ok(msg) => self.send(msg),
                Err(_) => return done(&self.app),
            }
        }
        true
    }

    /// Stops the workers.
    pub fn stop(self) {
        self.workers.stop();
    }
}
