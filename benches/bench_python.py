"""resetband against numba and numpy on the same closed loop, in one process.

The loop is the paper's mass example (``resetband.examples.mass()``): plant ``1/s^2`` discretized by exact ZOH,
the CgLp-PID discretized with the trapezoidal rule and DESIGN.md's reset-timing rule (at a reset the resetting
states jump to ``A_rho x`` and the other states are re-solved from their trapezoidal equation with the
post-reset values), a 5 mm sine reference, zero crossing or a 20 um reset band, with or without the
5 mm / 2**9 encoder. The flow map ``(Phi, Gamma)`` and the jump map ``(Phi_J, Gamma_J)`` are computed here in
numpy from the continuous matrices and passed to the numba kernels.

Implementations timed:

1. numba ``@njit`` single-trajectory loop (straightforward: explicit loops over the small matrices, fastmath off),
   with the reference as a precomputed array (its generation is not timed) and with ``math.sin`` per step; and a
   "tight" kernel (every state a scalar local) that generates the sine as the core does, a phasor rotated each
   sample and re-anchored every 256 samples, so that both sides do the same work per step (``math.sin`` alone
   makes a numba step ~2.7x slower);
2. numba ``@njit(parallel=True)`` ``prange`` over scenarios (the same kernel per scenario);
3. a pure-numpy per-step Python loop (a short run);
4. resetband: ``Loop.simulate(record=False)`` for one trajectory, ``sweep`` / ``run_scenarios`` for 64 scenarios.

Before timing, the numba kernel is checked against resetband (same reset instants, outputs within 1e-9).

Run: ``python benches/bench_python.py [--quick]`` (needs numba: ``pip install -e .[bench]``).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
import scipy.linalg
from numba import njit, prange

import resetband as rb
from resetband.sweep import run_scenarios, sweep, sweep_scenarios

EX = rb.examples.mass()
FS = EX.fs
TS = 1.0 / FS
AMP = EX.amplitude
Q = EX.quantizer.q
DELTA = 20e-6
BOUND = max(1e6 * AMP, 1.0)
#: Samples between exact re-anchorings of the sine phasor (``RESYNC`` of ``rb-core/src/signal.rs``).
RESYNC = 256
#: (name, law code, delta, quantization step or 0): law 1 = zero crossing, 2 = reset band.
CASES = [
    ("zc", 1, 0.0, 0.0),
    ("zc_quantized", 1, 0.0, Q),
    ("band", 2, DELTA, 0.0),
    ("band_quantized", 2, DELTA, Q),
]


# --- the discrete loop in numpy ----------------------------------------------------------------------------
def discretize() -> tuple[np.ndarray, ...]:
    """``(Ad, Bd, Cp, Phi, Gamma, Phi_J, Gamma_J, Cc, Dc)`` of the mass loop at FS."""
    p, c = EX.plant, EX.controller
    n = p.order
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n], aug[:n, n] = p.A, p.B
    e = scipy.linalg.expm(aug * TS)
    ad, bd = e[:n, :n], e[:n, n]
    h = TS / 2
    a, b, rho = c.A, c.B, c.A_rho
    m = c.order
    eye = np.eye(m)
    phi = np.linalg.solve(eye - h * a, eye + h * a)
    gamma = np.linalg.solve(eye - h * a, h * b)
    r, nn = np.flatnonzero(rho != 1.0), np.flatnonzero(rho == 1.0)
    # Resetting states: x_R,k = rho_R (Phi x_{k-1} + Gamma s)_R.
    phi_j, gamma_j = np.zeros((m, m)), np.zeros(m)
    phi_j[r], gamma_j[r] = rho[r, None] * phi[r], rho[r] * gamma[r]
    # Others: (I - h A_NN) x_N,k = (I + h A_NN) x_N,k-1 + h A_NR (x_R,k-1 + x_R,k) + h B_N s.
    a_nn, a_nr = a[np.ix_(nn, nn)], a[np.ix_(nn, r)]
    lhs = np.eye(nn.size) - h * a_nn
    sel_n, sel_r = eye[nn], eye[r]
    phi_j[nn] = np.linalg.solve(lhs, (np.eye(nn.size) + h * a_nn) @ sel_n + h * a_nr @ (sel_r + phi_j[r]))
    gamma_j[nn] = np.linalg.solve(lhs, h * a_nr @ gamma_j[r] + h * b[nn])
    return ad, bd, p.C.copy(), phi, gamma, phi_j, gamma_j, c.C.copy(), np.float64(c.D)


MATS = discretize()


# --- numba kernels -------------------------------------------------------------------------------------------
@njit
def _run(ad, bd, cp, phi, gam, phij, gamj, cc, dc, r, amp, omega, n, q, law, delta, k0, bound, rec):
    """One run of ``n`` samples; the reference is ``r[k]`` if ``r`` is non-empty, else ``amp sin(omega k ts)``.
    Returns ``(max|e|, max|e_q|, rms e, rms e_q, resets in window, resets, diverged at step or -1)``;
    ``rec`` (3 x n, or empty) receives ``y``, ``u`` and the reset flags."""
    npl, nc = ad.shape[0], phi.shape[0]
    xp, xp_new = np.zeros(npl), np.zeros(npl)
    xc, xc_new = np.zeros(nc), np.zeros(nc)
    record = rec.shape[1] > 0
    use_r = r.size > 0
    e_prev = 0.0
    max_e, max_eq, s2, sq2 = 0.0, 0.0, 0.0, 0.0
    resets, resets_win = 0, 0
    for k in range(n):
        rk = r[k] if use_r else amp * math.sin(omega * (k * TS))
        y = 0.0
        for i in range(npl):
            y += cp[i] * xp[i]
        y_q = q * np.rint(y / q) if q > 0.0 else y
        e = rk - y
        e_q = rk - y_q
        if law == 1:
            fire = e_prev * e_q < 0.0 or e_q == 0.0
        elif law == 2:
            fire = (e_prev < -delta and -delta <= e_q) or (e_prev > delta and delta >= e_q)
        else:
            fire = False
        s = e_prev + e_q
        m, g = (phij, gamj) if fire else (phi, gam)
        for i in range(nc):
            acc = g[i] * s
            for j in range(nc):
                acc += m[i, j] * xc[j]
            xc_new[i] = acc
        xc, xc_new = xc_new, xc
        u = dc * e_q
        for i in range(nc):
            u += cc[i] * xc[i]
        if abs(y) > bound or not math.isfinite(u):
            return max_e, max_eq, math.nan, math.nan, resets_win, resets, k
        if record:
            rec[0, k], rec[1, k], rec[2, k] = y, u, 1.0 if fire else 0.0
        resets += fire
        if k >= k0:
            resets_win += fire
            max_e = max(max_e, abs(e))
            max_eq = max(max_eq, abs(e_q))
            s2 += e * e
            sq2 += e_q * e_q
        for i in range(npl):
            acc = bd[i] * u
            for j in range(npl):
                acc += ad[i, j] * xp[j]
            xp_new[i] = acc
        xp, xp_new = xp_new, xp
        e_prev = e_q
    count = n - k0
    return max_e, max_eq, math.sqrt(s2 / count), math.sqrt(sq2 / count), resets_win, resets, -1


@njit(parallel=True)
def _run_many(ad, bd, cp, phi, gam, phij, gamj, cc, dc, r2d, amp, omega, n, q, law, delta, k0, bound, out):
    """``_run`` for every scenario ``i`` (reference row ``r2d[i]`` if ``r2d`` has columns, else the sine)."""
    no_rec = np.zeros((3, 0))
    for i in prange(out.shape[0]):
        r = r2d[i, : n[i]] if r2d.shape[1] > 0 else r2d[0, :0]
        res = _run(ad, bd, cp, phi, gam, phij, gamj, cc, dc, r, amp[i], omega[i], n[i], q[i], law[i], delta[i],
                   k0[i], bound, no_rec)  # fmt: skip
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = res[0], res[1], res[2], res[3]
        out[i, 4], out[i, 5], out[i, 6] = res[4], res[5], res[6]


@njit
def _run_tight(ad, bd, cp, phi, gam, phij, gamj, cc, dc, amp, omega, n, q, law, delta, k0, bound):
    """``_run`` written tighter for the mass loop's sizes (plant 2, controller 4): every state a scalar local, the
    products unrolled, no arrays touched per step, and the sine generated as the core generates it: a phasor
    ``(sin, cos)`` rotated by ``omega ts`` each sample and re-anchored exactly (``math.sin``/``math.cos``) every
    ``RESYNC`` = 256 samples (``rb-core/src/signal.rs``), not a ``math.sin`` call per sample. The controller and
    plant arithmetic is ``_run``'s, in the same order; the reference is the core's to the last bit."""
    a00, a01, a10, a11 = ad[0, 0], ad[0, 1], ad[1, 0], ad[1, 1]
    b0, b1, c0, c1 = bd[0], bd[1], cp[0], cp[1]
    f = phi.copy()
    j = phij.copy()
    g0, g1, g2, g3 = gam[0], gam[1], gam[2], gam[3]
    h0, h1, h2, h3 = gamj[0], gamj[1], gamj[2], gamj[3]
    k_0, k_1, k_2, k_3 = cc[0], cc[1], cc[2], cc[3]
    p0, p1 = 0.0, 0.0
    x0, x1, x2, x3 = 0.0, 0.0, 0.0, 0.0
    e_prev = 0.0
    max_e, max_eq, s2, sq2 = 0.0, 0.0, 0.0, 0.0
    resets, resets_win = 0, 0
    cos_step, sin_step = math.cos(omega * TS), math.sin(omega * TS)
    ph_sin, ph_cos = 0.0, 1.0
    for k in range(n):
        if k % RESYNC == 0:
            theta = omega * (k * TS)
            ph_sin, ph_cos = math.sin(theta), math.cos(theta)
        rk = 0.0 + amp * ph_sin
        ph_sin, ph_cos = ph_sin * cos_step + ph_cos * sin_step, ph_cos * cos_step - ph_sin * sin_step
        y = c0 * p0 + c1 * p1
        y_q = q * np.rint(y / q) if q > 0.0 else y
        e = rk - y
        e_q = rk - y_q
        if law == 1:
            fire = e_prev * e_q < 0.0 or e_q == 0.0
        else:
            fire = (e_prev < -delta and -delta <= e_q) or (e_prev > delta and delta >= e_q)
        s = e_prev + e_q
        if fire:
            n0 = h0 * s + j[0, 0] * x0 + j[0, 1] * x1 + j[0, 2] * x2 + j[0, 3] * x3
            n1 = h1 * s + j[1, 0] * x0 + j[1, 1] * x1 + j[1, 2] * x2 + j[1, 3] * x3
            n2 = h2 * s + j[2, 0] * x0 + j[2, 1] * x1 + j[2, 2] * x2 + j[2, 3] * x3
            n3 = h3 * s + j[3, 0] * x0 + j[3, 1] * x1 + j[3, 2] * x2 + j[3, 3] * x3
        else:
            n0 = g0 * s + f[0, 0] * x0 + f[0, 1] * x1 + f[0, 2] * x2 + f[0, 3] * x3
            n1 = g1 * s + f[1, 0] * x0 + f[1, 1] * x1 + f[1, 2] * x2 + f[1, 3] * x3
            n2 = g2 * s + f[2, 0] * x0 + f[2, 1] * x1 + f[2, 2] * x2 + f[2, 3] * x3
            n3 = g3 * s + f[3, 0] * x0 + f[3, 1] * x1 + f[3, 2] * x2 + f[3, 3] * x3
        x0, x1, x2, x3 = n0, n1, n2, n3
        u = dc * e_q + k_0 * x0 + k_1 * x1 + k_2 * x2 + k_3 * x3
        if abs(y) > bound or not math.isfinite(u):
            return max_e, max_eq, math.nan, math.nan, resets_win, resets, k
        resets += fire
        if k >= k0:
            resets_win += fire
            max_e = max(max_e, abs(e))
            max_eq = max(max_eq, abs(e_q))
            s2 += e * e
            sq2 += e_q * e_q
        p0, p1 = b0 * u + a00 * p0 + a01 * p1, b1 * u + a10 * p0 + a11 * p1
        e_prev = e_q
    count = n - k0
    return max_e, max_eq, math.sqrt(s2 / count), math.sqrt(sq2 / count), resets_win, resets, -1


@njit(parallel=True)
def _run_many_tight(ad, bd, cp, phi, gam, phij, gamj, cc, dc, amp, omega, n, q, law, delta, k0, bound, out):
    """``_run_tight`` for every scenario ``i``."""
    for i in prange(out.shape[0]):
        res = _run_tight(ad, bd, cp, phi, gam, phij, gamj, cc, dc, amp[i], omega[i], n[i], q[i], law[i], delta[i],
                         k0[i], bound)  # fmt: skip
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = res[0], res[1], res[2], res[3]
        out[i, 4], out[i, 5], out[i, 6] = res[4], res[5], res[6]


def numba_one(case: tuple[str, int, float, float], omega: float, n: int, k0: int, r: np.ndarray | None = None,
              record: bool = False) -> tuple[tuple[float, ...], np.ndarray]:  # fmt: skip
    _, law, delta, q = case
    rec = np.zeros((3, n if record else 0))
    ref = np.zeros(0) if r is None else r
    return _run(*MATS, ref, AMP, omega, n, q, law, delta, k0, BOUND, rec), rec


def numba_many(case: tuple[str, int, float, float], omegas: np.ndarray, n: int, k0: np.ndarray,
               r2d: np.ndarray | None = None, deltas: np.ndarray | None = None,
               tight: bool = False) -> np.ndarray:  # fmt: skip
    """The scenarios of ``case`` at ``omegas`` (and per-scenario band half-widths ``deltas``) with ``_run_many``
    (``tight``: ``_run_many_tight``, sine reference only)."""
    _, law, delta, q = case
    s = omegas.size
    out = np.zeros((s, 7))
    full = lambda v, dt: np.full(s, v, dtype=dt)  # noqa: E731
    dl = full(delta, float) if deltas is None else deltas
    args = (full(AMP, float), omegas, full(n, np.int64), full(q, float), full(law, np.int64), dl, k0, BOUND, out)
    if tight:
        _run_many_tight(*MATS, *args)
    else:
        _run_many(*MATS, np.zeros((1, 0)) if r2d is None else r2d, *args)
    return out


# --- pure numpy, one step per Python iteration -------------------------------------------------------------
def numpy_loop(case: tuple[str, int, float, float], omega: float, n: int) -> int:
    _, law, delta, q = case
    ad, bd, cp, phi, gam, phij, gamj, cc, dc = MATS
    xp, xc = np.zeros(ad.shape[0]), np.zeros(phi.shape[0])
    e_prev, resets = 0.0, 0
    r = AMP * np.sin(omega * np.arange(n) * TS)
    for k in range(n):
        y = cp @ xp
        y_q = q * np.rint(y / q) if q > 0 else y
        e_q = r[k] - y_q
        fire = (e_prev * e_q < 0 or e_q == 0) if law == 1 else ((e_prev < -delta <= e_q) or (e_prev > delta >= e_q))
        s = e_prev + e_q
        xc = phij @ xc + gamj * s if fire else phi @ xc + gam * s
        u = cc @ xc + dc * e_q
        xp = ad @ xp + bd * u
        e_prev = e_q
        resets += fire
    return resets


# --- resetband ---------------------------------------------------------------------------------------------
def rb_loop(case: tuple[str, int, float, float]) -> rb.Loop:
    _, law, delta, q = case
    return EX.loop(quantized=q > 0, reset=rb.ZeroCrossing() if law == 1 else rb.ResetBand(delta))


def best_time(f: Callable[[], Any], repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


def differ(x: np.ndarray, y: np.ndarray, rx: np.ndarray, ry: np.ndarray) -> str:
    """How far the metrics ``x`` (max |e|) and reset counts ``rx`` of a sweep are from ``y``, ``ry``."""
    rel = np.abs(x - y) / np.abs(y)
    return f"max|e| rel. diff max {rel.max():.1e} median {np.median(rel):.1e}, resets differ {np.sum(rx != ry)}"


def check_agreement(n: int) -> list[str]:
    """numba against resetband on recorded runs of ``n`` samples; returns the cases that disagree."""
    failures = []
    omega = 50.0
    for case in CASES:
        res = rb_loop(case).simulate(rb.Sine(AMP, omega), n / FS, window_start=0.5 * n / FS)
        r = AMP * np.sin(omega * np.arange(n) * TS)
        _, rec = numba_one(case, omega, n, n // 2, r=r, record=True)
        same_resets = np.array_equal(rec[2].astype(bool), res.reset)
        du = np.max(np.abs(rec[1] - res.u)) / np.max(np.abs(res.u))
        dy = np.max(np.abs(rec[0] - res.y)) / np.max(np.abs(res.y))
        _, rec_sin = numba_one(case, omega, n, n // 2, record=True)
        same_sin = np.array_equal(rec_sin[2].astype(bool), res.reset)
        ok = same_resets and same_sin and du < 1e-9 and dy < 1e-9
        print(f"  {case[0]:<15} resets {int(res.reset.sum()):5d} identical: {same_resets} (sin per step: {same_sin}),"
              f" max rel. diff y {dy:.1e}, u {du:.1e}  {'ok' if ok else 'MISMATCH'}")  # fmt: skip
        if not ok:
            failures.append(case[0])
    return failures


def numba_tight_one(case: tuple[str, int, float, float], omega: float, n: int, k0: int) -> tuple[float, ...]:
    _, law, delta, q = case
    return _run_tight(*MATS, AMP, omega, n, q, law, delta, k0, BOUND)


def issue19(quick: bool, repeats: int) -> list[tuple[str, bool, str]]:
    """Issue 19's targets on the quantized band case: one trajectory, and a sweep of 640 band values (0 to
    63.9 um in 0.1 um steps, as ``cargo bench --bench targets``) on every core, against the straightforward numba
    kernels (``_run``, ``_run_many``: the faster of their reference forms) and the tight ones."""
    case = CASES[3]
    loop = rb_loop(case)
    n_one = 400_000 if quick else 2_000_000
    n_640 = 10_000 if quick else 50_000
    deltas = np.arange(640) * 1e-7
    omegas, k0 = np.full(640, 50.0), np.full(640, n_640 // 2, dtype=np.int64)
    dur = n_640 / FS
    r_one = AMP * np.sin(50.0 * np.arange(n_one) * TS)
    # The tight kernel generates the reference as the core does (phasor, re-anchored every RESYNC samples): it gives
    # the straightforward kernel's numbers on the core's own reference samples, bit for bit.
    tight = numba_many(case, omegas, n_640, k0, deltas=deltas, tight=True)
    r_core = loop.simulate(rb.Sine(AMP, 50.0), dur, window_start=dur / 2).r
    few = 16
    straight = numba_many(case, omegas[:few], n_640, k0[:few], r2d=np.tile(r_core, (few, 1)), deltas=deltas[:few])
    assert np.array_equal(straight, tight[:few]), "the tight numba kernel differs from the straightforward one"
    got = sweep(loop, delta=deltas, omega=50.0, amplitude=AMP, duration=dur, settle=dur / 2, progress=False)
    print(f"\nissue 19: band_quantized, sweep of 640 band values x {n_640} steps; one trajectory {n_one} steps")
    agreement = differ(got["max_abs_e"], tight[:, 0], got["resets_total"], tight[:, 5])
    print(f"  640 sweep agreement (tight kernel): {agreement}")

    t_rb = best_time(lambda: loop.simulate(rb.Sine(AMP, 50.0), n_one / FS, record=False), repeats)
    t_nb = min(
        best_time(lambda: numba_one(case, 50.0, n_one, n_one // 2, r=r_one), repeats),
        best_time(lambda: numba_one(case, 50.0, n_one, n_one // 2), repeats),
    )
    t_nbt = best_time(lambda: numba_tight_one(case, 50.0, n_one, n_one // 2), repeats)
    t_sw = best_time(
        lambda: sweep(loop, delta=deltas, omega=50.0, amplitude=AMP, duration=dur, settle=dur / 2, progress=False),
        repeats,
    )
    t_nbm = best_time(lambda: numba_many(case, omegas, n_640, k0, deltas=deltas), repeats)
    t_nbmt = best_time(lambda: numba_many(case, omegas, n_640, k0, deltas=deltas, tight=True), repeats)
    rb_one, rb_sw = n_one / t_rb, 640 * n_640 / t_sw
    print(f"  one trajectory (steps/s): rb {rb_one:.3g}, numba njit {n_one / t_nb:.3g}, tight {n_one / t_nbt:.3g}")
    print(f"  640 sweep (run-steps/s): rb {rb_sw:.3g}, numba prange {640 * n_640 / t_nbm:.3g}, "
          f"tight {640 * n_640 / t_nbmt:.3g}  (RESETBAND_ISA={os.environ.get('RESETBAND_ISA', 'unset')})")  # fmt: skip
    return [
        ("one trajectory >= 1e8 steps/s", rb_one >= 1e8, f"{rb_one:.3g}"),
        ("one trajectory >= 5x numba njit (straightforward)", t_nb >= 5 * t_rb, f"{t_nb / t_rb:.2f}x"),
        ("one trajectory vs the tight numba njit (reported)", True, f"{t_nbt / t_rb:.2f}x"),
        ("sweep of 640 >= 6e8 run-steps/s", rb_sw >= 6e8, f"{rb_sw:.3g}"),
        ("sweep of 640 >= 15x numba prange (straightforward)", t_nbm >= 15 * t_sw, f"{t_nbm / t_sw:.2f}x"),
        ("sweep of 640 vs the tight numba prange (reported)", True, f"{t_nbmt / t_sw:.2f}x"),
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs and fewer repeats")
    args = parser.parse_args(argv)
    quick = args.quick
    n_single = 400_000 if quick else 2_000_000
    n_short = 199_000  # below the 200 000 samples above which the binding runs the core on a polled helper thread
    n_sweep = 200_000 if quick else 1_000_000
    n_numpy = 5_000 if quick else 20_000
    repeats = 3 if quick else 5
    n_scen = 64
    omegas = np.linspace(20.0, 300.0, n_scen)

    print(f"resetband {rb.__version__}, numba {numba.__version__} ({numba.config.NUMBA_NUM_THREADS} threads, "
          f"layer {numba.config.THREADING_LAYER}), numpy {np.__version__}, Python {platform.python_version()}, "
          f"{os.cpu_count()} CPUs, RAYON_NUM_THREADS={os.environ.get('RAYON_NUM_THREADS', 'unset')}")  # fmt: skip
    print(f"one trajectory: {n_single} steps at omega = 50 rad/s ('rb one'; 'rb <200k': {n_short} steps); sweep: "
          f"{n_scen} scenarios x {n_sweep} steps (omega 20..300 rad/s); numpy loop: {n_numpy} steps; "
          f"best of {repeats}\n")  # fmt: skip

    t0 = time.perf_counter()
    numba_one(CASES[0], 50.0, 100, 50)
    numba_one(CASES[0], 50.0, 100, 50, r=np.zeros(100), record=True)
    numba_many(CASES[0], omegas[:2], 100, np.full(2, 50))
    numba_many(CASES[0], omegas[:2], 100, np.full(2, 50), r2d=np.zeros((2, 100)))
    numba_many(CASES[0], omegas[:2], 100, np.full(2, 50), tight=True)
    numba_tight_one(CASES[0], 50.0, 100, 50)
    print(f"numba compilation: {time.perf_counter() - t0:.1f} s")

    print("agreement, numba vs resetband (10 000 steps, Loop.simulate recorded):")
    failures = check_agreement(10_000)
    if failures:
        print(f"numba and resetband disagree on {failures}: not timing")
        return 1

    rows = []
    k0_sweep = np.full(n_scen, n_sweep // 2, dtype=np.int64)
    r_single = AMP * np.sin(50.0 * np.arange(n_single) * TS)
    r_sweep = AMP * np.sin(omegas[:, None] * np.arange(n_sweep)[None, :] * TS)
    for case in CASES:
        loop = rb_loop(case)
        ref = rb.Sine(AMP, 50.0)
        t_rb = best_time(lambda: loop.simulate(ref, n_single / FS, record=False), repeats)  # noqa: B023
        t_rb_short = best_time(lambda: loop.simulate(ref, n_short / FS, record=False), repeats)  # noqa: B023
        t_nb = best_time(lambda: numba_one(case, 50.0, n_single, n_single // 2, r=r_single), repeats)  # noqa: B023
        t_nb_sin = best_time(lambda: numba_one(case, 50.0, n_single, n_single // 2), repeats)  # noqa: B023
        t_np = best_time(lambda: numpy_loop(case, 50.0, n_numpy), 1)  # noqa: B023
        dur = n_sweep / FS
        specs = [(loop, rb.Sine(AMP, float(w)), dur, dur / 2) for w in omegas]
        t_rs = best_time(lambda: run_scenarios(specs), repeats)  # noqa: B023
        t_sw = best_time(
            lambda: sweep(loop, omega=omegas, amplitude=AMP, duration=dur, settle=dur / 2, progress=False),  # noqa: B023
            repeats,
        )
        t_nbm = best_time(lambda: numba_many(case, omegas, n_sweep, k0_sweep, r2d=r_sweep), repeats)  # noqa: B023
        t_nbm_sin = best_time(lambda: numba_many(case, omegas, n_sweep, k0_sweep), repeats)  # noqa: B023
        # The sweeps agree too. Over long quantized runs, ulp-level differences (summation order, matrices from
        # another LU/expm) eventually flip a quantization level and the trajectories part: compare with what a
        # 1-ulp change of the amplitude does to resetband itself.
        sweep_kw = {"omega": omegas, "duration": dur, "settle": dur / 2, "progress": False}
        got = sweep(loop, amplitude=AMP, **sweep_kw)
        nudged = sweep(loop, amplitude=AMP * (1 + 2**-52), **sweep_kw)
        ref_nb = numba_many(case, omegas, n_sweep, k0_sweep, r2d=r_sweep)

        vs_numba = differ(got["max_abs_e"], ref_nb[:, 0], got["resets_total"], ref_nb[:, 5])
        vs_self = differ(nudged["max_abs_e"], got["max_abs_e"], nudged["resets_total"], got["resets_total"])
        check = f"numba vs rb: {vs_numba}; rb vs rb with A(1+2^-52): {vs_self}"
        run_steps = n_scen * n_sweep
        rows.append(
            {
                "case": case[0],
                "rb_one": n_single / t_rb,
                "rb_short": n_short / t_rb_short,
                "nb_one": n_single / t_nb,
                "nb_one_sin": n_single / t_nb_sin,
                "np_one": n_numpy / t_np,
                "rb_run_scenarios": run_steps / t_rs,
                "rb_sweep": run_steps / t_sw,
                "nb_prange": run_steps / t_nbm,
                "nb_prange_sin": run_steps / t_nbm_sin,
                "sweep_check": check,
            }
        )

    print("\nthroughput: steps/s (one trajectory) and run-steps/s (64-scenario sweeps); numba 'r[]' reads a "
          "precomputed reference, 'sin' calls math.sin per step")  # fmt: skip
    head = (
        f"{'case':<15}{'rb one':>9}{'rb <200k':>9}{'nb r[]':>9}{'nb sin':>9}{'numpy':>9}{'rb/nb':>7}{'<200k/nb':>9}"
        f"{'rb/np':>6}{'rb sweep':>10}{'rb r_s':>9}{'nb prange':>10}{'nb pr sin':>10}{'sw/nb':>6}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        nb_best = max(r["nb_one"], r["nb_one_sin"])
        nbm_best = max(r["nb_prange"], r["nb_prange_sin"])
        print(
            f"{r['case']:<15}{r['rb_one']:9.3g}{r['rb_short']:9.3g}{r['nb_one']:9.3g}{r['nb_one_sin']:9.3g}"
            f"{r['np_one']:9.3g}{r['rb_one'] / nb_best:7.2f}{r['rb_short'] / nb_best:9.2f}"
            f"{r['rb_short'] / r['np_one']:6.0f}{r['rb_sweep']:10.3g}{r['rb_run_scenarios']:9.3g}"
            f"{r['nb_prange']:10.3g}{r['nb_prange_sin']:10.3g}{r['rb_sweep'] / nbm_best:6.2f}"
        )
    print("(rb/nb, <200k/nb and sw/nb: against the faster numba variant; rb/np from the <200k run; runs above"
          " 200 000 samples go through the binding's Ctrl-C-polling path, shorter ones run inline)")  # fmt: skip
    print(f"sweep agreement ({n_scen} scenarios, reset counts out of {n_scen}):")
    for r in rows:
        print(f"  {r['case']:<15} {r['sweep_check']}")

    # Python overhead per scenario: a 100 x 100 grid of 10-sample runs, where nearly everything is overhead.
    print("\nPython overhead per scenario (10 000 scenarios of 10 samples, best of 3):")
    grid = {"omega": np.linspace(20.0, 300.0, 100), "amplitude": AMP, "delta": np.linspace(0.0, 4e-5, 100)}
    loop = EX.loop()
    best: dict[str, float] = {}
    for _ in range(3):
        res = sweep(loop, **grid, duration=1e-3, settle=5e-4, progress=False)
        a = res.attrs
        for k, v in (
            ("build", a["build_time"]),
            ("outside core", a["elapsed"] - a["core_time"]),
            ("core call", a["core_time"]),
        ):
            best[k] = min(best.get(k, math.inf), v / res.size)
        scenarios = [
            {"omega": float(w), "amplitude": AMP, "delta": float(d), "duration": 1e-3, "settle": 5e-4}
            for w in grid["omega"]
            for d in grid["delta"]
        ]
        res = sweep_scenarios(loop, scenarios, progress=False)
        a = res.attrs
        best["list outside core"] = min(best.get("list outside core", math.inf), (a["elapsed"] - a["core_time"]) / 1e4)
    print(f"  grid  sweep(): building the scenarios {best['build'] * 1e6:.2f} us, everything outside the core call "
          f"{best['outside core'] * 1e6:.2f} us")  # fmt: skip
    print(f"  list  sweep_scenarios(): everything outside the core call {best['list outside core'] * 1e6:.2f} us")
    print(f"  the core call itself (input conversion in rb-py + 10 samples + the Ctrl-C-polled helper thread): "
          f"{best['core call'] * 1e6:.2f} us")  # fmt: skip

    zc = next(r for r in rows if r["case"] == "zc_quantized")
    nb_one = max(zc["nb_one"], zc["nb_one_sin"])
    nb_many = max(zc["nb_prange"], zc["nb_prange_sin"])
    print("\ntargets (issue 6), on the quantized zero-crossing case:")
    targets = [
        ("one trajectory >= 5e7 steps/s (as called)", zc["rb_one"] >= 5e7, f"{zc['rb_one']:.3g}"),
        ("one trajectory >= 5e7 steps/s (<200k, inline call)", zc["rb_short"] >= 5e7, f"{zc['rb_short']:.3g}"),
        (
            "one trajectory >= 4x numba single loop (as called)",
            zc["rb_one"] >= 4 * nb_one,
            f"{zc['rb_one'] / nb_one:.2f}x",
        ),
        (
            "one trajectory >= 4x numba single loop (<200k)",
            zc["rb_short"] >= 4 * nb_one,
            f"{zc['rb_short'] / nb_one:.2f}x",
        ),
        ("sweep of 64 >= 2.5e8 run-steps/s", zc["rb_sweep"] >= 2.5e8, f"{zc['rb_sweep']:.3g}"),
        ("sweep >= 10x numba prange", zc["rb_sweep"] >= 10 * nb_many, f"{zc['rb_sweep'] / nb_many:.2f}x"),
        (
            "Python overhead per scenario <= 20 us",
            best["outside core"] <= 20e-6,
            f"{best['outside core'] * 1e6:.2f} us",
        ),
    ]
    for name, ok, value in targets:
        print(f"  {'met    ' if ok else 'NOT met'}  {name}: {value}")
    targets19 = issue19(quick, repeats)
    print("targets (issue 19), on the quantized band case:")
    for name, ok, value in targets19:
        print(f"  {'reported' if 'reported' in name else 'met    ' if ok else 'NOT met'}  {name}: {value}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
