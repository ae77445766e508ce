"""The tuned reset controller as C code for a real-time target: :func:`export_c`.

The generated ``<name>.c`` runs, sample by sample, exactly what :meth:`Loop.simulate` runs for the controller: the
trapezoidal flow map, the jump map with the states downstream of a reset state re-solved with the post-reset
value, the law of the loop's schedule with its state (hysteresis, adaptive history, dwell), the shaping filter or
the observer. Its numbers are the core's own discretization (:meth:`Controller.matrices`), written with 17
significant digits (9 in single precision), and its floating-point operations are the kernel's, in the kernel's
order: a double-precision build with IEEE arithmetic and no contraction into fused multiply-adds
(``-ffp-contract=off``) returns the simulated ``u`` bit for bit (up to the sign of a zero).

Choices: the schedule is not generated into the code (a target switches laws when its application says so, with
``<name>_set_law``; the harness switches at the simulated samples); a varying band (per-sample half-widths) is a
function of one simulated run's time and is refused; the observer of an observer trigger is driven by the input
the plant receives, so the state holds the loop's delay line and actuator limit for the observer only.
"""

from __future__ import annotations

import math
import os
import re
import stat
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from . import __version__
from ._files import prepare_out, write_atomic
from ._validate import invalid
from .controller import Controller
from .export_code import MARKER, ExportedLaw, Numbers, exported_laws, generate
from .export_harness import harness_code
from .export_vectors import vectors_run
from .loop import Loop
from .signals import Signal

__all__ = ["CExport", "export_c", "prepare_export_folder"]

_C_WORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int long "
    "register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while "
    "_Bool _Complex _Imaginary main".split()
)


@dataclass(frozen=True)
class CExport:
    """What :func:`export_c` wrote: the files, the law codes of ``<name>_set_law`` (descriptions by code), the
    simulated switches ``(sample, code)`` and the precision."""

    header: Path
    source: Path
    harness: Path
    vectors: Path
    laws: tuple[str, ...]
    switches: tuple[tuple[int, int], ...]
    precision: str

    @property
    def files(self) -> tuple[Path, Path, Path, Path]:
        """``(header, source, harness, vectors)``."""
        return (self.header, self.source, self.harness, self.vectors)

    @property
    def code_bytes(self) -> int:
        """Size of the controller's code, ``<name>.h`` + ``<name>.c`` (bytes)."""
        return self.header.stat().st_size + self.source.stat().st_size

    @property
    def code_lines(self) -> int:
        """Lines of ``<name>.h`` + ``<name>.c``."""
        return sum(len(p.read_text().splitlines()) for p in (self.header, self.source))


#: Longest :class:`~resetband.AdaptiveBand` window exported, in samples: the state struct holds a sample index and
#: a value per sample of window (16 bytes in double, 12 in float: about 1 MiB at the bound); ``hist_k + window``
#: in the generated C stays far from wrapping its uint64_t (k would need 2^64 - 2^16 samples).
MAX_EXPORT_WINDOW = 2**16


def _check_window(laws: list[ExportedLaw], fs: float, precision: str) -> None:
    """Refuses an adaptive window above :data:`MAX_EXPORT_WINDOW` samples, naming the bound and the state size."""
    per_sample = 8 + (8 if precision == "double" else 4)
    for law in laws:
        if law.kind == "adaptive" and law.params[1] > MAX_EXPORT_WINDOW:
            w = int(law.params[1])
            raise invalid(
                "window",
                f"{w / fs:g} s ({w} samples)",
                f"an exported AdaptiveBand window must be at most {MAX_EXPORT_WINDOW} samples "
                f"({MAX_EXPORT_WINDOW / fs:g} s at fs = {fs:g} Hz): the state struct holds {per_sample} bytes per "
                f"sample of window ({(w + 1) * per_sample / 2**20:.4g} MiB for this one, "
                f"{(MAX_EXPORT_WINDOW + 1) * per_sample / 2**20:.4g} MiB at the bound)",
            )


