"""Stability of reset control loops: the H_beta condition (Beker, Hollot, Chait) as an LMI feasibility problem.

The closed loop of a strictly proper plant ``(A_p, B_p, C_p)`` and a reset controller ``(A_c, B_c, C_c, D_c,
A_rho)``, with the controller states ordered non-resetting first and resetting (``A_rho != 1``) last, has the base
linear closed-loop matrix::

    A_cl = [[A_p - B_p D_c C_p, B_p C_c],
            [-B_c C_p,          A_c    ]]

It is quadratically stable if there are ``beta`` (n_r x 1) and ``P_rho = P_rho^T > 0`` (n_r x n_r) such that
``H_beta(s) = [beta C_p, 0, P_rho] (sI - A_cl)^-1 [0; 0; I]`` is strictly positive real and, for partial reset,
``A_rho P_rho A_rho - P_rho <= 0`` (the paper's section "Stability"). By the KYP lemma, ``H_beta`` (strictly
proper) is SPR iff there is ``P = P^T > 0`` with ``A_cl^T P + P A_cl < 0`` and ``P B0 = C0^T``, i.e. the last
``n_r`` columns of ``P`` are ``[C_p^T beta^T; 0; P_rho]``: an LMI in ``P`` alone, solved with cvxpy and Clarabel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._lazy import scipy
from ._validate import invalid, positive
from .plant import as_plant
from .robust import SetVerdict, over_plants
from .systems import as_reset_system

__all__ = ["HBetaResult", "HBetaScan", "hbeta", "hbeta_scan"]


@dataclass(frozen=True, eq=False)
class HBetaResult:
    """Outcome of :func:`hbeta`.

    ``stable`` is True only when the solver found a certificate *and* it passed an independent check (``P > 0``,
    ``A_cl^T P + P A_cl < 0`` and ``A_rho P_rho A_rho - P_rho <= 0`` by eigenvalues, after imposing the
    ``P B0 = C0^T`` structure exactly). ``beta`` (length n_r), ``P_rho`` (n_r x n_r) and ``P`` are in the original
    coordinates, with the state order ``[plant, non-resetting controller, resetting controller]``; ``order`` lists
    the controller's state indices in that order and ``A_cl`` is the closed-loop matrix in it. ``margin`` is the
    normalized LMI margin ``t`` (``t I <= P <= I``, ``A^T P + P A <= -t I`` on the balanced, frequency-scaled
    problem; > 0 when stable). ``status`` is the solver status (or ``"not solved"``); ``reason`` explains the
    verdict in words. ``scan`` (one resetting state, LMI infeasible) is the :class:`HBetaScan` that explains why.
    """

    stable: bool
    beta: NDArray[np.float64] | None
    P_rho: NDArray[np.float64] | None
    status: str
    reason: str
    P: NDArray[np.float64] | None = field(default=None, repr=False)
    A_cl: NDArray[np.float64] | None = field(default=None, repr=False)
    order: NDArray[np.int64] | None = field(default=None, repr=False)
    margin: float = math.nan
    scan: HBetaScan | None = None

    def __bool__(self) -> bool:
        return self.stable

    def h_beta(self, omega: Any) -> NDArray[np.complex128]:
        """``H_beta(j omega)`` of the certificate (n_r x n_r per frequency), for checking positive realness.

        Parameters
        ----------
        omega
            Frequencies (rad/s), scalar or 1-D.

        Returns
        -------
        numpy.ndarray
            Complex, shape ``(len(omega), n_r, n_r)``.
        """
        if self.A_cl is None or self.beta is None or self.P_rho is None or self.P is None:
            raise invalid("result", self.reason, "there is no certificate to evaluate")
        n, nr = self.A_cl.shape[0], self.P_rho.shape[0]
        c0 = self.P[:, n - nr :].T
        b0 = np.zeros((n, nr))
        b0[n - nr :, :] = np.eye(nr)
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        res = 1j * w[:, None, None] * np.eye(n) - self.A_cl
        return c0 @ np.linalg.solve(res, np.broadcast_to(b0, (w.size, n, nr)).astype(complex))


@dataclass(frozen=True)
class HBetaScan:
    """The best normalized positive-realness of ``H_beta`` over ``beta`` (one resetting state): ``value =
    max_beta min_omega Re H_beta(j omega) / |H_beta(j omega)|``, reached for ``beta_over_p_rho = beta / P_rho``
    with the minimum over omega at ``omega`` (rad/s). ``value < 0``: no ``beta`` makes ``H_beta`` positive real, so
    no certificate exists (the SPR condition needs ``value > 0`` on every finite omega)."""

    value: float
    omega: float
    beta_over_p_rho: float


def hbeta_scan(a_cl: NDArray[np.float64], c_p: NDArray[np.float64]) -> HBetaScan:
    """:class:`HBetaScan` of the closed loop ``A_cl`` (state order ``[plant, non-resetting, resetting]``, one
    resetting state last) with plant output ``C_p``.

    With ``P_rho > 0`` scaled out, ``H_beta / P_rho = b a(omega) + c(omega)``, ``b = beta / P_rho``, ``a = [C_p, 0, 0]
    X``, ``c = [0, 0, 1] X``, ``X = (j omega I - A_cl)^-1 [0; 0; 1]``; ``Re H / |H|`` is evaluated on
    :func:`resetband.margins.frequency_grid` (three decades beyond the closed-loop poles, fine across lightly
    damped ones) for ``b = 0`` and ``+-s 10^(-4..4)`` (``s`` the median ``|c| / |a|``), then refined by a bounded
    scalar search in ``b`` around the best grid value.
    """
    from .margins import frequency_grid

    n, np_ = a_cl.shape[0], c_p.size
    poles = np.linalg.eigvals(a_cl)
    mag = np.abs(poles)
    mag = mag[mag > 1e-9 * max(float(mag.max(initial=0.0)), 1e-300)]
    w = frequency_grid(float(mag.min()) / 1e3, float(mag.max()) * 1e3, poles) if mag.size else np.geomspace(1e-3, 1e3)
    b0 = np.zeros(n, complex)
    b0[-1] = 1.0
    x = np.linalg.solve(1j * w[:, None, None] * np.eye(n) - a_cl, np.broadcast_to(b0[:, None], (w.size, n, 1)))[..., 0]
    a, c = x[:, :np_] @ c_p, x[:, -1]

    def worst(b: float) -> tuple[float, int]:
        h = b * a + c
        f = h.real / np.abs(h)
        k = int(np.argmin(f))
        return float(f[k]), k

    nz = np.abs(a) > 0
    scale = float(np.median(np.abs(c[nz]) / np.abs(a[nz]))) if nz.any() else 1.0
    side = scale * np.geomspace(1e-4, 1e4, 161)
    betas = np.concatenate([-side[::-1], [0.0], side])
    values = np.array([worst(b)[0] for b in betas])
    i = int(np.argmax(values))
    lo, hi = betas[max(i - 1, 0)], betas[min(i + 1, betas.size - 1)]
    best = betas[i]
    if lo < hi:
        opt = scipy.optimize.minimize_scalar(lambda b: -worst(b)[0], bounds=(lo, hi), method="bounded")
        if -opt.fun > values[i]:
            best = float(opt.x)
    value, k = worst(best)
    return HBetaScan(value=value, omega=float(w[k]), beta_over_p_rho=float(best))


def _closed_loop(plant: Any, controller: Any) -> tuple[Any, ...]:
    p = as_plant(plant).rational()
    if p.D != 0:
        raise invalid("plant", p, "the plant must be strictly proper (D = 0)")
    c = as_reset_system(controller)
    order = np.concatenate([np.flatnonzero(~c.resetting), np.flatnonzero(c.resetting)])
    ac, bc, cc = c.A[np.ix_(order, order)], c.B[order], c.C[order]
    np_ = p.order
    n = np_ + c.order
    a = np.zeros((n, n))
    a[:np_, :np_] = p.A - c.D * np.outer(p.B, p.C)
    a[:np_, np_:] = np.outer(p.B, cc)
    a[np_:, :np_] = -np.outer(bc, p.C)
    a[np_:, np_:] = ac
    return p, c, order, a, c.A_rho[order][c.order - int(c.resetting.sum()) :]


@over_plants(SetVerdict)
def hbeta(plant: Any, controller: Any, tol: float = 1e-7) -> HBetaResult:
    """The H_beta stability condition of a reset control loop, by LMI (KYP lemma) with cvxpy and Clarabel.

    Steps: (1) the base linear closed loop ``A_cl`` must be Hurwitz, else ``stable=False`` with that reason;
    (2) the state is scaled by the diagonal similarity of ``scipy.linalg.matrix_balance(A_cl)`` and time by
    ``||A||_2`` (both keep the H_beta structure: diagonal scalings commute with ``A_rho``, and SPR and the Lyapunov
    inequality are invariant under positive frequency scaling); (3) maximize ``t`` subject to ``t I <= P <= I``,
    ``A^T P + P A <= -t I``, ``P[:, r] = [C_p^T beta^T; 0; P_rho]`` and ``A_rho P_rho A_rho - P_rho <= 0``;
    (4) the certificate is re-checked independently by eigenvalues. Stable iff ``t > tol`` and the check passes.

    Parameters
    ----------
    plant
        Strictly proper continuous plant; a :class:`~resetband.PlantSet` gives a
        :class:`~resetband.robust.SetVerdict` (stable only if every member is, the failing ones named).
    controller
        Reset controller (:class:`~resetband.systems.ResetSystem`); a linear one gives the Hurwitz test only.
    tol
        Smallest normalized margin ``t`` accepted as feasible.

    Returns
    -------
    HBetaResult
        ``stable``, ``beta``, ``P_rho``, ``status``, ``reason`` (and the certificate ``P``, ``A_cl``, ``order``,
        ``margin``). ``stable=False`` means no certificate: H_beta is sufficient, not necessary, for stability.
    """
    import cvxpy as cp

    tol = positive("tol", tol)
    p, c, order, a_cl, rho_r = _closed_loop(plant, controller)
    n, np_, nr = a_cl.shape[0], p.order, int(c.resetting.sum())
    poles = np.linalg.eigvals(a_cl)
    if np.max(poles.real) >= 0:
        worst = poles[np.argmax(poles.real)]
        return HBetaResult(
            False, None, None, "not solved",
            f"the base linear closed loop is not Hurwitz (pole {worst:.6g}): H_beta needs a stable BLS loop",
            A_cl=a_cl, order=order,
        )  # fmt: skip
    if nr == 0:
        return HBetaResult(True, None, None, "not solved", "no state resets: the loop is linear and Hurwitz",
                           A_cl=a_cl, order=order)  # fmt: skip

    _, (scale, _) = scipy.linalg.matrix_balance(a_cl, permute=False, separate=True)
    scale = scale.astype(float)
    az = a_cl * scale[None, :] / scale[:, None]  # T^-1 A_cl T with T = diag(scale)
    w0 = float(np.linalg.norm(az, 2))
    az = az / w0
    cpz = p.C * scale[:np_]
    nnr = n - np_ - nr
    r = slice(n - nr, n)

    pz = cp.Variable((n, n), symmetric=True)
    bz = cp.Variable((1, nr))
    t = cp.Variable()
    eye = np.eye(n)
    cons = [
        pz >> t * eye,
        pz << eye,
        az.T @ pz + pz @ az << -t * eye,
        pz[:np_, r] == cpz[:, None] @ bz,
    ]
    if nnr:
        cons.append(pz[np_ : np_ + nnr, r] == 0)
    rho = np.diag(rho_r)
    partial = np.any(rho_r != 0)
    if partial:
        cons.append(rho @ pz[r, r] @ rho - pz[r, r] << 0)
    prob = cp.Problem(cp.Maximize(t), cons)
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:
        return HBetaResult(False, None, None, "solver error", f"Clarabel failed: {exc}", A_cl=a_cl, order=order)
    status = str(prob.status)
    if pz.value is None or t.value is None:
        return HBetaResult(False, None, None, status, f"no solution from the solver ({status})", A_cl=a_cl,
                           order=order)  # fmt: skip
    margin = float(t.value)
    scan = None

    # impose the structure exactly, then check the certificate by eigenvalues in the balanced coordinates
    pv = (pz.value + pz.value.T) / 2
    bv = np.asarray(bz.value).reshape(1, nr)
    block = pv[r, r]
    pv[:np_, r] = np.outer(cpz, bv)
    pv[np_ : np_ + nnr, r] = 0.0
    pv[r, :] = pv[:, r].T
    pv[r, r] = block
    lyap = az.T @ pv + pv @ az
    checks = {
        "P > 0": np.linalg.eigvalsh(pv).min() > 0,
        "A^T P + P A < 0": np.linalg.eigvalsh((lyap + lyap.T) / 2).max() < 0,
        "A_rho P_rho A_rho - P_rho <= 0": (not partial)
        or np.linalg.eigvalsh(rho @ block @ rho - block).max() <= 1e-12 * np.abs(block).max(),
    }
    sr = scale[r]
    beta = (bv / sr[None, :]).reshape(nr)
    p_rho = block / np.outer(sr, sr)
    p_full = pv / np.outer(scale, scale)
    ok = status in ("optimal", "optimal_inaccurate") and margin > tol and all(checks.values())
    if ok:
        reason = f"H_beta is strictly positive real: certificate found and verified (margin t = {margin:.3g})"
    elif status not in ("optimal", "optimal_inaccurate"):
        reason = f"the LMI was not solved ({status})"
    elif margin <= tol:
        reason = f"no H_beta certificate: the best margin t = {margin:.3g} is not > {tol:g} (LMI infeasible)"
        if nr == 1:
            from .units import format_frequency

            scan = hbeta_scan(a_cl, p.C)
            reason += (
                f"; a scan of Re H_beta(jw) / |H_beta(jw)| over beta is at best {scan.value:.3g} (beta / P_rho = "
                f"{scan.beta_over_p_rho:.4g}, its minimum at {format_frequency(scan.omega)})"
                + (": no beta makes H_beta positive real" if scan.value < 0 else "")
            )
    else:
        failed = ", ".join(k for k, v in checks.items() if not v)
        reason = f"the solver's certificate fails the independent check ({failed})"
    return HBetaResult(
        bool(ok), beta, p_rho, status, reason, P=p_full, A_cl=a_cl, order=order, margin=margin, scan=scan
    )
