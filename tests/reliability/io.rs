//! Reliability reproducers: io. Closed pipes and full disks, evaluate's input lines, files that
//! are written whole or not at all, and messages that name what and where in a few words.

mod fuzz;

use super::support::{self, names_in, stickslip};
use std::path::Path;
use stickslip_test_support::run::Output;

/// The commands that print results, each fast, with its files (if any) going to `out` and
/// evaluate reading `in.jsonl`.
fn printing_commands() -> Vec<Vec<&'static str>> {
    vec![
        vec!["simulate"],
        vec!["simulate", "--json"],
        vec!["preset", "table4"],
        vec!["plan", "--velocity", "0.05mm/s", "--json"],
        vec!["sweep", "phase", "--steps", "3", "--out", "out"],
        vec!["evaluate"],
        [
            "optimize",
            "--problem",
            "zdt1",
            "--population",
            "8",
            "--generations",
            "2",
            "--out",
            "out",
        ]
        .to_vec(),
    ]
}

/// Runs each printing command with `stdout` from `sink`, in a fresh folder.
fn run_each(sink: fn() -> std::process::Stdio) -> Vec<(String, Output)> {
    printing_commands()
        .into_iter()
        .map(|args| {
            let dir = tempfile::tempdir().unwrap();
            let input = dir.path().join("in.jsonl");
            std::fs::write(&input, "{\"frequency\": 7000}\n{\"phase\": 1}\n").unwrap();
            let stdin = std::fs::File::open(&input).unwrap().into();
            let out = stickslip()
                .dir(dir.path())
                .args(&args)
                .stdin_from(stdin)
                .stdout_to(sink())
                .output();
            out.assert_no_panic();
            (args.join(" "), out)
        })
        .collect()
}

#[test]
fn a_closed_pipe_ends_quietly_with_exit_0() {
    for (args, out) in run_each(support::closed_pipe) {
        assert_eq!(out.code(), Some(0), "{args}: {}", out.stderr_text());
        let err = out.stderr_text();
        // Progress notes may go to stderr; no error or panic may.
        assert!(
            !err.contains("error") && !err.contains("panicked"),
            "{args}: a closed pipe is not an error: {err}"
        );
    }
}

#[test]
fn a_full_disk_on_stdout_is_exit_1_naming_stdout() {
    for (args, out) in run_each(support::full_disk) {
        let err = out.stderr_text();
        assert_eq!(out.code(), Some(1), "{args}: {err}");
        assert!(
            err.contains("stdout") && err.contains("No space left"),
            "{args}: {err}"
        );
    }
}

fn json_lines(out: &Output) -> Vec<serde_json::Value> {
    out.stdout_text()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON ({e}): {l}")))
        .collect()
}

#[test]
fn evaluate_a_line_that_is_not_utf8_is_an_error_for_that_line_only() {
    let input = b"{\"frequency\": 7000}\n{\"frequency\": \xff\xfe}\n\n{\"frequency\": 8000}\n";
    let out = stickslip().args(["evaluate"]).stdin(input).output();
    out.assert_exit(1);
    let lines = json_lines(&out);
    assert_eq!(lines.len(), 3, "{}", out.stdout_text());
    assert!(lines[0]["mean_velocity"].is_number(), "{}", lines[0]);
    assert_eq!(lines[1]["line"], 2);
    let error = lines[1]["error"].as_str().unwrap();
    assert!(
        error.starts_with("line 2:") && error.contains("UTF-8"),
        "{error}"
    );
    assert_eq!(lines[2]["line"], 4);
    assert!(lines[2]["mean_velocity"].is_number(), "{}", lines[2]);
    assert!(
        out.stderr_text().contains("1 of 3 lines failed"),
        "{}",
        out.stderr_text()
    );
}

#[test]
fn evaluate_refuses_a_repeated_key_naming_it() {
    let input = b"{\"frequency\": 7000, \"phase\": 1, \"frequency\": 8000}\n";
    let out = stickslip().args(["evaluate"]).stdin(input).output();
    out.assert_exit(1);
    let lines = json_lines(&out);
    let error = lines[0]["error"].as_str().unwrap();
    assert!(error.contains("duplicate key `frequency`"), "{error}");
    assert!(lines[0].get("mean_velocity").is_none(), "{}", lines[0]);
}

