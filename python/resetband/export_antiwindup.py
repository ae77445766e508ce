"""The anti-windup of the C controller :func:`~resetband.export_c` generates (:mod:`resetband.antiwindup`).

The C step runs the core's law with the core's numbers (``C_i`` and ``gain / (fs C_i)`` of
:meth:`~resetband.Controller.matrices`, 17 significant digits) and its operations in its order, after the flow or
jump update and before the states are stored, so that a double build returns the simulated ``u`` bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["anti_windup_code"]


def anti_windup_code(
    aw: dict[str, Any] | None, u_limit: tuple[float, float] | None, t: str, lit: Callable[[float], str], flush: str
) -> tuple[list[tuple[str, str]], list[str], list[str], list[str], list[str]]:
    """``(fields, decls, step, flush, init)`` lines of the anti-windup of the controller's matrices ``aw``
    (:meth:`~resetband.Controller.matrices`' ``anti_windup``; None: none) for the C type ``t``, literal ``lit``
    and subnormal guard ``flush``.
    The step lines run with ``xn`` the updated states, ``s->x`` the previous ones and ``u`` the output."""
    if aw is None or u_limit is None:
        return [], [], [], [], []
    zero = lit(0.0)
    decls = [f"static const {t} AW_LO = {lit(u_limit[0])};", f"static const {t} AW_HI = {lit(u_limit[1])};"]
    step: list[str] = []
    w = step.append
    if aw["clamp"]:
        w("    { /* anti-windup, clamp: a state whose update drives u further into the limit keeps its value */")
        w(f"        {t} clamped = {zero}, du;")
        w("        if (AW_HI < u || u < AW_LO) {")
        for i, c in zip(aw["states"], aw["c"], strict=True):
            w(f"            du = {lit(c)} * (xn[{i}] - s->x[{i}]);")
            w(f"            if ((AW_HI < u && {zero} < du) || (u < AW_LO && du < {zero})) {{")
            w(f"                xn[{i}] = s->x[{i}];")
            w("                clamped = clamped + du;")
            w("            }")
        w("        }")
        w("        u = u - clamped;")
        w("    }")
        return [], decls, step, [], []
    w("    { /* anti-windup, back-calculation from the previous sample's excess clip(u) - u */")
    w(f"        {t} fed = {zero}, inc;")
    for i, c, k in zip(aw["states"], aw["c"], aw["k_back"], strict=True):
        w(f"        inc = {lit(k)} * s->aw_excess;")
        w(f"        xn[{i}] = xn[{i}] + inc;")
        w(f"        fed = fed + {lit(c)} * inc;")
    w("        u = u + fed;")
    w("        s->aw_excess = (u < AW_LO ? AW_LO : (AW_HI < u ? AW_HI : u)) - u;")
    w("    }")
    fields = [(f"{t} aw_excess;", "anti-windup: clip(u) - u at the previous sample")]
    return fields, decls, step, [f"        s->aw_excess = {flush}(s->aw_excess);"], [f"    s->aw_excess = {zero};"]
