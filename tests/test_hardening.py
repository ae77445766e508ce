"""Bad input gets a clear InvalidParameterError naming the parameter; nothing crashes the interpreter; results
are reproducible, picklable and thread-safe; Ctrl-C stops a long run."""

from __future__ import annotations

import os
import pickle
import re
import signal
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import resetband as rb
from resetband import _core, search, search_setup
from resetband.loop import TustinWarpingWarning
from resetband.units import UnitsWarning

MASS = rb.examples.mass()


@pytest.mark.parametrize(
    ("build", "name"),
    [
        (lambda: rb.fore(0.0), "wr"),
        (lambda: rb.fore(-5.0), "wr"),
        (lambda: rb.fore(np.nan), "wr"),
        (lambda: rb.fore(100.0, gamma=1.5), "gamma"),
        (lambda: rb.clegg(gamma=-1.01), "gamma"),
        (lambda: rb.sore(100.0, 0.0), "beta"),
        (lambda: rb.sore(-1.0, 0.7), "wr"),
        (lambda: rb.cglp(160.0, 0.0, 9420.0, 0.5), "wr"),
        (lambda: rb.cglp(160.0, 172.0, -1.0, 0.5), "wf"),
        (lambda: rb.cglp(0.0, 172.0, 9420.0, 0.5), "wra"),
        (lambda: rb.cglp(160.0, 172.0, 9420.0, np.inf), "gamma"),
        (lambda: rb.lead(0.0, 10.0), "wd"),
        (lambda: rb.lead(10.0, 0.0), "wt"),
        (lambda: rb.pi(0.0, 10.0), "K"),
        (lambda: rb.pi(1.0, -10.0), "wi"),
        (lambda: rb.pi_ci(1.0, 10.0, 1.5), "p_reset"),
        (lambda: rb.cglp_pid(np.nan, 94, 530, 1680, 160, 172, 9420, 0.5), "K"),
        (lambda: rb.cglp_pid(6e5, 94, 530, 1680, 160, 172, 9420, 2.0), "gamma"),
        (lambda: rb.ResetSystem([[0.0]], [1.0], [1.0], 0.0, [2.0]), "A_rho"),
        (lambda: rb.ResetSystem(np.eye(2), [1.0, 0.0], [1.0, 0.0], 0.0, [[0.0, 1.0], [0.0, 1.0]]), "A_rho"),
        (lambda: rb.ResetSystem(np.eye(2), [1.0, 0.0], [1.0, 0.0], 0.0, [0.5]), "A_rho"),
        (lambda: rb.ss(np.ones((2, 3)), [1.0, 0.0], [1.0, 0.0]), "A"),
        (lambda: rb.ss([[np.inf]], [1.0], [1.0]), "A"),
        (lambda: rb.ss([[1.0]], [np.nan], [1.0]), "B"),
        (lambda: rb.ss([[1.0]], [1.0], [1.0], np.nan), "D"),
        (lambda: rb.ss(np.zeros((2, 2), dtype=complex) + 1j, [1.0, 0.0], [1.0, 0.0]), "A"),
        (lambda: rb.tf([], [1.0, 1.0]), "num"),
        (lambda: rb.tf([1.0], [0.0]), "den"),
        (lambda: rb.tf([1.0, 2.0, 3.0], [1.0, 1.0]), "num"),
        (lambda: rb.Quantizer(0.0), "q"),
        (lambda: rb.Quantizer(-1e-9), "q"),
        (lambda: rb.Quantizer(np.nan), "q"),
        (lambda: rb.Quantizer.from_range(-1.0, 9), "range"),
        (lambda: rb.ResetBand(-1e-6), "delta"),
        (lambda: rb.ResetBand(np.nan), "delta"),
        (lambda: rb.Sine(1e-3, 0.0), "omega"),
        (lambda: rb.Sine(np.inf, 10.0), "amplitude"),
        (lambda: rb.MultiSine([]), "components"),
        (lambda: rb.Sampled([]), "reference samples"),
        (lambda: rb.Sampled([[1.0, 2.0]]), "reference samples"),
        (lambda: rb.Sampled([1.0, np.nan]), "reference samples"),
        (lambda: rb.Loop(MASS.plant, MASS.controller, 0.0), "fs"),
        (lambda: rb.Loop(MASS.plant, MASS.controller, -1e4), "fs"),
        (lambda: rb.Loop(rb.tf([1.0, 0.0], [1.0, 1.0]), MASS.controller, 1e4), "plant"),
        (lambda: rb.Loop(rb.tf([2.0], [1.0]), MASS.controller, 1e4), "plant"),
        (lambda: rb.Loop(MASS.plant, MASS.controller, 1e4, quantizer=1e-6), "quantizer"),  # type: ignore[arg-type]
        (lambda: rb.Loop(MASS.plant, MASS.controller, 1e4, seed=-1), "seed"),
        (lambda: rb.Loop(MASS.plant, MASS.controller, 1e4, noise_std=np.nan), "noise_std"),
        (lambda: rb.Loop(MASS.plant, MASS.controller, 1e4, divergence_bound=0.0), "divergence_bound"),
        (lambda: rb.Loop(MASS.plant, "PID", 1e4), "system"),
        (lambda: MASS.loop().simulate(rb.Sine(1e-3, 10.0), duration=0.0), "duration"),
        (lambda: MASS.loop().simulate(rb.Sine(1e-3, 10.0), duration=np.nan), "duration"),
        (lambda: MASS.loop().simulate("sine", duration=1.0), "reference"),  # type: ignore[arg-type]
        (lambda: MASS.loop().simulate(rb.Sine(1e-3, 10.0), duration=1e7), "duration"),
        (lambda: MASS.loop().s_sigma([10.0], amplitude=0.0), "amplitude"),
        (lambda: MASS.loop().s_sigma([10.0], amplitude=1e-3, periods=0), "periods"),
        (lambda: MASS.loop().with_(gain=2.0), "changes"),
    ],
)
def test_bad_input_names_the_parameter(build, name: str) -> None:
    with pytest.raises(rb.InvalidParameterError, match=rf"invalid {name} = "):
        build()


