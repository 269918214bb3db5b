//! The explorer's worker threads and the code that carries out [`Effect`]s, shared by the
//! terminal face and the headless driver.
//!
//! - The simulation worker evaluates the current design (figures) and streams its time response
//!   from rest, a span's worth at once and then a few samples every tick, so the sparklines move.
//! - The optimizer worker owns an [`Nsga2`] on the microrobot problem, steps it one generation at
//!   a time (evaluations in parallel on its own rayon pool of one thread fewer than the cores)
//!   and reports a view after each one. On its own pool a generation never holds up the sweep's
//!   and the robust worker's evaluations, which run on rayon's global pool.
//! - The robust worker (when there is an uncertainty) evaluates the samples of a design after
//!   its nominal figures came, on rayon's global pool, and reports the statistics.
//!
//! Both talk to the UI only through channels; the UI never waits on them. Every job and every
//! optimizer run carries its own [`CancelFlag`]: a new design cancels the old simulation, a
//! restart cancels the old run, and quitting cancels both, so no slow design or huge population
//! holds up the figures of the next one or the exit. A flag is set only when its work is
//! replaced (the new job or run follows on the channel) or the channel is closed, so a
//! cancelled worker simply waits for its next instruction and no flag is ever cleared.

use super::fields::FIELDS;
use super::{App, Effect, FrontPoint, Msg, OptimizerCommand, OptimizerView, SAMPLES_PER_SPAN};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender, TryRecvError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use stickslip_design::robust::{RobustError, RobustFigures, Uncertainty};
use stickslip_design::study::problem::{self as microrobot, StudyProblem};
use stickslip_design::study::{nsga2_settings, Study};
use stickslip_engine::dynamics::{CancelFlag, SimError, Start};
use stickslip_engine::files::write_atomic;
use stickslip_engine::metrics::{
    evaluate_cancellable, evaluate_cancellable_keeping_state, EvalError, Evaluation,
};
use stickslip_engine::model::Design;
use stickslip_engine::trace::Tracer;
use stickslip_nsga2::{Nsga2, ObserverError, Settings, Snapshot, Stopped, Until};

/// A job for the simulation worker.
pub struct SimulationJob {
    design: Design,
    span: f64,
    version: u64,
    from_rest: bool,
    cancel: CancelFlag,
}

/// How often the simulation worker sends new samples.
const TICK: Duration = Duration::from_millis(50);
/// Wall-clock seconds over which one span of simulated time scrolls by.
const PLAYBACK_SECONDS: f64 = 3.0;
/// How long [`Workers::stop`] waits for the workers after cancelling them. Cancelled work ends
/// within milliseconds; the wait is bounded all the same so that quitting never hangs on
/// work the flags cannot reach (the optimizer's breeding and sorting of a huge population).
pub const STOP_GRACE: Duration = Duration::from_millis(150);

fn new_flag() -> CancelFlag {
    Arc::new(AtomicBool::new(false))
}

fn cancel(flag: &CancelFlag) {
    flag.store(true, Ordering::Relaxed);
}

fn spawn_simulation(to_app: Sender<Msg>) -> (Sender<SimulationJob>, JoinHandle<()>) {
    let (tx, rx) = channel::<SimulationJob>();
    let handle = std::thread::Builder::new()
        .name("simulation".into())
        .spawn(move || simulation_loop(rx, to_app))
        .expect("thread starts");
    (tx, handle)
}

/// Runs jobs until the job sender is dropped.
fn simulation_loop(rx: Receiver<SimulationJob>, to_app: Sender<Msg>) {
    let mut next = rx.recv().ok();
    while let Some(mut job) = next {
        // Skip to the newest job if several queued up.
        while let Ok(newer) = rx.try_recv() {
            job = newer;
        }
        next = run_job(&job, &rx, &to_app);
    }
}

