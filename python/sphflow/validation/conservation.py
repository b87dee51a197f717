"""Conservation: total mass exactly; linear momentum of a periodic, force-free
system to round-off. Each check is one run, one task on the sweep engine
(sphflow.validation.tasks)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..scenarios import dam_break
from ..scenarios.taylor_green import taylor_green
from ..studies.calls import Call
from .common import stopwatch
from .result import CaseResult
from .tasks import run_tasks

STEPS = 1000


def mass_run(*, dx: float, t_end: float, threads: Optional[int], run_dir: Path) -> dict[str, Any]:
    """The dam break at ``dx`` [m] to ``t_end`` [s]: |M(t) - M(0)| / M(0) and the run's wall time [s]."""
    with stopwatch() as elapsed:
        scene = dam_break(dx=dx)
        sim = scene.simulation(threads=threads)
        m0 = sim.masses().sum()
        sim.advance_to(t_end)
        mass_change = abs(sim.masses().sum() - m0) / m0
        return {"mass_change": float(mass_change), "wall_s": elapsed()}


def momentum_run(*, n: int, steps: int, threads: Optional[int], run_dir: Path) -> dict[str, Any]:
    """A periodic n x n box over ``steps`` steps: |P(t) - P(0)| / sum m|v| and the run's wall time [s]."""
    with stopwatch() as elapsed:
        # A periodic box with every momentum-exchanging term on: pressure,
        # artificial and laminar viscosity, density diffusion, no body force.
        box = taylor_green(n=n, alpha=0.1, shifting=0.0)
        sim = box.simulation(threads=threads)
        mass = sim.masses()[:, None]
        p0 = (mass * sim.velocities()).sum(axis=0)
        scale = float(np.sum(mass[:, 0] * np.linalg.norm(sim.velocities(), axis=1)))
        sim.step(steps)
        drift = float(np.abs((mass * sim.velocities()).sum(axis=0) - p0).max()) / scale
        return {"drift": drift, "wall_s": elapsed()}


def run(out: Path, quick: bool, *, scheduler: Optional[str] = None, threads_per_run: Optional[int] = None) -> list[CaseResult]:
    mass, momentum = run_tasks("conservation", out, [Call(mass_run, {"dx": 0.05, "t_end": 0.5}, "mass"),
                                                     Call(momentum_run, {"n": 30, "steps": STEPS}, "momentum")],
                               scheduler=scheduler, threads_per_run=threads_per_run)
    return [
        CaseResult("conservation: mass", "exact", "|M(t) - M(0)| / M(0), dam break to 0.5 s", mass["mass_change"], 0.0, "dx = 0.05 m",
                   mass["wall_s"]),
        CaseResult("conservation: momentum", "exact (symmetric pair forces)",
                   f"|P(t) - P(0)| / sum m|v| over {STEPS} steps, periodic box", momentum["drift"], 1e-12, "30 x 30, periodic",
                   momentum["wall_s"]),
    ]
