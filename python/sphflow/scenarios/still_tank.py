"""Still water in a tank: hydrostatic pressure and no motion, the first test
of a wall model. The builder, its registry entry and its validation rows (the
pressure profile against the weakly compressible exact one, and the kinetic
energy left after settling)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal, Optional

import numpy as np

from ..state import FLUID
from ._builders import GRAVITY, tank_scene
from .case import Case, ValidationGroup
from .scene import Scene

#: The validation's water depth [m].
DEPTH = 0.5


def still_tank(
    *,
    dx: float = 0.02,
    length: float = 1.0,
    depth: float = 0.5,
    dim: Literal[2, 3] = 2,
    breadth: float = 0.5,
    tank_height: Optional[float] = None,
    h_over_dx: float = 1.5,
    c0: Optional[float] = None,
    rho0: float = 1000.0,
    gamma: float = 7.0,
    g: float = GRAVITY,
    **solver_options: Any,
) -> Scene:
    """Water filling a tank, started hydrostatic.

    Args:
        dx: particle spacing [m].
        length: tank length along x [m].
        depth: water depth [m].
        dim: dimension [-]; in 3D the tank spans ``breadth`` along y.
        breadth: extent along y in 3D [m].
        tank_height: wall height [m]; default 1.2 depth.
        h_over_dx: smoothing length over spacing [-].
        c0: speed of sound [m/s]; default 10 sqrt(2 g depth).
        rho0: rest density of the Tait equation of state [kg/m^3].
        gamma: exponent of the Tait equation of state [-].
        g: gravity [m/s^2], along -y (2D) or -z (3D).
        **solver_options: any other SolverConfig field (kernel, alpha, ...).

    Returns a Scene with params depth and length (as built on the lattice).
    """
    if dim not in (2, 3):
        raise ValueError(f"dim: must be 2 or 3, got {dim}")
    if tank_height is None:
        tank_height = 1.2 * depth
    column = [length, depth] if dim == 2 else [length, breadth, depth]
    tank = [length, tank_height] if dim == 2 else [length, breadth, tank_height]
    scene = tank_scene("still_tank", dx=dx, column=column, tank=tank, h_over_dx=h_over_dx, c0=c0, rho0=rho0, gamma=gamma, g=g,
                       solver_options=solver_options)
    scene.params.update(depth=scene.params["column"][-1], length=scene.params["column"][0])
    return scene


def exact_pressure(depth, rho0: float, c0: float, gamma: float, g: float):
    """Hydrostatic pressure under the Tait equation at depth d:
    p = B[(1 + (gamma - 1) rho0 g d / (gamma B))^(gamma/(gamma-1)) - 1], B = rho0 c0^2 / gamma."""
    b = rho0 * c0**2 / gamma
    return b * ((1 + (gamma - 1) * rho0 * g * np.asarray(depth) / (gamma * b)) ** (gamma / (gamma - 1)) - 1)


def pressure_profile_error(scene: Scene, x: np.ndarray, pressures: np.ndarray):
    """(max |p - p_exact| / p_exact over the fluid's layers below the top 3,
    (layer heights, layer mean pressures, exact pressures, surface height)),
    from the fluid's positions ``x`` (N, D) and pressures [Pa]; the vertical is the last axis."""
    from ..validation.common import layer_means

    dx, p = scene.config.spacing, scene.params
    z = x[:, -1]
    surface = z.max() + dx / 2
    y, pressure, _ = layer_means(z, pressures, dx)
    exact = exact_pressure(surface - y, p["rho0"], p["c0"], scene.config.gamma, p["g"])
    below = y < surface - 3 * dx
    if not np.any(below):
        return float("nan"), (y, pressure, exact, surface)
    return float(np.max(np.abs(pressure[below] - exact[below]) / exact[below])), (y, pressure, exact, surface)


