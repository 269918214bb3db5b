//! Non-dominated sorting under Deb's constrained domination, and crowding distance.
//!
//! Feasible points come first, sorted into Pareto fronts (an O(N log N) sweep for two
//! objectives, Deb's O(M·N²) sort otherwise); infeasible points follow, one front per distinct
//! total violation, least violation first.

use std::cmp::Ordering;

/// Whether `a` Pareto-dominates `b` (no worse in every objective, better in one).
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    let mut better = false;
    for (x, y) in a.iter().zip(b) {
        if x > y {
            return false;
        }
        better |= x < y;
    }
    better
}

/// Deb's constrained domination: feasible beats infeasible, less violation beats more, and
/// between feasible points Pareto dominance decides.
pub fn constrained_dominates(fa: &[f64], va: f64, fb: &[f64], vb: f64) -> bool {
    match (va > 0.0, vb > 0.0) {
        (false, true) => true,
        (true, false) => false,
        (true, true) => va < vb,
        (false, false) => dominates(fa, fb),
    }
}

/// The fronts of points given by objectives and violations: each front is a list of indices.
pub fn sort_fronts<T: AsRef<[f64]>>(objectives: &[T], violations: &[f64]) -> Vec<Vec<usize>> {
    let objectives: Vec<&[f64]> = objectives.iter().map(|o| o.as_ref()).collect();
    let objectives = objectives.as_slice();
    let (feasible, mut infeasible): (Vec<usize>, Vec<usize>) =
        (0..objectives.len()).partition(|&i| violations[i] <= 0.0);
    let mut fronts = if feasible.is_empty() {
        Vec::new()
    } else if objectives[0].len() == 2 {
        sort_two_objectives(objectives, &feasible)
    } else {
        sort_general(objectives, &feasible)
    };
    infeasible.sort_by(|&a, &b| violations[a].total_cmp(&violations[b]).then(a.cmp(&b)));
    let mut i = 0;
    while i < infeasible.len() {
        let v = violations[infeasible[i]];
        let j = infeasible[i..]
            .iter()
            .position(|&k| violations[k].total_cmp(&v).is_ne())
            .map_or(infeasible.len(), |p| i + p);
        fronts.push(infeasible[i..j].to_vec());
        i = j;
    }
    fronts
}

/// Two objectives: visit points in lexicographic order; a point joins the first front whose
/// last member (the one with the least second objective) does not dominate it.
fn sort_two_objectives(f: &[&[f64]], members: &[usize]) -> Vec<Vec<usize>> {
    let mut order = members.to_vec();
    order.sort_by(|&a, &b| {
        f[a][0]
            .total_cmp(&f[b][0])
            .then(f[a][1].total_cmp(&f[b][1]))
            .then(a.cmp(&b))
    });
    let mut fronts: Vec<Vec<usize>> = Vec::new();
    for &p in &order {
        let dominated_by = |front: &Vec<usize>| {
            let last = f[*front.last().expect("fronts are never empty")];
            last[1] < f[p][1] || (last[1] == f[p][1] && last[0] < f[p][0])
        };
        // Domination by front k is monotone in k, so the first free front is found by bisection.
        let k = fronts.partition_point(dominated_by);
        if k == fronts.len() {
            fronts.push(vec![p]);
        } else {
            fronts[k].push(p);
        }
    }
    fronts
}

/// Any number of objectives: Deb's fast non-dominated sort.
fn sort_general(f: &[&[f64]], members: &[usize]) -> Vec<Vec<usize>> {
    let n = members.len();
    let mut dominated_count = vec![0usize; n];
    let mut dominates_list: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in 0..n {
        for j in i + 1..n {
            let (a, b) = (f[members[i]], f[members[j]]);
            if dominates(a, b) {
                dominates_list[i].push(j);
                dominated_count[j] += 1;
            } else if dominates(b, a) {
                dominates_list[j].push(i);
                dominated_count[i] += 1;
            }
        }
    }
    let mut fronts = Vec::new();
    let mut current: Vec<usize> = (0..n).filter(|&i| dominated_count[i] == 0).collect();
    while !current.is_empty() {
        let mut next = Vec::new();
        for &i in &current {
            for &j in &dominates_list[i] {
                dominated_count[j] -= 1;
                if dominated_count[j] == 0 {
                    next.push(j);
                }
            }
        }
        fronts.push(current.iter().map(|&i| members[i]).collect());
        next.sort_unstable();
        current = next;
    }
    fronts
}

