"""``resetband init [--example NAME] FILE.toml``: a commented configuration to start from.

The templates are the repository's ``examples/*.toml`` shipped inside the package (``resetband/configs/``, package
data, so they come with the wheel); a template that names a data file of that folder (``frd = "stage_frf.csv"``)
gets it copied beside ``FILE.toml``. The list of examples is the folder's content, not a list in the code.
"""

from __future__ import annotations

import argparse
import os
import re
import tomllib
from importlib.resources import files
from importlib.resources.abc import Traversable
from pathlib import Path

from ._validate import invalid

__all__ = ["add_arguments", "example_names", "run", "write_template"]

#: The folder of the templates inside the installed package.
CONFIGS: Traversable = files(__package__) / "configs"


def example_names() -> list[str]:
    """The names of the shipped templates (``mass``, ``stage``, ``stage_frd``, ...), sorted."""
    return sorted(p.name.removesuffix(".toml") for p in CONFIGS.iterdir() if p.name.endswith(".toml"))


def _data_files(text: str) -> list[str]:
    """The data files of the templates' folder that a template names in a string value."""
    names = {p.name for p in CONFIGS.iterdir() if not p.name.endswith(".toml")}
    return sorted(n for n in names if re.search(rf"""["']{re.escape(n)}["']""", text))


def write_template(path: str | os.PathLike[str], example: str = "mass", force: bool = False) -> list[Path]:
    """Writes the commented template of ``example`` to ``path`` (and the data files it names beside it).

    Parameters
    ----------
    path
        The TOML file to write; its folder is created if missing.
    example
        One of :func:`example_names`.
    force
        Overwrite existing files.

    Returns
    -------
    list of pathlib.Path
        The files written, the TOML file first.
    """
    names = example_names()
    if example not in names:
        raise invalid("--example", example, f"must be one of {', '.join(names)}")
    target = Path(path)
    if target.suffix != ".toml":
        raise invalid("FILE", os.fspath(path), "must end in .toml (resetband tune reads TOML)")
    text = (CONFIGS / f"{example}.toml").read_text(encoding="utf-8")
    text = text.replace(f"examples/{example}.toml", target.name)  # the usage line names the new file
    tomllib.loads(text)  # the template stays valid TOML
    outputs = {target: text.encode()}
    for name in _data_files(text):
        outputs[target.parent / name] = (CONFIGS / name).read_bytes()
    existing = [p for p in outputs if p.exists()]
    if existing and not force:
        raise invalid("FILE", os.fspath(path), f"{existing[0]} exists: choose another name, or pass --force")
    target.parent.mkdir(parents=True, exist_ok=True)
    for p, data in outputs.items():
        p.write_bytes(data)
    return list(outputs)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``resetband init``."""
    parser.add_argument("file", metavar="FILE.toml", help="the configuration file to write")
    parser.add_argument("--example", choices=example_names(), default="mass", help="the set-up to start from")
    parser.add_argument("--force", action="store_true", help="overwrite existing files")


def run(args: argparse.Namespace) -> int:
    """``resetband init``: writes the template and says what to do next."""
    written = write_template(args.file, args.example, force=args.force)
    extra = f" and {', '.join(p.name for p in written[1:])}" if written[1:] else ""
    print(f"wrote {written[0]}{extra} (the {args.example} example, commented); edit it, then run: "
          f"resetband tune {written[0]}")  # fmt: skip
    return 0
