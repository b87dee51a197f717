"""Running the points of a study on dask.distributed.

Each run is one task (:func:`.task.run_point`) that writes its own
directory, ``DIR/runs/KEY``. The sweep starts a LocalCluster (one process per
worker, one task at a time per worker, each run on ``threads_per_run`` core
threads, so that workers x threads per run <= the cores) or joins a
scheduler by its address. Dask does the scheduling, the retries and the
bookkeeping of lost workers; this module decides only what to submit and
what each outcome means for the study.
"""

from __future__ import annotations

import os
import secrets
import threading
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Optional, Sequence

from .points import Point
from .task import read_result, run_point

#: Seconds to wait for a scheduler given by address before giving up.
CONNECT_TIMEOUT_S = 10.0

#: How often a task may be on a worker that dies before Dask gives up on it:
#: once more after a lost worker, then the run is recorded as lost.
ALLOWED_FAILURES = 1


def available_cores() -> int:
    """The cores this process may use (its affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def local_layout(workers: Optional[int], threads_per_run: Optional[int], cores: int, n_runs: int) -> tuple[int, int]:
    """(workers, threads per run) of a LocalCluster with workers x threads <= cores:
    what is given is kept, the rest filled in (one thread per run and a worker
    per core by default, never more workers than runs)."""
    for name, value in (("workers", workers), ("threads_per_run", threads_per_run)):
        if value is not None and (not isinstance(value, int) or isinstance(value, bool) or value < 1):
            raise ValueError(f"{name}: must be a whole number of at least 1, got {value!r}")
    if workers is not None and threads_per_run is not None:
        if workers * threads_per_run > cores:
            raise ValueError(f"workers x threads_per_run = {workers} x {threads_per_run} exceeds the {cores} cores here: "
                             "runs would compete for them and their timings mean nothing")
        return workers, threads_per_run
    if workers is not None:
        if workers > cores:
            raise ValueError(f"workers = {workers} exceeds the {cores} cores here: runs would compete for them and their "
                             "timings mean nothing")
        return workers, cores // workers
    threads = threads_per_run or 1
    return max(1, min(cores // threads, max(n_runs, 1))), threads


@dataclass
class Outcome:
    """What became of the points: ``results`` by key ({"row", "summary"}),
    which keys were ``reused`` from DIR, and whether the sweep was ``interrupted``."""

    results: dict[str, dict[str, Any]] = field(default_factory=dict)
    reused: set[str] = field(default_factory=set)
    interrupted: bool = False


def lost_result(point: Point, err: BaseException) -> dict[str, Any]:
    """The row of a run whose task Dask gave up on (its worker died twice,
    or the task raised): recorded, not written to its directory, so that the
    next sweep runs it again."""
    from .task import make_row

    text = f"{type(err).__name__}: {err}".strip()
    return {"row": make_row(_as_dict(point), point.key, "lost", text, {}, 0.0), "summary": {}}


def _as_dict(point: Point) -> dict[str, Any]:
    return point.as_dict()


def connect(scheduler: Optional[str], workers: Optional[int], threads_per_run: Optional[int], n_runs: int, stack: ExitStack):
    """(client, threads per run): a Client of ``scheduler`` (an address), or of
    a LocalCluster on 127.0.0.1 laid out by :func:`local_layout`. The client and
    any cluster close when ``stack`` does."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        if workers is not None:
            raise ValueError("workers: a scheduler given by address has the workers it has (start them with `dask worker`)")
        try:
            client = stack.enter_context(Client(scheduler, timeout=CONNECT_TIMEOUT_S))
        except (OSError, TimeoutError) as err:
            raise ConnectionError(f"cannot reach the Dask scheduler at {scheduler} within {CONNECT_TIMEOUT_S:g} s "
                                  f"({type(err).__name__})") from None
        return client, threads_per_run or 1
    n_workers, threads = local_layout(workers, threads_per_run, available_cores(), n_runs)
    with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
        # One task at a time per worker process (threads_per_worker=1): the
        # core's threads are the run's, never shared by two runs.
        # No dashboard; the scheduler's HTTP server (metrics, health) on a
        # free port: on its default, 8787, any other Dask scheduler on this
        # machine (a user's, a test's) would make it warn and move.
        cluster = stack.enter_context(LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                                   dashboard_address=None, memory_limit=0,
                                                   scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}))
        client = stack.enter_context(Client(cluster))
    return client, threads


@contextmanager
def local_cluster(workers: Optional[int] = None, threads_per_run: Optional[int] = None, n_runs: int = 1) -> Iterator[str]:
    """A LocalCluster laid out as a sweep's own (:func:`local_layout`) for
    several sweeps in a row, which pay its start once: ``with
    local_cluster(2) as address: sweep(..., scheduler=address)``."""
    with ExitStack() as stack:
        client, _ = connect(None, workers, threads_per_run, n_runs, stack)
        yield client.scheduler.address


