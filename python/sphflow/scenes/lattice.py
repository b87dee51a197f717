"""The one lattice every particle of a scene sits on: cell centres
origin + (i + 1/2) dx, i integer on each axis.

Fluid and walls share it, so no two particles are closer than dx, and where a
fluid region meets a wall the two meet with neither gap nor overlap: along
every lattice line crossing the wall surface, the last fluid particle and the
first wall particle are one spacing apart. A wall surface on a cell face (a
box face at origin + k dx) lies half a spacing from both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator

import numpy as np
from numpy.typing import NDArray

#: Candidate cells handled at once (bounds the builder's temporary memory).
CHUNK = 1 << 20


@dataclass(frozen=True)
class Lattice:
    """dx [m], origin (D,) [m]: a cell face of the lattice."""

    dx: float
    origin: tuple[float, ...]

    @property
    def dim(self) -> int:
        return len(self.origin)

    def index_range(self, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """(first, stop) cell indices per axis whose centres lie in [lo, hi]."""
        o = np.asarray(self.origin)
        first = np.ceil((np.asarray(lo) - o) / self.dx - 0.5 - 1e-9).astype(np.int64)
        stop = np.floor((np.asarray(hi) - o) / self.dx - 0.5 + 1e-9).astype(np.int64) + 1
        return first, np.maximum(stop, first)

    def count(self, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> int:
        first, stop = self.index_range(lo, hi)
        return math.prod(int(n) for n in stop - first)

    def centres(self, index: NDArray[np.int64]) -> NDArray[np.float64]:
        """(N, D) positions [m] of the cells ``index`` (N, D)."""
        return np.asarray(self.origin) + (index + 0.5) * self.dx

    def cells(self, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> Iterator[NDArray[np.int64]]:
        """The cells whose centres lie in [lo, hi], as (n, D) index arrays of
        at most about CHUNK rows, in slabs along the first axis."""
        first, stop = self.index_range(lo, hi)
        counts = stop - first
        if np.any(counts <= 0):
            return
        per_slab = math.prod(int(n) for n in counts[1:])
        slab = max(1, CHUNK // max(per_slab, 1))
        rest = [np.arange(a, b) for a, b in zip(first[1:], stop[1:])]
        for start in range(int(first[0]), int(stop[0]), slab):
            axes = [np.arange(start, min(start + slab, int(stop[0])))] + rest
            grids = np.meshgrid(*axes, indexing="ij")
            yield np.stack([g.ravel() for g in grids], axis=1)


def unique_rows(index: NDArray[np.int64]) -> NDArray[np.bool_]:
    """(N,) True at the first occurrence of each row of an (N, D) integer array."""
    if len(index) == 0:
        return np.zeros(0, bool)
    _, first = np.unique(index, axis=0, return_index=True)
    keep = np.zeros(len(index), bool)
    keep[first] = True
    return keep


def member(index: NDArray[np.int64], of: NDArray[np.int64]) -> NDArray[np.bool_]:
    """(N,) True where a row of ``index`` (N, D) is also a row of ``of`` (M, D)."""
    if len(index) == 0 or len(of) == 0:
        return np.zeros(len(index), bool)
    both = np.concatenate([of, index])
    _, inverse = np.unique(both, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    return np.isin(inverse[len(of):], inverse[:len(of)])
