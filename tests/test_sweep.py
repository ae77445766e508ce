"""Sweeps: grids and scenario lists against single runs, labelled results, chunking, executors (threads,
processes, Dask), thread counts, Ctrl-C and the Python overhead per scenario."""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import pickle
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import resetband as rb
from resetband.sweep import FIELDS, SweepResult, sweep, sweep_scenarios

MASS = rb.examples.mass()
FS = MASS.fs
A = MASS.amplitude
#: A short noisy grid whose every field must survive chunking and executors bit for bit.
NOISY = {
    "omega": [30.0, 60.0, 120.0],
    "amplitude": A,
    "delta": [0.0, 10e-6, 20e-6],
    "noise_std": 2e-6,
    "seed": [1, 2],
    "duration": 0.3,
}


def assert_same(a: SweepResult, b: SweepResult) -> None:
    assert a.dims == b.dims
    for name in FIELDS:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def single_run(loop: rb.Loop, omega: float, duration: float, settle: float) -> dict[str, float]:
    return loop.simulate(rb.Sine(A, omega), duration, record=False, window_start=settle).metrics


# --- what a sweep computes ----------------------------------------------------------------------------------
def test_omega_grid_equals_loop_s_sigma_bit_for_bit() -> None:
    omega = np.array([20.0, 50.0, 100.0, 300.0])
    loop = MASS.loop()
    res = sweep(loop, omega=omega, amplitude=A)
    ref = loop.s_sigma(omega, A)
    assert res.dims == ("omega",)
    np.testing.assert_array_equal(res["s"], ref.s)
    np.testing.assert_array_equal(res["s_q"], ref.s_q)
    np.testing.assert_array_equal(res["resets_per_period"], ref.resets_per_period)
    assert not res["diverged"].any()


def test_every_grid_point_equals_the_single_run_with_those_parameters() -> None:
    loop = MASS.loop(noise_std=1e-6, seed=7)
    omega, delta, q = [40.0, 90.0], [0.0, 15e-6, 30e-6], [2e-6, 9.765625e-6]
    res = sweep(loop, omega=omega, amplitude=A, delta=delta, q=q, duration=0.5, settle=0.3)
    assert res.dims == ("omega", "delta", "q")
    assert res.shape == (2, 3, 2)
    for i, w in enumerate(omega):
        for j, d in enumerate(delta):
            for k, step in enumerate(q):
                one = loop.with_(reset=rb.ResetBand(d), quantizer=rb.Quantizer(step, MASS.quantizer.mode))
                m = single_run(one, w, 0.5, 0.3)
                assert res["s"][i, j, k] == m["max_abs_e"] / A
                assert res["s_q"][i, j, k] == m["max_abs_e_q"] / A
                assert res["rms"][i, j, k] == m["rms_e"]
                assert res["rms_q"][i, j, k] == m["rms_e_q"]
                assert res["resets_total"][i, j, k] == m["resets_total"]
                assert res["resets_window"][i, j, k] == m["resets_window"]


def test_scalars_are_fixed_coordinates_and_dimensions_follow_the_axis_order() -> None:
    res = sweep(MASS.loop(), delta=[0.0, 1e-5], amplitude=A, omega=[50.0, 80.0, 120.0], duration=0.2)
    assert res.dims == ("omega", "delta")
    assert res.sizes == {"omega": 3, "delta": 2}
    assert res.coords["amplitude"].ndim == 0
    assert res.coords["amplitude"] == A
    np.testing.assert_array_equal(res.coords["omega"], [50.0, 80.0, 120.0])
    for name in FIELDS:
        assert res[name].shape == (3, 2)
    assert res["diverged"].dtype == bool
    assert res.s is res["s"]


