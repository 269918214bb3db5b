"""stickslip: simulate, evaluate and optimise piezo-actuated stick-slip microrobots.

The engine of the ``stickslip`` command (the 2DOF robot of Saadabad, Moradi and Vossoughi,
Mechanism and Machine Theory, 2019) as a module. Designs are dicts of preset keys: SI numbers,
or strings with a unit of the key (``"9.306 kHz"``, ``"0.35pi"``, ``"14.7 g"``); keys that are
absent keep the Table 4 values. Inputs broadcast as NumPy arrays do, and every result array
has the broadcast shape. Ctrl-C stops any call with KeyboardInterrupt.

>>> import numpy as np, stickslip
>>> F, P = np.meshgrid(np.linspace(5e3, 20e3, 4), np.linspace(0.2, 0.5, 3) * np.pi)
>>> r = stickslip.evaluate({"frequency": F, "phase": P, "amplitude": "100 V"})
>>> r["mean_velocity"].shape, r["error"].shape
((3, 4), (3, 4))
"""

import csv as _csv
import io as _io
import json as _json
import os as _os
from collections.abc import Mapping as _Mapping
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as _np

from . import _stickslip as _core
from ._results import (
    EnergyBalance,
    Evaluation,
    FitParameter,
    FitReport,
    Optimization,
    Simulation,
    Snapshot,
    Trace,
)
from ._stickslip import __version__, figures, keys, load_preset, preset

__all__ = [
    "evaluate", "simulate", "trace", "sweep", "optimize", "fit", "preset", "load_preset",
    "keys", "figures", "Evaluation", "Simulation", "EnergyBalance", "Trace", "Snapshot",
    "Optimization", "FitReport", "FitParameter",
]


def _refuse(key: str, v: Any) -> None:
    """TypeError for a value NumPy would silently take as a real: a bool, a complex number."""
    if isinstance(v, (bool, _np.bool_)):
        raise TypeError(f"`{key}` must be a real number or a string with a unit, got a bool")
    if isinstance(v, (complex, _np.complexfloating)):
        raise TypeError(f"`{key}` must be a real number or a string with a unit, got a complex number")
    if v is None or isinstance(v, (_Mapping, set, bytes)):
        raise TypeError(
            f"`{key}` must be a number, a string with a unit or an array of them, "
            f"got {type(v).__name__}"
        )


def _array(key: str, v: Any) -> "_np.ndarray[Any, Any]":
    """A column as an array: real numbers as float64, strings (with units) as objects."""
    try:
        a = _np.asarray(v)
    except ValueError as e:
        raise ValueError(f"`{key}`: not an array of one shape ({e})") from None
    kind = a.dtype.kind
    if kind == "b":
        raise TypeError(f"`{key}` must hold real numbers or strings with units, got bools")
    if kind == "c":
        raise TypeError(f"`{key}` must hold real numbers, got complex numbers")
    if kind in "iuf":
        return a.astype(_np.float64, copy=False)
    if kind in "UO":
        for x in a.ravel():
            _refuse(key, x)
        return a.astype(object)
    raise TypeError(f"`{key}` must hold real numbers or strings with units, got dtype {a.dtype}")


def _is_column_of_wholes(key: str, v: Any) -> bool:
    """Whether ``v`` is a list of values the engine takes whole (one list of pairs a design),
    which NumPy would otherwise read as one more dimension of numbers."""
    return (
        isinstance(v, (list, tuple)) and len(v) > 0 and isinstance(v[0], (list, tuple))
        and _core._takes_whole(key, v[0])
    )


def _objects(v: Sequence[Any]) -> "_np.ndarray[Any, Any]":
    """A 1-D object array of ``v``'s items, each kept as it is (a list stays one item)."""
    a = _np.empty(len(v), dtype=object)
    for i, x in enumerate(v):
        a[i] = x
    return a


def _split(designs: "_Mapping[str, Any]") -> Tuple[Dict[str, Any], Dict[str, Any]]:
    """The scalars (one value for every design) and the array columns of a dict of keys. A
    string, or a list the engine takes whole (a list of pairs), is one value."""
    scalars: Dict[str, Any] = {}
    columns: Dict[str, Any] = {}
    for key, v in designs.items():
        if not isinstance(key, str):
            raise TypeError(f"design keys must be strings, got {key!r}")
        if hasattr(v, "to_numpy") and not isinstance(v, _np.ndarray):
            v = v.to_numpy()  # a pandas Series
        _refuse(key, v)
        if isinstance(v, (str, int, float, _np.number)):
            scalars[key] = v
        elif isinstance(v, (list, tuple)) and _core._takes_whole(key, v):
            scalars[key] = v
        elif _is_column_of_wholes(key, v):
            columns[key] = _objects(v)
        else:
            a = _array(key, v)
            if a.ndim == 0:
                scalars[key] = a.item()
            else:
                columns[key] = a
    return scalars, columns


