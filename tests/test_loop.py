"""The sampled-data closed loop against independent computations: python-control's linear loop, a brute-force
per-sample reference, a continuous-time event-located reset simulation, and the paper's quantization bump."""

from __future__ import annotations

import control
import numpy as np
import pytest
from ct_reference import simulate_ct
from dt_reference import simulate_dt
from hypothesis import given, settings
from hypothesis import strategies as st

import resetband as rb
from resetband.units import UnitsWarning

MASS = rb.examples.mass()
FS = MASS.fs


def test_no_reset_equals_python_control_sampled_loop() -> None:
    ts = 1 / FS
    c = MASS.controller
    plant_d = control.sample_system(
        control.ss(MASS.plant.A, MASS.plant.B[:, None], MASS.plant.C[None, :], 0), ts, "zoh"
    )
    ctrl_d = control.sample_system(control.ss(c.A, c.B[:, None], c.C[None, :], c.D), ts, "tustin")
    t = np.arange(6000) * ts
    r = 5e-3 * np.sin(80.0 * t)
    closed = control.feedback(plant_d * ctrl_d, 1)
    y_ref = control.forced_response(closed, T=t, U=r).outputs
    res = MASS.loop(quantized=False, reset=rb.NoReset()).simulate(rb.Sine(5e-3, 80.0), duration=t[-1] + ts / 2)
    assert res.y.size == t.size
    np.testing.assert_allclose(res.y, y_ref, rtol=1e-9, atol=1e-9 * np.max(np.abs(y_ref)))


@pytest.mark.parametrize(("law", "delta"), [("zero_crossing", 0.0), ("band", 20e-6), ("none", 0.0)])
def test_core_equals_brute_force_reference(law: str, delta: float) -> None:
    reset = {"zero_crossing": rb.ZeroCrossing(), "band": rb.ResetBand(delta), "none": rb.NoReset()}[law]
    n = 4000
    res = MASS.loop(reset=reset).simulate(rb.Sine(5e-3, 60.0), duration=n / FS)
    ref = simulate_dt(MASS.plant, MASS.controller, FS, res.r, law, delta, q=MASS.quantizer.q)
    np.testing.assert_array_equal(res.reset, ref["reset"])
    np.testing.assert_allclose(res.u, ref["u"], rtol=1e-9, atol=1e-9 * np.max(np.abs(ref["u"])))
    np.testing.assert_allclose(res.y, ref["y"], rtol=1e-9, atol=1e-12)


def test_identity_reset_matrix_gives_the_linear_trajectory_exactly() -> None:
    c = MASS.controller
    linear_c = rb.ResetSystem(c.A, c.B, c.C, c.D, np.ones(c.order))
    a = rb.Loop(MASS.plant, linear_c, FS, MASS.quantizer).simulate(rb.Sine(5e-3, 50.0), 0.5)
    b = MASS.loop(reset=rb.NoReset()).simulate(rb.Sine(5e-3, 50.0), 0.5)
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_array_equal(a.u, b.u)


def test_band_above_the_whole_error_range_never_resets() -> None:
    with pytest.warns(UnitsWarning, match="band delta = 6 mm exceeds the reference amplitude 5 mm"):
        res = MASS.loop(reset=rb.ResetBand(6e-3)).simulate(rb.Sine(5e-3, 50.0), 1.0)
    assert np.max(np.abs(res.e_q)) < 6e-3
    assert res.n_resets == 0
    assert not res.reset.any()


@settings(max_examples=15, deadline=None)
@given(omega=st.floats(10.0, 400.0), phase=st.floats(0.01, 3.0), bits=st.integers(6, 14))
def test_band_zero_equals_zero_crossing_when_no_error_sample_is_zero(omega: float, phase: float, bits: int) -> None:
    q = rb.Quantizer.from_range(5e-3, bits)
    ref = rb.Sine(5e-3, omega, phase)
    a = MASS.loop(reset=rb.ZeroCrossing()).with_(quantizer=q).simulate(ref, 0.3)
    b = MASS.loop(reset=rb.ResetBand(0.0)).with_(quantizer=q).simulate(ref, 0.3)
    if np.all(a.e_q != 0):
        np.testing.assert_array_equal(a.u, b.u)
        np.testing.assert_array_equal(a.reset, b.reset)


