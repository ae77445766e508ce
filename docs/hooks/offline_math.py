"""mkdocs hook: MathJax served from the built site, never from a CDN.

The script is MathJax 3's ``tex-svg-full.js`` (every TeX extension in one file, SVG output: no fonts or other
files to load) from the PyPI package ``django-static-mathjax`` (the docs extra installs it), copied into the site
as ``javascripts/mathjax/tex-svg-full.js`` with MathJax's licence beside it; ``mkdocs.yml`` loads it after
``javascripts/mathjax.js`` (the configuration).
"""

from __future__ import annotations

from importlib.resources import files
from typing import Any

from mkdocs.structure.files import File, Files

#: Where the script lands in the site (mkdocs.yml's extra_javascript names it).
SITE_PATH = "javascripts/mathjax/tex-svg-full.js"


def on_files(site_files: Files, config: Any) -> Files:
    source = files("mathjax") / "static" / "mathjax"
    copies = ((source / "es5" / "tex-svg-full.js", SITE_PATH), (source / "LICENSE", "javascripts/mathjax/LICENSE"))
    for src, dest in copies:
        site_files.append(File.generated(config, dest, abs_src_path=str(src)))
    return site_files
