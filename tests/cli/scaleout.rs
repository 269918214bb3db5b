//! Scale-out: `sweep --shard I/N` parts joined by `stickslip merge` give the unsharded run's
//! files byte for byte, in process and through GNU parallel; bad sets of parts are refused.

use crate::support::{stickslip, BIN};
use std::path::Path;
use std::process::Command;
use stickslip::sweep::{chains, part_chains, part_positions, Axis, Shard, CHAIN};
use stickslip_test_support::run::{Output, Run};

const FILES: [&str; 4] = [
    "sweep.csv",
    "velocity.svg",
    "power.svg",
    "min_normal_force.svg",
];
/// A small two-axis sweep (5 × 3 points) with separated designs in it.
pub(crate) const SWEEP: [&str; 6] = [
    "sweep",
    "frequency-amplitude",
    "--steps",
    "5",
    "--amplitudes",
    "40,100,160",
];

fn ok(out: Output) -> Output {
    out.assert_success();
    out
}

pub(crate) fn sweep(dir: &Path, out: &str, shard: Option<&str>) {
    let mut args: Vec<&str> = SWEEP.to_vec();
    args.extend(["--out", out]);
    if let Some(s) = shard {
        args.extend(["--shard", s]);
    }
    ok(stickslip().dir(dir).args(&args).output());
}

