from typing import Any, Callable, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

Value = Union[float, str]
Design = Mapping[str, Value]
Columns = Mapping[str, Union[Value, Sequence[Value], npt.NDArray[np.float64]]]

__version__: str

def keys() -> list[dict[str, Any]]: ...
def preset(name: str) -> dict[str, float]: ...
def load_preset(path: str) -> dict[str, float]: ...
def evaluate(designs: Union[Columns, Any], base: Optional[Design] = None) -> dict[str, Any]: ...
def sweep(key: str, values: Sequence[Value], base: Optional[Design] = None) -> dict[str, Any]: ...
def simulate(design: Optional[Design] = None) -> dict[str, Any]: ...
def trace(
    design: Optional[Design] = None,
    duration: float = 3e-3,
    rate: float = 1e6,
    start: str = "rest",
) -> dict[str, Any]: ...
def optimize(
    study: Union[None, str, Mapping[str, Any]] = None,
    population: Optional[int] = None,
    generations: Optional[int] = None,
    seed: Optional[int] = None,
    base: Optional[Design] = None,
    callback: Optional[Callable[[int, dict[str, Any]], None]] = None,
) -> dict[str, Any]: ...
def fit(
    data: str,
    free: Sequence[str],
    bounds: Optional[Mapping[str, tuple[float, float]]] = None,
    base: Optional[Design] = None,
    seed: int = 1,
) -> dict[str, Any]: ...