/// Figures, then the streamed response until the next job; `None` when the explorer is gone.
fn run_job(
    job: &SimulationJob,
    rx: &Receiver<SimulationJob>,
    to_app: &Sender<Msg>,
) -> Option<SimulationJob> {
    let (result, orbit) = match evaluate_cancellable_keeping_state(&job.design, &job.cancel) {
        // Cancelled: its replacement (or the closed channel) is already waiting.
        Err(EvalError::Sim(SimError::Cancelled)) => return rx.recv().ok(),
        Ok((e, steady)) => {
            let orbit = Orbit::of(&job.design, &e, steady);
            (Ok(e), Some(orbit))
        }
        Err(e) => (Err(e.to_string()), None),
    };
    // The steady orbit starts where the evaluation found the motion settled, from the state it
    // measured; a design without one shows no trace unless the transient from rest is asked for.
    let orbit = match (&result, job.from_rest) {
        (_, true) => None,
        (Ok(_), false) => orbit,
        (Err(_), false) => {
            let figures = Msg::Figures {
                version: job.version,
                result,
            };
            to_app.send(figures).ok()?;
            return rx.recv().ok();
        }
    };
    let nominal = result.as_ref().ok().copied();
    let figures = Msg::Figures {
        version: job.version,
        result,
    };
    to_app.send(figures).ok()?;
    if let Some(e) = nominal {
        match sensitivity(&job.design, &e, &job.cancel) {
            Some(changes) => to_app
                .send(Msg::Sensitivity {
                    version: job.version,
                    changes,
                })
                .ok()?,
            None => return rx.recv().ok(),
        }
    }
    stream(job, orbit, rx, to_app)
}

/// For each design field, the relative change of (v̄, P̄) after one small step up from `e`'s
/// design, one after the other on this thread (rayon's pool may be busy with a generation);
/// `None` when the job was cancelled on the way.
pub fn sensitivity(
    design: &Design,
    e: &Evaluation,
    cancel: &CancelFlag,
) -> Option<Vec<Option<(f64, f64)>>> {
    let changes: Vec<Option<(f64, f64)>> = FIELDS
        .iter()
        .map(|f| {
            let value = design.get(f.key)?;
            let stepped = f.step(value, 1.0, false);
            let mut d = *design;
            d.set(f.key, stepped).ok().filter(|_| stepped != value)?;
            let s = evaluate_cancellable(&d, cancel).ok()?;
            let relative = |new: f64, old: f64| (new - old) / old.abs().max(f64::MIN_POSITIVE);
            Some((
                relative(s.mean_velocity, e.mean_velocity),
                relative(s.mean_power, e.mean_power),
            ))
        })
        .collect();
    (!cancel.load(Ordering::Relaxed)).then_some(changes)
}

/// Where the steady orbit an evaluation found begins.
#[derive(Clone, Copy, Debug)]
pub struct Orbit {
    /// When the evaluation found the motion settled (s from its start).
    pub at: f64,
    /// The state measured from there (SI), at a drive period boundary.
    pub state: stickslip_engine::dynamics::State,
}

impl Orbit {
    /// The orbit evaluation `e` of `design` found, from the state it measured.
    pub fn of(design: &Design, e: &Evaluation, state: stickslip_engine::dynamics::State) -> Self {
        Orbit {
            at: e.settle_periods as f64 / design.drive.frequency,
            state,
        }
    }
}

/// A tracer sampling a span in [`SAMPLES_PER_SPAN`] samples: from rest, or on the steady orbit
/// from the state the evaluation measured, its times counted from when it found it. (Tracing
/// from the steady guess for as many periods would miss the orbit: settling jumps to it.)
pub fn tracer(
    design: &Design,
    span: f64,
    orbit: Option<Orbit>,
    cancel: Option<CancelFlag>,
) -> Tracer {
    let interval = span / SAMPLES_PER_SPAN as f64;
    let mut tracer = match orbit {
        Some(o) => Tracer::new(design, Start::From(o.state), interval).starting_at(o.at),
        None => Tracer::new(design, Start::Rest, interval),
    };
    if let Some(flag) = cancel {
        tracer.set_cancel(flag);
    }
    tracer
}

