"""The steppable controller: fed the measurements of a simulated run it returns that run's u bit for bit (every law,
both examples, delay and saturation seen by the observer), equals the brute-force reference on the reference's own
measurements, switches laws like a schedule, pickles with its state, and refuses what it cannot run."""

from __future__ import annotations

import pickle
import threading
import time

import numpy as np
import pytest
from dt_reference import Decider, simulate_dt
from test_laws import CASES, KALMAN, LOWPASS, MASS, N, R

import resetband as rb
from resetband.errors import InvalidParameterError

FS = MASS.fs
REF = rb.Sine(5e-3, 50.0)


def _same_bits(got: np.ndarray, want: np.ndarray) -> None:
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(got.view(np.uint64), want.view(np.uint64))


def _replay(loop: rb.Loop, reference=REF, duration: float = 2.0) -> tuple[rb.SimulationResult, rb.Controller]:
    run = loop.simulate(reference, duration)
    ctrl = rb.Controller(loop)
    _same_bits(ctrl.steps(run.r, run.y_q), run.u)
    assert ctrl.n_resets == run.n_resets > 0
    assert ctrl.k == run.u.size
    return run, ctrl


MAIN = {
    "zero_crossing_quantized": MASS.loop(),
    "band_20um": MASS.loop(reset=rb.ResetBand(20e-6)),
    "zero_crossing_then_band": MASS.loop(reset=rb.Schedule([(0.0, rb.ZeroCrossing()), (1.0, rb.ResetBand(20e-6))])),
    "stage": rb.examples.stage().loop(),
}


@pytest.mark.parametrize("name", sorted(MAIN))
def test_stepping_the_measurements_reproduces_the_simulated_u_over_2_s(name) -> None:
    ref = rb.Sine(30e-6, 50.0) if name == "stage" else REF
    _replay(MAIN[name], ref)


@pytest.mark.parametrize("name", sorted(CASES))
def test_every_mitigation_law_reproduces_the_simulated_u(name) -> None:
    _replay(MASS.loop(reset=CASES[name][0]), R, N / FS)


def test_observer_sees_the_loops_delayed_saturated_input() -> None:
    loop = MASS.loop(reset=rb.ObserverTrigger(rb.ZeroCrossing(), KALMAN), delay=2, u_limit=400.0)
    run, _ = _replay(loop)
    assert np.max(np.abs(run.u)) > 400.0, "the limit is active"
    # Without the delay line and the limit the observer sees another input: another u.
    plain = rb.Controller(MASS.loop(reset=rb.ObserverTrigger(rb.ZeroCrossing(), KALMAN)))
    assert not np.array_equal(plain.steps(run.r, run.y_q), run.u)


def test_sample_by_sample_equals_one_call() -> None:
    run = MAIN["band_20um"].simulate(REF, 0.3)
    ctrl = rb.Controller(MAIN["band_20um"])
    u = np.array([ctrl.step(r, y) for r, y in zip(run.r, run.y_q, strict=True)])
    _same_bits(u, run.u)


def test_controller_equals_the_brute_force_reference_on_its_measurements() -> None:
    # The reference's own closed loop (numpy, no core) gives y; the controller, fed its quantized y, must return the
    # reference's u and reset where it did.
    q = MASS.quantizer.q
    ref = simulate_dt(MASS.plant, MASS.controller, FS, R, q=q, decider=Decider(law="hysteresis", delta=10e-6,
                                                                             delta_off=40e-6))  # fmt: skip
    y_q = q * np.round(ref["y"] / q)
    ctrl = rb.Controller(MASS.loop(reset=rb.HysteresisBand(10e-6, 40e-6)))
    u = np.empty(N)
    resets = np.empty(N, bool)
    for k in range(N):
        before = ctrl.n_resets
        u[k] = ctrl.step(R[k], y_q[k])
        resets[k] = ctrl.n_resets > before
    np.testing.assert_array_equal(np.flatnonzero(resets), np.flatnonzero(ref["reset"]))
    np.testing.assert_allclose(u, ref["u"], rtol=0, atol=1e-9 * np.max(np.abs(ref["u"])))


def test_set_law_mid_run_equals_the_schedule_that_switches_there() -> None:
    k = 7000
    switched = MASS.loop(reset=rb.Schedule([(0.0, rb.ZeroCrossing()), (k / FS, rb.HysteresisBand(10e-6, 40e-6))]))
    run = switched.simulate(REF, 2.0)
    ctrl = rb.Controller(MASS.loop())
    first = ctrl.steps(run.r[:k], run.y_q[:k])
    ctrl.set_law(rb.HysteresisBand(10e-6, 40e-6))
    _same_bits(np.concatenate([first, ctrl.steps(run.r[k:], run.y_q[k:])]), run.u)


