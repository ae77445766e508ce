"""Loop margins on plants with several crossings: every gain and phase crossover of the open loop with its phase
and gain margin, the peak sensitivity and the modulus margin, of the base linear loop or the describing-function
loop.

The open loop ``L`` is ``L_BLS = P C_BLS`` (:func:`~resetband.describing.loop_bls`) or ``L_DF = P G`` with the SIDF
``G`` of eq. (G), or the reset-band SIDF for a ``delta`` and an error ``amplitude``
(:func:`~resetband.describing.loop_df`). Crossings are bracketed on a dense log grid (:data:`POINTS_PER_DECADE`,
plus a fine mesh across every lightly damped pole and zero of the plant, the controller and the closed loop, so
that a narrow resonance is not stepped over) and refined by Brent's method in ``log omega``:

- gain crossovers: ``|L(j omega)| = 1``; the phase margin there is ``180 + arg L`` wrapped into [-180, 180) deg;
- phase crossovers: ``arg L(j omega) = -180 (mod 360) deg``, i.e. ``Im L = 0`` with ``Re L < 0``; the gain margin
  there is ``-20 log10 |L|`` dB (negative where the loop gain is above 1: lowering the gain would destabilize);
- the peak sensitivity ``max |S(j omega)| = 1 / min |1 + L(j omega)|``; the modulus margin is its inverse, the
  distance of the Nyquist curve to -1.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from ._lazy import scipy
from ._memo import Memo, value_key
from ._validate import OMEGA_LIMITS, finite, invalid
from ._validate import omega_range as checked_omega_range
from .describing import Method, band_pair, loop_bls, loop_df
from .errors import ResetbandWarning
from .nyquist import Verdict, count_open_loop, nyquist_verdict, pole_verdict
from .plant import Plant, as_plant
from .robust import SetMargins, over_plants
from .systems import StateSpace, as_reset_system

if TYPE_CHECKING:
    from .plotting import ControlPlot

__all__ = [
    "CLUSTER_RTOL",
    "OMEGA_LIMITS",
    "POINTS_PER_DECADE",
    "GainCrossovers",
    "Margins",
    "MultipleCrossoverWarning",
    "default_omega_range",
    "frequency_grid",
    "gain_crossovers",
    "margins",
]

#: Density of the bracketing grid.
POINTS_PER_DECADE = 500
#: Density of the grid of a Nyquist count on a range of its own (the count needs a continuous phase only).
VERDICT_POINTS_PER_DECADE = 100
#: Phase crossovers of measured data closer than this (relative) to their neighbour are one crossing.
CLUSTER_RTOL = 0.03
#: Poles and zeros with a damping ratio below this get a fine mesh across their resonance.
_LIGHT_DAMPING = 0.05
#: Decades the default range extends below the slowest and above the fastest non-zero pole or zero.
_DECADES = 3


T = TypeVar("T")


def _lowest(crossovers: NDArray[np.float64]) -> float:
    """The first of the ascending gain crossovers (rad/s), NaN without one."""
    return float(crossovers[0]) if crossovers.size else math.nan


def _closest_index(phase_margins: NDArray[np.float64]) -> int:
    """The index of the smallest ``|PM|`` (one phase margin per gain crossover), -1 without a crossover."""
    return int(np.argmin(np.abs(phase_margins))) if phase_margins.size else -1


def _closest(phase_margins: NDArray[np.float64]) -> float:
    """The phase margin closest to instability (deg), NaN without a gain crossover."""
    return float(phase_margins[_closest_index(phase_margins)]) if phase_margins.size else math.nan


class MultipleCrossoverWarning(ResetbandWarning):
    """The open loop crosses ``|L| = 1`` more than once (a resonance): one crossover does not describe it."""


def _loop(plant: Any, controller: Any, method: Method, delta: float | None, amplitude: float | None) -> Callable:
    if method == "df":
        return lambda w: loop_df(plant, controller, w, delta, amplitude)
    if method == "bls":
        if delta is not None or amplitude is not None:
            raise invalid("delta", delta, "a reset band applies to the describing-function loop (method='df')")
        return lambda w: loop_bls(plant, controller, w)
    raise invalid("method", method, "must be 'df' (describing-function loop) or 'bls' (base linear loop)")


def _label(method: str, delta: float | None, amplitude: float | None) -> str:
    if method == "bls":
        return "BLS loop"
    if delta is None:
        return "DF loop (SIDF)"
    return f"DF loop (reset-band SIDF, delta/E = {delta / amplitude:.3g})"  # type: ignore[operator]


def _roots(plant: Any, controller: Any) -> NDArray[np.complex128]:
    """Poles and zeros of ``P`` and ``C_BLS`` and the poles of the base linear closed loop (when it exists)."""
    from .stability import _closed_loop

    c = as_reset_system(controller).base
    plant = as_plant(plant)
    if plant.is_data:  # measured data: only the controller's roots are known
        return np.concatenate([c.poles(), c.zeros()])
    p = plant.rational()
    roots = [p.poles(), p.zeros(), c.poles(), c.zeros()]
    if p.D == 0:
        roots.append(np.linalg.eigvals(_closed_loop(plant, c)[3]))
    return np.concatenate(roots)


def default_omega_range(plant: Any, controller: Any, method: Method = "bls") -> tuple[float, float]:
    """The frequency range (rad/s) :func:`margins` searches by default.

    ``_DECADES`` (3) decades below the slowest and above the fastest non-zero pole or zero of ``P``, ``C_BLS`` and
    the base linear closed loop (1 rad/s if there is none), widened to include the asymptotic crossover: outside
    that span ``L ~ g omega^-n`` has a constant phase and a monotonic magnitude, so at most one gain crossover
    lies beyond each end, at ``omega_end |L(j omega_end)|^(1/n)``; the range then reaches a decade past it.
    """
    plant = as_plant(plant)
    measured = plant.omega_range
    if measured is not None:  # no extrapolation beyond the data
        return measured
    fn = _loop(plant, controller, method, None, None)
    mag = np.abs(_roots(plant, controller))
    mag = mag[np.isfinite(mag) & (mag > 1e-7 * max(float(np.max(mag, initial=0.0)), 1e-300))]  # not integrators
    lo, hi = (float(mag.min()), float(mag.max())) if mag.size else (1.0, 1.0)
    lo, hi = lo / 10**_DECADES, hi * 10**_DECADES
    for end, step in ((lo, 10.0), (hi, 0.1)):
        with np.errstate(divide="ignore"):
            l_end, l_in = np.log(np.abs(fn(np.array([end, end * step]))))
        n = round(float(l_end - l_in) / math.log(step))  # |L| ~ omega^-n beyond the end
        if n and math.isfinite(l_end):
            w_cross = end * math.exp(float(l_end) / n)
            lo, hi = min(lo, w_cross / 10), max(hi, w_cross * 10)
    return lo, hi


def frequency_grid(
    lo: float, hi: float, roots: NDArray[np.complex128], per_decade: int = POINTS_PER_DECADE
) -> NDArray[np.float64]:
    """A log grid of ``per_decade`` (:data:`POINTS_PER_DECADE`) points a decade on [lo, hi] plus, across every
    lightly damped root (damping ``zeta < 0.05``) of natural frequency ``omega_n``, 161 points spaced
    ``zeta omega_n / 16`` over ``omega_n +- 5 zeta omega_n`` (the resonance is about ``2 zeta omega_n`` wide)."""
    parts = [np.geomspace(lo, hi, max(int(per_decade * math.log10(hi / lo)), 2) + 1)]
    wn = np.abs(roots)
    keep = (wn > lo) & (wn < hi)
    zeta = np.abs(roots.real[keep]) / wn[keep]
    light = zeta < _LIGHT_DAMPING
    width = np.maximum(zeta[light], 1e-9)
    t = np.linspace(-20.0, 20.0, 161)
    if light.any():
        parts.append((wn[keep][light][:, None] * (1 + width[:, None] * t[None, :] / 4)).reshape(-1))
    w = np.unique(np.concatenate(parts))
    return w[(w >= lo) & (w <= hi)]


def _crossings(f: Callable[[float], float], x: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """The roots (rad/s) of ``f(log omega)`` from its grid values ``v`` at ``x = log omega``: a sign change on
    ``[x_i, x_(i+1)]`` refined by Brent's method, or an exact zero at a grid point between opposite signs."""
    s = np.sign(v)
    out = [math.exp(x[i]) for i in np.flatnonzero(s[1:-1] == 0) + 1 if s[i - 1] * s[i + 1] < 0]
    for i in np.flatnonzero(s[:-1] * s[1:] < 0):
        fa, fb = f(x[i]), f(x[i + 1])
        if fa * fb < 0:
            out.append(math.exp(scipy.optimize.brentq(f, x[i], x[i + 1], xtol=1e-14, rtol=4 * np.finfo(float).eps)))
        else:  # the root is a grid point: the scalar and the vectorized evaluation differ in the last bits
            out.append(math.exp(x[i] if abs(fa) <= abs(fb) else x[i + 1]))
    return np.sort(np.array(out, dtype=np.float64))


