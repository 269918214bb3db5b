//! Running a page's examples with the built binary and comparing what they print.

use crate::markdown::{self, Block, Marker, Step};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// What the examples of one page (or of all, summed) came to.
#[derive(Default)]
pub struct Report {
    /// Examples run: console blocks with their output compared, sh blocks run.
    pub checked: usize,
    /// Commands whose output was compared.
    pub commands: usize,
    /// Examples not run, each as `page:line: why`.
    pub not_run: Vec<String>,
    pub failures: Vec<String>,
}

impl Report {
    pub fn sum(reports: &[Report]) -> Report {
        let mut total = Report::default();
        for r in reports {
            total.checked += r.checked;
            total.commands += r.commands;
            total.not_run.extend(r.not_run.iter().cloned());
            total.failures.extend(r.failures.iter().cloned());
        }
        total
    }

    pub fn summary(&self) -> String {
        format!(
            "docs: {} examples checked ({} commands' output compared), {} not run:\n  {}",
            self.checked,
            self.commands,
            self.not_run.len(),
            self.not_run.join("\n  ")
        )
    }
}

/// A page's folder: presets/ and the data files of docs/ copied in, `stickslip` on the PATH.
struct Folder {
    dir: tempfile::TempDir,
    path_var: String,
}

impl Folder {
    fn new(root: &Path) -> Folder {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let bin = dir.path().join(".bin");
        std::fs::create_dir(&bin).unwrap();
        std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_stickslip"), bin.join("stickslip")).unwrap();
        copy_files(&root.join("presets"), &dir.path().join("presets"), |_| true);
        copy_files(&root.join("docs"), &dir.path().join("docs"), |p| {
            p.extension()
                .is_some_and(|e| e == "csv" || e == "toml" || e == "jsonl")
        });
        let path_var = format!(
            "{}:{}",
            bin.display(),
            std::env::var("PATH").unwrap_or_default()
        );
        Folder { dir, path_var }
    }

    /// `sh -c SCRIPT` in the folder, stdin closed, stdout and stderr in one stream.
    fn sh(&self, script: &str) -> Output {
        Command::new("sh")
            .arg("-c")
            .arg(format!("exec 2>&1\n{script}"))
            .current_dir(self.dir.path())
            .env("PATH", &self.path_var)
            .env("HOME", self.dir.path())
            .stdin(Stdio::null())
            .output()
            .expect("sh starts")
    }
}

/// Copies the regular files of `from` that `keep` accepts into a new folder `to`.
fn copy_files(from: &Path, to: &Path, keep: impl Fn(&Path) -> bool) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let path = entry.unwrap().path();
        if path.is_file() && keep(&path) {
            std::fs::copy(&path, to.join(path.file_name().unwrap())).unwrap();
        }
    }
}

/// Runs every example of `page` in order.
pub fn run_page(root: &Path, page: &Path) -> Report {
    let name = page
        .strip_prefix(root)
        .unwrap_or(page)
        .display()
        .to_string();
    let mut report = Report::default();
    let text = std::fs::read_to_string(page).expect("a readable page");
    let blocks = match markdown::blocks(&text) {
        Ok(b) => b,
        Err(e) => {
            report.failures.push(format!("{name}: {e}"));
            return report;
        }
    };
    let folder = Folder::new(root);
    for block in &blocks {
        let at = format!("{name}:{}", block.line);
        if let Err(failure) = run_block(root, &folder, block, &at, &mut report) {
            report.failures.push(format!("{at}: {failure}"));
        }
    }
    report
}

/// Runs one block, or says why it is not run.
fn run_block(
    root: &Path,
    folder: &Folder,
    block: &Block,
    at: &str,
    report: &mut Report,
) -> Result<(), String> {
    let runnable = block.info == "console" || block.info == "sh";
    match &block.marker {
        Some(Marker::SameAs(path)) => {
            report.checked += 1;
            return same_as(root, path, &block.body);
        }
        Some(Marker::NotRun(why)) => {
            report.not_run.push(format!("{at}: {why}"));
            return Ok(());
        }
        Some(Marker::File(name)) => return write_file(folder, name, &block.body),
        Some(Marker::Needs(tool)) if !installed(tool) => {
            report
                .not_run
                .push(format!("{at}: needs {tool}, not installed here"));
            return Ok(());
        }
        _ => {}
    }
    if block.info == "sh" && markdown::only_explorer(&block.body) {
        report.not_run.push(format!(
            "{at}: the explorer, interactive (its own tests drive it in tmux)"
        ));
        return Ok(());
    }
    if !runnable {
        return match markdown::looks_like_a_command(&block.body) {
            true => Err(
                "a command in a block that is neither ```console nor ```sh, nor marked \
                         `<!-- not run: why -->`"
                    .into(),
            ),
            false => Ok(()),
        };
    }
    report.checked += 1;
    match block.info.as_str() {
        "sh" => run_script(folder, &block.body),
        _ => run_session(folder, block, report),
    }
}

