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
    #     gamma = 0} (omega_c in rad/s or omega_c_hz; optional cglp_phase (deg), wi_ratio = 0.1, wf_ratio = 10,
    #     filters = [...] counted by the design, or shape = true: the notches resetband.shape_loop chooses, with
    #     modulus_margin = 0.5, max_notches = 4)
    # filters = [{notch = {omega_c_hz = 420, zeta_zero = 0.02, zeta_pole = 0.3}}, {lowpass2 = {omega_hz = 2000,
    #     zeta = 0.7}}]: loop-shaping filters after a given controller (notch: omega, zeta_zero, zeta_pole,
    #     omega_pole; lowpass: omega; lowpass2: omega, zeta; frequencies in rad/s or as <name>_hz)
    # tf blocks: num, den; ss blocks: A, B, C, D (default 0), A_rho (default: no state resets)

    [sampling]
    fs = 10e3                        # Hz
    delay = 0                        # optional: computation delay in whole samples (0..64)

    [actuator]                       # optional: saturation, the plant receives clip(u, lo, hi)
    u_limit = 300.0                  # a magnitude U (lo, hi = -U, U) ... or u_limit = [lo, hi]
    anti_windup = "clamp"            # optional: "clamp" (conditional integration of the integrating states)
                                     # or {back_calculation = {gain = 50.0}} (1/T_t, 1/s); states = [...] optional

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
    early_stop = false               # end search runs once their answer is known (tune_delta's early_stop)

Every error is a :class:`ConfigError` naming the file, the section and the key, e.g.
``examples/bad.toml: [encoder] bits = -3: must be an integer in [0, 62]``. Files are read only if they are
regular files (no devices or pipes) of at most 64 MiB (config) or 256 MiB (CSV); a UTF-8 byte-order mark is
skipped; the plant order is at most 16 and the controller order at most 16 (the core's limits), checked before
any matrix is built.
"""

from __future__ import annotations

import copy
import inspect
import math
import os
import tomllib
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import bands, search
from ._files import CONFIG_MAX_BYTES, RefusedFileError, read_regular
from .config_filters import filters_of
from .config_reader import ConfigError, _constructor_message, _did_you_mean, _key, _quoted, _Reader, _Table
from .config_sections import (
    BLOCK_TYPES,
    CONTROLLER_TYPES,
    ENCODER_MODES,
    _anti_windup_of,
    _controller,
    _designed,
    _encoder,
    _plant,
    _reset,
    _u_limit_of,
)
from .config_signals import _signal
from .design import CgLpPIDDesign
from .errors import InvalidParameterError
from .fit import FitResult
from .frd import FrequencyResponse
from .loop import MAX_DELAY, Loop, TustinWarpingWarning
from .reset import (
    Law,
    ZeroCrossing,
)
from .signals import MultiSine, Sampled, Signal, Sine, peak
from .systems import StateSpace, series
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
    early_stop
        :func:`~resetband.search.tune_delta`'s ``early_stop`` for :meth:`tune` (runs end once their answer is
        known: several times faster for slow references).
    spec
        The config in canonical form (SI units, rad/s, defaults filled): ``parse_config(cfg.to_dict(), ".")``
        builds the same config.
    design
        The :class:`~resetband.design.CgLpPIDDesign` of a ``[controller] design = {...}``, else None.
    frd, fit
        For a measured plant (``[plant] frd``): the data and the :func:`~resetband.fit` result whose ``system``
        is ``loop.plant``; None otherwise.
    plant_set
        The :class:`~resetband.PlantSet` of a ``[plant] frd = [...]`` list or ``[[plant.set]]`` tables (the loop,
        ``frd`` and ``fit`` are then its nominal member's); None otherwise.
    """

    loop: Loop
    reference: Signal
    period: float
    safety_factor: float = 1.0
    noise_max: float | None = None
    noise_sigmas: float = 3.0
    omega_s: float | None = None
    resets_per_period: float = 0.0
    early_stop: bool = False
    name: str = ""
    description: str = ""
    source: str | None = None
    spec: dict[str, Any] = field(default_factory=dict, repr=False)
    design: CgLpPIDDesign | None = field(default=None, repr=False)
    frd: FrequencyResponse | None = None
    fit: FitResult | None = None
    plant_set: Any = None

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
        kwargs.setdefault("early_stop", self.early_stop)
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
    params = ", ".join(f"{k} = {v:.6g}" for k, v in d.params.items() if k != "filters")
    if d.filters:
        params += "; filters " + ", ".join(repr(f) for f in d.filters)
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
    actuator.check_keys(("u_limit", "anti_windup"))
    u_limit = _u_limit_of(actuator)
    anti_windup, anti_windup_spec = _anti_windup_of(actuator)
    if anti_windup is not None and u_limit is None:
        raise actuator.bad("anti_windup", "acts while the actuator is at its limit: give u_limit")
    plant = _plant(_Table(reader, "plant", doc["plant"]))
    spec["plant"] = plant.spec
    controller_table = _Table(reader, "controller", doc["controller"])
    design = None
    if controller_table.has("design"):  # designed on the measured data if given, else on the model
        designed_on = plant.frd if plant.frd is not None else plant.model
        controller, spec["controller"], design = _designed(controller_table, designed_on, fs, delay)
    else:  # a given controller, with the filters after it
        filters, filter_spec = filters_of(controller_table)
        rest = {k: v for k, v in controller_table.data.items() if k != "filters"}
        controller, spec["controller"] = _controller(_Table(reader, "controller", rest))
        if filters:
            controller = series(controller, *filters)
            spec["controller"]["filters"] = filter_spec
    spec["sampling"] = {"fs": fs} | ({"delay": delay} if delay else {})
    if u_limit is not None:
        spec["actuator"] = {"u_limit": list(u_limit)} | (
            {} if anti_windup is None else {"anti_windup": anti_windup_spec}
        )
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
    tune.check_keys(("safety_factor", "omega_s", "resets_per_period", "early_stop"))
    k = float(tune.number("safety_factor", 1.0, lo=1.0))
    omega_s = tune.positive("omega_s", None, unit="rad/s")
    if omega_s is not None and not isinstance(reference, Sine):
        raise tune.bad(
            "omega_s", "applies to a sine reference; a multi-sine or sampled reference is tuned over its components"
        )
    if isinstance(reference, Sine):
        omega_s = reference.omega if omega_s is None else float(omega_s)
    budget = float(tune.number("resets_per_period", 0.0, lo=0.0))
    early_stop = tune.boolean("early_stop", False)
    spec["tuning"] = (
        {"safety_factor": k, "resets_per_period": budget}
        | ({} if omega_s is None else {"omega_s": omega_s})
        | ({"early_stop": True} if early_stop else {})
    )

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            loop = Loop(
                plant.model if plant.fit is None else plant.fit,
                controller,
                fs,
                quantizer,
                noise_std=std,
                seed=seed,
                disturbance=disturbance,
                delay=delay,
                u_limit=u_limit,
                anti_windup=anti_windup,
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
        early_stop=early_stop,
        name=name,
        description=description,
        source=source,
        spec=spec,
        design=design,
        frd=plant.frd,
        fit=plant.fit,
        plant_set=plant.set,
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
