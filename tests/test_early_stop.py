"""Early stops of the searches (rb-core's early_stop): the runs against Loop.simulate's full trajectory evaluated
here, the reset allowance against a brute-force count, and ``tune_delta(early_stop=True)`` on the existing tuning
cases against the bands the full-window searches found (recorded in data/tune_delta_main.json)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import resetband as rb
from resetband import search
from resetband.search_setup import reset_allowance
from resetband.sweep_run import run_scenarios

RECORDED = json.loads((Path(__file__).parent / "data" / "tune_delta_main.json").read_text())
MASS = rb.examples.mass()
STAGE = rb.examples.stage(q=10e-9)
MASS_REF = rb.Sine(5e-3, 50.0)
STAGE_REF = rb.Sine(30e-6, 2 * np.pi * 7.9)


def _window(loop: rb.Loop, ref: rb.Sine, duration: float, start: float) -> tuple[Any, int]:
    sim = loop.simulate(ref, duration, record=True, window_start=start)
    return sim, loop._window_step(start, loop._steps(duration))


def test_a_reset_budget_stops_a_run_at_its_first_window_reset_beyond_it() -> None:
    loop = MASS.loop(reset=rb.ZeroCrossing())
    sim, k0 = _window(loop, MASS_REF, 2.0, 1.0)
    resets = np.flatnonzero(sim.reset[k0:]) + k0
    assert resets.size > 10
    specs = [(loop, MASS_REF, 2.0, 1.0)] * 4
    m = run_scenarios(specs, [None, (0, None), (4, None), (10**6, None)])
    assert math.isnan(m["stopped_after"][0])
    assert math.isnan(m["stopped_after"][3])
    for i, budget in ((1, 0), (2, 4)):
        end = int(resets[budget]) + 1
        assert m["stopped_after"][i] == end
        assert m["resets_window"][i] == budget + 1
        e = sim.e[k0:end]
        assert m["max_abs_e"][i] == np.max(np.abs(e))
        assert m["rms_e"][i] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12)
    # a budget the run stays within changes nothing
    for k in ("max_abs_e", "rms_e", "resets_window", "resets_total", "u_peak"):
        assert m[k][3] == m[k][0]


def test_a_steady_state_test_stops_where_the_window_peak_has_settled() -> None:
    loop = MASS.loop(reset=rb.ResetBand(30e-6))
    sim, k0 = _window(loop, MASS_REF, 3.0, 1.0)
    spp = loop.fs * 2 * math.pi / MASS_REF.omega  # 1256.6 samples per period
    m_periods, rtol = 4, 0.01
    m = run_scenarios([(loop, MASS_REF, 3.0, 1.0)], [(None, (spp, m_periods, rtol))])
    # the test written out on the full trajectory: after period b, the last m periods had equal resets and the
    # window's peak grew over them by at most rtol
    ends = [k0 + math.floor((b + 1) * spp) for b in range(int((sim.e.size - k0) / spp))]
    peaks = [np.max(np.abs(sim.e[k0:b])) for b in ends]
    counts = [int(np.count_nonzero(sim.reset[a:b])) for a, b in zip([k0, *ends[:-1]], ends, strict=True)]
    expected = next(
        ends[b]
        for b in range(m_periods, len(ends))
        if len(set(counts[b - m_periods + 1 : b + 1])) == 1 and peaks[b] <= (1 + rtol) * peaks[b - m_periods]
    )
    assert expected < sim.e.size
    assert m["stopped_after"][0] == expected
    assert m["max_abs_e"][0] == peaks[ends.index(expected)]


@pytest.mark.parametrize("budget", [0.0, 0.1, 0.3, 1.0, 5.0, 2.5])
@pytest.mark.parametrize("periods", [1.0, 3.0, 7.0, 10.0, 50.0, 100.0])
def test_reset_allowance_is_the_most_resets_the_pass_test_accepts(budget: float, periods: float) -> None:
    n = reset_allowance(budget, periods)
    accepted = [k for k in range(0, 1000) if k / periods <= budget]
    assert n == max(accepted)


CASES = {
    "stage_default": (STAGE.loop(), STAGE_REF, {}),
    "mass_default": (MASS.loop(), MASS_REF, {}),
    "mass_noise_seeds": (MASS.loop(noise_std=1e-6), MASS_REF, {"seeds": (0, 1), "starts": ("after_linear",),
                                                                "periods": 10}),
    "stage_budget_5": (STAGE.loop(), STAGE_REF, {"starts": ("cold",), "resets_per_period": 5}),
    "mass_double_sine": (MASS.loop(), rb.MultiSine([rb.Sine(5e-3, 2 * np.pi * 5), rb.Sine(5e-3 / 3, 2 * np.pi * 25)]),
                         {"periods": 20}),
}  # fmt: skip


@pytest.mark.parametrize("name", list(CASES))
def test_an_early_stopping_search_finds_the_full_searchs_band_within_its_bracket(name: str) -> None:
    loop, ref, kwargs = CASES[name]
    got = search.tune_delta(loop, ref, early_stop=True, **kwargs)
    want = RECORDED[name]
    assert got.early_stop
    assert "stopped early" in str(got)
    assert got.verified == want["verified"]
    rtol = want["rtol"]
    for s, t in want["delta_by_start"].items():
        d, r = (np.array(x) for x in want["trials"][s])
        failing = d[(d < t) & ~(r <= want["resets_per_period"])]
        lo = failing.max() if failing.size else 0.0
        # the full search's bracket (its largest failing band below the threshold, the threshold], widened by
        # the search's resolution
        assert lo * (1 - rtol) <= got.delta_by_start[s] <= t * (1 + rtol), (s, got.delta_by_start[s], lo, t)
    assert got.delta == pytest.approx(want["delta"], rel=2 * rtol)


def test_early_stop_must_be_a_flag() -> None:
    with pytest.raises(rb.InvalidParameterError, match="early_stop"):
        search.tune_delta(MASS.loop(), MASS_REF, early_stop="yes")  # type: ignore[arg-type]



def test_a_config_passes_its_early_stop_to_tune_delta(monkeypatch: pytest.MonkeyPatch) -> None:
    from resetband.config import ConfigError, load_config, parse_config

    cfg = load_config(Path(__file__).parents[1] / "examples" / "mass.toml")
    assert cfg.early_stop is False
    spec = cfg.to_dict()
    spec["tuning"]["early_stop"] = True
    fast = parse_config(spec, ".")
    assert fast.early_stop is True
    assert parse_config(fast.to_dict(), ".").early_stop is True
    seen: dict[str, Any] = {}
    monkeypatch.setattr(search, "tune_delta", lambda loop, ref, **kw: seen.update(kw))
    fast.tune()
    assert seen["early_stop"] is True
    spec["tuning"]["early_stop"] = "yes"
    with pytest.raises(ConfigError, match="early_stop"):
        parse_config(spec, ".")


def test_tune_laws_band_family_with_early_stop_is_tune_delta_with_early_stop() -> None:
    a = search.tune_delta(MASS.loop(), MASS_REF, starts=("cold",), periods=20, early_stop=True)
    b = rb.tune_law(MASS.loop(), MASS_REF, "band", objective="no_resets", starts=("cold",), periods=20,
                    early_stop=True)  # fmt: skip
    assert b.value == a.delta
    assert a.early_stop
    assert b.early_stop
    assert "stopped early" in str(b)
    assert not rb.tune_law(MASS.loop(), MASS_REF, "band", starts=("cold",), periods=20).early_stop
    np.testing.assert_array_equal(b.trials["cold"][1], a.trials["cold"][1])
