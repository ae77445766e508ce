"""The configuration file of ``resetband tune CONFIG.toml``: a TOML description of the user's loop, read (stdlib
``tomllib``) and validated into a :class:`TuneConfig` that holds the built objects.

Schema (SI units; frequencies in rad/s unless the key ends in ``_hz``; [plant], [controller], [sampling],
[encoder] and [reference] are required)::

    name = "mass"                    # optional
    description = "..."              # optional

    [plant]                          # strictly proper: a transfer function ...
    num = [1.0]                      # descending powers of s
    den = [1.0, 0.0, 0.0]
    # ... or a state space: A = [[...], ...], B = [...], C = [...], D = 0.0 (optional, must be 0)
    # ... or a measured frequency response: frd = "stage_frf.csv" (inside this file's folder; columns freq_hz
    #     or omega, and re, im or mag, phase_deg or mag_db, phase_deg) with fit_order = 2, the order of the
    #     model fitted for simulation (resetband.fit), and optionally fit_range_hz = [lo, hi] (the points
    #     fitted), fit_integrators (poles at s = 0) and fit_relative_degree (default: from the data's slopes).
    #     The closed-form analysis uses the data, the simulations the fitted model.

    [controller]                     # one element with the paper's parameter names ...
    type = "cglp_pid"                # cglp_pid, cglp, cglp2, clegg, fore, sore, lead, lead2, pi, pi_ci, tf, ss
    K = 6.0954e5
    wi = 94.0                        # or wi_hz = 14.96 (every w* parameter has a *_hz variant, Hz)
    # ... or a chain in signal order: type = "chain", blocks = [{type = "fore", wr = 160.0, gamma = 0.5}, ...]
    # ... or a CgLp-PID designed for the plant (resetband.design_cglp_pid): design = {omega_c_hz = 150, pm = 40,
    #     gamma = 0} (omega_c in rad/s or omega_c_hz; optional cglp_phase (deg), wi_ratio = 0.1, wf_ratio = 10)
    # tf blocks: num, den; ss blocks: A, B, C, D (default 0), A_rho (default: no state resets)

    [sampling]
    fs = 10e3                        # Hz
    delay = 0                        # optional: computation delay in whole samples (0..64)

    [actuator]                       # optional: saturation, the plant receives clip(u, lo, hi)
    u_limit = 300.0                  # a magnitude U (lo, hi = -U, U) ... or u_limit = [lo, hi]

    [reset]                          # optional: the loop's reset law (default: zero crossing)
    law = "zero_crossing"            # zero_crossing, band (delta), hysteresis (delta_on, delta_off),
                                     # adaptive (kappa, window s, delta_min), none
    tau = 2e-3                       # optional: time regularization, minimum dwell (s)
    shaping = {num = [1e3], den = [1.0, 1e3]}   # optional: the law decides on C_s e_q
    observer = {process_std = 1.0}   # optional: decides on r - y_hat (Kalman; measurement_std default q/sqrt(12))

    [encoder]
    resolution = 10e-9               # q (m), or: range = 5e-3 with bits = 9 (q = range / 2**bits)
    mode = "round"                   # round, floor, ceil, trunc ("rounding" = round, "truncation" = floor)
    saturation = [-0.1, 0.1]         # optional (m)

    [noise]                          # optional
    std = 2e-9                       # Gaussian rms (m) in simulation
    max = 6e-9                       # amplitude margin (m) of the Lemma 2 band (default: sigmas * std)
    sigmas = 3.0                     # default 3
    seed = 0

    [reference]                      # a sine ...
    amplitude = 5e-3                 # m
    frequency_hz = 6.4               # or omega (rad/s); phase (rad) optional
    # ... or components = [{amplitude = ..., frequency_hz = ...}, ...]  (a multi-sine)
    # ... or csv = "ref.csv" (inside this file's folder: one column of samples at fs, or two columns t, r whose
    #        first row is taken as t = 0; resample = true interpolates t, r onto the 1/fs grid; period (s)
    #        defaults to the whole record, which is repeated for long runs; a file elsewhere is given
    #        explicitly: resetband tune CONFIG --csv FILE)
    # ... or samples = [...] (one per 1/fs, with an optional period)

    [disturbance]                    # optional, at the plant input (N): amplitude + frequency_hz or components

    [tuning]                         # optional
    safety_factor = 1.0              # k >= 1
    omega_s = 40.2                   # rad/s, Lemma 2 (default: the sine reference's omega)
    resets_per_period = 0            # budget of steady-state resets of the simulated search

Every error is a :class:`ConfigError` naming the file, the section and the key, e.g.
``examples/bad.toml: [encoder] bits = -3: must be an integer in [0, 62]``. Files are read only if they are
regular files (no devices or pipes) of at most 64 MiB (config) or 256 MiB (CSV); a UTF-8 byte-order mark is
skipped; the plant order is at most 8 and the controller order at most 16 (the core's limits), checked before
any matrix is built.
"""

from __future__ import annotations

import copy
import difflib
import inspect
import json
import math
import os
import re
import tomllib
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import bands, elements, search
from ._files import CONFIG_MAX_BYTES, CSV_MAX_BYTES, RefusedFileError, read_regular
from .design import CgLpPIDDesign, design_cglp_pid
from .errors import InvalidParameterError
from .fit import FitResult, fit
from .frd import FrequencyResponse
from .loop import MAX_CONTROLLER_ORDER, MAX_DELAY, MAX_PLANT_ORDER, Loop, TustinWarpingWarning
from .observer import kalman_observer
from .quantizer import Quantizer
from .reset import (
    AdaptiveBand,
    HysteresisBand,
    Law,
    NoReset,
    ObserverTrigger,
    ResetBand,
    Shaped,
    TimeRegularized,
    ZeroCrossing,
)
from .signals import MultiSine, Sampled, Signal, Sine, peak
from .systems import ResetSystem, StateSpace, as_reset_system, series, ss, tf
from .units import markdown_text

__all__ = [
    "BLOCK_TYPES",
    "CONTROLLER_TYPES",
    "ENCODER_MODES",
    "SECTIONS",
    "ConfigError",
    "TuneConfig",
    "load_config",
    "parse_config",
]

