"""Sweeps at scale build the same scenarios as before, only faster: the column-by-column list path against the
scenario-by-scenario one, the vectorised grid axes against one law object per value (never timed here; see
benches/bench_sweep_overhead.py)."""

from __future__ import annotations

import numpy as np
import pytest

import resetband as rb
from resetband.scenario_index import distinct, first_appearance
from resetband.sweep import _band_wires, _scenario_plan, sweep, sweep_scenarios
from resetband.sweep_list import columnar_plan

MASS = rb.examples.mass()
LOOP = MASS.loop()


def _slow(scenarios: list[dict], **kwargs) -> rb.SweepResult:  # type: ignore[no-untyped-def, type-arg]
    """The same sweep forced through the scenario-by-scenario path (mappings that are not plain dicts)."""

    class Scenario(dict):  # type: ignore[type-arg]
        pass

    return sweep_scenarios(LOOP, [Scenario(sc) for sc in scenarios], progress=False, **kwargs)


def _same(a: rb.SweepResult, b: rb.SweepResult) -> None:
    assert a.dims == b.dims
    for k in a.data:
        np.testing.assert_array_equal(a.data[k], b.data[k], err_msg=k)
    assert sorted(a.coords) == sorted(b.coords)
    for k in a.coords:
        if a.coords[k].dtype == object:
            assert list(a.coords[k]) == list(b.coords[k])
        else:
            np.testing.assert_array_equal(a.coords[k], b.coords[k], err_msg=k)


def test_columns_and_scenario_by_scenario_give_bit_identical_results(rng: np.random.Generator) -> None:
    band = rb.ResetBand(3e-6)
    scenarios = []
    for i in range(60):
        sc: dict[str, object] = {"omega": float(rng.choice([30.0, 50.0, 80])), "amplitude": 5e-3}
        if i % 3:
            sc["delta"] = float(rng.choice([0.0, 1e-6, 2e-5]))
        if i % 4 == 1:
            sc["q"] = None if i % 8 == 1 else 5e-3 / 2**10
        if i % 5 == 2:
            sc["noise_std"] = 1e-7
            sc["seed"] = int(i)
        if i % 7 == 3:
            sc["duration"], sc["periods"] = 0.3, 3
        if i % 11 == 4:
            sc["settle"] = 0.1
        scenarios.append(sc)
    fast = sweep_scenarios(LOOP, scenarios, progress=False, duration=0.25)
    assert columnar_plan(LOOP, scenarios, dict.fromkeys(k for sc in scenarios for k in sc), (2, None, 0.25))
    _same(fast, _slow(scenarios, duration=0.25))
    laws = [{"omega": 50.0, "amplitude": 5e-3, "reset": law} for law in (band, rb.ZeroCrossing(), band, None)]
    _same(sweep_scenarios(LOOP, laws, progress=False, duration=0.2), _slow(laws, duration=0.2))


def _mixed(rng: np.random.Generator, n: int) -> list[dict[str, object]]:
    """Scenarios mixing ints and floats (and numpy scalars), -0.0 and 0.0, None and absent keys (None is the
    call's value, in the window's keys too), repeats."""
    pick = {
        "omega": [50, 50.0, np.int64(50), 80.0, np.float32(30.0)],
        "amplitude": [5e-3, np.float64(5e-3), 4e-3],
        "delta": [-0.0, 0.0, 0, None, 1e-6, np.float32(2e-6), 3e-6],
        "q": [None, 5e-3 / 2**10, 5e-3 / 2**8, np.float32(5e-3 / 2**9)],
        "noise_std": [0, 0.0, 1e-7, None, np.float64(2e-7)],
        "seed": [3, np.int64(3), None, np.uint64(7), 2**40],
        "periods": [3, 3.0, 2.5, None],
        "settle": [0, 0.0, -0.0, 0.1, None],
        "duration": [0.25, 0.3, None],
    }
    scenarios = []
    for _ in range(n):
        sc = {"omega": pick["omega"][rng.integers(5)], "amplitude": pick["amplitude"][rng.integers(3)]}
        for k in ("delta", "q", "noise_std", "seed", "periods", "settle", "duration"):
            if rng.random() < 0.7:  # else absent
                sc[k] = pick[k][rng.integers(len(pick[k]))]
        scenarios.append(sc)
    return scenarios


