"""Plane channel flows from rest between two plates, periodic along x
(Morris, Fox & Zhu 1997): Poiseuille (driven by a body force) and Couette
(driven by the upper plate).

Defaults are Morris et al.'s test: gap L = 1 mm, nu = 1e-6 m^2/s,
rho0 = 1000 kg/m^3, so nu t / L^2 = t [s]; F = 1e-4 m/s^2 gives a Poiseuille
peak of F L^2 / (8 nu) = 1.25e-5 m/s; the Couette plate moves at the same speed.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..config import SolverConfig
from ..state import FLUID
from ._builders import build_case, cells, check_positive
from .case import Case, ValidationGroup
from .scene import Scene


#: The solver settings the channels choose over the core's defaults (``sphflow
#: run``'s help shows them); the viscosity is the parameter nu.
SOLVER_DEFAULTS: dict[str, Any] = {"alpha": 0.0, "diffusion": "molteni"}


def _channel(name: str, *, dx: float, gap: float, length: float, nu: float, body_force: float, plate_speed: float,
             h_over_dx: float, c0: Optional[float], rho0: float, solver_options: dict[str, Any]) -> Scene:
    from ..motion import Translation
    from ..scenes import Box, SceneBuilder

    if "viscosity" in solver_options:
        raise ValueError("viscosity: a channel's viscosity is its parameter nu (--nu on the command line)")
    dx = check_positive("dx", dx)
    gap = check_positive("gap", gap)
    nu = check_positive("nu", nu)
    h = check_positive("h_over_dx", h_over_dx) * dx
    gap, length = cells("gap", gap, dx) * dx, cells("length", length, dx) * dx
    u_max = max(body_force * gap**2 / (8 * nu), abs(plate_speed))
    if c0 is None:
        # 10 u_max keeps density variations below 1%; but below the speed at which
        # the acoustic step limit (cfl h / c0) equals the viscous one (0.125 h^2 / nu)
        # a smaller c0 buys nothing, so take the larger of the two.
        cfl = solver_options.get("cfl", SolverConfig.cfl)
        c0 = max(10.0 * u_max, 8.0 * cfl * nu / h)
    # The plates are containers around the fluid's box, one open above (the
    # lower plate) and one open below (the upper); along the periodic x their
    # end walls fall outside the period and are left out. Their surfaces are
    # y = 0 and y = gap, half a spacing beyond the walls' first layers.
    builder = SceneBuilder(dim=2, dx=dx, h_over_dx=h_over_dx, rho0=rho0, c0=check_positive("c0", c0), gravity=[body_force, 0.0],
                           periodic=(True, False), name=name)
    channel = Box([0.0, 0.0], [length, gap])
    builder.wall(channel, solid="outside", open_top=True, name="lower plate")
    builder.wall(channel, solid="outside", open_faces=("bottom",), name="upper plate",
                 motion=Translation([plate_speed, 0.0]) if plate_speed else None)
    builder.fluid(channel, name="channel")
    scene = build_case(builder, {**SOLVER_DEFAULTS, **solver_options, "viscosity": nu})
    scene.params.update(gap=gap, length=length, nu=nu, body_force=body_force, plate_speed=plate_speed, u_ref=u_max,
                        time_scale=gap**2 / nu)
    return scene


def poiseuille(*, dx: float = 2.5e-5, gap: float = 1e-3, length: Optional[float] = None, nu: float = 1e-6, body_force: float = 1e-4,
               h_over_dx: float = 1.5, c0: Optional[float] = None, rho0: float = 1000.0, **solver_options: Any) -> Scene:
    """Poiseuille flow from rest: plates at y = 0 and y = gap, a body force
    along x, periodic along x; artificial viscosity off.

    Args:
        dx: particle spacing [m].
        gap: distance between the plates L [m].
        length: periodic length along x [m]; default the smallest multiple of dx at least 4 kernel supports long.
        nu: kinematic (laminar) viscosity [m^2/s].
        body_force: body force per unit mass along x, F [m/s^2].
        h_over_dx: smoothing length over spacing [-].
        c0: speed of sound [m/s]; default the larger of 10 u_ref and the speed at which the acoustic step limit equals the viscous one.
        rho0: rest density [kg/m^3].
        **solver_options: any other SolverConfig field (kernel, alpha, ...).

    Params: u_ref = F gap^2 / (8 nu) (the steady peak), time_scale = gap^2 / nu.
    """
    if length is None:
        length = _short_period(dx, h_over_dx)
    return _channel("poiseuille", dx=dx, gap=gap, length=length, nu=nu, body_force=body_force, plate_speed=0.0, h_over_dx=h_over_dx,
                    c0=c0, rho0=rho0, solver_options=solver_options)


def couette(*, dx: float = 2.5e-5, gap: float = 1e-3, length: Optional[float] = None, nu: float = 1e-6, plate_speed: float = 1.25e-5,
            h_over_dx: float = 1.5, c0: Optional[float] = None, rho0: float = 1000.0, **solver_options: Any) -> Scene:
    """Couette flow from rest: the plate at y = gap moves along x from t = 0,
    the plate at y = 0 is fixed; periodic along x.

    Args:
        dx: particle spacing [m].
        gap: distance between the plates L [m].
        length: periodic length along x [m]; default the smallest multiple of dx at least 4 kernel supports long.
        nu: kinematic (laminar) viscosity [m^2/s].
        plate_speed: speed of the upper plate [m/s].
        h_over_dx: smoothing length over spacing [-].
        c0: speed of sound [m/s]; default the larger of 10 plate_speed and the speed at which the acoustic step limit equals the viscous one.
        rho0: rest density [kg/m^3].
        **solver_options: any other SolverConfig field (kernel, alpha, ...).

    Params: u_ref = plate_speed, time_scale = gap^2 / nu.
    """
    if length is None:
        length = _short_period(dx, h_over_dx)
    return _channel("couette", dx=dx, gap=gap, length=length, nu=nu, body_force=0.0, plate_speed=plate_speed, h_over_dx=h_over_dx,
                    c0=c0, rho0=rho0, solver_options=solver_options)


def _short_period(dx: float, h_over_dx: float) -> float:
    # The cell grid needs a periodic axis of at least 3 supports; 4 leaves room.
    return math.ceil(4 * 2 * h_over_dx) * check_positive("dx", dx)


def series_solution(kind: str, eta: np.ndarray, tau: float, terms: int = 200) -> np.ndarray:
    """Morris et al. (1997) start-up series, v / u_ref at eta = y/gap and tau = nu t / gap^2
    ("poiseuille": u_ref = F gap^2/(8 nu); "couette": u_ref = plate speed). tau = inf: steady."""
    eta = np.asarray(eta, dtype=float)
    if kind == "poiseuille":
        steady = 4 * eta * (1 - eta)
        if math.isinf(tau):
            return steady
        k = 2 * np.arange(terms)[:, None] + 1
        return steady - (32 / math.pi**3) * np.sum(np.sin(k * math.pi * eta) * np.exp(-(k**2) * math.pi**2 * tau) / k**3, axis=0)
    if kind == "couette":
        if math.isinf(tau):
            return eta.copy()
        n = np.arange(1, terms + 1)[:, None]
        return eta + np.sum(2 / (n * math.pi) * (-1.0) ** n * np.sin(n * math.pi * eta) * np.exp(-(n**2) * math.pi**2 * tau), axis=0)
    raise ValueError(f"kind: expected 'poiseuille' or 'couette', got {kind!r}")


#: Times (nu t / L^2) compared; tau = 1 is steady to 5e-5 of the peak.
TAUS = {"t = 0.1": 0.1, "t = 0.5": 0.5, "steady": 1.0}


def profile_error(scene: Scene, kind: str, t: float, x: np.ndarray, u: np.ndarray) -> float:
    """The largest |v - v_series| / u_ref over the fluid's layers at time t [s],
    from the fluid's positions ``x`` (N, 2) and velocities along x [m/s]."""
    from ..validation.common import layer_means

    p = scene.params
    y, means, _ = layer_means(x[:, 1], u / p["u_ref"], scene.config.spacing)
    return float(np.max(np.abs(means - series_solution(kind, y / p["gap"], t / p["time_scale"]))))


