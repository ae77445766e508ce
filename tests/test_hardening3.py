"""Hardening, third pass (issue 31): the surfaces added in the last round under bad input. Each case failed before
its fix: a wrong number, a hang, C that did not compile, a silent NaN or a raw Python/NumPy error where a resetband
error naming the parameter belongs."""

from __future__ import annotations

import math
import os
import pickle
import re
import shutil
import subprocess
import threading
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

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


# --- Silent poison and raw errors ----------------------------------------------------------------------------------


def test_a_controller_input_whose_error_overflows_is_refused() -> None:
    ctrl = rb.Controller(MASS.loop())
    with pytest.raises(InvalidParameterError, match="r - y_meas must be finite"):
        ctrl.step(1e308, -1e308)
    with pytest.raises(InvalidParameterError, match=r"y_meas\[1\].*r - y_meas must be finite"):
        ctrl.steps([0.0, 1e308], [0.0, -1e308])
    assert ctrl.k == 0


def test_a_diverging_controller_state_warns_once() -> None:
    ctrl = rb.Controller(MASS.loop(reset=None))
    with pytest.warns(rb.errors.DivergenceWarning, match="not finite from sample") as record:
        u = ctrl.steps(np.full(400, 1e307), np.zeros(400))
    assert not np.isfinite(u[-1])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert not math.isfinite(ctrl.step(1e307, 0.0))  # once: no second warning
    assert len(record) == 1


def test_unpickling_a_state_holding_nan_is_refused() -> None:
    ctrl = rb.Controller(MASS.loop())
    ctrl.steps(np.full(10, 1e-3), np.zeros(10))
    state = ctrl.__getstate__()
    words = bytearray(state["state"])
    words[32:40] = np.float64(np.nan).tobytes()  # the first controller state
    with pytest.raises(InvalidParameterError, match="state must be finite"):
        rb.Controller(MASS.loop()).__setstate__(state | {"state": bytes(words)})
    clone = pickle.loads(pickle.dumps(ctrl))  # a finite one still round-trips
    assert clone.step(1e-3, 0.0) == ctrl.step(1e-3, 0.0)


@pytest.mark.parametrize(
    "state",
    [{"loop": MASS.loop()}, {"loop": 1, "law": None, "state": b""}, {"loop": MASS.loop(), "law": None, "state": 3}, 7],
)
def test_a_hand_edited_controller_state_is_refused_by_name(state) -> None:
    with pytest.raises(InvalidParameterError, match="state"):
        rb.Controller(MASS.loop()).__setstate__(state)


def test_another_thread_reading_a_controller_being_stepped_is_told_so() -> None:
    ctrl = rb.Controller(MASS.loop())
    n = 4_000_000
    r, y = np.full(n, 1e-4), np.zeros(n)
    worker = threading.Thread(target=ctrl.steps, args=(r, y))
    messages: set[str] = set()
    worker.start()
    while worker.is_alive():
        try:
            _ = ctrl.k
        except RuntimeError as exc:
            messages.add(str(exc).split(":")[0])
    worker.join()
    assert messages <= {"this Controller is being stepped by another thread"}
    assert ctrl.k == n


class _InterruptedHalfway:
    """The core, whose steps() is interrupted (Ctrl-C) after stepping half of its samples."""

    def __init__(self, core: object) -> None:
        self.core = core

    def __getattr__(self, name: str) -> object:
        return getattr(self.core, name)

    def steps(self, r: np.ndarray, y: np.ndarray) -> np.ndarray:
        self.core.steps(r[: r.size // 2], y[: y.size // 2])
        raise KeyboardInterrupt


def test_an_interrupted_steps_leaves_the_controller_where_it_was() -> None:
    ctrl = rb.Controller(MASS.loop())
    ctrl.steps(np.full(5, 1e-4), np.zeros(5))
    want = rb.Controller(MASS.loop())
    want.steps(np.full(5, 1e-4), np.zeros(5))
    ctrl._core = _InterruptedHalfway(ctrl._core)
    with pytest.raises(KeyboardInterrupt):
        ctrl.steps(np.full(1000, 1e-4), np.zeros(1000))
    assert ctrl.k == 5
    assert ctrl.step(1e-4, 0.0) == want.step(1e-4, 0.0)


def test_steps_refuses_booleans_as_step_does() -> None:
    ctrl = rb.Controller(MASS.loop())
    with pytest.raises(InvalidParameterError, match="r = True: must be a real number"):
        ctrl.step(True, 0.0)
    with pytest.raises(InvalidParameterError, match=r"r = .*booleans"):
        ctrl.steps(np.array([True, False]), np.zeros(2))


RAGGED = [[1.0, 2.0], [3.0]]


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: rb.FrequencyResponse(RAGGED, [1.0, 2.0]), "omega"),
        (lambda: rb.Controller(MASS.loop()).steps(RAGGED, [1.0, 2.0]), "r"),
        (lambda: rb.sidf(MASS.controller, RAGGED), "omega"),
        (lambda: rb.compare_laws(MASS.loop(), RAGGED, 5e-3, [rb.ZeroCrossing()]), "omega"),
    ],
)
def test_a_ragged_array_is_refused_by_name(call, name) -> None:
    with pytest.raises(InvalidParameterError, match=rf"invalid {name} = .*equal-length rows"):
        call()


