"""A brute-force per-sample reference of the sampled-data reset loop, written from DESIGN.md's rules with
numpy and scipy only (no resetband core): plant by ``scipy.signal.cont2discrete`` ZOH, controller by solving
the trapezoidal equation each sample, and at a reset either the sequential rule (reset, then re-solve the
non-resetting states with the post-reset values) or the joint rule (flow everything, then reset). The reset
decision is made by :class:`Decider`, a plain per-sample transcription of every law of ``resetband.reset``."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
import scipy.signal as sig

import resetband as rb


def _zoh(sys: rb.StateSpace, ts: float) -> tuple[np.ndarray, np.ndarray]:
    ad, bd, _, _, _ = sig.cont2discrete((sys.A, sys.B[:, None], sys.C[None, :], [[0.0]]), ts, method="zoh")
    return ad, bd[:, 0]


@dataclass
class Decider:
    """The reset decision of one run, sample by sample.

    ``law``: none, zero_crossing, band (``delta``), varying (``deltas[k]``), hysteresis (``delta``, ``delta_off``)
    or adaptive (``kappa``, ``window`` samples, ``delta_min``); ``dwell`` samples of time regularization;
    ``shaping`` a continuous filter (trapezoidal rule) or ``observer`` = (continuous model, gain L)."""

    law: str = "zero_crossing"
    delta: float = 0.0
    delta_off: float = 0.0
    deltas: np.ndarray | None = None
    kappa: float = 0.0
    window: int = 0
    delta_min: float = 0.0
    dwell: int = 0
    shaping: rb.StateSpace | None = None
    observer: tuple[rb.StateSpace, np.ndarray] | None = None
    armed: bool = True
    last: float = -np.inf
    s_prev: float = 0.0
    history: deque = field(default_factory=deque)
    xf: np.ndarray | None = None
    xo: np.ndarray | None = None

    def setup(self, ts: float) -> None:
        self.ts = ts
        if self.shaping is not None:
            self.xf = np.zeros(self.shaping.order)
        if self.observer is not None:
            model, self.gain = self.observer
            self.ao, self.bo = _zoh(model, ts)
            self.co = model.C
            self.xo = np.zeros(model.order)

    def signal(self, r: float, e_q_prev: float, e_q: float) -> float:
        """The decision signal at this sample."""
        if self.shaping is not None:
            f, h = self.shaping, self.ts / 2
            n = f.order
            rhs = self.xf + h * (f.A @ self.xf) + h * f.B * (e_q_prev + e_q)
            self.xf = np.linalg.solve(np.eye(n) - h * f.A, rhs) if n else self.xf
            return float(f.C @ self.xf + f.D * e_q)
        if self.observer is not None:
            self.y_hat = float(self.co @ self.xo)
            return r - self.y_hat
        return e_q

    def fires(self, k: int, s: float) -> bool:
        s_prev, self.s_prev = self.s_prev, s
        if self.law == "none":
            return False
        if self.law == "zero_crossing":
            fired = s_prev * s < 0 or s == 0
            delta = 0.0
        else:
            delta = {"band": self.delta, "hysteresis": self.delta}.get(self.law, 0.0)
            if self.law == "varying":
                delta = float(self.deltas[k])
            if self.law == "adaptive":
                recent = [h for j, h in self.history if j >= k - self.window]
                delta = max(self.delta_min, self.kappa * max(recent, default=0.0))
                self.history.append((k, abs(s) if abs(s) > delta else 0.0))
            fired = (s_prev < -delta <= s) or (s_prev > delta >= s)
        if self.law == "hysteresis":
            fired = fired and self.armed
            self.armed = (self.armed and not fired) or abs(s) > self.delta_off
        if fired and k - self.last < self.dwell:
            return False
        if fired:
            self.last = k
        return fired

    def after(self, applied: float, y_q: float) -> None:
        """The observer's update with the input the plant received."""
        if self.observer is not None:
            self.xo = self.ao @ self.xo + self.bo * applied + self.gain * (y_q - self.y_hat)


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
    decider: Decider | None = None,
) -> dict[str, np.ndarray]:
    """Samples of ``y, e_q, u`` and the reset flags for the reference samples ``r`` (one per 1/fs); the plant
    receives ``clip(u[k - delay], lo, hi)`` (zero before the first delayed sample). ``decider`` replaces the
    ``law``/``delta`` shorthand."""
    ts = 1.0 / fs
    h = ts / 2
    ad, bd = _zoh(plant, ts)
    decider = decider or Decider(law=law, delta=delta)
    decider.setup(ts)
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
        fire = decider.fires(k, decider.signal(r[k], e_prev, e))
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
        decider.after(applied, y_q)
        xp = ad @ xp + bd * applied
        e_prev = e
    return out
