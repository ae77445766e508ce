"""Shared fixtures and strategies. Tests import the *installed* resetband, never python/ in the source tree."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")


#: Packages resetband can use but does not depend on: the base install has none of them.
OPTIONAL_PACKAGES = ("pandas", "xarray", "control", "distributed")


@pytest.fixture
def base_install(monkeypatch) -> None:
    """Imports of the optional packages fail as in the base install (``pip install resetband``, no extras)."""
    import sys

    for name in OPTIONAL_PACKAGES:
        monkeypatch.setitem(sys.modules, name, None)


@pytest.fixture
def close_figures():
    """Closes every pyplot figure the test opened."""
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