def _shape_of(columns: Dict[str, Any]) -> Tuple[int, ...]:
    try:
        return tuple(_np.broadcast_shapes(*(a.shape for a in columns.values())))
    except ValueError:
        shapes = ", ".join(f"`{k}` {a.shape}" for k, a in columns.items())
        raise ValueError(f"the design columns cannot be broadcast together: {shapes}") from None


def _flat(a: Any, shape: Tuple[int, ...]) -> Any:
    b = _np.broadcast_to(a, shape).ravel()
    return _np.ascontiguousarray(b) if b.dtype == _np.float64 else b.tolist()


def _shaped(flat: Dict[str, Any], shape: Tuple[int, ...]) -> Evaluation:
    out: Dict[str, Any] = {}
    for key, v in flat.items():
        if key == "error":
            errors = _np.empty(len(v), dtype=object)
            errors[:] = v
            v = errors
        out[key] = v.reshape(shape)
    return out  # type: ignore[return-value]


def _is_frame(x: Any) -> bool:
    """A pandas DataFrame, told without importing pandas (it is not a dependency)."""
    return type(x).__module__.split(".")[0] == "pandas" and hasattr(x, "columns")


def _checked(base: Optional["_Mapping[str, Any]"]) -> Optional[Dict[str, Any]]:
    if base is None:
        return None
    if not isinstance(base, _Mapping):
        raise TypeError(f"base must be a dict of keys, got {type(base).__name__}")
    for key, v in base.items():
        _refuse(str(key), v)
    return dict(base)


def _evaluate_columns(designs: "_Mapping[str, Any]", base: Optional[Dict[str, Any]]) -> Evaluation:
    scalars, columns = _split(designs)
    shape = _shape_of(columns)
    # In the order given, so that a key given twice is named as the engine names it.
    values = {k: _flat(columns[k], shape) if k in columns else scalars[k] for k in designs}
    return _shaped(_core.evaluate_columns(values, list(columns), list(shape), base), shape)


def evaluate(designs: Any, base: Any = None) -> Any:
    """Evaluate designs in parallel (the GIL released; Ctrl-C raises KeyboardInterrupt).

    ``designs`` is one of:

    - a dict of preset keys to values: scalars, or arrays (lists, NumPy arrays) that broadcast
      together as NumPy's do; a string, or a list the engine takes whole (a list of pairs), is
      one value;
    - a list of dicts, one design each (result arrays of shape ``(len(designs),)``);
    - a pandas DataFrame of such columns: the result is then a DataFrame with its index.

    Each design is ``base`` (a dict of keys on top of Table 4) with its keys set. Values are SI
    numbers or strings with a unit of the key:
{keys}

    Returns an ``Evaluation`` dict of arrays of the broadcast shape, one per figure:
{figures}
    plus ``settled`` (bool), ``settle_periods`` (drive periods before the window, uint64) and
    ``error`` (None, or why that design failed; its figures are then NaN). Bad input raises
    ValueError or TypeError naming the key and the allowed range.

    >>> import numpy as np, stickslip
    >>> r = stickslip.evaluate({{"frequency": np.linspace(5e3, 20e3, 61)}})
    >>> r["mean_velocity"].shape
    (61,)
    >>> r = stickslip.evaluate([{{"frequency": "9.306 kHz"}}, {{"amplitude": 80.0}}])
    >>> r["mean_velocity"].shape, list(r["error"])
    ((2,), [None, None])
    >>> float(stickslip.evaluate({{"frequency": 9306.0}})["mean_velocity"]) > 0
    True
    """
    base = _checked(base)
    if _is_frame(designs):
        import pandas as pd

        columns = {str(c): designs[c].to_numpy() for c in designs.columns}
        return pd.DataFrame(dict(_evaluate_columns(columns, base)), index=designs.index)
    if isinstance(designs, _Mapping):
        return _evaluate_columns(designs, base)
    if isinstance(designs, (list, tuple)) and all(isinstance(d, _Mapping) for d in designs):
        rows = [dict(d) for d in designs]
        for row in rows:
            for key, v in row.items():
                _refuse(str(key), v)
        return _shaped(_core.evaluate_rows(rows, base), (len(rows),))
    raise TypeError(
        "designs must be a dict of keys to values or arrays, a list of such dicts, or a "
        f"pandas DataFrame; got {type(designs).__name__}"
    )


