//! Documentation that cannot drift from the program: every command example of README.md and
//! docs/*.md runs here, and the figures docs/results.sh writes into the pages are checked
//! against the runs it recorded.
//!
//! The examples, in the manner of trycmd:
//! - A ```console block is a session: `$ COMMAND` lines (continued by lines starting `> `),
//!   each followed by an optional `? CODE` line (the exit code; 0 when absent) and the output
//!   expected, stdout and stderr together as a terminal shows them. Each command runs in
//!   `/bin/sh` with the built binary as `stickslip` on the PATH.
//! - A ```sh block shows commands without their output: it runs as one `sh -e` script and must
//!   exit 0.
//! - `<!-- not run: REASON -->` on the line above a block skips it, `<!-- needs: TOOL -->` runs it
//!   only where TOOL is installed, `<!-- file: NAME -->` above any block writes the block's
//!   text to NAME for the page's later examples, and `<!-- same as: PATH -->` checks that the
//!   block is the repository's file PATH (a Slurm script its own test submits).
//! - A ```sh block whose every command starts the explorer (`stickslip` with options only, or
//!   `stickslip tui`) is not run: the explorer is interactive, and its own tests drive it in
//!   tmux.
//!
//! Each page runs in a folder of its own, with copies of presets/ and the data files of docs/
//! (docs/fit-example.csv), in order, so that one example can use a file an earlier one wrote;
//! HOME is that folder too, so an install example writes nothing outside it.
//!
//! Output is compared line by line and exactly (trailing spaces aside), every line shown, except
//! that `[..]` in a line matches any text. It elides what varies from run to run, and only that:
//! wall times (`in 0.29 s`, `48 in 0.0 s`), the evaluations per second and ETA of
//! `optimize`'s progress lines, and its `still evaluating` lines (written when a generation
//! runs past 10 s: on a slow machine only), which are dropped. Every figure the program computes (velocities, powers, forces,
//! counts, fitted values, hypervolumes) is deterministic, and the pages show it exactly.
//!
//! The examples' test prints how many were checked and which were not run, with why (shown with
//! `cargo test --release --test docs -- --nocapture`).

#[path = "docs/markdown.rs"]
mod markdown;
#[path = "docs/results.rs"]
mod results;
#[path = "docs/session.rs"]
mod session;

use std::path::{Path, PathBuf};

/// The repository root: the pages and presets are read from here.
fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// README.md and every page of docs/, in a fixed order.
fn pages() -> Vec<PathBuf> {
    let mut pages: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .expect("docs/ is readable")
        .map(|entry| entry.expect("a docs/ entry").path())
        .filter(|path| path.extension().is_some_and(|e| e == "md"))
        .collect();
    pages.sort();
    pages.insert(0, root().join("README.md"));
    pages
}

#[test]
fn every_example_runs_and_prints_what_its_page_shows() {
    let pages = pages();
    let reports: Vec<session::Report> = std::thread::scope(|scope| {
        let runs: Vec<_> = pages
            .iter()
            .map(|page| scope.spawn(move || session::run_page(root(), page)))
            .collect();
        runs.into_iter()
            .map(|run| run.join().expect("a page's run"))
            .collect()
    });
    let total = session::Report::sum(&reports);
    eprintln!("{}", total.summary());
    assert!(total.failures.is_empty(), "{}", total.failures.join("\n\n"));
    assert!(total.checked > 0, "no example was found");
}

#[test]
fn results_in_the_pages_are_those_of_the_recorded_runs() {
    let write = std::env::var("STICKSLIP_RESULTS").is_ok_and(|v| v == "write");
    let failures = results::check_pages(root(), write);
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}
