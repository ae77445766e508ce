"""Matplotlib figures of describing functions, S_sigma curves and closed-loop time responses.

matplotlib is imported inside each function (``import resetband`` stays light and works without a display); every
function draws into the given axes or a new figure and returns a :class:`ControlPlot`, as python-control does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._drawing import envelope
from ._validate import finite_array, invalid
from .describing import hosidf, loop_bls, loop_df, sidf
from .frd import is_frd
from .plant import as_plant
from .pseudo import PseudoSensitivity
from .systems import as_reset_system
from .units import length_unit

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .fit import FitResult
    from .loop import SimulationResult, SSigmaResult
    from .search import DeltaSensitivityResult

__all__ = [
    "MAX_LEGEND",
    "ControlPlot",
    "bode_plot",
    "delta_sensitivity_plot",
    "error_estimate_plot",
    "fit_plot",
    "loop_phase",
    "margins_plot",
    "open_loop_plot",
    "plant_set_plot",
    "s_sigma_plot",
    "time_response_plot",
    "time_responses_plot",
]

#: Legends list at most this many entries (more curves: evenly spaced ones are labelled).
MAX_LEGEND = 11
#: At most this many reset instants are marked in a time response (evenly spaced ones; the legend gives the count).
MAX_RESET_MARKERS = 150
#: Marker shapes of successive curves (hollow), so that curves lying on top of each other stay distinguishable.
_MARKERS = ("o", "s", "^", "v", "D", "<", ">", "p", "h", "*", "X")
#: Colours of successive curves: matplotlib's cycle without its grey (C7), which marks reference curves (the ideal
#: loop of the study's mitigation figure).
_COLOURS = ("C0", "C1", "C2", "C3", "C4", "C5", "C6", "C8", "C9")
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

    from ._layout import GridLayout

    if ax is None:
        fig, axes = plt.subplots(n, 1, sharex=sharex, squeeze=False, figsize=(8.4, 2.6 + 2.0 * n), layout=GridLayout())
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
    hz: bool = False,
) -> ControlPlot:
    """Bode plot of a reset system: the BLS, the SIDF (eq. (G), or eq. (GeneralizedDF) with a reset band) and the
    HOSIDFs ``G_n`` for ``n`` in ``harmonics`` (magnitude in dB and phase in deg against omega in rad/s).

    Parameters
    ----------
    system
        A reset system (or linear model), or measured data (:func:`resetband.frd`: its response, interpolated
        at ``omega``, is drawn alone; ``harmonics``, ``delta`` and ``bls`` do not apply to a linear response).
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
    hz
        Frequency axis in Hz (``omega`` is still given in rad/s).
    """
    w = finite_array("omega", omega, 1)
    fig, axes = _axes(ax, 2)
    prefix = f"{label} " if label else ""
    curves: list[tuple[str, np.ndarray, dict[str, Any]]] = []
    if is_frd(system):
        curves.append((f"{prefix}data", as_plant(system, "system").response(w), {"linewidth": 1.5}))
        return _bode(fig, axes, w, curves, ("magnitude (dB)", "phase (deg)"))
    rs = as_reset_system(system)
    if bls:
        curves.append((f"{prefix}BLS", rs.base.frequency_response(w), {"linestyle": "--", "color": "0.45"}))
    curves.append((f"{prefix}SIDF", sidf(rs, w, delta, amplitude), {"linewidth": 2.0}))
    for n in harmonics:
        curves.append((f"{prefix}HOSIDF n={n}", hosidf(rs, w, n, delta, amplitude), {"linewidth": 1.0}))
    return _bode(fig, axes, w, curves, ("magnitude (dB)", "phase (deg)"), hz=hz)


def _x(w: np.ndarray, hz: bool) -> np.ndarray:
    """The frequency axis values: omega (rad/s), or omega / (2 pi) (Hz)."""
    return w / (2 * np.pi) if hz else w


def _xlabel(hz: bool) -> str:
    return "frequency f (Hz)" if hz else "frequency ω (rad/s)"


def _bode(
    fig: Figure,
    axes: np.ndarray,
    w: np.ndarray,
    curves: Sequence[tuple[str, np.ndarray, dict[str, Any]]],
    ylabels: tuple[str, str],
    phases: dict[str, np.ndarray] | None = None,
    hz: bool = False,
) -> ControlPlot:
    """Draws ``(label, response, style)`` curves as magnitude (dB) and phase (deg) against omega (or Hz): the phase
    from ``phases[label]`` when given, else the unwrapped angle."""
    lines: dict[str, list[Any]] = {}
    x = _x(w, hz)
    for name, g, style in curves:
        with np.errstate(divide="ignore"):
            mag = 20 * np.log10(np.abs(g))
        (m,) = axes[0].semilogx(x, mag, label=name, **style)
        phase_style = {k: v for k, v in style.items() if k != "color"}
        phase = phases[name] if phases is not None else np.degrees(np.unwrap(np.angle(g)))
        (p,) = axes[1].semilogx(x, phase, label=name, color=m.get_color(), **phase_style)
        lines[name] = [m, p]
    axes[0].set_ylabel(ylabels[0])
    axes[1].set_ylabel(ylabels[1])
    axes[1].set_xlabel(_xlabel(hz))
    for a in axes:
        a.grid(True, which="both", alpha=0.3)
    _outside(axes[0])
    return ControlPlot(fig, axes, lines)


def loop_phase(plant: Any, controller: Any, omega: ArrayLike, response: ArrayLike | None = None) -> np.ndarray:
    """The continuous phase (deg) of an open loop at ``omega`` (rad/s), anchored at its low-frequency asymptote.

    ``arg L(j omega) = sum_z arg(j omega - z) - sum_p arg(j omega - p) + r(omega)`` over the poles ``p`` and zeros
    ``z`` of ``P`` and ``C_BLS``: each factor's angle is continuous in omega however sharp a resonance, and a pole
    at 0 contributes -90 deg, so a type-n loop starts at ``-90 n`` deg (-270 deg for a double-integrator plant with
    integral action). ``r`` is the angle of ``response / prod(...)``: the sign of the gain (0, or -180 deg for a
    negative gain) for the BLS, plus the phase the reset adds for a describing-function ``response``; it varies
    slowly and is unwrapped on the grid from its value at the lowest frequency, taken in [-180, 180) deg.

    Parameters
    ----------
    plant, controller
        The loop.
    omega
        Frequencies (rad/s, > 0), 1-D and ascending.
    response
        ``L(j omega)`` to take the phase of (default :func:`~resetband.describing.loop_bls`); e.g. ``loop_df``.
    """
    w = finite_array("omega", omega, 1)
    if np.any(w <= 0) or np.any(np.diff(w) <= 0):
        raise invalid("omega", w.tolist(), "frequencies must be > 0 rad/s and ascending")
    plant = as_plant(plant)
    g = loop_bls(plant, controller, w) if response is None else np.asarray(response, dtype=complex).reshape(-1)
    if g.size != w.size:
        raise invalid("response", g.size, f"needs one value per frequency ({w.size})")
    c = as_reset_system(controller).base
    zeros, poles = c.zeros(), c.poles()
    if not plant.is_data:  # measured data has no roots: its phase is unwrapped from its first point
        p = plant.rational()
        zeros, poles = np.concatenate([p.zeros(), zeros]), np.concatenate([p.poles(), poles])
    jw = 1j * w[:, None]
    factors = np.sum(np.angle(jw - zeros[None, :]), axis=1) - np.sum(np.angle(jw - poles[None, :]), axis=1)
    rest = np.unwrap(np.angle(g * np.exp(-1j * factors)))
    rest -= 2 * np.pi * np.round(rest[0] / (2 * np.pi) + 1e-9)  # rest[0] in [-pi, pi)
    return np.degrees(factors + rest)


def _legend(a: Axes, max_entries: int = MAX_LEGEND) -> None:
    """A legend of at most ``max_entries`` entries: with more artists, evenly spaced ones and a note of the total."""
    from matplotlib.lines import Line2D

    handles, labels = a.get_legend_handles_labels()
    if not handles:
        return
    if len(handles) > max_entries:
        keep = np.unique(np.linspace(0, len(handles) - 1, max_entries - 1).round().astype(int))
        note = f"({len(handles)} curves, {keep.size} labelled)"
        handles = [handles[i] for i in keep] + [Line2D([], [], linestyle="none")]
        labels = [labels[i] for i in keep] + [note]
    _outside(a, handles, labels)


def _outside(a: Axes, handles: list[Any] | None = None, labels: list[str] | None = None) -> None:
    """The legend to the right of the axes, outside the data (the figure's layout makes room)."""
    if handles is None or labels is None:
        handles, labels = a.get_legend_handles_labels()
    if handles:
        a.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize="small")