/// Crowding distance of each member of one front (in the front's order).
///
/// Boundary points of each objective get infinity; a flat objective adds nothing; fronts of one
/// or two points are all boundary. Points with identical objectives share one place: the first
/// of them (in the given order) gets the distance computed without its copies, the copies get 0,
/// so duplicates neither crowd out their neighbours nor survive on borrowed distance.
pub fn crowding_distance(objectives: &[&[f64]]) -> Vec<f64> {
    let n = objectives.len();
    // Unique points, keeping the first occurrence.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| lexicographic(objectives[a], objectives[b]).then(a.cmp(&b)));
    let mut unique: Vec<usize> = Vec::with_capacity(n);
    for &i in &order {
        match unique.last() {
            Some(&u) if objectives[u] == objectives[i] => {}
            _ => unique.push(i),
        }
    }
    let mut distance = vec![0.0; n];
    if unique.len() <= 2 {
        for &u in &unique {
            distance[u] = f64::INFINITY;
        }
        return distance;
    }
    let m = objectives[0].len();
    let mut sorted = unique.clone();
    #[allow(clippy::needless_range_loop)] // k is the objective inside each point
    for k in 0..m {
        sorted.sort_by(|&a, &b| {
            objectives[a][k]
                .total_cmp(&objectives[b][k])
                .then(a.cmp(&b))
        });
        let (lo, hi) = (
            objectives[sorted[0]][k],
            objectives[sorted[sorted.len() - 1]][k],
        );
        distance[sorted[0]] = f64::INFINITY;
        distance[sorted[sorted.len() - 1]] = f64::INFINITY;
        let span = hi - lo;
        if span <= 0.0 || !span.is_finite() {
            continue;
        }
        for w in sorted.windows(3) {
            distance[w[1]] += (objectives[w[2]][k] - objectives[w[0]][k]) / span;
        }
    }
    distance
}