def test_set_law_to_an_adaptive_band_mid_run_equals_the_schedule() -> None:
    k = 1234
    adaptive = rb.AdaptiveBand(0.5, 5e-3, 2e-6)
    switched = MASS.loop(reset=rb.Schedule([(0.0, rb.ZeroCrossing()), (k / FS, adaptive)]))
    run = switched.simulate(R, N / FS)
    ctrl = rb.Controller(MASS.loop())
    first = ctrl.steps(run.r[:k], run.y_q[:k])
    ctrl.set_law(adaptive)
    _same_bits(np.concatenate([first, ctrl.steps(run.r[k:], run.y_q[k:])]), run.u)
    ctrl.reset_state()  # the adaptive band stays, its history restarts
    alone = MASS.loop(reset=adaptive).simulate(R, N / FS)
    _same_bits(ctrl.steps(alone.r, alone.y_q), alone.u)


def test_set_law_keeps_the_filter_that_ran_from_the_start() -> None:
    k = 1500
    shaped = rb.Shaped(rb.ResetBand(5e-6), LOWPASS)
    switched = MASS.loop(reset=rb.Schedule([(0.0, rb.Shaped(rb.ZeroCrossing(), LOWPASS)), (k / FS, shaped)]))
    run = switched.simulate(R, N / FS)
    ctrl = rb.Controller(MASS.loop(reset=rb.Shaped(rb.ZeroCrossing(), LOWPASS)))
    first = ctrl.steps(run.r[:k], run.y_q[:k])
    ctrl.set_law(shaped)
    _same_bits(np.concatenate([first, ctrl.steps(run.r[k:], run.y_q[k:])]), run.u)


def test_pickle_keeps_the_state_mid_run() -> None:
    loop = MASS.loop(reset=rb.AdaptiveBand(0.5, 5e-3, 2e-6))
    run = loop.simulate(R, N / FS)
    ctrl = rb.Controller(loop)
    head = ctrl.steps(run.r[:1234], run.y_q[:1234])
    clone = pickle.loads(pickle.dumps(ctrl))
    assert (clone.k, clone.n_resets) == (ctrl.k, ctrl.n_resets)
    _same_bits(np.concatenate([head, clone.steps(run.r[1234:], run.y_q[1234:])]), run.u)
    ctrl.set_law(rb.ZeroCrossing())
    again = pickle.loads(pickle.dumps(ctrl))
    _same_bits(again.steps(run.r[1234:], run.y_q[1234:]), ctrl.steps(run.r[1234:], run.y_q[1234:]))


def test_reset_state_starts_over() -> None:
    run, ctrl = _replay(MAIN["zero_crossing_then_band"])
    ctrl.reset_state()
    assert (ctrl.k, ctrl.n_resets) == (0, 0)
    _same_bits(ctrl.steps(run.r, run.y_q), run.u)


def test_long_calls_release_the_gil() -> None:
    # A thread ticking every millisecond keeps ticking through the middle of one long call.
    n = 3_000_000
    r = 5e-3 * np.sin(50.0 * np.arange(n) / FS)
    y = np.round(r / 1e-5) * 1e-5
    ticks: list[float] = []
    stop = threading.Event()

    def tick() -> None:
        while not stop.is_set():
            ticks.append(time.perf_counter())
            stop.wait(0.001)

    thread = threading.Thread(target=tick)
    thread.start()
    try:
        t0 = time.perf_counter()
        u = rb.Controller(MAIN["band_20um"]).steps(r, y)
        t1 = time.perf_counter()
    finally:
        stop.set()
        thread.join()
    assert u.size == n
    assert np.all(np.isfinite(u))
    inside = [t for t in ticks if t0 + 0.3 * (t1 - t0) < t < t0 + 0.7 * (t1 - t0)]
    assert len(inside) >= 2, f"{len(inside)} ticks during the middle of a {t1 - t0:.3f} s call"


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda c: c.step(np.nan, 0.0), "r"),
        (lambda c: c.step(0.0, "1"), "y_meas"),
        (lambda c: c.steps([0.0, 1.0], [0.0]), "y_meas"),
        (lambda c: c.steps([0.0], [np.inf]), "y_meas"),
        (lambda c: c.set_law(rb.Schedule([(0.0, rb.ZeroCrossing())])), "law"),
        (lambda c: c.set_law("band"), "law"),
        (lambda c: c.set_law(rb.Shaped(rb.ZeroCrossing(), LOWPASS)), "shaping filter"),
        (lambda c: c.set_law(rb.ObserverTrigger(rb.ZeroCrossing(), KALMAN)), "observer"),
        (lambda c: c.set_law(rb.ResetBand(np.zeros(10))), "varying band"),
    ],
)
def test_bad_input_is_refused_by_name(call, match) -> None:
    ctrl = rb.Controller(MASS.loop())
    with pytest.raises(InvalidParameterError, match=match):
        call(ctrl)
    assert ctrl.k == 0


def test_a_varying_band_stops_at_its_last_half_width() -> None:
    ctrl = rb.Controller(MASS.loop(reset=rb.ResetBand(np.full(10, 1e-5))))
    ctrl.steps(np.full(10, 1e-3), np.zeros(10))
    with pytest.raises(InvalidParameterError, match="delta"):
        ctrl.step(1e-3, 0.0)
    with pytest.raises(InvalidParameterError, match="loop"):
        rb.Controller("loop")
