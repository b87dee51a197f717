"""The state of the particles, shared by scenes, I/O and post-processing:
the particle kinds and :class:`ParticleState` (one snapshot of every field)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core

#: Particle kinds, as stored in ``kinds`` arrays.
FLUID: int = _core.FLUID
WALL: int = _core.WALL
#: A fluid particle taken out of the run after leaving the domain (outputs only).
OUTSIDE: int = _core.OUTSIDE


def checked_array(name: str, value: ArrayLike, ndim: int, rows: Optional[int] = None, cols: Optional[int] = None) -> NDArray[np.float64]:
    """``value`` as a C-contiguous, finite float64 array of ``ndim`` dimensions
    (and ``rows`` rows, ``cols`` columns if given); TypeError or ValueError
    naming the argument otherwise."""
    array = np.asarray(value)
    if array.dtype.kind not in "iuf":
        raise TypeError(f"{name}: expected a real-valued numeric array, got dtype {array.dtype}")
    if array.ndim != ndim or (rows is not None and array.shape[0] != rows) or (cols is not None and array.shape[1] != cols):
        want = ", ".join(str(n) if n is not None else "*" for n in (rows, cols)[:ndim])
        raise ValueError(f"{name}: expected shape ({want}), got {array.shape}")
    array = np.ascontiguousarray(array, dtype=np.float64)
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: contains non-finite values")
    return array


@dataclass(frozen=True)
class ParticleState:
    """One state of the particles (N of them, D = 2 or 3): positions (N, D)
    [m], velocities (N, D) [m/s], densities (N,) [kg/m^3], pressures (N,)
    [Pa], masses (N,) [kg, kg/m in 2D], kinds (N,) (0 fluid, 1 wall), at
    ``time`` [s]."""

    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    densities: NDArray[np.float64]
    pressures: NDArray[np.float64]
    masses: NDArray[np.float64]
    kinds: NDArray[np.uint8]
    time: float = float("nan")

    def __post_init__(self) -> None:
        x = checked_array("positions", self.positions, 2)
        if x.shape[1] not in (2, 3):
            raise ValueError(f"positions: expected shape (N, 2) or (N, 3), got {x.shape}")
        n, d = x.shape
        object.__setattr__(self, "positions", x)
        object.__setattr__(self, "velocities", checked_array("velocities", self.velocities, 2, n, d))
        for name in ("densities", "pressures", "masses"):
            object.__setattr__(self, name, checked_array(name, getattr(self, name), 1, n))
        kinds = np.asarray(self.kinds)
        if kinds.shape != (n,) or kinds.dtype.kind not in "iu":
            raise ValueError(f"kinds: expected ({n},) integers, got shape {kinds.shape}, dtype {kinds.dtype}")
        object.__setattr__(self, "kinds", kinds.astype(np.uint8))
        if np.any(self.densities <= 0):
            raise ValueError("densities: must be positive")

    @classmethod
    def from_simulation(cls, sim) -> "ParticleState":
        """The current state of a sphflow.Simulation."""
        return cls(sim.positions(), sim.velocities(), sim.densities(), sim.pressures(), sim.masses(), sim.kinds(), sim.time)

    @property
    def dim(self) -> int:
        return self.positions.shape[1]

    @property
    def fluid(self) -> NDArray[np.bool_]:
        return self.kinds == FLUID

    @property
    def volumes(self) -> NDArray[np.float64]:
        """m / rho [m^3, m^2 in 2D]."""
        return self.masses / self.densities
