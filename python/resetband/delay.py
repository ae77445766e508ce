"""The pure delay in measured frequency-response data: its estimate, and its split in a sampled loop.

An FRF measured from a drive's input through the digital controller contains the zero-order hold (about half a
sample) and the computation delay (``d`` samples): ``P_meas(j omega) = R(j omega) e^{-j omega tau}`` with ``R``
rational and ``tau ~ (d + 0.5) / fs`` (notes: "The delay in a measured FRF").

:func:`estimate_delay` uses method (a) of that note: a line search over ``tau`` in which, for each ``tau``, a
rational model of the physical order is fitted by vector fitting to ``P e^{j omega tau}`` (:func:`resetband.fit`'s
algorithm, same weights); the estimate minimizes the weighted squared log error ``S(tau)``. It is robust to
non-minimum-phase zeros, unlike the phase comparison with the minimum-phase phase of ``|P|`` (method (b)), which
is not implemented. Its uncertainty is the least-squares standard error of the profile,
``sigma_tau = sqrt(2 s^2 / S''(tau))`` with ``s^2 = S_min / (2 N - p)`` (``N`` points, ``p = 2 order + 2`` real
parameters), which supposes independent errors and the right order.

:func:`delay_split` splits a delay into what a :class:`~resetband.Loop` represents (the ZOH, half a sample, and
``delay`` whole samples) and the remainder it does not.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._blas import single_threaded
from ._interrupt import thread_map
from ._lazy import scipy
from ._peaks import find_peaks
from ._validate import finite_array, invalid, positive
from .errors import DelayWarning
from .fit import _Core, _count, _order, _slope, _structure, _weights
from .frd import FrequencyResponse, as_frd
from .plant import MAX_PLANT_ORDER

__all__ = ["QUARTER_SAMPLE", "DelayEstimate", "DelaySplit", "check_delay", "delay_split", "estimate_delay"]

#: A plant's delay and the loop's ZOH + delay may differ by this many samples before :class:`DelayWarning`.
QUARTER_SAMPLE = 0.25
#: The line search's grid: a step of this phase (rad) at the top of the data ...
_GRID_PHASE = 0.5
#: ... up to this phase (rad) at the top of the data, unless ``max_delay`` is given.
_MAX_PHASE = 6 * math.pi
#: A peak of ``|s^k P|`` counts as a resonance (two poles) above this prominence (dB).
_PEAK_DB = 3.0


@dataclass(frozen=True)
class DelayEstimate:
    """The pure delay estimated in measured data by :func:`estimate_delay`.

    Attributes
    ----------
    delay
        The estimate ``tau`` (s).
    uncertainty
        Its standard error (s), from the curvature of the fit error (see :mod:`resetband.delay`).
    residual_deg
        RMS phase error (deg) of the rational fit at ``tau``: near 0 when the data are a rational model times
        ``e^{-j omega tau}``.
    omega_range
        The frequencies (rad/s) used.
    order
        The rational model's order.
    method
        How it was estimated.
    """

    delay: float
    uncertainty: float
    residual_deg: float
    omega_range: tuple[float, float]
    order: int
    method: str

    def samples(self, fs: float) -> float:
        """The delay in samples at ``fs``: ``tau fs``.

        Parameters
        ----------
        fs
            Sampling rate (Hz).

        Returns
        -------
        float
        """
        return self.delay * positive("fs", fs)

    def __str__(self) -> str:
        return (
            f"delay {self.delay * 1e6:.4g} us +- {self.uncertainty * 1e6:.2g} us ({self.method}; phase residual "
            f"{self.residual_deg:.3g} deg over {self.omega_range[0]:.4g} .. {self.omega_range[1]:.4g} rad/s)"
        )


def physical_order(data: FrequencyResponse, integrators: int | None = None) -> int:
    """The order a physical model of ``data`` needs: ``k`` integrators plus two poles per resonance (a peak of
    ``|s^k P|`` more prominent than 3 dB), at least the high-frequency slope and 1.

    Parameters
    ----------
    data
        The measured data.
    integrators
        Poles at s = 0; None: the rounded low-frequency slope.

    Returns
    -------
    int
    """
    k = int(max(0, round(-_slope(data, low=True)))) if integrators is None else int(integrators)
    mag = 20 * np.log10(np.abs(data.response) * data.omega**k)
    peaks = find_peaks(mag, _PEAK_DB)[0].size
    n = max(k + 2 * peaks, round(-_slope(data, low=False)), 1)
    return int(min(n, MAX_PLANT_ORDER, data.omega.size - 1))


@single_threaded
def estimate_delay(
    frd: Any,
    omega_range: tuple[float, float] | None = None,
    *,
    order: int | None = None,
    integrators: int | None = None,
    relative_degree: int | None = None,
    weight: ArrayLike | None = None,
    max_delay: float | None = None,
    max_iter: int = 30,
) -> DelayEstimate:
    """The pure delay ``tau`` (s) in measured data: the ``tau`` whose delay-free data ``P e^{j omega tau}`` are
    closest to a rational model of the physical order (line search over ``tau`` with a vector fit for each; see
    :mod:`resetband.delay`).

    Parameters
    ----------
    frd
        The data (:class:`~resetband.FrequencyResponse` or python-control ``FrequencyResponseData``), as measured
        (a stated delay is ignored: the total is estimated).
    omega_range
        ``(low, high)`` (rad/s): the points used (where the data are well above the noise); None: all.
    order
        The rational model's order; None: :func:`physical_order` (integrators plus two per resonance peak).
    integrators, relative_degree
        The model's structure, as in :func:`resetband.fit` (None: from the data's slopes).
    weight
        Weight per point (as in :func:`resetband.fit`; over the points in ``omega_range``).
    max_delay
        The largest delay searched (s); None: ``6 pi / omega_max`` (three turns of phase at the top).
    max_iter
        Pole-relocation iterations per fit.

    Returns
    -------
    DelayEstimate
        ``.delay``, ``.uncertainty``, ``.residual_deg``, ``.omega_range``, ``.samples(fs)``.
    """
    data = _in_range(as_frd(frd, "frd"), omega_range)
    npts = data.omega.size
    n = physical_order(data, integrators) if order is None else _order(order, npts)
    k, rel, _ = _structure(data, n, relative_degree, integrators)
    wt = _weights(weight, npts)
    iters = _count("max_iter", max_iter, 1, 10_000)
    w, top = data.omega, float(data.omega[-1])
    hi = _MAX_PHASE / top if max_delay is None else positive("max_delay", max_delay)

    def core(tau: float) -> _Core:
        return _Core(w, data.response * np.exp(1j * w * tau), n, k, rel, wt, True, iters)

    def cost(tau: float) -> float:
        return core(tau).cost(wt)

    grid = np.linspace(0.0, hi, max(math.ceil(hi * top / _GRID_PHASE), 2) + 1)
    costs = np.array(thread_map(cost, grid))  # independent fits, each mostly in LAPACK
    i = int(np.argmin(costs))
    lo_t, hi_t = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    opt = scipy.optimize.minimize_scalar(
        cost, bounds=(lo_t, hi_t), method="bounded", options={"xatol": 1e-6 / top}
    )
    tau, s_min = (float(opt.x), float(opt.fun)) if opt.fun < costs[i] else (float(grid[i]), float(costs[i]))
    tau = max(tau, 0.0)
    h = 0.01 / top  # 10 mrad of phase at the top
    if tau >= h:
        curv = (cost(tau + h) - 2 * s_min + cost(tau - h)) / h**2
    else:  # at the lower bound: one-sided
        curv = (s_min - 2 * cost(tau + h) + cost(tau + 2 * h)) / h**2
    dof = max(2 * npts - (2 * n + 2), 1)
    sigma = math.sqrt(2 * (s_min / dof) / curv) if curv > 0 else math.inf
    ratio = core(tau).ratio
    residual = float(np.degrees(np.sqrt(np.mean(np.angle(ratio) ** 2))))
    return DelayEstimate(
        delay=tau,
        uncertainty=sigma,
        residual_deg=residual,
        omega_range=data.omega_range,
        order=n,
        method=f"line search over tau with a vector fit of order {n} (rational model times e^(-j omega tau))",
    )


def _in_range(data: FrequencyResponse, omega_range: Any) -> FrequencyResponse:
    if omega_range is None:
        return data
    try:
        lo, hi = (float(v) for v in finite_array("omega_range", omega_range, 1))
    except ValueError as exc:
        raise invalid("omega_range", omega_range, "must be (low, high) in rad/s with 0 < low < high") from exc
    if not 0 < lo < hi:
        raise invalid("omega_range", omega_range, "must be (low, high) in rad/s with 0 < low < high")
    keep = (data.omega >= lo) & (data.omega <= hi)
    if np.count_nonzero(keep) < 8:
        raise invalid("omega_range", omega_range, f"keeps {np.count_nonzero(keep)} of the data's points (needs 8)")
    return FrequencyResponse(data.omega[keep], data.response[keep], data.name)


@dataclass(frozen=True)
class DelaySplit:
    """A delay ``tau`` split into what a sampled loop represents and the rest (all in samples at ``fs``).

    Attributes
    ----------
    total
        ``tau fs``.
    zoh
        The zero-order hold: 0.5.
    computation
        The loop's computation delay (whole samples).
    remainder
        ``total - zoh - computation``: not represented by the loop (amplifier, filters, or a miscount).
    """

    total: float
    zoh: float
    computation: int
    remainder: float

    def __str__(self) -> str:
        return (
            f"{self.total:.3f} samples = 0.5 (ZOH) + {self.computation} (computation delay) + {self.remainder:+.3f} "
            "(remainder: not represented by the loop)"
        )


def delay_split(tau: float, fs: float, delay: int) -> DelaySplit:
    """Splits the delay ``tau`` (s) into the ZOH's half sample, ``delay`` samples of computation delay and the
    remainder ``tau fs - 0.5 - delay`` (DESIGN.md, "Delay accounting").

    Parameters
    ----------
    tau
        The plant's measured pure delay (s).
    fs
        Sampling rate (Hz).
    delay
        The loop's computation delay (samples).

    Returns
    -------
    DelaySplit
    """
    total = float(tau) * positive("fs", fs)
    return DelaySplit(total=total, zoh=0.5, computation=int(delay), remainder=total - 0.5 - int(delay))


def check_delay(tau: float, fs: float, delay: int, stacklevel: int = 3) -> DelaySplit:
    """Warns :class:`~resetband.DelayWarning` when the plant's measured delay ``tau`` and what the sampled loop
    represents, ``(delay + 0.5) / fs``, differ by more than :data:`QUARTER_SAMPLE`; returns the split.

    Parameters
    ----------
    tau, fs, delay
        As in :func:`delay_split`.
    stacklevel
        Passed to :func:`warnings.warn`.

    Returns
    -------
    DelaySplit
    """
    split = delay_split(tau, fs, delay)
    if abs(split.remainder) > QUARTER_SAMPLE:
        what = "is not simulated" if split.remainder > 0 else "is counted twice"
        warnings.warn(
            f"the plant's measured delay {tau * 1e6:.4g} us is {split.total:.3g} samples at fs = {fs:g} Hz, but the "
            f"loop represents 0.5 (ZOH) + {delay} (delay) = {0.5 + delay:g} samples: {abs(split.remainder):.3g} "
            f"sample(s) {what}; set delay = {max(round(split.total - 0.5), 0)} or state the delay the data contain",
            DelayWarning,
            stacklevel=stacklevel,
        )
    return split