/// Streams the response: a span at once, then a tick's worth per tick.
fn stream(
    job: &SimulationJob,
    orbit: Option<Orbit>,
    rx: &Receiver<SimulationJob>,
    to_app: &Sender<Msg>,
) -> Option<SimulationJob> {
    let cancel = Some(job.cancel.clone());
    let mut tracer = tracer(&job.design, job.span, orbit, cancel);
    let per_tick =
        ((SAMPLES_PER_SPAN as f64 * TICK.as_secs_f64() / PLAYBACK_SECONDS).ceil() as usize).max(1);
    let mut batch = SAMPLES_PER_SPAN;
    loop {
        let samples: Result<Vec<_>, _> = (0..batch).map(|_| tracer.next_sample()).collect();
        let Ok(samples) = samples else {
            // Failed (the figures say why) or cancelled: wait for the next job.
            return rx.recv().ok();
        };
        let msg = Msg::Samples {
            version: job.version,
            samples,
        };
        to_app.send(msg).ok()?;
        batch = per_tick;
        match rx.recv_timeout(TICK) {
            Ok(j) => return Some(j),
            Err(RecvTimeoutError::Timeout) => continue,
            Err(RecvTimeoutError::Disconnected) => return None,
        }
    }
}

/// A job for the robust worker.
struct RobustJob {
    design: Design,
    version: u64,
    cancel: CancelFlag,
}

fn spawn_robust(
    uncertainty: Uncertainty,
    to_app: Sender<Msg>,
) -> (Sender<RobustJob>, JoinHandle<()>) {
    let (tx, rx) = channel::<RobustJob>();
    let handle = std::thread::Builder::new()
        .name("robust".into())
        .spawn(move || robust_loop(&uncertainty, &rx, &to_app))
        .expect("thread starts");
    (tx, handle)
}

/// Runs the newest job until the job sender is dropped; a cancelled job sends nothing.
fn robust_loop(uncertainty: &Uncertainty, rx: &Receiver<RobustJob>, to_app: &Sender<Msg>) {
    while let Ok(mut job) = rx.recv() {
        while let Ok(newer) = rx.try_recv() {
            job = newer;
        }
        if let Some(result) = robust_figures(&job.design, uncertainty, &job.cancel) {
            let msg = Msg::Robust {
                version: job.version,
                result,
            };
            if to_app.send(msg).is_err() {
                return;
            }
        }
    }
}

/// [`stickslip_design::robust::evaluate`] that gives up soon after `cancel` is set (`None`): the same
/// samples evaluated in parallel and summarised in sample order, so the same figures.
pub fn robust_figures(
    design: &Design,
    uncertainty: &Uncertainty,
    cancel: &CancelFlag,
) -> Option<Result<RobustFigures, String>> {
    use rayon::prelude::*;
    let designs = match uncertainty.designs(design) {
        Ok(d) => d,
        Err(e) => return Some(Err(RobustError::Samples(e).to_string())),
    };
    let results: Vec<_> = designs
        .par_iter()
        .map(|d| evaluate_cancellable(d, cancel))
        .collect();
    if cancel.load(Ordering::Relaxed) {
        return None;
    }
    let separation = match uncertainty.separation_probability(design) {
        Ok(p) => p,
        Err(e) => return Some(Err(RobustError::Samples(e).to_string())),
    };
    Some(stickslip_design::robust::summarise(&results, separation).map_err(|e| e.to_string()))
}

/// Settings of the explorer's optimizer.
#[derive(Clone, Debug)]
pub struct OptimizerOptions {
    /// Whether to run one at all (tests of other parts switch it off).
    pub enabled: bool,
    /// Population (default: the preset's).
    pub population: Option<usize>,
    /// Generations (default: the preset's).
    pub generations: Option<u64>,
    /// The study it runs first (default: [`Study::constrained`] around the design).
    pub study: Option<Study>,
}

impl Default for OptimizerOptions {
    fn default() -> Self {
        OptimizerOptions {
            enabled: true,
            population: None,
            generations: None,
            study: None,
        }
    }
}

