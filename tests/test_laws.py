"""The mitigation laws of the core (time regularization, hysteresis band, adaptive and varying bands, shaped and
observer triggers): each against the brute-force per-sample reference (same reset instants, u within 1e-9), the
bit-for-bit identities with the plain laws, batched lanes against single runs, and bad parameters refused."""

from __future__ import annotations

import copy

import control
import numpy as np
import pytest
from dt_reference import Decider, simulate_dt

import resetband as rb
from resetband.errors import InvalidParameterError

MASS = rb.examples.mass()
FS = MASS.fs
N = 4000
R = 5e-3 * np.sin(50.0 * np.arange(N) / FS)
Q = MASS.quantizer.q
LOWPASS = rb.tf([1000.0], [1.0, 1000.0])
KALMAN = rb.kalman_observer(MASS.plant, FS, process_std=1.0)  # measurement noise q^2/12 from the loop
KALMAN_FIXED = rb.kalman_observer(MASS.plant, FS, process_std=1.0, measurement_std=Q / np.sqrt(12))


def _run(law, quantized=True, **kwargs):
    loop = MASS.loop(quantized=quantized, reset=law, **kwargs)
    return loop.simulate(R, N / FS)


def _compare(got, ref):
    np.testing.assert_array_equal(np.flatnonzero(got.reset), np.flatnonzero(ref["reset"]))
    np.testing.assert_allclose(got.u, ref["u"], rtol=0, atol=1e-9 * np.max(np.abs(ref["u"])))


def _same(a, b):
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.reset, b.reset)
    assert a.metrics == b.metrics


# --- identities: the extended kernel path reproduces the plain laws bit for bit ---------------------------------
@pytest.mark.parametrize("law", [rb.ZeroCrossing(), rb.ResetBand(20e-6), rb.NoReset()])
def test_zero_dwell_is_the_law_itself_bit_for_bit(law) -> None:
    _same(_run(rb.TimeRegularized(law, 0.0)), _run(law))


@pytest.mark.parametrize("delta", [0.0, 20e-6, 60e-6])
def test_hysteresis_with_equal_bands_is_the_reset_band_bit_for_bit(delta) -> None:
    _same(_run(rb.HysteresisBand(delta, delta)), _run(rb.ResetBand(delta)))


@pytest.mark.parametrize("law", [rb.ZeroCrossing(), rb.ResetBand(20e-6)])
def test_unit_shaping_filter_is_the_law_itself_bit_for_bit(law) -> None:
    _same(_run(rb.Shaped(law, 1)), _run(law))


def test_constant_varying_band_is_the_fixed_band_bit_for_bit() -> None:
    _same(_run(rb.ResetBand(np.full(N, 20e-6))), _run(rb.ResetBand(20e-6)))


# --- every law against the brute-force reference ------------------------------------------------------------------
CASES = {
    "tau_2ms": (rb.TimeRegularized(rb.ZeroCrossing(), 2e-3), Decider(dwell=20)),
    "tau_band": (rb.TimeRegularized(rb.ResetBand(10e-6), 0.5e-3), Decider(law="band", delta=10e-6, dwell=5)),
    "hysteresis": (rb.HysteresisBand(10e-6, 40e-6), Decider(law="hysteresis", delta=10e-6, delta_off=40e-6)),
    "adaptive": (rb.AdaptiveBand(0.5, 5e-3, 2e-6), Decider(law="adaptive", kappa=0.5, window=50, delta_min=2e-6)),
    "varying": (
        rb.ResetBand(np.linspace(0.0, 50e-6, N)),
        Decider(law="varying", deltas=np.linspace(0.0, 50e-6, N)),
    ),
    "lowpass_zc": (rb.Shaped(rb.ZeroCrossing(), LOWPASS), Decider(shaping=rb.as_statespace(LOWPASS))),
    "lead_band": (
        rb.Shaped(rb.ResetBand(5e-6), rb.tf([1 / 300.0, 1.0], [1 / 3000.0, 1.0])),
        Decider(law="band", delta=5e-6, shaping=rb.as_statespace(rb.tf([1 / 300.0, 1.0], [1 / 3000.0, 1.0]))),
    ),
    "observer_zc": (rb.ObserverTrigger(rb.ZeroCrossing(), KALMAN), None),
    "observer_zc_fixed": (rb.ObserverTrigger(rb.ZeroCrossing(), KALMAN_FIXED), None),
    "observer_tau": (rb.TimeRegularized(rb.ObserverTrigger(rb.ResetBand(2e-6), KALMAN_FIXED), 1e-3), None),
}


