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
    """Clegg integrator (CI): ``A = 0, B = 1, C = 1, D = 0``, ``A_rho = gamma`` (generalized CI for gamma != 0)."""
    return ResetSystem([[0.0]], [1.0], [1.0], 0.0, [_gamma(gamma)])


def fore(wr: float, gamma: float = 0.0) -> ResetSystem:
    """First-order reset element ``wr / (s + wr)`` (FORE; GFORE for gamma != 0):
    ``A = -wr, B = wr, C = 1, D = 0``, ``A_rho = gamma``."""
    w = _frequency("wr", wr)
    return ResetSystem([[-w]], [w], [1.0], 0.0, [_gamma(gamma)])


def sore(wr: float, beta: float, gamma: float = 0.0) -> ResetSystem:
    """Second-order reset element ``wr^2 / (s^2 + 2 beta wr s + wr^2)`` (SORE; GSORE for gamma != 0):
    ``A = [[0, 1], [-wr^2, -2 beta wr]], B = [0, wr^2], C = [1, 0]``, ``A_rho = gamma I``."""
    w, b = _frequency("wr", wr), _damping("beta", beta)
    g = _gamma(gamma)
    return ResetSystem([[0.0, 1.0], [-(w**2), -2 * b * w]], [0.0, w**2], [1.0, 0.0], 0.0, [g, g])


def lead(wd: float, wt: float) -> ResetSystem:
    """Linear first-order lead ``(s/wd + 1) / (s/wt + 1)`` (a lag if wt < wd)."""
    d, t = _frequency("wd", wd), _frequency("wt", wt)
    return ResetSystem([[-t]], [1.0], [t - t * t / d], t / d, [1.0])


def lead2(wr: float, wf: float, beta: float = 1.0) -> ResetSystem:
    """Linear second-order lead ``(s^2/wr^2 + 2 beta s/wr + 1) / (s/wf + 1)^2`` (the lead of a second-order CgLp)."""
    r, f, b = _frequency("wr", wr), _frequency("wf", wf), _damping("beta", beta)
    # numerator (f^2/r^2) s^2 + (2 b f^2 / r) s + f^2 over s^2 + 2 f s + f^2, controllable canonical form
    n2, n1, n0 = f * f / (r * r), 2 * b * f * f / r, f * f
    a = np.array([[-2 * f, -f * f], [1.0, 0.0]])
    c = np.array([n1 - n2 * 2 * f, n0 - n2 * f * f])
    return ResetSystem(a, [1.0, 0.0], c, n2, [1.0, 1.0])


def pi(K: float, wi: float) -> ResetSystem:
    """Linear PI ``K (1 + wi / s)``."""
    k, w = _gain("K", K), _frequency("wi", wi)
    return ResetSystem([[0.0]], [1.0], [k * w], k, [1.0])


def pi_ci(K: float, wi: float, p_reset: float) -> ResetSystem:
    """PI+CI: ``K (e + wi ((1 - p_reset) int e + p_reset CI(e)))``: the integral action split into a linear
    integrator and a Clegg integrator by the reset fraction ``p_reset`` in [0, 1] (Baños and Vidal)."""
    k, w, p = _gain("K", K), _frequency("wi", wi), in_range("p_reset", p_reset, 0.0, 1.0)
    return ResetSystem(np.zeros((2, 2)), [1.0, 1.0], [k * w * (1 - p), k * w * p], k, [1.0, 0.0])


def cglp(wra: float, wr: float, wf: float, gamma: float) -> ResetSystem:
    """First-order CgLp: GFORE(wra, gamma) followed by the lead ``(s/wr + 1)/(s/wf + 1)``, in the paper's
    matrices ``A = [[-wra, 0], [wf, -wf]], B = [wra, 0], C = [wf/wr, 1 - wf/wr], D = 0``, ``A_rho = diag(gamma, 1)``."""
    a, r, f = _frequency("wra", wra), _frequency("wr", wr), _frequency("wf", wf)
    return ResetSystem([[-a, 0.0], [f, -f]], [a, 0.0], [f / r, 1 - f / r], 0.0, [_gamma(gamma), 1.0])


def cglp2(wra: float, beta: float, wr: float, wf: float, gamma: float, beta_r: float | None = None) -> ResetSystem:
    """Second-order CgLp: GSORE(wra, beta, gamma) followed by the second-order lead
    ``(s^2/wr^2 + 2 beta_r s/wr + 1) / (s/wf + 1)^2`` (``beta_r`` defaults to ``beta``)."""
    return series(sore(wra, beta, gamma), lead2(wr, wf, beta if beta_r is None else beta_r))


def cglp_pid(K: float, wi: float, wd: float, wt: float, wra: float, wr: float, wf: float, gamma: float) -> ResetSystem:
    """CgLp-PID of eq. (CgLp-PID): the chain e -> GFORE(wra, gamma) -> (s/wr + 1)/(s/wf + 1)
    -> (s/wd + 1)/(s/wt + 1) -> K (1 + wi/s). The reset element sits first, on the error."""
    return series(fore(wra, gamma), lead(wr, wf), lead(wd, wt), pi(K, wi))
