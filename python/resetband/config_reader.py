"""The reader of ``resetband tune`` config files: TOML tables whose every message names the file, the section
and the key, with did-you-mean for misspelt keys."""

from __future__ import annotations

import difflib
import json
import math
import re
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidParameterError

_MISSING = object()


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
                close = difflib.get_close_matches(key, allowed, n=1)
                hint = f"; did you mean '{close[0]}'?" if close else ""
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
            raise self.bad(key, f"unknown {what or key} (allowed: {', '.join(choices)})")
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