def test_controller_pole_above_nyquist_warns() -> None:
    with pytest.warns(TustinWarpingWarning, match=r"Nyquist frequency"):
        rb.Loop(MASS.plant, rb.series(MASS.controller, rb.lead(1e3, 5e4)), 1e4)


def test_paper_loops_do_not_warn() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        MASS.loop()
        rb.examples.stage().loop()


def test_a_rust_panic_becomes_a_resetband_error_and_python_lives_on() -> None:
    with pytest.raises(rb.ResetbandError, match=r"internal error in the Rust core.*boom"):
        _core._panic("boom")
    assert MASS.loop().simulate(rb.Sine(5e-3, 50.0), 0.01).y.size == 100


def test_same_inputs_give_bit_identical_results() -> None:
    lp = MASS.loop(noise_std=1e-6, seed=11)
    a = lp.simulate(rb.Sine(5e-3, 63.0), 0.5)
    b = lp.simulate(rb.Sine(5e-3, 63.0), 0.5)
    for field in ("y", "y_q", "u", "reset"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    s1 = lp.s_sigma([20.0, 50.0, 63.0], 5e-3)
    s2 = lp.s_sigma([63.0, 50.0, 20.0], 5e-3)
    np.testing.assert_array_equal(s1.s, s2.s[::-1])


def test_results_and_specs_pickle() -> None:
    lp = MASS.loop(reset=rb.Schedule([(0.0, rb.ZeroCrossing()), (0.2, rb.ResetBand(2e-5))]), noise_std=1e-7)
    res = lp.simulate(rb.Sine(5e-3, 50.0), 0.3)
    for obj in (lp, res, lp.s_sigma([50.0], 5e-3), MASS, rb.Quantizer(1e-6, "floor"), rb.MultiSine([(1e-3, 10.0)])):
        clone = pickle.loads(pickle.dumps(obj))
        assert type(clone) is type(obj)
    again = pickle.loads(pickle.dumps(lp)).simulate(rb.Sine(5e-3, 50.0), 0.3)
    np.testing.assert_array_equal(again.u, res.u)
    err = pickle.loads(pickle.dumps(rb.InvalidParameterError("invalid q = 0: must be > 0")))
    assert isinstance(err, ValueError)


def test_concurrent_threads_get_correct_results() -> None:
    omegas = [20.0, 35.0, 50.0, 63.0, 80.0, 100.0]
    lp = MASS.loop()
    serial = [lp.simulate(rb.Sine(5e-3, w), 0.5).u for w in omegas]
    out: dict[int, np.ndarray] = {}

    def work(i: int) -> None:
        out[i] = lp.simulate(rb.Sine(5e-3, omegas[i]), 0.5).u

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(omegas))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i, u in enumerate(serial):
        np.testing.assert_array_equal(out[i], u)


