"""The loop margins are computed once per distinct loop, keyed on the values of the plant and the controller
(equal models built separately share one computation), and every caller gets a result of its own; the
eigendecomposition behind the describing function once per distinct controller; a model's response on a long
frequency grid once per distinct model and grid."""

from __future__ import annotations

import importlib
from unittest import mock

import numpy as np
import pytest

import resetband as rb

MASS = rb.examples.mass()
margins_module = importlib.import_module("resetband.margins")


def _copy(system: rb.ResetSystem) -> rb.ResetSystem:
    return rb.ResetSystem(system.A.copy(), system.B.copy(), system.C.copy(), system.D, system.A_rho.copy())


def _fresh(plant, controller, method):  # type: ignore[no-untyped-def]
    """The margins computed now, whatever was computed before."""
    return margins_module._margins(rb.plant.as_plant(plant), controller, method, None, None, None, 0)


@pytest.fixture
def computed():  # type: ignore[no-untyped-def]
    margins_module._MEMO._items.clear()
    with mock.patch.object(margins_module, "_margins", wraps=margins_module._margins) as spy:
        yield spy


def test_equal_loops_built_separately_share_one_computation(computed) -> None:  # type: ignore[no-untyped-def]
    twin_plant = rb.ss(MASS.plant.A.copy(), MASS.plant.B.copy(), MASS.plant.C.copy(), MASS.plant.D)
    first = rb.margins(MASS.plant, MASS.controller, "df")
    again = rb.margins(twin_plant, _copy(MASS.controller), "df")
    assert computed.call_count == 1
    assert again.plant is twin_plant  # the caller's own plant, not the first caller's
    expected = _fresh(MASS.plant, MASS.controller, "df")
    for m in (first, again):
        for name in ("crossovers", "phase_margins", "phase_crossovers", "gain_margins"):
            np.testing.assert_array_equal(getattr(m, name), getattr(expected, name))
        assert m.peak_sensitivity == expected.peak_sensitivity
        assert m.verdict == expected.verdict


def test_each_method_band_and_controller_is_a_computation_of_its_own(computed) -> None:  # type: ignore[no-untyped-def]
    c = MASS.controller
    detuned = rb.ResetSystem(c.A, c.B, 1.1 * c.C, c.D, c.A_rho)
    results = [
        rb.margins(MASS.plant, c, "df"),
        rb.margins(MASS.plant, c, "bls"),
        rb.margins(MASS.plant, c, "df", delta=1e-6, amplitude=5e-6),
        rb.margins(MASS.plant, detuned, "df"),
        rb.margins(MASS.plant, c, "df", omega_range=(10.0, 1e4)),
    ]
    assert computed.call_count == len(results)
    assert results[3].crossover > results[0].crossover  # more gain: a higher crossover
    assert results[3].crossover == _fresh(MASS.plant, detuned, "df").crossover


def test_a_caller_changing_its_result_does_not_change_the_next_callers(computed) -> None:  # type: ignore[no-untyped-def]
    first = rb.margins(MASS.plant, MASS.controller, "bls")
    wc = float(first.crossovers[0])
    first.crossovers[:] = 0.0
    first.stability.poles[:] = 0.0
    again = rb.margins(MASS.plant, MASS.controller, "bls")
    assert computed.call_count == 1
    assert again.crossovers[0] == wc
    np.testing.assert_array_equal(again.stability.poles, _fresh(MASS.plant, MASS.controller, "bls").stability.poles)


def test_measured_data_is_keyed_on_its_values(computed) -> None:  # type: ignore[no-untyped-def]
    w = np.geomspace(10.0, 1e4, 300)
    data = rb.frd(w, MASS.plant.frequency_response(w))
    same = rb.frd(w.copy(), MASS.plant.frequency_response(w))
    other = rb.frd(w, 1.2 * MASS.plant.frequency_response(w))
    a, b, c = (rb.margins(d, MASS.controller, "bls") for d in (data, same, other))
    assert computed.call_count == 2
    assert a.crossover == b.crossover
    assert c.crossover > a.crossover


def test_a_failure_is_raised_again_not_remembered(computed) -> None:  # type: ignore[no-untyped-def]
    for _ in range(2):
        with pytest.raises(rb.InvalidParameterError, match="method"):
            rb.margins(MASS.plant, MASS.controller, "nyquist")  # type: ignore[arg-type]
    assert computed.call_count == 2


def test_the_describing_functions_decomposition_is_computed_once_per_controller() -> None:
    """A margin search evaluates the SIDF at one frequency at a time: the eigendecomposition of the controller's
    ``A`` (:func:`resetband.describing._eigen`) once per distinct ``A``, and the values the same bits as computed
    afresh at each frequency."""
    describing = importlib.import_module("resetband.describing")
    describing._EIGEN._items.clear()
    margins_module._MEMO._items.clear()
    w = np.geomspace(10.0, 1e4, 7)
    with mock.patch.object(describing, "_eigen", wraps=describing._eigen) as spy:
        rb.margins(MASS.plant, MASS.controller, "df")
        one_by_one = np.array([rb.sidf(_copy(MASS.controller), [x])[0] for x in w])
    assert spy.call_count == 1
    fresh = []
    for x in w:
        describing._EIGEN._items.clear()
        fresh.append(rb.sidf(MASS.controller, [x])[0])
    assert np.array_equal(one_by_one, np.array(fresh))
    describing._EIGEN._items.clear()
    assert np.array_equal(rb.sidf(MASS.controller, w), rb.sidf(_copy(MASS.controller), w))


def test_a_long_grids_response_is_computed_once_per_model_and_grid() -> None:
    """``C (j w I - A)^-1 B + D`` on a grid of a sampled disturbance's length: once per distinct model and grid
    (equal models built separately share it), the values those of the closed form of ``1 / (m s^2 + c s + k)``, and
    a caller changing its array changes no other caller's; a short grid, and one too long to keep, is computed each
    time."""
    systems = importlib.import_module("resetband.systems")
    systems._RESPONSES._items.clear()
    m, c, k = 2.0, 3.0, 50.0
    plant = rb.tf([1.0], [m, c, k])
    twin = rb.tf([1.0], [m, c, k])
    w = np.linspace(0.1, 1e3, systems._MEMO_POINTS)
    computed = systems.StateSpace._response
    calls = []

    def counted(self, grid):  # type: ignore[no-untyped-def]
        calls.append(grid.size)
        return computed(self, grid)

    with mock.patch.object(systems.StateSpace, "_response", counted):
        first = plant.frequency_response(w)
        first[:] = 0.0
        again = twin.frequency_response(w.reshape(64, -1))
        assert len(calls) == 1
        np.testing.assert_allclose(again.reshape(-1), 1.0 / (k - m * w**2 + 1j * c * w), rtol=1e-12)
        assert np.array_equal(plant.frequency_response(w.copy()), again.reshape(-1))
        assert len(calls) == 1
        plant.frequency_response(w * (1.0 + 1e-15))
        assert len(calls) == 2
        short = w[: systems._MEMO_POINTS - 1]
        plant.frequency_response(short)
        plant.frequency_response(short)
        long = np.linspace(0.1, 1e3, systems._MEMO_MAX_POINTS + 1)
        plant.frequency_response(long)
        plant.frequency_response(long)
        assert calls == [w.size, w.size, short.size, short.size, long.size, long.size]
