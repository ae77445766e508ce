"""One BLAS thread for resetband's linear algebra.

resetband's matrices are small or thin: a vector fit solves a least-squares problem of ``2 N x (2 n + 2)`` for
``N`` measured points at each of its iterations (6000 x 12 for a 3000-point FRF, a thousand times when the delay is
estimated), a describing function ``n x n`` ones. OpenBLAS (numpy's and SciPy's) splits such a problem over every
core, which costs more than it gains, and its threads then spin for the CPU that the compiled core and the figure
worker need. On two cores, ``resetband tune examples/flexible.toml`` took twice the CPU with two BLAS threads and
was slower (docs/performance.md). The results are the same bit for bit: the same LAPACK routines run on the same
data, in one thread instead of several (tested).

:func:`one_thread` limits every BLAS library loaded (OpenBLAS, MKL, BLIS, through threadpoolctl; SciPy's is loaded
first) to one thread for a block and gives the caller's settings back after it. :func:`resetband.fit`,
:func:`resetband.estimate_delay`, :func:`resetband.tune.tune_config` and :func:`resetband.study.run_study` (the
command line's ``tune`` and ``study``) run inside it; a BLAS thread count the user set (:data:`USER_SETTINGS`) is
kept.
A Ctrl-C while threadpoolctl looks through the loaded libraries (in a ctypes callback, where Python would drop it)
is raised after.
"""

from __future__ import annotations

import contextlib
import functools
import os
import sys
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

__all__ = ["USER_SETTINGS", "one_thread", "single_threaded"]

#: Environment variables by which a user chooses the BLAS thread count: when one is set, resetband keeps it.
USER_SETTINGS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS")

F = TypeVar("F", bound=Callable[..., Any])


@contextlib.contextmanager
def one_thread() -> Iterator[None]:
    """Every loaded BLAS library on one thread inside the block, the previous counts restored after it; nothing
    changes when the user set a BLAS thread count (:data:`USER_SETTINGS`)."""
    if any(os.environ.get(name) for name in USER_SETTINGS):
        yield
        return
    from threadpoolctl import threadpool_limits

    from ._lazy import scipy

    scipy.linalg  # noqa: B018  (SciPy's own BLAS loaded first, so that it is limited too)
    with _interrupts_kept():
        limits = threadpool_limits(limits=1, user_api="blas")
    try:
        yield
    finally:
        with _interrupts_kept():
            limits.restore_original_limits()


@contextlib.contextmanager
def _interrupts_kept() -> Iterator[None]:
    """A Ctrl-C that lands in a ctypes callback is printed and dropped (``sys.unraisablehook``), and threadpoolctl
    finds the loaded libraries through one (``dl_iterate_phdr``): one caught there is raised again after it."""
    dropped: list[BaseException] = []
    previous = sys.unraisablehook

    def hook(unraisable: Any) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            dropped.append(unraisable.exc_value)
        else:
            previous(unraisable)

    sys.unraisablehook = hook
    try:
        yield
    finally:
        sys.unraisablehook = previous
    if dropped:
        raise KeyboardInterrupt


def single_threaded(fn: F) -> F:
    """``fn`` run inside :func:`one_thread`."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with one_thread():
            return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]
