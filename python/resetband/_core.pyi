"""Type stubs of the compiled core ``resetband._core`` (hand-written)."""

import numpy as np
from numpy.typing import NDArray

__version__: str
MAX_PLANT_ORDER: int
MAX_CONTROLLER_ORDER: int
KERNEL_ISA: str

_Discretized = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float]

def zoh(
    a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64], d: float, ts: float
) -> _Discretized: ...
def tustin(
    a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64], d: float, ts: float
) -> _Discretized: ...
def quantize(
    x: NDArray[np.float64], q: float, mode: str, saturation: tuple[float, float] | None = None
) -> NDArray[np.float64]: ...

_Abcd = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float]
_LoopWire = tuple[_Abcd, _Abcd, NDArray[np.float64], float]
_Signal = tuple[str, NDArray[np.float64]] | None
_ScenarioWire = tuple[
    int,
    tuple[float, str, tuple[float, float] | None] | None,
    float,
    int,
    list[tuple[int, str, float]],
    int,
    int,
    int,
    int,
    float,
]

def simulate(
    loop: _LoopWire, signals: list[_Signal], scenario: _ScenarioWire, record: bool
) -> tuple[dict[str, float], dict[str, NDArray[np.float64]] | None]: ...
def sweep(
    loops: list[_LoopWire], signals: list[_Signal], scenarios: list[_ScenarioWire]
) -> dict[str, NDArray[np.float64]]: ...
def _panic(message: str, detached: bool = True) -> None: ...