def test_q_sets_the_step_of_the_loops_mode_and_none_is_an_ideal_sensor() -> None:
    floor = rb.examples.mass(mode="floor")
    res = sweep(floor.loop(), omega=50.0, amplitude=A, q=[None, floor.quantizer.q])
    ideal = floor.loop(quantized=False).s_sigma([50.0], A)
    quantized = floor.loop().s_sigma([50.0], A)
    assert np.isnan(res.coords["q"][0])
    assert res["s"][0] == ideal.s[0]
    assert res["s"][1] == quantized.s[0]
    assert res.sel(q=None)["s"] == ideal.s[0]


def test_plant_spread_labelled_by_a_mapping() -> None:
    heavy = rb.tf([1.0 / 1.3], [1.0, 0.0, 0.0])
    res = sweep(MASS.loop(), omega=[40.0, 80.0], amplitude=A, plant={"1 kg": MASS.plant, "1.3 kg": heavy})
    assert res.dims == ("omega", "plant")
    assert res.coords["plant"].tolist() == ["1 kg", "1.3 kg"]
    ref = MASS.loop().with_(plant=heavy).s_sigma([40.0, 80.0], A)
    np.testing.assert_array_equal(res.sel(plant="1.3 kg")["s"], ref.s)


@pytest.mark.filterwarnings("ignore::resetband.units.UnitsWarning")  # the 6 mm band is wider than the 5 mm reference
def test_reset_axis_takes_laws_and_schedules() -> None:
    switch = rb.Schedule([(0.0, rb.ZeroCrossing()), (0.1, rb.ResetBand(6e-3))])
    laws = [rb.NoReset(), rb.ZeroCrossing(), switch]
    res = sweep(MASS.loop(), omega=50.0, amplitude=A, reset=laws, duration=0.3, settle=0.2)
    assert res.dims == ("reset",)
    for i, law in enumerate(laws):
        m = single_run(MASS.loop(reset=law), 50.0, 0.3, 0.2)
        assert res["resets_total"][i] == m["resets_total"]
        assert res["s"][i] == m["max_abs_e"] / A
    assert res["resets_total"][0] == 0
    assert res["resets_window"][2] == 0, "the band of 6 mm is wider than the error: no reset after 0.1 s"
    assert res.sel(reset=rb.ZeroCrossing())["resets_total"] == res["resets_total"][1]


def test_explicit_reference_is_normalized_by_its_peak() -> None:
    ref = rb.MultiSine([rb.Sine(A, 2 * np.pi * 5), rb.Sine(A / 3, 2 * np.pi * 25)])
    res = sweep(MASS.loop(), reference=ref, delta=[0.0, 20e-6], duration=0.6, settle=0.4)
    for j, d in enumerate([0.0, 20e-6]):
        m = MASS.loop(reset=rb.ResetBand(d)).simulate(ref, 0.6, record=False, window_start=0.4).metrics
        assert res["s"][j] == m["max_abs_e"] / (4 * A / 3)
        assert res["resets_per_period"][j] == pytest.approx(m["resets_window"] / (0.2 * 5))


def test_divergence_is_flagged_per_scenario_and_the_others_carry_on() -> None:
    unstable = rb.cglp_pid(K=-6e5, wi=94, wd=530, wt=1680, wra=160, wr=172, wf=9420, gamma=0.5)
    with pytest.warns(rb.DivergenceWarning, match="1 of 2 scenarios diverged.*controller="):
        res = sweep(MASS.loop(), omega=50.0, amplitude=A, controller=[MASS.controller, unstable], duration=2.0)
    assert res["diverged"].tolist() == [False, True]
    assert np.isnan(res["s"][1])
    assert np.isnan(res["rms"][1])
    assert 0 < res["diverged_at"][1] < 2.0
    assert np.isnan(res["diverged_at"][0])
    assert np.isfinite(res["s"][0])


def test_same_seed_same_noise_other_seed_other_noise() -> None:
    res = sweep(MASS.loop(), omega=50.0, amplitude=A, noise_std=2e-6, seed=[3, 3, 4], duration=0.3)
    assert res["rms_q"][0] == res["rms_q"][1]
    assert res["rms_q"][0] != res["rms_q"][2]


