"""Type stubs of the compiled core ``resetband._core`` (hand-written)."""

import numpy as np
from numpy.typing import NDArray

__version__: str
MAX_PLANT_ORDER: int
MAX_CONTROLLER_ORDER: int
MAX_OBSERVER_ORDER: int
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
_AntiWindupWire = tuple[str, list[int], float] | None
_LoopWire = tuple[_Abcd, _Abcd, NDArray[np.float64], float, _AntiWindupWire]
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
    tuple[float, float],
    tuple[int, tuple[float, float] | None],
]

def simulate(
    loop: _LoopWire, signals: list[_Signal], scenario: _ScenarioWire, record: bool
) -> tuple[dict[str, float], dict[str, NDArray[np.float64]] | None]: ...
def sweep(
    loops: list[_LoopWire], signals: list[_Signal], scenarios: list[_ScenarioWire]
) -> dict[str, NDArray[np.float64]]: ...

_Segment = tuple[int, str, list[float], int, str, object, object, object]

class Controller:
    """One run of a loop's reset controller, stepped sample by sample."""

    n_resets: int
    k: int
    def __init__(
        self, loop: _LoopWire, schedule: list[_Segment], plant_side: tuple[int, tuple[float, float] | None]
    ) -> None: ...
    def step(self, r: float, y_meas: float) -> float: ...
    def steps(self, r: NDArray[np.float64], y_meas: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def reset_state(self) -> None: ...
    def set_law(self, segment: _Segment) -> None: ...
    def state(self) -> bytes: ...
    def set_state(self, state: bytes) -> None: ...
    def matrices(self) -> dict[str, object]: ...

def _panic(message: str, detached: bool = True) -> None: ...
