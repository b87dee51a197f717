"""SPHERIC Test 2's validation rows: the MARIN dam break onto a box
(Kleefsman et al. 2005, J. Comput. Phys. 206:363-393) against the
experiment's record (sphflow/data/spheric_test2_*.csv, from refdata).

Compared, with the same definitions on the simulation and the measurement:

- the water levels H1-H4 (kernel-sum level gauges, docs/probes.md): RMS of
  h - h_exp over the record and over the first impact (t <= 1 s: the front
  reaches the box, runs up its face and over it to H1);
- the front's arrival at the box: the first time P1 (2.1 cm above the
  floor on the box's front face) reaches 500 Pa (ten times the
  experiment's baseline noise of +-50 Pa);
- the first impact's peak at P1 and P3 (t <= 0.6 s; the measured peaks are
  at 0.415 and 0.459 s), the simulation averaged over the experiment's
  1 ms samples, against the 1 kHz record;
- the RMS of p - p_exp at P1-P8 on the 10 ms means over t = 0.6 s to the
  run's end (the water piled against the box, and the return flow over its
  top), and the same over the impact, t = 0.35-0.6 s, where it is reported.

The bounds and why they are physical are next to each constant below;
docs/validation/spheric_test2.md gives the numbers and the commands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Optional

import numpy as np
from numpy.typing import NDArray

from ..validation.common import pyplot, stopwatch
from ..validation.result import CaseResult
from .lobovsky.observables import first_crossing
from .spheric_test2 import GAUGES, SENSORS, level_probe, pressure_probe, spheric_test2

REFERENCE = "Kleefsman et al. (2005), SPHERIC Test 2"

#: Depth of the water column [m].
DEPTH = 0.55

#: The arrival: P1 first reaching this pressure [Pa] (the experiment's
#: baseline noise is about +-50 Pa; refdata's header gives its first
#: exceedance of 500 Pa, 0.393 s).
ARRIVAL_LEVEL = 500.0

#: The first impact on the front face ends before this time [s] (measured
#: peaks: P1 0.415 s, P2 0.426 s, P3 0.459 s, P4 0.455 s).
FIRST_IMPACT_END = 0.6
#: The impact's window for the pressure RMS [s]: from just before the
#: arrival to FIRST_IMPACT_END.
IMPACT_WINDOW = (0.35, FIRST_IMPACT_END)
#: The levels' first-impact window ends here [s]: by 1 s the front has run
#: up the box and past it to H1 (x = 0.496 m; wet from 0.92 s).
LEVEL_IMPACT_END = 1.0

#: The experiment's pressure sampling interval [s] (1 kHz); the simulation's
#: every-step record is averaged over it before its peak is taken, so that
#: both peaks are of the same bandwidth.
SAMPLE_S = 1e-3
#: The 10 ms means of the reference file [s].
BLOCK_S = 0.01
#: The level gauges' sampling rate [Hz] (the 10 ms file's interval).
LEVEL_HZ = 100.0



def peak_ratio_band() -> tuple[float, float]:
    """The band a first-impact peak over a measured one may lie in. Impact
    peaks of repeated dam breaks scatter: over 100 repetitions, Lobovsky et
    al. (2014, Table 2; sphflow's data) find sensor 1's first peak between
    its 2.5th and 97.5th percentiles, 0.82 and 1.43 times the median.
    Kleefsman's record is one such event, and so is a simulation: the ratio
    of two draws lies within lo/hi to hi/lo (0.57 to 1.75)."""
    from .lobovsky.reference import peak_pressures

    s = peak_pressures()[1]
    lo, hi = s["p2.5"] / s["median"], s["p97.5"] / s["median"]
    return lo / hi, hi / lo

#: The water levels' RMS error bound, as a fraction of the column's depth:
#: Lobovsky's gauges' bound (issue #13: RMS <= 5% of H) on this case's H.
LEVEL_RMS_MAX = 0.05


def _columns(name: str) -> dict[str, NDArray[np.float64]]:
    text = resources.files("sphflow").joinpath("data", name).read_text(encoding="utf-8")
    lines = [line for line in text.splitlines() if line.strip() and not line.startswith("#")]
    names = lines[0].split(",")
    data = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    return {n: data[:, k] for k, n in enumerate(names)}


def reference_10ms() -> dict[str, NDArray[np.float64]]:
    """The experiment's 10 ms means: t [s]; h_x0496 ... h_x2638 [m] (named by
    the gauge's x, H1-H4); P1-P8 [Pa]."""
    return _columns("spheric_test2_heights_pressures_10ms.csv")


def reference_1khz() -> dict[str, NDArray[np.float64]]:
    """The experiment's 1 kHz pressures for t <= 2 s: t [s]; P1-P5, P7 [Pa]."""
    return _columns("spheric_test2_pressure_1kHz.csv")


def level_column(x: float) -> str:
    """The reference file's column of the gauge at x [m]."""
    return f"h_x{round(x * 1000):04d}"


@dataclass
class Record:
    """A run's probes: pressures ``p`` (S, 8) [Pa] at P1-P8 every step at
    times ``t_p`` (S,) [s]; levels ``h`` (L, 4) [m] at H1-H4 at ``t_h`` (L,);
    ``t_planned`` [s] the end it was run to; ``diverged``: the
    DivergenceError's message if it stopped before."""

    t_p: NDArray[np.float64]
    p: NDArray[np.float64]
    t_h: NDArray[np.float64]
    h: NDArray[np.float64]
    dx: float
    h_smooth: float
    n_particles: int
    n_steps: int
    wall_s: float
    settings: dict[str, Any]
    t_planned: float
    diverged: str = ""


#: A long run saves its record this often [s of simulated time] (record's ``checkpoint``).
SAVE_EVERY = 0.1


def record(dx: float, t_end: float, checkpoint: Optional[Path] = None, *, threads: Optional[int] = None, **settings: Any) -> Record:
    """Run the case at spacing ``dx`` [m] to ``t_end`` [s] with the probes
    sampled live inside the core's step loop, on ``threads`` core threads
    (default all; the record does not depend on it); with ``checkpoint`` (a
    .npz path) the record so far is saved every SAVE_EVERY of simulated
    time. A run that diverges returns its record up to there, the error in
    ``diverged``."""
    from ..simulation import DivergenceError

    # mDBC unless asked otherwise: under DBC the fluid keeps about 1.3 dx off
    # the box and P1, P3 and P4 read dry (the full report runs both). No
    # tension at the free surface: with it, the mDBC run's sheets and
    # splashes ring on the box and the run diverges at t = 0.47 s
    # (docs/validation/spheric_test2.md).
    settings.setdefault("wall_model", "mdbc")
    settings.setdefault("tension", "bulk")
    scene = spheric_test2(dx=dx, **settings)
    sim = scene.simulation(threads=threads)
    pressures, levels = pressure_probe(scene, rate=math.inf), level_probe(scene, rate=LEVEL_HZ)
    pressures.attach(sim)
    levels.attach(sim)
    diverged = ""

    def snapshot(wall: float) -> Record:
        pressures.collect()
        levels.collect()
        t_p, p = pressures.table()
        t_h, h = levels.table()
        return Record(t_p, p, t_h, h, dx, scene.config.h, len(scene.positions), sim.n_steps, wall, settings, t_end, diverged)

    with stopwatch() as elapsed:
        while sim.time < t_end:
            try:
                # Pauses leave the steps as they are (Simulation.advance_to).
                sim.advance_to(t_end, pause_at=min(t_end, sim.time + SAVE_EVERY))
            except DivergenceError as err:
                diverged = str(err)
                break
            if checkpoint is not None:
                save(snapshot(elapsed()), checkpoint)
        rec = snapshot(elapsed())
    return rec


def save(rec: Record, path: Path) -> None:
    """The record as .npz (:func:`load` reads it back): a long run's data outlive its report."""
    import json

    meta = dict(dx=rec.dx, h_smooth=rec.h_smooth, n_particles=rec.n_particles, n_steps=rec.n_steps, wall_s=rec.wall_s,
                settings=rec.settings, t_planned=rec.t_planned, diverged=rec.diverged)
    np.savez_compressed(path, t_p=rec.t_p, p=rec.p, t_h=rec.t_h, h=rec.h, meta=json.dumps(meta))


def load(path: Path) -> Record:
    import json

    z = np.load(path)
    m = json.loads(str(z["meta"]))
    return Record(z["t_p"], z["p"], z["t_h"], z["h"], m["dx"], m["h_smooth"], m["n_particles"], m["n_steps"], m["wall_s"],
                  m["settings"], m["t_planned"], m["diverged"])


def block_means(t: NDArray[np.float64], v: NDArray[np.float64], centres: NDArray[np.float64], width: float) -> NDArray[np.float64]:
    """Means of the samples v (S, ...) at times t (S,) over [c - w/2, c + w/2)
    for each centre c (B,); NaN where a block holds no sample."""
    # The last block starting at or before each sample (centres ascending), if the sample lies within it.
    block = np.searchsorted(centres - 0.5 * width, t, side="right") - 1
    keep = (block >= 0) & (t < centres[np.clip(block, 0, None)] + 0.5 * width)
    v2 = v.reshape(len(t), -1)[keep]
    counts = np.bincount(block[keep], minlength=len(centres)).astype(float)
    sums = np.stack([np.bincount(block[keep], weights=v2[:, k], minlength=len(centres)) for k in range(v2.shape[1])], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = sums / counts[:, None]
    return out.reshape((len(centres),) + v.shape[1:])


def front_speed() -> float:
    """The front's mean speed between H3 (x = 1.488 m) and the box's face
    (x = 0.8245 m) in the experiment [m/s]: the distance over the time from
    H3's wetting (level above 1 cm) to P1's arrival."""
    ref, fast = reference_10ms(), reference_1khz()
    x_h3 = dict(GAUGES)["H3"]
    wet = first_crossing(ref["t"], ref[level_column(x_h3)], 0.01)
    arrival = first_crossing(fast["t"], fast["P1"], ARRIVAL_LEVEL)
    return (x_h3 - SENSORS[0][1][0]) / (arrival - wet)


def arrival_tolerance(h: float) -> float:
    """How far the simulated arrival may be off [s]: a probe reads the fluid
    within the kernel's support (2 h), which the front crosses in 2 h / u at
    its measured speed u (the 1 ms sampling adds less)."""
    return 2.0 * h / front_speed() + SAMPLE_S


def compare(rec: Record) -> dict[str, Any]:
    """Every observable of the module doc, against the experiment."""
    ref, fast = reference_10ms(), reference_1khz()
    t_end = float(rec.t_p[-1])
    out: dict[str, Any] = {"t_end": t_end, "t_planned": rec.t_planned}
    # Levels: the simulation's 100 Hz samples at the reference's times.
    use = ref["t"] <= min(t_end, float(rec.t_h[-1]))
    first = use & (ref["t"] <= LEVEL_IMPACT_END)
    levels: dict[str, dict[str, float]] = {}
    for k, (name, x) in enumerate(GAUGES):
        h = np.interp(ref["t"], rec.t_h, rec.h[:, k])
        err = h - ref[level_column(x)]
        levels[name] = {"rms": float(np.sqrt(np.mean(err[use] ** 2))), "rms_impact": float(np.sqrt(np.mean(err[first] ** 2)))}
    out["levels"] = levels
    # The arrival at P1 (every-step record against the 1 kHz one).
    out["arrival"] = {"value": first_crossing(rec.t_p, rec.p[:, 0], ARRIVAL_LEVEL),
                      "experiment": first_crossing(fast["t"], fast["P1"], ARRIVAL_LEVEL)}
    out["arrival"]["error"] = out["arrival"]["value"] - out["arrival"]["experiment"]
    out["arrival"]["tolerance"] = arrival_tolerance(rec.h_smooth)
    # How often P1-P4 read wet (non-zero) from the arrival on: the measured ones stay submerged.
    after = rec.t_p > out["arrival"]["value"] + 0.02 if np.isfinite(out["arrival"]["value"]) else np.zeros(len(rec.t_p), bool)
    out["wet_after_arrival"] = {name: float(np.mean(rec.p[after, k] != 0)) if after.any() else 0.0
                                for k, (name, _, _) in enumerate(SENSORS[:4])}
    # The first impact's peaks: the simulation's 1 ms means against the 1 kHz samples.
    centres = np.arange(0.5 * SAMPLE_S, min(t_end, FIRST_IMPACT_END), SAMPLE_S)
    p_ms = block_means(rec.t_p, rec.p, centres, SAMPLE_S)
    peaks = {}
    for k, (name, _, _) in enumerate(SENSORS):
        if name not in ("P1", "P3"):
            continue
        window = fast["t"] <= FIRST_IMPACT_END
        measured = float(np.max(fast[name][window]))
        value = float(np.nanmax(p_ms[:, k]))
        peaks[name] = {"value": value, "experiment": measured, "ratio": value / measured,
                       "t": float(centres[np.nanargmax(p_ms[:, k])]), "t_experiment": float(fast["t"][window][np.argmax(fast[name][window])])}
    out["peaks"] = peaks
    # Pressure RMS on the 10 ms means.
    p_10 = block_means(rec.t_p, rec.p, ref["t"], BLOCK_S)
    rms: dict[str, dict[str, float]] = {}
    late = (ref["t"] >= FIRST_IMPACT_END) & (ref["t"] + 0.5 * BLOCK_S <= t_end)
    impact = (ref["t"] >= IMPACT_WINDOW[0]) & (ref["t"] < IMPACT_WINDOW[1]) & (ref["t"] + 0.5 * BLOCK_S <= t_end)
    for k, (name, _, _) in enumerate(SENSORS):
        err = p_10[:, k] - ref[name]
        rms[name] = {"late": float(np.sqrt(np.nanmean(err[late] ** 2))) if late.any() else float("nan"),
                     "late_experiment": float(np.sqrt(np.mean(ref[name][late] ** 2))) if late.any() else float("nan"),
                     "impact": float(np.sqrt(np.nanmean(err[impact] ** 2))) if impact.any() else float("nan"),
                     "impact_experiment": float(np.sqrt(np.mean(ref[name][impact] ** 2))) if impact.any() else float("nan")}
    out["pressure_rms"] = rms
    out["p_10ms"] = p_10
    return out


#: (dx [m], t_end [s]) of the quick (CI) run, to just past the front's arrival at the box,
#: and of the full report's, over the 1 kHz record's 2 s (the top sensors
#: P5-P8 wet from about 1.1 s, when the wave reflected off the tank's end
#: wall runs back over the box). Each spacing makes the column's depth a
#: whole number of spacings (the lattice's top layer then lies at the
#: experiment's 0.55 m).
QUICK = (DEPTH / 11, 0.5)
FULL = (DEPTH / 14, 2.0)
#: The full report also runs DBC walls at FULL's spacing to this time [s],
#: beside the first COMPARE_END of the mDBC run.
COMPARE_END = 0.6


#: The rows the quick (CI) size bounds: the bulk motions H/dx = 11 resolves
#: (the front's arrival at the box, the reservoir draining at H4 and the
#: front passing H3); the rest is reported there.
QUICK_BOUNDED = frozenset({"run", "arrival", "level H3", "level H4"})
#: The full report bounds every row that has a bound.
FULL_BOUNDED = frozenset({"run", "arrival", "peaks"} | {f"level {name}" for name, _ in GAUGES})


def _rows(case: str, rec: Record, c: dict[str, Any], bounded: frozenset, chart: Optional[str]) -> list[CaseResult]:
    res = f"dx = {rec.dx:g} m (H/dx = {DEPTH / rec.dx:.1f}), {rec.n_particles} particles, t <= {c['t_end']:.2g} s, {rec.n_steps} steps"
    wall = rec.wall_s
    rows: list[CaseResult] = []

    def row(reference: str, metric: str, value: float, bound: Optional[float], kind: str = "max",
            details: Optional[dict[str, Any]] = None) -> None:
        kind = kind if bound is not None else "info"
        rows.append(CaseResult(case, reference, metric, value, bound, res, wall, kind=kind, chart=chart, details=dict(details or {})))

    t_reached = float(rec.t_p[-1]) if len(rec.t_p) else 0.0
    row("the run", "simulated time reached [s]" + (" (diverged: see the note)" if rec.diverged else ""), t_reached,
        c["t_planned"] if "run" in bounded else None, kind="min", details={"note": rec.diverged} if rec.diverged else None)
    for name, x in GAUGES:
        lv = c["levels"][name]
        level_bound = LEVEL_RMS_MAX * DEPTH if f"level {name}" in bounded else None
        row(REFERENCE + ", wave gauges", f"RMS h - h_exp at {name} (x = {x} m), t <= {c['t_end']:.2g} s [m]", lv["rms"], level_bound)
        if c["t_end"] > LEVEL_IMPACT_END:
            row(REFERENCE + ", wave gauges", f"RMS h - h_exp at {name}, first impact t <= {LEVEL_IMPACT_END:g} s [m]", lv["rms_impact"],
                level_bound)
    a = c["arrival"]
    row(REFERENCE + ", 1 kHz pressures", f"|arrival - t_exp| at P1 (p = {ARRIVAL_LEVEL:g} Pa) [s]", abs(a["error"]),
        a["tolerance"] if "arrival" in bounded else None, details=a)
    for name, wet in c["wet_after_arrival"].items():
        row(REFERENCE, f"share of samples {name} reads wet from the arrival on (measured: submerged)", wet, None)
    for name, pk in c["peaks"].items():
        lo, hi = peak_ratio_band()
        row(REFERENCE + ", 1 kHz pressures", f"{name} first-impact peak / measured ({pk['experiment']:.0f} Pa), <= upper", pk["ratio"],
            hi if "peaks" in bounded else None, details=pk)
        row(REFERENCE + ", 1 kHz pressures", f"{name} first-impact peak / measured, >= lower", pk["ratio"], lo if "peaks" in bounded else None,
            kind="min", details=pk)
    for name, r in c["pressure_rms"].items():
        if not np.isfinite(r["late"]):
            continue  # the run ends before the window
        row(REFERENCE + ", 10 ms means", f"RMS p - p_exp at {name}, t = {FIRST_IMPACT_END:g}-{c['t_end']:.2g} s [Pa] "
            f"(experiment's RMS {r['late_experiment']:.0f})", r["late"], None, details=r)
    for name in ("P1", "P3"):
        r = c["pressure_rms"][name]
        row(REFERENCE + ", 10 ms means", f"RMS p - p_exp at {name}, impact t = {IMPACT_WINDOW[0]:g}-{IMPACT_WINDOW[1]:g} s [Pa] "
            f"(experiment's RMS {r['impact_experiment']:.0f})", r["impact"], None, details=r)
    row("cost", "particle-steps per second", rec.n_particles * rec.n_steps / wall, None)
    return rows


def truncated(rec: Record, t_end: float) -> Record:
    """The record up to ``t_end`` [s] (the steps of a longer run are those of
    a run to t_end but for the last one's landing: Simulation.advance_to)."""
    keep_p, keep_h = rec.t_p <= t_end + 1e-12, rec.t_h <= t_end + 1e-12
    steps = int(np.count_nonzero(keep_p))  # the pressures are sampled every step
    return Record(rec.t_p[keep_p], rec.p[keep_p], rec.t_h[keep_h], rec.h[keep_h], rec.dx, rec.h_smooth, rec.n_particles, steps,
                  rec.wall_s * steps / max(len(rec.t_p), 1), rec.settings, t_end, "")


def record_run(*, dx: float, t_end: float, settings: dict[str, Any], threads: Optional[int] = None, run_dir: Path) -> dict[str, Any]:
    """:func:`record` as one task on the sweep engine: the record (its fields
    by name), checkpointed to ``run_dir``/record.npz as it goes."""
    from dataclasses import asdict

    return asdict(record(dx, t_end, checkpoint=Path(run_dir) / "record.npz", threads=threads, **settings))


def run(out: Path, quick: bool, *, scheduler: Optional[str] = None, threads_per_run: Optional[int] = None) -> list[CaseResult]:
    """The group's rows: the default (mDBC) at the quick or the full
    resolution, bounded; in the full report also DBC walls at the same
    spacing to COMPARE_END beside the mDBC run's first COMPARE_END,
    reported (the wall model's measurement). Each run is one task on the
    sweep engine (``scheduler``, ``threads_per_run``: a shared cluster's,
    sphflow.validation.tasks); its record is kept as spheric_test2_*.npz in
    ``out`` (:func:`rows_from` reads them again)."""
    from ..studies.calls import Call
    from ..validation.tasks import run_tasks

    out = Path(out)
    dx, t_end = QUICK if quick else FULL
    calls = [Call(record_run, {"dx": dx, "t_end": t_end, "settings": {}}, "mdbc")]
    if not quick:
        calls.append(Call(record_run, {"dx": dx, "t_end": COMPARE_END, "settings": {"wall_model": "dbc"}}, "dbc"))
    records = [Record(**r) for r in run_tasks("spheric_test2", out, calls, scheduler=scheduler, threads_per_run=threads_per_run)]
    for rec in records:
        save(rec, out / f"spheric_test2_{rec.settings['wall_model']}_dx{dx:.4g}.npz")
    return rows_from(out, records[0], records[1] if len(records) > 1 else None, QUICK_BOUNDED if quick else FULL_BOUNDED)


def rows_from(out: Path, rec: Record, dbc: Optional[Record] = None, bounded: frozenset = FULL_BOUNDED) -> list[CaseResult]:
    """The rows and the chart (``out``/spheric_test2.png) of an mDBC record
    (``bounded``: which of its rows carry their bound) and, if given, a DBC
    one beside its first COMPARE_END (reported)."""
    c = compare(rec)
    rows = _rows("SPHERIC Test 2 (mdbc)", rec, c, bounded=bounded, chart="spheric_test2.png")
    runs = {f"mdbc, dx = {rec.dx:.4g} m": (rec, c)}
    if dbc is not None:
        c_dbc = compare(dbc)
        mdbc = truncated(rec, float(dbc.t_p[-1]))
        t = f"t <= {dbc.t_p[-1]:.2g} s"
        rows += _rows(f"SPHERIC Test 2 (mdbc, {t})", mdbc, compare(mdbc), bounded=frozenset(), chart="spheric_test2.png")
        rows += _rows(f"SPHERIC Test 2 (dbc, {t})", dbc, c_dbc, bounded=frozenset(), chart="spheric_test2.png")
        runs[f"dbc, dx = {dbc.dx:.4g} m"] = (dbc, c_dbc)
    chart(Path(out) / "spheric_test2.png", runs)
    return rows


def chart(path: Path, runs: dict[str, tuple[Record, dict[str, Any]]]) -> None:
    """Levels H1-H4 and pressures P1, P3, P5, P7 of each run against the experiment."""
    ref, fast = reference_10ms(), reference_1khz()
    t_end = max(float(r.t_p[-1]) for r, _ in runs.values())
    plt = pyplot()
    fig, axes = plt.subplots(3, 4, figsize=(16, 10), dpi=100)
    for ax, (name, x) in zip(axes[0], GAUGES):
        ax.plot(ref["t"], ref[level_column(x)], "k-", lw=1.2, label="experiment")
        for i, (label, (r, _)) in enumerate(runs.items()):
            ax.plot(r.t_h, r.h[:, [g for g, _ in GAUGES].index(name)], color=f"C{i}", lw=0.9, label=label)
        ax.set_title(f"{name}, x = {x} m")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("water level [m]")
        ax.set_xlim(0, t_end)
    axes[0, 0].legend(fontsize=7)
    for ax, name in zip(axes[1], ("P1", "P3", "P5", "P7")):
        k = [s for s, _, _ in SENSORS].index(name)
        ax.plot(ref["t"], ref[name] / 1e3, "k-", lw=1.2, label="experiment, 10 ms means")
        for i, (label, (r, c)) in enumerate(runs.items()):
            ax.plot(ref["t"], c["p_10ms"][:, k] / 1e3, color=f"C{i}", lw=0.9, label=label)
        ax.set_title(f"{name} (10 ms means)")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("pressure [kPa]")
        ax.set_xlim(0, t_end)
    axes[1, 0].legend(fontsize=7)
    for ax, name in zip(axes[2], ("P1", "P2", "P3", "P4")):
        k = [s for s, _, _ in SENSORS].index(name)
        ax.plot(fast["t"], fast[name] / 1e3, "k-", lw=0.8, label="experiment, 1 kHz")
        for i, (label, (r, _)) in enumerate(runs.items()):
            centres = np.arange(0.5 * SAMPLE_S, float(r.t_p[-1]), SAMPLE_S)
            ax.plot(centres, block_means(r.t_p, r.p[:, k], centres, SAMPLE_S) / 1e3, color=f"C{i}", lw=0.7, label=label)
        ax.set_title(f"{name}, the first impact (1 ms)")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("pressure [kPa]")
        ax.set_xlim(0.3, 0.8)
    axes[2, 0].legend(fontsize=7)
    fig.suptitle("SPHERIC Test 2 (Kleefsman et al. 2005): water levels and box pressures against the experiment")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
