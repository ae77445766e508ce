"""The command line's files, read and written safely.

Reading: regular files only (a device such as ``/dev/zero``, a pipe or a socket is refused without reading from
it), up to a size limit. Writing: an output folder that is new, empty or written by resetband before (its
``results.json`` says so), checked before any computation; every file goes through a temporary file in the
folder and a rename, so a symlink in the folder is replaced, never followed, and a reader never sees half a file.
"""

from __future__ import annotations

import glob
import json
import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO

from ._validate import invalid

__all__ = [
    "CONFIG_MAX_BYTES",
    "CSV_MAX_BYTES",
    "RefusedFileError",
    "prepare_out",
    "read_regular",
    "remove_partial",
    "write_atomic",
]

#: Largest config file read (bytes).
CONFIG_MAX_BYTES = 64 * 1024**2
#: Largest CSV reference read (bytes): about 2e7 samples.
CSV_MAX_BYTES = 256 * 1024**2
#: The suffix of :func:`write_atomic`'s temporary files (``.NAME.<random>.tmp`` beside ``NAME``).
_PARTIAL = ".tmp"
#: The file that marks a folder written by resetband (``resetband study`` and ``resetband tune`` both write it).
MARKER = "results.json"


class RefusedFileError(Exception):
    """A file that exists but is not read: not a regular file, or larger than the limit (the message says which,
    never what the file contains)."""


def read_regular(path: str | os.PathLike[str], limit: int) -> bytes:
    """The contents of the regular file ``path``, at most ``limit`` bytes.

    Raises :class:`RefusedFileError` for a folder, a device, a pipe or a socket (opened without blocking, never
    read) and for a file larger than ``limit``; ``OSError`` (``FileNotFoundError``, ...) when it cannot be
    opened; ``ValueError`` for a path with a NUL byte.
    """
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        if stat.S_ISDIR(mode):
            raise RefusedFileError("is a folder, not a file")
        if stat.S_ISFIFO(mode):
            kind = "a pipe (FIFO)"
        elif stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
            kind = "a device"
        else:
            kind = "a socket or another special file"
        raise RefusedFileError(f"is {kind}, not a regular file: refused")
    with os.fdopen(fd, "rb") as f:
        size = os.fstat(fd).st_size
        if size > limit:
            raise RefusedFileError(f"is {size} bytes, more than the limit of {limit} bytes")
        data = f.read(limit + 1)
    if len(data) > limit:
        raise RefusedFileError(f"grew beyond the limit of {limit} bytes while being read")
    return data


def _written_by_resetband(folder: Path) -> bool:
    """Whether ``folder`` holds a ``results.json`` written by ``resetband study`` or ``resetband tune``: a
    regular file (not a symlink) with a JSON object that has their ``wall_time_s``."""
    path = folder / MARKER
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return False
        data = json.loads(read_regular(path, CONFIG_MAX_BYTES))
    except (OSError, RefusedFileError, ValueError, RecursionError):
        return False
    return isinstance(data, dict) and "wall_time_s" in data


def prepare_out(out: str | os.PathLike[str], force: bool = False, name: str = "out") -> Path:
    """The output folder ``out`` as an absolute real path, created if missing and checked writable.

    Refused with an :class:`~resetband.InvalidParameterError` naming ``name`` (the option or parameter): a file,
    a folder that cannot be created or written (read-only, under ``/proc``), and a non-empty folder not written by
    resetband before (unless ``force``). ``""`` is the current folder.
    """
    raw = os.fspath(out)
    if "\0" in raw:
        raise invalid(name, raw, "the path must not contain a NUL byte")
    folder = Path(os.path.realpath(raw or "."))
    if folder.exists() and not folder.is_dir():
        raise invalid(name, raw, f"{folder} is a file, not a folder: give a folder for the output")
    if not folder.exists():
        try:
            folder.mkdir(parents=True)
        except OSError as exc:
            raise invalid(name, raw, f"cannot create the folder {folder}: {exc.strerror or exc}") from None
    else:
        try:
            with os.scandir(folder) as entries:
                empty = next(entries, None) is None
        except OSError as exc:
            raise invalid(name, raw, f"cannot list the folder {folder}: {exc.strerror or exc}") from None
        if not (empty or force or _written_by_resetband(folder)):
            raise invalid(
                name,
                raw,
                f"the folder {folder} is not empty and holds no results.json of resetband: choose a new or empty "
                "folder, or pass --force (force=True) to write into it",
            )
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".resetband-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise invalid(name, raw, f"cannot write into the folder {folder}: {exc.strerror or exc}") from None
    return folder


def _file_mode() -> int:
    """``0o666`` less the process umask: the mode ``open()`` would give a new file."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def write_atomic(folder: Path, name: str, write: Callable[[IO[bytes]], object]) -> Path:
    """Writes ``folder / name`` through a temporary file in ``folder`` and a rename: ``write(f)`` fills the
    binary file ``f``. An existing ``name`` (a symlink too) is replaced, never written through."""
    target = folder / name
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=_PARTIAL)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.chmod(tmp, _file_mode())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def remove_partial(folder: Path, name: str) -> None:
    """Removes the temporary files :func:`write_atomic` left for ``folder / name`` in a process killed while it
    wrote (the file itself is whole: the old one, or the new one)."""
    for tmp in folder.glob(f".{glob.escape(name)}.*{_PARTIAL}"):
        tmp.unlink(missing_ok=True)
