"""The sampled-data closed loop: plant, reset controller, quantizing sensor and reset law, simulated by the core.

At each sample ``k`` (``t_k = k / fs``): ``y_k = C_p x_p``; ``y_q = quantize(y_k + n_k)``; ``e_q = r_k - y_q``; the
reset law decides from ``(e_q[k-1], e_q[k])``; the controller flows by the trapezoidal rule or jumps, with the
states downstream of a reset state seeing the post-reset value at the same sample; ``u_k`` is held (ZOH) on the
exactly discretized plant; the plant receives ``clip(u, lo, hi)`` where there is an actuator limit, and the
controller's integrating states follow its anti-windup law there (:mod:`resetband.antiwindup`). See ``DESIGN.md``
("Discrete-time semantics").
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from . import antiwindup as _aw
from ._memo import Memo, value_key
from ._validate import finite, finite_array, invalid, positive
from .errors import ResetbandWarning
from .flags import SATURATION_FLAG
from .plant import MAX_PLANT_ORDER as _PLANT_ORDER
from .plant import Plant, as_plant
from .quantizer import Quantizer
from .reset import Law, Schedule, ZeroCrossing, as_schedule
from .signals import Sampled, Signal, Sine, as_signal, peak, wire
from .systems import ResetSystem, StateSpace, as_reset_system
from .units import check_units

if TYPE_CHECKING:
    import pandas as pd

    from .plotting import ControlPlot
    from .sampled import SampledStability

__all__ = [
    "Loop",
    "SSigmaDecibels",
    "SSigmaResult",
    "SimulationResult",
    "TustinWarpingWarning",
    "s_sigma_fields",
    "steady_state_window",
]


class TustinWarpingWarning(ResetbandWarning):
    """A controller pole or zero lies above the Nyquist frequency: the trapezoidal rule warps it."""


#: The fastest pole or zero of each distinct controller (``Loop.with_`` builds many loops on one controller).
_FASTEST = Memo()


def _fastest(controller: ResetSystem) -> float:
    """The largest ``|s|`` among the poles and zeros of the controller's BLS (rad/s)."""
    return float(np.max(np.abs(np.concatenate([controller.zeros(), controller.poles()]))))


def _warn_above_nyquist(controller: ResetSystem, fs: float) -> None:
    """Warns when a pole or zero of the controller's BLS is faster than the Nyquist frequency ``pi fs``."""
    if controller.order == 0:
        return
    nyquist = math.pi * fs
    c = controller
    fastest = _FASTEST.get(value_key(c.A, c.B, c.C, c.D), lambda: _fastest(controller))
    if fastest > nyquist:
        warnings.warn(
            f"the controller has a pole or zero at {fastest:.4g} rad/s, above the Nyquist frequency "
            f"pi fs = {nyquist:.4g} rad/s: the Tustin (trapezoidal) discretization warps it",
            TustinWarpingWarning,
            stacklevel=3,
        )


#: Recorded trajectories larger than this many bytes are refused (8 arrays per sample).
MAX_RECORD_BYTES = 2 * 1024**3
#: Runs longer than this many samples are refused (about 28 hours at 10 kHz).
MAX_STEPS = 10**9
_BYTES_PER_SAMPLE = 7 * 8 + 1 + 8
#: Largest peak of a reference (m): its divergence bound (:data:`DIVERGENCE_FACTOR` times that) and the squares
#: of the RMS sums over a run stay finite.
MAX_AMPLITUDE = 1e100
#: Default factor of the divergence bounds: a run diverged where ``|y|`` exceeds this many times the reference's
#: peak, or (with an actuator limit) the ``|u|`` the controller requests exceeds this many times the limit.
DIVERGENCE_FACTOR = 1e3
#: Largest plant order a loop takes, the same as :func:`resetband.fit`'s (:data:`resetband.plant.MAX_PLANT_ORDER`;
#: ``MAX_PLANT_ORDER`` of ``rb-core/closed_loop.rs``).
MAX_PLANT_ORDER: int = _PLANT_ORDER
#: Largest controller order the core's kernels take (``MAX_CONTROLLER_ORDER`` of ``rb-core/closed_loop.rs``).
MAX_CONTROLLER_ORDER: int = _core.MAX_CONTROLLER_ORDER