class Turns:
    """Studies in several threads of one process (the groups of ``sphflow
    validate``): each thread holds the turn (``with turns.taking(): ...``)
    while it runs Python (its charts and tables: matplotlib's pyplot is not
    thread-safe) and lets go of it while it waits for its tasks
    (:func:`execute`), so that the threads' tasks share the cluster while
    their client-side work takes turns. :meth:`cancel` (on Ctrl-C) cancels
    the tasks every thread waits for and refuses new ones."""

    def __init__(self) -> None:
        self._turn = threading.Lock()
        self._running: dict[int, tuple[Any, list[Any]]] = {}
        self._guard = threading.Lock()
        self.cancelled = threading.Event()

    @contextmanager
    def taking(self) -> Iterator[None]:
        _current.turns = self
        self._turn.acquire()
        try:
            yield
        finally:
            self._turn.release()
            _current.turns = None

    @contextmanager
    def waiting(self, client: Any, futures: list[Any]) -> Iterator[None]:
        """The turn given up while ``futures`` (of ``client``) run."""
        with self._guard:
            if self.cancelled.is_set():
                client.cancel(futures, force=True)
                raise KeyboardInterrupt("the study was cancelled with the others")
            self._running[id(futures)] = (client, futures)
        self._turn.release()
        try:
            yield
        finally:
            self._turn.acquire()
            with self._guard:
                self._running.pop(id(futures), None)

    def cancel(self) -> None:
        with self._guard:
            self.cancelled.set()
            running = list(self._running.values())
        for client, futures in running:
            try:
                client.cancel(futures, force=True)
            except Exception:  # a client already closing: nothing left to cancel
                pass


_current = threading.local()


@contextmanager
def _waiting(client: Any, futures: list[Any]) -> Iterator[None]:
    """The current thread's turn (:class:`Turns`) given up while ``futures`` run."""
    turns = getattr(_current, "turns", None)
    if turns is None:
        yield
    else:
        with turns.waiting(client, futures):
            yield


def execute(points: Sequence[Any], runs_dir: Path, *, scheduler: Optional[str] = None, workers: Optional[int] = None,
            threads_per_run: Optional[int] = None, progress: bool = True,
            on_result: Optional[Callable[[Any, dict[str, Any]], None]] = None,
            task: Callable[..., dict[str, Any]] = run_point,
            lost: Callable[[Any, BaseException], dict[str, Any]] = lost_result) -> Outcome:
    """Run every point not already complete in ``runs_dir``; Ctrl-C cancels
    what is running and returns what finished (``interrupted`` set).

    points: each with ``key`` and ``as_dict()`` (a :class:`.points.Point`,
        or a :class:`.calls.Call` with ``task`` = :func:`.calls.run_call`);
    task: the module-level function that runs one, ``task(point.as_dict(),
        key, run_dir, threads)`` on a worker; lost: the result of a point
        whose task Dask gave up on.
    """
    outcome = Outcome()
    todo = []
    for point in points:
        done = read_result(runs_dir / point.key)
        if done is not None:
            outcome.results[point.key] = done
            outcome.reused.add(point.key)
        else:
            todo.append(point)
    if not todo:
        return outcome
    from distributed import as_completed
    from tqdm import tqdm

    with ExitStack() as stack:
        client, threads = connect(scheduler, workers, threads_per_run, len(todo), stack)
        # A fresh token per sweep: Dask would hand back a finished future of
        # the same key from an earlier sweep on a long-lived scheduler.
        token = secrets.token_hex(4)
        futures = {}
        for point in todo:
            future = client.submit(task, point.as_dict(), point.key, str((runs_dir / point.key).resolve()), threads,
                                   key=f"sphflow-run-{point.key}-{token}", retries=1, pure=False)
            futures[future.key] = (future, point)
        bar = tqdm(total=len(points), initial=len(outcome.reused), unit="run", desc="sweep", disable=not progress)
        stack.callback(bar.close)
        stack.enter_context(_waiting(client, [f for f, _ in futures.values()]))
        try:
            for future in as_completed([f for f, _ in futures.values()]):
                point = futures[future.key][1]
                try:
                    result = future.result()
                except Exception as err:  # a task Dask gave up on: recorded, and the sweep goes on
                    result = lost(point, err)
                outcome.results[point.key] = result
                bar.update(1)
                if on_result is not None:
                    on_result(point, result)
        except KeyboardInterrupt:
            outcome.interrupted = True
            client.cancel([f for f, _ in futures.values()], force=True)
    if outcome.interrupted:
        # A cancelled task that was running goes on until its worker stops,
        # which closing the cluster (above) did; runs that ended meanwhile
        # are complete on disk, and the tables count them.
        for point in todo:
            if point.key not in outcome.results:
                done = read_result(runs_dir / point.key)
                if done is not None:
                    outcome.results[point.key] = done
    return outcome
