"""A measured plant in the ``resetband tune`` config: ``[plant] frd = "file.csv"`` with ``fit_order``. The shipped
examples/stage_frd.toml and its data (rewritten identically by make_stage_frf.py) against the stage model; the
analysis on the data and the loop on the fit; each bad key one ConfigError naming file, section and key, paths
that leave the config's folder refused; and ``resetband tune examples/stage_frd.toml`` end to end."""

from __future__ import annotations

import importlib.util
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import resetband as rb
from resetband.cli import main
from resetband.config import ConfigError, load_config, parse_config

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
STAGE = rb.examples.stage()
F_HZ = np.geomspace(1.0, 2000.0, 200)
G = STAGE.plant.frequency_response(2 * np.pi * F_HZ)
ROWS = zip(F_HZ.tolist(), G.tolist(), strict=True)
CSV = "freq_hz,re,im\n" + "\n".join(f"{f!r},{g.real!r},{g.imag!r}" for f, g in ROWS)
REST = (EXAMPLES / "stage.toml").read_text().split("[controller]", 1)[1]


def config(folder: Path, plant: str, csv: str | None = CSV, name: str = "cfg.toml") -> Path:
    """A stage config in ``folder`` with the given [plant] body and ``frf.csv`` beside it."""
    folder.mkdir(parents=True, exist_ok=True)
    if csv is not None:
        (folder / "frf.csv").write_text(csv)
    path = folder / name
    path.write_text(f"[plant]\n{plant}\n\n[controller]{REST}")
    return path


def test_the_shipped_data_is_what_its_generator_writes(tmp_path: Path) -> None:
    spec = importlib.util.spec_from_file_location("make_stage_frf", EXAMPLES / "make_stage_frf.py")
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.main(tmp_path / "again.csv")
    assert (tmp_path / "again.csv").read_text() == (EXAMPLES / "stage_frf.csv").read_text()
    f, p = module.measured_stage()
    data = rb.FrequencyResponse.from_csv(EXAMPLES / "stage_frf.csv")
    np.testing.assert_allclose(data.freq_hz, f, rtol=1e-9)
    np.testing.assert_allclose(data.response, p, rtol=1e-8)
    noise = p / STAGE.plant.frequency_response(2 * np.pi * f) - 1
    assert np.sqrt(np.mean(np.abs(noise) ** 2)) == pytest.approx(0.01, rel=0.15)  # 1 % complex noise


def test_stage_frd_toml_analyses_the_data_and_simulates_the_fit() -> None:
    cfg = load_config(EXAMPLES / "stage_frd.toml")
    assert isinstance(cfg.frd, rb.FrequencyResponse)
    assert cfg.fit is not None
    assert cfg.plant is cfg.frd
    assert cfg.loop.plant is cfg.fit.system
    true_poles = np.roots([1.0, 0.7413, 243.3])
    for p in true_poles:
        assert np.min(np.abs(cfg.fit.poles - p)) < 0.01 * abs(p)
    ref = STAGE.amplitude, 2 * np.pi * 7.9, STAGE.quantizer.q
    on_data = rb.delta_lemma2(cfg.frd, STAGE.controller, *ref)
    assert cfg.lemma2().delta == pytest.approx(on_data.delta, rel=1e-12)
    on_fit = rb.delta_lemma2(cfg.fit.system, STAGE.controller, *ref)
    assert cfg.lemma2(cfg.loop.plant).delta == pytest.approx(on_fit.delta, rel=1e-12)
    truth = load_config(EXAMPLES / "stage.toml").lemma2().delta
    assert cfg.lemma2().delta == pytest.approx(truth, rel=5e-3)  # 1 % noise in the data
    assert "measured, 300 points" in cfg.summary()


def test_fit_options_reach_the_fit(tmp_path: Path) -> None:
    plant = 'frd = "frf.csv"\nfit_order = 2\nfit_range_hz = [2.0, 500.0]\nfit_integrators = 0\nfit_relative_degree = 2'
    cfg = load_config(config(tmp_path, plant))
    assert cfg.fit is not None
    assert cfg.fit.data.freq_hz[0] >= 2.0
    assert cfg.fit.data.freq_hz[-1] <= 500.0
    assert cfg.frd is not None
    assert len(cfg.frd) == 200  # the analysis keeps all the data
    assert (cfg.fit.integrators, cfg.fit.relative_degree) == (0, 2)
    again = parse_config(cfg.to_dict(), "/")
    assert again.fit is not None
    np.testing.assert_array_equal(again.fit.system.A, cfg.fit.system.A)
    assert again.lemma2().delta == cfg.lemma2().delta