#: The element constructors of :mod:`resetband.elements`, by the ``type`` name of the config.
_ELEMENTS: dict[str, Callable[..., ResetSystem]] = {name: getattr(elements, name) for name in elements.__all__}
#: Block types of a ``type = "chain"`` controller: every element, a linear transfer function, a state space.
BLOCK_TYPES: tuple[str, ...] = (*sorted(_ELEMENTS), "tf", "ss")
#: Controller types: a block, or a chain of blocks.
CONTROLLER_TYPES: tuple[str, ...] = (*BLOCK_TYPES, "chain")
#: Encoder modes, with the aliases of the paper's words.
ENCODER_MODES: dict[str, str] = {
    "round": "round",
    "floor": "floor",
    "ceil": "ceil",
    "trunc": "trunc",
    "rounding": "round",
    "truncation": "floor",
}
#: The sections of a config file (plus the top-level strings ``name`` and ``description``).
SECTIONS: tuple[str, ...] = (
    "plant",
    "controller",
    "sampling",
    "actuator",
    "reset",
    "encoder",
    "noise",
    "reference",
    "disturbance",
    "tuning",
)
_REQUIRED = ("plant", "controller", "sampling", "encoder", "reference")
_TOP_KEYS = ("name", "description")
_HINTS = {
    "plant": "a transfer function num, den, a state space A, B, C or measured data frd with fit_order",
    "controller": f"type = one of {', '.join(CONTROLLER_TYPES)}, with its parameters",
    "sampling": "fs, the sampling rate in Hz",
    "encoder": "resolution (m), or range (m) and bits",
    "reference": "amplitude and frequency_hz (or omega), components, or csv",
}
_MISSING = object()
#: Most blocks of a ``type = "chain"`` controller.
MAX_CHAIN_BLOCKS = 64


class ConfigError(InvalidParameterError):
    """A config file is invalid: the message names the file, the section and the key, and says what is allowed.

    ``source`` is the file (or None), ``section`` the section (``"encoder"``, ``"controller.blocks[1]"``) and
    ``key`` the key, where known.
    """

    def __init__(self, message: str, source: str | None = None, section: str | None = None, key: str | None = None):
        super().__init__(message)
        self.source, self.section, self.key = source, section, key


# --- reading tables ---------------------------------------------------------------------------------------------
def _show(value: Any) -> str:
    """``value`` as written in TOML (shortened)."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = json.dumps(value)
    elif isinstance(value, list):
        text = "[" + ", ".join(_show(v) for v in value[:20]) + (", ...]" if len(value) > 20 else "]")
    elif isinstance(value, dict):
        text = "{" + ", ".join(f"{_key(k)} = {_show(v)}" for k, v in value.items()) + "}"
    else:
        text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _key(key: str) -> str:
    """A table key as written in TOML: bare, or quoted (escaping line breaks and other control characters)."""
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)


def _quoted(key: str) -> str:
    """A key in a message: ``'key'``, or JSON-quoted when it holds characters a bare key cannot."""
    return f"'{key}'" if _key(key) == key else _key(key)


def _kind(value: Any) -> str:
    """The TOML type name of ``value``."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return "a date or time"


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _is_finite(value: int | float) -> bool:
    """Whether a TOML number is a finite float (an integer of 400 digits is not)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _constructor_message(exc: InvalidParameterError) -> str:
    """A constructor's ``invalid NAME = VALUE: allowed`` as ``NAME = VALUE: allowed``."""
    text = str(exc)
    return text[len("invalid ") :] if text.startswith("invalid ") else text


class _Reader:
    """The file being read: its name for messages, the folder that relative paths start from (and that a CSV
    must lie in), and the CSV file given explicitly, which may lie anywhere."""

    def __init__(self, source: str | None, base_dir: Path, csv: Path | None = None) -> None:
        self.source, self.base_dir, self.csv = source, base_dir, csv

    def error(self, message: str, section: str | None = None, key: str | None = None) -> ConfigError:
        where = f"[{section}] " if section else ""
        prefix = f"{self.source}: " if self.source else ""
        return ConfigError(f"{prefix}{where}{message}", self.source, section, key)


def _did_you_mean(word: str, allowed: Iterable[str]) -> str:
    """``"; did you mean 'cglp_pid'?"`` for the closest of ``allowed`` (difflib), else ``""``."""
    close = difflib.get_close_matches(word, list(allowed), n=1)
    return f"; did you mean '{close[0]}'?" if close else ""


