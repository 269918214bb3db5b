//! Reliability reproducers: files. Links planted at the names an atomic write uses are replaced,
//! never written through; an output folder is held by one run at a time; and no input file or
//! stream is read without bound.

use super::support::{self, lock_holder, names_in, stickslip, Gate, LOCK_FILE};
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;
use stickslip_test_support::run::Running;

/// Generous: a hang check, not a speed test.
const HANG: Duration = Duration::from_secs(300);

/// The files of `optimize --out`.
const OPTIMIZE_FILES: [&str; 6] = [
    "checkpoint.json",
    "front.csv",
    "history.csv",
    "provenance.json",
    "selected.toml",
    "summary.json",
];

/// Runs `args` (writing `files` into `dir/out`) with a link to `victim` planted at each file's
/// name and at the name its temporary had before (`.NAME.tmp<PID>`, placed before the run starts
/// under the pid it will have): the run succeeds, the victim is untouched, each file is a
/// regular file of its own, and nothing but the planted links is left beside them.
fn assert_links_replaced(args: &[&str], files: &[&str], locked: bool) {
    let dir = tempfile::tempdir().unwrap();
    let (out, victim) = (dir.path().join("out"), dir.path().join("victim"));
    std::fs::create_dir(&out).unwrap();
    std::fs::write(&victim, "precious\n").unwrap();
    for f in files {
        std::os::unix::fs::symlink(&victim, out.join(f)).unwrap();
    }
    let gate = Gate::new(dir.path());
    let child = gate.start(stickslip().dir(dir.path()).args(args).timeout(HANG));
    let mut planted: Vec<String> = files
        .iter()
        .map(|f| format!(".{f}.tmp{}", child.id()))
        .collect();
    for p in &planted {
        std::os::unix::fs::symlink(&victim, out.join(p)).unwrap();
    }
    gate.open();
    let run = child.finish();
    assert_eq!(run.code(), Some(0), "{args:?}: {}", run.stderr_text());
    let kept = std::fs::read_to_string(&victim).unwrap();
    assert!(
        kept == "precious\n",
        "{args:?} wrote through a link: the victim holds {:.80}",
        kept
    );
    for f in files {
        let m = std::fs::symlink_metadata(out.join(f)).unwrap();
        assert!(
            m.is_file() && m.len() > 0,
            "{args:?}: {f} is not the new file"
        );
    }
    let mut expected: Vec<String> = files.iter().map(|f| f.to_string()).collect();
    expected.append(&mut planted);
    if locked {
        expected.push(LOCK_FILE.to_string());
    }
    expected.sort();
    assert_eq!(names_in(&out), expected, "{args:?}: a temporary was left");
}

#[test]
fn optimize_replaces_links_at_its_file_and_temporary_names() {
    let args = ["optimize", "--population", "8", "--generations", "1"];
    assert_links_replaced(
        &[&args[..], &["--out", "out"]].concat(),
        &OPTIMIZE_FILES,
        true,
    );
}

#[test]
fn sweep_replaces_links_at_its_file_and_temporary_names() {
    let files = [
        "min_normal_force.svg",
        "power.svg",
        "provenance.json",
        "sweep.csv",
        "velocity.svg",
    ];
    let args = ["sweep", "phase", "--steps", "3", "--out", "out"];
    assert_links_replaced(&args, &files, true);
}

#[test]
fn a_trace_replaces_links_at_its_name_and_temporary_name() {
    let args = [
        "simulate",
        "--trace",
        "out/t.csv",
        "--trace-duration",
        "1e-3",
    ];
    assert_links_replaced(&args, &["t.csv"], false);
}