#[test]
fn evaluate_skips_a_line_too_long_to_hold_and_goes_on() {
    let mut input = format!("{{\"frequency\": 7{}}}\n", "0".repeat(3 << 20)).into_bytes();
    input.extend_from_slice(b"{\"frequency\": 8000}\n");
    let out = stickslip().args(["evaluate"]).stdin(&input).output();
    out.assert_exit(1);
    let lines = json_lines(&out);
    assert_eq!(lines.len(), 2, "{}", out.stdout_text());
    assert!(lines[0]["error"].as_str().unwrap().contains("longer than"));
    assert_eq!(lines[1]["line"], 2);
    assert!(lines[1]["mean_velocity"].is_number());
}

/// Results stream: with stdin still open, the answer to each line arrives. Were output held to
/// the end of the input, no answer would come; the generous wait only keeps such a regression
/// from hanging the suite (it measures nothing).
#[test]
fn evaluate_answers_each_line_before_the_input_ends() {
    use std::io::{BufRead, BufReader, Write};
    // Driven by hand: each line is written only once the answer to the one before has come.
    let mut child = stickslip()
        .arg("evaluate")
        .command()
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut input = child.stdin.take().unwrap();
    let output = BufReader::new(child.stdout.take().unwrap());
    let (answers, answer) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in output.lines() {
            let _ = answers.send(line.unwrap());
        }
    });
    for frequency in [7000, 8000] {
        writeln!(input, "{{\"frequency\": {frequency}}}").unwrap();
        input.flush().unwrap();
        let line = answer
            .recv_timeout(std::time::Duration::from_secs(300))
            .expect("an answer while stdin is still open: results must stream");
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        assert_eq!(v["frequency"], frequency, "{line}");
    }
    drop(input);
    assert!(child.wait().unwrap().success());
}

#[test]
fn a_trace_streams_to_its_file_and_leaves_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "simulate",
        "--trace",
        "t.csv",
        "--trace-duration",
        "2e-3",
        "--trace-rate",
        "1e6",
    ];
    let out = stickslip().dir(dir.path()).args(args).output();
    out.assert_exit(0);
    assert_eq!(names_in(dir.path()), ["t.csv"]);
    let csv = std::fs::read_to_string(dir.path().join("t.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("t_s,x_m,u_m"), "{}", lines[0]);
    assert_eq!(lines.len(), 1 + 2001, "header and 2001 samples");
    assert!(lines[2001].starts_with("2e-3,") || lines[2001].starts_with("1.999"));
}

#[test]
fn a_trace_that_fills_the_disk_leaves_no_file_and_names_its_path() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["simulate", "--trace", "t.csv", "--trace-duration", "3e-3"];
    let out = support::run_with_file_limit(dir.path(), 16, &args);
    out.assert_no_panic();
    out.assert_exit(1);
    assert!(
        out.stderr_text().contains("cannot write t.csv"),
        "{}",
        out.stderr_text()
    );
    assert_eq!(
        names_in(dir.path()),
        Vec::<String>::new(),
        "no temporary left"
    );
}

#[test]
fn a_trace_into_a_missing_folder_names_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["simulate", "--trace", "no/such/t.csv"];
    let out = stickslip().dir(dir.path()).args(args).output();
    out.assert_exit(1);
    assert!(
        out.stderr_text().contains("no/such/t.csv"),
        "{}",
        out.stderr_text()
    );
    assert_eq!(names_in(dir.path()), Vec::<String>::new());
}

/// The files of an output folder and their bytes, but for its lock file, which names the last
/// run that held the folder, whatever that run wrote.
fn read_all(dir: &Path) -> Vec<(String, Vec<u8>)> {
    names_in(dir)
        .into_iter()
        .filter(|n| n != support::LOCK_FILE)
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).unwrap();
            (n, bytes)
        })
        .collect()
}

#[test]
fn a_failed_sweep_leaves_the_previous_set_untouched() {
    let dir = tempfile::tempdir().unwrap();
    fn sweep(from: &str) -> Vec<&str> {
        let args = [
            "sweep", "phase", "--steps", "3", "--from", from, "--to", "3",
        ];
        [&args[..], &["--out", "out"]].concat()
    }
    let first = stickslip().dir(dir.path()).args(sweep("0")).output();
    first.assert_exit(0);
    let before = read_all(&dir.path().join("out"));
    assert_eq!(
        before.len(),
        5,
        "sweep.csv, 3 plots, provenance.json: {before:?}"
    );
    // sweep.csv (< 1 KiB) fits under the limit, the plots (~20 KiB) do not.
    let out = support::run_with_file_limit(dir.path(), 4, &sweep("1"));
    out.assert_no_panic();
    out.assert_exit(1);
    assert!(
        out.stderr_text().contains("cannot write out/"),
        "{}",
        out.stderr_text()
    );
    assert_eq!(
        read_all(&dir.path().join("out")),
        before,
        "old set kept whole"
    );
}

