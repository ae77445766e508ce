"""Exceptions raised by resetband.

Every message names the parameter, its value and what is allowed.
"""

from __future__ import annotations

__all__ = [
    "DivergenceError",
    "DivergenceWarning",
    "InvalidParameterError",
    "ResetbandError",
    "SaturationWarning",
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


class DivergenceWarning(UserWarning):
    """Some scenarios of a batch (S_sigma, a sweep) diverged; their rows are NaN. The message names the first run
    and the quantity (``|y|`` or ``|u|``) that left its bound."""


class SaturationWarning(UserWarning):
    """Some scenarios of a batch had the actuator at its limit over most of their window (flagged
    ``"saturated N %"``): their S_sigma measures the limit, not the controller."""