pub(crate) fn assert_same_files(a: &Path, b: &Path) {
    for f in FILES {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(
            x == y,
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

#[test]
fn parts_hold_whole_chains_that_cover_the_grid_once_and_shards_parse_only_i_of_n() {
    let shapes: [(usize, usize, usize); 5] =
        [(7, 1, 1), (7, 1, 3), (20, 2, 4), (3, 1, 5), (61, 8, 7)];
    for (steps, lines, count) in shapes {
        let mut axes = vec![Axis::linear("frequency", 5e3, 20e3, steps).unwrap()];
        if lines > 1 {
            let amplitudes = (1..=lines).map(|i| 20.0 * i as f64).collect();
            axes.insert(0, Axis::list("amplitude", amplitudes).unwrap());
        }
        let total = steps * lines;
        for chain in [1, CHAIN] {
            let all = chains(&axes, chain);
            // In grid order, consecutive, at most `chain` long, never across a line.
            assert_eq!(
                all.iter().cloned().flatten().collect::<Vec<_>>(),
                (0..total).collect::<Vec<_>>()
            );
            for r in &all {
                assert!(
                    r.len() <= chain && r.start / steps == (r.end - 1) / steps,
                    "{r:?}"
                );
            }
            assert_eq!(all.len(), lines * steps.div_ceil(chain));
            let mut seen = vec![0; total];
            for index in 1..=count {
                let shard = Some(Shard { index, count });
                let held = part_chains(&axes, chain, shard);
                assert!(held.iter().all(|r| all.contains(r)));
                part_positions(&axes, chain, shard)
                    .into_iter()
                    .for_each(|k| seen[k] += 1);
            }
            assert!(seen.iter().all(|&n| n == 1), "{steps}x{lines}/{count}");
        }
    }
    assert_eq!(Shard::parse("2/4"), Ok(Shard { index: 2, count: 4 }));
    for bad in ["0/2", "3/2", "2", "a/b", "1/0", "1/100001"] {
        assert!(
            Shard::parse(bad)
                .unwrap_err()
                .to_string()
                .contains("1 <= I <= N"),
            "{bad}"
        );
    }
}

#[test]
fn parts_that_split_the_chains_unevenly_merge_to_the_unsharded_run_warm_or_cold() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Two lines of 10 points: chains of 8 and 2 on each, 4 chains over 4 parts.
    let base = [
        "sweep",
        "frequency-amplitude",
        "--steps",
        "10",
        "--amplitudes",
        "40,160",
    ];
    let sweep = |out: &str, extra: &[&str]| {
        let mut args = base.to_vec();
        args.extend(["--out", out]);
        args.extend(extra);
        ok(stickslip().dir(d).args(&args).output());
    };
    for (tag, cold) in [("w", &[][..]), ("c", &["--cold"][..])] {
        sweep(&format!("{tag}whole"), cold);
        let mut merge = vec!["merge".to_string()];
        for i in 1..=4 {
            let (out, shard) = (format!("{tag}{i}"), format!("{i}/4"));
            sweep(&out, &[cold, &["--shard", &shard][..]].concat());
            merge.push(out);
        }
        let rows = |i: usize| {
            std::fs::read_to_string(d.join(format!("{tag}{i}/sweep.csv")))
                .unwrap()
                .lines()
                .count()
                - 1
        };
        let expected = if cold.is_empty() {
            [8, 2, 8, 2]
        } else {
            [5, 5, 5, 5]
        };
        assert_eq!([rows(1), rows(2), rows(3), rows(4)], expected, "{tag}");
        merge.extend(["--out".into(), format!("{tag}merged")]);
        ok(stickslip()
            .dir(d)
            .args(merge.iter().map(String::as_str).collect::<Vec<_>>())
            .output());
        assert_same_files(
            &d.join(format!("{tag}whole")),
            &d.join(format!("{tag}merged")),
        );
    }
    // A warm part and a cold part are parts of different sweeps.
    let out = stickslip()
        .dir(d)
        .args(["merge", "w1", "c2", "w3", "w4", "--out", "mixed"])
        .output();
    out.assert_exit(2);
    out.assert_stderr_contains("c2 is a part of another sweep");
    assert!(!d.join("mixed").exists());
}

#[test]
fn merged_parts_are_the_unsharded_run_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    sweep(d, "whole", None);
    for i in 1..=3 {
        sweep(d, &format!("p{i}"), Some(&format!("{i}/3")));
    }
    // A part holds only its rows: 15 points in 3 parts of 5.
    let part = std::fs::read_to_string(d.join("p2/sweep.csv")).unwrap();
    assert_eq!(part.lines().count(), 1 + 5);
    assert!(!d.join("p2/velocity.svg").exists());
    // Parts in any order.
    let out = ok(stickslip()
        .dir(d)
        .args(["merge", "p3", "p1", "p2", "--out", "merged"])
        .output());
    assert!(out.stdout_text().starts_with("15 designs"));
    assert_same_files(&d.join("whole"), &d.join("merged"));
}

#[test]
fn gnu_parallel_runs_the_parts_and_the_merge_is_identical() {
    let version = Command::new("parallel").arg("--version").output();
    if !version.is_ok_and(|v| String::from_utf8_lossy(&v.stdout).contains("GNU parallel")) {
        eprintln!("GNU parallel is not installed (.ci/run installs it): skipped");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    sweep(d, "whole", None);
    let mut args = vec!["-S", ":", "-j", "2", BIN];
    args.extend(SWEEP);
    args.extend(["--shard", "{}/2", "--out", "part{}", ":::", "1", "2"]);
    ok(Run::new("parallel").dir(d).args(&args).output());
    ok(stickslip()
        .dir(d)
        .args(["merge", "part1", "part2", "--out", "merged"])
        .output());
    assert_same_files(&d.join("whole"), &d.join("merged"));
}

#[test]
fn missing_doubled_foreign_or_damaged_parts_are_refused_writing_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    sweep(d, "p1", Some("1/2"));
    sweep(d, "p2", Some("2/2"));
    ok(stickslip()
        .dir(d)
        .args([
            "sweep", "phase", "--steps", "4", "--shard", "2/2", "--out", "other",
        ])
        .output());
    ok(stickslip()
        .dir(d)
        .args(["sweep", "phase", "--steps", "4", "--out", "whole"])
        .output());
    std::fs::create_dir(d.join("damaged")).unwrap();
    for name in ["shard.json", "provenance.json"] {
        std::fs::copy(d.join("p2").join(name), d.join("damaged").join(name)).unwrap();
    }
    let csv = std::fs::read_to_string(d.join("p2/sweep.csv")).unwrap();
    std::fs::write(d.join("damaged/sweep.csv"), csv.replacen("e3,", "x,", 1)).unwrap();
    // A part that does not say where its base design came from, which the plots name.
    std::fs::create_dir(d.join("nameless")).unwrap();
    for name in ["sweep.csv", "provenance.json"] {
        std::fs::copy(d.join("p2").join(name), d.join("nameless").join(name)).unwrap();
    }
    let shard = std::fs::read_to_string(d.join("p2/shard.json")).unwrap();
    let kept: Vec<&str> = shard.lines().filter(|l| !l.contains("\"base\"")).collect();
    std::fs::write(d.join("nameless/shard.json"), kept.join("\n")).unwrap();
    for (parts, says) in [
        (vec!["p1"], "parts missing: 2/2"),
        (vec!["p1", "p2", "p1"], "part 1/2 is given twice: p1 and p1"),
        (
            vec!["p1", "other"],
            "other is a part of another sweep than p1",
        ),
        (vec!["whole"], "whole/shard.json: cannot read"),
        (
            vec!["p1", "damaged"],
            "damaged/sweep.csv:2: column `frequency`: `5x` is not a number",
        ),
        (
            vec!["p1", "nameless"],
            "nameless/shard.json: `base` must be a string",
        ),
    ] {
        let mut args = vec!["merge"];
        args.extend(&parts);
        args.extend(["--out", "merged"]);
        let out = stickslip().dir(d).args(&args).output();
        let err = out.stderr_text();
        assert_eq!(out.status.code(), Some(2), "{parts:?}: {err}");
        assert!(err.contains(says), "{parts:?}: {err}");
        assert!(!d.join("merged").exists(), "{parts:?}");
    }
}

#[test]
fn a_robust_sweep_merges_identically_and_a_part_under_other_uncertainty_is_foreign() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let u = "[uncertainty]\nfriction_coefficient = { uniform = [0.3, 0.7] }\nsamples = 4\n";
    std::fs::write(d.join("u.toml"), u).unwrap();
    std::fs::write(d.join("v.toml"), u.replace("samples = 4", "samples = 5")).unwrap();
    let part = |out: &str, shard: Option<&str>, file: &str| {
        let mut args = vec![
            "sweep",
            "phase",
            "--steps",
            "12",
            "--uncertainty",
            file,
            "--out",
            out,
        ];
        if let Some(s) = shard {
            args.extend(["--shard", s]);
        }
        ok(stickslip().dir(d).args(&args).output());
    };
    part("whole", None, "u.toml");
    part("p1", Some("1/2"), "u.toml");
    part("p2", Some("2/2"), "u.toml");
    part("q2", Some("2/2"), "v.toml");
    ok(stickslip()
        .dir(d)
        .args(["merge", "p1", "p2", "--out", "merged"])
        .output());
    assert_same_files(&d.join("whole"), &d.join("merged"));
    let out = stickslip()
        .dir(d)
        .args(["merge", "p1", "q2", "--out", "other"])
        .output();
    out.assert_exit(2);
    out.assert_stderr_contains("q2 is a part of another sweep");
}
