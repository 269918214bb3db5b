//! `stickslip fit --data measured.csv --free friction_coefficient,damping`: the model
//! parameters that explain measured figures, with standard errors (docs/fit.md).

use super::{is_stdio, write_stdout, DesignArgs, InputError, STDIN_NAME};
use crate::files::{self, commit_all, AtomicFile};
use crate::fit::data::{self, Dataset};
use crate::fit::{self, output, svg, Fit, Free, Settings};
use crate::model::text::cut;
use crate::model::Design;
use anyhow::Context;
use serde_json::{json, Value};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Options of `fit`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// Measured data: CSV with a header of preset keys and measured figures, `-` for stdin.
    #[arg(long, value_name = "FILE")]
    data: PathBuf,
    /// The preset keys to fit, comma-separated (e.g. friction_coefficient,damping).
    #[arg(long, value_delimiter = ',', required = true, value_name = "KEY,...")]
    free: Vec<String>,
    /// Bounds of a free key, e.g. `--bounds damping=50..500` (units allowed); default its range.
    #[arg(long = "bounds", value_name = "KEY=LO..HI")]
    bounds: Vec<String>,
    #[command(flatten)]
    design: DesignArgs,
    /// Folder for fitted.toml, residuals.csv and fit.svg.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Seed of the starts' Latin hypercube.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Stop after this many simulator evaluations (one row at one point each) with the best fit
    /// so far, exit 1 (default: the most the search can spend, docs/fit.md).
    #[arg(long, value_name = "N")]
    max_evaluations: Option<u64>,
    /// Print the report as one JSON object.
    #[arg(long)]
    json: bool,
}

/// The data's text (at most [`files::READ_LIMIT`] bytes) and the name messages give it.
fn data_text(path: &Path) -> Result<(String, String), InputError> {
    let (name, bytes) = if is_stdio(path) {
        let bytes = files::read_limited(std::io::stdin().lock())
            .map_err(|e| InputError(format!("{STDIN_NAME}: cannot read: {e}")))?;
        (STDIN_NAME.to_string(), bytes)
    } else {
        let name = path.display().to_string();
        let bytes = files::read_file(path)
            .map_err(|e| InputError(format!("{}: cannot read: {e}", cut(&name))))?;
        (name, bytes)
    };
    let text = String::from_utf8(bytes)
        .map_err(|_| InputError(format!("{}: not UTF-8 text", cut(&name))))?;
    Ok((text, name))
}

