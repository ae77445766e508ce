"""Sampled-data stability of the base linear loop: the closed-loop poles, in the z-plane, of the loop the core
simulates with the reset action disabled.

The discretization is the core's: the plant exactly by zero-order hold (``A_d = e^(A Ts)``), the controller by
the trapezoidal rule (the Tustin transform without prewarping), both through :meth:`StateSpace.zoh` and
:meth:`StateSpace.tustin` (``_core.zoh``, ``_core.tustin``). With a computation delay of ``d`` samples the plant
receives ``u[k - d]``: the loop ``P_d(z) z^-d C_d(z)`` in negative unity feedback. Its state is ``[x_p, x_c,
u[k-1], ..., u[k-d]]`` and, with ``y = C_p x_p`` and ``u = C_cd x_c - D_cd y``::

    x_p[k+1] = A_pd x_p + B_pd u[k - d]          x_c[k+1] = A_cd x_c - B_cd C_p x_p

Saturation (``u_limit``) is not part of this small-signal model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._validate import invalid, positive
from .errors import UnstableLoopError
from .loop import _delay
from .plant import as_plant
from .robust import SetVerdict, over_plants
from .systems import as_reset_system
from .units import format_frequency

__all__ = ["SampledStability", "closed_loop_matrix", "require_stable_bls", "sampled_stability"]


@dataclass(frozen=True, eq=False)
class SampledStability:
    """The closed-loop poles of the sampled base linear loop (see :func:`sampled_stability`).

    ``poles`` (z-plane) are sorted by decreasing ``|z|``; ``stable`` is ``max_abs_pole < 1``. ``slowest_pole`` is the
    pole of largest ``|z|`` (the upper one of a conjugate pair) and ``slowest_pole_s = fs ln z`` (principal branch,
    rad/s) its continuous-time equivalent, with ``damping = -Re s / |s|`` (negative when unstable; 0 for a pole
    at ``z = 1``) and ``natural_frequency = |s|`` (rad/s).
    """

    poles: NDArray[np.complex128]
    fs: float
    delay: int
    stable: bool
    max_abs_pole: float
    slowest_pole: complex
    slowest_pole_s: complex
    damping: float
    natural_frequency: float

    def __bool__(self) -> bool:
        return self.stable

    def __str__(self) -> str:
        verdict = "stable" if self.stable else "UNSTABLE"
        return (
            f"Sampled BLS loop at fs = {self.fs:g} Hz, delay {self.delay} sample(s): {verdict}, max |z| = "
            f"{self.max_abs_pole:.6g}; slowest pole z = {self.slowest_pole:.6g} (s = {self.slowest_pole_s:.5g} rad/s, "
            f"{format_frequency(self.natural_frequency)}, damping {self.damping:.4g})"
        )


def closed_loop_matrix(plant: Any, controller: Any, fs: float, delay: int = 0) -> NDArray[np.float64]:
    """The state matrix of the sampled base linear closed loop (module docstring), state ``[x_p, x_c, u[k-1], ...,
    u[k-delay]]``; ``r = 0``. The controller's reset matrix is ignored."""
    dt = 1.0 / positive("fs", fs)
    d = _delay(delay)
    p = as_plant(plant).rational()
    if p.D != 0:
        raise invalid("plant", p, "the plant must be strictly proper (D = 0)")
    c = as_reset_system(controller).base
    pd = p.zoh(dt)
    cd = c.tustin(dt)
    n_p, n_c = p.order, c.order
    n = n_p + n_c + d
    m = np.zeros((n, n))
    xp, xc = slice(0, n_p), slice(n_p, n_p + n_c)
    # u[k] = C_cd x_c - D_cd C_p x_p as a row over the state
    u_row = np.zeros(n)
    u_row[xp] = -cd.D * pd.C
    u_row[xc] = cd.C
    m[xp, xp] = pd.A
    m[xc, xp] = -np.outer(cd.B, pd.C)
    m[xc, xc] = cd.A
    if d == 0:
        m[xp, :] += np.outer(pd.B, u_row)
    else:
        first = n_p + n_c
        m[xp, first + d - 1] = pd.B
        m[first, :] = u_row
        for i in range(1, d):
            m[first + i, first + i - 1] = 1.0
    return m