/// Commands as the optimizer worker gets them: a new run brings its flag, and its seeds (none
/// for a restart, which draws a random population).
enum Command {
    Pause,
    Resume,
    Start(Box<Design>, Box<Study>, Vec<Vec<f64>>, CancelFlag, Stepping),
}

/// Whether a new run steps at once, or keeps the paused or running state of the one it replaces.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Stepping {
    Running,
    AsBefore,
}

fn spawn_optimizer(
    design: Design,
    options: OptimizerOptions,
    cancel: CancelFlag,
    to_app: Sender<Msg>,
) -> (Sender<Command>, JoinHandle<()>) {
    let (tx, rx) = channel::<Command>();
    let handle = std::thread::Builder::new()
        .name("optimizer".into())
        .spawn(move || optimizer_loop(design, options, cancel, rx, to_app))
        .expect("thread starts");
    (tx, handle)
}

/// One optimizer run and its flag.
struct Run {
    engine: Nsga2,
    generations: u64,
    cancel: CancelFlag,
    /// Recent evaluations per second.
    rate: f64,
}

impl Run {
    /// A new run around `design`, from `seeds` and then random candidates ([`Nsga2::seeded`]);
    /// `None` when it was cancelled before its population was ready. The flag also stops the
    /// simulations under way ([`StudyProblem::with_cancel`]), so a cancelled chunk of the
    /// initial population ends within a simulation's time.
    fn start(
        design: &Design,
        study: &Study,
        seeds: &[Vec<f64>],
        options: &OptimizerOptions,
        cancel: CancelFlag,
    ) -> Option<Run> {
        let o = &design.optimizer;
        let settings = Settings {
            population: options.population.unwrap_or(o.population),
            ..nsga2_settings(o)
        };
        let problem = StudyProblem::new(*design, study.clone()).with_cancel(cancel.clone());
        let started = Instant::now();
        let stop = || cancel.load(Ordering::Relaxed);
        let engine = Nsga2::seeded_unless(Arc::new(problem), settings, seeds, &stop)?;
        let mut run = Run {
            engine,
            generations: options.generations.unwrap_or(o.generations),
            cancel,
            rate: 0.0,
        };
        run.measure(started, 0);
        (!run.cancelled()).then_some(run)
    }

    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    fn finished(&self) -> bool {
        self.engine.generation() >= self.generations
    }

    fn measure(&mut self, since: Instant, before: u64) {
        let done = self.engine.evaluations() - before;
        self.rate = done as f64 / since.elapsed().as_secs_f64().max(1e-9);
    }

    /// One generation through the executor, its view sent by an observer; `false` when it was
    /// cancelled (the run is then worthless) or the explorer is gone.
    fn step(&mut self, to_app: &Sender<Msg>, running: bool) -> bool {
        let (t, before) = (Instant::now(), self.engine.evaluations());
        let (generations, cancel) = (self.generations, self.cancel.clone());
        let mut rate = self.rate;
        let mut send = |s: &Snapshot| -> Result<(), ObserverError> {
            rate = rate_since(t, s.evaluations - before);
            Ok(to_app.send(Msg::Optimizer(view_of(s, generations, rate, running)))?)
        };
        let until = Until::one_more(&self.engine).or_cancel(&cancel);
        let stepped = self.engine.run(until, &mut [&mut send]);
        self.rate = rate;
        matches!(stepped, Ok(Stopped::Reached)) && !self.cancelled()
    }

    fn view(&self, running: bool) -> Msg {
        let snapshot = self.engine.snapshot();
        Msg::Optimizer(view_of(&snapshot, self.generations, self.rate, running))
    }
}

/// Evaluations per second since `since`.
fn rate_since(since: Instant, evaluations: u64) -> f64 {
    evaluations as f64 / since.elapsed().as_secs_f64().max(1e-9)
}

