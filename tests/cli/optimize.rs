//! NSGA-II: quality against pymoo's medians, feasibility on constrained problems, determinism
//! across thread counts, checkpoint/resume equality, and the microrobot problem's handling of
//! backward designs; the run loop (stop rules, observers, one snapshot per generation), the
//! settings of a preset, and each problem's report.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use stickslip::optimize::{
    problems, Checkpoint, Nsga2, Observer, Problem, Settings, Snapshot, Stopped, Until,
};
use stickslip::study::problem::{self as microrobot, Formulation, StudyProblem};
use stickslip::Design;

fn settings(problem: &dyn Problem, population: usize, seed: u64) -> Settings {
    stickslip_test_support::fixtures::settings(population, problem.default_mutation_rate(), seed)
}

fn run(problem: Arc<dyn Problem>, population: usize, generations: u64, seed: u64) -> Nsga2 {
    let s = settings(problem.as_ref(), population, seed);
    let mut e = Nsga2::new(problem, s);
    e.run(Until::generation(generations), &mut []).unwrap();
    e
}

fn median_hypervolume(name: &str, population: usize, generations: u64) -> f64 {
    let p: Arc<dyn Problem> = Arc::new(problems::by_name(name).unwrap());
    let mut hv: Vec<f64> = (1..=5)
        .map(|seed| {
            run(p.clone(), population, generations, seed)
                .snapshot()
                .hypervolume
        })
        .collect();
    hv.sort_by(f64::total_cmp);
    hv[2]
}

#[test]
fn zdt_medians_reach_pymoo() {
    // pymoo 0.6.2 NSGA-II, population 100, 200 generations, seeds 1–5: 0.8680, 0.5344, 1.3261.
    assert!(median_hypervolume("zdt1", 100, 200) >= 0.8680);
    assert!(median_hypervolume("zdt2", 100, 200) >= 0.5344);
    let zdt3 = median_hypervolume("zdt3", 100, 200);
    assert!(zdt3 >= 1.3261, "{zdt3}");
}

#[test]
fn constrained_problems_end_feasible_near_the_true_front() {
    // OSY's region AB (x5 = 5) is cut off from BC (x5 = 1) by an infeasible gap; a run either
    // finds it early or never does. That happens in 18 of 40 seeds for us and for pymoo 0.6.2
    // alike (`cargo bench --bench optimizer`, `benches/pymoo_reference.py`), so the median of
    // five seeds is held to 97 %, and the best of them to the full 99 %.
    for (name, share) in [("bnh", 0.99), ("srn", 0.99), ("tnk", 0.99), ("osy", 0.97)] {
        let bench = problems::by_name(name).unwrap();
        let truth = bench.true_hypervolume();
        let p: Arc<dyn Problem> = Arc::new(bench);
        let mut hv = Vec::new();
        for seed in 1..=5 {
            let e = run(p.clone(), 100, 200, seed);
            assert!(
                e.population().iter().all(|i| i.feasible()),
                "{name} seed {seed}"
            );
            hv.push(e.snapshot().hypervolume);
        }
        hv.sort_by(f64::total_cmp);
        assert!(
            hv[2] >= share * truth,
            "{name}: median {} of true {truth}",
            hv[2]
        );
        assert!(
            hv[4] >= 0.99 * truth,
            "{name}: best {} of true {truth}",
            hv[4]
        );
    }
}

#[test]
fn dtlz2_at_a_reduced_budget() {
    // Full budget (400 × 250, bar 0.760) is in the optimizer benchmark; here 100 × 150.
    let hv = median_hypervolume("dtlz2", 100, 150);
    assert!(hv >= 0.70, "{hv}");
}

fn robot_problem() -> Arc<dyn Problem> {
    let mut base = Design::table4();
    base.simulation.max_settle_periods = 400.0;
    Arc::new(StudyProblem::formulated(base, Formulation::Constrained))
}

#[test]
fn same_seed_same_result_whatever_the_thread_count() {
    let go = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| run(robot_problem(), 24, 3, 7).checkpoint())
    };
    let (one, two) = (go(1), go(2));
    assert_eq!(one.population, two.population);
    assert_eq!(one.rng_word_pos, two.rng_word_pos);
}

