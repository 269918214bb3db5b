use std::sync::Arc;
use stickslip::optimize::{problems, Nsga2, Problem, Settings};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(|s| s.as_str()).unwrap_or("zdt1");
    let pop: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100);
    let gens: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(200);
    let p: Arc<dyn Problem> = Arc::new(problems::by_name(name).unwrap());
    let mut hvs = vec![];
    for seed in 1..=5 {
        let t = std::time::Instant::now();
        let s = Settings {
            population: pop,
            mutation_rate: p.default_mutation_rate(),
            crossover_rate: 0.9,
            crossover_eta: std::env::var("ETA_C")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(15.0),
            mutation_eta: std::env::var("ETA_M")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(20.0),
            seed,
        };
        let mut e = Nsga2::new(p.clone(), s);
        for _ in 0..gens {
            e.step();
        }
        let snap = e.snapshot();
        hvs.push(snap.hypervolume);
        println!(
            "seed {seed}: hv {:.4} feasible {} front {} {:?}",
            snap.hypervolume,
            snap.feasible,
            snap.front_size,
            t.elapsed()
        );
    }
    hvs.sort_by(f64::total_cmp);
    println!("{name} median {:.4}", hvs[2]);
}