def test_ctrl_c_stops_a_long_simulation_within_a_second() -> None:
    lp = MASS.loop()
    fired: list[float] = []

    def interrupt() -> None:
        fired.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(0.3, interrupt)
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        lp.simulate(rb.Sine(5e-3, 50.0), duration=3e4, record=False)  # 3e8 samples, several seconds
    assert time.perf_counter() - fired[0] < 1.0


finite_or_not = st.floats(allow_nan=True, allow_infinity=True)


@settings(max_examples=300, deadline=None)
@given(
    q=finite_or_not,
    delta=finite_or_not,
    fs=finite_or_not,
    omega=finite_or_not,
    gamma=finite_or_not,
    wr=finite_or_not,
    amplitude=finite_or_not,
)
def test_arbitrary_floats_give_a_result_or_a_clean_error(q, delta, fs, omega, gamma, wr, amplitude) -> None:
    try:
        ctrl = rb.series(rb.fore(wr, gamma), rb.pi(1e3, 10.0))
        lp = rb.Loop(rb.tf([1.0], [1.0, 1.0]), ctrl, fs, quantizer=rb.Quantizer(q), reset=rb.ResetBand(delta))
        steps = fs * 0.01
        if not 1 <= steps <= 2e4:
            return
        res = lp.simulate(rb.Sine(amplitude, omega), 0.01)
        assert np.all(np.isfinite(res.y))
    except (rb.InvalidParameterError, rb.DivergenceError):
        pass
    except (TustinWarpingWarning, UnitsWarning):  # warnings are errors here: a clean, named outcome too
        pass


# --- issue 18: every bad value named, nothing silent ------------------------------------------------------------
def _scenarios(**extra: object) -> rb.SweepResult:
    return rb.sweep_scenarios(MASS.loop(), [{"omega": 50.0, "amplitude": 1e-3, **extra}])