/// A path the user names that leads to a device or a pipe is written, not replaced.
#[test]
fn a_trace_to_a_device_behind_a_link_is_written_directly() {
    let dir = tempfile::tempdir().unwrap();
    std::os::unix::fs::symlink("/dev/null", dir.path().join("null")).unwrap();
    let args = ["simulate", "--trace", "null", "--trace-duration", "1e-3"];
    let run = stickslip().dir(dir.path()).args(args).output();
    run.assert_exit(0);
    let link = std::fs::read_link(dir.path().join("null")).unwrap();
    assert_eq!(link, Path::new("/dev/null"), "the link was replaced");
    assert_eq!(names_in(dir.path()), ["null"]);
    let args = [
        "simulate",
        "--trace",
        "/dev/stdout",
        "--trace-duration",
        "1e-3",
    ];
    let run = stickslip().args(args).output();
    run.assert_exit(0);
    assert!(run.stdout_text().starts_with("t_s,x_m,u_m"));
}

/// A path that leads to the run's own stdout is written there even when stdout is a regular
/// file (`/proc/self/fd/1`, as `/dev/stdout` leads; a run that tried to replace it would fail
/// there rather than replace a file of the system's).
#[test]
fn a_trace_to_its_own_stdout_goes_there_when_stdout_is_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let file = std::fs::File::create(dir.path().join("out.txt")).unwrap();
    let args = [
        "simulate",
        "--trace",
        "/proc/self/fd/1",
        "--trace-duration",
        "1e-3",
    ];
    let run = stickslip()
        .dir(dir.path())
        .args(args)
        .stdin_from(Stdio::null())
        .stdout_to(Stdio::from(file))
        .output();
    run.assert_exit(0);
    let written = std::fs::read_to_string(dir.path().join("out.txt")).unwrap();
    assert!(written.starts_with("t_s,x_m,u_m"), "{written:.200}");
    assert!(
        written.contains("\nmean velocity"),
        "the figures follow the trace"
    );
}

/// `optimize --out out` whose evaluator waits at `gate`: it holds `out` until the gate opens.
fn held_run(dir: &Path, gate: &Gate, seed: &str) -> Running {
    let evaluator = gate.evaluator();
    let args = [
        "--population",
        "8",
        "--generations",
        "1",
        "--seed",
        seed,
        "--out",
        "out",
    ];
    let mut all = vec!["optimize", "--evaluator", &evaluator];
    all.extend(args);
    // Started at once: the run itself is the process that holds the folder.
    stickslip().args(&all).dir(dir).timeout(HANG).spawn()
}

/// Waits (generously) until the folder's lock names `pid`.
fn wait_until_held(out: &Path, pid: u32) {
    let held = support::wait_for(HANG, || lock_holder(out) == Some(pid));
    assert!(held, "the run never held {}", out.display());
}

#[test]
fn a_folder_another_run_holds_is_refused_naming_it_and_the_holder() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let part = stickslip()
        .dir(d)
        .args([
            "sweep", "phase", "--steps", "3", "--shard", "1/1", "--out", "part",
        ])
        .output();
    part.assert_exit(0);
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/fit-example.csv");
    let gate = Gate::new(d);
    let first = held_run(d, &gate, "1");
    wait_until_held(&d.join("out"), first.id());
    let refused: [&[&str]; 5] = [
        &[
            "optimize",
            "--population",
            "8",
            "--generations",
            "1",
            "--seed",
            "2",
        ],
        &["optimize", "--resume"],
        &["sweep", "phase", "--steps", "3"],
        &["fit", "--data", data, "--free", "friction_coefficient"],
        &["merge", "part"],
    ];
    for args in refused {
        let second = stickslip()
            .dir(d)
            .args([args, &["--out", "out"]].concat())
            .output();
        let err = second.stderr_text();
        assert_eq!(second.code(), Some(2), "{args:?}: {err}");
        let named = format!("--out out: another stickslip run (pid {})", first.id());
        assert!(err.contains(&named), "{args:?}: {err}");
    }
    gate.open();
    let first = first.finish();
    first.assert_exit(0);
    let mut expected = OPTIMIZE_FILES.map(String::from).to_vec();
    expected.push(LOCK_FILE.into());
    expected.sort();
    assert_eq!(
        names_in(&d.join("out")),
        expected,
        "only the first run's files"
    );
    let provenance = std::fs::read_to_string(d.join("out/provenance.json")).unwrap();
    let record: serde_json::Value = serde_json::from_str(&provenance).unwrap();
    assert_eq!(record["seed"], 1, "the first run's record");
}

