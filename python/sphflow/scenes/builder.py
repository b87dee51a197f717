"""SceneBuilder: fluid regions and wall bodies in, a Scene (particles + settings) out.

    import sphflow
    from sphflow.scenes import Box, Polygon

    b = sphflow.SceneBuilder(dim=2, dx=0.01)
    b.tank([0, 0], [1.61, 0.6])                       # open top, ceil(2h/dx) layers
    b.fluid(Box([0, 0], [0.6, 0.3]))                  # hydrostatic, at rest
    b.wall(Polygon([[0.9, 0], [1.0, 0], [0.95, 0.1]]))  # an obstacle
    scene = b.build(alpha=0.02)                       # any solver setting

Every particle sits on one lattice (sphflow.scenes.lattice); the lattice's
origin defaults to the lower corner of the first tank (else of the first box,
else 0), so a tank's faces lie on cell faces. The builder estimates the
particle count and memory from the geometry and refuses a scene that is too
large before it allocates anything (sphflow.scenes.estimate).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..config import SolverConfig, as_tuple
from ..scenarios._builders import GRAVITY, wall_layers
from ..scenarios.scene import Scene
from ..state import FLUID, WALL
from .estimate import Estimate, refuse_if_too_large
from .initial import free_surface, hydrostatic_densities, velocity_field
from .lattice import Lattice, member, unique_rows
from .shapes import Box, Shape
from .walls import Solid, WallBody

#: Fewer particles than this across a fluid region's thinnest part get a warning.
MIN_ACROSS = 10

#: Regions whose bounding box has more lattice cells than this skip the
#: thinness measure (a distance transform of the box), which would cost more
#: memory than the particles themselves.
_THINNESS_CELLS = 20_000_000



class SceneWarning(UserWarning):
    """A scene that builds but may not resolve what it models (a thin region)."""


Velocity = Union[None, Sequence[float], Callable[[NDArray[np.float64]], NDArray[np.float64]]]


@dataclass
class FluidRegion:
    """One fluid region: ``shape``, initial ``velocity`` (None: at rest;
    a (D,) vector [m/s]; or a function of positions (N, D) -> (N, D))."""

    shape: Shape
    velocity: Velocity = None
    name: str = ""


def _number(name: str, value: Any, positive: bool = True, minimum: Optional[float] = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0) or (minimum is not None and v < minimum):
        raise ValueError(f"{name}: must be a {'positive ' if positive else ''}finite number"
                         f"{f' >= {minimum:g}' if minimum is not None else ''}, got {value!r}")
    return v


class SceneBuilder:
    """Build a scene from regions: fluid (any shape) and walls (layers of
    particles on the solid side of a shape's surface).

    Args:
        dim: 2 or 3.
        dx: particle spacing [m].
        h_over_dx: smoothing length over spacing [-] (h/dx below 1 is refused).
        rho0: rest density [kg/m^3].
        c0: speed of sound [m/s]; default 10 max(sqrt(2 g H), |u0|max), H the
            fluid's height (so that the density varies by under 1%).
        gamma: Tait exponent [-].
        gravity: body acceleration (D,) [m/s^2]; default -9.81 along the last axis.
        origin: a cell face of the lattice (D,) [m]; default the lower corner of
            the first tank, else of the first box region, else 0.
        domain: (lo, hi) of the domain box [m]; default from the geometry (a
            margin of layers + 2 spacings, and twice the fluid's height above).
        max_particles: refuse scenes above this many particles [-]; default
            SPHFLOW_MAX_PARTICLES or sphflow.scenarios._builders.MAX_PARTICLES.
        name: the scene's name (in summaries).
    """

    def __init__(self, *, dim: int, dx: float, h_over_dx: float = 1.5, rho0: float = 1000.0, c0: Optional[float] = None,
                 gamma: float = 7.0, gravity: Optional[ArrayLike] = None, origin: Optional[ArrayLike] = None,
                 domain: Optional[tuple[ArrayLike, ArrayLike]] = None, max_particles: Optional[int] = None,
                 name: str = "scene") -> None:
        if isinstance(dim, bool) or dim not in (2, 3):
            raise ValueError(f"dim: must be 2 or 3, got {dim!r}")
        self.dim = int(dim)
        self.dx = _number("dx", dx)
        self.h_over_dx = _number("h_over_dx", h_over_dx)
        if self.h_over_dx < 1.0:
            raise ValueError(f"h_over_dx: {h_over_dx} is below 1: the kernel (support 2h) would barely reach the nearest "
                             "neighbours; use 1.2 to 2 (default 1.5)")
        self.rho0 = _number("rho0", rho0)
        self.c0 = None if c0 is None else _number("c0", c0)
        self.gamma = _number("gamma", gamma, minimum=1.0)
        self.gravity = self._vector("gravity", gravity) if gravity is not None else np.array([0.0] * (self.dim - 1) + [-GRAVITY])
        self.origin = None if origin is None else self._vector("origin", origin)
        self.domain = None if domain is None else (self._vector("domain min", domain[0]), self._vector("domain max", domain[1]))
        if max_particles is not None and (isinstance(max_particles, bool) or not isinstance(max_particles, (int, np.integer))
                                          or max_particles < 1):
            raise ValueError(f"max_particles: expected a whole number >= 1, got {max_particles!r}")
        self.max_particles = max_particles
        self.name = str(name)
        self.fluids: list[FluidRegion] = []
        self.walls: list[WallBody] = []

    def _vector(self, name: str, value: ArrayLike) -> NDArray[np.float64]:
        try:
            v = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise TypeError(f"{name}: expected {self.dim} numbers, got {value!r}") from None
        if v.shape != (self.dim,) or not np.all(np.isfinite(v)):
            raise ValueError(f"{name}: expected {self.dim} finite numbers, got {value!r}")
        return v

    def _shape(self, what: str, shape: Shape) -> Shape:
        if not isinstance(shape, Shape):
            raise TypeError(f"{what}: expected a shape of sphflow.scenes (Box, Ball, Cylinder, Polygon, Mesh), got {type(shape).__name__}")
        if shape.dim != self.dim:
            raise ValueError(f"{what} {shape.name}: a {shape.dim}D shape in a {self.dim}D scene"
                             + ("; cut a mesh with sphflow.scenes.mesh_section for 2D" if shape.dim == 3 else ""))
        return shape

    @property
    def h(self) -> float:
        return self.h_over_dx * self.dx

    @property
    def default_layers(self) -> int:
        """Wall layers of the kernel support: ceil(2h/dx)."""
        return wall_layers(self.h, self.dx)

    def fluid(self, shape: Shape, *, velocity: Velocity = None, name: str = "") -> "SceneBuilder":
        """Fill ``shape`` with fluid (hydrostatic; at rest unless ``velocity``:
        a (D,) vector [m/s] or a function of positions (N, D) -> (N, D))."""
        self.fluids.append(FluidRegion(self._shape(f"fluid {len(self.fluids)}", shape), velocity, name or f"fluid {len(self.fluids)}"))
        return self

    def wall(self, shape: Shape, *, solid: Solid = "inside", layers: Optional[int] = None, open_top: bool = False,
             motion: Any = None, name: str = "") -> "SceneBuilder":
        """A wall body on ``shape``: ``solid`` "inside" (an obstacle, the
        default) or "outside" (a container around the shape; ``open_top``
        leaves out its lid); ``layers`` (default ceil(2h/dx)); ``motion`` (a
        sphflow.motion motion; default fixed)."""
        self._shape(f"wall {len(self.walls)}", shape)
        self.walls.append(WallBody(shape, solid, layers, bool(open_top), motion, name or f"wall {len(self.walls)}"))
        return self

    def tank(self, lo: ArrayLike, hi: ArrayLike, *, open_top: bool = True, layers: Optional[int] = None, motion: Any = None,
             name: str = "") -> "SceneBuilder":
        """Walls around the box [lo, hi] [m] (open top by default)."""
        return self.wall(Box(self._vector("tank min", lo), self._vector("tank max", hi)), solid="outside", layers=layers,
                         open_top=open_top, motion=motion, name=name or f"tank {len(self.walls)}")

    def _thickness(self, body: WallBody) -> float:
        return (body.layers or self.default_layers) * self.dx

    def estimate(self) -> Estimate:
        """The particle count and memory the scene will take, from the geometry alone."""
        v = self.dx**self.dim
        n_fluid = sum(f.shape.volume for f in self.fluids) / v
        n_wall = sum(w.estimate(self.dx, self._thickness(w)) for w in self.walls)
        return Estimate(int(math.ceil(n_fluid)), int(math.ceil(n_wall)))

    def lattice(self) -> Lattice:
        if self.origin is not None:
            return Lattice(self.dx, tuple(self.origin))
        tanks = [w.shape for w in self.walls if w.solid == "outside" and isinstance(w.shape, Box)]
        boxes = [f.shape for f in self.fluids if isinstance(f.shape, Box)]
        first = (tanks + boxes)[:1]
        return Lattice(self.dx, tuple(first[0].bounds[0]) if first else (0.0,) * self.dim)

    def build(self, **solver_options: Any) -> Scene:
        """The Scene: fluid then wall particles, hydrostatic, with ``bodies``
        ((N,) wall body per particle, -1 for fluid), ``wall_normals`` ((N, D)
        [m], zero rows for fluid) and ``motions`` (one per body)."""
        if not self.fluids:
            raise ValueError("the scene has no fluid region: add one with fluid(...) ([[fluid]] in a scene file)")
        refuse_if_too_large(self.estimate(), self.max_particles)
        lattice = self.lattice()
        wall_index, bodies = self._wall_sites(lattice)
        fluid_index, region = self._fluid_sites(lattice, wall_index, bodies)
        fluid_x = lattice.centres(fluid_index)
        wall_x = lattice.centres(wall_index)
        self._check_thinness(lattice, fluid_index, region)

        def is_solid(x: NDArray[np.float64]) -> NDArray[np.bool_]:
            out = np.zeros(len(x), bool)
            for w in self.walls:
                out |= w.displaces(x) | w.in_layers(x, self._thickness(w))
            return out

        surface = free_surface(fluid_index, lattice, is_solid)
        height = float(np.max(surface - fluid_x[:, -1])) + 0.5 * self.dx
        g = -float(self.gravity[-1])
        velocities = np.zeros_like(fluid_x)
        for k, f in enumerate(self.fluids):
            mine = region == k
            velocities[mine] = velocity_field(f.velocity, fluid_x[mine], f.name)
        c0 = self.c0
        if c0 is None:
            speed = max(math.sqrt(2.0 * g * height) if g > 0 else 0.0, float(np.max(np.linalg.norm(velocities, axis=1), initial=0.0)))
            if speed <= 0:
                raise ValueError("c0: there is neither gravity along the last axis nor an initial velocity to derive it from; give c0")
            c0 = 10.0 * speed
        layers_max = max([(w.layers or self.default_layers) for w in self.walls], default=self.default_layers)
        # A wall particle takes the depth of fluid within its layers' reach (corners: the diagonal).
        reach = math.sqrt(self.dim) * (layers_max + 1) * self.dx
        rho_fluid, rho_wall = hydrostatic_densities(fluid_x, surface, wall_x, reach, self.rho0, c0, self.gamma, g)

        positions = np.vstack([fluid_x, wall_x])
        n_f, n_w = len(fluid_x), len(wall_x)
        kinds = np.concatenate([np.full(n_f, FLUID, np.uint8), np.full(n_w, WALL, np.uint8)])
        densities = np.concatenate([rho_fluid, rho_wall])
        masses = densities * self.dx**self.dim
        normals = np.zeros_like(positions)
        for b, w in enumerate(self.walls):
            mine = bodies == b
            normals[n_f:][mine] = w.normals(wall_x[mine])
        body_of = np.concatenate([np.full(n_f, -1, np.int32), bodies.astype(np.int32)])
        lo, hi = self._domain(np.vstack([positions, self._swept(wall_x, bodies)]), height)
        config = SolverConfig(h=self.h, spacing=self.dx, c0=c0, domain_lo=as_tuple(lo), domain_hi=as_tuple(hi), rho0=self.rho0,
                              gamma=self.gamma, gravity=as_tuple(self.gravity), **solver_options)
        params = {"dx": self.dx, "h": self.h, "h_over_dx": self.h_over_dx, "c0": c0, "rho0": self.rho0, "g": g,
                  "wall_layers": [w.layers or self.default_layers for w in self.walls], "fluid_height": height,
                  "lattice_origin": list(lattice.origin), "fluids": [f.name for f in self.fluids],
                  "walls": [w.name for w in self.walls],
                  "fluid_per_region": [int(np.count_nonzero(region == k)) for k in range(len(self.fluids))],
                  "wall_per_body": [int(np.count_nonzero(bodies == b)) for b in range(len(self.walls))]}
        return make_scene(self.name, positions, np.vstack([velocities, np.zeros_like(wall_x)]), masses, densities, kinds, config,
                          params, wall_normals=normals, bodies=body_of, motions=[w.motion for w in self.walls])

    def _wall_sites(self, lattice: Lattice) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Lattice indices of every wall particle, and the body of each; where
        bodies overlap, the first one added keeps the site."""
        parts = [w.sites(lattice, self._thickness(w)) for w in self.walls]
        if not parts:
            return np.zeros((0, self.dim), np.int64), np.zeros(0, np.int64)
        index = np.concatenate(parts)
        bodies = np.concatenate([np.full(len(p), b, np.int64) for b, p in enumerate(parts)])
        keep = unique_rows(index)
        return index[keep], bodies[keep]

    def _fluid_sites(self, lattice: Lattice, wall_index: NDArray[np.int64],
                     bodies: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Lattice indices of every fluid particle and its region. Obstacles cut
        the fluid out of their whole inside; a region reaching into a
        container's layers is refused (the fluid would sit in the wall)."""
        containers = [b for b, w in enumerate(self.walls) if w.solid == "outside"]
        index_parts, region_parts = [], []
        for k, f in enumerate(self.fluids):
            lo, hi = f.shape.bounds
            chosen = []
            for cells in lattice.cells(lo, hi):
                x = lattice.centres(cells)
                inside = f.shape.contains(x)
                for w in self.walls:
                    if w.solid == "inside":
                        inside[inside] &= ~w.displaces(x[inside])
                chosen.append(cells[inside])
            cells = np.concatenate(chosen) if chosen else np.zeros((0, self.dim), np.int64)
            for b in containers:
                overlap = member(cells, wall_index[bodies == b])
                if np.any(overlap):
                    raise ValueError(f"{f.name} ({f.shape.name}) overlaps {self.walls[b].name} ({self.walls[b].shape.name}): "
                                     f"{np.count_nonzero(overlap)} fluid particles would sit in its wall layers; keep the fluid "
                                     "inside the tank")
            if len(cells) == 0:
                raise ValueError(f"{f.name} ({f.shape.name}): no fluid particle fits (the region is smaller than the spacing "
                                 f"dx = {self.dx:g} m, or lies inside a wall)")
            index_parts.append(cells)
            region_parts.append(np.full(len(cells), k, np.int64))
        index = np.concatenate(index_parts)
        region = np.concatenate(region_parts)
        keep = unique_rows(index)
        return index[keep], region[keep]

    def _check_thinness(self, lattice: Lattice, fluid_index: NDArray[np.int64], region: NDArray[np.int64]) -> None:
        """Warn where a fluid region is fewer than MIN_ACROSS particles across
        its thinnest part (twice the largest distance from its edge, measured
        by a distance transform of its cells)."""
        from scipy.ndimage import distance_transform_edt

        for k, f in enumerate(self.fluids):
            cells = fluid_index[region == k]
            first = cells.min(axis=0)
            shape = cells.max(axis=0) - first + 3
            if math.prod(int(n) for n in shape) > _THINNESS_CELLS:
                continue
            grid = np.zeros(tuple(int(n) for n in shape), bool)
            grid[tuple((cells - first + 1).T)] = True
            across = 2.0 * float(distance_transform_edt(grid).max()) - 1.0
            if across < MIN_ACROSS:
                warnings.warn(f"{f.name} ({f.shape.name}) is only about {across:.0f} particles across at its thickest part; SPH needs "
                              f"about {MIN_ACROSS} across a region to resolve it: choose a smaller dx", SceneWarning, stacklevel=3)

    def _swept(self, wall_x: NDArray[np.float64], bodies: NDArray[np.int64]) -> NDArray[np.float64]:
        """Corners of where each periodically moving body goes over one period
        (sine translations and rotations), so that the domain holds them; a
        body moving without a period (a translation, a Python function) is
        the caller's to fit (``domain``)."""
        out = [np.zeros((0, self.dim))]
        for b, w in enumerate(self.walls):
            period = getattr(w.motion, "period", None)
            mine = wall_x[bodies == b]
            if period is None or not hasattr(w.motion, "positions_at") or len(mine) == 0:
                continue
            lo, hi = mine.min(axis=0), mine.max(axis=0)
            corners = np.array(np.meshgrid(*zip(lo, hi), indexing="ij")).reshape(self.dim, -1).T
            out += [w.motion.positions_at(t, corners) for t in np.linspace(0.0, float(period), 65)]
        return np.vstack(out)

    def _domain(self, positions: NDArray[np.float64], height: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if self.domain is not None:
            lo, hi = self.domain
            outside = np.any((positions < lo) | (positions > hi), axis=1)
            if np.any(outside):
                raise ValueError(f"domain: {np.count_nonzero(outside)} particles of the scene lie outside "
                                 f"{lo.tolist()} to {hi.tolist()}")
            return lo, hi
        # Two spacings beyond the outermost particles' cells; above, room for
        # a splash twice the fluid's height.
        margin = 2.5 * self.dx
        lo = positions.min(axis=0) - margin
        hi = positions.max(axis=0) + margin
        hi[-1] = max(hi[-1], positions[:, -1].max() + 0.5 * self.dx + 2.0 * height)
        return lo, hi


def make_scene(name: str, positions, velocities, masses, densities, kinds, config, params, *, wall_normals, bodies,
               motions) -> Scene:
    """A Scene with its wall normals, bodies and motions (Fixed() for a fixed body)."""
    from ..motion import Fixed

    return Scene(name, positions, velocities, masses, densities, kinds, config, params, wall_normals=wall_normals, bodies=bodies,
                 motions=[Fixed() if m is None else m for m in motions])
