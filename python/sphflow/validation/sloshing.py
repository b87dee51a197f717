"""Moving walls: a 2D tank sloshing on a sine shake table against linear
sloshing theory (sphflow.sloshing).

Water 0.5 m deep in a 1 m tank, the table moving X = A (cos(w t) - 1) with
A = 1 cm at w = 0.7 w1 (off resonance), from rest. The fluid's centre of
mass (relative to the tank) and the water level two spacings off the right
wall are compared with the modal solution over the run: RMS error over the
theory's RMS. mDBC walls (no gap at the walls, so that the tank's length is
the theory's); DBC's gap is shown as an info row at full resolution.
Artificial viscosity alpha = 0.02 (its equivalent nu = alpha h c0 / 8 damps
the first mode by a few percent over the run).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from ..motion import SineTranslation
from ..probes import WaterLevelGauge
from ..scenarios.still_tank import still_tank
from ..sloshing import natural_frequency, shake_table_response
from ..state import FLUID, WALL, ParticleState
from ..studies.calls import Call
from .common import pyplot, stopwatch
from .result import CaseResult
from .tasks import run_tasks

LENGTH, DEPTH, AMPLITUDE, FREQUENCY_RATIO = 1.0, 0.5, 0.01, 0.7
#: Linear theory at A/L = 1% and eta/h ~ 4% leaves nonlinear terms of a few
#: percent; 20 particles deep and a level gauge good to a fraction of dx
#: (~5% of the elevation here) add as much.
TOLERANCE = 0.15


@dataclass
class ShakeTableRun:
    times: np.ndarray
    shift: np.ndarray
    shift_theory: np.ndarray
    level: np.ndarray
    level_theory: np.ndarray
    n_steps: int

    @staticmethod
    def rms_error(measured: np.ndarray, theory: np.ndarray) -> float:
        return float(np.sqrt(np.mean((measured - theory) ** 2)) / np.sqrt(np.mean(theory**2)))


def shake_table_run(dx: float, periods: float, wall_model: str = "mdbc", samples_per_period: int = 40,
                    threads: Optional[int] = None) -> ShakeTableRun:
    """The tank on the shake table at spacing ``dx`` for ``periods`` forcing
    periods, on ``threads`` core threads (default all; the run does not depend on it)."""
    period = 2 * math.pi / (FREQUENCY_RATIO * natural_frequency(1, LENGTH, DEPTH))
    scene = still_tank(dx=dx, length=LENGTH, depth=DEPTH, wall_model=wall_model, alpha=0.02)
    scene.bodies = np.where(scene.kinds == WALL, 0, -1).astype(np.int32)
    table = SineTranslation(axis=0, amplitude=AMPLITUDE, period=period, phase=math.pi / 2)
    scene.motions = [table]
    sim = scene.simulation(threads=threads)
    fluid = scene.kinds == FLUID
    m = scene.masses[fluid]
    x0 = np.sum(m * scene.positions[fluid, 0]) / m.sum()
    gauge_x = LENGTH - 2 * dx
    times = np.linspace(0, periods * period, int(round(periods * samples_per_period)) + 1)[1:]
    shift, level = [], []
    for t in times:
        sim.advance_to(t)
        d = table.positions_at(t, np.zeros((1, 2)))[0, 0]
        shift.append(np.sum(m * sim.positions()[fluid, 0]) / m.sum() - x0 - d)
        gauge = WaterLevelGauge(sim.config, [[gauge_x + d]], bottom=0.5 * DEPTH, top=1.5 * DEPTH)
        level.append(gauge.measure(ParticleState.from_simulation(sim))[0] - DEPTH)
    eta, shift_theory = shake_table_response(times, [gauge_x], length=LENGTH, depth=DEPTH, amplitude=AMPLITUDE, period=period)
    return ShakeTableRun(times, np.array(shift), shift_theory, np.array(level), eta[:, 0], sim.n_steps)


def shake_table_task(*, dx: float, periods: float, wall_model: str, threads: Optional[int] = None,
                     run_dir: Optional[Path] = None) -> dict:
    """:func:`shake_table_run` as one task on the sweep engine (run_dir
    unused): its fields by name, and the run's wall time [s] as wall_s."""
    with stopwatch() as elapsed:
        r = shake_table_run(dx, periods, wall_model=wall_model, threads=threads)
        return {**asdict(r), "wall_s": elapsed()}


def run(out: Path, quick: bool, *, scheduler: Optional[str] = None, threads_per_run: Optional[int] = None) -> list[CaseResult]:
    """The group's rows and sloshing.png: each run (mDBC; DBC too in the full
    report) one task on the sweep engine (``scheduler``, ``threads_per_run``:
    a shared cluster's, sphflow.validation.tasks)."""
    dx, periods = (0.025, 1.0) if quick else (0.0125, 2.0)
    models = ("mdbc",) if quick else ("mdbc", "dbc")
    done = run_tasks("sloshing", out, [Call(shake_table_task, {"dx": dx, "periods": periods, "wall_model": m}, m) for m in models],
                     scheduler=scheduler, threads_per_run=threads_per_run)
    walls = [d.pop("wall_s") for d in done]
    r, wall = ShakeTableRun(**done[0]), walls[0]
    rows = []
    resolution = f"dx = {dx} m, {periods:g} forcing periods, {r.n_steps} steps"
    reference = "linear sloshing theory (Faltinsen & Timokha 2009, Ch. 5)"
    rows.append(CaseResult("shake table: fluid centre of mass", reference, "RMS error / RMS", r.rms_error(r.shift, r.shift_theory),
                           TOLERANCE, resolution, wall, chart="sloshing.png"))
    rows.append(CaseResult("shake table: level at the wall", reference, "RMS error / RMS", r.rms_error(r.level, r.level_theory),
                           TOLERANCE, resolution, wall))
    rows.append(CaseResult("shake table: highest level at the wall", reference, "measured / theory", float(r.level.max() / r.level_theory.max()),
                           None, resolution, wall, kind="info"))
    runs = {"mDBC": r}
    if not quick:
        dbc, wall = ShakeTableRun(**done[1]), walls[1]
        runs["DBC"] = dbc
        rows.append(CaseResult("shake table, DBC walls (their gap shortens the tank)", reference, "level RMS error / RMS",
                               dbc.rms_error(dbc.level, dbc.level_theory), None, resolution, wall, kind="info"))
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(r.times, 1e3 * r.level_theory, "k-", label="linear theory")
    for name, x in runs.items():
        ax.plot(x.times, 1e3 * x.level, "o" if name == "mDBC" else "s", ms=3, label=f"SPH, {name} walls")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("level at the right wall [mm]")
    ax.set_title(f"tank on a shake table, A = {AMPLITUDE * 100:g} cm, w = {FREQUENCY_RATIO} w1, dx = {dx} m")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "sloshing.png", dpi=120)
    plt.close(fig)
    return rows
