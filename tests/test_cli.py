"""The command line end to end: `resetband study` on a reduced grid for both examples, and its failure modes."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from resetband.cli import main

FIGURES = ["open_loop", "s_sigma", "last_periods", "band_time_response", "s_sigma_vs_delta"]


@pytest.fixture(scope="module")
def mass_study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("mass")
    assert main(["study", "--quick", "--out", str(out)]) == 0
    return out


def test_study_writes_figures_data_results_and_report(mass_study: Path) -> None:
    for name in [*FIGURES, "double_sine"]:
        assert (mass_study / f"{name}.png").stat().st_size > 10_000
        header = (mass_study / f"{name}.csv").read_text().splitlines()[0]
        assert "," in header
    report = (mass_study / "report.md").read_text()
    for heading in ["## Key numbers", "## 1. The loop", "## 2.", "## 3.", "## 4.", "disagrees with the paper"]:
        assert heading in report
    assert "The study took" in report


def test_study_numbers_tell_the_papers_story(mass_study: Path) -> None:
    r = json.loads((mass_study / "results.json").read_text())
    tuned = r["tuning"]["50 rad/s"]
    assert tuned["verified_delta_m"] > tuned["lemma2_delta_m"]
    assert tuned["s_db_verified"]["cold"] < tuned["s_db_zero_crossing"] - 5
    bands = {k: v for k, v in r["time_responses"].items() if "well tuned" in k}
    assert all(v["resets_in_window"] == 0 for v in bands.values())
    assert r["s_sigma"]["largest_quantization_bump_db"] > 5
    assert 0.001 < r["loop"]["S_bls_at_6.4_hz"] < 0.0011
    assert r["double_sine"]["resets_in_window_verified"] == 0
    assert r["wall_time_s"] < 60
    assert len(r["key_numbers"]) >= 5


def test_stage_study_runs_the_band_switch_experiment(tmp_path: Path) -> None:
    assert main(["study", "--example", "stage", "--quick", "--out", str(tmp_path)]) == 0
    r = json.loads((tmp_path / "results.json").read_text())
    exp = r["stage_experiment"]
    assert set(exp) == {"10 nm", "80 nm"}
    assert exp["80 nm"]["80 nm, no noise, well tuned"]["improvement_db"] > 1.0
    assert (tmp_path / "stage_band_switch.png").exists()
    assert abs(r["loop"]["crossover_df_hz"] - 150.0) < 1.0


def test_unknown_example_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["study", "--example", "wafer"])
    assert exc.value.code == 2
    assert "invalid choice: 'wafer'" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("entry", "shows"), [(["-m", "resetband"], "{study,init,tune}"), (["-m", "resetband.study"], "--example")]
)
def test_module_entry_points_show_help(entry: list[str], shows: str) -> None:
    out = subprocess.run([sys.executable, *entry, "--help"], capture_output=True, text=True, check=True).stdout
    assert shows in out


#: Runs ``cli.console()`` as the script does, with a non-daemon thread and an atexit function that print late, an
#: executor never shut down (its thread ends only through the threads' exit functions: joined first, it would hang),
#: an object that prints when the interpreter's teardown deletes it, and stdout replaced by one whose flush fails
#: when argv[2] is "bad-stdout".
_CONSOLE = """
import atexit, io, sys, threading, time
from resetband import cli
class Kept:
    def __del__(self):
        print("torn down")
kept = Kept()
atexit.register(lambda: print("atexit ran"))
threading.Thread(target=lambda: (time.sleep(0.2), print("thread joined"))).start()
from concurrent.futures import ThreadPoolExecutor
pool = ThreadPoolExecutor(1)  # kept and never shut down: its worker thread ends at the exit
pool.submit(time.sleep, 0.01)
if sys.argv[2] == "bad-stdout":
    class Closed(io.StringIO):
        def flush(self):
            raise BrokenPipeError(32, "Broken pipe")
    sys.stdout = Closed()
