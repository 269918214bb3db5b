//! The figures of docs/results.md (and the robust run's cost in docs/robust.md), rendered from
//! the runs docs/results.sh recorded in docs/results/: each page's blocks between
//! `<!-- results:begin NAME -->` and `<!-- results:end -->` must be exactly what the records
//! give, so a figure edited by hand, or a record replaced without the pages, fails here. With
//! STICKSLIP_RESULTS=write (results.sh) the blocks are rewritten instead.
//!
//! The prose's claims about the numbers ("stays down on more robots") are checked against the
//! records too: a regenerated run that breaks one fails, naming the claim, rather than leaving
//! the sentence false.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

/// The pages with results blocks.
const PAGES: [&str; 2] = ["docs/results.md", "docs/robust.md"];

/// The recorded files of docs/results/, by name without `.json`.
struct Runs(BTreeMap<String, Value>);

impl Runs {
    fn load(dir: &Path) -> Result<Runs, String> {
        let mut runs = BTreeMap::new();
        let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        for entry in entries {
            let path = entry.map_err(|e| e.to_string())?.path();
            let json = path.extension().is_some_and(|e| e == "json");
            let Some(name) = path.file_stem().and_then(|s| s.to_str()).filter(|_| json) else {
                continue;
            };
            let text = std::fs::read_to_string(&path).map_err(|e| e.to_string())?;
            let value = serde_json::from_str(&text)
                .map_err(|e| format!("{}: not JSON: {e}", path.display()))?;
            runs.insert(name.to_string(), value);
        }
        Ok(Runs(runs))
    }

    /// The value at a dotted `path` of the record `file` (a number steps into a list).
    fn value(&self, file: &str, path: &str) -> Result<&Value, String> {
        let mut v = self
            .0
            .get(file)
            .ok_or_else(|| format!("docs/results/{file}.json is missing"))?;
        for key in path.split('.') {
            let item = match key.parse::<usize>() {
                Ok(i) => v.get(i),
                Err(_) => v.get(key),
            };
            v = item.ok_or_else(|| format!("docs/results/{file}.json has no `{path}`"))?;
        }
        Ok(v)
    }

    fn num(&self, file: &str, path: &str) -> Result<f64, String> {
        self.value(file, path)?
            .as_f64()
            .ok_or_else(|| format!("docs/results/{file}.json: `{path}` is not a number"))
    }
}

/// `x` with `n` significant digits, never in e form.
fn sig(x: f64, n: i32) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let decimals = (n - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.decimals$}")
}