# --- the scenario list -----------------------------------------------------------------------------------
def test_scenario_list_equals_the_grid() -> None:
    grid = sweep(MASS.loop(), **NOISY)
    scenarios = [
        {"omega": w, "amplitude": A, "delta": d, "noise_std": 2e-6, "seed": s, "duration": 0.3}
        for w in NOISY["omega"]
        for d in NOISY["delta"]
        for s in NOISY["seed"]
    ]
    listed = sweep_scenarios(MASS.loop(), scenarios)
    assert listed.dims == ("scenario",)
    for name in FIELDS:
        np.testing.assert_array_equal(listed[name], grid[name].reshape(-1), err_msg=name)
    assert_same(listed, sweep(MASS.loop(), scenarios=scenarios))


def test_scenarios_may_differ_in_everything() -> None:
    slow = MASS.loop().with_(fs=5e3)
    ref = rb.Sine(A, 70.0)
    scenarios = [
        {"omega": 50.0, "amplitude": A},
        {"loop": slow, "omega": 50.0, "amplitude": A},
        {"reference": ref, "duration": 0.4, "settle": 0.25, "q": None},
        {"omega": 50.0, "amplitude": A, "reset": rb.NoReset(), "plant": rb.tf([0.5], [1.0, 0.0, 0.0])},
    ]
    res = sweep_scenarios(MASS.loop(), scenarios)
    assert res["s"][0] == MASS.loop().s_sigma([50.0], A).s[0]
    assert res["s"][1] == slow.s_sigma([50.0], A).s[0]
    m = MASS.loop(quantized=False).simulate(ref, 0.4, record=False, window_start=0.25).metrics
    assert res["s"][2] == m["max_abs_e"] / A
    assert res["resets_total"][3] == 0
    assert np.isnan(res.coords["omega"][2])
    assert np.isnan(res.coords["q"][2])
    assert res.coords["q"][0] == MASS.quantizer.q


# --- labelled results ------------------------------------------------------------------------------------
def test_sel_by_value_and_isel_by_position() -> None:
    res = sweep(MASS.loop(), omega=[30.0, 60.0, 90.0], amplitude=A, delta=[0.0, 1e-5], duration=0.2)
    one = res.sel(delta=1e-5)
    assert one.dims == ("omega",)
    assert one.coords["delta"] == 1e-5
    np.testing.assert_array_equal(one["s"], res["s"][:, 1])
    two = res.sel(omega=[90.0, 30.0])
    np.testing.assert_array_equal(two["s"], res["s"][[2, 0], :])
    np.testing.assert_array_equal(two.coords["omega"], [90.0, 30.0])
    both = res.sel(omega=[90.0, 30.0], delta=[1e-5])
    np.testing.assert_array_equal(both["s"], res["s"][[2, 0]][:, [1]])
    point = res.isel(omega=1, delta=0)
    assert point.dims == ()
    assert point["s"] == res["s"][1, 0]
    with pytest.raises(KeyError, match=r"omega = 45\.0 is not a coordinate value"):
        res.sel(omega=45.0)


def test_to_pandas_has_one_row_per_scenario() -> None:
    res = sweep(MASS.loop(), omega=[30.0, 60.0, 90.0], amplitude=A, delta=[0.0, 1e-5], duration=0.2)
    df = res.to_pandas()
    assert len(df) == 6
    assert list(df.columns[:3]) == ["omega", "delta", "amplitude"]
    assert set(FIELDS) <= set(df.columns)
    row = df[(df.omega == 60.0) & (df.delta == 1e-5)]
    assert row["s"].item() == res["s"][1, 1]
    assert (df.amplitude == A).all()


def test_s_sigma_curves_per_band_and_their_plot() -> None:
    res = sweep(MASS.loop(), omega=[30.0, 60.0], amplitude=A, delta=[0.0, 2e-5], duration=0.2)
    curves = res.s_sigma_curves()
    assert [c.label for c in curves] == ["delta=0", "delta=2e-05"]
    np.testing.assert_array_equal(curves[1].s, res["s"][:, 1])
    assert curves[1].amplitude == A
    fig = res.plot(measured=True)
    assert len(fig.lines) == 4
    import matplotlib.pyplot as plt

    plt.close(fig.figure)


