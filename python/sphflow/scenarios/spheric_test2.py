"""SPHERIC benchmark Test 2 (Issa & Violeau 2006): the MARIN 3D dam break
onto a box (Kleefsman et al. 2005, J. Comput. Phys. 206:363-393), built with
sphflow.SceneBuilder (the same scene as examples/spheric_test2.toml).

A tank 3.22 x 1.0 x 1.0 m; water 1.228 m long and 0.55 m deep against its
far wall (x from 1.992 to 3.22 m); a box 0.161 x 0.403 x 0.161 m on the floor,
its face towards the water at x = 0.8245 m, centred across the tank. The
probes are the experiment's: water levels H1-H4 at x = 0.496, 0.992, 1.488
and 2.638 m (y = 0.5 m), pressures P1 and P3 on the box's front face
(y = 0.4715 m, z = 0.021 and 0.101 m) and P5, P7 on its top (x = 0.8035 and
0.7235 m); the measurements are in /work/shared/refdata
(spheric_test2_*.csv; gauges named by position there).
"""

from __future__ import annotations

from typing import Any, Optional

from ..scenes import Box, SceneBuilder
from .case import Case
from .scene import Scene

TANK = (3.22, 1.0, 1.0)
WATER = ((1.992, 0.0, 0.0), (3.22, 1.0, 0.55))
OBSTACLE = ((0.6635, 0.2985, 0.0), (0.8245, 0.7015, 0.161))
#: Water level gauges: name, x [m] (at y = 0.5 m).
GAUGES = (("H1", 0.496), ("H2", 0.992), ("H3", 1.488), ("H4", 2.638))
#: Pressure sensors on the box: name, position [m].
SENSORS = (("P1", (0.8245, 0.4715, 0.021)), ("P3", (0.8245, 0.4715, 0.101)), ("P5", (0.8035, 0.4715, 0.161)),
           ("P7", (0.7235, 0.4715, 0.161)))


def spheric_test2(*, dx: float = 0.04, h_over_dx: float = 1.5, c0: Optional[float] = None, **solver_options: Any) -> Scene:
    """SPHERIC Test 2: a 3D dam break onto a box (Kleefsman et al. 2005).

    Args:
        dx: particle spacing [m]; 0.04 m (about 40 000 particles) runs a second of flow in minutes.
        h_over_dx: smoothing length over spacing [-].
        c0: speed of sound [m/s]; default 10 sqrt(2 g 0.55 m).
        **solver_options: any other SolverConfig field (artificial viscosity alpha default 0.02, ...).
    """
    solver_options.setdefault("alpha", 0.02)
    b = SceneBuilder(dim=3, dx=dx, h_over_dx=h_over_dx, c0=c0, name="spheric_test2")
    b.tank([0.0, 0.0, 0.0], list(TANK), name="tank")
    b.fluid(Box(*WATER), name="water")
    b.wall(Box(*OBSTACLE), name="box")
    return b.build(**solver_options)


def gauges(scene: Scene) -> list:
    from ..probes import PressureProbe, WaterLevelGauge

    levels = WaterLevelGauge(scene.config, [[x, 0.5] for _, x in GAUGES], bottom=0.0, top=TANK[2], name="levels")
    pressures = PressureProbe(scene.config, [p for _, p in SENSORS], name="pressures")
    return [levels, pressures]


CASE = Case(
    name="spheric-test2",
    builder=spheric_test2,
    t_end=1.5,
    summary="SPHERIC Test 2: a 3D dam break onto a box (Kleefsman et al. 2005), water levels and box pressures",
    outputs=("levels.csv", "levels.png", "pressures.csv", "pressures.png"),
    probes=gauges,
)