def test_columns_build_the_plan_of_scenario_by_scenario_on_mixed_inputs(rng: np.random.Generator) -> None:
    distinct = [{"omega": 50.0, "amplitude": 5e-3, "delta": 1e-7 * i, "seed": i} for i in range(30)]
    for scenarios in [distinct, *(_mixed(rng, 5 + 40 * trial) for trial in range(4))]:
        keys = dict.fromkeys(k for sc in scenarios for k in sc)
        fast = columnar_plan(LOOP, scenarios, keys, (2, None, 0.2))
        assert fast is not None
        plan, arrays = fast
        slow_plan, slow, slow_keys = _scenario_plan(LOOP, scenarios, None, 2, None, 0.2)
        assert keys == slow_keys
        assert plan.scenarios == slow_plan.scenarios
        np.testing.assert_equal(plan.signals, slow_plan.signals)
        for k in ("n_steps", "amp", "window_periods", "group", "structure", "bands"):
            np.testing.assert_array_equal(arrays[k], slow[k], err_msg=k)
        for k in ("q", "noise_std", "seed"):
            np.testing.assert_array_equal(arrays["effective"][k], slow["effective"][k], err_msg=k)
            assert arrays["effective"][k].dtype == slow["effective"][k].dtype
        a, b = sweep_scenarios(LOOP, scenarios, duration=0.2, progress=False), _slow(scenarios, duration=0.2)
        _same(a, b)
        assert list(a.coords) == list(b.coords)
        timing = ("build_time", "elapsed", "core_time")
        assert {k: v for k, v in a.attrs.items() if k not in timing} == {
            k: v for k, v in b.attrs.items() if k not in timing
        }


def test_an_explicit_none_in_a_window_key_is_the_calls_value_on_both_paths() -> None:
    sine = {"omega": 50.0, "amplitude": 5e-3}
    given = [{**sine, "duration": None, "periods": None, "settle": None}]
    want = sweep_scenarios(LOOP, [sine], duration=0.2, periods=3, settle=0.05, progress=False)
    for got in (
        sweep_scenarios(LOOP, given, duration=0.2, periods=3, settle=0.05, progress=False),
        _slow(given, duration=0.2, periods=3, settle=0.05),
    ):
        for k in want.data:
            np.testing.assert_array_equal(got.data[k], want.data[k], err_msg=k)


@pytest.mark.parametrize(
    "odd",
    [
        {"omega": 50.0, "amplitude": 5e-3, "delta": np.longdouble(1e-6)},
        {"omega": 50.0, "amplitude": 5e-3, "periods": 2**53 + 1},
        {"omega": 50.0, "amplitude": 5e-3, "seed": 2**64 - 1, "noise_std": 1e-7},  # numpy makes [1, 2**64 - 1] floats
    ],
)
def test_values_not_exactly_float64_go_scenario_by_scenario(odd: dict[str, object]) -> None:
    scenarios = [{"omega": 50.0, "amplitude": 5e-3, "seed": 1}, odd]
    assert columnar_plan(LOOP, scenarios, dict.fromkeys(k for sc in scenarios for k in sc), (2, None, 0.2)) is None
    _same(sweep_scenarios(LOOP, scenarios, duration=0.2, progress=False), _slow(scenarios, duration=0.2))


