"""SPHERIC benchmark Test 2 (Issa & Violeau 2006): the MARIN 3D dam break
onto a box (Kleefsman et al. 2005, J. Comput. Phys. 206:363-393), built with
sphflow.SceneBuilder (the same scene as examples/spheric_test2.toml).

A tank 3.22 x 1.0 x 1.0 m; water 1.228 m long and 0.55 m deep against its
far wall (x from 1.992 to 3.22 m); a box 0.161 x 0.403 x 0.161 m on the floor,
its face towards the water at x = 0.8245 m, centred across the tank. The
probes are the experiment's: water levels H1-H4 at x = 0.496, 0.992, 1.488
and 2.638 m (y = 0.5 m), pressures P1-P4 on the box's front face
(y = 0.4715 m, z = 0.021, 0.061, 0.101 and 0.141 m) and P5-P8 on its top
(0.021, 0.061, 0.101 and 0.141 m behind the front face), on the faces; the
measurements are in /work/shared/refdata (spheric_test2_*.csv; gauges named
by position there). The validation rows are in :mod:`.spheric_test2_validation`.
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

from ..scenes import Box, SceneBuilder
from .case import Case, ValidationGroup
from .scene import Scene

TANK = (3.22, 1.0, 1.0)
WATER = ((1.992, 0.0, 0.0), (3.22, 1.0, 0.55))
OBSTACLE = ((0.6635, 0.2985, 0.0), (0.8245, 0.7015, 0.161))
#: Water level gauges: name, x [m] (at y = 0.5 m).
GAUGES = (("H1", 0.496), ("H2", 0.992), ("H3", 1.488), ("H4", 2.638))
_FRONT, _TOP = OBSTACLE[1][0], OBSTACLE[1][2]
#: Pressure sensors on the box: name, position on the face [m], the face's
#: outward unit normal. P1-P4 on the front face, P5-P8 on the top, 0.04 m
#: apart (refdata's header gives P1-P5 and P7; P6 and P8 follow the same
#: pitch, as AQUAgpusph's SPHERIC Test 2 case places them).
SENSORS = tuple((f"P{k + 1}", (_FRONT, 0.4715, 0.021 + 0.04 * k), (1, 0, 0)) for k in range(4)) + tuple(
    (f"P{k + 5}", (round(_FRONT - 0.021 - 0.04 * k, 4), 0.4715, _TOP), (0, 0, 1)) for k in range(4))


#: The solver settings the case chooses over the core's defaults (``sphflow run``'s
#: help shows them).
SOLVER_DEFAULTS: dict[str, Any] = {"alpha": 0.02}


def spheric_test2(*, dx: float = 0.04, h_over_dx: float = 1.5, c0: Optional[float] = None, **solver_options: Any) -> Scene:
    """SPHERIC Test 2: a 3D dam break onto a box (Kleefsman et al. 2005).

    Args:
        dx: particle spacing [m]; 0.04 m (about 40 000 particles) runs a second of flow in minutes.
        h_over_dx: smoothing length over spacing [-].
        c0: speed of sound [m/s]; default 10 sqrt(2 g 0.55 m).
        **solver_options: any other SolverConfig field (artificial viscosity alpha default 0.02; wall_model
            default dbc, which runs the whole record; "mdbc" wets the box's sensors but diverges in the
            first impact at dx = 0.04 m, docs/validation/spheric_test2.md).
    """
    solver_options = {**SOLVER_DEFAULTS, **solver_options}
    # The lattice puts a cell face on the box's front face (x = 0.8245 m), where the pressures are measured.
    b = SceneBuilder(dim=3, dx=dx, h_over_dx=h_over_dx, c0=c0, origin=[round(_FRONT % dx, 12), 0.0, 0.0], name="spheric_test2")
    b.tank([0.0, 0.0, 0.0], list(TANK), name="tank")
    b.fluid(Box(*WATER), name="water")
    # The box stands on the floor: its bottom face is no wall surface. Let it
    # reach down through the floor's layers (whose sites the tank keeps, as
    # it comes first), so that each of the box's particles takes its normal
    # (the mDBC ghost node's direction) from the nearest face the water can
    # touch, not from its bottom, which would mirror the ghost nodes of the
    # front face's lowest row, next to P1, into the dry floor.
    lo, hi = OBSTACLE
    b.wall(Box([lo[0], lo[1], -b.default_layers * b.dx], hi), name="box")
    scene = b.build(**solver_options)
    assert scene.wall_normals is not None and scene.bodies is not None  # the builder always sets both
    box = scene.bodies == 1
    scene.wall_normals[box] = box_normals(scene.positions[box], np.array(lo), np.array(hi), dx)
    return scene


def box_normals(x: np.ndarray, lo: np.ndarray, hi: np.ndarray, dx: float) -> np.ndarray:
    """Wall normals [m] (N, 3) of particles at ``x`` inside the box [lo, hi]
    standing on the floor: the vector to the nearest face the water touches
    (every face but the bottom), and at the box's convex edges and corners,
    where two or three faces are nearest to within half a spacing (the
    particle is the corner of its layers), the sum of the vectors to each,
    which points at the edge or corner. mDBC (English et al. 2022, Comp.
    Part. Mech. 9:1) takes a wall particle's density from its ghost node
    x + 2 n: through the edge, the ghost node lies in the water beyond the
    edge (as a tank's particles beyond its corners point at the corner),
    where a normal to one face would put it beside the other face."""
    below, above = x - lo, hi - x
    below[:, 2] = np.inf  # the bottom stands on the floor
    # Per axis the nearer of its two faces, signed outwards; then the axes whose face is nearest.
    gap = np.minimum(below, above)
    step = np.where(above <= below, above, -below)
    nearest = gap <= gap.min(axis=1, keepdims=True) + 0.5 * dx
    return np.where(nearest, step, 0.0)


def pressure_probe(scene: Scene, name: str = "pressures", rate: Optional[float] = None) -> Any:
    """P1-P8 at the points on the box's faces (the probe reads the fluid at a
    wetted wall face, docs/probes.md)."""
    from ..probes import PressureProbe

    return PressureProbe(scene.config, [p for _, p, _ in SENSORS], name=name, rate=rate)


def level_probe(scene: Scene, name: str = "levels", rate: Optional[float] = None) -> Any:
    """H1-H4: kernel-sum level gauges along vertical lines at the gauges' (x, y = 0.5 m)."""
    from ..probes import WaterLevelGauge

    return WaterLevelGauge(scene.config, [[x, 0.5] for _, x in GAUGES], bottom=0.0, top=TANK[2], name=name, rate=rate)


