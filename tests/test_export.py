"""The C export: the generated controller, compiled with the machine's C compiler (C99, -Wall -Wextra -Werror
-pedantic -ffp-contract=off -O2, no -lm), returns the simulator's u over 2 s at 10 kHz bit for bit in double
precision for every law that can run on a target (both examples, a schedule switched by _set_law), within single
precision's rounding in float; it has no heap, no writable globals and no library call; _set_law checks its
arguments; the files document themselves and are never written over a file resetband did not write.

Skipped only when there is no C compiler and the environment variable CI is not set."""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_laws import CASES, MASS

import resetband as rb
from resetband.errors import InvalidParameterError
from resetband.export_code import TOLERANCE

CC = shutil.which("cc")
if CC is None and os.environ.get("CI"):
    pytest.fail("no C compiler (cc) on the PATH: CI must compile and run the exported C code", pytrace=False)
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (cc) on the PATH to compile the exported C code")

FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off", "-O2"]
STAGE = rb.examples.stage()
LOOPS = {
    "zero_crossing_quantized": MASS.loop(),
    "band_20um": MASS.loop(reset=rb.ResetBand(20e-6)),
    "zero_crossing_then_band": MASS.loop(reset=rb.Schedule([(0.0, rb.ZeroCrossing()), (1.0, rb.ResetBand(20e-6))])),
    "stage": STAGE.loop(),
    **{name: MASS.loop(reset=law) for name, (law, _) in CASES.items() if name != "varying"},
    "observer_delay_saturation": MASS.loop(reset=CASES["observer_zc"][0], delay=2, u_limit=400.0),
}


def _reference(name: str) -> rb.Sine:
    return rb.Sine(30e-6, 50.0) if name == "stage" else rb.Sine(5e-3, 50.0)


def _saturating(name: str) -> Any:
    """The vectors of the loop with a 400 N limit drive u beyond it: export_c says so."""
    if name == "observer_delay_saturation":
        return pytest.warns(rb.DivergenceWarning, match="saturate the actuator")
    return contextlib.nullcontext()


