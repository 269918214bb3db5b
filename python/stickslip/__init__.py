"""stickslip: simulate, evaluate and optimise piezo-actuated stick-slip microrobots.

The engine of the `stickslip` command (the 2DOF robot of Saadabad, Moradi and Vossoughi,
Mechanism and Machine Theory, 2019) as a module. Designs are dicts of preset keys: SI numbers,
or strings with a unit of the key (``"9.306 kHz"``, ``"0.35pi"``, ``"14.7 g"``); keys that are
absent keep the Table 4 values. Results are dicts of NumPy arrays.

>>> import numpy as np, stickslip
>>> r = stickslip.evaluate({"frequency": np.linspace(5e3, 20e3, 61)})
>>> r["mean_velocity"].shape
(61,)
"""

import json as _json

from ._stickslip import (  # noqa: F401
    __version__,
    evaluate as _evaluate,
    fit_json as _fit_json,
    keys,
    load_preset,
    optimize,
    preset,
    simulate,
    trace,
)

__all__ = ["evaluate", "simulate", "trace", "sweep", "optimize", "fit", "preset", "load_preset", "keys"]


def _columns(designs):
    """A pandas DataFrame as a dict of columns; a dict as it is."""
    if hasattr(designs, "columns") and hasattr(designs, "to_numpy"):
        return {str(c): designs[c].to_numpy() for c in designs.columns}
    return designs


def evaluate(designs, base=None):
    """Evaluate designs in parallel (the GIL released).

    ``designs`` maps preset keys to scalars or equal-length sequences (or is a pandas
    DataFrame of such columns), on top of ``base`` (a dict on top of Table 4). Returns a dict
    of arrays, one per figure (``mean_velocity`` m/s, ``mean_power`` W (friction, Eq. 8),
    ``input_power`` W, ``min_normal_force`` N, ``ratio`` m/J, ...), plus ``separated``,
    ``settled``, ``settle_periods`` and ``error`` (None, or why that design failed; its
    figures are then NaN). Bad input raises ValueError naming the key and allowed range.
    """
    return _evaluate(_columns(designs), base)


def sweep(key, values, base=None):
    """Evaluate ``base`` with ``key`` set to each of ``values``: ``evaluate({key: values}, base)``."""
    return evaluate({key: values}, base)


def fit(data, free, bounds=None, base=None, seed=1):
    """Calibrate: the ``free`` keys of ``base`` that best explain measured figures.

    ``data`` is the CSV text (a header of preset keys and measured figures, optionally with
    units such as ``amplitude_V``, ``mean_velocity_mm_per_s``; see docs/fit.md) or a path to
    it; ``bounds`` maps free keys to (lo, hi) in SI. Returns the report of ``stickslip fit
    --json`` as a dict: ``parameters`` (value, standard_error, at_bound, SI), ``correlation``,
    ``chi2``, ``reduced_chi2``, ``rms``, ``r2``, ``rows``, ``evaluations``, ``converged``,
    ``warnings``.
    """
    return _json.loads(_fit_json(str(data), list(free), bounds, base, seed))