#[test]
fn resume_from_checkpoint_is_bit_identical() {
    for p in [
        robot_problem(),
        Arc::new(problems::by_name("zdt1").unwrap()) as Arc<dyn Problem>,
    ] {
        let straight = run(p.clone(), 20, 6, 3);
        let half = run(p.clone(), 20, 3, 3);
        let text = serde_json::to_string(&half.checkpoint()).unwrap();
        let cp: Checkpoint = serde_json::from_str(&text).unwrap();
        let mut resumed = Nsga2::from_checkpoint(p.clone(), cp).unwrap();
        resumed.run(Until::generation(6), &mut []).unwrap();
        assert_eq!(straight.population(), resumed.population(), "{}", p.name());
        assert_eq!(straight.evaluations(), resumed.evaluations());
    }
}

#[test]
fn checkpoint_of_another_problem_is_refused() {
    let cp = run(Arc::new(problems::by_name("zdt1").unwrap()), 8, 1, 1).checkpoint();
    let err = Nsga2::from_checkpoint(Arc::new(problems::by_name("zdt2").unwrap()), cp)
        .err()
        .unwrap();
    assert!(err.to_string().contains("zdt1"));
}

#[test]
fn backward_or_still_designs_are_infeasible() {
    let p = StudyProblem::formulated(Design::table4(), Formulation::Constrained);
    let forward = p.evaluate(&[0.0147, 0.0036, 9306.0, 0.35 * std::f64::consts::PI]);
    assert_eq!(forward.violation, 0.0);
    assert!((forward.objectives[0] - 1.0 / forward.extra[0]).abs() < 1e-9 * forward.objectives[0]);
    // φ + π mirrors the motion: it moves backward and must not be rewarded.
    let mut backward_base = Design::table4();
    backward_base.drive.phase = 0.35 * std::f64::consts::PI + std::f64::consts::PI;
    let mirrored = StudyProblem::formulated(backward_base, Formulation::Constrained)
        .design(&[
            0.0147,
            0.0036,
            9306.0,
            1.35 * std::f64::consts::PI - std::f64::consts::PI,
        ])
        .unwrap();
    assert!(mirrored.drive.phase < std::f64::consts::PI);
    let e = stickslip::evaluate(&{
        let mut d = Design::table4();
        d.drive.phase += std::f64::consts::PI;
        d
    })
    .unwrap();
    assert!(e.mean_velocity < 0.0);
    // Inside the paper's φ ∈ [0, π] a backward design exists near φ = 0.95π; it is infeasible.
    let back = p.evaluate(&[0.0147, 0.0036, 9306.0, 0.95 * std::f64::consts::PI]);
    if back.extra[0] <= 0.0 {
        assert!(back.violation > 0.0);
        assert_eq!(back.objectives[0], microrobot::NOT_MOVING);
    }
}

#[test]
fn selection_ranks_acceptable_front_by_ratio() {
    let e = run(robot_problem(), 24, 4, 2);
    let pop = e.population();
    let ranked = microrobot::ranked_by_ratio(pop);
    assert!(!ranked.is_empty());
    let ratios: Vec<f64> = ranked
        .iter()
        .map(|&i| microrobot::ratio(&pop[i]).unwrap())
        .collect();
    assert!(ratios.windows(2).all(|w| w[0] >= w[1]));
    for &i in &ranked {
        assert!(microrobot::acceptable(&pop[i]) && pop[i].rank == 0);
    }
    // No acceptable front member has a better ratio than the chosen one.
    let best = ratios[0];
    assert!(pop
        .iter()
        .filter(|i| i.rank == 0 && microrobot::acceptable(i))
        .all(|i| microrobot::ratio(i).unwrap_or(0.0) <= best));
}

#[test]
fn a_normal_force_margin_makes_designs_below_it_infeasible() {
    let x = [0.0147, 0.0036, 9306.0, 0.35 * std::f64::consts::PI]; // Table 4: N_min ≈ 0.2956 N
    let mut base = Design::table4();
    base.optimizer.normal_force_margin = 0.25;
    assert_eq!(
        StudyProblem::formulated(base, Formulation::Constrained)
            .evaluate(&x)
            .violation,
        0.0
    );
    base.optimizer.normal_force_margin = 0.35;
    let o = StudyProblem::formulated(base, Formulation::Constrained).evaluate(&x);
    let weight = (0.050 + 0.0036) * 9.81;
    assert!(
        (o.violation - (0.35 - o.extra[2]) / weight).abs() < 1e-12,
        "{}",
        o.violation
    );
}

/// What an observer saw of one generation.
#[derive(Debug, PartialEq)]
struct Seen {
    generation: u64,
    evaluations: u64,
    front_size: usize,
    hypervolume: f64,
    first_gene: f64,
}

