"""The HOSIDF pseudo-sensitivity: the closed loop's error harmonics predicted from the describing functions, for
the zero-crossing law and for a reset band.

The reset action is driven by the first harmonic of the error only and the error's higher harmonics pass through
the base linear loop (Saikumar, Heinen, HosseinNia 2021). With a reset band the describing functions depend on
the error's first-harmonic amplitude ``E``, which the loop itself sets: ``E = A |S_1(omega; E)|`` for the
reference amplitude ``A`` is solved per frequency. The prediction is compared with the simulated S_sigma of
:meth:`resetband.loop.Loop.s_sigma` (eq. (Ssigma)) of an ideal-sensor loop.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._interrupt import interruptible
from ._lazy import scipy
from ._validate import finite_array, invalid
from .describing import _band_inputs, _describing, _omega, band_pair, sensitivity_bls
from .plant import Plant, as_plant
from .systems import ResetSystem, as_reset_system

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from .plotting import ControlPlot

__all__ = ["PseudoSensitivity", "pseudo_sensitivity"]

#: Samples of the periodic wave evaluated at once by :func:`pseudo_sensitivity` (rows x points per period).
PEAK_BLOCK = 1 << 22
#: Candidate ratios ``delta / E`` searched for the band's first-harmonic amplitude, geometric from
#: :data:`BAND_RATIO_MIN` to 1, and describing functions evaluated at once (frequencies x candidates).
BAND_GRID = 400
BAND_BLOCK = 1 << 15
#: Why a reset band's prediction needs ``amplitude`` (the message when it is missing).
_AMPLITUDE = "a reset band's prediction depends on the reference amplitude A: give amplitude > 0 (m)"
#: Below this ``delta / E`` the reset lead ``asin(delta / E)`` is taken as 0 (the zero-crossing law, to 1e-12 rad).
BAND_RATIO_MIN = 1e-12


@dataclass(frozen=True, eq=False)
class PseudoSensitivity:
    """Closed-loop error harmonics predicted from the HOSIDFs (see :func:`pseudo_sensitivity`).

    For the reference ``r = A sin(omega t)``: ``e(t) / A = sum_k Im(S[:, k] e^(j n_k omega t))``, ``n_k`` in
    ``harmonics``; ``peak`` is ``max_t |e(t)| / A`` over one period (to put beside the simulated S_sigma).
    ``psi`` is how far the resets lead the zero crossings of the error's first harmonic (rad): 0 for the
    zero-crossing law, ``asin(delta / E)`` with a reset band, NaN where the first harmonic stays inside the band
    (no resets: the base linear loop) or where no amplitude is consistent (then ``S`` and ``peak`` are NaN too).
    """

    omega: NDArray[np.float64]
    harmonics: NDArray[np.int64]
    S: NDArray[np.complex128]
    peak: NDArray[np.float64]
    psi: NDArray[np.float64]
    label: str = ""

    @property
    def s1(self) -> NDArray[np.complex128]:
        """First-harmonic sensitivity ``S_1 = 1 / (1 + L_1)``."""
        return self.S[:, 0]

    @property
    def peak_db(self) -> NDArray[np.float64]:
        """``20 log10`` of the predicted peak error per unit reference amplitude."""
        return 20 * np.log10(self.peak)

    def error(self, index: int, points: int = 1024) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(t, e(t)/A)`` over one period at ``omega[index]``, reconstructed from the harmonics.

        Parameters
        ----------
        index
            Position in ``omega``.
        points
            Samples over the period.

        Returns
        -------
        tuple of numpy.ndarray
            Times (s) from 0 and the error per unit reference amplitude.
        """
        t = np.arange(points) * (2 * np.pi / self.omega[index]) / points
        phasor = np.exp(1j * np.outer(self.omega[index] * t, self.harmonics))
        return t, (phasor * self.S[index]).imag.sum(axis=1)

    def plot(self, ax: Axes | None = None, **kwargs: Any) -> ControlPlot:
        """The predicted peak in dB against frequency (see :func:`resetband.plotting.s_sigma_plot`).

        Parameters
        ----------
        ax
            Axes to draw into, or None for a new figure.
        **kwargs
            Passed to :func:`resetband.plotting.s_sigma_plot`.
        """
        from .plotting import s_sigma_plot

        return s_sigma_plot([], ax=ax, predicted=self, **kwargs)


