//! Exact hypervolume (minimisation) for one objective (the distance of the best point from the
//! reference), two objectives (a sort and a sweep) and three
//! (a sweep over the third objective keeping the two-dimensional staircase in an ordered map),
//! both O(N log N); inverted generational distance.

use std::collections::BTreeMap;

/// Hypervolume dominated by `points` and bounded by `reference`; points not strictly better
/// than the reference in every objective add nothing.
pub fn hypervolume(points: &[Vec<f64>], reference: &[f64]) -> f64 {
    let inside: Vec<&[f64]> = points
        .iter()
        .filter(|p| p.iter().zip(reference).all(|(x, r)| x < r))
        .map(|p| p.as_slice())
        .collect();
    match reference.len() {
        1 => inside
            .iter()
            .map(|p| reference[0] - p[0])
            .fold(0.0, f64::max),
        2 => hv2(&inside, reference),
        3 => hv3(&inside, reference),
        // A study has 1 to 3 objectives and a benchmark 2 or 3; the checks refuse any other.
        m => panic!("hypervolume is implemented for 1 to 3 objectives, not {m}"),
    }
}

fn hv2(points: &[&[f64]], r: &[f64]) -> f64 {
    let mut sorted: Vec<&[f64]> = points.to_vec();
    sorted.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let mut area = 0.0;
    let mut floor = r[1];
    for p in sorted {
        if p[1] < floor {
            area += (r[0] - p[0]) * (floor - p[1]);
            floor = p[1];
        }
    }
    area
}

/// f64 keys in total order.
#[derive(Clone, Copy)]
struct Key(f64);
impl PartialEq for Key {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other).is_eq()
    }
}
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Key {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// The 2D staircase of non-dominated (f1, f2) points and the area it dominates up to `r`.
struct Staircase {
    points: BTreeMap<Key, f64>,
    area: f64,
    r: [f64; 2],
}

impl Staircase {
    fn insert(&mut self, a: f64, b: f64) {
        let below = self.points.range(..=Key(a)).next_back().map(|(_, &f2)| f2);
        if below.is_some_and(|f2| f2 <= b) {
            return; // dominated in projection
        }
        // Lowering the height h(u) to b on [a, s): iterate over the points it dominates.
        let mut height = below.unwrap_or(self.r[1]);
        let mut u = a;
        let mut removed = Vec::new();
        let mut end = self.r[0];
        for (&Key(f1), &f2) in self.points.range(Key(a)..) {
            if f2 < b {
                end = f1;
                break;
            }
            self.area += (f1 - u) * (height - b);
            u = f1;
            height = f2;
            removed.push(Key(f1));
        }
        self.area += (end - u) * (height - b);
        for k in removed {
            self.points.remove(&k);
        }
        self.points.insert(Key(a), b);
    }
}

fn hv3(points: &[&[f64]], r: &[f64]) -> f64 {
    let mut sorted: Vec<&[f64]> = points.to_vec();
    sorted.sort_by(|a, b| a[2].total_cmp(&b[2]));
    let mut stairs = Staircase {
        points: BTreeMap::new(),
        area: 0.0,
        r: [r[0], r[1]],
    };
    let mut volume = 0.0;
    for (i, p) in sorted.iter().enumerate() {
        stairs.insert(p[0], p[1]);
        let next = sorted.get(i + 1).map_or(r[2], |q| q[2]);
        volume += stairs.area * (next - p[2]);
    }
    volume
}

/// Mean distance from each point of the true front to the nearest obtained point.
pub fn igd(obtained: &[Vec<f64>], truth: &[Vec<f64>]) -> f64 {
    if obtained.is_empty() {
        return f64::INFINITY;
    }
    let sum: f64 = truth
        .iter()
        .map(|t| {
            obtained
                .iter()
                .map(|o| o.iter().zip(t).map(|(a, b)| (a - b) * (a - b)).sum::<f64>())
                .fold(f64::INFINITY, f64::min)
                .sqrt()
        })
        .sum();
    sum / truth.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_objective_is_the_best_points_distance_from_the_reference() {
        let pts = vec![vec![0.25], vec![0.5], vec![2.0]];
        assert_eq!(hypervolume(&pts, &[1.0]), 0.75);
        assert_eq!(hypervolume(&[vec![3.0]], &[1.0]), 0.0);
    }
    use proptest::prelude::*;

    /// Brute force: the union of boxes measured on the grid of all coordinates.
    fn brute_force(points: &[Vec<f64>], r: &[f64]) -> f64 {
        let m = r.len();
        let axes: Vec<Vec<f64>> = (0..m)
            .map(|k| {
                let mut a: Vec<f64> = points.iter().map(|p| p[k]).filter(|&x| x < r[k]).collect();
                a.push(r[k]);
                a.sort_by(f64::total_cmp);
                a.dedup();
                a
            })
            .collect();
        let mut total = 0.0;
        let mut index = vec![0usize; m];
        loop {
            if index.iter().zip(&axes).all(|(&i, a)| i + 1 < a.len()) {
                let corner: Vec<f64> = index.iter().zip(&axes).map(|(&i, a)| a[i]).collect();
                let covered = points.iter().any(|p| {
                    p.iter().zip(&corner).all(|(x, c)| x <= c)
                        && p.iter().zip(r).all(|(x, rr)| x < rr)
                });
                if covered {
                    total += index
                        .iter()
                        .zip(&axes)
                        .map(|(&i, a)| a[i + 1] - a[i])
                        .product::<f64>();
                }
            }
            // next index
            let mut k = 0;
            loop {
                if k == m {
                    return total;
                }
                index[k] += 1;
                if index[k] < axes[k].len() {
                    break;
                }
                index[k] = 0;
                k += 1;
            }
        }
    }

    proptest! {
        #[test]
        fn two_objectives_match_brute_force(pts in prop::collection::vec(prop::collection::vec(0.0..1.2f64, 2), 0..25)) {
            let r = [1.1, 1.1];
            let (a, b) = (hypervolume(&pts, &r), brute_force(&pts, &r));
            prop_assert!((a - b).abs() < 1e-12, "{} vs {}", a, b);
        }

        #[test]
        fn three_objectives_match_brute_force(pts in prop::collection::vec(prop::collection::vec((0..12i32).prop_map(|v| v as f64 / 10.0), 3), 0..18)) {
            let r = [1.1, 1.1, 1.1];
            let (a, b) = (hypervolume(&pts, &r), brute_force(&pts, &r));
            prop_assert!((a - b).abs() < 1e-12, "{} vs {}", a, b);
        }
    }

    #[test]
    fn known_values() {
        assert!((hypervolume(&[vec![0.0, 0.0]], &[1.0, 1.0]) - 1.0).abs() < 1e-15);
        let pts = vec![vec![0.5, 0.5, 0.5]];
        assert!((hypervolume(&pts, &[1.0, 1.0, 1.0]) - 0.125).abs() < 1e-15);
        assert!((igd(&[vec![0.0, 0.0]], &[vec![3.0, 4.0]]) - 5.0).abs() < 1e-15);
    }
}
