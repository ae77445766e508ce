"""tune_law against independent values: tune_delta's outputs recorded on main before the search was generalized
(to 1e-12: see _same), the band family against tune_delta, the tau family against a brute-force grid of
Loop.simulate runs written out here, and the reciprocal search of a family whose resets fall as its parameter falls.

``python tests/test_tune_law.py --record`` rewrote ``data/tune_delta_main.json`` on main at ec4f03c (before
tune_delta became tune_law's band search); it must not be re-recorded on a branch that changes the search.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pytest

import resetband as rb
from resetband import search
from resetband.families import Family

DATA = Path(__file__).parent / "data" / "tune_delta_main.json"
MASS = rb.examples.mass()
STAGE = rb.examples.stage(q=10e-9)
STAGE_REF = rb.Sine(30e-6, 2 * np.pi * 7.9)
MASS_REF = rb.Sine(5e-3, 50.0)
Q_MASS = 5e-3 / 2**9
SINE_5HZ = 1e-3 * np.sin(2 * np.pi * 5.0 * np.arange(2000) / 10e3)
DOUBLE_SINE = rb.MultiSine([rb.Sine(5e-3, 2 * np.pi * 5), rb.Sine(5e-3 / 3, 2 * np.pi * 25)])


def tune_delta_cases() -> Iterator[tuple[str, Callable[[], search.TuneResult]]]:
    """The tune_delta calls of the existing tests (test_tuning, test_config), the double sine and phases."""
    yield "stage_default", lambda: search.tune_delta(STAGE.loop(), STAGE_REF)
    yield "mass_default", lambda: search.tune_delta(MASS.loop(), MASS_REF)
    yield (
        "mass_noise_seeds",
        lambda: search.tune_delta(
            MASS.loop(noise_std=1e-6), MASS_REF, seeds=(0, 1), starts=("after_linear",), periods=10
        ),
    )
    yield (
        "mass_floor_after_linear",
        lambda: search.tune_delta(
            MASS.with_quantizer(rb.Quantizer(Q_MASS, "floor")).loop(), MASS_REF, starts=("after_linear",), periods=20
        ),
    )
    yield "mass_after_linear", lambda: search.tune_delta(MASS.loop(), MASS_REF, starts=("after_linear",), periods=20)
    yield "stage_budget_5", lambda: search.tune_delta(STAGE.loop(), STAGE_REF, starts=("cold",), resets_per_period=5)
    yield "mass_double_sine", lambda: search.tune_delta(MASS.loop(), DOUBLE_SINE, periods=20)
    yield (
        "mass_sampled_phases",
        lambda: search.tune_delta(MASS.loop(), rb.Sine(5e-3, 50.0), phases=(0.0, 1.0), starts=("cold",), periods=10),
    )
    yield (
        "mass_sampled_reference",
        lambda: search.tune_delta(MASS.loop(), np.tile(SINE_5HZ, 51)[:100001], period=0.2, periods=5, starts=("cold",)),
    )


def dump(result: search.TuneResult) -> dict[str, Any]:
    """Every field of a TuneResult as JSON-ready values (the Lemma 2 rule by its delta), but ``early_stop``: the
    recordings predate it, and these searches ran without it (asserted)."""
    out: dict[str, Any] = {}
    assert result.early_stop is False
    for k, v in vars(result).items():
        if k == "early_stop":
            continue
        if k == "lemma2":
            v = {"delta": v.delta}
        elif k == "trials":
            v = {s: [a.tolist(), b.tolist()] for s, (a, b) in v.items()}
        elif k == "islands":
            v = {s: a.tolist() for s, a in v.items()}
        out[k] = v
    return out


def _text(value: Any) -> str:
    return json.dumps(value, sort_keys=True, allow_nan=True)


RECORDED = json.loads(DATA.read_text())


def _same(got: Any, recorded: Any, where: str = "") -> None:
    """``got`` equals ``recorded``: the same keys, lengths, integers, flags and strings; floats to 1e-12 relative.

    Floats are not compared bit for bit: the recording was made on a CPU with AVX-512, where numpy's vectorized
    transcendental functions (its SIMD dispatch) round differently in the last bit than on an AVX2-only CPU, and
    the Lemma 2 seed of every search (bands.delta_lemma2, numpy) differs there by ~2e-15 relative.
    """
    if isinstance(recorded, dict):
        assert isinstance(got, dict), where
        assert sorted(got) == sorted(recorded), where
        for k in recorded:
            _same(got[k], recorded[k], f"{where}.{k}")
    elif isinstance(recorded, list):
        assert isinstance(got, list), where
        assert len(got) == len(recorded), where
        for i, (a, b) in enumerate(zip(got, recorded, strict=True)):
            _same(a, b, f"{where}[{i}]")
    elif isinstance(recorded, float) and not isinstance(got, bool):
        assert isinstance(got, float | int), where
        assert got == recorded or (math.isnan(got) and math.isnan(recorded)) or math.isclose(
            got, recorded, rel_tol=1e-12, abs_tol=0.0
        ), f"{where}: {got!r} != {recorded!r}"
    else:
        assert type(got) is type(recorded), where
        assert got == recorded, f"{where}: {got!r} != {recorded!r}"


@pytest.mark.parametrize("name", [n for n, _ in tune_delta_cases()])
def test_tune_delta_gives_what_main_gave_before_it_became_tune_laws_band_search(name: str) -> None:
    run = dict(tune_delta_cases())[name]
    _same(json.loads(_text(dump(run()))), json.loads(_text(RECORDED[name])))


# --- the band family is tune_delta --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("loop", "reference", "kwargs"),
    [
        (MASS.loop(), MASS_REF, {}),
        (STAGE.loop(), STAGE_REF, {"starts": ("cold",), "resets_per_period": 5}),
        (MASS.loop(noise_std=1e-6), MASS_REF, {"seeds": (0, 1), "starts": ("after_linear",), "periods": 10}),
    ],
    ids=["mass", "stage_budget", "mass_noise"],
)
def test_band_family_with_no_resets_is_tune_delta(loop: rb.Loop, reference: rb.Sine, kwargs: dict[str, Any]) -> None:
    a = search.tune_delta(loop, reference, **kwargs)
    b = rb.tune_law(loop, reference, "band", objective="no_resets", **kwargs)
    assert b.value == a.delta
    assert b.value_by_start == a.delta_by_start
    assert b.verified == a.verified
    assert b.law == rb.ResetBand(a.delta)
    for s in a.starts:
        np.testing.assert_array_equal(b.trials[s][0], a.trials[s][0])
        np.testing.assert_array_equal(b.trials[s][1], a.trials[s][1])
        assert b.s_db[a.starts.index(s), 0] == pytest.approx(a.s_db[s], abs=1e-12)
    assert b.s_db_linear[0] == pytest.approx(a.s_db_linear, abs=1e-12)
    assert b.s_db_zero_crossing[0] == pytest.approx(a.s_db_zero_crossing, abs=1e-12)


def test_a_family_whose_resets_fall_with_its_parameter_is_searched_in_the_reciprocal() -> None:
    """The band written in ``p = 1 / delta`` (resets fall as p falls) gives tune_delta's band back."""
    kwargs: dict[str, Any] = {"starts": ("cold",), "periods": 10}
    a = search.tune_delta(MASS.loop(), MASS_REF, **kwargs)
    lo, hi = 0.5 * a.lemma2.delta, 2.5 * a.e_linear
    a = search.tune_delta(MASS.loop(), MASS_REF, bounds=(lo, hi), **kwargs)
    inverse = Family("inverse band", lambda p: rb.ResetBand(1 / p), "1/delta (1/m)", increasing=False)
    b = rb.tune_law(MASS.loop(), MASS_REF, inverse, (1 / hi, 1 / lo), objective="no_resets", **kwargs)
    assert 1 / b.value == pytest.approx(a.delta, rel=1e-9)
    assert b.verified
    p, rpp = b.trials["cold"]
    assert np.all(np.diff(p) > 0)
    assert np.all(rpp[p <= b.value] == 0), "every tested value at or below the tuned one is reset-free"


