"""A 2D dam break onto a block: the column of the dam break (0.6 m wide, 0.3 m
high) at the left of an open tank 1.61 m long, a 0.1 m square block on the
floor at x = 1.0 m, built with sphflow.SceneBuilder (the same scene as
examples/dam_break_obstacle.toml). A pressure probe sits on the block's face
towards the column, 2 cm above the floor (half a spacing off the face)."""

from __future__ import annotations

from typing import Any, Optional

from ..scenes import Box, SceneBuilder
from .case import Case
from .scene import Scene

#: The geometry [m]: tank length and height, column width and height, block corners.
TANK = (1.61, 0.6)
COLUMN = (0.6, 0.3)
BLOCK = ((1.0, 0.0), (1.1, 0.1))


#: The solver settings the case chooses over the core's defaults (``sphflow run``'s
#: help shows them).
SOLVER_DEFAULTS: dict[str, Any] = {"alpha": 0.02}


def dam_break_obstacle(*, dx: float = 0.01, h_over_dx: float = 1.5, c0: Optional[float] = None, **solver_options: Any) -> Scene:
    """A dam break onto a block on the tank floor.

    Args:
        dx: particle spacing [m]; the tank, column and block are multiples of 0.01 m.
        h_over_dx: smoothing length over spacing [-].
        c0: speed of sound [m/s]; default 10 sqrt(2 g 0.3 m).
        **solver_options: any other SolverConfig field (artificial viscosity alpha default 0.02, ...).
    """
    solver_options = {**SOLVER_DEFAULTS, **solver_options}
    b = SceneBuilder(dim=2, dx=dx, h_over_dx=h_over_dx, c0=c0, name="dam_break_obstacle")
    b.tank([0.0, 0.0], list(TANK), name="tank")
    b.fluid(Box([0.0, 0.0], list(COLUMN)), name="column")
    b.wall(Box(*BLOCK), name="block")
    return b.build(**solver_options)


def block_probes(scene: Scene) -> list:
    from ..probes import PressureProbe

    # Half a spacing off the face, at the first fluid layer: the dynamic
    # boundary keeps the fluid about 1.3 dx off a wall, so a point on the face reads dry.
    (x0, _), _ = BLOCK
    return [PressureProbe(scene.config, [[x0 - 0.5 * scene.config.spacing, 0.02]], name="block_pressure")]


CASE = Case(
    name="dam-break-obstacle",
    builder=dam_break_obstacle,
    t_end=1.5,
    summary="a 2D water column collapses onto a block on the tank floor (scene builder; examples/dam_break_obstacle.toml)",
    outputs=("block_pressure.csv", "block_pressure.png"),
    probes=block_probes,
    solver_defaults=SOLVER_DEFAULTS,
)