def _build(folder: Path, name: str = "rb_controller", main: str | None = None) -> Path:
    sources = [f"{name}.c", main or f"{name}_test.c"]
    exe = folder / ("main" if main else f"{name}_test")
    out = subprocess.run([CC, *FLAGS, *sources, "-o", str(exe)], cwd=folder, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return exe


def _harness(folder: Path, seconds: float = 0.02) -> tuple[int, dict[str, float], np.ndarray, str]:
    exe = _build(folder)
    out = subprocess.run([str(exe), "rb_controller_vectors.csv", "u.txt", str(seconds)], cwd=folder,
                         capture_output=True, text=True)  # fmt: skip
    line = next(x for x in out.stdout.splitlines() if x.startswith("samples="))
    values = {k: float(v) for k, v in (item.split("=") for item in line.split())}
    return out.returncode, values, np.loadtxt(folder / "u.txt"), out.stdout


@pytest.mark.parametrize("name", sorted(LOOPS))
def test_double_build_returns_the_simulated_u_bit_for_bit(name, tmp_path) -> None:
    loop = LOOPS[name]
    with _saturating(name):
        exp = rb.export_c(loop, tmp_path, reference=_reference(name))
    rc, v, u, text = _harness(tmp_path)
    run = loop.simulate(_reference(name), 2.0)
    assert run.u.size == 20000
    assert run.n_resets > 0
    np.testing.assert_array_equal(u.view(np.uint64), run.u.view(np.uint64))
    assert rc == 0, text
    assert v["relative_deviation"] == 0
    assert v["identical"] == v["samples"] == 20000
    assert v["resets"] == run.n_resets
    assert v["reset_instants_differ"] == 0
    assert exp.switches == ((10000, 1),) if name == "zero_crossing_then_band" else exp.switches == ()


@pytest.mark.parametrize("name", ["band_20um", "stage", "hysteresis", "lowpass_zc", "observer_tau"])
def test_float_build_is_within_single_precision_rounding(name, tmp_path) -> None:
    rb.export_c(LOOPS[name], tmp_path, precision="float", reference=_reference(name))
    rc, v, _u, text = _harness(tmp_path)
    assert rc == 0, text
    assert 1e-8 < v["relative_deviation"] <= TOLERANCE["float"]  # rounding, not bit identity
    assert v["reset_instants_differ"] == 0


def test_float_build_reports_a_moved_zero_crossing_reset(tmp_path) -> None:
    # 5 mm is resolved to 0.47 nm in single precision: near the sine's peaks the measured error crosses zero more
    # slowly than that, and the float build decides some crossings one sample off. The harness says so and fails.
    rb.export_c(LOOPS["zero_crossing_quantized"], tmp_path, precision="float", reference=rb.Sine(5e-3, 50.0))
    rc, v, _, text = _harness(tmp_path)
    assert rc == 1
    assert v["reset_instants_differ"] > 0
    assert "reset instants differ" in text
    assert "FAIL" in text


def test_code_has_no_heap_no_writable_globals_and_no_library_call(tmp_path) -> None:
    rb.export_c(LOOPS["observer_tau"], tmp_path)
    src = (tmp_path / "rb_controller.c").read_text()
    assert not re.search(r"\b(malloc|calloc|realloc|free)\b", src)
    obj = tmp_path / "rb_controller.o"
    subprocess.run([CC, *FLAGS, "-c", "rb_controller.c", "-o", str(obj)], cwd=tmp_path, check=True)
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("no nm to list the object's symbols")
    symbols = subprocess.run([nm, str(obj)], capture_output=True, text=True, check=True).stdout.split("\n")
    kinds = {s.split()[-2]: s.split()[-1] for s in symbols if len(s.split()) >= 2}
    assert not {k for k in kinds if k in "bBdDcC"}, symbols  # no .data / .bss: every table is const
    assert [s for s in symbols if " U " in f" {s}"] == [], "calls into a library (fabs must be inlined)"
    public = sorted(name for kind, name in (s.split()[-2:] for s in symbols if len(s.split()) >= 2) if kind == "T")
    assert public == ["rb_controller_init", "rb_controller_resets", "rb_controller_set_law", "rb_controller_step"]


SET_LAW_MAIN = r"""
#include "rb_controller.h"
#include <math.h>
#include <stdio.h>
int main(void)
{
    rb_controller_state s;
    rb_controller_init(&s);
    printf("%d %d %d %d %d %d\n", rb_controller_set_law(&s, 2, -1.0), rb_controller_set_law(&s, -1, 0.0),
           rb_controller_set_law(&s, 1, NAN), rb_controller_set_law(&s, 1, HUGE_VAL),
           rb_controller_set_law(&s, 2, 1.0), rb_controller_set_law(&s, 0, 123.0));
    return 0;
}
"""


def test_set_law_refuses_unknown_codes_and_bad_parameters(tmp_path) -> None:
    sched = rb.Schedule([(0.0, rb.ZeroCrossing()), (0.5, rb.ResetBand(2e-5)), (1.0, rb.HysteresisBand(1e-5, 4e-5))])
    rb.export_c(MASS.loop(reset=sched), tmp_path)
    (tmp_path / "main.c").write_text(SET_LAW_MAIN)
    out = subprocess.run([str(_build(tmp_path, main="main.c"))], capture_output=True, text=True, check=True)
    # code 2 as exported: ok; code -1: unknown; NaN and inf: refused; delta_on 1 m > delta_off: refused; a zero
    # crossing ignores its parameter.
    assert out.stdout.split() == ["0", "-1", "-1", "-1", "-1", "0"]


def test_set_law_parameter_retunes_the_band_on_the_target(tmp_path) -> None:
    # Exported with 10 um, switched at sample 0 to 20 um by _set_law: the simulator's 20 um run.
    rb.export_c(MASS.loop(reset=rb.ResetBand(20e-6)), tmp_path / "want")
    rb.export_c(MASS.loop(reset=rb.ResetBand(10e-6)), tmp_path / "got")
    harness = (tmp_path / "got" / "rb_controller_test.c").read_text()
    retune = "rb_controller_init(&s);\n    rb_controller_set_law(&s, 0, 20e-6);"
    harness = harness.replace("rb_controller_init(&s);", retune)
    (tmp_path / "got" / "rb_controller_test.c").write_text(harness)
    shutil.copy(tmp_path / "want" / "rb_controller_vectors.csv", tmp_path / "got" / "rb_controller_vectors.csv")
    rc, v, _, text = _harness(tmp_path / "got")
    assert rc == 0, text
    assert v["identical"] == 20000


def test_files_document_themselves(tmp_path) -> None:
    sched = rb.Schedule([(0.0, rb.ZeroCrossing()), (1.0, rb.TimeRegularized(rb.ResetBand(20e-6), 1e-3))])
    exp = rb.export_c(MASS.loop(reset=sched), tmp_path, name="stage_ctrl", reference=rb.Sine(5e-3, 50.0))
    header = exp.header.read_text()
    assert f"generated by resetband {rb.__version__}" in header
    assert "fs          10000 Hz" in header
    assert "#define STAGE_CTRL_FS 10000.0" in header
    c = MASS.controller
    assert f"A_rho = diag({', '.join(f'{v:.17g}' for v in c.A_rho)})" in header
    assert f"{c.C[1]:.17g}" in header
    assert "0  zero crossing" in header
    assert "1  reset band, delta = 2.0000000000000002e-05 m" in header
    assert "minimum dwell 10 samples" in header
    assert "simulated from t = 1 s" in header
    assert exp.laws[1].startswith("reset band")
    assert exp.switches == ((10000, 1),)
    assert exp.code_lines == len(header.splitlines()) + len(exp.source.read_text().splitlines())
    # Every matrix entry is a literal with 17 significant digits that round-trips to the core's number.
    m = rb.Controller(MASS.loop()).matrices()["controller"]
    src = exp.source.read_text()
    for entry in np.ravel(m["phi_jump"]).tolist() + m["cu"] + [m["gu_jump"]]:
        assert f"{entry:.17g}" in src or f"{entry:.17g}.0" in src
    assert float(f"{m['cu'][1]:.17g}") == m["cu"][1]
    rows = np.loadtxt(exp.vectors, delimiter=",", skiprows=2)
    run = MASS.loop(reset=sched).simulate(rb.Sine(5e-3, 50.0), 2.0)
    np.testing.assert_array_equal(rows[:, 0], run.r)
    np.testing.assert_array_equal(rows[:, 1], run.y_q)
    np.testing.assert_array_equal(rows[:, 2], run.u)
    np.testing.assert_array_equal(rows[:, 3] == 1, run.reset)


def test_reference_and_duration_set_the_vectors(tmp_path) -> None:
    exp = rb.export_c(MASS.loop(), tmp_path, reference=rb.Sine(1e-3, 100.0), duration=0.25)
    rows = np.loadtxt(exp.vectors, delimiter=",", skiprows=2)
    assert rows.shape == (2500, 4)
    np.testing.assert_allclose(rows[:, 0], 1e-3 * np.sin(100.0 * np.arange(2500) / MASS.fs), atol=1e-15)


def test_a_varying_band_is_refused_with_what_to_do(tmp_path) -> None:
    with pytest.raises(InvalidParameterError, match=r"varying band .* not exported.*_set_law"):
        rb.export_c(MASS.loop(reset=rb.ResetBand(np.full(20000, 1e-5))), tmp_path)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"name": "2fast"}, "name"),
        ({"name": "int"}, "name"),
        ({"name": "a-b"}, "name"),
        ({"precision": "half"}, "precision"),
        ({"duration": -1.0}, "duration"),
    ],
)
def test_bad_arguments_are_refused_by_name(kwargs, match, tmp_path) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        rb.export_c(MASS.loop(), tmp_path, **kwargs)


