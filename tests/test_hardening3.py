"""Hardening, third pass (issue 31): the surfaces added in the last round under bad input. Each case failed before
its fix: a wrong number, a hang, C that did not compile, a silent NaN or a raw Python/NumPy error where a resetband
error naming the parameter belongs."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import resetband as rb
from resetband.errors import InvalidParameterError

MASS = rb.examples.mass()
REF = rb.Sine(5e-3, 50.0)


# --- Wrong numbers or hangs ----------------------------------------------------------------------------------------


def _adaptive_metrics(window: float) -> dict[str, float]:
    return MASS.loop(reset=rb.AdaptiveBand(0.5, window, 2e-6)).simulate(REF, 0.3, record=False).metrics


def test_an_adaptive_window_longer_than_the_run_is_the_same_law_whatever_its_length() -> None:
    longer = _adaptive_metrics(1.0)  # 1e4 samples, more than the run's 3000
    at_bound = _adaptive_metrics(rb.reset.MAX_WINDOW_SAMPLES / MASS.loop().fs)
    assert at_bound == longer
    assert longer["resets_total"] == 4


def test_an_adaptive_window_above_the_bound_is_refused_naming_the_bound() -> None:
    with pytest.raises(InvalidParameterError, match=r"window.*2\*\*53 samples"):
        _adaptive_metrics(1e30)


def test_sampled_stability_refuses_a_delay_beyond_the_loops_bound() -> None:
    from resetband.loop import MAX_DELAY
    from resetband.sampled import sampled_stability

    lp = MASS.loop()
    assert sampled_stability(lp.plant, lp.controller, lp.fs, MAX_DELAY).delay == MAX_DELAY
    for delay in (MAX_DELAY + 1, 3000, 10**9):
        with pytest.raises(InvalidParameterError, match=rf"delay.*\[0, {MAX_DELAY}\]"):
            sampled_stability(lp.plant, lp.controller, lp.fs, delay)


def test_cglp_max_phase_refuses_gamma_minus_one_where_its_limit_does_not_hold() -> None:
    with pytest.raises(InvalidParameterError, match="gamma"):
        rb.cglp_max_phase(gamma=-1.0)
    with pytest.raises(InvalidParameterError, match="gamma"):
        rb.design_cglp(100.0, 20.0, gamma=-1.0)


def test_cglp_max_phase_near_gamma_minus_one_can_be_designed_close_to_it() -> None:
    best = rb.cglp_max_phase(gamma=-0.99)
    d = rb.design_cglp(100.0, best - 1.0, gamma=-0.99)
    assert math.isclose(math.degrees(float(np.angle(rb.sidf(d.element, [100.0])[0]))), best - 1.0, abs_tol=1e-6)


def test_design_cglp_pid_names_the_unwrapped_lead_a_near_180_deg_margin_needs() -> None:
    # mass 1/(m s^2): plant -180 deg, PI -atan(wi/wc) = -atan(0.1): lead = -180 + 179 + 180 + 5.71 = 184.71 deg
    needed = -180.0 + 179.0 + 180.0 + math.degrees(math.atan(0.1))
    with pytest.raises(InvalidParameterError, match=rf"loop needs {needed:.2f} deg"):
        rb.design_cglp_pid(MASS.plant, 942.0, pm=179.0)


# --- Exported C that does not compile or crashes ---------------------------------------------------------------------

CC = shutil.which("cc")
needs_cc = pytest.mark.skipif(CC is None and not os.environ.get("CI"), reason="no C compiler (cc) on the PATH")
C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off", "-O2"]
SHORT = 0.05  # s of test vectors: the harness's run, not its timing, is what these cases check


def _compile_and_run(folder: Path, name: str) -> subprocess.CompletedProcess[str]:
    """Compiles ``name``'s export with the strict flags (asserting no diagnostic) and runs its harness."""
    assert CC is not None, "no C compiler (cc) on the PATH"
    exe = folder / f"{name}_test"
    out = subprocess.run([CC, *C_FLAGS, f"{name}.c", f"{name}_test.c", "-o", str(exe)], cwd=folder,
                         capture_output=True, text=True)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert not out.stderr
    return subprocess.run([str(exe), f"{name}_vectors.csv", "-", "0"], cwd=folder, capture_output=True, text=True)


