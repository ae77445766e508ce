"""Monte Carlo results people can read: SweepResult.reduce against separate sweeps and numpy, NaN for diverged
runs, and seeds drawn as a band around their median with a legend below 12 entries."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

import resetband as rb
from resetband.errors import InvalidParameterError
from resetband.sweep import SweepResult, sweep

MASS = rb.examples.mass()
A = 5e-3
NOISY = MASS.loop(noise_std=2e-6)


pytestmark = pytest.mark.usefixtures("close_figures")


@pytest.fixture(scope="module")
def seeds_sweep() -> SweepResult:
    return sweep(NOISY, omega=[30.0, 60.0], amplitude=A, delta=[0.0, 2e-5, 4e-5], seed=range(5), duration=0.4)


@pytest.mark.parametrize("how", ["max", "mean", "min"])
def test_reduce_over_seeds_is_the_reduction_of_one_sweep_per_seed(seeds_sweep: SweepResult, how: str) -> None:
    per_seed = np.stack(
        [
            sweep(NOISY, omega=[30.0, 60.0], amplitude=A, delta=[0.0, 2e-5, 4e-5], seed=s, duration=0.4)["s"]
            for s in range(5)
        ]
    )
    red = seeds_sweep.reduce("seed", how)
    assert red.dims == ("omega", "delta")
    np.testing.assert_array_equal(red["s"], {"max": np.max, "mean": np.mean, "min": np.min}[how](per_seed, axis=0))
    assert "seed" not in red.coords
    np.testing.assert_array_equal(red.coords["delta"], [0.0, 2e-5, 4e-5])
    assert red.attrs["reduced"] == [("seed", how)]


def test_a_quantile_is_numpys_over_the_dimension(seeds_sweep: SweepResult) -> None:
    red = seeds_sweep.reduce("seed", 0.95)
    np.testing.assert_allclose(red["rms"], np.quantile(seeds_sweep["rms"], 0.95, axis=2), rtol=0, atol=0)
    np.testing.assert_allclose(red["resets_per_period"], np.quantile(seeds_sweep["resets_per_period"], 0.95, axis=2))
    assert red["resets_total"].dtype.kind == "f"
    assert seeds_sweep.reduce("seed", "max")["resets_total"].dtype.kind == "i"
    twice = seeds_sweep.reduce("seed", "max").reduce("delta", "min")
    assert twice.dims == ("omega",)
    np.testing.assert_array_equal(twice["s"], np.min(np.max(seeds_sweep["s"], axis=2), axis=1))


def test_a_diverged_run_makes_its_reduction_nan_and_diverged() -> None:
    negative = rb.cglp_pid(K=-6e5, wi=94.0, wd=530.0, wt=1680.0, wra=160.0, wr=172.0, wf=9420.0, gamma=0.5)
    with pytest.warns(rb.DivergenceWarning):
        res = sweep(MASS.loop(), omega=[30.0, 60.0], amplitude=A, controller=[MASS.controller, negative], duration=0.5)
    red = res.reduce("controller", "max")
    assert np.isnan(red["s"]).all()
    assert red["diverged"].all()
    np.testing.assert_array_equal(red["diverged_at"], res["diverged_at"][:, 1])
    ok = res.isel(controller=[0]).reduce("controller", "max")
    assert not ok["diverged"].any()
    assert np.isnan(ok["diverged_at"]).all()
    assert np.isfinite(ok["s"]).all()


def test_reducing_a_list_of_scenarios_leaves_one_number_per_field() -> None:
    res = sweep(MASS.loop(), scenarios=[{"omega": 30.0, "amplitude": A}, {"omega": 60.0, "amplitude": A}],
                duration=0.4)  # fmt: skip
    red = res.reduce("scenario", "max")
    assert red.dims == ()
    assert red["s"] == pytest.approx(np.max(res["s"]))
    assert "omega" not in red.coords


def test_bad_reductions_name_the_parameter(seeds_sweep: SweepResult) -> None:
    with pytest.raises(InvalidParameterError, match="dim"):
        seeds_sweep.reduce("q", "max")
    with pytest.raises(InvalidParameterError, match="how"):
        seeds_sweep.reduce("seed", "median")
    with pytest.raises(InvalidParameterError, match="how"):
        seeds_sweep.reduce("seed", 1.5)
    with pytest.raises(InvalidParameterError, match="seeds"):
        seeds_sweep.plot(seeds=(0.9, 0.1))


def test_plot_draws_seeds_as_a_band_around_their_median(seeds_sweep: SweepResult) -> None:
    cp = seeds_sweep.plot()
    assert set(cp.lines) == {"delta=0", "delta=2e-05", "delta=4e-05"}
    line, band = cp.lines["delta=2e-05"][:2]
    s = seeds_sweep["s"][:, 1, :]
    np.testing.assert_allclose(line.get_ydata(), 20 * np.log10(np.median(s, axis=1)))
    vertices = band.get_paths()[0].vertices[:, 1]
    np.testing.assert_allclose(np.min(vertices), 20 * np.log10(np.min(s)), rtol=1e-12)
    np.testing.assert_allclose(np.max(vertices), 20 * np.log10(np.max(s)), rtol=1e-12)
    inner = seeds_sweep.plot(seeds=(0.25, 0.75)).lines["delta=2e-05"][1].get_paths()[0].vertices[:, 1]
    np.testing.assert_allclose(np.max(inner), 20 * np.log10(np.max(np.quantile(s, 0.75, axis=1))), rtol=1e-12)


def test_20_deltas_by_20_seeds_give_a_legend_below_12_entries() -> None:
    res = sweep(NOISY, omega=[30.0, 60.0], amplitude=A, delta=np.linspace(0.0, 4e-5, 20), seed=range(20),
                duration=0.2, settle=0.1)  # fmt: skip
    cp = res.plot()
    assert len(cp.lines) == 20  # one median curve per delta, not 400
    legend = cp.axes[0].get_legend()
    assert len(legend.get_texts()) < 12
    assert legend.get_texts()[-1].get_text() == "(20 curves, 10 labelled)"
    colors = {tuple(cp.lines[k][0].get_color()) for k in cp.lines}
    assert len(colors) == 20  # a colour map distinguishes them
