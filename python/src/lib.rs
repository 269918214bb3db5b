//! `stickslip._stickslip`: the engine as a Python module. Designs are dicts of preset keys
//! (SI numbers, or strings with a unit of the key as the command line takes them); results are
//! dicts of NumPy arrays. Evaluations run in parallel on rayon with the GIL released, through
//! the same functions as `stickslip evaluate`, so the numbers are the same bit for bit.

use numpy::IntoPyArray;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use rayon::prelude::*;
use stickslip_engine::dynamics::Start;
use stickslip_engine::figures::Fig;
use stickslip_engine::figures::FIGURES;
use stickslip_engine::metrics::{evaluate as evaluate_one, EvalError, Evaluation};
use stickslip_engine::model::{preset as presets, Design, GivenKeys, Named, PARAMS};

fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// One value of a design dict: a number (SI) or a string with a unit of the key.
fn value_of(key: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    let s = stickslip_engine::model::spec_or_error(key).map_err(|e| value_error(e.to_string()))?;
    if let Ok(text) = v.cast::<PyString>() {
        return s.parse(&text.to_cow()?).map_err(value_error);
    }
    v.extract::<f64>().map_err(|_| {
        value_error(format!(
            "`{key}` must be a number or a string with a unit ({})",
            s.quantity.units_text()
        ))
    })
}

/// `base` with the keys of `overrides` set; errors name the key and the allowed range.
fn design_of(base: Design, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Design> {
    let mut d = base;
    let mut given = GivenKeys::default();
    for (k, v) in overrides.into_iter().flat_map(|o| o.iter()) {
        let key: String = k.extract()?;
        given.add(&key).map_err(value_error)?;
        let value = value_of(&key, &v)?;
        d.set(&key, value).map_err(value_error)?;
    }
    d.check_consistency().map_err(value_error)?;
    Ok(d)
}

/// A column of `designs`: a scalar (broadcast) or a sequence of values.
enum Column {
    Scalar(f64),
    Values(Vec<f64>),
}

fn column_of(key: &str, v: &Bound<'_, PyAny>) -> PyResult<Column> {
    if v.cast::<PyString>().is_ok() || v.extract::<f64>().is_ok() {
        return Ok(Column::Scalar(value_of(key, v)?));
    }
    let items: Vec<Bound<'_, PyAny>> = v
        .try_iter()
        .map_err(|_| value_error(format!("`{key}` must be a number, a string or a sequence")))?
        .collect::<PyResult<_>>()?;
    let values = items
        .iter()
        .map(|x| value_of(key, x))
        .collect::<PyResult<_>>()?;
    Ok(Column::Values(values))
}

/// The designs of a dict of columns, on `base`; every sequence must have the same length.
fn designs_of(base: Design, designs: &Bound<'_, PyDict>) -> PyResult<Vec<Design>> {
    let mut columns = Vec::new();
    let mut given = GivenKeys::default();
    for (k, v) in designs.iter() {
        let key: String = k.extract()?;
        given.add(&key).map_err(value_error)?;
        columns.push((key.clone(), column_of(&key, &v)?));
    }
    let lengths: Vec<usize> = columns
        .iter()
        .filter_map(|(_, c)| match c {
            Column::Values(v) => Some(v.len()),
            Column::Scalar(_) => None,
        })
        .collect();
    let n = lengths.first().copied().unwrap_or(1);
    if lengths.iter().any(|&l| l != n) {
        return Err(value_error(format!(
            "the design columns have different lengths: {lengths:?}"
        )));
    }
    (0..n)
        .map(|row| {
            let mut d = base;
            for (key, c) in &columns {
                let v = match c {
                    Column::Scalar(v) => *v,
                    Column::Values(vs) => vs[row],
                };
                d.set(key, v)
                    .map_err(|e| value_error(format!("row {row}: {e}")))?;
            }
            d.check_consistency()
                .map_err(|e| value_error(format!("row {row}: {e}")))?;
            Ok(d)
        })
        .collect()
}

/// The base design: Table 4, or a dict of keys on top of it.
fn base_of(base: Option<&Bound<'_, PyDict>>) -> PyResult<Design> {
    design_of(Design::table4(), base)
}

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

/// Evaluates designs in parallel without the GIL; results in input order.
fn run_all(py: Python<'_>, designs: Vec<Design>) -> Vec<Result<Evaluation, EvalError>> {
    py.detach(move || designs.par_iter().map(evaluate_one).collect())
}

/// The figures of many evaluations as NumPy arrays; a failed one has NaN figures and its error.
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

/// Evaluates designs: `designs` maps preset keys to scalars or equal-length sequences (on top
/// of `base`, itself a dict on top of Table 4); returns a dict of arrays, one per figure, plus
/// `separated`, `settled`, `settle_periods` and `error` (None where the evaluation succeeded).
#[pyfunction]
#[pyo3(signature = (designs, base=None))]
fn evaluate<'py>(
    py: Python<'py>,
    designs: &Bound<'py, PyDict>,
    base: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let designs = designs_of(base_of(base)?, designs)?;
    let results = run_all(py, designs);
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
    let e = py
        .detach(move || evaluate_one(&d))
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
            "duration and rate must be positive, with at most 1e8 samples",
        ));
    }
    let samples = py
        .detach(move || stickslip_engine::trace::time_response(&d, start, duration, rate))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let out = PyDict::new(py);
    let column = |f: fn(&stickslip_engine::trace::Sample) -> f64| -> Vec<f64> {
        samples.iter().map(f).collect()
    };
    out.set_item("t", column(|s| s.t).into_pyarray(py))?;
    out.set_item("x", column(|s| s.x).into_pyarray(py))?;
    out.set_item("u", column(|s| s.u).into_pyarray(py))?;
    out.set_item("v", column(|s| s.v).into_pyarray(py))?;
    out.set_item("x_dot", column(|s| s.x_dot).into_pyarray(py))?;
    out.set_item("u_dot", column(|s| s.u_dot).into_pyarray(py))?;
    out.set_item("normal_force", column(|s| s.normal_force).into_pyarray(py))?;
    let names = |f: fn(&stickslip_engine::trace::Sample) -> &'static str| -> Vec<&'static str> {
        samples.iter().map(f).collect()
    };
    out.set_item(
        "main_contact",
        names(|s| stickslip_engine::trace::contact_name(s.main_contact)),
    )?;
    out.set_item(
        "aux_contact",
        names(|s| stickslip_engine::trace::contact_name(s.aux_contact)),
    )?;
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

