"""The 2D Taylor-Green vortex in a periodic box: an exact decaying solution of
the Navier-Stokes equations, the standard test of viscous decay and of
particle disorder.

u = -U e^{bt} cos(kx) sin(ky), v = U e^{bt} sin(kx) cos(ky),
p = -rho0 U^2 e^{2bt} (cos 2kx + cos 2ky) / 4, k = 2 pi / L, b = -2 nu k^2,
so the kinetic energy decays as exp(-16 pi^2 t / Re) with Re = U L / nu.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..config import SolverConfig
from ..eos import tait_density
from ..state import FLUID
from ._builders import cells, check_positive, lattice
from .case import Case, ValidationGroup
from .scene import Scene


#: The solver settings the case chooses over the core's defaults (``sphflow run``'s
#: help shows them). Plain WCSPH fails on this flow: the stretching at the four
#: hyperbolic points lines particles up and the kinetic energy collapses (the
#: validation report shows it). Particle shifting keeps the distribution regular.
SOLVER_DEFAULTS: dict[str, Any] = {"alpha": 0.0, "diffusion": "molteni", "shifting": 6.0}


def taylor_green(
    *,
    n: int = 50,
    side: float = 1.0,
    speed: float = 1.0,
    reynolds: float = 100.0,
    h_over_dx: float = 1.5,
    c0: Optional[float] = None,
    rho0: float = 1.0,
    gamma: float = 1.0,
    **solver_options: Any,
) -> Scene:
    """The vortex on an n x n lattice in the periodic square [0, side)^2.

    Artificial viscosity is off, laminar viscosity on (nu = U L / Re),
    particle shifting on (A = 6). The initial density follows the exact
    initial pressure.

    Args:
        n: particles along each side [-] (the spacing is side / n).
        side: side L of the periodic square [m].
        speed: peak speed U of the vortex [m/s].
        reynolds: Reynolds number U L / nu [-].
        h_over_dx: smoothing length over spacing [-].
        c0: speed of sound [m/s]; default 10 speed.
        rho0: rest density [kg/m^3].
        gamma: exponent of the Tait equation of state [-]; 1 is the linear p = c0^2 (rho - rho0), usual for this case.
        **solver_options: any other SolverConfig field (kernel, alpha, ...).

    Params: nu, decay_rate = -16 pi^2 / Re (of the kinetic energy) [1/s].
    """
    if int(n) != n or n < 8:
        raise ValueError(f"n: need an integer of at least 8 particles per side, got {n}")
    side = check_positive("side", side)
    speed = check_positive("speed", speed)
    reynolds = check_positive("reynolds", reynolds)
    dx = side / n
    cells("side", side, dx)
    positions = lattice([int(n), int(n)], dx)
    k = 2 * math.pi / side
    x, y = positions[:, 0], positions[:, 1]
    velocities = np.stack([-speed * np.cos(k * x) * np.sin(k * y), speed * np.sin(k * x) * np.cos(k * y)], axis=1)
    pressure = -rho0 * speed**2 * (np.cos(2 * k * x) + np.cos(2 * k * y)) / 4
    if c0 is None:
        c0 = 10.0 * speed
    c0 = check_positive("c0", c0)
    # The background pressure (if any) is added by the equation of state on top.
    densities = tait_density(pressure, rho0, c0, gamma)
    nu = speed * side / reynolds
    solver_options = {**SOLVER_DEFAULTS, **solver_options}
    config = SolverConfig(h=h_over_dx * dx, spacing=dx, c0=c0, domain_lo=(0.0, 0.0), domain_hi=(side, side), periodic=(True, True),
                          rho0=rho0, gamma=gamma, gravity=(0.0, 0.0), viscosity=nu, **solver_options)
    params = dict(n=int(n), dx=dx, h_over_dx=h_over_dx, side=side, speed=speed, reynolds=reynolds, nu=nu, c0=c0, rho0=rho0,
                  decay_rate=-16 * math.pi**2 / reynolds * (speed / side))
    count = len(positions)
    return Scene("taylor_green", positions, velocities, np.full(count, rho0 * dx * dx), densities,
                 np.full(count, FLUID, np.uint8), config, params)


def kinetic_energy(masses: np.ndarray, velocities: np.ndarray) -> float:
    """Total kinetic energy 1/2 sum m |v|^2 [J, or J/m in 2D]."""
    return 0.5 * float(np.sum(masses * np.einsum("ij,ij->i", velocities, velocities)))


#: End of the validation's kinetic-energy fit [s].
T_END = 2.0


#: Samples of the kinetic energy over 0 <= t <= T_END (the first at t = 0).
DECAY_SAMPLES = 41


def fitted_rate(t: np.ndarray, ke: np.ndarray) -> tuple[np.ndarray, float]:
    """(KE/KE0, the least-squares slope of log(KE/KE0) against t [1/s])."""
    ke = np.asarray(ke) / ke[0]
    return ke, float(np.polyfit(np.asarray(t), np.log(ke), 1)[0])


def decay(n: int, **options):
    """(t, KE/KE0, fitted decay rate, exact rate) on an n x n lattice."""
    scene = taylor_green(n=n, **options)
    sim = scene.simulation()
    mass = sim.masses()
    t = np.linspace(0.0, T_END, DECAY_SAMPLES)
    ke = []
    for ti in t:
        sim.advance_to(float(ti))
        ke.append(kinetic_energy(mass, sim.velocities()))
    ke, rate = fitted_rate(t, np.array(ke))
    return t, ke, rate, scene.params["decay_rate"]


class DecayProbe:
    """The kinetic energy at every sample of a run and its fitted decay rate
    against the exact one (the summary's "decay"). A run to T_END with 10
    frames samples it where :func:`decay` does (4 samples a frame)."""

    def __init__(self, scene: Scene) -> None:
        self.exact = float(scene.params["decay_rate"])
        self.t: list[float] = []
        self.ke: list[float] = []

    def sample(self, t: float, sim) -> None:
        self.t.append(t)
        self.ke.append(kinetic_energy(sim.masses(), sim.velocities()))

    def finish(self, out_dir: Path, charts: bool = True) -> dict[str, Any]:
        if len(self.t) < 2 or self.ke[0] <= 0:
            return {"decay": {"no_comparison": "fewer than two samples of the kinetic energy"}}
        ke, rate = fitted_rate(np.array(self.t), np.array(self.ke))
        return {"decay": {"t": self.t, "ke": ke.tolist(), "rate": rate, "exact": self.exact,
                          "error": abs(rate - self.exact) / abs(self.exact)}}


def _errors(summary: dict[str, Any]) -> dict[str, float]:
    # The relative error of the fitted kinetic-energy decay rate (the validation's row).
    error = summary.get("decay", {}).get("error")
    return {} if error is None else {"decay_rate": float(error)}


def _decays(out: Path, points: list[dict[str, Any]], scheduler: Optional[str] = None,
            threads_per_run: Optional[int] = None) -> list[tuple[np.ndarray, np.ndarray, float, float, float]]:
    """(t, KE/KE0, fitted rate, exact rate, wall time [s]) of each point (taylor_green
    keywords), run as one sweep into out/sweeps/taylor_green (cleared first:
    a validation measures the code as it is, never reuses older runs), on
    ``scheduler`` (a shared cluster's address) or a LocalCluster of its own."""
    import shutil

    from ..studies import sweep

    where = out / "sweeps" / "taylor_green"
    shutil.rmtree(where, ignore_errors=True)
    result = sweep("taylor-green", points=points, t_end=T_END, n_frames=(DECAY_SAMPLES - 1) // 4, out_dir=where, progress=False,
                   scheduler=scheduler, threads_per_run=threads_per_run)
    decays = []
    for row in result.rows:
        if row["status"] != "completed":
            raise RuntimeError(f"taylor-green {row['settings']}: {row['status']}: {row['error']}")
        d = result.summaries[row["key"]]["decay"]
        decays.append((np.array(d["t"]), np.array(d["ke"]), float(d["rate"]), float(d["exact"]), float(row["elapsed_s"])))
    return decays


def validate(out: Path, quick: bool, *, scheduler: Optional[str] = None, threads_per_run: Optional[int] = None) -> list:
    """The vortex's rows of the validation report and taylor_green.png
    (``scheduler``, ``threads_per_run``: a shared cluster's, sphflow.validation.tasks)."""
    # Imported when run: sphflow.validation imports the registry.
    from ..validation.common import observed_order, pyplot
    from ..validation.result import CaseResult

    ns = (25, 50) if quick else (25, 50, 100)
    # Every run of the group is one study on the sweep engine (sphflow.sweep,
    # a LocalCluster): the runs of decay() (the same samples, the same
    # numbers), side by side on the cores.
    decays = _decays(out, [{"n": n} for n in ns] + [{"n": 50, "shifting": 0.0}], scheduler, threads_per_run)
    results, curves, errors = [], {}, []
    for n, (t, ke, rate, exact, wall) in zip(ns, decays):
        error = abs(rate - exact) / abs(exact)
        errors.append(error)
        curves[f"{n} x {n}"] = (t, ke)
        if n >= 50:
            results.append(CaseResult(f"taylor-green Re=100: {n}x{n}", "exact decay exp(-16 pi^2 t / Re)",
                                      f"|rate - exact| / |exact|, KE fit over 0 <= t <= {T_END} s", error, 0.05, f"{n} x {n}, shifting A = 6",
                                      wall, chart="taylor_green.png", details={"rate": rate, "exact": exact}))
        else:
            results.append(CaseResult(f"taylor-green Re=100: {n}x{n}", "exact decay", "rate error", error, None, f"{n} x {n}", wall,
                                      kind="info", chart="taylor_green.png"))
    order = observed_order([1 / n for n in ns], errors)
    results.append(CaseResult("taylor-green convergence", "exact decay", "observed order of the rate error", order, None,
                              ", ".join(f"{n}x{n}" for n in ns), 0.0, kind="info", chart="taylor_green.png"))
    # Where plain WCSPH fails: no shifting.
    t_plain, ke_plain, rate_plain, exact, wall = decays[-1]
    plain_error = abs(rate_plain - exact) / abs(exact)
    results.append(CaseResult("taylor-green without shifting (fails)", "exact decay", "rate error (failure shown if >= 0.5)",
                              plain_error, 0.5, "50 x 50, no shifting", wall, kind="min", chart="taylor_green.png",
                              details={"note": "plain WCSPH lines particles up at the four hyperbolic points and the kinetic energy "
                                               "collapses by t ~ 0.2 s; particle shifting (Lind et al. 2012) keeps the distribution regular"}))

    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    tt = np.linspace(0, T_END, 200)
    a1.semilogy(tt, np.exp(exact * tt), "k-", label="exact")
    for label, (t, ke) in curves.items():
        a1.semilogy(t, ke, "o", ms=3.5, mfc="none", label=f"sphflow {label}")
    a1.semilogy(t_plain, ke_plain, "x", ms=4, color="C3", label="50 x 50 without shifting")
    a1.set_xlabel("t [s]")
    a1.set_ylabel("KE / KE0")
    a1.set_title("Taylor-Green vortex, Re = 100")
    a1.legend(fontsize=8)
    a2.loglog([1 / n for n in ns], errors, "o-", label=f"observed order {order:.2f}")
    a2.axhline(0.05, color="r", ls="--", label="tolerance 5%")
    a2.set_xlabel("dx [m]")
    a2.set_ylabel("decay-rate error")
    a2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "taylor_green.png")
    plt.close(fig)
    return results


CASE = Case(
    name="taylor-green",
    builder=taylor_green,
    t_end=T_END,
    summary="the periodic Taylor-Green vortex at Re = 100: kinetic energy decays as exp(-16 pi^2 t / Re)",
    outputs=(),
    probes=lambda scene: [DecayProbe(scene)],
    validation=ValidationGroup("taylor_green", validate),
    errors=_errors,
    solver_defaults=SOLVER_DEFAULTS,
)
