"""The result of a sweep: metrics labelled by the swept axes (:class:`SweepResult`), with selection, reduction
over a dimension, tables and plots."""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ._lazy import optional
from ._validate import finite, invalid
from .flags import SATURATION_FLAG, divergence_text, flagged, run_flags
from .loop import SSigmaDecibels, SSigmaResult
from .reset import Law, Schedule

if TYPE_CHECKING:
    import pandas as pd
    import xarray as xr

    from .plotting import ControlPlot

__all__ = ["FIELDS", "REDUCTIONS", "SweepResult"]

#: Metric fields of a :class:`SweepResult`.
FIELDS = (
    "s",
    "s_q",
    "max_abs_e",
    "max_abs_e_q",
    "rms",
    "rms_q",
    "resets_per_period",
    "resets_window",
    "resets_total",
    "diverged",
    "diverged_at",
    "diverged_u",
    "diverged_value",
    "saturation",
    "saturation_total",
    "u_peak",
)
#: Fixed coordinates a scenario's label names beside its dimensions (the run a warning is about).
_NAMED_FIXED = ("amplitude", "seed")
#: The named reductions of :meth:`SweepResult.reduce` (besides quantiles, given as a number in [0, 1]).
REDUCTIONS = ("max", "mean", "min")


class SweepResult(SSigmaDecibels):
    """Metrics of a sweep, labelled by its axes (dict-of-numpy, in the manner of an ``xarray.Dataset``).

    Attributes
    ----------
    dims
        Names of the axes, in order (a grid: the swept parameters in the order of :data:`AXES`; a list of
        scenarios: ``("scenario",)``).
    coords
        Coordinate values: a 1-D array per dimension, a 0-D array per parameter held fixed, and for a list of
        scenarios a 1-D array along ``scenario`` per key any scenario sets (NaN or None where unset, except
        ``q``, ``noise_std`` and ``seed``: the values used). ``q`` is NaN for an ideal sensor; ``plant``,
        ``controller`` and ``reset`` hold the objects, or the labels when given as a mapping.
    data
        The metrics, each an array of shape :attr:`shape`:

        - ``s``, ``s_q``: ``S_sigma = max |e| / A`` over the window (eq. (Ssigma)) for the true error ``r - y``
          and the measured error ``r - y_q``, with ``A`` the reference amplitude (its peak for other references);
        - ``max_abs_e``, ``max_abs_e_q``: ``max |e|`` itself (m); ``rms``, ``rms_q``: RMS of ``e`` over the window;
        - ``resets_per_period``, ``resets_window`` (in the window), ``resets_total`` (the whole run);
        - ``diverged`` (bool) and ``diverged_at`` (time in s, NaN where the run stayed bounded), ``diverged_u``
          (True where ``|u|`` left its bound, not ``|y|``) and ``diverged_value`` (the value that left it). Error
          metrics are NaN where the run diverged; reset counts then stop at the divergence;
        - ``saturation`` (share of the window's samples at the actuator limit), ``saturation_total`` (of the run)
          and ``u_peak`` (the peak ``|u|`` the controller requested);
        - ``missing`` (bool): the scenario's chunk failed on the executor (after Dask's retries), its metrics are
          NaN and its counts -1 (an :class:`~resetband.sweep_run.IncompleteSweepWarning` said so).

        A diverged run, or one with more than ``attrs["saturation_flag"]`` (default
        :data:`~resetband.flags.SATURATION_FLAG`) of its window at the limit, is flagged (:attr:`flags`): the
        ``flag`` column of :meth:`to_pandas` says ``"diverged"`` or ``"saturated N %"`` and plots draw it apart from
        the curves.
    attrs
        Run information: ``fs``, ``periods``, ``n_chunks``, ``n_scenarios``, ``run_steps``, the timings
        ``build_time``, ``core_time`` (local runs) and ``elapsed`` in seconds and, on a Dask cluster,
        ``workers`` (scenarios run by each worker address).
    """

    def __init__(
        self,
        dims: tuple[str, ...],
        coords: dict[str, NDArray[Any]],
        data: dict[str, NDArray[Any]],
        attrs: dict[str, Any] | None = None,
    ) -> None:
        self.dims = tuple(dims)
        self.coords = dict(coords)
        self.data = dict(data)
        self.attrs = dict(attrs or {})

    @property
    def shape(self) -> tuple[int, ...]:
        """Lengths of the dimensions."""
        return tuple(self.coords[d].shape[0] for d in self.dims)

    @property
    def sizes(self) -> dict[str, int]:
        """``{dim: length}``."""
        return dict(zip(self.dims, self.shape, strict=True))

    @property
    def size(self) -> int:
        """Number of scenarios."""
        return math.prod(self.shape)

    def __getitem__(self, name: str) -> NDArray[Any]:
        if name in self.data:
            return self.data[name]
        if name in self.coords:
            return self.coords[name]
        raise KeyError(f"{name!r} is neither a field {tuple(self.data)} nor a coordinate {tuple(self.coords)}")

    def __getattr__(self, name: str) -> NDArray[Any]:
        state = self.__dict__
        if not name.startswith("_"):
            for part in ("data", "coords"):
                if name in state.get(part, ()):
                    return state[part][name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __len__(self) -> int:
        return self.shape[0] if self.dims else 1

    def __repr__(self) -> str:
        dims = ", ".join(f"{d}: {n}" for d, n in self.sizes.items())
        fixed = {k: v.item() for k, v in self.coords.items() if v.ndim == 0}
        return f"SweepResult(dims=({dims}), fixed={fixed}, fields={list(self.data)})"

    def isel(self, **indexers: int | slice | Sequence[int] | NDArray[Any]) -> SweepResult:
        """Selection by position along dimensions: an integer drops the dimension (its coordinate becomes fixed),
        a slice or a sequence keeps it.

        Parameters
        ----------
        **indexers
            ``dimension=position`` (an integer, a slice, or a sequence of integers).
        """
        index: list[Any] = [slice(None)] * len(self.dims)
        for name, ix in indexers.items():
            if name not in self.dims:
                raise invalid("dimension", name, f"must be one of {self.dims}")
            index[self.dims.index(name)] = ix
        return self._take(tuple(index))

    def sel(self, **indexers: Any) -> SweepResult:
        """Selection by coordinate value: ``res.sel(delta=20e-6)`` drops ``delta``; ``res.sel(omega=[10, 50])``
        keeps ``omega`` with the two values. Numbers match to 1e-12 relative, other values by ``==``.

        A coordinate along ``scenario`` that is not a dimension (a list of scenarios) selects the scenarios
        whose value matches: ``res.sel(delta=20e-6)`` keeps ``scenario``.

        Parameters
        ----------
        **indexers
            ``coordinate=value`` (a value or a sequence of values).
        """
        index: list[Any] = [slice(None)] * len(self.dims)
        for name, value in indexers.items():
            if name not in self.coords:
                raise invalid("coordinate", name, f"must be one of {tuple(self.coords)}")
            coord = self.coords[name]
            if name in self.dims:
                many = np.ndim(value) > 0 and not isinstance(value, Law | Schedule)
                wanted = list(value) if many else [value]
                found = [_position(coord, name, v) for v in wanted]
                index[self.dims.index(name)] = found if many else found[0]
            elif coord.ndim == 1 and len(self.dims) == 1 and coord.shape[0] == self.shape[0]:
                mask = _matches(coord, value)
                previous = index[0]
                index[0] = mask if isinstance(previous, slice) else mask & previous
            else:
                raise invalid("coordinate", name, "is fixed in this sweep: nothing to select")
        return self._take(tuple(index))

    def _take(self, index: tuple[Any, ...]) -> SweepResult:
        dims = []
        coords = {k: v for k, v in self.coords.items() if v.ndim == 0}
        for d, ix in zip(self.dims, index, strict=True):
            if np.ndim(ix) == 0 and not isinstance(ix, slice):
                coords[d] = _select(self.coords[d], (ix,))
            else:
                dims.append(d)
        # Non-dimension coordinates along the single dimension of a list of scenarios follow the selection.
        for k, v in self.coords.items():
            if k not in self.dims and v.ndim == 1:
                coords[k] = _select(v, index[:1])
        for d, ix in zip(self.dims, index, strict=True):
            if d in dims:
                coords[d] = _select(self.coords[d], (ix,))
        data = {k: _select(v, index) for k, v in self.data.items()}
        return SweepResult(tuple(dims), coords, data, self.attrs)

    def scenario_label(self, index: int) -> str:
        """The coordinates of the scenario at flat position ``index`` (C order over :attr:`shape`), e.g.
        ``"omega=50, delta=2e-05"``, with its divergence time if it diverged.

        Parameters
        ----------
        index
            Flat position of the scenario, ``0 .. size - 1``.
        """
        pos = np.unravel_index(index, self.shape) if self.dims else ()
        if self.dims == ("scenario",):
            parts = [f"scenario {index}"] + [
                f"{k}={_label(_item(v[index]))}" for k, v in self.coords.items() if k != "scenario" and v.ndim == 1
            ]
        else:
            parts = [f"{d}={_label(_item(self.coords[d][i]))}" for d, i in zip(self.dims, pos, strict=True)]
        fixed = [f"{k}={_label(_item(v))}" for k, v in self.coords.items() if v.ndim == 0 and k in _NAMED_FIXED]
        label = ", ".join(parts)
        at = self.data["diverged_at"].reshape(-1)[index] if "diverged_at" in self.data else math.nan
        if math.isfinite(at) and "diverged_u" in self.data:
            on_u, value = self.data["diverged_u"].reshape(-1)[index], self.data["diverged_value"].reshape(-1)[index]
            label += f" ({divergence_text(bool(on_u), float(value), float(at))})"
        elif math.isfinite(at):
            label += f" (diverged at t = {at:.4g} s)"
        return label + (f"; {', '.join(fixed)}" if fixed else "")

    @property
    def flags(self) -> NDArray[Any]:
        """Per run ``"diverged"``, ``"saturated N %"`` (more than ``attrs["saturation_flag"]``, default
        :data:`~resetband.flags.SATURATION_FLAG`, of the window at the actuator limit) or ``""``."""
        return run_flags(self.data["diverged"], self.data.get("saturation", ()), self.attrs.get("saturation_flag"))

    @property
    def flagged(self) -> NDArray[np.bool_]:
        """Per run: diverged or mostly saturated (see :attr:`flags`)."""
        return flagged(self.data["diverged"], self.data.get("saturation", ()), self.attrs.get("saturation_flag"))

    def reduce(self, dim: str, how: str | float = "max") -> SweepResult:
        """The result with dimension ``dim`` reduced: every metric by ``how``, one of :data:`REDUCTIONS`
        (``"max"``, ``"mean"``, ``"min"``) or a quantile in [0, 1] (``0.95``; ``0.5`` the median; numpy's linear
        interpolation), e.g. the worst case over noise seeds ``res.reduce("seed", "max")``.

        A diverged run has NaN error metrics, so a reduction over it is NaN (no bound is known); ``diverged``
        becomes "some run along ``dim`` diverged" and ``diverged_at`` the earliest divergence time. Counts stay
        integers for ``"max"`` and ``"min"``. ``attrs["reduced"]`` lists the reductions applied.

        Parameters
        ----------
        dim
            The dimension to reduce, one of :attr:`dims` (``"seed"``, ``"omega"``, ...).
        how
            ``"max"``, ``"mean"``, ``"min"`` or a quantile in [0, 1].

        Returns
        -------
        SweepResult
            Without ``dim``.
        """
        if dim not in self.dims:
            raise invalid("dim", dim, f"must be one of the dimensions {self.dims}")
        if isinstance(how, str):
            if how not in REDUCTIONS:
                raise invalid("how", how, f"must be one of {REDUCTIONS} or a quantile in [0, 1]")
            fn: Callable[..., NDArray[Any]] = getattr(np, how)
        else:
            qv = finite("how", how)
            if not 0.0 <= qv <= 1.0:
                raise invalid("how", how, f"a quantile must be in [0, 1] (or one of {REDUCTIONS})")

            def fn(x: NDArray[Any], axis: int) -> NDArray[Any]:
                return np.quantile(x, qv, axis=axis)

        axis = self.dims.index(dim)
        data: dict[str, NDArray[Any]] = {}
        for k, v in self.data.items():
            if k in ("diverged", "missing", "diverged_u"):
                data[k] = np.any(v, axis=axis)
            elif k == "diverged_value":
                data[k] = np.fmax.reduce(v, axis=axis)
            elif k == "diverged_at":
                data[k] = np.fmin.reduce(v, axis=axis)
            else:
                data[k] = fn(v, axis=axis)
        coords = {k: v for k, v in self.coords.items() if k != dim and (k in self.dims or v.ndim == 0)}
        attrs = {**self.attrs, "reduced": [*self.attrs.get("reduced", []), (dim, how)]}
        return SweepResult(tuple(d for d in self.dims if d != dim), coords, data, attrs)

    def s_sigma_curves(self) -> list[SSigmaResult]:
        """One :class:`~resetband.loop.SSigmaResult` against ``omega`` per combination of the other dimensions,
        labelled by their values (``"delta=2e-05"``)."""
        if "omega" not in self.dims:
            raise invalid("omega", None, "S_sigma curves need a sweep with an omega dimension")
        others = [d for d in self.dims if d != "omega"]
        curves = []
        for combo in itertools.product(*(range(self.sizes[d]) for d in others)):
            sub = self.isel(**dict(zip(others, combo, strict=True)))
            curves.append(sub._s_sigma_curve(", ".join(f"{d}={_label(sub.coords[d].item())}" for d in others)))
        return curves

    def _s_sigma_curve(self, label: str) -> SSigmaResult:
        """This result, whose only dimension is ``omega``, as one S_sigma curve named ``label``."""
        amplitude = self.coords.get("amplitude")
        return SSigmaResult(
            omega=self.coords["omega"],
            s=self.data["s"],
            s_q=self.data["s_q"],
            resets_per_period=self.data["resets_per_period"],
            amplitude=math.nan if amplitude is None else float(amplitude),
            label=label,
            diverged=self.data["diverged"],
            **{k: self.data[k] for k in ("saturation", "saturation_total", "u_peak") if k in self.data},
            saturation_flag=self.attrs.get("saturation_flag", SATURATION_FLAG),
        )

    def plot(self, seeds: str | tuple[float, float] = "minmax", **kwargs: Any) -> ControlPlot:
        """S_sigma in dB against omega, one curve per combination of the other dimensions (see
        :func:`resetband.plotting.s_sigma_plot`; ``measured=True`` adds the measured-error curves, ``hz=True`` a
        Hz axis). With a ``seed`` dimension the seeds are not drawn one by one: each curve is their median, with a
        shaded band from the minimum to the maximum (``seeds="minmax"``) or between two quantiles (``seeds=(0.05,
        0.95)``). With more than :data:`resetband.plotting.MAX_LEGEND` curves the legend labels evenly spaced ones.

        Parameters
        ----------
        seeds
            With a ``seed`` dimension: ``"minmax"`` shades from the minimum to the maximum over the seeds, a pair
            of quantiles ``(low, high)`` in [0, 1] between those.
        **kwargs
            Passed to :func:`resetband.plotting.s_sigma_plot`.
        """
        from .plotting import s_sigma_plot

        if "seed" not in self.dims or self.sizes["seed"] < 2:
            return s_sigma_plot(self.s_sigma_curves(), **kwargs)
        if seeds == "minmax":
            low, high = "min", "max"
        else:
            try:
                low, high = (finite("seeds", v) for v in seeds)  # type: ignore[union-attr]
            except (TypeError, ValueError) as exc:
                raise invalid("seeds", seeds, "must be 'minmax' or a pair of quantiles (low, high)") from exc
            if not 0.0 <= low < high <= 1.0:
                raise invalid("seeds", seeds, "quantiles must satisfy 0 <= low < high <= 1")
        n = self.sizes["seed"]
        median = [
            c if c.label else dataclasses.replace(c, label=f"median of {n} seeds")
            for c in self.reduce("seed", 0.5).s_sigma_curves()
        ]
        lows, highs = (self.reduce("seed", h).s_sigma_curves() for h in (low, high))
        bands = [(lo.s, hi.s) for lo, hi in zip(lows, highs, strict=True)]
        return s_sigma_plot(median, bands=bands, **kwargs)

    def to_pandas(self) -> pd.DataFrame:
        """A long table, one row per scenario: a column per coordinate (fixed ones repeated), then the fields, then
        ``flag`` (``"diverged"``, ``"saturated N %"`` or ``""``, :attr:`flags`).

        Needs pandas (``pip install pandas``, or the ``pandas`` extra); without it an ``ImportError`` says so.
        """
        pd = optional("pandas", "SweepResult.to_pandas()")

        n = self.size
        columns: dict[str, Any] = {}
        grids = np.indices(self.shape).reshape(len(self.dims), -1) if self.dims else np.zeros((0, 1), int)
        for i, d in enumerate(self.dims):
            columns[d] = self.coords[d][grids[i]]
        for k, v in self.coords.items():
            if k in self.dims:
                continue
            columns[k] = np.repeat(v[None], n, axis=0) if v.ndim == 0 else v
        for k, v in self.data.items():
            columns[k] = v.reshape(-1)
        if "diverged" in self.data:
            columns["flag"] = self.flags.reshape(-1)
        return pd.DataFrame(columns)

    def to_xarray(self) -> xr.Dataset:
        """The result as an ``xarray.Dataset``: the same dims, coords (a fixed parameter is a scalar coordinate),
        data variables and attrs.

        Needs xarray (``pip install xarray``, or the ``xarray`` extra); without it an ``ImportError`` says so.
        """
        xr = optional("xarray", "SweepResult.to_xarray()")
        coords = {k: ((k,) if k in self.dims else () if v.ndim == 0 else self.dims, v) for k, v in self.coords.items()}
        data = {k: (self.dims, v) for k, v in self.data.items()}
        return xr.Dataset(data, coords=coords, attrs=dict(self.attrs))


def _item(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic | np.ndarray) else value


def _label(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _select(arr: NDArray[Any], index: tuple[Any, ...]) -> NDArray[Any]:
    """Outer (orthogonal) indexing: each entry of ``index`` selects along its own axis; an integer drops it."""
    axis = 0
    for ix in index:
        if isinstance(ix, slice):
            arr = arr[(slice(None),) * axis + (ix,)]
            axis += 1
        elif np.ndim(ix) == 0:
            arr = np.take(arr, ix, axis=axis)
        else:
            pos = np.asarray(ix)
            arr = np.take(arr, np.flatnonzero(pos) if pos.dtype == bool else pos, axis=axis)
            axis += 1
    return arr


def _matches(coord: NDArray[Any], value: Any) -> NDArray[np.bool_]:
    if value is None and coord.dtype.kind == "f":
        return np.isnan(coord)
    if coord.dtype.kind in "fiu" and isinstance(value, int | float | np.integer | np.floating):
        v = float(value)
        return np.abs(coord - v) <= 1e-12 * abs(v)
    return np.array([c is value or bool(c == value) for c in coord], dtype=bool)


def _position(coord: NDArray[Any], name: str, value: Any) -> int:
    hits = np.flatnonzero(_matches(coord, value))
    if hits.size == 0:
        shown = coord.tolist() if coord.size <= 10 else f"{coord.size} values from {coord[0]!r} to {coord[-1]!r}"
        raise KeyError(f"{name} = {value!r} is not a coordinate value; the values are {shown}")
    return int(hits[0])