def test_loops_and_results_pickle() -> None:
    loop = MASS.loop(reset=rb.Schedule([(0.0, rb.ZeroCrossing()), (0.1, rb.ResetBand(2e-5))]), noise_std=1e-6)
    res = sweep(loop, omega=[40.0, 80.0], amplitude=A, duration=0.3)
    assert_same(sweep(pickle.loads(pickle.dumps(loop)), omega=[40.0, 80.0], amplitude=A, duration=0.3), res)
    back = pickle.loads(pickle.dumps(res))
    assert_same(back, res)
    assert back.coords["omega"].tolist() == [40.0, 80.0]


# --- chunks, executors, threads ----------------------------------------------------------------------------
def test_results_do_not_depend_on_the_chunk_size() -> None:
    whole = sweep(MASS.loop(), **NOISY)
    assert whole.attrs["n_chunks"] == 1
    for size in (1, 5, 8):
        chunked = sweep(MASS.loop(), **NOISY, chunk_size=size)
        assert chunked.attrs["n_chunks"] == -(-whole.size // size)
        assert_same(chunked, whole)


def test_thread_pool_executor_gives_identical_results() -> None:
    whole = sweep(MASS.loop(), **NOISY)
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as ex:
        assert_same(sweep(MASS.loop(), **NOISY, executor=ex, chunk_size=4), whole)


def test_process_pool_executor_gives_identical_results() -> None:
    whole = sweep(MASS.loop(), **NOISY)
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=1, mp_context=ctx) as ex:
        assert_same(sweep(MASS.loop(), **NOISY, executor=ex, chunk_size=7), whole)


def test_forking_process_pool_gives_identical_results_and_does_not_hang() -> None:
    whole = sweep(MASS.loop(), **NOISY)  # the parent's thread pool is running before the fork
    with concurrent.futures.ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork")) as ex:
        assert_same(sweep(MASS.loop(), **NOISY, executor=ex, chunk_size=7), whole)


def test_dask_local_cluster_gives_identical_results() -> None:
    distributed = pytest.importorskip("distributed")
    whole = sweep(MASS.loop(), **NOISY)
    with (
        distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as c,
        distributed.Client(c) as client,
    ):
        assert_same(sweep(MASS.loop(), **NOISY, executor=client, chunk_size=5), whole)
        assert_same(sweep(MASS.loop(), **NOISY, executor=client.get_executor(), chunk_size=9), whole)


_THREADS_SCRIPT = """
import sys, numpy as np, resetband as rb
from resetband.sweep import sweep
r = sweep(rb.examples.mass().loop(), omega=[30.0, 60.0, 120.0, 240.0], amplitude=5e-3,
          delta=[0.0, 1e-5, 2e-5, 3e-5], noise_std=2e-6, seed=[1, 2], duration=0.3)
np.save(sys.argv[1], np.stack([r[k].astype(float) for k in ("s", "s_q", "rms_q", "resets_total")]))
"""


def test_rayon_thread_count_does_not_change_results(tmp_path: Path) -> None:
    out = {}
    for threads in ("1", "2"):
        path = tmp_path / f"t{threads}.npy"
        env = {**os.environ, "RAYON_NUM_THREADS": threads}
        subprocess.run([sys.executable, "-c", _THREADS_SCRIPT, str(path)], env=env, check=True, timeout=60)
        out[threads] = np.load(path)
    np.testing.assert_array_equal(out["1"], out["2"])