class _Table:
    """One table of the config: typed getters whose errors name the file, the section and the key."""

    def __init__(self, reader: _Reader, section: str, data: Any) -> None:
        self.reader, self.section = reader, section
        if not isinstance(data, dict):
            raise reader.error(f"must be a table, got {_kind(data)} {_show(data)}", section)
        self.data: dict[str, Any] = data

    # errors
    def error(self, message: str, key: str | None = None) -> ConfigError:
        return self.reader.error(message, self.section, key)

    def bad(self, key: str, message: str) -> ConfigError:
        return self.error(f"{key} = {_show(self.data[key])}: {message}", key)

    @contextmanager
    def constructing(self, context: str = "") -> Iterator[None]:
        """Re-raises a constructor's :class:`InvalidParameterError` as a :class:`ConfigError` of this table."""
        try:
            yield
        except ConfigError:
            raise
        except InvalidParameterError as exc:
            raise self.error(f"{context}{_constructor_message(exc)}") from exc

    # keys
    def has(self, key: str) -> bool:
        return key in self.data

    def check_keys(self, allowed: Iterable[str], listing: str | None = None) -> None:
        """Rejects the first key not in ``allowed`` (``listing``: how to show the allowed keys)."""
        allowed = list(allowed)
        for key in self.data:
            if key not in allowed:
                hint = _did_you_mean(key, allowed)
                raise self.error(f"unknown key {_quoted(key)} (allowed: {listing or ', '.join(allowed)}){hint}", key)

    def missing(self, keys: Iterable[str], what: str = "") -> ConfigError:
        keys = list(keys)
        names = ", ".join(f"'{k}'" for k in keys)
        return self.error(f"missing key{'s' if len(keys) > 1 else ''} {names}{f' ({what})' if what else ''}", keys[0])

    def exclusive(self, *keys: str) -> None:
        given = [k for k in keys if k in self.data]
        if len(given) > 1:
            raise self.error(f"give {' or '.join(keys)}, not {' and '.join(given)}", given[1])

    # values
    def raw(self, key: str, default: Any = _MISSING, what: str = "") -> Any:
        if key in self.data:
            return self.data[key]
        if default is _MISSING:
            raise self.missing([key], what)
        return default

    def number(
        self,
        key: str,
        default: Any = _MISSING,
        *,
        lo: float | None = None,
        strict: bool = False,
        unit: str = "",
        what: str = "",
    ) -> Any:
        """A finite number (int or float as written); ``lo``: lower bound (exclusive if ``strict``)."""
        if key not in self.data:
            return self.raw(key, default, what)
        value = self.data[key]
        units = f" ({unit})" if unit else ""
        if not _is_number(value):
            raise self.bad(key, f"must be a number{units}, got {_kind(value)}")
        if not _is_finite(value):
            raise self.bad(key, f"must be a finite number{units} (at most {np.finfo(float).max:.3g} in magnitude)")
        if lo is not None and (value <= lo if strict else value < lo):
            raise self.bad(key, f"must be a number {'>' if strict else '>='} {lo:g}{units}")
        return value

    def positive(self, key: str, default: Any = _MISSING, *, unit: str = "", what: str = "") -> Any:
        return self.number(key, default, lo=0.0, strict=True, unit=unit, what=what)

    def integer(self, key: str, default: Any = _MISSING, *, lo: int, hi: int) -> int:
        if key not in self.data:
            return self.raw(key, default)
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            raise self.bad(key, f"must be an integer in [{lo}, {hi}]")
        return value

    def string(self, key: str, default: Any = _MISSING, *, choices: Iterable[str] | None = None, what: str = "") -> Any:
        if key not in self.data:
            return self.raw(key, default)
        value = self.data[key]
        choices = list(choices) if choices is not None else None
        if not isinstance(value, str):
            allowed = f" ({', '.join(choices)})" if choices else ""
            raise self.bad(key, f"must be a string{allowed}, got {_kind(value)}")
        if choices is not None and value not in choices:
            raise self.bad(key, f"unknown {what or key} (allowed: {', '.join(choices)}){_did_you_mean(value, choices)}")
        return value

    def boolean(self, key: str, default: bool) -> bool:
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            raise self.bad(key, f"must be true or false, got {_kind(value)}")
        return value

    def array(self, key: str, default: Any = _MISSING, what: str = "") -> NDArray[np.float64]:
        """A number or a (nested) array of numbers, as a float array (shape checks are the constructor's)."""
        if key not in self.data:
            value = self.raw(key, default, what)
            return value if value is None else np.asarray(value, dtype=float)
        value = self.data[key]

        def leaves(v: Any) -> Iterator[Any]:
            if isinstance(v, list):
                for item in v:
                    yield from leaves(item)
            else:
                yield v

        for leaf in leaves(value):
            if not _is_number(leaf):
                raise self.bad(key, f"must be a number or an array of numbers, found {_kind(leaf)} {_show(leaf)}")
        try:
            arr = np.array(value, dtype=float)
        except OverflowError:
            raise self.bad(key, "all entries must be finite numbers") from None
        except ValueError as exc:
            raise self.bad(key, "must be a rectangular array of numbers (rows of equal length)") from exc
        if not np.all(np.isfinite(arr)):
            raise self.bad(key, "all entries must be finite numbers")
        return arr

    def tables(self, key: str, what: str) -> list[_Table]:
        """A non-empty array of tables (``[[section.key]]`` or ``key = [{...}, ...]``)."""
        value = self.data[key]
        if not isinstance(value, list) or not value:
            raise self.bad(key, f"must be a non-empty array of tables ({what})")
        out = []
        for i, item in enumerate(value):
            if not isinstance(item, dict):
                raise self.error(f"{key}[{i}] = {_show(item)}: must be a table ({what})", key)
            out.append(_Table(self.reader, f"{self.section}.{key}[{i}]", item))
        return out


# --- sections ---------------------------------------------------------------------------------------------------
def _degree(coefficients: NDArray[np.float64]) -> int:
    return np.trim_zeros(coefficients.reshape(-1), "f").size - 1


_FRD_KEYS = ("frd", "fit_order", "fit_range_hz", "fit_integrators", "fit_relative_degree")


@dataclass(frozen=True, eq=False)
class _Plant:
    """The plant of the config: the model the loop simulates and, for measured data, the data and its fit."""

    model: StateSpace
    spec: dict[str, Any]
    frd: FrequencyResponse | None = None
    fit: FitResult | None = None


def _inside(t: _Table, key: str, elsewhere: str = "") -> Path:
    """The file named by ``key``, which must resolve (symbolic links followed) inside the config file's folder
    (``elsewhere``: how to give a file elsewhere); whether it is a regular file is checked when it is read."""
    name = t.string(key)
    if "\0" in name:
        raise t.bad(key, "the path must not contain a NUL byte")
    base = t.reader.base_dir.resolve()
    path = (base / name).resolve()
    if not path.is_relative_to(base):
        raise t.bad(
            key, f"must be a file inside the config file's folder {base} (no '..' or paths elsewhere){elsewhere}"
        )
    if not path.exists():
        raise t.bad(key, f"file not found (looked for {path})")
    return path


def _measured_plant(t: _Table) -> _Plant:
    """``frd = "file.csv"`` with ``fit_order`` (and optionally the range and structure of the fit)."""
    t.check_keys(_FRD_KEYS)
    path = _inside(t, "frd")
    if not t.has("fit_order"):
        raise t.missing(["fit_order"], "the order of the model fitted to the data for simulation, e.g. fit_order = 2")
    order = t.integer("fit_order", lo=1, hi=40)
    with t.constructing("frd: "):
        data = FrequencyResponse.from_csv(path)
    spec: dict[str, Any] = {"frd": str(path), "fit_order": order}
    fitted = data
    if t.has("fit_range_hz"):
        value = t.data["fit_range_hz"]
        if not (isinstance(value, list) and len(value) == 2 and all(_is_number(v) for v in value)):
            raise t.bad("fit_range_hz", "must be [lo, hi], two numbers (Hz)")
        lo, hi = (float(v) for v in value)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise t.bad("fit_range_hz", "must be [lo, hi] with 0 < lo < hi (Hz)")
        keep = (data.freq_hz >= lo) & (data.freq_hz <= hi)
        if np.count_nonzero(keep) < 2:
            f0, f1 = data.freq_hz[0], data.freq_hz[-1]
            raise t.bad("fit_range_hz", f"keeps fewer than 2 of the measured points ({f0:.6g} .. {f1:.6g} Hz)")
        fitted = FrequencyResponse(data.omega[keep], data.response[keep], data.name)
        spec["fit_range_hz"] = [lo, hi]
    options: dict[str, Any] = {}
    for key, arg in (("fit_integrators", "integrators"), ("fit_relative_degree", "relative_degree")):
        if t.has(key):
            options[arg] = spec[key] = t.integer(key, lo=0 if arg == "integrators" else 1, hi=order)
    with t.constructing("fit: "):
        result = fit(fitted, order, **options)
    return _Plant(result.system, spec, data, result)