@pytest.mark.slow
@pytest.mark.parametrize("omega", [100.0, 300.0])
def test_sampled_loop_matches_continuous_time_reset_system_within_1_db(omega: float) -> None:
    start, end = rb.loop.steady_state_window(omega)
    t, e, resets = simulate_ct(MASS.plant, MASS.controller, 5e-3, omega, end)
    ct_db = 20 * np.log10(np.max(np.abs(e[t >= start])) / 5e-3)
    dt = MASS.loop(quantized=False).s_sigma([omega], 5e-3)
    assert abs(dt.s_db[0] - ct_db) < 1.0
    assert dt.resets_per_period[0] == pytest.approx(np.sum(np.array(resets) >= start) / 2, abs=0.5)


@pytest.mark.slow
def test_joint_flow_then_reset_update_is_far_from_continuous_time() -> None:
    omega = 300.0
    start, end = rb.loop.steady_state_window(omega)
    t, e, _ = simulate_ct(MASS.plant, MASS.controller, 5e-3, omega, end)
    ct_db = 20 * np.log10(np.max(np.abs(e[t >= start])) / 5e-3)
    k = np.arange(int(np.ceil(end * FS)))
    r = 5e-3 * np.sin(omega * k / FS)
    joint = simulate_dt(MASS.plant, MASS.controller, FS, r, joint=True)
    sequential = simulate_dt(MASS.plant, MASS.controller, FS, r, joint=False)
    win = k / FS >= start
    db = {name: 20 * np.log10(np.max(np.abs(o["e_q"][win])) / 5e-3) for name, o in [("j", joint), ("s", sequential)]}
    assert abs(db["s"] - ct_db) < 1.0
    assert abs(db["j"] - ct_db) > 3.0, db


def test_quantization_bump_and_its_removal_by_a_20_um_band() -> None:
    omega = np.array([10.0, 20.0, 30.0, 50.0, 63.0, 80.0, 100.0, 300.0])
    ideal = MASS.loop(quantized=False).s_sigma(omega, 5e-3)
    quant = MASS.loop().s_sigma(omega, 5e-3)
    bump = (omega >= 20) & (omega <= 63)
    assert np.all(quant.s_db[bump] > ideal.s_db[bump] + 5.0)
    assert quant.s_db[omega == 80.0] > ideal.s_db[omega == 80.0]
    assert abs(quant.s_db[-1] - ideal.s_db[-1]) < 1.0, "near the bandwidth quantization no longer matters"
    assert np.all(quant.resets_per_period[bump] > ideal.resets_per_period[bump])
    banded = MASS.loop(reset=rb.ResetBand(20e-6)).s_sigma([50.0], 5e-3)
    linear = MASS.loop(reset=rb.NoReset()).s_sigma([50.0], 5e-3)
    assert banded.resets_per_period[0] == 0
    assert abs(banded.s_db[0] - linear.s_db[0]) < 1.5
    assert banded.s_db[0] < quant.s_db[omega == 50.0][0] - 10.0


def test_schedule_switches_on_the_band_mid_run() -> None:
    sched = rb.Schedule([(0.0, rb.ZeroCrossing()), (0.5, rb.ResetBand(6e-3))])
    with pytest.warns(UnitsWarning):
        res = MASS.loop(reset=sched).simulate(rb.Sine(5e-3, 50.0), 1.0)
    assert res.reset[res.t < 0.5].any()
    assert not res.reset[res.t >= 0.5].any()


