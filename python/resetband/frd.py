"""Measured plants: frequency-response data (FRD) usable wherever a formula needs only ``P(j omega)``.

A :class:`FrequencyResponse` holds a SISO frequency response measured at ``omega`` (rad/s, strictly ascending)
and evaluates it between the measured points by linear interpolation in ``log omega`` of the magnitude in dB and
of the unwrapped phase (a straight line on a Bode plot, exact for any ``omega^k`` slope and pure delay-free
phase trends). Asking outside ``[omega[0], omega[-1]]`` raises :class:`~resetband.InvalidParameterError`
naming the measured range: no silent extrapolation.

:func:`resetband.plant.as_plant` turns a plant argument (a model, this class or python-control's
``FrequencyResponseData``, a fit) into the one plant value every function uses: frequency-domain functions
(:mod:`resetband.describing`, :mod:`resetband.design`, :mod:`resetband.plotting`) evaluate ``P(j omega)`` through
it, functions that need a model (``Loop``, ``hbeta``, ``tune_delta``, ``sweep``) refuse measured data with a
pointer to :func:`resetband.fit`. :func:`plant_response` and :func:`measured_range` are its shorthands.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._files import CSV_MAX_BYTES, RefusedFileError, read_regular
from ._validate import finite, finite_array, invalid
from .errors import InvalidParameterError

if TYPE_CHECKING:
    from .plotting import ControlPlot

__all__ = ["CSV_COLUMNS", "FrequencyResponse", "as_frd", "frd", "is_frd", "measured_range", "plant_response"]

#: The columns :meth:`FrequencyResponse.from_csv` reads: one frequency column and one pair of response columns.
CSV_COLUMNS = {
    "frequency": ("freq_hz", "omega"),
    "response": (("re", "im"), ("mag", "phase_deg"), ("mag_db", "phase_deg")),
}
#: Relative tolerance on the ends of the measured range (rounding of ``2 pi f``).
_RANGE_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class FrequencyResponse:
    """A measured SISO frequency response ``P(j omega)`` at ``omega`` (rad/s, strictly ascending, > 0).

    Attributes
    ----------
    omega
        Measured frequencies (rad/s).
    response
        Complex response at each ``omega``, nonzero (the interpolation is on its magnitude in dB).
    name
        A label for messages and legends.
    delay
        The pure delay ``tau`` (s, >= 0) the data contain (ZOH, computation delay, amplifier lag), None: not
        stated. With it the interpolation is made on ``P e^{j omega tau}`` (smooth in ``log omega``) and the
        delay multiplied back; :meth:`without_delay` removes it, :func:`resetband.estimate_delay` estimates it.
    """

    omega: NDArray[np.float64]
    response: NDArray[np.complex128]
    name: str = ""
    delay: float | None = None
    _log: tuple[NDArray[np.float64], ...] = field(init=False, repr=False)

    def __init__(self, omega: ArrayLike, response: ArrayLike, name: str = "", delay: float | None = None) -> None:
        w = finite_array("omega", omega, 1)
        if w.size < 2:
            raise invalid("omega", w.tolist(), "give at least 2 measured frequencies")
        if np.any(w <= 0):
            raise invalid("omega", w.tolist(), "frequencies must be > 0 rad/s")
        if np.any(np.diff(w) <= 0):
            k = int(np.flatnonzero(np.diff(w) <= 0)[0])
            raise invalid(
                "omega",
                w.tolist(),
                f"must be strictly ascending (omega[{k}] = {w[k]:g} >= omega[{k + 1}] = {w[k + 1]:g})",
            )
        try:
            g = np.array(response, dtype=np.complex128, copy=True).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise invalid("response", response, "must be an array of complex numbers") from exc
        if g.size != w.size:
            raise invalid("response", f"{g.size} values", f"must have one value per frequency ({w.size})")
        if not np.all(np.isfinite(g)):
            raise invalid("response", g.tolist(), "all entries must be finite (no NaN or inf)")
        if np.any(g == 0):
            k = int(np.flatnonzero(g == 0)[0])
            raise invalid("response", g.tolist(), f"must be nonzero (response[{k}] = 0 at {w[k]:g} rad/s has no dB)")
        if not isinstance(name, str):
            raise invalid("name", name, "must be a string")
        object.__setattr__(self, "omega", w)
        object.__setattr__(self, "response", g)
        tau = _delay(delay)
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "delay", tau)
        # the interpolated quantities: ln omega, ln |P| and the unwrapped phase (rad) of the data without the delay
        g0 = g * np.exp(1j * w * tau) if tau else g
        object.__setattr__(self, "_log", (np.log(w), np.log(np.abs(g)), np.unwrap(np.angle(g0))))

    @classmethod
    def from_hz(
        cls, freq_hz: ArrayLike, response: ArrayLike, name: str = "", delay: float | None = None
    ) -> FrequencyResponse:
        """Data measured at ``freq_hz`` (Hz): ``omega = 2 pi freq_hz``.

        Parameters
        ----------
        freq_hz
            Measured frequencies (Hz, > 0, strictly ascending).
        response
            Complex response ``P(j 2 pi freq_hz)`` at each frequency, nonzero.
        name
            A label for messages and legends.
        delay
            The pure delay (s) the data contain, None: not stated.

        Returns
        -------
        FrequencyResponse
        """
        f = finite_array("freq_hz", freq_hz, 1)
        if np.any(f <= 0):
            raise invalid("freq_hz", f.tolist(), "frequencies must be > 0 Hz")
        return cls(2 * np.pi * f, response, name, delay)

    @classmethod
    def from_csv(cls, path: str | Path, name: str | None = None, delay: float | None = None) -> FrequencyResponse:
        """Reads a CSV file with a header row naming its columns (UTF-8, optionally with a byte-order mark).

        Columns: ``freq_hz`` (Hz) or ``omega`` (rad/s), and ``re, im`` or ``mag, phase_deg`` (linear magnitude) or
        ``mag_db, phase_deg``; other columns are ignored, lines starting with ``#`` and blank lines are skipped.
        Rows must be in ascending frequency. Anything malformed raises :class:`~resetband.InvalidParameterError`
        naming the file, the line and the column.

        Parameters
        ----------
        path
            The CSV file.
        name
            A label for messages and legends; None: the file's stem.
        delay
            The pure delay (s) the measurement contains (e.g. ZOH and computation delay, about
            ``(d + 0.5) / fs``), None: not stated.

        Returns
        -------
        FrequencyResponse
        """
        p = Path(path)
        label = str(path)
        try:
            text = read_regular(p, CSV_MAX_BYTES).decode("utf-8-sig")
        except FileNotFoundError as exc:
            raise InvalidParameterError(f"{label}: no such FRD file") from exc
        except RefusedFileError as exc:
            raise InvalidParameterError(f"{label}: the FRD file {exc}") from None
        except UnicodeDecodeError as exc:
            raise InvalidParameterError(f"{label}: not UTF-8 text ({exc.reason} at byte {exc.start})") from exc
        except OSError as exc:
            raise InvalidParameterError(f"{label}: cannot read the FRD file: {exc.strerror or exc}") from exc
        omega, response = _parse_csv(text, label)
        return cls(omega, response, p.stem if name is None else name, delay)

    @property
    def freq_hz(self) -> NDArray[np.float64]:
        """Measured frequencies (Hz)."""
        return self.omega / (2 * np.pi)

    @property
    def omega_range(self) -> tuple[float, float]:
        """``(omega[0], omega[-1])`` (rad/s): where the data can be evaluated."""
        return float(self.omega[0]), float(self.omega[-1])

    @property
    def magnitude_db(self) -> NDArray[np.float64]:
        """``20 log10 |P|`` at the measured points."""
        return 20 * np.log10(np.abs(self.response))

    @property
    def phase_deg(self) -> NDArray[np.float64]:
        """The unwrapped phase (deg) at the measured points (the interpolated quantity, minus ``omega tau`` when
        a delay is stated)."""
        return np.degrees(self._log[2] - self.omega * (self.delay or 0.0))

    def frequency_response(self, omega: ArrayLike, name: str = "omega") -> NDArray[np.complex128]:
        """``P(j omega)`` interpolated between the measured points, the shape of ``omega``.

        ``20 log10 |P|`` and the unwrapped phase are linear in ``log omega`` between neighbouring points; at a
        measured point the measured value is returned. ``omega`` outside the measured range raises
        :class:`~resetband.InvalidParameterError`.

        Parameters
        ----------
        omega
            Frequencies (rad/s) within :attr:`omega_range`, any shape.
        name
            The parameter's name in the error message.

        Returns
        -------
        numpy.ndarray
            Complex ``P(j omega)``, the shape of ``omega``.
        """
        w = finite_array(name, omega)
        lo, hi = self.omega_range
        outside = (w < lo * (1 - _RANGE_RTOL)) | (w > hi * (1 + _RANGE_RTOL))
        if np.any(outside):
            bad = float(w[outside].reshape(-1)[0])
            raise invalid(
                name,
                bad,
                f"outside the measured range {lo:.6g} .. {hi:.6g} rad/s ({lo / 2 / math.pi:.6g} .. "
                f"{hi / 2 / math.pi:.6g} Hz) of {self._label()}: measured data are not extrapolated (fit a model "
                "with resetband.fit for frequencies outside the data)",
            )
        x = np.log(np.clip(w, lo, hi))
        logw, logmag, phase_data = self._log
        mag = np.interp(x, logw, logmag)
        phase = np.interp(x, logw, phase_data)
        if self.delay:
            phase = phase - w * self.delay
        return np.asarray(np.exp(mag + 1j * phase), dtype=np.complex128).reshape(np.shape(omega))

    def without_delay(self) -> FrequencyResponse:
        """The data with their stated delay removed: ``P(j omega) e^{j omega tau}``, ``delay = 0``.

        Returns
        -------
        FrequencyResponse
        """
        if self.delay is None:
            raise invalid(
                "delay",
                None,
                f"{self._label()} states no delay to remove: give it (resetband.frd(..., delay=tau)) or estimate "
                "it (resetband.estimate_delay)",
            )
        return FrequencyResponse(self.omega, self.response * np.exp(1j * self.omega * self.delay), self.name, 0.0)

    def with_delay(self, delay: float) -> FrequencyResponse:
        """The data delayed by a further ``delay``: ``P(j omega) e^{-j omega delay}``; the stated delay grows by
        it (from 0 when none was stated).

        Parameters
        ----------
        delay
            The added pure delay (s, >= 0).

        Returns
        -------
        FrequencyResponse
        """
        tau = _delay(delay)
        assert tau is not None
        return FrequencyResponse(
            self.omega, self.response * np.exp(-1j * self.omega * tau), self.name, (self.delay or 0.0) + tau
        )

    def __call__(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """Same as :meth:`frequency_response`."""
        return self.frequency_response(omega)

    def __len__(self) -> int:
        return int(self.omega.size)

    def _label(self) -> str:
        return f"FRD '{self.name}'" if self.name else "the FRD"

    def plot(self, **kwargs: Any) -> ControlPlot:
        """Bode plot of the data at the measured frequencies (see :func:`resetband.plotting.bode_plot`).

        Parameters
        ----------
        **kwargs
            Passed to :func:`resetband.plotting.bode_plot` (``ax``, ``label``, ``hz``).
        """
        from .plotting import bode_plot

        return bode_plot(self, self.omega, **kwargs)

    def __repr__(self) -> str:
        lo, hi = self.omega_range
        label = f"{self.name!r}, " if self.name else ""
        delay = "" if self.delay is None else f", delay {self.delay:.4g} s"
        return (
            f"FrequencyResponse({label}{self.omega.size} points, {lo / 2 / math.pi:.4g} .. {hi / 2 / math.pi:.4g} Hz"
            f"{delay})"
        )


def frd(omega: ArrayLike, response: ArrayLike, name: str = "", delay: float | None = None) -> FrequencyResponse:
    """Measured frequency-response data: ``response = P(j omega)`` at ``omega`` (rad/s, strictly ascending).

    See :class:`FrequencyResponse` (``from_hz``, ``from_csv``) and :func:`resetband.fit` for a model.

    Parameters
    ----------
    omega
        Measured frequencies (rad/s, > 0, strictly ascending), at least 2.
    response
        Complex response at each ``omega``, nonzero (interpolated on its magnitude in dB and unwrapped phase).
    name
        A label for messages and legends.
    delay
        The pure delay ``tau`` (s, >= 0) the data contain (ZOH and computation delay of a drive: about
        ``(d + 0.5) / fs``), None: not stated (see :func:`resetband.estimate_delay`).

    Returns
    -------
    FrequencyResponse
    """
    return FrequencyResponse(omega, response, name, delay)


def _delay(delay: Any) -> float | None:
    """A stated pure delay: None or a finite number of seconds >= 0."""
    if delay is None:
        return None
    tau = finite("delay", delay)
    if tau < 0:
        raise invalid("delay", delay, "the pure delay must be >= 0 s (None: not stated)")
    return tau


def _is_control_frd(system: Any) -> bool:
    return (type(system).__module__ or "").startswith("control") and type(system).__name__ == "FrequencyResponseData"


def is_frd(system: Any) -> bool:
    """True for measured data: a :class:`FrequencyResponse` or a python-control ``FrequencyResponseData``."""
    return isinstance(system, FrequencyResponse) or _is_control_frd(system)


def as_frd(system: Any, name: str = "plant") -> FrequencyResponse:
    """``system`` as a :class:`FrequencyResponse` (python-control ``FrequencyResponseData`` converted, SISO)."""
    if isinstance(system, FrequencyResponse):
        return system
    if not _is_control_frd(system):
        raise invalid(name, type(system).__name__, "must be frequency-response data (resetband.frd or control.frd)")
    if system.ninputs != 1 or system.noutputs != 1:
        raise invalid(name, system, "must have one input and one output")
    data = getattr(system, "frdata", None)
    if data is None:  # python-control < 0.10.1
        data = system.fresp
    label = getattr(system, "name", "") or ""
    return FrequencyResponse(np.asarray(system.omega, dtype=float), np.asarray(data)[0, 0, :], str(label))


def measured_range(system: Any) -> tuple[float, float] | None:
    """``(omega_min, omega_max)`` (rad/s) of measured data, None for a model (evaluable at any frequency): the
    :attr:`~resetband.plant.Plant.omega_range` of :func:`~resetband.plant.as_plant`."""
    from .plant import as_plant

    return as_plant(system).omega_range


def plant_response(plant: Any, omega: ArrayLike, name: str = "plant") -> NDArray[np.complex128]:
    """``P(j omega)`` of a model or of measured data, the shape of ``omega`` (rad/s): the
    :meth:`~resetband.plant.Plant.response` of :func:`~resetband.plant.as_plant` (``name`` names ``plant``).

    A resetband :class:`~resetband.StateSpace` or python-control LTI model: ``C (j omega I - A)^-1 B + D``.
    A :class:`FrequencyResponse` or python-control ``FrequencyResponseData``: the interpolated data (see
    :meth:`FrequencyResponse.frequency_response`; outside the measured range an
    :class:`~resetband.InvalidParameterError` names the range).
    """
    from .plant import as_plant

    return as_plant(plant, name).response(omega)


def _parse_csv(text: str, label: str) -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
    """``(omega, response)`` from the CSV text of :meth:`FrequencyResponse.from_csv`; errors name line and column."""
    rows = [(i, r) for i, r in enumerate(csv.reader(text.splitlines()), start=1) if r and "".join(r).strip()]
    rows = [(i, r) for i, r in rows if not r[0].lstrip().startswith("#")]
    if not rows:
        raise InvalidParameterError(f"{label}: no header row (the file is empty)")
    head_line, header = rows[0]
    cols = [c.strip().lower() for c in header]
    for j, c in enumerate(cols):
        if c and c in cols[:j]:
            raise InvalidParameterError(f"{label}: line {head_line}, column {j + 1}: duplicate column '{c}'")
    freq = [c for c in CSV_COLUMNS["frequency"] if c in cols]
    pairs = [p for p in CSV_COLUMNS["response"] if all(c in cols for c in p)]
    allowed = "freq_hz or omega, and re, im or mag, phase_deg or mag_db, phase_deg"
    if len(freq) != 1:
        found = "neither" if not freq else "both"
        raise InvalidParameterError(
            f"{label}: line {head_line}: the header needs exactly one frequency column, freq_hz or omega (found "
            f"{found}); columns: {allowed}"
        )
    if "mag" in cols and "mag_db" in cols:
        j = cols.index("mag_db")
        raise InvalidParameterError(f"{label}: line {head_line}, column {j + 1}: give mag or mag_db, not both")
    if len(pairs) != 1:
        what = "none" if not pairs else " and ".join(", ".join(p) for p in pairs)
        raise InvalidParameterError(
            f"{label}: line {head_line}: the header needs one response pair re, im or mag, phase_deg or mag_db, "
            f"phase_deg (found {what})"
        )
    names = (freq[0], *pairs[0])
    index = [cols.index(c) for c in names]
    values = np.empty((len(rows) - 1, 3))
    lines = np.empty(len(rows) - 1, dtype=int)
    for k, (line, row) in enumerate(rows[1:]):
        lines[k] = line
        for m, (c, j) in enumerate(zip(names, index, strict=True)):
            if j >= len(row):
                raise InvalidParameterError(
                    f"{label}: line {line}, column {j + 1} ({c}): missing value (the row has {len(row)} columns)"
                )
            field = row[j].strip()
            shown = repr(field if len(field) <= 20 else field[:17] + "...")
            try:
                v = float(field)
            except ValueError:
                raise InvalidParameterError(
                    f"{label}: line {line}, column {j + 1} ({c}): {shown} is not a number"
                ) from None
            if not math.isfinite(v):
                raise InvalidParameterError(f"{label}: line {line}, column {j + 1} ({c}): {shown} is not finite")
            values[k, m] = v
    if values.shape[0] < 2:
        raise InvalidParameterError(f"{label}: needs at least 2 data rows below the header (found {values.shape[0]})")
    f, a, b = values.T
    j0 = index[0] + 1
    for k in range(f.size):
        if f[k] <= 0:
            raise InvalidParameterError(f"{label}: line {lines[k]}, column {j0} ({names[0]}): frequency must be > 0")
        if k and f[k] <= f[k - 1]:
            raise InvalidParameterError(
                f"{label}: line {lines[k]}, column {j0} ({names[0]}): frequencies must be strictly ascending "
                f"({f[k]:g} after {f[k - 1]:g})"
            )
    if names[1] == "mag":
        bad = np.flatnonzero(a <= 0)
        if bad.size:
            raise InvalidParameterError(
                f"{label}: line {lines[bad[0]]}, column {index[1] + 1} (mag): the magnitude must be > 0"
            )
    omega = 2 * np.pi * f if names[0] == "freq_hz" else f
    if names[1] == "re":
        response = a + 1j * b
        bad = np.flatnonzero(response == 0)
        if bad.size:
            raise InvalidParameterError(
                f"{label}: line {lines[bad[0]]}, column {index[1] + 1} (re): the response must be nonzero"
            )
    else:
        mag = a if names[1] == "mag" else 10 ** (a / 20)
        response = mag * np.exp(1j * np.radians(b))
    return omega, response