def _plant(t: _Table) -> _Plant:
    if t.has("frd"):
        return _measured_plant(t)
    tf_keys, ss_keys = ("num", "den"), ("A", "B", "C", "D")
    t.check_keys(
        tf_keys + ss_keys, "num, den (a transfer function), A, B, C, D (a state space) or frd, fit_order (data)"
    )
    given_tf = [k for k in tf_keys if t.has(k)]
    given_ss = [k for k in ss_keys if t.has(k)]
    if given_tf and given_ss:
        raise t.error(f"give a transfer function (num, den) or a state space (A, B, C, D), not {given_tf[0]} and "
                      f"{given_ss[0]}", given_ss[0])  # fmt: skip
    if given_tf or not given_ss:
        num, den = t.array("num", what="numerator, descending powers of s"), t.array("den", what="denominator")
        _check_order(t, "den", den.ndim == 1 and _degree(den), MAX_PLANT_ORDER, "plant")
        if num.ndim <= 1 and den.ndim <= 1 and np.any(num) and np.any(den) and _degree(num) >= _degree(den):
            raise t.bad(
                "num",
                f"the plant must be strictly proper for the loop: deg num = {_degree(num)} must be < deg den = "
                f"{_degree(den)}",
            )
        with t.constructing():
            plant = tf(t.data["num"], t.data["den"])
        if not np.any(num):
            raise t.bad("num", "the plant must not be zero")
        spec: dict[str, Any] = {"num": num.reshape(-1).tolist(), "den": den.reshape(-1).tolist()}
    else:
        abcd = _abcd(t, "a state space")
        _check_order(t, "A", abcd[0].shape[0] if abcd[0].ndim == 2 else 0, MAX_PLANT_ORDER, "plant")
        with t.constructing():
            plant = ss(*abcd)
        if plant.D != 0:
            raise t.bad("D", "the plant must be strictly proper for the loop (D = 0)")
        spec = {"A": plant.A.tolist(), "B": plant.B.tolist(), "C": plant.C.tolist(), "D": plant.D}
    if plant.order == 0:
        raise t.error("the plant needs at least one state (a static gain cannot be sampled in the loop)")
    return _Plant(plant, spec)


def _check_order(t: _Table, key: str, order: int, limit: int, what: str) -> None:
    """Refuses ``order`` (read off the coefficients or matrix of ``key``) above the core's ``limit``, before the
    state-space matrices are built."""
    if order > limit:
        raise t.error(f"{key}: the {what} has order {order}; the loop takes a {what} of order at most {limit}", key)


def _hz(name: str) -> str | None:
    """The ``*_hz`` variant of a frequency parameter (the elements' frequencies are named ``w...``)."""
    return f"{name}_hz" if name.startswith("w") else None


def _element(t: _Table, kind: str) -> tuple[ResetSystem, dict[str, Any]]:
    """A block of one of the elements' constructors, with the paper's parameter names."""
    fn = _ELEMENTS[kind]
    params = inspect.signature(fn).parameters
    allowed = ["type"]
    for name in params:
        allowed += [name] + ([h] if (h := _hz(name)) else [])
    freqs = [n for n in params if _hz(n)]
    listing = ", ".join(["type", *params])
    if freqs:
        listing += f"; {', '.join(freqs)} in rad/s or as {freqs[0]}_hz, ... in Hz"
    t.check_keys(allowed, listing)
    kwargs: dict[str, Any] = {}
    missing = []
    for name, p in params.items():
        hz = _hz(name)
        if hz is not None:
            t.exclusive(name, hz)
            if t.has(hz):
                kwargs[name] = 2 * math.pi * t.positive(hz, unit="Hz")
                continue
            if t.has(name):
                kwargs[name] = t.positive(name, unit="rad/s")
                continue
        elif t.has(name):
            kwargs[name] = t.number(name)
            continue
        if p.default is inspect.Parameter.empty:
            missing.append(name)
        elif p.default is not None:
            kwargs[name] = p.default
    if missing:
        raise t.missing(missing, f"{kind}({', '.join(params)}); frequencies in rad/s or as <name>_hz")
    with t.constructing():
        block = fn(**kwargs)
    return block, {"type": kind, **kwargs}


def _abcd(t: _Table, what: str) -> tuple[NDArray[np.float64], ...]:
    """The arrays ``A, B, C`` and ``D`` (default 0) of a state-space table."""
    missing = [k for k in ("A", "B", "C") if not t.has(k)]
    if missing:
        raise t.missing(missing, f"{what} needs A, B and C")
    return t.array("A"), t.array("B"), t.array("C"), t.array("D", 0.0)


def _linear_block(t: _Table, kind: str) -> tuple[ResetSystem, dict[str, Any]]:
    """A ``tf`` (num, den) or ``ss`` (A, B, C, D, A_rho) block."""
    if kind == "tf":
        t.check_keys(("type", "num", "den"))
        num, den = t.array("num", what="numerator, descending powers of s"), t.array("den", what="denominator")
        _check_order(t, "den", den.ndim == 1 and _degree(den), MAX_CONTROLLER_ORDER, "controller")
        with t.constructing():
            block = as_reset_system(tf(t.data["num"], t.data["den"]))
        return block, {"type": "tf", "num": num.reshape(-1).tolist(), "den": den.reshape(-1).tolist()}
    t.check_keys(("type", "A", "B", "C", "D", "A_rho"))
    abcd = _abcd(t, "an ss block")
    _check_order(t, "A", abcd[0].shape[0] if abcd[0].ndim == 2 else 0, MAX_CONTROLLER_ORDER, "controller")
    with t.constructing():
        base = ss(*abcd)
        rho = t.array("A_rho", np.ones(base.order))
        block = ResetSystem(base.A, base.B, base.C, base.D, rho)
    spec = {"type": "ss", "A": block.A.tolist(), "B": block.B.tolist(), "C": block.C.tolist(), "D": block.D}
    return block, spec | {"A_rho": block.A_rho.tolist()}


def _block(t: _Table, types: tuple[str, ...], what: str) -> tuple[ResetSystem, dict[str, Any]]:
    if not t.has("type"):
        raise t.missing(["type"], f"one of {', '.join(types)}")
    kind = t.string("type", what=f"{what} type", choices=types)
    if kind in _ELEMENTS:
        return _element(t, kind)
    return _linear_block(t, kind)


_DESIGN_KEYS = ("omega_c", "omega_c_hz", "pm", "gamma", "cglp_phase", "wi_ratio", "wf_ratio")