/// The explorer's view of a microrobot run's snapshot: its points, its problem's ranking and
/// counts, and the run's status.
pub fn view_of(s: &Snapshot, generations: u64, rate: f64, running: bool) -> OptimizerView {
    let report = s.engine().problem().report();
    let points = (s.population.iter())
        .map(|i| FrontPoint {
            velocity: i.outcome.extra[microrobot::extra::MEAN_VELOCITY],
            power: i.outcome.extra[microrobot::extra::MEAN_POWER],
            input_power: i.outcome.extra[microrobot::extra::INPUT_POWER],
            acceptable: report.acceptable(i),
            first_front: i.rank == 0,
            min_normal_force: i.outcome.extra[microrobot::extra::MIN_NORMAL_FORCE],
            x: i.x.clone(),
        })
        .collect();
    OptimizerView {
        generation: s.generation,
        generations,
        evaluations: s.evaluations,
        evaluations_per_second: rate,
        front_size: s.front_size,
        acceptable: s.acceptable,
        hypervolume: s.hypervolume,
        running,
        points,
        ranked: s.ranked.clone(),
    }
}

/// The next command: waits when there is nothing to step; `Err` when the explorer is gone.
fn next_command(rx: &Receiver<Command>, idle: bool) -> Result<Option<Command>, ()> {
    if idle {
        return rx.recv().map(Some).map_err(|_| ());
    }
    match rx.try_recv() {
        Ok(c) => Ok(Some(c)),
        Err(TryRecvError::Empty) => Ok(None),
        Err(TryRecvError::Disconnected) => Err(()),
    }
}

/// Threads of the optimizer's own pool: one fewer than the cores, at least one, so that a core
/// is left for the simulation, sweep and robust workers.
pub fn optimizer_threads() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    cores.saturating_sub(1).max(1)
}

/// The optimizer's own rayon pool; `None` (the global pool then) if the system refuses threads.
fn optimizer_pool() -> Option<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(optimizer_threads())
        .thread_name(|i| format!("optimizer-{i}"))
        .build()
        .ok()
}

/// Runs `work` on `pool`, or here (and so on the global pool) without one.
fn in_pool<T: Send>(pool: &Option<rayon::ThreadPool>, work: impl FnOnce() -> T + Send) -> T {
    match pool {
        Some(p) => p.install(work),
        None => work(),
    }
}

/// Steps the run and obeys commands until the command sender is dropped. A cancelled run is
/// dropped unseen; its replacement (or the closed channel) is already waiting. Populations are
/// evaluated on the optimizer's own pool; NSGA-II's results do not depend on its size.
fn optimizer_loop(
    design: Design,
    options: OptimizerOptions,
    cancel: CancelFlag,
    rx: Receiver<Command>,
    to_app: Sender<Msg>,
) {
    let pool = optimizer_pool();
    let study = (options.study.clone()).unwrap_or_else(|| Study::constrained(&design));
    let mut run = in_pool(&pool, || Run::start(&design, &study, &[], &options, cancel));
    let mut running = true;
    let mut report = run.is_some();
    loop {
        if let Some(r) = run.as_ref().filter(|_| report) {
            if to_app.send(r.view(running)).is_err() {
                return;
            }
        }
        report = true;
        let idle = !running || run.as_ref().is_none_or(Run::finished);
        let Ok(command) = next_command(&rx, idle) else {
            return;
        };
        match command {
            Some(Command::Pause) => running = false,
            Some(Command::Resume) => running = true,
            Some(Command::Start(d, study, seeds, flag, stepping)) => {
                run = in_pool(&pool, || Run::start(&d, &study, &seeds, &options, flag));
                running |= stepping == Stepping::Running;
            }
            None => {
                // A completed generation's view is sent by the step's observer.
                report = false;
                if !in_pool(&pool, || {
                    run.as_mut().is_some_and(|r| r.step(&to_app, running))
                }) {
                    run = None;
                }
            }
        }
    }
}

/// The channels to the workers, the flags of their current work, and where presets are saved.
pub struct Workers {
    simulation: Option<Sender<SimulationJob>>,
    optimizer: Option<Sender<Command>>,
    robust: Option<Sender<RobustJob>>,
    /// Flags of the current simulation job and optimizer run (replaced with each new one).
    simulation_cancel: Mutex<CancelFlag>,
    optimizer_cancel: Mutex<CancelFlag>,
    /// Flag of the current sweep (its thread ends soon after it is set).
    sweep_cancel: Mutex<CancelFlag>,
    /// Flag of the current robust job (set as soon as the design changes).
    robust_cancel: Mutex<CancelFlag>,
    to_app: Sender<Msg>,
    save_dir: PathBuf,
    handles: Vec<JoinHandle<()>>,
}