@dataclass(frozen=True, eq=False)
class Margins:
    """Every crossing of an open loop and its margins (see :func:`margins`).

    ``crossovers`` (rad/s, ascending) are the gain crossovers ``|L| = 1`` and ``phase_margins`` (deg, signed,
    in [-180, 180)) the margin at each; ``phase_crossovers`` (rad/s) are the frequencies where ``arg L = -180``
    deg and ``gain_margins`` (dB, signed) the margin at each. ``peak_sensitivity`` is ``max |S(j omega)|`` over
    ``omega_range``, reached at ``peak_sensitivity_omega``. ``method`` is ``"df"`` or ``"bls"``; ``delta`` and
    ``amplitude`` the reset band and error amplitude of a reset-band SIDF (None otherwise).
    """

    method: str
    crossovers: NDArray[np.float64]
    phase_margins: NDArray[np.float64]
    phase_crossovers: NDArray[np.float64]
    gain_margins: NDArray[np.float64]
    peak_sensitivity: float
    peak_sensitivity_omega: float
    omega_range: tuple[float, float]
    delta: float | None = None
    amplitude: float | None = None
    plant: Any = field(default=None, repr=False)
    controller: Any = field(default=None, repr=False)
    stability: Verdict | None = field(default=None, repr=False)
    notes: tuple[str, ...] = ()

    @property
    def stable(self) -> bool | None:
        """The loop's stability verdict (see :func:`margins`): True, False, or None where none can be given
        (measured data with ``|L| >= 1`` at the top of the range)."""
        return None if self.stability is None else self.stability.stable

    @property
    def verdict(self) -> str:
        """One line: stable, or which closed-loop pole / which encirclement of -1 makes the loop unstable, and at
        what frequency."""
        return "no verdict" if self.stability is None else self.stability.text

    @property
    def crossover(self) -> float:
        """The lowest gain crossover (rad/s; the bandwidth), NaN if ``|L|`` never crosses 1."""
        return _lowest(self.crossovers)

    @property
    def phase_margin(self) -> float:
        """The phase margin closest to instability (smallest ``|PM|``, deg) over all gain crossovers, as
        python-control's ``stability_margins``; NaN without a gain crossover."""
        return _closest(self.phase_margins)

    @property
    def phase_margin_index(self) -> int:
        """Index into ``crossovers`` of :attr:`phase_margin` (-1 without a crossover)."""
        return _closest_index(self.phase_margins)

    @property
    def gain_margin(self) -> float:
        """The gain margin closest to instability (smallest ``|GM|``, dB) over all phase crossovers, as
        python-control's ``stability_margins``; inf without a phase crossover."""
        return float(self.gain_margins[self.gain_margin_index]) if self.phase_crossovers.size else math.inf

    @property
    def gain_margin_index(self) -> int:
        """Index into ``phase_crossovers`` of :attr:`gain_margin` (-1 without a phase crossover)."""
        return int(np.argmin(np.abs(self.gain_margins))) if self.phase_crossovers.size else -1

    @property
    def modulus_margin(self) -> float:
        """``1 / peak_sensitivity = min |1 + L(j omega)|``: the distance of the Nyquist curve to -1."""
        return 1.0 / self.peak_sensitivity

    @property
    def label(self) -> str:
        """``"BLS loop"``, ``"DF loop (SIDF)"`` or ``"DF loop (reset-band SIDF, delta/E = ...)"``."""
        return _label(self.method, self.delta, self.amplitude)

    def loop(self, omega: Any) -> NDArray[np.complex128]:
        """``L(j omega)`` of this loop (the BLS, SIDF or reset-band SIDF open loop) at ``omega`` (rad/s).

        Parameters
        ----------
        omega
            Frequencies (rad/s).

        Returns
        -------
        numpy.ndarray
            Complex ``L(j omega)``, the shape of ``omega``.
        """
        return _loop(self.plant, self.controller, self.method, self.delta, self.amplitude)(omega)

    def __str__(self) -> str:
        from .units import format_frequency as f

        lo, hi = self.omega_range
        lines = [f"Margins of the {self.label} (searched {lo:.4g} to {hi:.4g} rad/s):"]
        if self.crossovers.size:
            for w, pm in zip(self.crossovers, self.phase_margins, strict=True):
                lines.append(f"  gain crossover  {f(w):>26}   phase margin {pm:7.2f} deg")
        else:
            lines.append("  no gain crossover")
        for w, gm in zip(self.phase_crossovers, self.gain_margins, strict=True):
            lines.append(f"  phase crossover {f(w):>26}   gain margin  {gm:7.2f} dB")
        if self.crossovers.size:
            lines.append(
                f"  phase margin {self.phase_margin:.2f} deg at {f(self.crossovers[self.phase_margin_index])}"
            )
        if self.phase_crossovers.size:
            lines.append(
                f"  gain margin {self.gain_margin:.2f} dB at {f(self.phase_crossovers[self.gain_margin_index])}"
            )
        else:
            lines.append("  gain margin inf (no phase crossover)")
        lines.append(
            f"  peak sensitivity {self.peak_sensitivity:.4g} ({20 * math.log10(self.peak_sensitivity):.2f} dB) at "
            f"{f(self.peak_sensitivity_omega)}; modulus margin {self.modulus_margin:.4g}"
        )
        if self.crossovers.size > 1:
            lines.append(f"  {self.crossovers.size} gain crossovers: the bandwidth is the lowest")
        lines += [f"  note: {n}" for n in self.notes]
        lines.append(f"  verdict: {self.verdict}")
        return "\n".join(lines)

    def plot(self, omega: Any = None, ax: Any = None, hz: bool = False) -> ControlPlot:
        """The open loop (magnitude and continuous phase) with every gain crossover, phase crossover and the
        peak-sensitivity frequency marked (see :func:`resetband.plotting.margins_plot`).

        Parameters
        ----------
        omega
            Frequencies (rad/s); None: a decade beyond the outermost crossing.
        ax
            Two axes (magnitude, phase), or None for a new figure.
        hz
            Frequency axis in Hz instead of rad/s.
        """
        from .plotting import margins_plot

        return margins_plot(self, omega=omega, ax=ax, hz=hz)