def pseudo_sensitivity(
    plant: Any,
    controller: Any,
    omega: ArrayLike,
    n_harmonics: int = 25,
    points: int = 2048,
    label: str = "",
    delta: float | None = None,
    amplitude: float | None = None,
) -> PseudoSensitivity:
    """Closed-loop sensitivity harmonics of the HOSIDF loop (Saikumar, Heinen, HosseinNia 2021).

    Implemented formulas (the published closed-loop HOSIDF of Saikumar et al. 2021): the reset action is driven by
    the first harmonic of the error only, and the error's higher harmonics pass through the base linear loop::

        S_1(omega) = 1 / (1 + L_1(omega)),          L_n(omega) = P(j n omega) G_n(omega)   (G_n: :func:`hosidf`)
        S_n(omega) = -L_n(omega) S_BLS(j n omega) |S_1(omega)| e^(j n arg S_1(omega)),   n = 3, 5, ...

    with ``S_BLS = 1/(1 + P C_BLS)``. The predicted pseudo-sensitivity is the peak over one period of
    ``sum_n |S_n| sin(n omega t + arg S_n)`` (``points`` samples per period), comparable with
    :meth:`resetband.loop.Loop.s_sigma` (eq. (Ssigma)) of an ideal-sensor loop.

    With a reset band ``delta`` and the reference amplitude ``amplitude = A``, ``G_n`` is the reset-band HOSIDF
    for the error's first-harmonic amplitude ``E``, whose resets lead its zero crossings by ``psi = asin(delta /
    E)``, and ``E`` is the loop's own: ``E = A |S_1(omega; E)|``, solved for per frequency (a scan of
    ``delta / E`` refined by Brent's method). Where several amplitudes are consistent the largest is taken (the
    worst case); where none above ``delta`` is, the first harmonic stays inside the band, nothing resets and the
    loop is the BLS if ``A |S_BLS| <= delta`` (``psi`` NaN); otherwise no amplitude is consistent and that
    frequency's prediction is NaN, with a warning. ``delta = 0`` gives the zero-crossing law exactly.

    Parameters
    ----------
    plant, controller
        The loop (the controller's reset matrix; the law is zero crossing or the band ``delta``).
    omega
        Reference frequencies (rad/s, > 0), 1-D.
    n_harmonics
        Number of odd harmonics kept, ``1, 3, ..., 2 n_harmonics - 1``.
    points
        Samples per period for the peak.
    label
        Legend label.
    delta
        Reset band half-width (m, >= 0) on the error, or None for the zero-crossing law.
    amplitude
        Reference amplitude ``A`` (m, > 0), required with ``delta``.

    Returns
    -------
    PseudoSensitivity
        The harmonics ``S``, the peak per unit reference amplitude and the reset lead ``psi`` per frequency.
    """
    w = finite_array("omega", omega, 1)
    w = _omega(w)
    if isinstance(n_harmonics, bool) or not isinstance(n_harmonics, int | np.integer) or n_harmonics < 1:
        raise invalid("n_harmonics", n_harmonics, "must be an integer >= 1")
    if isinstance(points, bool) or not isinstance(points, int | np.integer) or points < 16:
        raise invalid("points", points, "must be an integer >= 16")
    rs = as_reset_system(controller)
    orders = np.arange(1, 2 * int(n_harmonics), 2)
    plant = as_plant(plant)
    measured = plant.omega_range
    if measured is not None and orders[-1] * w.max() > measured[1] * (1 + 1e-9):
        raise invalid(
            "n_harmonics",
            n_harmonics,
            f"harmonic {orders[-1]} of omega = {w.max():g} rad/s lies above the measured plant data (up to "
            f"{measured[1]:.6g} rad/s); lower n_harmonics or omega",
        )
    band_pair(delta, amplitude)
    if delta is None:
        psi, ok = np.zeros(w.size), np.ones(w.size, bool)
    else:
        psi, ok = _band_leads(plant, rs, w, *_band_inputs(delta, amplitude, _AMPLITUDE))
    s = np.full((w.size, orders.size), np.nan, complex)
    wk, lead = w[ok], psi[ok]
    s1 = 1.0 / (1.0 + plant.response(wk) * _describing(rs, wk, 1, lead))
    s[ok, 0] = s1
    for k, n in enumerate(orders[1:], start=1):
        ln = plant.response(n * wk) * _describing(rs, wk, int(n), lead)
        s[ok, k] = -ln * sensitivity_bls(plant, rs, n * wk) * np.abs(s1) * np.exp(1j * n * np.angle(s1))
    peak = np.full(w.size, np.nan)
    work = int(ok.sum()) * orders.size * int(points)
    peak[ok] = interruptible(work, _peak, s[ok], orders, int(points))  # Ctrl-C inside one long einsum
    return PseudoSensitivity(omega=w, harmonics=orders, S=s, peak=peak, psi=psi, label=label)