@pytest.mark.parametrize(
    ("build", "name", "allowed"),
    [
        (lambda: rb.sore(1e160, 0.7), "wr", r"in \[1e-12, 1e\+12\] rad/s"),
        (lambda: rb.lead2(1e-200, 100.0), "wr", r"in \[1e-12, 1e\+12\] rad/s"),
        (lambda: rb.fore(10**400), "wr", "must be a finite number"),
        (lambda: rb.sore(100.0, 1e300), "beta", r"in \[1e-06, 1e\+06\]"),
        (lambda: rb.pi(1e300, 1e300), "K", r"in \[-1e\+100, 1e\+100\]"),
        (lambda: rb.pi_ci(1e300, 1e300, 0.5), "K", r"in \[-1e\+100, 1e\+100\]"),
        (lambda: rb.lead(1e-300, 1e300), "wd", r"in \[1e-12, 1e\+12\] rad/s"),
        (lambda: rb.cglp(1.0, 1e-300, 1e300, 0.5), "wr", r"in \[1e-12, 1e\+12\] rad/s"),
        (lambda: rb.tf([1e10], [1e-300, 1.0]), "den", "leading coefficient is too small"),
        (lambda: rb.series(*[rb.pi(1e100, 1.0)] * 4), "blocks", "gains overflow"),
        (lambda: MASS.loop().simulate(rb.Sine(1e-3, 50.0), 1e305), "duration", "at most 1e\\+05 s"),
        (lambda: MASS.loop().simulate(rb.Sine(1e-3, 50.0), 0.1, window_start=np.nan), "window_start", "finite"),
        (lambda: MASS.loop().s_sigma([50.0], 1e-3, periods=1e308), "periods", "longer than the longest run"),
        (lambda: MASS.loop().s_sigma([50.0], 1e-3, settle=1e300), "settle", "at most the longest run"),
        (
            lambda: rb.Schedule([(0.0, rb.ZeroCrossing()), (1e300, rb.ResetBand(1e-5))]),
            "reset switching time",
            r"in \[0, 1e\+09\]",
        ),
        (lambda: MASS.loop().simulate(None, 0.1), "reference", "must be a Sine, a MultiSine or an array"),
        (lambda: MASS.loop().s_sigma([1e-3, 50.0], 1e-3), "omega", "later than the longest run 100000 s"),
        (lambda: rb.sweep(MASS.loop(), omega=[1e-3], amplitude=1e-3), "omega", "later than the longest run"),
        (lambda: MASS.loop().simulate(rb.Sine(1.8e302, 50.0), 0.1), "reference", r"at most 1e\+100 m"),
        (lambda: MASS.loop().simulate(rb.Sine(1e200, 50.0), 0.1), "reference", r"at most 1e\+100 m"),
        (lambda: MASS.loop().s_sigma([50.0], 1e200), "amplitude", r"at most 1e\+100 m"),
        (lambda: rb.sweep(MASS.loop(), omega=50.0, amplitude=1e200), "amplitude", r"at most 1e\+100 m"),
        (lambda: rb.Quantizer(1e-10).apply([1e300]), "x", "overflows for q = 1e-10 m"),
        (
            lambda: rb.Loop(MASS.plant, MASS.controller, 1e4, quantizer=rb.Quantizer(1e-306)).simulate(
                rb.Sine(1.0, 50.0), 0.1
            ),
            "reference",
            "cannot quantize signals up to the divergence bound",
        ),
        (lambda: _scenarios(noise_std=True), "scenarios[0] noise_std", "must be a finite number >= 0"),
        (lambda: _scenarios(loop=0), "scenarios[0] loop", "must be a resetband.Loop"),
        (lambda: rb.Loop(rb.ss(-np.eye(17), np.ones(17), np.ones(17)), MASS.controller, 1e4), "plant", "at most 16"),
        (lambda: rb.Loop(MASS.plant, rb.series(*[rb.fore(100.0)] * 17), 1e4), "controller", "at most 16"),
    ],
)
def test_overflowing_or_absurd_values_name_the_parameter_and_its_range(build, name: str, allowed: str) -> None:
    with pytest.raises(rb.InvalidParameterError, match=rf"^invalid {re.escape(name)} = .*: .*{allowed}"):
        build()


def test_a_window_start_after_the_run_is_the_last_sample() -> None:
    res = MASS.loop().simulate(rb.Sine(1e-3, 50.0), 0.01, window_start=1e308)
    assert res.window_start == pytest.approx(0.0099)


def test_amplitude_1e100_gives_finite_metrics() -> None:
    m = MASS.loop().simulate(rb.Sine(1e100, 50.0), 0.1).metrics
    assert all(np.isfinite(v) for v in m.values())


def test_a_saturated_quantizer_clamps_values_whose_levels_overflow() -> None:
    out = rb.Quantizer(1e-10, saturation=(-1.0, 1.0)).apply([1e300, -1e300, 0.3])
    np.testing.assert_array_equal(out, [1.0, -1.0, 0.3])


def test_repeated_sweep_axis_values_are_simulated_once() -> None:
    res = rb.sweep(MASS.loop(), omega=[50.0, 63.0, 50.0], amplitude=5e-3, delta=[2e-5, 2e-5])
    assert res.attrs["n_scenarios"] == 2
    assert res.shape == (3, 2)
    np.testing.assert_array_equal(res["s"][0], res["s"][2])
    np.testing.assert_array_equal(res["s"][:, 0], res["s"][:, 1])
    alone = MASS.loop(reset=rb.ResetBand(2e-5)).s_sigma([50.0, 63.0], 5e-3)
    np.testing.assert_array_equal(res["s"][:2, 0], alone.s)


