"""Figures drawn in a worker process while the main process computes the next section.

A :class:`FigureWriter` with ``workers > 0`` starts that many fresh Python processes (``python -c``, never a fork:
the core's threads live in this process; nor multiprocessing's spawn, which would run the caller's script again)
in a session of their own, so that Ctrl-C reaches this process only, which then ends them.
:meth:`FigureWriter.submit` pickles the figure's maker (a callable returning a
:class:`~resetband.plotting.ControlPlot`, e.g. a ``functools.partial`` of a plotting function) and queues it;
each worker, once started, takes one figure at a time, makes it, writes ``folder/name.png`` through
:func:`~resetband._files.write_atomic` and answers with the warnings it raised, or the error.
:meth:`FigureWriter.wait` draws queued figures here, from the back of the queue while the workers take them from
the front (a process that has not imported matplotlib only when at least :data:`COLD_QUEUE` wait), and a figure a
worker has had for longer than :data:`GRACE` without the CPU to draw it (:data:`STARVED`); it re-emits the workers'
warnings in order and re-raises the first error. A figure is drawn in this process where no worker starts, a worker
dies, or the maker does not pickle (or unpickle in the worker).

Each figure is drawn once (``savefig`` draws a figure with a layout engine twice, once to lay it out and once to
render it) at :data:`DPI` and written with the pixels ``savefig`` writes, as RGB where every pixel is opaque (the
usual white figure) at zlib level :data:`COMPRESS_LEVEL`: half of the time matplotlib's RGBA at level 6 takes to
encode, for a file no larger.

The number of workers of ``resetband study`` and ``resetband tune`` is :func:`default_workers`: the environment
variable ``RESETBAND_FIGURE_WORKERS`` (0 draws in the main process), else 1.
"""

from __future__ import annotations

import os
import pickle
import queue
import struct
import subprocess
import sys
import threading
import time
import traceback
import warnings
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import IO, TYPE_CHECKING, Any

from ._files import remove_partial, write_atomic

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .plotting import ControlPlot

__all__ = ["COMPRESS_LEVEL", "DPI", "WORKERS_ENV", "FigureWriter", "default_workers", "render", "write_png"]

#: Resolution of the written figures (dots per inch).
DPI = 100
#: zlib level of the written PNGs (1 fastest, 9 smallest; matplotlib's is 6).
COMPRESS_LEVEL = 3
#: The environment variable giving the number of figure workers of ``resetband study`` and ``resetband tune``.
WORKERS_ENV = "RESETBAND_FIGURE_WORKERS"
#: Longest wait (s) between two chances for the main thread to take a Ctrl-C while it waits for a figure.
SLICE = 0.05

#: Scheduling priority a worker lowers itself by (``os.nice``): it draws on a core the run leaves idle and yields
#: to the core's threads on a busy machine, where :meth:`FigureWriter.wait` draws the queued figures itself.
NICE = 10
#: Seconds :meth:`FigureWriter.wait` gives a worker to finish a figure from when it took it, before drawing it here
#: as well if the worker is starved (:data:`STARVED`; the study's and tune's figures take a warm worker 0.2-1.1 s);
#: the first to finish writes it, the same bytes either way.
GRACE = 1.0
#: A worker that got less than this share of a core since it took its figure (its CPU time in ``/proc``, Linux) is
#: starved by a busy machine; one that got more draws on, up to :data:`PATIENCE` seconds. Without ``/proc`` a
#: worker counts as starved.
STARVED = 0.5
#: Seconds after which a worker's figure is drawn here as well however much CPU the worker gets.
PATIENCE = 10.0
#: A process that has not imported matplotlib yet draws a figure of a ready worker's queue only when at least this
#: many wait there: its first figure costs matplotlib's import and first draw, 1.0-1.2 s, about what a warm worker
#: takes for three (0.25-0.6 s each for the figures of ``study`` and ``tune``, measured).
COLD_QUEUE = 3

_HEADER = struct.Struct("<QQ")  # job id, length of the pickle that follows
_BOOT = "import sys, json; sys.path[:] = json.loads(sys.argv[1]); from resetband._figure_writer import serve; serve()"


def default_workers() -> int:
    """The number of figure workers: ``RESETBAND_FIGURE_WORKERS`` if it is a whole number >= 0, else 1."""
    raw = os.environ.get(WORKERS_ENV, "").strip()
    return int(raw) if raw.isdigit() else 1