fn lexicographic(a: &[f64], b: &[f64]) -> Ordering {
    a.iter()
        .zip(b)
        .map(|(x, y)| x.total_cmp(y))
        .find(|o| o.is_ne())
        .unwrap_or(Ordering::Equal)
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // brute force reads clearest with indices
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Brute force: a point's rank is 1 + the largest rank of the points that dominate it.
    fn brute_force_ranks(f: &[Vec<f64>], v: &[f64]) -> Vec<usize> {
        let n = f.len();
        let mut rank = vec![usize::MAX; n];
        let mut assigned = 0;
        let mut level = 0;
        while assigned < n {
            let current: Vec<usize> = (0..n)
                .filter(|&i| rank[i] == usize::MAX)
                .filter(|&i| {
                    !(0..n).any(|j| {
                        j != i
                            && (rank[j] == usize::MAX)
                            && constrained_dominates(&f[j], v[j], &f[i], v[i])
                    })
                })
                .collect();
            for &i in &current {
                rank[i] = level;
            }
            assigned += current.len();
            level += 1;
        }
        rank
    }

    fn ranks_of(fronts: &[Vec<usize>], n: usize) -> Vec<usize> {
        let mut rank = vec![usize::MAX; n];
        for (k, front) in fronts.iter().enumerate() {
            for &i in front {
                rank[i] = k;
            }
        }
        rank
    }

    fn points(m: usize) -> impl Strategy<Value = (Vec<Vec<f64>>, Vec<f64>)> {
        // Few distinct values so that ties and duplicates are common.
        let value = (0..6i32).prop_map(|v| v as f64);
        prop::collection::vec((prop::collection::vec(value, m), 0..4i32), 1..40).prop_map(|rows| {
            let f = rows.iter().map(|(o, _)| o.clone()).collect();
            let v = rows.iter().map(|(_, c)| (*c - 2).max(0) as f64).collect();
            (f, v)
        })
    }

    proptest! {
        #[test]
        fn sort_matches_brute_force_two_objectives((f, v) in points(2)) {
            let fronts = sort_fronts(&f, &v);
            prop_assert_eq!(ranks_of(&fronts, f.len()), brute_force_ranks(&f, &v));
        }

        #[test]
        fn sort_matches_brute_force_three_objectives((f, v) in points(3)) {
            let fronts = sort_fronts(&f, &v);
            prop_assert_eq!(ranks_of(&fronts, f.len()), brute_force_ranks(&f, &v));
        }

        #[test]
        fn crowding_matches_brute_force((f, _) in points(2)) {
            let refs: Vec<&[f64]> = f.iter().map(|x| x.as_slice()).collect();
            let d = crowding_distance(&refs);
            // Brute force on the unique points: for each objective, the gap between the nearest
            // distinct-indexed neighbours in sorted order, boundaries infinite.
            let mut uniq: Vec<usize> = Vec::new();
            for i in 0..f.len() {
                if !uniq.iter().any(|&u| f[u] == f[i]) { uniq.push(i); }
            }
            for i in 0..f.len() {
                if !uniq.contains(&i) { prop_assert_eq!(d[i], 0.0); continue; }
                if f.len() <= 2 || uniq.len() <= 2 { prop_assert!(d[i].is_infinite()); continue; }
                let mut expected = 0.0;
                for k in 0..2 {
                    let mut s = uniq.clone();
                    s.sort_by(|&a, &b| f[a][k].total_cmp(&f[b][k]).then(a.cmp(&b)));
                    let pos = s.iter().position(|&x| x == i).unwrap();
                    let span = f[s[s.len()-1]][k] - f[s[0]][k];
                    if pos == 0 || pos == s.len() - 1 { expected = f64::INFINITY; }
                    else if span > 0.0 { expected += (f[s[pos+1]][k] - f[s[pos-1]][k]) / span; }
                }
                prop_assert!(d[i] == expected || (d[i] - expected).abs() < 1e-12, "{} vs {}", d[i], expected);
            }
        }
    }

    #[test]
    fn flat_objective_and_small_fronts() {
        let f = [
            vec![0.0, 1.0],
            vec![1.0, 1.0],
            vec![2.0, 1.0],
            vec![3.0, 1.0],
        ];
        let refs: Vec<&[f64]> = f.iter().map(|x| x.as_slice()).collect();
        let d = crowding_distance(&refs);
        assert!(d[0].is_infinite() && d[3].is_infinite());
        assert!((d[1] - 2.0 / 3.0).abs() < 1e-15 && (d[2] - 2.0 / 3.0).abs() < 1e-15);
        assert!(crowding_distance(&refs[..2])
            .iter()
            .all(|x| x.is_infinite()));
        assert!(crowding_distance(&refs[..1])
            .iter()
            .all(|x| x.is_infinite()));
    }
}