fn seen(s: &Snapshot) -> Seen {
    Seen {
        generation: s.generation,
        evaluations: s.evaluations,
        front_size: s.front_size,
        hypervolume: s.hypervolume,
        first_gene: s.population[0].x[0],
    }
}

fn zdt1() -> Arc<dyn Problem> {
    Arc::new(problems::by_name("zdt1").unwrap())
}

#[test]
fn run_until_a_generation_is_the_same_as_stepping_and_shows_every_generation_once() {
    let p = zdt1();
    let stepped = run(p.clone(), 20, 5, 4);
    let mut engine = Nsga2::new(p.clone(), settings(p.as_ref(), 20, 4));
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let mut first = |s: &Snapshot| -> Result<(), stickslip::optimize::ObserverError> {
        a.push(seen(s));
        Ok(())
    };
    let mut second = |s: &Snapshot| -> Result<(), stickslip::optimize::ObserverError> {
        b.push(s.generation);
        Ok(())
    };
    let stopped = engine
        .run(Until::generation(5), &mut [&mut first, &mut second])
        .unwrap();
    assert_eq!(stopped, Stopped::Reached);
    assert_eq!(engine.population(), stepped.population());
    assert_eq!(b, [1, 2, 3, 4, 5]);
    assert_eq!(a.len(), 5);
    // Each snapshot is the state after its generation: the last is the engine's own.
    assert_eq!(a[4], seen(&stepped.snapshot()));
    assert_eq!(a[2].evaluations, 4 * 20);
    // A run already at its target does nothing and reports it reached.
    let before = engine.checkpoint();
    let again = engine.run(Until::generation(3), &mut []).unwrap();
    assert_eq!(again, Stopped::Reached);
    assert_eq!(engine.checkpoint().population, before.population);
}

#[test]
fn one_more_steps_once_and_a_set_flag_stops_before_any_step() {
    let p = zdt1();
    let mut engine = Nsga2::new(p.clone(), settings(p.as_ref(), 12, 2));
    let mut count = 0;
    let mut counter = |_: &Snapshot| -> Result<(), stickslip::optimize::ObserverError> {
        count += 1;
        Ok(())
    };
    let until = Until::one_more(&engine);
    assert_eq!(
        engine.run(until, &mut [&mut counter]).unwrap(),
        Stopped::Reached
    );
    assert_eq!((engine.generation(), count), (1, 1));
    let flag = AtomicBool::new(true);
    let until = Until::generation(50).or_flag(&flag);
    assert_eq!(engine.run(until, &mut []).unwrap(), Stopped::Interrupted);
    assert_eq!(engine.generation(), 1);
    // The flag, once cleared, no longer stops it.
    flag.store(false, std::sync::atomic::Ordering::SeqCst);
    let until = Until::generation(3).or_flag(&flag);
    assert_eq!(engine.run(until, &mut []).unwrap(), Stopped::Reached);
    assert_eq!(engine.generation(), 3);
}

/// Sets a flag at a generation, as Ctrl-C would during a run.
struct FlagAt<'a>(u64, &'a AtomicBool);
impl Observer for FlagAt<'_> {
    fn observe(&mut self, s: &Snapshot) -> Result<(), stickslip::optimize::ObserverError> {
        if s.generation == self.0 {
            self.1.store(true, std::sync::atomic::Ordering::SeqCst);
        }
        Ok(())
    }
}

#[test]
fn a_flag_set_during_a_generation_stops_the_run_after_it_and_an_observer_error_ends_it() {
    let p = zdt1();
    let mut engine = Nsga2::new(p.clone(), settings(p.as_ref(), 12, 3));
    let flag = AtomicBool::new(false);
    let until = Until::generation(10).or_flag(&flag);
    let stopped = engine.run(until, &mut [&mut FlagAt(2, &flag)]).unwrap();
    assert_eq!((stopped, engine.generation()), (Stopped::Interrupted, 2));
    let mut failing = |s: &Snapshot| -> Result<(), stickslip::optimize::ObserverError> {
        if s.generation >= 4 {
            return Err(format!("disk full at generation {}", s.generation).into());
        }
        Ok(())
    };
    let err = engine
        .run(Until::generation(10), &mut [&mut failing])
        .unwrap_err();
    assert_eq!(err.to_string(), "disk full at generation 4");
    assert_eq!(engine.generation(), 4);
}

/// ZDT1 that sets a flag when its evaluation number `at` starts.
struct CancelAt<'a> {
    inner: Arc<dyn Problem>,
    at: u64,
    calls: std::sync::atomic::AtomicU64,
    flag: &'a AtomicBool,
}