def _check_single(matrices: dict[str, Any], laws: list[ExportedLaw], u_limit: tuple[float, float] | None) -> None:
    """Refuses a finite coefficient that single precision cannot hold (above FLT_MAX: it would be written ``inff``),
    naming it."""
    top = float(np.finfo(np.float32).max)

    def walk(label: str, value: Any) -> None:
        if isinstance(value, dict):
            for key, v in value.items():
                walk(f"{label}.{key}" if label else str(key), v)
        elif isinstance(value, list | tuple):
            for i, v in enumerate(value):
                walk(f"{label}[{i}]", v)
        elif value is not None and math.isfinite(float(value)) and abs(float(np.float32(value))) > top:
            raise invalid(
                "precision",
                "float",
                f"the coefficient {label} = {float(value):.9g} exceeds FLT_MAX = {top:.9g}: export in double "
                "precision, or rescale the controller's units",
            )

    with np.errstate(over="ignore"):
        walk("", matrices)
        walk("u_limit", list(u_limit) if u_limit is not None else None)
        for i, law in enumerate(laws):
            walk(f"law {i} ({law.kind}) parameters", list(law.params))


def _check_name(name: Any) -> str:
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,62}", name):
        raise invalid("name", name, "must be a C identifier (letters, digits and _, not starting with a digit)")
    if name in _C_WORDS or name.startswith("__"):
        raise invalid("name", name, "must not be a C keyword or reserved identifier")
    return name


def _ours(path: Path) -> bool:
    """Whether ``path`` is a regular file whose first line carries :data:`MARKER` (not a symlink)."""
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return False
        with open(path, "rb") as f:
            return MARKER.encode() in f.readline(512)
    except OSError:
        return False


def prepare_export_folder(directory: str | os.PathLike[str], name: str = "rb_controller", force: bool = False) -> Path:
    """The folder for :func:`export_c` from the command line: new, empty, or holding a ``<name>.h`` that resetband
    generated; any other folder is refused unless ``force`` (``resetband tune --export-c DIR --force``), so the
    command line never overwrites what it did not write. Created if missing and checked writable
    (:func:`resetband._files.prepare_out`).

    Parameters
    ----------
    directory
        The folder.
    name
        The base name of the C files.
    force
        Write into any folder (files of the export's names that resetband did not write are replaced).

    Returns
    -------
    pathlib.Path
        The folder as an absolute real path.
    """
    raw = os.fspath(directory)
    folder = Path(os.path.realpath(raw or "."))
    if folder.exists() and not folder.is_dir():
        raise invalid("--export-c", raw, f"{folder} is a file, not a folder: give a folder for the C files")
    if folder.is_dir() and not force and any(folder.iterdir()) and not _ours(folder / f"{_check_name(name)}.h"):
        raise invalid(
            "--export-c",
            raw,
            f"the folder {folder} is not empty and holds no {name}.h of resetband: choose a new or empty folder, "
            "or pass --force to write into it",
        )
    return prepare_out(folder, force=True, name="--export-c")


