"""The signal sections of a config file: [reference] and [disturbance] as a sine, components of a multi-sine
or samples from a CSV file."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._files import CSV_MAX_BYTES, RefusedFileError, read_regular
from .config_reader import _Table
from .config_sections import _inside
from .signals import MultiSine, Sampled, Signal, Sine

_SINE_KEYS = ("amplitude", "frequency_hz", "omega", "phase")


def _sine(t: _Table, unit: str) -> tuple[Sine, dict[str, Any]]:
    """``amplitude`` with ``frequency_hz`` or ``omega`` (and ``phase``, rad)."""
    t.exclusive("frequency_hz", "omega")
    if not t.has("amplitude"):
        raise t.missing(["amplitude"], f"the sine's amplitude in {unit}")
    amp = t.positive("amplitude", unit=unit)
    if t.has("frequency_hz"):
        omega = 2 * math.pi * t.positive("frequency_hz", unit="Hz")
    elif t.has("omega"):
        omega = t.positive("omega", unit="rad/s")
    else:
        raise t.missing(["frequency_hz"], "or omega in rad/s: the frequency of the sine")
    phase = t.number("phase", 0.0, unit="rad")
    with t.constructing():
        sine = Sine(amp, omega, phase)
    return sine, {"amplitude": sine.amplitude, "omega": sine.omega, "phase": sine.phase}


def _components(t: _Table, unit: str) -> tuple[MultiSine, list[dict[str, Any]]]:
    parts = []
    for c in t.tables("components", f"components = [{{amplitude = ..., frequency_hz = ...}}, ...] with amplitudes in "
                                    f"{unit}"):  # fmt: skip
        c.check_keys(_SINE_KEYS)
        parts.append(_sine(c, unit))
    return MultiSine([p[0] for p in parts]), [p[1] for p in parts]


_SPLIT = re.compile(r"[,;\s]+")


def _field(text: str) -> str:
    """One CSV field for an error message, cut to 16 characters: a message never shows more of the file."""
    return repr(text if len(text) <= 16 else text[:16] + "...")


def _number_or_none(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def _read_csv(t: _Table, path: Path) -> tuple[NDArray[np.float64], list[int]]:
    """The numeric rows of a CSV file (an optional header line, ``#`` comments) and their line numbers."""
    rows: list[list[float]] = []
    lines: list[int] = []
    header_seen = False
    try:
        text = read_regular(path, CSV_MAX_BYTES).decode("utf-8-sig")
    except FileNotFoundError as exc:
        raise t.bad("csv", f"file not found (looked for {path})") from exc
    except RefusedFileError as exc:
        raise t.bad("csv", f"{path} {exc}") from None
    except OSError as exc:
        raise t.bad("csv", f"cannot read {path}: {exc.strerror or type(exc).__name__}") from None
    except UnicodeDecodeError as exc:
        raise t.bad("csv", f"{path.name} is not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    for lineno, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        fields = [f for f in _SPLIT.split(stripped) if f]
        parsed = [_number_or_none(f) for f in fields]
        if None in parsed:
            if not rows and not header_seen:
                header_seen = True
                continue
            i = parsed.index(None)
            where = f"line {lineno} of {path.name}"
            raise t.bad("csv", f"{where} is not a row of numbers: field {i + 1} is {_field(fields[i])}")
        values: list[float] = parsed  # type: ignore[assignment]
        bad = [i for i, v in enumerate(values) if not math.isfinite(v)]
        if bad:
            where = f"line {lineno} of {path.name}"
            raise t.bad("csv", f"{where} has a non-finite value: field {bad[0] + 1} is {_field(fields[bad[0]])}")
        if rows and len(values) != len(rows[0]):
            raise t.bad(
                "csv", f"line {lineno} of {path.name} has {len(values)} columns, the first data row {len(rows[0])}"
            )
        rows.append(values)
        lines.append(lineno)
    if not rows:
        raise t.bad("csv", f"{path.name} has no rows of numbers")
    if len(rows[0]) not in (1, 2):
        raise t.bad("csv", f"{path.name} must have one column (samples at fs) or two (t, r), found {len(rows[0])}")
    return np.array(rows, dtype=float), lines


def _csv_path(t: _Table) -> Path:
    """The ``csv`` file: the one given explicitly (``--csv``), else the config's, inside its folder."""
    if t.reader.csv is not None:
        if "\0" in t.string("csv"):
            raise t.bad("csv", "the path must not contain a NUL byte")
        return t.reader.csv
    return _inside(t, "csv", "; give a file elsewhere explicitly: resetband tune CONFIG --csv FILE")


def _csv_samples(t: _Table, fs: float) -> tuple[NDArray[np.float64], dict[str, Any]]:
    path = _csv_path(t)
    resample = t.boolean("resample", False)
    data, lines = _read_csv(t, path)
    spec: dict[str, Any] = {"csv": str(path.resolve())}
    if data.shape[1] == 1:
        if t.has("resample"):
            raise t.bad("resample", "applies to a two-column (t, r) csv; one column is already sampled at fs")
        return data[:, 0], spec
    time, r = data[:, 0], data[:, 1]
    ts = 1.0 / fs
    steps = np.diff(time)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        raise t.bad("csv", f"the times (first column) must increase strictly: line {lines[i]} of {path.name}")
    grid_error = np.abs(time - time[0] - np.arange(time.size) * ts)
    if np.max(grid_error) <= 0.01 * ts:
        return r, spec | ({"resample": resample} if resample else {})
    if not resample:
        i = int(np.argmax(grid_error > 0.01 * ts))
        raise t.bad(
            "csv",
            f"the times of {path.name} are not spaced by 1/fs = {ts:.6g} s ([sampling] fs = {fs:g} Hz): spacing "
            f"{float(np.median(steps)):.6g} s, off the 1/fs grid from line {lines[i]}; set resample = true to "
            "interpolate linearly onto the 1/fs grid",
        )
    n = math.floor((time[-1] - time[0]) * fs * (1 + 1e-12)) + 1
    grid = time[0] + np.arange(n) * ts
    return np.interp(grid, time, r), spec | {"resample": True}


def _sampled(t: _Table, fs: float) -> tuple[Sampled, float, dict[str, Any]]:
    """A ``csv`` or ``samples`` reference, with its ``period`` (default: the whole record)."""
    if t.has("csv"):
        values, spec = _csv_samples(t, fs)
    else:
        if t.has("resample"):
            raise t.bad("resample", "applies to a two-column (t, r) csv")
        values = t.array("samples")
        if values.ndim != 1:
            raise t.bad("samples", "must be a flat array of numbers, one per sample 1/fs (m)")
        spec = {"samples": values.tolist()}
    if values.size < 2:
        key = "csv" if t.has("csv") else "samples"
        raise t.bad(key, f"a sampled reference needs at least 2 samples, got {values.size}")
    if t.has("period"):
        per = t.positive("period", unit="s")
        n_per = round(per * fs)
        if abs(per * fs - n_per) > 1e-6 * max(n_per, 1) or not 2 <= n_per <= values.size:
            raise t.bad(
                "period",
                f"must be a whole number of samples 1/fs between 2 and the record's {values.size} "
                f"(got {per * fs:.6g} samples at fs = {fs:g} Hz)",
            )
    else:
        n_per = values.size
    period = n_per / fs
    with t.constructing():
        sampled = Sampled(values)
    return sampled, period, spec | {"period": period}


def _signal(t: _Table, unit: str, fs: float, sampled: bool) -> tuple[Signal, float, dict[str, Any]]:
    """A sine, a multi-sine (``components``) or, if ``sampled``, a ``csv`` / ``samples`` record."""
    forms = ["amplitude and frequency_hz (or omega)", "components"] + (["csv"] if sampled else [])
    extra = ("csv", "samples", "period", "resample") if sampled else ()
    t.check_keys((*_SINE_KEYS, "components", *extra))
    sine_keys = [k for k in _SINE_KEYS if t.has(k)]
    used = [f for f, on in (("sine", sine_keys), ("components", t.has("components"))) if on]
    used += [f for f in ("csv", "samples") if t.has(f)]
    if not used:
        raise t.error(f"needs {', '.join(forms[:-1])}, or {forms[-1]}")
    if len(used) > 1:
        shown = [sine_keys[0] if f == "sine" else f for f in used]
        raise t.error(f"give one of {', '.join(forms)}; found {' and '.join(shown)}", shown[1])
    if used[0] in ("csv", "samples"):
        return _sampled(t, fs)
    for key in ("period", "resample"):
        if t.has(key):
            raise t.bad(key, "applies to a csv or samples reference only")
    if used[0] == "components":
        ms, parts = _components(t, unit)
        return ms, ms.period, {"components": parts}
    sine, spec = _sine(t, unit)
    return sine, sine.period, spec
