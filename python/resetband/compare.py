"""Reset laws side by side on one loop: S_sigma and resets per period against frequency, per law, beside the linear
loop and the ideal reset loop.

:func:`compare_laws` runs every ``(omega, law)`` pair (and seed) in one batched call into the core and returns a
:class:`LawComparison`, a :class:`~resetband.sweep.SweepResult` with a ``law`` dimension.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite_array, invalid, positive
from .loop import Loop
from .reset import Law, NoReset, Schedule, ZeroCrossing
from .robust import LoopSet
from .sweep import SweepResult, sweep_scenarios

if TYPE_CHECKING:
    from .plotting import ControlPlot

__all__ = ["IDEAL", "LINEAR", "LawComparison", "compare_laws"]

#: Label of the linear reference: the loop's own sensor with :class:`~resetband.NoReset` (the base linear system).
LINEAR = "linear"
#: Label of the ideal reset reference: :class:`~resetband.ZeroCrossing` with an ideal sensor (no quantizer, no noise).
IDEAL = "ideal"


class LawComparison(SweepResult):
    """S_sigma (true ``s`` and measured ``s_q``), resets per period and every other :class:`SweepResult` field per
    ``omega`` and ``law`` (and ``seed`` when several are given): ``res.sel(law="band")``, ``res.to_pandas()``.

    The laws ``"linear"`` and ``"ideal"`` (:data:`LINEAR`, :data:`IDEAL`) are the references, when included:
    ``attrs["references"]`` lists them."""

    @property
    def laws(self) -> list[str]:
        """The law labels, references included."""
        return [str(x) for x in self.coords["law"]]

    def best(self, measured: bool = False) -> tuple[str | None, str]:
        """The law (references aside) with the lowest worst-case S_sigma over every omega (and seed), and a note.
        A law with a flagged run (diverged, or more than ``attrs["saturation_flag"]`` of a window at the actuator
        limit, :attr:`flags`) is never chosen: the note names each one excluded and why.

        Parameters
        ----------
        measured
            Rank by the measured-error S_sigma ``s_q`` instead of the true error ``s``.

        Returns
        -------
        tuple
            ``(label, note)``; the label is None when every law is excluded.
        """
        axis = self.dims.index("law")
        refs = set(self.attrs.get("references", ()))
        values = np.moveaxis(self.s_q if measured else self.s, axis, 0)
        flagged, flags = np.moveaxis(self.flagged, axis, 0), np.moveaxis(self.flags, axis, 0)
        best: tuple[float, str] | None = None
        excluded = []
        for i, law in enumerate(self.laws):
            if law in refs:
                continue
            if flagged[i].any():
                first = int(np.flatnonzero(flagged[i].reshape(-1))[0])
                w = np.moveaxis(np.broadcast_to(self._omega_grid(), self.shape), axis, 0)[i].reshape(-1)[first]
                excluded.append(f"{law!r} ({flags[i].reshape(-1)[first]} at omega = {w:.6g} rad/s)")
                continue
            worst = float(np.max(values[i]))
            if best is None or worst < best[0]:
                best = (worst, law)
        note = f"excluded: {', '.join(excluded)}" if excluded else ""
        if best is None:
            return None, note or "no law besides the references"
        head = f"{best[1]!r}: worst S_sigma {20 * np.log10(best[0]):+.1f} dB"
        return best[1], f"{head}; {note}" if note else head

    def _omega_grid(self) -> NDArray[np.float64]:
        """omega broadcast along the data's dimensions."""
        shape = [1] * len(self.dims)
        shape[self.dims.index("omega")] = -1
        return self.coords["omega"].reshape(shape)

    def excess_db(self, reference: str = IDEAL) -> NDArray[np.float64]:
        """``S_sigma`` of every law minus that of ``reference`` in dB (true error), shaped as the data: the cost of
        a law against the ideal reset loop (default) or the linear loop at each frequency.

        Parameters
        ----------
        reference
            The law label to compare against (``"ideal"``, ``"linear"`` or any other).
        """
        if reference not in self.laws:
            raise invalid("reference", reference, f"must be one of the laws {self.laws}")
        axis = self.dims.index("law")
        ref = np.take(self.s_db, self.laws.index(reference), axis=axis)
        return self.s_db - np.expand_dims(ref, axis)

    def plot(self, measured: bool = False, hz: bool = False, **kwargs: Any) -> ControlPlot:  # type: ignore[override]
        """S_sigma (dB) against frequency for each law (top) and resets per period (bottom), the references drawn
        dashed in black (linear) and grey (ideal); with seeds, the worst seed.

        Parameters
        ----------
        measured
            Also draw the measured-error S_sigma (dotted).
        hz
            Frequency axis in Hz.
        **kwargs
            Passed to :func:`resetband.plotting.s_sigma_plot`.
        """
        from .plotting import _legend, s_sigma_plot

        res = self
        for dim in ("seed", "plant"):  # the worst seed and the worst plant of a set
            res = res.reduce(dim, "max") if dim in res.dims else res
        curves = [res.isel(law=i)._s_sigma_curve(name) for i, name in enumerate(self.laws)]
        cp = s_sigma_plot(curves, measured=measured, resets=True, hz=hz, **kwargs)
        for name, color in ((LINEAR, "k"), (IDEAL, "0.55")):
            if name in self.attrs.get("references", ()):
                for artist in cp.lines.get(name, []):
                    artist.set_color(color)
                    artist.set_linestyle("--")
                    artist.set_marker("")
        _legend(cp.axes[0])
        return cp


