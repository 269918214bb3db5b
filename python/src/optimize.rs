//! `optimize`: NSGA-II over a study through the executor, on a worker thread without the GIL,
//! with a Python callback each generation (an observer, run on the calling thread) and Ctrl-C
//! cancelling the generation under way (KeyboardInterrupt within a poll).

use super::design_dict;
use crate::inputs::{base_of, value_error};
use crate::interrupt::{flag, interruptible, Courier};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::sync::Arc;
use stickslip_design::study::{
    check_settings, nsga2_settings, Constraint, Objective, Study, StudyError, StudyProblem,
    Variable,
};
use stickslip_engine::Design;
use stickslip_nsga2::{Nsga2, ObserverError, Problem, RunError, Settings, Snapshot, Until};

/// A study from Python: None (the default), a formulation name, or a dict with `variables`
/// ({key: (lo, hi)}), `objectives`, `constraints` (lists of strings), `allow_separation`,
/// `select`; absent entries keep the default study's.
fn study_of(base: &Design, study: Option<&Bound<'_, PyAny>>) -> PyResult<Study> {
    let Some(study) = study else {
        return Ok(Study::constrained(base));
    };
    if let Ok(name) = study.cast::<PyString>() {
        return Study::named(&name.to_cow()?, base).map_err(value_error);
    }
    let dict = study
        .cast::<PyDict>()
        .map_err(|_| value_error("study must be None, a formulation name or a dict"))?;
    let mut s = Study::constrained(base);
    for (k, v) in dict.iter() {
        let key: String = k.extract()?;
        set_part(&mut s, &key, &v)?;
    }
    s.check().map_err(value_error)?;
    Ok(s)
}

fn set_part(s: &mut Study, key: &str, v: &Bound<'_, PyAny>) -> PyResult<()> {
    let texts = |v: &Bound<'_, PyAny>| v.extract::<Vec<String>>();
    match key {
        "variables" => {
            let vars: Vec<(String, (f64, f64))> = v.extract::<std::collections::BTreeMap<String, (f64, f64)>>().map(|m| m.into_iter().collect()).or_else(|_| v.extract::<Vec<(String, (f64, f64))>>())?;
            s.variables = vars
                .into_iter()
                .map(|(k, (lo, hi))| Variable::new(&k, lo, hi))
                .collect::<Result<_, _>>()
                .map_err(value_error)?;
        }
        "objectives" => s.objectives = parse_all(&texts(v)?, Objective::parse)?,
        "constraints" => s.constraints = parse_all(&texts(v)?, Constraint::parse)?,
        "allow_separation" => s.allow_separation = v.extract()?,
        "select" => s.select = Some(Objective::parse(&v.extract::<String>()?).map_err(value_error)?),
        other => {
            return Err(value_error(format!(
                "unknown study entry `{other}`; allowed: variables, objectives, constraints, allow_separation, select"
            )))
        }
    }
    Ok(())
}

fn parse_all<T>(texts: &[String], parse: fn(&str) -> Result<T, StudyError>) -> PyResult<Vec<T>> {
    texts
        .iter()
        .map(|t| parse(t).map_err(|e| value_error(e.to_string())))
        .collect()
}

/// The final population as columns (variables, objectives as minimised, figures, feasible,
/// rank), the study's ranking of acceptable first-front members, and the selected design.
fn result<'py>(
    py: Python<'py>,
    engine: &Nsga2,
    problem: &StudyProblem,
) -> PyResult<Bound<'py, PyDict>> {
    let pop = engine.population();
    let front = PyDict::new(py);
    let column = |f: &dyn Fn(&stickslip_nsga2::Individual) -> f64| -> Vec<f64> {
        pop.iter().map(f).collect()
    };
    for (i, name) in problem.variable_names().iter().enumerate() {
        front.set_item(name, column(&|m| m.x[i]).into_pyarray(py))?;
    }
    for (i, name) in problem.objective_names().iter().enumerate() {
        front.set_item(name, column(&|m| m.outcome.objectives[i]).into_pyarray(py))?;
    }
    for (i, name) in problem.extra_names().iter().enumerate() {
        front.set_item(name, column(&|m| m.outcome.extra[i]).into_pyarray(py))?;
    }
    front.set_item(
        "violation",
        column(&|m| m.outcome.violation).into_pyarray(py),
    )?;
    let feasible: Vec<bool> = pop.iter().map(|m| m.feasible()).collect();
    front.set_item("feasible", feasible.into_pyarray(py))?;
    let rank: Vec<u64> = pop.iter().map(|m| m.rank as u64).collect();
    front.set_item("rank", rank.into_pyarray(py))?;
    let ranked = problem.ranked(pop);
    let out = PyDict::new(py);
    out.set_item("population", front)?;
    out.set_item("ranked", ranked.clone().into_pyarray(py))?;
    let selected = match ranked.first() {
        Some(&best) => Some(design_dict(
            py,
            &problem.design(&pop[best].x).map_err(value_error)?,
        )?),
        None => None,
    };
    out.set_item("selected", selected)?;
    out.set_item("generations", engine.generation())?;
    out.set_item("evaluations", engine.evaluations())?;
    Ok(out)
}

