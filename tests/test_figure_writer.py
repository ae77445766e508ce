"""Figures drawn in a worker process (resetband._figure_writer): the same PNG bytes as in this process, one draw
each, errors and warnings brought back to the caller, a figure the worker cannot draw drawn here, and no worker
process or temporary file left after a run, an error or an interrupt."""

from __future__ import annotations

import contextlib
import io
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from functools import partial
from pathlib import Path
from unittest import mock

import numpy as np
import pytest

import resetband as rb
from resetband import _figure_writer as fw
from resetband import plotting
from resetband.errors import InvalidParameterError
from resetband.study_files import Study

MASS = rb.examples.mass()
W = np.geomspace(1.0, 1e5, 200)
OPEN_LOOP = partial(plotting.open_loop_plot, MASS.plant, MASS.controller, W)


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def _ready(writer: fw.FigureWriter) -> fw.FigureWriter:
    """``writer`` once its workers have started (a figure submitted before is drawn here by ``wait``)."""
    deadline = time.monotonic() + 60
    while not all(w.ready for w in writer._workers) and time.monotonic() < deadline:
        time.sleep(0.02)
    return writer


@contextlib.contextmanager
def _not_here() -> Iterator[None]:
    """Drawing in this process fails, and wait() waits for the workers however long they take: what is written
    was drawn by a worker."""
    with mock.patch.object(fw, "render", side_effect=AssertionError("drawn in the main process")):
        with mock.patch.object(fw, "GRACE", 600.0):
            yield


def _pixels(png: bytes | Path) -> np.ndarray:
    """The RGBA pixels of a PNG file or of its bytes."""
    from PIL import Image

    with Image.open(io.BytesIO(png) if isinstance(png, bytes) else png) as image:
        return np.asarray(image.convert("RGBA"))


def _savefig_pixels(make) -> np.ndarray:  # type: ignore[no-untyped-def]
    import matplotlib.pyplot as plt

    cp = make()
    buf = io.BytesIO()
    cp.figure.savefig(buf, format="png", dpi=100)
    plt.close(cp.figure)
    return _pixels(buf.getvalue())


def _warning_plot() -> plotting.ControlPlot:
    warnings.warn("drawn with a warning", rb.ResetbandWarning, stacklevel=1)
    return OPEN_LOOP()


def _slow_elsewhere(pid: int, seconds: float = 30.0) -> plotting.ControlPlot:
    """The open loop, after ``seconds`` (asleep) in any process but ``pid``."""
    if os.getpid() != pid:
        time.sleep(seconds)
    return OPEN_LOOP()


def _spin_elsewhere(pid: int, seconds: float) -> plotting.ControlPlot:
    """The open loop, after ``seconds`` of computing in any process but ``pid`` (a worker that is not starved)."""
    end = time.monotonic() + seconds
    while os.getpid() != pid and time.monotonic() < end:
        sum(i * i for i in range(10_000))
    return OPEN_LOOP()


def _busy(writer: fw.FigureWriter, folder: Path, make: Callable[[], plotting.ControlPlot], name: str = "slow") -> None:
    """Gives the ready worker of ``writer`` the figure ``name`` (``make``), and waits until it has taken it."""
    _ready(writer).submit(folder, name, make)
    while writer._workers[0].job is None:
        time.sleep(0.02)


@contextlib.contextmanager
def _drawn_here() -> Iterator[list[str]]:
    """The names of the figures drawn in this process, in order."""
    names: list[str] = []
    real = fw.render

    def record(folder: Path, name: str, make) -> None:  # type: ignore[no-untyped-def]
        names.append(name)
        real(folder, name, make)

    with mock.patch.object(fw, "render", side_effect=record):
        yield names




class _OnlyHere:
    """Pickles, but unpickles only in the process that pickled it (as a maker defined in a user's script)."""

    def __init__(self) -> None:
        self.pid = os.getpid()

    def __reduce__(self):  # type: ignore[no-untyped-def]
        return (_rebuild_here, (self.pid,))

    def __call__(self) -> plotting.ControlPlot:
        return OPEN_LOOP()


