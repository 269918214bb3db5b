from os import PathLike
from typing import Any, Callable, Mapping, Optional, Sequence, Union, overload

import numpy as np
import numpy.typing as npt

from ._results import EnergyBalance as EnergyBalance
from ._results import Evaluation as Evaluation
from ._results import FitParameter as FitParameter
from ._results import FitReport as FitReport
from ._results import Optimization as Optimization
from ._results import Simulation as Simulation
from ._results import Snapshot as Snapshot
from ._results import Trace as Trace

# One value of a key: an SI number or a string with a unit of the key ("9.306 kHz"); a key
# the engine takes as a list (of pairs) takes a sequence.
Value = Union[float, str, Sequence[Any]]
Design = Mapping[str, Value]
# A column: a value for every design, or values that broadcast as NumPy arrays do.
Column = Union[Value, Sequence[float], Sequence[str], npt.NDArray[np.floating[Any]], npt.NDArray[np.integer[Any]], npt.NDArray[np.str_]]
Columns = Mapping[str, Column]

__version__: str

def keys() -> list[dict[str, Any]]: ...
def figures() -> list[dict[str, str]]: ...
def preset(name: str) -> dict[str, float]: ...
def load_preset(path: Union[str, PathLike[str]]) -> dict[str, float]: ...
@overload
def evaluate(designs: Columns, base: Optional[Design] = None) -> Evaluation: ...
@overload
def evaluate(designs: Sequence[Design], base: Optional[Design] = None) -> Evaluation: ...
@overload
def evaluate(designs: Any, base: Optional[Design] = None) -> Any: ...
def sweep(key: str, values: Column, base: Optional[Design] = None) -> Evaluation: ...
def simulate(design: Optional[Design] = None) -> Simulation: ...
def trace(
    design: Optional[Design] = None,
    duration: float = 3e-3,
    rate: float = 1e6,
    start: str = "rest",
) -> Trace: ...
def optimize(
    study: Union[None, str, Mapping[str, Any]] = None,
    population: Optional[int] = None,
    generations: Optional[int] = None,
    seed: Optional[int] = None,
    base: Optional[Design] = None,
    callback: Optional[Callable[[int, Snapshot], object]] = None,
) -> Optimization: ...
def fit(
    data: Union[str, PathLike[str], Mapping[str, Any], Any],
    free: Sequence[str],
    bounds: Optional[Mapping[str, tuple[float, float]]] = None,
    base: Optional[Design] = None,
    seed: int = 1,
    max_evaluations: Optional[int] = None,
) -> FitReport: ...
