"""The searches never choose a value whose runs diverge, and say which did (issue 28): the core's ``diverged_at``
is forced for chosen laws by wrapping the batched simulation, so the expectation does not depend on finding a
loop that happens to diverge."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import resetband as rb
from resetband import search_setup

MASS = rb.examples.mass()
REF = rb.Sine(5e-3, 50.0)
FAST: dict[str, Any] = {"starts": ("cold",), "periods": 5, "n_grid": 7}


def _band(law: Any) -> float:
    """The band of a loop's law (its last segment), NaN for other laws."""
    last = law.segments[-1][1] if hasattr(law, "segments") else law
    return float(last.delta) if isinstance(last, rb.ResetBand) else math.nan


def _diverging_below(limit: float, monkeypatch: pytest.MonkeyPatch) -> list[float]:
    """Makes every run of a band below ``limit`` (m) diverge at t = 0.1 s; returns the bands so marked."""
    real, marked = search_setup.run_scenarios, []

    def run(specs: list[Any], early: Any = None) -> dict[str, np.ndarray]:
        m = {k: v.copy() for k, v in real(specs, early).items()}
        for i, (lp, *_rest) in enumerate(specs):
            d = _band(lp.reset)
            if d < limit:
                marked.append(d)
                m["diverged_at"][i] = 0.1
        return m

    monkeypatch.setattr(search_setup, "run_scenarios", run)
    return marked


def test_tune_delta_never_recommends_a_diverging_band_and_lists_them(monkeypatch: pytest.MonkeyPatch) -> None:
    plain = rb.tune_delta(MASS.loop(), REF, **FAST)
    limit = 1.5 * plain.delta  # bands that passed before now diverge
    marked = _diverging_below(limit, monkeypatch)
    with pytest.warns(rb.DivergenceWarning, match=r"tune_delta: the runs of \d+ tested value\(s\) diverged"):
        res = rb.tune_delta(MASS.loop(), REF, **FAST)
    assert res.delta >= limit
    assert res.verified
    listed = res.diverged["cold"]
    assert listed.size > 0
    assert np.all(listed < limit)
    assert set(listed.tolist()) <= set(marked)
    assert res.delta not in listed
    d, rpp = res.trials["cold"]
    np.testing.assert_array_equal(d[np.isinf(rpp)], listed)


def test_tune_law_s_sigma_skips_diverging_values_and_chooses_none_if_all_diverge(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    kwargs = {**FAST, "objective": "s_sigma"}
    plain = rb.tune_law(MASS.loop(), REF, "band", (1e-6, 6e-5), **kwargs)
    limit = plain.value * 1.3  # the old optimum and its neighbours now diverge
    _diverging_below(limit, monkeypatch)
    with pytest.warns(rb.DivergenceWarning, match="tune_law"):
        res = rb.tune_law(MASS.loop(), REF, "band", (1e-6, 6e-5), **kwargs)
    assert res.value >= limit
    assert np.all(res.diverged["cold"] < limit)
    assert res.diverged["cold"].size > 0
    monkeypatch.undo()
    _diverging_below(math.inf, monkeypatch)  # every band diverges
    with pytest.warns(rb.DivergenceWarning), pytest.warns(rb.search.TuningWarning, match="every band candidate"):
        none = rb.tune_law(MASS.loop(), REF, "band", (1e-6, 6e-5), **kwargs)
    assert math.isnan(none.value)
    assert none.law is None
    assert not none.verified


def test_a_search_without_divergence_lists_nothing() -> None:
    res = rb.tune_delta(MASS.loop(), REF, **FAST)
    assert all(v.size == 0 for v in res.diverged.values())


def test_a_search_never_simulates_the_same_band_over_the_same_window_twice(monkeypatch: pytest.MonkeyPatch) -> None:
    real, seen = search_setup.run_scenarios, []

    def run(specs: list[Any], early: Any = None) -> dict[str, np.ndarray]:
        seen.extend((_band(lp.reset), duration) for lp, _ref, duration, _start in specs)
        return real(specs, early)

    monkeypatch.setattr(search_setup, "run_scenarios", run)
    res = rb.tune_delta(MASS.loop(), REF, **FAST, verify_periods=5)  # verification on the search's own window
    bands = [b for b, _ in seen if not math.isnan(b)]
    assert len(bands) == len(set(seen) - {(b, d) for b, d in seen if math.isnan(b)})
    assert res.verified  # the recorded runs of main give the same numbers: tests/test_tune_law.py
