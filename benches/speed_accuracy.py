"""Speed against accuracy: error against a reference on one axis, wall time on
the other, one point per run, for sphflow's method variants and for PySPH.

    .venv/bin/python benches/speed_accuracy.py [--quick] [--no-pysph]

Cases:
- the 2D dam break (Martin & Moyce n^2 = 2, PySPH's geometry) at several
  resolutions; error: the largest relative deviation of the surge front from
  Martin & Moyce's Table 2 at T <= 2.5 with the gate shift T + 0.175;
- the Taylor-Green vortex at Re = 100 on 25^2, 50^2, 100^2; error: the relative
  error of the kinetic-energy decay rate over 0 <= t <= 2 s;
- Lobovsky et al.'s (2014) dam break, H = 300 mm, to the first impact
  (T = 3.2) at H/dx = 20, 30, 45; error: the largest relative deviation of
  the first-impact peak at sensors 1-3 from the experiment's median peak.
Variants: the default (Wendland C2, continuity + delta-SPH, CFL 0.3), the
cubic spline, density summation (dam break), CFL 0.15 and 0.35; PySPH's
dam_break_2d (WCSPH) at the same spacings; for Lobovsky, the wall models and
impact treatments of its validation (the case's impact scheme against the
core's symmetric scheme, tension everywhere, DBC). Wall time is the step loop's.
The sphflow runs are two studies on the sweep engine (sphflow.sweep, a
LocalCluster running one run at a time on 2 threads); --sweeps DIR keeps
their run directories.
Writes benches/results/speed_accuracy.json and speed_accuracy.png (log-log,
the Pareto front drawn).

    .venv/bin/python benches/speed_accuracy.py --smoke

runs every variant at two coarse resolutions (dam break dx = 0.1, 0.0625 m;
Taylor-Green 10^2, 12^2), writes both files into a temporary directory and
checks them (seconds). It never installs PySPH: its points are added only
where PySPH is already installed (see peers.py).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import smoke
from machine import describe

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
RESULTS = HERE / "results"

DAM_BREAK_VARIANTS = {
    "sphflow default": {},
    "sphflow cubic spline": {"kernel": "cubic_spline"},
    "sphflow density summation": {"density_method": "summation", "density_window": (0.3, 1.5)},
    "sphflow CFL 0.15": {"cfl": 0.15},
    "sphflow CFL 0.35": {"cfl": 0.35},
}
# One colour per variant in both panels (the Taylor-Green vortex has fewer variants).
COLOURS = {name: f"C{i}" for i, name in enumerate(DAM_BREAK_VARIANTS)}
TGV_VARIANTS = {
    "sphflow default": {},
    "sphflow cubic spline": {"kernel": "cubic_spline"},
    "sphflow CFL 0.15": {"cfl": 0.15},
    "sphflow CFL 0.35": {"cfl": 0.35},
}


#: The dam break of the study: PySPH's geometry (Martin & Moyce n^2 = 2).
DAM_BREAK = {"width": 1.0, "height": 2.0, "tank_length": 4.0, "tank_height": 4.0}
#: Simulated time of each dam break and its frames: 31 frames of 4 samples
#: each put the front's samples every 0.005 s, as the study always had them.
DAM_BREAK_T_END, DAM_BREAK_FRAMES = 0.62, 31
#: Lobovsky's first impact: the spacings as H / dx, and the end in T = t sqrt(g/H).
LOBOVSKY_H_OVER_DX, LOBOVSKY_T_END = (20, 30, 45), 3.2
#: The chart's panels: each case and its title.
CASES = {"dam_break": "Dam break: surge front vs Martin & Moyce (T + 0.175)", "taylor_green": "Taylor-Green Re = 100: decay rate",
         "lobovsky": "Lobovsky H = 300 mm: first-impact peaks, sensors 1-3, vs median"}
#: Ten frames of 4 samples to T_END: the kinetic energy at the 41 times the
#: validation's decay() fits (taylor_green.DECAY_SAMPLES).
TGV_FRAMES = 10


def study(case: str, points: list[dict], t_end: float, n_frames: int, where: Path) -> list[dict]:
    """The rows of a sweep of ``points`` of ``case`` on the sweep engine (a
    LocalCluster), in the order given: one run at a time on 2 threads, so
    that the wall times are those of a run alone on this machine. Re-running
    reuses the runs complete in ``where``."""
    from sphflow import sweep
    from sphflow.studies.engine import available_cores

    threads = min(2, available_cores())
    result = sweep(case, points=points, t_end=t_end, n_frames=n_frames, out_dir=where, workers=1, threads_per_run=threads,
                   progress=False)
    return result.rows


def point_of(row: dict, error_name: str, **keys) -> dict:
    """A row of the sweep as a point of this study's JSON."""
    status = row["status"] if row["status"] != "diverged" else f"diverged: {row['error']}"
    error = row["errors"].get(error_name) if row["status"] == "completed" else None
    return {**keys, "n_particles": row["n_particles"], "n_steps": row["n_steps"], "error": error, "wall_s": row["wall_s"],
            "status": status}