/// A whole number with thousands separated by commas (80,400).
fn thousands(n: f64) -> String {
    let digits = format!("{:.0}", n);
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// A share as a percentage, `digits` after the point.
fn percent(share: f64, digits: usize) -> String {
    format!("{:.digits$} %", share * 100.0)
}

/// The selected design of a run as `mh 11.26 g, mv 2.051 g, 18.34 kHz, 0.4328π`, or its parts.
fn design(r: &Runs, file: &str, at: &str) -> Result<[String; 4], String> {
    let n = |key: &str| r.num(file, &format!("{at}{key}"));
    Ok([
        format!("{} g", sig(n("horizontal_mass")? * 1e3, 4)),
        format!("{} g", sig(n("vertical_mass")? * 1e3, 4)),
        format!("{} kHz", sig(n("frequency")? / 1e3, 4)),
        format!("{}π", sig(n("phase")? / std::f64::consts::PI, 4)),
    ])
}

fn mm_s(v: f64) -> String {
    format!("{} mm/s", sig(v * 1e3, 4))
}

fn mw(p: f64) -> String {
    format!("{} mW", sig(p * 1e3, 4))
}

fn newtons(f: f64) -> String {
    format!("{} N", sig(f, 4))
}

/// A run's command as typed, without its `--out`: `stickslip optimize --set ...`.
fn command(r: &Runs, file: &str) -> Result<String, String> {
    let line = r.value(file, "provenance.command_line")?;
    let args: Vec<&str> = line
        .as_array()
        .ok_or("command_line is not a list")?
        .iter()
        .filter_map(Value::as_str)
        .collect();
    let mut shown = Vec::new();
    let mut i = 0;
    while i < args.len() {
        if args[i] == "--out" {
            i += 2;
            continue;
        }
        let quote = args[i].contains(|c: char| "<>|&;*?' ".contains(c));
        shown.push(match quote {
            true => format!("'{}'", args[i]),
            false => args[i].to_string(),
        });
        i += 1;
    }
    Ok(format!("`{}`", shown.join(" ")))
}

/// `text` as lines of at most 96 characters, as the pages are wrapped, the first line starting
/// with `first`, the others with as many spaces (a list item's continuation). A unit stays on
/// the line of its number.
fn wrap(first: &str, text: &str) -> String {
    const UNITS: [&str; 6] = ["N", "N)", "N):", "mW", "mm/s", "%"];
    let indent = " ".repeat(first.chars().count());
    let mut words: Vec<String> = Vec::new();
    for word in text.split_whitespace() {
        match (UNITS.contains(&word), words.last_mut()) {
            (true, Some(last)) => *last = format!("{last} {word}"),
            _ => words.push(word.to_string()),
        }
    }
    let mut lines = vec![first.to_string()];
    let mut fresh = true;
    for word in words {
        let last = lines.last_mut().expect("a line");
        if !fresh && last.chars().count() + 1 + word.chars().count() > 96 {
            lines.push(format!("{indent}{word}"));
        } else {
            if !fresh {
                last.push(' ');
            }
            last.push_str(&word);
        }
        fresh = false;
    }
    lines.join("\n")
}

/// A claim of the prose about the numbers, or the error that says it no longer holds.
fn claim(holds: bool, what: &str) -> Result<(), String> {
    match holds {
        true => Ok(()),
        false => Err(format!(
            "the pages say {what}, which the recorded runs no longer give: rewrite the sentence \
             in tests/docs/results.rs"
        )),
    }
}

/// What renders one block from the records.
type Renderer = fn(&Runs) -> Result<String, String>;

/// Every block's text, by name.
fn render(r: &Runs) -> Result<BTreeMap<&'static str, String>, String> {
    let renderers: [(&'static str, Renderer); 10] = [
        ("machine", machine),
        ("paper-table", paper_table),
        ("paper-notes", paper_notes),
        ("task-table", task_table),
        ("task-notes", task_notes),
        ("robust-table", robust_table),
        ("robust-notes", robust_notes),
        ("robust-cost", robust_cost),
        ("sampling-table", sampling_table),
        ("sampling-notes", sampling_notes),
    ];
    renderers
        .iter()
        .map(|(name, f)| {
            f(r).map(|text| (*name, text))
                .map_err(|e| format!("{name}: {e}"))
        })
        .collect()
}

fn machine(r: &Runs) -> Result<String, String> {
    Ok(wrap(
        "",
        &format!(
            "The times are wall times of one run each, on {} cores that other work shared (load \
         average {} when the runs began, {} when they ended; {}).",
            r.num("machine", "cores")?,
            r.num("machine", "load_before")?,
            r.num("machine", "load_after")?,
            r.value("machine", "date")?.as_str().unwrap_or("?"),
        ),
    ))
}

/// One row of the paper's table: the run, its design, figures, acceptable members and time.
fn paper_row(r: &Runs, file: &str, label: &str) -> Result<String, String> {
    let [mh, mv, f, phi] = design(r, file, "selected.")?;
    let n = |key: &str| r.num(file, key);
    Ok(format!(
        "| {}{label} | {mh} | {mv} | {f} | {phi} | {} | {} | {:.2} | {} | {} | {:.1} s |",
        command(r, file)?,
        mm_s(n("selected.mean_velocity")?),
        mw(n("selected.mean_power")?),
        n("selected.ratio")?,
        newtons(n("selected.min_normal_force")?),
        n("acceptable")?,
        n("seconds")?,
    ))
}

fn paper_table(r: &Runs) -> Result<String, String> {
    let population = r.num("default", "population")?;
    let cores = r.num("machine", "cores")?;
    Ok([
        format!(
            "| run | mh | mv | f | φ | v̄ | P̄ | v̄/P̄ | N_min | acceptable in final {population} \
             | time ({cores} cores) |"
        ),
        "|---|---|---|---|---|---|---|---|---|---|---|".into(),
        "| paper, Table 4 | 14.7 g | 3.6 g | 9.306 kHz | 0.35π | 0.08 mm/s | 0.07 mW | 1.06 | \
         0.2956 N | 47 | – |"
            .into(),
        paper_row(r, "default", " (separation a constraint)")?,
        paper_row(r, "margin", "")?,
        paper_row(r, "paper", " (3 objectives)")?,
    ]
    .join("\n"))
}

fn paper_notes(r: &Runs) -> Result<String, String> {
    let n = |file: &str, key: &str| r.num(file, key);
    let speed = n("default", "selected.mean_velocity")? / n("table4", "mean_velocity")?;
    let power = n("default", "selected.mean_power")? / n("table4", "mean_power")?;
    let gain = n("margin", "selected.ratio")? / n("table4", "ratio")? - 1.0;
    let edge = n("default", "selected.min_normal_force")?;
    claim(
        edge < 0.01,
        "the default run's optimum lies on the edge of lift-off",
    )?;
    claim(
        speed > 1.0 && power > 1.0,
        "it is faster than Table 4 for more power",
    )?;
    claim(
        gain > 0.0 && gain < 0.25,
        "the margin run's v̄/P̄ is a little better than Table 4's",
    )?;
    Ok(wrap(
        "- ",
        &format!(
            "With separation as a constraint, the largest v̄/P̄ lies on the edge of lift-off (N_min \
         {}): a robot there moves {speed:.1} times as fast as Table 4 (v̄ {} in stickslip) for \
         {power:.1} times its friction power, but has no margin. The paper's design keeps N_min \
         ≈ 0.30 N. Asking the optimiser for the same margin (`normal_force_margin=0.2956`) gives \
         a v̄/P̄ {} better than Table 4's {:.2}, at N_min {}: the paper's design is close to the \
         best at its margin, an independent confirmation of its result. The front along that \
         margin is flat, so small changes to the engine move the selected design along it.",
            newtons(edge),
            mm_s(n("table4", "mean_velocity")?),
            percent(gain, 0),
            n("table4", "ratio")?,
            newtons(n("margin", "selected.min_normal_force")?),
        ),
    ))
}

fn task_table(r: &Runs) -> Result<String, String> {
    let [mh, mv, f, phi] = design(r, "task", "selected.")?;
    let n = |key: &str| r.num("task", key);
    Ok([
        format!(
            "| run | evaluations | time ({} cores) | mh | mv | f | φ | v̄ | P̄ friction | input \
             power | N_min |",
            r.num("machine", "cores")?
        ),
        "|---|---|---|---|---|---|---|---|---|---|---|".into(),
        format!(
            "| faster than Table 4 for at most 20 % more P̄, N_min ≥ 0.1 N | {} | {:.1} s | {mh} | \
             {mv} | {f} | {phi} | {} | {} | {} | {} |",
            thousands(n("evaluations")?),
            n("seconds")?,
            mm_s(n("selected.mean_velocity")?),
            mw(n("selected.mean_power")?),
            mw(n("selected.input_power")?),
            newtons(n("selected.min_normal_force")?),
        ),
    ]
    .join("\n"))
}

fn task_notes(r: &Runs) -> Result<String, String> {
    let n = |key: &str| r.num("task", key);
    let (power, force) = (n("selected.mean_power")?, n("selected.min_normal_force")?);
    let on_cap = (power - 88e-6).abs() < 0.005 * 88e-6;
    let on_bound = (force - 0.1).abs() < 0.005 * 0.1;
    claim(
        on_cap && on_bound,
        "the task's optimum sits on both constraints",
    )?;
    let speed = n("selected.mean_velocity")? / r.num("table4", "mean_velocity")?;
    Ok(wrap(
        "",
        &format!(
        "The selected design sits on both constraints (P̄ {} against the cap of 0.088 mW, N_min \
         {} against its bound of 0.1 N) at {speed:.1} times Table 4's v̄.",
        mw(power),
        newtons(force),
    ),
    ))
}

/// The robust table's figures of a design checked on the run's samples and on fresh robots.
struct Checked {
    /// Robots sampled in the check on fresh robots.
    fresh_samples: f64,
    design: [String; 4],
    itself: String,
    separation_run: f64,
    separation_fresh: f64,
    fresh_speed: String,
    fresh_power: f64,
}

fn checked(r: &Runs, design_of: &str) -> Result<Checked, String> {
    let (run, fresh) = (format!("check-{design_of}"), format!("fresh-{design_of}"));
    let n = |file: &str, key: &str| r.num(file, key);
    claim(
        n(&fresh, "steady_separation_probability")? == n(&fresh, "separation_probability")?,
        "the fresh robots' steady states lift off where their simulations do",
    )?;
    Ok(Checked {
        fresh_samples: n(&fresh, "robots")?,
        design: design(r, &run, "design.")?,
        itself: format!(
            "{}, {}, {}",
            mm_s(n(&run, "mean_velocity")?),
            mw(n(&run, "mean_power")?),
            newtons(n(&run, "min_normal_force")?)
        ),
        separation_run: n(&run, "robust.separation_probability")?,
        separation_fresh: n(&fresh, "separation_probability")?,
        fresh_speed: format!(
            "{} / {}",
            sig(n(&fresh, "mean_velocity.p05")? * 1e3, 4),
            mm_s(n(&fresh, "mean_velocity.mean")?)
        ),
        fresh_power: n(&fresh, "mean_power.mean")?,
    })
}

fn robust_table(r: &Runs) -> Result<String, String> {
    let (a, b) = (checked(r, "default")?, checked(r, "robust")?);
    let samples = thousands(r.num("fresh-default", "robots")?);
    Ok([
        "| | nominal optimum | robust optimum |".to_string(),
        "|---|---|---|".into(),
        format!(
            "| design | mh {}, mv {}, {}, {} | mh {}, mv {}, {}, {} |",
            a.design[0],
            a.design[1],
            a.design[2],
            a.design[3],
            b.design[0],
            b.design[1],
            b.design[2],
            b.design[3]
        ),
        format!(
            "| v̄, P̄ friction, N_min of the design itself | {} | {} |",
            a.itself, b.itself
        ),
        format!(
            "| separation probability of the run (4,096 robots' steady states) | {} | {} |",
            sig(a.separation_run, 2),
            sig(b.separation_run, 2)
        ),
        format!(
            "| separation probability, {samples} fresh robots | **{}** | **{}** |",
            sig(a.separation_fresh, 2),
            sig(b.separation_fresh, 2)
        ),
        format!(
            "| v̄ p05 / mean, {samples} fresh robots | {} | {} |",
            a.fresh_speed, b.fresh_speed
        ),
        format!(
            "| P̄ friction mean, {samples} fresh robots | {} | {} |",
            mw(a.fresh_power),
            mw(b.fresh_power)
        ),
    ]
    .join("\n"))
}

fn robust_notes(r: &Runs) -> Result<String, String> {
    let (a, b) = (checked(r, "default")?, checked(r, "robust")?);
    let robots = a.fresh_samples;
    let (lifting, lifting_robust) = (a.separation_fresh * robots, b.separation_fresh * robots);
    let more_power = b.fresh_power / a.fresh_power - 1.0;
    claim(
        lifting > 0.2 * robots,
        "the nominal optimum leaves the ground on many robots",
    )?;
    claim(
        b.separation_run <= 0.01 && lifting_robust < lifting / 4.0,
        "the robust optimum keeps the run's bound and stays down on nearly all robots",
    )?;
    claim(
        more_power > 0.0,
        "the robust optimum pays more friction power",
    )?;
    Ok(wrap(
        "",
        &format!(
            "The nominal optimum rides the edge of lift-off and leaves the ground on {} of the \
             {} fresh robots (plain Monte Carlo, seed 2, each simulated); the robust one \
             lifts off on {lifting_robust:.0} of them ({}), against the {} of its run's 4,096 \
             robots, and pays {} more friction power. On every fresh robot the steady state's \
             verdict is the simulation's. The robust run costs {} simulations a design; its \
             time is on [robust.md](robust.md#cost).",
            thousands(lifting),
            thousands(robots),
            percent(b.separation_fresh, 2),
            percent(b.separation_run, 2),
            percent(more_power, 0),
            r.num("robust", "runs_per_evaluation")?,
        ),
    ))
}

fn robust_cost(r: &Runs) -> Result<String, String> {
    let n = |key: &str| r.num("robust", key);
    let designs = n("evaluations")?;
    let simulations = designs * n("runs_per_evaluation")?;
    let seconds = n("seconds")?;
    let cores = r.num("machine", "cores")?;
    Ok(wrap(
        "",
        &format!(
        "The paper-sized robust run (`optimize --robust --uncertainty presets/uncertainty.toml`, \
         {} × {}, {} samples: {} designs, {} simulations) took {:.0} s on {cores} cores that \
         other work shared (load average {}–{}, {}), {} ms of a core a simulation (the \
         optimiser's designs are slower than Table 4's); more machines (`--evaluator`, below) \
         shorten it. The run's result is on [results.md](results.md#the-robust-study).",
        n("population")?,
        n("generations")?,
        n("runs_per_evaluation")? - 1.0,
        thousands(designs),
        thousands(simulations),
        seconds,
        r.num("machine", "load_before")?,
        r.num("machine", "load_after")?,
        r.value("machine", "date")?.as_str().unwrap_or("?"),
        sig(seconds * cores / simulations * 1e3, 2),
    ),
    ))
}

/// The sampling study's errors of design `d` (0: Table 4, 1: the nominal optimum), by scheme and
/// count: `[mean, p05, p95, separation]`.
fn sampling_errors(r: &Runs, d: usize) -> Result<Vec<(String, u64, [f64; 4])>, String> {
    let rows = r.value("sampling", &format!("designs.{d}.errors"))?;
    let rows = rows.as_array().ok_or("errors is not a list")?;
    let stat = |row: &Value, key: &str| {
        row.get(key)
            .and_then(Value::as_f64)
            .ok_or_else(|| format!("docs/results/sampling.json: a row has no `{key}`"))
    };
    rows.iter()
        .map(|row| {
            let scheme = row.get("sampling").and_then(Value::as_str).unwrap_or("?");
            let n = row.get("samples").and_then(Value::as_u64).unwrap_or(0);
            let keys = [
                "mean_velocity.mean",
                "mean_velocity.p05",
                "mean_velocity.p95",
                "separation_probability",
            ];
            let values = [0, 1, 2, 3].map(|i| stat(row, keys[i]));
            let [a, b, c, e] = values;
            Ok((scheme.to_string(), n, [a?, b?, c?, e?]))
        })
        .collect()
}

fn sampling_table(r: &Runs) -> Result<String, String> {
    let (table4, optimum) = (sampling_errors(r, 0)?, sampling_errors(r, 1)?);
    let mut lines = vec![
        "| sampling | samples | Table 4: v̄ mean | p05 | p95 | nominal optimum: v̄ mean | p05 | p95 | separation probability |".to_string(),
        "|---|---|---|---|---|---|---|---|---|".into(),
    ];
    for ((scheme, n, a), (_, _, b)) in table4.iter().zip(&optimum) {
        let p = |x: f64| percent(x, 2);
        lines.push(format!(
            "| {scheme} | {n} | {} | {} | {} | {} | {} | {} | {} |",
            p(a[0]),
            p(a[1]),
            p(a[2]),
            p(b[0]),
            p(b[1]),
            p(b[2]),
            sig(b[3], 2)
        ));
    }
    Ok(lines.join("\n"))
}

fn sampling_notes(r: &Runs) -> Result<String, String> {
    let n = |key: &str| r.num("sampling", key);
    let (table4, optimum) = (sampling_errors(r, 0)?, sampling_errors(r, 1)?);
    let at = |rows: &[(String, u64, [f64; 4])], scheme: &str, count: u64| {
        rows.iter()
            .find(|(s, c, _)| s == scheme && *c == count)
            .map(|(_, _, e)| *e)
            .ok_or_else(|| format!("no {scheme} x {count} row"))
    };
    let mut sobol_wins = true;
    for rows in [&table4, &optimum] {
        let (sobol, latin, random) = (
            at(rows, "sobol", 32)?,
            at(rows, "latin", 32)?,
            at(rows, "random", 32)?,
        );
        sobol_wins &= (1..4).all(|i| sobol[i] <= latin[i] && latin[i] <= random[i]);
    }
    claim(
        sobol_wins,
        "at 32 samples Sobol' points estimate p05, p95 and the separation probability best, and \
         plain Monte Carlo worst, on both designs",
    )?;
    claim(
        r.num("sampling", "designs.0.reference.separation_probability")? == 0.0,
        "Table 4 never separates",
    )?;
    let half = at(&optimum, "sobol", 16)?[1] > at(&optimum, "latin", 32)?[1];
    claim(
        half,
        "16 Sobol' points do not estimate the optimum's p05 as well as 32 Latin-hypercube ones",
    )?;
    let warm = |d: usize, key: &str| r.num("sampling", &format!("designs.{d}.warm_start.{key}"));
    let (cold, warm_periods, corrected) = (
        warm(1, "cold_settle_periods")?,
        warm(1, "warm_settle_periods")?,
        warm(1, "corrected_settle_periods")?,
    );
    claim(
        warm_periods > cold && corrected > 0.9 * cold,
        "neither warm start saves settling periods worth having",
    )?;
    Ok(wrap(
        "",
        &format!(
            "Root-mean-square errors over {} seeds against {} robots of the same uncertainty, \
             v̄'s statistics as a share of its mean. At 32 samples, Sobol' points estimate p05, \
             p95 and the separation probability best and plain Monte Carlo worst, on both \
             designs; Table 4 never separates. Halving the samples costs more accuracy than any \
             scheme wins back: 16 Sobol' points estimate the optimum's p05 to {}, 32 \
             Latin-hypercube ones to {}. Warm samples do not pay either: on the nominal \
             optimum a sample settles in {} periods from its own steady guess, {} from the \
             nominal design's steady state, and {} from its guess corrected by the nominal \
             guess's error. The separation probability a study counts, the steady states of \
             4,096 Sobol' robots, is off by {} on the nominal optimum, against {} from 32 \
             simulated Sobol' samples.",
            n("replications")?,
            thousands(n("reference_samples")?),
            percent(at(&optimum, "sobol", 16)?[1], 2),
            percent(at(&optimum, "latin", 32)?[1], 2),
            sig(cold, 3),
            sig(warm_periods, 3),
            sig(corrected, 3),
            sig(n("designs.1.steady_separation.separation_probability")?, 2),
            sig(at(&optimum, "sobol", 32)?[3], 2),
        ),
    ))
}

/// `text` with every results block replaced by its rendering; the names found, in order.
fn fill(text: &str, blocks: &BTreeMap<&str, String>) -> Result<(String, Vec<String>), String> {
    const BEGIN: &str = "<!-- results:begin ";
    let mut out = String::new();
    let mut names = Vec::new();
    let mut lines = text.lines().enumerate();
    while let Some((n, line)) = lines.next() {
        out.push_str(line);
        out.push('\n');
        let Some(name) = line
            .strip_prefix(BEGIN)
            .and_then(|l| l.strip_suffix(" -->"))
        else {
            continue;
        };
        let body = blocks
            .get(name)
            .ok_or_else(|| format!("line {}: no results block is named `{name}`", n + 1))?;
        lines
            .by_ref()
            .find(|(_, l)| *l == "<!-- results:end -->")
            .ok_or_else(|| format!("line {}: `{name}` has no `<!-- results:end -->`", n + 1))?;
        out.push_str(body);
        out.push_str("\n<!-- results:end -->\n");
        names.push(name.to_string());
    }
    Ok((out, names))
}

/// Checks (or, with `write`, rewrites) every page's results blocks; the failures.
pub fn check_pages(root: &Path, write: bool) -> Vec<String> {
    let blocks = match Runs::load(&root.join("docs/results")).and_then(|r| render(&r)) {
        Ok(b) => b,
        Err(e) => return vec![e],
    };
    let mut failures = Vec::new();
    let mut used = Vec::new();
    for page in PAGES {
        let path = root.join(page);
        let text = std::fs::read_to_string(&path).expect("a readable page");
        match fill(&text, &blocks) {
            Err(e) => failures.push(format!("{page}: {e}")),
            Ok((filled, names)) => {
                used.extend(names);
                if write && filled != text {
                    std::fs::write(&path, &filled).expect("the page is writable");
                } else if filled != text {
                    failures.push(format!(
                        "{page}: its results differ from docs/results/ (a figure edited by hand, or \
                         records without their pages: docs/results.sh --render)\n{}",
                        first_difference(&text, &filled)
                    ));
                }
            }
        }
    }
    for name in blocks.keys() {
        let times = used.iter().filter(|u| u == name).count();
        if times != 1 {
            failures.push(format!(
                "results block `{name}` appears {times} times in the pages"
            ));
        }
    }
    failures
}

fn first_difference(page: &str, want: &str) -> String {
    let (p, w): (Vec<&str>, Vec<&str>) = (page.lines().collect(), want.lines().collect());
    let n = (0..p.len().max(w.len()))
        .find(|&i| p.get(i) != w.get(i))
        .unwrap_or(0);
    format!(
        "line {}:\n  page:    {}\n  records: {}",
        n + 1,
        p.get(n).unwrap_or(&"(end)"),
        w.get(n).unwrap_or(&"(end)")
    )
}

#[cfg(test)]
mod tests {
    use super::{sig, thousands};

    #[test]
    fn numbers_are_shown_at_their_digits() {
        assert_eq!(sig(0.2575, 4), "0.2575");
        assert_eq!(sig(11.262, 4), "11.26");
        assert_eq!(sig(0.000409, 2), "0.00041");
        assert_eq!(sig(18342.4, 4), "18342");
        assert_eq!(thousands(2653200.0), "2,653,200");
        assert_eq!(thousands(400.0), "400");
    }
}