def sweep(key: str, values: Any, base: Any = None) -> Any:
    """Evaluate ``base`` with ``key`` set to each of ``values`` (in SI or with units):
    ``evaluate({{key: values}}, base)``. Only design keys ([robot] and [drive]) sweep, as with
    ``stickslip sweep key``. The result is ``evaluate``'s, in the shape of ``values``.

    >>> import stickslip
    >>> r = stickslip.sweep("phase", ["0.25pi", "0.35pi"])
    >>> r["mean_velocity"].shape
    (2,)
    """
    _core.check_sweep_key(key)
    return evaluate({key: values}, base)


def simulate(design: Any = None) -> Simulation:
    """One design (a dict of keys on top of Table 4) evaluated (Ctrl-C raises
    KeyboardInterrupt); an evaluation that fails (unsettled, non-finite, energy balance open)
    raises RuntimeError with the reason. Returns a ``Simulation`` dict of the figures:
{figures}
    plus ``settle_periods`` and ``orbit_periods`` (drive periods), ``window_seconds`` (s) and
    ``energy_per_window`` (J over the window; ``residual`` a share, no unit).

    >>> import stickslip
    >>> s = stickslip.simulate({{"frequency": "11 kHz"}})
    >>> s["separated"], s["orbit_periods"]
    (False, 1)
    """
    return _core.simulate(_checked(design))  # type: ignore[no-any-return]


def trace(design: Any = None, duration: float = 3e-3, rate: float = 1e6, start: str = "rest") -> Trace:
    """The time response of one design over ``duration`` (s), sampled at ``rate`` (Hz), from
    rest (``start="rest"``) or from the steady guess (``"steady_guess"``). Returns a ``Trace``
    dict of arrays: ``t`` (s), ``x``, ``u``, ``v`` (m), ``x_dot``, ``u_dot`` (m/s),
    ``normal_force`` (N), ``main_contact`` and ``aux_contact`` (contact names).

    >>> import stickslip
    >>> len(stickslip.trace(duration=1e-4, rate=1e6)["t"])
    101
    """
    return _core.trace(_checked(design), duration, rate, start)  # type: ignore[no-any-return]


def _front(population: Dict[str, Any], ranked: Any) -> Dict[str, Any]:
    return {k: v[ranked] for k, v in population.items()}


def optimize(
    study: Any = None,
    population: Optional[int] = None,
    generations: Optional[int] = None,
    seed: Optional[int] = None,
    base: Any = None,
    callback: Optional[Callable[[int, Snapshot], None]] = None,
) -> Optimization:
    """Run NSGA-II on a study around ``base`` (a dict on top of Table 4), as ``stickslip
    optimize`` does. ``study`` is None (the constrained default), a formulation name, or a
    dict with ``variables`` ({{key: (lo, hi)}} in SI), ``objectives`` and ``constraints``
    (lists of strings, e.g. ``"max mean_velocity"``, ``"mean_power <= 88 uW"``),
    ``allow_separation``, ``select``. ``population``, ``generations`` and ``seed`` default to
    the base's [optimizer] keys. ``callback(generation, snapshot)`` runs after each generation
    (``snapshot``: ``generation``, ``evaluations``, ``feasible``, ``hypervolume`` of the
    normalised feasible front). Ctrl-C raises KeyboardInterrupt, the generation under way
    cancelled.

    Returns an ``Optimization`` dict: ``population`` (columns of arrays: the variables in SI,
    the objectives as minimised, the figures reported, ``violation``, ``feasible``, ``rank``),
    ``front`` (the same columns for the acceptable members of the first front, best first),
    ``ranked`` (their indices into ``population``), ``selected`` (the best one's design, SI, or
    None), ``generations`` and ``evaluations``. The figures' units:
{figures}

    >>> import stickslip
    >>> r = stickslip.optimize(population=8, generations=2, seed=1)
    >>> r["generations"], len(r["population"]["frequency"]), len(r["front"]["frequency"]) == len(r["ranked"])
    (2, 8, True)
    """
    out = _core.optimize(study, population, generations, seed, _checked(base), callback)
    out["front"] = _front(out["population"], out["ranked"])
    return out  # type: ignore[no-any-return]


