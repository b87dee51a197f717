"""A 3D dam break onto an obstacle given as a triangle mesh: a streamlined
bridge pier (a teardrop prism, its nose towards the water) standing on the
floor of a 1.0 x 0.5 x 0.5 m tank, hit by a 0.3 m column of water. The pier
is made here with trimesh (:func:`pier_mesh`) and shipped as
examples/pier.stl for the scene file examples/mesh_obstacle.toml; the mesh is
filled with wall layers like any closed STL/OBJ/PLY would be."""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

from ..scenes import Box, Mesh, SceneBuilder
from .case import Case
from .scene import Scene

TANK = (1.0, 0.5, 0.5)
COLUMN = ((0.0, 0.0, 0.0), (0.3, 0.5, 0.3))
#: The pier: centre of its round back (x, y) [m], back radius [m], nose length [m], height [m].
PIER = ((0.72, 0.25), 0.05, 0.12, 0.2)


def pier_mesh(segments: int = 32):
    """The pier as a closed trimesh.Trimesh: the convex hull of a circle of
    radius r at (x, y) and a nose point a length ahead towards -x, extruded
    from z = 0 to the height."""
    import trimesh

    (cx, cy), r, nose, height = PIER
    angle = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    outline = np.vstack([np.column_stack([cx + r * np.cos(angle), cy + r * np.sin(angle)]), [[cx - nose, cy]]])
    points = np.vstack([np.column_stack([outline, np.zeros(len(outline))]), np.column_stack([outline, np.full(len(outline), height)])])
    return trimesh.convex.convex_hull(points)


#: The solver settings the case chooses over the core's defaults (``sphflow run``'s
#: help shows them).
SOLVER_DEFAULTS: dict[str, Any] = {"alpha": 0.02}


def mesh_obstacle(*, dx: float = 0.02, h_over_dx: float = 1.5, c0: Optional[float] = None, **solver_options: Any) -> Scene:
    """A 3D dam break onto a pier given as a mesh.

    Args:
        dx: particle spacing [m]; the tank and column are multiples of 0.01 m.
        h_over_dx: smoothing length over spacing [-].
        c0: speed of sound [m/s]; default 10 sqrt(2 g 0.3 m).
        **solver_options: any other SolverConfig field (artificial viscosity alpha default 0.02, ...).
    """
    solver_options = {**SOLVER_DEFAULTS, **solver_options}
    b = SceneBuilder(dim=3, dx=dx, h_over_dx=h_over_dx, c0=c0, name="mesh_obstacle")
    b.tank([0.0, 0.0, 0.0], list(TANK), name="tank")
    b.fluid(Box(*COLUMN), name="column")
    b.wall(Mesh(pier_mesh(), name="pier"), name="pier")
    return b.build(**solver_options)


CASE = Case(
    name="mesh-obstacle",
    builder=mesh_obstacle,
    t_end=1.0,
    summary="a 3D water column hits a bridge pier given as a triangle mesh (examples/mesh_obstacle.toml, examples/pier.stl)",
    solver_defaults=SOLVER_DEFAULTS,
)