def test_time_regularization_refuses_a_dwell_beyond_the_longest_run() -> None:
    with pytest.raises(InvalidParameterError, match=r"tau = 1e\+20.*\[0, 1e\+09\] s"):
        rb.TimeRegularized(rb.ZeroCrossing(), 1e20)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"process_std": 1e300, "measurement_std": 1e-6}, "process_std"),
     ({"process_std": 1.0, "measurement_std": 1e-300}, "measurement_std"),
     ({"process_std": 1.0, "measurement_std": 1e300}, "measurement_std")],
)
def test_kalman_observer_extremes_are_refused_by_name(kwargs, name) -> None:
    with pytest.raises(InvalidParameterError, match=rf"invalid {name}"):
        rb.kalman_observer(MASS.plant, 1e4, **kwargs)


@pytest.mark.parametrize("bad", [(1e-200, 1e200), (1e-3, 1e200), (1e-200, 1.0), (5.0, 1.0), ("a", 2.0), 3.0])
def test_margins_refuses_an_omega_range_beyond_the_limits_naming_them(bad) -> None:
    with pytest.raises(InvalidParameterError, match=r"omega_range.*1e-09 <= low < high <= 1e\+12"):
        rb.margins(MASS.plant, MASS.controller, omega_range=bad)


@pytest.mark.parametrize("path", [123, None, "data\0.csv"])
def test_from_csv_refuses_what_is_not_a_path(path) -> None:
    with pytest.raises(InvalidParameterError, match="invalid path"):
        rb.FrequencyResponse.from_csv(path)


@pytest.mark.parametrize("directory", [None, 123, "out\0dir"])
def test_export_c_refuses_what_is_not_a_folder_path(directory) -> None:
    with pytest.raises(InvalidParameterError, match="invalid directory"):
        rb.export_c(MASS.loop(), directory, duration=SHORT)


def test_export_c_with_force_refuses_a_folder_where_a_file_goes(tmp_path) -> None:
    (tmp_path / "rb_controller.h").mkdir()
    with pytest.raises(InvalidParameterError, match=r"rb_controller\.h is a folder"):
        rb.export_c(MASS.loop(), tmp_path, force=True, duration=SHORT)


@pytest.mark.parametrize("segments", [[rb.ZeroCrossing()], [(0.0,)], [(0.0, rb.ZeroCrossing(), 1)]])
def test_a_schedule_of_laws_without_times_is_refused(segments) -> None:
    with pytest.raises(InvalidParameterError, match=r"\(start time in s, law\) pairs"):
        rb.Schedule(segments)


def test_a_loop_pickled_before_delay_and_u_limit_loads_with_their_defaults() -> None:
    lp = MASS.loop(reset=rb.ResetBand(20e-6))
    old = lp.__dict__.copy()
    del old["delay"], old["u_limit"]
    restored = rb.Loop.__new__(rb.Loop)
    restored.__setstate__(old)
    assert (restored.delay, restored.u_limit) == (0, None)
    assert restored.simulate(REF, 0.05).n_resets == lp.simulate(REF, 0.05).n_resets


