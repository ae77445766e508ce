"""Ctrl-C during one long NumPy/LAPACK call: Python handles a signal only between bytecodes, so a single
least-squares solve or einsum of a few seconds ignores it. :func:`interruptible` runs the call in a worker thread
(NumPy releases the GIL) and waits in short slices, in which the main thread takes the KeyboardInterrupt."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")

#: Longest wait (s) between two chances for the main thread to take a signal.
SLICE = 0.05


def interruptible(call: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """``call(*args, **kwargs)``, interruptible by Ctrl-C within :data:`SLICE` seconds from the main thread (the
    abandoned worker finishes its one call in the background; its result is dropped).

    Parameters
    ----------
    call
        The function; its arguments follow.
    """
    if threading.current_thread() is not threading.main_thread():
        return call(*args, **kwargs)  # signals reach only the main thread: nothing to wait for
    done = threading.Event()
    out: dict[str, Any] = {}

    def work() -> None:
        try:
            out["value"] = call(*args, **kwargs)
        except BaseException as exc:  # re-raised in the caller's thread
            out["error"] = exc
        finally:
            done.set()

    threading.Thread(target=work, name="resetband-interruptible", daemon=True).start()
    while not done.wait(SLICE):
        pass
    if "error" in out:
        raise out["error"]
    return out["value"]  # type: ignore[no-any-return]