def _rebuild_here(pid: int) -> _OnlyHere:
    if os.getpid() != pid:
        raise RuntimeError("not in this process")
    return _OnlyHere()


# --- the drawing -------------------------------------------------------------------------------------------------
def test_a_figure_written_in_the_worker_has_the_pixels_savefig_writes_here(tmp_path: Path) -> None:
    with _not_here(), fw.FigureWriter(1) as writer:
        assert writer.workers == 1
        _ready(writer).submit(tmp_path, "open_loop", OPEN_LOOP)
    assert np.array_equal(_pixels(tmp_path / "open_loop.png"), _savefig_pixels(OPEN_LOOP))


def test_the_worker_draws_with_the_callers_matplotlib_settings(tmp_path: Path) -> None:
    import matplotlib

    with matplotlib.rc_context({"lines.linewidth": 4.0, "axes.facecolor": "#eeeeff"}):
        with _not_here(), fw.FigureWriter(1) as writer:
            _ready(writer).submit(tmp_path, "styled", OPEN_LOOP)
        assert np.array_equal(_pixels(tmp_path / "styled.png"), _savefig_pixels(OPEN_LOOP))
    assert not np.array_equal(_pixels(tmp_path / "styled.png"), _savefig_pixels(OPEN_LOOP))


def test_a_figure_is_drawn_once_and_its_outside_legend_stays_inside_the_png(tmp_path: Path) -> None:
    import matplotlib.figure

    cp = OPEN_LOOP()
    draw = matplotlib.figure.Figure.draw
    with mock.patch.object(matplotlib.figure.Figure, "draw", autospec=True, side_effect=draw) as d:
        fw.write_png(tmp_path, "x", cp.figure)
    assert d.call_count == 1
    legends = [ax.get_legend() for ax in cp.axes if ax.get_legend() is not None]
    assert legends
    for legend in legends:
        (x0, y0), (x1, y1) = legend.get_window_extent().get_points()
        assert min(x0, y0) >= 0.0
        assert x1 <= cp.figure.bbox.x1
        assert y1 <= cp.figure.bbox.y1


def test_a_figure_without_a_layout_engine_gets_one_that_keeps_its_outside_legend_in_the_png(tmp_path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="a long legend entry placed outside the axes")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fw.write_png(tmp_path, "x", fig)
    assert fig.get_layout_engine() is not None
    assert ax.get_legend().get_window_extent().x1 <= fig.bbox.x1
    plt.close(fig)


def test_an_opaque_figure_is_written_as_rgb_and_a_transparent_one_keeps_its_alpha(tmp_path: Path) -> None:
    import matplotlib.pyplot as plt
    from PIL import Image

    for name, color in (("opaque", "white"), ("clear", "none")):
        fig, ax = plt.subplots(facecolor=color)
        ax.plot([0, 1], [0, 1])
        fw.write_png(tmp_path, name, fig)
        plt.close(fig)
    with Image.open(tmp_path / "opaque.png") as opaque, Image.open(tmp_path / "clear.png") as clear:
        assert opaque.mode == "RGB"
        assert clear.mode == "RGBA"
        assert np.asarray(clear)[0, 0, 3] == 0


def test_without_workers_each_figure_is_written_when_submitted(tmp_path: Path) -> None:
    writer = fw.FigureWriter(0)
    assert writer.workers == 0
    writer.submit(tmp_path, "open_loop", OPEN_LOOP)
    assert np.array_equal(_pixels(tmp_path / "open_loop.png"), _savefig_pixels(OPEN_LOOP))


def test_a_study_writes_its_figures_through_its_writer_and_waits_before_the_report(tmp_path: Path) -> None:
    with fw.FigureWriter(1) as writer:
        st = Study(MASS, tmp_path, writer=writer)
        st.figure("open_loop", OPEN_LOOP, "The open loop.")
        st.finish()
        assert (tmp_path / "open_loop.png").exists()  # written before report.md
    assert st.files == ["open_loop.png"]
    assert "![open_loop](open_loop.png)" in (tmp_path / "report.md").read_text()


