"""mkdocs hook: each tutorial page shows what its script prints and the figures it draws, run at build time.

Every ``docs/tutorials/*.py`` runs once per build (two at a time, each in a subprocess in a fresh temporary folder,
``MPLBACKEND=Agg``); a failing script fails the build. Below the script's block on its page
(``--8<-- "docs/tutorials/NAME.py"``) come two sections: "What it prints" (its stdout, as text) and "The figures"
(each PNG it saved, copied into the site as ``tutorials/output/NAME/FILE.png``).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

TUTORIALS = Path(__file__).resolve().parents[1] / "tutorials"
BLOCK = re.compile(r'^```python\n--8<-- "docs/tutorials/(\w+)\.py"\n```\n', re.M)
TIMEOUT = 300

_outputs: dict[str, tuple[str, list[str]]] = {}  # script stem -> (stdout, figure file names)


def _run(script: Path) -> tuple[str, str, dict[str, bytes]]:
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "MPLBACKEND": "Agg"}
        run = subprocess.run([sys.executable, str(script)], cwd=tmp, env=env, capture_output=True, text=True,
                             timeout=TIMEOUT, check=False)  # fmt: skip
        if run.returncode != 0:
            raise RuntimeError(f"docs/tutorials/{script.name} failed (exit {run.returncode}):\n{run.stderr[-3000:]}")
        figures = {p.name: p.read_bytes() for p in sorted(Path(tmp).glob("*.png"))}
    return script.stem, run.stdout, figures


def on_files(site_files: Files, config: Any) -> Files:
    scripts = sorted(TUTORIALS.glob("*.py"))
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(_run, scripts))
    _outputs.clear()
    for stem, stdout, figures in results:
        for name, data in figures.items():
            site_files.append(File.generated(config, f"tutorials/output/{stem}/{name}", content=data))
        _outputs[stem] = (stdout, list(figures))
    return site_files


def _sections(stem: str) -> str:
    stdout, figures = _outputs[stem]
    text = f"\n## What it prints\n\n```text\n{stdout.rstrip()}\n```\n"
    if figures:
        text += "\n## The figures\n\n" + "\n\n".join(f"![{stem}: {n}](output/{stem}/{n})" for n in figures) + "\n"
    return text


def on_page_markdown(markdown: str, page: Any, config: Any, files: Files) -> str:
    return BLOCK.sub(lambda m: m.group(0) + _sections(m.group(1)), markdown)