def dam_break_points(dx_values, variants: dict, where: Path) -> dict:
    points = [{"dx": dx, **DAM_BREAK, **options} for options in variants.values() for dx in dx_values]
    rows = iter(study("dam-break", points, DAM_BREAK_T_END, DAM_BREAK_FRAMES, where))
    return {name: [point_of(next(rows), "front_deviation", dx=dx) for dx in dx_values] for name in variants}


def tgv_points(n_values, variants: dict, where: Path) -> dict:
    from sphflow.scenarios.taylor_green import T_END

    points = [{"n": n, **options} for options in variants.values() for n in n_values]
    rows = iter(study("taylor-green", points, T_END, TGV_FRAMES, where))
    return {name: [point_of(next(rows), "decay_rate", n=n) for n in n_values] for name in variants}


def lobovsky_points(h_over_dx_values) -> dict:
    """The Lobovsky variants (its validation's VARIANTS) at each H / dx, one
    run at a time on 2 threads; the sensors sample every step in Python, so
    the wall time is the step loop's alone. A run that diverges before the
    first impact is a point without an error."""
    from sphflow.scenarios.lobovsky.reference import HEIGHT
    from sphflow.scenarios.lobovsky.validation import VARIANTS, run_one
    from sphflow.studies.engine import available_cores

    threads = min(2, available_cores())
    points: dict = {}
    for name, settings in VARIANTS:
        points[f"sphflow {name}"] = []
        for ratio in h_over_dx_values:
            r = run_one(HEIGHT / ratio, LOBOVSKY_T_END, settings, threads=threads)
            diverged = r["rec"]["diverged"]
            peaks = r["cmp"]["peaks"].values()
            error = None if diverged else r["cmp"]["peak_error"]
            points[f"sphflow {name}"].append({"h_over_dx": ratio, "n_particles": r["n"], "n_steps": r["steps"], "error": error,
                                              "wall_s": r["loop_s"], "status": f"diverged: {diverged}" if diverged else "completed",
                                              "peaks": [p["value"] for p in peaks]})
    return points