def compare_laws(
    loop: Loop | LoopSet,
    omega: ArrayLike,
    amplitude: float,
    laws: Mapping[str, Law | Schedule],
    *,
    references: bool = True,
    seed: int | Sequence[int] | None = None,
    periods: float = 2,
    settle: float | None = None,
    executor: Any = None,
    progress: bool | None = None,
) -> LawComparison:
    """``S_sigma(omega) = max |e| / A`` (eq. (Ssigma)) and resets per period of a sine reference of ``amplitude``
    at each ``omega`` for each reset law in ``laws``, on ``loop``'s plant, controller, sensor, noise and
    disturbance, over :meth:`Loop.s_sigma`'s window; every value equals ``loop.with_(reset=law).s_sigma(omega,
    amplitude)``. One batched call into the core runs every ``(omega, law, seed)``.

    With ``references`` the laws ``"linear"`` (the loop with :class:`~resetband.NoReset`, its own sensor) and
    ``"ideal"`` (:class:`~resetband.ZeroCrossing` with an ideal sensor: no quantizer, no noise) come first.

    Parameters
    ----------
    loop
        The loop; its reset law is replaced by each law. A :class:`~resetband.robust.LoopSet`
        (``loop.with_(plant=PlantSet)``) adds a ``plant`` dimension after ``law``, labelled by the set.
    omega
        Reference frequencies (rad/s, > 0), 1-D.
    amplitude
        Reference amplitude (m).
    laws
        ``{label: law}`` (laws or :class:`~resetband.Schedule` s); the labels become the ``law`` coordinate.
    references
        Add the linear and ideal reset loops (labels :data:`LINEAR` and :data:`IDEAL`).
    seed
        Noise seeds: a sequence adds a ``seed`` dimension (default: the loop's seed).
    periods, settle
        The S_sigma window (periods of the reference, s), as in :meth:`Loop.s_sigma`.
    executor, progress
        As in :func:`resetband.sweep`.

    Returns
    -------
    LawComparison
        Dimensions ``("omega", "law")`` (``+ ("seed",)``): ``s``, ``s_q``, ``resets_per_period`` and the other
        :class:`~resetband.sweep.SweepResult` fields; ``.plot()``, ``.excess_db()``.

    Examples
    --------
    >>> import resetband as rb
    >>> ex = rb.examples.mass()
    >>> res = rb.compare_laws(ex.loop(), [50.0], 5e-3, {"band": rb.ResetBand(21e-6)})
    >>> res.laws
    ['linear', 'ideal', 'band']
    >>> float(res.sel(law="band", omega=50.0).resets_per_period)
    0.0
    """
    plants = loop.plants if isinstance(loop, LoopSet) else None
    if plants is not None:
        loop = loop.base
    if not isinstance(loop, Loop):
        raise invalid("loop", loop, "must be a resetband.Loop or a LoopSet")
    w = finite_array("omega", omega, 1)
    if np.any(w <= 0):
        raise invalid("omega", w.tolist(), "frequencies must be > 0 rad/s")
    amp = positive("amplitude", amplitude)
    if not isinstance(laws, Mapping) or not laws:
        raise invalid("laws", laws, "must be a non-empty mapping {label: law}")
    labels = [str(k) for k in laws]
    refs = [LINEAR, IDEAL] if references else []
    clash = sorted(set(labels) & set(refs)) or sorted({x for x in labels if labels.count(x) > 1})
    if clash:
        raise invalid("laws", clash, f"labels must be distinct (and, with references, not {refs})")
    runs: list[dict[str, Any]] = [{"reset": NoReset()}, {"reset": ZeroCrossing(), "q": None, "noise_std": 0.0}][
        : len(refs)
    ] + [{"reset": law} for law in laws.values()]
    many = seed is not None and not isinstance(seed, int | np.integer)
    seeds = list(seed) if many else [loop.seed if seed is None else seed]  # type: ignore[arg-type]
    members: list[dict[str, Any]] = [{}] if plants is None else [{"plant": p} for p in plants.members]
    scenarios = [
        {"omega": float(wk), "amplitude": amp, "seed": sd, **run, **member}
        for wk, run, member, sd in itertools.product(w, runs, members, seeds)
    ]
    res = sweep_scenarios(loop, scenarios, periods=periods, settle=settle, executor=executor, progress=progress)
    on_set = () if plants is None else (len(plants),)
    shape = (w.size, len(runs), *on_set) + ((len(seeds),) if many else ())
    dims = ("omega", "law") + (("plant",) if on_set else ()) + (("seed",) if many else ())
    coords: dict[str, NDArray[Any]] = {"omega": w, "law": np.array(refs + labels), "amplitude": np.array(amp)}
    if plants is not None:
        coords["plant"] = np.asarray(plants.labels)
    coords["seed"] = np.array(seeds, dtype=np.uint64) if many else np.array(seeds[0], dtype=np.uint64)
    data = {k: v.reshape(shape) for k, v in res.data.items()}
    attrs = {**res.attrs, "references": tuple(refs), "periods": periods}
    return LawComparison(dims, coords, data, attrs)
