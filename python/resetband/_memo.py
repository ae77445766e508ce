"""Results computed once per distinct input: a small cache keyed on the values of the inputs (the bytes of
arrays, not the identity of the objects holding them), so that equal models built separately share one result."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any, TypeVar

import numpy as np

__all__ = ["Memo", "value_key"]

T = TypeVar("T")


def value_key(*parts: Any) -> tuple[Hashable, ...]:
    """A hashable key equal for equal values: an array becomes ``(shape, dtype, bytes)``, a tuple or list its
    items' keys, any other value itself (it must be hashable)."""
    out: list[Hashable] = []
    for p in parts:
        if isinstance(p, np.ndarray):
            out.append((p.shape, p.dtype.str, p.tobytes()))
        elif isinstance(p, tuple | list):
            out.append(value_key(*p))
        else:
            out.append(p)
    return tuple(out)


class Memo:
    """At most ``size`` results, the least recently used dropped first; an input whose computation raises is not
    remembered (it raises again next time)."""

    def __init__(self, size: int = 256) -> None:
        self.size = size
        self._items: OrderedDict[Hashable, Any] = OrderedDict()

    def get(self, key: Hashable, compute: Callable[[], T]) -> T:
        """The result for ``key``, computed by ``compute()`` the first time.

        Parameters
        ----------
        key
            A :func:`value_key` of the inputs.
        compute
            Computes the result from those inputs.

        Returns
        -------
        object
            The (shared) result: callers must not modify it.
        """
        try:
            self._items.move_to_end(key)
            return self._items[key]  # type: ignore[no-any-return]
        except KeyError:
            pass
        value = compute()
        self._items[key] = value
        if len(self._items) > self.size:
            self._items.popitem(last=False)
        return value