def pareto(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Points not beaten in both wall time and error, sorted by wall time."""
    front, best = [], float("inf")
    for w, e in sorted(points):
        if e < best:
            front.append((w, e))
            best = e
    return front


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer resolutions (a few minutes)")
    parser.add_argument("--no-pysph", action="store_true", help="skip PySPH")
    parser.add_argument("--chart-only", action="store_true", help="redraw the chart from the committed JSON")
    parser.add_argument("--smoke", action="store_true", help="the whole path at a tiny size, into a temporary directory (seconds)")
    parser.add_argument("--sweeps", type=Path, help="keep the studies' run directories here; a second call reuses the complete "
                                                    "runs (their wall times too) (default: a temporary directory)")
    args = parser.parse_args()
    if args.chart_only:
        chart(json.loads((RESULTS / "speed_accuracy.json").read_text()), RESULTS / "speed_accuracy.png")
        return 0
    dam_dx = (0.05, 0.04, 0.025) if args.quick else (0.05, 0.04, 0.03, 0.02, 0.0125)
    tgv_n = (25, 50) if args.quick else (25, 50, 100)
    lobovsky_ratios = LOBOVSKY_H_OVER_DX[:2] if args.quick else LOBOVSKY_H_OVER_DX
    out, where = RESULTS, None
    if args.smoke:
        where = out = smoke.directory("speed_accuracy")
        dam_dx, tgv_n, lobovsky_ratios = (0.1, 0.0625), (10, 12), (8, 10)
    # The runs go through the sweep engine (sphflow.sweep): the bench's own
    # study is a user's study. Its run directories are temporary unless --sweeps.
    with tempfile.TemporaryDirectory(prefix="speed_accuracy-") as tmp:
        sweeps = args.sweeps or (where or Path(tmp))
        results: dict = {"dam_break": dam_break_points(dam_dx, DAM_BREAK_VARIANTS, sweeps / "dam_break"),
                         "taylor_green": tgv_points(tgv_n, TGV_VARIANTS, sweeps / "taylor_green"),
                         "lobovsky": lobovsky_points(lobovsky_ratios)}
    for name, points in results["dam_break"].items():
        for r in points:
            print(f"speed_accuracy: dam break {name}, dx = {r['dx']}: error {r['error']}, {r['wall_s']:.1f} s ({r['status']})", flush=True)
    for name, points in results["taylor_green"].items():
        for r in points:
            print(f"speed_accuracy: Taylor-Green {name}, {r['n']}^2: error {r['error']}, {r['wall_s']:.1f} s ({r['status']})", flush=True)
    for name, points in results["lobovsky"].items():
        for r in points:
            print(f"speed_accuracy: Lobovsky {name}, H/dx = {r['h_over_dx']}: error {r['error']}, {r['wall_s']:.1f} s ({r['status']})",
                  flush=True)
    python = None
    if not args.no_pysph:
        import peers

        python = peers.pysph_python() if args.smoke else peers.install_pysph()
        if python is None:
            print(f"speed_accuracy --smoke: PySPH is not installed in {peers.PYSPH_VENV}: its points are skipped", flush=True)
    if python is not None:
        results["dam_break"]["PySPH WCSPH"] = []
        for dx in dam_dx:
            try:
                r = peers.run_pysph(python, dx, 0.62, 2, f"sa_dx{dx:g}", work=where or peers.PEERS)
                front = peers.pysph_front_deviation(r)
                point = {"dx": dx, "n_particles": r["n_particles"], "n_steps": r["n_steps"], "error": front["shifted"]["max_abs"],
                         "wall_s": r["loop_wall_s"], "status": r["status"]}
            except Exception as err:  # a failed peer run is a data point, not a crash of the benchmark
                point = {"dx": dx, "error": None, "wall_s": None, "status": f"failed: {err}"}
            results["dam_break"]["PySPH WCSPH"].append(point)
            print(f"speed_accuracy: dam break PySPH, dx = {dx}: error {point['error']}, {point['wall_s']} s ({point['status']})", flush=True)

    results["machine"] = describe()
    results["date"] = time.strftime("%Y-%m-%d")
    results["threads"] = 2
    out.mkdir(exist_ok=True)
    (out / "speed_accuracy.json").write_text(json.dumps(results, indent=2) + "\n")
    chart(results, out / "speed_accuracy.png")
    if where is not None:
        check_smoke(where, {"dam_break": len(dam_dx), "taylor_green": len(tgv_n), "lobovsky": len(lobovsky_ratios)},
                    pysph=python is not None)
    return 0


def check_smoke(where: Path, n_points: dict[str, int], pysph: bool) -> None:
    from sphflow.scenarios.lobovsky.validation import VARIANTS

    name = "speed_accuracy"
    data = smoke.load_json(where / "speed_accuracy.json", ["machine.cpu", "date", "threads", *CASES], name, where)
    expected = {"dam_break": [*DAM_BREAK_VARIANTS, *(["PySPH WCSPH"] if pysph else [])], "taylor_green": list(TGV_VARIANTS),
                "lobovsky": [f"sphflow {variant}" for variant, _ in VARIANTS]}
    for case, names in expected.items():
        if sorted(data[case]) != sorted(names):
            smoke.fail(name, f"{case} variants {sorted(data[case])}, expected {sorted(names)}", where)
        for variant, points in data[case].items():
            if len(points) != n_points[case]:
                smoke.fail(name, f"{case}, {variant}: {len(points)} points", where)
            for point in points:
                smoke.field(point, "status", name, where)
                if point["status"] == "completed":
                    smoke.number(point, "wall_s", name, where)
                    smoke.number(point, "error", name, where, positive=False)
        if not any(p["status"] == "completed" for points in data[case].values() for p in points):
            smoke.fail(name, f"{case}: no run completed at the smoke size", where)
    smoke.check_png(where / "speed_accuracy.png", name, where)
    smoke.passed(name, where, [where / "speed_accuracy.json", where / "speed_accuracy.png"])


def chart(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    cases = [case for case in CASES if case in results]
    fig, axes = plt.subplots(1, len(cases), figsize=(6 * len(cases), 4.8), dpi=110)
    for ax, case in zip(axes, cases):
        all_points = []
        palette = COLOURS if case != "lobovsky" else {name: f"C{k}" for k, name in enumerate(results[case])}
        for name, runs in results[case].items():
            pts = [(r["wall_s"], r["error"]) for r in runs if r["error"] is not None and r["wall_s"]]
            if not pts:
                continue
            style = "s--" if name.startswith("PySPH") else "o-"
            color = "C7" if name.startswith("PySPH") else palette.get(name, "C8")
            ax.loglog(*zip(*pts), style, color=color, ms=5, label=name)
            all_points += pts
        front = pareto(all_points)
        ax.loglog(*zip(*front), "-", color="k", lw=2.5, alpha=0.25, label="Pareto front")
        ax.set_xlabel("wall time of the step loop [s] (2 threads)")
        ax.set_ylabel("relative error")
        ax.set_title(CASES[case], fontsize=10)
        ax.grid(alpha=0.3, which="both")
        # Labels on the decades only: a panel spanning less than one would crowd its minor ticks.
        ax.xaxis.set_minor_formatter(NullFormatter())
        # Lobovsky's cheap runs are its worst: its lower left stays empty.
        ax.legend(fontsize=6.5, loc="lower left" if case == "lobovsky" else "best", framealpha=0.6)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