class ProfileProbe:
    """The velocity profile's largest deviation from Morris et al.'s series
    at the last sample (the summary's "profile")."""

    def __init__(self, scene: Scene, kind: str) -> None:
        self.scene, self.kind = scene, kind
        self.fluid = scene.kinds == FLUID
        self.last: dict[str, Any] = {}

    def sample(self, t: float, sim) -> None:
        error = profile_error(self.scene, self.kind, t, sim.positions()[self.fluid], sim.velocities()[self.fluid, 0])
        self.last = {"t": t, "tau": t / self.scene.params["time_scale"], "max_error": error}

    def finish(self, out_dir: Path, charts: bool = True) -> dict[str, Any]:
        return {"profile": self.last}


def _errors(summary: dict[str, Any]) -> dict[str, float]:
    # |v - v_series| / u_ref at the end of the run, the worst layer.
    error = summary.get("profile", {}).get("max_error")
    return {} if error is None else {"profile": float(error)}


class ProfilesProbe:
    """The velocity profile (layer means of v / u_ref against y / gap) and its
    largest deviation from Morris et al.'s series at each of the TAUS (the
    summary's "profiles"; "steady" against the steady profile). A run to
    t = time_scale with 5 frames samples every TAUS time (20 samples)."""

    def __init__(self, scene: Scene, kind: str) -> None:
        self.scene, self.kind = scene, kind
        self.fluid = scene.kinds == FLUID
        self.profiles: dict[str, Any] = {}

    def sample(self, t: float, sim) -> None:
        from ..validation.common import layer_means

        p = self.scene.params
        for label, tau in TAUS.items():
            if label in self.profiles or abs(t - tau * p["time_scale"]) > 1e-9 * p["time_scale"]:
                continue
            x = sim.positions()[self.fluid]
            y, u, _ = layer_means(x[:, 1], sim.velocities()[self.fluid, 0] / p["u_ref"], self.scene.config.spacing)
            exact = series_solution(self.kind, y / p["gap"], np.inf if label == "steady" else tau)
            self.profiles[label] = {"t": t, "eta": (y / p["gap"]).tolist(), "u": u.tolist(), "error": float(np.max(np.abs(u - exact)))}

    def finish(self, out_dir: Path, charts: bool = True) -> dict[str, Any]:
        return {"profiles": self.profiles}


