"""Exceptions raised by resetband.

Every message names the parameter, its value and what is allowed.
"""

from __future__ import annotations

__all__ = [
    "DelayWarning",
    "DesignError",
    "DivergenceError",
    "DivergenceWarning",
    "FitWarning",
    "InvalidParameterError",
    "ResetbandError",
    "ResetbandWarning",
    "SaturationWarning",
    "UnstableDesignWarning",
    "UnstableLoopError",
]


class ResetbandError(Exception):
    """Base class of every resetband error."""


class InvalidParameterError(ResetbandError, ValueError):
    """A parameter is outside its allowed range (also a ``ValueError``)."""


class DivergenceError(ResetbandError):
    """A closed-loop simulation left the divergence bound: the loop is unstable for these parameters."""


class UnstableLoopError(ResetbandError):
    """The base linear loop (reset disabled) is unstable, sampled or in continuous time: a band tuned on it, or
    its sensitivity, means nothing. The message names the unstable pole and what to change."""


class ResetbandWarning(UserWarning):
    """Base class of every resetband warning: ``warnings.simplefilter("error", rb.ResetbandWarning)`` turns them
    all into exceptions, ``warnings.simplefilter("ignore", rb.ResetbandWarning)`` silences them."""


class DivergenceWarning(ResetbandWarning):
    """Some scenarios of a batch (S_sigma, a sweep) diverged; their rows are NaN. The message names the first run
    and the quantity (``|y|`` or ``|u|``) that left its bound."""


class SaturationWarning(ResetbandWarning):
    """Some scenarios of a batch had the actuator at its limit over most of their window (flagged
    ``"saturated N %"``): their S_sigma measures the limit, not the controller."""


class DesignError(ResetbandError):
    """A design cannot meet what was asked (e.g. :func:`resetband.shape_loop` with ``max_notches`` too few): the
    message names the requirement that fails and by how much."""


class UnstableDesignWarning(ResetbandWarning):
    """A designed loop is unstable (its base linear loop, its describing-function prediction or its sampled loop):
    the message names the closed-loop pole or Nyquist encirclement and its frequency, and what to change."""


class FitWarning(ResetbandWarning):
    """A fit (:func:`resetband.fit`) may be wrong: the pole relocation did not converge, the relative degree was
    raised to the integrator count, poles are more lightly damped than the data resolve, or a right-half-plane
    zero pair near the top of the data suggests a delay the fit absorbed."""


class DelayWarning(ResetbandWarning):
    """A plant's measured delay and the delay a sampled loop represents (ZOH + ``delay`` samples) differ by more
    than a quarter sample: the loop counts the delay twice or misses part of it."""
