"""Reset elements and linear blocks in continuous time, with the paper's parameter names (rad/s).

Each constructor returns a :class:`~resetband.systems.ResetSystem` (base linear system + ``A_rho``) of eq. (1);
linear blocks have ``A_rho = I``. Chains are built with :func:`~resetband.systems.series`.

Frequencies lie in [1e-12, 1e12] rad/s, damping ratios in [1e-6, 1e6] and gains within 1e100 in magnitude: the
ranges in which every product of the formulas below (``wr^2``, ``wf^2 / wr^2``, ``K wi``) stays finite.
"""

from __future__ import annotations

import numpy as np

from ._validate import in_range, invalid, positive_in
from .systems import ResetSystem, series

__all__ = ["cglp", "cglp2", "cglp_pid", "clegg", "fore", "lead", "lead2", "pi", "pi_ci", "sore"]

#: Allowed frequencies (rad/s), damping ratios and gain magnitudes of the elements.
FREQUENCY_RANGE = (1e-12, 1e12)
DAMPING_RANGE = (1e-6, 1e6)
MAX_GAIN = 1e100


def _gamma(gamma: float) -> float:
    return in_range("gamma", gamma, -1.0, 1.0)


def _frequency(name: str, value: float) -> float:
    return positive_in(name, value, *FREQUENCY_RANGE, "rad/s")


def _damping(name: str, value: float) -> float:
    return positive_in(name, value, *DAMPING_RANGE)


def _gain(name: str, value: float) -> float:
    k = in_range(name, value, -MAX_GAIN, MAX_GAIN)
    if k == 0:
        raise invalid(name, value, "the gain must be non-zero")
    return k


def clegg(gamma: float = 0.0) -> ResetSystem:
    """Clegg integrator (CI): ``A = 0, B = 1, C = 1, D = 0``, ``A_rho = gamma`` (generalized CI for gamma != 0).

    Parameters
    ----------
    gamma
        Reset value of the resetting state(s), in [-1, 1]: 0 full reset, 1 no reset.

    Returns
    -------
    ResetSystem
        One state, ``A_rho = [gamma]``.

    Examples
    --------
    >>> import resetband as rb
    >>> import numpy as np
    >>> round(float(np.degrees(np.angle(rb.sidf(rb.clegg(), [1.0])[0]))), 1)  # phase lag 38.1 deg, not 90
    -38.1
    """
    return ResetSystem([[0.0]], [1.0], [1.0], 0.0, [_gamma(gamma)])


def fore(wr: float, gamma: float = 0.0) -> ResetSystem:
    """First-order reset element ``wr / (s + wr)`` (FORE; GFORE for gamma != 0):
    ``A = -wr, B = wr, C = 1, D = 0``, ``A_rho = gamma``.

    Parameters
    ----------
    wr
        Corner frequency (rad/s, > 0).
    gamma
        Reset value of the resetting state(s), in [-1, 1]: 0 full reset, 1 no reset.

    Returns
    -------
    ResetSystem
        One state.
    """
    w = _frequency("wr", wr)
    return ResetSystem([[-w]], [w], [1.0], 0.0, [_gamma(gamma)])


def sore(wr: float, beta: float, gamma: float = 0.0) -> ResetSystem:
    """Second-order reset element ``wr^2 / (s^2 + 2 beta wr s + wr^2)`` (SORE; GSORE for gamma != 0):
    ``A = [[0, 1], [-wr^2, -2 beta wr]], B = [0, wr^2], C = [1, 0]``, ``A_rho = gamma I``.

    Parameters
    ----------
    wr
        Corner frequency (rad/s, > 0).
    beta
        Damping coefficient ``beta_r`` (> 0).
    gamma
        Reset value of the resetting state(s), in [-1, 1]: 0 full reset, 1 no reset.

    Returns
    -------
    ResetSystem
        Two states, both resetting.
    """
    w, b = _frequency("wr", wr), _damping("beta", beta)
    g = _gamma(gamma)
    return ResetSystem([[0.0, 1.0], [-(w**2), -2 * b * w]], [0.0, w**2], [1.0, 0.0], 0.0, [g, g])


def lead(wd: float, wt: float) -> ResetSystem:
    """Linear first-order lead ``(s/wd + 1) / (s/wt + 1)`` (a lag if wt < wd).

    Parameters
    ----------
    wd
        Zero (rad/s, > 0).
    wt
        Pole, the taming frequency (rad/s, > 0).

    Returns
    -------
    ResetSystem
        One state, ``A_rho = [1]`` (linear).
    """
    d, t = _frequency("wd", wd), _frequency("wt", wt)
    return ResetSystem([[-t]], [1.0], [t - t * t / d], t / d, [1.0])


def lead2(wr: float, wf: float, beta: float = 1.0) -> ResetSystem:
    """Linear second-order lead ``(s^2/wr^2 + 2 beta s/wr + 1) / (s/wf + 1)^2`` (the lead of a second-order CgLp).

    Parameters
    ----------
    wr
        Natural frequency of the zeros (rad/s, > 0).
    wf
        Double pole (rad/s, > 0).
    beta
        Damping of the zeros (> 0).

    Returns
    -------
    ResetSystem
        Two states, linear.
    """
    r, f, b = _frequency("wr", wr), _frequency("wf", wf), _damping("beta", beta)
    # numerator (f^2/r^2) s^2 + (2 b f^2 / r) s + f^2 over s^2 + 2 f s + f^2, controllable canonical form
    n2, n1, n0 = f * f / (r * r), 2 * b * f * f / r, f * f
    a = np.array([[-2 * f, -f * f], [1.0, 0.0]])
    c = np.array([n1 - n2 * 2 * f, n0 - n2 * f * f])
    return ResetSystem(a, [1.0, 0.0], c, n2, [1.0, 1.0])


