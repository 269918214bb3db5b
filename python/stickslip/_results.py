"""The typed results of each call (TypedDicts: plain dicts at run time, typed for mypy).

The figure fields and their units follow the engine's figure table
(``stickslip.figures()``); a test checks that these fields are exactly the table's keys.
"""

from typing import Any, Dict, List, Optional, TypedDict

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


class Evaluation(TypedDict):
    """What ``evaluate`` and ``sweep`` return: one array per figure, each of the broadcast
    shape of the inputs (NaN where that design failed, and ``error`` says why)."""

    mean_velocity: FloatArray
    mean_power: FloatArray
    input_power: FloatArray
    min_normal_force: FloatArray
    ratio: FloatArray
    separation_penalty: FloatArray
    separated: npt.NDArray[np.bool_]
    stick_share_main: FloatArray
    stick_share_aux: FloatArray
    horizontal_peak_current: FloatArray
    horizontal_rms_current: FloatArray
    vertical_peak_current: FloatArray
    vertical_rms_current: FloatArray
    apparent_power: FloatArray
    horizontal_min_voltage: FloatArray
    horizontal_max_voltage: FloatArray
    vertical_min_voltage: FloatArray
    vertical_max_voltage: FloatArray
    settled: npt.NDArray[np.bool_]
    settle_periods: npt.NDArray[np.uint64]
    error: npt.NDArray[np.object_]


class EnergyBalance(TypedDict):
    """The energy over the window (J), and its residual (a share, no unit)."""

    input_horizontal: float
    input_vertical: float
    friction_main: float
    friction_aux: float
    damper: float
    stored_change: float
    residual: float


class Simulation(TypedDict):
    """What ``simulate`` returns: one design's figures (SI), its settling and energy."""

    mean_velocity: float
    mean_power: float
    input_power: float
    min_normal_force: float
    ratio: float
    separation_penalty: float
    separated: bool
    stick_share_main: float
    stick_share_aux: float
    horizontal_peak_current: float
    horizontal_rms_current: float
    vertical_peak_current: float
    vertical_rms_current: float
    apparent_power: float
    horizontal_min_voltage: float
    horizontal_max_voltage: float
    vertical_min_voltage: float
    vertical_max_voltage: float
    settle_periods: int
    orbit_periods: int
    window_seconds: float
    energy_per_window: EnergyBalance


class Trace(TypedDict):
    """What ``trace`` returns: one array per sample column."""

    t: FloatArray
    x: FloatArray
    u: FloatArray
    v: FloatArray
    x_dot: FloatArray
    u_dot: FloatArray
    normal_force: FloatArray
    main_contact: List[str]
    aux_contact: List[str]


class Snapshot(TypedDict):
    """What ``optimize``'s callback is given after each generation."""

    generation: int
    evaluations: int
    feasible: int
    hypervolume: float


class Optimization(TypedDict):
    """What ``optimize`` returns.

    ``population`` and ``front`` map column names (the study's variables, its objectives as
    minimised, the figures it reports, ``violation``, ``feasible``, ``rank``) to arrays;
    ``front`` holds the acceptable members of the first front, best first, and ``ranked``
    their indices into ``population``; ``selected`` is the best one's design (None when no
    member is acceptable)."""

    population: Dict[str, npt.NDArray[Any]]
    front: Dict[str, npt.NDArray[Any]]
    ranked: npt.NDArray[np.uintp]
    selected: Optional[Dict[str, float]]
    generations: int
    evaluations: int


class FitParameter(TypedDict):
    """One fitted key: its value and standard error (in the key's SI unit), and whether it
    ended on a bound."""

    value: float
    standard_error: float
    at_bound: bool


class FitReport(TypedDict):
    """What ``fit`` returns: the report of ``stickslip fit --json``."""

    parameters: Dict[str, FitParameter]
    correlation: Dict[str, Dict[str, float]]
    chi2: float
    reduced_chi2: float
    rms: float
    r2: float
    rows: int
    evaluations: int
    converged: bool
    warnings: List[str]
