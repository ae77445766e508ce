"""NumPy/LAPACK work off the main thread, interruptible by Ctrl-C.

Python handles a signal only between bytecodes, so a single least-squares solve or einsum of a few seconds ignores
it. :func:`interruptible` runs the call in a worker thread (NumPy releases the GIL) and waits in short slices, in
which the main thread takes the KeyboardInterrupt. :func:`thread_map` runs independent calls of that kind on every
CPU the process may use, in threads (the GIL is released in LAPACK), waiting the same way."""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Any, TypeVar

T = TypeVar("T")
X = TypeVar("X")

#: Longest wait (s) between two chances for the main thread to take a signal.
SLICE = 0.05
#: Calls on at least this many array elements run in a worker thread (a least squares of this size, 30 000 x 34,
#: takes about 30 ms): shorter ones cannot delay a signal by more than a slice.
THREAD_ELEMENTS = 1_000_000


def interruptible(elements: int, call: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """``call(*args, **kwargs)``, interruptible by Ctrl-C within :data:`SLICE` seconds from the main thread (the
    abandoned worker finishes its one call in the background; its result is dropped). A call on fewer than
    :data:`THREAD_ELEMENTS` array elements runs here: it ends well within a slice, and handing it to a thread
    costs more than it does (1-5 ms of start and GIL hand-over, against 1.5 ms for a 6000 x 14 least squares).

    Parameters
    ----------
    elements
        The size of the call's work (elements of the arrays it reads).
    call
        The function; its arguments follow.
    """
    if elements < THREAD_ELEMENTS or threading.current_thread() is not threading.main_thread():
        return call(*args, **kwargs)  # short, or signals reach only the main thread: nothing to wait for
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


def cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # no affinity mask (macOS, Windows)
        return os.cpu_count() or 1


def thread_map(call: Callable[[X], T], items: Iterable[X]) -> list[T]:
    """``[call(x) for x in items]``, the calls on up to :func:`cpus` threads, for calls that spend their time in
    NumPy/LAPACK (which release the GIL) and depend on nothing but their argument: the same results, in order.
    The caller waits in :data:`SLICE` slices (Ctrl-C is taken within one); on an error or Ctrl-C the calls not yet
    started are cancelled and the first error in order is raised.

    Parameters
    ----------
    call
        The function of one item.
    items
        Its arguments.
    """
    todo = list(items)
    threads = min(len(todo), cpus())
    if threads <= 1:
        return [call(x) for x in todo]
    pool = ThreadPoolExecutor(threads, thread_name_prefix="resetband-map")
    try:
        futures = [pool.submit(call, x) for x in todo]
        out = []
        for f in futures:
            while True:
                try:
                    out.append(f.result(timeout=SLICE))
                    break
                except FutureTimeout:
                    pass
        return out
    finally:
        pool.shutdown(wait=False, cancel_futures=True)