/// Keeps `keep` members of an over-full front by removing, one at a time, the member with the
/// least crowding distance and updating its neighbours' distances (pruning crowding distance).
/// Plain crowding truncation removes many neighbouring points at once and opens gaps; pruning
/// keeps the spread even. Exact copies go first. Ties fall to the given order (shuffled by the
/// caller). Returns the kept members (indices into `objectives`) with their final distances.
pub fn prune_by_crowding(objectives: &[&[f64]], keep: usize) -> Vec<(usize, f64)> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let n = objectives.len();
    if keep >= n {
        return (0..n).zip(crowding_distance(objectives)).collect();
    }
    // Unique points first; copies are the first to go, latest first.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| lexicographic(objectives[a], objectives[b]).then(a.cmp(&b)));
    let mut alive = vec![true; n];
    let mut copies: Vec<usize> = order
        .windows(2)
        .filter(|w| objectives[w[0]] == objectives[w[1]])
        .map(|w| w[1])
        .collect();
    copies.sort_unstable();
    let mut count = n;
    while count > keep {
        let Some(c) = copies.pop() else { break };
        alive[c] = false;
        count -= 1;
    }
    if count <= keep {
        let kept: Vec<usize> = (0..n).filter(|&i| alive[i]).collect();
        let refs: Vec<&[f64]> = kept.iter().map(|&i| objectives[i]).collect();
        return kept.into_iter().zip(crowding_distance(&refs)).collect();
    }
    let m = objectives[0].len();
    const NONE: usize = usize::MAX;
    let mut prev = vec![vec![NONE; n]; m];
    let mut next = vec![vec![NONE; n]; m];
    let mut span = vec![0.0; m];
    for k in 0..m {
        let mut sorted: Vec<usize> = (0..n).filter(|&i| alive[i]).collect();
        sorted.sort_by(|&a, &b| {
            objectives[a][k]
                .total_cmp(&objectives[b][k])
                .then(a.cmp(&b))
        });
        for w in sorted.windows(2) {
            next[k][w[0]] = w[1];
            prev[k][w[1]] = w[0];
        }
        span[k] = objectives[sorted[sorted.len() - 1]][k] - objectives[sorted[0]][k];
    }
    let distance = |i: usize, prev: &[Vec<usize>], next: &[Vec<usize>]| {
        let mut d = 0.0;
        for k in 0..m {
            let (p, q) = (prev[k][i], next[k][i]);
            if p == NONE || q == NONE {
                return f64::INFINITY;
            }
            if span[k] > 0.0 && span[k].is_finite() {
                d += (objectives[q][k] - objectives[p][k]) / span[k];
            }
        }
        d
    };
    let mut current = vec![0.0; n];
    let mut version = vec![0u32; n];
    let mut heap = BinaryHeap::new();
    #[derive(PartialEq)]
    struct Entry(f64, usize, u32);
    impl Eq for Entry {}
    impl PartialOrd for Entry {
        fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(o))
        }
    }
    impl Ord for Entry {
        fn cmp(&self, o: &Self) -> std::cmp::Ordering {
            self.0.total_cmp(&o.0).then(self.1.cmp(&o.1))
        }
    }
    for i in (0..n).filter(|&i| alive[i]) {
        current[i] = distance(i, &prev, &next);
        heap.push(Reverse(Entry(current[i], i, 0)));
    }
    while count > keep {
        let Reverse(Entry(_, i, v)) = heap.pop().expect("more alive than kept");
        if !alive[i] || v != version[i] {
            continue;
        }
        alive[i] = false;
        count -= 1;
        let mut touched = Vec::with_capacity(2 * m);
        for k in 0..m {
            let (p, q) = (prev[k][i], next[k][i]);
            if p != NONE {
                next[k][p] = q;
                touched.push(p);
            }
            if q != NONE {
                prev[k][q] = p;
                touched.push(q);
            }
        }
        for j in touched {
            let d = distance(j, &prev, &next);
            if d != current[j] {
                current[j] = d;
                version[j] += 1;
                heap.push(Reverse(Entry(d, j, version[j])));
            }
        }
    }
    (0..n)
        .filter(|&i| alive[i])
        .map(|i| (i, current[i]))
        .collect()
}

#[cfg(test)]
mod prune_tests {
    use super::*;

    #[test]
    fn pruning_keeps_ends_and_even_spread() {
        // 0, 1, 2, 2.1, 3, 4 on a line: pruning to 5 drops one of the close pair.
        let pts: Vec<Vec<f64>> = [0.0, 1.0, 2.0, 2.1, 3.0, 4.0]
            .iter()
            .map(|&x| vec![x, 4.0 - x])
            .collect();
        let refs: Vec<&[f64]> = pts.iter().map(|p| p.as_slice()).collect();
        let kept: Vec<usize> = prune_by_crowding(&refs, 5)
            .into_iter()
            .map(|(i, _)| i)
            .collect();
        assert!(kept.contains(&0) && kept.contains(&5));
        assert_eq!(kept.len(), 5);
        assert!(!(kept.contains(&2) && kept.contains(&3)));
        // Copies go first.
        let dup: Vec<Vec<f64>> = vec![
            vec![0.0, 1.0],
            vec![0.5, 0.5],
            vec![0.5, 0.5],
            vec![1.0, 0.0],
        ];
        let refs: Vec<&[f64]> = dup.iter().map(|p| p.as_slice()).collect();
        let kept: Vec<usize> = prune_by_crowding(&refs, 3)
            .into_iter()
            .map(|(i, _)| i)
            .collect();
        assert_eq!(kept, vec![0, 1, 3]);
    }
}
