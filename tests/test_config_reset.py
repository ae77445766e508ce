"""``[reset]`` in the tune config: every law and wrapper equals the same law built in Python (bit-identical
runs), bad keys are one ConfigError each, and ``resetband tune`` reports the configured law."""

from __future__ import annotations

import numpy as np
import pytest
from test_config import load_text, toml

import resetband as rb
from resetband.config import ConfigError

MASS = rb.examples.mass()
REF = rb.Sine(5e-3, 50.0)


def _same_run(a: rb.Loop, b: rb.Loop) -> None:
    ra, rb_ = a.simulate(REF, 0.3), b.simulate(REF, 0.3)
    np.testing.assert_array_equal(ra.u, rb_.u)
    np.testing.assert_array_equal(ra.reset, rb_.reset)


@pytest.mark.parametrize(("body", "law"), [
    ('law = "band"\ndelta = 2e-5', rb.ResetBand(2e-5)),
    ('law = "hysteresis"\ndelta_on = 1e-5\ndelta_off = 4e-5', rb.HysteresisBand(1e-5, 4e-5)),
    ('law = "adaptive"\nkappa = 0.5\nwindow = 5e-3\ndelta_min = 2e-6', rb.AdaptiveBand(0.5, 5e-3, 2e-6)),
    ('law = "none"', rb.NoReset()),
    ("tau = 2e-3", rb.TimeRegularized(rb.ZeroCrossing(), 2e-3)),
    ('law = "band"\ndelta = 5e-6\nshaping = {num = [1e3], den = [1.0, 1e3]}',
     rb.Shaped(rb.ResetBand(5e-6), rb.tf([1e3], [1.0, 1e3]))),
    ("observer = {process_std = 1.0}\ntau = 1e-3",
     rb.TimeRegularized(rb.ObserverTrigger(rb.ZeroCrossing(), rb.kalman_observer(MASS.plant, MASS.fs, 1.0)), 1e-3)),
])
def test_reset_section_equals_the_law_built_in_python(tmp_path, body, law) -> None:
    cfg = load_text(tmp_path, toml(reset=body), "ok.toml")
    _same_run(cfg.loop, MASS.loop().with_(reset=law))


def test_without_reset_section_the_law_is_zero_crossing(tmp_path) -> None:
    cfg = load_text(tmp_path, toml(), "ok.toml")
    assert cfg.loop.reset == rb.Schedule([(0.0, rb.ZeroCrossing())])
    assert "reset" not in cfg.spec


@pytest.mark.parametrize(("body", "key"), [
    ('law = "bandd"', "law"),
    ('law = "band"', "delta"),
    ('law = "band"\ndelta = -1e-6', "delta"),
    ('law = "zero_crossing"\ndelta = 1e-6', "delta"),
    ('law = "hysteresis"\ndelta_on = 4e-5\ndelta_off = 1e-5', "delta_off"),
    ("tau = -1.0", "tau"),
    ("shaping = {num = [1.0], den = [1.0, -3.0]}", "filter"),
    ("observer = {process_std = 1.0}\nshaping = {num = [1.0], den = [1.0, 1.0]}", "observer"),
    ("observer = {std = 1.0}", "std"),
    ("speed = 3", "speed"),
])
def test_bad_reset_section_is_one_config_error_naming_the_key(tmp_path, body, key) -> None:
    with pytest.raises(ConfigError, match=key):
        load_text(tmp_path, toml(reset=body))


def test_tune_reports_the_configured_law(tmp_path, capsys) -> None:
    from resetband.cli import main

    path = tmp_path / "cfg.toml"
    path.write_text(toml(reset='law = "hysteresis"\ndelta_on = 1e-5\ndelta_off = 4e-5'))
    assert main(["tune", str(path), "--quick", "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "configured law (hysteresis delta_on=1e-05 delta_off=4e-05)" in out
