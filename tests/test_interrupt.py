"""Ctrl-C reaches every long call within half a second, whatever makes it long: many sine components per step, a
run just above the old check interval, a schedule of many segments, a long list of scenarios to convert, calls
spread over threads (thread_map, which also keeps the serial results and order). Each case took 7 to 60 s to
answer before (issue 18); sizes are scaled to keep each test to about a second of work."""

from __future__ import annotations

import gc
import os
import signal
import threading
import time
from collections.abc import Callable

import numpy as np
import pytest

import resetband as rb
from resetband import _interrupt

MASS = rb.examples.mass()
LATENCY = 0.5


def _interrupted_after(call: Callable[[], object], delay: float = 0.3) -> float:
    """Seconds from SIGINT (sent after ``delay``) until ``call`` raised KeyboardInterrupt."""
    fired: list[float] = []

    def interrupt() -> None:
        fired.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(delay, interrupt)
    timer.start()
    def call_then_wait() -> None:
        call()
        time.sleep(5)  # the call finished before the signal: the signal lands here, and the latency is large

    gc.disable()  # a KeyboardInterrupt raised inside a garbage-collector callback would be swallowed
    try:
        with pytest.raises(KeyboardInterrupt):
            call_then_wait()
    finally:
        timer.cancel()
        gc.enable()
    return time.perf_counter() - fired[0]


def _many_sines(n: int) -> rb.MultiSine:
    rng = np.random.default_rng(0)
    return rb.MultiSine([rb.Sine(1e-7, float(w)) for w in rng.uniform(10.0, 1000.0, n)])


def test_ctrl_c_stops_a_short_run_with_many_sine_components() -> None:
    ref = _many_sines(20_000)  # 20k components over 6e4 steps: about 2 s, yet "short" by step count
    assert _interrupted_after(lambda: MASS.loop().simulate(ref, 6.0, record=False)) < LATENCY


def test_ctrl_c_stops_a_run_between_two_old_check_points() -> None:
    ref = _many_sines(10_000)  # 1.3e5 steps, about 1.3 s between the old checks every 65,536 steps
    assert _interrupted_after(lambda: MASS.loop().simulate(ref, 13.0, record=False)) < LATENCY


def test_ctrl_c_stops_a_schedule_of_many_segments() -> None:
    n = 200_000
    laws = [rb.ZeroCrossing(), rb.ResetBand(2e-5)]
    sched = rb.Schedule([(k * 1e-4, laws[k % 2]) for k in range(n)])
    loop = MASS.loop(reset=sched)
    assert _interrupted_after(lambda: [loop.simulate(rb.Sine(5e-3, 50.0), 30.0, record=False) for _ in range(50)]) < (
        LATENCY
    )


def test_ctrl_c_stops_the_conversion_of_a_long_scenario_list() -> None:
    scen = [{"omega": 50.0, "amplitude": 5e-3, "delta": 1e-6 * (k % 50)} for k in range(400_000)]
    assert _interrupted_after(lambda: rb.sweep_scenarios(MASS.loop(), scen, progress=False)) < LATENCY


# --- thread_map: independent NumPy/LAPACK calls on every CPU --------------------------------------------------
def test_thread_map_gives_the_serial_results_in_order_from_several_threads() -> None:
    names: set[str] = set()

    def solve(k: int) -> np.ndarray:
        names.add(threading.current_thread().name)
        a = np.random.default_rng(k).standard_normal((400, 12))
        return np.linalg.lstsq(a, np.ones(400), rcond=None)[0]

    out = _interrupt.thread_map(solve, range(24))
    serial = [solve(k) for k in range(24)]
    assert all(np.array_equal(a, b) for a, b in zip(out, serial, strict=True))
    if _interrupt.cpus() > 1:
        assert len({n for n in names if n.startswith("resetband-map")}) > 1


def test_thread_map_raises_the_first_error_and_cancels_the_calls_not_started() -> None:
    started: list[int] = []

    def call(k: int) -> int:
        started.append(k)
        time.sleep(0.02)
        if k in (3, 5):
            raise ValueError(f"item {k}")
        return k

    with pytest.raises(ValueError, match="item 3"):
        _interrupt.thread_map(call, range(200))
    time.sleep(0.5)  # the calls still running end; uncancelled ones would start 50 more meanwhile
    assert len(started) < 20


def test_ctrl_c_stops_a_thread_map() -> None:
    assert _interrupted_after(lambda: _interrupt.thread_map(lambda k: time.sleep(0.2), range(40))) < LATENCY


def test_estimate_delay_on_several_threads_gives_the_bits_of_one(monkeypatch: pytest.MonkeyPatch) -> None:
    w = np.geomspace(2 * np.pi, 2 * np.pi * 2000, 600)
    s = 1j * w
    data = rb.frd(w, 3.038e4 / (s**2 + 0.7413 * s + 243.3) * np.exp(-s * 75e-6))
    several = rb.estimate_delay(data, order=2, integrators=0)
    monkeypatch.setattr(_interrupt, "cpus", lambda: 1)
    one = rb.estimate_delay(data, order=2, integrators=0)
    assert (several.delay, several.uncertainty, several.residual_deg) == (one.delay, one.uncertainty, one.residual_deg)


def test_a_short_call_runs_here_and_a_long_one_in_a_worker_thread() -> None:
    """Below THREAD_ELEMENTS the call cannot delay a signal by a slice, and a thread would cost it more than it
    takes; from there on it runs in the worker that keeps Ctrl-C responsive (the tests above)."""

    def where() -> str:
        return threading.current_thread().name

    assert _interrupt.interruptible(_interrupt.THREAD_ELEMENTS - 1, where) == threading.main_thread().name
    assert _interrupt.interruptible(_interrupt.THREAD_ELEMENTS, where) == "resetband-interruptible"