def pi(K: float, wi: float) -> ResetSystem:
    """Linear PI ``K (1 + wi / s)``.

    Parameters
    ----------
    K
        Gain (non-zero).
    wi
        Integrator corner frequency (rad/s, > 0).

    Returns
    -------
    ResetSystem
        One state, linear.
    """
    k, w = _gain("K", K), _frequency("wi", wi)
    return ResetSystem([[0.0]], [1.0], [k * w], k, [1.0])


def pi_ci(K: float, wi: float, p_reset: float) -> ResetSystem:
    """PI+CI: ``K (e + wi ((1 - p_reset) int e + p_reset CI(e)))``: the integral action split into a linear
    integrator and a Clegg integrator by the reset fraction ``p_reset`` in [0, 1] (Baños and Vidal).

    Parameters
    ----------
    K
        Gain (non-zero).
    wi
        Integrator corner frequency (rad/s, > 0).
    p_reset
        Fraction of the integral action that resets, in [0, 1].

    Returns
    -------
    ResetSystem
        Two integrator states, the second fully resetting.
    """
    k, w, p = _gain("K", K), _frequency("wi", wi), in_range("p_reset", p_reset, 0.0, 1.0)
    return ResetSystem(np.zeros((2, 2)), [1.0, 1.0], [k * w * (1 - p), k * w * p], k, [1.0, 0.0])


def cglp(wra: float, wr: float, wf: float, gamma: float) -> ResetSystem:
    """First-order CgLp: GFORE(wra, gamma) followed by the lead ``(s/wr + 1)/(s/wf + 1)``, in the paper's
    matrices ``A = [[-wra, 0], [wf, -wf]], B = [wra, 0], C = [wf/wr, 1 - wf/wr], D = 0``, ``A_rho = diag(gamma, 1)``.

    Parameters
    ----------
    wra
        Corner frequency of the GFORE (rad/s, > 0), close to ``wr``.
    wr
        Zero of the lead, the start of the phase lead (rad/s, > 0).
    wf
        Pole of the lead, the taming frequency (rad/s, > 0).
    gamma
        Reset value of the resetting state(s), in [-1, 1]: 0 full reset, 1 no reset.

    Returns
    -------
    ResetSystem
        Two states, the first resetting.
    """
    a, r, f = _frequency("wra", wra), _frequency("wr", wr), _frequency("wf", wf)
    return ResetSystem([[-a, 0.0], [f, -f]], [a, 0.0], [f / r, 1 - f / r], 0.0, [_gamma(gamma), 1.0])


def cglp2(wra: float, beta: float, wr: float, wf: float, gamma: float, beta_r: float | None = None) -> ResetSystem:
    """Second-order CgLp: GSORE(wra, beta, gamma) followed by the second-order lead
    ``(s^2/wr^2 + 2 beta_r s/wr + 1) / (s/wf + 1)^2`` (``beta_r`` defaults to ``beta``).

    Parameters
    ----------
    wra
        Corner frequency of the GSORE (rad/s, > 0).
    beta
        Damping of the GSORE (> 0).
    wr
        Natural frequency of the lead's zeros (rad/s, > 0).
    wf
        Double pole of the lead (rad/s, > 0).
    gamma
        Reset value of the resetting state(s), in [-1, 1]: 0 full reset, 1 no reset.
    beta_r
        Damping of the lead's zeros (default ``beta``).

    Returns
    -------
    ResetSystem
        Four states, the first two resetting.
    """
    return series(sore(wra, beta, gamma), lead2(wr, wf, beta if beta_r is None else beta_r))


def cglp_pid(K: float, wi: float, wd: float, wt: float, wra: float, wr: float, wf: float, gamma: float) -> ResetSystem:
    """CgLp-PID of eq. (CgLp-PID): the chain e -> GFORE(wra, gamma) -> (s/wr + 1)/(s/wf + 1)
    -> (s/wd + 1)/(s/wt + 1) -> K (1 + wi/s). The reset element sits first, on the error.

    Parameters
    ----------
    K
        Gain of the PI (non-zero).
    wi
        Integrator corner frequency (rad/s).
    wd, wt
        Zero and pole of the derivative lead (rad/s; ``wd = omega_c / a``, ``wt = omega_c a``).
    wra
        Corner frequency of the GFORE (rad/s).
    wr, wf
        Zero and pole of the CgLp's lead (rad/s).
    gamma
        Reset value of the resetting state(s), in [-1, 1]: 0 full reset, 1 no reset.

    Returns
    -------
    ResetSystem
        Four states, the first (the GFORE's) resetting.

    Examples
    --------
    The paper's mass example (Table "Settingsmass"):

    >>> import resetband as rb
    >>> C = rb.cglp_pid(K=6.0954e5, wi=94.0, wd=530.0, wt=1680.0, wra=160.0, wr=172.0, wf=9420.0, gamma=0.5)
    >>> C.order, C.A_rho.tolist()
    (4, [0.5, 1.0, 1.0, 1.0])
    """
    return series(fore(wra, gamma), lead(wr, wf), lead(wd, wt), pi(K, wi))
