"""Reset laws and schedules of laws over time.

The law decides at each sample from the previous and current measured error ``(e[k-1], e[k])``:

- :class:`ZeroCrossing`: ``e[k-1] e[k] < 0`` or ``e[k] == 0`` (eq. (1));
- :class:`ResetBand`: reset on *entering* the band ``|e| <= delta`` (set ``B_delta`` of eq. (RBdef)):
  ``e[k-1] < -delta <= e[k]`` or ``e[k-1] > delta >= e[k]``;
- :class:`NoReset`: the base linear system (BLS).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._validate import finite, in_range, invalid

#: Latest switching time of a :class:`Schedule` (s, about 32 years).
MAX_SWITCH_TIME = 1e9

__all__ = ["Law", "NoReset", "ResetBand", "Schedule", "ZeroCrossing", "as_schedule"]


@dataclass(frozen=True)
class NoReset:
    """Never reset: the base linear system."""

    def wire(self) -> tuple[str, float]:
        return ("none", 0.0)


@dataclass(frozen=True)
class ZeroCrossing:
    """Reset when the measured error crosses or touches zero."""

    def wire(self) -> tuple[str, float]:
        return ("zero_crossing", 0.0)


@dataclass(frozen=True)
class ResetBand:
    """Reset when the measured error enters the band ``|e| <= delta`` (m, delta >= 0)."""

    delta: float

    def __post_init__(self) -> None:
        d = finite("delta", self.delta)
        if d < 0:
            raise invalid("delta", self.delta, "the reset band half-width must be >= 0")
        object.__setattr__(self, "delta", d)

    def wire(self) -> tuple[str, float]:
        return ("band", self.delta)


Law = NoReset | ZeroCrossing | ResetBand


@dataclass(frozen=True)
class Schedule:
    """Laws switching at given times: ``Schedule([(0.0, ZeroCrossing()), (2.75, ResetBand(80e-9))])``
    (times in s, strictly increasing, the first at 0)."""

    segments: tuple[tuple[float, Law], ...]

    def __init__(self, segments: Sequence[tuple[float, Law]]) -> None:
        segs = tuple((in_range("reset switching time", t, 0.0, MAX_SWITCH_TIME), law) for t, law in segments)
        if not segs or segs[0][0] != 0.0:
            raise invalid("reset", segments, "a schedule's first law must start at t = 0")
        if any(b[0] <= a[0] for a, b in itertools.pairwise(segs)):
            raise invalid("reset", segments, "switching times must strictly increase")
        for _, law in segs:
            if not isinstance(law, NoReset | ZeroCrossing | ResetBand):
                raise invalid("reset", law, "each law must be NoReset(), ZeroCrossing() or ResetBand(delta)")
        object.__setattr__(self, "segments", segs)

    def wire(self, fs: float) -> list[tuple[int, str, float]]:
        """``[(start_step, kind, delta)]`` for the core, switching at ``round(t fs)``."""
        steps = [round(min(t * fs, 2.0**62)) for t, _ in self.segments]  # a switch after any run stays representable
        if len(set(steps)) != len(steps):
            raise invalid("reset", self.segments, f"switching times must be at least one sample (1/{fs:g} s) apart")
        return [(k, *law.wire()) for k, (_, law) in zip(steps, self.segments, strict=True)]

    def law_at(self, t: float) -> Law:
        """The law in force at time ``t``."""
        times = np.array([s[0] for s in self.segments])
        return self.segments[int(np.searchsorted(times, t, side="right")) - 1][1]


def as_schedule(reset: Law | Schedule) -> Schedule:
    """A law or a schedule, as a schedule."""
    if isinstance(reset, Schedule):
        return reset
    if isinstance(reset, NoReset | ZeroCrossing | ResetBand):
        return Schedule([(0.0, reset)])
    raise invalid("reset", reset, "must be NoReset(), ZeroCrossing(), ResetBand(delta) or a Schedule")