def test_a_subfolder_inside_the_config_folder_is_fine(tmp_path: Path) -> None:
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "frf.csv").write_text(CSV)
    cfg = load_config(config(tmp_path, 'frd = "data/frf.csv"\nfit_order = 2', csv=None))
    assert cfg.frd is not None
    assert cfg.frd.name == "frf"


@pytest.mark.parametrize(
    ("plant", "message"),
    [
        ('frd = "frf.csv"', r"\[plant\] missing key 'fit_order'"),
        ('frd = "frf.csv"\nfit_order = 2.5', r"\[plant\] fit_order = 2\.5: must be an integer in \[1, 16\]"),
        ('frd = "frf.csv"\nfit_order = 2\nnum = [1.0]', r"\[plant\] unknown key 'num'"),
        ('frd = 3\nfit_order = 2', r"\[plant\] frd = 3: must be a string"),
        ('frd = "nope.csv"\nfit_order = 2', r"\[plant\] frd = \"nope\.csv\": file not found"),
        ('frd = "frf.csv"\nfit_order = 2\nfit_range_hz = [5.0]', r"fit_range_hz = \[5\.0\]: must be \[lo, hi\]"),
        ('frd = "frf.csv"\nfit_order = 2\nfit_range_hz = [5.0, 1.0]', r"must be \[lo, hi\] with 0 < lo < hi"),
        ('frd = "frf.csv"\nfit_order = 2\nfit_range_hz = [3e3, 4e3]', r"keeps fewer than 2 of the measured points"),
        ('frd = "frf.csv"\nfit_order = 2\nfit_integrators = 3', r"fit_integrators = 3: must be an integer in \[0, 2\]"),
        ('frd = "frf.csv"\nfit_order = 2\nfit_relative_degree = 0', r"fit_relative_degree = 0: must be an integer"),
        ('frd = "frf.csv"\nfit_order = 2\nfrd_delay = -1e-6', r"frd_delay = -1e-06: must be a number >= 0"),
        ('frd = "frf.csv"\nfit_order = 2\nfrd_delay = "guess"', r"frd_delay = \"guess\": must be the delay in s"),
        ('frd = "frf.csv"\nfit_order = 250', r"fit_order = 250: must be an integer in \[1, 16\]"),
    ],
)
def test_bad_frd_keys_give_one_error_naming_the_key(tmp_path: Path, plant: str, message: str) -> None:
    path = config(tmp_path, plant)
    with pytest.raises(ConfigError, match=re.escape(str(path)) + ": " + ".*" + message) as info:
        load_config(path)
    assert info.value.section == "plant"


def test_malformed_data_names_the_data_file_line_and_column(tmp_path: Path) -> None:
    path = config(tmp_path, 'frd = "frf.csv"\nfit_order = 2', csv="freq_hz,re,im\n1,1,0\n2,1,zz\n")
    with pytest.raises(ConfigError, match=r"\[plant\] frd: .*frf\.csv: line 3, column 3 \(im\): 'zz' is not a number"):
        load_config(path)


def test_a_fit_that_cannot_be_made_is_a_plant_error(tmp_path: Path) -> None:
    path = config(tmp_path, 'frd = "frf.csv"\nfit_order = 2', csv="freq_hz,re,im\n1,1,0\n")
    with pytest.raises(ConfigError, match=r"\[plant\] frd: .*needs at least 2 data rows"):
        load_config(path)


@pytest.mark.parametrize("where", ["../frf.csv", "sub/../../frf.csv", "ABSOLUTE", "link.csv"])
def test_data_outside_the_config_folder_is_refused(tmp_path: Path, where: str) -> None:
    (tmp_path / "frf.csv").write_text(CSV)
    folder = tmp_path / "configs"
    folder.mkdir()
    (folder / "link.csv").symlink_to(tmp_path / "frf.csv")
    name = str(tmp_path / "frf.csv") if where == "ABSOLUTE" else where
    path = config(folder, f"frd = {json.dumps(name)}\nfit_order = 2", csv=None)
    with pytest.raises(ConfigError, match=r"\[plant\] frd = .*: must be a file inside the config file's folder"):
        load_config(path)


# --- the delay the data contain -----------------------------------------------------------------------------------
TAU = 1.5 / 10e3  # ZOH + one sample of computation delay at the stage's 10 kHz
G_DELAYED = G * np.exp(-1j * 2 * np.pi * F_HZ * TAU)
CSV_DELAYED = "freq_hz,re,im\n" + "\n".join(
    f"{f!r},{g.real!r},{g.imag!r}" for f, g in zip(F_HZ.tolist(), G_DELAYED.tolist(), strict=True)
)


