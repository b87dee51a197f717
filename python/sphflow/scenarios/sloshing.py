"""A 2D tank on a shake table: water 0.3 m deep in a tank 1.0 m long that
moves as x(t) = A sin(2 pi t / T), near the first sloshing mode's period
(linear theory: omega^2 = g k tanh(k H), k = pi / L; 1.32 s here), built
with sphflow.SceneBuilder and sphflow.motion.SineTranslation (the same scene
as examples/sloshing.toml). Level gauges 5 cm inside each end wall."""

from __future__ import annotations

import math
from typing import Any, Optional

from ..scenes import Box, SceneBuilder
from ._builders import GRAVITY
from .case import Case
from .scene import Scene

#: The tank [m]: length, height; the water depth [m].
TANK = (1.0, 0.6)
DEPTH = 0.3


def first_mode_period(length: float, depth: float, g: float = GRAVITY) -> float:
    """The first sloshing mode's period [s] in linear theory (sphflow.sloshing)."""
    from ..sloshing import natural_frequency

    return 2.0 * math.pi / natural_frequency(1, length, depth, g)


#: The solver settings the case chooses over the core's defaults (``sphflow run``'s
#: help shows them).
SOLVER_DEFAULTS: dict[str, Any] = {"alpha": 0.02}


def sloshing(*, dx: float = 0.01, amplitude: float = 0.01, period: float = 1.3, h_over_dx: float = 1.5, c0: Optional[float] = None,
             **solver_options: Any) -> Scene:
    """Water sloshing in a tank on a sine shake table.

    Args:
        dx: particle spacing [m]; the tank and the depth are multiples of 0.01 m.
        amplitude: the table's amplitude A [m].
        period: the table's period T [s] (the first mode's is 1.32 s).
        h_over_dx: smoothing length over spacing [-].
        c0: speed of sound [m/s]; default 10 sqrt(2 g 0.3 m).
        **solver_options: any other SolverConfig field (artificial viscosity alpha default 0.02, ...).
    """
    from ..motion import SineTranslation

    solver_options = {**SOLVER_DEFAULTS, **solver_options}
    b = SceneBuilder(dim=2, dx=dx, h_over_dx=h_over_dx, c0=c0, name="sloshing")
    b.tank([0.0, 0.0], list(TANK), motion=SineTranslation(axis=0, amplitude=amplitude, period=period), name="tank")
    b.fluid(Box([0.0, 0.0], [TANK[0], DEPTH]), name="water")
    scene = b.build(**solver_options)
    scene.params.update(amplitude=amplitude, period=period, first_mode_period=first_mode_period(TANK[0], DEPTH))
    return scene


def gauges(scene: Scene) -> list:
    from ..probes import WaterLevelGauge

    # Fixed in the laboratory, 5 cm inside each end wall's mean position.
    return [WaterLevelGauge(scene.config, [[0.05], [TANK[0] - 0.05]], bottom=0.0, top=TANK[1], name="levels")]


CASE = Case(
    name="sloshing",
    builder=sloshing,
    t_end=5.0,
    summary="a 2D tank on a sine shake table near its first sloshing mode (scene builder, sphflow.motion; examples/sloshing.toml)",
    outputs=("levels.csv", "levels.png"),
    probes=gauges,
    solver_defaults=SOLVER_DEFAULTS,
)
