"""The simulation searches over a plant set: plants are a variant like seeds and phases, so the band found over a
set is the worst member's: it equals the largest of the per-plant searches and is reset-free on every member."""

from __future__ import annotations

import numpy as np

import resetband as rb
from resetband import search

MASS = rb.examples.mass()
REF = rb.Sine(5e-3, 50.0)
SET = rb.PlantSet({"light": rb.tf([1.0], [0.8, 0.0, 0.0]), "heavy": rb.tf([1.0], [1.25, 0.0, 0.0])})
KW = {"starts": ("cold",), "periods": 5}


def test_tune_delta_over_a_set_is_the_largest_per_plant_band_and_holds_on_every_member() -> None:
    loops = MASS.loop().with_(plant=SET)
    res = search.tune_delta(loops, REF, **KW)
    single = [search.tune_delta(loops[lab], REF, **KW).delta for lab in SET.labels]
    assert res.delta == max(single)
    assert single[0] != single[1]
    check = loops.sweep(omega=REF.omega, amplitude=REF.amplitude, delta=res.delta, periods=10)
    assert check.dims == ("plant",)
    assert np.all(check["resets_per_period"] == 0)


def test_tune_law_accepts_a_set_and_its_choice_holds_on_every_member() -> None:
    loops = MASS.loop().with_(plant=SET)
    res = search.tune_law(loops, REF, "band", (5e-6, 60e-6), n_grid=5, **KW)
    assert isinstance(res.law, rb.ResetBand)
    check = loops.sweep(omega=REF.omega, amplitude=REF.amplitude, reset=res.law, periods=10)
    assert np.all(check["resets_per_period"] == 0)
