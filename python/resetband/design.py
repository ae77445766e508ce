"""Controller design from a target crossover and phase margin: the CgLp element and the CgLp-PID.

The CgLp (Saikumar, Sinha, HosseinNia, "Constant in gain Lead in phase element", IEEE/ASME TMech 2019) is
GFORE(wra, gamma) followed by the lead ``(s/wr + 1)/(s/wf + 1)`` (:func:`~resetband.elements.cglp`). Designed on
its sinusoidal-input describing function (eq. (G), :func:`~resetband.describing.sidf`), not on its base linear
system: at ``omega_c`` the first harmonic ``H_1`` has unit gain and the requested phase lead.

The CgLp-PID (:func:`~resetband.elements.cglp_pid`) follows the TU Delft design rule (public examples of
XZ-TUD/Phase_Lead_Shaped_Reset_Control, ``Shaped_CgLp_PID_sys_Design1.m``), on the describing-function loop
``L_DF = P H_1 (lead) K (1 + wi/s)``:

- ``wi = wi_ratio omega_c`` (convention: 0.1);
- the CgLp from :func:`design_cglp` with ``wf = wf_ratio omega_c`` (convention: 10), or the one given;
- the tamed lead ``(s/wd + 1)/(s/wt + 1)`` centred on ``omega_c`` supplies the phase that remains,
  ``phi = -180 + pm - arg P(j omega_c) - arg PI(j omega_c) - arg H_1(j omega_c)``, with
  ``d = tan((phi + 90 deg)/2)``, ``wd = omega_c / d``, ``wt = omega_c d`` (its phase at ``omega_c`` is
  ``2 atan(d) - 90 deg = phi``);
- ``K`` from ``|L_DF(j omega_c)| = 1``.

Loop-shaping filters (:mod:`resetband.filters`) sit in series after the CgLp-PID: their phase at ``omega_c``
enters ``phi`` and their gain ``K``, so the loop with them still meets ``omega_c`` and ``pm``. Every design carries
the verdicts of its base linear loop, its describing-function loop and, with ``fs`` on a model, its sampled loop
(:mod:`resetband.nyquist`, :mod:`resetband.sampled`), and warns when one is unstable.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._lazy import scipy
from ._validate import finite, in_range, invalid, positive
from .describing import Method, calibrate_gain, sidf
from .elements import cglp as cglp_element
from .elements import cglp_pid, fore
from .errors import InvalidParameterError, UnstableDesignWarning
from .filters import Filter, as_filters, check_nyquist
from .margins import Margins, margins
from .plant import as_plant
from .resonances import find_resonances
from .robust_design import design_on_nominal
from .sampled import SampledStability, sampled_stability
from .systems import ResetSystem, series

if TYPE_CHECKING:
    from .plotting import ControlPlot

__all__ = ["CgLpDesign", "CgLpPIDDesign", "cglp_max_phase", "design_cglp", "design_cglp_pid"]

#: The search range of ``x = omega_c / wra`` (the solution with the smallest ``x`` is taken).
_X_RANGE = (1e-3, 1e8)
#: Default CgLp share of the lead the loop needs, and its cap as a fraction of the CgLp's reachable maximum.
CGLP_SHARE = 1.0 / 3.0
CGLP_CAP = 0.8
#: A first-order tamed lead gives less than this phase (deg): ``d = tan((phi + 90)/2)`` is infinite at 90.
TAMED_LEAD_LIMIT = 90.0


def _cglp_gamma(gamma: Any) -> float:
    """The CgLp's reset ratio, in (-1, 1]: at ``gamma = -1`` the lead's limit of :func:`cglp_max_phase` does not
    hold (``1 + gamma = 0``; the reachable lead is about a third of it)."""
    g = in_range("gamma", gamma, -1.0, 1.0)
    if g == -1.0:
        raise invalid(
            "gamma",
            gamma,
            "must be in (-1, 1] for a CgLp design: at gamma = -1 the lead's limit "
            "atan((4/pi)(1 - gamma)/(1 + gamma)) does not hold",
        )
    return g


def _plant_lag(deg: float) -> float:
    """A plant's phase ``deg`` as a lag in (-360, 0] (the budget's convention: an integrator is -90, a mass -180)."""
    return deg - 360.0 * math.ceil(deg / 360.0)


def _wrap180(deg: float) -> float:
    """``deg`` wrapped into (-180, 180]."""
    return 180.0 - (180.0 - deg) % 360.0


# --- CgLp ---------------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class CgLpDesign:
    """A CgLp designed by :func:`design_cglp`.

    Attributes
    ----------
    element
        The CgLp, :func:`~resetband.elements.cglp` ``(wra, wr, wf, gamma)``.
    omega_c
        Design frequency (rad/s).
    phase
        Phase lead of ``H_1(j omega_c)`` (deg), as designed (for a CgLp given to :func:`design_cglp_pid`: its own).
    max_phase
        The largest lead (deg) a unit-gain CgLp with this ``gamma`` and ``wf / omega_c`` reaches at ``omega_c``
        (:func:`cglp_max_phase`).
    wra, wr, wf, gamma
        The element's parameters (rad/s; reset ratio).
    """

    element: ResetSystem
    omega_c: float
    phase: float
    max_phase: float
    wra: float
    wr: float
    wf: float
    gamma: float

    @property
    def params(self) -> dict[str, float]:
        """``{wra, wr, wf, gamma}``: the keyword arguments of :func:`~resetband.elements.cglp`."""
        return {"wra": self.wra, "wr": self.wr, "wf": self.wf, "gamma": self.gamma}

    @property
    def h1(self) -> complex:
        """``H_1(j omega_c)``, the SIDF of the element at the design frequency."""
        return complex(sidf(self.element, [self.omega_c])[0])


def _gfore_sidf(x: NDArray[np.float64], gamma: float) -> NDArray[np.complex128]:
    """SIDF of GFORE(wra, gamma) at ``omega = x wra``: it depends on ``omega / wra`` only (time scaling)."""
    return sidf(fore(1.0, gamma), x)


def _unit_gain_wr(g: NDArray[np.complex128], a: float) -> NDArray[np.float64]:
    """``omega_c / wr`` that makes ``|H_1| = |g| |1 + j omega_c/wr| / |1 + j a| = 1`` (``a = omega_c / wf``);
    NaN where ``|g| >= 1`` (no lead can compensate: it would need ``wr >= wf``)."""
    r2 = (1.0 + a * a) / np.abs(g) ** 2 - 1.0
    with np.errstate(invalid="ignore"):
        return np.where(np.abs(g) < 1.0, np.sqrt(r2), np.nan)


def _cglp_phase(x: NDArray[np.float64], gamma: float, a: float) -> NDArray[np.float64]:
    """Phase (deg) of the unit-gain CgLp at ``omega_c`` as a function of ``x = omega_c / wra``."""
    g = _gfore_sidf(x, gamma)
    b = _unit_gain_wr(g, a)
    return np.degrees(np.angle(g) + np.arctan(b) - math.atan(a))


def _max_phase(gamma: float, a: float) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """The supremum of :func:`_cglp_phase` over ``x > 0``, with the search grid and the phase on it."""
    lo, hi = _X_RANGE
    x = np.geomspace(lo, hi, 20 * round(math.log10(hi / lo)) + 1)
    phase = _cglp_phase(x, gamma, a)
    # x -> inf: GFORE -> wra/(j omega) (1 + j (4/pi)(1 - gamma)/(1 + gamma)) (the GCI of eq. (Theta) with A = 0)
    # and the lead -> 90 deg - atan(a)
    limit = math.degrees(math.atan2(4.0 * (1.0 - gamma), math.pi * (1.0 + gamma)) - math.atan(a))
    return max(limit, float(np.nanmax(phase))), x, phase


def cglp_max_phase(gamma: float = 0.0, wf_ratio: float = 10.0) -> float:
    """The largest phase lead (deg) of a unit-gain first-order CgLp at ``omega_c``, with ``wf = wf_ratio omega_c``.

    The lead of ``H_1(j omega_c)`` grows with ``omega_c / wra`` towards
    ``atan((4/pi)(1 - gamma)/(1 + gamma)) - atan(1 / wf_ratio)`` (the generalized Clegg integrator's lead over an
    integrator, less the lead's pole), approached as ``wra, wr -> 0``: 46.14 deg for ``gamma = 0``, 17.29 deg for
    ``gamma = 0.5`` at ``wf_ratio = 10``. A lead at or above it cannot be designed.

    Parameters
    ----------
    gamma
        Reset ratio of the GFORE, in (-1, 1].
    wf_ratio
        ``wf / omega_c`` (> 0).
    """
    g = _cglp_gamma(gamma)
    return _max_phase(g, 1.0 / positive("wf_ratio", wf_ratio))[0]


def design_cglp(omega_c: float, phase: float, gamma: float = 0.0, wf: float | None = None) -> CgLpDesign:
    """The first-order CgLp whose SIDF at ``omega_c`` has unit gain and ``phase`` degrees of lead.

    Solved on the SIDF (eq. (G)) of GFORE(wra, gamma) times the lead ``(j omega/wr + 1)/(j omega/wf + 1)``.
    Parametrized by ``x = omega_c / wra``: the GFORE's SIDF ``g(x)`` depends on ``x`` only, the unit-gain condition
    gives ``wr`` in closed form, ``(omega_c/wr)^2 = (1 + (omega_c/wf)^2) / |g(x)|^2 - 1``, and Brent's method
    solves ``arg g(x) + atan(omega_c/wr) - atan(omega_c/wf) = phase`` for ``x`` on ``log x``. Convention: the
    smallest such ``x`` (the largest ``wra``), found by bracketing on a grid over ``x`` in [1e-3, 1e8]; the
    lead grows monotonically with ``x`` beyond a shallow dip, so this is the one solution with positive lead.

    Parameters
    ----------
    omega_c
        Design frequency (rad/s, > 0).
    phase
        Phase lead of ``H_1(j omega_c)`` (deg), in (0, :func:`cglp_max_phase`).
    gamma
        Reset ratio, in (-1, 1].
    wf
        The lead's pole (rad/s); default ``10 omega_c``.

    Returns
    -------
    CgLpDesign
        The element and its parameters; ``|H_1(j omega_c)| = 1`` to 1e-12 and its angle equals ``phase`` to 1e-8
        deg.

    Raises
    ------
    InvalidParameterError
        If ``phase`` is not in (0, maximum), naming the maximum for this ``gamma``.
    """
    wc = positive("omega_c", omega_c)
    target = finite("phase", phase)
    g = _cglp_gamma(gamma)
    f = 10.0 * wc if wf is None else positive("wf", wf)
    a = wc / f
    best, x, ph = _max_phase(g, a)
    if not 0.0 < target < best:
        limit = (
            f"must be in (0, {best:.4f}) deg: a unit-gain CgLp with gamma = {g:g} and wf = {f / wc:.4g} omega_c gives "
            f"at most {best:.4f} deg of lead (approached as wra -> 0)"
            if best > 0
            else f"no lead is possible with gamma = {g:g} and wf = {f / wc:.4g} omega_c: the unit-gain CgLp lags at "
            "every wra"
        )
        raise invalid("phase", phase, limit)
    above = np.nonzero((ph[:-1] < target) & (ph[1:] >= target))[0]
    if above.size == 0:
        raise invalid(
            "phase",
            phase,
            f"is within {best - float(np.nanmax(ph)):.2g} deg of the maximum {best:.4f} deg: the CgLp would need "
            f"wra < omega_c / {_X_RANGE[1]:g}",
        )
    k = int(above[0])

    def residual(logx: float) -> float:
        return float(_cglp_phase(np.array([math.exp(logx)]), g, a)[0]) - target

    logx = scipy.optimize.brentq(residual, math.log(x[k]), math.log(x[k + 1]), xtol=1e-15, rtol=4 * np.finfo(float).eps)
    xs = math.exp(logx)
    b = float(_unit_gain_wr(_gfore_sidf(np.array([xs]), g), a)[0])
    wra, wr = wc / xs, wc / b
    return CgLpDesign(cglp_element(wra, wr, f, g), wc, target, best, wra, wr, f, g)


def _given_cglp(cglp: Any, omega_c: float) -> CgLpDesign:
    """A CgLp passed to :func:`design_cglp_pid`: a :class:`CgLpDesign`, a mapping of :func:`cglp`'s keywords, or a
    :class:`ResetSystem` with :func:`cglp`'s matrices (its parameters read back and the matrices checked)."""
    keys = ("wra", "wr", "wf", "gamma")
    if isinstance(cglp, CgLpDesign):
        element = cglp.element
    elif isinstance(cglp, Mapping):
        if set(cglp) != set(keys):
            raise invalid("cglp", dict(cglp), "a mapping must have exactly the keys wra, wr, wf, gamma")
        element = cglp_element(**cglp)
    elif isinstance(cglp, ResetSystem):
        try:
            wf = -float(cglp.A[1, 1])
            element = cglp_element(-float(cglp.A[0, 0]), wf / float(cglp.C[0]), wf, float(cglp.A_rho[0]))
        except (IndexError, ZeroDivisionError, InvalidParameterError):
            element = None
        names = ("A", "B", "C", "D", "A_rho")
        if element is None or not all(
            np.shape(getattr(element, m)) == np.shape(getattr(cglp, m))
            and np.allclose(getattr(element, m), getattr(cglp, m), rtol=1e-12, atol=0)
            for m in names
        ):
            raise invalid("cglp", cglp, "must be a first-order CgLp: its matrices are not those of resetband.cglp")
    else:
        raise invalid("cglp", type(cglp).__name__, "must be a CgLpDesign, a resetband.cglp element or a mapping")
    # the parameters, read back from the element's matrices (A = [[-wra, 0], [wf, -wf]], C = [wf/wr, 1 - wf/wr])
    wra, wf = -float(element.A[0, 0]), -float(element.A[1, 1])
    p = dict(zip(keys, (wra, wf / float(element.C[0]), wf, float(element.A_rho[0])), strict=True))
    phase = math.degrees(float(np.angle(sidf(element, [omega_c])[0])))
    best = _max_phase(p["gamma"], omega_c / wf)[0]
    return CgLpDesign(element, omega_c, phase, best, **p)


# --- CgLp-PID -----------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class CgLpPIDDesign:
    """A CgLp-PID designed by :func:`design_cglp_pid`.

    Attributes
    ----------
    controller
        The :class:`~resetband.systems.ResetSystem` of :func:`~resetband.elements.cglp_pid` ``(**params)``.
    params
        ``K, wi, wd, wt, wra, wr, wf, gamma``: the keyword arguments of :func:`~resetband.elements.cglp_pid`.
    plant
        The plant designed on (a model or measured data).
    omega_c, pm
        The targets: crossover (rad/s) and phase margin (deg) of the describing-function loop.
    cglp
        The CgLp (:class:`CgLpDesign`; its ``phase`` is its lead at ``omega_c``).
    budget
        Phase (deg) at ``omega_c`` of ``plant`` (wrapped into (-360, 0]), ``PI`` ``K(1 + wi/s)``, ``CgLp``
        (``arg H_1``), ``tamed lead`` and ``total`` (their sum, ``= pm - 180`` modulo 360).
    crossovers, phase_margins
        Every crossover (rad/s, ascending) of ``L_DF`` in ``omega_range`` and the phase margin (deg) at each.
    omega_range
        The frequency range (rad/s) searched for crossovers.
    filters
        The loop-shaping filters in series after the CgLp-PID (:mod:`resetband.filters`), in signal order.
    bls_margins, df_margins
        :func:`~resetband.margins.margins` of the base linear and of the describing-function loop over
        ``omega_range``, each with its verdict.
    sampled
        With ``fs``: the sampled base linear loop's poles (:func:`~resetband.sampled.sampled_stability`) on the
        plant model; None without ``fs`` or on measured data.
    """

    controller: ResetSystem
    params: dict[str, Any]
    plant: Any
    omega_c: float
    pm: float
    cglp: CgLpDesign
    budget: dict[str, float]
    crossovers: NDArray[np.float64]
    phase_margins: NDArray[np.float64]
    omega_range: tuple[float, float]
    filters: tuple[Filter, ...] = ()
    bls_margins: Margins | None = None
    df_margins: Margins | None = None
    sampled: SampledStability | None = None

    @property
    def stable(self) -> bool | None:
        """The base linear loop's verdict (closed-loop poles of a model, Nyquist count on measured data)."""
        return None if self.bls_margins is None else self.bls_margins.stable

    @property
    def df_stable(self) -> bool | None:
        """The describing-function loop's Nyquist count: a prediction, not a proof (:func:`resetband.hbeta`)."""
        return None if self.df_margins is None else self.df_margins.stable

    @property
    def sampled_stable(self) -> bool | None:
        """The sampled base linear loop's verdict (with ``fs`` on a model), None otherwise."""
        return None if self.sampled is None else self.sampled.stable

    @property
    def verdicts(self) -> list[str]:
        """One line per verdict: BLS, DF and (with ``fs``) the sampled loop."""
        out = [m.verdict for m in (self.bls_margins, self.df_margins) if m is not None]
        return out + ([str(self.sampled)] if self.sampled is not None else [])

    def margins(self, method: Method = "df") -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Crossovers (rad/s) and phase margins (deg) of the DF (``"df"``) or base linear (``"bls"``) loop.

        Parameters
        ----------
        method
            ``"df"``: the describing-function loop designed on; ``"bls"``: the base linear loop (reset disabled),
            searched over :attr:`omega_range`.

        Returns
        -------
        tuple
            ``(crossovers, phase_margins)``, arrays in rad/s and deg.
        """
        if method == "df":
            return self.crossovers, self.phase_margins
        if method == "bls":
            m = self.bls_margins or margins(self.plant, self.controller, "bls", omega_range=self.omega_range)
            return m.crossovers, m.phase_margins
        raise invalid("method", method, "must be 'df' (describing-function loop) or 'bls' (base linear loop)")

    def plot(self, omega: ArrayLike | None = None, ax: Any = None) -> ControlPlot:
        """Bode plot of the BLS and DF open loops (:func:`~resetband.plotting.open_loop_plot`) with the targets:
        ``omega_c`` at 0 dB and the phase ``pm - 180`` deg. ``omega`` defaults to ``omega_c`` / 100 ... x 100 (within
        ``omega_range``).

        Parameters
        ----------
        omega
            Frequencies (rad/s), or None for the default above.
        ax
            Two axes (magnitude, phase), or None for a new figure.
        """
        from .plotting import open_loop_plot

        if omega is None:
            lo, hi = self.omega_range
            omega = np.geomspace(max(lo, self.omega_c / 100), min(hi, self.omega_c * 100), 400)
        cp = open_loop_plot(self.plant, self.controller, omega, ax=ax)
        mag, phase = cp.axes
        target = {"color": "C3", "marker": "x", "markersize": 9, "linestyle": "none", "zorder": 5}
        (m,) = mag.plot([self.omega_c], [0.0], label=f"target ω_c = {self.omega_c:.4g} rad/s", **target)
        (p,) = phase.plot([self.omega_c], [self.pm - 180.0], label=f"target PM = {self.pm:g}°", **target)
        phase.axhline(self.pm - 180.0, color="C3", linewidth=0.6, linestyle=":")
        cp.lines["target"] = [m, p]
        mag.legend(loc="best", fontsize="small")
        return cp

    def __str__(self) -> str:
        return _table(self)


def _table(d: CgLpPIDDesign) -> str:
    """The design as text: the parameters, the phase budget at omega_c and every crossover with its margin."""
    p = {k: v for k, v in d.params.items() if k != "filters"}
    lines = [
        f"CgLp-PID designed for crossover {d.omega_c:.6g} rad/s ({d.omega_c / (2 * math.pi):.5g} Hz), "
        f"phase margin {d.pm:g} deg on the describing-function loop",
        "  " + ", ".join(f"{k} = {v:.6g}" for k, v in p.items()),
        f"  phase budget at omega_c (deg)      CgLp max lead for gamma = {d.cglp.gamma:g}: {d.cglp.max_phase:.2f} deg",
    ]
    lines += [f"    {name:<12} {value:9.3f}" for name, value in d.budget.items()]
    lines.append(f"    {'margin':<12} {_wrap180(180.0 + d.budget['total']):9.3f}")
    n = d.crossovers.size
    lines.append(f"  DF-loop crossovers in [{d.omega_range[0]:.4g}, {d.omega_range[1]:.4g}] rad/s: {n}")
    lines += [
        f"    {w:10.6g} rad/s ({w / (2 * math.pi):8.5g} Hz)  phase margin {m:8.3f} deg"
        for w, m in zip(d.crossovers, d.phase_margins, strict=True)
    ]
    if d.filters:
        lines.append("  filters after the CgLp-PID: " + "; ".join(repr(f) for f in d.filters))
    lines += [f"  {v}" for v in d.verdicts]
    return "\n".join(lines)


def _check_given(name: str, value: float, default: float, actual: float) -> None:
    """With a ``cglp`` given, a design input left at its default is taken from it; another value must match it."""
    if value != default and not math.isclose(value, actual, rel_tol=1e-9, abs_tol=1e-12):
        raise invalid(name, value, f"contradicts the cglp given ({name} = {actual:.6g}); leave it out or match it")


def _omega_range(plant: Any, omega_c: float) -> tuple[float, float]:
    """Where crossovers are searched: ``omega_c`` / 1000 ... x 1000, within the data of a measured plant."""
    lo, hi = omega_c / 1e3, omega_c * 1e3
    measured = as_plant(plant).omega_range
    if measured is None:
        return lo, hi
    if not measured[0] <= omega_c <= measured[1]:
        raise invalid(
            "omega_c",
            omega_c,
            f"must lie in the measured range {measured[0]:.6g} .. {measured[1]:.6g} rad/s of the plant data",
        )
    return max(lo, measured[0]), min(hi, measured[1])


@design_on_nominal()
def design_cglp_pid(
    plant: Any,
    omega_c: float,
    pm: float,
    gamma: float = 0.0,
    cglp_phase: float | None = None,
    cglp: Any = None,
    wi_ratio: float = 0.1,
    wf_ratio: float = 10.0,
    filters: Sequence[Any] | None = None,
    fs: float | None = None,
    delay: int = 0,
    open_loop_unstable: int = 0,
) -> CgLpPIDDesign:
    """A CgLp-PID whose describing-function loop crosses over at ``omega_c`` with phase margin ``pm``.

    The TU Delft rule (module docstring): ``wi = wi_ratio omega_c``; the CgLp from :func:`design_cglp` at
    ``omega_c`` with ``wf = wf_ratio omega_c`` (or ``cglp``); the tamed lead centred on ``omega_c``,
    ``wd = omega_c / d``, ``wt = omega_c d``, ``d = tan((phi + 90)/2)``, supplying
    ``phi = -180 + pm - arg P - arg PI - arg H_1`` (wrapped into (-180, 180]) at ``omega_c``; ``K`` from
    ``|L_DF(j omega_c)| = 1`` (:func:`~resetband.describing.calibrate_gain`).

    Default split (``cglp_phase=None``): the CgLp gives a third of the lead the loop needs above the PI,
    ``-180 + pm - arg P - arg PI``, as in the paper's two tables (14.3 of 45.7 deg), capped at 80 % of
    :func:`cglp_max_phase` (towards the maximum, ``wra`` and ``wr`` fall far below ``omega_c`` and the element's
    higher harmonics grow); the tamed lead gives the rest.

    Parameters
    ----------
    plant
        A model (resetband or python-control LTI) or measured frequency-response data.
    omega_c
        Target crossover (rad/s, > 0).
    pm
        Target phase margin (deg), in (0, 180).
    gamma
        Reset ratio of the designed CgLp, in (-1, 1]. With ``cglp`` given, leave it at 0 or give the cglp's.
    cglp_phase
        Lead of the designed CgLp at ``omega_c`` (deg); default: the split above. Not with ``cglp``.
    cglp
        A CgLp to use instead of designing one: :func:`~resetband.elements.cglp` ``(wra, wr, wf, gamma)``, a
        :class:`CgLpDesign` or a mapping of those four keywords.
    wi_ratio
        ``wi / omega_c`` (> 0).
    wf_ratio
        ``wf / omega_c`` of the designed CgLp (> 0). With ``cglp`` given, leave it at 10 or give the cglp's.
    filters
        Loop-shaping filters (:func:`~resetband.filters.notch`, ``lowpass``, ``lowpass2``, ``lti_filter``, or any
        stable proper model) in series after the CgLp-PID: their gain at ``omega_c`` enters ``K`` and their phase
        the lead budget (``budget["filters"]``), so the loop still crosses over at ``omega_c`` with ``pm``.
    fs
        Sampling rate (Hz) of the loop: filters must lie below its Nyquist frequency, and the sampled base linear
        loop's verdict is computed on a plant model (``.sampled``).
    delay
        Computation delay (samples) of the sampled loop.
    open_loop_unstable
        Unstable poles of measured plant data, for the Nyquist verdicts.

    Returns
    -------
    CgLpPIDDesign
        ``str()`` of it is the phase budget table with every crossover and the verdicts. ``.controller`` is
        ``series(cglp_pid(**params), *filters)``; ``.params`` lists the filters (``{kind: params}``) under
        ``"filters"`` when there are any. An unstable design (BLS, DF prediction or sampled loop) warns
        :class:`~resetband.errors.UnstableDesignWarning` naming the frequency and, where it is a plant resonance
        above ``omega_c``, a notch there or :func:`~resetband.loopshape.shape_loop`.

    Raises
    ------
    InvalidParameterError
        For parameters out of range; if the loop needs no lead (``phi < 0``) or more than a tamed lead gives
        (``phi >= 90`` deg), naming the lead needed.
    """
    wc = positive("omega_c", omega_c)
    margin = finite("pm", pm)
    if not 0.0 < margin < 180.0:
        raise invalid("pm", pm, "the phase margin must be in (0, 180) deg")
    g = _cglp_gamma(gamma)
    wi = positive("wi_ratio", wi_ratio) * wc
    fr = positive("wf_ratio", wf_ratio)
    plant = as_plant(plant)
    rng = _omega_range(plant, wc)
    shaping = tuple(as_filters(filters))
    if fs is not None:
        check_nyquist(shaping, positive("fs", fs))
    pi_phase = -math.degrees(math.atan(wi / wc))
    p_phase = _plant_lag(math.degrees(float(np.angle(plant.response([wc])[0]))))
    f_phase = sum(math.degrees(float(np.angle(f.frequency_response([wc])[0]))) for f in shaping)
    needed = -180.0 + margin - p_phase - pi_phase - f_phase  # not wrapped: a mass at pm = 179 deg needs +184.7 deg
    if cglp is None:
        if cglp_phase is None:
            if needed <= 0:
                raise invalid(
                    "pm",
                    pm,
                    f"the plant and the PI alone give a phase margin of {_wrap180(180 + p_phase + pi_phase):.2f} deg "
                    f"at omega_c = {wc:g} rad/s: the loop needs {needed:.2f} deg of lead, none for a CgLp-PID to add",
                )
            phase = min(CGLP_SHARE * needed, CGLP_CAP * cglp_max_phase(g, fr))
        else:
            phase = finite("cglp_phase", cglp_phase)
        try:
            element = design_cglp(wc, phase, g, fr * wc)
        except InvalidParameterError as exc:
            # the automatic phase stays below the CgLp's largest lead: only a gamma (with wf) that gives no lead
            # at all fails here
            name, value = ("gamma", gamma) if cglp_phase is None else ("cglp_phase", cglp_phase)
            raise invalid(name, value, str(exc).split(": ", 1)[-1]) from exc
    else:
        if cglp_phase is not None:
            raise invalid("cglp_phase", cglp_phase, "give cglp_phase (a CgLp to design) or cglp, not both")
        element = _given_cglp(cglp, wc)
        _check_given("gamma", g, 0.0, element.gamma)
        _check_given("wf_ratio", fr, 10.0, element.wf / wc)
    phi = needed - element.phase
    if not 0.0 <= phi < TAMED_LEAD_LIMIT:
        what = (
            "a negative lead: the CgLp already gives more than the loop needs (lower cglp_phase or raise pm)"
            if phi < 0
            else f"a tamed lead (s/wd + 1)/(s/wt + 1) gives less than {TAMED_LEAD_LIMIT:g} deg (lower pm, or give "
            "the CgLp more lead)"
        )
        raise invalid(
            "pm",
            pm,
            f"at omega_c = {wc:g} rad/s the tamed lead would have to supply {phi:.2f} deg "
            f"(loop needs {needed:.2f} deg, CgLp gives {element.phase:.2f} deg): {what}",
        )
    d = math.tan(math.radians((phi + 90.0) / 2.0))
    shape = {"wi": wi, "wd": wc / d, "wt": wc * d, **element.params}
    k = calibrate_gain(plant, series(cglp_pid(K=1.0, **shape), *shaping), wc, "df")
    params: dict[str, Any] = {"K": k, **shape}
    controller = series(cglp_pid(**params), *shaping)
    if shaping:
        params["filters"] = [f.spec for f in shaping]
    budget = {"plant": p_phase - 360.0 * math.ceil(p_phase / 360.0), "PI": pi_phase, "CgLp": element.phase,
              "tamed lead": phi}  # fmt: skip
    if shaping:
        budget["filters"] = f_phase
    budget["total"] = sum(budget.values())
    df = margins(plant, controller, "df", omega_range=rng, open_loop_unstable=open_loop_unstable)
    bls = margins(plant, controller, "bls", omega_range=rng, open_loop_unstable=open_loop_unstable)
    sampled = None
    if fs is not None and not plant.is_data:
        sampled = sampled_stability(plant, controller, fs, delay)
    design = CgLpPIDDesign(
        controller, params, plant.source, wc, margin, element, budget, df.crossovers, df.phase_margins, rng,
        filters=shaping, bls_margins=bls, df_margins=df, sampled=sampled,
    )  # fmt: skip
    warn_unstable(design, stacklevel=2)
    return design


def warn_unstable(d: CgLpPIDDesign, stacklevel: int = 2) -> None:
    """Warns :class:`~resetband.errors.UnstableDesignWarning` when a verdict of ``d`` is unstable: the loop, the
    frequency of its unstable pole or encirclement and, when that is a plant resonance above ``omega_c`` (within
    20 %), a notch there or :func:`~resetband.loopshape.shape_loop`."""
    bad = [(m.stability.omega, m.verdict) for m in (d.bls_margins, d.df_margins) if m is not None and m.stable is False]
    if d.sampled is not None and not d.sampled.stable:
        bad.append((d.sampled.natural_frequency, str(d.sampled)))
    if not bad:
        return
    lines = [text for _, text in bad]
    lines.append(advice(d.plant, d.omega_c, [w for w, _ in bad if w is not None], d.omega_range))
    message = "the designed loop is unstable: " + "; ".join(lines)
    warnings.warn(message, UnstableDesignWarning, stacklevel=stacklevel + 1)


def advice(plant: Any, omega_c: float, omegas: Sequence[float], omega_range: tuple[float, float]) -> str:
    """What to change for an instability at ``omegas`` (rad/s): a notch (or ``shape_loop``) where one is a plant
    resonance above ``omega_c`` (within 20 %), otherwise phase lead at the crossover or a lower gain."""
    from .units import format_frequency as f

    found = find_resonances(plant, omega_c * 1.2, omega_range[1])
    near = [r for r in found if any(abs(w / r.omega - 1) < 0.2 for w in omegas)]
    if near:
        r = near[0]
        return (
            f"the unstable frequency is the plant's {r} above the crossover {f(omega_c)}: add a notch there "
            f"(resetband.notch({r.omega:.6g}, zeta_zero={r.zeta:.2g}, zeta_pole=0.3)) or let resetband.shape_loop "
            "choose the filters (TOML: design = {..., shape = true})"
        )
    return "add phase lead at the crossover or lower the gain (see resetband.margins for every crossover)"