/// Sets the current flag and puts a fresh one in its place; returns the fresh one.
fn replace_flag(slot: &Mutex<CancelFlag>) -> CancelFlag {
    let fresh = new_flag();
    let mut current = slot.lock().unwrap_or_else(|e| e.into_inner());
    cancel(&std::mem::replace(&mut *current, fresh.clone()));
    fresh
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
        let run_flag = new_flag();
        let optimizer = options.enabled.then(|| {
            let (opt, h2) =
                spawn_optimizer(*design, options.clone(), run_flag.clone(), to_app.clone());
            handles.push(h2);
            opt
        });
        let workers = Workers {
            simulation: Some(sim),
            optimizer,
            robust: None,
            simulation_cancel: Mutex::new(new_flag()),
            optimizer_cancel: Mutex::new(run_flag),
            sweep_cancel: Mutex::new(new_flag()),
            robust_cancel: Mutex::new(new_flag()),
            to_app,
            save_dir: save_dir.to_path_buf(),
            handles,
        };
        (workers, from_workers)
    }

    /// The same workers with a robust worker on `uncertainty`, which carries out
    /// [`Effect::Robust`].
    pub fn with_uncertainty(mut self, uncertainty: Uncertainty) -> Self {
        let (tx, handle) = spawn_robust(uncertainty, self.to_app.clone());
        self.robust = Some(tx);
        self.handles.push(handle);
        self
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
                from_rest,
            } => self.simulate(*design, span, version, from_rest),
            Effect::Optimizer(cmd) => self.command(cmd),
            Effect::Save(design) => {
                let result = save_preset(&self.save_dir, &design);
                let _ = self.to_app.send(Msg::Saved(result));
            }
            Effect::Sweep {
                design,
                key,
                values,
                version,
            } => {
                let cancel = replace_flag(&self.sweep_cancel);
                let to_app = self.to_app.clone();
                let job = move || sweep(*design, key, values, version, cancel, to_app);
                let _ = std::thread::Builder::new().name("sweep".into()).spawn(job);
            }
            Effect::Robust { design, version } => {
                let Some(r) = &self.robust else { return };
                let cancel = replace_flag(&self.robust_cancel);
                let _ = r.send(RobustJob {
                    design: *design,
                    version,
                    cancel,
                });
            }
            Effect::Quit => {}
        }
    }

    /// A new job replaces the running one: the old job's flag is set, so its figures and
    /// samples (stale anyway) never hold up the new design's; so is the robust job's, whose
    /// figures would be stale too.
    fn simulate(&self, design: Design, span: f64, version: u64, from_rest: bool) {
        let Some(s) = &self.simulation else { return };
        replace_flag(&self.robust_cancel);
        let cancel = replace_flag(&self.simulation_cancel);
        let _ = s.send(SimulationJob {
            design,
            span,
            version,
            from_rest,
            cancel,
        });
    }

    /// A restart or a continued run cancels the current run (never shown again); pause and
    /// resume act between generations.
    fn command(&self, cmd: OptimizerCommand) {
        let Some(o) = &self.optimizer else { return };
        let command = match cmd {
            OptimizerCommand::Pause => Command::Pause,
            OptimizerCommand::Resume => Command::Resume,
            OptimizerCommand::Restart(d, study) => {
                let flag = replace_flag(&self.optimizer_cancel);
                Command::Start(d, study, Vec::new(), flag, Stepping::Running)
            }
            OptimizerCommand::Continue(d, study, seeds) => {
                let flag = replace_flag(&self.optimizer_cancel);
                Command::Start(d, study, seeds, flag, Stepping::AsBefore)
            }
        };
        let _ = o.send(command);
    }

    /// Cancels the workers and waits for them at most [`STOP_GRACE`]; see [`Workers::stop_within`].
    pub fn stop(self) -> bool {
        self.stop_within(STOP_GRACE)
    }

    /// Closes the channels, cancels the current work and waits up to `grace` for the workers
    /// to end. Says whether all did; one that did not is left to end with the process, so that
    /// quitting never waits on it.
    pub fn stop_within(mut self, grace: Duration) -> bool {
        // Closed channels first: a cancelled worker then finds nothing more to do.
        self.simulation.take();
        self.optimizer.take();
        self.robust.take();
        for slot in [
            &self.simulation_cancel,
            &self.optimizer_cancel,
            &self.sweep_cancel,
            &self.robust_cancel,
        ] {
            cancel(&slot.lock().unwrap_or_else(|e| e.into_inner()));
        }
        let deadline = Instant::now() + grace;
        while !self.handles.iter().all(JoinHandle::is_finished) && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(1));
        }
        let mut all = true;
        for h in self.handles.drain(..) {
            if h.is_finished() {
                all &= h.join().is_ok();
            } else {
                all = false;
            }
        }
        all
    }
}