/// What a callback is told of a generation (the snapshot, in plain values for the thread).
struct Seen {
    generation: u64,
    evaluations: u64,
    feasible: usize,
    hypervolume: f64,
}

fn snapshot_dict<'py>(py: Python<'py>, s: &Seen) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("generation", s.generation)?;
    out.set_item("evaluations", s.evaluations)?;
    out.set_item("feasible", s.feasible)?;
    out.set_item("hypervolume", s.hypervolume)?;
    Ok(out)
}

/// The observer that hands each generation to `callback` on the calling thread.
fn callback_observer<T>(
    courier: &Courier<T>,
    callback: Option<Arc<Py<PyAny>>>,
) -> impl FnMut(&Snapshot) -> Result<(), ObserverError> + '_ {
    move |s: &Snapshot| {
        let Some(cb) = &callback else { return Ok(()) };
        let seen = Seen {
            generation: s.generation,
            evaluations: s.evaluations,
            feasible: s.feasible,
            hypervolume: s.hypervolume,
        };
        let cb = Arc::clone(cb);
        courier
            .call(Box::new(move |py| {
                let snap = snapshot_dict(py, &seen)?;
                cb.call1(py, (seen.generation, snap)).map(drop)
            }))
            .map_err(|e| Box::new(e) as ObserverError)
    }
}

/// Runs NSGA-II on a study around `base` (a dict on top of Table 4); `callback(generation,
/// snapshot)` after each generation. Ctrl-C raises KeyboardInterrupt within a poll.
#[pyfunction]
#[pyo3(signature = (study=None, population=None, generations=None, seed=None, base=None, callback=None))]
pub fn optimize<'py>(
    py: Python<'py>,
    study: Option<&Bound<'py, PyAny>>,
    population: Option<usize>,
    generations: Option<u64>,
    seed: Option<u64>,
    base: Option<&Bound<'py, PyDict>>,
    callback: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let base = base_of(base)?;
    let study = study_of(&base, study)?;
    let o = &base.optimizer;
    let population = population.unwrap_or(o.population);
    let settings = Settings {
        population: population.checked_next_multiple_of(2).unwrap_or(population),
        seed: seed.unwrap_or(o.seed),
        ..nsga2_settings(o)
    };
    check_settings(&settings).map_err(value_error)?;
    let generations = generations.unwrap_or(o.generations);
    let cancel = flag();
    let problem = Arc::new(StudyProblem::new(base, study).with_cancel(cancel.clone()));
    let shared: Arc<dyn Problem> = problem.clone();
    let callback = callback.map(|cb| Arc::new(cb.clone().unbind()));
    let c = cancel.clone();
    let (engine, ran) = interruptible(py, &cancel, move |courier| {
        let mut engine = Nsga2::new(shared, settings);
        let mut observe = callback_observer(courier, callback);
        let until = Until::generation(generations).or_cancel(&c);
        let ran = engine.run(until, &mut [&mut observe]);
        (engine, ran)
    })?;
    match ran {
        Ok(_) => {}
        Err(RunError::Observer(e)) => match e.downcast::<PyErr>() {
            Ok(e) => return Err(*e),
            Err(e) => return Err(value_error(e.to_string())),
        },
        Err(e) => return Err(value_error(e.to_string())),
    }
    result(py, &engine, &problem)
}