#[test]
fn a_folder_whose_holder_was_killed_is_free() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let gate = Gate::new(d);
    let mut first = held_run(d, &gate, "1");
    wait_until_held(&d.join("out"), first.id());
    first.kill().unwrap();
    // Its evaluator still waits at the gate: a lock it had inherited would still hold.
    let args = [
        "optimize",
        "--population",
        "8",
        "--generations",
        "1",
        "--out",
        "out",
    ];
    let next = stickslip().dir(d).args(args).output();
    next.assert_exit(0);
    // The killed run could not end its evaluator: the open gate lets it read its closed input
    // and exit.
    gate.open();
}

#[test]
fn a_link_at_the_lock_file_is_refused_not_followed() {
    let dir = tempfile::tempdir().unwrap();
    let (out, victim) = (dir.path().join("out"), dir.path().join("victim"));
    std::fs::create_dir(&out).unwrap();
    std::fs::write(&victim, "precious\n").unwrap();
    std::os::unix::fs::symlink(&victim, out.join(LOCK_FILE)).unwrap();
    let args = ["sweep", "phase", "--steps", "3", "--out", "out"];
    let run = stickslip().dir(dir.path()).args(args).output();
    run.assert_exit(2);
    assert!(
        run.stderr_text().contains("symbolic link"),
        "{}",
        run.stderr_text()
    );
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious\n");
    assert_eq!(names_in(&out), [LOCK_FILE]);
}

/// Runs `args` in `dir` with `stdin`, capped at 1 GiB: refused (exit 2) naming `name` and the
/// limit, rather than reading on.
fn assert_read_refused(dir: &Path, args: &[&str], stdin: Stdio, name: &str) {
    let run = support::run_with_memory_limit(dir, 1024, args, stdin);
    run.assert_no_panic();
    let err = run.stderr_text();
    assert_eq!(run.code(), Some(2), "{args:?}: {err}");
    assert!(
        err.contains(name) && err.contains("64 MiB"),
        "{args:?}: {err}"
    );
}

#[test]
fn inputs_past_the_read_limit_are_refused_naming_the_file_and_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let zero = "/dev/zero";
    let stream = || Stdio::from(std::fs::File::open(zero).unwrap());
    for args in [
        vec!["simulate", "--preset", zero],
        vec!["simulate", "--uncertainty", zero],
        vec!["fit", "--data", zero, "--free", "friction_coefficient"],
    ] {
        assert_read_refused(d, &args, Stdio::null(), zero);
    }
    assert_read_refused(d, &["simulate", "--preset", "-"], stream(), "<stdin>");
    let args = ["fit", "--data", "-", "--free", "friction_coefficient"];
    assert_read_refused(d, &args, stream(), "<stdin>");
    // The files a run reads from folders: a checkpoint, a part of a sweep.
    std::fs::create_dir_all(d.join("run")).unwrap();
    std::os::unix::fs::symlink(zero, d.join("run/checkpoint.json")).unwrap();
    let args = ["optimize", "--resume", "--out", "run"];
    assert_read_refused(d, &args, Stdio::null(), "run/checkpoint.json");
    std::fs::create_dir_all(d.join("part")).unwrap();
    std::os::unix::fs::symlink(zero, d.join("part/shard.json")).unwrap();
    let args = ["merge", "part", "--out", "merged"];
    assert_read_refused(d, &args, Stdio::null(), "part/shard.json");
}

/// A regular file over the limit is refused from its size, before it is read.
#[test]
fn a_preset_file_over_the_limit_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let big = std::fs::File::create(dir.path().join("big.toml")).unwrap();
    big.set_len(stickslip::files::READ_LIMIT + 1).unwrap();
    let args = ["simulate", "--preset", "big.toml"];
    assert_read_refused(dir.path(), &args, Stdio::null(), "big.toml");
}
