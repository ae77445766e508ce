"""compare_laws against single Loop.s_sigma runs of each law, the references against their own loops, the law
dimension's selection and table, the seed dimension, and bad input."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest

import resetband as rb

MASS = rb.examples.mass()
OMEGA = np.array([10.0, 50.0, 300.0, 1000.0])
LAWS = {
    "zero crossing": rb.ZeroCrossing(),
    "band": rb.ResetBand(21e-6),
    "tau": rb.TimeRegularized(rb.ZeroCrossing(), 5e-3),
    "hysteresis": rb.HysteresisBand(10e-6, 20e-6),
    "lowpass": rb.Shaped(rb.ZeroCrossing(), rb.tf([300.0], [1.0, 300.0])),
    "adaptive": rb.AdaptiveBand(1.0, 0.126, MASS.quantizer.q),
    "observer": rb.ObserverTrigger(rb.ZeroCrossing(), rb.kalman_observer(MASS.plant, MASS.fs, 1.0)),
}


@pytest.fixture(scope="module")
def comparison() -> rb.LawComparison:
    return rb.compare_laws(MASS.loop(), OMEGA, 5e-3, LAWS)


@pytest.mark.parametrize("label", list(LAWS))
def test_every_law_equals_its_own_s_sigma_run(comparison: rb.LawComparison, label: str) -> None:
    single = MASS.loop(reset=LAWS[label]).s_sigma(OMEGA, 5e-3)
    got = comparison.sel(law=label)
    np.testing.assert_array_equal(got.s, single.s)
    np.testing.assert_array_equal(got.s_q, single.s_q)
    np.testing.assert_array_equal(got.resets_per_period, single.resets_per_period)


def test_references_are_the_linear_loop_and_the_unquantized_zero_crossing_loop(comparison: rb.LawComparison) -> None:
    assert comparison.laws[:2] == ["linear", "ideal"]
    linear = MASS.loop(reset=rb.NoReset()).s_sigma(OMEGA, 5e-3)
    ideal = MASS.loop(quantized=False).s_sigma(OMEGA, 5e-3)
    np.testing.assert_array_equal(comparison.sel(law="linear").s, linear.s)
    np.testing.assert_array_equal(comparison.sel(law="ideal").s, ideal.s)
    assert np.all(comparison.sel(law="linear").resets_per_period == 0)
    excess = comparison.excess_db()
    np.testing.assert_allclose(excess[:, comparison.laws.index("ideal")], 0.0, atol=0)
    band = comparison.laws.index("band")
    np.testing.assert_allclose(excess[:, band], 20 * np.log10(comparison.sel(law="band").s / ideal.s), rtol=1e-12)


def test_the_result_is_a_labelled_sweep_with_a_law_dimension(comparison: rb.LawComparison) -> None:
    assert comparison.dims == ("omega", "law")
    assert comparison.s.shape == (OMEGA.size, len(LAWS) + 2)
    assert float(comparison.sel(law="band", omega=50.0).s) == pytest.approx(
        MASS.loop(reset=LAWS["band"]).s_sigma([50.0], 5e-3).s[0], rel=0
    )
    table = comparison.to_pandas()
    assert len(table) == comparison.size
    row = table[(table["law"] == "tau") & (table["omega"] == 50.0)]
    assert float(row["s"].iloc[0]) == float(comparison.sel(law="tau", omega=50.0).s)


def test_plot_has_an_s_sigma_and_a_resets_panel_with_dashed_references(comparison: rb.LawComparison) -> None:
    cp = comparison.plot()
    assert len(cp.axes) == 2
    assert cp.lines["linear"][0].get_linestyle() == "--"
    assert cp.lines["ideal"][0].get_linestyle() == "--"
    assert cp.lines["band"][0].get_linestyle() == "-"
    plt.close(cp.figure)


def test_seeds_add_a_dimension_and_each_seed_is_its_own_run() -> None:
    loop = MASS.loop(noise_std=1e-6)
    res = rb.compare_laws(loop, [50.0], 5e-3, {"band": rb.ResetBand(21e-6)}, seed=[0, 3])
    assert res.dims == ("omega", "law", "seed")
    for seed in (0, 3):
        single = loop.with_(seed=seed, reset=rb.ResetBand(21e-6)).s_sigma([50.0], 5e-3)
        assert float(res.sel(law="band", seed=seed).s[0]) == single.s[0]
    ideal = MASS.loop(quantized=False).s_sigma([50.0], 5e-3)
    assert float(res.sel(law="ideal", seed=3).s[0]) == ideal.s[0], "the ideal loop has no noise"
    plt.close(res.plot().figure)


def test_without_references_only_the_given_laws_are_run() -> None:
    res = rb.compare_laws(MASS.loop(), [50.0], 5e-3, {"zc": rb.ZeroCrossing()}, references=False)
    assert res.laws == ["zc"]
    with pytest.raises(rb.InvalidParameterError, match="invalid reference"):
        res.excess_db()


@pytest.mark.parametrize(
    ("omega", "amplitude", "laws", "name"),
    [
        ([50.0], 5e-3, {"linear": rb.ZeroCrossing()}, "laws"),
        ([50.0], 5e-3, {}, "laws"),
        ([50.0], 5e-3, [rb.ZeroCrossing()], "laws"),
        ([-1.0], 5e-3, {"zc": rb.ZeroCrossing()}, "omega"),
        ([50.0], 0.0, {"zc": rb.ZeroCrossing()}, "amplitude"),
        ([50.0], 5e-3, {"zc": 3.0}, "reset"),
    ],
)
def test_bad_input_names_the_parameter(omega: list[float], amplitude: float, laws: object, name: str) -> None:
    with pytest.raises(rb.InvalidParameterError, match=f"invalid {name}"):
        rb.compare_laws(MASS.loop(), omega, amplitude, laws)  # type: ignore[arg-type]
