"""Loop-shaping filters in a config file: ``filters = [{notch = {...}}, {lowpass2 = {...}}, ...]`` under
``[controller]`` (after a given controller) or in ``design = {...}`` (counted by the design), each a
:mod:`resetband.filters` constructor with its keywords; frequencies in rad/s (``omega``, ``omega_pole``) or in Hz
(``omega_hz``, ``omega_pole_hz``; for the notch also ``omega_c_hz``, its centre)."""

from __future__ import annotations

import math
from typing import Any

from .config_reader import _Table
from .filters import Filter, lowpass, lowpass2, notch

__all__ = ["FILTER_KINDS", "filters_of"]

#: The filter kinds of a config, their keys (frequencies in rad/s; each also as ``<key>_hz``) and the required ones.
FILTER_KINDS: dict[str, tuple[Any, tuple[str, ...], tuple[str, ...]]] = {
    "notch": (notch, ("omega", "zeta_zero", "zeta_pole", "omega_pole"), ("omega", "zeta_zero", "zeta_pole")),
    "lowpass": (lowpass, ("omega",), ("omega",)),
    "lowpass2": (lowpass2, ("omega", "zeta"), ("omega", "zeta")),
}
_FREQUENCIES = ("omega", "omega_pole")


def _filter(t: _Table) -> tuple[Filter, dict[str, Any]]:
    if len(t.data) != 1 or next(iter(t.data)) not in FILTER_KINDS:
        raise t.error(f"a filter is one table named by its kind: {{notch = {{...}}}}, {{lowpass = {{...}}}} or "
                      f"{{lowpass2 = {{...}}}}; got the keys {', '.join(t.data) or 'none'}")  # fmt: skip
    kind = next(iter(t.data))
    fn, keys, required = FILTER_KINDS[kind]
    f = _Table(t.reader, f"{t.section}.{kind}", t.data[kind])
    aliases = {"omega_c_hz": "omega_hz"} if kind == "notch" else {}
    allowed = [*keys, *(f"{k}_hz" for k in keys if k in _FREQUENCIES), *aliases]
    f.check_keys(allowed)
    kwargs: dict[str, float] = {}
    for key in keys:
        names = [key] + ([f"{key}_hz"] if key in _FREQUENCIES else [])
        names += [a for a, b in aliases.items() if b == f"{key}_hz"]
        f.exclusive(*names)
        given = [n for n in names if f.has(n)]
        if not given:
            if key in required:
                raise f.missing([key], f"{kind}({', '.join(keys)}); frequencies in rad/s or as <name>_hz")
            continue
        name = given[0]
        if name == key and key not in _FREQUENCIES:
            kwargs[key] = float(f.number(name))
        else:
            value = float(f.positive(name, unit="rad/s" if name == key else "Hz"))
            kwargs[key] = value if name == key else 2 * math.pi * value
    with f.constructing():
        block = fn(**kwargs)
    return block, {kind: kwargs}


def filters_of(t: _Table, key: str = "filters") -> tuple[list[Filter], list[dict[str, Any]]]:
    """The filters of ``t[key]`` (an array of tables) and their spec (frequencies in rad/s)."""
    if not t.has(key):
        return [], []
    pairs = [_filter(item) for item in t.tables(key, "filters: {notch = {...}}, {lowpass = {...}}, {lowpass2 = {...}}")]
    return [p[0] for p in pairs], [p[1] for p in pairs]
