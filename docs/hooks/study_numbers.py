"""mkdocs hook: the Getting started page's key numbers are the study's, computed when the site is built.

``resetband study`` (the mass example, the full grid) runs once per build into a temporary folder; the marker
``<!-- study: key numbers of the mass example -->`` in ``index.md`` becomes its key-numbers table (quantity, this
simulation, the paper), the same rows as ``report.md``'s. No number of that table is typed in the page.
"""

from __future__ import annotations

import re
import tempfile
from typing import Any

MARKER = "<!-- study: key numbers of the mass example -->"

_table: list[str] = []


def on_pre_build(config: Any) -> None:
    from resetband.study import run_study

    with tempfile.TemporaryDirectory() as tmp:
        rows = run_study("mass", tmp, progress=False, force=True).results["key_numbers"]
    _table[:] = ["| quantity | resetband | paper |", "|---|---|---|"]
    cells = ([str(r[k]).replace("|", "\\|") for k in ("quantity", "simulation", "paper")] for r in rows)
    _table.extend(f"| {a} | {b} | {c} |" for a, b, c in cells)


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    if MARKER not in markdown:
        return markdown
    return markdown.replace(MARKER, re.sub(r"(\d) um\b", r"\1 µm", "\n".join(_table)))
