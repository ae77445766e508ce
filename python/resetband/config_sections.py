"""The loop sections of a config file: [plant] (a model or measured data with its fit), [controller] (an
element, a chain or a designed CgLp-PID), [actuator], [reset] and [encoder], each built into resetband objects."""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import elements
from .antiwindup import BackCalculation, Clamp
from .config_filters import filters_of
from .config_reader import _MISSING, _is_finite, _is_number, _Table
from .design import CgLpPIDDesign, design_cglp_pid
from .fit import FitResult, fit
from .frd import FrequencyResponse
from .loop import MAX_CONTROLLER_ORDER, MAX_PLANT_ORDER
from .loopshape import shape_loop
from .observer import kalman_observer
from .plantset import PlantSet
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
from .systems import ResetSystem, StateSpace, as_reset_system, series, ss, tf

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
#: Most blocks of a ``type = "chain"`` controller.
MAX_CHAIN_BLOCKS = 64


def _degree(coefficients: NDArray[np.float64]) -> int:
    return np.trim_zeros(coefficients.reshape(-1), "f").size - 1


_FRD_KEYS = ("frd", "frd_delay", "fit_order", "fit_range_hz", "fit_integrators", "fit_relative_degree")


@dataclass(frozen=True, eq=False)
class _Plant:
    """The plant of the config: the model the loop simulates and, for measured data, the data and its fit."""

    model: StateSpace
    spec: dict[str, Any]
    frd: FrequencyResponse | None = None
    fit: FitResult | None = None
    set: PlantSet | None = None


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
    order = t.integer("fit_order", lo=1, hi=MAX_PLANT_ORDER)
    delay = _frd_delay(t)
    with t.constructing("frd: "):
        data = FrequencyResponse.from_csv(path, delay=None if isinstance(delay, str) else delay)
    spec: dict[str, Any] = {"frd": str(path), "fit_order": order}
    if delay is not None:
        spec["frd_delay"] = delay
    fitted = data
    if t.has("fit_range_hz"):
        value = t.data["fit_range_hz"]
        if not (isinstance(value, list) and len(value) == 2 and all(_is_number(v) for v in value)):
            raise t.bad("fit_range_hz", "must be [lo, hi], two numbers (Hz)")
        if not all(_is_finite(v) for v in value):
            raise t.bad("fit_range_hz", "must be [lo, hi] with 0 < lo < hi (Hz), finite numbers")
        lo, hi = (float(v) for v in value)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise t.bad("fit_range_hz", "must be [lo, hi] with 0 < lo < hi (Hz)")
        keep = (data.freq_hz >= lo) & (data.freq_hz <= hi)
        if np.count_nonzero(keep) < 2:
            f0, f1 = data.freq_hz[0], data.freq_hz[-1]
            raise t.bad("fit_range_hz", f"keeps fewer than 2 of the measured points ({f0:.6g} .. {f1:.6g} Hz)")
        fitted = FrequencyResponse(data.omega[keep], data.response[keep], data.name, data.delay)
        spec["fit_range_hz"] = [lo, hi]
    options: dict[str, Any] = {}
    for key, arg in (("fit_integrators", "integrators"), ("fit_relative_degree", "relative_degree")):
        if t.has(key):
            options[arg] = spec[key] = t.integer(key, lo=0 if arg == "integrators" else 1, hi=order)
    with t.constructing("fit: "):
        result = fit(fitted, order, **options, delay="estimate" if delay == "estimate" else None)
    if delay == "estimate":  # the data as measured contain the delay found
        data = FrequencyResponse(data.omega, data.response, data.name, result.delay)
    return _Plant(result.system, spec, data, result)


def _frd_delay(t: _Table) -> float | str | None:
    """``frd_delay``: the pure delay (s) the measured data contain, or ``"estimate"``."""
    if not t.has("frd_delay"):
        return None
    if t.data["frd_delay"] == "estimate":
        return "estimate"
    if isinstance(t.data["frd_delay"], str):
        raise t.bad("frd_delay", "must be the delay in s the data contain (e.g. 75e-6) or \"estimate\"")
    return float(t.number("frd_delay", lo=0.0, unit="s"))