@over_plants(SetMargins)
def margins(
    plant: Any,
    controller: Any,
    method: Method = "df",
    omega_range: tuple[float, float] | None = None,
    delta: float | None = None,
    amplitude: float | None = None,
    open_loop_unstable: int = 0,
) -> Margins:
    """Every gain and phase crossover of the open loop with its margin, the peak sensitivity, the modulus
    margin (module docstring for the definitions) and the loop's stability verdict.

    The verdict (``.stable``, ``.verdict``): for a model's base linear loop, its closed-loop poles; for measured
    data, and for the describing-function loop, the Nyquist count of :mod:`resetband.nyquist` over
    :func:`default_omega_range` (poles at s = 0 of measured data from its low-frequency slope, ``open_loop_unstable``
    its unstable poles; no verdict when ``|L| >= 1`` at the top of the measured range). The DF loop's count is the
    describing-function prediction (harmonic balance), not a proof: :func:`resetband.hbeta` is the proof.
    On measured data, an odd cluster of gain or phase crossovers within :data:`CLUSTER_RTOL` of each other (noise
    on the data) is merged into the one of smallest ``|PM|`` or ``|GM|``, with a note (``.notes``).

    Parameters
    ----------
    plant, controller
        The loop; ``controller`` is a reset system (or a linear one). A :class:`~resetband.PlantSet` gives a
        :class:`~resetband.robust.SetMargins`: every member's margins and the worst over the set, naming the member.
    method
        ``"df"``: the describing-function loop ``L_DF = P G`` (SIDF, eq. (G)); ``"bls"``: the base linear loop.
    omega_range
        ``(low, high)`` in rad/s; default :func:`default_omega_range` (three decades beyond the loop's poles and
        zeros, widened to include the asymptotic crossovers).
    delta, amplitude
        A reset band (same unit as the error) and the error amplitude ``E`` at the controller's input: the loop
        then uses the reset-band SIDF (``method="df"`` only; ``delta >= E`` gives the BLS).
    open_loop_unstable
        Unstable poles of measured plant data (``P_ol`` of the Nyquist count; a model's are counted from it).

    Returns
    -------
    Margins
        ``crossovers``, ``phase_margins``, ``phase_crossovers``, ``gain_margins``, ``phase_margin``,
        ``gain_margin``, ``peak_sensitivity``, ``modulus_margin``, ``stable``, ``verdict``, ``.plot()``.
    """
    p = as_plant(plant)
    args = (method, omega_range, delta, amplitude, open_loop_unstable)
    m = _once(_MEMO, p, controller, args, lambda: _margins(p, controller, *args))  # each caller gets its own arrays
    arrays = {k: getattr(m, k).copy() for k in ("crossovers", "phase_margins", "phase_crossovers", "gain_margins")}
    verdict = None if m.stability is None else replace(m.stability, poles=m.stability.poles.copy())
    return replace(m, plant=p.source, controller=controller, stability=verdict, **arrays)