def _decider(name, quantized, delay=0, u_limit=None):
    dec = CASES[name][1]
    if dec is not None:
        return copy.deepcopy(dec)  # a fresh state for every run
    loop = MASS.loop(quantized=quantized, delay=delay, u_limit=u_limit)
    if name.startswith("observer_zc"):
        return Decider(observer=(KALMAN if name == "observer_zc" else KALMAN_FIXED).resolve(loop))
    return Decider(law="band", delta=2e-6, dwell=10, observer=KALMAN_FIXED.resolve(loop))


@pytest.mark.parametrize("quantized", [True, False])
@pytest.mark.parametrize("name", sorted(CASES))
def test_law_equals_the_brute_force_reference(name, quantized) -> None:
    if name == "observer_zc" and not quantized:
        pytest.skip("the default measurement noise is the encoder's: see the test of its error")
    got = _run(CASES[name][0], quantized)
    ref = simulate_dt(MASS.plant, MASS.controller, FS, R, q=Q if quantized else None, decider=_decider(name, quantized))
    _compare(got, ref)
    assert 0 < got.n_resets < N


def test_observer_sees_the_delayed_saturated_input() -> None:
    law = rb.ObserverTrigger(rb.ZeroCrossing(), KALMAN)
    got = _run(law, delay=2, u_limit=400.0)
    dec = _decider("observer_zc", True, delay=2, u_limit=(-400.0, 400.0))
    ref = simulate_dt(MASS.plant, MASS.controller, FS, R, q=Q, delay=2, u_limit=(-400.0, 400.0), decider=dec)
    _compare(got, ref)


def test_time_regularization_spaces_the_resets_by_the_dwell() -> None:
    got = _run(rb.TimeRegularized(rb.ZeroCrossing(), 5e-3))
    gaps = np.diff(np.flatnonzero(got.reset))
    assert gaps.min() >= 50
    assert got.n_resets < _run(rb.ZeroCrossing()).n_resets


def test_schedule_switches_to_a_mitigation_law() -> None:
    sched = rb.Schedule([(0.0, rb.ZeroCrossing()), (0.2, rb.HysteresisBand(10e-6, 40e-6))])
    got = _run(sched)
    first, second = _run(rb.ZeroCrossing()), _run(rb.HysteresisBand(10e-6, 40e-6))
    k = int(0.2 * FS)
    np.testing.assert_array_equal(got.reset[:k], first.reset[:k])
    assert not np.array_equal(got.reset[k:], first.reset[k:])
    assert not np.array_equal(got.reset[k:], second.reset[k:])  # the state at the switch is the first law's


# --- batched lanes ----------------------------------------------------------------------------------------------
def test_sweep_over_mitigation_laws_equals_single_runs() -> None:
    laws = {name: CASES[name][0] for name in sorted(CASES)}
    laws["zc"] = rb.ZeroCrossing()
    loop = MASS.loop()
    res = rb.sweep(loop, omega=[50.0, 200.0], amplitude=5e-3, reset=laws, duration=0.4, progress=False)
    for i, w in enumerate([50.0, 200.0]):
        for j, law in enumerate(laws.values()):
            single = loop.with_(reset=law).simulate(rb.Sine(5e-3, w), 0.4)
            assert res["max_abs_e"][i, j] == single.metrics["max_abs_e"]
            assert res["resets_total"][i, j] == single.metrics["resets_total"]


# --- observers --------------------------------------------------------------------------------------------------
def test_kalman_gain_equals_python_control_dlqe() -> None:
    loop = MASS.loop()
    _, gain = KALMAN.resolve(loop)
    a, b, c = KALMAN.discrete()
    want, _, _ = control.dlqe(a, b[:, None], c[None, :], np.array([[1.0]]), np.array([[Q**2 / 12]]))
    np.testing.assert_allclose(gain, np.ravel(want), rtol=1e-8)


def test_observer_estimate_converges_on_the_true_plant() -> None:
    obs = rb.observer(MASS.plant, FS, [0.5, 0.05])
    assert np.max(np.abs(obs.error_poles([0.5, 0.05]))) < 1


