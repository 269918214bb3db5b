//! `stickslip._stickslip`: the engine as a Python module. Designs are dicts of preset keys
//! (SI numbers, or strings with a unit of the key as the command line takes them); results are
//! flat NumPy arrays that the module (`__init__.py`) shapes. Every long call runs without the
//! GIL on a worker thread, through the same functions as the command line (so the numbers are
//! the same bit for bit), and Ctrl-C cancels it within a poll ([`interrupt`]).

mod inputs;
mod interrupt;
mod optimize;

use inputs::{base_of, value_error};
use interrupt::{flag, interruptible};
use numpy::IntoPyArray;
use pyo3::exceptions::{PyFileNotFoundError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;
use std::sync::atomic::Ordering;
use stickslip_engine::dynamics::{CancelFlag, Start};
use stickslip_engine::figures::{Fig, FIGURES};
use stickslip_engine::metrics::{evaluate_cancellable, EvalError, Evaluation};
use stickslip_engine::model::{preset as presets, spec_or_error, Design, Named, PARAMS};

/// A design as a dict of every preset key (SI).
fn design_dict<'py>(py: Python<'py>, d: &Design) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for p in PARAMS {
        if let Some(v) = p.get(d) {
            out.set_item(p.key, v)?;
        }
    }
    Ok(out)
}

/// Evaluates designs in parallel, interruptibly; results in input order. Once cancelled, the
/// designs not yet started are not started (None), so a long batch stops at once.
fn run_all(py: Python<'_>, designs: Vec<Design>) -> PyResult<Vec<Result<Evaluation, EvalError>>> {
    let cancel = flag();
    let c = cancel.clone();
    let results = interruptible(py, &cancel, move |_| {
        designs
            .par_iter()
            .map(|d| (!c.load(Ordering::Relaxed)).then(|| evaluate_cancellable(d, &c)))
            .collect::<Option<Vec<_>>>()
    })?;
    results.ok_or_else(|| PyRuntimeError::new_err("the evaluation was cancelled"))
}

/// The figures of many evaluations as flat NumPy arrays; a failed one has NaN figures and its
/// error (a list, None where it succeeded).
fn results_dict<'py>(
    py: Python<'py>,
    results: &[Result<Evaluation, EvalError>],
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for f in FIGURES {
        let column: Vec<f64> = results
            .iter()
            .map(|r| r.as_ref().map_or(f64::NAN, |e| f.of(e)))
            .collect();
        out.set_item(f.key, column.into_pyarray(py))?;
    }
    let flag = |pick: fn(&Evaluation) -> bool| -> Vec<bool> {
        results.iter().map(|r| r.as_ref().is_ok_and(pick)).collect()
    };
    out.set_item(Fig::Separated.key(), flag(|e| e.separated).into_pyarray(py))?;
    out.set_item("settled", flag(|e| e.settled).into_pyarray(py))?;
    let periods: Vec<u64> = results
        .iter()
        .map(|r| r.as_ref().map_or(0, |e| e.settle_periods))
        .collect();
    out.set_item("settle_periods", periods.into_pyarray(py))?;
    let errors: Vec<Option<String>> = results
        .iter()
        .map(|r| r.as_ref().err().map(|e| e.to_string()))
        .collect();
    out.set_item("error", PyList::new(py, errors)?)?;
    Ok(out)
}

/// Evaluates a broadcast on `base`: `values` maps keys to a value, or for the keys in
/// `columns` to a flat float64 array or list of `shape`'s size; flat results in C order.
#[pyfunction]
#[pyo3(signature = (values, columns, shape, base=None))]
fn evaluate_columns<'py>(
    py: Python<'py>,
    values: &Bound<'py, PyDict>,
    columns: Vec<String>,
    shape: Vec<usize>,
    base: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let designs = inputs::broadcast_designs(base_of(base)?, values, &columns, &shape)?;
    let results = run_all(py, designs)?;
    results_dict(py, &results)
}

/// Evaluates a list of design dicts, each on `base`.
#[pyfunction]
#[pyo3(signature = (rows, base=None))]
fn evaluate_rows<'py>(
    py: Python<'py>,
    rows: &Bound<'py, PyList>,
    base: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let designs = inputs::row_designs(base_of(base)?, rows)?;
    let results = run_all(py, designs)?;
    results_dict(py, &results)
}

