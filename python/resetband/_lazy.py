"""SciPy imported where it is used: ``import resetband`` stays under a second.

``from ._lazy import scipy`` gives a stand-in for the ``scipy`` package whose submodules import on first use:
``scipy.linalg.solve(...)`` imports ``scipy.linalg`` at that call (once; later calls find it cached), not when
resetband is imported. matplotlib and cvxpy are imported inside the functions that need them, and the optional
packages (pandas, xarray, python-control) by :func:`optional`, which names the ``pip install`` when one is missing.
"""

from __future__ import annotations

import importlib
import types

__all__ = ["optional", "scipy"]


class _LazyPackage:
    """A package whose submodules are imported when first reached as attributes.

    Parameters
    ----------
    name
        The package's import name, e.g. ``"scipy"``.
    """

    def __init__(self, name: str) -> None:
        self._name = name

    def __getattr__(self, attr: str) -> types.ModuleType:
        if attr.startswith("__"):
            raise AttributeError(attr)
        module = importlib.import_module(f"{self._name}.{attr}")
        setattr(self, attr, module)
        return module


scipy = _LazyPackage("scipy")


def optional(module: str, needed_by: str) -> types.ModuleType:
    """The optional package ``module``, or an ``ImportError`` that says how to install it.

    Parameters
    ----------
    module
        Import name, which is also its name on PyPI and resetband's extra that installs it (``pandas``,
        ``xarray``, ``control``).
    needed_by
        What needs it, for the message, e.g. ``"SweepResult.to_pandas()"``.
    """
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name != module:
            raise
        raise ImportError(
            f"{needed_by} needs {module}, which is not installed: pip install {module} "
            f"(or pip install 'resetband[{module}]')"
        ) from exc
