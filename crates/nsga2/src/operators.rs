//! Variation operators of NSGA-II: bounded simulated binary crossover (SBX) and bounded
//! polynomial mutation (Deb and Agrawal; Deb and Goyal), as in Deb's reference code.

use rand::Rng;

/// `x^e`, by repeated multiplication when `e` is a whole number (the usual distribution indices
/// make it one), which is several times faster than `powf` and as exact.
fn pow(x: f64, e: f64) -> f64 {
    if e.fract() == 0.0 && e.abs() <= 64.0 {
        x.powi(e as i32)
    } else {
        x.powf(e)
    }
}

/// `x^(1/n)`, by square roots when `n` is a power of two.
fn root(x: f64, n: f64) -> f64 {
    if n.fract() == 0.0 && (n as u64).is_power_of_two() && n <= 64.0 {
        let mut y = x;
        let mut k = n as u64;
        while k > 1 {
            y = y.sqrt();
            k /= 2;
        }
        y
    } else {
        x.powf(1.0 / n)
    }
}

/// SBX on a pair of parents within `bounds`; each variable is crossed with probability ½ and
/// the children swap each variable with probability ½.
pub fn sbx<R: Rng>(
    rng: &mut R,
    a: &[f64],
    b: &[f64],
    bounds: &[(f64, f64)],
    eta: f64,
) -> (Vec<f64>, Vec<f64>) {
    let mut c1 = a.to_vec();
    let mut c2 = b.to_vec();
    for (i, &(lo, hi)) in bounds.iter().enumerate() {
        if rng.random::<f64>() > 0.5 || (a[i] - b[i]).abs() <= 1e-14 || hi <= lo {
            continue;
        }
        let (y1, y2) = if a[i] < b[i] {
            (a[i], b[i])
        } else {
            (b[i], a[i])
        };
        let u: f64 = rng.random();
        let spread = |beta: f64| {
            let alpha = 2.0 - 1.0 / pow(beta, eta + 1.0);
            if u <= 1.0 / alpha {
                root(u * alpha, eta + 1.0)
            } else {
                root(1.0 / (2.0 - u * alpha), eta + 1.0)
            }
        };
        let betaq1 = spread(1.0 + 2.0 * (y1 - lo) / (y2 - y1));
        let betaq2 = spread(1.0 + 2.0 * (hi - y2) / (y2 - y1));
        let x1 = (0.5 * ((y1 + y2) - betaq1 * (y2 - y1))).clamp(lo, hi);
        let x2 = (0.5 * ((y1 + y2) + betaq2 * (y2 - y1))).clamp(lo, hi);
        if rng.random::<f64>() < 0.5 {
            c1[i] = x2;
            c2[i] = x1;
        } else {
            c1[i] = x1;
            c2[i] = x2;
        }
    }
    (c1, c2)
}

/// Polynomial mutation of each variable with probability `rate`.
pub fn polynomial_mutation<R: Rng>(
    rng: &mut R,
    x: &mut [f64],
    bounds: &[(f64, f64)],
    rate: f64,
    eta: f64,
) {
    for (i, &(lo, hi)) in bounds.iter().enumerate() {
        if rng.random::<f64>() >= rate || hi <= lo {
            continue;
        }
        let y = x[i];
        let (d1, d2) = ((y - lo) / (hi - lo), (hi - y) / (hi - lo));
        let u: f64 = rng.random();
        let deltaq = if u < 0.5 {
            let v = 2.0 * u + (1.0 - 2.0 * u) * pow(1.0 - d1, eta + 1.0);
            root(v, eta + 1.0) - 1.0
        } else {
            let v = 2.0 * (1.0 - u) + 2.0 * (u - 0.5) * pow(1.0 - d2, eta + 1.0);
            1.0 - root(v, eta + 1.0)
        };
        x[i] = (y + deltaq * (hi - lo)).clamp(lo, hi);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn children_stay_in_bounds_and_centre_on_parents() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let bounds = [(0.0, 1.0); 3];
        let (mut sum, n) = (0.0, 20000);
        for _ in 0..n {
            let (c1, c2) = sbx(&mut rng, &[0.2, 0.5, 0.9], &[0.4, 0.5, 0.1], &bounds, 15.0);
            assert!(c1.iter().chain(&c2).all(|x| (0.0..=1.0).contains(x)));
            assert_eq!((c1[1], c2[1]), (0.5, 0.5), "equal parents are not crossed");
            sum += c1[0] + c2[0];
            let mut m = c1.clone();
            polynomial_mutation(&mut rng, &mut m, &bounds, 1.0, 20.0);
            assert!(m.iter().all(|x| (0.0..=1.0).contains(x)));
        }
        // SBX preserves the parents' mean (up to clamping, which is rare here).
        assert!((sum / n as f64 - 0.6).abs() < 0.01);
    }
}