/// One design's figures and energy balance as a dict; an evaluation that fails (unsettled,
/// non-finite, energy balance open) raises RuntimeError with the reason.
#[pyfunction]
#[pyo3(signature = (design=None))]
fn simulate<'py>(
    py: Python<'py>,
    design: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = base_of(design)?;
    let cancel = flag();
    let c = cancel.clone();
    let e = interruptible(py, &cancel, move |_| evaluate_cancellable(&d, &c))?
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let out = PyDict::new(py);
    for f in FIGURES {
        out.set_item(f.key, f.of(&e))?;
    }
    out.set_item(Fig::Separated.key(), e.separated)?;
    out.set_item("settle_periods", e.settle_periods)?;
    out.set_item("orbit_periods", e.orbit_periods)?;
    out.set_item("window_seconds", e.window_seconds)?;
    let energy = PyDict::new(py);
    let b = &e.energy;
    for (k, v) in [
        ("input_horizontal", b.input_horizontal),
        ("input_vertical", b.input_vertical),
        ("friction_main", b.friction_main),
        ("friction_aux", b.friction_aux),
        ("damper", b.damper),
        ("stored_change", b.stored_change),
        ("residual", b.residual),
    ] {
        energy.set_item(k, v)?;
    }
    out.set_item("energy_per_window", energy)?;
    Ok(out)
}

/// The samples of a time response, stopping early once `cancel` is set.
fn trace_samples(
    d: &Design,
    start: Start,
    duration: f64,
    rate: f64,
    cancel: &CancelFlag,
) -> Result<Vec<stickslip_engine::trace::Sample>, String> {
    stickslip_engine::trace::samples(d, start, duration, rate)
        .take_while(|_| !cancel.load(Ordering::Relaxed))
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())
}

/// The time response from rest (`start="rest"`) or from the steady guess
/// (`start="steady_guess"`): arrays t (s), x, u, v (m), x_dot, u_dot (m/s), normal_force (N),
/// main_contact and aux_contact (names).
#[pyfunction]
#[pyo3(signature = (design=None, duration=3e-3, rate=1e6, start="rest"))]
fn trace<'py>(
    py: Python<'py>,
    design: Option<&Bound<'py, PyDict>>,
    duration: f64,
    rate: f64,
    start: &str,
) -> PyResult<Bound<'py, PyDict>> {
    use stickslip_engine::trace::{contact_name, Sample};
    let d = base_of(design)?;
    let start = match start {
        "rest" => Start::Rest,
        "steady_guess" => Start::SteadyGuess,
        other => {
            return Err(value_error(format!(
                "start `{other}`: allowed `rest`, `steady_guess`"
            )))
        }
    };
    let count = duration * rate;
    if !(duration > 0.0 && rate > 0.0 && count.is_finite() && count <= 1e8) {
        return Err(value_error(
            "duration (s) and rate (Hz) must be positive, with at most 1e8 samples",
        ));
    }
    let cancel = flag();
    let c = cancel.clone();
    let samples = interruptible(py, &cancel, move |_| {
        trace_samples(&d, start, duration, rate, &c)
    })?
    .map_err(PyRuntimeError::new_err)?;
    let out = PyDict::new(py);
    let column = |f: fn(&Sample) -> f64| -> Vec<f64> { samples.iter().map(f).collect() };
    for (key, f) in [
        ("t", (|s| s.t) as fn(&Sample) -> f64),
        ("x", |s| s.x),
        ("u", |s| s.u),
        ("v", |s| s.v),
        ("x_dot", |s| s.x_dot),
        ("u_dot", |s| s.u_dot),
        ("normal_force", |s| s.normal_force),
    ] {
        out.set_item(key, column(f).into_pyarray(py))?;
    }
    let names =
        |f: fn(&Sample) -> &'static str| -> Vec<&'static str> { samples.iter().map(f).collect() };
    out.set_item("main_contact", names(|s| contact_name(s.main_contact)))?;
    out.set_item("aux_contact", names(|s| contact_name(s.aux_contact)))?;
    Ok(out)
}

/// A named design of the paper (`table1`, `table4`, `prototype`) as a dict of preset keys.
#[pyfunction]
fn preset<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
    let which = match name {
        "table1" => Named::Table1,
        "table4" => Named::Table4,
        "prototype" => Named::Prototype,
        other => {
            return Err(value_error(format!(
                "unknown preset `{other}`; allowed: table1, table4, prototype"
            )))
        }
    };
    design_dict(py, &Design::named(which))
}

/// A preset file as a dict of preset keys (SI); errors name the file, line and key, and a file
/// that is not there is a FileNotFoundError.
#[pyfunction]
fn load_preset<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let d = presets::load(&path).map_err(|e| missing_or(&path, e.to_string()))?;
    design_dict(py, &d)
}

/// FileNotFoundError when `path` is not there, else ValueError, with `message`.
fn missing_or(path: &std::path::Path, message: String) -> PyErr {
    match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
        _ => value_error(message),
    }
}

/// The parameter table: one dict per key (key, section, label, unit, min, max, kind, doc).
#[pyfunction]
fn keys<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
    let rows = PARAMS
        .iter()
        .map(|p| {
            let row = PyDict::new(py);
            row.set_item("key", p.key)?;
            row.set_item("section", p.section.name())?;
            row.set_item("label", p.label)?;
            row.set_item("unit", p.unit)?;
            row.set_item("min", p.min)?;
            row.set_item("max", p.max)?;
            row.set_item("kind", format!("{:?}", p.kind).to_lowercase())?;
            row.set_item("doc", p.doc)?;
            Ok(row)
        })
        .collect::<PyResult<Vec<_>>>()?;
    PyList::new(py, rows)
}

