"""Nothing computed twice in one call, figures no larger than they show, per-section timings: checked by counting
calls and against brute-force values, never by timing."""

from __future__ import annotations

import argparse
from unittest import mock

import numpy as np
import pytest
import scipy.linalg

import resetband as rb
from resetband import study, systems, tune
from resetband._drawing import MAX_DRAWN, envelope
from resetband._memo import Memo, value_key
from resetband.loop import TustinWarpingWarning

MASS = rb.examples.mass()


def _counting(target: object, name: str) -> tuple[mock._patch, list[int]]:  # type: ignore[type-arg]
    calls = [0]
    original = getattr(target, name)

    def counted(*args, **kwargs):  # type: ignore[no-untyped-def]
        calls[0] += 1
        return original(*args, **kwargs)

    return mock.patch.object(target, name, counted), calls


# --- value-keyed caches ------------------------------------------------------------------------------------------
def test_value_key_is_equal_for_equal_arrays_and_differs_for_different_ones() -> None:
    a = np.array([[1.0, 2.0], [3.0, 4.0]])
    assert value_key(a, 1.5) == value_key(a.copy(), 1.5)
    assert value_key(a, 1.5) != value_key(a.T.copy(), 1.5)
    assert value_key(a) != value_key(a.reshape(4))


def test_memo_computes_once_per_key_forgets_the_oldest_and_never_remembers_a_failure() -> None:
    memo, calls = Memo(size=2), []

    def compute(x: int) -> int:
        calls.append(x)
        return x * x

    assert [memo.get(k, lambda k=k: compute(k)) for k in (1, 1, 2, 1, 3, 2)] == [1, 1, 4, 1, 9, 4]
    assert calls == [1, 2, 3, 2]  # 2 was the least recently used when 3 came in

    def failing() -> int:
        raise ValueError("no")

    for _ in range(2):
        with pytest.raises(ValueError, match="no"):
            memo.get(7, failing)


def test_an_observer_trigger_solves_its_riccati_equation_once_for_many_loops_and_equal_models() -> None:
    obs = rb.kalman_observer(MASS.plant, MASS.fs, process_std=0.37)
    twin = rb.kalman_observer(rb.ss(MASS.plant.A.copy(), MASS.plant.B, MASS.plant.C, 0.0), MASS.fs, process_std=0.37)
    patch, calls = _counting(scipy.linalg, "solve_discrete_are")
    with patch:
        laws = [rb.ObserverTrigger(rb.ResetBand(d), o) for d in (1e-6, 2e-6, 3e-6) for o in (obs, twin)]
        loops = [MASS.loop(reset=law) for law in laws]
        wires = [lp.reset.wire(lp) for lp in loops]
    assert calls[0] == 1
    # the cached gain is the Riccati solution computed here independently
    a, b, c = obs.discrete()
    var = MASS.quantizer.q**2 / 12
    p = var * scipy.linalg.solve_discrete_are(a.T, c[:, None], (0.37**2 / var) * np.outer(b, b), np.ones((1, 1)))
    expected = (a @ p @ c) / (c @ p @ c + var)
    for w in wires:
        np.testing.assert_allclose(w[0][6][1], expected, rtol=1e-12)


def test_a_new_noise_level_is_a_new_kalman_gain() -> None:
    obs = rb.kalman_observer(MASS.plant, MASS.fs, process_std=0.41)
    g1, g2 = obs.kalman_gain(1e-16), obs.kalman_gain(4e-16)
    assert not np.allclose(g1, g2)
    g1[:] = 0.0  # callers get their own copy
    assert np.all(obs.kalman_gain(1e-16) != 0.0)


def test_loop_with_checks_the_controller_zeros_once_per_distinct_controller() -> None:
    lp = MASS.loop()
    c = lp.controller
    ctrl = rb.ResetSystem(c.A * 1.0001, c.B, c.C, c.D, c.A_rho)
    patch, calls = _counting(systems.StateSpace, "zeros")
    with patch:
        for d in np.linspace(1e-6, 2e-5, 20):
            lp.with_(reset=rb.ResetBand(float(d)), controller=ctrl)
    assert calls[0] == 1


def test_a_controller_zero_above_nyquist_still_warns_on_every_loop() -> None:
    ctrl = rb.cglp_pid(K=1.0, wi=10.0, wd=100.0, wt=1e6, wra=50.0, wr=60.0, wf=1e3, gamma=0.0)
    for _ in range(2):
        with pytest.warns(TustinWarpingWarning, match="above the Nyquist frequency"):
            rb.Loop(MASS.plant, ctrl, 1e3)


# --- figures -----------------------------------------------------------------------------------------------------
def test_a_short_trace_is_drawn_as_it_is() -> None:
    t = np.arange(MAX_DRAWN, dtype=float)
    y = np.sin(t)
    tt, yy = envelope(t, y)
    assert tt is t
    assert yy is y


def test_a_long_trace_keeps_every_bins_minimum_and_maximum_in_time_order(rng: np.random.Generator) -> None:
    n = 100_003
    t = np.arange(n) / 1e4
    y = rng.standard_normal(n)
    y[54_321] = 9.0
    tt, yy = envelope(t, y, 1000)
    assert tt.size <= 1000
    assert np.all(np.diff(tt) > 0)
    np.testing.assert_array_equal(yy, y[np.searchsorted(t, tt)])  # kept samples are samples
    size = -(-n // 500)
    for b in range(0, n, size):  # brute force: every bin's extremes are kept
        seg = y[b : b + size]
        assert seg.max() in yy[(tt >= t[b]) & (tt <= t[min(b + size, n) - 1])]
        assert seg.min() in yy[(tt >= t[b]) & (tt <= t[min(b + size, n) - 1])]
    assert yy.max() == 9.0


def test_a_long_time_response_is_drawn_with_at_most_max_drawn_points_and_its_peak() -> None:
    res = MASS.loop().simulate(rb.Sine(5e-3, 50.0), 1.0)
    assert res.t.size > MAX_DRAWN
    cp = res.plot()
    y = np.asarray(cp.lines["error"][0].get_ydata())
    assert y.size <= MAX_DRAWN
    assert np.max(np.abs(y)) == pytest.approx(np.max(np.abs(res.e)) * 1e6, rel=1e-12)
    import matplotlib.pyplot as plt

    plt.close(cp.figure)


# --- timings -----------------------------------------------------------------------------------------------------
def test_study_laps_add_up_per_section(tmp_path) -> None:  # type: ignore[no-untyped-def]
    st = study.Study(MASS, tmp_path, started=10.0)
    with mock.patch.object(study.time, "perf_counter", side_effect=[11.0, 13.5, 14.0]):
        st.lap("a")
        st.lap("b")
        st.lap("a")
    assert st.timings == {"a": 1.5, "b": 2.5}
    lines = st.timings_text().splitlines()
    assert lines[0].split()[:3] == ["a", "1.50", "s"]
    assert "37.5 %" in lines[0]


@pytest.mark.parametrize("module", [study, tune])
def test_study_and_tune_take_timings(module) -> None:  # type: ignore[no-untyped-def]
    parser = argparse.ArgumentParser()
    module.add_arguments(parser)
    argv = ["--timings"] if module is study else ["x.toml", "--timings"]
    assert parser.parse_args(argv).timings is True

