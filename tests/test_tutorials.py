"""The tutorials of the documentation run as printed: each ``docs/tutorials/*.py`` is executed here, in a fresh
folder (the figures it writes land there), and each is included in its page, so a page cannot show code that
does not run."""

from __future__ import annotations

import re
import runpy
import time
from pathlib import Path

import matplotlib.pyplot as plt
import pytest

TUTORIALS = Path(__file__).resolve().parents[1] / "docs" / "tutorials"
SCRIPTS = sorted(TUTORIALS.glob("*.py"))
SNIPPET = re.compile(r'^--8<-- "docs/tutorials/([^"]+\.py)"$', re.M)


def test_every_tutorial_script_is_shown_on_a_page() -> None:
    assert SCRIPTS, f"no tutorial scripts in {TUTORIALS}"
    shown = {name for page in TUTORIALS.glob("*.md") for name in SNIPPET.findall(page.read_text())}
    assert shown == {p.name for p in SCRIPTS}


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.stem for p in SCRIPTS])
def test_tutorial_runs(script: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    t0 = time.perf_counter()
    try:
        runpy.run_path(str(script), run_name="__main__")
    finally:
        plt.close("all")
    elapsed = time.perf_counter() - t0
    assert capsys.readouterr().out.strip(), "a tutorial prints what it found"
    figures = list(tmp_path.glob("*.png"))
    assert figures, "a tutorial saves its figures into the working folder"
    assert all(f.stat().st_size > 1000 for f in figures)
    assert elapsed < 60, f"{script.name} took {elapsed:.1f} s: keep the tutorials' grids small"