def _csv_text(data: Any) -> str:
    """Measured data given as columns (a dict of arrays, a DataFrame) as the CSV `fit` reads:
    a header of preset keys and figures (units in the names allowed), one row per point."""
    if _is_frame(data):
        data = {str(c): data[c].to_numpy() for c in data.columns}
    columns = {str(k): _np.asarray(v, dtype=object).ravel() for k, v in data.items()}
    lengths = {len(c) for c in columns.values()}
    if len(lengths) > 1:
        shapes = ", ".join(f"`{k}` {len(c)}" for k, c in columns.items())
        raise ValueError(f"the data columns have different lengths: {shapes}")
    for key, column in columns.items():
        for v in column:
            _refuse(key, v)
    out = _io.StringIO()
    writer = _csv.writer(out, lineterminator="\n")
    writer.writerow(columns)
    cell = lambda v: repr(float(v)) if isinstance(v, (int, float, _np.number)) else str(v)  # noqa: E731
    for row in zip(*columns.values()):
        writer.writerow([cell(v) for v in row])
    return out.getvalue()


def fit(
    data: Any,
    free: Sequence[str],
    bounds: Optional["_Mapping[str, Tuple[float, float]]"] = None,
    base: Any = None,
    seed: int = 1,
    max_evaluations: Optional[int] = None,
) -> FitReport:
    """Calibrate: the ``free`` keys of ``base`` that best explain measured figures, as
    ``stickslip fit`` does (Ctrl-C raises KeyboardInterrupt).

    ``data`` is the CSV text (a header of preset keys and measured figures, optionally with
    units such as ``amplitude_V``, ``mean_velocity_mm_per_s``; see docs/fit.md), a path to it,
    or the same columns as a dict of arrays or a pandas DataFrame. ``bounds`` maps free keys to
    (lo, hi) in SI; ``max_evaluations`` caps the simulator evaluations (``--max-evaluations``).
    Returns a ``FitReport`` dict: ``parameters`` (per key: ``value`` and ``standard_error`` in
    the key's SI unit, ``at_bound``), ``correlation``, ``chi2``, ``reduced_chi2``, ``rms`` (in
    the units of the weighted residuals), ``r2``, ``rows``, ``evaluations``, ``converged``,
    ``warnings``. The keys' SI units:
{keys}

    >>> import numpy as np, stickslip
    >>> data = {{"amplitude_V": [60.0, 100.0, 140.0], "mean_velocity_mm_per_s": [2.0, 5.0, 8.0]}}
    >>> r = stickslip.fit(data, ["friction_coefficient"], max_evaluations=200)
    >>> sorted(r["parameters"]), r["rows"]
    (['friction_coefficient'], 3)
    """
    if isinstance(data, (str, _os.PathLike)):
        text = _os.fspath(data)
    elif isinstance(data, _Mapping) or _is_frame(data):
        text = _csv_text(data)
    else:
        raise TypeError(
            f"data must be CSV text, a path, a dict of columns or a DataFrame; got {type(data).__name__}"
        )
    if isinstance(free, str):
        free = [free]
    report = _core.fit_json(text, list(free), bounds, _checked(base), seed, max_evaluations)
    return _json.loads(report)  # type: ignore[no-any-return]


def _figure_lines() -> str:
    """The figures with their SI units, from the engine's figure table."""
    return "\n".join(
        f"      ``{f['key']}`` ({f['unit'] or 'no unit'}): {f['doc']}" for f in figures()
    )


def _key_lines() -> str:
    """The design keys with their SI units, from the engine's parameter table."""
    rows = [k for k in keys() if k["section"] in ("robot", "drive")]
    return "\n".join(f"      ``{k['key']}`` ({k['unit'] or 'no unit'}): {k['doc']}" for k in rows)


def _document() -> None:
    """Fills the docstrings' tables of figures and keys with their units from the engine."""
    tables = {"figures": _figure_lines(), "keys": _key_lines()}
    for f in (evaluate, sweep, simulate, optimize, fit):
        if f.__doc__:
            f.__doc__ = f.__doc__.format(**tables)


_document()