/// A preset file as a dict of preset keys (SI); errors name the file, line and key.
#[pyfunction]
fn load_preset<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let d = presets::load(&path).map_err(|e| value_error(e.to_string()))?;
    design_dict(py, &d)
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

mod optimize;

/// Fits the `free` keys of `base` to measured data (`stickslip fit`): `data` is the CSV text or a
/// path to it; `bounds` maps keys to (lo, hi). Returns the report as JSON text (the module's
/// `fit` parses it into a dict); bad data raise ValueError naming row and column.
#[pyfunction]
#[pyo3(signature = (data, free, bounds=None, base=None, seed=1))]
fn fit_json(
    py: Python<'_>,
    data: &str,
    free: Vec<String>,
    bounds: Option<std::collections::BTreeMap<String, (f64, f64)>>,
    base: Option<&Bound<'_, PyDict>>,
    seed: u64,
) -> PyResult<String> {
    use stickslip_design::fit;
    let base = base_of(base)?;
    let (text, name) = if data.contains('\n') {
        (data.to_string(), "<data>".to_string())
    } else {
        let bytes = stickslip_engine::files::read_file(std::path::Path::new(data))
            .map_err(|e| value_error(format!("{data}: {e}")))?;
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
    let settings = fit::Settings::for_parameters(free.len(), seed);
    let result = py.detach(|| fit::fit(&base, &dataset, &free, &settings, &|_| {}));
    let found = result.map_err(|e| PyRuntimeError::new_err(format!("fit failed: {e}")))?;
    Ok(serde_json::Value::Object(fit::output::report_json(&dataset, &found)).to_string())
}

#[pymodule]
fn _stickslip(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(trace, m)?)?;
    m.add_function(wrap_pyfunction!(preset, m)?)?;
    m.add_function(wrap_pyfunction!(load_preset, m)?)?;
    m.add_function(wrap_pyfunction!(keys, m)?)?;
    m.add_function(wrap_pyfunction!(optimize::optimize, m)?)?;
    m.add_function(wrap_pyfunction!(fit_json, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
