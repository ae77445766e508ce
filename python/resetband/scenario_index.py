"""The scenarios of a sweep as indices into distinct values: the distinct rows of columns in order of first
appearance (:func:`first_appearance`), an axis's distinct values (:func:`distinct`), a grid's positions
(:func:`grid_index`) and the scenario tuples zipped from ``(values, index)`` per field (:func:`zip_scenarios`)."""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["distinct", "first_appearance", "grid_index", "zip_scenarios"]


def first_appearance(*columns: NDArray[Any]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """``(first, index)`` of the distinct rows of equal-length columns (numbers or labels): where each first
    appears, in that order, and each row's number among them. Rows are the same when their values are equal (-0.0
    and 0.0, NaN and NaN), as the keys of a dict of exact floats are; a constant column costs one comparison."""
    varying = [c for c in columns if not (np.all(c == c[0]) or np.all(c != c))]
    if not varying:
        return np.zeros(1, dtype=np.intp), np.zeros(columns[0].size, dtype=np.intp)
    key = varying[0]
    for c in varying[1:]:  # the pair of ranks of two columns as one number (below n**2)
        a, b = (np.unique(x, return_inverse=True)[1].reshape(-1) for x in (key, c))
        key = a * (int(b.max()) + 1) + b
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty(order.size, dtype=np.intp)
    rank[order] = np.arange(order.size)
    return first[order], rank[inverse.reshape(-1)]


def distinct(values: list[Any], coord: NDArray[Any]) -> tuple[list[Any], NDArray[np.intp]]:
    """``(distinct values, index of each value among them)`` of an axis, in order of first appearance: numbers
    are the same when equal, objects (laws, systems) when identical; a repeated value is simulated once and its
    results copied."""
    if coord.dtype == object:  # laws, systems, limits: by identity
        coord = np.fromiter(map(id, values), dtype=np.uint64, count=len(values))
    first, index = first_appearance(coord)
    return [values[i] for i in first.tolist()], index


def spread(values: Sequence[Any], index: NDArray[np.intp]) -> Iterable[Any]:
    """``values[i]`` for each ``i`` in ``index``, lazily: one value repeated, or the values themselves when there
    are as many as scenarios (then ``index`` is ``0, 1, ...``: a list's values in order of first appearance, a
    grid's only axis)."""
    if len(values) == 1:
        return itertools.repeat(values[0], index.size)
    return values if len(values) == index.size else map(values.__getitem__, index.tolist())


def zip_scenarios(*fields: tuple[Sequence[Any], NDArray[np.intp]]) -> list[tuple[Any, ...]]:
    """The scenario tuples from ``(values, index)`` per field: field ``j`` of scenario ``i`` is
    ``values_j[index_j[i]]``, built in C (no tuple per scenario but the scenario's own)."""
    return list(zip(*(spread(v, ix) for v, ix in fields), strict=True))


def grid_index(shape: tuple[int, ...], axis: int) -> NDArray[np.intp]:
    """Each scenario's position along ``axis`` of a grid of ``shape``, scenarios in C order."""
    along = np.arange(shape[axis]).reshape([-1 if j == axis else 1 for j in range(len(shape))])
    return np.broadcast_to(along, shape).reshape(-1)