def test_the_order_limit_is_checked_before_the_plant_is_converted(monkeypatch: pytest.MonkeyPatch) -> None:
    import control

    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("the order-3000 plant was converted to a state space")

    monkeypatch.setattr(rb.loop, "as_plant", never)
    big = control.tf([1.0], np.poly(-np.linspace(1.0, 2.0, 3000)))
    with pytest.raises(rb.InvalidParameterError, match=r"invalid plant = 'a system of order 3000': .* at most 16"):
        rb.Loop(big, MASS.controller, 1e4)


def test_the_largest_orders_the_limits_allow_simulate() -> None:
    plant = rb.ss(-np.eye(8) * 10.0, np.ones(8), np.ones(8) / 8)
    ctrl = rb.series(*[rb.lead(10.0, 10.5)] * 15, rb.pi(1.0, 1.0))
    assert ctrl.order == 16
    res = rb.Loop(plant, ctrl, 1e3).simulate(rb.Sine(1e-3, 5.0), 0.1)
    assert np.all(np.isfinite(res.y))


# --- tune_delta mesh parameters ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "name", "allowed"),
    [
        ({"guard": 1e6}, "guard", r"in \[0, 10\]"),
        ({"guard": 6.0}, "guard", "at most 1000: lower guard or raise rtol"),
        ({"n_grid": 10**6}, "n_grid", r"integer in \[3, 1000\]"),
        ({"n_refine": 10**6}, "n_refine", r"integer in \[1, 100\]"),
        ({"rtol": 1e-6}, "rtol", r"in \[1e-05, 0.5\]"),
        ({"periods": 1e-9}, "periods", r"in \[1, inf\]"),
        ({"verify_periods": 0.5}, "verify_periods", r"in \[1, inf\]"),
        ({"periods": 1e7, "verify_periods": 2.0}, "periods", "more than 100000 s"),
        ({"bounds": (0.0, 1e300)}, "bounds", "hi must be at most"),
    ],
)
def test_tune_delta_mesh_parameters_are_capped(kwargs: dict[str, object], name: str, allowed: str) -> None:
    t0 = time.perf_counter()
    with pytest.raises(rb.InvalidParameterError, match=rf"^invalid {name} = .*{allowed}"):
        rb.tune_delta(MASS.loop(), rb.Sine(5e-3, 50.0), **{"periods": 2, **kwargs})  # type: ignore[arg-type]
    assert time.perf_counter() - t0 < 10


# --- bounded memory -----------------------------------------------------------------------------------------------
def _peak_bytes(work) -> int:  # type: ignore[no-untyped-def]
    """Peak of numpy's and Python's traced allocations while ``work()`` runs, above what was allocated before."""
    import gc
    import tracemalloc

    gc.collect()
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        work()
        return tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()


def test_pseudo_sensitivity_of_many_frequencies_is_computed_in_blocks() -> None:
    w = np.geomspace(1.0, 1e4, 10_000)
    peak = _peak_bytes(lambda: rb.pseudo_sensitivity(MASS.plant, MASS.controller, w))
    assert peak < 250e6  # the unblocked wave alone is 10_000 x 2048 complex = 328 MB


def test_pseudo_sensitivity_in_blocks_equals_one_block(monkeypatch: pytest.MonkeyPatch) -> None:
    w = np.geomspace(1.0, 1e4, 301)
    whole = rb.pseudo_sensitivity(MASS.plant, MASS.controller, w).peak
    monkeypatch.setattr(rb.pseudo, "PEAK_BLOCK", 2048 * 7)  # blocks of 7 rows
    np.testing.assert_allclose(rb.pseudo_sensitivity(MASS.plant, MASS.controller, w).peak, whole, rtol=1e-14)


def test_quantizer_apply_on_float32_stays_within_its_output_and_a_block() -> None:
    x = np.random.default_rng(3).normal(scale=1e-3, size=10_000_000).astype(np.float32)
    quant = rb.Quantizer(1e-6)
    out: list[np.ndarray] = []
    peak = _peak_bytes(lambda: out.append(quant.apply(x)))
    assert peak < 3 * x.nbytes  # the float64 result is 2 x x.nbytes; before: 6 x plus the core's copy
    sample = x[::1000].astype(np.float64)
    np.testing.assert_array_equal(out[0][::1000], 1e-6 * np.rint(sample / 1e-6))


