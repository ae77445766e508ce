"""A plant set: the plants one controller must serve (positions over the stroke, machines of a series, payloads),
as models, measured data or fits, with labels and a nominal member; and :func:`uncertain`, a set of models drawn
from ranges of physical parameters (Monte Carlo over mass, mode frequency, damping).

A set is a dimension like ``delta`` or ``seed`` (DESIGN.md, "Semantics added in the third round"): the analyses
that accept it (:func:`resetband.margins`, :func:`resetband.delta_lemma2`, :func:`resetband.sweep`,
:func:`resetband.compare_laws`, :meth:`resetband.Loop.with_`) run every member and report the worst, naming the
member (:mod:`resetband.robust`). The FRFs of a stage measured at several positions are its plant set, and the
controller is judged on the worst margin over the set (Oomen & Steinbuch, "Robust FRF-based control of motion
systems"; notes/motion-practice.md).

The nominal member is chosen by the user or is the set's *median*: on the common frequency grid
(:func:`common_grid`), ``m(omega)`` is the element-wise median over the members of ``log |P_i(j omega)|`` and the
median member is the one closest to it in the mean square, ``argmin_i mean_omega (log |P_i| - m)^2`` (the first
such member on ties). For a family ordered by one parameter (a resonance moving over the stroke, a mass), this is
the middle member.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._validate import finite, invalid
from .plant import Plant, as_plant

__all__ = ["Normal", "PlantSet", "common_grid", "median_index", "normal", "uncertain"]

#: Points per decade of the grid on which the median member is chosen.
GRID_POINTS_PER_DECADE = 50
#: Decades the grid of a model set extends beyond its slowest and fastest non-zero pole or zero.
GRID_DECADES = 1


class PlantSet:
    """The plants one controller must serve, each converted once with :func:`~resetband.plant.as_plant`.

    Parameters
    ----------
    plants
        A sequence of plants (resetband or python-control models, measured data, :class:`~resetband.FitResult` s;
        kinds may be mixed where the analysis allows each kind) or a mapping ``{label: plant}``.
    labels
        One label per plant (distinct strings or integers; default ``0, 1, ...`` or the mapping's keys).
    nominal
        The label of the nominal member; None: the set's median (module docstring).
    samples
        The parameter values each member was built from (``{name: array of len(plants)}``), as recorded by
        :func:`uncertain`; None for a set given member by member.

    Attributes
    ----------
    members
        The members as :class:`~resetband.plant.Plant` values, in order.
    labels
        Their labels (a list).
    samples
        ``{name: numpy array}`` of the parameters behind each member, or None.
    """

    def __init__(
        self,
        plants: Sequence[Any] | Mapping[Any, Any],
        labels: Sequence[Any] | None = None,
        nominal: Any = None,
        samples: Mapping[str, Any] | None = None,
    ) -> None:
        if isinstance(plants, PlantSet):
            plants = dict(zip(plants.labels, plants.members, strict=True))
        if isinstance(plants, Mapping):
            if labels is not None:
                raise invalid("labels", labels, "a mapping {label: plant} carries its labels: give no labels")
            labels, plants = list(plants.keys()), list(plants.values())
        elif isinstance(plants, str) or not isinstance(plants, Sequence):
            raise invalid("plants", plants, "must be a sequence of plants or a mapping {label: plant}")
        plants = list(plants)
        if not plants:
            raise invalid("plants", plants, "a plant set needs at least one plant")
        labels = list(range(len(plants))) if labels is None else list(labels)
        if len(labels) != len(plants):
            raise invalid("labels", labels, f"needs one label per plant ({len(plants)})")
        if not (all(isinstance(x, str) for x in labels) or all(_is_int(x) for x in labels)):
            raise invalid("labels", labels, "must be all strings or all integers")
        labels = [x if isinstance(x, str) else int(x) for x in labels]
        if len(set(labels)) != len(labels):
            raise invalid("labels", labels, "must be distinct")
        self.labels: list[Any] = labels
        self.members: tuple[Plant, ...] = tuple(
            as_plant(p, f"plants[{lab!r}]") for p, lab in zip(plants, labels, strict=True)
        )
        self.samples: dict[str, NDArray[np.float64]] | None = None
        if samples is not None:
            self.samples = {str(k): np.asarray(v, dtype=float).reshape(-1) for k, v in samples.items()}
            for k, v in self.samples.items():
                if v.size != len(plants):
                    raise invalid(f"samples[{k!r}]", v.tolist(), f"needs one value per plant ({len(plants)})")
        if nominal is None:
            self.nominal_index = median_index(self.members)
        else:
            self.nominal_index = self.index(nominal, "nominal")

    def __len__(self) -> int:
        return len(self.members)

    def __iter__(self) -> Iterator[Plant]:
        return iter(self.members)

    def __getitem__(self, label: Any) -> Plant:
        return self.members[self.index(label)]

    def __repr__(self) -> str:
        kinds = sorted({"data" if p.is_data else "fit" if p.data is not None else "model" for p in self.members})
        return (
            f"PlantSet({len(self)} plants ({', '.join(kinds)}), labels={self.labels!r}, "
            f"nominal={self.nominal_label!r})"
        )

    def index(self, label: Any, name: str = "label") -> int:
        """The position of the member labelled ``label``.

        Parameters
        ----------
        label
            A label of the set.
        name
            The parameter's name in the error message.

        Returns
        -------
        int
        """
        for i, lab in enumerate(self.labels):
            if type(lab) is type(label) or (_is_int(lab) and _is_int(label)):
                if lab == label:
                    return i
        raise invalid(name, label, f"must be one of the set's labels {self.labels!r}")

    def items(self) -> list[tuple[Any, Plant]]:
        """``[(label, member), ...]`` in order.

        Returns
        -------
        list
        """
        return list(zip(self.labels, self.members, strict=True))

    @property
    def nominal(self) -> Plant:
        """The nominal member (the user's choice or the set's median)."""
        return self.members[self.nominal_index]

    @property
    def nominal_label(self) -> Any:
        """The label of :attr:`nominal`."""
        return self.labels[self.nominal_index]

    def with_nominal(self, nominal: Any) -> PlantSet:
        """The same set with another nominal member.

        Parameters
        ----------
        nominal
            A label of the set, or None for the median.

        Returns
        -------
        PlantSet
        """
        return PlantSet(list(self.members), self.labels, nominal, self.samples)

    def response(self, omega: Any) -> NDArray[np.complex128]:
        """``P_i(j omega)`` of every member as measured, shape ``(len(set), len(omega))``.

        Parameters
        ----------
        omega
            Frequencies (rad/s), 1-D; within the measured range of every data member.

        Returns
        -------
        numpy.ndarray
        """
        w = np.asarray(omega, dtype=float).reshape(-1)
        return np.array([p.response(w) for p in self.members])


def _is_int(x: Any) -> bool:
    return isinstance(x, int | np.integer) and not isinstance(x, bool)


def common_grid(members: Sequence[Plant]) -> NDArray[np.float64]:
    """The log-spaced grid (rad/s, :data:`GRID_POINTS_PER_DECADE`) on which the members are compared: the
    intersection of the measured ranges of the data members, or for models alone :data:`GRID_DECADES` beyond their
    slowest and fastest non-zero pole or zero (1 to 1e4 rad/s for models without one).

    Parameters
    ----------
    members
        The plants.

    Returns
    -------
    numpy.ndarray
    """
    ranges = [p.omega_range for p in members if p.omega_range is not None]
    if ranges:
        lo, hi = max(r[0] for r in ranges), min(r[1] for r in ranges)
        if not lo < hi:
            raise invalid("plants", [list(r) for r in ranges], "the measured ranges of the data have no overlap")
    else:
        mags = [
            abs(z)
            for p in members
            for z in np.concatenate([p.rational().poles(), p.rational().zeros()])
            if math.isfinite(abs(z)) and abs(z) > 0
        ]
        lo, hi = (min(mags) / 10**GRID_DECADES, max(mags) * 10**GRID_DECADES) if mags else (1.0, 1e4)
    n = max(math.ceil(math.log10(hi / lo) * GRID_POINTS_PER_DECADE), 2)
    return np.geomspace(lo, hi, n)


def median_index(members: Sequence[Plant]) -> int:
    """The index of the median member: ``argmin_i mean_omega (log |P_i(j omega)| - m(omega))^2`` with ``m`` the
    element-wise median of ``log |P_i|`` over the members, on :func:`common_grid` (the first such member on ties)."""
    if len(members) <= 2:
        return 0
    w = common_grid(members)
    with np.errstate(divide="ignore"):
        logmag = np.log(np.abs(np.array([p.response(w) for p in members])))
    logmag = np.where(np.isfinite(logmag), logmag, -745.0)  # |P| = 0 at a zero on the grid: the smallest double
    dist = np.mean((logmag - np.median(logmag, axis=0)) ** 2, axis=1)
    return int(np.argmin(dist))


@dataclass(frozen=True)
class Normal:
    """A normally distributed parameter of :func:`uncertain`: ``mean`` and standard deviation ``std``."""

    mean: float
    std: float


def normal(mean: float, std: float) -> Normal:
    """A normally distributed parameter for :func:`uncertain` (a pair ``(lo, hi)`` is uniform).

    Parameters
    ----------
    mean
        The mean.
    std
        The standard deviation (>= 0).

    Returns
    -------
    Normal
    """
    m, s = finite("mean", mean), finite("std", std)
    if s < 0:
        raise invalid("std", std, "the standard deviation must be >= 0")
    return Normal(m, s)


def uncertain(
    build: Callable[..., Any], n: int, seed: int = 0, nominal: Any = None, **ranges: Any
) -> PlantSet:
    """A set of ``n`` plants ``build(**parameters)``, each parameter drawn from its range: a pair ``(lo, hi)`` is
    uniform on ``[lo, hi)``, :func:`normal` ``(mean, std)`` is Gaussian, a number is held fixed.

    The draws come from ``numpy.random.default_rng(seed)``, ``n`` per parameter in the order the ranges are given,
    so a set is reproducible from its seed; they are recorded as the set's ``samples``.

    Parameters
    ----------
    build
        Returns one plant (a model, data or a fit) from keyword parameters, e.g. ``build(m=..., f_res=...)``.
    n
        Number of members (>= 1).
    seed
        Seed of the draws.
    nominal
        The nominal member's label (0 to n-1); None: the set's median.
    **ranges
        One entry per parameter of ``build``.

    Returns
    -------
    PlantSet
        Labels ``0 .. n-1``; ``samples[name]`` the value of each parameter per member.

    Examples
    --------
    >>> import resetband as rb
    >>> s = rb.uncertain(lambda m: rb.tf([1.0], [m, 0.0, 0.0]), n=5, seed=1, m=(0.9, 1.1))
    >>> len(s), s.samples["m"].shape
    (5, (5,))
    """
    if not callable(build):
        raise invalid("build", build, "must be a function returning one plant from keyword parameters")
    if not _is_int(n) or n < 1:
        raise invalid("n", n, "must be an integer >= 1 (the number of plants)")
    if not _is_int(seed) or not 0 <= seed < 2**64:
        raise invalid("seed", seed, "must be an integer in [0, 2**64)")
    if not ranges:
        raise invalid("ranges", ranges, "give at least one parameter range, e.g. m=(0.9, 1.1)")
    rng = np.random.default_rng(int(seed))
    samples: dict[str, NDArray[np.float64]] = {}
    for name, spec in ranges.items():
        if isinstance(spec, Normal):
            samples[name] = rng.normal(spec.mean, spec.std, n) if spec.std > 0 else np.full(n, spec.mean)
        elif isinstance(spec, tuple | list) and len(spec) == 2:
            lo, hi = finite(name, spec[0]), finite(name, spec[1])
            if not lo < hi:
                raise invalid(name, spec, "a uniform range (lo, hi) needs lo < hi")
            samples[name] = rng.uniform(lo, hi, n)
        elif isinstance(spec, int | float | np.integer | np.floating) and not isinstance(spec, bool):
            samples[name] = np.full(n, finite(name, spec))
        else:
            raise invalid(name, spec, "must be (lo, hi) (uniform), resetband.normal(mean, std) or a number (fixed)")
    plants = [build(**{k: float(v[i]) for k, v in samples.items()}) for i in range(n)]
    return PlantSet(plants, nominal=nominal, samples=samples)
