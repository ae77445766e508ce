"""Reset laws, the mitigations of quantization-induced resets, and schedules of laws over time.

A law decides at each sample from the previous and current value ``(s[k-1], s[k])`` of its decision signal, the
measured error ``e_q = r - y_q`` unless a wrapper says otherwise:

- :class:`ZeroCrossing`: ``s[k-1] s[k] < 0`` or ``s[k] == 0`` (eq. (1));
- :class:`ResetBand`: reset on *entering* the band ``|s| <= delta`` (set ``B_delta`` of eq. (RBdef)):
  ``s[k-1] < -delta <= s[k]`` or ``s[k-1] > delta >= s[k]``; ``delta`` may vary per sample;
- :class:`HysteresisBand`: the band that must be re-armed (fires on entering ``|s| <= delta_on`` while armed, then
  disarms; re-arms when ``|s| > delta_off``);
- :class:`AdaptiveBand`: ``delta[k] = max(delta_min, kappa max |s[j]|)`` over the last ``window`` seconds of samples
  outside the band in force at ``j`` (the paper's open question, a real-time adapted band);
- :class:`NoReset`: the base linear system (BLS).

Wrappers of a law: :class:`TimeRegularized` (minimum dwell between carried-out resets, arXiv 2011.01520),
:class:`Shaped` (the law decides on ``C_s e_q``, Zhang and HosseinNia, arXiv 2503.15020) and
:class:`ObserverTrigger` (the law decides on ``r - y_hat`` of a plant observer, the paper's other open question).
In every wrapper the controller still integrates ``e_q``: only the reset decision changes.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ._validate import finite, finite_array, in_range, invalid, positive
from .signals import Sampled
from .systems import StateSpace, as_statespace

if TYPE_CHECKING:
    from .loop import Loop
    from .observer import Observer

__all__ = [
    "AdaptiveBand",
    "HysteresisBand",
    "Law",
    "NoReset",
    "ObserverTrigger",
    "ResetBand",
    "Schedule",
    "Shaped",
    "TimeRegularized",
    "ZeroCrossing",
    "as_schedule",
]

#: Latest switching time of a :class:`Schedule` (s, about 32 years).
MAX_SWITCH_TIME = 1e9
#: Largest order of a shaping filter (the core's limit).
MAX_FILTER_ORDER = 4

#: A law's description for the core: ``(kind, params, dwell, source, filter, observer, band samples)``.
Wire = tuple[str, list[float], int, str, Any, Any, Any]


def _wire(kind: str, params: Sequence[float] = ()) -> Wire:
    return (kind, [float(p) for p in params], 0, "error", None, None, None)


@dataclass(frozen=True)
class NoReset:
    """Never reset: the base linear system."""

    def wire(self, loop: Loop) -> Wire:
        """The core's description.

        Parameters
        ----------
        loop
            The loop the law runs in (this law needs nothing from it).
        """
        return _wire("none")


@dataclass(frozen=True)
class ZeroCrossing:
    """Reset when the decision signal crosses or touches zero."""

    def wire(self, loop: Loop) -> Wire:
        """The core's description.

        Parameters
        ----------
        loop
            The loop the law runs in (this law needs nothing from it).
        """
        return _wire("zero_crossing")


@dataclass(frozen=True, eq=False)
class ResetBand:
    """Reset when the decision signal enters the band ``|s| <= delta`` (m, delta >= 0).

    ``delta`` is a number or, for a time-varying band, a :class:`~resetband.Sampled` array (or any array) of
    half-widths, one per controller sample ``t_k = k / fs``, all >= 0 (a sum of sines takes negative values,
    so a :class:`~resetband.Sine` is not a band)."""

    delta: float | Sampled

    def __post_init__(self) -> None:
        d = self.delta
        if isinstance(d, Sampled | np.ndarray | list | tuple):
            values = d.values if isinstance(d, Sampled) else finite_array("delta", d, 1)
            if np.any(values < 0):
                raise invalid("delta", f"min {values.min():g}", "a varying band's half-widths must be >= 0")
            object.__setattr__(self, "delta", Sampled(values))
            return
        if hasattr(d, "components"):
            raise invalid("delta", d, "a sum of sines takes negative values: give the half-widths as samples")
        v = finite("delta", d)
        if v < 0:
            raise invalid("delta", d, "the reset band half-width must be >= 0")
        object.__setattr__(self, "delta", v)

    @property
    def varying(self) -> bool:
        """Whether the half-width varies per sample."""
        return isinstance(self.delta, Sampled)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ResetBand):
            return NotImplemented
        if self.varying or other.varying:
            return self.varying and other.varying and np.array_equal(self.delta.values, other.delta.values)  # type: ignore[union-attr]
        return self.delta == other.delta

    def __hash__(self) -> int:
        return hash(("band", id(self.delta) if self.varying else self.delta))

    def wire(self, loop: Loop) -> Wire:
        """The core's description (a varying band: its half-widths, one per sample).

        Parameters
        ----------
        loop
            The loop the law runs in (this law needs nothing from it).
        """
        if isinstance(self.delta, Sampled):
            return ("varying_band", [], 0, "error", None, None, self.delta.values)
        return _wire("band", [self.delta])


@dataclass(frozen=True)
class HysteresisBand:
    """A reset band that must be re-armed: fires when the decision signal enters ``|s| <= delta_on`` while armed,
    then disarms; re-arms when ``|s| > delta_off`` (m, ``0 <= delta_on <= delta_off``). ``delta_off = delta_on``
    is :class:`ResetBand` ``(delta_on)``."""

    delta_on: float
    delta_off: float

    def __post_init__(self) -> None:
        on, off = finite("delta_on", self.delta_on), finite("delta_off", self.delta_off)
        if on < 0:
            raise invalid("delta_on", self.delta_on, "must be >= 0")
        if off < on:
            raise invalid("delta_off", self.delta_off, f"must be >= delta_on = {on:g}")
        object.__setattr__(self, "delta_on", on)
        object.__setattr__(self, "delta_off", off)

    def wire(self, loop: Loop) -> Wire:
        """The core's description.

        Parameters
        ----------
        loop
            The loop the law runs in (this law needs nothing from it).
        """
        return _wire("hysteresis", [self.delta_on, self.delta_off])


#: Longest :class:`AdaptiveBand` window in samples: the core receives it as a float64, exact up to 2**53 (any window
#: longer than the run is the same law, so nothing longer is needed).
MAX_WINDOW_SAMPLES = 2**53


@dataclass(frozen=True)
class AdaptiveBand:
    """A band adapted in real time: ``delta[k] = max(delta_min, kappa max_j h[j])`` over the samples
    ``j = k - W .. k - 1`` (``W = round(window fs)`` >= 1), with ``h[j] = |s[j]|`` where ``s[j]`` was outside the
    band in force at ``j`` and 0 inside it. ``kappa`` > 0, ``window`` in s, ``delta_min`` >= 0 (m)."""

    kappa: float
    window: float
    delta_min: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "kappa", positive("kappa", self.kappa))
        object.__setattr__(self, "window", positive("window", self.window))
        d = finite("delta_min", self.delta_min)
        if d < 0:
            raise invalid("delta_min", self.delta_min, "must be >= 0")
        object.__setattr__(self, "delta_min", d)

    def samples(self, fs: float) -> int:
        """``W = round(window fs)``, which must be in [1, :data:`MAX_WINDOW_SAMPLES`].

        Parameters
        ----------
        fs
            Sampling rate (Hz).

        Returns
        -------
        int
            The window in samples.
        """
        span = self.window * fs
        w = round(span) if span <= MAX_WINDOW_SAMPLES else MAX_WINDOW_SAMPLES + 1  # (window fs may overflow to inf)
        if w < 1:
            raise invalid("window", self.window, f"must cover at least one sample (1/fs = {1 / fs:g} s)")
        if w > MAX_WINDOW_SAMPLES:
            raise invalid(
                "window",
                self.window,
                f"must be at most 2**53 samples ({MAX_WINDOW_SAMPLES / fs:.6g} s at fs = {fs:g} Hz); any window "
                "longer than the run is the same law",
            )
        return w

    def wire(self, loop: Loop) -> Wire:
        """The core's description (the window in samples, :meth:`samples`).

        Parameters
        ----------
        loop
            The loop the law runs in (its ``fs`` converts seconds to samples).
        """
        return _wire("adaptive", [self.kappa, self.samples(loop.fs), self.delta_min])


@dataclass(frozen=True)
class TimeRegularized:
    """Time regularization: a reset fired by ``law`` at sample k is carried out only if the last carried-out reset
    was at sample ``k - m`` or earlier, ``m = round(tau fs)`` (``tau`` >= 0 s); a blocked reset is dropped, not
    postponed (the minimum dwell time of hybrid reset systems; arXiv 2011.01520). ``tau = 0`` is ``law``."""

    law: Any
    tau: float

    def __post_init__(self) -> None:
        _check_law("law", self.law)
        if isinstance(self.law, TimeRegularized):
            raise invalid("law", self.law, "is already time-regularized: give one tau")
        t = finite("tau", self.tau)
        if not 0 <= t <= MAX_SWITCH_TIME:
            raise invalid("tau", self.tau, f"the minimum dwell time must be in [0, {MAX_SWITCH_TIME:g}] s")
        object.__setattr__(self, "tau", t)

    def wire(self, loop: Loop) -> Wire:
        """The core's description: the wrapped law's, with the dwell ``round(tau fs)`` in samples.

        Parameters
        ----------
        loop
            The loop the law runs in (its ``fs`` converts seconds to samples).
        """
        kind, params, _, source, filt, obs, band = self.law.wire(loop)
        dwell = round(self.tau * loop.fs)
        if dwell > MAX_WINDOW_SAMPLES:
            raise invalid("tau", self.tau, f"must be at most 2**53 samples ({MAX_WINDOW_SAMPLES / loop.fs:.6g} s)")
        return (kind, params, dwell, source, filt, obs, band)


def _stable_filter(filt: Any) -> StateSpace:
    """A shaping filter: a number (a static gain) or a proper, stable SISO system of order <= 4."""
    if isinstance(filt, int | float | np.integer | np.floating) and not isinstance(filt, bool):
        g = finite("filter", filt)
        if g == 0:
            raise invalid("filter", filt, "a zero gain would never reset")
        return StateSpace(np.zeros((0, 0)), [], [], g)
    try:
        sys = as_statespace(filt, "filter")
    except Exception as exc:  # python-control improper transfer functions fail to convert
        raise invalid("filter", filt, "must be a proper, stable SISO system (StateSpace or transfer function)") from exc
    if sys.order > MAX_FILTER_ORDER:
        raise invalid("filter", f"order {sys.order}", f"the shaping filter's order must be at most {MAX_FILTER_ORDER}")
    poles = sys.poles()
    if np.any(poles.real >= 0):
        raise invalid("filter", poles.tolist(), "the shaping filter must be stable (every pole with Re < 0)")
    return sys


@dataclass(frozen=True, eq=False)
class Shaped:
    """The shaped reset: ``law`` decides on ``e_s = C_s e_q``, where ``filter`` ``C_s`` is a proper, stable LTI
    system run on the trapezoidal rule (Tustin) at fs, while the controller still integrates ``e_q``. A low-pass
    ``C_s`` smooths the quantization chatter; a lead advances the reset instants by ``-angle C_s(j omega)``
    (Zhang and HosseinNia, arXiv 2503.15020). ``filter = 1`` is ``law``."""

    law: Any
    filter: Any

    def __post_init__(self) -> None:
        _check_law("law", self.law)
        if isinstance(self.law, Shaped | ObserverTrigger) or (
            isinstance(self.law, TimeRegularized) and isinstance(self.law.law, Shaped | ObserverTrigger)
        ):
            raise invalid("law", self.law, "already decides on a shaped or observed signal: combine at most one")
        object.__setattr__(self, "filter", _stable_filter(self.filter))

    def wire(self, loop: Loop) -> Wire:
        """The core's description: the wrapped law's, deciding on the filter's output.

        Parameters
        ----------
        loop
            The loop the law runs in (passed on to the wrapped law).
        """
        kind, params, dwell, _, _, _, band = self.law.wire(loop)
        f = self.filter
        return (kind, params, dwell, "shaped", (f.A, f.B, f.C, f.D), None, band)


@dataclass(frozen=True, eq=False)
class ObserverTrigger:
    """``law`` decides on ``r - y_hat``, where ``y_hat = C x_hat`` comes from a discrete observer of the plant
    driven by the input the plant receives (after the loop's delay and saturation) and the measured ``y_q``:
    ``x_hat[k+1] = A_d x_hat[k] + B_d u[k] + L (y_q[k] - C x_hat[k])`` (see :func:`resetband.observer`,
    :func:`resetband.kalman_observer`). The controller still integrates ``e_q``."""

    law: Any
    observer: Observer

    def __post_init__(self) -> None:
        from .observer import Observer

        _check_law("law", self.law)
        if isinstance(self.law, Shaped | ObserverTrigger) or (
            isinstance(self.law, TimeRegularized) and isinstance(self.law.law, Shaped | ObserverTrigger)
        ):
            raise invalid("law", self.law, "already decides on a shaped or observed signal: combine at most one")
        if not isinstance(self.observer, Observer):
            raise invalid("observer", self.observer, "must come from resetband.observer() or kalman_observer()")

    def wire(self, loop: Loop) -> Wire:
        """The core's description (the observer's gain resolved against ``loop``).

        Parameters
        ----------
        loop
            The loop the law runs in: its ``fs`` must be the observer's, and its encoder and noise give a Kalman
            observer's default measurement noise (:meth:`Observer.resolve`).
        """
        kind, params, dwell, _, _, _, band = self.law.wire(loop)
        model, gain = self.observer.resolve(loop)
        return (kind, params, dwell, "observer", None, ((model.A, model.B, model.C, model.D), gain), band)


_LAWS = (NoReset, ZeroCrossing, ResetBand, HysteresisBand, AdaptiveBand, TimeRegularized, Shaped, ObserverTrigger)
Law = NoReset | ZeroCrossing | ResetBand | HysteresisBand | AdaptiveBand | TimeRegularized | Shaped | ObserverTrigger
_LAW_NAMES = (
    "NoReset, ZeroCrossing, ResetBand, HysteresisBand, AdaptiveBand, TimeRegularized, Shaped or ObserverTrigger"
)


def _check_law(name: str, law: Any) -> None:
    if not isinstance(law, _LAWS):
        raise invalid(name, law, f"must be a reset law ({_LAW_NAMES})")


@dataclass(frozen=True)
class Schedule:
    """Laws switching at given times: ``Schedule([(0.0, ZeroCrossing()), (2.75, ResetBand(80e-9))])``
    (times in s, strictly increasing, the first at 0). Segments that shape or observe share one filter or
    observer, and varying bands one array of half-widths (time ``t_k = k / fs`` from the start of the run)."""

    segments: tuple[tuple[float, Law], ...]

    def __init__(self, segments: Sequence[tuple[float, Law]]) -> None:
        if not all(isinstance(seg, tuple | list) and len(seg) == 2 for seg in segments):
            raise invalid(
                "reset", segments, "a schedule is a list of (start time in s, law) pairs: Schedule([(0.0, law)])"
            )
        segs = tuple((in_range("reset switching time", t, 0.0, MAX_SWITCH_TIME), law) for t, law in segments)
        if not segs or segs[0][0] != 0.0:
            raise invalid("reset", segments, "a schedule's first law must start at t = 0")
        if any(b[0] <= a[0] for a, b in itertools.pairwise(segs)):
            raise invalid("reset", segments, "switching times must strictly increase")
        for _, law in segs:
            if not isinstance(law, _LAWS):
                raise invalid("reset", law, f"each law must be a reset law ({_LAW_NAMES})")
        object.__setattr__(self, "segments", segs)

    def wire(self, loop: Loop) -> list[tuple[Any, ...]]:
        """``[(start_step, *law wire)]`` for the core, switching at ``round(t fs)``.

        Parameters
        ----------
        loop
            The loop the schedule runs in (its ``fs``; an observer's default measurement noise).
        """
        fs = loop.fs
        if any(not math.isfinite(t * fs) or t * fs > 2**62 for t, _ in self.segments):
            raise invalid("reset switching time", [t for t, _ in self.segments], "must be within the run")
        steps = [round(t * fs) for t, _ in self.segments]
        if len(set(steps)) != len(steps):
            raise invalid("reset", self.segments, f"switching times must be at least one sample (1/{fs:g} s) apart")
        return [(k, *law.wire(loop)) for k, (_, law) in zip(steps, self.segments, strict=True)]

    def law_at(self, t: float) -> Law:
        """The law in force at time ``t``.

        Parameters
        ----------
        t
            Time (s).
        """
        times = np.array([s[0] for s in self.segments])
        return self.segments[int(np.searchsorted(times, t, side="right")) - 1][1]


def as_schedule(reset: Law | Schedule) -> Schedule:
    """A law or a schedule, as a schedule."""
    if isinstance(reset, Schedule):
        return reset
    if isinstance(reset, _LAWS):
        return Schedule([(0.0, reset)])
    raise invalid("reset", reset, f"must be a reset law ({_LAW_NAMES}) or a Schedule")
