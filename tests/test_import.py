"""``import resetband`` stays light: SciPy's submodules, matplotlib, cvxpy and the optional packages are imported
where they are used, not at import."""

from __future__ import annotations

import subprocess
import sys

import pytest

HEAVY = ("scipy.linalg", "scipy.optimize", "scipy.signal", "matplotlib", "cvxpy", "pandas", "xarray", "control")


def _modules_after(code: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", f"{code}\nimport sys\nprint(' '.join(sys.modules))"],
                         capture_output=True, text=True, check=True).stdout  # fmt: skip
    return set(out.split())


def test_import_resetband_loads_none_of_the_heavy_packages() -> None:
    loaded = _modules_after("import resetband")
    assert not loaded & set(HEAVY), f"import resetband loads {sorted(loaded & set(HEAVY))}"


@pytest.mark.parametrize(
    ("code", "module"),
    [
        ("import resetband as rb; rb.tf([1.0], [1.0, 1.0]).zeros()", "scipy.linalg"),
        ("import resetband as rb; ex = rb.examples.mass(); rb.crossover(ex.plant, ex.controller)", "scipy.optimize"),
    ],
)
def test_scipy_is_imported_at_first_use(code: str, module: str) -> None:
    assert module in _modules_after(code)
