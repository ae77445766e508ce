"""A list of scenarios built column by column: the common case of :func:`~resetband.sweep.sweep_scenarios` (every
scenario on the base loop with a sine reference, keys among :data:`COLUMN_KEYS`) checked and wired per key over
all scenarios at once and per distinct value, instead of scenario by scenario. It builds the same plan as the
scenario-by-scenario path; anything it does not check as a whole (another key, a value of the wrong type, an
out-of-range number) is left to that path, which names the scenario and the parameter."""

from __future__ import annotations

import itertools
import operator
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidParameterError
from .scenario_index import distinct, first_appearance, zip_scenarios
from .signals import Sine
from .units import widest_band

if TYPE_CHECKING:
    from .loop import Loop
    from .sweep import _Plan

__all__ = ["COLUMN_KEYS", "columnar_plan"]

#: The keys the column-by-column path takes.
COLUMN_KEYS = frozenset(
    ("omega", "amplitude", "delta", "reset", "q", "noise_std", "seed", "duration", "periods", "settle")
)
_SINE = ("omega", "amplitude", "duration", "periods", "settle")
_NONE = type(None)
_INTS = (int, np.integer)
#: The float types a float64 holds exactly (np.float64 is a float; a long double is not among them).
_FLOATS = (float, np.float16, np.float32)


def _reals(column: list[Any], allow_none: bool) -> NDArray[np.float64] | None:
    """The column as floats (NaN for None), or None if a value is not a real number (bools are not), is a NaN or
    is not exactly a float64 (an integer from 2**53 on, a long double): the scenario-by-scenario path decides.
    Exact floats are equal where the values are, so factorizing them is factorizing the values."""
    types = set(map(type, column))
    if not all((t is not bool and issubclass(t, _INTS + _FLOATS)) or (allow_none and t is _NONE) for t in types):
        return None
    try:
        out = np.array(column, dtype=np.float64)
    except OverflowError:
        return None
    if any(issubclass(t, _INTS) for t in types) and np.any(np.abs(out) >= 2.0**53):
        return None
    nans = np.count_nonzero(np.isnan(out))
    return out if nans == 0 or (_NONE in types and nans == column.count(None)) else None


def _seeds(column: list[Any], default: int) -> tuple[list[int], NDArray[np.uint64]] | None:
    """``(seeds, as uint64)`` with None the loop's ``default``, or None unless every value is None or an integer
    (not a bool) in [0, 2**64)."""
    types = set(map(type, column))
    if types == {_NONE}:
        return [default] * len(column), np.full(len(column), default, dtype=np.uint64)
    if not all((t is not bool and issubclass(t, _INTS)) or t is _NONE for t in types):
        return None
    seeds = column if types == {int} else [default if s is None else int(s) for s in column]
    arr = np.array(seeds)  # object or float beyond the integer types' range
    if not (arr.dtype.kind == "u" or (arr.dtype.kind == "i" and arr.min() >= 0)):
        return None
    return seeds, arr.astype(np.uint64)


def columnar_plan(
    base: Loop, scenarios: Sequence[Mapping[str, Any]], keys: dict[str, None], defaults: tuple[Any, ...]
) -> tuple[_Plan, dict[str, Any]] | None:
    """The plan of the scenarios and the arrays :func:`~resetband.sweep.sweep_scenarios` needs, or None when the
    scenario-by-scenario path must build them (and name what is wrong).

    Parameters
    ----------
    base
        The base loop.
    scenarios
        The scenario mappings (plain dicts).
    keys
        Every key any scenario sets, in order of first appearance.
    defaults
        ``(periods, settle, duration)`` of the call.

    Returns
    -------
    tuple or None
        The plan and ``n_steps``, ``amp``, ``window_periods``, ``group``, ``structure``, ``effective`` (q,
        noise_std, seed), ``bands`` and ``columns`` (the coordinates of the other keys).
    """
    if not set(keys) <= COLUMN_KEYS or ("delta" in keys and "reset" in keys):
        return None
    n = len(scenarios)

    def column(k: str) -> list[Any]:
        if k not in keys:
            return [None] * n
        try:
            return list(map(operator.itemgetter(k), scenarios))
        except KeyError:
            return [sc.get(k) for sc in scenarios]

    def reals(k: str, allow_none: bool = True) -> NDArray[np.float64] | None:
        return np.full(n, np.nan) if allow_none and k not in keys else _reals(column(k), allow_none)

    sine = {k: column(k) for k in _SINE}
    numbers = {k: reals(k, k not in ("omega", "amplitude")) for k in _SINE}
    if any(x is None for x in numbers.values()):
        return None
    w, a, dur, per, sett = numbers.values()
    if not (np.all(w > 0) and np.all(a > 0) and np.all(np.isfinite(w)) and np.all(np.isfinite(a))):  # type: ignore[operator]
        return None
    with np.errstate(invalid="ignore"):
        ok = [np.isfinite(x) & (x > 0) for x in (dur, per)] + [np.isfinite(sett) & (sett >= 0)]  # type: ignore[operator, arg-type]
    if not all(np.all(o | np.isnan(x)) for o, x in zip(ok, (dur, per, sett), strict=True)):  # type: ignore[arg-type]
        return None
    seeds = _seeds(column("seed"), base.seed)
    noise, q = reals("noise_std"), reals("q")
    if seeds is None or noise is None or q is None:
        return None
    if not (np.all(np.isnan(noise) | ((noise >= 0) & np.isfinite(noise))) and
            np.all(np.isnan(q) | ((q > 0) & np.isfinite(q)))):  # fmt: skip
        return None
    has_q = np.zeros(n, dtype=bool)
    if "q" in keys:
        has_q = np.fromiter(map(operator.contains, scenarios, itertools.repeat("q")), bool, n)
    columns: dict[str, Any] = {k: x for k, x in numbers.items() if k in keys}
    law: list[Any] | NDArray[np.float64] | None
    if "reset" in keys:
        law = column("reset")
    else:
        law = reals("delta")
        if law is None or not np.all(np.isnan(law) | ((law >= 0) & np.isfinite(law))):
            return None
        columns["delta"] = law
    try:
        return _wire(base, keys, defaults, sine, numbers, q, has_q, law, noise, seeds, columns)  # type: ignore[arg-type]
    except (InvalidParameterError, OverflowError):  # the scenario-by-scenario path names the value
        return None