def export_c(
    loop: Loop,
    directory: str | os.PathLike[str],
    name: str = "rb_controller",
    precision: str = "double",
    reference: Signal | None = None,
    duration: float | None = None,
    force: bool = False,
) -> CExport:
    """Writes the loop's reset controller as C99 for a real-time target, with a test harness and test vectors.

    Files in ``directory`` (created if missing): ``<name>.h`` (the state struct, the four functions, a header
    comment with the resetband version, fs, the continuous controller, the laws and their ``_set_law`` codes),
    ``<name>.c`` (the matrices of the core's discretization as ``static const`` arrays, the kernel's operations
    in its order), ``<name>_test.c`` (reads the vectors, runs ``<name>_step``, prints the largest deviation and
    the ns per step, exits 1 above :data:`~resetband.export_code.TOLERANCE`) and ``<name>_vectors.csv`` (``r,
    y_meas, u, reset`` of ``loop.simulate(reference, duration)``). See the module documentation for what is and
    is not exported.

    Parameters
    ----------
    loop
        The loop: its controller, reset schedule (each distinct law gets a code, in order of first use), shaping
        filter or observer (with the loop's delay and actuator limit, which the observer sees).
    directory
        Output folder.
    name
        Base name of the files and prefix of every C identifier (a C identifier).
    precision
        ``"double"`` (bit-identical to the simulator) or ``"float"`` (single precision throughout).
    reference
        Reference of the test vectors (default: a sine derived from the loop, a tenth of the crossover frequency
        with 1000 quantization steps of amplitude or half the actuator's linear range,
        :func:`resetband.export_vectors.default_reference`; said in the header comment). Warns
        (:class:`~resetband.DivergenceWarning`) when the vectors drive ``u`` beyond the actuator limit; a
        diverging run is a :class:`~resetband.DivergenceError`.
    duration
        Length of the test vectors (s, default 2; with the default reference at least 10 of its periods).
    force
        Replace files of these names that resetband did not write (default: refused).

    Returns
    -------
    CExport
        The files written and the law codes.

    Raises
    ------
    InvalidParameterError
        For a law that cannot run on a target (a varying band), a bad ``name`` or ``precision``, or a file of
        these names not written by resetband (unless ``force``).
    """
    if not isinstance(loop, Loop):
        raise invalid("loop", loop, "must be a resetband.Loop")
    name = _check_name(name)
    if precision not in ("double", "float"):
        raise invalid("precision", precision, "must be 'double' or 'float'")
    laws, switches = exported_laws(loop)
    _check_window(laws, loop.fs, precision)
    if precision == "float":
        _check_single(Controller(loop).matrices(), laws, loop.u_limit)
    run, vectors_text = vectors_run(loop, reference, duration)
    header, source = generate(loop, name, Numbers(precision), laws, switches, [f"Test vectors: {vectors_text}."])
    rows = "\n".join(f"{a!r},{b!r},{c!r},{int(d)}" for a, b, c, d in zip(
        run.r.tolist(), run.y_q.tolist(), run.u.tolist(), run.reset.tolist(), strict=True))  # fmt: skip
    vectors = (
        f"# {name}_vectors.csv: {MARKER} {__version__}: Loop.simulate at fs = {loop.fs:.17g} Hz, one row per "
        f"sample: r (m), y_meas (m, quantized), u, reset (1 where the law fired); reference {vectors_text}\n"
        f"r,y_meas,u,reset\n{rows}\n"
    )
    texts = {
        f"{name}.h": header,
        f"{name}.c": source,
        f"{name}_test.c": harness_code(name, precision, switches),
        f"{name}_vectors.csv": vectors,
    }
    if not isinstance(directory, str | os.PathLike) or "\0" in os.fspath(directory):
        raise invalid("directory", directory, "must be a path (str or os.PathLike) without a NUL byte")
    folder = Path(directory)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise invalid("directory", os.fspath(directory), f"cannot create the folder: {exc.strerror or exc}") from None
    for file in texts:
        if (folder / file).is_dir() and not (folder / file).is_symlink():
            raise invalid("directory", os.fspath(directory), f"{folder / file} is a folder: no file can replace it")
    if not force:
        for file in texts:
            path = folder / file
            if os.path.lexists(path) and not _ours(path):
                raise invalid(
                    "directory",
                    os.fspath(directory),
                    f"{path} exists and was not written by resetband: remove it, choose another folder or name, or "
                    "pass force=True",
                )
    paths = [write_atomic(folder, file, _writer(text)) for file, text in texts.items()]
    return CExport(*paths, laws=tuple(law.text() for law in laws), switches=tuple(switches), precision=precision)


def _writer(text: str) -> Callable[[IO[bytes]], object]:
    return lambda f: f.write(text.encode())