sys.argv = ["resetband", "init", sys.argv[1]]
cli.console()
print("not reached")
"""


def test_the_script_ends_with_the_status_of_main_after_threads_atexit_and_flush(tmp_path: Path) -> None:
    target = tmp_path / "loop.toml"
    run = subprocess.run([sys.executable, "-c", _CONSOLE, str(target), "ok"], capture_output=True, text=True,
                         timeout=120)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert target.is_file()
    lines = run.stdout.splitlines()
    assert lines[0].startswith("wrote ")
    assert lines[1:] == ["thread joined", "atexit ran"]
    again = subprocess.run([sys.executable, "-c", _CONSOLE, str(target), "ok"], capture_output=True, text=True,
                           timeout=120)  # fmt: skip
    assert again.returncode == 2
    assert "exists" in again.stderr
    assert "atexit ran" in again.stdout
    closed = subprocess.run([sys.executable, "-c", _CONSOLE, str(tmp_path / "b.toml"), "bad-stdout"],
                            capture_output=True, text=True, timeout=120)  # fmt: skip
    assert closed.returncode == 120
    assert (tmp_path / "b.toml").is_file()


def test_under_a_profiler_the_script_exits_normally_and_the_profile_is_written(tmp_path: Path) -> None:
    stats = tmp_path / "init.prof"
    run = subprocess.run([sys.executable, "-m", "cProfile", "-o", str(stats), "-m", "resetband", "init",
                          str(tmp_path / "a.toml")], capture_output=True, text=True)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert stats.stat().st_size > 0
    assert (tmp_path / "a.toml").is_file()


def test_python_m_resetband_runs_the_command(tmp_path: Path) -> None:
    run = subprocess.run([sys.executable, "-m", "resetband", "init", str(tmp_path / "a.toml")], capture_output=True,
                         text=True)  # fmt: skip
    assert run.returncode == 0
    assert run.stdout.startswith("wrote ")
    assert (tmp_path / "a.toml").is_file()
    version = subprocess.run([sys.executable, "-m", "resetband", "--version"], capture_output=True, text=True)
    assert version.returncode == 0
    assert version.stdout.startswith("resetband ")


def test_python_m_resetband_study_equals_the_command(tmp_path: Path) -> None:
    subprocess.run(
        [sys.executable, "-m", "resetband.study", "--quick", "--out", str(tmp_path)], capture_output=True, check=True
    )
    assert {"report.md", "results.json", "s_sigma.png"} <= {p.name for p in tmp_path.iterdir()}


EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_tune_prints_the_band_and_writes_the_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tune", str(EXAMPLES / "stage.toml"), "--quick", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Reset band (Lemma 2)" in out
    assert "recommended delta" in out
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["verified"]["delta_m"] > 0
    assert r["verified"]["recommended_m"] == pytest.approx(r["verified"]["delta_m"] * r["verified"]["safety_factor"])
    for name in ["open_loop", "s_sigma", "s_sigma_vs_delta", "band_time_response"]:
        assert (tmp_path / f"{name}.png").exists()
    band = next(v for k, v in r["time_responses"].items() if k.startswith("band"))
    assert band["resets_window"] == 0


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[plant]\nnum = [1.0]\n", r"missing sections? \[controller\]"),
        ("[plant\nnum = 1", r"line 1"),
    ],
)
def test_tune_with_a_bad_config_gives_one_clear_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, message: str
) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    assert main(["tune", str(cfg), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "resetband tune: error:" in err
    assert len(err.strip().splitlines()) == 1
    assert re.search(message, err), err


def test_tune_with_a_bad_encoder_names_the_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = (EXAMPLES / "mass.toml").read_text()
    bad = re.sub(r"(?m)^bits\s*=.*$", "bits = -3", text)
    assert bad != text
    cfg = tmp_path / "bad.toml"
    cfg.write_text(bad)
    assert main(["tune", str(cfg)]) == 2
    assert re.search(r"\[encoder\] bits = -3: must be an integer", capsys.readouterr().err)


def test_tune_with_a_missing_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["tune", str(tmp_path / "nope.toml")]) == 2
    assert "nope.toml" in capsys.readouterr().err
