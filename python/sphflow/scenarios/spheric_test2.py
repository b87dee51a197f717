"""SPHERIC benchmark Test 2 (Issa & Violeau 2006): the MARIN 3D dam break
onto a box (Kleefsman et al. 2005, J. Comput. Phys. 206:363-393), built with
sphflow.SceneBuilder (the same scene as examples/spheric_test2.toml).

A tank 3.22 x 1.0 x 1.0 m; water 1.228 m long and 0.55 m deep against its
far wall (x from 1.992 to 3.22 m); a box 0.161 x 0.403 x 0.161 m on the floor,
its face towards the water at x = 0.8245 m, centred across the tank. The
probes are the experiment's: water levels H1-H4 at x = 0.496, 0.992, 1.488
and 2.638 m (y = 0.5 m), pressures P1 and P3 on the box's front face
(y = 0.4715 m, z = 0.021 and 0.101 m) and P5, P7 on its top (x = 0.8035 and
0.7235 m), each half a spacing off the face into the water; the measurements are in /work/shared/refdata
(spheric_test2_*.csv; gauges named by position there).
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

from ..scenes import Box, SceneBuilder
from .case import Case
from .scene import Scene

TANK = (3.22, 1.0, 1.0)
WATER = ((1.992, 0.0, 0.0), (3.22, 1.0, 0.55))
OBSTACLE = ((0.6635, 0.2985, 0.0), (0.8245, 0.7015, 0.161))
#: Water level gauges: name, x [m] (at y = 0.5 m).
GAUGES = (("H1", 0.496), ("H2", 0.992), ("H3", 1.488), ("H4", 2.638))
#: Pressure sensors on the box: name, position on the face [m], the face's outward normal.
SENSORS = (("P1", (0.8245, 0.4715, 0.021), (1, 0, 0)), ("P3", (0.8245, 0.4715, 0.101), (1, 0, 0)),
           ("P5", (0.8035, 0.4715, 0.161), (0, 0, 1)), ("P7", (0.7235, 0.4715, 0.161), (0, 0, 1)))


def spheric_test2(*, dx: float = 0.04, h_over_dx: float = 1.5, c0: Optional[float] = None, **solver_options: Any) -> Scene:
    """SPHERIC Test 2: a 3D dam break onto a box (Kleefsman et al. 2005).

    Args:
        dx: particle spacing [m]; 0.04 m (about 40 000 particles) runs a second of flow in minutes.
        h_over_dx: smoothing length over spacing [-].
        c0: speed of sound [m/s]; default 10 sqrt(2 g 0.55 m).
        **solver_options: any other SolverConfig field (artificial viscosity alpha default 0.02, ...).
    """
    solver_options.setdefault("alpha", 0.02)
    # The lattice puts a cell face on the box's front face (x = 0.8245 m), where the pressures are measured.
    front = OBSTACLE[1][0]
    b = SceneBuilder(dim=3, dx=dx, h_over_dx=h_over_dx, c0=c0, origin=[round(front % dx, 12), 0.0, 0.0], name="spheric_test2")
    b.tank([0.0, 0.0, 0.0], list(TANK), name="tank")
    b.fluid(Box(*WATER), name="water")
    b.wall(Box(*OBSTACLE), name="box")
    return b.build(**solver_options)


def gauges(scene: Scene) -> list:
    from ..probes import PressureProbe, WaterLevelGauge

    levels = WaterLevelGauge(scene.config, [[x, 0.5] for _, x in GAUGES], bottom=0.0, top=TANK[2], name="levels")
    # Half a spacing off the face, at the first fluid layer: the dynamic
    # boundary keeps the fluid about 1.3 dx off a wall, so a point on the face reads dry.
    offset = 0.5 * scene.config.spacing
    points = [np.add(p, offset * np.asarray(n)) for _, p, n in SENSORS]
    pressures = PressureProbe(scene.config, points, name="pressures")
    return [levels, pressures]


CASE = Case(
    name="spheric-test2",
    builder=spheric_test2,
    t_end=1.5,
    summary="SPHERIC Test 2: a 3D dam break onto a box (Kleefsman et al. 2005), water levels and box pressures",
    outputs=("levels.csv", "levels.png", "pressures.csv", "pressures.png"),
    probes=gauges,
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
    for k, (name, _, _) in enumerate(SENSORS[:2], start=1):
        line, = axes[1].plot(pressures["t"], pressures[f"p{k}"] / 1e3, "-", label=f"{name}, sphflow")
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