@over_plants(SetVerdict)
def sampled_stability(plant: Any, controller: Any, fs: float, delay: int = 0) -> SampledStability:
    """Stability of the base linear loop as the core runs it at ``fs`` (Hz) with a computation delay of ``delay``
    samples: the eigenvalues of :func:`closed_loop_matrix`. :meth:`resetband.Loop.sampled_stability` calls it
    with a loop's own plant, controller, ``fs`` and ``delay``.

    Parameters
    ----------
    plant
        Strictly proper continuous plant, discretized by exact ZOH; a :class:`~resetband.PlantSet` gives a
        :class:`~resetband.robust.SetVerdict` (stable only if every member is, the failing ones named).
    controller
        Reset system (or linear system); its base linear system, discretized by the trapezoidal rule (the reset
        matrix is ignored).
    fs
        Sampling rate (Hz).
    delay
        Computation delay in whole samples (0 to :data:`resetband.loop.MAX_DELAY`, the bound of ``Loop(delay=)``):
        the plant receives ``u[k - delay]``.

    Returns
    -------
    SampledStability
        ``poles`` (z-plane), ``stable``, ``max_abs_pole`` and the continuous-time equivalent of the slowest pole.
    """
    fs = positive("fs", fs)
    poles = np.linalg.eigvals(closed_loop_matrix(plant, controller, fs, delay)).astype(np.complex128)
    poles = poles[np.lexsort((-poles.imag, -np.abs(poles)))]
    if poles.size == 0:
        raise invalid("plant", plant, "the loop has no state")
    z = complex(poles[0])
    top = np.flatnonzero(np.isclose(np.abs(poles), abs(z), rtol=1e-12, atol=0.0) & (poles.imag >= 0))
    z = complex(poles[top[0]]) if top.size else z
    if z == 0:
        s, zeta = complex(-math.inf, 0.0), 1.0
    else:
        s = fs * complex(np.log(z))
        zeta = -s.real / abs(s) if abs(s) > 0 else 0.0
    return SampledStability(
        poles=poles,
        fs=fs,
        delay=_delay(delay),
        stable=bool(abs(poles[0]) < 1.0),
        max_abs_pole=float(abs(poles[0])),
        slowest_pole=z,
        slowest_pole_s=s,
        damping=float(zeta),
        natural_frequency=float(abs(s)),
    )


def require_stable_bls(plant: Any, controller: Any, fs: float | None, delay: int, caller: str) -> None:
    """Raises :class:`~resetband.errors.UnstableLoopError` when the base linear loop is unstable: sampled at ``fs``
    with ``delay`` (:func:`sampled_stability`), or in continuous time without ``fs`` (eigenvalues of the closed loop
    ``A_cl``). The message names the unstable pole, says whether the continuous loop is stable, and what to change;
    ``caller`` names the function that needs the stable loop."""
    from .stability import _closed_loop

    cont = np.linalg.eigvals(_closed_loop(plant, controller)[3])
    worst = complex(cont[np.argmax(cont.real)]) if cont.size else complex(-math.inf)
    lower = "lower the controller gain (calibrate_gain) or add phase lead at the crossover (see resetband.margins)"
    need = f"{caller} needs a stable base linear loop"
    if fs is None:
        if worst.real < 0:
            return
        raise UnstableLoopError(
            f"the base linear loop (reset disabled) is unstable: closed-loop pole s = {worst:.5g} rad/s (Re s >= 0, "
            f"at {format_frequency(abs(worst))}): {lower}; {need}"
        )
    st = sampled_stability(plant, controller, fs, delay)
    if st.stable:
        return
    z = st.slowest_pole
    where = f"sampled at fs = {st.fs:g} Hz with a delay of {st.delay} sample(s)"
    if worst.real < 0:
        advice = (
            "the continuous-time loop is stable, so the sampling and the delay cost the phase: reduce the delay, "
            "raise fs, or lower the crossover"
        )
    else:
        advice = f"the continuous-time loop is unstable too (pole s = {worst:.5g} rad/s): {lower}"
    raise UnstableLoopError(
        f"the base linear loop (reset disabled) is unstable {where}: closed-loop pole z = {z:.5g}, |z| = "
        f"{abs(z):.6g} (at {format_frequency(st.natural_frequency)}, damping {st.damping:.3g}); {advice}; {need}"
    )
