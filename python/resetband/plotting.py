"""Matplotlib figures of describing functions, S_sigma curves and closed-loop time responses.

matplotlib is imported inside each function (``import resetband`` stays light and works without a display); every
function draws into the given axes or a new figure and returns a :class:`ControlPlot`, as python-control does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ._validate import finite_array, invalid
from .describing import PseudoSensitivity, hosidf, loop_bls, loop_df, sidf
from .systems import as_reset_system

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .loop import SimulationResult, SSigmaResult
    from .tuning import DeltaSensitivityResult

__all__ = [
    "ControlPlot",
    "bode_plot",
    "delta_sensitivity_plot",
    "error_estimate_plot",
    "open_loop_plot",
    "s_sigma_plot",
    "time_response_plot",
    "time_responses_plot",
]

_UNITS = {"m": 1.0, "mm": 1e3, "um": 1e6, "nm": 1e9}
_UNIT_LABEL = {"m": "m", "mm": "mm", "um": "µm", "nm": "nm"}


@dataclass(eq=False)
class ControlPlot:
    """A figure made by resetband: ``figure``, its ``axes`` (a 1-D array) and ``lines``, the drawn artists keyed
    by their legend label (each a list, e.g. the magnitude and phase lines of one curve)."""

    figure: Figure
    axes: np.ndarray
    lines: dict[str, list[Any]] = field(default_factory=dict)

    def set_title(self, title: str) -> None:
        """Sets the figure title.

        Parameters
        ----------
        title
            The title.
        """
        self.figure.suptitle(title)

    def savefig(self, *args: Any, **kwargs: Any) -> None:
        """Saves the figure (``matplotlib.figure.Figure.savefig``).

        Parameters
        ----------
        *args, **kwargs
            Passed to ``Figure.savefig`` (the file name first).
        """
        self.figure.savefig(*args, **kwargs)


def _axes(ax: Any, n: int, sharex: bool = True) -> tuple[Figure, np.ndarray]:
    import matplotlib.pyplot as plt

    if ax is None:
        fig, axes = plt.subplots(n, 1, sharex=sharex, squeeze=False, figsize=(6.4, 2.6 + 2.0 * n))
        return fig, axes[:, 0]
    axes = np.atleast_1d(np.asarray(ax, dtype=object)).reshape(-1)
    if axes.size != n:
        raise invalid("ax", ax, f"give {n} matplotlib axes (or None for a new figure)")
    return axes[0].figure, axes


def bode_plot(
    system: Any,
    omega: ArrayLike,
    harmonics: Sequence[int] = (3, 5),
    delta: float | None = None,
    amplitude: float | None = None,
    bls: bool = True,
    ax: Any = None,
    label: str = "",
) -> ControlPlot:
    """Bode plot of a reset system: the BLS, the SIDF (eq. (G), or eq. (GeneralizedDF) with a reset band) and the
    HOSIDFs ``G_n`` for ``n`` in ``harmonics`` (magnitude in dB and phase in deg against omega in rad/s).

    Parameters
    ----------
    system
        A reset system (or linear model).
    omega
        Frequencies (rad/s, > 0), 1-D.
    harmonics
        Higher odd orders to draw (empty: none).
    delta, amplitude
        Optional reset band and input amplitude, as in :func:`resetband.describing.sidf`.
    bls
        Also draw the base linear system.
    ax
        Two axes (magnitude, phase), or None for a new figure.
    label
        Prefix of the legend labels.
    """
    w = finite_array("omega", omega, 1)
    rs = as_reset_system(system)
    fig, axes = _axes(ax, 2)
    prefix = f"{label} " if label else ""
    curves: list[tuple[str, np.ndarray, dict[str, Any]]] = []
    if bls:
        curves.append((f"{prefix}BLS", rs.base.frequency_response(w), {"linestyle": "--", "color": "0.45"}))
    curves.append((f"{prefix}SIDF", sidf(rs, w, delta, amplitude), {"linewidth": 2.0}))
    for n in harmonics:
        curves.append((f"{prefix}HOSIDF n={n}", hosidf(rs, w, n, delta, amplitude), {"linewidth": 1.0}))
    return _bode(fig, axes, w, curves, ("magnitude (dB)", "phase (deg)"))


def _bode(
    fig: Figure,
    axes: np.ndarray,
    w: np.ndarray,
    curves: Sequence[tuple[str, np.ndarray, dict[str, Any]]],
    ylabels: tuple[str, str],
    negative_phase: bool = False,
) -> ControlPlot:
    """Draws ``(label, response, style)`` curves as magnitude (dB) and unwrapped phase (deg) against omega;
    with ``negative_phase`` each phase curve is shifted by whole turns to lie at or below 0 (open loops)."""
    lines: dict[str, list[Any]] = {}
    for name, g, style in curves:
        with np.errstate(divide="ignore"):
            mag = 20 * np.log10(np.abs(g))
        (m,) = axes[0].semilogx(w, mag, label=name, **style)
        phase_style = {k: v for k, v in style.items() if k != "color"}
        phase = np.degrees(np.unwrap(np.angle(g)))
        if negative_phase and phase.size:
            phase -= 360.0 * max(np.ceil(np.max(phase) / 360.0), 0.0)
        (p,) = axes[1].semilogx(w, phase, label=name, color=m.get_color(), **phase_style)
        lines[name] = [m, p]
    axes[0].set_ylabel(ylabels[0])
    axes[1].set_ylabel(ylabels[1])
    axes[1].set_xlabel("frequency ω (rad/s)")
    for a in axes:
        a.grid(True, which="both", alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    return ControlPlot(fig, axes, lines)


def s_sigma_plot(
    results: Sequence[SSigmaResult],
    ax: Axes | None = None,
    predicted: PseudoSensitivity | Sequence[PseudoSensitivity] | tuple[ArrayLike, ArrayLike] | None = None,
    measured: bool = False,
    resets: bool = False,
) -> ControlPlot:
    """S_sigma in dB against omega (log axis) for simulated :class:`~resetband.loop.SSigmaResult` objects, with
    optional predictions beside them.

    Parameters
    ----------
    results
        Simulated S_sigma curves (true error ``r - y``; the label of each result is its legend entry).
    ax
        Axes to draw into, or None for a new figure.
    predicted
        A :class:`~resetband.describing.PseudoSensitivity` (or a list of them), drawn dashed as the HOSIDF
        prediction of the peak error, or an ``(omega, S)`` pair of arrays (``S`` linear, e.g. ``|S_BLS|``).
    measured
        Also draw the measured-error curve ``S_sigma`` of ``r - y_q`` (dotted).
    resets
        Add a second axes below with the steady-state resets per period of each curve (``ax`` must then be two
        axes or None).
    """
    fig, axes = _axes(ax, 2 if resets else 1)
    a = axes[0]
    lines: dict[str, list[Any]] = {}
    for k, res in enumerate(results):
        name = res.label or f"simulated {k + 1}"
        (ln,) = a.semilogx(res.omega, res.s_db, marker="o", markersize=3, label=name)
        lines[name] = [ln]
        if measured:
            mname = f"{name} (measured error)"
            (lm,) = a.semilogx(res.omega, res.s_q_db, linestyle=":", color=ln.get_color(), label=mname)
            lines[mname] = [lm]
    preds: list[Any]
    if predicted is None:
        preds = []
    elif isinstance(predicted, PseudoSensitivity):
        preds = [predicted]
    elif isinstance(predicted, tuple) and len(predicted) == 2 and not isinstance(predicted[0], PseudoSensitivity):
        preds = [predicted]
    else:
        preds = list(predicted)
    for k, pred in enumerate(preds):
        if isinstance(pred, PseudoSensitivity):
            w, db = pred.omega, pred.peak_db
            name = pred.label or "HOSIDF prediction"
        else:
            w = finite_array("predicted omega", pred[0], 1)
            s = np.abs(np.asarray(pred[1])).reshape(-1)
            if s.size != w.size:
                raise invalid("predicted", (w.size, s.size), "omega and S must have the same length")
            db = 20 * np.log10(s)
            name = "prediction" if len(preds) == 1 else f"prediction {k + 1}"
        (lp,) = a.semilogx(w, db, linestyle="--", label=name)
        lines[name] = [lp]
    a.set_xlabel("frequency ω (rad/s)")
    a.set_ylabel("S_σ = max|e| / A (dB)")
    a.grid(True, which="both", alpha=0.3)
    if lines:
        a.legend(loc="best", fontsize="small")
    if resets:
        b = axes[1]
        for k, res in enumerate(results):
            name = res.label or f"simulated {k + 1}"
            color = lines[name][0].get_color()
            (lr,) = b.semilogx(res.omega, res.resets_per_period, marker="o", markersize=3, color=color, label=name)
            lines[name].append(lr)
        b.set_yscale("symlog", linthresh=1.0)
        b.set_ylabel("resets per period")
        b.set_xlabel("frequency ω (rad/s)")
        b.grid(True, which="both", alpha=0.3)
    return ControlPlot(fig, axes, lines)


def time_response_plot(
    result: SimulationResult,
    ax: Axes | None = None,
    unit: str = "um",
    measured: bool = True,
    resets: bool = True,
    window: bool = False,
    label: str = "",
) -> ControlPlot:
    """Tracking error against time for a :class:`~resetband.loop.SimulationResult`, reset instants marked.

    Parameters
    ----------
    result
        A recorded run (``Loop.simulate(..., record=True)``).
    ax
        Axes to draw into, or None for a new figure.
    unit
        Unit of the error axis: ``"m"``, ``"mm"``, ``"um"`` (default) or ``"nm"``.
    measured
        Also draw the measured error ``r - y_q`` (what the controller sees).
    resets
        Mark the samples where the reset law fired.
    window
        Only the metrics window ``t >= result.window_start``.
    label
        Prefix of the legend labels.
    """
    if unit not in _UNITS:
        raise invalid("unit", unit, f"must be one of {sorted(_UNITS)}")
    if result.t.size == 0:
        raise invalid("result", "record=False", "the run has no recorded trajectory: simulate with record=True")
    k = _UNITS[unit]
    sel = result.t >= result.window_start if window else np.ones(result.t.size, bool)
    t = result.t[sel]
    fig, axes = _axes(ax, 1)
    a = axes[0]
    prefix = f"{label} " if label else ""
    lines: dict[str, list[Any]] = {}
    if measured:
        (lq,) = a.plot(t, result.e_q[sel] * k, color="0.6", linewidth=0.8, label=f"{prefix}measured error r − y_q")
        lines[f"{prefix}measured error"] = [lq]
    (le,) = a.plot(t, result.e[sel] * k, linewidth=1.2, label=f"{prefix}error r − y")
    lines[f"{prefix}error"] = [le]
    if resets:
        hit = result.reset[sel]
        (lr,) = a.plot(t[hit], result.e_q[sel][hit] * k, linestyle="none", marker="x", markersize=4, color="C3",
                       label=f"{prefix}resets ({int(hit.sum())})")  # fmt: skip
        lines[f"{prefix}resets"] = [lr]
    a.set_xlabel("time (s)")
    a.set_ylabel(f"error ({_UNIT_LABEL[unit]})")
    a.grid(True, alpha=0.3)
    a.legend(loc="best", fontsize="small")
    return ControlPlot(fig, axes, lines)


def open_loop_plot(plant: Any, controller: Any, omega: ArrayLike, ax: Any = None) -> ControlPlot:
    """Bode plot of the open loop ``L = P C`` from the base linear system and from the SIDF (eq. (G)), with the
    0 dB line and the crossover of each.

    Parameters
    ----------
    plant, controller
        The loop.
    omega
        Frequencies (rad/s, > 0), 1-D.
    ax
        Two axes (magnitude, phase), or None for a new figure.

    Returns
    -------
    ControlPlot
    """
    from .describing import crossover

    w = finite_array("omega", omega, 1)
    fig, axes = _axes(ax, 2)
    curves = [
        ("BLS loop P C_BLS", loop_bls(plant, controller, w), {"linestyle": "--", "color": "0.45"}),
        ("DF loop P G (SIDF)", loop_df(plant, controller, w), {"linewidth": 2.0}),
    ]
    cp = _bode(fig, axes, w, curves, ("|L| (dB)", "arg L (deg)"), negative_phase=True)
    for (name, _, _), method in zip(curves, ("bls", "df"), strict=True):
        wc = crossover(plant, controller, method)
        if np.isfinite(wc):
            axes[0].axvline(wc, color=cp.lines[name][0].get_color(), linewidth=0.6, alpha=0.6)
    axes[0].axhline(0.0, color="k", linewidth=0.6)
    axes[1].axhline(-180.0, color="k", linewidth=0.6)
    return cp


def time_responses_plot(runs: dict[str, SimulationResult], ncols: int = 1, unit: str = "um") -> ControlPlot:
    """One :func:`time_response_plot` panel per run (keyed by title), over each run's metrics window, time
    measured from the window start; ``ncols`` panels per row.

    Parameters
    ----------
    runs
        ``{title: SimulationResult}``, recorded runs.
    ncols
        Panels per row.
    unit
        Unit of the error axes: ``"m"``, ``"mm"``, ``"um"`` or ``"nm"``.

    Returns
    -------
    ControlPlot
    """
    import matplotlib.pyplot as plt

    if not runs:
        raise invalid("runs", runs, "give at least one run")
    nrows = -(-len(runs) // ncols)
    fig, grid = plt.subplots(nrows, ncols, squeeze=False, figsize=(6.0 * ncols, 2.4 * nrows + 0.6))
    axes = grid.reshape(-1)
    lines: dict[str, list[Any]] = {}
    for a, (title, res) in zip(axes, runs.items(), strict=False):
        cp = time_response_plot(res, ax=a, unit=unit, window=True)
        a.set_title(title, fontsize="medium")
        for name, ln in cp.lines.items():
            lines[f"{title}: {name}"] = ln
    for a in axes[len(runs) :]:
        a.set_visible(False)
    fig.tight_layout()
    return ControlPlot(fig, axes, lines)


def delta_sensitivity_plot(result: DeltaSensitivityResult, marks: dict[str, float] | None = None) -> ControlPlot:
    """S_sigma (dB) and steady-state resets per period against the band delta (the paper's Fig. "Sqdelta"),
    with vertical lines at the bands in ``marks`` (label: delta in m).

    Parameters
    ----------
    result
        A :class:`~resetband.tuning.DeltaSensitivityResult` (from :func:`~resetband.tuning.delta_sensitivity`).
    marks
        ``{label: delta}`` (m) of bands to mark, e.g. Lemma 2 and the verified band.

    Returns
    -------
    ControlPlot
    """
    fig, axes = _axes(None, 2)
    d_um = result.delta * 1e6
    lines: dict[str, list[Any]] = {}
    (ls,) = axes[0].plot(d_um, result.s_db, marker="o", markersize=3, label="true error r − y")
    (lq,) = axes[0].plot(d_um, result.s_q_db, linestyle=":", label="measured error r − y_q")
    (lr,) = axes[1].plot(d_um, result.resets_per_period, marker="o", markersize=3, color="C3")
    lines.update({"true error": [ls], "measured error": [lq], "resets per period": [lr]})
    for k, (name, delta) in enumerate((marks or {}).items()):
        for a in axes:
            a.axvline(
                delta * 1e6, color=f"C{k + 4}", linewidth=1.0, linestyle="--", label=name if a is axes[0] else None
            )
    axes[0].set_ylabel("S_σ (dB)")
    axes[1].set_ylabel("resets per period")
    axes[1].set_xlabel("reset band δ (µm)")
    for a in axes:
        a.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    return ControlPlot(fig, axes, lines)


def error_estimate_plot(
    result: SimulationResult, estimate: ArrayLike, ideal: SimulationResult | None = None, unit: str = "um"
) -> ControlPlot:
    """The error of a run over its metrics window beside a linear estimate of it (same samples), e.g.
    ``sum_i S_BLS(j w_i) R_i sin(w_i t + ...)`` for a multi-sine reference (the paper's Fig. "doublesine").

    Parameters
    ----------
    result
        A recorded run.
    estimate
        The estimated error (m), one value per sample of ``result``.
    ideal
        Optionally the same run with an ideal sensor, drawn beside it.
    unit
        Unit of the error axis: ``"m"``, ``"mm"``, ``"um"`` or ``"nm"``.

    Returns
    -------
    ControlPlot
    """
    est = finite_array("estimate", estimate, 1)
    if est.size != result.t.size:
        raise invalid("estimate", est.size, f"needs one value per sample ({result.t.size})")
    cp = time_response_plot(result, unit=unit, window=True, label="quantized:")
    a, k = cp.axes[0], _UNITS[unit]
    sel = result.t >= result.window_start
    if ideal is not None:
        (li,) = a.plot(ideal.t[sel], ideal.e[sel] * k, linewidth=1.0, label="no quantization: error r − y")
        cp.lines["ideal error"] = [li]
    (le,) = a.plot(result.t[sel], est[sel] * k, color="k", linewidth=1.0, label="linear estimate Σ S_BLS R_i")
    cp.lines["estimate"] = [le]
    a.legend(loc="best", fontsize="small")
    return cp
