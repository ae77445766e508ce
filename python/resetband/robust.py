"""Analyses over a plant set: one mechanism, :func:`over_plants`, runs a single-plant analysis on every member of a
:class:`~resetband.PlantSet` and collects the results in a :class:`PlantSetResult` that names the worst member.

A plant set is a dimension like ``delta`` or ``seed`` (DESIGN.md, third round): worst cases are maxima (or
minima) over it, and every worst value equals the extreme of the per-plant calls. The frequency-domain analyses
(:func:`resetband.margins`, :func:`resetband.delta_lemma2`, :func:`resetband.delta_multisine`) accept a set in
place of their ``plant`` through :func:`over_plants`; the simulations take it as the ``plant`` axis of
:func:`resetband.sweep` (:class:`LoopSet`, from ``Loop.with_(plant=PlantSet)``).

A member's warning is re-emitted once with the member's label in front; a member's error is re-raised with its
label in the message (same exception class).
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from ._validate import invalid
from .errors import ResetbandError
from .plantset import PlantSet

if TYPE_CHECKING:
    from .loop import Loop
    from .plotting import ControlPlot
    from .signals import Signal
    from .sweep_result import SweepResult

__all__ = ["LoopSet", "PlantSetResult", "SetMargins", "SetRule", "SetVerdict", "over_plants"]

F = TypeVar("F", bound=Callable[..., Any])


class _PerPlant:
    """One item per member of a plant set (``self.plants``, ``self._items``), indexed by the members' labels."""

    plants: PlantSet
    _items: tuple[Any, ...]

    @property
    def labels(self) -> list[Any]:
        """The members' labels."""
        return self.plants.labels

    def __len__(self) -> int:
        return len(self._items)

    def __iter__(self) -> Iterator[Any]:
        return iter(self._items)

    def __getitem__(self, label: Any) -> Any:
        return self._items[self.plants.index(label)]


class PlantSetResult(_PerPlant):
    """The results of one analysis on every member of a plant set, in the set's order.

    Parameters
    ----------
    plants
        The set.
    results
        One result per member.

    Attributes
    ----------
    plants
        The :class:`~resetband.PlantSet`.
    results
        The per-plant results (a tuple); ``res[label]`` is one of them.
    """

    def __init__(self, plants: PlantSet, results: Sequence[Any]) -> None:
        self.plants = plants
        self.results = self._items = tuple(results)

    def values(self, attribute: str | Callable[[Any], float]) -> NDArray[np.float64]:
        """``float(result.attribute)`` (or ``float(attribute(result))``) of every member, in order.

        Parameters
        ----------
        attribute
            An attribute of the per-plant results (``"phase_margin"``, ``"delta"``, ...) or a function of one
            (``lambda r: r.metrics["max_abs_e"]``).

        Returns
        -------
        numpy.ndarray
        """
        get = attribute if callable(attribute) else (lambda r: getattr(r, attribute))
        return np.array([float(get(r)) for r in self.results])

    def worst(
        self, attribute: str | Callable[[Any], float], how: str = "max", key: Callable[[float], float] | None = None
    ) -> tuple[Any, float]:
        """``(label, value)`` of the member whose ``attribute`` is the largest (``how="max"``) or smallest
        (``"min"``), NaN ignored (the first member on ties; ``(None, nan)`` if all are NaN).

        Parameters
        ----------
        attribute
            As in :meth:`values`.
        how
            ``"max"`` or ``"min"``.
        key
            Compare ``key(value)`` instead of the value (e.g. ``abs``); the value itself is returned.

        Returns
        -------
        tuple
        """
        if how not in ("max", "min"):
            raise invalid("how", how, "must be 'max' or 'min'")
        v = self.values(attribute)
        k = v if key is None else np.array([key(x) for x in v])
        if np.all(np.isnan(k)):
            return None, math.nan
        i = int(np.nanargmax(k) if how == "max" else np.nanargmin(k))
        return self.labels[i], float(v[i])

    def __repr__(self) -> str:
        return f"{type(self).__name__}({len(self)} plants, labels={self.labels!r})"


class SetVerdict(PlantSetResult):
    """Stability verdicts on every member of a plant set (:func:`resetband.hbeta`,
    :func:`resetband.sampled_stability`, the margins' verdicts): the set is stable only if every member is, and
    :attr:`unstable` names the failing ones."""

    @property
    def stable(self) -> bool | None:
        """True if every member's verdict is stable, False if one is unstable, None if one has no verdict."""
        verdicts = [getattr(r, "stable", None) for r in self.results]
        if any(v is False for v in verdicts):
            return False
        return True if all(v is True for v in verdicts) else None

    @property
    def unstable(self) -> list[Any]:
        """The labels of the members whose verdict is unstable."""
        return [lab for lab, r in zip(self.labels, self.results, strict=True) if getattr(r, "stable", None) is False]

    @property
    def verdict(self) -> str:
        """One line: every member stable, or which are unstable (with the first one's verdict)."""
        n = len(self)
        if self.unstable:
            first = self[self.unstable[0]]
            return f"unstable on {len(self.unstable)} of {n} plants {self.unstable}: {getattr(first, 'verdict', first)}"
        if self.stable:
            return f"stable on all {n} plants"
        missing = [lab for lab, r in zip(self.labels, self.results, strict=True) if getattr(r, "stable", None) is None]
        return f"no verdict on {len(missing)} of {n} plants {missing}"