impl Problem for CancelAt<'static> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn bounds(&self) -> Vec<(f64, f64)> {
        self.inner.bounds()
    }
    fn objective_names(&self) -> Vec<String> {
        self.inner.objective_names()
    }
    fn evaluate(&self, x: &[f64]) -> stickslip::optimize::Outcome {
        if self.calls.fetch_add(1, Ordering::SeqCst) + 1 == self.at {
            self.flag.store(true, Ordering::SeqCst);
        }
        self.inner.evaluate(x)
    }
    fn reference_point(&self) -> Vec<f64> {
        self.inner.reference_point()
    }
}

#[test]
fn a_cancel_inside_a_generation_abandons_it_and_leaves_the_engine_as_it_was() {
    let p = zdt1();
    let flag: &'static AtomicBool = Box::leak(Box::new(AtomicBool::new(false)));
    // Population 200: the third generation's evaluations run in several chunks.
    let cancelling = Arc::new(CancelAt {
        inner: p.clone(),
        at: 200 * 3 + 20,
        calls: Default::default(),
        flag,
    });
    let mut engine = Nsga2::new(cancelling.clone(), settings(p.as_ref(), 200, 5));
    let until = Until::generation(6).or_cancel(flag);
    assert_eq!(engine.run(until, &mut []).unwrap(), Stopped::Interrupted);
    let started = cancelling.calls.load(Ordering::SeqCst);
    assert_eq!(engine.generation(), 2, "the cut generation is not counted");
    assert_eq!(engine.evaluations(), 600);
    assert!(
        started < 800,
        "the rest of the generation was skipped ({started} evaluations)"
    );
    // Going on from the engine as it was gives exactly the run that was never cut.
    flag.store(false, Ordering::SeqCst);
    engine.run(Until::generation(6), &mut []).unwrap();
    let mut whole = Nsga2::new(p.clone(), settings(p.as_ref(), 200, 5));
    whole.run(Until::generation(6), &mut []).unwrap();
    assert_eq!(engine.population(), whole.population());
}

#[test]
fn settings_from_a_preset_take_its_optimizer_section() {
    let mut d = Design::table4();
    d.optimizer.population = 64;
    d.optimizer.mutation_rate = 0.125;
    d.optimizer.crossover_rate = 0.75;
    d.optimizer.crossover_eta = 15.0;
    d.optimizer.mutation_eta = 30.0;
    d.optimizer.seed = 99;
    let s = stickslip::study::nsga2_settings(&d.optimizer);
    let expected = Settings {
        population: 64,
        mutation_rate: 0.125,
        crossover_rate: 0.75,
        crossover_eta: 15.0,
        mutation_eta: 30.0,
        seed: 99,
    };
    assert_eq!(s, expected);
}

#[test]
fn a_benchmark_reports_plainly_and_the_robot_through_its_study() {
    let bench = run(zdt1(), 12, 2, 1);
    let report = bench.problem().report();
    let pop = bench.population();
    assert!(pop
        .iter()
        .all(|i| !report.is_failure(i) && report.acceptable(i)));
    assert!(report.ranked(pop).is_empty() && report.columns().is_empty());
    assert_eq!(report.tracked(), None);
    assert!(report.as_any().is_none() && report.describe().is_none());
    assert_eq!(bench.problem().default_population(), 100);

    let robot = run(robot_problem(), 12, 2, 1);
    let (report, pop) = (robot.problem().report(), robot.population());
    let ranked = report.ranked(pop);
    assert_eq!(ranked, microrobot::ranked_by_ratio(pop));
    assert_eq!(report.columns(), ["ratio", "failed"]);
    let best = &pop[ranked[0]];
    let ratio = best.outcome.extra[0] / best.outcome.extra[1];
    assert_eq!(report.cells(best), [format!("{ratio:e}"), "false".into()]);
    assert_eq!(report.tracked().unwrap().column, "best_ratio");
    assert_eq!(robot.snapshot().tracked, Some(ratio));
    let study: &StudyProblem = report.as_any().unwrap().downcast_ref().unwrap();
    let design = study.design(&best.x).unwrap();
    assert_eq!(design.robot.horizontal_mass, best.x[0]);
    assert_eq!(design.drive.phase, best.x[3]);
    assert_eq!(robot.problem().default_population(), 400);
    let snap = robot.snapshot();
    let acceptable = pop.iter().filter(|i| microrobot::acceptable(i)).count();
    assert_eq!(snap.acceptable, acceptable);
}