/// Evaluates `design` with `key` at each of `values`, in parallel, and sends each point as it
/// completes; stops soon after `cancel` is set (a newer sweep, or quitting).
fn sweep(
    design: Design,
    key: &'static str,
    values: Vec<f64>,
    version: u64,
    cancel: CancelFlag,
    to_app: Sender<Msg>,
) {
    use rayon::prelude::*;
    values
        .into_par_iter()
        .enumerate()
        .for_each_with(to_app, |tx, (index, value)| {
            if cancel.load(Ordering::Relaxed) {
                return;
            }
            let mut d = design;
            // A point the explorer would refuse to set (a trapezoid's 2·rise + hold over the
            // period) is a failed point, not a curve through a shape it cannot hold.
            let set = d.set(key, value).map_err(|e| e.to_string());
            let result =
                set.and_then(|()| d.check_consistency())
                    .and_then(|()| match evaluate_cancellable(&d, &cancel) {
                        Err(EvalError::Sim(SimError::Cancelled)) => Err(String::new()),
                        r => r.map_err(|e| e.to_string()),
                    });
            if cancel.load(Ordering::Relaxed) {
                return;
            }
            let result = result.map(|e| super::sweep::SweepPoint {
                velocity: e.mean_velocity,
                power: e.mean_power,
                min_normal_force: e.min_normal_force,
                separated: e.separated,
            });
            let _ = tx.send(Msg::SweepPoint {
                version,
                index,
                result,
            });
        });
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
    let text = stickslip_design::report::described_preset(
        design,
        "saved from the stickslip explorer",
        "explorer save",
    )
    .text;
    write_atomic(&path, text.as_bytes()).map_err(|e| e.to_string())?;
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
        Self::start(design, options, None, save_dir)
    }

    /// Starts the explorer on `design` with its workers and, with an uncertainty, the robust
    /// figures.
    pub fn start(
        design: Design,
        options: OptimizerOptions,
        uncertainty: Option<Uncertainty>,
        save_dir: &Path,
    ) -> Self {
        let (app, effects) = App::new(design, "test");
        let app = match &uncertainty {
            Some(u) => app.with_robust(u.samples),
            None => app,
        };
        let app = match &options.study {
            Some(study) => app.with_study(study.clone()),
            None => app,
        };
        let app = if options.enabled {
            app
        } else {
            app.without_optimizer()
        };
        let (workers, from_workers) = Workers::start(&design, options, save_dir);
        let workers = match uncertainty {
            Some(u) => workers.with_uncertainty(u),
            None => workers,
        };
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

    /// Stops the workers as quitting does; says whether they all ended.
    pub fn stop(self) -> bool {
        self.workers.stop()
    }

    /// Stops the workers, waiting up to `grace` for them; says whether they all ended.
    pub fn stop_within(self, grace: Duration) -> bool {
        self.workers.stop_within(grace)
    }
}