@needs_cc
@pytest.mark.parametrize("name", ["_math", "_stdint", "_stdio", "_stdlib", "_features", "_string", "_time"])
def test_a_name_whose_guard_is_the_c_librarys_compiles_and_passes_its_harness(name, tmp_path) -> None:
    rb.export_c(MASS.loop(), tmp_path, name=name, duration=SHORT)
    run = _compile_and_run(tmp_path, name)
    assert run.returncode == 0, run.stdout + run.stderr


def test_single_precision_refuses_a_coefficient_above_flt_max_naming_it(tmp_path) -> None:
    big = rb.ResetSystem(*(np.atleast_2d(m) for m in ([[-1.0]], [[1.0]], [[1e39]], [[0.0]])), A_rho=[[0.0]])
    loop = rb.Loop(MASS.plant, big, 1e4)
    with pytest.raises(InvalidParameterError, match=r"controller\.c\[0\] = 1e\+39.*exceeds FLT_MAX"):
        rb.export_c(loop, tmp_path, precision="float", duration=SHORT)
    assert not list(tmp_path.iterdir())


def test_an_exported_adaptive_window_above_the_bound_is_refused_with_the_state_size(tmp_path) -> None:
    from resetband.export import MAX_EXPORT_WINDOW

    fs = MASS.loop().fs
    for window in (100.0, 1e9):
        with pytest.raises(InvalidParameterError, match=rf"at most {MAX_EXPORT_WINDOW} samples.*16 bytes per sample"):
            rb.export_c(MASS.loop(reset=rb.AdaptiveBand(0.5, window, 2e-6)), tmp_path, duration=SHORT)
    assert not list(tmp_path.iterdir())
    rb.export_c(MASS.loop(reset=rb.AdaptiveBand(0.5, MAX_EXPORT_WINDOW / fs, 2e-6)), tmp_path, duration=SHORT)


@needs_cc
def test_the_harness_of_an_adaptive_band_at_the_export_bound_runs_with_its_state_off_the_stack(tmp_path) -> None:
    from resetband.export import MAX_EXPORT_WINDOW

    loop = MASS.loop(reset=rb.AdaptiveBand(0.5, MAX_EXPORT_WINDOW / MASS.loop().fs, 2e-6))
    rb.export_c(loop, tmp_path, duration=SHORT)
    _compile_and_run(tmp_path, "rb_controller")
    # a state of about 1 MiB, on a 512 KiB stack: SIGSEGV if the harness kept it there
    run = subprocess.run(["sh", "-c", "ulimit -s 512 && exec ./rb_controller_test rb_controller_vectors.csv - 0"],
                         cwd=tmp_path, capture_output=True, text=True)  # fmt: skip
    assert run.returncode == 0, run.stdout + run.stderr


C_KEYWORDS = set(
    "auto break case char const continue default do double else enum extern float for goto if inline int long "
    "register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while "
    "_Bool _Complex _Imaginary main".split()  # main: the harness defines it
)
C_NAME = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,20}", fullmatch=True) | st.sampled_from(
    ["_math", "_stdint", "_STDIO", "_features", "_assert", "errno", "EOF", "NULL", "main", "run", "SWITCHES",
     "TOLERANCE", "N_SWITCHES", "uint64_t", "size_t", "FILE", "PHI", "LAWS", "x", "s", "u", "r", "y", "_", "a_",
     "int", "_Bool", "__x"]
)


@needs_cc
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=C_NAME)
def test_every_name_export_c_accepts_compiles_strictly_and_passes_its_harness(name, tmp_path_factory) -> None:
    folder = tmp_path_factory.mktemp("names")
    loop = MASS.loop(reset=rb.AdaptiveBand(0.5, 5e-3, 2e-6))
    if name in C_KEYWORDS or name.startswith("__"):
        with pytest.raises(InvalidParameterError, match="name"):
            rb.export_c(loop, folder, name=name, duration=SHORT)
        return
    rb.export_c(loop, folder, name=name, duration=SHORT)
    run = _compile_and_run(folder, name)
    assert run.returncode == 0, run.stdout + run.stderr
