"""The test vectors of :func:`~resetband.export_c` when the caller gives no reference: ``Sine(A, omega)`` with
``omega`` a tenth of the base linear loop's crossover (the tracking range
of a motion loop) and ``A`` 1000 quantization steps (1 mm for an ideal sensor), lowered to half the actuator
limit's linear range ``min(|lo|, hi) / (2 |C S|(j omega))`` where the loop has a limit.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from .errors import DivergenceError, DivergenceWarning
from .loop import Loop, SimulationResult
from .signals import Sampled, Signal, Sine, as_signal

__all__ = ["default_reference", "vectors_run"]

#: Quantization steps in the default test vectors' amplitude.
STEPS = 1000
#: The default test vectors' frequency, as a fraction of the crossover.
CROSSOVER_FRACTION = 0.1


def default_reference(loop: Loop) -> tuple[Sine, str]:
    """The test vectors' sine for ``loop`` and a sentence saying how it was chosen."""
    from .describing import crossover, sensitivity_bls

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a second crossover does not matter for a test signal
        wc = crossover(loop.plant, loop.controller, method="bls")
    if not (math.isfinite(wc) and wc > 0):
        wc = 2 * math.pi * loop.fs / 100  # no crossover: a hundredth of fs
        where = f"fs / 100 = {wc:.6g} rad/s (the loop has no crossover)"
    else:
        where = f"the crossover {wc:.6g} rad/s"
    omega = CROSSOVER_FRACTION * wc
    q = loop.quantizer
    amp, why = (STEPS * q.q, f"{STEPS} quantization steps") if q is not None else (1e-3, "1 mm (ideal sensor)")
    if loop.u_limit is not None:
        lo, hi = loop.u_limit
        cs = abs(loop.controller.frequency_response(np.array([omega]))[0] * sensitivity_bls(
            loop.plant, loop.controller, np.array([omega]))[0])  # fmt: skip
        linear = 0.5 * min(abs(lo), abs(hi)) / cs if cs > 0 else math.inf
        if linear < amp:
            amp, why = linear, "half the actuator's linear range min(|lo|, hi) / (2 |C S|)"
    text = f"Sine({amp:.6g} m, {omega:.6g} rad/s): {CROSSOVER_FRACTION:g} x {where}, amplitude {why}"
    return Sine(amp, omega), text


def vectors_run(loop: Loop, reference: Signal | Any, duration: float | None) -> tuple[SimulationResult, str]:
    """The simulated run of the test vectors (``reference`` or :func:`default_reference`) and its description;
    warns when ``u`` goes beyond the actuator limit; a diverging run is a :class:`DivergenceError` naming it."""
    if reference is None:
        reference, text = default_reference(loop)
        period = 2 * math.pi / reference.omega
        duration = max(2.0, 10 * period) if duration is None else duration
    else:
        reference = as_signal(reference, "reference")
        text = f"{len(reference.values)} given samples" if isinstance(reference, Sampled) else repr(reference)
        duration = 2.0 if duration is None else duration
    try:
        run = loop.simulate(reference, duration)
    except DivergenceError as exc:
        raise DivergenceError(f"the test vectors' run ({text}) diverged: {exc}") from exc
    if loop.u_limit is not None:
        lo, hi = loop.u_limit
        beyond = float(np.mean((run.u < lo) | (run.u > hi)))
        if beyond > 0:
            warnings.warn(
                f"the test vectors ({text}) saturate the actuator at {100 * beyond:.3g} % of the samples "
                f"(max |u| = {np.max(np.abs(run.u)):.4g}, limit {loop.u_limit}): they test the saturated controller",
                DivergenceWarning,
                stacklevel=3,
            )
    return run, text
