"""The validation groups' runs on the sweep engine: each independent run one
Dask task (sphflow.studies: a case's sweep, or a call of a module-level
function of plain data), on the cluster that ``sphflow validate`` shares
between its groups, or, for a group called on its own, on a LocalCluster
of its own."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any, Optional, Sequence

from ..studies.calls import Call, run_calls
from ..studies.engine import available_cores


def own_layout(n_runs: int, scheduler: Optional[str], threads_per_run: Optional[int]) -> dict[str, Any]:
    """The engine keywords of a group's study: the shared scheduler when
    given, else a LocalCluster of its own with a worker per run (up to the
    cores) and the cores shared out between them, so that a group of one run
    runs it on every core, as a run made directly does."""
    if scheduler is not None:
        return {"scheduler": scheduler, "threads_per_run": threads_per_run or 1}
    if threads_per_run is not None:
        return {"threads_per_run": threads_per_run}
    cores = available_cores()
    workers = max(1, min(cores, n_runs))
    return {"workers": workers, "threads_per_run": max(1, cores // workers)}


def run_tasks(group: str, out: Path, calls: Sequence[Call], *, scheduler: Optional[str] = None,
              threads_per_run: Optional[int] = None) -> list[Any]:
    """What each call returned, in order: every call one task into
    ``out``/sweeps/GROUP/runs/KEY (the directory cleared first: a validation
    measures the code as it is, never reuses older runs). RuntimeError
    naming the call and why if any did not complete."""
    where = Path(out) / "sweeps" / group
    shutil.rmtree(where, ignore_errors=True)
    result = run_calls(calls, where, progress=False, **own_layout(len(calls), scheduler, threads_per_run))
    failed = result.failures()
    if failed:
        row = failed[0]
        raise RuntimeError(f"{group}: {row['label'] or row['function']} {row['status']}: {row['error']}")
    return result.values