def test_a_file_resetband_did_not_write_is_never_replaced(tmp_path) -> None:
    mine = tmp_path / "rb_controller.c"
    mine.write_text("/* my firmware */\n")
    with pytest.raises(InvalidParameterError, match="not written by resetband"):
        rb.export_c(MASS.loop(), tmp_path)
    assert mine.read_text() == "/* my firmware */\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rb_controller.c"]
    rb.export_c(MASS.loop(), tmp_path, force=True)
    assert "generated by resetband" in mine.read_text()
    rb.export_c(MASS.loop(reset=rb.ResetBand(2e-5)), tmp_path)  # its own files: replaced
    assert "reset band" in (tmp_path / "rb_controller.h").read_text()


def test_code_size_and_step_cost_are_measured(tmp_path) -> None:
    exp = rb.export_c(LOOPS["band_20um"], tmp_path)
    rc, v, _, _ = _harness(tmp_path, seconds=0.2)
    assert rc == 0
    assert 1000 < exp.code_bytes < 20000
    assert 100 < exp.code_lines < 400
    assert 0 < v["ns_per_step"] < 10_000
    assert math.isfinite(v["ns_per_step"])


EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_tune_export_c_writes_the_tuned_band(tmp_path, capsys) -> None:
    from resetband.cli import main

    out, c_dir = tmp_path / "report", tmp_path / "c"
    assert main(["tune", str(EXAMPLES / "mass.toml"), "--quick", "--out", str(out), "--export-c", str(c_dir)]) == 0
    assert "wrote the controller as C code" in capsys.readouterr().out
    r = json.loads((out / "results.json").read_text())
    delta = r["verified"]["recommended_m"]
    assert f"reset band, delta = {delta:.17g} m" in (c_dir / "rb_controller.h").read_text()
    rc, v, _, text = _harness(c_dir)
    assert rc == 0, text
    assert v["identical"] == v["samples"]
    assert "## The controller as C code" in (out / "report.md").read_text()
    # Its own folder again: allowed.
    assert main(["tune", str(EXAMPLES / "mass.toml"), "--quick", "--out", str(out), "--export-c", str(c_dir)]) == 0