def _order(system: Any) -> int | None:
    """The number of states of ``system``, read off without building its matrices (None: not known here)."""
    if isinstance(system, StateSpace):
        return system.order
    n = getattr(system, "nstates", None)  # a python-control StateSpace
    if isinstance(n, int | np.integer):
        return int(n)
    try:  # a python-control TransferFunction: den[0][0] holds the denominator's coefficients
        return int(np.trim_zeros(np.asarray(system.den[0][0], dtype=float).reshape(-1), "f").size) - 1
    except (AttributeError, IndexError, KeyError, TypeError, ValueError):
        return None


def check_orders(plant: Any, controller: Any) -> None:
    """Refuses a plant of order above :data:`MAX_PLANT_ORDER` or a controller above :data:`MAX_CONTROLLER_ORDER`
    before any matrix of theirs is built or solved with."""
    for name, system, limit in (("plant", plant, MAX_PLANT_ORDER), ("controller", controller, MAX_CONTROLLER_ORDER)):
        n = _order(system)
        if n is not None and n > limit:
            raise invalid(name, f"a system of order {n}", f"the loop takes a {name} of order at most {limit}")
#: Largest computation delay in samples.
MAX_DELAY = 64


def _delay(delay: Any) -> int:
    if isinstance(delay, bool) or not isinstance(delay, int | np.integer) or not 0 <= delay <= MAX_DELAY:
        raise invalid("delay", delay, f"must be a whole number of samples in [0, {MAX_DELAY}]")
    return int(delay)


def _u_limit(u_limit: Any) -> tuple[float, float] | None:
    """``None`` or ``(lo, hi)`` with ``lo < hi``; a magnitude ``U > 0`` is ``(-U, U)``."""
    if u_limit is None:
        return None
    if isinstance(u_limit, tuple | list | np.ndarray):
        if len(u_limit) != 2:
            raise invalid("u_limit", u_limit, "must be a magnitude U > 0 or a pair (lo, hi) with lo < hi")
        lo, hi = finite("u_limit lo", u_limit[0]), finite("u_limit hi", u_limit[1])
        if not lo < hi:
            raise invalid("u_limit", u_limit, "a pair (lo, hi) needs lo < hi")
        return (lo, hi)
    u = positive("u_limit", u_limit)
    return (-u, u)


def steady_state_window(omega: float, periods: float = 2, settle: float | None = None) -> tuple[float, float]:
    """``(t_start, duration)`` of the S_sigma window at ``omega``: the last ``periods`` periods after
    ``settle`` (default ``max(1 s, 20 periods)``)."""
    period = 2 * math.pi / omega
    start = max(1.0, 20 * period) if settle is None else settle
    return start, start + periods * period


def check_s_sigma_window(fs: float, omega: NDArray[np.float64], periods: float, settle: float | None) -> None:
    """Refuses S_sigma windows (:func:`steady_state_window`) that need more than :data:`MAX_STEPS` samples at
    ``fs``, naming what makes them too long: ``settle``, ``periods`` (the window alone is too long at the highest
    omega) or else the lowest ``omega``."""
    longest = MAX_STEPS / fs
    limit = f"the longest run {longest:.6g} s ({MAX_STEPS} samples at fs = {fs:g} Hz)"
    if settle is not None and settle > longest:
        raise invalid("settle", settle, f"must be at most {limit}")
    w_max = float(np.max(omega))
    if periods * 2 * math.pi / w_max > longest:
        raise invalid("periods", periods, f"{periods:g} periods at {w_max:.6g} rad/s last longer than {limit}")
    w = float(np.min(omega))  # the window's end falls as omega rises
    end = steady_state_window(w, periods, settle)[1]
    if end > longest:
        raise invalid(
            "omega",
            w,
            f"the S_sigma window at {w:.6g} rad/s (settling, then {periods:g} periods) ends at {end:.6g} s, "
            f"later than {limit}: raise omega, or lower periods or settle",
        )