def validation_probes(scene: Scene) -> list:
    """The probes a validation run adds to the case's (sphflow.sweep's ``probes``)."""
    return [ProfilesProbe(scene, scene.name)]


def profile_runs(out: Path, kind: str, ns, scheduler: Optional[str] = None, threads_per_run: int = 1) -> dict[int, dict[str, Any]]:
    """The start-up flow ``kind`` with n particles across the gap for each n,
    as one study on the sweep engine (out/sweeps/KIND, cleared first: a
    validation measures the code as it is): {n: {"errors": {label: max
    |v - v_series| / u_ref}, "profiles": {label: (eta, u)}, "steps", "wall"}}."""
    import shutil

    from ..studies import sweep

    where = out / "sweeps" / kind
    shutil.rmtree(where, ignore_errors=True)
    ns = sorted(set(ns))
    result = sweep(kind, points=[{"dx": 1e-3 / n} for n in ns], t_end=1.0, n_frames=5, out_dir=where, probes=validation_probes,
                   scheduler=scheduler, threads_per_run=threads_per_run, progress=False)
    runs = {}
    for n, row in zip(ns, result.rows):
        if row["status"] != "completed":
            raise RuntimeError(f"{kind} n = {n}: {row['status']}: {row['error']}")
        summary = result.summaries[row["key"]]
        got = summary["profiles"]
        if set(got) != set(TAUS):
            raise RuntimeError(f"{kind} n = {n}: profiles sampled at {sorted(got)}, expected {sorted(TAUS)}")
        runs[n] = {"errors": {label: got[label]["error"] for label in TAUS},
                   "profiles": {label: (np.array(got[label]["eta"]), np.array(got[label]["u"])) for label in TAUS},
                   "steps": summary["n_steps"], "wall": float(row["elapsed_s"])}
    return runs


