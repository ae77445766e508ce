"""Exceptions raised by resetband.

Every message names the parameter, its value and what is allowed.
"""

from __future__ import annotations

__all__ = [
    "DesignError",
    "DivergenceError",
    "DivergenceWarning",
    "InvalidParameterError",
    "ResetbandError",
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


class DivergenceWarning(UserWarning):
    """Some scenarios of a batch (S_sigma, a sweep) diverged; their rows are NaN."""


class DesignError(ResetbandError):
    """A design cannot meet what was asked (e.g. :func:`resetband.shape_loop` with ``max_notches`` too few): the
    message names the requirement that fails and by how much."""


class UnstableDesignWarning(UserWarning):
    """A designed loop is unstable (its base linear loop, its describing-function prediction or its sampled loop):
    the message names the closed-loop pole or Nyquist encirclement and its frequency, and what to change."""