/// A block shown as the repository's file `path` is that file, line for line.
fn same_as(root: &Path, path: &str, body: &[String]) -> Result<(), String> {
    let file = std::fs::read_to_string(root.join(path)).map_err(|e| format!("{path}: {e}"))?;
    let lines: Vec<&str> = file.lines().collect();
    if lines == body {
        return Ok(());
    }
    let at =
        (lines.iter().zip(body).position(|(a, b)| a != b)).unwrap_or(lines.len().min(body.len()));
    let shown = |line: Option<&str>| line.map_or("(the end)".to_string(), |l| format!("`{l}`"));
    Err(format!(
        "the block is not {path}: from the block's line {} on (the file has {}, the block {})",
        at + 1,
        shown(lines.get(at).copied()),
        shown(body.get(at).map(String::as_str))
    ))
}

fn write_file(folder: &Folder, name: &str, body: &[String]) -> Result<(), String> {
    let path: PathBuf = folder.dir.path().join(name);
    std::fs::write(&path, body.join("\n") + "\n").map_err(|e| format!("writing {name}: {e}"))
}

/// Whether a tool of a `needs` marker runs (`TOOL --version` exits 0).
fn installed(tool: &str) -> bool {
    Command::new(tool)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn run_script(folder: &Folder, body: &[String]) -> Result<(), String> {
    let out = folder.sh(&format!("set -e\n{}", body.join("\n")));
    match out.status.code() {
        Some(0) => Ok(()),
        code => Err(format!(
            "the ```sh block exited {code:?}; it printed:\n{}",
            String::from_utf8_lossy(&out.stdout)
        )),
    }
}

fn run_session(folder: &Folder, block: &Block, report: &mut Report) -> Result<(), String> {
    let steps = markdown::steps(&block.body, block.line + 1)?;
    if steps.is_empty() {
        return Err("a ```console block without a `$ ` command".into());
    }
    for step in &steps {
        report.commands += 1;
        check_step(folder, step)?;
    }
    Ok(())
}

fn check_step(folder: &Folder, step: &Step) -> Result<(), String> {
    let out = folder.sh(&step.command);
    let got = String::from_utf8_lossy(&out.stdout);
    // `optimize`'s line for a generation still running after 10 s comes on a slow machine only.
    let got: Vec<&str> = (got.lines().map(str::trim_end))
        .filter(|l| !l.starts_with("still evaluating "))
        .collect();
    let want: Vec<&str> = step.expected.iter().map(|l| l.trim_end()).collect();
    let code = out.status.code();
    if code == Some(step.code) && lines_match(trim_tail(&want), trim_tail(&got)) {
        return Ok(());
    }
    Err(format!(
        "line {}: `$ {}`\nexit {code:?} (shown: {}); the page shows:\n{}\nit printed:\n{}\n{}",
        step.line,
        step.command,
        step.code,
        want.join("\n"),
        got.join("\n"),
        first_difference(&want, &got)
    ))
}

/// The lines without trailing empty ones.
fn trim_tail<'a, 'b>(lines: &'b [&'a str]) -> &'b [&'a str] {
    let n = lines
        .iter()
        .rposition(|l| !l.is_empty())
        .map_or(0, |i| i + 1);
    &lines[..n]
}

/// Whether `got` matches the shown lines `want`, one for one.
fn lines_match(want: &[&str], got: &[&str]) -> bool {
    want.len() == got.len() && want.iter().zip(got).all(|(w, g)| line_matches(w, g))
}

/// Whether one line matches its shown pattern, `[..]` standing for any text.
fn line_matches(want: &str, got: &str) -> bool {
    let pieces: Vec<&str> = want.split("[..]").collect();
    if pieces.len() == 1 {
        return want == got;
    }
    let (first, last) = (pieces[0], pieces[pieces.len() - 1]);
    if !got.starts_with(first) || got.len() < first.len() + last.len() || !got.ends_with(last) {
        return false;
    }
    // The middle pieces in order, each as early as it can come: with `*` alone that is the
    // match if there is one.
    let mut rest = &got[first.len()..got.len() - last.len()];
    for piece in &pieces[1..pieces.len() - 1] {
        match rest.find(piece) {
            Some(i) => rest = &rest[i + piece.len()..],
            None => return false,
        }
    }
    true
}

/// The first line where the output parts from the page, for a readable failure.
fn first_difference(want: &[&str], got: &[&str]) -> String {
    let n = (0..want.len().max(got.len())).find(|&n| match (want.get(n), got.get(n)) {
        (Some(w), Some(g)) => !line_matches(w, g),
        _ => true,
    });
    match n {
        Some(n) => format!(
            "first difference, line {}:\n  shown:   {}\n  printed: {}",
            n + 1,
            want.get(n).unwrap_or(&"(end)"),
            got.get(n).unwrap_or(&"(end)")
        ),
        None => "the exit code differs".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::line_matches;

    #[test]
    fn a_wildcard_takes_any_text_and_only_where_it_stands() {
        assert!(line_matches("in [..] s", "in 0.29 s"));
        assert!(line_matches("a [..] b [..] c", "a 1 b 2 c"));
        assert!(!line_matches("in [..] s", "in 0.29 ms!"));
        assert!(!line_matches("0.350293", "0.350294"));
        assert!(!line_matches("ab[..]ba", "aba"));
    }
}