def test_tune_never_writes_c_files_over_a_foreign_folder(tmp_path, capsys) -> None:
    from resetband.cli import main

    c_dir = tmp_path / "firmware"
    c_dir.mkdir()
    (c_dir / "main.c").write_text("int main(void) { return 0; }\n")
    args = ["tune", str(EXAMPLES / "mass.toml"), "--quick", "--out", str(tmp_path / "r"), "--export-c", str(c_dir)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "--export-c" in err
    assert "--force" in err
    assert not (tmp_path / "r" / "results.json").exists(), "refused before the computation"
    assert sorted(p.name for p in c_dir.iterdir()) == ["main.c"]
    assert main([*args, "--force"]) == 0
    assert (c_dir / "main.c").read_text() == "int main(void) { return 0; }\n"
    assert (c_dir / "rb_controller.c").exists()
    (tmp_path / "file").write_text("x")
    assert main([*args[:-1], str(tmp_path / "file")]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err


README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_target_section_runs_as_printed(tmp_path, monkeypatch) -> None:
    section = README.read_text().split("### Running the tuned controller on a target", 1)[1].split("\n## ", 1)[0]
    commands = re.search(r"```bash\n(.*?)```", section, re.S).group(1).splitlines()
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    exec(compile(code, "README.md", "exec"), namespace)
    np.testing.assert_array_equal(namespace["u"], namespace["run"].u)  # type: ignore[attr-defined]
    assert [p.name for p in namespace["files"].files] == [  # type: ignore[attr-defined]
        "rb_controller.h", "rb_controller.c", "rb_controller_test.c", "rb_controller_vectors.csv"]  # fmt: skip
    assert commands[0].startswith("resetband tune my_stage.toml --export-c controller/")  # run by the tests above
    for command in commands[1:]:
        argv = command.split("#")[0].split()
        argv[0] = CC if argv[0] == "cc" else argv[0]
        out = subprocess.run(argv, capture_output=True, text=True)
        assert out.returncode == 0, out.stdout + out.stderr
    assert "PASS" in out.stdout