#[test]
fn a_failed_sweep_into_a_new_folder_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["sweep", "phase", "--steps", "3", "--out", "new"];
    let out = support::run_with_file_limit(dir.path(), 4, &args);
    out.assert_exit(1);
    assert_eq!(names_in(dir.path()), Vec::<String>::new());
}

#[test]
fn an_atomic_write_that_fails_names_its_path_and_leaves_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    // A rename over a non-empty folder fails after the temporary was written.
    let target = dir.path().join("busy");
    std::fs::create_dir(&target).unwrap();
    std::fs::write(target.join("inside"), "x").unwrap();
    let e = stickslip::files::write_atomic(&target, b"data").unwrap_err();
    assert!(e.to_string().contains(&target.display().to_string()), "{e}");
    assert_eq!(names_in(dir.path()), ["busy"]);
    let missing = dir.path().join("no").join("file.toml");
    let e = stickslip::files::write_atomic(&missing, b"data").unwrap_err();
    assert!(e.to_string().contains("no/file.toml"), "{e}");
}

/// Runs a command that must be refused as bad input in an empty folder: exit 2, a short
/// message, nothing written. Returns the message.
fn refused(dir: &Path, args: &[&str], stdin: Option<&[u8]>) -> String {
    let mut run = stickslip().dir(dir).args(args);
    if let Some(bytes) = stdin {
        run = run.stdin(bytes);
    }
    let out = run.output();
    out.assert_no_panic();
    let err = out.stderr_text();
    assert_eq!(out.code(), Some(2), "{args:?}: {err}");
    // The list of known keys is the longest part; the echoed text itself is cut.
    assert!(err.len() < 800, "{args:?}: message of {} bytes", err.len());
    let left: Vec<String> = names_in(dir)
        .into_iter()
        .filter(|n| n != "p.toml")
        .collect();
    assert!(left.is_empty(), "{args:?} wrote {left:?}");
    err
}

fn refused_preset(text: &[u8]) -> String {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("p.toml"), text).unwrap();
    let args = ["simulate", "--preset", "p.toml", "--trace", "t.csv"];
    refused(dir.path(), &args, None)
}

#[test]
fn huge_keys_sections_and_values_are_cut_in_messages() {
    let long = "k".repeat(10_000);
    let cut = format!("{}…", "k".repeat(80));
    let section = format!("[{}]\nx = 1\n", "s".repeat(4 << 20));
    assert!(refused_preset(section.as_bytes()).contains(&format!("`{}…`", "s".repeat(80))));
    let key = format!("[robot]\n{long} = 1\n");
    assert!(refused_preset(key.as_bytes()).contains(&cut));
    let dir = tempfile::tempdir().unwrap();
    for set in [format!("{long}=1"), format!("phase={long}"), long.clone()] {
        let err = refused(dir.path(), &["simulate", "--set", &set], None);
        assert!(err.contains(&cut), "{err}");
    }
    let err = refused(dir.path(), &["sweep", "key", "--key", &long], None);
    assert!(err.contains(&cut), "{err}");
    let line = format!("{{\"{long}\": 1}}\n{{\"phase\": \"{long}\"}}\n");
    let out = stickslip()
        .args(["evaluate"])
        .stdin(line.as_bytes())
        .output();
    for l in out.stdout_text().lines() {
        assert!(
            l.len() < 600 && l.contains("kkk…"),
            "{} bytes: {l:.200}",
            l.len()
        );
    }
}

#[test]
fn the_settle_bounds_error_names_file_and_line() {
    let text = b"[simulation]\nmin_settle_periods = 50\nmax_settle_periods = 10\n";
    let err = refused_preset(text);
    assert!(err.contains("p.toml:3:"), "{err}");
    assert!(err.contains("min_settle_periods") && err.contains("max_settle_periods"));
}

#[test]
fn a_known_key_at_top_level_is_named_with_its_section() {
    let err = refused_preset(b"description = \"x\"\ngravity = 9.81\n");
    assert!(err.contains("p.toml:2:"), "{err}");
    assert!(
        err.contains("`gravity`") && err.contains("[robot]"),
        "{err}"
    );
    assert!(!err.contains("unknown section"), "{err}");
    let err = refused_preset(b"frequency = 7000\n");
    assert!(err.contains("[drive]"), "{err}");
}

