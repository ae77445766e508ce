"""resetband's results go to python-control, xarray and pandas; without the optional package the error says how
to install it; every warning of resetband derives from ResetbandWarning."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import control as ct
import numpy as np
import pytest

import resetband as rb

PACKAGE = Path(rb.__file__).resolve().parent


def test_a_transfer_function_becomes_the_same_python_control_system() -> None:
    g = rb.tf([2.0, 3.0], [1.0, 0.5, 4.0]).to_control()
    assert isinstance(g, ct.StateSpace)
    for w in (0.1, 2.0, 30.0):
        s = 1j * w
        assert ct.evalfr(g, s) == pytest.approx((2 * s + 3) / (s**2 + 0.5 * s + 4), rel=1e-12)
    assert ct.tf(rb.tf([1.0], [1.0, 0.0, 0.0]).to_control()).den[0][0].tolist() == pytest.approx([1.0, 0.0, 0.0])


def test_a_reset_controller_becomes_its_base_linear_system() -> None:
    controller = rb.examples.mass().controller  # the full CgLp-PID, four states, one of them resetting
    c = controller.to_control()
    assert c.nstates == controller.order == 4
    w = np.array([5.0, 94.2, 942.0, 9420.0])
    assert np.allclose([ct.evalfr(c, 1j * x) for x in w], controller.base.frequency_response(w), rtol=1e-12)


def test_a_discrete_model_keeps_its_sample_period_and_equals_control_c2d() -> None:
    dt = 1e-3
    d = rb.tf([1.0], [1.0, 1.0]).zoh(dt).to_control()
    assert d.dt == dt
    reference = ct.c2d(ct.tf([1.0], [1.0, 1.0]), dt, "zoh")
    for w in (1.0, 100.0, 3000.0):
        z = np.exp(1j * w * dt)
        assert ct.evalfr(d, z) == pytest.approx(ct.evalfr(reference, z), rel=1e-10)
        assert ct.evalfr(d, z) == pytest.approx((1 - math.exp(-dt)) / (z - math.exp(-dt)), rel=1e-10)


def test_measured_data_becomes_frequency_response_data_at_the_measured_frequencies() -> None:
    omega = np.geomspace(1.0, 1e3, 25)
    g = 1.0 / (1j * omega) ** 2
    data = rb.FrequencyResponse(omega, g, name="mass")
    f = data.to_control()
    assert isinstance(f, ct.FrequencyResponseData)
    assert np.array_equal(f.omega, omega)
    assert np.allclose(f.eval(omega[3]), g[3], rtol=1e-12)


def test_a_fit_becomes_its_model() -> None:
    omega = np.geomspace(1.0, 1e3, 60)
    s = 1j * omega
    data = rb.FrequencyResponse(omega, 100.0 / (s**2 + 2 * 0.05 * 100 * s + 100.0**2))
    fitted = rb.fit(data, order=2)
    c = fitted.to_control()
    assert np.allclose([ct.evalfr(c, 1j * w) for w in omega], fitted.system.frequency_response(omega), rtol=1e-12)


def test_a_sweep_becomes_an_xarray_dataset_with_its_dims_and_coords() -> None:
    loop = rb.examples.mass().loop()
    res = rb.sweep(loop, omega=[20.0, 50.0], amplitude=5e-3, delta=[0.0, 10e-6, 21e-6], periods=1)
    ds = res.to_xarray()
    assert tuple(ds["s"].dims) == ("omega", "delta")
    assert ds["amplitude"].ndim == 0
    assert float(ds["amplitude"]) == 5e-3
    assert ds.attrs["fs"] == res.attrs["fs"]
    for name in res.data:
        assert np.array_equal(ds[name].values, res[name], equal_nan=True)
    assert float(ds["s_q"].sel(omega=50.0, delta=10e-6)) == float(res.sel(omega=50.0, delta=10e-6)["s_q"])


def test_a_list_of_scenarios_becomes_a_dataset_along_scenario() -> None:
    loop = rb.examples.mass().loop()
    res = rb.sweep_scenarios(
        loop, [{"omega": 20.0, "amplitude": 5e-3}, {"omega": 50.0, "amplitude": 5e-3, "delta": 2e-5}], periods=1
    )
    ds = res.to_xarray()
    assert tuple(ds["s"].dims) == ("scenario",)
    assert ds["omega"].values.tolist() == [20.0, 50.0]


@pytest.mark.parametrize(
    ("package", "convert"),
    [
        ("pandas", lambda: rb.sweep(rb.examples.mass().loop(), omega=50.0, amplitude=5e-3, periods=1).to_pandas()),
        ("xarray", lambda: rb.sweep(rb.examples.mass().loop(), omega=50.0, amplitude=5e-3, periods=1).to_xarray()),
        ("control", lambda: rb.tf([1.0], [1.0, 1.0]).to_control()),
        ("control", lambda: rb.FrequencyResponse([1.0, 2.0], [1.0, 0.5]).to_control()),
    ],
)
def test_without_the_optional_package_the_error_says_pip_install(base_install, package, convert) -> None:
    with pytest.raises(ImportError, match=rf"pip install {package}\b"):
        convert()


def _warning_classes() -> list[tuple[str, str]]:
    """(module, class) of every class in the package whose name ends in Warning, found in the sources."""
    found = []
    for path in sorted(PACKAGE.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and node.name.endswith("Warning"):
                found.append((path.stem, node.name))
    return found


def test_every_warning_class_derives_from_resetband_warning_and_is_public() -> None:
    import importlib

    classes = _warning_classes()
    assert len(classes) >= 8
    errors_page = (Path(__file__).resolve().parents[1] / "docs" / "api" / "errors.md").read_text()
    for module, name in classes:
        cls = getattr(importlib.import_module(f"resetband.{module}"), name)
        assert issubclass(cls, rb.ResetbandWarning), f"resetband.{module}.{name} is not a ResetbandWarning"
        assert issubclass(cls, UserWarning)
        assert name in rb.__all__, name
        assert f"::: resetband.{name}\n" in errors_page, f"{name} is not on docs/api/errors.md"


def test_one_filter_on_resetband_warning_catches_a_units_warning() -> None:
    loop = rb.examples.mass().loop().with_(quantizer=rb.Quantizer(1.0))  # q = 1 m against 1 mm: a unit slip
    with pytest.warns(rb.ResetbandWarning, match="quantizer step q") as caught:
        loop.simulate(rb.Sine(1e-3, 50.0), 0.01)
    assert all(issubclass(w.category, rb.UnitsWarning) for w in caught)
