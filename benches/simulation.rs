//! Simulation speed: evaluations per second on one core for the Table 4 design and a heavy one,
//! the exact integrator against a plain fixed-step one at the same accuracy, and `evaluate`'s
//! parallel scaling from one thread to two.
//!
//! `cargo bench --bench simulation`; the settling table (Newton against Anderson settling, the
//! method before it, and plain settling, the method before issue 13), the comparison table and
//! the waveform table (sawtooth, trapezoid and 3-harmonic Fourier drives against the sine) are
//! printed before criterion's rows.

use criterion::Criterion;
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Instant;
use stickslip::dynamics::system::{idx, Contact, Mode, State, System};
use stickslip::dynamics::{Integrator, Start};
use stickslip::metrics::{evaluate, evaluate_with, Evaluation};
use stickslip::model::Shape;
use stickslip::settle::Settle;
use stickslip::Design;
use stickslip_test_support::fixtures::{heavy, paper_box};

/// A plain fixed-step integrator for comparison: classical RK4 on each mode's linear system
/// (for a linear system RK4 is the 4th-order Taylor polynomial of exp(A·h)), with friction
/// events resolved only at step ends, as a textbook stick-slip code does. It runs the same
/// settle and window periods as the exact integrator and reports (v̄, P̄, N_min).
fn fixed_step(design: &Design, steps_per_cycle: f64, settle: u64, window: u64) -> (f64, f64, f64) {
    let sys = System::new(design);
    let exact = Integrator::new(design, Start::SteadyGuess);
    let mut z = *exact.state();
    let period = 2.0 * std::f64::consts::PI / (sys.omega * sys.time_unit);
    let n = ((period / (2.0 * std::f64::consts::PI) * steps_per_cycle).ceil() as u64).max(16);
    let h = period / n as f64;
    let mut cache: Vec<Option<nalgebra::SMatrix<f64, 9, 9>>> = vec![None; 12];
    let mut step_matrix = |mode: Mode| {
        *cache[mode.index()].get_or_insert_with(|| {
            let a = sys.matrix(mode) * h;
            let a2 = a * a;
            let a3 = a2 * a;
            nalgebra::SMatrix::<f64, 9, 9>::identity() + a + a2 / 2.0 + a3 / 6.0 + a3 * a / 24.0
        })
    };
    let mut mode = sys.mode_of(&z);
    let xd = sys.read(idx::XD);
    let ud = sys.read(idx::UD);
    let friction = |mode: Mode, z: &State| {
        mode.main.sign() * sys.mu * sys.normal_force.dot(z) * xd.dot(z)
            + mode.aux.sign() * sys.aux_friction_limit * ud.dot(z)
    };
    let (mut energy, mut n_min, mut x_start) = (0.0, f64::INFINITY, 0.0);
    for k in 0..(settle + window) * n {
        if k == settle * n {
            x_start = z[idx::X] / sys.scale[idx::X];
        }
        let before = friction(mode, &z);
        z = step_matrix(mode) * z;
        let measuring = k >= settle * n;
        if measuring {
            energy += 0.5 * (before + friction(mode, &z)) * h * sys.time_unit;
            n_min = n_min.min(sys.normal_force.dot(&z));
        }
        mode = resolve_at_step_end(&sys, mode, &mut z);
    }
    let duration = window as f64 * period * sys.time_unit;
    let v = (z[idx::X] / sys.scale[idx::X] - x_start) / duration;
    (v, energy / duration, n_min)
}

/// Friction events of the fixed-step code: checked once per step, after it.
fn resolve_at_step_end(sys: &System, mode: Mode, z: &mut State) -> Mode {
    let mut next = mode;
    for (c, vel_index) in [(0, idx::XD), (1, idx::UD)] {
        let contact = if c == 0 { mode.main } else { mode.aux };
        let (load, limit) = sys.contact_load(c, z);
        let vel = z[vel_index];
        let new = match contact {
            Contact::Forward | Contact::Backward if vel * contact.sign() <= 0.0 => {
                z[vel_index] = 0.0;
                let (load, limit) = sys.contact_load(c, z);
                if load.abs() <= limit {
                    Contact::Stuck
                } else if load > 0.0 {
                    Contact::Forward
                } else {
                    Contact::Backward
                }
            }
            Contact::Stuck if load.abs() > limit => {
                if load > 0.0 {
                    Contact::Forward
                } else {
                    Contact::Backward
                }
            }
            other => other,
        };
        if c == 0 {
            next.main = new
        } else {
            next.aux = new
        }
    }
    next
}

fn per_second(f: impl Fn(), seconds: f64) -> f64 {
    let start = Instant::now();
    let mut count = 0u64;
    while start.elapsed().as_secs_f64() < seconds {
        f();
        count += 1;
    }
    count as f64 / start.elapsed().as_secs_f64()
}

