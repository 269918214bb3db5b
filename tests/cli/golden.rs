//! The golden outputs: tests/golden/record.sh run with this build must write exactly the files
//! recorded in tests/golden/data/ (evaluate over 2,000 region designs, three optimiser
//! formulations, two sweep sets, a fit). A change that moves any figure by one bit fails here;
//! when a change of results is meant, re-record with `tests/golden/record.sh tests/golden/data`
//! and say why in the commit.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

fn files_under(root: &Path) -> BTreeSet<PathBuf> {
    let mut found = BTreeSet::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                found.insert(path.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    found
}

/// The first line where two texts part, for a readable failure.
fn first_difference(want: &str, got: &str) -> String {
    let (mut w, mut g) = (want.lines(), got.lines());
    for n in 1.. {
        match (w.next(), g.next()) {
            (Some(a), Some(b)) if a == b => continue,
            (a, b) => {
                let cut =
                    |s: Option<&str>| s.unwrap_or("(end)").chars().take(300).collect::<String>();
                return format!("line {n}:\n  recorded: {}\n  now:      {}", cut(a), cut(b));
            }
        }
    }
    unreachable!()
}

#[test]
fn every_golden_output_is_unchanged() {
    let here = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let out = tempfile::tempdir().unwrap();
    let run = Command::new("bash")
        .arg(here.join("record.sh"))
        .arg(out.path())
        .env("STICKSLIP_BIN", crate::support::BIN)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "record.sh failed:\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let data = here.join("data");
    let mut recorded = files_under(&data);
    recorded.remove(Path::new("region.jsonl"));
    let written = files_under(out.path());
    assert_eq!(recorded, written, "the set of files differs");
    for file in &recorded {
        let want = std::fs::read_to_string(data.join(file)).unwrap();
        let got = std::fs::read_to_string(out.path().join(file)).unwrap();
        assert!(
            want == got,
            "{} differs at {}",
            file.display(),
            first_difference(&want, &got)
        );
    }
}