def _designed(t: _Table, plant: StateSpace | FrequencyResponse) -> tuple[ResetSystem, dict[str, Any], CgLpPIDDesign]:
    """``design = {omega_c_hz = ..., pm = ..., gamma = ...}``: the CgLp-PID of :func:`design_cglp_pid` for the
    plant, instead of its parameters."""
    for key in t.data:
        if key not in ("type", "design"):
            raise t.error(f"{key}: give the controller's parameters or design = {{...}}, not both", key)
    if t.has("type") and t.data["type"] != "cglp_pid":
        raise t.bad("type", 'design = {...} designs a CgLp-PID: leave type out or give type = "cglp_pid"')
    d = _Table(t.reader, "controller.design", t.data["design"])
    d.check_keys(_DESIGN_KEYS)
    d.exclusive("omega_c", "omega_c_hz")
    if d.has("omega_c_hz"):
        omega_c = 2 * math.pi * d.positive("omega_c_hz", unit="Hz")
    elif d.has("omega_c"):
        omega_c = d.positive("omega_c", unit="rad/s")
    else:
        raise d.missing(["omega_c_hz"], "or omega_c in rad/s: the target crossover of the describing-function loop")
    pm = d.positive("pm", unit="deg", what="the target phase margin in deg")
    kwargs = {
        "gamma": d.number("gamma", 0.0),
        "cglp_phase": d.number("cglp_phase", None, unit="deg"),
        "wi_ratio": d.positive("wi_ratio", 0.1),
        "wf_ratio": d.positive("wf_ratio", 10.0),
    }
    with d.constructing():
        design = design_cglp_pid(plant, float(omega_c), float(pm), **kwargs)
    spec = {"omega_c": float(omega_c), "pm": float(pm), **{k: v for k, v in kwargs.items() if v is not None}}
    return design.controller, {"type": "cglp_pid", "design": spec}, design


def _controller(t: _Table) -> tuple[ResetSystem, dict[str, Any]]:
    if t.data.get("type") != "chain":
        return _block(t, CONTROLLER_TYPES, "controller")
    t.check_keys(("type", "blocks"))
    if not t.has("blocks"):
        raise t.missing(["blocks"], 'the chain\'s blocks in signal order: blocks = [{type = "fore", ...}, ...]')
    tables = t.tables("blocks", f"blocks of types {', '.join(BLOCK_TYPES)}")
    if len(tables) > MAX_CHAIN_BLOCKS:
        raise t.error(f"blocks: {len(tables)} blocks; a chain takes at most {MAX_CHAIN_BLOCKS}", "blocks")
    parts, order = [], 0
    for b in tables:
        parts.append(_block(b, BLOCK_TYPES, "block"))
        order += parts[-1][0].order
        if order > MAX_CONTROLLER_ORDER:
            raise t.error(
                f"blocks: the chain's order reaches {order} at {b.section}; the loop takes a controller of order at "
                f"most {MAX_CONTROLLER_ORDER}",
                "blocks",
            )
    with t.constructing():
        chain = series(*(p[0] for p in parts))
    return chain, {"type": "chain", "blocks": [p[1] for p in parts]}


def _u_limit_of(t: _Table) -> tuple[float, float] | None:
    """``[actuator] u_limit``: a magnitude ``U > 0`` or a pair ``[lo, hi]`` with ``lo < hi``."""
    if not t.has("u_limit"):
        return None
    value = t.data["u_limit"]
    if isinstance(value, list):
        if len(value) != 2 or not all(_is_number(v) and math.isfinite(v) for v in value) or not value[0] < value[1]:
            raise t.bad("u_limit", "must be a magnitude U > 0 or a pair [lo, hi] of finite numbers with lo < hi")
        return (float(value[0]), float(value[1]))
    u = float(t.positive("u_limit", what="the actuator limit"))
    return (-u, u)


#: The parameters of each ``[reset] law``.
RESET_LAWS: dict[str, tuple[str, ...]] = {
    "zero_crossing": (),
    "band": ("delta",),
    "hysteresis": ("delta_on", "delta_off"),
    "adaptive": ("kappa", "window", "delta_min"),
    "none": (),
}


def _reset(t: _Table, plant: StateSpace, fs: float) -> tuple[Law, dict[str, Any]]:
    """``[reset]``: a law of :data:`RESET_LAWS`, optionally time-regularized (``tau``), shaped (``shaping``, a
    ``num``/``den`` filter) or observer-based (``observer``, a Kalman observer of the plant model)."""
    params = {k for v in RESET_LAWS.values() for k in v}
    t.check_keys(("law", "tau", "shaping", "observer", *sorted(params)))
    kind = t.string("law", "zero_crossing", choices=RESET_LAWS)
    for key in sorted(params - set(RESET_LAWS[kind])):
        if t.has(key):
            raise t.bad(key, f"is not a parameter of law = {kind!r} (its parameters: {', '.join(RESET_LAWS[kind])})")
    values = {k: float(t.number(k, 0.0 if k == "delta_min" else _MISSING, lo=0.0)) for k in RESET_LAWS[kind]}
    spec: dict[str, Any] = {"law": kind, **values}
    with t.constructing():
        law: Law = {
            "zero_crossing": lambda: ZeroCrossing(),
            "band": lambda: ResetBand(values["delta"]),
            "hysteresis": lambda: HysteresisBand(values["delta_on"], values["delta_off"]),
            "adaptive": lambda: AdaptiveBand(values["kappa"], values["window"], values["delta_min"]),
            "none": lambda: NoReset(),
        }[kind]()
    if t.has("shaping") and t.has("observer"):
        raise t.bad("observer", "a law decides on a shaped or an observed error, not both: give shaping or observer")
    if t.has("shaping"):
        f = _Table(t.reader, f"{t.section}.shaping", t.data["shaping"])
        f.check_keys(("num", "den"))
        num, den = f.array("num", what="numerator, descending powers of s"), f.array("den", what="denominator")
        with f.constructing():
            law = Shaped(law, tf(f.data["num"], f.data["den"]))
        spec["shaping"] = {"num": num.reshape(-1).tolist(), "den": den.reshape(-1).tolist()}
    if t.has("observer"):
        o = _Table(t.reader, f"{t.section}.observer", t.data["observer"])
        o.check_keys(("process_std", "measurement_std"))
        std = o.positive("process_std", what="the force noise of the Kalman observer")
        meas = o.positive("measurement_std", None, unit="m")
        with o.constructing():
            law = ObserverTrigger(law, kalman_observer(plant, fs, float(std), None if meas is None else float(meas)))
        spec["observer"] = {"process_std": float(std)} | ({} if meas is None else {"measurement_std": float(meas)})
    if t.has("tau"):
        tau = float(t.number("tau", lo=0.0, unit="s"))
        with t.constructing():
            law = TimeRegularized(law, tau)
        spec["tau"] = tau
    return law, spec