class SetMargins(SetVerdict):
    """:func:`resetband.margins` of every member of a plant set, with the worst over the set and which member:
    ``phase_margin`` the smallest (signed) phase margin, ``gain_margin`` the one closest to 0 dB,
    ``modulus_margin`` the smallest (``peak_sensitivity`` the largest, the same member); ``stable`` True only if
    every member's verdict is stable (:attr:`unstable` names the failing ones)."""

    @property
    def phase_margin(self) -> float:
        """The smallest phase margin over the set (deg)."""
        return self.worst("phase_margin", "min")[1]

    @property
    def phase_margin_plant(self) -> Any:
        """The label of the member with :attr:`phase_margin`."""
        return self.worst("phase_margin", "min")[0]

    @property
    def gain_margin(self) -> float:
        """The gain margin closest to 0 dB over the set (dB, signed)."""
        return self.worst("gain_margin", "min", abs)[1]

    @property
    def gain_margin_plant(self) -> Any:
        """The label of the member with :attr:`gain_margin`."""
        return self.worst("gain_margin", "min", abs)[0]

    @property
    def modulus_margin(self) -> float:
        """The smallest modulus margin ``min_i min_omega |1 + L_i(j omega)|`` over the set."""
        return self.worst("modulus_margin", "min")[1]

    @property
    def peak_sensitivity(self) -> float:
        """The largest peak sensitivity over the set (``1 / modulus_margin``)."""
        return self.worst("peak_sensitivity", "max")[1]

    @property
    def modulus_margin_plant(self) -> Any:
        """The label of the member with the smallest modulus margin (the largest peak sensitivity)."""
        return self.worst("modulus_margin", "min")[0]

    @property
    def worst_plant(self) -> Any:
        """The member closest to instability: an unstable one if any, else the smallest modulus margin."""
        return self.unstable[0] if self.unstable else self.modulus_margin_plant

    def __str__(self) -> str:
        lines = [f"Margins over {len(self)} plants (nominal {self.plants.nominal_label!r}):"]
        lines.append(f"  {'plant':>10} {'crossover':>12} {'PM (deg)':>9} {'GM (dB)':>9} {'|S|max':>8}")
        for lab, m in zip(self.labels, self.results, strict=True):
            row = f"{m.crossover:12.5g} {m.phase_margin:9.2f} {m.gain_margin:9.2f} {m.peak_sensitivity:8.4g}"
            lines.append(f"  {lab!s:>10} {row}")
        lines.append(f"  worst phase margin {self.phase_margin:.2f} deg on {self.phase_margin_plant!r}")
        lines.append(f"  worst gain margin {self.gain_margin:.2f} dB on {self.gain_margin_plant!r}")
        lines.append(
            f"  worst modulus margin {self.modulus_margin:.4g} (peak |S| {self.peak_sensitivity:.4g}) on "
            f"{self.modulus_margin_plant!r}"
        )
        lines.append(f"  verdict: {self.verdict}")
        return "\n".join(lines)

    def plot(self, omega: Any = None, ax: Any = None, hz: bool = False) -> ControlPlot:
        """The open loops of every member as a band of curves with the worst member highlighted
        (:func:`resetband.plotting.plant_set_plot`).

        Parameters
        ----------
        omega
            Frequencies (rad/s); None: a decade beyond the outermost crossover of the set.
        ax
            Two axes (magnitude, phase), or None for a new figure.
        hz
            Frequency axis in Hz.

        Returns
        -------
        ControlPlot
        """
        from .plotting import plant_set_plot

        return plant_set_plot(self, omega=omega, ax=ax, hz=hz)


class SetRule(PlantSetResult):
    """A closed-form reset band on every member of a plant set: the set's band is the largest,
    ``delta = max_i delta_i`` (a band no member's steady-state error enters), on member :attr:`plant`."""

    @property
    def delta(self) -> float:
        """The largest band over the set (m)."""
        return self.worst("delta", "max")[1]

    @property
    def plant(self) -> Any:
        """The label of the member that needs the largest band."""
        return self.worst("delta", "max")[0]

    def __float__(self) -> float:
        return self.delta

    def __str__(self) -> str:
        rows = ", ".join(f"{lab!s}: {float(r):.4g}" for lab, r in zip(self.labels, self.results, strict=True))
        return f"reset band over {len(self)} plants: delta = {self.delta:.6g} m on {self.plant!r} ({rows})"


