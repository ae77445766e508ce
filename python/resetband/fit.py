"""A model from measured frequency-response data: relaxed vector fitting with rigid-body poles at s = 0.

:func:`fit` returns a strictly proper, real, continuous :class:`~resetband.StateSpace` (the plant a
:class:`~resetband.Loop` simulates) fitted to a :class:`~resetband.frd.FrequencyResponse`.

Algorithm (vector fitting, Gustavsen and Semlyen 1999, with the relaxed non-triviality constraint of Gustavsen
2006, "Improving the pole relocating properties of vector fitting"):

1. Rigid-body modes: ``k`` poles at s = 0 (``integrators``; by default the rounded low-frequency slope of
   ``|P|`` in decades per decade) are divided out, ``G(s) = s^k P(s)``, and ``G`` is fitted with ``n - k`` poles
   (a free mass ``1/(m s^2)`` gives ``G = 1/m`` and comes back as an exact double integrator).
2. Pole relocation: from starting poles ``a_i`` (complex pairs ``-0.01 b +- j b``, ``b`` log-spaced over the
   data), solve the linear least-squares problem ``w (sum_i c_i/(s-a_i) [+ d]) - w H (sum_i ct_i/(s-a_i) + dt) = 0``
   with the relaxation ``Re sum_k (sum_i ct_i/(s_k-a_i) + dt) = K``; the zeros of
   ``sigma = sum_i ct_i/(s-a_i) + dt`` (eigenvalues of ``A - b ct / dt``) are the new poles. Unstable ones are
   reflected into the left half plane (``stable=True``). Repeat until the poles move less than 1e-10 (relative).
3. Residues: with the final poles, ``G(s) = sum_i r_i/(s - p_i) [+ d]`` by weighted least squares, the relative
   degree imposed exactly by the linear constraints ``sum_i r_i p_i^m = 0, m = 0 .. r_G - 2`` (the Laurent
   coefficients of ``s^-1 .. s^-(r_G-1)``), ``d`` present only when ``r_G = 0``.
4. State space: complex pairs as real 2 x 2 blocks ``[[Re p, Im p], [-Im p, Re p]]`` (``B = [2, 0]``,
   ``C = [Re r, Im r]``), then the ``k`` integrators in series: ``P = G / s^k``, strictly proper.

A pure delay ``tau`` (``delay=``: given, stated by the data, or estimated by :func:`resetband.estimate_delay`) is
removed first: the rational part ``R`` (``FitResult.system``) is fitted to ``P e^{j omega tau}`` and the error
is that of ``R e^{-j omega tau}`` against the data as measured. Without it, a rational fit of a delayed FRF
absorbs the delay into a right-half-plane zero pair near the top of the data (a Pade approximant), which the
:class:`~resetband.FitWarning` names, with the other signs of a wrong fit (:func:`fit`). ``order="auto"`` tries
orders upwards and keeps the first whose RMS log error is within ``AUTO_NOISE_FACTOR`` times the noise estimated
from the data's scatter (the MAD of second differences of ``ln P``).

The weight of frequency ``k`` is ``weight_k / |H_k|^2`` on the squared error, i.e. the relative error
``|P_fit/P - 1|``, which for small errors is the log error ``|ln P_fit - ln P|`` (dB and radians) that the result
reports; a Levenberg-Marquardt refinement on the log error was not needed to meet the tests' accuracy.

Why our own code and not a package: the maintained vector-fitting implementation on PyPI is scikit-rf's
``VectorFitting``, built around N-port ``Network`` (S-parameter) objects and a large dependency tree, with no
notion of known poles at s = 0 nor of an imposed relative degree; both are essential for motion plants. The
algorithm above is a hundred lines of numpy on top of ``numpy.linalg.lstsq`` and ``eigvals``.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._blas import single_threaded
from ._interrupt import interruptible
from ._lazy import scipy
from ._validate import finite, finite_array, invalid
from .errors import FitWarning
from .frd import FrequencyResponse, as_frd
from .plant import MAX_PLANT_ORDER
from .systems import StateSpace, series, tf

if TYPE_CHECKING:
    from .plotting import ControlPlot

__all__ = ["ABOVE_NOISE_FACTOR", "AUTO_NOISE_FACTOR", "DELAY_ZERO_FRACTION", "FitResult", "fit"]

#: Starting poles: ``-START_DAMPING b +- j b`` (Gustavsen's recommendation of 1/100).
START_DAMPING = 0.01
#: Convergence of the pole relocation: largest relative pole move.
POLE_RTOL = 1e-10
#: ``20 log10 e``: dB per neper.
_DB_PER_NEPER = 20 / math.log(10)
#: ``order="auto"`` accepts an order whose RMS log error is at most this times the noise estimated from the data.
AUTO_NOISE_FACTOR = 1.25
#: A fit whose weighted RMS log error exceeds this times the noise from the data's scatter warns ...
ABOVE_NOISE_FACTOR = 3.0
#: ... and exceeds this (relative): errors below it are not worth a warning on near-exact data.
_LOG_ERROR_FLOOR = 1e-3
#: A right-half-plane zero pair at or above this fraction of the top of the data is the signature of a delay.
DELAY_ZERO_FRACTION = 0.25
#: ``|dt|`` below this (relative) makes sigma's zeros ill defined: fix ``dt`` instead (Gustavsen 2006, eq. (9)).
_DT_TOL = 1e-8


@dataclass(frozen=True, eq=False)
class FitResult:
    """A model fitted to frequency-response data by :func:`fit`.

    Attributes
    ----------
    system
        The rational part ``R`` of the fitted plant (delay excluded: what a :class:`~resetband.Loop` simulates):
        strictly proper, real, continuous (modal form plus the integrators).
    poles, zeros
        Poles and finite zeros of ``system`` (rad/s), sorted by modulus.
    data
        The fitted data.
    error_db, error_deg
        Fit error at each data frequency of the fit as measured, ``P_fit = R e^{-j omega tau}``:
        ``20 log10 |P_fit / P|`` (dB) and ``arg(P_fit / P)`` (deg).
    integrators, relative_degree
        Poles at s = 0 and the relative degree of ``system``.
    iterations, converged
        Pole-relocation iterations made, and whether the poles settled to ``POLE_RTOL``.
    delay
        The pure delay ``tau`` (s) removed from the data before fitting ``R``.
    delay_source
        Where ``delay`` came from: ``"none"``, ``"stated"`` (the data's), ``"given"`` or ``"estimated"``.
    order_errors
        With ``order="auto"``: the RMS log error ``|ln(P_fit / P)|`` per order tried; else None.
    noise
        With ``order="auto"``: the RMS relative noise estimated from the data's scatter; else None.
    """

    system: StateSpace
    poles: NDArray[np.complex128]
    zeros: NDArray[np.complex128]
    data: FrequencyResponse
    error_db: NDArray[np.float64]
    error_deg: NDArray[np.float64]
    integrators: int
    relative_degree: int
    iterations: int
    converged: bool
    delay: float = 0.0
    delay_source: str = "none"
    order_errors: dict[int, float] | None = None
    noise: float | None = None

    def response(self, omega: ArrayLike | None = None) -> NDArray[np.complex128]:
        """The fit as measured, ``R(j omega) e^{-j omega tau}`` (the delay included).

        Parameters
        ----------
        omega
            Frequencies (rad/s), any shape; None: the data's.

        Returns
        -------
        numpy.ndarray
            Complex, the shape of ``omega``.
        """
        w = self.data.omega if omega is None else finite_array("omega", omega)
        g = self.system.frequency_response(w)
        return g * np.exp(-1j * w * self.delay) if self.delay else g

    @property
    def rms_log_error(self) -> float:
        """RMS of ``|ln(P_fit / P)|`` (relative error, nepers and radians combined)."""
        return float(np.sqrt(np.mean((self.error_db / _DB_PER_NEPER) ** 2 + np.radians(self.error_deg) ** 2)))

    @property
    def omega(self) -> NDArray[np.float64]:
        """The data's frequencies (rad/s)."""
        return self.data.omega

    @property
    def max_error_db(self) -> float:
        """``max |error_db|`` (dB)."""
        return float(np.max(np.abs(self.error_db)))

    @property
    def rms_error_db(self) -> float:
        """RMS of ``error_db`` (dB)."""
        return float(np.sqrt(np.mean(self.error_db**2)))

    @property
    def max_error_deg(self) -> float:
        """``max |error_deg|`` (deg)."""
        return float(np.max(np.abs(self.error_deg)))

    @property
    def rms_error_deg(self) -> float:
        """RMS of ``error_deg`` (deg)."""
        return float(np.sqrt(np.mean(self.error_deg**2)))

    def __str__(self) -> str:
        delay = f", delay {self.delay:.4g} s ({self.delay_source})" if self.delay else ""
        return (
            f"fit of order {self.system.order} ({self.integrators} integrator(s), relative degree "
            f"{self.relative_degree}{delay}) to {self.data!r}: error max {self.max_error_db:.3g} dB / "
            f"{self.max_error_deg:.3g} deg, rms {self.rms_error_db:.3g} dB / {self.rms_error_deg:.3g} deg"
        )

    def to_control(self) -> Any:
        """The fitted model as a python-control ``StateSpace`` (see :meth:`StateSpace.to_control`)."""
        return self.system.to_control()

    def plot(self, ax: Any = None) -> ControlPlot:
        """Data and fit (magnitude in dB and phase in deg) with the fit error below (dB and deg).

        Parameters
        ----------
        ax
            Four axes (magnitude, phase, error in dB, error in deg), or None for a new figure.
        """
        from .plotting import fit_plot

        return fit_plot(self, ax=ax)


def _slope(frd: FrequencyResponse, low: bool) -> float:
    """Least-squares slope of ``log10 |P|`` against ``log10 omega`` over the lowest (or highest) 10 % of the
    points (at least 5) of the data."""
    m = max(5, frd.omega.size // 10)
    sl = slice(0, m) if low else slice(-m, None)
    x = np.log10(frd.omega[sl])
    y = np.log10(np.abs(frd.response[sl]))
    return float(np.polyfit(x, y, 1)[0])


def _count(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not lo <= value <= hi:
        raise invalid(name, value, f"must be an integer in [{lo}, {hi}]")
    return int(value)


class _Basis:
    """Real partial-fraction basis of a set of poles closed under conjugation: one column ``1/(s-a)`` per real
    pole, two columns ``1/(s-a) + 1/(s-a*)`` and ``j/(s-a) - j/(s-a*)`` per pair (``a`` with ``Im a > 0``), so
    real coefficients ``(c', c'')`` stand for the residues ``c' +- j c''``."""

    def __init__(self, poles: NDArray[np.complex128]) -> None:
        p = np.asarray(poles, complex)
        real = np.sort(p[np.abs(p.imag) <= 1e-12 * np.abs(p)].real)
        upper = p[p.imag > 1e-12 * np.abs(p)]
        upper = upper[np.argsort(np.abs(upper))]
        self.real, self.upper = real.astype(complex), upper
        self.n = real.size + 2 * upper.size

    @property
    def poles(self) -> NDArray[np.complex128]:
        return np.concatenate([self.real, self.upper, self.upper.conj()])

    def columns(self, s: NDArray[np.complex128]) -> NDArray[np.complex128]:
        """Complex basis values, shape (len(s), n)."""
        cols = [1.0 / (s[:, None] - self.real[None, :])]
        if self.upper.size:
            a = 1.0 / (s[:, None] - self.upper[None, :])
            b = 1.0 / (s[:, None] - self.upper.conj()[None, :])
            pair = np.empty((s.size, 2 * self.upper.size), complex)
            pair[:, 0::2] = a + b
            pair[:, 1::2] = 1j * a - 1j * b
            cols.append(pair)
        return np.concatenate(cols, axis=1)

    def state_space(self, c: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
        """``(A, B, C)`` of ``sum_i c_i phi_i(s)``: real poles diagonal, pairs as ``[[x, y], [-y, x]]`` with
        ``B = [2, 0]`` and ``C = [c', c'']``."""
        n, nr = self.n, self.real.size
        a, b = np.zeros((n, n)), np.zeros(n)
        a[np.arange(nr), np.arange(nr)] = self.real.real
        b[:nr] = 1.0
        for i, p in enumerate(self.upper):
            k = nr + 2 * i
            a[k : k + 2, k : k + 2] = [[p.real, p.imag], [-p.imag, p.real]]
            b[k] = 2.0
        return a, b, np.asarray(c, float)

    def moments(self, m: int) -> NDArray[np.float64]:
        """Row vector of ``sum_i r_i p_i^m`` in terms of the real coefficients (a Laurent coefficient)."""
        row = [self.real.real**m]
        if self.upper.size:
            pm = self.upper**m
            pair = np.empty(2 * self.upper.size)
            pair[0::2] = 2 * pm.real
            pair[1::2] = -2 * pm.imag
            row.append(pair)
        return np.concatenate(row)


def _realify(rows: NDArray[np.complex128]) -> NDArray[np.float64]:
    """Complex equations ``M x = 0`` (x real) as real ones: ``[Re M; Im M]``."""
    return np.concatenate([rows.real, rows.imag], axis=0)


def _lstsq(m: NDArray[np.float64], rhs: NDArray[np.float64]) -> NDArray[np.float64]:
    """Least squares with unit-norm column scaling (the basis columns span many decades)."""
    scale = np.linalg.norm(m, axis=0)
    scale[scale == 0] = 1.0
    x = np.linalg.lstsq(m / scale, rhs, rcond=None)[0]
    return x / scale


def _starting_poles(n: int, lo: float, hi: float) -> NDArray[np.complex128]:
    """``n`` starting poles over ``[lo, hi]`` rad/s: complex pairs ``-0.01 b +- j b`` at log-spaced ``b``, and
    one real pole at the geometric centre when ``n`` is odd."""
    pairs = n // 2
    b = np.geomspace(lo, hi, pairs) if pairs > 1 else np.array([math.sqrt(lo * hi)])[:pairs]
    poles = np.concatenate([-START_DAMPING * b + 1j * b, -START_DAMPING * b - 1j * b])
    if n % 2:
        poles = np.append(poles, -math.sqrt(lo * hi))
    return poles.astype(complex)


def _relocate(
    basis: _Basis, s: NDArray[np.complex128], h: NDArray[np.complex128], w: NDArray[np.float64], direct: bool
) -> NDArray[np.complex128]:
    """One relaxed pole relocation: the zeros of sigma (Gustavsen 2006)."""
    phi = basis.columns(s)
    n, k = basis.n, s.size
    lhs = [phi * w[:, None]] + ([w[:, None].astype(complex)] if direct else [])
    lhs += [-(h * w)[:, None] * phi, -(h * w)[:, None]]
    m = _realify(np.concatenate(lhs, axis=1))
    nx = m.shape[1]
    relax_weight = float(np.linalg.norm(h * w)) / k
    relax = np.zeros(nx)
    relax[nx - n - 1 : nx - 1] = np.sum(phi.real, axis=0)
    relax[-1] = k
    rhs = np.zeros(m.shape[0] + 1)
    rhs[-1] = relax_weight * k
    x = _lstsq(np.vstack([m, relax_weight * relax]), rhs)
    ct, dt = x[nx - n - 1 : nx - 1], x[-1]
    if abs(dt) < _DT_TOL:
        # the relaxed sigma has (almost) no constant: fix dt (non-relaxed equations) and solve again
        dt = _DT_TOL * (1.0 if dt == 0 else math.copysign(1.0, dt))
        x = _lstsq(m[:, :-1], -m[:, -1] * dt)
        ct = x[nx - n - 1 :]
    a, b, c = basis.state_space(ct)
    return np.linalg.eigvals(a - np.outer(b, c) / dt)


def _residues(
    basis: _Basis, s: NDArray[np.complex128], h: NDArray[np.complex128], w: NDArray[np.float64], rel: int
) -> tuple[NDArray[np.float64], float]:
    """Weighted least squares of ``G = sum_i r_i phi_i [+ d]`` with relative degree ``rel`` imposed exactly."""
    direct = rel == 0
    cols = [basis.columns(s)] + ([np.ones((s.size, 1), complex)] if direct else [])
    m = _realify(np.concatenate(cols, axis=1) * w[:, None])
    rhs = _realify((h * w)[:, None])[:, 0]
    constraints = [basis.moments(j) for j in range(rel - 1)]
    if constraints:
        cmat = np.array(constraints)
        scale = np.linalg.norm(m, axis=0)
        scale[scale == 0] = 1.0
        cs = cmat / scale
        cs /= np.linalg.norm(cs, axis=1, keepdims=True)
        null = scipy.linalg.null_space(cs)
        z = np.linalg.lstsq((m / scale) @ null, rhs, rcond=None)[0]
        x = null @ z / scale
    else:
        x = _lstsq(m, rhs)
    return (x[:-1], float(x[-1])) if direct else (x, 0.0)


def _zeros(system: StateSpace, count: int) -> NDArray[np.complex128]:
    """The ``count`` finite zeros of ``system``: generalized eigenvalues of the Rosenbrock pencil
    ``([[A, B], [C, D]], [[I, 0], [0, 0]])`` of smallest modulus (the others are infinite)."""
    n = system.order
    if count == 0 or n == 0:
        return np.zeros(0, complex)
    top = np.hstack([system.A, system.B[:, None]])
    bottom = np.append(system.C, system.D)[None, :]
    e = np.zeros((n + 1, n + 1))
    e[:n, :n] = np.eye(n)
    z = scipy.linalg.eigvals(np.vstack([top, bottom]), e)
    z = z[np.isfinite(z)]
    return _sort(z[np.argsort(np.abs(z))][:count])


def _sort(values: NDArray[np.complex128]) -> NDArray[np.complex128]:
    v = np.asarray(values, complex)
    return v[np.lexsort((v.imag, np.abs(v)))]


class _Core:
    """The vector fit of ``h`` with ``order`` poles, ``integrators`` of them at s = 0, relative degree ``rel``."""

    def __init__(
        self,
        omega: NDArray[np.float64],
        h: NDArray[np.complex128],
        order: int,
        integrators: int,
        rel: int,
        wt: NDArray[np.float64],
        stable: bool,
        iters: int,
    ) -> None:
        k = integrators
        s = 1j * omega
        g = h * s**k
        w = np.sqrt(wt) / np.abs(g)
        n_g, rel_g = order - k, rel - k
        basis = _Basis(_starting_poles(n_g, float(omega[0]), float(omega[-1])))
        converged, done, move = n_g == 0, 0, 0.0
        while not converged and done < iters:
            size = 2 * s.size * (2 * basis.n + 2)  # the relaxed least squares: [Re; Im] rows, 2n + 2 columns
            new = interruptible(size, _relocate, basis, s, g, w, direct=rel_g == 0)  # Ctrl-C inside a long solve
            if stable:
                new = np.where(new.real > 0, -new.real + 1j * new.imag, new)
            nb = _Basis(new)
            move = float(np.max(np.abs(_sort(nb.poles) - _sort(basis.poles)) / np.abs(_sort(basis.poles))))
            basis, done = nb, done + 1
            converged = bool(move < POLE_RTOL)
        c, d = _residues(basis, s, g, w, rel_g)
        a, b, cc = basis.state_space(c)
        model = StateSpace(a, b, cc, d) if n_g else StateSpace(np.zeros((0, 0)), [], [], d)
        if k:
            model = series(model, tf([1.0], [1.0] + [0.0] * k)).base
        self.model = model
        self.poles = _sort(np.concatenate([basis.poles, np.zeros(k, complex)]))
        self.iterations, self.converged, self.move = done, converged, move
        self.ratio = model.frequency_response(omega) / h

    @property
    def zero(self) -> bool:
        """Whether the model is zero at a data point (its error there is -inf dB: no fit)."""
        return not np.all(self.ratio)

    def cost(self, wt: NDArray[np.float64]) -> float:
        """The weighted sum of squares of the log error ``ln(P_fit / P)`` (what the fit minimizes, to first
        order); inf for a model that is zero at a data point."""
        if self.zero:
            return math.inf
        e = np.log(self.ratio)
        return float(np.sum(wt * (e.real**2 + e.imag**2)))


def _structure(
    data: FrequencyResponse, n: int, relative_degree: int | None, integrators: int | None
) -> tuple[int, int, int | None]:
    """``(integrators, relative degree, slope-suggested relative degree that was raised or None)``."""
    if integrators is None:
        k = int(np.clip(round(-_slope(data, low=True)), 0, n))
    else:
        k = _count("integrators", integrators, 0, n)
    raised = None
    if relative_degree is None:
        suggested = round(-_slope(data, low=False))
        rel = int(np.clip(suggested, max(1, k), n))
        if suggested < k:
            raised = suggested
    else:
        rel = _count("relative_degree", relative_degree, 1, n)
        if rel < k:
            raise invalid(
                "relative_degree",
                relative_degree,
                f"must be >= integrators = {k} (the model is G(s) / s^k with a proper G)",
            )
    return k, rel, raised


def _weights(weight: ArrayLike | None, npts: int) -> NDArray[np.float64]:
    if weight is None:
        return np.ones(npts)
    wt = finite_array("weight", weight, 1)
    if wt.size != npts or np.any(wt < 0) or not np.any(wt > 0):
        raise invalid("weight", wt.tolist(), f"must be {npts} non-negative numbers, not all zero")
    return wt


def _order(order: Any, npts: int) -> int:
    """``order`` as an integer ``1 .. min(MAX_PLANT_ORDER, npts - 1)``; the error names both limits."""
    top = min(MAX_PLANT_ORDER, npts - 1)
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or not 1 <= order <= top:
        raise invalid(
            "order",
            order,
            f"must be an integer in [1, {top}] or 'auto': at most {MAX_PLANT_ORDER}, the largest plant a Loop "
            f"simulates (resetband.plant.MAX_PLANT_ORDER), and below the number of points ({npts})",
        )
    return int(order)


@single_threaded
def fit(
    frd: Any,
    order: int | str,
    relative_degree: int | None = None,
    weight: ArrayLike | None = None,
    stable: bool = True,
    *,
    integrators: int | None = None,
    max_iter: int = 50,
    delay: float | str | None = None,
    max_order: int = MAX_PLANT_ORDER,
) -> FitResult:
    """A strictly proper continuous model of ``order`` states fitted to frequency-response data by relaxed
    vector fitting (Gustavsen and Semlyen 1999; Gustavsen 2006), with rigid-body poles at s = 0 and an optional
    pure delay: the model of the data is ``P(s) = R(s) e^{-s tau}`` with ``R`` rational (``.system``).

    Parameters
    ----------
    frd
        The data: :func:`resetband.frd` / :class:`~resetband.FrequencyResponse` or python-control
        ``FrequencyResponseData``.
    order
        Number of states (poles) of ``R``, integrators included: ``1 <= order <= 16``
        (:data:`~resetband.plant.MAX_PLANT_ORDER`, the largest plant a :class:`~resetband.Loop` simulates) and
        below the number of points; or ``"auto"``: the lowest order (up to ``max_order``) whose RMS log error is
        within the noise estimated from the data's scatter (see :attr:`FitResult.order_errors`).
    relative_degree
        Denominator minus numerator degree of ``R``, ``max(1, integrators) .. order``; None: the rounded
        high-frequency slope of ``|P|`` (in decades per decade, over the top 10 % of the points), raised to the
        integrator count if below it (with a :class:`~resetband.FitWarning`). Give it when the data ends near a
        resonance.
    weight
        Non-negative weight per data point on the squared relative error ``|P_fit/P - 1|^2`` (default 1).
    stable
        Reflect unstable poles into the left half plane at every relocation (the fitted poles have ``Re < 0``
        apart from the integrators).
    integrators
        Poles at s = 0 (rigid-body modes; 2 for a free mass), ``0 .. order``; None: the rounded low-frequency
        slope of ``|P|`` (over the lowest 10 % of the points).
    max_iter
        Pole-relocation iterations at most.
    delay
        The pure delay ``tau`` (s) in the data: a number, ``"estimate"`` (:func:`resetband.estimate_delay` with
        this order), or None: the data's stated :attr:`~resetband.FrequencyResponse.delay` (0 if none). ``R`` is
        fitted to ``P e^{j omega tau}``.
    max_order
        The highest order ``order="auto"`` tries.

    Returns
    -------
    FitResult
        ``.system`` (``R``), ``.delay``, ``.poles``, ``.zeros``, the error per frequency of ``R e^{-j omega tau}``
        against the data and its max / RMS in dB and deg, ``.response(omega)``, ``.plot()``. Warns
        :class:`~resetband.FitWarning` when the relocation did not converge, when the relative degree was raised
        to the integrator count, when poles inside the data are more lightly damped than the data resolve, when
        the error is well above the data's noise (``ABOVE_NOISE_FACTOR`` times the scatter), and when a
        right-half-plane zero pair near the top of the data suggests an absorbed delay. Raises
        :class:`~resetband.InvalidParameterError` naming ``order`` when that order's model is zero at a data point
        (``order="auto"`` skips such an order).
    """
    data = as_frd(frd, "frd")
    npts = data.omega.size
    wt = _weights(weight, npts)
    iters = _count("max_iter", max_iter, 1, 10_000)
    if isinstance(order, str):
        if order != "auto":
            raise invalid("order", order, "must be an integer number of states or 'auto'")
        top = _order(max_order, npts)
        return _auto(data, top, relative_degree, wt, stable, integrators, iters, delay)
    n = _order(order, npts)
    result = _fit_order(data, n, relative_degree, wt, stable, integrators, iters, delay)
    if result is None:
        raise invalid(
            "order",
            order,
            "gives a model that is zero at a data point (no model of this order and integrator count has the "
            "data's phase there): raise the order or give integrators=",
        )
    return result


def _fit_order(
    data: FrequencyResponse,
    n: int,
    relative_degree: int | None,
    wt: NDArray[np.float64],
    stable: Any,
    integrators: int | None,
    iters: int,
    delay: Any,
) -> FitResult | None:
    """The fit of order ``n`` (validated), or None when its model is zero at a data point (error ``-inf`` dB)."""
    k, rel, raised = _structure(data, n, relative_degree, integrators)
    tau, how = _fit_delay(data, delay, n, rel, k, wt)
    h = data.response * np.exp(1j * data.omega * tau) if tau else data.response
    core = _Core(data.omega, h, n, k, rel, wt, bool(stable), iters)
    if core.zero:
        return None
    result = FitResult(
        system=core.model,
        poles=core.poles,
        zeros=_zeros(core.model, n - rel),
        data=data,
        error_db=20 * np.log10(np.abs(core.ratio)),
        error_deg=np.degrees(np.angle(core.ratio)),
        integrators=k,
        relative_degree=rel,
        iterations=core.iterations,
        converged=core.converged,
        delay=tau,
        delay_source=how,
    )
    _warn(result, core, raised, iters, wt)
    return result


def _fit_delay(
    data: FrequencyResponse, delay: Any, n: int, rel: int, k: int, wt: NDArray[np.float64]
) -> tuple[float, str]:
    """``(tau, source)`` of :func:`fit`'s ``delay`` argument."""
    if delay is None:
        return (0.0, "none") if data.delay is None else (data.delay, "stated")
    if isinstance(delay, str):
        if delay != "estimate":
            raise invalid("delay", delay, "must be a delay in s (>= 0), 'estimate' or None")
        from .delay import estimate_delay

        est = estimate_delay(data, order=n, integrators=k, relative_degree=rel, weight=wt)
        return est.delay, "estimated"
    tau = finite("delay", delay)
    if tau < 0:
        raise invalid("delay", delay, "the pure delay must be >= 0 s")
    return tau, "given"


def _light_poles(result: FitResult) -> list[tuple[float, float]]:
    """``(omega_n, zeta)`` of the fitted poles inside the data that the data cannot support: a half-power width
    ``2 zeta omega_n`` below the point spacing there, with a zero closer than that spacing (a pole-zero dipole
    between two points, which the data neither show nor exclude: the spurious poles of an over-sized order)."""
    w = result.data.omega
    out = []
    for p in result.poles:
        wn = abs(p)
        if p.imag <= 0 or not w[0] < wn < w[-1]:
            continue
        i = int(np.clip(np.searchsorted(w, wn), 1, w.size - 1))
        step = w[i] - w[i - 1]
        near = np.min(np.abs(result.zeros - p), initial=math.inf)
        if 2 * abs(p.real) < step and near < step:
            out.append((float(wn), float(-p.real / wn)))
    return out


def _delay_zeros(result: FitResult) -> NDArray[np.complex128]:
    """Right-half-plane complex zero pairs (upper halves) at ``|z| >= DELAY_ZERO_FRACTION * omega_max``: a
    rational fit's stand-in for ``e^{-s tau}`` (the Pade approximant's zeros are at ``|z| ~ 3.5 / tau``)."""
    z = result.zeros
    top = result.data.omega[-1]
    return z[(z.real > 0) & (z.imag > 1e-9 * np.abs(z)) & (np.abs(z) >= DELAY_ZERO_FRACTION * top)]


def _warn(result: FitResult, core: _Core, raised: int | None, iters: int, wt: NDArray[np.float64]) -> None:
    """The :class:`~resetband.FitWarning` of a fit that may be wrong (see :func:`fit`)."""
    from .units import format_frequency as f

    problems = []
    if not result.converged:
        problems.append(
            f"the pole relocation did not converge in {iters} iterations (last relative pole move {core.move:.2g} > "
            f"{POLE_RTOL:g}): raise max_iter or change the order"
        )
    if raised is not None:
        problems.append(
            f"the data's high-frequency slope gives relative degree {raised}, below the {result.integrators} "
            f"integrator(s): it was raised to {result.relative_degree}, so the model cannot follow the data's top "
            f"(error up to {result.max_error_db:.3g} dB); give integrators= and relative_degree= or fit a range "
            "where the slope is reached"
        )
    light = _light_poles(result)
    if light:
        shown = ", ".join(f"{f(wn)} damping {zeta:.2g}" for wn, zeta in light)
        problems.append(
            f"pole(s) inside the data more lightly damped than the data resolve ({shown}: half-power width below "
            "the point spacing): likely spurious; lower the order or measure more densely there"
        )
    noise = _noise_level(result.data)
    e = np.log(core.ratio)
    rms = float(np.sqrt(np.sum(wt * np.abs(e) ** 2) / np.sum(wt)))
    if rms > ABOVE_NOISE_FACTOR * noise and rms > _LOG_ERROR_FLOOR:
        hint = "" if result.delay_source != "none" else "; the data may contain a delay: try delay='estimate'"
        problems.append(
            f"its error (rms {rms:.3g}, max {result.max_error_db:.3g} dB / {result.max_error_deg:.3g} deg) is well "
            f"above the data's noise ({noise:.3g} rms, from their scatter): raise the order{hint}"
        )
    rhp = _delay_zeros(result)
    if rhp.size:
        shown = ", ".join(f"{z:.4g}" for z in rhp)
        hint = (
            "the delay estimate may be off"
            if result.delay_source == "estimated"
            else "the data may contain a delay: try delay='estimate'"
        )
        problems.append(f"a right-half-plane zero pair near the top of the data (s = {shown} rad/s): {hint}")
    for text in problems:
        warnings.warn(f"fit of order {result.system.order}: {text}", FitWarning, stacklevel=3)


def _noise_level(data: FrequencyResponse) -> float:
    """RMS relative noise ``|ln(P_meas / P)|`` estimated from the data's scatter: the robust (MAD) spread of the
    second difference of ``ln P`` over neighbouring points, ``Var(e[k+1] - 2 e[k] + e[k-1]) = 6 Var(e)`` for
    independent errors, per real component (log magnitude, phase).

    Parameters
    ----------
    data
        The measured data (at least 3 points).

    Returns
    -------
    float
        The RMS of the complex relative error (e.g. 0.02 for 2 % noise).
    """
    log = np.log(np.abs(data.response)) + 1j * np.unwrap(np.angle(data.response))
    d2 = log[2:] - 2 * log[1:-1] + log[:-2]
    parts = np.concatenate([d2.real, d2.imag])
    mad = float(np.median(np.abs(parts - np.median(parts))))
    return math.sqrt(2.0) * 1.4826 * mad / math.sqrt(6.0)


def _auto(
    data: FrequencyResponse,
    top: int,
    relative_degree: int | None,
    wt: NDArray[np.float64],
    stable: bool,
    integrators: int | None,
    iters: int,
    delay: Any,
) -> FitResult:
    """``order="auto"``: the lowest order whose RMS log error is within ``AUTO_NOISE_FACTOR`` times the noise."""
    noise = _noise_level(data)
    k0 = _structure(data, top, None, integrators)[0]
    errors: dict[int, float] = {}
    best: FitResult | None = None
    for n in range(max(1, k0), top + 1):
        if relative_degree is not None and relative_degree > n:
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FitWarning)
            r = _fit_order(data, n, relative_degree, wt, stable, integrators, iters, delay)
        if r is None:  # a zero model: no error to compare
            errors[n] = math.inf
            continue
        errors[n] = r.rms_log_error
        if best is None or r.rms_log_error < best.rms_log_error:
            best = r
        if r.rms_log_error <= AUTO_NOISE_FACTOR * noise:
            best = r
            break
    if best is None and errors:
        raise invalid("max_order", top, "gives a model that is zero at a data point at every order up to it: raise it "
                      "or give integrators=")  # fmt: skip
    if best is None:
        raise invalid("max_order", top, f"leaves no order to try (relative_degree = {relative_degree})")
    shown = ", ".join(f"{n}: {e:.3g}" for n, e in errors.items())
    if best.rms_log_error > AUTO_NOISE_FACTOR * noise:
        warnings.warn(
            f"fit(order='auto'): no order up to {top} fits within the noise ({noise:.3g} rms, estimated from the "
            f"data's scatter); returning order {best.system.order}, the smallest error (rms log error per order: "
            f"{shown})",
            FitWarning,
            stacklevel=3,
        )
    chosen = fit(
        data, best.system.order, relative_degree, wt, stable, integrators=integrators, max_iter=iters,
        delay=best.delay if best.delay_source == "estimated" else delay,
    )  # fmt: skip
    return dataclasses.replace(
        chosen, order_errors=errors, noise=noise,
        delay_source=best.delay_source,
    )  # fmt: skip
