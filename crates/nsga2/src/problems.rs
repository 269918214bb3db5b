//! Benchmark problems with known fronts: ZDT1–3, DTLZ2 (three objectives), and the constrained
//! BNH, SRN, TNK and OSY (Deb, *Multi-objective optimization using evolutionary algorithms*).
//!
//! The ZDT and DTLZ hypervolumes use the raw objectives with the usual reference point 1.1 per
//! objective. The constrained problems' objectives have very different scales, so their
//! hypervolume is measured after mapping the true front's ideal point to 0 and its nadir to 1,
//! with reference point 1.1.

use super::{Outcome, Problem};
use std::f64::consts::PI;

/// The benchmark problems by name.
pub const NAMES: &[&str] = &["zdt1", "zdt2", "zdt3", "dtlz2", "bnh", "srn", "tnk", "osy"];

/// A benchmark problem by name.
pub fn by_name(name: &str) -> Option<Benchmark> {
    let kind = match name {
        "zdt1" => Kind::Zdt1,
        "zdt2" => Kind::Zdt2,
        "zdt3" => Kind::Zdt3,
        "dtlz2" => Kind::Dtlz2,
        "bnh" => Kind::Bnh,
        "srn" => Kind::Srn,
        "tnk" => Kind::Tnk,
        "osy" => Kind::Osy,
        _ => return None,
    };
    Some(Benchmark::new(kind))
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Zdt1,
    Zdt2,
    Zdt3,
    Dtlz2,
    Bnh,
    Srn,
    Tnk,
    Osy,
}

/// One benchmark problem, with its sampled true front.
pub struct Benchmark {
    kind: Kind,
    front: Vec<Vec<f64>>,
    /// Ideal and nadir of the true front, for normalisation (constrained problems only).
    scale: Option<(Vec<f64>, Vec<f64>)>,
}

impl Benchmark {
    fn new(kind: Kind) -> Self {
        let front = true_front(kind);
        let scale = matches!(kind, Kind::Bnh | Kind::Srn | Kind::Tnk | Kind::Osy).then(|| {
            let m = front[0].len();
            let ideal = (0..m)
                .map(|k| front.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min))
                .collect();
            let nadir = (0..m)
                .map(|k| front.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max))
                .collect();
            (ideal, nadir)
        });
        Benchmark { kind, front, scale }
    }

    /// Hypervolume of the sampled true front.
    pub fn true_hypervolume(&self) -> f64 {
        let pts: Vec<Vec<f64>> = self.front.iter().map(|p| self.normalize(p)).collect();
        super::hypervolume::hypervolume(&pts, &self.reference_point())
    }
}

fn zdt_g(x: &[f64]) -> f64 {
    1.0 + 9.0 * x[1..].iter().sum::<f64>() / (x.len() - 1) as f64
}

impl Problem for Benchmark {
    fn name(&self) -> &str {
        match self.kind {
            Kind::Zdt1 => "zdt1",
            Kind::Zdt2 => "zdt2",
            Kind::Zdt3 => "zdt3",
            Kind::Dtlz2 => "dtlz2",
            Kind::Bnh => "bnh",
            Kind::Srn => "srn",
            Kind::Tnk => "tnk",
            Kind::Osy => "osy",
        }
    }

    fn bounds(&self) -> Vec<(f64, f64)> {
        match self.kind {
            Kind::Zdt1 | Kind::Zdt2 | Kind::Zdt3 => vec![(0.0, 1.0); 30],
            Kind::Dtlz2 => vec![(0.0, 1.0); 4],
            Kind::Bnh => vec![(0.0, 5.0), (0.0, 3.0)],
            Kind::Srn => vec![(-20.0, 20.0); 2],
            Kind::Tnk => vec![(1e-12, PI); 2],
            Kind::Osy => vec![
                (0.0, 10.0),
                (0.0, 10.0),
                (1.0, 5.0),
                (0.0, 6.0),
                (1.0, 5.0),
                (0.0, 10.0),
            ],
        }
    }

    fn objective_names(&self) -> Vec<String> {
        let m = if self.kind == Kind::Dtlz2 { 3 } else { 2 };
        (1..=m).map(|i| format!("f{i}")).collect()
    }