# --- errors and warnings -----------------------------------------------------------------------------------------
def test_an_error_in_the_worker_is_raised_by_wait_and_names_the_figure(tmp_path: Path) -> None:
    writer = fw.FigureWriter(1)
    pid = writer.pids()[0]
    with pytest.raises(InvalidParameterError, match="give at least one run") as err:
        with _not_here(), writer:
            _ready(writer).submit(tmp_path, "empty", partial(plotting.time_responses_plot, {}))
    assert any("empty.png" in note for note in err.value.__notes__)
    assert _gone(pid)
    assert list(tmp_path.iterdir()) == []


def test_the_workers_warnings_are_raised_again_here(tmp_path: Path) -> None:
    with pytest.warns(rb.ResetbandWarning, match="drawn with a warning"):
        with _not_here(), fw.FigureWriter(1) as writer:
            _ready(writer).submit(tmp_path, "warned", _warning_plot)
    assert (tmp_path / "warned.png").exists()


def test_a_maker_that_does_not_pickle_is_drawn_here(tmp_path: Path) -> None:
    with fw.FigureWriter(1) as writer:
        writer.submit(tmp_path, "local", lambda: OPEN_LOOP())
        assert (tmp_path / "local.png").exists()  # drawn at once, in this process


def test_a_maker_that_does_not_unpickle_in_the_worker_is_drawn_here(tmp_path: Path) -> None:
    with fw.FigureWriter(1) as writer:
        _ready(writer).submit(tmp_path, "here", _OnlyHere())
    assert np.array_equal(_pixels(tmp_path / "here.png"), _savefig_pixels(OPEN_LOOP))


def test_the_figures_of_a_worker_that_died_are_drawn_here(tmp_path: Path) -> None:
    with fw.FigureWriter(1) as writer:
        _ready(writer).submit(tmp_path, "slow", partial(_slow_elsewhere, os.getpid()))
        deadline = time.monotonic() + 60
        while writer._workers[0].job is None and time.monotonic() < deadline:  # the worker has taken it
            time.sleep(0.02)
        os.kill(writer.pids()[0], 9)
        writer.submit(tmp_path, "after", OPEN_LOOP)
        writer.wait()
        assert time.monotonic() < deadline
    assert (tmp_path / "slow.png").exists()
    assert (tmp_path / "after.png").exists()


def test_a_figure_a_starved_worker_has_not_finished_is_drawn_here_too(tmp_path: Path) -> None:
    with fw.FigureWriter(1) as writer:
        _busy(writer, tmp_path, partial(_slow_elsewhere, os.getpid()))
        t = time.monotonic()
        writer.wait()
        assert time.monotonic() - t < 20  # not the worker's 30 s
        pid = writer.pids()[0]
    assert np.array_equal(_pixels(tmp_path / "slow.png"), _savefig_pixels(OPEN_LOOP))
    assert _gone(pid)
    assert [p.name for p in tmp_path.iterdir()] == ["slow.png"]


def test_the_main_process_draws_queued_figures_from_the_back_and_leaves_the_workers_one_within_the_grace(
    tmp_path: Path,
) -> None:
    with mock.patch.object(fw, "GRACE", 600.0), fw.FigureWriter(1) as writer:
        _busy(writer, tmp_path, partial(_slow_elsewhere, os.getpid(), 3.0))
        for name in ("q1", "q2"):
            writer.submit(tmp_path, name, OPEN_LOOP)  # the worker is busy: queued
        with _drawn_here() as here:
            writer.wait()
    assert here == ["q2", "q1"]  # the last first (a worker takes the first), never the worker's own
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q1.png", "q2.png", "slow.png"]