# --- fuzz at the new boundaries ----------------------------------------------------------------------------------
wild_numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.sampled_from([0.0, -0.0, 1e-300, 1e-200, 1e-12, 1.0, 1e12, 1e100, -1e100, 1e160, 1e300, 1.8e308]),
)
ELEMENTS = {
    rb.clegg: 1,
    rb.fore: 2,
    rb.sore: 3,
    rb.lead: 2,
    rb.lead2: 3,
    rb.pi: 2,
    rb.pi_ci: 3,
    rb.cglp: 4,
    rb.cglp2: 6,
    rb.cglp_pid: 8,
}
plausible_or_wild = st.one_of(wild_numbers, st.floats(min_value=1e-3, max_value=1e3))
LONGEST_FUZZ_RUN = 20_000  # samples: MAX_STEPS while fuzzing, so that every accepted run is short


def result_or_named_error(call, prefix: str = "invalid "):  # type: ignore[no-untyped-def]
    """``call()``, or None when it raised an InvalidParameterError whose message starts with ``prefix`` (the
    parameter's name); any other exception fails the test. Warnings (unit slips, divergence) are not the point."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return call()
    except rb.InvalidParameterError as exc:
        if not str(exc).startswith(prefix) or "\n" in str(exc):
            raise AssertionError(f"an error that does not name the parameter on one line: {exc!r}") from exc
        return None


@settings(max_examples=500, deadline=None)
@given(data=st.data(), element=st.sampled_from(list(ELEMENTS)))
def test_fuzz_elements_build_finite_matrices_or_name_a_parameter(data: st.DataObject, element) -> None:  # type: ignore[no-untyped-def]
    args = data.draw(st.lists(wild_numbers, min_size=ELEMENTS[element], max_size=ELEMENTS[element]))
    system = result_or_named_error(lambda: element(*args))
    if system is not None:
        for m in (system.A, system.B, system.C, np.array([system.D]), system.A_rho):
            assert np.all(np.isfinite(m))


@settings(max_examples=300, deadline=None)
@given(
    amplitude=plausible_or_wild,
    omega=plausible_or_wild,
    duration=plausible_or_wild,
    window_start=st.one_of(st.none(), plausible_or_wild),
    periods=plausible_or_wild,
    settle=st.one_of(st.none(), plausible_or_wild),
)
def test_fuzz_simulate_and_s_sigma_give_finite_metrics_or_name_a_parameter(
    amplitude, omega, duration, window_start, periods, settle
) -> None:  # type: ignore[no-untyped-def]
    from unittest import mock

    lp = MASS.loop()
    with mock.patch.object(rb.loop, "MAX_STEPS", LONGEST_FUZZ_RUN):
        run = result_or_named_error(
            lambda: lp.simulate(rb.Sine(amplitude, omega), duration, record=False, window_start=window_start)
        )
        curve = result_or_named_error(lambda: lp.s_sigma([omega], amplitude, periods=periods, settle=settle))
    if run is not None:
        assert all(np.isfinite(v) for v in run.metrics.values())
    if curve is not None:
        assert np.all(np.isfinite(curve.s))


@settings(max_examples=300, deadline=None)
@given(
    q=wild_numbers,
    x=st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=8),
    mode=st.sampled_from(["round", "floor", "ceil", "trunc"]),
    saturated=st.booleans(),
)
def test_fuzz_quantizer_gives_finite_levels_or_names_a_parameter(q, x: list[float], mode: str, saturated: bool) -> None:  # type: ignore[no-untyped-def]
    quant = result_or_named_error(lambda: rb.Quantizer(q, mode, (-1.0, 1.0) if saturated else None))  # type: ignore[arg-type]
    out = None if quant is None else result_or_named_error(lambda: quant.apply(np.array(x, dtype=float)))
    if out is not None:
        assert np.all(np.isfinite(out))
        assert out.shape == (len(x),)


@settings(max_examples=500, deadline=None)
@given(text=st.text())
def test_fuzz_markdown_text_is_one_line_without_markup(text: str) -> None:
    from resetband.units import markdown_text

    out = markdown_text(text)
    assert not any(c in out for c in "\n\r<>")
    assert not any(ord(c) < 32 for c in out)
    for i, c in enumerate(out):
        if c in "[]`":
            assert out[i - 1] == "\\"


toml_leaves = st.one_of(wild_numbers, st.booleans(), st.text(max_size=8))
toml_values = st.recursive(
    toml_leaves,
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=4), children, max_size=3),
    max_leaves=12,
)
CONFIG_KEYS = [
    ("sampling", "fs"),
    ("plant", "num"),
    ("plant", "den"),
    ("controller", "K"),
    ("controller", "wf"),
    ("controller", "gamma"),
    ("controller", "type"),
    ("encoder", "bits"),
    ("encoder", "range"),
    ("encoder", "saturation"),
    ("reference", "amplitude"),
    ("reference", "frequency_hz"),
    ("reference", "csv"),
    ("noise", "seed"),
    ("tuning", "safety_factor"),
    ("", "name"),
]


@settings(max_examples=300, deadline=None)
@given(key=st.sampled_from(CONFIG_KEYS), value=toml_values)
def test_fuzz_config_values_give_a_config_or_one_config_error(key: tuple[str, str], value: object) -> None:
    import tomllib

    from resetband.config import TuneConfig, parse_config

    doc = tomllib.loads((Path(__file__).resolve().parents[1] / "examples" / "mass.toml").read_text())
    section, name = key
    (doc.setdefault(section, {}) if section else doc)[name] = value
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cfg = result_or_named_error(lambda: parse_config(doc, Path(__file__).parent, source="fuzz.toml"), "fuzz.toml: ")
    assert cfg is None or isinstance(cfg, TuneConfig)


scenario_values = st.one_of(
    wild_numbers, st.none(), st.booleans(), st.text(max_size=4), st.lists(st.floats(), max_size=2), st.just(MASS.loop())
)


@settings(max_examples=200, deadline=None)
@given(
    scenario=st.dictionaries(
        st.sampled_from(["omega", "amplitude", "delta", "q", "noise_std", "seed", "loop", "duration", "periods"]),
        scenario_values,
        max_size=5,
    )
)
def test_fuzz_sweep_scenarios_give_metrics_or_name_a_parameter(scenario: dict[str, object]) -> None:
    from unittest import mock

    sc = {"omega": 50.0, "amplitude": 1e-3, **scenario}
    with mock.patch.object(rb.loop, "MAX_STEPS", LONGEST_FUZZ_RUN):
        res = result_or_named_error(lambda: rb.sweep_scenarios(MASS.loop(), [sc]))
    assert res is None or res["diverged"][0] or np.isfinite(res["s"][0])


@settings(max_examples=300, deadline=None)
@given(
    guard=wild_numbers,
    rtol=wild_numbers,
    n_grid=st.one_of(st.integers(min_value=-5, max_value=10**7), wild_numbers),
    periods=wild_numbers,
    bounds=st.one_of(st.none(), st.tuples(wild_numbers, wild_numbers)),
)
def test_fuzz_tune_delta_caps_its_mesh_before_simulating(guard, rtol, n_grid, periods, bounds) -> None:  # type: ignore[no-untyped-def]
    from unittest import mock

    class Reached(Exception):
        """The arguments passed the checks: the search's first simulation was asked for."""

    def first_simulation(specs: object, early: object = None) -> None:
        raise Reached

    kwargs = {"guard": guard, "rtol": rtol, "n_grid": n_grid, "periods": periods, "bounds": bounds}
    with mock.patch.object(search_setup, "run_scenarios", first_simulation):
        try:
            result_or_named_error(lambda: rb.tune_delta(MASS.loop(), rb.Sine(5e-3, 50.0), **kwargs))  # type: ignore[arg-type]
            return
        except Reached:
            pass
    limits = search.TUNE_LIMITS
    assert 0 <= guard <= limits["guard"]
    assert limits["rtol"][0] <= rtol <= limits["rtol"][1]
    assert guard / rtol <= limits["mesh"]
    assert 3 <= n_grid <= limits["n_grid"]
    assert periods >= 1


