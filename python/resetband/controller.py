"""The loop's reset controller stepped sample by sample from Python: for hardware in the loop and for
co-simulation with a plant simulator resetband does not have.

:class:`Controller` runs the core's per-sample controller, the very code of :meth:`Loop.simulate`'s kernel (its
scalar lane): at sample ``k`` it takes the reference ``r[k]`` and the encoder's reading ``y_meas[k]`` (already
quantized: the quantizer is hardware) and returns ``u[k]``. The law decides from ``(e[k-1], e[k])``,
``e = r - y_meas``, and the controller takes its trapezoidal flow map or its jump map (the states downstream of
a reset state re-solved with the post-reset value; see :mod:`resetband.loop`). The loop's schedule switches at
the samples ``round(t fs)`` counted from the first step, until :meth:`Controller.set_law` replaces it.

Delay and saturation are the plant side's: ``u`` is the controller's output. An :class:`~resetband.ObserverTrigger`
observer sees the input the plant receives, so the controller keeps the loop's delay line and actuator limit for
the observer; the loop's anti-windup (:mod:`resetband.antiwindup`) compares ``u`` with the same limit. Feeding
the ``y_q`` of a :meth:`Loop.simulate` run reproduces its ``u`` bit for bit.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._validate import finite, finite_array, invalid
from .errors import DivergenceWarning
from .loop import Loop
from .reset import Law, Schedule, as_schedule

__all__ = ["Controller"]


class Controller:
    """The reset controller of ``loop`` at rest, stepped one sample at a time (period ``1 / loop.fs``).

    Parameters
    ----------
    loop
        The loop whose controller, reset schedule, shaping filter or observer, anti-windup, and (for an observer
        and the anti-windup) delay and actuator limit are run. Its plant, quantizer, noise and disturbance are
        not: the caller provides the measurement.

    Examples
    --------
    >>> import resetband as rb
    >>> loop = rb.examples.mass().loop(reset=rb.ResetBand(20e-6))
    >>> run = loop.simulate(rb.Sine(5e-3, 50.0), 0.1)
    >>> ctrl = rb.Controller(loop)
    >>> bool((ctrl.steps(run.r, run.y_q) == run.u).all()), ctrl.n_resets == run.n_resets
    (True, True)
    """

    def __init__(self, loop: Loop) -> None:
        if not isinstance(loop, Loop):
            raise invalid("loop", loop, "must be a resetband.Loop")
        self._loop = loop
        self._law: Law | None = None
        self._warned = False
        self._core = self._new_core()

    @contextlib.contextmanager
    def _own(self) -> Iterator[Any]:
        """The core, or a clear error while another thread's :meth:`steps` holds it (pyo3's "Already borrowed")."""
        try:
            yield self._core
        except RuntimeError as exc:
            if "borrowed" not in str(exc):
                raise
            raise RuntimeError(
                "this Controller is being stepped by another thread: wait for its steps() to return, or give each "
                "thread its own Controller"
            ) from None

    def _checked(self, u: Any, first: int) -> Any:
        """``u``, warning once (:class:`~resetband.DivergenceWarning`) where it stops being finite: the state has
        diverged and every later output is NaN or inf."""
        bad = np.flatnonzero(~np.isfinite(u))
        if bad.size and not self._warned:
            self._warned = True
            warnings.warn(
                f"the controller's output is not finite from sample {first + int(bad[0])} on: its state has "
                "diverged (every later u is NaN or inf); reset_state() starts again",
                DivergenceWarning,
                stacklevel=3,
            )
        return u

    def _new_core(self) -> Any:
        lp = self._loop
        return _core.Controller(lp._wire_loop(), lp.reset.wire(lp), (lp.delay, lp.u_limit))

    def __repr__(self) -> str:
        law = "" if self._law is None else f", law={self._law!r}"
        return f"Controller(k={self.k}, n_resets={self.n_resets}{law}, loop={self._loop!r})"

    @property
    def loop(self) -> Loop:
        """The loop the controller belongs to."""
        return self._loop

    @property
    def fs(self) -> float:
        """The sampling rate (Hz): one :meth:`step` per ``1 / fs`` seconds."""
        return self._loop.fs

    @property
    def k(self) -> int:
        """Samples stepped since the start (the index of the next sample)."""
        with self._own() as core:
            return int(core.k)

    @property
    def n_resets(self) -> int:
        """Resets carried out since the start."""
        with self._own() as core:
            return int(core.n_resets)

    def step(self, r: float, y_meas: float) -> float:
        """One sample: ``u[k]`` from the reference and the measurement.

        Parameters
        ----------
        r
            Reference ``r[k]`` (m).
        y_meas
            The encoder's reading ``y_meas[k]`` (m, already quantized).

        Returns
        -------
        float
            The controller's output ``u[k]``, to be held over ``[t_k, t_k+1)``.
        """
        rr, yy = finite("r", r), finite("y_meas", y_meas)
        if not np.isfinite(rr - yy):
            raise invalid("y_meas", y_meas, f"r - y_meas must be finite (r = {rr:g}: the error overflows)")
        with self._own() as core:
            k = int(core.k)
            return float(self._checked(np.array([core.step(rr, yy)]), k)[0])

    def steps(self, r: ArrayLike, y_meas: ArrayLike) -> NDArray[np.float64]:
        """Samples ``k .. k + n - 1`` in one call (the GIL released): ``u[i]`` from ``r[i]`` and ``y_meas[i]``.

        Parameters
        ----------
        r
            References (m), 1-D.
        y_meas
            Measurements (m), 1-D, as many as ``r``.

        Returns
        -------
        numpy.ndarray
            The outputs ``u``.
        """
        rr = finite_array("r", r, 1, allow_empty=True)
        yy = finite_array("y_meas", y_meas, 1, allow_empty=True)
        if rr.shape != yy.shape:
            raise invalid("y_meas", f"{yy.size} samples", f"needs one per reference sample ({rr.size})")
        with np.errstate(over="ignore"):
            overflow = np.flatnonzero(~np.isfinite(rr - yy))
        if overflow.size:
            i = int(overflow[0])
            raise invalid("y_meas", f"y_meas[{i}] = {yy[i]:g}", f"r - y_meas must be finite (r[{i}] = {rr[i]:g})")
        with self._own() as core:
            k, saved = int(core.k), core.state()
            try:
                u = core.steps(rr, yy)
            except KeyboardInterrupt:  # nothing returned: nothing stepped
                core.set_state(saved)
                raise
            return self._checked(u, k)

    def reset_state(self) -> None:
        """Back to rest at sample 0, as :meth:`Loop.simulate` starts (a law set by :meth:`set_law` stays)."""
        with self._own() as core:
            core.reset_state()
        self._warned = False

    def set_law(self, law: Law) -> None:
        """From the next sample on, ``law`` decides instead of the loop's schedule (its state carried over, as
        at a schedule's switch). A :class:`~resetband.Shaped` or :class:`~resetband.ObserverTrigger` law must use
        the filter or observer of the loop's schedule, and a varying band its half-widths: they have run since
        sample 0.

        Parameters
        ----------
        law
            A reset law (not a :class:`~resetband.Schedule`: a schedule is the loop's).
        """
        if isinstance(law, Schedule):
            raise invalid("law", law, "must be one reset law (a schedule belongs to the loop: loop.with_(reset=...))")
        segment = as_schedule(law).wire(self._loop)[0]
        with self._own() as core:
            core.set_law(segment)
        self._law = law

    def matrices(self) -> dict[str, Any]:
        """The numbers the kernel runs, from the core's own discretization: ``controller`` (flow ``phi``,
        ``gamma``, jump ``phi_jump``, ``gamma_jump``, output ``c``, ``d`` and the folded outputs ``cu = C Phi``,
        ``gu_prev = C Gamma``, ``gu = C Gamma + D`` and their ``_jump`` forms, and with an anti-windup
        ``anti_windup``: ``clamp`` (bool), ``states``, their ``c`` and ``k_back = gain / (fs C_i)``),
        ``shaping`` (the shaping filter's ``phi``, ``gamma``, ``c``, ``d``, or None) and ``observer`` (``a``,
        ``b``, ``c`` of the ZOH model and the gain ``l``, or None).

        Returns
        -------
        dict
            Nested dicts of floats and lists of floats (rows of matrices).
        """
        return self._core.matrices()  # type: ignore[no-any-return]

    def __getstate__(self) -> dict[str, Any]:
        with self._own() as core:
            return {"loop": self._loop, "law": self._law, "state": core.state()}

    def __setstate__(self, state: Any) -> None:
        if not (isinstance(state, dict) and set(state) == {"loop", "law", "state"}):
            raise invalid("state", state, "must be a Controller's pickled state: {'loop', 'law', 'state'}")
        loop, law, words = state["loop"], state["law"], state["state"]
        if not isinstance(loop, Loop):
            raise invalid("state['loop']", loop, "must be a resetband.Loop")
        if not isinstance(words, bytes):
            raise invalid("state['state']", words, "must be the bytes of Controller state()")
        _check_finite_state(words)
        self._loop, self._law, self._warned = loop, None, False
        self._core = self._new_core()
        if law is not None:
            self.set_law(law)
        self._core.set_state(words)


def _check_finite_state(words: bytes) -> None:
    """Refuses a state whose controller states or previous errors are NaN or inf (they would poison every later
    output). The core's layout: tag, k, resets, the order n, then n controller states and the previous error,
    shaped error, observer error and observer output, as float64 words."""
    w = np.frombuffer(words[: len(words) - len(words) % 8], dtype="<u8")
    if w.size < 4 or w[3] > w.size:
        return  # the core refuses a malformed state, naming it
    floats = w[4 : 4 + int(w[3]) + 4].view("<f8")
    if not np.all(np.isfinite(floats)):
        raise invalid("state", f"{np.count_nonzero(~np.isfinite(floats))} NaN or inf", "a Controller's state must "
                      "be finite: this one would make every output NaN")  # fmt: skip

