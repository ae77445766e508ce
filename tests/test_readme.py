"""The README's Python example runs as printed, and its Quick start is what CI runs."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib.pyplot as plt

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def test_readme_python_example_runs_in_the_base_install(capsys, base_install) -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "the README has a Python example"
    namespace: dict[str, object] = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    plt.close("all")
    assert namespace["tuned"].delta > namespace["rule"].delta  # type: ignore[attr-defined]
    assert "Margins of the DF loop" in capsys.readouterr().out
    assert namespace["res"]["s_q"].shape == (3, 3)  # type: ignore[index]


def _quick_start() -> list[str]:
    text = README.read_text()
    section = text[text.index("## Quick start") :]
    block = re.search(r"```bash\n(.*?)```", section, re.S)
    assert block is not None, "the Quick start has a bash block"
    return [line.split("#")[0].strip() for line in block.group(1).splitlines()]


def test_readme_quick_start_builds_once_and_tests_what_ci_runs() -> None:
    commands = _quick_start()
    build = commands.index("bash scripts/build-wheels.sh --profile release")
    install = next(i for i, c in enumerate(commands) if c.startswith("pip install dist/resetband-*.whl"))
    test = commands.index("bash scripts/test.sh")
    assert build < install < test
    assert "scripts/test.sh" in (ROOT / ".ci" / "run").read_text()
    # the test command reuses the wheel the build wrote (its stamp) instead of compiling the core again
    assert "SOURCE-STAMP" in (ROOT / "scripts" / "build-wheels.sh").read_text()
    assert "dist/SOURCE-STAMP" in (ROOT / "scripts" / "test.sh").read_text()


def test_readme_says_how_to_install_today_not_only_from_the_index() -> None:
    install = README.read_text().split("## Install")[1].split("## ")[0]
    assert "pip install ." in install
    assert ".whl" in install
    # `pip install resetband` is named only as what works once a release is published
    first_command = re.search(r"```bash\n(.*?)\n", install, re.S)
    assert first_command is not None
    assert "pip install resetband " not in first_command.group(1) + " "
    assert "once a release is published" in install


def test_no_placeholder_is_left_in_the_readme_or_the_docs() -> None:
    pages = [README, *sorted((ROOT / "docs").rglob("*.md"))]
    left = [p.name for p in pages if re.search(r"@[A-Z_]+@", p.read_text())]
    assert not left, f"unfilled @NAME@ placeholders in {left}"
