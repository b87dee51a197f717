"""Where methods fail: each case shows the failure and that it is detected,
or that the better method survives; the wall models side by side on their
failures (:mod:`.wall_models`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional

import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.spatial import cKDTree

from ..config import SolverConfig
from ..runner import density_warnings
from ..scenarios import dam_break, still_tank
from ..simulation import DivergenceError, Simulation
from ..state import FLUID
from ..studies.calls import Call
from .common import pyplot, stopwatch
from .result import CaseResult
from .tasks import run_tasks
from .wall_models import calls as wall_model_calls
from .wall_models import rows as wall_model_rows

#: A probe on the back wall of the dam break: fluid within 3 dx of (0, 0.2 m).
PROBE = np.array([0.0, 0.2])

#: The spacings [m] of the still tank (summation) and dam break (noise) checks,
#: and the pairing check's h / dx.
SUMMATION_DX, NOISE_DX, PAIRING_H_OVER_DX = 0.025, 0.025, 2.5


def dam_break_dt_run(*, dx: float, t_end: float, cfl_multiple: Optional[float], threads: Optional[int] = None,
                     run_dir: Optional[Path] = None) -> dict[str, Any]:
    """The dam break at ``dx`` [m] to ``t_end`` [s], with a fixed dt of
    ``cfl_multiple`` times the CFL limit, or the adaptive dt (None): whether
    the divergence check stopped it (and its message), the time reached [s]."""
    with stopwatch() as elapsed:
        scene = dam_break(dx=dx)
        if cfl_multiple is None:
            sim = scene.simulation(threads=threads)
        else:
            dt_cfl = scene.simulation(threads=threads).next_dt
            sim = scene.simulation(threads=threads, fixed_dt=cfl_multiple * dt_cfl)
        try:
            sim.advance_to(t_end)
            stopped, message = 0.0, "not detected"
        except DivergenceError as err:
            stopped, message = 1.0, f"stopped at step {err.step}, t = {err.time:.3g} s: {err.reason}, particle {err.particle_id}"
        return {"stopped": stopped, "message": message, "time": sim.time, "wall_s": elapsed()}


def _too_large_dt(fixed: dict[str, Any], adaptive: dict[str, Any]) -> list[CaseResult]:
    wall = fixed["wall_s"] + adaptive["wall_s"]
    return [
        CaseResult("fixed dt = 5 x CFL limit", "divergence check", "run stopped with the divergence error (1) or not (0)", fixed["stopped"],
                   1.0, "dam break, dx = 0.05 m", wall, kind="min", details={"note": fixed["message"]}),
        CaseResult("adaptive dt on the same case", "-", "fraction of t_end = 0.5 s reached", adaptive["time"] / 0.5, 1.0,
                   "dam break, dx = 0.05 m", wall, kind="min"),
    ]


def summation_run(*, dx: float, method: str, threads: Optional[int] = None, run_dir: Optional[Path] = None) -> dict[str, Any]:
    """The still tank at ``dx`` [m] with ``method`` for the density: the
    surface layer's density deficit 1 - rho / rho0 at t = 0 and the largest
    speed / sqrt(g H) at 50 times over the first second."""
    with stopwatch() as elapsed:
        scene = still_tank(dx=dx)
        # Summation puts the corner particles near 0.55 rho0: widen the window to watch it.
        sim = scene.simulation(threads=threads, density_method=method, density_window=(0.3, 1.5))
        fluid = scene.kinds == FLUID
        x = sim.positions()[fluid]
        top = x[:, 1] > x[:, 1].max() - 0.5 * dx
        deficit = 1.0 - sim.densities()[fluid][top].mean() / scene.params["rho0"]
        t, speed = np.linspace(0.02, 1.0, 50), []
        for ti in t:
            sim.advance_to(float(ti))
            speed.append(np.linalg.norm(sim.velocities()[fluid], axis=1).max() / np.sqrt(scene.params["g"] * 0.5))
        return {"deficit": deficit, "t": t, "speed": speed, "wall_s": elapsed()}


def _summation(out: Path, results: dict[str, dict[str, Any]]) -> list[CaseResult]:
    dx = SUMMATION_DX
    rows, curves = [], {}
    for method in ("continuity", "summation"):
        r = results[method]
        curves[method] = (r["t"], r["speed"])
        rows.append((method, r["deficit"], max(r["speed"]), r["wall_s"]))
    (_, d_cont, s_cont, w_cont), (_, d_sum, s_sum, w_sum) = rows
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
    for method, (t, s) in curves.items():
        ax.semilogy(t, s, label=method)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("max speed / sqrt(g H)")
    ax.set_title("Still tank: spurious motion, density summation vs continuity")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "summation.png")
    plt.close(fig)
    res = f"still tank, dx = {dx} m"
    return [
        CaseResult("density summation: surface deficit (fails)", "rho0", "1 - rho_top / rho0 at t = 0 (failure shown if >= 0.1)", d_sum, 0.1,
                   res, w_sum, kind="min", chart="summation.png"),
        CaseResult("continuity + delta-SPH: surface deficit", "rho0", "1 - rho_top / rho0 at t = 0", abs(d_cont), 0.01, res, w_cont,
                   chart="summation.png"),
        CaseResult("density summation: spurious motion (fails)", "rest", "max speed / sqrt(gH), first 1 s (failure shown if >= 0.01)",
                   s_sum, 0.01, res, w_sum, kind="min", chart="summation.png",
                   details={"note": "the deficient surface density means negative pressure there: the surface layer is pulled in "
                                    "and the water sloshes"}),
        CaseResult("continuity + delta-SPH: spurious motion", "rest", "max speed / sqrt(gH), first 1 s", s_cont, 0.01, res, w_cont,
                   chart="summation.png"),
    ]


def probe_noise_run(*, dx: float, options: dict[str, Any], threads: Optional[int] = None, run_dir: Optional[Path] = None) -> dict[str, Any]:
    """The dam break at ``dx`` [m] with the solver ``options``: the noise of
    the back-wall probe's pressure [Pa], the std of its part on time scales
    under 0.05 s (an 11-sample moving average), after t = 0.05 s."""
    with stopwatch() as elapsed:
        scene = dam_break(dx=dx)
        sim = scene.simulation(threads=threads, **options)
        fluid = scene.kinds == FLUID
        t = np.arange(0.0, 0.6, 0.005)
        samples = []
        for ti in t:
            sim.advance_to(float(ti))
            near = fluid & (np.linalg.norm(sim.positions() - PROBE, axis=1) < 3 * dx)
            samples.append(sim.pressures()[near].mean())
        p = np.array(samples)
        return {"noise": float(np.std((p - uniform_filter1d(p, 11))[t > 0.05])), "wall_s": elapsed()}


def _no_diffusion(with_delta: dict[str, Any], without: dict[str, Any]) -> list[CaseResult]:
    dx = NOISE_DX
    wall = with_delta["wall_s"] + without["wall_s"]
    return [CaseResult("no density diffusion: wall pressure noise (fails)", "delta-SPH on the same case",
                       "std of the fast part of the wall-probe pressure, none / delta-SPH (failure shown if >= 1.5)",
                       without["noise"] / with_delta["noise"], 1.5, f"dam break, dx = {dx} m", wall, kind="min",
                       details={"noise_delta_Pa": with_delta["noise"], "noise_none_Pa": without["noise"]})]


def min_distance_run(*, kernel: str, h_over_dx: float, n: int = 24, threads: Optional[int] = None,
                     run_dir: Optional[Path] = None) -> dict[str, Any]:
    """A periodic box of fluid, slightly compressed (positive pressure), started
    from a perturbed lattice and left to settle: the smallest particle distance / dx."""
    with stopwatch() as elapsed:
        dx = 1.0 / n
        rng = np.random.default_rng(1)
        g = (np.arange(n) + 0.5) * dx
        x = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2) + rng.uniform(-0.1, 0.1, (n * n, 2)) * dx
        x %= 1.0
        config = SolverConfig(h=h_over_dx * dx, spacing=dx, c0=10.0, domain_lo=(0.0, 0.0), domain_hi=(1.0, 1.0), periodic=(True, True),
                              kernel=kernel, gravity=(0.0, 0.0), alpha=0.5, diffusion="molteni", threads=threads)
        count = len(x)
        sim = Simulation(x, np.zeros_like(x), np.full(count, 1000.0 * dx * dx), np.full(count, 1020.0), np.zeros(count, int), config)
        sim.advance_to(3.0)
        p = sim.positions()
        d, _ = cKDTree(p, boxsize=1.0).query(p, k=2)
        return {"value": float(d[:, 1].min() / dx), "wall_s": elapsed()}


def _pairing(cubic: dict[str, Any], wendland: dict[str, Any]) -> list[CaseResult]:
    h_over_dx = PAIRING_H_OVER_DX
    res = f"periodic box 24 x 24, h = {h_over_dx} dx"
    return [
        CaseResult("cubic spline at large h/dx: pairing (fails)", "no pairing: ~1 dx", "smallest distance / dx after settling "
                   "(failure shown if <= 0.7)", cubic["value"], 0.7, res, cubic["wall_s"],
                   details={"note": "the cubic spline's gradient vanishes as r -> 0 and particles pair up under positive pressure; "
                                    "Wendland C2 does not (Dehnen & Aly 2012)"}),
        CaseResult("Wendland C2 at the same h/dx", "no pairing: ~1 dx", "smallest distance / dx after settling", wendland["value"], 0.9, res,
                   wendland["wall_s"], kind="min"),
    ]


def small_sound_speed_run(*, dx: float, c0_over_u_max: float, t_end: float, threads: Optional[int] = None,
                          run_dir: Optional[Path] = None) -> dict[str, Any]:
    """The dam break at ``dx`` [m] with c0 = ``c0_over_u_max`` sqrt(2 g H) to
    ``t_end`` [s]: the largest density deviation and whether the summary warns of it."""
    with stopwatch() as elapsed:
        scene = dam_break(dx=dx)
        u_max = np.sqrt(2 * scene.params["g"] * scene.params["height"])
        sim = dam_break(dx=dx, c0=c0_over_u_max * u_max).simulation(threads=threads)
        sim.advance_to(t_end)
        deviation = sim.stats()["max_density_deviation"]
        warned = 1.0 if density_warnings(deviation) else 0.0
        return {"deviation": deviation, "warned": warned, "wall_s": elapsed()}


def _small_sound_speed(r: dict[str, Any]) -> list[CaseResult]:
    return [CaseResult("c0 = 3 u_max (too small)", "weak compressibility (< 1%)",
                       "summary warns of a density deviation above 1% (1) or not (0)", r["warned"], 1.0, "dam break, dx = 0.05 m",
                       r["wall_s"], kind="min", details={"note": f"max |rho/rho0 - 1| = {r['deviation']:.3f} at c0 = 3 u_max"})]


def run(out: Path, quick: bool, *, scheduler: Optional[str] = None, threads_per_run: Optional[int] = None) -> list[CaseResult]:
    """The group's rows and summation.png: each simulation one task on the
    sweep engine (``scheduler``, ``threads_per_run``: a shared cluster's,
    sphflow.validation.tasks)."""
    calls = {
        "fixed dt": Call(dam_break_dt_run, {"dx": 0.05, "t_end": 0.5, "cfl_multiple": 5.0}),
        "adaptive dt": Call(dam_break_dt_run, {"dx": 0.05, "t_end": 0.5, "cfl_multiple": None}),
        "continuity": Call(summation_run, {"dx": SUMMATION_DX, "method": "continuity"}),
        "summation": Call(summation_run, {"dx": SUMMATION_DX, "method": "summation"}),
        "delta-SPH": Call(probe_noise_run, {"dx": NOISE_DX, "options": {}}),
        "no diffusion": Call(probe_noise_run, {"dx": NOISE_DX, "options": {"diffusion": "none"}}),
        "cubic spline": Call(min_distance_run, {"kernel": "cubic_spline", "h_over_dx": PAIRING_H_OVER_DX}),
        "wendland c2": Call(min_distance_run, {"kernel": "wendland_c2", "h_over_dx": PAIRING_H_OVER_DX}),
        "small c0": Call(small_sound_speed_run, {"dx": 0.05, "c0_over_u_max": 3.0, "t_end": 0.4}),
        **wall_model_calls(),
    }
    done = dict(zip(calls, run_tasks("stability", out, [Call(c.function, c.kwargs, label) for label, c in calls.items()],
                                     scheduler=scheduler, threads_per_run=threads_per_run)))
    return (_too_large_dt(done["fixed dt"], done["adaptive dt"]) + _summation(out, done) + _no_diffusion(done["delta-SPH"], done["no diffusion"])
            + _pairing(done["cubic spline"], done["wendland c2"]) + _small_sound_speed(done["small c0"]) + wall_model_rows(done))
