"""Sensor quantizer: ``quantize(x) = q * n(x / q)`` with ``n`` = round (ties to even), floor, ceil or trunc."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._validate import finite, finite_array, invalid, positive

__all__ = ["Quantizer"]

Mode = Literal["round", "floor", "ceil", "trunc"]
_MODES = ("round", "floor", "ceil", "trunc")
#: Values quantized per core call by :meth:`Quantizer.apply`.
BLOCK = 1 << 20
_FLOAT_MAX = float(np.finfo(np.float64).max)


@dataclass(frozen=True)
class Quantizer:
    """A uniform quantizer with step ``q`` (m) and an optional saturation range ``(lo, hi)``.

    ``mode``: ``"round"`` (nearest level, ties to even: ``|quantize(x) - x| <= q/2``), ``"floor"``
    (the paper's truncation: ``0 <= x - quantize(x) < q``), ``"ceil"`` or ``"trunc"`` (towards zero).
    """

    q: float
    mode: Mode = "round"
    saturation: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "q", positive("q", self.q))
        if self.mode not in _MODES:
            raise invalid("mode", self.mode, f"must be one of {_MODES}")
        if self.saturation is not None:
            try:
                lo, hi = self.saturation
            except (TypeError, ValueError) as exc:
                raise invalid("saturation", self.saturation, "must be None or a pair (lo, hi)") from exc
            lo, hi = finite("saturation[0]", lo), finite("saturation[1]", hi)
            if lo >= hi:
                raise invalid("saturation", self.saturation, "must be (lo, hi) with lo < hi")
            object.__setattr__(self, "saturation", (lo, hi))

    @classmethod
    def from_range(
        cls, range: float, bits: int, mode: Mode = "round", saturation: tuple[float, float] | None = None
    ) -> Quantizer:
        """A sensor with measuring ``range`` resolved in ``bits`` bits: ``q = range / 2**bits``
        (the paper: 5 mm / 2**9 = 9.77 um).

        Parameters
        ----------
        range
            Measuring range (m, > 0).
        bits
            Resolution in bits, an integer in [0, 62].
        mode
            ``"round"``, ``"floor"``, ``"ceil"`` or ``"trunc"``.
        saturation
            Optional ``(lo, hi)`` output range (m).

        Returns
        -------
        Quantizer

        Examples
        --------
        >>> import resetband as rb
        >>> rb.Quantizer.from_range(5e-3, 9).q
        9.765625e-06
        """
        r = positive("range", range)
        if isinstance(bits, bool) or not isinstance(bits, int | np.integer) or not 0 <= bits <= 62:
            raise invalid("bits", bits, "must be an integer in [0, 62]")
        return cls(r / 2 ** int(bits), mode, saturation)

    def apply(self, x: ArrayLike) -> NDArray[np.float64]:
        """The quantized values of ``x`` (same shape), computed by the core in blocks of :data:`BLOCK` values so
        that the memory beyond the result stays small.

        Parameters
        ----------
        x
            Values (m), finite, any shape; ``|x| / q`` must not overflow (unless saturated).

        Returns
        -------
        numpy.ndarray
            ``q * n(x / q)`` (float64), clipped to ``saturation`` if set.
        """
        if np.iscomplexobj(x):
            raise invalid("x", x, "must be an array of real numbers (got complex values)")
        try:
            arr = np.asarray(x)
            flat = arr.reshape(-1)
            out = np.empty(flat.shape, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise invalid("x", x, "must be an array of real numbers") from exc
        if flat.dtype.kind not in "biuf":
            flat = finite_array("x", flat, 1, allow_empty=True)
        for i in range(0, flat.size, BLOCK):
            block = finite_array("x", flat[i : i + BLOCK], 1)
            out[i : i + BLOCK] = q = _core.quantize(block, self.q, self.mode, self.saturation)
            if not np.all(np.isfinite(q)):
                bad = float(block[int(np.argmin(np.isfinite(q)))])
                raise invalid(
                    "x", bad, f"|x| / q overflows for q = {self.q:g} m: |x| must be below {self.q * _FLOAT_MAX:.3g} m"
                )
        return out.reshape(arr.shape)