# --- the interpreter never dies: allocation failures, panics, thread counts --------------------------------------
def _run_python(code: str, env: dict[str, str] | None = None, limit_bytes: int | None = None):  # type: ignore[no-untyped-def]
    """Runs ``code`` in a fresh interpreter (address space limited to ``limit_bytes``) and returns the result."""
    import resource
    import subprocess
    import sys

    def limit() -> None:
        if limit_bytes is not None:
            resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))

    env = {**os.environ, "MPLBACKEND": "Agg", "RUST_BACKTRACE": "0", **(env or {})}
    return subprocess.run(
        [sys.executable, "-W", "default", "-c", code], capture_output=True, text=True, timeout=300, env=env,
        preexec_fn=limit,
    )  # fmt: skip


def test_a_trajectory_too_large_for_memory_is_a_memory_error_not_an_abort() -> None:
    code = (
        "import resetband as rb\n"
        "try:\n"
        "    rb.examples.mass().loop().simulate(rb.Sine(5e-3, 50.0), 3000.0)\n"
        "except MemoryError as exc:\n"
        "    print('MemoryError:', exc)\n"
        "print('alive', rb.examples.mass().loop().simulate(rb.Sine(5e-3, 50.0), 0.01).y.size)\n"
    )
    run = _run_python(code, limit_bytes=1_500_000_000)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "MemoryError: out of memory allocating a trajectory of 30000000 samples" in run.stdout
    assert "alive 100" in run.stdout