#: Margins of the loops met so far (:func:`margins`).
_MEMO = Memo(size=64)


def _once(memo: Memo, p: Plant, controller: Any, args: tuple[Any, ...], compute: Callable[[], T]) -> T:
    """``compute()`` once per distinct loop in ``memo``, keyed on the values of ``p``, ``controller`` and ``args``;
    computed each time when one of them has no value key (it is refused by ``compute``, or cannot be cached)."""
    try:
        key = value_key(_plant_key(p), _controller_key(controller), *args)
        hash(key)
    except TypeError:
        return compute()
    return memo.get(key, compute)


def _plant_key(p: Plant) -> tuple[Any, ...]:
    """What :func:`margins` reads of a plant: its model's matrices, its data and its delays."""
    m, d = p.model, p.data
    model = None if m is None else (m.A, m.B, m.C, m.D)
    data = None if d is None else (d.omega, d.response, d.delay)
    return (model, data, p.delay)


def _controller_key(controller: Any) -> tuple[Any, ...]:
    """What :func:`margins` reads of a controller: its matrices and reset matrix (TypeError for another value)."""
    if not isinstance(controller, StateSpace):
        raise TypeError("no value key")
    c = as_reset_system(controller)
    return (c.A, c.B, c.C, c.D, c.A_rho)