def _encoder(t: _Table) -> tuple[Quantizer, dict[str, Any]]:
    t.check_keys(("resolution", "range", "bits", "mode", "saturation"))
    if t.has("resolution") and (t.has("range") or t.has("bits")):
        raise t.error("give resolution (m), or range (m) and bits, not both", "range" if t.has("range") else "bits")
    mode_name = t.string("mode", "round", choices=ENCODER_MODES, what="encoder mode")
    mode = ENCODER_MODES[mode_name]
    saturation = None
    if t.has("saturation"):
        value = t.data["saturation"]
        if not (isinstance(value, list) and len(value) == 2 and all(_is_number(v) for v in value)):
            raise t.bad("saturation", "must be [lo, hi], two numbers (m)")
        if not all(_is_finite(v) for v in value) or not value[0] < value[1]:
            raise t.bad("saturation", "must be [lo, hi] with finite lo < hi (m)")
        saturation = (float(value[0]), float(value[1]))
    if t.has("resolution"):
        q = t.positive("resolution", unit="m")
        with t.constructing():
            quantizer = Quantizer(float(q), mode, saturation)  # type: ignore[arg-type]
    elif t.has("range") or t.has("bits"):
        if not (t.has("range") and t.has("bits")):
            raise t.missing(["bits" if t.has("range") else "range"], "q = range / 2**bits")
        r, bits = t.positive("range", unit="m"), t.integer("bits", lo=0, hi=62)
        with t.constructing():
            quantizer = Quantizer.from_range(r, bits, mode, saturation)  # type: ignore[arg-type]
    else:
        raise t.missing(["resolution"], "the encoder step q in m, or range (m) with bits")
    spec: dict[str, Any] = {"resolution": quantizer.q, "mode": quantizer.mode}
    if saturation is not None:
        spec["saturation"] = list(saturation)
    return quantizer, spec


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


