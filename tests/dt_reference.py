"""A brute-force per-sample reference of the sampled-data reset loop, written from DESIGN.md's rules with
numpy and scipy only (no resetband core): plant by ``scipy.signal.cont2discrete`` ZOH, controller by solving
the trapezoidal equation each sample, and at a reset either the sequential rule (reset, then re-solve the
non-resetting states with the post-reset values) or the joint rule (flow everything, then reset)."""

from __future__ import annotations

import numpy as np
import scipy.signal as sig

import resetband as rb


def simulate_dt(
    plant: rb.StateSpace,
    ctrl: rb.ResetSystem,
    fs: float,
    r: np.ndarray,
    law: str = "zero_crossing",
    delta: float = 0.0,
    q: float | None = None,
    joint: bool = False,
    delay: int = 0,
    u_limit: tuple[float, float] | None = None,
) -> dict[str, np.ndarray]:
    """Samples of ``y, e_q, u`` and the reset flags for the reference samples ``r`` (one per 1/fs); the plant
    receives ``clip(u[k - delay], lo, hi)`` (zero before the first delayed sample)."""
    ts = 1.0 / fs
    h = ts / 2
    ad, bd, _, _, _ = sig.cont2discrete((plant.A, plant.B[:, None], plant.C[None, :], [[0.0]]), ts, method="zoh")
    bd = bd[:, 0]
    a, b, c, d, rho = ctrl.A, ctrl.B, ctrl.C, ctrl.D, ctrl.A_rho
    n = a.shape[0]
    lhs = np.eye(n) - h * a
    rset = np.flatnonzero(rho != 1.0)
    nset = np.flatnonzero(rho == 1.0)
    xp, xc = np.zeros(ad.shape[0]), np.zeros(n)
    e_prev = 0.0
    out = {k: np.zeros(r.size) for k in ("y", "e_q", "u")}
    out["reset"] = np.zeros(r.size, bool)
    for k in range(r.size):
        y = plant.C @ xp
        y_q = y if q is None else q * np.round(y / q)
        e = r[k] - y_q
        if law == "zero_crossing":
            fire = e_prev * e < 0 or e == 0
        elif law == "band":
            fire = (e_prev < -delta <= e) or (e_prev > delta >= e)
        else:
            fire = False
        x_new = np.linalg.solve(lhs, xc + h * (a @ xc) + h * b * (e_prev + e))
        if fire:
            x_new[rset] = rho[rset] * x_new[rset]
            if not joint and nset.size:
                ann = a[np.ix_(nset, nset)]
                rhs = (
                    xc[nset]
                    + h * (ann @ xc[nset])
                    + h * a[np.ix_(nset, rset)] @ (xc[rset] + x_new[rset])
                    + h * b[nset] * (e_prev + e)
                )
                x_new[nset] = np.linalg.solve(np.eye(nset.size) - h * ann, rhs)
        xc = x_new
        u = c @ xc + d * e
        out["y"][k], out["e_q"][k], out["u"][k], out["reset"][k] = y, e, u, fire
        applied = out["u"][k - delay] if k >= delay else 0.0
        if u_limit is not None:
            applied = min(max(applied, u_limit[0]), u_limit[1])
        xp = ad @ xp + bd * applied
        e_prev = e
    return out
