"""Shared pieces of the tank scenes: lattices, wall layers, hydrostatic start.

Coordinates: the origin is the tank's inner bottom-left corner, x along the
floor, gravity along the last axis (-y in 2D, -z in 3D). Particles sit at
cell centres of a lattice of spacing dx aligned with the origin, so the
inner faces of the walls lie exactly on the tank's faces.
"""

from __future__ import annotations

import math
import os
import warnings
from typing import Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from ..eos import tait_density

GRAVITY = 9.81

#: The most particles a scene may have unless the environment variable
#: SPHFLOW_MAX_PARTICLES says otherwise (the override).
MAX_PARTICLES = 20_000_000

#: Bytes a particle takes over a run: the core's arrays (state, rates,
#: predictions, records, the positions of the last sort) and Verlet lists,
#: and the builders' and frames' copies in Python; an upper estimate.
BYTES_PER_PARTICLE = 2048


def available_memory() -> Optional[int]:
    """Free physical memory [bytes], where the system says."""
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_size(count: int) -> None:
    """Refuse, before allocating, a lattice of ``count`` points above the
    particle limit or the free memory, with both numbers."""
    limit = int(os.environ.get("SPHFLOW_MAX_PARTICLES", MAX_PARTICLES))
    if count > limit:
        raise ValueError(f"dx: the scene needs about {count:,} particles, above the limit of {limit:,} "
                         "(set SPHFLOW_MAX_PARTICLES to allow more, or choose a coarser dx)")
    free = available_memory()
    need = count * BYTES_PER_PARTICLE
    if free is not None and need > free:
        raise ValueError(f"dx: the scene needs about {count:,} particles, about {need / 2**30:.1f} GiB, "
                         f"more than the {free / 2**30:.1f} GiB of free memory; choose a coarser dx")


def check_positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: must be a positive finite number, got {value}")
    return value


def cells(name: str, length: float, dx: float) -> int:
    """Number of lattice cells of size dx across ``length``; warns if it does not divide."""
    n = round(length / dx)
    if n < 1:
        raise ValueError(f"{name}: {length} m is less than one particle spacing dx = {dx} m")
    if abs(n * dx - length) > 1e-6 * length:
        warnings.warn(f"{name} = {length} m is not a multiple of dx = {dx} m; using {n * dx:.6g} m", stacklevel=3)
    return n


def lattice(counts: Sequence[int], dx: float, offset: Sequence[int] | None = None) -> NDArray[np.float64]:
    """Cell centres (i + 1/2) dx for i in [offset, offset + count) on each axis, (N, D)."""
    offset = offset or [0] * len(counts)
    check_size(math.prod(int(n) for n in counts))
    axes = [(np.arange(o, o + n) + 0.5) * dx for n, o in zip(counts, offset)]
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def tank_walls(interior_cells: Sequence[int], dx: float, layers: int) -> NDArray[np.float64]:
    """Wall particles of an open-topped tank: ``layers`` layers around the
    interior box [0, n_d dx] on every side but the top (N, D)."""
    dim = len(interior_cells)
    counts = [n + 2 * layers for n in interior_cells[:-1]] + [interior_cells[-1] + layers]
    points = lattice(counts, dx, offset=[-layers] * dim)
    inside = np.ones(len(points), dtype=bool)
    for d, n in enumerate(interior_cells):
        inside &= (points[:, d] > 0) & (points[:, d] < n * dx)
    return points[~inside]


def box_wall_normals(points: NDArray[np.float64], interior: Sequence[float]) -> NDArray[np.float64]:
    """For points outside the box [0, interior], the vector to its nearest
    surface point (N, D) [m]: along the normal of the face they face, and to
    the edge or corner for those beyond one. The wall particles of
    `tank_walls` lie half a spacing and more outside the box, so every vector
    is at least dx/2 long; the mDBC ghost node is x + 2 vector."""
    return np.clip(points, 0.0, np.asarray(interior, dtype=float)) - points


def wall_layers(h: float, dx: float) -> int:
    """Enough layers that a fluid particle at the wall sees a full kernel: ceil(2h/dx)."""
    return math.ceil(2.0 * h / dx - 1e-9)


def hydrostatic_density(depth: NDArray[np.float64], rho0: float, c0: float, gamma: float, g: float) -> NDArray[np.float64]:
    """Density under the core's Tait equation at hydrostatic pressure rho0 g depth."""
    return tait_density(rho0 * g * np.clip(depth, 0.0, None), rho0, c0, gamma)


