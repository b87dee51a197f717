"""One run of a study, as one Dask task: it builds the case's scene, runs it
into its own directory and returns its row and its summary.

The task is a plain module-level function of plain data (the point as a
dict, the directory as a string), so that any worker that can import
sphflow runs it, whether the sweep started the worker or found it.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import socket
import time
import warnings
from pathlib import Path
from typing import Any, Optional, Sequence

from ..io import write_json
from ..runner import run
from ..scenarios import REGISTRY
from ..simulation import DivergenceError

#: Written last, atomically, by a run that finished (completed, diverged, or
#: refused by the builder): its presence is what makes a run complete.
RESULT = "result.json"

#: Scalars of a run's summary copied into its row.
SUMMARY_FIELDS = ("n_particles", "n_fluid", "n_steps", "t_end", "wall_s", "particle_steps_per_s", "dt_min", "dt_max",
                  "max_density_deviation")


def read_result(run_dir: Path) -> Optional[dict[str, Any]]:
    """The result of a complete run in ``run_dir``, or None (absent or unreadable:
    a run that never finished)."""
    try:
        return json.loads((Path(run_dir) / RESULT).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def start_run_dir(run_dir: Path, record: str, contents: dict[str, Any]) -> Optional[dict[str, Any]]:
    """The result of a run already complete in ``run_dir``, or None after
    making it afresh (cleared of what an attempt that did not finish left)
    with ``contents`` written to its file ``record``, what the run is."""
    done = read_result(run_dir)
    if done is not None:
        return done
    if run_dir.exists():
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True)
    write_json(run_dir / record, contents)
    return None


def _finite(value: Any) -> Any:
    return None if isinstance(value, float) and not math.isfinite(value) else value


def make_row(point: dict[str, Any], key: str, status: str, error: Optional[str], summary: dict[str, Any], elapsed: float,
             built: Sequence[str] = ()) -> dict[str, Any]:
    """The study's row of one run: the point, its status, timings and errors
    (a scene file has no reference: no errors)."""
    errors = REGISTRY[point["case"]].errors(summary) if status == "completed" and not point.get("scene_file") else {}
    # A probe that could not compare says why in its summary entry (the dam
    # break's front, for a column whose shape as built has no data): the
    # reader of the table learns why an error is missing.
    notes = [entry["no_comparison"] for entry in summary.values() if isinstance(entry, dict) and entry.get("no_comparison")]
    return {
        "key": key,
        "case": point["case"],
        "settings": point["settings"],
        "repeat": point["repeat"],
        "status": status,
        "error": error,
        **{name: _finite(summary.get(name)) for name in SUMMARY_FIELDS},
        "elapsed_s": elapsed,
        "errors": {name: _finite(value) for name, value in errors.items()},
        "note": "; ".join(notes) or None,
        "warnings": list(built),
        "threads": summary.get("threads"),
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }


def _build(point: dict[str, Any], out: Path) -> tuple[Any, list, Optional[float]]:
    """(scene, probes, frame_dt) of a point: a registry case's builder and
    probes, or the scene file with the point's settings written in (copied
    into the run's directory as scene.toml, as ``sphflow run`` does); plus
    the sweep's extra probes."""
    if point.get("scene_file"):
        from ..scenes.sweep_table import build_point

        scene, probes, _, _ = build_point(point["scene_file"], point["settings"])
        shutil.copyfile(point["scene_file"]["path"], out / "scene.toml")
        frame_dt = point["scene_file"].get("frame_dt")
    else:
        case = REGISTRY[point["case"]]
        scene = case.build(**point["settings"])
        probes, frame_dt = list(case.probes(scene)), None
    if point.get("probes"):
        from .points import load_probes

        probes = list(probes) + list(load_probes(point["probes"])(scene))
    return scene, probes, frame_dt


def run_point(point: dict[str, Any], key: str, run_dir: str, threads: Optional[int]) -> dict[str, Any]:
    """Run one point of a study into ``run_dir``; return {"row", "summary"}.

    A divergence, or settings the builder refuses, is a result like any
    other (its row says so), not an exception: the sweep goes on. A
    directory left by an attempt that did not finish (a worker that died,
    an interrupted sweep) is cleared first, so the retry starts afresh.
    """
    out = Path(run_dir)
    done = start_run_dir(out, "point.json", {"key": key, **point})
    if done is not None:
        return done
    started = time.perf_counter()
    status, error, summary = "completed", None, {}
    built: list[str] = []
    try:
        # What building says (a spacing that does not divide a length, a thin
        # region) goes to the row: on a worker nobody reads its stderr.
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            scene, probes, frame_dt = _build(point, out)
        built = list(dict.fromkeys(str(w.message) for w in caught))
        summary = run(scene, out, point["t_end"], n_frames=point["n_frames"], frame_dt=frame_dt, threads=threads, progress=False,
                      probes=probes, picture=False)
    except DivergenceError as err:
        status, error = "diverged", str(err)
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    except (ValueError, TypeError) as err:
        status, error = "refused", f"{type(err).__name__}: {err}"
    result = {"row": make_row(point, key, status, error, summary, time.perf_counter() - started, built), "summary": summary}
    write_json(out / RESULT, result)
    # Read back what was written, so that a fresh run and a reused one return
    # the very same values (JSON turns tuples into lists, NaN into null).
    return json.loads((out / RESULT).read_text(encoding="utf-8"))