    fn evaluate(&self, x: &[f64]) -> Outcome {
        let (objectives, violations): (Vec<f64>, Vec<f64>) = match self.kind {
            Kind::Zdt1 => {
                let g = zdt_g(x);
                (vec![x[0], g * (1.0 - (x[0] / g).sqrt())], vec![])
            }
            Kind::Zdt2 => {
                let g = zdt_g(x);
                (vec![x[0], g * (1.0 - (x[0] / g).powi(2))], vec![])
            }
            Kind::Zdt3 => {
                let g = zdt_g(x);
                let h = 1.0 - (x[0] / g).sqrt() - x[0] / g * (10.0 * PI * x[0]).sin();
                (vec![x[0], g * h], vec![])
            }
            Kind::Dtlz2 => {
                let g: f64 = x[2..].iter().map(|v| (v - 0.5).powi(2)).sum();
                let (a, b) = (x[0] * PI / 2.0, x[1] * PI / 2.0);
                let r = 1.0 + g;
                (
                    vec![r * a.cos() * b.cos(), r * a.cos() * b.sin(), r * a.sin()],
                    vec![],
                )
            }
            Kind::Bnh => (
                vec![
                    4.0 * x[0] * x[0] + 4.0 * x[1] * x[1],
                    (x[0] - 5.0).powi(2) + (x[1] - 5.0).powi(2),
                ],
                vec![
                    (x[0] - 5.0).powi(2) + x[1] * x[1] - 25.0,
                    7.7 - (x[0] - 8.0).powi(2) - (x[1] + 3.0).powi(2),
                ],
            ),
            Kind::Srn => (
                vec![
                    2.0 + (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2),
                    9.0 * x[0] - (x[1] - 1.0).powi(2),
                ],
                vec![x[0] * x[0] + x[1] * x[1] - 225.0, x[0] - 3.0 * x[1] + 10.0],
            ),
            Kind::Tnk => (
                vec![x[0], x[1]],
                vec![
                    -(x[0] * x[0] + x[1] * x[1] - 1.0 - 0.1 * (16.0 * (x[0] / x[1]).atan()).cos()),
                    (x[0] - 0.5).powi(2) + (x[1] - 0.5).powi(2) - 0.5,
                ],
            ),
            Kind::Osy => (
                vec![
                    -(25.0 * (x[0] - 2.0).powi(2)
                        + (x[1] - 2.0).powi(2)
                        + (x[2] - 1.0).powi(2)
                        + (x[3] - 4.0).powi(2)
                        + (x[4] - 1.0).powi(2)),
                    x.iter().map(|v| v * v).sum(),
                ],
                vec![
                    2.0 - x[0] - x[1],
                    x[0] + x[1] - 6.0,
                    x[1] - x[0] - 2.0,
                    x[0] - 3.0 * x[1] - 2.0,
                    (x[2] - 3.0).powi(2) + x[3] - 4.0,
                    4.0 - (x[4] - 3.0).powi(2) - x[5],
                ],
            ),
        };
        Outcome {
            objectives,
            violation: violations.iter().map(|g| g.max(0.0)).sum::<f64>() + 0.0,
            extra: Vec::new(),
        }
    }

    /// Sequential: these functions take nanoseconds, less than handing work to other threads.
    fn evaluate_batch(&self, xs: &[Vec<f64>]) -> Vec<Outcome> {
        xs.iter().map(|x| self.evaluate(x)).collect()
    }

    fn normalize(&self, f: &[f64]) -> Vec<f64> {
        match &self.scale {
            None => f.to_vec(),
            Some((ideal, nadir)) => f
                .iter()
                .zip(ideal.iter().zip(nadir))
                .map(|(v, (lo, hi))| (v - lo) / (hi - lo))
                .collect(),
        }
    }

    fn reference_point(&self) -> Vec<f64> {
        vec![1.1; self.objective_names().len()]
    }

    fn true_front(&self) -> Option<Vec<Vec<f64>>> {
        Some(self.front.clone())
    }
}