# --- the tau family against a brute-force grid --------------------------------------------------------------------
TAU_STARTS = ("cold", "after_linear")
TAU_PERIODS = 10


def brute_force_worst_s_sigma(tau: float, periods: float = TAU_PERIODS) -> float:
    """The worst S_sigma over the two starts of ``TimeRegularized(ZeroCrossing(), tau)`` at 50 rad/s, each start
    simulated on its own with the window written out from tune_delta's documented timing: settle = max(1 s, 20
    periods); cold: the law from t = 0, window [settle, settle + periods]; after_linear: NoReset until settle,
    then the law, window [2 settle, 2 settle + periods]."""
    period = 2 * math.pi / 50.0
    settle = max(1.0, 20 * period)
    law = rb.TimeRegularized(rb.ZeroCrossing(), tau)
    worst = 0.0
    for start in TAU_STARTS:
        if start == "cold":
            reset, w0 = law, settle
        else:
            reset, w0 = rb.Schedule([(0.0, rb.NoReset()), (settle, law)]), 2 * settle
        res = MASS.loop(reset=reset).simulate(MASS_REF, w0 + periods * period, record=False, window_start=w0)
        worst = max(worst, res.metrics["max_abs_e"] / 5e-3)
    return worst


@pytest.fixture(scope="module")
def tau_tune() -> search.TuneLawResult:
    return rb.tune_law(
        MASS.loop(), MASS_REF, "tau", (0.0, 0.12), starts=TAU_STARTS, periods=TAU_PERIODS, n_grid=7, n_refine=4
    )