def delayed_config(folder: Path, plant: str, delay: int) -> Path:
    path = config(folder, plant, csv=CSV_DELAYED)
    path.write_text(path.read_text().replace("fs = 10e3 ", f"delay = {delay}\nfs = 10e3 "))
    return path


@pytest.mark.parametrize("frd_delay", ["150e-6", '"estimate"'])
def test_frd_delay_fits_the_data_without_it_and_the_loop_counts_it_once(tmp_path: Path, frd_delay: str) -> None:
    cfg = load_config(delayed_config(tmp_path, f'frd = "frf.csv"\nfit_order = 2\nfrd_delay = {frd_delay}', 1))
    assert cfg.fit is not None
    assert cfg.fit.delay == pytest.approx(TAU, abs=0.05 / 10e3)
    np.testing.assert_allclose(cfg.fit.system.frequency_response(2 * np.pi * F_HZ), G, rtol=1e-4)
    assert cfg.loop.plant is cfg.fit.system
    assert cfg.loop.plant_delay == cfg.fit.delay
    assert cfg.frd is not None
    assert cfg.frd.delay == pytest.approx(cfg.fit.delay, rel=1e-12)


def test_frd_delay_against_a_loop_without_computation_delay_warns_naming_both(tmp_path: Path) -> None:
    path = delayed_config(tmp_path, 'frd = "frf.csv"\nfit_order = 2\nfrd_delay = 150e-6', 0)
    with pytest.warns(rb.DelayWarning, match=r"150 us is 1\.5 samples .* 0\.5 \(ZOH\) \+ 0 \(delay\) = 0\.5 samples"):
        load_config(path)


def test_tune_reports_the_delay_and_its_split(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = delayed_config(tmp_path / "cfg", 'frd = "frf.csv"\nfit_order = 2\nfrd_delay = "estimate"', 1)
    assert main(["tune", str(path), "--quick", "--out", str(tmp_path / "out")]) == 0
    capsys.readouterr()
    d = json.loads((tmp_path / "out" / "results.json").read_text())["measured_plant"]["delay"]
    assert d["source"] == "estimated"
    assert d["samples"] == pytest.approx(1.5, abs=0.05)
    assert (d["zoh_samples"], d["computation_samples"]) == (0.5, 1)
    assert d["remainder_samples"] == pytest.approx(0.0, abs=0.05)
    assert "0.5 (ZOH) + 1 (computation delay)" in (tmp_path / "out" / "report.md").read_text()


# --- the command line ----------------------------------------------------------------------------------------------
def test_tune_runs_on_the_measured_stage_and_reports_data_and_fit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["tune", str(EXAMPLES / "stage_frd.toml"), "--quick", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert re.search(r"measured plant: Lemma 2 delta [\d.]+ nm on the data, [\d.]+ nm on the fit", out)
    r = json.loads((tmp_path / "results.json").read_text())
    m = r["measured_plant"]
    assert m["on_data"]["lemma2_delta_m"] == pytest.approx(r["lemma2"]["delta_m"])
    assert m["on_fit"]["lemma2_delta_m"] == pytest.approx(m["on_data"]["lemma2_delta_m"], rel=0.01)
    assert m["on_data"]["crossover_df_hz"] == pytest.approx(150.0, rel=0.01)
    assert m["fit"]["max_error_db"] < 0.3
    assert r["verified"]["verified"]
    assert r["verified"]["delta_m"] == pytest.approx(r["lemma2"]["delta_m"], rel=0.2)
    for name in ["fit", "open_loop", "s_sigma", "s_sigma_vs_delta", "band_time_response"]:
        assert (tmp_path / f"{name}.png").exists()
    report = (tmp_path / "report.md").read_text()
    assert "| Lemma 2 delta |" in report
    assert not math.isnan(m["on_fit"]["phase_margin_df_deg"])


def test_readme_measured_frf_example_runs_as_printed(monkeypatch: pytest.MonkeyPatch) -> None:
    text = (EXAMPLES.parent / "README.md").read_text()
    section = text.split("### From a measured FRF", 1)[1]
    block = re.search(r"```python\n(.*?)```", section, re.S)
    assert block is not None
    monkeypatch.chdir(EXAMPLES.parent)
    namespace: dict[str, object] = {}
    exec(compile(block.group(1), "README.md", "exec"), namespace)
    rule, tuned = namespace["rule"], namespace["tuned"]
    assert rule.delta == pytest.approx(67.4e-9, rel=1e-3)  # type: ignore[attr-defined]
    assert tuned.delta == pytest.approx(71.4e-9, rel=1e-3)  # type: ignore[attr-defined]