def _plant_set(t: _Table) -> _Plant:
    """A plant set: ``frd = ["x0.csv", "x100.csv", ...]`` (one fit each, labelled by the file names' stems) or
    ``[[plant.set]]`` tables (each a plant table with an optional ``label``), with an optional ``nominal`` label
    (default: the set's median, :class:`~resetband.PlantSet`). The loop simulates the nominal member."""
    nominal = t.data.get("nominal")
    if t.has("set"):
        t.check_keys(("set", "nominal"))
        tables = t.data["set"]
        if not (isinstance(tables, list) and tables and all(isinstance(x, dict) for x in tables)):
            raise t.bad("set", "must be an array of plant tables ([[plant.set]]), at least one")
        members, labels = [], []
        for i, table in enumerate(tables):
            sub = _Table(t.reader, f"plant.set[{i}]", {k: v for k, v in table.items() if k != "label"})
            members.append(_plant(sub))
            labels.append(str(table.get("label", i)))
        spec_key = "set"
        specs = [{**m.spec, "label": lab} for m, lab in zip(members, labels, strict=True)]
    else:
        files = t.data["frd"]
        if not files or not all(isinstance(f, str) for f in files):
            raise t.bad("frd", "a list of measured plants must name at least one CSV file, each a string")
        rest = {k: v for k, v in t.data.items() if k not in ("frd", "nominal")}
        members, labels = [], []
        for i, name in enumerate(files):
            members.append(_measured_plant(_Table(t.reader, f"plant (frd[{i}])", {**rest, "frd": name})))
            labels.append(Path(name).stem)
        spec_key = "frd"
        specs = [m.spec for m in members]
    if len(set(labels)) != len(labels):
        raise t.bad(spec_key, f"the plants' labels {labels} must be distinct")
    with t.constructing():
        plants = PlantSet([m.fit or m.model for m in members], labels, None if nominal is None else str(nominal))
    spec: dict[str, Any] = {spec_key: specs if spec_key == "set" else [s["frd"] for s in specs]}
    if spec_key == "frd":
        spec.update({k: v for k, v in specs[0].items() if k != "frd"})
    if nominal is not None:
        spec["nominal"] = str(nominal)
    nom = members[plants.nominal_index]
    return _Plant(nom.model, spec, nom.frd, nom.fit, plants)


def _plant(t: _Table) -> _Plant:
    if t.has("set") or isinstance(t.data.get("frd"), list):
        return _plant_set(t)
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


_DESIGN_KEYS = ("omega_c", "omega_c_hz", "pm", "gamma", "cglp_phase", "wi_ratio", "wf_ratio", "filters", "shape",
                "modulus_margin", "max_notches")  # fmt: skip


def _designed(
    t: _Table, plant: StateSpace | FrequencyResponse, fs: float | None = None, delay: int = 0
) -> tuple[ResetSystem, dict[str, Any], CgLpPIDDesign]:
    """``design = {omega_c_hz = ..., pm = ..., gamma = ...}``: the CgLp-PID of :func:`design_cglp_pid` for the
    plant, instead of its parameters; with ``filters = [...]`` in series and counted by the design; with
    ``shape = true`` the filters :func:`~resetband.loopshape.shape_loop` chooses (``modulus_margin``,
    ``max_notches``) for the loop sampled at ``fs`` with ``delay``."""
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
    filters, filter_spec = filters_of(d)
    shape = d.boolean("shape", False)
    extra = {"modulus_margin": d.positive("modulus_margin", 0.5), "max_notches": d.integer("max_notches", 4, lo=0,
             hi=6)} if shape else {}  # fmt: skip
    if not shape and (d.has("modulus_margin") or d.has("max_notches")):
        raise d.error("modulus_margin and max_notches are requirements of shape = true")
    if shape and filters:
        raise d.error("give filters = [...] or shape = true (which chooses the filters), not both", "filters")
    with d.constructing():
        if shape:
            design = shape_loop(plant, float(omega_c), float(pm), fs=fs, delay=delay, **kwargs, **extra)
        else:
            design = design_cglp_pid(plant, float(omega_c), float(pm), filters=filters, fs=fs, delay=delay, **kwargs)
    spec = {"omega_c": float(omega_c), "pm": float(pm), **{k: v for k, v in kwargs.items() if v is not None}}
    spec |= {"filters": filter_spec} if filters else {}
    spec |= {"shape": True, **extra} if shape else {}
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


def _anti_windup_of(t: _Table) -> tuple[Clamp | BackCalculation | None, Any]:
    """``[actuator] anti_windup``: ``"clamp"``, ``{clamp = {states = [...]}}`` or
    ``{back_calculation = {gain = ..., states = [...]}}`` (states optional); returns the law and its spec."""
    if not t.has("anti_windup"):
        return None, None
    value = t.data["anti_windup"]
    usage = 'must be "clamp", {clamp = {states = [...]}} or {back_calculation = {gain = 1/T_t (1/s), states = [...]}}'
    if value == "clamp":
        return Clamp(), "clamp"
    if not (isinstance(value, dict) and len(value) == 1 and next(iter(value)) in ("clamp", "back_calculation")):
        raise t.bad("anti_windup", usage)
    kind, params = next(iter(value.items()))
    allowed = {"states"} | ({"gain"} if kind == "back_calculation" else set())
    if not isinstance(params, dict) or set(params) - allowed or (kind == "back_calculation" and "gain" not in params):
        raise t.bad("anti_windup", usage)
    with t.constructing("anti_windup: "):
        law = Clamp(params.get("states")) if kind == "clamp" else BackCalculation(params["gain"], params.get("states"))
    return law, value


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
