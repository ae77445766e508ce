"""One BLAS thread for resetband's linear algebra (resetband._blas): fit, estimate_delay, tune_config and run_study
(the command line's tune and study) run it on one thread, give the caller's thread counts back, keep a count the
user set, and compute the same bits as on several threads (threadpoolctl's report of each library's count is the
check)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_info, threadpool_limits

import resetband as rb
from resetband import study, tune

ROOT = Path(__file__).resolve().parents[1]
FLEXIBLE = ROOT / "examples" / "flexible_frf.csv"
DELAY = 1.5e-4  # the drive's 1.5 samples at 10 kHz (examples/make_flexible_frf.py)


def blas_threads() -> dict[str, int]:
    """Each loaded BLAS library's thread count, by its file."""
    return {lib["filepath"]: lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"}


def kept(before: dict[str, int]) -> bool:
    """Whether the libraries loaded before have their counts back (others may have loaded since)."""
    now = blas_threads()
    return all(now[k] == v for k, v in before.items())


@pytest.fixture
def seen(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, int]]:
    """The BLAS thread counts at each of numpy's least-squares solves."""
    counts: list[dict[str, int]] = []
    lstsq = np.linalg.lstsq

    def recording(*args: object, **kwargs: object) -> object:
        counts.append(blas_threads())
        return lstsq(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(np.linalg, "lstsq", recording)
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS"):
        monkeypatch.delenv(name, raising=False)
    return counts


def stage() -> rb.FrequencyResponse:
    return rb.FrequencyResponse.from_csv(FLEXIBLE)


def test_fit_and_estimate_delay_solve_on_one_thread_and_restore_the_callers_count(seen: list[dict[str, int]]) -> None:
    with threadpool_limits(limits=2, user_api="blas"):
        before = blas_threads()
        rb.fit(stage(), 6, integrators=2, delay=DELAY)
        assert kept(before)
        n_fit = len(seen)
        rb.estimate_delay(stage(), (2 * np.pi * 5, 2 * np.pi * 500), order=2, integrators=2, max_iter=3)
        assert kept(before)
    assert n_fit > 0
    assert len(seen) > n_fit
    assert all(set(c.values()) == {1} for c in seen)


def test_a_thread_count_the_user_set_is_kept(seen: list[dict[str, int]], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    with threadpool_limits(limits=2, user_api="blas"):
        before = blas_threads()
        rb.fit(stage(), 6, integrators=2, delay=DELAY)
    assert seen
    assert all(c[k] == v for c in seen for k, v in before.items())


def test_one_thread_computes_the_same_bits_as_several(monkeypatch: pytest.MonkeyPatch) -> None:
    """The fit of a 3000-point FRF (least squares of 6000 rows) on one BLAS thread and, with the user's setting
    kept, on two: every matrix and pole equal."""
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS"):
        monkeypatch.delenv(name, raising=False)
    one = rb.fit(stage(), 6, integrators=2, delay=DELAY)
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    with threadpool_limits(limits=2, user_api="blas"):
        two = rb.fit(stage(), 6, integrators=2, delay=DELAY)
    for a, b in ((one.system.A, two.system.A), (one.system.B, two.system.B), (one.system.C, two.system.C),
                 (one.poles, two.poles)):  # fmt: skip
        assert np.array_equal(a, b)
    assert one.system.D == two.system.D


class Stop(Exception):
    """Ends a workflow once its computation has started."""


def test_tune_and_study_compute_on_one_thread(
    seen: list[dict[str, int]], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """``resetband tune`` and ``resetband study`` (tune_config, run_study): their computation on one thread."""
    inside: list[dict[str, int]] = []

    def record(*args: object) -> None:
        inside.append(blas_threads())
        raise Stop

    monkeypatch.setattr(tune, "_tune", record)
    monkeypatch.setattr(study, "_sections", record)
    with threadpool_limits(limits=2, user_api="blas"):
        before = blas_threads()
        with pytest.raises(Stop):
            tune.tune_config(ROOT / "examples" / "mass.toml", tmp_path / "tune")
        with pytest.raises(Stop):
            study.run_study(out=tmp_path / "study", quick=True)
        assert kept(before)
    assert len(inside) == 2
    assert all(set(c.values()) == {1} for c in inside)
    assert set(before) <= set(inside[0])


def test_a_ctrl_c_while_the_libraries_are_scanned_is_not_lost(monkeypatch: pytest.MonkeyPatch) -> None:
    """threadpoolctl lists the loaded libraries through a ctypes callback, and a Ctrl-C raised in a ctypes
    callback is printed and dropped: here one lands in such a callback (libc's qsort calling Python) while the
    limits are set, and one_thread raises it."""
    import ctypes
    import os
    import signal
    import threading
    import time

    from resetband import _blas

    compare = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int))

    def slow(a: ctypes._Pointer, b: ctypes._Pointer) -> int:  # type: ignore[type-arg]
        time.sleep(0.01)
        return int(a[0] - b[0])

    def scanning(**_: object) -> object:
        values = (ctypes.c_int * 40)(*range(40, 0, -1))
        threading.Timer(0.1, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        ctypes.CDLL(None).qsort(values, 40, ctypes.sizeof(ctypes.c_int), compare(slow))
        return threadpool_limits(limits=1, user_api="blas")

    for name in _blas.USER_SETTINGS:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr("threadpoolctl.threadpool_limits", scanning)
    with pytest.raises(KeyboardInterrupt):
        with _blas.one_thread():
            time.sleep(0.5)  # not reached
