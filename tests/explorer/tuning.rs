//! The README's tuning task on the real binary in tmux, key for key: v̄ ≥ 0.1 mm/s and
//! N_min ≥ 0.1 N in the Study group, the acceptable member of least input power applied and
//! saved, `q` (the design is saved, so it quits at once), then `stickslip simulate --preset` on
//! the saved file. Skips, with a note, without tmux.
use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// Longer than the optimizer needs on a loaded machine.
const PATIENCE: Duration = Duration::from_secs(120);

/// A tmux server of its own running `stickslip` in a 120x40 pane (the minimum of
/// tests/reliability/support.rs's helper): when the program ends the pane prints `EXITED <code>`.
struct Tmux {
    socket: String,
}

impl Tmux {
    fn available() -> bool {
        Command::new("tmux")
            .arg("-V")
            .output()
            .is_ok_and(|o| o.status.success())
    }

    fn start_in(dir: &Path, name: &str) -> Tmux {
        let socket = format!("stickslip-test-{}-{name}", std::process::id());
        let line = format!(
            "{}; echo EXITED $?; sleep 60",
            env!("CARGO_BIN_EXE_stickslip")
        );
        let t = Tmux { socket };
        let dir = dir.to_str().expect("a UTF-8 folder");
        let args = ["new-session", "-d", "-s", "main", "-c", dir];
        let ok = t.command(&[&args[..], &["-x", "120", "-y", "40", &line]].concat());
        assert!(ok.status.success(), "tmux starts a session");
        t
    }

    fn command(&self, args: &[&str]) -> Output {
        Command::new("tmux")
            .arg("-L")
            .arg(&self.socket)
            .args(args)
            .output()
            .expect("tmux runs")
    }

    fn capture(&self) -> String {
        let out = self.command(&["capture-pane", "-p", "-t", "main"]);
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    /// Types keys into the pane: tmux key names (`Up`, `Enter`) or literal text.
    fn keys(&self, keys: &[&str]) {
        for k in keys {
            self.command(&["send-keys", "-t", "main", k]);
        }
    }

    /// Waits until the pane shows `text`; says whether it did.
    fn shows(&self, text: &str) -> bool {
        let deadline = Instant::now() + PATIENCE;
        while Instant::now() < deadline {
            if self.capture().contains(text) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        false
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = self.command(&["kill-server"]);
    }
}

/// The number after `label` on simulate's line that starts with it.
fn figure(text: &str, label: &str) -> f64 {
    let line = text.lines().find(|l| l.starts_with(label));
    let line = line.unwrap_or_else(|| panic!("{label:?} missing:\n{text}"));
    let value = line[label.len()..].split_whitespace().next().unwrap();
    value.parse().unwrap_or_else(|_| panic!("{line}"))
}

#[test]
fn the_readme_tuning_task_in_a_real_terminal() {
    if !Tmux::available() {
        eprintln!("note: tmux is not installed; skipping the README's tuning task in tmux");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let t = Tmux::start_in(dir.path(), "tuning");
    assert!(t.shows("gen "), "the explorer starts:\n{}", t.capture());
    t.keys(&["Up", "Enter", "0.1mm/s", "Enter"]);
    t.keys(&["Up", "Up", "Up", "Enter", "0.1N", "Enter"]);
    for bound in ["v>=      0.1000 mm/s", "Nmin>=   0.1000 N"] {
        assert!(t.shows(bound), "{bound} not set:\n{}", t.capture());
    }
    // The optimizer goes on under the bounds; the Optimizer panel names the selected member.
    assert!(
        t.shows("#1 of "),
        "no member meets the bounds:\n{}",
        t.capture()
    );
    t.keys(&["Tab", "o", "o", "o"]);
    assert!(t.shows("Front by P input"), "{}", t.capture());
    t.keys(&["Home", "a", "s"]);
    assert!(t.shows("saved the design to"), "{}", t.capture());
    t.keys(&["q"]);
    assert!(
        t.shows("EXITED 0"),
        "a saved design quits at once:\n{}",
        t.capture()
    );
    let out = Command::new(env!("CARGO_BIN_EXE_stickslip"))
        .args(["simulate", "--preset", "stickslip-design.toml"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(figure(&text, "mean velocity") >= 0.1, "{text}");
    assert!(figure(&text, "least normal force") >= 0.1, "{text}");
}