def _each(labels: Sequence[Any], items: Sequence[Any], call: Callable[[Any], Any], stacklevel: int) -> list[Any]:
    """``call(item)`` for every member's item; warnings re-emitted and errors re-raised with the member's label."""
    out = []
    for label, member in zip(labels, items, strict=True):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                out.append(call(member))
            except ResetbandError as exc:
                raise _labelled(exc, label) from exc
        for w in caught:
            warnings.warn(f"plant {label!r}: {w.message}", w.category, stacklevel=stacklevel)
    return out


def _labelled(exc: Exception, label: Any) -> Exception:
    try:
        return type(exc)(f"plant {label!r} of the set: {exc}")
    except TypeError:  # pragma: no cover - every resetband error takes a message
        exc.add_note(f"plant {label!r} of the set")
        return exc


def over_plants(result: type[PlantSetResult]) -> Callable[[F], F]:
    """Makes a single-plant analysis ``fn(plant, ...)`` accept a :class:`~resetband.PlantSet` as ``plant``: it
    then runs on every member (the other arguments unchanged) and returns ``result(set, [fn(member, ...), ...])``.

    Parameters
    ----------
    result
        The :class:`PlantSetResult` subclass collecting the per-plant results.

    Returns
    -------
    callable
        The decorator.
    """

    def decorate(fn: F) -> F:
        @functools.wraps(fn)
        def wrapper(plant: Any, *args: Any, **kwargs: Any) -> Any:
            if isinstance(plant, PlantSet):
                return result(plant, _each(plant.labels, plant.members, lambda p: fn(p, *args, **kwargs), 3))
            return fn(plant, *args, **kwargs)

        return wrapper  # type: ignore[return-value]

    return decorate


class LoopSet(_PerPlant):
    """One loop per member of a plant set (``Loop.with_(plant=PlantSet)``): the same controller, sensor, law,
    noise and disturbance on every plant. Its batched runs go through :func:`resetband.sweep` with the set as the
    ``plant`` axis, so one core call simulates every plant (lanes of one SIMD batch carry different plants).

    Parameters
    ----------
    base
        The loop whose plant is replaced.
    plants
        The set.

    Attributes
    ----------
    base
        The loop on the set's nominal member.
    plants
        The :class:`~resetband.PlantSet`.
    loops
        One :class:`~resetband.Loop` per member, in order.
    """

    def __init__(self, base: Loop, plants: PlantSet) -> None:
        if not isinstance(plants, PlantSet):
            raise invalid("plants", plants, "must be a resetband.PlantSet")
        self.plants = plants
        self.loops: tuple[Loop, ...] = tuple(_each(plants.labels, plants.members, lambda p: base.with_(plant=p), 4))
        self._items = self.loops
        self.base = self.loops[plants.nominal_index]

    def __repr__(self) -> str:
        return f"LoopSet({len(self)} plants, labels={self.labels!r}, base={self.base!r})"

    def with_(self, **changes: Any) -> LoopSet:
        """The same set with other loop arguments (``plant`` replaces the set).

        Parameters
        ----------
        **changes
            Arguments of :meth:`resetband.Loop.with_`.

        Returns
        -------
        LoopSet
        """
        plants = changes.pop("plant", self.plants)
        return self.base.with_(**changes).with_(plant=plants)

    def simulate(
        self, reference: Signal | Any, duration: float, record: bool = True, window_start: float | None = None
    ) -> PlantSetResult:
        """:meth:`resetband.Loop.simulate` on every member, with its trajectories (a member that diverges raises,
        naming it). For metrics only, :meth:`sweep` runs every member in one batched core call.

        Parameters
        ----------
        reference, duration, record, window_start
            As in :meth:`resetband.Loop.simulate`.

        Returns
        -------
        PlantSetResult
            One :class:`~resetband.SimulationResult` per member (``res[label]``).
        """
        runs = _each(self.labels, self.loops, lambda lp: lp.simulate(reference, duration, record, window_start), 3)
        return PlantSetResult(self.plants, runs)

    def sweep(self, **axes: Any) -> SweepResult:
        """:func:`resetband.sweep` of the nominal loop with the set as its ``plant`` axis: one batched core call
        for every member (``s.sweep(omega=w, amplitude=A)`` is S_sigma per plant; ``s.sweep(reference=r,
        duration=T)`` the metrics of :meth:`simulate` without the trajectories).

        Parameters
        ----------
        **axes
            Arguments of :func:`resetband.sweep` (not ``plant``).

        Returns
        -------
        SweepResult
            A ``plant`` dimension labelled by the set: ``.sel(plant=label)``, ``.reduce("plant", "max")``.
        """
        from .sweep import sweep

        return sweep(self, **axes)

    def s_sigma(self, omega: Any, amplitude: float, periods: float = 2, settle: float | None = None) -> SweepResult:
        """``S_sigma(omega)`` of every member in one batched core call, dimensions ``("omega", "plant")``; each
        member's curve equals its loop's :meth:`resetband.Loop.s_sigma`.

        Parameters
        ----------
        omega, amplitude, periods, settle
            As in :meth:`resetband.Loop.s_sigma`.

        Returns
        -------
        SweepResult
        """
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        return self.sweep(omega=w, amplitude=amplitude, periods=periods, settle=settle)