def write_png(folder: Path, name: str, figure: Figure) -> None:
    """Writes ``figure`` as ``folder/name.png`` at :data:`DPI`, drawn once (a figure without a layout engine gets
    :class:`~resetband._layout.GridLayout`, which makes room for legends outside the axes), as RGB if it is opaque
    (see the module).

    Parameters
    ----------
    folder, name
        Where: ``folder / f"{name}.png"`` (through :func:`~resetband._files.write_atomic`).
    figure
        The matplotlib figure.
    """
    import matplotlib
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image, PngImagePlugin

    from ._layout import GridLayout

    if figure.get_layout_engine() is None:
        figure.set_layout_engine(GridLayout())
    figure.set_dpi(DPI)
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba())
    image = Image.fromarray(rgba)
    if rgba[..., 3].min() == 255:
        image = image.convert("RGB")
    info = PngImagePlugin.PngInfo()
    info.add_text("Software", f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/")  # as savefig

    def save(f: IO[bytes]) -> None:
        image.save(f, format="png", compress_level=COMPRESS_LEVEL, dpi=(DPI, DPI), pnginfo=info)

    write_atomic(folder, f"{name}.png", save)


def render(folder: Path, name: str, make: Callable[[], ControlPlot]) -> None:
    """Makes the figure (``make()``), writes it (:func:`write_png`) and closes it.

    Parameters
    ----------
    folder, name
        Where: ``folder / f"{name}.png"``.
    make
        Returns the :class:`~resetband.plotting.ControlPlot` to write.
    """
    import matplotlib.pyplot as plt

    fig = make().figure
    try:
        write_png(folder, name, fig)
    finally:
        plt.close(fig)


class _DrawHere(Exception):
    """The worker did not draw the figure (it exited, or the maker does not unpickle there): draw it here."""


#: A worker's answer to a figure: the warnings raised while drawing it (message, category).
_Answer = list[tuple[str, type[Warning]]]


@dataclass(eq=False)
class _Job:
    """A figure to write: where, its maker, the maker pickled, and the answer to come."""

    id: int
    folder: Path
    name: str
    make: Callable[[], ControlPlot]
    payload: bytes
    done: Future[_Answer] = field(default_factory=Future)
    taken: float | None = None  # when a worker took it (time.monotonic)
    worker: int = 0  # the process id of the worker that took it
    cpu: float | None = None  # that worker's CPU time then (s), None where it cannot be read


class _Worker:
    """One worker process, a thread writing its jobs and a thread reading its answers; it holds one job at a time
    (:attr:`job`), given by :meth:`FigureWriter._dispatch` once it is :attr:`ready`."""

    def __init__(self, owner: FigureWriter, rc: dict[str, Any]) -> None:
        self.owner = owner
        self.proc = subprocess.Popen(
            [sys.executable, "-c", _BOOT, _json_path()],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            start_new_session=True,  # Ctrl-C in a terminal reaches the main process, which ends the worker
        )
        self.ready = False  # its imports and warm-up done (guarded by owner.lock, as are alive and job)
        self.alive = True
        self.job: _Job | None = None
        self.outbox: queue.Queue[tuple[int, bytes] | None] = queue.Queue()
        self.outbox.put((0, pickle.dumps(rc)))
        self.threads = [
            threading.Thread(target=self._write, name="resetband-figure-writer", daemon=True),
            threading.Thread(target=self._read, name="resetband-figure-reader", daemon=True),
        ]
        for t in self.threads:
            t.start()

    def _write(self) -> None:
        stdin = self.proc.stdin
        assert stdin is not None
        try:
            while (item := self.outbox.get()) is not None:
                _send(stdin, *item)
        except OSError:  # the worker is gone: the reader sees it
            pass
        finally:
            try:
                stdin.close()
            except OSError:  # the data it could not flush: the worker is gone
                pass

    def _read(self) -> None:
        stdout = self.proc.stdout
        assert stdout is not None
        try:
            if _receive(stdout) is not None:  # the worker is ready
                with self.owner.lock:
                    self.ready = True
                self.owner._dispatch()
                while (frame := _receive(stdout)) is not None:
                    caught, error = pickle.loads(frame[1])
                    with self.owner.lock:
                        job, self.job = self.job, None
                    if job is None or job.id != frame[0]:
                        break  # an answer to no question: as if the worker had died
                    if error is None:
                        job.done.set_result(caught)
                    else:
                        job.done.set_exception(error)
                    self.owner._dispatch()
        except Exception:  # a broken answer: as if the worker had died
            pass
        with self.owner.lock:
            self.alive = False
            job, self.job = self.job, None
        if job is not None:
            job.done.set_exception(_DrawHere(f"the figure worker (pid {self.proc.pid}) exited"))

    def close(self) -> None:
        """Kills the worker (an orderly exit would cost the interpreter's shutdown), waits for it and its threads,
        and removes the temporary file of a figure it was writing."""
        with self.owner.lock:
            job = self.job
        self.outbox.put(None)
        self.proc.kill()
        self.proc.wait()
        for t in self.threads:
            t.join()
        assert self.proc.stdout is not None
        self.proc.stdout.close()
        if job is not None:
            remove_partial(job.folder, f"{job.name}.png")


class FigureWriter:
    """Writes figures, in ``workers`` worker processes (0: in this process, as they are submitted).

    Each worker draws one figure at a time; figures queue in this process meanwhile, and :meth:`wait` draws the
    queued ones here while the workers finish theirs. Use it as a context manager: leaving the ``with`` block
    normally waits for the figures, then ends the workers; leaving it with an exception (a Ctrl-C too) ends them
    at once.

    Parameters
    ----------
    workers
        Worker processes (>= 0).
    """

    def __init__(self, workers: int = 0) -> None:
        self.lock = threading.Lock()
        self._workers: list[_Worker] = []
        self._jobs: list[_Job] = []  # every job since the last wait, in order
        self._queue: deque[_Job] = deque()  # jobs no worker has taken yet
        if workers > 0 and sys.executable:
            rc: dict[str, Any] = {}
            if "matplotlib" in sys.modules:  # the caller's settings (style, fonts); none if it never imported it
                rc = dict(sys.modules["matplotlib"].rcParams.copy())
                rc.pop("backend", None)  # workers draw with Agg whatever this process displays with
            try:
                for _ in range(workers):
                    self._workers.append(_Worker(self, rc))
            except OSError:  # no process can start here: draw in this process
                self.close()

    @property
    def workers(self) -> int:
        """The number of worker processes started (0: figures are drawn in this process)."""
        return len(self._workers)

    def pids(self) -> list[int]:
        """The process ids of the workers."""
        return [w.proc.pid for w in self._workers]

    def submit(self, folder: Path, name: str, make: Callable[[], ControlPlot]) -> None:
        """Writes ``folder/name.png`` from ``make()`` (:func:`render`): queued for the workers if one is running
        and ``make`` pickles, else here and now.

        Parameters
        ----------
        folder, name
            Where: ``folder / f"{name}.png"``.
        make
            Returns the :class:`~resetband.plotting.ControlPlot` to write (a picklable callable, such as a
            ``functools.partial`` of a plotting function, to be drawn in a worker).
        """
        with self.lock:
            running = any(w.alive for w in self._workers)
        if running:
            try:
                payload = pickle.dumps((folder, name, make), protocol=pickle.HIGHEST_PROTOCOL)
            except (pickle.PicklingError, TypeError, AttributeError, ValueError, RecursionError):
                payload = b""  # does not pickle: drawn here
            if payload:
                job = _Job(len(self._jobs) + 1, folder, name, make, payload)
                self._jobs.append(job)
                with self.lock:
                    self._queue.append(job)
                self._dispatch()
                return
        render(folder, name, make)

    def _dispatch(self) -> None:
        """Gives the next queued jobs to the ready, idle workers."""
        with self.lock:
            for w in self._workers:
                if w.alive and w.ready and w.job is None and self._queue:
                    w.job = self._queue.popleft()
                    w.job.taken, w.job.worker = time.monotonic(), w.proc.pid
                    w.job.cpu = _cpu_seconds(w.proc.pid)
                    w.outbox.put((w.job.id, w.job.payload))

    def wait(self) -> None:
        """Waits for every figure submitted since the last wait, drawing here meanwhile the queued ones
        (:meth:`_help`) and any a starved worker has had for too long (:meth:`_overdue`); then re-emits the
        warnings the workers raised, in the order of the figures, and re-raises the first error."""
        jobs, self._jobs = self._jobs, []
        caught: _Answer = []
        for job in jobs:
            while True:
                try:
                    caught += job.done.result(timeout=SLICE)
                    break
                except FutureTimeout:
                    if self._help() or not self._overdue(job):
                        continue
                    render(job.folder, job.name, job.make)  # the worker's answer, if it comes, is not read
                    break
                except _DrawHere:
                    render(job.folder, job.name, job.make)
                    break
        for message, category in caught:
            warnings.warn(message, category, stacklevel=2)

    @staticmethod
    def _overdue(job: _Job) -> bool:
        """Whether a worker has had ``job`` for more than :data:`GRACE` seconds with less than :data:`STARVED` of a
        core (or for more than :data:`PATIENCE`); a job still queued is not overdue."""
        if job.taken is None:
            return False
        held = time.monotonic() - job.taken
        if held <= GRACE:
            return False
        now = _cpu_seconds(job.worker)
        return held > PATIENCE or job.cpu is None or now is None or (now - job.cpu) < STARVED * held

    def _help(self) -> bool:
        """Draws here the last queued figure (the workers take the first), unless a worker is ready and this
        process has not imported matplotlib and fewer than :data:`COLD_QUEUE` wait; returns whether it drew."""
        with self.lock:
            ready = any(w.alive and w.ready for w in self._workers)
            if len(self._queue) < (COLD_QUEUE if ready and "matplotlib.figure" not in sys.modules else 1):
                return False
            job = self._queue.pop()
        render(job.folder, job.name, job.make)
        job.done.set_result([])
        return True

    def close(self) -> None:
        """Ends the workers at once (a figure not yet answered is dropped: :meth:`wait` first to keep it)."""
        with self.lock:
            workers, self._workers = self._workers, []
            self._queue.clear()
        for w in workers:
            w.close()
        self._jobs = []

    def __enter__(self) -> FigureWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        try:
            if exc_type is None:
                self.wait()
        finally:
            self.close()


def _cpu_seconds(pid: int) -> float | None:
    """The CPU time (user + system, s) process ``pid`` has used, from ``/proc/PID/stat`` (Linux's proc(5):
    utime and stime, fields 14 and 15, in clock ticks); None where it cannot be read."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            fields = f.read().rsplit(b")", 1)[1].split()  # after the command name, which may hold spaces
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def _json_path() -> str:
    import json

    return json.dumps(sys.path)


def _send(stream: IO[bytes], job_id: int, data: bytes) -> None:
    stream.write(_HEADER.pack(job_id, len(data)))
    stream.write(data)
    stream.flush()


def _receive(stream: IO[bytes]) -> tuple[int, bytes] | None:
    """The next frame (job id, pickle), or None at the end of the stream."""
    head = stream.read(_HEADER.size)
    if len(head) < _HEADER.size:
        return None
    job_id, size = _HEADER.unpack(head)
    data = stream.read(size)
    return (job_id, data) if len(data) == size else None


def _portable(exc: BaseException, name: str) -> BaseException:
    """``exc`` with the worker's traceback as a note, or a RuntimeError with it if ``exc`` does not pickle."""
    text = "".join(traceback.format_exception(exc))
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:
        return RuntimeError(f"drawing {name}.png failed in the figure worker:\n{text}")
    exc.add_note(f"(raised in the figure worker drawing {name}.png)\n{text}")
    return exc


def _warm_up() -> None:
    """Imports and caches what the first figure needs (pyplot, the plotting module and its layout, fonts, math
    text)."""
    import io

    import matplotlib.pyplot as plt

    from . import plotting  # noqa: F401  (the makers' module)
    from ._layout import GridLayout

    fig, ax = plt.subplots(layout=GridLayout())
    ax.loglog([1.0, 1e3], [1.0, 1e3], label="warm-up")
    ax.set_xlabel("frequency ω (rad/s)")
    ax.legend()
    write = io.BytesIO()
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).print_png(write)
    plt.close(fig)