def test_a_response_of_another_shape_than_the_frequencies_is_refused() -> None:
    w = np.geomspace(1.0, 100.0, 20)
    with pytest.raises(InvalidParameterError, match=r"response.*shape \(2, 10\)"):
        rb.FrequencyResponse(w, np.ones((2, 10)))
    assert rb.FrequencyResponse(w, np.ones((20, 1))).response.shape == (20,)


def test_pseudo_sensitivity_refuses_an_amplitude_without_a_band_as_margins_does() -> None:
    for call in (lambda: rb.pseudo_sensitivity(MASS.plant, MASS.controller, [900.0], amplitude=1e-3),
                 lambda: rb.margins(MASS.plant, MASS.controller, amplitude=1e-3)):  # fmt: skip
        with pytest.raises(InvalidParameterError, match="give the reset band delta with the error amplitude"):
            call()


def test_ctrl_c_stops_a_fit_of_the_largest_order_on_a_million_points() -> None:
    from test_interrupt import LATENCY, _interrupted_after

    w = np.geomspace(10.0, 1e5, 1_000_000)
    data = rb.FrequencyResponse(w, MASS.plant.frequency_response(w))
    assert _interrupted_after(lambda: rb.fit(data, order=rb.plant.MAX_PLANT_ORDER)) < LATENCY
    _join_abandoned_workers()


def test_ctrl_c_stops_a_pseudo_sensitivity_of_two_million_points() -> None:
    from test_interrupt import LATENCY, _interrupted_after

    call = lambda: rb.pseudo_sensitivity(MASS.plant, MASS.controller, [900.0, 1000.0], points=2_000_000)  # noqa: E731
    assert _interrupted_after(call) < LATENCY
    _join_abandoned_workers()


def _join_abandoned_workers() -> None:
    """Waits for the worker an interrupted call left behind (it finishes its one NumPy call), so that its memory
    and CPU do not spill into the next test (tracemalloc peaks, timings)."""
    for t in threading.enumerate():
        if t.name == "resetband-interruptible":
            t.join()


# --- Command line --------------------------------------------------------------------------------------------------


