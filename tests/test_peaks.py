"""resetband._peaks.find_peaks against scipy.signal.find_peaks(y, prominence=p): the same peak indices and the same
prominences, bit for bit, on random curves with plateaus, noise, random walks and -inf samples, and on the
log-magnitudes of the example FRFs (the data find_resonances and physical_order read)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.signal

import resetband as rb
from resetband._peaks import find_peaks

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _same(y: np.ndarray, prominence: float) -> None:
    ours, prominences = find_peaks(y, prominence)
    theirs, props = scipy.signal.find_peaks(y, prominence=prominence)
    assert np.array_equal(ours, theirs)
    assert np.array_equal(prominences, props["prominences"])


@pytest.mark.parametrize("kind", ["plateaus", "noise", "walk", "minus infinity"])
def test_random_curves_give_scipys_peaks_and_prominences(kind: str) -> None:
    rng = np.random.default_rng(["plateaus", "noise", "walk", "minus infinity"].index(kind))
    for _ in range(300):
        n = int(rng.integers(1, 300))
        if kind == "plateaus":
            y = rng.integers(0, 4, n).astype(float)
        elif kind == "noise":
            y = rng.standard_normal(n)
        elif kind == "walk":
            y = np.round(np.cumsum(rng.standard_normal(n)), 1)
        else:
            y = rng.standard_normal(n)
            y[rng.random(n) < 0.05] = -np.inf
        _same(y, float(rng.choice([0.0, 0.1, 0.5, 1.0, 3.0])))


@pytest.mark.parametrize("name", ["flexible_frf.csv", "stage_frf.csv"])
def test_measured_curves_give_scipys_peaks(name: str) -> None:
    data = rb.FrequencyResponse.from_csv(EXAMPLES / name)
    y = np.log(np.abs(data.response))
    for prominence in (0.0, 0.05, 0.35, 1.0):
        _same(y, prominence)


def test_edges_and_short_curves() -> None:
    for y in ([], [1.0], [1.0, 2.0], [0.0, 1.0, 0.0], [1.0, 1.0, 1.0], [0.0, 2.0, 2.0], [2.0, 2.0, 0.0],
              [0.0, 1.0, 1.0, 1.0, 1.0, 0.0]):  # fmt: skip
        _same(np.array(y, dtype=float), 0.0)
