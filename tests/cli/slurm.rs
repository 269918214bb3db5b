//! Scale-out on a real Slurm cluster: one node from Debian's packages, started by
//! tests/slurm/cluster.sh once for all these tests and stopped when the test binary exits
//! (however it exits: the script's watcher outlives it). A job array of sweep parts merges to
//! the one-process sweep, and `optimize` through `srun`, or as a whole batch job, gives the
//! in-process files, byte for byte. Where the cluster cannot start (no packages, not root),
//! each test prints why and passes without running.

use crate::evaluator::{assert_same_results, has_gnu_parallel};
use crate::scaleout::{assert_same_files, sweep, SWEEP};
use crate::support::{stickslip, BIN};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;
use stickslip_test_support::run::{Output, Run};

/// The cluster of this test binary: its folder (configuration, state, spool, logs).
struct Cluster {
    dir: PathBuf,
}

/// Started at the first test that asks for it; `Err` says why it could not start.
static CLUSTER: OnceLock<Result<Cluster, String>> = OnceLock::new();

/// Longer than the slowest Slurm run here takes on a loaded machine: past it, a hang.
const LIMIT: Duration = Duration::from_secs(300);

/// The cluster, or `None` after printing why the test is skipped.
fn cluster() -> Option<&'static Cluster> {
    match CLUSTER.get_or_init(start) {
        Ok(cluster) => Some(cluster),
        Err(why) => {
            eprintln!("the Slurm test cluster cannot start here, skipped: {why}");
            None
        }
    }
}

fn start() -> Result<Cluster, String> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/slurm/cluster.sh");
    // Kept past this process: the script's watcher stops the cluster and removes the folder
    // once the test binary has exited.
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?.keep();
    let out = Run::new("bash")
        .arg(&script)
        .args(["start".as_ref(), dir.as_os_str()])
        .arg(std::process::id().to_string())
        .timeout(Duration::from_secs(120))
        .output_allowing_timeout();
    if out.code() != Some(0) {
        let _ = std::fs::remove_dir_all(&dir);
        let err = out.stderr_text();
        return Err(err.lines().next().unwrap_or("no message").to_string());
    }
    Ok(Cluster { dir })
}

impl Cluster {
    /// `program` run against this cluster, in `dir`, with `stickslip` on the PATH.
    fn run(&self, program: &str, dir: &Path) -> Run {
        let bin = Path::new(BIN).parent().expect("the binary's folder");
        let path = format!(
            "{}:{}",
            bin.display(),
            std::env::var("PATH").unwrap_or_default()
        );
        Run::new(program)
            .dir(dir)
            .env("SLURM_CONF", self.dir.join("slurm.conf"))
            .env("PATH", path)
            .timeout(LIMIT)
    }
}

/// The repository's Slurm script `name` (examples/slurm/).
fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/slurm")
        .join(name)
}

fn ok(out: Output) -> Output {
    out.assert_success();
    out
}

/// Asserts that `sbatch --wait` exited 0, showing what its jobs wrote when it did not.
fn job_succeeded(sbatch: &Output, dir: &Path) {
    assert_eq!(
        sbatch.code(),
        Some(0),
        "{}{}",
        sbatch.stderr_text(),
        job_logs(dir)
    );
}

/// What each job array task or batch job wrote, for a failure's message.
fn job_logs(dir: &Path) -> String {
    let mut text = String::new();
    for folder in [dir.to_path_buf(), dir.join("parts")] {
        for entry in std::fs::read_dir(folder).into_iter().flatten().flatten() {
            let path = entry.path();
            if path.extension().is_some_and(|e| e == "out") {
                let log = std::fs::read_to_string(&path).unwrap_or_default();
                text.push_str(&format!("--- {}\n{log}", path.display()));
            }
        }
    }
    text
}

#[test]
fn a_job_array_of_sweep_parts_merges_to_the_one_process_sweep() {
    let Some(cluster) = cluster() else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    sweep(d, "whole", None);
    std::fs::create_dir(d.join("parts")).unwrap();
    let sbatch = cluster
        .run("sbatch", d)
        .args(["--array=1-3", "--wait"])
        .arg(example("sweep.sbatch"))
        .args(&SWEEP[1..])
        .output();
    job_succeeded(&sbatch, d);
    ok(stickslip()
        .dir(d)
        .args([
            "merge", "parts/p1", "parts/p2", "parts/p3", "--out", "merged",
        ])
        .output());
    assert_same_files(&d.join("whole"), &d.join("merged"));
}

/// `optimize` with `extra` in process into `dir/a`, and through `srun` into `dir/b`.
fn in_process_and_through_srun(cluster: &Cluster, dir: &Path, extra: &[&str]) {
    let small = ["optimize", "--population", "16", "--generations", "2"];
    let (a, b) = (dir.join("a"), dir.join("b"));
    ok(stickslip()
        .dir(dir)
        .args(small)
        .args(extra)
        .arg("--out")
        .arg(&a)
        .output());
    let srun = "srun --quiet -N1 -n1 stickslip evaluate";
    ok(cluster
        .run(BIN, dir)
        .args(small)
        .args(extra)
        .args(["--evaluator", srun, "--out"])
        .arg(&b)
        .output());
    assert_same_results(&a, &b);
}

#[test]
fn optimize_through_srun_gives_the_in_process_files() {
    let Some(cluster) = cluster() else { return };
    let dir = tempfile::tempdir().unwrap();
    in_process_and_through_srun(cluster, dir.path(), &[]);
}

/// An uncertainty of 4 samples: a generation of 16 designs is 80 lines.
const UNCERTAINTY: &str = "[uncertainty]\nfriction_coefficient = { uniform = [0.3, 0.7] }\n\
                           voltage_coefficient = { relative = 0.05 }\nsamples = 4\n";

#[test]
fn a_robust_study_through_srun_gives_the_in_process_files() {
    let Some(cluster) = cluster() else { return };
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("u.toml"), UNCERTAINTY).unwrap();
    in_process_and_through_srun(
        cluster,
        dir.path(),
        &["--robust", "--uncertainty", "u.toml"],
    );
}

#[test]
fn a_whole_robust_run_as_one_batch_job_gives_the_in_process_files() {
    let Some(cluster) = cluster() else { return };
    if !has_gnu_parallel() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("u.toml"), UNCERTAINTY).unwrap();
    let run = [
        "--uncertainty",
        "u.toml",
        "--population",
        "16",
        "--generations",
        "2",
    ];
    ok(stickslip()
        .dir(d)
        .args(["optimize", "--robust"])
        .args(run)
        .args(["--out", "a"])
        .output());
    let sbatch = cluster
        .run("sbatch", d)
        .args(["--nodes=1", "--wait"])
        .arg(example("robust.sbatch"))
        .args(run)
        .args(["--out", "b"])
        .output();
    job_succeeded(&sbatch, d);
    assert!(
        job_logs(d).contains("generation 2/2  front"),
        "{}",
        job_logs(d)
    );
    assert_same_results(&d.join("a"), &d.join("b"));
}