@dataclass(frozen=True, eq=False)
class GainCrossovers:
    """The gain crossovers of a loop (rad/s, ascending) and the phase margin at each (deg): what
    :func:`~resetband.describing.crossover` and :func:`~resetband.describing.phase_margin` need, found as
    :func:`margins` finds them (the same values), without its phase crossovers, peak sensitivity and verdict."""

    label: str
    crossovers: NDArray[np.float64]
    phase_margins: NDArray[np.float64]
    notes: tuple[str, ...]
    grid: NDArray[np.float64] = field(repr=False)
    loop: NDArray[np.complex128] = field(repr=False)
    omega_range: tuple[float, float] = (0.0, 0.0)

    @property
    def crossover(self) -> float:
        """The lowest gain crossover (rad/s), NaN if ``|L|`` never crosses 1."""
        return _lowest(self.crossovers)

    @property
    def phase_margin(self) -> float:
        """The phase margin closest to instability (smallest ``|PM|``, deg), NaN without a gain crossover."""
        return _closest(self.phase_margins)


def gain_crossovers(
    plant: Any,
    controller: Any,
    method: Method = "df",
    omega_range: tuple[float, float] | None = None,
    delta: float | None = None,
    amplitude: float | None = None,
) -> GainCrossovers:
    """The gain crossovers of :func:`margins` (same arguments, same values), computed once per distinct loop and
    shared with :func:`margins`: on a plant with a delay the phase crossovers are the many turns of the delay's
    phase, hundreds of root searches that the crossover does not need."""
    p = as_plant(plant)
    args = (method, omega_range, delta, amplitude)
    return _once(_GAINS, p, controller, args, lambda: _gain(p, controller, *args))