def test_noise_is_seeded_and_reproducible() -> None:
    a = MASS.loop(noise_std=2e-6, seed=3).simulate(rb.Sine(5e-3, 50.0), 0.3)
    b = MASS.loop(noise_std=2e-6, seed=3).simulate(rb.Sine(5e-3, 50.0), 0.3)
    c = MASS.loop(noise_std=2e-6, seed=4).simulate(rb.Sine(5e-3, 50.0), 0.3)
    np.testing.assert_array_equal(a.y_q, b.y_q)
    assert not np.array_equal(a.y_q, c.y_q)
    resid = (a.y_q - a.y)[1000:]
    assert 1.5e-6 < np.std(resid) < 4e-6


def test_input_disturbance_enters_at_the_plant_input() -> None:
    d = rb.Sine(1.0, 30.0)
    res = MASS.loop(quantized=False, reset=rb.NoReset(), disturbance=d).simulate(np.zeros(20000), 2.0)
    w = np.array([30.0])
    s = 1 / (1 + (MASS.plant.frequency_response(w) * MASS.controller.frequency_response(w)))
    ps = np.abs(MASS.plant.frequency_response(w) * s)[0]
    assert np.max(np.abs(res.y[res.t > 1.5])) == pytest.approx(ps, rel=0.02)


def test_sampled_reference_and_metrics_window() -> None:
    r = 1e-3 * np.sin(40.0 * np.arange(8000) / FS)
    res = MASS.loop().simulate(r, duration=0.8, window_start=0.4)
    np.testing.assert_array_equal(res.r, r)
    assert res.metrics["max_abs_e"] == np.max(np.abs(res.e[res.t >= 0.4]))


def test_unstable_loop_raises_divergence_error_naming_the_time() -> None:
    ctrl = rb.cglp_pid(K=-6e5, wi=94, wd=530, wt=1680, wra=160, wr=172, wf=9420, gamma=0.5)
    with pytest.raises(rb.DivergenceError, match=r"diverged at t = [0-9.e-]+ s"):
        rb.Loop(MASS.plant, ctrl, FS).simulate(rb.Sine(5e-3, 50.0), 5.0)


def test_s_sigma_flags_divergence_per_frequency() -> None:
    ctrl = rb.cglp_pid(K=-6e5, wi=94, wd=530, wt=1680, wra=160, wr=172, wf=9420, gamma=0.5)
    with pytest.warns(rb.DivergenceWarning, match="2 of 2 scenarios diverged.*omega = 50 rad/s"):
        res = rb.Loop(MASS.plant, ctrl, FS).s_sigma([50.0, 100.0], 5e-3)
    assert res.diverged.all()
    assert np.isnan(res.s).all()


class TestBadInput:
    def test_plant_with_feedthrough(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match="strictly proper"):
            rb.Loop(rb.tf([1.0, 1.0], [1.0, 2.0]), MASS.controller, FS)

    @pytest.mark.parametrize("fs", [0.0, -1.0, np.nan])
    def test_fs(self, fs: float) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid fs"):
            rb.Loop(MASS.plant, MASS.controller, fs)

    @pytest.mark.parametrize("delta", [-1e-6, np.nan, np.inf])
    def test_delta(self, delta: float) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid delta"):
            rb.ResetBand(delta)

    def test_noise(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid noise_std"):
            MASS.loop(noise_std=-1.0)

    def test_short_sampled_reference(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"one sample per step"):
            MASS.loop().simulate(np.zeros(10), duration=1.0)

    def test_absurd_duration(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid duration"):
            MASS.loop().simulate(rb.Sine(1e-3, 10.0), duration=1e9, record=False)

    def test_recording_too_much_is_refused_with_the_estimate(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"GB"):
            MASS.loop().simulate(rb.Sine(1e-3, 10.0), duration=1e5)

    def test_bad_reset(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid reset"):
            MASS.loop(reset="band")  # type: ignore[arg-type]

    def test_unsorted_schedule(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"strictly increase"):
            rb.Schedule([(0.0, rb.ZeroCrossing()), (1.0, rb.NoReset()), (0.5, rb.NoReset())])

    @pytest.mark.parametrize("omega", [[0.0], [-1.0], [np.nan], []])
    def test_s_sigma_omega(self, omega: list[float]) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid omega"):
            MASS.loop().s_sigma(omega, 5e-3)