def divergence_bounds(loop: Loop, reference_peak: float, u_limit: tuple[float, float] | None) -> tuple[float, float]:
    """``(bound on |y|, bound on |u|)`` of a run of ``loop``: the loop's ``divergence_bound`` or
    ``divergence_factor`` times the larger of the reference's peak and the quantizer's step (1 m where both are
    zero), and ``divergence_factor`` times
    the larger magnitude of the actuator limit ``u_limit`` (``inf`` without one: ``u`` must only stay finite).

    Parameters
    ----------
    loop
        The loop (its ``divergence_bound`` and ``divergence_factor``).
    reference_peak
        The reference's peak ``|r|`` (m).
    u_limit
        The run's actuator limit ``(lo, hi)`` or None.

    Returns
    -------
    tuple of float
    """
    factor = loop.divergence_factor
    # The sensor sees nothing below its step: the loop may wander that far whatever the reference.
    scale = max(reference_peak, 0.0 if loop.quantizer is None else loop.quantizer.q)
    y_bound = loop.divergence_bound or (factor * scale if scale > 0 else 1.0)
    u_bound = math.inf if u_limit is None else factor * max(abs(u_limit[0]), abs(u_limit[1]))
    return y_bound, u_bound


def check_reference(loop: Loop, reference: Signal | None, name: str) -> Signal:
    """``reference`` (not None), refused when its peak exceeds :data:`MAX_AMPLITUDE` or when the loop's sensor
    cannot quantize signals up to the divergence bound (``|y| / q`` would overflow)."""
    if reference is None:
        raise invalid(name, None, "must be a Sine, a MultiSine or an array of samples")
    p = peak(reference)
    if not p <= MAX_AMPLITUDE:
        raise invalid(name, reference, f"its peak |r| = {p:.3g} m must be at most {MAX_AMPLITUDE:g} m")
    q = loop.quantizer
    bound = divergence_bounds(loop, p, None)[0]
    if q is not None and not bound / q.q < np.finfo(np.float64).max:
        what = "divergence_bound" if loop.divergence_bound else name
        raise invalid(
            what,
            loop.divergence_bound or reference,
            f"the sensor's step q = {q.q:g} m cannot quantize signals up to the divergence bound {bound:g} m "
            "(|y| / q overflows)",
        )
    return reference


def _divergence_note(metrics: dict[str, NDArray[np.float64]], i: int) -> str:
    """``": |u| = ... left its bound at t = ... s"`` for run ``i`` of the core's metrics, ``""`` if it stayed
    bounded."""
    from .flags import divergence_text

    at = float(metrics["diverged_at"][i])
    if math.isnan(at):
        return ""
    return ": " + divergence_text(bool(metrics["diverged_on_u"][i] == 1), float(metrics["diverged_value"][i]), at)


