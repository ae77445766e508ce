"""A list of scenarios built column by column: the common case of :func:`~resetband.sweep.sweep_scenarios` (every
scenario on the base loop with a sine reference, keys among :data:`COLUMN_KEYS`) checked and wired per key over
all scenarios at once and per distinct value, instead of scenario by scenario. It builds the same plan as the
scenario-by-scenario path; anything it does not check as a whole (another key, a value of the wrong type, an
out-of-range number) is left to that path, which names the scenario and the parameter."""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidParameterError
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
_ABSENT = object()
_REAL = (int, float, np.integer, np.floating)


def _reals(column: list[Any], allow_none: bool) -> NDArray[np.float64] | None:
    """The column as floats (NaN for None), or None if any value is not a real number (bools are not) or is a NaN
    (the scenario-by-scenario path names it)."""
    types = set(map(type, column))
    if not all((t is not bool and issubclass(t, _REAL)) or (allow_none and t is type(None)) for t in types):
        return None
    try:
        out = np.array(column, dtype=np.float64)
    except OverflowError:  # an integer beyond float range: the scenario-by-scenario path names it
        return None
    return out if np.count_nonzero(np.isnan(out)) == column.count(None) else None


def _seeds_ok(column: list[Any]) -> bool:
    """Every value is None or an integer (not a bool) in [0, 2**64)."""
    types = set(map(type, column))
    if not all((t is not bool and issubclass(t, int | np.integer)) or t is type(None) for t in types):
        return False
    given = [s for s in column if s is not None] if type(None) in types else column
    if not given:
        return True
    arr = np.array(given)
    return bool(arr.dtype.kind == "u" or (arr.dtype.kind == "i" and arr.min() >= 0))