def test_ctrl_c_stops_a_long_sweep_within_a_second() -> None:
    omega = np.linspace(50.0, 300.0, 64)
    for chunk_size in (None, 16):
        timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
        start = time.perf_counter()
        timer.start()
        try:
            with pytest.raises(KeyboardInterrupt):  # 64 runs of 1000 s: minutes of work
                sweep(MASS.loop(), omega=omega, amplitude=A, duration=1000.0, chunk_size=chunk_size, progress=False)
            elapsed = time.perf_counter() - start
        finally:
            timer.cancel()
        assert elapsed < 1.5, f"stopped {elapsed - 0.5:.2f} s after Ctrl-C"


def test_progress_bar_advances_per_chunk(capsys: pytest.CaptureFixture[str]) -> None:
    sweep(MASS.loop(), omega=[30.0, 60.0], amplitude=A, delta=[0.0, 1e-5, 2e-5], duration=0.1, chunk_size=2,
          progress=True)  # fmt: skip
    err = capsys.readouterr().err
    assert "6/6" in err
    quiet = sweep(MASS.loop(), omega=[30.0, 60.0], amplitude=A, duration=0.1, chunk_size=1, progress=False)
    assert quiet.attrs["n_chunks"] == 2
    assert capsys.readouterr().err == ""


def test_python_overhead_per_scenario_is_below_20_us() -> None:
    omega, delta = np.linspace(20.0, 300.0, 100), np.linspace(0.0, 4e-5, 100)
    best_build, best_total = np.inf, np.inf
    for _ in range(3):  # 10 000 scenarios of 10 samples: almost all the time is outside the kernel
        res = sweep(MASS.loop(), omega=omega, amplitude=A, delta=delta, duration=1e-3, periods=0.01, progress=False)
        best_build = min(best_build, res.attrs["build_time"] / res.size)
        best_total = min(best_total, (res.attrs["elapsed"] - res.attrs["core_time"]) / res.size)
    assert best_build < 20e-6
    assert best_total < 20e-6


# --- bad input ---------------------------------------------------------------------------------------------
class TestBadInput:
    def test_delta_and_reset_together(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"either delta .* or reset"):
            sweep(MASS.loop(), omega=50.0, amplitude=A, delta=[0.0], reset=[rb.NoReset()])

    def test_missing_amplitude(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid amplitude = None"):
            sweep(MASS.loop(), omega=[50.0])

    def test_reference_with_omega(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid omega.*explicit reference"):
            sweep(MASS.loop(), omega=[50.0], reference=rb.Sine(A, 50.0))

    @pytest.mark.parametrize("omega", [[0.0], [-1.0], [np.nan], [[1.0, 2.0]]])
    def test_omega(self, omega: list[float]) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid omega"):
            sweep(MASS.loop(), omega=omega, amplitude=A)

    def test_empty_axis(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid delta = \[\]"):
            sweep(MASS.loop(), omega=50.0, amplitude=A, delta=[])

    def test_negative_delta(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid delta"):
            sweep(MASS.loop(), omega=50.0, amplitude=A, delta=[-1e-6])

    @pytest.mark.parametrize("seed", [-1, 1.5, 2**64])
    def test_seed(self, seed: float) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid seed"):
            sweep(MASS.loop(), omega=50.0, amplitude=A, seed=[seed])

    def test_unknown_scenario_key(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"key = 'omgea'"):
            sweep_scenarios(MASS.loop(), [{"omgea": 50.0, "amplitude": A}])

    def test_grid_and_scenarios_together(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid scenarios"):
            sweep(MASS.loop(), omega=50.0, scenarios=[{"omega": 50.0, "amplitude": A}])

    def test_executor(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid executor"):
            sweep(MASS.loop(), omega=50.0, amplitude=A, executor="dask")

    @pytest.mark.parametrize("chunk_size", [0, -3, 2.5])
    def test_chunk_size(self, chunk_size: float) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid chunk_size"):
            sweep(MASS.loop(), omega=50.0, amplitude=A, chunk_size=chunk_size)

    def test_window_after_the_run(self) -> None:
        with pytest.raises(rb.InvalidParameterError, match=r"invalid settle"):
            sweep(MASS.loop(), omega=50.0, amplitude=A, duration=0.5, settle=0.6)
