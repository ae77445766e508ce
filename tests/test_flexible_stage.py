"""A flexible stage measured through a 20 kHz drive (issue 26, "Done means"): a 0.8 kg moving mass with a collocated
antiresonance/resonance pair (150/190 Hz) and a non-collocated mode above the crossover (1.2 kHz), its FRF from
python-control's response of the true model times exp(-j omega tau) with tau = 1.5 samples (ZOH + one sample of
computation delay). The delay estimate, the physical-order fit with it against the true poles, the order-8 fit
without it (which absorbs the delay into a right-half-plane zero pair and must say so), and the sampled loop of
Loop(plant=fit, delay=1) against python-control's sampled loop of the true model."""

from __future__ import annotations

import re
import warnings

import control
import numpy as np
import pytest

import resetband as rb

FS = 20e3
TAU = 1.5 / FS
M = 0.8
#: (frequency Hz, damping) of the antiresonance, the collocated resonance and the non-collocated mode
ANTI, RES, MODE = (150.0, 0.02), (190.0, 0.025), (1200.0, 0.015)


def _pair(f_hz: float, zeta: float) -> list[float]:
    w = 2 * np.pi * f_hz
    return [1.0, 2 * zeta * w, w**2]


W_RES, W_MODE = 2 * np.pi * RES[0], 2 * np.pi * MODE[0]
NUM = np.polymul(_pair(*ANTI), [(W_RES / (2 * np.pi * ANTI[0])) ** 2 * W_MODE**2])
DEN = np.polymul(np.polymul([M, 0.0, 0.0], _pair(*RES)), _pair(*MODE))
TRUE = control.tf(NUM, DEN)
OMEGA = np.geomspace(2 * np.pi * 5.0, 2 * np.pi * 5000.0, 400)


def measured(noise: float, seed: int = 1) -> rb.FrequencyResponse:
    g = np.asarray(TRUE(1j * OMEGA), complex) * np.exp(-1j * OMEGA * TAU)
    rng = np.random.default_rng(seed)
    g = g * (1 + noise * (rng.standard_normal(OMEGA.size) + 1j * rng.standard_normal(OMEGA.size)) / np.sqrt(2))
    return rb.frd(OMEGA, g, "flexible stage")


def modes(poles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies (rad/s) and damping ratios of the upper complex poles, by frequency."""
    p = poles[(poles.imag > 0) & (np.abs(poles) > 1.0)]
    p = p[np.argsort(np.abs(p))]
    return np.abs(p), -p.real / np.abs(p)


@pytest.mark.parametrize("noise", [0.0, 0.01], ids=["exact", "noise1pct"])
def test_the_delay_and_the_physical_order_fit_recover_the_stage(noise: float) -> None:
    data = measured(noise)
    est = rb.estimate_delay(data)
    assert est.order == 6  # two integrators and two resonances
    assert est.samples(FS) == pytest.approx(1.5, abs=0.05)
    result = rb.fit(data, 6, delay=est.delay)
    wn, zeta = modes(result.poles)
    wn_true, zeta_true = modes(np.roots(DEN))
    np.testing.assert_allclose(wn, wn_true, rtol=0.002)
    np.testing.assert_allclose(zeta, zeta_true, rtol=0.05)
    assert result.integrators == 2
    assert np.sum(result.poles == 0) == 2


def test_the_order_8_fit_without_the_delay_warns_that_it_absorbed_one() -> None:
    with pytest.warns(rb.FitWarning) as record:
        result = rb.fit(measured(0.0), 8)
    messages = [str(w.message) for w in record]
    assert any(re.search(r"right-half-plane zero pair near the top.*try delay='estimate'", m) for m in messages)
    assert result.max_error_deg < 3  # it looks good, which is why it must say so
    assert np.any((result.zeros.real > 0) & (result.zeros.imag != 0))


def test_the_physical_order_fit_without_the_delay_says_its_error_is_far_above_the_noise() -> None:
    with pytest.warns(rb.FitWarning, match=r"well above the data's noise.*try delay='estimate'"):
        result = rb.fit(measured(0.0), 6)
    assert result.max_error_deg > 90


def _controller() -> rb.ResetSystem:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rb.MultipleCrossoverWarning)
        return rb.design_cglp_pid(TRUE, 2 * np.pi * 40.0, 40.0).controller


def test_the_loop_on_the_fit_with_one_sample_of_delay_is_python_controls_sampled_loop_of_the_truth() -> None:
    data = measured(0.0)
    result = rb.fit(data, 6, delay=rb.estimate_delay(data).delay)
    ctrl = _controller()
    ours = rb.Loop(result, ctrl, FS, delay=1).sampled_stability().max_abs_pole
    ts = 1.0 / FS
    base = ctrl.base
    c_d = control.c2d(control.ss(base.A, base.B.reshape(-1, 1), base.C.reshape(1, -1), base.D), ts, "tustin")
    p_d = control.c2d(control.ss(TRUE), ts, "zoh")
    one_sample = control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], ts)
    closed = control.feedback(control.series(c_d, one_sample, p_d), 1)
    truth = float(np.max(np.abs(closed.poles())))
    assert ours == pytest.approx(truth, abs=1e-6)


def test_the_loop_warns_when_its_delay_differs_from_the_fits_by_more_than_a_quarter_sample() -> None:
    data = measured(0.0)
    result = rb.fit(data, 6, delay=TAU)
    ctrl = _controller()
    with pytest.warns(rb.DelayWarning, match=r"75 us is 1\.5 samples at fs = 20000 Hz.*0\.5 \(ZOH\) \+ 0 \(delay\)"):
        rb.Loop(result, ctrl, FS, delay=0)
    loop = rb.Loop(result, ctrl, FS, delay=1)  # 0.5 + 1 = 1.5 samples: no warning (filterwarnings=error)
    assert loop.plant is result.system
    assert loop.plant_delay == TAU
    with pytest.warns(rb.DelayWarning, match=r"0\.5 \(ZOH\) \+ 3 \(delay\).*counted twice"):
        loop.with_(delay=3)