/// Newton settling (the default) against Anderson's (the one before it) and the plain one (the
/// method before issue 13) in the same run: evaluations per second on one core for Table 4, the
/// heavy design and the mean over the 400 seeded box designs of the accuracy test, with the mean
/// settling periods.
fn settling_table() {
    println!("\n| design | Newton: evals/s (periods) | Anderson | plain | Newton / Anderson | Newton / plain |");
    println!("|---|---|---|---|---|---|");
    let cases = [
        ("Table 4", vec![Design::table4()]),
        ("heavy", vec![heavy()]),
        ("box mean (400)", paper_box(400, 1)),
    ];
    for (name, designs) in cases {
        let mut row = Vec::new();
        for method in [Settle::Newton, Settle::Anderson, Settle::Plain] {
            let run = || {
                designs
                    .iter()
                    .map(|d| evaluate_with(d, Start::SteadyGuess, method).unwrap())
                    .map(|e| e.settle_periods)
                    .sum::<u64>()
            };
            let periods = run() as f64 / designs.len() as f64;
            let rate = per_second(
                || {
                    black_box(run());
                },
                3.0,
            ) * designs.len() as f64;
            row.push((rate, periods));
        }
        let ((n, pn), (a, pa), (p, pp)) = (row[0], row[1], row[2]);
        println!(
            "| {name} | {n:.0} ({pn:.1}) | {a:.0} ({pa:.1}) | {p:.0} ({pp:.1}) | {:.2}x | {:.2}x |",
            n / a,
            n / p
        );
    }
}

fn comparison_table() {
    println!("\n| design | exact: evals/s (1 core) | fixed-step RK4: steps/cycle for 0.5 %/0.1 % | RK4 evals/s | exact / RK4 |");
    println!("|---|---|---|---|---|");
    for (name, d) in [
        ("Table 4", Design::table4()),
        ("heavy (mh 100 g, mv 20 g, 5 kHz, b 50)", heavy()),
    ] {
        let e: Evaluation = evaluate(&d).unwrap();
        let exact_rate = per_second(
            || {
                black_box(evaluate(&d).unwrap());
            },
            2.0,
        );
        // RK4 has no period map to take Newton steps on: it settles period by period, as long
        // as plain settling takes to meet the same tolerance.
        let plain = evaluate_with(&d, Start::SteadyGuess, Settle::Plain).unwrap();
        let (settle, window) = (plain.settle_periods, e.window_periods);
        let mut found = None;
        let mut spc = 8.0;
        while spc <= 8192.0 {
            let (v, p, n) = fixed_step(&d, spc, settle, window);
            let ok = (v - e.mean_velocity).abs() < 5e-3 * e.mean_velocity.abs()
                && (p - e.mean_power).abs() < 5e-3 * e.mean_power
                && (n - e.min_normal_force).abs() < 1e-3 * e.min_normal_force.abs();
            if ok {
                found = Some(spc);
                break;
            }
            spc *= 2.0;
        }
        match found {
            Some(spc) => {
                let rk_rate = per_second(
                    || {
                        black_box(fixed_step(&d, spc, settle, window));
                    },
                    2.0,
                );
                println!(
                    "| {name} | {exact_rate:.0} | {spc} | {rk_rate:.0} | {:.1}x |",
                    exact_rate / rk_rate
                );
            }
            None => println!("| {name} | {exact_rate:.0} | not reached by 8192 | - | - |"),
        }
    }
    // evaluate's scaling: the same batch on a pool of one thread and of two.
    let designs: Vec<Design> = (0..200)
        .map(|i| {
            let mut d = Design::table4();
            d.drive.frequency = 5000.0 + 75.0 * i as f64;
            d
        })
        .collect();
    let mut rates = Vec::new();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let rate = pool.install(|| {
            per_second(
                || {
                    black_box(
                        designs
                            .par_iter()
                            .map(|d| evaluate(d).unwrap())
                            .collect::<Vec<_>>(),
                    );
                },
                3.0,
            )
        }) * designs.len() as f64;
        rates.push(rate);
        println!(
            "evaluate batch of {} designs on {threads} thread(s): {rate:.0} evals/s",
            designs.len()
        );
    }
    println!(
        "speed-up from one thread to two: {:.2}x\n",
        rates[1] / rates[0]
    );
}

/// A waveform on the horizontal stack of `d`: `shape` with rise 0.9, or the sine with its
/// 2nd and 3rd harmonics.
fn with_waveform(mut d: Design, shape: Shape) -> Design {
    let w = &mut d.drive.horizontal_wave;
    w.shape = Some(shape);
    w.rise = Some(if shape == Shape::Trapezoid { 0.3 } else { 0.9 });
    w.hold = Some(0.2);
    w.harmonics[1] = [Some(0.1), Some(0.2)];
    w.harmonics[2] = [Some(0.05), Some(-0.1)];
    d
}

