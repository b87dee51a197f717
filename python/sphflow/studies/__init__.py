"""Studies: parameter sweeps of any case on dask.distributed.

``sphflow.sweep(case, params={"dx": [0.04, 0.02], "alpha": [0.02, 0.1]}, out_dir=DIR)``
runs the cross product of the values (any parameter of the case's builder,
any model setting of the solver), each run one Dask task writing
``DIR/runs/KEY`` (KEY a hash of its settings), and writes ``sweep.csv``,
``sweep.json``, the charts and ``report.md`` into DIR. Re-running skips the
runs already complete there; a run that diverges is recorded as such; Ctrl-C
leaves DIR as it is, to resume. Runs that are not a case's ``sphflow run``
(a simulation stepped by hand, a property check) are calls of module-level
functions on the same engine: ``run_calls([Call("module:function", {...}),
...], DIR)`` (sphflow.studies.calls). A scene file studies itself:
``sphflow.sweep("SCENE.toml")`` runs the points of its [sweep] table
(names scene.KEY and solver.KEY; sphflow.scenes.sweep_table). See
docs/scaling.md for clusters.

(The package is called ``studies`` so that ``sphflow.sweep`` can be the
function.)
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

from .calls import Call, CallsResult, run_calls
from .engine import execute, local_cluster, local_layout
from .points import Point, cross_product, parse_param, plan, probes_name, resolve_case, sweepables
from .results import convergence, convergence_chart, speed_accuracy_chart, write_report, write_tables
from ..scenarios import Case

__all__ = ["SweepResult", "sweep", "parse_param", "sweepables", "local_layout", "local_cluster", "cross_product", "Call", "CallsResult",
           "run_calls"]


@dataclass
class SweepResult:
    """A finished (or interrupted) sweep: one row per point in plan order
    (see sweep.json for the fields), the summaries by key, the files written."""

    rows: list[dict[str, Any]]
    summaries: dict[str, dict[str, Any]]
    reused: int
    interrupted: bool
    files: list[Path]
    out_dir: Path

    def count(self, status: str) -> int:
        return sum(1 for r in self.rows if r["status"] == status)


def sweep(
    case: "Case | str | os.PathLike",
    params: Optional[Mapping[str, Sequence[Any]]] = None,
    *,
    points: Optional[Sequence[Mapping[str, Any]]] = None,
    repeat: Optional[int] = None,
    out_dir: "os.PathLike | str | None" = None,
    t_end: Optional[float] = None,
    n_frames: Optional[int] = None,
    scheduler: Optional[str] = None,
    workers: Optional[int] = None,
    threads_per_run: Optional[int] = None,
    progress: bool = True,
    probes: Any = None,
) -> SweepResult:
    """Run a study of ``case`` (a registry name or Case, or a scene file
    SCENE.toml) and write its results.

    params: {name: [values]}, the cross product of which is swept; or
    points: a list of {name: value} settings, run as given (not both). For a
        case the names are its builder's parameters and the solver's model
        settings (dx, alpha, ...); for a scene file, scene.KEY and
        solver.KEY (scene.dx, solver.alpha: docs/scene-file.md), and without
        either the file's [sweep] table gives them.
    repeat: runs of each point [-] (timings vary between them; results do
        not); default the [sweep] table's, else 1.
    out_dir: the study's directory; runs go to out_dir/runs/KEY; default
        runs/NAME-sweep (NAME the case, or the file's name without .toml).
    t_end: simulated time of each run [s] (default: the case's, or [scene] t_end).
    n_frames: frames each run writes after the first [-] (its probes sample
        4 per frame); default 50, or the file's [output] frames (or frame_dt).
    scheduler: address of a running Dask scheduler ("tcp://host:8786");
        default: the [sweep] table's, else a LocalCluster on this machine,
        closed at the end.
    workers, threads_per_run: the LocalCluster's workers and each run's core
        threads [-]; default (the [sweep] table's, else) one thread per run
        and a worker per core, never more workers x threads than cores. With
        a scheduler, threads_per_run (default 1) should match its workers'
        cores per task.
    progress: a progress bar over the runs.
    probes: more probes for every run, besides the case's: a module-level
        function scene -> list of probes (or its "module:function"), which
        each worker imports; their entries go to each run's summary.

    Raises ValueError (TypeError for a wrong type) naming what is wrong (an
    unknown name, a bad value, a bad layout) before anything runs,
    ConnectionError if the scheduler cannot be reached, and
    KeyboardInterrupt after writing the tables of what finished.
    """
    if params is not None and points is not None:
        raise ValueError("give the sweep either params (a cross product) or points (a list), not both")
    scene_file = None
    if _is_scene_file(case):
        from ..scenes.scene_file import load_scene_file
        from ..scenes.sweep_table import SweepTable, file_identity, resolve

        path = Path(case).resolve()  # type: ignore[arg-type]
        spec = load_scene_file(path)
        table = spec.sweep or SweepTable()
        params, points = resolve(points, params, spec.sweep, path)
        repeat = table.repeat if repeat is None else repeat
        scheduler = table.scheduler if scheduler is None else scheduler
        if scheduler is None:
            workers = table.workers if workers is None else workers
        threads_per_run = table.threads_per_run if threads_per_run is None else threads_per_run
        t_end = spec.t_end if t_end is None else t_end
        frame_dt = spec.frame_dt if n_frames is None else None
        n_frames = spec.n_frames if n_frames is None else n_frames
        scene_file = {"path": str(path), **file_identity(path), "frame_dt": frame_dt}
        name, subject = path.name, None
    else:
        subject = resolve_case(case)  # type: ignore[arg-type]
        if params is None and points is None:
            raise ValueError("give the sweep params (a cross product) or points (a list)")
        name = subject.name
        t_end = subject.t_end if t_end is None else t_end
        n_frames = 50 if n_frames is None else n_frames
    repeat = 1 if repeat is None else repeat
    grid = cross_product(params) if params is not None else [dict(p) for p in points]  # type: ignore[union-attr]
    if not (isinstance(t_end, (int, float)) and not isinstance(t_end, bool)):
        raise TypeError(f"t_end: expected a time in seconds, got {t_end!r}")
    t_end = float(t_end)
    planned = plan(subject, grid, repeat, t_end, n_frames, scene_file=scene_file, probes=probes_name(probes))
    swept = list(dict.fromkeys(s for settings in grid for s in settings))
    out = Path(out_dir) if out_dir is not None else Path("runs") / f"{Path(name).stem}-sweep"
    if scheduler is None:
        # Checked here, before a cluster starts: a bad layout is the caller's mistake.
        from .engine import available_cores

        local_layout(workers, threads_per_run, available_cores(), len(planned))
    (out / "runs").mkdir(parents=True, exist_ok=True)
    outcome = execute(planned, out / "runs", scheduler=scheduler, workers=workers, threads_per_run=threads_per_run, progress=progress)
    results = [outcome.results[p.key] for p in planned if p.key in outcome.results]
    rows = [r["row"] for r in results]
    meta = {"case": name, "t_end": t_end, "n_frames": n_frames, "repeat": repeat,
            "params": {s: list(_unique(g[s] for g in grid if s in g)) for s in swept},
            "reused": len(outcome.reused), "interrupted": outcome.interrupted,
            "threads_per_run": _threads(rows, threads_per_run), "scheduler": scheduler or "LocalCluster"}
    if scene_file is not None:
        meta["scene_file"] = {k: v for k, v in scene_file.items() if k != "frame_dt"}
    if probes is not None:
        meta["probes"] = planned[0].probes
    files = write_tables(out, rows, swept, meta)
    orders = convergence(rows, swept)
    title = f"{name}: " + ", ".join(swept)
    charts = [c for c in (convergence_chart(rows, swept, out / "convergence.png", title),
                          speed_accuracy_chart(rows, out / "speed_accuracy.png", title)) if c is not None]
    files += charts
    files.append(write_report(out, rows, swept, {**meta, "orders": orders}, charts, orders))
    result = SweepResult(rows, {p.key: outcome.results[p.key]["summary"] for p in planned if p.key in outcome.results},
                         len(outcome.reused), outcome.interrupted, files, out)
    if outcome.interrupted:
        raise KeyboardInterrupt(f"sweep interrupted: {len(rows)} of {len(planned)} runs complete in {out}; run it again to resume")
    return result


def _is_scene_file(case: Any) -> bool:
    return isinstance(case, (str, os.PathLike)) and not isinstance(case, Case) and str(case).lower().endswith(".toml")


def _unique(values: Any) -> list[Any]:
    """The values in first-seen order, once each (lists and tables, which a scene file's values may be, too)."""
    out: list[Any] = []
    for v in values:
        if v not in out:
            out.append(v)
    return out


def _threads(rows: Sequence[dict[str, Any]], asked: Optional[int]) -> Any:
    seen = sorted({r["threads"] for r in rows if r.get("threads") is not None})
    return seen[0] if len(seen) == 1 else (seen or asked or 1)