class RestProbe:
    """The tank's hydrostatic pressure profile error and its kinetic energy
    KE / (M g H / 2) at the last sample (the summary's "rest")."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.fluid = scene.kinds == FLUID
        self.last: dict[str, Any] = {}

    def sample(self, t: float, sim) -> None:
        x, v = sim.positions()[self.fluid], sim.velocities()[self.fluid]
        mass = sim.masses()[self.fluid]
        p = self.scene.params
        ke = 0.5 * float(np.sum(mass * np.einsum("ij,ij->i", v, v))) / (mass.sum() * p["g"] * p["depth"] / 2)
        error, _ = pressure_profile_error(self.scene, x, sim.pressures()[self.fluid])
        self.last = {"t": t, "pressure_profile_error": error, "kinetic_energy": ke}

    def finish(self, out_dir: Path, charts: bool = True) -> dict[str, Any]:
        return {"rest": self.last}


def _errors(summary: dict[str, Any]) -> dict[str, float]:
    # At the end of the run: the pressure profile's deviation from the exact
    # hydrostatic one, and the kinetic energy over M g H / 2 (0 at rest).
    rest = summary.get("rest", {})
    return {name: float(rest[key]) for name, key in (("pressure_profile", "pressure_profile_error"), ("kinetic_energy", "kinetic_energy"))
            if rest.get(key) is not None and np.isfinite(rest[key])}


def rest_run(*, dx: float, settle: float, measure_steps: int, threads: Optional[int] = None, run_dir: Optional[Path] = None) -> dict[str, Any]:
    """The validation's run (one task on the sweep engine: run_dir unused):
    the tank at ``dx`` [m] settled for ``settle`` [s], then the kinetic
    energy KE / (M g H / 2) every 0.02 s over ``measure_steps`` more steps,
    and the pressure profile at the end (:func:`pressure_profile_error`):
    t, ke, profile_error, y, pressure, exact, surface, wall_s."""
    from ..validation.common import stopwatch

    with stopwatch() as elapsed:
        scene = still_tank(dx=dx, length=1.0, depth=DEPTH)
        sim = scene.simulation(threads=threads)
        fluid = scene.kinds == FLUID
        p = scene.params
        mass = sim.masses()[fluid]
        pe_scale = mass.sum() * p["g"] * DEPTH / 2
        sim.advance_to(settle)
        start_steps = sim.n_steps
        t, ke = [], []
        while sim.n_steps < start_steps + measure_steps:
            sim.advance_to(sim.time + 0.02)
            v = sim.velocities()[fluid]
            t.append(sim.time)
            ke.append(0.5 * np.sum(mass * np.einsum("ij,ij->i", v, v)) / pe_scale)
        profile_error, (y, pressure, exact, surface) = pressure_profile_error(scene, sim.positions()[fluid], sim.pressures()[fluid])
        return {"t": t, "ke": ke, "profile_error": profile_error, "y": y, "pressure": pressure, "exact": exact, "surface": surface,
                "wall_s": elapsed()}


def validate(out: Path, quick: bool, *, scheduler: Optional[str] = None, threads_per_run: Optional[int] = None) -> list:
    """The still tank's rows of the validation report and still_tank.png:
    its run one task on the sweep engine (``scheduler``, ``threads_per_run``:
    a shared cluster's, sphflow.validation.tasks)."""
    # Imported when run: sphflow.validation imports the registry.
    from ..studies.calls import Call
    from ..validation.common import pyplot
    from ..validation.result import CaseResult
    from ..validation.tasks import run_tasks

    dx, settle, measure_steps = (0.025, 5.0, 8000) if quick else (0.02, 6.0, 20000)
    r, = run_tasks("still_tank", out, [Call(rest_run, {"dx": dx, "settle": settle, "measure_steps": measure_steps})],
                   scheduler=scheduler, threads_per_run=threads_per_run)
    t, ke, profile_error, wall = r["t"], r["ke"], r["profile_error"], r["wall_s"]
    y, pressure, exact, surface = r["y"], r["pressure"], r["exact"], r["surface"]

    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    a1.plot(exact / 1e3, surface - y, "k-", label="exact (Tait, weakly compressible)")
    a1.plot(pressure / 1e3, surface - y, "o", ms=4, mfc="none", label="sphflow, layer means")
    a1.invert_yaxis()
    a1.set_xlabel("pressure [kPa]")
    a1.set_ylabel("depth [m]")
    a1.set_title(f"Hydrostatic profile (max error {profile_error:.2%} below the top 3 layers)")
    a1.legend(fontsize=8)
    a2.semilogy(t, ke, "-")
    a2.axhline(1e-6, color="r", ls="--", label="tolerance 1e-6")
    a2.set_xlabel("t [s]")
    a2.set_ylabel("KE / (M g H / 2)")
    a2.set_title(f"Kinetic energy after settling ({measure_steps} steps)")
    a2.legend(fontsize=8)
    fig.tight_layout()
    chart = "still_tank.png"
    fig.savefig(out / chart)
    plt.close(fig)

    resolution = f"dx = {dx} m ({round(DEPTH / dx)} layers), settle {settle} s"
    return [
        CaseResult("still tank: pressure profile", "hydrostatic, Tait exact", "max |p - p_exact| / p_exact below the top 3 layers",
                   profile_error, 0.01, resolution, wall, chart=chart),
        CaseResult("still tank: rest", "fluid at rest", f"max KE / (M g H/2) over {measure_steps} steps after settling",
                   float(np.max(ke)), 1e-6, resolution, wall, chart=chart,
                   details={"note": "the lattice relaxes from square towards a denser packing in the first seconds, from the floor "
                                    "up; the settling time covers it"}),
    ]


CASE = Case(
    name="still-tank",
    builder=still_tank,
    t_end=2.0,
    summary="water at rest in a tank: the hydrostatic pressure profile, and no spurious motion",
    probes=lambda scene: [RestProbe(scene)],
    validation=ValidationGroup("still_tank", validate),
    errors=_errors,
)
