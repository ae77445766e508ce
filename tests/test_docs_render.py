"""The documentation site renders offline in a real (headless) browser: every formula is typeset by the MathJax the
site carries (no CDN), the table of contents too, and the tutorials show their output and figures.

The site is ``$RESETBAND_SITE`` (scripts/test.sh builds it once) or built here. The browser is Debian's
``chromium-headless-shell`` (or ``chromium``), which scripts/test.sh installs; without one the test skips, except
in CI."""

from __future__ import annotations

import os
import re
import shutil
import struct
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BROWSER = shutil.which("chromium-headless-shell") or shutil.which("chromium")
WINDOW = (1280, 1600)


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    given = os.environ.get("RESETBAND_SITE")
    if given:
        return Path(given)
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    subprocess.run(["mkdocs", "build", "--strict", "--quiet", "--site-dir", str(out)], cwd=ROOT, env=env,
                   check=True)  # fmt: skip
    return out


@pytest.fixture(scope="module")
def browser() -> str:
    if BROWSER is None:
        if os.environ.get("CI"):
            pytest.fail("no headless browser: scripts/test.sh installs chromium-headless-shell")
        pytest.skip("no headless browser (apt-get install chromium-headless-shell)")
    return BROWSER


def _chrome(browser: str, *args: str) -> str:
    flags = ["--no-sandbox", "--disable-gpu", "--virtual-time-budget=20000", f"--window-size={WINDOW[0]},{WINDOW[1]}"]
    run = subprocess.run([browser, *flags, *args], capture_output=True, text=True, timeout=180, check=True)
    return run.stdout


def test_every_formula_of_the_concepts_page_is_typeset_by_the_local_mathjax(site: Path, browser: str) -> None:
    dom = _chrome(browser, "--dump-dom", (site / "concepts" / "index.html").as_uri())
    spans = re.findall(r'<(span|div) class="arithmatex">(.*?)</\1>', dom, re.S)
    assert len(spans) > 50, "the concepts page has its formulas"
    raw = [body[:80] for _, body in spans if "mjx-container" not in body or re.search(r"\\[(\[]", body)]
    assert not raw, f"formulas left as raw TeX: {raw[:3]}"
    assert not re.search(r'<g [^>]*data-mml-node="merror"', dom), "a formula MathJax could not parse"
    toc = re.search(r'<a href="#the-pseudo-sensitivity[^"]*" class="md-nav__link">(.*?)</a>', dom, re.S)
    assert toc is not None
    assert "mjx-container" in toc.group(1), "the table of contents shows the heading's formula typeset"
    assert "\\sigma" not in re.sub(r"<mjx-assistive-mml.*?</mjx-assistive-mml>", "", toc.group(1), flags=re.S)


def test_a_screenshot_of_a_page_with_math_has_the_window_size(site: Path, browser: str, tmp_path: Path) -> None:
    shot = tmp_path / "concepts.png"
    _chrome(browser, f"--screenshot={shot}", (site / "concepts" / "index.html").as_uri())
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert struct.unpack(">II", data[16:24]) == WINDOW
    assert len(data) > 50_000, "a rendered page, not a blank one"


def test_the_site_loads_no_script_from_the_network(site: Path) -> None:
    for page in site.rglob("*.html"):
        external = re.findall(r'<script[^>]+src="(https?://[^"]+)"', page.read_text())
        assert not external, f"{page.relative_to(site)} loads {external}"
    assert (site / "javascripts" / "mathjax" / "tex-svg-full.js").stat().st_size > 1_000_000
    assert (site / "javascripts" / "mathjax" / "LICENSE").exists()


def test_each_tutorial_page_shows_what_its_script_printed_and_drew(site: Path) -> None:
    scripts = sorted((ROOT / "docs" / "tutorials").glob("*.py"))
    pages = {p.parent.name: p.read_text() for p in (site / "tutorials").glob("*/index.html")}
    for script in scripts:
        page = next(text for text in pages.values() if f"output/{script.stem}/" in text or script.name in text)
        assert "What it prints" in page, script.name
        figures = list((site / "tutorials" / "output" / script.stem).glob("*.png"))
        assert figures, f"{script.name} drew no figure into the site"
        for fig in figures:
            assert f"output/{script.stem}/{fig.name}" in page


#: Injected into a copy of a page: writes how far the widest line of each code block that imports resetband (the
#: tutorial's script, not its printed output) overflows the block, in px.
_PROBE = """<script>
window.addEventListener("load", () => setTimeout(() => {
  const blocks = [...document.querySelectorAll(".md-content pre > code")];
  const scripts = blocks.filter((c) => c.textContent.includes("import resetband"));
  const d = document.createElement("div");
  d.id = "rb-overflow";
  d.textContent = JSON.stringify(scripts.map((c) => c.scrollWidth - c.clientWidth));
  document.body.appendChild(d);
}, 1000));
</script></body>"""


def test_the_tutorials_code_fits_its_blocks_on_a_1280_px_screen(site: Path, browser: str) -> None:
    for page in sorted((site / "tutorials").glob("*/index.html")):
        probe = page.with_name("rb-probe.html")  # beside the page, so that its relative links resolve
        probe.write_text(page.read_text().replace("</body>", _PROBE))
        try:
            dom = _chrome(browser, "--dump-dom", probe.as_uri())
        finally:
            probe.unlink()
        found = re.search(r'<div id="rb-overflow">\[([\d,\-]*)\]</div>', dom)
        assert found is not None, page
        overflow = [int(x) for x in found.group(1).split(",") if x]
        assert overflow, f"{page.parent.name}: no block with the tutorial's script"
        assert max(overflow) <= 0, f"{page.parent.name}: code wider than its block by {max(overflow)} px"


def test_the_key_numbers_of_getting_started_are_the_study_s_not_typed(site: Path) -> None:
    source = (ROOT / "docs" / "index.md").read_text()
    assert "<!-- study: key numbers of the mass example -->" in source
    section = source.split("## What the study shows")[1].split("## In Python")[0]
    assert not re.search(r"\d+(\.\d+)? (dB|µm|um|Hz)\b", section), "a typed number in the key-numbers section"
    page = (site / "index.html").read_text()
    for quantity in ("DF-loop crossover", "Lemma 2 delta at 50 rad/s", "verified delta at 50 rad/s"):
        assert re.search(rf"<td>{quantity}</td>\s*<td>[\d.]+ (Hz|µm)", page), quantity