def test_an_unknown_example_is_one_line_of_stderr(capsys) -> None:
    from resetband.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["study", "--example", "bogus"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "invalid choice: 'bogus'" in err


def test_a_warning_before_an_error_is_one_line_without_resetbands_source(capsys, monkeypatch) -> None:
    from resetband import cli, tune
    from resetband.loop import TustinWarpingWarning

    def run(args: object) -> int:
        warnings.warn("the controller's pole at 4000 Hz is warped", TustinWarpingWarning, stacklevel=1)
        raise rb.errors.ResetbandError("the band cannot be tuned")

    monkeypatch.setattr(tune, "run", run)
    with warnings.catch_warnings():
        warnings.simplefilter("always")  # as outside pytest (filterwarnings = error)
        assert cli.main(["tune", "x.toml"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == ["resetband tune: warning: TustinWarpingWarning: the controller's pole at 4000 Hz is warped",
                     "resetband tune: error: the band cannot be tuned"]  # fmt: skip


def test_a_fit_range_beyond_the_floats_names_file_section_and_key(tmp_path) -> None:
    from test_frd_config import config

    from resetband.config import ConfigError, load_config

    path = config(tmp_path, 'frd = "frf.csv"\nfit_order = 2\nfit_range_hz = [1, ' + "1" + "0" * 400 + "]")
    with pytest.raises(ConfigError, match=re.escape(str(path)) + r": .*fit_range_hz.*finite numbers") as info:
        load_config(path)
    assert info.value.section == "plant"


def test_an_unusable_export_folder_is_reported_with_its_option_path_and_reason(tmp_path, capsys) -> None:
    from resetband.cli import main

    examples = Path(__file__).resolve().parent.parent / "examples"
    assert main(["tune", str(examples / "mass.toml"), "--quick", "--out", str(tmp_path), "--export-c",
                 "/proc/resetband-x"]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "invalid --export-c = '/proc/resetband-x': cannot create the folder /proc/resetband-x" in err


# --- Properties: a named resetband error or a correct result, never a raw error, a hang or a silent NaN ----------

ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True) | st.integers(-(10**400), 10**400) | st.booleans()
FEW = settings(max_examples=15, deadline=None)


def _result_or_named_error(call: Callable[[], Any], names: str) -> Any:
    """``call()``, or None where it raised an InvalidParameterError naming one of ``names`` (a regex)."""
    try:
        return call()
    except InvalidParameterError as exc:
        if not re.search(rf"invalid ({names}) = ", str(exc)):
            raise AssertionError(f"the error names another parameter: {exc}") from exc
        return None


@FEW
@given(lo=ANY_FLOAT, hi=ANY_FLOAT)
def test_margins_over_any_omega_range_is_a_finite_result_or_a_named_error(lo, hi) -> None:
    m = _result_or_named_error(lambda: rb.margins(MASS.plant, MASS.controller, omega_range=(lo, hi)), "omega_range")
    assert m is None or math.isfinite(m.peak_sensitivity)


@FEW
@given(delay=st.integers(-(10**12), 10**12) | st.sampled_from([0, 1, 64, 65]) | ANY_FLOAT)
def test_sampled_stability_over_any_delay_is_a_verdict_or_a_named_error(delay) -> None:
    from resetband.sampled import sampled_stability

    lp = MASS.loop()
    st_ = _result_or_named_error(lambda: sampled_stability(lp.plant, lp.controller, lp.fs, delay), "delay")
    if st_ is not None:
        assert st_.stable == (st_.max_abs_pole < 1.0)
        assert math.isfinite(st_.max_abs_pole)


@FEW
@given(window=st.floats(1e-5, 1e40) | ANY_FLOAT, kappa=st.floats(1e-3, 10.0))
def test_an_adaptive_band_over_any_window_runs_finite_or_is_refused_by_name(window, kappa) -> None:
    run = lambda: MASS.loop(reset=rb.AdaptiveBand(kappa, window, 2e-6)).simulate(REF, 0.05, record=False)  # noqa: E731
    result = _result_or_named_error(run, "window")
    assert result is None or all(math.isfinite(v) for v in result.metrics.values())


@FEW
@given(r=ANY_FLOAT, y=ANY_FLOAT)
def test_a_controller_step_over_any_input_is_finite_or_refused_by_name(r, y) -> None:
    ctrl = rb.Controller(MASS.loop())
    u = _result_or_named_error(lambda: ctrl.step(r, y), "r|y_meas")
    assert ctrl.k == 0 if u is None else math.isfinite(u)


@FEW
@given(gamma=ANY_FLOAT, pm=st.floats(-10.0, 200.0) | ANY_FLOAT)
def test_a_cglp_pid_design_over_any_gamma_and_margin_is_a_design_or_a_named_error(gamma, pm) -> None:
    with warnings.catch_warnings(record=True) as caught:  # an unstable design is a design with its verdict
        warnings.simplefilter("always", rb.UnstableDesignWarning)
        d = _result_or_named_error(lambda: rb.design_cglp_pid(MASS.plant, 942.0, pm=pm, gamma=gamma), "gamma|pm")
    warned = any(issubclass(w.category, rb.UnstableDesignWarning) for w in caught)
    if d is None:
        assert not warned
    else:
        assert math.isclose(d.budget["total"], pm - 180.0, abs_tol=1e-6)
        assert warned == (False in (d.stable, d.df_stable, d.sampled_stable))


@FEW
@given(order=st.integers(-3, 60) | ANY_FLOAT)
def test_a_fit_over_any_order_is_a_model_or_a_named_error(order) -> None:
    w = np.geomspace(10.0, 1e4, 60)
    data = rb.FrequencyResponse(w, MASS.plant.frequency_response(w))
    with warnings.catch_warnings():  # an over-sized order may be a fit that says it is poor (FitWarning): a verdict
        warnings.simplefilter("ignore", rb.FitWarning)
        result = _result_or_named_error(lambda: rb.fit(data, order=order), "order")
    assert result is None or np.all(np.isfinite(result.response(w)))


def test_a_toml_tau_beyond_the_longest_run_names_file_section_and_key(tmp_path) -> None:
    from test_config import load_text, toml

    from resetband.config import ConfigError

    with pytest.raises(ConfigError, match=r"\[reset\].*tau = 1e\+20.*\[0, 1e\+09\] s") as info:
        load_text(tmp_path, toml(reset="tau = 1e20"))
    assert info.value.section == "reset"
    assert str(tmp_path) in str(info.value)
