"""The documentation site covers the package: every public name has an API page, the command-line page names
every section and controller type of the TOML format, and the version is the same everywhere it is written."""

from __future__ import annotations

import re
import tomllib
import types
from importlib.metadata import version
from pathlib import Path

import resetband
from resetband import config

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
DIRECTIVE = re.compile(r"^::: (resetband(?:\.\w+)+)$", re.M)


def _api_identifiers() -> set[str]:
    return {m for page in (DOCS / "api").glob("*.md") for m in DIRECTIVE.findall(page.read_text())}


def test_every_public_name_has_an_api_entry() -> None:
    documented = _api_identifiers()
    api_text = "\n".join(p.read_text() for p in (DOCS / "api").glob("*.md"))
    missing = []
    for name in resetband.__all__:
        if name == "__version__":
            if "`resetband.__version__`" not in api_text:
                missing.append(name)
        elif f"resetband.{name}" not in documented:
            missing.append(name)
    assert not missing, f"public names without a '::: resetband.NAME' entry in docs/api/*.md: {missing}"


def test_api_entries_name_existing_objects() -> None:
    for ident in sorted(_api_identifiers()):
        obj: object = resetband
        for part in ident.split(".")[1:]:
            assert hasattr(obj, part), f"docs/api names {ident}, which does not exist"
            obj = getattr(obj, part)
        if isinstance(obj, types.ModuleType):
            assert obj.__all__


def test_api_pages_are_in_the_site_navigation() -> None:
    nav = (ROOT / "mkdocs.yml").read_text()
    active = [line for line in nav.splitlines() if not line.lstrip().startswith("#")]
    for page in (DOCS / "api").glob("*.md"):
        assert any(f"api/{page.name}" in line for line in active), f"docs/api/{page.name} is not in mkdocs.yml nav"


def test_command_line_page_names_every_section_and_controller_type() -> None:
    text = (DOCS / "cli.md").read_text()
    for section in config.SECTIONS:
        assert f"`[{section}]`" in text, section
    for kind in config.CONTROLLER_TYPES:
        assert f"| `{kind}` |" in text, kind
    for mode in config.ENCODER_MODES:
        assert f"`{mode}`" in text, mode


def test_version_is_the_cargo_workspace_version_everywhere() -> None:
    cargo = tomllib.loads((ROOT / "Cargo.toml").read_text())["workspace"]["package"]["version"]
    assert resetband.__version__ == cargo
    assert version("resetband") == cargo
    citation = re.search(r'^version: "([^"]+)"$', (ROOT / "CITATION.cff").read_text(), re.M)
    assert citation is not None
    assert citation.group(1) == cargo
    assert f"\n## {cargo}\n" in (ROOT / "CHANGELOG.md").read_text()


def test_python_blocks_of_the_pages_run_in_the_base_install(tmp_path, monkeypatch, base_install) -> None:
    import matplotlib.pyplot as plt

    monkeypatch.chdir(tmp_path)
    blocks = []
    for page in sorted(DOCS.rglob("*.md")):
        for code in re.findall(r"```python\n(.*?)```", page.read_text(), re.S):
            if not code.startswith("--8<--"):  # the tutorials' scripts run in test_tutorials.py
                blocks.append((page, code))
    assert blocks
    for page, code in blocks:
        exec(compile(code, str(page), "exec"), {})
        plt.close("all")