def test_first_appearance_equals_a_dict_of_the_python_numbers(rng: np.random.Generator) -> None:
    pool = [0.0, -0.0, 1.0, 1, 2.5, None, 1e-6, -3]
    for _ in range(50):
        rows = [tuple(pool[i] for i in rng.integers(len(pool), size=3)) for _ in range(rng.integers(1, 30))]
        first: dict[tuple[object, ...], int] = {}
        expected = [first.setdefault(r, len(first)) for r in rows]
        columns = [np.array([np.nan if r[j] is None else r[j] for r in rows], dtype=np.float64) for j in range(3)]
        at, index = first_appearance(*columns)
        assert [rows[i] for i in at.tolist()] == list(first)
        assert index.tolist() == expected


@pytest.mark.parametrize(
    "bad",
    [
        {"omega": True, "amplitude": 5e-3},
        {"omega": "50", "amplitude": 5e-3},
        {"omega": 50.0, "amplitude": -1.0},
        {"omega": 50.0, "amplitude": 5e-3, "delta": -1e-6},
        {"omega": 50.0, "amplitude": 5e-3, "seed": -1},
        {"omega": 50.0, "amplitude": 5e-3, "seed": 2**64},
        {"omega": 50.0, "amplitude": 5e-3, "q": 0.0},
        {"omega": 50.0, "amplitude": 5e-3, "q": []},
        {"omega": 10**400, "amplitude": 5e-3},
        {"omega": 50.0, "amplitude": 5e-3, "q": 10**400},
        {"omega": 50.0, "amplitude": 5e-3, "delta": [1e-6]},
        {"omega": 50.0, "amplitude": 5e-3, "noise_std": float("nan")},
        {"omega": 50.0, "amplitude": 5e-3, "settle": -0.5},
        {"omega": 50.0, "amplitude": 5e-3, "periods": 0},
        {"omega": 50.0},
    ],
)
def test_a_bad_value_is_named_as_scenario_by_scenario(bad: dict[str, object]) -> None:
    scenarios = [{"omega": 50.0, "amplitude": 5e-3}] * 3 + [bad]
    with pytest.raises(rb.InvalidParameterError) as fast:
        sweep_scenarios(LOOP, scenarios, progress=False)
    with pytest.raises(rb.InvalidParameterError) as slow:
        _slow(scenarios)
    assert str(fast.value) == str(slow.value)


def test_band_wires_equal_one_reset_band_each() -> None:
    deltas = [0.0, 1e-6, 2, 3.5e-5]
    assert _band_wires(LOOP, deltas) == [rb.Schedule([(0.0, rb.ResetBand(d))]).wire(LOOP) for d in deltas]
    with pytest.raises(rb.InvalidParameterError, match="delta"):
        _band_wires(LOOP, [1e-6, -1e-6])


def test_distinct_keeps_first_appearance_order_and_maps_every_value() -> None:
    values = [3.0, 1.0, 3.0, 2.0, 1.0, 0.0, -0.0]
    found, index = distinct(values, np.array(values))
    assert found == [3.0, 1.0, 2.0, 0.0]
    assert index.tolist() == [0, 1, 0, 2, 1, 3, 3]
    a, b = rb.ZeroCrossing(), rb.ZeroCrossing()
    found, index = distinct([a, b, a], np.array([a, b, a], dtype=object))
    assert found[0] is a
    assert found[1] is b
    assert index.tolist() == [0, 1, 0]


def test_a_grid_with_repeated_and_vectorised_axes_equals_its_scenario_list() -> None:
    deltas = np.array([2e-5, 0.0, 2e-5, 1e-6])
    seeds = np.arange(3)
    grid = sweep(LOOP.with_(noise_std=1e-7), omega=[50.0, 80.0], amplitude=5e-3, delta=deltas, seed=seeds,
                 duration=0.2, progress=False)  # fmt: skip
    listed = sweep_scenarios(LOOP.with_(noise_std=1e-7), [{"omega": w, "amplitude": 5e-3, "delta": float(d),
                             "seed": int(s)} for w in (50.0, 80.0) for d in deltas for s in seeds],
                             duration=0.2, progress=False)  # fmt: skip
    for k in ("s", "resets_window", "diverged_at"):
        np.testing.assert_array_equal(grid.data[k].reshape(-1), listed.data[k])