def _factorize(keys: list[Any]) -> tuple[list[Any], list[int]]:
    """``(distinct keys in order of first appearance, index of each key among them)``."""
    if len(keys) > 1 and keys.count(keys[0]) == len(keys):  # one value (an absent key): no dictionary
        return [keys[0]], [0] * len(keys)
    first: dict[Any, int] = {}
    index = [first.setdefault(k, len(first)) for k in keys]
    return list(first), index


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
        noise_std, seed) and ``bands``.
    """
    if not set(keys) <= COLUMN_KEYS or ("delta" in keys and "reset" in keys):
        return None
    n = len(scenarios)

    def column(k: str, absent: Any = None) -> list[Any]:
        return [sc.get(k, absent) for sc in scenarios] if k in keys else [absent] * n

    omega, amplitude = column("omega"), column("amplitude")
    duration, periods, settle = column("duration"), column("periods"), column("settle")
    numbers = [_reals(c, allow_none) for c, allow_none in ((omega, False), (amplitude, False), (duration, True),
                                                          (periods, True), (settle, True))]  # fmt: skip
    if any(x is None for x in numbers):
        return None
    w, a, dur, per, sett = numbers  # type: ignore[misc]
    if not (np.all(w > 0) and np.all(a > 0) and np.all(np.isfinite(w)) and np.all(np.isfinite(a))):
        return None
    given = [~np.isnan(x) for x in (dur, per, sett)]  # type: ignore[arg-type]
    with np.errstate(invalid="ignore"):
        ok = [np.isfinite(x) & (x > 0) for x in (dur, per)] + [np.isfinite(sett) & (sett >= 0)]  # type: ignore[arg-type]
    if not all(np.all(o | ~g) for o, g in zip(ok, given, strict=True)):
        return None
    seeds_raw, noise_raw = column("seed"), column("noise_std")
    if not _seeds_ok(seeds_raw):
        return None
    noise = _reals(noise_raw, True)
    if noise is None or not np.all(np.isnan(noise) | ((noise >= 0) & np.isfinite(noise))):
        return None
    q_raw = column("q", _ABSENT)
    if not all(t in (type(None), object) or (t is not bool and issubclass(t, _REAL)) for t in set(map(type, q_raw))):
        return None  # (object: the absent marker)
    q_keys, q_index = _factorize(q_raw)
    if not all(k is _ABSENT or k is None or (type(k) is not bool and isinstance(k, _REAL) and 0 < k < math.inf)
               for k in q_keys):  # fmt: skip
        return None
    law_name = "delta" if "delta" in keys else "reset"
    law_raw = column(law_name)
    if law_name == "delta":
        d = _reals(law_raw, True)
        if d is None or not np.all(np.isnan(d) | ((d >= 0) & np.isfinite(d))):
            return None
        law_keys, law_index = _factorize(law_raw)
    else:
        law_keys, law_index = _factorize([None if v is None else id(v) for v in law_raw])

    try:
        return _wire(base, keys, defaults, n, law_name, law_raw, law_keys, law_index, q_keys, q_index, seeds_raw, noise,
                     list(zip(omega, amplitude, duration, periods, settle, strict=True)))  # fmt: skip
    except (InvalidParameterError, OverflowError):  # the scenario-by-scenario path names the value
        return None


def _wire(
    base: Loop,
    keys: dict[str, None],
    defaults: tuple[Any, ...],
    n: int,
    law_name: str,
    law_raw: list[Any],
    law_keys: list[Any],
    law_index: list[int],
    q_keys: list[Any],
    q_index: list[int],
    seeds_raw: list[Any],
    noise: NDArray[np.float64],
    window_rows: list[tuple[Any, ...]],
) -> tuple[_Plan, dict[str, Any]]:
    """The plan from the checked columns: each distinct sensor, law and window wired once."""
    from .loop import divergence_bounds
    from .sweep import _band_wires, _law_of, _loop_quantizer, _options, _Plan, _quantizer_wire, _structure

    plan = _Plan()
    li, lp = plan.loop(base)
    dist = plan.disturbance(lp)
    q_wires = [_loop_quantizer(lp) if k is _ABSENT else _quantizer_wire(lp, None if k is None else float(k))
               for k in q_keys]  # fmt: skip
    law_objects = {id(v): v for v in law_raw if v is not None} if law_name == "reset" else {}
    numeric = [k for k in law_keys if k is not None] if law_name == "delta" else []
    band_wires = dict(zip(numeric, _band_wires(lp, numeric), strict=True)) if numeric else {}
    schedules = []
    bands_distinct = []
    for k in law_keys:
        if k is None:
            schedules.append(lp.reset.wire(lp))
            bands_distinct.append(widest_band(lp.reset))
        elif law_name == "delta":
            schedules.append(band_wires[k])
            bands_distinct.append(float(k))
        else:
            law = law_objects[k]
            schedules.append(_law_of("reset", law).wire(lp))
            plan._keep.append(law)
            bands_distinct.append(widest_band(law))
    win_keys, win_index = _factorize(window_rows)
    windows = []
    p0, s0, d0 = defaults
    for wk, ak, dk, pk, sk in win_keys:
        periods_i, settle_i, duration_i = _options(p0 if pk is None else pk, s0 if sk is None else sk,
                                                   d0 if dk is None else dk)  # fmt: skip
        windows.append(plan.window(lp, Sine(ak, wk), duration_i, periods_i, settle_i, (wk, ak)))
    wins = np.array([x[1:] for x in windows], dtype=np.float64)[win_index]  # n_steps, k0, bound, A, periods
    nz = np.where(np.isnan(noise), lp.noise_std, noise)
    sd = [lp.seed if s is None else int(s) for s in seeds_raw]
    u_bound = divergence_bounds(lp, 0.0, lp.u_limit)[1]  # the loop's: u_limit is not a column
    plan.scenarios = list(
        zip(
            itertools.repeat(li, n),
            [q_wires[i] for i in q_index],
            nz.tolist(),
            sd,
            [schedules[i] for i in law_index],
            [windows[i][0] for i in win_index],
            itertools.repeat(dist, n),
            [windows[i][1] for i in win_index],
            [windows[i][2] for i in win_index],
            [(windows[i][3], u_bound) for i in win_index],
            itertools.repeat((lp.delay, lp.u_limit), n),
            strict=False,
        )
    )
    q_step = np.array([math.nan if qw is None else qw[0] for qw in q_wires])[q_index]
    codes = np.array([[_structure(qw, 0.0), _structure(qw, 1.0)] for qw in q_wires])
    structure = codes[np.asarray(q_index), (nz > 0).astype(np.intp)] * 4096 + li
    return plan, {
        "n_steps": wins[:, 0].astype(np.int64),
        "amp": wins[:, 3],
        "window_periods": wins[:, 4],
        "group": np.zeros(n, dtype=np.int64),
        "structure": structure.astype(np.int64),
        "effective": {"q": q_step, "noise_std": nz, "seed": np.array(sd, dtype=np.uint64)},
        "bands": np.array(bands_distinct, dtype=np.float64)[law_index],
    }
