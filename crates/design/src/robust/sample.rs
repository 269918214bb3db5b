//! Samples of the unit cube, and the normal distribution's CDF and inverse.
//!
//! Three schemes ([`Sampling`]), each the same for the same `(n, dims, seed)` on every machine:
//! - **Latin hypercube** (the default): each of the `n` samples falls in a different one of `n`
//!   equal-probability strata of every uncertain key, strata paired at random across keys and
//!   jittered within, all from a ChaCha8 stream seeded by `seed`. It stratifies every marginal
//!   exactly for any `n`, and the robust figures are mostly driven by one or two keys, whose
//!   quantiles (p05, p95) a stratified marginal pins down best.
//! - **Sobol'**: Owen-scrambled Sobol' points (Burley's hash-based scrambling, the
//!   `sobol_burley` crate), balanced in every low-dimensional projection, but only at powers of
//!   two.
//! - **Random**: plain Monte Carlo, independent uniform draws; for comparison.
//!
//! docs/robust.md compares their errors against a 40,000-robot brute force.

use rand::RngCore;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// How the unit cube is sampled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Sampling {
    /// Latin hypercube (stratified marginals).
    #[default]
    Latin,
    /// Owen-scrambled Sobol' points.
    Sobol,
    /// Independent uniform draws (plain Monte Carlo).
    Random,
}

impl Sampling {
    /// Every scheme, in the order documented.
    pub const ALL: [Sampling; 3] = [Sampling::Latin, Sampling::Sobol, Sampling::Random];

    /// The name a preset writes (`sampling = "latin"`).
    pub fn name(self) -> &'static str {
        match self {
            Sampling::Latin => "latin",
            Sampling::Sobol => "sobol",
            Sampling::Random => "random",
        }
    }

    /// The scheme of a name, if it is one.
    pub fn from_name(name: &str) -> Option<Sampling> {
        Sampling::ALL.into_iter().find(|s| s.name() == name)
    }

    /// `n` points of the `dims`-dimensional unit cube, as `n` rows of `dims` values in (0, 1).
    pub fn points(self, n: usize, dims: usize, seed: u64) -> Vec<Vec<f64>> {
        match self {
            Sampling::Latin => latin_hypercube(n, dims, seed),
            Sampling::Sobol => scrambled_sobol(n, dims, seed),
            Sampling::Random => uniform(n, dims, seed),
        }
    }
}