def test_observer_model_may_differ_from_the_plant() -> None:
    wrong = rb.kalman_observer(rb.tf([1.0], [1.2, 0.0, 0.0]), FS, process_std=1.0)
    got = _run(rb.ObserverTrigger(rb.ZeroCrossing(), wrong))
    model, gain = wrong.resolve(MASS.loop())
    ref = simulate_dt(MASS.plant, MASS.controller, FS, R, q=Q, decider=Decider(observer=(model, gain)))
    _compare(got, ref)


# --- bad parameters -------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("make", "name"), [
    (lambda: rb.TimeRegularized(rb.ZeroCrossing(), -1e-3), "tau"),
    (lambda: rb.TimeRegularized(rb.ZeroCrossing(), float("nan")), "tau"),
    (lambda: rb.TimeRegularized("zc", 1e-3), "law"),
    (lambda: rb.HysteresisBand(2e-6, 1e-6), "delta_off"),
    (lambda: rb.HysteresisBand(-1e-6, 1e-6), "delta_on"),
    (lambda: rb.Shaped(rb.ZeroCrossing(), rb.tf([1.0], [1.0, -10.0])), "filter"),
    (lambda: rb.Shaped(rb.ZeroCrossing(), rb.tf([1.0], [1.0, 0.0])), "filter"),
    (lambda: rb.Shaped(rb.ZeroCrossing(), control.tf([1.0, 1.0], [1.0])), "filter"),
    (lambda: rb.Shaped(rb.ZeroCrossing(), 0.0), "filter"),
    (lambda: rb.observer(MASS.plant, FS, [0.0, -5.0]), "L"),
    (lambda: rb.observer(MASS.plant, FS, [1.0]), "L"),
    (lambda: rb.kalman_observer(MASS.plant, FS, process_std=0.0), "process_std"),
    (lambda: rb.AdaptiveBand(0.0, 1e-3), "kappa"),
    (lambda: rb.AdaptiveBand(1.0, -1e-3), "window"),
    (lambda: rb.AdaptiveBand(1.0, 1e-3, -1.0), "delta_min"),
    (lambda: rb.ResetBand(np.array([1e-6, -1e-6])), "delta"),
    (lambda: rb.ResetBand(rb.Sine(1e-6, 10.0)), "delta"),
])
def test_bad_law_parameters_are_refused_naming_them(make, name) -> None:
    with pytest.raises(InvalidParameterError, match=name):
        make()


def test_adaptive_window_shorter_than_a_sample_is_refused() -> None:
    with pytest.raises(InvalidParameterError, match="window"):
        MASS.loop(reset=rb.AdaptiveBand(1.0, 1e-5)).simulate(R, 0.1)


def test_default_kalman_observer_needs_an_encoder_or_noise() -> None:
    with pytest.raises(InvalidParameterError, match="measurement_std"):
        _run(rb.ObserverTrigger(rb.ZeroCrossing(), KALMAN), quantized=False)


def test_observer_built_at_another_rate_is_refused() -> None:
    obs = rb.kalman_observer(MASS.plant, 5e3, process_std=1.0)
    with pytest.raises(InvalidParameterError, match="observer"):
        _run(rb.ObserverTrigger(rb.ZeroCrossing(), obs))


def test_varying_band_shorter_than_the_run_is_refused() -> None:
    with pytest.raises(InvalidParameterError, match="delta"):
        _run(rb.ResetBand(np.full(10, 1e-6)))


def test_kalman_observer_of_the_stage_with_tiny_process_noise() -> None:
    stage = rb.examples.stage()
    obs = rb.kalman_observer(stage.plant, stage.fs, process_std=2e-10)
    _, gain = obs.resolve(stage.loop())
    a, b, c = obs.discrete()
    assert np.max(np.abs(obs.error_poles(gain))) < 1
    # the gain solves the filter Riccati equation: P = A P A' - A P C' (C P C' + R)^-1 C P A' + Q, L = A P C'/(..)
    r = stage.quantizer.q**2 / 12
    q = 2e-10**2 * np.outer(b, b)
    p = q.copy()
    for _ in range(200_000):  # the Riccati recursion, independent of scipy's solver
        s = c @ p @ c + r
        p_next = a @ p @ a.T - np.outer(a @ p @ c, c @ p @ a.T) / s + q
        if np.allclose(p_next, p, rtol=1e-13, atol=0):
            break
        p = p_next
    np.testing.assert_allclose(gain, (a @ p @ c) / (c @ p @ c + r), rtol=1e-6)
