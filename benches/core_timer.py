"""Time spent inside the compiled core, for the benchmarks: wraps ``resetband._core.sweep`` and
``resetband._core.simulate`` with timers (every Python module calls them through ``resetband._core``)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import resetband._core as core

#: Seconds inside the core and number of core calls since :func:`reset`.
SPENT: dict[str, float] = {"core": 0.0, "calls": 0}


def _timed(fn: Callable[..., Any]) -> Callable[..., Any]:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            SPENT["core"] += time.perf_counter() - t
            SPENT["calls"] += 1

    return wrapper


def reset() -> None:
    """Zeroes the counters."""
    SPENT.update(core=0.0, calls=0)


if not getattr(core.sweep, "_timed", False):
    core.sweep, core.simulate = _timed(core.sweep), _timed(core.simulate)
    core.sweep._timed = True  # type: ignore[attr-defined]