def column_depth(points: NDArray[np.float64], column_hi: Sequence[float], reach: float) -> NDArray[np.float64]:
    """Depth below the top of a fluid column [0, column_hi] of points within
    ``reach`` of it horizontally (so walls beside and under the column count),
    zero elsewhere."""
    horizontal = points[:, :-1]
    hi = np.asarray(column_hi[:-1])
    gap = np.linalg.norm(np.clip(horizontal, 0.0, hi) - horizontal, axis=1)
    depth = column_hi[-1] - points[:, -1]
    return np.where(gap <= reach, np.clip(depth, 0.0, None), 0.0)


def tank_scene(
    name: str,
    *,
    dx: float,
    column: Sequence[float],
    tank: Sequence[float],
    h_over_dx: float,
    c0: float | None,
    rho0: float,
    gamma: float,
    g: float,
    solver_options: dict,
    params: Optional[dict] = None,
):
    """A fluid column [0, column] at rest, hydrostatic, in an open tank [0, tank].

    The speed of sound defaults to 10 sqrt(2 g H) (H the column height), so
    that density varies by under 1% (Monaghan 1994).
    """
    from ..config import SolverConfig, as_tuple
    from ..state import FLUID, WALL
    from .scene import Scene

    dx = check_positive("dx", dx)
    h_over_dx = check_positive("h_over_dx", h_over_dx)
    rho0 = check_positive("rho0", rho0)
    gamma = check_positive("gamma", gamma)
    g = check_positive("g", g)
    axes = ["width", "breadth", "height"] if len(column) == 3 else ["width", "height"]
    column = [check_positive(a, v) for a, v in zip(axes, column)]
    tank = [check_positive(f"tank_{a}", v) for a, v in zip(axes, tank)]
    column_cells = [cells(a, v, dx) for a, v in zip(axes, column)]
    tank_cells = [cells(f"tank_{a}", v, dx) for a, v in zip(axes, tank)]
    for a, nc, nt in zip(axes, column_cells, tank_cells):
        if nc > nt:
            raise ValueError(f"the fluid overlaps the tank walls: column {a} {nc * dx:.6g} m exceeds the tank's {nt * dx:.6g} m")
    column = [n * dx for n in column_cells]
    tank = [n * dx for n in tank_cells]
    height = column[-1]
    if c0 is None:
        c0 = 10.0 * math.sqrt(2.0 * g * height)
    c0 = check_positive("c0", c0)
    h = h_over_dx * dx
    layers = wall_layers(h, dx)
    fluid = lattice(column_cells, dx)
    walls = tank_walls(tank_cells, dx, layers)
    positions = np.vstack([fluid, walls])
    kinds = np.concatenate([np.full(len(fluid), FLUID, np.uint8), np.full(len(walls), WALL, np.uint8)])
    depth = column_depth(positions, column, reach=(layers + 0.5) * dx)
    densities = hydrostatic_density(depth, rho0, c0, gamma, g)
    dim = len(column)
    margin = (layers + 2) * dx
    lo = [-margin] * dim
    hi = [t + margin for t in tank[:-1]] + [max(tank[-1], height) + 2.0 * height]
    gravity = [0.0] * (dim - 1) + [-g]
    config = SolverConfig(h=h, spacing=dx, c0=c0, domain_lo=as_tuple(lo), domain_hi=as_tuple(hi), rho0=rho0, gamma=gamma,
                          gravity=as_tuple(gravity), **solver_options)
    params = dict(params or {}, dx=dx, h=h, h_over_dx=h_over_dx, c0=c0, rho0=rho0, g=g, wall_layers=layers,
                  column=column, tank=tank)
    # Each particle holds the mass of its lattice cell at its hydrostatic density, so
    # that its volume m/rho is the cell volume dx^D: with a constant mass the
    # uniform lattice would not match the densities, and the symmetric pressure
    # gradient would be off by 2 p / (rho0 c0^2) (1% at the bottom at c0 = 10 sqrt(2 g H)).
    masses = densities * dx**dim
    normals = np.zeros_like(positions)
    normals[len(fluid):] = box_wall_normals(walls, tank)
    return Scene(name, positions, np.zeros_like(positions), masses, densities, kinds, config, params, wall_normals=normals)