#: Gain crossovers of the loops met so far (:func:`gain_crossovers`).
_GAINS = Memo(size=64)


def _gain(
    p: Plant,
    controller: Any,
    method: Method,
    omega_range: tuple[float, float] | None,
    delta: float | None,
    amplitude: float | None,
) -> GainCrossovers:
    """:func:`gain_crossovers` of the plant ``p`` (a :class:`Plant`)."""
    measured = p.omega_range
    if delta is not None:
        d = finite("delta", delta)
        if d < 0:
            raise invalid("delta", delta, "the reset band half-width must be >= 0")
        if amplitude is None:
            raise invalid("amplitude", amplitude, "a reset-band SIDF needs the error amplitude E > 0")
    band_pair(delta, amplitude)
    fn = _loop(p, controller, method, delta, amplitude)
    if omega_range is None:
        lo, hi = default_omega_range(p, controller)
    else:
        lo, hi = checked_omega_range("omega_range", omega_range)
        if measured is not None:  # the search stays within the measured data
            lo, hi = max(lo, measured[0]), min(hi, measured[1])
            if not lo < hi:
                raise invalid("omega_range", omega_range, f"does not overlap the measured plant data {measured} rad/s")
    w = frequency_grid(lo, hi, _roots(p, controller))
    loop = fn(w)
    with np.errstate(divide="ignore", invalid="ignore"):
        log_mag = np.log(np.abs(loop))
    wc = _crossings(lambda logw: math.log(abs(_at(fn, logw))), np.log(w), log_mag)
    pm = np.remainder(np.degrees(np.angle(fn(wc))), 360.0) - 180.0 if wc.size else np.zeros(0)
    notes: list[str] = []
    if measured is not None:
        wc, pm = _merge_clusters(wc, pm, "gain crossovers", notes)
    return GainCrossovers(_label(method, delta, amplitude), wc, pm, tuple(notes), w, loop, (lo, hi))


def _at(fn: Callable, logw: float) -> complex:
    """The loop ``fn`` at one frequency ``exp(logw)``."""
    return complex(fn(np.array([math.exp(logw)]))[0])


def _margins(
    p: Plant,
    controller: Any,
    method: Method,
    omega_range: tuple[float, float] | None,
    delta: float | None,
    amplitude: float | None,
    open_loop_unstable: int,
) -> Margins:
    """:func:`margins` of the plant ``p`` (a :class:`Plant`): its :func:`gain_crossovers`, then the rest."""
    measured = p.omega_range
    if isinstance(open_loop_unstable, bool) or not isinstance(open_loop_unstable, int | np.integer) or (
        open_loop_unstable < 0
    ):
        raise invalid("open_loop_unstable", open_loop_unstable, "must be a whole number of poles >= 0")
    if open_loop_unstable and measured is None:
        raise invalid(
            "open_loop_unstable", open_loop_unstable, "applies to measured data: a model's unstable poles are counted"
        )
    g = gain_crossovers(p, controller, method, omega_range, delta, amplitude)
    fn = _loop(p, controller, method, delta, amplitude)
    w, loop, (lo, hi) = g.grid, g.loop, g.omega_range
    x = np.log(w)
    with np.errstate(divide="ignore", invalid="ignore"):
        sin_phase = loop.imag / np.abs(loop)

    def phase(logw: float) -> float:
        v = _at(fn, logw)
        return v.imag / abs(v)

    # a phase that sits at -180 deg up to rounding (a double integrator) has no crossing
    sin_phase[np.abs(sin_phase) < 1e-12] = 0.0
    wp = _crossings(phase, x, sin_phase)
    l_wp = fn(wp) if wp.size else np.zeros(0, complex)
    wp, l_wp = wp[l_wp.real < 0], l_wp[l_wp.real < 0]
    with np.errstate(divide="ignore"):
        gm = -20 * np.log10(np.abs(l_wp))
    notes = list(g.notes)
    if measured is not None:
        wp, gm = _merge_clusters(wp, gm, "phase crossovers", notes)

    dist = np.abs(1 + loop)
    k = int(np.nanargmin(dist))
    w_peak, d_min = float(w[k]), float(dist[k])
    if 0 < k < w.size - 1:
        opt = scipy.optimize.minimize_scalar(
            lambda lw: abs(1 + _at(fn, lw)), bounds=(x[k - 1], x[k + 1]), method="bounded", options={"xatol": 1e-12}
        )
        if opt.fun < d_min:
            w_peak, d_min = math.exp(opt.x), float(opt.fun)
    return Margins(
        method=method,
        crossovers=g.crossovers.copy(),
        phase_margins=g.phase_margins.copy(),
        phase_crossovers=wp,
        gain_margins=gm,
        peak_sensitivity=1.0 / d_min if d_min > 0 else math.inf,
        peak_sensitivity_omega=w_peak,
        omega_range=(lo, hi),
        delta=None if delta is None else float(delta),
        amplitude=None if amplitude is None else float(amplitude),
        plant=p.source,
        controller=controller,
        stability=_verdict(p, controller, method, delta, amplitude, open_loop_unstable, (w, loop), (lo, hi)),
        notes=tuple(notes),
    )


