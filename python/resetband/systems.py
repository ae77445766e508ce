"""Continuous-time SISO state-space models, reset systems and their series connection.

A :class:`StateSpace` is ``x' = A x + B u, y = C x + D u``. A :class:`ResetSystem` adds the diagonal reset
matrix ``A_rho`` of eq. (1) of the paper: when the reset law fires, ``x(t+) = A_rho x(t)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._lazy import optional
from ._memo import Memo, value_key
from ._validate import finite_array, invalid

__all__ = ["DiscreteStateSpace", "ResetSystem", "StateSpace", "as_statespace", "series", "ss", "tf"]


def _matrices(A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike) -> tuple[NDArray[np.float64], ...]:
    """Validates SISO (A, B, C, D): A n x n, B n x 1, C 1 x n, D 1 x 1, all finite."""
    a = finite_array("A", A, allow_empty=True)
    if a.ndim == 0:
        a = a.reshape(1, 1)
    if a.size == 0:
        a = a.reshape(0, 0)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise invalid("A", np.shape(A), "A must be a square n x n matrix")
    n = a.shape[0]
    b = finite_array("B", B, allow_empty=True).reshape(-1)
    c = finite_array("C", C, allow_empty=True).reshape(-1)
    d = finite_array("D", D).reshape(-1)
    if b.size != n:
        raise invalid("B", np.shape(B), f"B must be n x 1 with n = {n} (single input)")
    if c.size != n:
        raise invalid("C", np.shape(C), f"C must be 1 x n with n = {n} (single output)")
    if d.size != 1:
        raise invalid("D", np.shape(D), "D must be a scalar (1 x 1, single input and output)")
    return a, b, c, d


#: Responses on grids of ``_MEMO_POINTS`` frequencies or more, kept per distinct model and grid: a sampled
#: disturbance's spectrum (tens of thousands of lines) is evaluated through the same plant and controller by every
#: Lemma 2 rule of a study. Smaller grids (a margin search's single points) are computed each time, and so are grids
#: over ``_MEMO_MAX_POINTS`` (at most 8 x 6 MB kept).
_RESPONSES = Memo(size=8)
_MEMO_POINTS = 4096
_MEMO_MAX_POINTS = 1 << 18


@dataclass(frozen=True, eq=False)
class StateSpace:
    """Continuous SISO model ``x' = A x + B u, y = C x + D u`` (A n x n, B and C length n, D scalar)."""

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: float

    def __init__(self, A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike = 0.0) -> None:
        a, b, c, d = _matrices(A, B, C, D)
        object.__setattr__(self, "A", a)
        object.__setattr__(self, "B", b)
        object.__setattr__(self, "C", c)
        object.__setattr__(self, "D", float(d[0]))

    @property
    def order(self) -> int:
        """Number of states n."""
        return self.A.shape[0]

    def frequency_response(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """``G(j omega) = C (j omega I - A)^-1 B + D`` at each omega (rad/s).

        Parameters
        ----------
        omega
            Frequencies (rad/s), any shape.

        Returns
        -------
        numpy.ndarray
            Complex, the shape of ``omega``.
        """
        w = finite_array("omega", omega).reshape(-1)
        if not _MEMO_POINTS <= w.size <= _MEMO_MAX_POINTS:
            return self._response(w).reshape(np.shape(omega))
        key = value_key(self.A, self.B, self.C, self.D, w)
        return _RESPONSES.get(key, lambda: self._response(w)).reshape(np.shape(omega)).copy()

    def _response(self, w: NDArray[np.float64]) -> NDArray[np.complex128]:
        """``C (j w I - A)^-1 B + D`` at each of the frequencies ``w`` (1-D, rad/s)."""
        n = self.order
        if n == 0:
            return np.full(w.shape, self.D, dtype=complex)
        m = 1j * w[:, None, None] * np.eye(n) - self.A
        x = np.linalg.solve(m, np.broadcast_to(self.B[:, None], (w.size, n, 1)).astype(complex))
        return np.asarray(x[:, :, 0] @ self.C + self.D, dtype=np.complex128)

    def poles(self) -> NDArray[np.complex128]:
        """Eigenvalues of A."""
        return np.linalg.eigvals(self.A) if self.order else np.zeros(0, complex)

    def zeros(self) -> NDArray[np.complex128]:
        """Invariant zeros: the finite generalized eigenvalues of ``([[A, B], [C, D]], [[I, 0], [0, 0]])``."""
        n = self.order
        if n == 0:
            return np.zeros(0, complex)
        import scipy.linalg

        m = np.block([[self.A, self.B[:, None]], [self.C[None, :], np.array([[self.D]])]])
        z = scipy.linalg.eigvals(m, np.diag(np.r_[np.ones(n), 0.0]))
        return np.asarray(z[np.isfinite(z)], dtype=np.complex128)

    def zoh(self, dt: float) -> DiscreteStateSpace:
        """Exact zero-order-hold discretization with sample period ``dt`` (s): ``A_d = e^(A dt)``,
        ``B_d = int_0^dt e^(A s) ds B``, from one matrix exponential of ``[[A, B], [0, 0]] dt``.

        Parameters
        ----------
        dt
            Sample period (s, > 0).

        Returns
        -------
        DiscreteStateSpace
        """
        return DiscreteStateSpace(*_core.zoh(self.A, self.B, self.C, self.D, float(dt)), dt=float(dt))

    def tustin(self, dt: float) -> DiscreteStateSpace:
        """Tustin (bilinear) discretization with sample period ``dt`` (s), as scipy's ``cont2discrete``:
        ``A_d = (I - A dt/2)^-1 (I + A dt/2)``.

        Parameters
        ----------
        dt
            Sample period (s, > 0).

        Returns
        -------
        DiscreteStateSpace
        """
        return DiscreteStateSpace(*_core.tustin(self.A, self.B, self.C, self.D, float(dt)), dt=float(dt))

    def to_control(self) -> Any:
        """The model as a python-control ``StateSpace`` (the same A, B, C, D; needs ``pip install control``).

        For a :class:`ResetSystem` this is its base linear system: python-control has no reset, ``A_rho`` stays
        in resetband. ``control.tf(sys.to_control())`` gives the transfer function.
        """
        return _to_control(self)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(order={self.order}, poles={np.round(self.poles(), 6).tolist()})"


@dataclass(frozen=True, eq=False)
class DiscreteStateSpace:
    """Discrete SISO model ``x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k]`` with sample period ``dt``."""

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: float
    dt: float

    def to_control(self) -> Any:
        """The model as a discrete python-control ``StateSpace`` with sample period ``dt`` (needs
        ``pip install control``)."""
        return _to_control(self, self.dt)


class ResetSystem(StateSpace):
    """A reset system (eq. (1)): base linear system (A, B, C, D) plus the diagonal reset matrix ``A_rho``.

    ``A_rho`` is given as its diagonal (length n) or as a diagonal n x n matrix; entries lie in [-1, 1]
    (0: full reset, 1: the state does not reset, gamma: partial reset).
    """

    A_rho: NDArray[np.float64]

    def __init__(self, A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike, A_rho: ArrayLike) -> None:
        super().__init__(A, B, C, D)
        rho = finite_array("A_rho", A_rho, allow_empty=True)
        if rho.ndim == 2:
            if rho.shape[0] != rho.shape[1] or np.any(rho - np.diag(np.diag(rho))):
                raise invalid("A_rho", rho.tolist(), "A_rho must be diagonal (give its diagonal or a diagonal matrix)")
            rho = np.diag(rho).copy()
        rho = rho.reshape(-1)
        if rho.size != self.order:
            raise invalid("A_rho", rho.tolist(), f"A_rho must have n = {self.order} diagonal entries")
        if np.any(np.abs(rho) > 1):
            raise invalid("A_rho", rho.tolist(), "diagonal entries must lie in [-1, 1]")
        object.__setattr__(self, "A_rho", rho)

    @property
    def resetting(self) -> NDArray[np.bool_]:
        """Mask of the states that reset (``A_rho[i] != 1``)."""
        return self.A_rho != 1.0

    @property
    def base(self) -> StateSpace:
        """The base linear system (BLS): the same (A, B, C, D) without reset."""
        return StateSpace(self.A, self.B, self.C, self.D)

    def __repr__(self) -> str:
        return f"ResetSystem(order={self.order}, A_rho={self.A_rho.tolist()})"


def _to_control(system: StateSpace | DiscreteStateSpace, dt: float = 0.0) -> Any:
    control = optional("control", f"{type(system).__name__}.to_control()")
    b, c = system.B[:, None], system.C[None, :]
    return control.ss(system.A, b, c, [[system.D]], dt)


def as_reset_system(system: Any) -> ResetSystem:
    """``system`` as a :class:`ResetSystem`; a linear model gets ``A_rho = I`` (no state resets)."""
    if isinstance(system, ResetSystem):
        return system
    s = as_statespace(system)
    return ResetSystem(s.A, s.B, s.C, s.D, np.ones(s.order))


def series(*blocks: Any) -> ResetSystem:
    """Series connection in signal order: the input drives ``blocks[0]``, whose output drives ``blocks[1]``, ...

    For ``u1 = G1 e``, ``u2 = G2 u1``: ``A = [[A1, 0], [B2 C1, A2]]``, ``B = [B1; B2 D1]``,
    ``C = [D2 C1, C2]``, ``D = D2 D1``. Reset states keep their ``A_rho``; linear blocks get 1.

    Parameters
    ----------
    *blocks
        Reset systems or linear models (resetband or python-control), in signal order; at least one.

    Returns
    -------
    ResetSystem
        The chain, states in block order.

    Examples
    --------
    >>> import resetband as rb
    >>> C = rb.series(rb.fore(160.0, gamma=0.5), rb.lead(172.0, 9420.0))  # a CgLp as two blocks
    >>> C.order, C.resetting.tolist()
    (2, [True, False])
    """
    if not blocks:
        raise invalid("blocks", (), "series needs at least one block")
    out = as_reset_system(blocks[0])
    for block in blocks[1:]:
        nxt = as_reset_system(block)
        n1, n2 = out.order, nxt.order
        a = np.zeros((n1 + n2, n1 + n2))
        a[:n1, :n1] = out.A
        with np.errstate(over="ignore"):
            a[n1:, :n1] = np.outer(nxt.B, out.C)
            b = np.concatenate([out.B, nxt.B * out.D])
            c = np.concatenate([nxt.D * out.C, nxt.C])
            d = nxt.D * out.D
        a[n1:, n1:] = nxt.A
        if not all(np.all(np.isfinite(x)) for x in (a, b, c, d)):
            raise invalid("blocks", f"{len(blocks)} blocks", "the products of the blocks' gains overflow (> 1.8e308)")
        out = ResetSystem(a, b, c, d, np.concatenate([out.A_rho, nxt.A_rho]))
    return out


def ss(A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike = 0.0) -> StateSpace:
    """A continuous SISO state-space model ``x' = A x + B u, y = C x + D u``.

    Parameters
    ----------
    A
        n x n state matrix.
    B
        Input matrix, n x 1 (or length n).
    C
        Output matrix, 1 x n (or length n).
    D
        Feedthrough, a scalar.

    Returns
    -------
    StateSpace
    """
    return StateSpace(A, B, C, D)


def tf(num: ArrayLike, den: ArrayLike) -> StateSpace:
    """A proper SISO transfer function ``num(s) / den(s)`` (coefficients in descending powers of s) as a
    controllable-canonical state-space model.

    Parameters
    ----------
    num
        Numerator coefficients, descending powers of s.
    den
        Denominator coefficients, descending powers of s (``deg den >= deg num``).

    Returns
    -------
    StateSpace

    Examples
    --------
    >>> import resetband as rb
    >>> P = rb.tf([3.038e4], [1.0, 0.7413, 243.3])  # the paper's precision stage
    >>> P.order
    2
    """
    n = np.trim_zeros(finite_array("num", num, 1), "f")
    d = np.trim_zeros(finite_array("den", den, 1), "f")
    if d.size == 0:
        raise invalid("den", den, "the denominator must not be zero")
    if n.size == 0:
        n = np.zeros(1)
    if n.size > d.size:
        raise invalid(
            "num", num, f"the transfer function must be proper: deg(num) = {n.size - 1} > deg(den) = {d.size - 1}"
        )
    with np.errstate(over="ignore"):
        n, d = n / d[0], d / d[0]
    if not (np.all(np.isfinite(n)) and np.all(np.isfinite(d))):
        raise invalid("den", den, "its leading coefficient is too small: num / den[0] or den / den[0] overflows")
    order = d.size - 1
    n = np.concatenate([np.zeros(d.size - n.size), n])
    a = np.zeros((order, order))
    if order:
        a[0, :] = -d[1:]
        a[1:, :-1] = np.eye(order - 1)
    b = np.zeros(order)
    if order:
        b[0] = 1.0
    c = n[1:] - n[0] * d[1:]
    return StateSpace(a, b, c, n[0])


def as_statespace(system: Any, name: str = "system") -> StateSpace:
    """``system`` as a :class:`StateSpace`: accepts resetband models and python-control ``StateSpace`` /
    ``TransferFunction`` objects (continuous time, single input and output). Measured data
    (:class:`~resetband.frd.FrequencyResponse`, python-control ``FrequencyResponseData``) is refused with a pointer
    to :func:`resetband.fit`.

    Parameters
    ----------
    system
        The model.
    name
        The parameter name used in error messages.

    Returns
    -------
    StateSpace
        ``system`` itself if it is one (a :class:`ResetSystem` stays a reset system).
    """
    if isinstance(system, StateSpace):
        return system
    from .frd import is_frd

    if is_frd(system):
        from .plant import refuse_data

        raise refuse_data(name, system)
    module = type(system).__module__ or ""
    if module.startswith("control"):
        import control

        dt = getattr(system, "dt", 0)
        if dt not in (0, None):
            raise invalid(name, system, "must be a continuous-time system (dt = 0)")
        s = control.ss(system)
        if s.ninputs != 1 or s.noutputs != 1:
            raise invalid(name, system, "must have one input and one output")
        return StateSpace(np.asarray(s.A), np.asarray(s.B), np.asarray(s.C), np.asarray(s.D))
    raise invalid(
        name, type(system).__name__, "must be a resetband StateSpace/ResetSystem or a python-control LTI system"
    )