def s_sigma_fields(metrics: dict[str, NDArray[np.float64]], amplitude: float, periods: float) -> dict[str, Any]:
    """``s``, ``s_q`` (``S_sigma = max |e| / amplitude`` of eq. (Ssigma), NaN where the run diverged),
    ``resets_per_period``, ``diverged``, ``saturation`` (share of the window at the actuator limit),
    ``saturation_total`` (of the run) and ``u_peak`` (peak requested ``|u|``) from the core's metrics of runs with a
    ``periods``-period window."""
    diverged = ~np.isnan(metrics["diverged_at"])
    return {
        "s": np.where(diverged, np.nan, metrics["max_abs_e"] / amplitude),
        "s_q": np.where(diverged, np.nan, metrics["max_abs_e_q"] / amplitude),
        "resets_per_period": metrics["resets_window"] / periods,
        "diverged": diverged,
        "saturation": metrics["saturation_window"].copy(),
        "saturation_total": metrics["saturation_total"].copy(),
        "u_peak": metrics["u_peak"].copy(),
    }


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A closed-loop run: arrays per sample (``t, r, y, y_q, e, e_q, u`` in SI units, ``reset`` booleans) and
    the metrics over the window ``t >= window_start`` (``max_abs_e``, ``rms_e``, ``max_abs_e_q``, ``rms_e_q``,
    ``resets_window``, ``resets_total``), with ``saturation`` (share of the window's samples where the plant
    received the actuator's limit, 0 without ``u_limit``), ``saturation_total`` (of the run) and ``u_peak`` (the
    peak ``|u|`` the controller requested). A run that diverges raises :class:`~resetband.DivergenceError`, so
    ``diverged`` is always False here."""

    t: NDArray[np.float64]
    r: NDArray[np.float64]
    y: NDArray[np.float64]
    y_q: NDArray[np.float64]
    e: NDArray[np.float64]
    e_q: NDArray[np.float64]
    u: NDArray[np.float64]
    reset: NDArray[np.bool_]
    metrics: dict[str, float]
    window_start: float
    saturation: float = 0.0
    saturation_total: float = 0.0
    u_peak: float = 0.0

    @property
    def n_resets(self) -> int:
        """Resets in the whole run."""
        return int(self.metrics["resets_total"])

    @property
    def reset_times(self) -> NDArray[np.float64]:
        """Times of the samples where the law fired (s)."""
        return self.t[self.reset]

    @property
    def diverged(self) -> bool:
        """False: a run that diverges raises :class:`~resetband.DivergenceError` instead of returning."""
        return False

    @property
    def flag(self) -> str:
        """``"saturated N %"`` where more than :data:`~resetband.flags.SATURATION_FLAG` of the window was at the
        actuator limit, else ``""`` (:func:`~resetband.flags.flag_text`)."""
        from .flags import flag_text

        return flag_text(False, self.saturation)

    def to_pandas(self) -> pd.DataFrame:
        """The run's metrics as a one-row table, with ``diverged`` and ``flag``."""
        import pandas as pd

        extra = {"saturation": self.saturation, "saturation_total": self.saturation_total, "u_peak": self.u_peak}
        return pd.DataFrame([{**self.metrics, **extra, "diverged": self.diverged, "flag": self.flag}])

    def plot(self, **kwargs: Any) -> ControlPlot:
        """Error and reset instants over time (see :func:`resetband.plotting.time_response_plot`).

        Parameters
        ----------
        **kwargs
            Passed to :func:`resetband.plotting.time_response_plot`.
        """
        from .plotting import time_response_plot

        return time_response_plot(self, **kwargs)


class SSigmaDecibels:
    """``s_db`` and ``s_q_db`` of a result holding S_sigma arrays ``s`` (true error) and ``s_q`` (measured)."""

    s: NDArray[np.float64]
    s_q: NDArray[np.float64]

    @property
    def s_db(self) -> NDArray[np.float64]:
        """``20 log10 S_sigma`` of the true error."""
        return 20 * np.log10(self.s)

    @property
    def s_q_db(self) -> NDArray[np.float64]:
        """``20 log10 S_sigma`` of the measured error."""
        return 20 * np.log10(self.s_q)


@dataclass(frozen=True, eq=False)
class SSigmaResult(SSigmaDecibels):
    """Pseudo-sensitivity ``S_sigma(omega) = max |e| / A`` over the steady-state window (eq. (Ssigma)), for the
    true error ``s`` (r - y) and the measured error ``s_q`` (r - y_q), with resets per period; per omega also
    ``diverged``, ``saturation`` (share of the window at the actuator limit), ``saturation_total`` (of the run)
    and ``u_peak`` (peak requested ``|u|``). A diverged run, or one more than ``saturation_flag`` of whose window
    was at the limit, is flagged (:attr:`flags`): tables mark it and plots draw it apart from the curve."""

    omega: NDArray[np.float64]
    s: NDArray[np.float64]
    s_q: NDArray[np.float64]
    resets_per_period: NDArray[np.float64]
    amplitude: float
    label: str = ""
    diverged: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))
    saturation: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    saturation_total: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    u_peak: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    saturation_flag: float = SATURATION_FLAG

    @property
    def flags(self) -> NDArray[Any]:
        """Per omega ``"diverged"``, ``"saturated N %"`` or ``""`` (:func:`~resetband.flags.run_flags`)."""
        from .flags import run_flags

        return run_flags(self._diverged(), self.saturation, self.saturation_flag)

    @property
    def flagged(self) -> NDArray[np.bool_]:
        """Per omega: diverged or mostly saturated (:func:`~resetband.flags.flagged`)."""
        from .flags import flagged

        return flagged(self._diverged(), self.saturation, self.saturation_flag)

    def _diverged(self) -> NDArray[np.bool_]:
        return self.diverged if self.diverged.shape == self.s.shape else np.zeros(self.s.shape, bool)

    def to_pandas(self) -> pd.DataFrame:
        """One row per omega: ``omega``, ``s``, ``s_db``, ``s_q``, ``s_q_db``, ``resets_per_period``,
        ``diverged``, ``saturation``, ``saturation_total``, ``u_peak`` and ``flag``."""
        import pandas as pd

        n = self.s.shape
        extra = {k: getattr(self, k) for k in ("saturation", "saturation_total", "u_peak")}
        columns = {
            "omega": self.omega,
            "s": self.s,
            "s_db": self.s_db,
            "s_q": self.s_q,
            "s_q_db": self.s_q_db,
            "resets_per_period": self.resets_per_period,
            "diverged": self._diverged(),
            **{k: v if v.shape == n else np.full(n, np.nan) for k, v in extra.items()},
            "flag": self.flags,
        }
        return pd.DataFrame(columns)

    def plot(self, **kwargs: Any) -> ControlPlot:
        """S_sigma in dB against frequency (see :func:`resetband.plotting.s_sigma_plot`).

        Parameters
        ----------
        **kwargs
            Passed to :func:`resetband.plotting.s_sigma_plot`.
        """
        from .plotting import s_sigma_plot

        return s_sigma_plot([self], **kwargs)


