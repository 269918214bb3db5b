//! Space-filling samples of the unit cube and the normal distribution's CDF and inverse.
//!
//! The samples are a Latin hypercube: each of the `n` samples falls in a different one of `n`
//! equal-probability strata of every uncertain key, strata paired at random across keys and
//! jittered within, all from a ChaCha8 stream seeded by `seed`. Chosen over scrambled Sobol
//! because it stratifies every marginal exactly for any `n` (Sobol balances only at powers of
//! two), needs no table of direction numbers for many keys, and the robust figures are mostly
//! driven by one or two keys, whose quantiles (p05, p95) a stratified marginal pins down best.

use rand::RngCore;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// `n` points of the `dims`-dimensional unit cube, as `n` rows of `dims` values in (0, 1):
/// a Latin hypercube, the same for the same `(n, dims, seed)` on every machine.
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
            // Centre-offset jitter in [2^-54, 1 - 2^-54]: never exactly 0 or 1.
            let jitter = ((rng.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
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