# --- the config -------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class TuneConfig:
    """A validated ``resetband tune`` config: the loop, the reference and the tuning settings.

    Attributes
    ----------
    loop
        The :class:`~resetband.Loop` (plant, controller, ``fs``, quantizer, noise std and seed, disturbance) with
        zero-crossing resets; the tuning replaces the reset law.
    reference
        A :class:`~resetband.Sine`, :class:`~resetband.MultiSine` or :class:`~resetband.Sampled` (CSV or inline
        samples at ``fs``; repeated with ``period`` by :meth:`simulation_reference`).
    period
        The reference's period (s): ``2 pi / omega`` of a sine, the slowest component's of a multi-sine, the
        ``period`` (default: the whole record) of samples.
    safety_factor
        ``k >= 1`` of ``delta_robust = k delta``.
    noise_max
        Noise amplitude margin (m) added to the Lemma 2 band; None: ``noise_sigmas * loop.noise_std``.
    omega_s
        The Lemma 2 frequency (rad/s) of a sine reference (default its omega); None for the other references.
    resets_per_period
        The budget of steady-state resets per period of the simulated search.
    spec
        The config in canonical form (SI units, rad/s, defaults filled): ``parse_config(cfg.to_dict(), ".")``
        builds the same config.
    design
        The :class:`~resetband.design.CgLpPIDDesign` of a ``[controller] design = {...}``, else None.
    frd, fit
        For a measured plant (``[plant] frd``): the data and the :func:`~resetband.fit` result whose ``system``
        is ``loop.plant``; None otherwise.
    """

    loop: Loop
    reference: Signal
    period: float
    safety_factor: float = 1.0
    noise_max: float | None = None
    noise_sigmas: float = 3.0
    omega_s: float | None = None
    resets_per_period: float = 0.0
    name: str = ""
    description: str = ""
    source: str | None = None
    spec: dict[str, Any] = field(default_factory=dict, repr=False)
    design: CgLpPIDDesign | None = field(default=None, repr=False)
    frd: FrequencyResponse | None = None
    fit: FitResult | None = None

    @property
    def plant(self) -> StateSpace | FrequencyResponse:
        """The plant of the closed-form analysis: the measured data if given, else the loop's model."""
        return self.frd if self.frd is not None else self.loop.plant

    @property
    def q(self) -> float:
        """The encoder's quantization step (m)."""
        return self.loop.quantizer.q if self.loop.quantizer is not None else 0.0

    @property
    def fs(self) -> float:
        """The sampling rate (Hz)."""
        return self.loop.fs

    @property
    def amplitude(self) -> float:
        """``|R|``: a sine's amplitude, else the peak of the reference (m)."""
        ref = self.reference
        return abs(ref.amplitude) if isinstance(ref, Sine) else peak(ref)

    def _noise(self) -> dict[str, Any]:
        if self.noise_max is not None:
            return {"noise_peak": self.noise_max}
        if self.loop.noise_std > 0:
            return {"noise_rms": self.loop.noise_std, "noise_sigmas": self.noise_sigmas}
        return {}

    def lemma2(self, plant: Any = None) -> bands.DeltaRule:
        """The closed-form reset band of this config, eq. (bdelta_S) with the paper's margins:

        ``delta = k (sum_i |S_BLS(j omega_i)| |R_i| + q/2 + n_max + sum_j |P S_BLS(j omega_j)| |d_j|)``

        A sine reference gives :func:`~resetband.bands.delta_lemma2` at ``omega_s``; a multi-sine or samples give
        :func:`~resetband.bands.delta_multisine` over their components. ``n_max`` is ``noise_max``, else
        ``noise_sigmas`` times the noise std. ``plant`` defaults to :attr:`plant` (the measured data, if any);
        pass ``cfg.loop.plant`` for the fitted model.
        """
        p, c = (self.plant if plant is None else plant), self.loop.controller
        common: dict[str, Any] = {"disturbance": self.loop.disturbance, "fs": self.fs, **self._noise()}
        if isinstance(self.reference, Sine):
            assert self.omega_s is not None
            return bands.delta_lemma2(
                p, c, abs(self.reference.amplitude), self.omega_s, self.q, self.safety_factor, **common
            )
        period = self.period if isinstance(self.reference, Sampled) else None
        return bands.delta_multisine(p, c, self.reference, self.q, self.safety_factor, period=period, **common)

    def simulation_reference(self, duration: float) -> Signal:
        """The reference for a run of ``duration`` s: a sine or multi-sine as is; samples repeated with their
        period (the last ``period`` of the record) until they cover ``ceil(duration fs) + 1`` samples."""
        ref = self.reference
        if not isinstance(ref, Sampled):
            return ref
        n = math.ceil(duration * self.fs) + 1
        values = ref.values
        if n <= values.size:
            return ref
        n_per = round(self.period * self.fs)
        k = np.arange(values.size, n)
        tail = values[values.size - n_per + (k - values.size) % n_per]
        return Sampled(np.concatenate([values, tail]))

    def tune_duration(self, **kwargs: Any) -> float:
        """The longest run (s) :func:`~resetband.search.tune_delta` makes with these keyword arguments: the
        switched starts' ``switch_time + settle`` plus the longer of the search and verification windows."""
        defaults = inspect.signature(search.tune_delta).parameters
        per = kwargs.get("period") or self.period
        periods = kwargs.get("periods", defaults["periods"].default)
        verify = kwargs.get("verify_periods") or 2 * periods
        settle = kwargs.get("settle") or max(1.0, 20 * per)
        switch = kwargs.get("switch_time") or settle
        return switch + settle + max(periods, verify) * per

    def tune(self, **kwargs: Any) -> search.TuneResult:
        """The simulation-verified band of :func:`~resetband.search.tune_delta` for this loop and reference, with
        this config's ``resets_per_period`` (and ``period`` of samples, repeated to cover every run); keyword
        arguments go to ``tune_delta``. The safety factor is not applied: ``safety_factor * result.delta`` is the
        robust band."""
        kwargs.setdefault("resets_per_period", self.resets_per_period)
        ref = self.reference
        if isinstance(ref, Sampled):
            kwargs.setdefault("period", self.period)
            ref = self.simulation_reference(self.tune_duration(**kwargs))
        return search.tune_delta(self.loop, ref, **kwargs)

    def to_dict(self) -> dict[str, Any]:
        """The config in canonical form (a copy of ``spec``; TOML- and JSON-serializable)."""
        return copy.deepcopy(self.spec)

    def summary(self, markdown: bool = False) -> str:
        """A few lines describing the loop, the encoder, the reference and the tuning settings; ``markdown``: with
        the user's text (name, description) escaped for a markdown report (:func:`~resetband.units.markdown_text`)."""
        lp = self.loop
        q = lp.quantizer
        ref = self.reference
        if isinstance(ref, Sine):
            r = f"sine {ref.amplitude:.4g} m at {ref.omega / 2 / math.pi:.4g} Hz"
        elif isinstance(ref, MultiSine):
            r = f"{len(ref.components)} sines, " + ", ".join(
                f"{c.amplitude:.4g} m at {c.omega / 2 / math.pi:.4g} Hz" for c in ref.components
            )
        else:
            r = f"{ref.values.size} samples at fs, period {self.period:.6g} s"
        plant = f"order {lp.plant.order}"
        if self.frd is not None and self.fit is not None:
            plant = (
                f"measured, {len(self.frd)} points {self.frd.freq_hz[0]:.4g} .. {self.frd.freq_hz[-1]:.4g} Hz; "
                f"simulated on a fit of order {lp.plant.order} (error max {self.fit.max_error_db:.3g} dB, "
                f"{self.fit.max_error_deg:.3g} deg)"
            )
        title = f"{self.name or self.source or 'config'}{f': {self.description}' if self.description else ''}"
        lines = [
            markdown_text(title) if markdown else title,
            f"  plant: {plant}; controller: order {lp.controller.order}, "
            f"{int(np.count_nonzero(lp.controller.resetting))} resetting state(s); fs = {lp.fs:g} Hz",
            f"  encoder: q = {q.q:.6g} m ({q.mode})" if q is not None else "  encoder: none",
            f"  reference: {r}",
            f"  noise std {lp.noise_std:g} m (seed {lp.seed})"
            + (f", margin {self.noise_max:g} m" if self.noise_max is not None else ""),
            *([f"  designed: {_design_line(self.design)}"] if self.design is not None else []),
            f"  tuning: k = {self.safety_factor:g}, resets per period <= {self.resets_per_period:g}"
            + (f", omega_s = {self.omega_s:.6g} rad/s" if self.omega_s is not None else ""),
        ]
        return "\n".join(lines)


def _design_line(d: CgLpPIDDesign) -> str:
    """The designed CgLp-PID's targets and parameters on one line."""
    params = ", ".join(f"{k} = {v:.6g}" for k, v in d.params.items())
    return f"CgLp-PID for {d.omega_c / (2 * math.pi):.5g} Hz, {d.pm:g} deg phase margin (DF loop): {params}"


def parse_config(
    data: Mapping[str, Any],
    base_dir: str | Path = ".",
    *,
    source: str | None = None,
    csv: str | os.PathLike[str] | None = None,
) -> TuneConfig:
    """A :class:`TuneConfig` from a parsed TOML document (see the module docstring for the schema).

    Parameters
    ----------
    data
        The document, as ``tomllib.load`` gives it.
    base_dir
        The folder that relative paths (``[reference] csv``) start from, and that a ``csv`` named in ``data``
        must lie in.
    source
        The file's name, which prefixes every error message.
    csv
        A CSV file given explicitly (``resetband tune --csv``), read wherever it lies: it becomes
        ``[reference] csv`` (the section may then be omitted).

    Raises
    ------
    ConfigError
        With one message naming the section and the key and what is allowed.
    """
    reader = _Reader(source, Path(base_dir), None if csv is None else Path(csv))
    if not isinstance(data, Mapping):
        raise reader.error(f"the config must be a TOML table, got {type(data).__name__}")
    doc = dict(data)
    if csv is not None:
        ref = doc.get("reference", {})
        doc["reference"] = {**ref, "csv": os.fspath(csv)} if isinstance(ref, Mapping) else ref
    try:
        return _parse(reader, doc)
    except RecursionError:
        raise reader.error("the document is nested too deeply") from None