def _wire(
    base: Loop,
    keys: dict[str, None],
    defaults: tuple[Any, ...],
    sine: dict[str, list[Any]],
    numbers: dict[str, NDArray[np.float64]],
    q: NDArray[np.float64],
    has_q: NDArray[np.bool_],
    law: list[Any] | NDArray[np.float64],
    noise: NDArray[np.float64],
    seeds: tuple[list[int], NDArray[np.uint64]],
    columns: dict[str, Any],
) -> tuple[_Plan, dict[str, Any]]:
    """The plan from the checked columns: each distinct sensor, law and window wired once."""
    from .loop import divergence_bounds
    from .sweep import (
        _band_wires,
        _law_of,
        _loop_quantizer,
        _object_array,
        _options,
        _Plan,
        _quantizer_wire,
        _structure,
    )

    n = q.size
    plan = _Plan()
    li, lp = plan.loop(base)
    dist = plan.disturbance(lp)
    # Sensors: absent (the loop's), None (ideal) or a step.
    q_first, q_index = first_appearance(q, has_q)
    q_wires = [_quantizer_wire(lp, None if np.isnan(q[i]) else float(q[i])) if has_q[i] else _loop_quantizer(lp)
               for i in q_first.tolist()]  # fmt: skip
    # Laws: bands (None: the loop's law) or law objects (by identity).
    if isinstance(law, list):
        columns["reset"] = _object_array(law)
        laws, law_index = distinct(law, columns["reset"])
        schedules = [lp.reset.wire(lp) if x is None else _law_of("reset", x).wire(lp) for x in laws]
        plan._keep.extend(x for x in laws if x is not None)
        bands = np.array([widest_band(lp.reset if x is None else x) for x in laws], dtype=np.float64)
    else:
        law_first, law_index = first_appearance(law)
        bands = law[law_first]
        schedules = _band_wires(lp, np.nan_to_num(bands))
        for i in np.flatnonzero(np.isnan(bands)).tolist():  # None: one distinct value at most
            schedules[i], bands[i] = lp.reset.wire(lp), widest_band(lp.reset)
    # Windows and references.
    win_first, win_index = first_appearance(*numbers.values())
    p0, s0, d0 = defaults
    windows = []
    for i in win_first.tolist():
        wk, ak, dk, pk, sk = (sine[k][i] for k in _SINE)
        periods_i, settle_i, duration_i = _options(p0 if pk is None else pk, s0 if sk is None else sk,
                                                   d0 if dk is None else dk)  # fmt: skip
        windows.append(plan.window(lp, Sine(ak, wk), duration_i, periods_i, settle_i, (wk, ak)))
    wins = np.array([x[1:] for x in windows], dtype=np.float64)[win_index]  # n_steps, k0, bound, A, periods
    u_bound = divergence_bounds(lp, 0.0, lp.u_limit)[1]  # the loop's: u_limit is not a column
    refs, steps, starts, bounds = zip(*((x[0], x[1], x[2], (x[3], u_bound)) for x in windows), strict=True)
    nz = np.where(np.isnan(noise), lp.noise_std, noise)
    sd, sd_array = seeds
    one, own = np.zeros(n, dtype=np.intp), np.arange(n)  # every scenario the one value, or its own
    plan.scenarios = zip_scenarios(
        ([li], one),
        (q_wires, q_index),
        (nz.tolist(), own) if "noise_std" in keys else ([float(lp.noise_std)], one),
        (sd, own),
        (schedules, law_index),
        (refs, win_index),
        ([dist], one),
        (steps, win_index),
        (starts, win_index),
        (bounds, win_index),
        ([(lp.delay, lp.u_limit)], one),
    )
    q_step = np.array([np.nan if qw is None else qw[0] for qw in q_wires])[q_index]
    codes = np.array([[_structure(qw, 0.0), _structure(qw, 1.0)] for qw in q_wires])
    structure = codes[q_index, (nz > 0).astype(np.intp)] * 4096 + li
    return plan, {
        "n_steps": wins[:, 0].astype(np.int64),
        "amp": wins[:, 3],
        "window_periods": wins[:, 4],
        "group": np.zeros(n, dtype=np.int64),
        "structure": structure.astype(np.int64),
        "effective": {"q": q_step, "noise_std": nz, "seed": sd_array},
        "bands": bands[law_index],
        "columns": columns,
    }
