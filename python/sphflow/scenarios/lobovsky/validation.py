"""The Lobovský case's validation rows: the first impact's peak pressure at
sensors 1-3 against the experiment's 95% band of peaks over 100 runs, its
arrival, the lowest wall pressure (ringing), sensor 2 inside the ensemble
band over T = 2.3-7, and the water levels at the four gauges, for the
default model and, in the full report, the wall models and impact
treatments side by side with their cost, and two members of the default on
a 3D periodic slab up to T = 3.2 (the first impact in 3D; reported).

The quick (CI) run, H/dx = 30 up to T = 3.2, bounds what fits there: the
arrival and the gauges' levels up to the impact; the rest is reported."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ...validation.common import pyplot, stopwatch
from ...validation.result import CaseResult
from . import CASE
from .ensemble import JITTER, ensemble_chart, statistics
from .observables import compare
from .reference import GAUGES, HEIGHT, sensor2_band, single_event, water_levels
from .sensors import record

REFERENCE = "Lobovsky et al. (2014), H = 300 mm"

#: The bounds of issue #13 (the arrival's at H/dx >= 60; see `run`).
ARRIVAL_TOL, RINGING_MIN, BAND_MIN, LEVEL_RMS_MAX = 0.03, -0.5, 0.8, 0.05

#: The core's pressure term, density diffusion and artificial viscosity.
SYMMETRIC: dict[str, Any] = {"pressure_scheme": "symmetric", "diffusion": "fourtakas", "alpha": 0.1}

#: The full report's variants: the default (the case's IMPACT_SCHEME), then
#: the wall models and impact treatments it was chosen against (name, the
#: settings that differ from it); the last is the core's defaults.
VARIANTS: list[tuple[str, dict[str, Any]]] = [
    ("default", {}),
    ("tension everywhere", {"tension": "everywhere"}),
    ("symmetric, alpha 0.1", SYMMETRIC),
    ("symmetric, alpha 0.1, tension everywhere", {**SYMMETRIC, "tension": "everywhere"}),
    ("dbc, symmetric, alpha 0.1, tension everywhere", {**SYMMETRIC, "wall_model": "dbc", "tension": "everywhere"}),
]


#: The full report's 3D members: the default on a periodic slab this many
#: spacings across (no side walls; walls.md, "The periodic slab at H/dx = 60"),
#: the seeds and the end, T: the first impact in 3D at the report's spacing,
#: which a 3D tank 0.15 m across could not reach on a few cores.
SLAB_ACROSS, SLAB_SEEDS, SLAB_T_END = 12, (1, 2), 3.2


def slab_settings(dx: float) -> dict[str, Any]:
    """The scene settings of the 3D periodic slab at spacing ``dx`` [m]; the
    tank 0.45 m high, which the jet does not reach before T = 3.2."""
    return {"dim": 3, "sides": "periodic", "breadth": SLAB_ACROSS * dx, "tank_height": 0.45}


def run_one(dx: float, T_end: float, settings: dict[str, Any], *, seed: Optional[int] = None, threads: Optional[int] = None,
            run_dir: Optional[Path] = None) -> dict[str, Any]:
    """One variant at spacing ``dx`` [m] to ``T_end`` (in T = t sqrt(g/H)),
    the sensors every step (:func:`.sensors.record`): one task on the sweep
    engine (run_dir unused). With a ``seed``, the ensemble member of that
    seed (the scene perturbed by :data:`.ensemble.JITTER` spacings). rec,
    cmp (:func:`.observables.compare`), wall [s] (with the sensors'
    sampling), loop_s [s] (the step loop alone), n particles, h [m], steps,
    rate [particle-steps/s, the step loop's]."""
    member = {} if seed is None else {"perturb": JITTER, "seed": seed}
    scene = CASE.build(dx=dx, **member, **settings)
    sim = scene.simulation(threads=threads)
    with stopwatch() as elapsed:
        rec = record(scene, sim, T_end / math.sqrt(scene.params["g"] / HEIGHT))
        wall = elapsed()
    n, loop_s = len(scene.positions), sim.stats()["wall_s"]
    return dict(rec=rec, cmp=compare(rec), wall=wall, loop_s=loop_s, n=n, h=scene.params["h"], steps=sim.n_steps,
                rate=n * sim.n_steps / loop_s)


def _arrival_tol(h: float) -> float:
    """The arrival's tolerance in T for a run of smoothing length ``h`` [m]. A
    sensor reads the fluid within the kernel's reach, which the front
    (u ~ 2 sqrt(g H)) crosses in h / H in T: the issue's 0.03 where that is
    finer (H/dx >= 50), h / H at the CI size."""
    return max(ARRIVAL_TOL, h / HEIGHT)


def _rows(name: str, r: dict[str, Any], res: str, bounded: set[str], arrival_tol: float, T_end: float) -> list[CaseResult]:
    c, wall = r["cmp"], r["wall"]
    case = f"Lobovsky ({name})"
    rows = []
    for s, peak in c["peaks"].items():
        tol_hi = peak["p97.5"] if "peaks" in bounded else None
        tol_lo = peak["p2.5"] if "peaks" in bounded else None
        rows.append(CaseResult(case, REFERENCE + ", Table 2", f"sensor {s} first-impact peak p/(rho g H), <= 97.5th pct.", peak["value"],
                               tol_hi, res, wall, kind="max" if tol_hi else "info", chart="lobovsky.png",
                               details={"median": peak["median"], "p2.5": peak["p2.5"], "p97.5": peak["p97.5"]}))
        rows.append(CaseResult(case, REFERENCE + ", Table 2", f"sensor {s} first-impact peak p/(rho g H), >= 2.5th pct.", peak["value"],
                               tol_lo, res, wall, kind="min" if tol_lo else "info", chart="lobovsky.png"))
    arrival = abs(c["arrival"]["error"])
    rows.append(CaseResult(case, REFERENCE + ", measured event", "|arrival T - T_exp| at sensor 1 (p = 0.5 rho g H)", arrival,
                           arrival_tol if "arrival" in bounded else None, res, wall, kind="max" if "arrival" in bounded else "info",
                           chart="lobovsky.png", details=c["arrival"]))
    rows.append(CaseResult(case, REFERENCE, "lowest sensor pressure p/(rho g H) from the impact on", c["min_pressure"],
                           RINGING_MIN if "ringing" in bounded else None, res, wall, kind="min" if "ringing" in bounded else "info",
                           chart="lobovsky.png"))
    lo, hi = c["band_window"]
    rows.append(CaseResult(case, REFERENCE + ", ensemble", f"share of T = {lo:.1f}-{hi:.1f} with sensor 2 inside the 2.5-97.5% band",
                           c["band_fraction"], BAND_MIN if "band" in bounded else None, res, wall,
                           kind="min" if "band" in bounded else "info", chart="lobovsky.png"))
    for gauge, rms in c["level_rms"].items():
        rows.append(CaseResult(case, REFERENCE + ", wave gauges", f"RMS (h - h_exp)/H at {gauge}, T <= {min(7.0, c['T_end']):.1f}", rms,
                               LEVEL_RMS_MAX if "levels" in bounded else None, res, wall, kind="max" if "levels" in bounded else "info",
                               chart="lobovsky.png"))
    diverged = r["rec"].get("diverged", "")
    rows.append(CaseResult(case, "the run", "time reached, T" + (" (diverged: see the note)" if diverged else ""), round(c["T_end"], 6),
                           T_end if "run" in bounded else None, res, wall, kind="min" if "run" in bounded else "info",
                           details={"note": diverged} if diverged else {}))
    rows.append(CaseResult(case, "cost", "particle-steps per second", r["rate"], None, res, wall, kind="info"))
    return rows


#: The ensemble's members: (count, T_end) at CI size and in the full report.
ENSEMBLE_QUICK, ENSEMBLE_FULL = (4, 3.2), (12, 7.0)


def _ensemble_rows(stats: dict[str, Any], res: str, wall: float, bounded: bool) -> list[CaseResult]:
    """The ensemble's rows: each sensor's median peak against the
    experiment's 95% band of peaks (bounded in the full report), the
    members' own 2.5-97.5% range, the median arrival error, the lowest
    pressure, and sensor 2's band share of the members' median."""
    case = f"Lobovsky (default, ensemble of {stats['n']}, jitter {JITTER:g} dx)"
    rows = []
    for s, peak in stats["peaks"].items():
        exp = peak["experiment"]
        for metric, tol, kind in ((f"sensor {s} first-impact peak, members' median, <= 97.5th pct.", exp["p97.5"], "max"),
                                  (f"sensor {s} first-impact peak, members' median, >= 2.5th pct.", exp["p2.5"], "min")):
            rows.append(CaseResult(case, REFERENCE + ", Table 2", metric, peak["median"], tol if bounded else None, res, wall,
                                   kind=kind if bounded else "info", chart="lobovsky_ensemble.png",
                                   details={"members": peak["values"], "experiment": exp}))
        for q in ("p2.5", "p97.5"):
            rows.append(CaseResult(case, REFERENCE + ", Table 2", f"sensor {s} first-impact peak, members' {q[1:]}th pct. "
                                   f"(experiment's {exp[q]:.3g})", peak[q], None, res, wall, kind="info", chart="lobovsky_ensemble.png"))
    rows.append(CaseResult(case, REFERENCE + ", measured event", "members' median arrival error T - T_exp at sensor 1",
                           stats["arrival_error"], None, res, wall, kind="info"))
    rows.append(CaseResult(case, REFERENCE, "lowest sensor pressure p/(rho g H) of any member", stats["lowest"], None, res, wall, kind="info"))
    rows.append(CaseResult(case, REFERENCE + ", ensemble", "share of the window with the members' median of sensor 2 inside the band",
                           stats["band_fraction_of_median"], None, res, wall, kind="info", chart="lobovsky_ensemble.png"))
    return rows


def run(out: Path, quick: bool, *, scheduler: Optional[str] = None, threads_per_run: Optional[int] = None) -> list[CaseResult]:
    """The group's rows and lobovsky.png: each variant one task on the sweep
    engine (``scheduler``, ``threads_per_run``: a shared cluster's,
    sphflow.validation.tasks), side by side on the cores."""
    from ...studies.calls import Call
    from ...validation.tasks import run_tasks

    if quick:
        dx, T_end, variants, bounded = 0.01, 3.2, VARIANTS[:1], {"arrival", "levels", "run"}
    else:
        dx, T_end, variants, bounded = 0.005, 7.0, VARIANTS, {"peaks", "arrival", "ringing", "band", "levels", "run"}
    members, T_members = ENSEMBLE_QUICK if quick else ENSEMBLE_FULL
    results, runs = [], {}
    calls = [Call(run_one, {"dx": dx, "T_end": T_end, "settings": settings}, name) for name, settings in variants]
    calls += [Call(run_one, {"dx": dx, "T_end": T_members, "settings": {}, "seed": seed}, f"ensemble member {seed}")
              for seed in range(members)]
    slab_seeds = () if quick else SLAB_SEEDS
    calls += [Call(run_one, {"dx": dx, "T_end": SLAB_T_END, "settings": slab_settings(dx), "seed": seed}, f"3D slab member {seed}")
              for seed in slab_seeds]
    done = run_tasks("lobovsky", out, calls, scheduler=scheduler, threads_per_run=threads_per_run)
    n = len(variants)
    variant_runs, ensemble, slabs = done[:n], done[n:n + members], done[n + members:]
    for (name, _), r in zip(variants, variant_runs):
        runs[name] = r
        res = f"H/dx = {round(HEIGHT / dx)}, {r['n']} particles, {r['steps']} steps"
        results += _rows(name, r, res, bounded if name == "default" else set(), _arrival_tol(r["h"]), T_end)
    for seed, r in zip(slab_seeds, slabs):
        name = f"3D periodic slab, {SLAB_ACROSS} across, member {seed}"
        runs[name] = r
        res = f"H/dx = {round(HEIGHT / dx)}, 3D, {r['n']} particles, {r['steps']} steps"
        results += _rows(name, r, res, set(), _arrival_tol(r["h"]), SLAB_T_END)
    _chart(out / "lobovsky.png", runs)
    stats = statistics([r["cmp"] for r in ensemble], [r["rec"] for r in ensemble])
    res = f"H/dx = {round(HEIGHT / dx)}, {members} runs to T = {T_members:g}"
    results += _ensemble_rows(stats, res, sum(r["wall"] for r in ensemble), bounded=not quick)
    ensemble_chart(out / "lobovsky_ensemble.png", stats, [r["rec"] for r in ensemble])
    return results


def _chart(path: Path, runs: dict[str, dict[str, Any]]) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), dpi=110)
    T_exp, p_exp = single_event()
    Tb, lo, med, hi = sensor2_band()
    Tl, levels = water_levels()
    for ax, s in ((axes[0, 0], 1), (axes[0, 1], 2)):
        if s == 2:
            ax.fill_between(Tb, lo, hi, color="0.85", label="experiment 2.5-97.5%")
        ax.plot(T_exp, p_exp[s], "k-", lw=0.8, label="experiment, one event")
        # The default last, on top of the variants.
        for i, (name, r) in reversed(list(enumerate(runs.items()))):
            ax.plot(r["rec"]["T"], r["rec"]["p"][:, s - 1], color=f"C{i}", lw=0.7, label=name)
        ax.set_xlim(2.0, 7.0)
        ax.set_ylim(-2.0, 8.0)
        ax.set_xlabel("T = t sqrt(g/H)")
        ax.set_ylabel("p / (rho g H)")
        ax.set_title(f"sensor {s} (z = {[3, 15][s - 1]} mm)")
        ax.legend(fontsize=7)
    ax = axes[1, 0]
    for i, (name, r) in reversed(list(enumerate(runs.items()))):
        ax.plot(r["rec"]["T"], r["rec"]["p"][:, 0], color=f"C{i}", lw=0.7, label=name)
    ax.plot(T_exp, p_exp[1], "k-", lw=0.8, label="experiment, one event")
    ax.set_xlim(2.2, 3.0)
    ax.set_xlabel("T")
    ax.set_ylabel("p / (rho g H)")
    ax.set_title("sensor 1, the first impact (full scale)")
    ax.legend(fontsize=7)
    ax = axes[1, 1]
    for k, gauge in enumerate(GAUGES):
        ax.plot(Tl, levels[gauge], "k-", lw=0.8)
        r = next(iter(runs.values()))
        ax.plot(r["rec"]["T_gauge"], r["rec"]["h"][:, k], color=f"C{k}", lw=1, label=f"{gauge} ({next(iter(runs))})")
    ax.set_xlim(0, 7)
    ax.set_xlabel("T")
    ax.set_ylabel("h / H")
    ax.set_title("water levels (black: experiment)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
