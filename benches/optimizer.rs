//! NSGA-II figures: quality at the full budgets (medians of seeds 1–5), ZDT1's run time on
//! one core, the engine's overhead per generation at population 400 with evaluations excluded,
//! the cost of observing a run (a snapshot per generation), and the paper's microrobot run
//! (population 400, 200 generations) on all cores.
//!
//! The spread over seeds 1–40 follows: the bars take the median of five seeds, and where a run
//! either finds a region of the front or misses it (OSY's region AB), five seeds are a lottery.
//! `benches/pymoo_reference.py` measures pymoo the same way.
//!
//! `cargo bench --bench optimizer` (about a minute).

use std::sync::Arc;
use std::time::Instant;
use stickslip::optimize::{problems, Nsga2, Observer, Outcome, Problem, Settings, Snapshot, Until};
use stickslip::study::problem::{Formulation, StudyProblem};
use stickslip::Design;

fn settings(p: &dyn Problem, population: usize, seed: u64) -> Settings {
    stickslip_test_support::fixtures::settings(population, p.default_mutation_rate(), seed)
}

fn run(p: Arc<dyn Problem>, population: usize, generations: u64, seed: u64) -> Nsga2 {
    let s = settings(p.as_ref(), population, seed);
    let mut e = Nsga2::new(p, s);
    e.run(Until::generation(generations), &mut [])
        .expect("no observer to fail");
    e
}

/// ZDT1 with a counter of the time spent evaluating.
struct Timed(problems::Benchmark, std::sync::Mutex<f64>);
impl Problem for Timed {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn bounds(&self) -> Vec<(f64, f64)> {
        self.0.bounds()
    }
    fn objective_names(&self) -> Vec<String> {
        self.0.objective_names()
    }
    fn evaluate(&self, x: &[f64]) -> Outcome {
        self.0.evaluate(x)
    }
    fn evaluate_batch(&self, xs: &[Vec<f64>]) -> Vec<Outcome> {
        let t = Instant::now();
        let out = self.0.evaluate_batch(xs);
        *self.1.lock().unwrap() += t.elapsed().as_secs_f64();
        out
    }
    fn reference_point(&self) -> Vec<f64> {
        self.0.reference_point()
    }
}

fn zdt1_problem() -> Arc<dyn Problem> {
    Arc::new(problems::by_name("zdt1").unwrap())
}

/// Seeds for the spread of outcomes.
const SPREAD_SEEDS: u64 = 40;

/// Final hypervolumes of seeds 1..=seeds, sorted, and the true front's.
fn hypervolumes(name: &str, population: usize, generations: u64, seeds: u64) -> (Vec<f64>, f64) {
    let bench = problems::by_name(name).unwrap();
    let truth = bench.true_hypervolume();
    let p: Arc<dyn Problem> = Arc::new(bench);
    let mut hv: Vec<f64> = (1..=seeds)
        .map(|s| {
            run(p.clone(), population, generations, s)
                .snapshot()
                .hypervolume
        })
        .collect();
    hv.sort_by(f64::total_cmp);
    (hv, truth)
}

/// Median of sorted values (the mean of the middle two for an even count, as numpy's).
fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    (sorted[(n - 1) / 2] + sorted[n / 2]) / 2.0
}