class Loop:
    """A plant in closed loop with a reset controller at the sampling rate ``fs`` (Hz).

    Parameters
    ----------
    plant
        Strictly proper continuous plant (``StateSpace`` or python-control system), discretized by exact ZOH; or
        a :func:`~resetband.fit` result: its rational part is simulated and its measured delay compared with the
        ZOH + ``delay`` samples the loop represents (:class:`~resetband.DelayWarning` beyond a quarter sample).
    controller
        ``ResetSystem`` (or linear system), discretized by the trapezoidal rule with the reset-timing rule.
    fs
        Sampling rate in Hz.
    quantizer
        The encoder's :class:`Quantizer` (None: ideal sensor).
    reset
        A law of :mod:`resetband.reset` (:class:`ZeroCrossing`, the default; :class:`ResetBand`, :class:`NoReset`;
        the mitigations :class:`HysteresisBand`, :class:`AdaptiveBand`, :class:`TimeRegularized`, :class:`Shaped`,
        :class:`ObserverTrigger`) or a :class:`Schedule`.
    noise_std
        Standard deviation of Gaussian measurement noise added before quantization (m).
    seed
        Seed of the noise stream.
    disturbance
        Input disturbance added to ``u`` at the plant input (a signal or samples).
    divergence_bound
        |y| above this (m) means the loop diverged (default ``divergence_factor`` times the larger of the
        reference's peak and the quantizer's step; 1 m where both are zero).
    delay
        Computation/transport delay in whole samples (0 to :data:`MAX_DELAY`): ``u[k]``, computed from ``e[k]``,
        is applied to the plant over ``[t_(k+delay), t_(k+delay+1))``, zeros before.
    u_limit
        Actuator saturation: a magnitude ``U`` (the plant receives ``clip(u, -U, U)``) or a pair ``(lo, hi)``.
        Without ``anti_windup`` the controller is not told: its states integrate as if ``u`` were applied.
    anti_windup
        What the controller's integrating states do while ``u`` is beyond ``u_limit`` (needs one): None (nothing,
        the default), ``"clamp"`` or :class:`~resetband.Clamp` (conditional integration), or
        :class:`~resetband.BackCalculation` (``gain (sat(u) - u)`` into the states); see
        :mod:`resetband.antiwindup`.
    divergence_factor
        The divergence bounds relative to the problem (default :data:`DIVERGENCE_FACTOR`): ``|y|`` above this many
        times the reference's peak (unless ``divergence_bound`` is given) and, with ``u_limit``, the requested
        ``|u|`` above this many times the limit means the run diverged.
    """

    def __init__(
        self,
        plant: Any,
        controller: Any,
        fs: float,
        quantizer: Quantizer | None = None,
        reset: Law | Schedule | None = None,
        noise_std: float = 0.0,
        seed: int = 0,
        disturbance: Signal | ArrayLike | None = None,
        divergence_bound: float | None = None,
        delay: int = 0,
        u_limit: float | tuple[float, float] | None = None,
        anti_windup: str | _aw.Clamp | _aw.BackCalculation | None = None,
        divergence_factor: float = DIVERGENCE_FACTOR,
    ) -> None:
        check_orders(plant, controller)
        value = as_plant(plant, "plant")
        self.plant = value.rational()
        if self.plant.D != 0:
            raise invalid("plant", self.plant, "the plant must be strictly proper (D = 0)")
        if self.plant.order == 0:
            raise invalid("plant", self.plant, "the plant needs at least one state")
        self.controller: ResetSystem = as_reset_system(controller)
        self.fs = positive("fs", fs)
        _warn_above_nyquist(self.controller, self.fs)
        if quantizer is not None and not isinstance(quantizer, Quantizer):
            raise invalid("quantizer", quantizer, "must be a resetband.Quantizer or None")
        self.quantizer = quantizer
        self.reset = as_schedule(ZeroCrossing() if reset is None else reset)
        self.noise_std = positive("noise_std", noise_std) if noise_std != 0 else 0.0
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed < 2**64:
            raise invalid("seed", seed, "must be an integer in [0, 2**64)")
        self.seed = int(seed)
        self.disturbance = as_signal(disturbance, "disturbance")
        self.divergence_bound = None if divergence_bound is None else positive("divergence_bound", divergence_bound)
        self.delay = _delay(delay)
        self.u_limit = _u_limit(u_limit)
        self.anti_windup = _aw.as_anti_windup(anti_windup)
        if self.anti_windup is not None:
            if self.u_limit is None:
                raise invalid("anti_windup", anti_windup, "acts while the actuator is at its limit: give u_limit")
            _aw.check_gain(self.anti_windup, self.fs)
            self._anti_windup_wire = _aw.wire(self.anti_windup, self.controller)
        else:
            self._anti_windup_wire = None
        #: The plant's measured delay (s) of a fit or data (None: a model); compared with ZOH + ``delay``.
        self.plant_delay = value.delay
        if value.delay is not None:
            from .delay import check_delay

            check_delay(value.delay, self.fs, self.delay)

        self.divergence_factor = positive("divergence_factor", divergence_factor)

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickling: a Loop pickled before ``delay``, ``u_limit``, ``anti_windup`` or ``divergence_factor``
        existed loads with their defaults."""
        defaults = {"delay": 0, "u_limit": None, "anti_windup": None, "_anti_windup_wire": None}
        self.__dict__.update(defaults | {"divergence_factor": DIVERGENCE_FACTOR} | state)

    def __repr__(self) -> str:
        return (
            f"Loop(plant={self.plant!r}, controller={self.controller!r}, fs={self.fs:g}, "
            f"quantizer={self.quantizer!r}, reset={self.reset!r}, noise_std={self.noise_std:g}, "
            f"delay={self.delay}, u_limit={self.u_limit!r}"
            + ("" if self.anti_windup is None else f", anti_windup={self.anti_windup!r}")
            + ")"
        )

    def with_(self, **changes: Any) -> Loop:
        """A copy with some constructor arguments changed (``loop.with_(reset=ResetBand(2e-5))``).

        Parameters
        ----------
        **changes
            Constructor arguments of :class:`Loop` to replace (``plant``, ``controller``, ``fs``, ``quantizer``,
            ``reset``, ``noise_std``, ``seed``, ``disturbance``, ``divergence_bound``, ``delay``, ``u_limit``,
            ``anti_windup``, ``divergence_factor``). ``plant=PlantSet`` gives a :class:`~resetband.robust.LoopSet`,
            one loop per member.

        Returns
        -------
        Loop
        """
        args = {
            "plant": Plant(self.plant, "plant", self.plant, None, self.plant_delay),
            "controller": self.controller,
            "fs": self.fs,
            "quantizer": self.quantizer,
            "reset": self.reset,
            "noise_std": self.noise_std,
            "seed": self.seed,
            "disturbance": self.disturbance,
            "divergence_bound": self.divergence_bound,
            "delay": self.delay,
            "u_limit": self.u_limit,
            "anti_windup": self.anti_windup,
            "divergence_factor": self.divergence_factor,
        }
        unknown = set(changes) - set(args)
        if unknown:
            raise invalid("changes", sorted(unknown), f"must be among {sorted(args)}")
        from .plantset import PlantSet

        if isinstance(changes.get("plant"), PlantSet):  # one loop per member
            from .robust import LoopSet

            return LoopSet(self.with_(**{k: v for k, v in changes.items() if k != "plant"}), changes["plant"])
        return Loop(**{**args, **changes})

    # --- the wire format of the core -------------------------------------------------------------------------
    def _wire_loop(self) -> tuple[Any, ...]:
        p, c = self.plant, self.controller
        return ((p.A, p.B, p.C, p.D), (c.A, c.B, c.C, c.D), c.A_rho, self.fs, self._anti_windup_wire)

    def _steps(self, duration: float) -> int:
        x = positive("duration", duration) * self.fs - 1e-9
        if not x <= MAX_STEPS:
            raise invalid("duration", duration, f"at most {MAX_STEPS / self.fs:.3g} s ({MAX_STEPS} samples at fs)")
        return max(math.ceil(x), 1)

    def _window_step(self, t: float, n_steps: int) -> int:
        """The first sample with ``t_k >= t`` (to within rounding), clipped to the run."""
        x = finite("window_start", t) * self.fs - 1e-9
        return n_steps - 1 if x >= n_steps - 1 else 0 if x <= 0 else math.ceil(x)

    def _wire_scenario(
        self, reference: Signal | None, n_steps: int, window_start: int, loop_index: int = 0, signal_base: int = 0
    ) -> tuple[tuple[Any, ...], list[Any]]:
        q = self.quantizer
        bounds = divergence_bounds(self, peak(reference), self.u_limit)
        signals = [wire(reference, n_steps, "reference"), wire(self.disturbance, n_steps, "disturbance")]
        scenario = (
            loop_index,
            None if q is None else (q.q, q.mode, q.saturation),
            self.noise_std,
            self.seed,
            self.reset.wire(self),
            signal_base,
            signal_base + 1,
            n_steps,
            window_start,
            bounds,
            (self.delay, self.u_limit),
        )
        return scenario, signals

    # --- runs ----------------------------------------------------------------------------------------------------
    def simulate(
        self,
        reference: Signal | ArrayLike,
        duration: float,
        record: bool = True,
        window_start: float | None = None,
    ) -> SimulationResult:
        """Simulates ``duration`` seconds from rest.

        ``reference``: a :class:`Sine`, :class:`MultiSine` or samples (one per ``1/fs``). Metrics cover
        ``t >= window_start`` (default: the S_sigma window of a periodic reference, else the second half).
        Raises :class:`~resetband.DivergenceError` if the loop diverges; warns
        :class:`~resetband.units.UnitsWarning` when the quantizer step or the noise exceeds a quarter of the
        reference's peak, or a band exceeds it (:func:`~resetband.units.check_units`).

        Parameters
        ----------
        reference
            A :class:`Sine`, :class:`MultiSine` or samples (one per ``1/fs``, m).
        duration
            Length of the run (s); ``ceil(duration fs)`` samples.
        record
            Keep the trajectories (False: metrics only, faster and without memory per sample).
        window_start
            Metrics cover ``t >= window_start`` (s); default: the last two periods of a periodic reference, else
            the second half.

        Returns
        -------
        SimulationResult
            The arrays per sample (empty unless ``record``) and the metrics over the window.

        Raises
        ------
        DivergenceError
            If the loop diverges.

        Examples
        --------
        >>> import resetband as rb
        >>> ex = rb.examples.mass()
        >>> res = ex.loop().simulate(rb.Sine(5e-3, 50.0), 2.0)
        >>> res.n_resets > 0
        True
        """
        ref = check_reference(self, as_signal(reference, "reference"), "reference")
        check_units(peak(ref), None if self.quantizer is None else self.quantizer.q, self.noise_std, self.reset)
        n = self._steps(duration)
        if record and n * _BYTES_PER_SAMPLE > MAX_RECORD_BYTES:
            raise invalid(
                "duration",
                duration,
                f"recording {n} samples needs about {n * _BYTES_PER_SAMPLE / 1e9:.1f} GB (limit "
                f"{MAX_RECORD_BYTES / 1e9:.1f} GB): pass record=False for metrics only, or simulate less",
            )
        if window_start is None:
            if isinstance(ref, Sampled):
                window_start = duration / 2
            else:
                window_start = max(0.0, duration - 2 * ref.period)  # type: ignore[union-attr]
        k0 = self._window_step(window_start, n)
        scenario, signals = self._wire_scenario(ref, n, k0)
        metrics, traj = _core.simulate(self._wire_loop(), signals, scenario, record)
        t = np.arange(n) / self.fs if record else np.zeros(0)
        arrays = traj or {k: np.zeros(0) for k in ("r", "y", "y_q", "e", "e_q", "u")} | {"reset": np.zeros(0, bool)}
        extra = {k: float(metrics.pop(k)) for k in ("saturation_window", "saturation_total", "u_peak")}
        return SimulationResult(
            t=t,
            metrics=metrics,
            window_start=k0 / self.fs,
            saturation=extra["saturation_window"],
            saturation_total=extra["saturation_total"],
            u_peak=extra["u_peak"],
            **arrays,
        )

    def s_sigma(
        self,
        omega: ArrayLike,
        amplitude: float,
        periods: float = 2,
        settle: float | None = None,
        label: str = "",
    ) -> SSigmaResult:
        """``S_sigma(omega) = max |e(t)| / amplitude`` over the last ``periods`` periods after ``settle`` (default
        ``max(1 s, 20 periods)``) for a sine reference at each omega (rad/s), run in parallel by the core. A run
        that diverges gives NaN (``diverged=True``) and one :class:`~resetband.errors.DivergenceWarning`.

        Parameters
        ----------
        omega
            Reference frequencies (rad/s, > 0), 1-D.
        amplitude
            Reference amplitude (m).
        periods
            Length of the steady-state window in periods.
        settle
            Time (s) before the window, default ``max(1 s, 20 periods)``.
        label
            Legend label of the result.

        Returns
        -------
        SSigmaResult
            ``s`` (true error), ``s_q`` (measured error), resets per period, per omega.
        """
        from .sweep import run_scenarios, warn_diverged

        w = finite_array("omega", omega, 1)
        if np.any(w <= 0):
            raise invalid("omega", w.tolist(), "frequencies must be > 0 rad/s")
        amp = positive("amplitude", amplitude)
        if amp > MAX_AMPLITUDE:
            raise invalid("amplitude", amplitude, f"must be at most {MAX_AMPLITUDE:g} m")
        check_reference(self, Sine(amp, float(w[0])), "amplitude")
        positive("periods", periods)
        if settle is not None and finite("settle", settle) < 0:
            raise invalid("settle", settle, "must be >= 0 s")
        check_s_sigma_window(self.fs, w, periods, settle)
        check_units(amp, None if self.quantizer is None else self.quantizer.q, self.noise_std, self.reset)
        specs = []
        for wk in w:
            start, duration = steady_state_window(float(wk), periods, settle)
            specs.append((self, Sine(amp, float(wk)), duration, start))
        metrics = run_scenarios(specs)
        fields = s_sigma_fields(metrics, amp, periods)

        def describe(i: int) -> str:
            run = f"omega = {w[i]:.6g} rad/s, amplitude = {amp:g} m, reset = {self.reset!r}, seed = {self.seed}"
            return f"{run}, window from t = {specs[i][3]:.4g} s{_divergence_note(metrics, i)}"

        warn_diverged(fields["diverged"], describe, saturation=fields["saturation"])
        return SSigmaResult(omega=w, amplitude=amp, label=label, **fields)

    def sampled_stability(self) -> SampledStability:
        """The z-plane poles of the sampled BLS loop with its delay (:func:`resetband.sampled.sampled_stability`)."""
        from .sampled import sampled_stability

        return sampled_stability(self.plant, self.controller, self.fs, self.delay)