/// Evaluations per second on one core by waveform, for Table 4 and the mean over the first
/// 100 box designs, against the sine, with the friction events per period that set the cost:
/// a corner rings both stacks, and each event is a step resolved on the series.
fn waveform_table() {
    println!("\n| design | waveform | evals/s (1 core) | of the sine's | events/period |");
    println!("|---|---|---|---|---|");
    let cases = [
        ("Table 4", vec![Design::table4()]),
        ("box mean (100)", paper_box(100, 1)),
    ];
    for (name, base) in cases {
        let mut sine_rate = None;
        for shape in [
            Shape::Sine,
            Shape::Sawtooth,
            Shape::Trapezoid,
            Shape::Fourier,
        ] {
            let designs: Vec<Design> = match shape {
                Shape::Sine => base.clone(),
                _ => base.iter().map(|d| with_waveform(*d, shape)).collect(),
            };
            let run = || {
                designs
                    .iter()
                    .map(|d| evaluate(d).unwrap().events_per_period)
                    .sum::<f64>()
            };
            let events = run() / designs.len() as f64;
            let rate = per_second(
                || {
                    black_box(run());
                },
                3.0,
            ) * designs.len() as f64;
            let share = rate / *sine_rate.get_or_insert(rate);
            println!(
                "| {name} | {} | {rate:.0} | {:.0} % | {events:.1} |",
                shape.name(),
                100.0 * share
            );
        }
    }
}

fn benches(c: &mut Criterion) {
    settling_table();
    comparison_table();
    waveform_table();
    let mut group = c.benchmark_group("evaluate");
    group.sample_size(30);
    for (name, d) in [("table4", Design::table4()), ("heavy", heavy())] {
        group.bench_function(name, |b| b.iter(|| evaluate(black_box(&d)).unwrap()));
        for shape in [Shape::Sawtooth, Shape::Fourier] {
            let w = with_waveform(d, shape);
            group.bench_function(format!("{name}_{}", shape.name()), |b| {
                b.iter(|| evaluate(black_box(&w)).unwrap())
            });
        }
        group.bench_function(format!("{name}_plain"), |b| {
            b.iter(|| evaluate_with(black_box(&d), Start::SteadyGuess, Settle::Plain).unwrap())
        });
    }
    group.finish();
}

/// Profiling mode, for instruction counts under callgrind (repeatable on a loaded machine):
/// `SIMULATION_PROFILE=table4|heavy|box [SIMULATION_COUNT=n] [SIMULATION_SHAPE=sawtooth|
/// trapezoid|fourier] valgrind --tool=callgrind target/release/deps/simulation-*` evaluates
/// `n` times (the box: the first `n` of the 400 seeded box designs of the accuracy test; with
/// a shape, the waveform table's drive on the horizontal stack) and prints the mean settling
/// periods.
fn profile(which: &str) {
    let count: usize = std::env::var("SIMULATION_COUNT")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(20);
    let designs: Vec<Design> = match which {
        "table4" => vec![Design::table4(); count],
        "heavy" => vec![heavy(); count],
        "box" => paper_box(400, 1).into_iter().take(count).collect(),
        one if one.starts_with("box:") => {
            vec![paper_box(400, 1)[one[4..].parse::<usize>().unwrap()]]
        }
        other => panic!("SIMULATION_PROFILE={other}: expected table4, heavy or box"),
    };
    let designs: Vec<Design> = match std::env::var("SIMULATION_SHAPE").as_deref() {
        Ok("sawtooth") => designs
            .iter()
            .map(|d| with_waveform(*d, Shape::Sawtooth))
            .collect(),
        Ok("trapezoid") => designs
            .iter()
            .map(|d| with_waveform(*d, Shape::Trapezoid))
            .collect(),
        Ok("fourier") => designs
            .iter()
            .map(|d| with_waveform(*d, Shape::Fourier))
            .collect(),
        Ok("sine") | Err(_) => designs,
        Ok(other) => {
            panic!("SIMULATION_SHAPE={other}: expected sine, sawtooth, trapezoid or fourier")
        }
    };
    let method = match std::env::var("SIMULATION_SETTLE").as_deref() {
        Ok("plain") => Settle::Plain,
        Ok("anderson") => Settle::Anderson,
        _ => Settle::Newton,
    };
    let (mut periods, mut steps) = (0u64, 0u64);
    let mut histogram = std::collections::BTreeMap::new();
    for d in &designs {
        let e = evaluate_with(d, Start::SteadyGuess, method).unwrap();
        periods += e.settle_periods;
        steps += e.steps_per_period;
        *histogram.entry(e.settle_periods).or_insert(0) += 1;
    }
    println!("settling periods: count {histogram:?}");
    let n = designs.len() as f64;
    println!(
        "{which}: {} evaluations, {:.2} settling periods and {:.1} window steps per period on average",
        designs.len(),
        periods as f64 / n,
        steps as f64 / n
    );
}

fn main() {
    if let Ok(which) = std::env::var("SIMULATION_PROFILE") {
        profile(&which);
        return;
    }
    let mut c = Criterion::default().configure_from_args();
    benches(&mut c);
    c.final_summary();
}
