"""Dam break: a fluid column released against the left wall of a tank.

Martin & Moyce (1952) collapsed columns of width a and height n^2 a; the
default shape is their n^2 = 2 (height = 2 width) in PySPH's 4 m tank. This
folder holds the whole case: the builder and its registry entry (here), the
surge-front probe and its observables (``front``), Martin & Moyce's data
(``reference``) and the validation rows (``validation``).
"""

from __future__ import annotations

from typing import Any, Literal, Optional

from .._builders import GRAVITY, tank_scene
from ..case import Case, ValidationGroup
from ..scene import Scene
from .front import SurgeFrontProbe


def dam_break(
    *,
    dx: float = 0.02,
    width: float = 1.0,
    height: Optional[float] = None,
    tank_length: float = 4.0,
    tank_height: Optional[float] = None,
    dim: Literal[2, 3] = 2,
    breadth: float = 0.5,
    h_over_dx: float = 1.5,
    c0: Optional[float] = None,
    rho0: float = 1000.0,
    gamma: float = 7.0,
    g: float = GRAVITY,
    **solver_options: Any,
) -> Scene:
    """A dam break scene.

    Args:
        dx: particle spacing [m].
        width: column width a along x [m], against the left wall (x = 0).
        height: column height [m]; default 2 width (Martin & Moyce n^2 = 2).
        tank_length: tank length along x [m].
        tank_height: tank wall height [m]; default twice the column height.
        dim: dimension [-]; in 3D the tank and the column span ``breadth`` along y.
        breadth: extent along y in 3D [m].
        h_over_dx: smoothing length over spacing [-]; 1.5 keeps the Wendland
            C2 gradient on a lattice close to exact.
        c0: speed of sound [m/s]; default 10 sqrt(2 g height).
        rho0: rest density of the Tait equation of state [kg/m^3].
        gamma: exponent of the Tait equation of state [-].
        g: gravity [m/s^2], along -y (2D) or -z (3D).
        **solver_options: any other SolverConfig field (kernel, alpha, ...).

    Returns a Scene with params width, height, n2 = height/width (as built on
    the lattice), and the tank, spacing and derived settings.
    """
    if dim not in (2, 3):
        raise ValueError(f"dim: must be 2 or 3, got {dim}")
    if height is None:
        height = 2.0 * width
    if tank_height is None:
        tank_height = 2.0 * height
    column = [width, height] if dim == 2 else [width, breadth, height]
    tank = [tank_length, tank_height] if dim == 2 else [tank_length, breadth, tank_height]
    scene = tank_scene("dam_break", dx=dx, column=column, tank=tank, h_over_dx=h_over_dx, c0=c0, rho0=rho0, gamma=gamma, g=g,
                       solver_options=solver_options)
    built = scene.params["column"]
    scene.params.update(width=built[0], height=built[-1], n2=built[-1] / built[0], tank_length=scene.params["tank"][0])
    return scene


def _validate(out, quick, **engine):
    # Imported when run: sphflow.validation imports the registry.
    from .validation import run

    return run(out, quick, **engine)


def _errors(summary: dict[str, Any]) -> dict[str, float]:
    # The front's largest relative deviation from Martin & Moyce with the gate
    # shift (the comparison `sphflow run` reports first); absent where the
    # column's shape has no data or the run ended before the first datum.
    shifted = summary.get("front", {}).get("shifted")
    if shifted is None or shifted.get("max_abs") is None or shifted["max_abs"] != shifted["max_abs"]:
        return {}
    return {"front_deviation": float(shifted["max_abs"])}


CASE = Case(
    name="dam-break",
    builder=dam_break,
    t_end=1.5,
    summary="a water column collapses along a tank floor; the surge front against Martin & Moyce (1952)",
    outputs=("front.csv", "front.png"),
    probes=lambda scene: [SurgeFrontProbe(scene)],
    validation=ValidationGroup("dam_break", _validate),
    errors=_errors,
)

__all__ = ["CASE", "SurgeFrontProbe", "dam_break"]