def _parse(reader: _Reader, doc: dict[str, Any]) -> TuneConfig:
    source = reader.source
    for key, value in doc.items():
        if key in SECTIONS or key in _TOP_KEYS:
            continue
        allowed = f"sections {', '.join(f'[{s}]' for s in SECTIONS)}; top-level keys {', '.join(_TOP_KEYS)}"
        hint = _did_you_mean(key, SECTIONS + _TOP_KEYS)
        what = f"section [{_key(key)}]" if isinstance(value, dict) else f"top-level key {_quoted(key)}"
        raise reader.error(f"unknown {what} (allowed: {allowed}){hint}", key=key)
    missing = [s for s in _REQUIRED if s not in doc]
    if missing:
        raise reader.error(
            f"missing section{'s' if len(missing) > 1 else ''} " + "; ".join(f"[{s}] ({_HINTS[s]})" for s in missing),
            key=missing[0],
        )
    top = _Table(reader, "", doc)
    name = top.string("name", "")
    description = top.string("description", "")
    spec: dict[str, Any] = {}
    if name:
        spec["name"] = name
    if description:
        spec["description"] = description

    sampling = _Table(reader, "sampling", doc["sampling"])
    sampling.check_keys(("fs", "delay"))
    fs = float(sampling.positive("fs", unit="Hz", what="the sampling rate in Hz"))
    delay = sampling.integer("delay", 0, lo=0, hi=MAX_DELAY)
    actuator = _Table(reader, "actuator", doc.get("actuator", {}))
    actuator.check_keys(("u_limit",))
    u_limit = _u_limit_of(actuator)
    plant = _plant(_Table(reader, "plant", doc["plant"]))
    spec["plant"] = plant.spec
    controller_table = _Table(reader, "controller", doc["controller"])
    design = None
    if controller_table.has("design"):  # designed on the measured data if given, else on the model
        designed_on = plant.frd if plant.frd is not None else plant.model
        controller, spec["controller"], design = _designed(controller_table, designed_on)
    else:
        controller, spec["controller"] = _controller(controller_table)
    spec["sampling"] = {"fs": fs} | ({"delay": delay} if delay else {})
    if u_limit is not None:
        spec["actuator"] = {"u_limit": list(u_limit)}
    quantizer, spec["encoder"] = _encoder(_Table(reader, "encoder", doc["encoder"]))
    reset: Law = ZeroCrossing()
    if "reset" in doc:
        reset, spec["reset"] = _reset(_Table(reader, "reset", doc["reset"]), plant.model, fs)

    noise = _Table(reader, "noise", doc.get("noise", {}))
    noise.check_keys(("std", "max", "sigmas", "seed"))
    std = float(noise.number("std", 0.0, lo=0.0, unit="m"))
    noise_max = noise.number("max", None, lo=0.0, unit="m")
    noise_max = None if noise_max is None else float(noise_max)
    sigmas = float(noise.positive("sigmas", 3.0))
    seed = noise.integer("seed", 0, lo=0, hi=2**63 - 1)
    spec["noise"] = {"std": std, "sigmas": sigmas, "seed": seed} | ({} if noise_max is None else {"max": noise_max})

    ref_table = _Table(reader, "reference", doc["reference"])
    reference, period, spec["reference"] = _signal(ref_table, "m", fs, sampled=True)
    disturbance = None
    if "disturbance" in doc:
        disturbance, _, spec["disturbance"] = _signal(
            _Table(reader, "disturbance", doc["disturbance"]), "N", fs, sampled=False
        )

    tune = _Table(reader, "tuning", doc.get("tuning", {}))
    tune.check_keys(("safety_factor", "omega_s", "resets_per_period"))
    k = float(tune.number("safety_factor", 1.0, lo=1.0))
    omega_s = tune.positive("omega_s", None, unit="rad/s")
    if omega_s is not None and not isinstance(reference, Sine):
        raise tune.bad(
            "omega_s", "applies to a sine reference; a multi-sine or sampled reference is tuned over its components"
        )
    if isinstance(reference, Sine):
        omega_s = reference.omega if omega_s is None else float(omega_s)
    budget = float(tune.number("resets_per_period", 0.0, lo=0.0))
    spec["tuning"] = {"safety_factor": k, "resets_per_period": budget} | (
        {} if omega_s is None else {"omega_s": omega_s}
    )

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            loop = Loop(
                plant.model,
                controller,
                fs,
                quantizer,
                noise_std=std,
                seed=seed,
                disturbance=disturbance,
                delay=delay,
                u_limit=u_limit,
                reset=reset,
            )
    except InvalidParameterError as exc:
        raise reader.error(_constructor_message(exc)) from exc
    for w in caught:
        where = "[controller] " if issubclass(w.category, TustinWarpingWarning) else ""
        warnings.warn(f"{f'{source}: ' if source else ''}{where}{w.message}", w.category, stacklevel=3)
    return TuneConfig(
        loop=loop,
        reference=reference,
        period=period,
        safety_factor=k,
        noise_max=noise_max,
        noise_sigmas=sigmas,
        omega_s=omega_s,
        resets_per_period=budget,
        name=name,
        description=description,
        source=source,
        spec=spec,
        design=design,
        frd=plant.frd,
        fit=plant.fit,
    )


def load_config(path: str | Path, *, csv: str | os.PathLike[str] | None = None) -> TuneConfig:
    """Reads and validates a ``resetband tune`` config file (TOML; see the module docstring for the schema).

    Relative paths in the file start from the file's folder, and a ``[reference] csv`` must lie in it; ``csv``
    gives a CSV file explicitly, wherever it lies (see :func:`parse_config`). The file must be a regular file
    (not a device or a pipe) of at most 64 MiB, UTF-8 (a byte-order mark is skipped). Raises
    :class:`ConfigError` (a :class:`~resetband.InvalidParameterError`) with one message naming the file, the
    section and the key.
    """
    source = os.fspath(path)
    if "\0" in source:
        raise ConfigError(f"{source!r}: the path must not contain a NUL byte", source)
    try:
        data = tomllib.loads(read_regular(source, CONFIG_MAX_BYTES).decode("utf-8-sig"))
    except FileNotFoundError as exc:
        raise ConfigError(f"{source}: no such config file", source) from exc
    except RefusedFileError as exc:
        raise ConfigError(f"{source}: the config file {exc}", source) from None
    except OSError as exc:
        raise ConfigError(f"{source}: cannot read the config file: {exc.strerror or exc}", source) from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{source}: the config file is not UTF-8 text: {exc.reason}", source) from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: TOML syntax error: {exc}", source) from exc
    except RecursionError:
        raise ConfigError(f"{source}: TOML syntax error: arrays or tables nested too deeply", source) from None
    except ValueError as exc:  # an integer of more than 4300 digits
        raise ConfigError(f"{source}: TOML syntax error: {exc}", source) from None
    return parse_config(data, Path(source).parent, source=source, csv=csv)