pub(super) fn run(args: &Args) -> anyhow::Result<ExitCode> {
    if is_stdio(&args.data) && args.design.preset.as_deref().is_some_and(is_stdio) {
        return Err(
            InputError("--data - and --preset -: only one can come from stdin".into()).into(),
        );
    }
    if let Some(out) = &args.out {
        super::check_out_folder(out)?;
    }
    let base = args.design.design()?;
    let (text, name) = data_text(&args.data)?;
    let input = |e: fit::FitError| InputError(e.to_string());
    let data = data::read(&text, &name, &base).map_err(input)?;
    let free = fit::free_parameters(&args.free, &args.bounds, &data).map_err(input)?;
    fit::check_counts(&data, &free).map_err(input)?;
    let settings = settings(args, &data, &free)?;
    let _lock = args.out.as_deref().map(super::lock::hold).transpose()?;
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {pos} evaluations {per_sec}")
            .expect("valid template"),
    );
    let started = Instant::now();
    let result = fit::fit(&base, &data, &free, &settings, &|n| bar.inc(n));
    bar.finish_and_clear();
    let fit = result.map_err(|e| anyhow::anyhow!("fit failed: {e}"))?;
    let seconds = started.elapsed().as_secs_f64();
    let written = match &args.out {
        Some(dir) => write_outputs(dir, &base, &data, &free, &fit)?,
        None => Vec::new(),
    };
    let report = if args.json {
        let mut o = crate::fit::output::report_json(&data, &fit);
        o.insert("seconds".into(), json!(seconds));
        format!("{}\n", Value::Object(o))
    } else {
        report_text(&base, &data, &free, &fit, seconds, &written)
    };
    write_stdout(&report)?;
    if !fit.solution.converged {
        anyhow::bail!(
            "fit stopped at its budget of {} evaluations (--max-evaluations) before converging; \
             {} the best fit so far",
            fit.solution.budget,
            if written.is_empty() {
                "the report holds"
            } else {
                "the report and the files hold"
            }
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The search's settings, with `--max-evaluations` checked: at least one point and its
/// Jacobian.
fn settings(args: &Args, data: &Dataset, free: &[Free]) -> Result<Settings, InputError> {
    let mut settings = Settings::for_parameters(free.len(), args.seed);
    if let Some(n) = args.max_evaluations {
        let least = Settings::least_evaluations(free.len(), data.rows.len());
        if n < least {
            return Err(InputError(format!(
                "--max-evaluations {n}: a fit needs at least {least} (one point and its \
                 Jacobian: {} points of {} rows)",
                1 + 2 * free.len(),
                data.rows.len()
            )));
        }
        settings.max_evaluations = Some(n);
    }
    Ok(settings)
}

/// Writes the three files as one set (all or none).
fn write_outputs(
    dir: &Path,
    base: &Design,
    data: &Dataset,
    free: &[Free],
    fit: &Fit,
) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let contents = [
        ("fitted.toml", output::fitted_toml(base, data, free, fit)),
        ("residuals.csv", output::residuals_csv(data, fit)),
        (
            "fit.svg",
            svg::fit_svg(&output::plot(data, base, free, fit)),
        ),
    ];
    let mut files = Vec::new();
    for (file, text) in &contents {
        let mut f = AtomicFile::create(&dir.join(file))?;
        f.write_all(text.as_bytes()).map_err(|e| f.error(e))?;
        files.push(f);
    }
    let paths = files.iter().map(|f| f.path().to_path_buf()).collect();
    commit_all(files)?;
    Ok(paths)
}

fn report_text(
    base: &Design,
    data: &Dataset,
    free: &[Free],
    fit: &Fit,
    seconds: f64,
    written: &[PathBuf],
) -> String {
    let s = &fit.statistics;
    let measured: Vec<&str> = data.measured.iter().map(|m| m.figure.key).collect();
    let weights = if s.sd_given {
        "weighted by their sd"
    } else {
        "equal weights, scatter from the residuals"
    };
    let mut out = vec![format!(
        "fit to {} rows of {} ({}; {weights}): {} evaluations in {seconds:.2} s",
        data.rows.len(),
        cut(&data.source_name),
        measured.join(", "),
        fit.solution.evaluations
    )];
    out.extend(parameter_lines(base, free, fit));
    out.push(figures_line(s, free.len()));
    out.extend(s.warnings.iter().map(|w| format!("warning: {w}")));
    if !written.is_empty() {
        let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
        out.push(format!("wrote {}", names.join(", ")));
    }
    out.push(String::new());
    out.join("\n")
}

/// The table of fitted values and the correlations of each pair.
fn parameter_lines(base: &Design, free: &[Free], fit: &Fit) -> Vec<String> {
    let s = &fit.statistics;
    let mut out = vec![format!(
        "{:<22} {:<20} {:<20} prior",
        "parameter", "value", "standard error"
    )];
    for (p, f) in s.parameters.iter().zip(free) {
        let se = p
            .standard_error
            .map_or("undetermined".into(), |e| f.spec.show(e));
        let prior = f.spec.get(base).map_or("unset".into(), |v| f.spec.show(v));
        let bound = if p.at_bound { "  (on a bound)" } else { "" };
        let value = f.spec.show(p.value);
        out.push(format!("{:<22} {value:<20} {se:<20} {prior}{bound}", p.key));
    }
    for i in 0..free.len() {
        for j in i + 1..free.len() {
            let c = s.correlation[i][j].map_or("undefined".into(), |c| format!("{c:.3}"));
            let (a, b) = (free[i].spec.key, free[j].spec.key);
            out.push(format!("correlation {a} / {b}: {c}"));
        }
    }
    out
}

/// χ², reduced χ², rms and R² in one line.
fn figures_line(s: &crate::fit::Statistics, p: usize) -> String {
    let opt = |v: Option<f64>, d: usize| v.map_or("undefined".into(), |v| format!("{v:.d$}"));
    // Without sds χ² is in the figure's SI unit squared (1e-10 for v̄), so it is shown in e form.
    let (chi2, reduced, rms) = if s.sd_given {
        (
            format!("{:.4}", s.chi2),
            opt(s.reduced_chi2, 4),
            format!("{:.4} sd", s.rms),
        )
    } else {
        let e = |v: Option<f64>| v.map_or("undefined".into(), |v| format!("{v:.4e}"));
        (
            e(Some(s.chi2)),
            e(s.reduced_chi2),
            format!("{:.4e} (SI)", s.rms),
        )
    };
    format!(
        "chi2 {chi2}, reduced chi2 {reduced} ({} degrees of freedom), rms residual {rms}, R2 {}",
        s.residual_count.saturating_sub(p),
        opt(s.r2, 6)
    )
}