#[test]
fn huge_numbers_print_short_also_in_ranges() {
    let err = refused_preset(b"[robot]\nmain_mass = 1e308\n");
    assert!(
        err.contains("1e308") && err.contains("[0.01, 0.2] kg"),
        "{err}"
    );
    let err = refused_preset(b"[robot]\nstiffness = -1.5e300\n");
    assert!(err.contains("-1.5e300") && err.contains("1e11"), "{err}");
    assert!(!err.contains("0000000000"), "{err}");
}

#[test]
fn a_non_finite_value_reads_as_a_sentence() {
    let err = refused_preset(b"[drive]\namplitude = nan\n");
    assert!(
        err.contains("`amplitude` must be a finite number, allowed [0, 200] V"),
        "{err}"
    );
}

#[test]
fn sweep_refuses_non_finite_ranges_by_name() {
    let dir = tempfile::tempdir().unwrap();
    for (option, value) in [
        ("--from", "-inf"),
        ("--from", "nan"),
        ("--to", "inf"),
        ("--amplitudes", "20,-inf"),
    ] {
        let args = ["sweep", "frequency-amplitude", option, value, "--out", "o"];
        let err = refused(dir.path(), &args, None);
        let shown = value.rsplit(',').next().unwrap();
        // --from and --to are read with the key's units, where `inf` is not a number.
        let named = err
            .to_lowercase()
            .contains(&format!("{option} {shown}: `").to_lowercase())
            || err.contains(&format!("{option}: `frequency`: `{shown}` is not a number"));
        assert!(
            named && (err.contains("must be a finite number") || err.contains("is not a number")),
            "{args:?}: {err}"
        );
    }
    let args = [
        "sweep", "key", "--key", "phase", "--from", "nan", "--to", "1",
    ];
    let err = refused(dir.path(), &args, None);
    assert!(
        err.contains("--from: `phase`: `nan` is not a number") && !err.contains("needs --from"),
        "{err}"
    );
}

#[test]
fn trace_options_refuse_negative_and_non_finite_values_by_name() {
    let dir = tempfile::tempdir().unwrap();
    for (option, value) in [("--trace-rate", "-inf"), ("--trace-duration", "-1")] {
        let args = ["simulate", "--trace", "t.csv", option, value];
        let err = refused(dir.path(), &args, None);
        assert!(err.contains(&format!("{option} {value}:")), "{err}");
    }
}

#[test]
fn an_assignment_names_a_bad_key_before_its_value() {
    let dir = tempfile::tempdir().unwrap();
    let err = refused(dir.path(), &["simulate", "--set", "ph ase==1"], None);
    assert!(err.contains("unknown key `ph ase`"), "{err}");
    let err = refused(dir.path(), &["simulate", "--set", "phase==1"], None);
    assert!(err.contains("`phase`: `=1` is not a number"), "{err}");
}

#[test]
fn a_huge_option_value_is_cut_in_clap_messages_too() {
    let huge = "9".repeat(100_000);
    for args in [
        vec!["optimize", "--population", huge.as_str()],
        vec!["sweep", "key", "--steps", huge.as_str(), "--out", "x"],
        vec![
            "plan",
            "--velocity",
            "1mm/s",
            "--max-amplitude",
            huge.as_str(),
        ],
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = stickslip().dir(dir.path()).args(&args).output();
        let err = out.stderr_text();
        assert_eq!(out.code(), Some(2), "{}: {err:.200}", args[0]);
        assert!(err.len() < 800, "{}: {} bytes", args[0], err.len());
        assert!(
            !err.contains(&huge[..200]),
            "the value is not echoed whole: {err:.300}"
        );
        assert!(names_in(dir.path()).is_empty(), "nothing written");
    }
}

#[test]
fn an_out_that_is_a_file_is_bad_input_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("afile"), b"keep").unwrap();
    for args in [
        vec![
            "optimize",
            "--population",
            "8",
            "--generations",
            "1",
            "--out",
            "afile",
        ],
        vec!["sweep", "friction", "--out", "afile"],
    ] {
        let out = stickslip().dir(dir.path()).args(&args).output();
        let err = out.stderr_text();
        assert_eq!(out.code(), Some(2), "{}: {err}", args[0]);
        assert!(
            err.contains("afile") && err.contains("not a folder"),
            "{err}"
        );
        assert!(
            !err.contains("evaluating"),
            "refused before any work: {err}"
        );
        assert_eq!(std::fs::read(dir.path().join("afile")).unwrap(), b"keep");
    }
}