def test_a_figure_a_worker_has_had_longer_than_the_grace_is_drawn_here_too(tmp_path: Path) -> None:
    with mock.patch.object(fw, "GRACE", 0.5), fw.FigureWriter(1) as writer:
        _busy(writer, tmp_path, partial(_slow_elsewhere, os.getpid(), 30.0))
        writer.submit(tmp_path, "queued", OPEN_LOOP)
        t = time.monotonic()
        with _drawn_here() as here:
            writer.wait()
        assert time.monotonic() - t < 20  # not the worker's 30 s
    assert here == ["queued", "slow"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["queued.png", "slow.png"]


def test_the_cpu_time_of_a_process_is_read_from_proc() -> None:
    if not Path("/proc/self/stat").exists():
        pytest.skip("no /proc here")
    sum(i * i for i in range(2_000_000))
    before = time.process_time()
    got = fw._cpu_seconds(os.getpid())
    after = time.process_time()
    tick = 1 / os.sysconf("SC_CLK_TCK")
    assert got is not None
    assert before - 2 * tick <= got <= after + 2 * tick
    assert fw._cpu_seconds(2**22 + 12345) is None  # no such process (above Linux's pid_max of 2**22)


def test_a_worker_that_computes_past_the_grace_is_left_to_finish_its_figure(tmp_path: Path) -> None:
    with mock.patch.multiple(fw, GRACE=0.2, STARVED=0.1), fw.FigureWriter(1) as writer:
        _busy(writer, tmp_path, partial(_spin_elsewhere, os.getpid(), 2.5), "spin")
        with _drawn_here() as here:
            writer.wait()
    assert here == []  # not drawn twice: the worker had a core
    assert [p.name for p in tmp_path.iterdir()] == ["spin.png"]


def test_a_worker_that_computes_past_the_patience_has_its_figure_drawn_here_too(tmp_path: Path) -> None:
    with mock.patch.multiple(fw, GRACE=0.2, STARVED=0.1, PATIENCE=1.0), fw.FigureWriter(1) as writer:
        _busy(writer, tmp_path, partial(_spin_elsewhere, os.getpid(), 30.0), "spin")
        t = time.monotonic()
        with _drawn_here() as here:
            writer.wait()
        assert time.monotonic() - t < 20  # not the worker's 30 s
    assert here == ["spin"]


def test_a_process_without_matplotlib_draws_from_a_ready_workers_queue_once_enough_wait_there(
    tmp_path: Path,
) -> None:
    with mock.patch.object(fw, "GRACE", 600.0), fw.FigureWriter(1) as writer:
        _busy(writer, tmp_path, partial(_slow_elsewhere, os.getpid(), 3.0))
        names = [f"q{i}" for i in range(1, fw.COLD_QUEUE + 1)]
        for name in names:
            writer.submit(tmp_path, name, OPEN_LOOP)
        with _drawn_here() as here, mock.patch.dict(sys.modules):
            del sys.modules["matplotlib.figure"]  # as in the command line's process, which has drawn nothing
            writer.wait()
    assert here[0] == names[-1]  # its first figure: the last of the queue
    assert "slow" not in here
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([*(f"{n}.png" for n in names), "slow.png"])


def test_a_process_without_matplotlib_leaves_the_queued_figures_to_the_ready_worker(tmp_path: Path) -> None:
    with _not_here(), fw.FigureWriter(1) as writer:
        _ready(writer)
        for name in ("a", "b", "c"):
            writer.submit(tmp_path, name, OPEN_LOOP)
        with mock.patch.dict(sys.modules):
            del sys.modules["matplotlib.figure"]  # as in the command line's process, which has drawn nothing
            writer.wait()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.png", "c.png"]


def test_the_figures_left_to_a_starved_worker_are_drawn_here_after_the_grace(tmp_path: Path) -> None:
    with mock.patch.object(fw, "GRACE", 0.5), fw.FigureWriter(1) as writer:
        _busy(writer, tmp_path, partial(_slow_elsewhere, os.getpid()))
        writer.submit(tmp_path, "queued", OPEN_LOOP)
        t = time.monotonic()
        with mock.patch.dict(sys.modules):
            del sys.modules["matplotlib.figure"]
            writer.wait()
        assert time.monotonic() - t < 20  # not the worker's 30 s
    assert sorted(p.name for p in tmp_path.iterdir()) == ["queued.png", "slow.png"]


def test_the_temporary_files_a_killed_writer_left_are_removed_and_nothing_else(tmp_path: Path) -> None:
    from resetband._files import remove_partial

    names = ["slow.png", ".slow.png.k2j4h1x0.tmp", ".slow.png.q9w8e7r6.tmp", ".other.png.a1b2.tmp", ".slow.csv.x.tmp"]
    for name in names:
        (tmp_path / name).write_bytes(b"x")
    remove_partial(tmp_path, "slow.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == [".other.png.a1b2.tmp", ".slow.csv.x.tmp", "slow.png"]


def test_a_worker_that_cannot_start_leaves_the_drawing_here(tmp_path: Path) -> None:
    with mock.patch.object(fw.subprocess, "Popen", side_effect=OSError("no processes here")):
        writer = fw.FigureWriter(2)
    assert writer.workers == 0
    writer.submit(tmp_path, "open_loop", OPEN_LOOP)
    assert (tmp_path / "open_loop.png").exists()


# --- no process left ---------------------------------------------------------------------------------------------
def test_no_worker_is_left_after_a_run(tmp_path: Path) -> None:
    with fw.FigureWriter(2) as writer:
        pids = _ready(writer).pids()
        for k in range(3):
            writer.submit(tmp_path, f"f{k}", OPEN_LOOP)
    assert len(pids) == 2
    assert all(_gone(p) for p in pids)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f0.png", "f1.png", "f2.png"]


def test_an_interrupt_ends_the_worker_at_once_and_leaves_no_temporary_file(tmp_path: Path) -> None:
    writer = fw.FigureWriter(1)
    pid = writer.pids()[0]
    t = time.monotonic()

    def interrupted_while_drawing() -> None:
        with writer:
            _busy(writer, tmp_path, partial(_slow_elsewhere, os.getpid()))
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        interrupted_while_drawing()
    assert time.monotonic() - t < 20
    assert _gone(pid)
    assert list(tmp_path.iterdir()) == []


def test_the_worker_runs_in_a_session_of_its_own_so_that_ctrl_c_reaches_only_this_process() -> None:
    with fw.FigureWriter(1) as writer:
        assert os.getsid(writer.pids()[0]) != os.getsid(0)


@pytest.mark.parametrize(("value", "workers"), [("", 1), ("0", 0), ("2", 2), (" 3 ", 3), ("-1", 1), ("x", 1)])
def test_the_number_of_workers_comes_from_the_environment(
    monkeypatch: pytest.MonkeyPatch, value: str, workers: int
) -> None:
    monkeypatch.setenv(fw.WORKERS_ENV, value)
    assert fw.default_workers() == workers


def _workers_tagged(tag: str) -> list[int]:
    """Pids of the figure workers whose environment holds ``tag``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            ours = b"_figure_writer" in (entry / "cmdline").read_bytes()
            if ours and tag.encode() in (entry / "environ").read_bytes():
                found.append(int(entry.name))
        except OSError:
            continue
    return found


@pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="needs /proc")
def test_ctrl_c_stops_a_study_with_its_worker_and_the_command_exits_130(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys
    import uuid

    tag = f"RESETBAND_TEST_TAG={uuid.uuid4().hex}"
    env = {**os.environ, tag.split("=")[0]: tag.split("=")[1], fw.WORKERS_ENV: "1"}
    cmd = [sys.executable, "-m", "resetband", "study", "--quick", "--out", str(tmp_path / "out")]
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while not _workers_tagged(tag) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _workers_tagged(tag), "the study started its figure worker"
        os.killpg(proc.pid, signal.SIGINT)  # as Ctrl-C in a terminal: the whole foreground group
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    assert b"interrupted" in err
    assert _workers_tagged(tag) == []