def _lower_priority() -> None:
    """Lowers this process's priority by :data:`NICE`; with Linux's autogroup scheduling (a session of its own is
    a group of its own, shared fairly with the others whatever the nice value) its group's too."""
    if hasattr(os, "nice"):
        os.nice(NICE)
    try:
        with open("/proc/self/autogroup", "w") as f:
            f.write(str(NICE))
    except OSError:  # no autogroup scheduling here
        pass


def serve() -> None:
    """The worker's loop: reads the settings (matplotlib's rcParams), then jobs from stdin until it closes; answers
    each on stdout with the warnings raised or the error. Started by :class:`FigureWriter`."""
    _lower_priority()
    inp = sys.stdin.buffer
    out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # whatever prints goes to stderr, not into the answers
    import matplotlib

    matplotlib.use("Agg")
    first = _receive(inp)
    if first is None:
        return
    matplotlib.rcParams.update(pickle.loads(first[1]))
    _warm_up()
    _send(out, 0, b"")  # ready
    while (frame := _receive(inp)) is not None:
        job_id, payload = frame
        error: BaseException | None = None
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                folder, name, make = pickle.loads(payload)
            except Exception as exc:  # e.g. a maker defined in the caller's script: drawn in the main process
                error = _DrawHere(f"the figure does not unpickle in the worker: {exc!r}")
            else:
                try:
                    render(folder, name, make)
                except Exception as exc:
                    error = _portable(exc, name)
        answer = [(str(w.message), w.category) for w in caught]
        _send(out, job_id, pickle.dumps((answer, error)))
