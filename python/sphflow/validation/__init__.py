"""Validation: every case against its reference, the report, and its charts.

Each case's rows live with the case (``sphflow.scenarios``: its registry
entry's ``validation``); the groups that are not one case's (conservation,
stability) live here.

``sphflow validate [--quick] --out DIR`` runs :func:`run_all`; the test suite
runs the same cases at the quick (CI) resolutions and asserts every bound.
Every run of every group is a task on the sweep engine (sphflow.studies),
on one cluster that :func:`run_all` shares between the groups.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import Future
from contextlib import ExitStack
from pathlib import Path
from typing import Callable, Iterable, Optional

from ..scenarios import REGISTRY
from . import conservation, sloshing, stability
from .report import write_report
from .result import CaseResult

#: A validation group: ``run(out_dir, quick, *, scheduler=None,
#: threads_per_run=None)`` returns its rows and writes its charts into
#: out_dir; its runs go to out_dir/sweeps/GROUP, each a task on the Dask
#: scheduler at ``scheduler`` (each on ``threads_per_run`` core threads), or
#: on a LocalCluster of its own.
Group = Callable[..., list[CaseResult]]

#: Seconds to wait, after Ctrl-C or a failed group, for the other groups'
#: threads to let go of their cancelled tasks.
JOIN_TIMEOUT_S = 10.0


def _groups() -> dict[str, Group]:
    groups: dict[str, Group] = {}
    for case in REGISTRY.values():
        if case.validation is not None:
            groups.setdefault(case.validation.name, case.validation.run)
    # Not cases: moving walls against theory, properties of the method over several scenes.
    groups["sloshing"] = sloshing.run
    groups["conservation"] = conservation.run
    groups["stability"] = stability.run
    return groups


#: Validation groups by name, in report order: each registry case's group
#: (in registry order; cases may share one), then sloshing, conservation and stability.
CASES: dict[str, Group] = _groups()


def run_all(out_dir: Path, quick: bool = False, only: Optional[Iterable[str]] = None, progress: bool = True, *,
            scheduler: Optional[str] = None, workers: Optional[int] = None, threads_per_run: Optional[int] = None) -> list[CaseResult]:
    """Run the validation groups (``only`` these, default all) and write
    report.md and results.json into ``out_dir`` (after each group, in report order).

    Every group's runs are tasks on one cluster: the Dask scheduler at
    ``scheduler`` (an address; its workers are what they are), or a
    LocalCluster started here of ``workers`` x ``threads_per_run`` <= the
    cores (default a worker per core, one core thread per run); one group
    with none of the three given runs on a LocalCluster of its own, laid
    out for its runs. The groups run side by side, their tasks sharing the
    workers; their own Python (the charts and tables) takes turns, so a
    group's rows and charts are what the group gives when called on its own.

    Raises ValueError naming a bad group or layout before anything runs,
    ConnectionError if the scheduler cannot be reached, and the first
    group's error (in report order) if one fails.
    """
    from ..studies.engine import Turns, available_cores, connect, local_layout

    out_dir = Path(out_dir)
    names = list(only) if only else list(CASES)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise ValueError(f"unknown validation case(s) {unknown}; known: {list(CASES)}")
    if scheduler is not None and workers is not None:
        raise ValueError("workers: a scheduler given by address has the workers it has (start them with `dask worker`)")
    if scheduler is None:
        # The layout checked before the cluster starts; a worker per core at most.
        cores = available_cores()
        local_layout(workers, threads_per_run, cores, cores)
        if threads_per_run is not None and threads_per_run > cores:
            raise ValueError(f"threads_per_run: {threads_per_run} is more than the {cores} cores here")
    out_dir.mkdir(parents=True, exist_ok=True)
    results: list[CaseResult] = []
    if len(names) == 1 and scheduler is None and workers is None and threads_per_run is None:
        # One group and no layout asked for: nothing to share a cluster
        # with, so the group's own, laid out for its runs (one run on every
        # core, several side by side: sphflow.validation.tasks.own_layout).
        name = names[0]
        if progress:
            print(f"sphflow validate: {name} on a LocalCluster of its own", flush=True)
        started = time.perf_counter()
        results = _report(name, CASES[name](out_dir, quick), time.perf_counter() - started, results, out_dir, quick, progress)
        return results
    with ExitStack() as stack:
        client, threads = connect(scheduler, workers, threads_per_run, available_cores(), stack)
        address = client.scheduler.address
        if progress:
            n = len(client.scheduler_info()["workers"])
            print(f"sphflow validate: {len(names)} group(s) on {address} ({n} worker(s), {threads} thread(s) per run)", flush=True)
        turns = Turns()
        pending: dict[str, Future] = {name: Future() for name in names}

        def work(name: str) -> None:
            started = time.perf_counter()
            try:
                with turns.taking():
                    rows = CASES[name](out_dir, quick, scheduler=address, threads_per_run=threads)
                pending[name].set_result((rows, time.perf_counter() - started))
            except BaseException as err:  # handed to the main thread, which raises it in report order
                pending[name].set_exception(err)

        group_threads = [threading.Thread(target=work, args=(name,), name=f"validate-{name}", daemon=True) for name in names]
        for thread in group_threads:
            thread.start()
        try:
            for name in names:
                rows, elapsed = pending[name].result()
                results = _report(name, rows, elapsed, results, out_dir, quick, progress)
        except BaseException:
            # Ctrl-C, or a group that failed: the others' tasks cancelled and
            # their clients closed before the cluster is (daemon threads: one
            # that does not end in time ends with the process).
            turns.cancel()
            deadline = time.monotonic() + JOIN_TIMEOUT_S
            for thread in group_threads:
                thread.join(timeout=max(0.0, deadline - time.monotonic()))
            raise
    return results


def _report(name: str, rows: list[CaseResult], elapsed: float, results: list[CaseResult], out_dir: Path, quick: bool,
            progress: bool) -> list[CaseResult]:
    """``results`` and a group's rows, the report written with them (and the rows printed)."""
    if progress:
        print(f"sphflow validate: {name} ({elapsed:.0f} s since the start)", flush=True)
        for r in rows:
            print(f"  [{ {True: 'pass', False: 'FAIL', None: 'info'}[r.passed] }] {r}", flush=True)
    results = results + rows
    write_report(results, out_dir, quick)
    return results


__all__ = ["CASES", "CaseResult", "run_all", "write_report"]
