"""Filters and automatic loop shaping in a TOML file, and `resetband tune` on an unstable flexible stage: the design
is printed and the advice names the resonance, not the crossover."""

from __future__ import annotations

import math
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

import resetband as rb
from resetband.cli import main
from resetband.config import ConfigError, load_config

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
BASE = """
[plant]
{plant}
[controller]
{controller}
[sampling]
fs = 10e3
delay = 1
[encoder]
resolution = 10e-9
[reference]
amplitude = 30e-6
frequency_hz = 5.0
"""
MASS = 'num = [1.0]\nden = [1.0, 0.0, 0.0]'
FLEX_DATA = 'frd = "flexible_frf.csv"\nfit_order = 6\nfit_integrators = 2\nfrd_delay = "estimate"'


def _write(tmp_path: Path, plant: str, controller: str) -> Path:
    shutil.copy(EXAMPLES / "flexible_frf.csv", tmp_path / "flexible_frf.csv")
    path = tmp_path / "loop.toml"
    path.write_text(BASE.format(plant=plant, controller=controller), encoding="utf-8")
    return path


def test_filters_after_a_given_controller(tmp_path: Path) -> None:
    ctrl = ('type = "cglp_pid"\nK = 6.0954e5\nwi = 94.0\nwd = 530.0\nwt = 1680.0\nwra = 160.0\nwr = 172.0\n'
            'wf = 9420.0\ngamma = 0.5\nfilters = [{notch = {omega_c_hz = 420, zeta_zero = 0.02, zeta_pole = 0.3}}, '
            '{lowpass2 = {omega_hz = 2000, zeta = 0.7}}]')  # fmt: skip
    cfg = load_config(_write(tmp_path, MASS, ctrl))
    want = rb.series(rb.examples.mass().controller, rb.notch(420, 0.02, 0.3, hz=True), rb.lowpass2(2000, 0.7, hz=True))
    w = np.geomspace(10, 3e4, 100)
    np.testing.assert_allclose(cfg.loop.controller.frequency_response(w), want.frequency_response(w), rtol=1e-12)
    assert cfg.to_dict()["controller"]["filters"][0]["notch"]["omega"] == pytest.approx(2 * math.pi * 420)


def test_design_with_filters_counts_them(tmp_path: Path) -> None:
    ctrl = ("design = {omega_c_hz = 150, pm = 40, gamma = 0.5, filters = [{notch = {omega_c_hz = 420, zeta_zero = "
            "0.02, zeta_pole = 0.3}}, {lowpass2 = {omega_hz = 2000, zeta = 0.7}}]}")  # fmt: skip
    cfg = load_config(_write(tmp_path, MASS, ctrl))
    assert [next(iter(f)) for f in cfg.design.params["filters"]] == ["notch", "lowpass2"]
    l_wc = complex(rb.loop_df(cfg.plant, cfg.loop.controller, [2 * math.pi * 150])[0])
    assert abs(l_wc) == pytest.approx(1.0, abs=1e-9)
    assert 180 + math.degrees(math.atan2(l_wc.imag, l_wc.real)) == pytest.approx(40.0, abs=0.1)


@pytest.mark.parametrize(
    ("filters", "key"),
    [
        ("[{bandstop = {omega = 1.0}}]", "bandstop"),
        ("[{notch = {omega_hz = 420, zeta_zero = 0.02}}]", "zeta_pole"),
        ("[{notch = {omega_hz = 420, omega = 3.0, zeta_zero = 0.02, zeta_pole = 0.3}}]", "omega"),
        ("[{lowpass = {omega_hz = -5}}]", "omega_hz"),
        ("[{lowpass2 = {omega_hz = 6000, zeta = 0.7}}]", "Nyquist"),
    ],
)
def test_bad_filters_are_config_errors_naming_the_key(tmp_path: Path, filters: str, key: str) -> None:
    ctrl = f"design = {{omega_c_hz = 150, pm = 40, gamma = 0.5, filters = {filters}}}"
    with pytest.raises(ConfigError, match=key):
        load_config(_write(tmp_path, MASS, ctrl))


def test_shape_true_gives_a_stable_sampled_loop(tmp_path: Path) -> None:
    cfg = load_config(_write(tmp_path, FLEX_DATA, "design = {omega_c_hz = 100, pm = 60, gamma = 0.5, shape = true}"))
    assert len(cfg.design.steps) == 2
    true = rb.sampled_stability(rb.examples.flexible().plant, cfg.loop.controller, 10e3, 1)
    assert true.stable
    assert cfg.loop.sampled_stability().stable


def test_tune_prints_the_design_and_advises_a_notch_on_an_unstable_stage(tmp_path: Path, capsys) -> None:
    path = _write(tmp_path, FLEX_DATA, "design = {omega_c_hz = 100, pm = 60, gamma = 0.5}")
    with warnings.catch_warnings():  # as a user runs it (pytest's filterwarnings=error would raise the warning)
        warnings.simplefilter("default", rb.ResetbandWarning)
        status = main(["tune", str(path), "--out", str(tmp_path / "out"), "--quick"])
    out, err = capsys.readouterr()
    assert status == 2
    assert "resetband tune: warning: UnstableDesignWarning: " in err  # the command line shows warnings on one line
    assert "CgLp-PID designed for crossover" in out
    assert "UNSTABLE" in out
    assert "notch" in err
    assert "shape = true" in err
    assert "420" in err
    assert "add phase lead at the crossover" not in err
    assert "sampling and the delay cost the phase" not in err