/// A uniform draw in [2^-54, 1 - 2^-54]: never exactly 0 or 1, where a normal's quantile is
/// infinite.
fn open_unit(rng: &mut ChaCha8Rng) -> f64 {
    ((rng.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

/// `n` independent uniform points, row by row from a ChaCha8 stream.
fn uniform(n: usize, dims: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| (0..dims).map(|_| open_unit(&mut rng)).collect())
        .collect()
}

/// The first `n` Owen-scrambled Sobol' points; the crate gives multiples of 2^-24 in [0, 1),
/// taken at the centre of their cell so that none is exactly 0. The seed is folded to the
/// crate's 32 bits. `dims` is at most the number of design keys, far below the crate's 256
/// dimensions, and `n` at most 4096, below its 2^16 points.
fn scrambled_sobol(n: usize, dims: usize, seed: u64) -> Vec<Vec<f64>> {
    let seed = (seed ^ (seed >> 32)) as u32;
    let dims = dims.min(sobol_burley::NUM_DIMENSIONS as usize);
    (0..n.min(1 << 16) as u32)
        .map(|i| {
            (0..dims as u32)
                .map(|d| f64::from(sobol_burley::sample(i, d, seed)) + 0.5 / f64::from(1u32 << 24))
                .collect()
        })
        .collect()
}

/// `n` points of the `dims`-dimensional unit cube, as `n` rows of `dims` values in (0, 1):
/// a Latin hypercube.
pub fn latin_hypercube(n: usize, dims: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rows = vec![Vec::with_capacity(dims); n];
    for _ in 0..dims {
        let mut strata: Vec<usize> = (0..n).collect();
        // Fisher-Yates with our own index draw, so that the samples do not depend on how a
        // version of `rand` maps random bits to a range.
        for i in (1..n).rev() {
            let j = ((u128::from(rng.next_u64()) * (i as u128 + 1)) >> 64) as usize;
            strata.swap(i, j);
        }
        for (row, stratum) in rows.iter_mut().zip(strata) {
            let jitter = open_unit(&mut rng);
            row.push((stratum as f64 + jitter) / n as f64);
        }
    }
    rows
}

/// The standard normal CDF Φ(x), to a relative error of about 1e-7 (Numerical Recipes'
/// Chebyshev fit of erfc), ample for mapping samples.
pub fn normal_cdf(x: f64) -> f64 {
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = [
        -1.265_512_23,
        1.000_023_68,
        0.374_091_96,
        0.096_784_18,
        -0.186_288_06,
        0.278_868_07,
        -1.135_203_98,
        1.488_515_87,
        -0.822_152_23,
        0.170_872_77,
    ]
    .iter()
    .rev()
    .fold(0.0, |acc, c| acc * t + c);
    let erfc = t * (-z * z + poly).exp();
    if x >= 0.0 {
        1.0 - 0.5 * erfc
    } else {
        0.5 * erfc
    }
}

/// The inverse Φ⁻¹(p) of the standard normal CDF (Acklam's rational fit, relative error
/// 1.2e-9); −∞ at 0 and +∞ at 1.
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let horner = |c: &[f64], x: f64| c.iter().fold(0.0, |acc, k| acc * x + k);
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    let tail = |q: f64| horner(&C, q) / (horner(&D, q) * q + 1.0);
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        horner(&A, r) * q / (horner(&B, r) * r + 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_key_has_one_sample_per_stratum_and_the_seed_fixes_them() {
        let rows = latin_hypercube(64, 3, 7);
        for d in 0..3 {
            let mut strata: Vec<usize> = rows.iter().map(|r| (r[d] * 64.0) as usize).collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..64).collect::<Vec<_>>());
        }
        assert_eq!(rows, latin_hypercube(64, 3, 7));
        assert_ne!(rows, latin_hypercube(64, 3, 8));
        // Keys are paired at random, not in lockstep.
        assert!(rows
            .iter()
            .any(|r| (r[0] * 64.0) as usize != (r[1] * 64.0) as usize));
    }

    #[test]
    fn every_scheme_gives_open_unit_points_fixed_by_the_seed() {
        for scheme in Sampling::ALL {
            let rows = scheme.points(64, 3, 7);
            assert_eq!(rows.len(), 64);
            assert!(rows
                .iter()
                .all(|r| r.len() == 3 && r.iter().all(|u| *u > 0.0 && *u < 1.0)));
            assert_eq!(rows, scheme.points(64, 3, 7), "{scheme:?}");
            assert_ne!(rows, scheme.points(64, 3, 8), "{scheme:?}");
            assert_eq!(Sampling::from_name(scheme.name()), Some(scheme));
        }
    }

    #[test]
    fn sobol_points_balance_every_key_at_powers_of_two_and_random_ones_do_not() {
        let strata = |rows: &[Vec<f64>], d: usize| {
            let mut s: Vec<usize> = rows.iter().map(|r| (r[d] * 64.0) as usize).collect();
            s.sort_unstable();
            s
        };
        let sobol = Sampling::Sobol.points(64, 5, 11);
        for d in 0..5 {
            assert_eq!(strata(&sobol, d), (0..64).collect::<Vec<_>>(), "key {d}");
        }
        let random = Sampling::Random.points(64, 5, 11);
        assert!((0..5).any(|d| strata(&random, d) != (0..64).collect::<Vec<_>>()));
    }

    #[test]
    fn every_design_key_fits_in_the_sobol_dimensions() {
        let design_keys = stickslip_engine::model::PARAMS
            .iter()
            .filter(|p| p.section.is_design())
            .count();
        assert!(design_keys < sobol_burley::NUM_DIMENSIONS as usize);
    }

    #[test]
    fn normal_cdf_and_quantile_invert_each_other_and_match_tables() {
        assert!((normal_cdf(1.959_964) - 0.975).abs() < 1e-7);
        assert!((normal_cdf(-1.0) - 0.158_655_25).abs() < 1e-7);
        assert!((normal_quantile(0.95) - 1.644_853_63).abs() < 1e-8);
        assert!((normal_quantile(0.001) + 3.090_232_31).abs() < 1e-8);
        for p in [1e-6, 0.01, 0.3, 0.5, 0.8, 0.999] {
            assert!(
                (normal_cdf(normal_quantile(p)) - p).abs() < 1e-7 * p.max(1e-2),
                "{p}"
            );
        }
        assert_eq!(normal_quantile(0.0), f64::NEG_INFINITY);
    }
}
