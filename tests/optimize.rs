//! NSGA-II: quality against pymoo's medians, feasibility on constrained problems, determinism
//! across thread counts, checkpoint/resume equality, and the microrobot problem's handling of
//! backward designs.

use std::sync::Arc;
use stickslip::optimize::{problems, Checkpoint, Nsga2, Problem, Settings};
use stickslip::study::problem::{self as microrobot, Formulation, StudyProblem};
use stickslip::Design;

fn settings(problem: &dyn Problem, population: usize, seed: u64) -> Settings {
    Settings {
        population,
        mutation_rate: problem.default_mutation_rate(),
        crossover_rate: 0.9,
        crossover_eta: 20.0,
        mutation_eta: 20.0,
        seed,
    }
}

fn run(problem: Arc<dyn Problem>, population: usize, generations: u64, seed: u64) -> Nsga2 {
    let s = settings(problem.as_ref(), population, seed);
    let mut e = Nsga2::new(problem, s);
    for _ in 0..generations {
        e.step();
    }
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
        for _ in 0..3 {
            resumed.step();
        }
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