def _gap(y: NDArray[np.float64], flagged: NDArray[np.bool_]) -> NDArray[np.float64]:
    """``y`` with NaN (a gap in the curve) at the flagged runs."""
    return np.where(flagged, np.nan, y) if flagged.shape == np.shape(y) else y


def _mark_flagged(
    a: Axes, x: NDArray[np.float64], res: SSigmaResult, bad: NDArray[np.bool_], color: Any, name: str
) -> list[Any]:
    """The flagged runs of ``res`` as unconnected markers: a saturated run at its S_sigma (x), a diverged one (no
    S_sigma) as a triangle at the top of the axes; each with its flag as a note."""
    out: list[Any] = []
    flags = res.flags
    sat = bad & ~np.isnan(res.s)
    div = bad & np.isnan(res.s)
    if sat.any():
        mark = {"linestyle": "none", "markersize": 7, "color": color}
        (m,) = a.semilogx(x[sat], res.s_db[sat], marker="x", label=f"{name}: saturated (flagged)", **mark)
        out.append(m)
        for xi, yi, f in zip(x[sat], res.s_db[sat], flags[sat], strict=True):
            note = a.annotate(f, (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize="x-small", color=color)
            out.append(note)
    if div.any():
        top = a.get_xaxis_transform()
        y_top = np.full(int(div.sum()), 0.97)
        (m,) = a.plot(
            x[div], y_top, linestyle="none", marker="v", markersize=7, color=color, transform=top,
            label=f"{name}: diverged (flagged)",
        )
        out.append(m)
    return out


def s_sigma_plot(
    results: Sequence[SSigmaResult],
    ax: Axes | None = None,
    predicted: PseudoSensitivity | Sequence[PseudoSensitivity] | tuple[ArrayLike, ArrayLike] | None = None,
    measured: bool = False,
    resets: bool = False,
    hz: bool = False,
    bands: Sequence[tuple[ArrayLike, ArrayLike]] | None = None,
) -> ControlPlot:
    """S_sigma in dB against omega (log axis) for simulated :class:`~resetband.loop.SSigmaResult` objects, with
    optional predictions beside them.

    Parameters
    ----------
    results
        Simulated S_sigma curves (true error ``r - y``; the label of each result is its legend entry). With more
        than :data:`MAX_LEGEND` curves they are coloured along a colour map and the legend labels evenly spaced
        ones.
    ax
        Axes to draw into, or None for a new figure.
    predicted
        A :class:`~resetband.pseudo.PseudoSensitivity` (or a list of them), drawn dashed as the HOSIDF
        prediction of the peak error, or an ``(omega, S)`` pair of arrays (``S`` linear, e.g. ``|S_BLS|``).
    measured
        Also draw the measured-error curve ``S_sigma`` of ``r - y_q`` (dotted).
    resets
        Add a second axes below with the steady-state resets per period of each curve (``ax`` must then be two
        axes or None).
    hz
        Frequency axis in Hz.
    bands
        One ``(low, high)`` pair of S_sigma arrays (linear, like ``result.s``) per result, shaded around its curve
        (e.g. the spread over noise seeds, :meth:`resetband.sweep.SweepResult.plot`).
    """
    fig, axes = _axes(ax, 2 if resets else 1)
    a = axes[0]
    if bands is not None and len(bands) != len(results):
        raise invalid("bands", len(bands), f"give one (low, high) pair per result ({len(results)})")
    many = len(results) > MAX_LEGEND
    if many:
        import matplotlib as mpl

        colors: list[Any] = list(mpl.colormaps["viridis"](np.linspace(0.0, 0.9, len(results))))
    lines: dict[str, list[Any]] = {}
    for k, res in enumerate(results):
        name = res.label or f"simulated {k + 1}"
        style = {"color": colors[k]} if many else {"color": _COLOURS[k % len(_COLOURS)]}
        x = _x(res.omega, hz)
        bad = res.flagged
        # hollow markers of a shape per curve, larger for the earlier ones: a curve under another stays visible
        shape = {"marker": _MARKERS[k % len(_MARKERS)], "markersize": 3 + 2.5 * max(0, 3 - k) * (not many),
                 "markerfacecolor": "none", "zorder": 2 + 0.01 * k}  # fmt: skip
        (ln,) = a.semilogx(x, _gap(res.s_db, bad), label=name, **shape, **style)
        lines[name] = [ln]
        if bad.any():
            lines[f"{name} (flagged)"] = _mark_flagged(a, x, res, bad, ln.get_color(), name)
        if bands is not None:
            with np.errstate(divide="ignore", invalid="ignore"):
                low, high = (20 * np.log10(np.asarray(b, dtype=float)) for b in bands[k])
            lines[name].append(a.fill_between(x, low, high, color=ln.get_color(), alpha=0.2, linewidth=0))
        if measured:
            mname = f"{name} (measured error)"
            (lm,) = a.semilogx(x, _gap(res.s_q_db, bad), linestyle=":", color=ln.get_color(), label=mname)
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
        (lp,) = a.semilogx(_x(w, hz), db, linestyle="--", label=name)
        lines[name] = [lp]
    a.set_xlabel(_xlabel(hz))
    a.set_ylabel("S_σ = max|e| / A (dB)")
    a.grid(True, which="both", alpha=0.3)
    _legend(a)
    if resets:
        b = axes[1]
        for k, res in enumerate(results):
            name = res.label or f"simulated {k + 1}"
            color = lines[name][0].get_color()
            rpp = _gap(res.resets_per_period, res.flagged)
            (lr,) = b.semilogx(_x(res.omega, hz), rpp, color=color, label=name,
                               marker=lines[name][0].get_marker(), markersize=lines[name][0].get_markersize(),
                               markerfacecolor="none")  # fmt: skip
            lines[name].append(lr)
        b.set_yscale("symlog", linthresh=1.0)
        b.set_ylabel("resets per period")
        b.set_xlabel(_xlabel(hz))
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
    """Tracking error against time for a :class:`~resetband.loop.SimulationResult`, reset instants marked; a trace
    longer than :data:`resetband._drawing.MAX_DRAWN` samples is drawn as its min-max envelope (every peak kept).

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
        (lq,) = a.plot(*envelope(t, result.e_q[sel] * k), color="0.6", linewidth=0.8,
                       label=f"{prefix}measured error r − y_q")  # fmt: skip
        lines[f"{prefix}measured error"] = [lq]
    (le,) = a.plot(*envelope(t, result.e[sel] * k), linewidth=1.2, label=f"{prefix}error r − y")
    lines[f"{prefix}error"] = [le]
    if resets:
        hit = np.flatnonzero(result.reset[sel])
        shown = hit
        if hit.size > MAX_RESET_MARKERS:  # evenly spaced ones: more overlap into a bar at the figure's resolution
            shown = hit[np.unique(np.linspace(0, hit.size - 1, MAX_RESET_MARKERS).round().astype(int))]
        note = f", {shown.size} marked" if shown.size < hit.size else ""
        (lr,) = a.plot(t[shown], result.e_q[sel][shown] * k, linestyle="none", marker="x", markersize=4, color="C3",
                       label=f"{prefix}resets ({hit.size}{note})")  # fmt: skip
        lines[f"{prefix}resets"] = [lr]
    a.set_xlabel("time (s)")
    a.set_ylabel(f"error ({_UNIT_LABEL[unit]})")
    a.grid(True, alpha=0.3)
    _outside(a)
    return ControlPlot(fig, axes, lines)


def open_loop_plot(
    plant: Any, controller: Any, omega: ArrayLike, ax: Any = None, hz: bool = False, margins: Any = None
) -> ControlPlot:
    """Bode plot of the open loop ``L = P C`` from the base linear system and from the SIDF (eq. (G)), with the
    0 dB and -180 deg lines and every crossing of each marked: gain crossovers (circles at 0 dB) and phase
    crossovers (squares at -180 deg, mod 360) from :func:`resetband.margins.margins`. The phase is continuous and
    anchored at the low-frequency asymptote (:func:`loop_phase`), so a resonance or an anti-resonance that lifts
    it above 0 deg does not shift the curve. ``hz``: frequencies in Hz.

    Parameters
    ----------
    plant, controller
        The loop.
    omega
        Frequencies (rad/s, > 0), 1-D.
    ax
        Two axes (magnitude, phase), or None for a new figure.
    hz
        Frequency axis in Hz (``omega`` is still given in rad/s).
    margins
        ``{"bls": ..., "df": ...}``, the :func:`resetband.margins` of this plant and controller where the caller
        has them (a figure drawn in another process then does not compute them again); None: computed here.

    Returns
    -------
    ControlPlot
    """
    from .margins import margins as loop_margins

    w = finite_array("omega", omega, 1)
    plant = as_plant(plant)
    fig, axes = _axes(ax, 2)
    curves = [
        ("BLS loop P C_BLS", loop_bls(plant, controller, w), {"linestyle": "--", "color": "0.45"}),
        ("DF loop P G (SIDF)", loop_df(plant, controller, w), {"linewidth": 2.0}),
    ]
    phases = {name: loop_phase(plant, controller, w, g) for name, g, _ in curves}
    cp = _bode(fig, axes, w, curves, ("|L| (dB)", "arg L (deg)"), phases=phases, hz=hz)
    for (name, _, _), method in zip(curves, ("bls", "df"), strict=True):
        m = loop_margins(plant, controller, method) if margins is None else margins[method]
        marks = _mark_crossings(axes, m, w, cp.lines[name][0].get_color(), hz)
        cp.lines[f"{name}: gain crossovers"] = marks["gain"]
        cp.lines[f"{name}: phase crossovers"] = marks["phase"]
    axes[0].axhline(0.0, color="k", linewidth=0.6)
    axes[1].axhline(-180.0, color="k", linewidth=0.6)
    return cp


def fit_plot(result: FitResult, ax: Any = None) -> ControlPlot:
    """A :func:`resetband.fit` result: measured data (dots) and the fitted model (line), magnitude (dB) and
    unwrapped phase (deg), and below them the fit error ``20 log10 |P_fit/P|`` (dB) and ``arg(P_fit/P)`` (deg).

    Parameters
    ----------
    result
        The :class:`~resetband.fit.FitResult` to draw.
    ax
        Four axes (magnitude, phase, error in dB, error in deg), or None for a new figure.

    Returns
    -------
    ControlPlot
    """
    fig, axes = _axes(ax, 4)
    w = result.omega
    data_phase = result.data.phase_deg
    fit_phase = np.degrees(np.unwrap(np.angle(result.response())))
    fit_phase += 360.0 * np.round((data_phase[0] - fit_phase[0]) / 360.0)
    lines: dict[str, list[Any]] = {}
    (dm,) = axes[0].semilogx(w, result.data.magnitude_db, ".", markersize=3, label="data")
    (dp,) = axes[1].semilogx(w, data_phase, ".", markersize=3, color=dm.get_color(), label="data")
    (fm,) = axes[0].semilogx(w, 20 * np.log10(np.abs(result.response())), linewidth=1.5, label="fit")
    (fp,) = axes[1].semilogx(w, fit_phase, linewidth=1.5, color=fm.get_color(), label="fit")
    (em,) = axes[2].semilogx(w, result.error_db, linewidth=1.0, color="0.3", label="error")
    (ep,) = axes[3].semilogx(w, result.error_deg, linewidth=1.0, color="0.3", label="error")
    lines["data"], lines["fit"], lines["error"] = [dm, dp], [fm, fp], [em, ep]
    for a, label in zip(axes, ("magnitude (dB)", "phase (deg)", "error (dB)", "error (deg)"), strict=True):
        a.set_ylabel(label)
        a.grid(True, which="both", alpha=0.3)
    axes[3].set_xlabel("frequency ω (rad/s)")
    _outside(axes[0])
    axes[0].set_title(
        f"order {result.system.order} fit: max error {result.max_error_db:.2g} dB, {result.max_error_deg:.2g} deg",
        fontsize="medium",
    )
    return ControlPlot(fig, axes, lines)


def _mark_crossings(axes: np.ndarray, m: Any, w_curve: np.ndarray, color: Any, hz: bool) -> dict[str, list[Any]]:
    """Marks the gain crossovers of ``m`` (circles at 0 dB, with thin vertical lines) and its phase crossovers
    (squares on the magnitude and phase curves drawn over ``w_curve``) on magnitude/phase ``axes``; returns the
    marker artists as ``{"gain": [on magnitude, on phase], "phase": [...]}``."""
    wc, wp = m.crossovers, m.phase_crossovers
    marks = np.concatenate([wc, wp])
    phase = np.zeros(0)
    if marks.size:
        # the phase of the curve itself: computed over the curve's grid with the marks inserted
        grid = np.unique(np.concatenate([w_curve, marks]))
        phase = loop_phase(m.plant, m.controller, grid, m.loop(grid))[np.searchsorted(grid, marks)]
    with np.errstate(divide="ignore"):
        mag_wp = 20 * np.log10(np.abs(m.loop(wp))) if wp.size else np.zeros(0)
    style = {"color": color, "fillstyle": "none", "linestyle": "none"}
    (gc_mag,) = axes[0].semilogx(_x(wc, hz), np.zeros(wc.size), marker="o", markersize=5, **style)
    (pc_mag,) = axes[0].semilogx(_x(wp, hz), mag_wp, marker="s", markersize=4, **style)
    (gc_phase,) = axes[1].semilogx(_x(wc, hz), phase[: wc.size], marker="o", markersize=5, **style)
    (pc_phase,) = axes[1].semilogx(_x(wp, hz), phase[wc.size :], marker="s", markersize=4, **style)
    for w in wc:
        axes[0].axvline(_x(w, hz), color=color, linewidth=0.6, alpha=0.6)
    return {"gain": [gc_mag, gc_phase], "phase": [pc_mag, pc_phase]}


def margins_plot(m: Any, omega: ArrayLike | None = None, ax: Any = None, hz: bool = False) -> ControlPlot:
    """The open loop of a :class:`~resetband.margins.Margins` result (magnitude in dB, continuous phase in deg) with
    every gain crossover and its phase margin, every phase crossover and its gain margin, and the frequency of the
    peak sensitivity marked. ``omega`` defaults to a decade beyond the outermost crossing; ``hz``: Hz axis.

    ``lines`` holds ``"L"`` (magnitude and phase), ``"gain crossovers"`` and ``"phase crossovers"`` (markers on
    the magnitude and the phase axes) and ``"peak sensitivity"`` (a vertical line).

    Parameters
    ----------
    m
        The :class:`~resetband.margins.Margins` of :func:`resetband.margins`.
    omega
        Frequencies (rad/s), or None for the default above.
    ax
        Two axes (magnitude, phase), or None for a new figure.
    hz
        Frequency axis in Hz instead of rad/s.

    Returns
    -------
    ControlPlot
    """
    marks = np.concatenate([m.crossovers, m.phase_crossovers, [m.peak_sensitivity_omega]])
    if omega is None:
        lo, hi = max(marks.min() / 10, m.omega_range[0]), min(marks.max() * 10, m.omega_range[1])
        w = np.unique(np.concatenate([np.geomspace(lo, hi, 2000), marks]))
    else:
        w = finite_array("omega", omega, 1)
    fig, axes = _axes(ax, 2)
    g = m.loop(w)
    cp = _bode(fig, axes, w, [("L", g, {"linewidth": 1.5})], ("|L| (dB)", "arg L (deg)"),
               phases={"L": loop_phase(m.plant, m.controller, w, g)}, hz=hz)  # fmt: skip
    cp.lines["L"][0].set_label(m.label)
    cp.lines["L"][1].set_label("_nolegend_")
    marks = _mark_crossings(axes, m, w, "C3", hz)
    marks["gain"][0].set_label("gain crossovers, PM " + ", ".join(f"{pm:.1f}°" for pm in m.phase_margins))
    marks["phase"][1].set_label("phase crossovers, GM " + ", ".join(f"{gm:.1f} dB" for gm in m.gain_margins))
    cp.lines["gain crossovers"], cp.lines["phase crossovers"] = marks["gain"], marks["phase"]
    cp.lines["peak sensitivity"] = [
        a.axvline(_x(m.peak_sensitivity_omega, hz), color="C2", linestyle=":", linewidth=1.0) for a in axes
    ]
    cp.lines["peak sensitivity"][0].set_label(
        f"peak |S| = {m.peak_sensitivity:.3g} (modulus margin {m.modulus_margin:.3g})"
    )
    axes[0].axhline(0.0, color="k", linewidth=0.6)
    axes[1].axhline(-180.0, color="k", linewidth=0.6)
    _outside(axes[0])
    _outside(axes[1])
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

    from ._layout import GridLayout

    if not runs:
        raise invalid("runs", runs, "give at least one run")
    nrows = -(-len(runs) // ncols)
    size = (8.0 * ncols, 2.4 * nrows + 0.6)
    fig, grid = plt.subplots(nrows, ncols, squeeze=False, figsize=size, layout=GridLayout())
    axes = grid.reshape(-1)
    lines: dict[str, list[Any]] = {}
    for a, (title, res) in zip(axes, runs.items(), strict=False):
        cp = time_response_plot(res, ax=a, unit=unit, window=True)
        a.set_title(title, fontsize="medium")
        for name, ln in cp.lines.items():
            lines[f"{title}: {name}"] = ln
    for a in axes[len(runs) :]:
        a.set_visible(False)
    return ControlPlot(fig, axes, lines)


def delta_sensitivity_plot(result: DeltaSensitivityResult, marks: dict[str, float] | None = None) -> ControlPlot:
    """S_sigma (dB) and steady-state resets per period against the band delta (the paper's Fig. "Sqdelta"),
    with vertical lines at the bands in ``marks`` (label: delta in m).

    Parameters
    ----------
    result
        A :class:`~resetband.search.DeltaSensitivityResult` (from :func:`~resetband.search.delta_sensitivity`).
    marks
        ``{label: delta}`` (m) of bands to mark, e.g. Lemma 2 and the verified band.

    Returns
    -------
    ControlPlot
    """
    fig, axes = _axes(None, 2)
    scale, unit = length_unit(float(np.max(result.delta)) if result.delta.size else 1e-6)
    d = result.delta / scale
    lines: dict[str, list[Any]] = {}
    (ls,) = axes[0].plot(d, result.s_db, marker="o", markersize=3, label="true error r − y")
    (lq,) = axes[0].plot(d, result.s_q_db, linestyle=":", label="measured error r − y_q")
    (lr,) = axes[1].plot(d, result.resets_per_period, marker="o", markersize=3, color="C3")
    lines.update({"true error": [ls], "measured error": [lq], "resets per period": [lr]})
    for k, (name, delta) in enumerate((marks or {}).items()):
        for a in axes:
            a.axvline(
                delta / scale, color=f"C{k + 4}", linewidth=1.0, linestyle="--", label=name if a is axes[0] else None
            )
    axes[0].set_ylabel("S_σ (dB)")
    axes[1].set_ylabel("resets per period")
    axes[1].set_xlabel(f"reset band δ ({_UNIT_LABEL[unit]})")
    for a in axes:
        a.grid(True, alpha=0.3)
    _outside(axes[0])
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
    _outside(a)
    return cp


def plant_set_plot(
    result: Any, controller: Any = None, omega: ArrayLike | None = None, ax: Any = None, hz: bool = False
) -> ControlPlot:
    """A plant set as a band of curves (thin grey) with the worst member highlighted (red) and the nominal dashed:
    the open loops ``L_i`` of a :class:`~resetband.robust.SetMargins` (worst: :attr:`~SetMargins.worst_plant`), or
    the plants ``P_i`` of a :class:`~resetband.PlantSet` (with a ``controller``, the BLS loops ``P_i C_BLS`` and
    their margins). ``lines`` holds one entry per member label (as text).

    Parameters
    ----------
    result
        A :class:`~resetband.robust.SetMargins` (of :func:`resetband.margins` on a set) or a
        :class:`~resetband.PlantSet`.
    controller
        With a plant set: draw the BLS loops and mark the worst by their margins (None: the plants alone).
    omega
        Frequencies (rad/s); None: a decade beyond the set's crossovers (the plants: their common grid).
    ax
        Two axes (magnitude, phase), or None for a new figure.
    hz
        Frequency axis in Hz instead of rad/s.

    Returns
    -------
    ControlPlot
    """
    from .margins import margins
    from .plantset import PlantSet, common_grid
    from .robust import SetMargins

    if isinstance(result, PlantSet) and controller is not None:
        result = margins(result, controller, method="bls")
    if isinstance(result, SetMargins):
        plants, worst = result.plants, result.worst_plant
        lo = max(m.omega_range[0] for m in result)
        hi = min(m.omega_range[1] for m in result)
        marks = np.concatenate([np.concatenate([m.crossovers, m.phase_crossovers]) for m in result])
        if marks.size:
            lo, hi = max(lo, marks.min() / 10), min(hi, marks.max() * 10)
        responses = {lab: m.loop for lab, m in zip(result.labels, result, strict=True)}
        what = ("|L| (dB)", "arg L (deg)")
        members = dict(zip(result.labels, result, strict=True))
    elif isinstance(result, PlantSet):
        plants, worst = result, None
        grid = common_grid(result.members)
        lo, hi = grid[0], grid[-1]
        responses = {lab: p.response for lab, p in result.items()}
        what = ("|P| (dB)", "arg P (deg)")
        members = {}
    else:
        raise invalid("result", result, "must be a PlantSet or the SetMargins of resetband.margins on a set")
    w = np.geomspace(lo, hi, 2000) if omega is None else finite_array("omega", omega, 1)
    fig, axes = _axes(ax, 2)
    curves, phases = [], {}
    for lab in plants.labels:
        style: dict[str, Any] = {"color": "0.65", "linewidth": 0.8}
        name = f"plant {lab}"
        if lab == worst:
            style, name = {"color": "C3", "linewidth": 2.0, "zorder": 3}, f"plant {lab} (worst)"
        elif lab == plants.nominal_label:
            style, name = {"color": "k", "linewidth": 1.2, "linestyle": "--", "zorder": 2}, f"plant {lab} (nominal)"
        g = responses[lab](w)
        curves.append((name, g, style))
        if lab in members:  # the loop's continuous phase, anchored at its low-frequency asymptote
            phases[name] = loop_phase(members[lab].plant, members[lab].controller, w, g)
    cp = _bode(fig, axes, w, curves, what, phases=phases or None, hz=hz)
    cp.lines = {str(lab): lines for lab, lines in zip(plants.labels, cp.lines.values(), strict=True)}
    others = [str(lab) for lab in plants.labels if lab not in (worst, plants.nominal_label)]
    for i, lab in enumerate(others):  # one legend entry for the band
        cp.lines[lab][0].set_label(f"other plants ({len(others)})" if i == 0 else "_nolegend_")
    axes[0].legend(loc="best", fontsize="small")
    return cp
