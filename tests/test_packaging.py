"""The package's metadata says where it lives and what it is: URLs, authors, classifiers, extras."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def test_metadata_names_homepage_repository_documentation_and_changelog() -> None:
    urls = PROJECT["urls"]
    for key in ("Homepage", "Repository", "Documentation", "Changelog"):
        assert urls[key].startswith("https://"), key
    assert urls["Changelog"].endswith("CHANGELOG.md")
    assert PROJECT["authors"]


def test_classifiers_state_the_license_and_every_supported_python() -> None:
    classifiers = PROJECT["classifiers"]
    assert "License :: OSI Approved :: MIT License" in classifiers
    assert PROJECT["license"]["text"] == "MIT"
    low = int(re.fullmatch(r">=3\.(\d+)", PROJECT["requires-python"]).group(1))
    versions = sorted(int(c.rsplit(".", 1)[1]) for c in classifiers if re.fullmatch(r".*Python :: 3\.\d+", c))
    assert versions[0] == low
    assert versions == list(range(low, low + len(versions)))


def test_each_optional_package_has_an_extra_of_its_name_and_is_in_the_test_extra() -> None:
    extras = PROJECT["optional-dependencies"]
    for name in ("pandas", "xarray", "control"):
        assert [r.split(">")[0] for r in extras[name]] == [name]
        assert any(r.startswith(name + ">") for r in extras["test"]), name
    assert not {"pandas", "xarray", "control"} & {r.split(">")[0] for r in PROJECT["dependencies"]}
