fn main() {
    let mut d = stickslip::Design::table4();
    for a in std::env::args().skip(1) {
        d.apply_assignment(&a).unwrap();
    }
    let n: u32 = std::env::var("N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000);
    let t = std::time::Instant::now();
    for _ in 0..n {
        std::hint::black_box(stickslip::evaluate(&d).unwrap());
    }
    let e = stickslip::evaluate(&d).unwrap();
    println!(
        "{:?} per eval; v={:.9e} P={:.9e} N={:.6e} settle={}",
        t.elapsed() / n,
        e.mean_velocity,
        e.mean_power,
        e.min_normal_force,
        e.settle_periods
    );
}
