"""The files of a ``resetband study`` or ``resetband tune`` run, as they are collected: PNG figures, the CSV data
behind each, ``results.json`` (every number of the report), ``report.md``, and the wall time of each section."""

from __future__ import annotations

import csv
import io
import json
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import plotting
from ._figure_writer import FigureWriter
from ._files import write_atomic
from .examples import Example

__all__ = ["Study", "jsonable"]


@dataclass
class Study:
    """Collects the figures, data files, numbers and report text of a study run."""

    example: Example
    out: Path
    quick: bool = False
    results: dict[str, Any] = field(default_factory=dict)
    report: list[str] = field(default_factory=list)
    files: list[str] = field(default_factory=list)
    sections: int = 0
    #: Wall time (s) of each part of the run, in the order run (``--timings``), measured by :meth:`lap`.
    timings: dict[str, float] = field(default_factory=dict)
    started: float = field(default_factory=time.perf_counter)
    #: Writes the figures (the default draws each in this process as it comes).
    writer: FigureWriter = field(default_factory=FigureWriter)

    def lap(self, name: str) -> None:
        """Adds the wall time since the previous lap (or since the study was created) to ``timings[name]``."""
        now = time.perf_counter()
        self.timings[name] = self.timings.get(name, 0.0) + now - self.started
        self.started = now

    def timings_text(self) -> str:
        """One line per timed part: its wall time and share of the total."""
        total = sum(self.timings.values()) or 1.0
        return "\n".join(f"  {k:<28} {v:7.2f} s {100 * v / total:5.1f} %" for k, v in self.timings.items())

    def heading(self, title: str, *lines: str) -> None:
        """Adds the next numbered section heading ``## N. title`` (sections are numbered as they are read)."""
        self.sections += 1
        self.text(f"## {self.sections}. {title}", *(("", *lines) if lines else ()))

    def figure(self, name: str, make: Callable[[], plotting.ControlPlot], caption: str) -> None:
        """Writes the figure ``make()`` as ``name.png`` (through :attr:`writer`: in a worker process while the
        run goes on, or here) and adds it to the report with ``caption``."""
        self.writer.submit(self.out, name, make)
        self.place(name, caption)

    def place(self, name: str, caption: str) -> None:
        """Adds ``name.png`` to the files and to the report with ``caption``: a figure submitted to :attr:`writer`
        earlier, as soon as its data were known, so that it is drawn while the run goes on."""
        self.files.append(f"{name}.png")
        self.report += [f"![{name}]({name}.png)", "", f"*{caption}* Data: `{name}.csv`.", ""]

    def table(self, name: str, columns: dict[str, Iterable[Any]]) -> None:
        """Writes the columns (equal lengths) as ``name.csv``."""
        keys = list(columns)
        rows = zip(*(list(columns[k]) for k in keys), strict=True)

        text = io.StringIO(newline="")
        w = csv.writer(text)
        w.writerow(keys)
        for row in rows:
            w.writerow([f"{v:.10g}" if isinstance(v, float | np.floating) else v for v in row])
        data = text.getvalue().encode()
        write_atomic(self.out, f"{name}.csv", lambda f: f.write(data))
        self.files.append(f"{name}.csv")

    def text(self, *lines: str) -> None:
        self.report += [*lines, ""]

    def wait_figures(self) -> None:
        """Waits for the figures still being drawn (re-raises a figure's error); the wait is the lap "figures"."""
        self.writer.wait()
        self.lap("figures")

    def finish(self) -> None:
        """Waits for the figures, then writes ``results.json`` and ``report.md``."""
        self.writer.wait()
        data = json.dumps(self.results, indent=2, default=jsonable).encode()
        write_atomic(self.out, "results.json", lambda f: f.write(data))
        report = "\n".join(self.report).encode()
        write_atomic(self.out, "report.md", lambda f: f.write(report))


def jsonable(x: Any) -> Any:
    """``json.dumps`` fallback for numpy values."""
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return str(x)