def gauges(scene: Scene) -> list:
    return [level_probe(scene), pressure_probe(scene)]


def _validate(out, quick, **engine):
    from .spheric_test2_validation import run

    return run(out, quick, **engine)


CASE = Case(
    name="spheric-test2",
    builder=spheric_test2,
    t_end=1.5,
    summary="SPHERIC Test 2: a 3D dam break onto a box (Kleefsman et al. 2005), water levels and box pressures",
    outputs=("levels.csv", "levels.png", "pressures.csv", "pressures.png"),
    probes=gauges,
    validation=ValidationGroup("spheric_test2", _validate),
    solver_defaults=SOLVER_DEFAULTS,
)


def _read_csv(path) -> dict:
    """Columns of a CSV with # comment lines, by name."""
    with open(path, encoding="utf-8") as f:
        lines = [line for line in f if line.strip() and not line.startswith("#")]
    names = lines[0].strip().split(",")
    data = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    return {name: data[:, k] for k, name in enumerate(names)}


def compare_chart(run_dir, reference_csv, png) -> None:
    """Chart a run's levels H2-H4 and pressures P1, P3 against the experiment
    (``reference_csv``: refdata's spheric_test2_heights_pressures_10ms.csv)."""
    import json
    from pathlib import Path

    from ..validation.common import pyplot

    run_dir = Path(run_dir)
    levels, pressures, ref = _read_csv(run_dir / "levels.csv"), _read_csv(run_dir / "pressures.csv"), _read_csv(reference_csv)
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    for k, (name, x) in enumerate(GAUGES[1:], start=2):
        column = f"h_x{round(x * 1000):04d}"
        line, = axes[0].plot(levels["t"], levels[f"level{k}"], "-", label=f"{name} (x = {x} m), sphflow")
        axes[0].plot(ref["t"], ref[column], ":", color=line.get_color(), label=f"{name}, experiment")
    axes[0].set_xlabel("t [s]")
    axes[0].set_ylabel("water level [m]")
    axes[0].legend(fontsize=7)
    for k, (name, _, _) in enumerate(SENSORS):
        if name not in ("P1", "P3"):
            continue
        line, = axes[1].plot(pressures["t"], pressures[f"p{k + 1}"] / 1e3, "-", label=f"{name}, sphflow")
        axes[1].plot(ref["t"], ref[name] / 1e3, ":", color=line.get_color(), label=f"{name}, experiment (10 ms means)")
    axes[1].set_xlabel("t [s]")
    axes[1].set_ylabel("pressure [kPa]")
    for ax in axes:
        ax.set_xlim(0.0, float(levels["t"][-1]))
    axes[1].legend(fontsize=7)
    spacing = json.loads((run_dir / "summary.json").read_text())["config"]["spacing"]
    fig.suptitle(f"SPHERIC Test 2 at dx = {spacing:g} m against Kleefsman et al. (2005)")
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)