def _band_leads(
    plant: Plant, rs: ResetSystem, w: NDArray[np.float64], delta: float, amplitude: float
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """``(psi, consistent)`` per frequency: the reset lead ``psi = asin(delta / E)`` with ``E = A |S_1(omega; E)|``
    (see :func:`pseudo_sensitivity`; NaN where nothing resets or no amplitude is consistent) and whether an
    amplitude is consistent (a warning names the frequencies where none is)."""
    if delta == 0:
        return np.zeros(w.size), np.ones(w.size, bool)
    ratios = np.geomspace(BAND_RATIO_MIN, 1.0, BAND_GRID)[:-1]
    leads = np.arcsin(ratios)
    p = plant.response(w)

    def mismatch(pw: NDArray[np.complex128], wi: NDArray[np.float64], lead: ArrayLike, ratio: ArrayLike) -> Any:
        """``ln(A |S_1| / E)`` with ``E = delta / ratio``, ``pw = P(j wi)``: zero at a consistent amplitude."""
        s1 = 1.0 / (1.0 + pw * _describing(rs, wi, 1, lead))
        return np.log(amplitude * np.abs(s1) * np.asarray(ratio) / delta)

    out = np.full(w.size, np.nan)
    rows = max(1, BAND_BLOCK // ratios.size)
    for start in range(0, w.size, rows):
        block = slice(start, start + rows)
        n = w[block].size
        f = mismatch(
            np.repeat(p[block], ratios.size), np.repeat(w[block], ratios.size), np.tile(leads, n), np.tile(ratios, n)
        )
        for k, fk in enumerate(f.reshape(n, ratios.size), start=start):
            one = slice(k, k + 1)
            out[k] = _largest_amplitude(
                fk, ratios, lambda r, one=one: float(mismatch(p[one], w[one], np.arcsin([r]), [r])[0])
            )
    linear = amplitude * np.abs(sensitivity_bls(plant, rs, w)) <= delta
    stuck = np.isnan(out) & ~linear
    if stuck.any():
        warnings.warn(
            f"pseudo_sensitivity: no first-harmonic error amplitude is consistent with delta = {delta:g} m at "
            f"{int(stuck.sum())} frequencies, omega = {w[stuck][:5].tolist()}{' ...' if stuck.sum() > 5 else ''} "
            "rad/s (the band's edge: the error would leave the band and its resets pull it back inside); their "
            "prediction is NaN",
            RuntimeWarning,
            stacklevel=3,
        )
    return out, ~stuck


def _largest_amplitude(f: NDArray[np.float64], ratios: NDArray[np.float64], at: Any) -> float:
    """The lead of the smallest ``delta / E`` where the scanned mismatch ``f`` changes sign (the largest
    consistent ``E``), refined on ``ln(delta / E)``; 0 if it is below the scan, NaN if there is none."""
    if f[0] >= 0:
        return 0.0
    change = np.nonzero(f[1:] >= 0)[0]
    if change.size == 0:
        return math.nan
    lo, hi = math.log(ratios[change[0]]), math.log(ratios[change[0] + 1])
    f_lo, f_hi = at(math.exp(lo)), at(math.exp(hi))
    if f_lo * f_hi > 0:  # the scan's sign change was within rounding: take its nearer end
        root = lo if abs(f_lo) < abs(f_hi) else hi
    else:
        root = scipy.optimize.brentq(lambda x: at(math.exp(x)), lo, hi, xtol=1e-14)
    return math.asin(math.exp(root))


def _peak(s: NDArray[np.complex128], orders: NDArray[np.int64], points: int) -> NDArray[np.float64]:
    """``max_theta |sum_k Im(s_k e^(j n_k theta))|`` per row, in blocks of rows of about :data:`PEAK_BLOCK`
    samples so that the memory stays bounded for many frequencies."""
    rows = max(1, PEAK_BLOCK // points)
    if s.shape[0] <= rows:
        return _peak_rows(s, orders, points)
    return np.concatenate([_peak_rows(s[i : i + rows], orders, points) for i in range(0, s.shape[0], rows)])


def _peak_rows(s: NDArray[np.complex128], orders: NDArray[np.int64], points: int) -> NDArray[np.float64]:
    """:func:`_peak` of a block of rows: grid search, then Newton steps on the derivative."""
    theta = 2 * np.pi * np.arange(points) / points
    wave = np.einsum("wk,tk->wt", s, np.exp(1j * np.outer(theta, orders))).imag
    best = np.take_along_axis(theta[None, :], np.argmax(np.abs(wave), axis=1)[:, None], axis=1)[:, 0]
    grid_peak = np.max(np.abs(wave), axis=1)
    for _ in range(5):
        ph = np.exp(1j * np.outer(best, orders))
        d1 = (s * ph * orders).real.sum(axis=1)
        d2 = -(s * ph * orders**2).imag.sum(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(d2 != 0, d1 / d2, 0.0)
        best = best - np.clip(step, -np.pi / points, np.pi / points)
    refined = np.abs((s * np.exp(1j * np.outer(best, orders))).imag.sum(axis=1))
    return np.maximum(refined, grid_peak)