def test_tau_family_figures_equal_brute_force_runs_and_the_value_is_their_minimum(
    tau_tune: search.TuneLawResult,
) -> None:
    taus = tau_tune.trials["cold"][0]
    assert taus.size > 7, "the grid was refined"
    worst_search = np.max([tau_tune.trials[s][1] for s in TAU_STARTS], axis=0)
    brute = np.array([brute_force_worst_s_sigma(float(t)) for t in taus])
    np.testing.assert_allclose(worst_search, 20 * np.log10(brute), atol=1e-9)
    near = np.flatnonzero(20 * np.log10(brute) <= 20 * np.log10(brute.min()) + search.NEAR_DB)
    spread = near[np.round(np.linspace(0, near.size - 1, min(3, near.size))).astype(int)]
    cands = np.unique(taus[np.concatenate([np.argsort(brute, kind="stable")[:3], spread])])
    verified = [brute_force_worst_s_sigma(float(t), 2 * TAU_PERIODS) for t in cands]
    assert tau_tune.value == cands[int(np.argmin(verified))], "the best candidate on the verification window"
    assert tau_tune.worst_db == pytest.approx(20 * np.log10(min(verified)), abs=1e-9)
    assert tau_tune.law == rb.TimeRegularized(rb.ZeroCrossing(), tau_tune.value)
    assert not tau_tune.at_bound


def test_tau_family_beats_every_value_of_a_brute_force_grid(tau_tune: search.TuneLawResult) -> None:
    grid = np.linspace(0.0, 0.12, 7)
    brute = np.array([brute_force_worst_s_sigma(float(t)) for t in grid])
    assert brute_force_worst_s_sigma(tau_tune.value) <= brute.min() * (1 + 1e-12)
    assert brute_force_worst_s_sigma(tau_tune.value) < brute_force_worst_s_sigma(0.0), "better than plain ZC"


def test_tune_law_result_reports_per_start_and_per_reference(tau_tune: search.TuneLawResult) -> None:
    assert tau_tune.s_db.shape == (2, 1)
    assert tau_tune.resets_per_period.shape == (2, 1)
    assert tau_tune.worst_db == pytest.approx(float(np.max(tau_tune.s_db)))
    assert set(tau_tune.value_by_start) == set(TAU_STARTS)
    assert "tau (s)" in str(tau_tune)
    plt.close(tau_tune.plot())


def test_several_references_are_met_by_one_value() -> None:
    refs = [rb.Sine(5e-3, 2 * np.pi * 6.4), MASS_REF]
    res = rb.tune_law(MASS.loop(), refs, "band", objective="no_resets", starts=("cold",), periods=10)
    each = [rb.tune_law(MASS.loop(), r, "band", objective="no_resets", starts=("cold",), periods=10) for r in refs]
    assert res.s_db.shape == (1, 2)
    assert res.value >= max(e.value for e in each) * (1 - 2 * 0.005)
    assert np.all(res.resets_per_period == 0)


def test_time_regularized_zero_crossing_cannot_be_reset_free_and_tune_law_says_so() -> None:
    kwargs: dict[str, Any] = {"objective": "no_resets", "starts": ("cold",), "periods": 5, "max_iter": 3, "n_grid": 5}
    with pytest.warns(search.TuningWarning, match="no verified tau law"):
        res = rb.tune_law(MASS.loop(), MASS_REF, "tau", **kwargs)
    assert math.isnan(res.value)
    assert res.law is None
    with pytest.raises(rb.InvalidParameterError, match=r"invalid bounds .* passed verification"):
        rb.tune_law(MASS.loop(), MASS_REF, "tau", (0.0, 0.01), **kwargs)


@pytest.mark.parametrize(
    ("args", "kwargs", "name"),
    [
        (("band",), {"objective": "fastest"}, "objective"),
        (("bandwidth",), {}, "family"),
        ((lambda p: rb.ResetBand(p),), {}, "bounds"),
        (("lowpass", (0.0, 100.0)), {}, "bounds"),
        (("tau", (0.02, 0.01)), {}, "bounds"),
        (("tau", (0.0, 1e3)), {}, "bounds"),
        (("band",), {"rtol": 0.9}, "rtol"),
        (("band",), {"n_verify": 0}, "n_verify"),
        (("band",), {"starts": ("warm",)}, "starts"),
        ((lambda p: 3.0, (0.0, 1.0)), {}, "family"),
    ],
)
def test_bad_tune_law_inputs_name_the_parameter(args: tuple[Any, ...], kwargs: dict[str, Any], name: str) -> None:
    with pytest.raises(rb.InvalidParameterError, match=f"invalid {name}"):
        rb.tune_law(MASS.loop(), MASS_REF, *args, periods=2, n_grid=3, **kwargs)


if __name__ == "__main__" and "--record" in sys.argv:
    DATA.write_text(json.dumps({name: dump(run()) for name, run in tune_delta_cases()}, indent=1, allow_nan=True))