def validate(out: Path, quick: bool, *, scheduler: Optional[str] = None, threads_per_run: Optional[int] = None) -> list:
    """The channel flows' rows of the validation report and channel_flows.png
    (``scheduler``, ``threads_per_run``: a shared cluster's, sphflow.validation.tasks)."""
    # Imported when run: sphflow.validation imports the registry.
    from ..validation.common import observed_order, pyplot
    from ..validation.result import CaseResult

    results = []
    n_main = 40
    ns = (10, 20, 40) if quick else (20, 40, 80)
    from contextlib import nullcontext

    from ..studies.engine import local_cluster

    # Each flow's runs are one study on the sweep engine (the main resolution
    # is one of the study's), both on the shared cluster, or on one
    # LocalCluster of the group's own, started once.
    engine = nullcontext(scheduler) if scheduler is not None else local_cluster(n_runs=len(set(ns + (n_main,))),
                                                                              threads_per_run=threads_per_run)
    with engine as address:
        runs = {kind: profile_runs(out, kind, ns + (n_main,) if kind == "poiseuille" else (n_main,), address, threads_per_run or 1)
                for kind in ("poiseuille", "couette")}
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), dpi=110)
    for kind, ax in zip(("poiseuille", "couette"), axes[:2]):
        main = runs[kind][n_main]
        errors, profiles, steps, wall = main["errors"], main["profiles"], main["steps"], main["wall"]
        eta = np.linspace(0, 1, 101)
        for (label, tau), color in zip(TAUS.items(), ("C0", "C1", "C2")):
            ax.plot(series_solution(kind, eta, np.inf if label == "steady" else tau), eta, "-", color=color, lw=1)
            ax.plot(profiles[label][1], profiles[label][0], "o", color=color, ms=3.5, mfc="none", label=f"{label}: error {errors[label]:.2%}")
        ax.set_xlabel("v / u_ref")
        ax.set_ylabel("y / L")
        ax.set_title(f"{kind.capitalize()} from rest, {n_main} particles across (lines: series)")
        ax.legend(fontsize=8)
        for label, value in errors.items():
            results.append(CaseResult(f"{kind}: {label}", "Morris, Fox & Zhu (1997) series", "max |v - v_exact| / u_ref over the gap",
                                      value, 0.02, f"{n_main} across, {steps} steps", wall, chart="channel_flows.png"))
    # Resolution study (Poiseuille, steady profile).
    steady = [runs["poiseuille"][n]["errors"]["steady"] for n in ns]
    wall = sum(runs["poiseuille"][n]["wall"] for n in ns)
    spacings = [1e-3 / n for n in ns]
    order = observed_order(spacings, steady)
    ax = axes[2]
    ax.loglog(spacings, steady, "o-", label=f"Poiseuille, steady (order {order:.2f})")
    ax.set_xlabel("dx [m]")
    ax.set_ylabel("max |v - v_exact| / u_ref")
    ax.set_title("Resolution study")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "channel_flows.png")
    plt.close(fig)
    for n, e in zip(ns, steady):
        results.append(CaseResult(f"poiseuille convergence: {n} across", "series", "steady error / u_ref", e, None, f"dx = L/{n}", wall,
                                  kind="info", chart="channel_flows.png"))
    results.append(CaseResult("poiseuille convergence", "series", "observed order of the steady error", order, 0.0,
                              f"L/{ns[0]}, L/{ns[1]}, L/{ns[2]}", wall, kind="min", chart="channel_flows.png",
                              details={"note": "the error falls with resolution but slowly: what remains at fine dx is the lattice "
                                               "error of the SPH Laplacian at h = 1.5 dx (0.26%) and the wall treatment"}))
    return results


#: Poiseuille and Couette share their validation group (and its chart).
CHANNEL_FLOWS = ValidationGroup("channel_flows", validate)

POISEUILLE = Case(
    name="poiseuille",
    builder=poiseuille,
    t_end=1.0,
    summary="channel flow driven by a body force, from rest to steady (t = gap^2 / nu); Morris et al. (1997) series",
    probes=lambda scene: [ProfileProbe(scene, "poiseuille")],
    validation=CHANNEL_FLOWS,
    errors=_errors,
    solver_defaults=SOLVER_DEFAULTS,
)

COUETTE = Case(
    name="couette",
    builder=couette,
    t_end=1.0,
    summary="channel flow driven by the upper plate, from rest to steady (t = gap^2 / nu); Morris et al. (1997) series",
    probes=lambda scene: [ProfileProbe(scene, "couette")],
    validation=CHANNEL_FLOWS,
    errors=_errors,
    solver_defaults=SOLVER_DEFAULTS,
)