def _merge_clusters(
    w: NDArray[np.float64], margin: NDArray[np.float64], what: str, notes: list[str]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """An odd number (3, 5, ...) of crossings each closer than :data:`CLUSTER_RTOL` to the next merged into the
    one of smallest ``|margin|``: noise on measured data makes ``Im L``, or ``|L| - 1``, change sign several times
    where the curve crosses once. An even cluster (a narrow peak crossing up and down) is kept."""
    if w.size < 2:
        return w, margin
    from .units import format_frequency as f

    groups = np.split(np.arange(w.size), np.flatnonzero(w[1:] / w[:-1] > 1 + CLUSTER_RTOL) + 1)
    keep = []
    for g in groups:
        if g.size % 2 == 0:
            keep.extend(g.tolist())
            continue
        k = int(g[np.argmin(np.abs(margin[g]))])
        keep.append(k)
        if g.size > 1:
            notes.append(
                f"{g.size} {what} within {f(w[g[0]])} .. {f(w[g[-1]])} (noise on the measured data) merged into "
                f"one at {f(w[k])}"
            )
    return w[keep], margin[keep]


def _verdict(
    plant: Plant,
    controller: Any,
    method: Method,
    delta: float | None,
    amplitude: float | None,
    open_loop_unstable: int,
    evaluated: tuple[NDArray[np.float64], NDArray[np.complex128]],
    searched: tuple[float, float],
) -> Verdict:
    """The loop's verdict: a delay-free model's BLS from its closed-loop poles, otherwise (measured data, a fit
    with a delay, the DF loop) the Nyquist count over
    :func:`default_omega_range` (reusing the values ``evaluated`` when the range ``searched`` is that one)."""
    what = _label(method, delta, amplitude)
    if method == "bls" and not plant.is_data and not plant.delay:
        return pole_verdict(plant, controller, what)
    full = default_omega_range(plant, controller, method)
    w, loop = evaluated
    if full != searched:
        w = frequency_grid(*full, _roots(plant, controller), VERDICT_POINTS_PER_DECADE)
        loop = _loop(plant, controller, method, delta, amplitude)(w)
    k, p_ol = count_open_loop(plant, controller, open_loop_unstable)
    v = nyquist_verdict(w, loop, k, p_ol, what)
    if method == "df":
        note = "; a describing-function prediction, not a proof (resetband.hbeta is the proof)"
        v = replace(v, text=v.text + note)
    return v


def warn_multiple(m: Margins | GainCrossovers, stacklevel: int = 3) -> None:
    """Warns :class:`MultipleCrossoverWarning` when ``m`` has more than one gain crossover."""
    if m.crossovers.size > 1:
        from .units import format_frequency as f

        shown = ", ".join(f(w) for w in m.crossovers)
        warnings.warn(
            f"the {m.label} crosses |L| = 1 {m.crossovers.size} times ({shown}): the crossover (bandwidth) is the "
            "lowest; see resetband.margins() for every crossover and its phase margin",
            MultipleCrossoverWarning,
            stacklevel=stacklevel,
        )