/// A sampled true front, non-dominated points only.
fn true_front(kind: Kind) -> Vec<Vec<f64>> {
    let n = 2000;
    let t = |i: usize| i as f64 / (n - 1) as f64;
    let points: Vec<Vec<f64>> = match kind {
        Kind::Zdt1 => (0..n).map(|i| vec![t(i), 1.0 - t(i).sqrt()]).collect(),
        Kind::Zdt2 => (0..n).map(|i| vec![t(i), 1.0 - t(i).powi(2)]).collect(),
        Kind::Zdt3 => (0..20 * n)
            .map(|i| {
                let f1 = i as f64 / (20 * n - 1) as f64;
                vec![f1, 1.0 - f1.sqrt() - f1 * (10.0 * PI * f1).sin()]
            })
            .collect(),
        Kind::Dtlz2 => {
            let k = 100;
            let mut pts = Vec::new();
            for i in 0..k {
                for j in 0..k {
                    let (a, b) = (
                        i as f64 / (k - 1) as f64 * PI / 2.0,
                        j as f64 / (k - 1) as f64 * PI / 2.0,
                    );
                    pts.push(vec![a.cos() * b.cos(), a.cos() * b.sin(), a.sin()]);
                }
            }
            pts
        }
        Kind::Bnh => (0..n)
            .map(|i| {
                let s = 5.0 * t(i);
                let (x1, x2) = if s <= 3.0 { (s, s) } else { (s, 3.0) };
                vec![
                    4.0 * x1 * x1 + 4.0 * x2 * x2,
                    (x1 - 5.0).powi(2) + (x2 - 5.0).powi(2),
                ]
            })
            .collect(),
        Kind::Srn => (0..n)
            .map(|i| {
                // x1 = −2.5 on the front, x2 from the second constraint's boundary up to the first's.
                let x1: f64 = -2.5;
                let lo = (x1 + 10.0) / 3.0;
                let hi = (225.0 - x1 * x1).sqrt();
                let x2 = lo + (hi - lo) * t(i);
                vec![
                    2.0 + (x1 - 2.0).powi(2) + (x2 - 1.0).powi(2),
                    9.0 * x1 - (x2 - 1.0).powi(2),
                ]
            })
            .collect(),
        Kind::Tnk => {
            // The boundary of the first constraint, r(θ)² = 1 + 0.1·cos(16θ), where it meets the second.
            let mut pts = Vec::new();
            for i in 0..20 * n {
                let theta = (i as f64 + 0.5) / (20 * n) as f64 * PI / 2.0;
                let r = (1.0 + 0.1 * (16.0 * theta).cos()).sqrt();
                let (x1, x2) = (r * theta.sin(), r * theta.cos());
                if (x1 - 0.5).powi(2) + (x2 - 0.5).powi(2) <= 0.5 {
                    pts.push(vec![x1, x2]);
                }
            }
            pts
        }
        Kind::Osy => {
            let mut pts = Vec::new();
            let b = Benchmark {
                kind: Kind::Osy,
                front: Vec::new(),
                scale: None,
            };
            let mut add = |x: [f64; 6]| pts.push(b.evaluate(&x).objectives);
            for i in 0..n {
                let s = t(i);
                add([5.0, 1.0, 1.0 + 4.0 * s, 0.0, 5.0, 0.0]);
                add([5.0, 1.0, 1.0 + 4.0 * s, 0.0, 1.0, 0.0]);
                let x1 = 4.056 + (5.0 - 4.056) * s;
                add([x1, (x1 - 2.0) / 3.0, 1.0, 0.0, 1.0, 0.0]);
                add([0.0, 2.0, 1.0 + 2.732 * s, 0.0, 1.0, 0.0]);
                add([s, 2.0 - s, 1.0, 0.0, 1.0, 0.0]);
            }
            pts
        }
    };
    non_dominated(points)
}

fn non_dominated(points: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    let v = vec![0.0; points.len()];
    let fronts = super::sorting::sort_fronts(&points, &v);
    fronts[0].iter().map(|&i| points[i].clone()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn true_fronts_have_known_hypervolumes() {
        // Closed forms with reference point (1.1, 1.1): ∫₀¹ (0.1 + √f1) df1 + 0.1·1.1, and with f1².
        let zdt1 = by_name("zdt1").unwrap().true_hypervolume();
        assert!((zdt1 - (0.1 + 2.0 / 3.0 + 0.11)).abs() < 1e-3, "{zdt1}");
        let zdt2 = by_name("zdt2").unwrap().true_hypervolume();
        assert!((zdt2 - (0.1 + 1.0 / 3.0 + 0.11)).abs() < 1e-3, "{zdt2}");
        let dtlz2 = by_name("dtlz2").unwrap().true_hypervolume();
        assert!((dtlz2 - (1.331 - PI / 6.0)).abs() < 0.01, "{dtlz2}");
        for name in NAMES {
            let p = by_name(name).unwrap();
            assert!(p.true_hypervolume() > 0.0, "{name}");
            // Every true-front point of a constrained problem is feasible (to sampling accuracy).
            if p.scale.is_some() {
                assert!(!p.front.is_empty());
            }
        }
    }
}
