"""Frequency-domain analysis of reset loops: describing functions and loop sensitivities (the closed loop's
error harmonics predicted from them: :mod:`resetband.pseudo`).

Closed-form matrix expressions evaluated on a frequency grid (vectorized over omega in rad/s), and
:func:`numeric_hosidf`, the same quantities measured on the Rust core's simulation, the independent check of
every formula here.

Conventions: for the input ``e(t) = E sin(omega t)`` the steady-state output of a reset system is
``u(t) = E sum_n |G_n| sin(n omega t + arg G_n)`` (odd ``n`` only, by half-wave symmetry); ``G_1`` is the SIDF of
eq. (G), ``G_n`` the higher-order SIDFs. With a reset band ``delta`` (reset on *entering* ``|e| <= delta``) the
resets happen ``psi = asin(delta / E)`` before each zero crossing of ``e``. Results keep the shape of ``omega``
(a scalar gives a length-1 array, as for :func:`loop_bls`).

A ``plant`` is a model or measured frequency-response data (:func:`resetband.frd`, python-control
``FrequencyResponseData``), evaluated by :meth:`resetband.plant.Plant.response`; data is never extrapolated.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._lazy import scipy
from ._memo import Memo, value_key
from ._validate import finite, finite_array, invalid, positive
from .plant import as_plant
from .reset import NoReset, ResetBand, Shaped, ZeroCrossing
from .systems import ResetSystem, as_reset_system, ss

__all__ = [
    "calibrate_gain",
    "complementary_sensitivity_bls",
    "complementary_sensitivity_df",
    "crossover",
    "hosidf",
    "loop_bls",
    "loop_df",
    "numeric_hosidf",
    "phase_margin",
    "process_sensitivity_bls",
    "sensitivity_bls",
    "sensitivity_df",
    "sidf",
]

Method = Literal["df", "bls"]


def _omega(omega: ArrayLike) -> NDArray[np.float64]:
    w = finite_array("omega", omega)
    if np.any(w <= 0):
        raise invalid("omega", w.tolist(), "frequencies must be > 0 rad/s")
    return w


def loop_bls(plant: Any, controller: Any, omega: ArrayLike) -> NDArray[np.complex128]:
    """Open loop of the base linear system, ``L_BLS(j omega) = P(j omega) C_BLS(j omega)``.

    Parameters
    ----------
    plant
        Continuous plant (``StateSpace``, ``tf``/``ss`` model or python-control system).
    controller
        Reset controller (its base linear system is used) or linear model.
    omega
        Frequencies (rad/s, > 0), any shape.

    Returns
    -------
    numpy.ndarray
        Complex, the shape of ``omega`` (a scalar gives a length-1 array).
    """
    w = _omega(omega)
    p = as_plant(plant).response(w)
    c = as_reset_system(controller).base.frequency_response(w)
    return p * c


def sensitivity_bls(plant: Any, controller: Any, omega: ArrayLike) -> NDArray[np.complex128]:
    """``S_BLS = 1 / (1 + P C_BLS)``: the sensitivity with the reset action disabled (the paper's ``|S|_BLS``).

    Parameters
    ----------
    plant
        Continuous plant (``StateSpace``, ``tf``/``ss`` model or python-control system).
    controller
        Reset controller (its base linear system is used) or linear model.
    omega
        Frequencies (rad/s, > 0), any shape.

    Returns
    -------
    numpy.ndarray
        Complex, the shape of ``omega`` (a scalar gives a length-1 array).
    """
    return 1.0 / (1.0 + loop_bls(plant, controller, omega))


def process_sensitivity_bls(plant: Any, controller: Any, omega: ArrayLike) -> NDArray[np.complex128]:
    """``PS_BLS = P / (1 + P C_BLS)``: error (m) per unit input disturbance (N), the tuning rules' ``e/d``.

    Parameters
    ----------
    plant
        Continuous plant (``StateSpace``, ``tf``/``ss`` model or python-control system).
    controller
        Reset controller (its base linear system is used) or linear model.
    omega
        Frequencies (rad/s, > 0), any shape.

    Returns
    -------
    numpy.ndarray
        Complex, the shape of ``omega`` (a scalar gives a length-1 array).
    """
    w = _omega(omega)
    p = as_plant(plant)
    return p.response(w) * sensitivity_bls(p, controller, w)


def complementary_sensitivity_bls(plant: Any, controller: Any, omega: ArrayLike) -> NDArray[np.complex128]:
    """``T_BLS = P C_BLS / (1 + P C_BLS)``: the complementary sensitivity of the base linear loop.

    Parameters
    ----------
    plant
        Continuous plant (``StateSpace``, ``tf``/``ss`` model or python-control system).
    controller
        Reset controller (its base linear system is used) or linear model.
    omega
        Frequencies (rad/s, > 0), any shape.

    Returns
    -------
    numpy.ndarray
        Complex, the shape of ``omega`` (a scalar gives a length-1 array).
    """
    loop = loop_bls(plant, controller, omega)
    return loop / (1.0 + loop)


# --- describing functions --------------------------------------------------------------------------------------


#: Why a reset band's describing function needs ``amplitude`` (the message when it is missing).
_SIDF_AMPLITUDE = "a reset band SIDF depends on the input amplitude E: give amplitude > 0"


def band_pair(delta: Any, amplitude: Any) -> None:
    """The rule of every reset-band prediction: an ``amplitude`` (> 0) goes with a band ``delta``; given alone it
    would be ignored, so it is refused."""
    if amplitude is not None:
        positive("amplitude", amplitude)
        if delta is None:
            raise invalid("delta", delta, "give the reset band delta with the error amplitude (or neither)")


def _band_inputs(delta: Any, amplitude: Any, needs: str) -> tuple[float, float]:
    """``delta`` (finite, >= 0) and ``amplitude`` (> 0), validated; ``needs`` says why the amplitude is required."""
    d = finite("delta", delta)
    if d < 0:
        raise invalid("delta", delta, "the reset band half-width must be >= 0")
    if amplitude is None:
        raise invalid("amplitude", amplitude, needs)
    return d, positive("amplitude", amplitude)


def _band_angle(delta: float | None, amplitude: float | None) -> float | None:
    """``psi = asin(delta / E)``: how far (rad) the resets lead the zero crossings; None when nothing resets."""
    if delta is None:
        return 0.0
    d, e = _band_inputs(delta, amplitude, _SIDF_AMPLITUDE)
    if d >= e:
        return None
    return math.asin(d / e)


def _reset_angle(
    w: NDArray[np.float64], delta: float | None, amplitude: float | None, shaping: Any
) -> NDArray[np.float64] | float | None:
    """How far (rad) the resets lead the zero crossings of ``e = E sin(omega t)``: ``asin(delta / E)``, and with a
    shaping filter ``C_s`` (the law decides on ``e_s = C_s e = |C_s| E sin(omega t + phi_s)``)
    ``phi_s + asin(delta / (|C_s| E))`` with ``phi_s = angle C_s(j omega)`` per frequency (NaN where nothing
    resets: ``delta >= |C_s| E``)."""
    if shaping is None:
        return _band_angle(delta, amplitude)
    from .reset import _stable_filter

    cs = _stable_filter(shaping).frequency_response(w)
    gain, phi = np.abs(cs), np.angle(cs)
    if delta is None:
        return phi
    d, e = _band_inputs(delta, amplitude, _SIDF_AMPLITUDE)
    ratio = d / (gain * e)
    with np.errstate(invalid="ignore"):
        return np.where(ratio < 1, phi + np.arcsin(np.minimum(ratio, 1.0)), np.nan)


def _harmonic_order(n: Any) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise invalid("n", n, "the harmonic order must be an integer >= 1")
    return int(n)


def _expm_scaled(a: NDArray[np.float64], s: NDArray[np.float64]) -> NDArray[np.float64]:
    """``e^(s_k A)`` for each ``s_k``: by the eigendecomposition of ``A`` when it is well conditioned (one
    decomposition per distinct ``A``, :func:`_eigen`), else by ``scipy.linalg.expm`` (defective ``A``, e.g.
    repeated poles)."""
    eigen = _EIGEN.get(value_key(a), lambda: _eigen(a))
    if eigen is None:
        return np.asarray(scipy.linalg.expm(s[:, None, None] * a[None, :, :]))
    lam, vec, inv = eigen
    return ((vec[None, :, :] * np.exp(s[:, None] * lam[None, :])[:, None, :]) @ inv).real


def _eigen(a: NDArray[np.float64]) -> tuple[NDArray[np.complex128], ...] | None:
    """``(lambda, V, V^-1)`` with ``A = V diag(lambda) V^-1``, or None when ``V`` is ill conditioned (cond >= 1e6).
    ``A`` is balanced first (``A = T A_b T^-1``, ``T`` diagonal): a chain with large gains between its blocks
    (a CgLp-PID followed by filters) has badly scaled eigenvectors otherwise."""
    bal, t = scipy.linalg.matrix_balance(a, permute=False)
    lam, vec = np.linalg.eig(bal)
    if not np.linalg.cond(vec) < 1e6:
        return None
    return lam, np.diag(t)[:, None] * vec, np.linalg.inv(vec) / np.diag(t)[None, :]


#: The decompositions of :func:`_eigen` met so far: a margin search evaluates one controller's describing
#: function at one frequency at a time, hundreds of times.
_EIGEN = Memo(size=64)


def _reset_term(rs: ResetSystem, w: NDArray[np.float64], psi: Any) -> NDArray[np.complex128]:
    """``j Theta_rho(omega) (omega cos(psi) I - A sin(psi)) / omega`` for each omega: shape (len(w), n, n).

    ``Theta_rho = (2/pi) (I + e^(pi A/omega)) (I + A_rho e^(pi A/omega))^-1 (I - A_rho) ((A/omega)^2 + I)^-1``
    (eq. (Theta); the matrix fraction has its inverse on the left).
    """
    n = rs.order
    eye = np.eye(n)
    a = rs.A[None, :, :] / w[:, None, None]
    expo = _expm_scaled(rs.A, np.pi / w)
    rho = np.diag(rs.A_rho)
    try:
        frac = np.linalg.solve(eye + rho @ expo, np.broadcast_to(np.diag(1.0 - rs.A_rho), expo.shape))
        theta = (2 / np.pi) * (eye + expo) @ frac @ np.linalg.inv(a @ a + eye)
    except np.linalg.LinAlgError as exc:
        raise invalid(
            "omega",
            w.tolist(),
            "I + A_rho e^(pi A/omega) or (A/omega)^2 + I is singular at one of these frequencies: the reset system "
            "has no unique periodic steady state there",
        ) from exc
    cos, sin = np.cos(psi)[:, None, None], np.sin(psi)[:, None, None]
    return 1j * theta @ (cos * eye - sin * a)


def _describing(rs: ResetSystem, w: NDArray[np.float64], n: int, psi: Any) -> NDArray[np.complex128]:
    """``G_n`` on the flat grid ``w``; ``psi`` the reset lead (rad), a number or one per frequency (None or NaN:
    nothing resets there, the BLS)."""
    if n % 2 == 0:
        return np.zeros(w.shape, complex)
    if rs.order == 0:
        return np.full(w.shape, rs.D if n == 1 else 0.0, dtype=complex)
    eye = np.eye(rs.order)
    lead = np.broadcast_to(np.asarray(np.nan if psi is None else psi, dtype=float), w.shape)
    resets = ~np.isnan(lead)
    middle = np.zeros((w.size, *eye.shape), complex)
    if n == 1:
        middle[:] = eye
    if resets.any() and not np.all(rs.A_rho == 1.0):
        p = lead[resets]
        middle[resets] += np.exp(1j * n * p)[:, None, None] * _reset_term(rs, w[resets], p)
    res = 1j * n * w[:, None, None] * eye - rs.A
    x = np.linalg.solve(res, middle @ rs.B.astype(complex)[None, :, None])
    g = x[:, :, 0] @ rs.C
    return g + rs.D if n == 1 else g


def sidf(
    system: Any, omega: ArrayLike, delta: float | None = None, amplitude: float | None = None, shaping: Any = None
) -> NDArray[np.complex128]:
    """Sinusoidal-input describing function of a reset system, zero-crossing or reset-band law.

    Zero crossing (``delta`` None), eq. (G) with eq. (Theta) (Guo, Wang, Xie 2009)::

        G(j omega) = C (j omega I - A)^-1 (I + j Theta_rho(omega)) B + D
        Theta_rho  = (2/pi) (I + e^(pi A/omega)) (I + A_rho e^(pi A/omega))^-1 (I - A_rho) ((A/omega)^2 + I)^-1

    Reset band ``delta`` for the input amplitude ``amplitude = E`` (reset on entering ``|e| <= delta``, so
    ``psi = asin(delta/E)`` before each zero crossing)::

        G(j omega) = C (j omega I - A)^-1 [I + j e^(j psi) Theta_rho (omega cos(psi) I - A sin(psi)) / omega] B + D

    This is the steady state derived over a half period with resets at ``omega t = k pi - psi``; it is confirmed
    by :func:`numeric_hosidf` to 1e-9. The paper's eq. (GeneralizedDF) (``e^(j phi) j Theta_s``,
    ``phi = pi - asin(delta/E)``) equals this formula with ``psi`` replaced by ``-psi``, i.e. resets *after* the
    zero crossing; it is not the describing function of the entering-band law (for a Clegg integrator,
    ``|G_paper - G| / |G|`` is 0.55 at ``delta/E = 0.3`` and 1.71 at 0.7). ``delta = 0`` gives eq. (G);
    ``delta >= E`` never resets and gives the base linear system.

    Parameters
    ----------
    system
        A :class:`~resetband.systems.ResetSystem` (any order, chains from :func:`~resetband.systems.series`,
        ``D`` feedthrough) or a linear model (then the result is its frequency response).
    omega
        Frequencies (rad/s, > 0), any shape.
    delta
        Reset band half-width (same unit as the input), or None for the zero-crossing law.
    amplitude
        Input amplitude ``E`` (required with ``delta``).
    shaping
        The shaped reset's filter ``C_s`` (see :class:`~resetband.reset.Shaped`): the law decides on
        ``e_s = C_s e``, so the resets lead the zero crossings of ``e`` by ``psi = angle C_s(j omega) +
        asin(delta / (|C_s(j omega)| E))`` in the formula above (Zhang and HosseinNia, arXiv 2503.15020; the
        TU Delft reset-control-toolbox's computeResetHOSIDF_SF), checked against :func:`numeric_hosidf`.

    Returns
    -------
    numpy.ndarray
        Complex ``G(j omega)``, the shape of ``omega``.
    """
    w = _omega(omega)
    psi = _reset_angle(w.reshape(-1), delta, amplitude, shaping)
    rs = as_reset_system(system)
    return _describing(rs, w.reshape(-1), 1, psi).reshape(w.shape)


def hosidf(
    system: Any,
    omega: ArrayLike,
    n: int,
    delta: float | None = None,
    amplitude: float | None = None,
    shaping: Any = None,
) -> NDArray[np.complex128]:
    """Higher-order sinusoidal-input describing function ``G_n`` (Saikumar, Heinen, HosseinNia 2021).

    ``n = 1`` is :func:`sidf`; even ``n`` give 0 (half-wave symmetry); odd ``n >= 3``::

        G_n(j omega) = C (j n omega I - A)^-1 j Theta_D(omega) B,
        Theta_D = -(2 omega^2/pi) Delta (Gamma_r - Lambda^-1),  Lambda = omega^2 I + A^2,  Delta = I + e^(pi A/omega),
        Delta_r = I + A_rho e^(pi A/omega),  Gamma_r = Delta_r^-1 A_rho Delta Lambda^-1.

    ``Theta_D`` equals ``Theta_rho`` of eq. (Theta) identically (``Gamma_r - Lambda^-1 = -Delta_r^-1 (I - A_rho)
    Lambda^-1``), which is how it is evaluated. With a reset band (``delta``, ``amplitude``) the same half-period
    derivation as in :func:`sidf` gives ``G_n = C (j n omega I - A)^-1 j e^(j n psi) Theta_rho (omega cos(psi) I -
    A sin(psi))/omega B``. Both are checked against :func:`numeric_hosidf` (phase relative to ``E sin(omega t)``).

    Parameters
    ----------
    system
        A reset system or linear model.
    omega
        Fundamental frequencies (rad/s, > 0), any shape.
    n
        Harmonic order, an integer >= 1.
    delta, amplitude
        Optional reset band half-width and input amplitude, as in :func:`sidf`.
    shaping
        Optional shaping filter of the reset trigger, as in :func:`sidf`.

    Returns
    -------
    numpy.ndarray
        Complex ``G_n(omega)`` (output amplitude at ``n omega`` per unit input amplitude), the shape of ``omega``.
    """
    order = _harmonic_order(n)
    w = _omega(omega)
    psi = _reset_angle(w.reshape(-1), delta, amplitude, shaping)
    rs = as_reset_system(system)
    return _describing(rs, w.reshape(-1), order, psi).reshape(w.shape)


def _law(reset: Any) -> Any:
    law = ZeroCrossing() if reset is None else reset
    inner = law.law if isinstance(law, Shaped) else law
    if not isinstance(inner, ZeroCrossing | ResetBand | NoReset) or (isinstance(inner, ResetBand) and inner.varying):
        raise invalid(
            "reset", reset, "must be ZeroCrossing(), ResetBand(delta), NoReset() or Shaped of the first two"
        )
    return law


def _settle_periods(rs: ResetSystem, w: float, resets: bool, limit: int) -> int:
    """Periods until the transient of the half-period map ``x -> A_rho e^(pi A/omega) x`` has decayed by 1e-15.

    Eigenvalues at +1 (a non-resetting integrator) only leave a constant offset, which no harmonic n >= 1 sees.
    """
    if rs.order == 0:
        return 1
    rho = rs.A_rho if resets else np.ones(rs.order)
    lam = np.linalg.eigvals(np.diag(rho) @ _expm_scaled(rs.A, np.array([np.pi / w]))[0])
    rest = np.abs(lam[np.abs(lam - 1.0) > 1e-9])
    worst = float(np.max(rest)) if rest.size else 0.0
    if worst >= 1.0 - 1e-12:
        raise invalid(
            "system",
            rs,
            f"at omega = {w:g} rad/s the transient does not decay (half-period map eigenvalue modulus "
            f"{worst:.6g}): there is no unique periodic steady state to measure",
        )
    need = 2 if worst < 1e-300 else math.ceil(math.log(1e-15) / (2 * math.log(worst))) + 2
    if need > limit:
        raise invalid(
            "periods",
            None,
            f"the transient at omega = {w:g} rad/s needs about {need} periods to decay (limit "
            f"{limit}); pass periods= explicitly",
        )
    return need


def numeric_hosidf(
    system: Any,
    omega: ArrayLike,
    amplitude: float = 1.0,
    reset: ZeroCrossing | ResetBand | NoReset | None = None,
    harmonics: Sequence[int] = (1, 3, 5),
    samples_per_period: int = 2**12,
    periods: int | None = None,
    extrapolate: bool = True,
) -> NDArray[np.complex128]:
    """Describing functions measured on the simulated reset system (the Rust core), the check of every formula.

    The system is the controller of a :class:`~resetband.loop.Loop` around a zero plant (``y = 0``, so the
    controller input is exactly the reference ``E sin(omega t + phase)``), ideal sensor, at ``fs = N omega /
    (2 pi)`` with ``N`` samples per period. ``phase = pi/N - asin(delta/E)`` puts every reset instant half-way
    between two samples, so the sampled output is the continuous one sampled away from its jumps and the DFT over
    the last whole period converges regularly: ``G_n = 2j U[n] e^(-j n phase) / (N E)``. The remaining errors are
    ``a/N + b/N^2`` (``a = 0`` for the zero-crossing law, ``a != 0`` with a band, where the half-sample-late reset
    misses ``delta Ts/2`` of input); runs at ``N, 2N, 4N`` and Richardson extrapolation
    ``(8 G(4N) - 6 G(2N) + G(N)) / 3`` remove both terms (relative error ~1e-10 at the default ``N = 2**12``).
    The run lasts long enough for the transient to decay by 1e-15 (from the half-period map
    ``A_rho e^(pi A/omega)``; a non-resetting integrator keeps a constant offset, invisible to harmonics n >= 1).

    Parameters
    ----------
    system
        Reset system or linear model.
    omega
        Fundamental frequencies (rad/s, > 0), any shape.
    amplitude
        Input amplitude ``E``.
    reset
        :class:`~resetband.reset.ZeroCrossing` (default), :class:`~resetband.reset.ResetBand`,
        :class:`~resetband.reset.NoReset` (the BLS frequency response, a check of the harness itself), or
        :class:`~resetband.reset.Shaped` of the first two (the filter runs in the core at each run's fs).
    harmonics
        Harmonic orders ``n >= 1`` to return.
    samples_per_period
        ``N``, even, >= 64 (the finest run uses ``4N``; without extrapolation only ``N``).
    periods
        Simulated periods before the measured one (default: from the transient's decay rate).
    extrapolate
        False: the raw DFT at ``N`` samples per period.

    Returns
    -------
    numpy.ndarray
        Complex, shape ``omega.shape + (len(harmonics),)``.
    """
    from . import loop as loop_module
    from .loop import Loop
    from .signals import Sine
    from .units import UnitsWarning

    warping = getattr(loop_module, "TustinWarpingWarning", None)

    w = _omega(omega)
    amp = positive("amplitude", amplitude)
    law = _law(reset)
    orders = [_harmonic_order(h) for h in harmonics]
    if not orders:
        raise invalid("harmonics", harmonics, "give at least one harmonic order")
    n0 = samples_per_period
    if isinstance(n0, bool) or not isinstance(n0, int | np.integer) or n0 < 64 or n0 % 2:
        raise invalid("samples_per_period", samples_per_period, "must be an even integer >= 64")
    if periods is not None and (isinstance(periods, bool) or not isinstance(periods, int | np.integer) or periods < 1):
        raise invalid("periods", periods, "must be an integer >= 1")
    if max(orders) >= n0 // 2:
        raise invalid("harmonics", harmonics, f"orders must be below samples_per_period / 2 = {n0 // 2}")
    rs = as_reset_system(system)
    inner = law.law if isinstance(law, Shaped) else law
    delta = inner.delta if isinstance(inner, ResetBand) else None
    leads = _reset_angle(w.reshape(-1), delta, amp, law.filter if isinstance(law, Shaped) else None)
    leads = np.broadcast_to(np.asarray(np.nan if leads is None else leads, dtype=float), w.reshape(-1).shape)
    if isinstance(inner, NoReset):
        leads = np.full(leads.shape, np.nan)
    zero_plant = ss([[-1.0]], [1.0], [0.0])
    levels = (n0, 2 * n0, 4 * n0) if extrapolate else (n0,)
    flat = w.reshape(-1)
    out = np.empty((flat.size, len(orders)), complex)
    idx = np.array(orders)
    for i, wk in enumerate(flat):
        resets = not np.isnan(leads[i])
        psi = float(leads[i]) if resets else 0.0
        settle = int(periods) if periods is not None else _settle_periods(rs, float(wk), resets, 400)
        if isinstance(law, Shaped):  # the filter's own transient: its slowest pole must have decayed too
            slowest = float(np.min(np.abs(law.filter.poles().real)))
            settle = max(settle, math.ceil(35 * float(wk) / (2 * np.pi * slowest)) + 2)
        est = []
        for n in levels:
            fs = n * float(wk) / (2 * np.pi)
            phase = np.pi / n - psi
            with warnings.catch_warnings():
                # this harness picks its own fs; discretization error is what the extrapolation removes; a band
                # wider than the input is asked for on purpose (it measures the BLS)
                if warping is not None:
                    warnings.simplefilter("ignore", warping)
                warnings.simplefilter("ignore", UnitsWarning)
                loop = Loop(zero_plant, rs, fs, reset=law)
                res = loop.simulate(Sine(amp, float(wk), phase), ((settle + 1) * n + 0.5) / fs, record=True)
            spectrum = np.fft.fft(res.u[settle * n : (settle + 1) * n])
            est.append(2j * spectrum[idx] / n * np.exp(-1j * idx * phase) / amp)
        out[i] = (8 * est[2] - 6 * est[1] + est[0]) / 3 if extrapolate else est[0]
    return out.reshape((*w.shape, len(orders)))


# --- describing-function loop ----------------------------------------------------------------------------------


def loop_df(
    plant: Any, controller: Any, omega: ArrayLike, delta: float | None = None, amplitude: float | None = None
) -> NDArray[np.complex128]:
    """Open loop of the describing function, ``L_DF(j omega) = P(j omega) G(j omega)`` with ``G`` from :func:`sidf`.

    With a reset band, ``amplitude`` is the amplitude of the controller's input (the error), not of the reference.

    Parameters
    ----------
    plant
        Continuous plant (``StateSpace``, ``tf``/``ss`` model or python-control system).
    controller
        Reset controller or linear model.
    omega
        Frequencies (rad/s, > 0), any shape.
    delta, amplitude
        Optional reset band half-width and amplitude of the controller's input (the error), as in :func:`sidf`.

    Returns
    -------
    numpy.ndarray
        Complex, the shape of ``omega`` (a scalar gives a length-1 array).
    """
    w = _omega(omega)
    return as_plant(plant).response(w) * sidf(controller, w, delta, amplitude)


def sensitivity_df(
    plant: Any, controller: Any, omega: ArrayLike, delta: float | None = None, amplitude: float | None = None
) -> NDArray[np.complex128]:
    """``S_DF = 1 / (1 + L_DF)``: the first-harmonic sensitivity of the describing-function loop (``L_DF`` of
    :func:`loop_df`).

    Parameters
    ----------
    plant
        Continuous plant (``StateSpace``, ``tf``/``ss`` model or python-control system).
    controller
        Reset controller or linear model.
    omega
        Frequencies (rad/s, > 0), any shape.
    delta, amplitude
        Optional reset band half-width and amplitude of the controller's input (the error), as in :func:`sidf`.

    Returns
    -------
    numpy.ndarray
        Complex, the shape of ``omega`` (a scalar gives a length-1 array).
    """
    return 1.0 / (1.0 + loop_df(plant, controller, omega, delta, amplitude))


def complementary_sensitivity_df(
    plant: Any, controller: Any, omega: ArrayLike, delta: float | None = None, amplitude: float | None = None
) -> NDArray[np.complex128]:
    """``T_DF = L_DF / (1 + L_DF)``: the first-harmonic complementary sensitivity (``L_DF`` of :func:`loop_df`).

    Parameters
    ----------
    plant
        Continuous plant (``StateSpace``, ``tf``/``ss`` model or python-control system).
    controller
        Reset controller or linear model.
    omega
        Frequencies (rad/s, > 0), any shape.
    delta, amplitude
        Optional reset band half-width and amplitude of the controller's input (the error), as in :func:`sidf`.

    Returns
    -------
    numpy.ndarray
        Complex, the shape of ``omega`` (a scalar gives a length-1 array).
    """
    loop = loop_df(plant, controller, omega, delta, amplitude)
    return loop / (1.0 + loop)


def _loop_fn(plant: Any, controller: Any, method: Method) -> Any:
    if method == "df":
        return lambda w: loop_df(plant, controller, w)
    if method == "bls":
        return lambda w: loop_bls(plant, controller, w)
    raise invalid("method", method, "must be 'df' (describing-function loop) or 'bls' (base linear loop)")


def crossover(
    plant: Any, controller: Any, method: Method = "df", omega_range: tuple[float, float] | None = None
) -> float:
    """Gain crossover frequency (rad/s), the bandwidth: the lowest ``omega`` where ``|L(j omega)| = 1``,
    ``L = L_DF`` (default) or ``L_BLS``; NaN if ``|L|`` never crosses 1.

    Located by :func:`resetband.margins.margins` (dense log grid over ``omega_range``, default
    :func:`~resetband.margins.default_omega_range`, refined by Brent's method on ``log |L|``). Warns
    :class:`~resetband.margins.MultipleCrossoverWarning` when the loop crosses 1 more than once.

    Parameters
    ----------
    plant, controller
        The loop (as in :func:`loop_bls`).
    method
        ``"df"``: the describing-function loop ``L_DF`` (eq. (G)); ``"bls"``: the base linear loop ``L_BLS``.
    omega_range
        ``(low, high)`` search range (rad/s).

    Returns
    -------
    float
        The crossover frequency (rad/s), or NaN.
    """
    from .margins import gain_crossovers, warn_multiple

    g = gain_crossovers(plant, controller, method, omega_range)
    warn_multiple(g)
    return g.crossover


def phase_margin(plant: Any, controller: Any, method: Method = "df", omega_c: float | None = None) -> float:
    """Phase margin (deg): ``180 + arg L(j omega_c)`` wrapped into [-180, 180), of ``L_DF`` (default) or ``L_BLS``.

    Without ``omega_c``, the smallest (closest to instability, ``min |PM|``) over every gain crossover, as
    :attr:`resetband.margins.Margins.phase_margin`; NaN if ``|L|`` never crosses 1.

    Parameters
    ----------
    plant, controller
        The loop (as in :func:`loop_bls`).
    method
        ``"df"``: the describing-function loop ``L_DF`` (eq. (G)); ``"bls"``: the base linear loop ``L_BLS``.
    omega_c
        Frequency (rad/s) at which to evaluate; default: the smallest margin over every gain crossover.

    Returns
    -------
    float
        The phase margin (deg), NaN without a crossover.
    """
    if omega_c is None:
        from .margins import gain_crossovers

        return gain_crossovers(plant, controller, method).phase_margin
    wc = positive("omega_c", omega_c)
    arg = math.degrees(float(np.angle(_loop_fn(plant, controller, method)(np.array([wc]))[0])))
    return float(np.remainder(arg, 360.0)) - 180.0


def calibrate_gain(plant: Any, controller: Any, omega_c: float, method: Method = "df") -> float:
    """The gain ``K'`` that, multiplying the controller's output (``C``, ``D``), puts the crossover at ``omega_c``.

    The SIDF is linear in the output scaling (eq. (G)), so ``K' = 1 / |L_DF(j omega_c)|`` (``method='df'``) or
    ``1 / |L_BLS(j omega_c)|`` (``method='bls'``). ``K' = 1`` means the controller is already designed on that loop.

    Parameters
    ----------
    plant, controller
        The loop (as in :func:`loop_bls`).
    omega_c
        The wanted crossover frequency (rad/s).
    method
        ``"df"`` (``L_DF``) or ``"bls"`` (``L_BLS``).

    Returns
    -------
    float
        The gain ``K'`` (dimensionless).
    """
    wc = positive("omega_c", omega_c)
    return float(1.0 / np.abs(_loop_fn(plant, controller, method)(np.array([wc]))[0]))
