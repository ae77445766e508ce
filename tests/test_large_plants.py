"""Plants of up to 16 states (a stage with three or four modes behind actuator and sensor lags): the core's loop,
single and in a sweep batch, against a brute-force per-sample loop written here (exact ZOH by one matrix
exponential, the controller by the trapezoidal rule with DESIGN.md's reset-timing rule), and the limit."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

import resetband as rb
from resetband.errors import InvalidParameterError

MASS = rb.examples.mass()


def staged_plant(modes: int, lags: int) -> rb.StateSpace:
    """``1/s^2 + sum_i k_i / (s^2 / w_i^2 + 2 zeta s / w_i + 1)`` behind ``lags`` first-order lags (2 + 2 modes +
    lags states): the rigid body with ``modes`` modes at 3, 6, 9, 12 krad/s."""
    n = lags + 2 + 2 * modes
    a, b, c = np.zeros((n, n)), np.zeros(n), np.zeros(n)
    for j in range(lags):  # u -> z_0 -> ... -> z_(lags-1)
        w = 2e4 + 5e3 * j
        a[j, j] = -w
        if j == 0:
            b[0] = w
        else:
            a[j, j - 1] = w
    drive = lags - 1
    r = lags  # the rigid body: position, velocity
    a[r, r + 1] = 1.0
    a[r + 1, drive] = 1.0
    c[r] = 1.0
    for i in range(modes):
        q, wn, zeta, k = lags + 2 + 2 * i, 3e3 * (i + 1), 0.05, 0.01 / (3e3 * (i + 1)) ** 2
        a[q, q + 1] = 1.0
        a[q + 1, q] = -(wn**2)
        a[q + 1, q + 1] = -2 * zeta * wn
        a[q + 1, drive] = k * wn**2
        c[q] = 1.0
    return rb.ss(a, b[:, None], c[None, :], 0.0)


PLANTS = {12: staged_plant(3, 4), 16: staged_plant(4, 6)}


def brute_force(plant: rb.StateSpace, ctrl: rb.ResetSystem, fs: float, r: np.ndarray) -> dict[str, np.ndarray]:
    """``y``, ``u`` and the reset flags sample by sample: ``x_p,k+1 = A_d x_p,k + B_d u_k`` with
    ``[[A_d, B_d], [0, 1]] = expm([[A, B], [0, 0]] Ts)``; zero crossing on ``e = r - y`` (ideal sensor); the
    controller ``x_k = x_k-1 + Ts/2 (A x_k-1 + B e_k-1 + A x_k + B e_k)``, and where the law fires the resetting
    states become ``A_rho x_k`` and the others solve the same equation again with the reset values."""
    ts, n = 1 / fs, plant.order
    m = np.zeros((n + 1, n + 1))
    m[:n, :n], m[:n, n] = plant.A, plant.B
    phi = scipy.linalg.expm(m * ts)
    ad, bd = phi[:n, :n], phi[:n, n]
    a, b, cc, d, rho = ctrl.A, ctrl.B, ctrl.C, ctrl.D, ctrl.A_rho
    h, nc = ts / 2, a.shape[0]
    jump, keep = np.flatnonzero(rho != 1.0), np.flatnonzero(rho == 1.0)
    xp, xc, e_prev = np.zeros(n), np.zeros(nc), 0.0
    out = {"y": np.zeros(r.size), "u": np.zeros(r.size), "reset": np.zeros(r.size, bool)}
    for k in range(r.size):
        y = plant.C @ xp
        e = r[k] - y
        fire = e_prev * e < 0 or e == 0
        x = np.linalg.solve(np.eye(nc) - h * a, xc + h * (a @ xc) + h * b * (e_prev + e))
        if fire:
            x[jump] = rho[jump] * x[jump]
            akk = a[np.ix_(keep, keep)]
            rhs = xc[keep] + h * (akk @ xc[keep]) + h * a[np.ix_(keep, jump)] @ (xc[jump] + x[jump])
            x[keep] = np.linalg.solve(np.eye(keep.size) - h * akk, rhs + h * b[keep] * (e_prev + e))
        xc, e_prev = x, e
        u = cc @ xc + d * e
        out["y"][k], out["u"][k], out["reset"][k] = y, u, fire
        xp = ad @ xp + bd * u
    return out


@pytest.mark.parametrize("order", [12, 16])
def test_a_plant_of_12_or_16_states_simulates_as_the_brute_force_loop(order: int) -> None:
    plant, n = PLANTS[order], 3000
    assert plant.order == order
    r = 5e-3 * np.sin(300.0 * np.arange(n) / MASS.fs)
    got = rb.Loop(plant, MASS.controller, MASS.fs).simulate(r, n / MASS.fs)
    want = brute_force(plant, MASS.controller, MASS.fs, r)
    np.testing.assert_array_equal(got.reset, want["reset"])
    assert got.reset.sum() > 10
    for k in ("y", "u"):
        scale = np.max(np.abs(want[k]))
        assert np.max(np.abs(getattr(got, k) - want[k])) <= 1e-12 * scale, k


@pytest.mark.parametrize("order", [12, 16])
def test_a_sweep_batch_of_16_state_plants_gives_the_brute_force_window_maxima(order: int) -> None:
    plant, omega, amp, settle = PLANTS[order], np.array([150.0, 300.0, 600.0, 1200.0, 2400.0]), 5e-3, 0.1
    loop = rb.Loop(plant, MASS.controller, MASS.fs)
    res = rb.sweep(loop, omega=omega, amplitude=amp, settle=settle)
    for i, w in enumerate(omega):
        start, end = rb.loop.steady_state_window(w, 2, settle)
        n, k0 = math.ceil(end * MASS.fs - 1e-9), math.ceil(start * MASS.fs - 1e-9)
        t = np.arange(n) / MASS.fs
        r = amp * np.sin(w * t)
        want = brute_force(plant, MASS.controller, MASS.fs, r)
        s = np.max(np.abs(r[k0:] - want["y"][k0:])) / amp
        assert res["s"][i] == pytest.approx(s, rel=1e-12, abs=0), w
        assert res["resets_total"][i] == want["reset"].sum()


def test_a_plant_of_17_states_is_refused_naming_16() -> None:
    assert rb.loop.MAX_PLANT_ORDER == 16
    with pytest.raises(InvalidParameterError, match="order at most 16"):
        rb.Loop(staged_plant(4, 7), MASS.controller, MASS.fs)