def test_a_panic_while_holding_the_gil_is_a_resetband_error() -> None:
    for detached in (True, False):
        with pytest.raises(rb.ResetbandError, match=r"internal error in the Rust core.*boom") as info:
            _core._panic("boom", detached)
        assert isinstance(info.value, Exception)
    assert MASS.loop().simulate(rb.Sine(5e-3, 50.0), 0.01).y.size == 100


def test_the_order_limits_are_the_cores() -> None:
    # one plant limit for Loop, fit (resetband.plant) and the core's kernels
    assert rb.loop.MAX_PLANT_ORDER == rb.plant.MAX_PLANT_ORDER == _core.MAX_PLANT_ORDER == 16
    assert rb.loop.MAX_CONTROLLER_ORDER == _core.MAX_CONTROLLER_ORDER == 16


SWEEP_CODE = (
    "import time, numpy as np, resetband as rb\n"
    "t0 = time.perf_counter()\n"
    "w = np.geomspace(20.0, 300.0, 24)\n"
    "res = rb.sweep(rb.examples.mass().loop(), omega=w, amplitude=5e-3, delta=[0.0, 2e-5])\n"
    "print('elapsed', time.perf_counter() - t0)\n"
    "print('s', res['s'].tobytes().hex())\n"
)


@pytest.mark.parametrize("threads", ["100000", "1", "lots"])
def test_rayon_num_threads_is_clamped_to_the_cores_with_one_warning_and_results_are_bit_identical(
    threads: str,
) -> None:
    here = rb.sweep(MASS.loop(), omega=np.geomspace(20.0, 300.0, 24), amplitude=5e-3, delta=[0.0, 2e-5])
    run = _run_python(SWEEP_CODE + "rb.sweep(rb.examples.mass().loop(), omega=50.0, amplitude=5e-3)\n",
                      env={"RAYON_NUM_THREADS": threads})  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    out = dict(line.split(" ", 1) for line in run.stdout.splitlines())
    assert bytes.fromhex(out["s"]) == here["s"].tobytes()
    assert float(out["elapsed"]) < 30
    warned = run.stderr.count("RuntimeWarning")
    if threads == "1" or (threads == "100000" and (os.cpu_count() or 1) >= 100000):
        assert warned == 0
    else:
        assert warned == 1  # once per process, not per sweep
        assert "RAYON_NUM_THREADS = " in run.stderr
        assert threads in run.stderr