/// The figure table: one dict per figure (key, alias, label, unit in SI, doc), whence the
/// module's docstrings take their units.
#[pyfunction]
fn figures<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
    let rows = FIGURES
        .iter()
        .map(|f| {
            let row = PyDict::new(py);
            row.set_item("key", f.key)?;
            row.set_item("alias", f.alias)?;
            row.set_item("label", f.label)?;
            row.set_item("unit", f.quantity.si())?;
            row.set_item("doc", f.doc)?;
            Ok(row)
        })
        .collect::<PyResult<Vec<_>>>()?;
    PyList::new(py, rows)
}

/// Refuses a key `stickslip sweep --key` refuses: only design keys ([robot], [drive]) sweep.
#[pyfunction]
fn check_sweep_key(key: &str) -> PyResult<()> {
    let s = spec_or_error(key).map_err(value_error)?;
    if !s.section.is_design() {
        return Err(value_error(format!(
            "sweep key `{key}`: only [robot] and [drive] keys can be swept"
        )));
    }
    Ok(())
}

/// Fits the `free` keys of `base` to measured data (`stickslip fit`): `data` is the CSV text or a
/// path to it; `bounds` maps keys to (lo, hi). Returns the report as JSON text (the module's
/// `fit` parses it into a dict); bad data raise ValueError naming row and column.
#[pyfunction]
#[pyo3(signature = (data, free, bounds=None, base=None, seed=1, max_evaluations=None))]
fn fit_json(
    py: Python<'_>,
    data: &str,
    free: Vec<String>,
    bounds: Option<std::collections::BTreeMap<String, (f64, f64)>>,
    base: Option<&Bound<'_, PyDict>>,
    seed: u64,
    max_evaluations: Option<u64>,
) -> PyResult<String> {
    use stickslip_design::fit;
    let base = base_of(base)?;
    let (text, name) = if data.contains('\n') {
        (data.to_string(), "<data>".to_string())
    } else {
        let path = std::path::Path::new(data);
        let bytes = stickslip_engine::files::read_file(path)
            .map_err(|e| missing_or(path, format!("{data}: {e}")))?;
        let text =
            String::from_utf8(bytes).map_err(|_| value_error(format!("{data}: not UTF-8 text")))?;
        (text, data.to_string())
    };
    let dataset = fit::data::read(&text, &name, &base).map_err(value_error)?;
    let bounds: Vec<String> = bounds
        .unwrap_or_default()
        .into_iter()
        .map(|(k, (lo, hi))| format!("{k}={lo:?}..{hi:?}"))
        .collect();
    let free = fit::free_parameters(&free, &bounds, &dataset).map_err(value_error)?;
    fit::check_counts(&dataset, &free).map_err(value_error)?;
    let mut settings = fit::Settings::for_parameters(free.len(), seed);
    if let Some(n) = max_evaluations {
        let least = fit::Settings::least_evaluations(free.len(), dataset.rows.len());
        if n < least {
            return Err(value_error(format!(
                "max_evaluations {n}: a fit needs at least {least} (one point and its Jacobian: {} points of {} rows)",
                1 + 2 * free.len(),
                dataset.rows.len()
            )));
        }
        settings.max_evaluations = Some(n);
    }
    let cancel = flag();
    let c = cancel.clone();
    let result = interruptible(py, &cancel, |_| {
        fit::fit_cancellable(&base, &dataset, &free, &settings, &c)
    })?;
    let found = result.map_err(|e| PyRuntimeError::new_err(format!("fit failed: {e}")))?;
    Ok(serde_json::Value::Object(fit::output::report_json(&dataset, &found)).to_string())
}

#[pymodule]
fn _stickslip(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // The NumPy C API is looked up on the first array made; made first inside a call that a
    // Ctrl-C interrupted, the lookup itself would fail (a panic). Looked up here, it never is.
    let _ = numpy::PyArray1::<f64>::zeros(m.py(), 0, false);
    let _ = vec![0.0f64].into_pyarray(m.py());
    m.add_function(wrap_pyfunction!(evaluate_columns, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_rows, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(trace, m)?)?;
    m.add_function(wrap_pyfunction!(preset, m)?)?;
    m.add_function(wrap_pyfunction!(load_preset, m)?)?;
    m.add_function(wrap_pyfunction!(keys, m)?)?;
    m.add_function(wrap_pyfunction!(figures, m)?)?;
    m.add_function(wrap_pyfunction!(check_sweep_key, m)?)?;
    m.add_function(wrap_pyfunction!(inputs::_takes_whole, m)?)?;
    m.add_function(wrap_pyfunction!(optimize::optimize, m)?)?;
    m.add_function(wrap_pyfunction!(fit_json, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
