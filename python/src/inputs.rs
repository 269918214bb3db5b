//! Designs from Python values. Every key goes through the engine's table and parser (as
//! `--set` and `evaluate`'s input lines do), so a key the engine adds needs nothing here: a
//! number is SI and set as it is, a string or any other value (a list of pairs) is handed to
//! the engine's `KEY=VALUE` parser as text. Broadcasting is the module's (`__init__.py`): it
//! hands over scalars, already broadcast columns, or rows.

use numpy::PyReadonlyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyComplex, PyDict, PyFloat, PyInt, PyList, PyString};
use stickslip_engine::model::{Design, GivenKeys};

pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// Why `v` cannot be a value of `key` (a bool or a complex number would otherwise pass as a
/// real: `True` as 1.0, `1+2j` without its imaginary part), or None.
fn refusal(key: &str, v: &Bound<'_, PyAny>) -> Option<PyErr> {
    let what = if v.is_instance_of::<PyBool>() {
        "a bool"
    } else if v.is_instance_of::<PyComplex>() {
        "a complex number"
    } else {
        return None;
    };
    Some(PyTypeError::new_err(format!(
        "`{key}` must be a real number or a string with a unit, got {what}"
    )))
}

/// Sets `key` of `d` to one Python value; `given` refuses a key given twice under two names.
pub fn set_value(
    d: &mut Design,
    given: &mut GivenKeys,
    key: &str,
    v: &Bound<'_, PyAny>,
) -> PyResult<()> {
    if let Some(e) = refusal(key, v) {
        return Err(e);
    }
    // A NumPy scalar (float32, int64) is a number too: it has `__float__`, a string has not.
    let number = v.is_instance_of::<PyFloat>() || v.is_instance_of::<PyInt>();
    if number || v.hasattr("__float__")? {
        let spec = given.add(key).map_err(value_error)?;
        let x: f64 = v.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "`{key}` must be a real number, got {}",
                type_name(v)
            ))
        })?;
        return spec.set(d, x).map_err(value_error);
    }
    let text = match v.cast::<PyString>() {
        Ok(s) => s.to_cow()?.into_owned(),
        Err(_) => value_text(key, v)?,
    };
    d.apply_assignment_once(&format!("{key}={text}"), given)
        .map_err(value_error)
}

/// A non-string value as the engine's parser reads it: a list (of pairs) as JSON text.
fn value_text(key: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    let json = v.py().import("json")?;
    json.call_method1("dumps", (v,))
        .and_then(|t| t.extract::<String>())
        .map_err(|_| {
            PyTypeError::new_err(format!(
                "`{key}` must be a number or a string with a unit, got {}",
                type_name(v)
            ))
        })
}

fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type()
        .name()
        .map_or_else(|_| "an object".into(), |n| n.to_string())
}

/// `base` with the keys of `overrides` set; errors name the key and the allowed range.
pub fn design_of(base: Design, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Design> {
    let mut d = base;
    let mut given = GivenKeys::default();
    for (k, v) in overrides.into_iter().flat_map(|o| o.iter()) {
        let key: String = k.extract()?;
        set_value(&mut d, &mut given, &key, &v)?;
    }
    d.check_consistency().map_err(value_error)?;
    Ok(d)
}

/// The base design: Table 4, or a dict of keys on top of it.
pub fn base_of(base: Option<&Bound<'_, PyDict>>) -> PyResult<Design> {
    design_of(Design::table4(), base)
}

/// Whether `v` is one value of `key` (a string, or a list the engine's parser takes whole),
/// rather than a sequence of values to broadcast.
#[pyfunction]
pub fn _takes_whole(key: &str, v: &Bound<'_, PyAny>) -> bool {
    let mut d = Design::table4();
    set_value(&mut d, &mut GivenKeys::default(), key, v).is_ok()
}

/// One column of broadcast designs: SI numbers, or values one by one (strings with units).
enum Column<'py> {
    Numbers(PyReadonlyArray1<'py, f64>),
    Values(Vec<Bound<'py, PyAny>>),
}

fn column_of<'py>(v: &Bound<'py, PyAny>) -> PyResult<Column<'py>> {
    if let Ok(a) = v.extract::<PyReadonlyArray1<'py, f64>>() {
        return Ok(Column::Numbers(a));
    }
    let list = v.cast::<PyList>()?;
    Ok(Column::Values(list.iter().collect()))
}

/// Where row `row` of a broadcast of `shape` lies, as NumPy names it: `3`, `(1, 2)`.
fn index_text(shape: &[usize], row: usize) -> String {
    let mut rest = row;
    let mut index: Vec<String> = Vec::new();
    for &n in shape.iter().rev() {
        index.push((rest % n.max(1)).to_string());
        rest /= n.max(1);
    }
    index.reverse();
    match index.len() {
        1 => index.remove(0),
        _ => format!("({})", index.join(", ")),
    }
}

/// The designs of a broadcast: `values` maps keys to a value for every design (set once on
/// `base`) or, for the keys in `columns`, to a column of `shape`'s size (flattened in C
/// order) whose row `i` goes to design `i`. Errors name the key and the index.
pub fn broadcast_designs(
    base: Design,
    values: &Bound<'_, PyDict>,
    columns: &[String],
    shape: &[usize],
) -> PyResult<Vec<Design>> {
    let mut given = GivenKeys::default();
    let mut d = base;
    let mut cols = Vec::new();
    for (k, v) in values.iter() {
        let key: String = k.extract()?;
        if columns.contains(&key) {
            given.add(&key).map_err(value_error)?;
            cols.push((key, column_of(&v)?));
        } else {
            set_value(&mut d, &mut given, &key, &v)?;
        }
    }
    let n: usize = shape.iter().product();
    (0..n)
        .map(|row| {
            let at = |e: PyErr| located(e, &format!("at index {}", index_text(shape, row)));
            let mut design = d;
            for (key, c) in &cols {
                match c {
                    Column::Numbers(a) => {
                        let x = *a
                            .as_array()
                            .get(row)
                            .ok_or_else(|| value_error("short column"))?;
                        design.set(key, x).map_err(value_error).map_err(at)?;
                    }
                    Column::Values(vs) => {
                        let v = vs.get(row).ok_or_else(|| value_error("short column"))?;
                        set_value(&mut design, &mut GivenKeys::default(), key, v).map_err(at)?;
                    }
                }
            }
            design
                .check_consistency()
                .map_err(value_error)
                .map_err(at)?;
            Ok(design)
        })
        .collect()
}

/// `e` with the place (index, row) of the design it is about.
fn located(e: PyErr, place: &str) -> PyErr {
    Python::attach(|py| {
        let text = format!("{place}: {}", e.value(py));
        if e.is_instance_of::<PyTypeError>(py) {
            PyTypeError::new_err(text)
        } else {
            value_error(text)
        }
    })
}

/// The designs of a list of dicts, each on `base`; errors name the row.
pub fn row_designs(base: Design, rows: &Bound<'_, PyList>) -> PyResult<Vec<Design>> {
    rows.iter()
        .enumerate()
        .map(|(i, row)| {
            let dict = row.cast::<PyDict>().map_err(|_| {
                PyTypeError::new_err(format!("row {i}: a design must be a dict of keys"))
            })?;
            design_of(base, Some(dict)).map_err(|e| located(e, &format!("row {i}")))
        })
        .collect()
}