fn main() {
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    println!("| problem | budget | median hypervolume (seeds 1-5) | bar | true front |");
    println!("|---|---|---|---|---|");
    let cases: [(&str, usize, u64, &str); 8] = [
        ("zdt1", 100, 200, ">= 0.8680 (pymoo)"),
        ("zdt2", 100, 200, ">= 0.5344 (pymoo)"),
        ("zdt3", 100, 200, ">= 1.3261 (pymoo)"),
        ("dtlz2", 400, 250, ">= 0.760"),
        ("bnh", 100, 200, ">= 99 % of true"),
        ("srn", 100, 200, ">= 99 % of true"),
        ("tnk", 100, 200, ">= 99 % of true"),
        ("osy", 100, 200, ">= 99 % of true"),
    ];
    for (name, pop, gens, bar) in cases {
        let (hv, truth) = hypervolumes(name, pop, gens, 5);
        println!(
            "| {name} | {pop} x {gens} | {:.4} ({:.2} % of true) | {bar} | {truth:.4} |",
            median(&hv),
            100.0 * median(&hv) / truth
        );
    }
    println!("\nSpread over seeds 1-{SPREAD_SEEDS}, population 100 x 200 generations:");
    for name in ["zdt1", "zdt2", "zdt3", "osy"] {
        let (hv, truth) = hypervolumes(name, 100, 200, SPREAD_SEEDS);
        print!(
            "{name}: median {:.4} ({:.1} % of true)",
            median(&hv),
            100.0 * median(&hv) / truth
        );
        if name == "osy" {
            let reached = hv.iter().filter(|&&h| h >= 0.99 * truth).count();
            print!(", runs >= 99 % of true: {reached}/{SPREAD_SEEDS}");
        }
        println!();
    }
    // ZDT1 run time on one core.
    let p = zdt1_problem();
    let mut times: Vec<f64> = (0..5)
        .map(|s| {
            one.install(|| {
                let t = Instant::now();
                run(p.clone(), 100, 200, s + 1);
                t.elapsed().as_secs_f64()
            })
        })
        .collect();
    times.sort_by(f64::total_cmp);
    println!(
        "\nZDT1, population 100 x 200 generations, one core: median {:.1} ms",
        times[2] * 1e3
    );
    // Overhead per generation at population 400, evaluations excluded.
    let timed = Arc::new(Timed(
        problems::by_name("zdt1").unwrap(),
        std::sync::Mutex::new(0.0),
    ));
    let p: Arc<dyn Problem> = timed.clone();
    let (total, gens) = one.install(|| {
        let mut e = Nsga2::new(p.clone(), settings(p.as_ref(), 400, 1));
        *timed.1.lock().unwrap() = 0.0;
        let t = Instant::now();
        e.run(Until::generation(100), &mut []).unwrap();
        (t.elapsed().as_secs_f64(), 100.0)
    });
    let eval = *timed.1.lock().unwrap();
    println!(
        "overhead per generation at population 400 (ZDT1, evaluations excluded): {:.3} ms",
        (total - eval) / gens * 1e3
    );
    // What one snapshot per generation costs an observed run (the CLI's history and progress).
    let p = zdt1_problem();
    let observed = |observe: bool| {
        one.install(|| {
            let mut e = Nsga2::new(p.clone(), settings(p.as_ref(), 400, 1));
            let mut fronts = 0;
            let mut watch = |s: &Snapshot| -> Result<(), stickslip::optimize::ObserverError> {
                fronts += s.front_size;
                Ok(())
            };
            let t = Instant::now();
            let mut slot: [&mut dyn Observer; 1] = [&mut watch];
            let observers = if observe {
                &mut slot[..]
            } else {
                &mut slot[..0]
            };
            e.run(Until::generation(100), observers)
                .expect("the observer never fails");
            t.elapsed().as_secs_f64()
        })
    };
    let (plain, watched) = (observed(false), observed(true));
    println!(
        "snapshot per generation at population 400 (ZDT1, one observer): {:.3} ms",
        (watched - plain) / 100.0 * 1e3
    );
    // The paper's run.
    let robot: Arc<dyn Problem> = Arc::new(StudyProblem::formulated(
        Design::table4(),
        Formulation::Constrained,
    ));
    let t = Instant::now();
    let e = run(robot, 400, 200, 1);
    println!(
        "microrobot, population 400 x 200 generations ({} evaluations), {} threads: {:.1} s",
        e.evaluations(),
        rayon::current_num_threads(),
        t.elapsed().as_secs_f64()
    );
}
