"""Studies whose runs are not a case's ``sphflow run``: each run is a call of
a module-level function of plain data, one Dask task per call, on the same
engine as a sweep (:mod:`.engine`: a LocalCluster or a scheduler by its
address, the directory ``DIR/runs/KEY`` of each call, re-runs skipping
what is complete, a lost worker's task retried once).

``run_calls([Call("pkg.module:function", {"dx": 0.01}), ...], DIR)`` calls
``function(dx=0.01, threads=T, run_dir=DIR/runs/KEY)`` on a worker (T the
core threads the layout gives each run; run_dir the call's own directory,
for any file it keeps) and returns what each call returned, through
``DIR/runs/KEY/result.json``. The validation groups whose runs step a
simulation by hand (a sensor read every step, a settling phase, a shake
table) run so (sphflow.validation).

What a call returns is JSON written so that it reads back bit for bit: the
numbers of numpy arrays and floats as Python writes them (the shortest text
that reads back to the same double), NaN and infinities, array dtypes and
shapes, tuples and dictionaries with keys that are not strings each tagged
(:func:`encode`, :func:`decode`).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import socket
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence

import numpy as np

from .._version import __version__
from ..io import write_json
from .task import RESULT, start_run_dir

#: Tags of the values JSON has no form of (see the module doc).
_ARRAY, _FLOAT, _TUPLE, _ITEMS = "__ndarray__", "__float__", "__tuple__", "__items__"


def encode(value: Any, where: str = "value") -> Any:
    """``value`` (dicts, lists, tuples, numpy arrays and scalars, numbers,
    strings, None) as plain JSON data that :func:`decode` turns back into
    the same values, bit for bit; TypeError naming ``where`` for anything else."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else {_FLOAT: repr(v)}
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f":
            data = [v if math.isfinite(v) else repr(v) for v in value.astype(np.float64).ravel().tolist()]
        elif value.dtype.kind in "biu":
            data = value.ravel().tolist()
        else:
            raise TypeError(f"{where}: an array of {value.dtype} has no JSON form; return numbers")
        return {_ARRAY: data, "dtype": value.dtype.str, "shape": list(value.shape)}
    if isinstance(value, tuple):
        return {_TUPLE: [encode(v, f"{where}[{k}]") for k, v in enumerate(value)]}
    if isinstance(value, list):
        return [encode(v, f"{where}[{k}]") for k, v in enumerate(value)]
    if isinstance(value, Mapping):
        if all(isinstance(k, str) for k in value) and not any(k in (_ARRAY, _FLOAT, _TUPLE, _ITEMS) for k in value):
            return {k: encode(v, f"{where}[{k!r}]") for k, v in value.items()}
        return {_ITEMS: [[encode(k, f"{where} key"), encode(v, f"{where}[{k!r}]")] for k, v in value.items()]}
    raise TypeError(f"{where}: {type(value).__name__} has no JSON form; return numbers, strings, lists, tuples, dicts or numpy arrays")


def decode(data: Any) -> Any:
    """The values :func:`encode` was given."""
    if isinstance(data, list):
        return [decode(v) for v in data]
    if not isinstance(data, dict):
        return data
    if _ARRAY in data:
        dtype = np.dtype(data["dtype"])
        values = data[_ARRAY]
        if dtype.kind == "f":
            values = [float(v) for v in values]  # "nan", "inf", "-inf" read as Python writes them
        return np.array(values, dtype=dtype).reshape(data["shape"])
    if _FLOAT in data:
        return float(data[_FLOAT])
    if _TUPLE in data:
        return tuple(decode(v) for v in data[_TUPLE])
    if _ITEMS in data:
        return {_hashable(decode(k)): decode(v) for k, v in data[_ITEMS]}
    return {k: decode(v) for k, v in data.items()}


def _hashable(key: Any) -> Any:
    return tuple(key) if isinstance(key, list) else key


def load_function(name: str) -> Callable[..., Any]:
    """The function called "module:qualname"; ValueError naming it if there is none."""
    import importlib

    module, sep, qualname = name.partition(":")
    if not sep or not module or not qualname or "<" in qualname:
        raise ValueError(f"function: expected 'module:function' of a module-level function, got {name!r}")
    try:
        found: Any = importlib.import_module(module)
        for part in qualname.split("."):
            found = getattr(found, part)
    except (ImportError, AttributeError) as err:
        raise ValueError(f"function: {name} cannot be imported ({err})") from None
    if not callable(found):
        raise ValueError(f"function: {name} is not callable")
    return found


def function_name(function: "Callable[..., Any] | str") -> str:
    """The "module:qualname" of ``function`` (a module-level function, or its name),
    checked to import back to the same function (a worker imports it)."""
    if isinstance(function, str):
        load_function(function)
        return function
    if not callable(function):
        raise TypeError(f"function: expected a module-level function or its 'module:function', got {function!r}")
    name = f"{getattr(function, '__module__', '?')}:{getattr(function, '__qualname__', '?')}"
    if name.startswith("__main__:"):
        raise ValueError(f"function: {name} is defined in the script being run, which workers do not import; "
                         "define it in a module of its own")
    try:
        found = load_function(name)
    except ValueError:
        found = None
    if found is not function:
        raise ValueError(f"function: {name} is not a module-level function that workers can import (a lambda or a nested "
                         "function is not); define it at the top of a module")
    return name


@dataclass(frozen=True)
class Call:
    """One run of a study of a function: ``function`` ("module:qualname", or
    the function) called with ``kwargs`` (plain data: :func:`encode`'s) and
    the keywords ``threads`` and ``run_dir``; ``label`` names it in the table."""

    function: Any
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    label: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "function", function_name(self.function))
        if not isinstance(self.kwargs, Mapping) or not all(isinstance(k, str) for k in self.kwargs):
            raise TypeError(f"kwargs: expected a dict of keyword arguments, got {self.kwargs!r}")
        for reserved in ("threads", "run_dir"):
            if reserved in self.kwargs:
                raise ValueError(f"kwargs: {reserved!r} is the engine's to give (the run's core threads, its directory)")
        encode(dict(self.kwargs), "kwargs")
        object.__setattr__(self, "kwargs", dict(self.kwargs))

    def identity(self) -> dict[str, Any]:
        """What the call's result depends on (and the version that made it)."""
        return {"function": self.function, "kwargs": encode(dict(sorted(self.kwargs.items()))), "sphflow_version": __version__}

    @property
    def key(self) -> str:
        """16 hex digits of a hash of :meth:`identity`: the call's directory's name."""
        text = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def as_dict(self) -> dict[str, Any]:
        """The call as plain data, for a task on any worker."""
        return {"function": self.function, "kwargs": encode(self.kwargs), "label": self.label}


def call_row(call: dict[str, Any], key: str, status: str, error: Optional[str], elapsed: float, threads: Optional[int]) -> dict[str, Any]:
    """The table's row of one call."""
    return {"key": key, "function": call["function"], "label": call.get("label", ""), "kwargs": call["kwargs"], "status": status,
            "error": error, "elapsed_s": elapsed, "threads": threads, "worker": f"{socket.gethostname()}:{os.getpid()}"}


def run_call(call: dict[str, Any], key: str, run_dir: str, threads: Optional[int]) -> dict[str, Any]:
    """Call one function into ``run_dir``; return {"row", "value"} (the value
    encoded). A call that raises is a result too (status "failed", the
    traceback in its row), not written as complete: the next study runs it
    again. A directory left by an attempt that did not finish is cleared first."""
    out = Path(run_dir)
    done = start_run_dir(out, "call.json", {"key": key, **call})
    if done is not None:
        return done
    started = time.perf_counter()
    try:
        value = load_function(call["function"])(**decode(call["kwargs"]), threads=threads, run_dir=out)
        result = {"row": call_row(call, key, "completed", None, time.perf_counter() - started, threads),
                  "value": encode(value, f"the value of {call['function']}")}
    except Exception as err:  # the caller reads why in the row
        text = "".join(traceback.format_exception(type(err), err, err.__traceback__))
        return {"row": call_row(call, key, "failed", text, time.perf_counter() - started, threads), "value": None}
    write_json(out / RESULT, result)
    return json.loads((out / RESULT).read_text(encoding="utf-8"))


def lost_call(call: Call, err: BaseException) -> dict[str, Any]:
    """The result of a call whose task Dask gave up on (its worker died twice)."""
    return {"row": call_row(call.as_dict(), call.key, "lost", f"{type(err).__name__}: {err}".strip(), 0.0, None), "value": None}


@dataclass
class CallsResult:
    """A finished (or interrupted) study of calls: one row per call in the
    order given (see tasks.json), what each returned (None where it did not
    complete), how many were reused from DIR."""

    rows: list[dict[str, Any]]
    values: list[Any]
    reused: int
    interrupted: bool
    out_dir: Path

    def failures(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["status"] != "completed"]


def run_calls(calls: Sequence[Call], out_dir: "os.PathLike | str", *, scheduler: Optional[str] = None, workers: Optional[int] = None,
              threads_per_run: Optional[int] = None, progress: bool = True) -> CallsResult:
    """Run every call as one task on the sweep engine, into ``out_dir``/runs/KEY,
    and write ``out_dir``/tasks.json (the rows).

    scheduler, workers, threads_per_run: as :func:`sphflow.sweep`'s (a
    running scheduler's address, or a LocalCluster of ``workers`` x
    ``threads_per_run`` <= the cores, by default a worker per core, one
    thread per run).

    Raises ValueError (TypeError) for bad calls or a bad layout before
    anything runs, ConnectionError if the scheduler cannot be reached, and
    KeyboardInterrupt after writing the table of what finished.
    """
    from .engine import available_cores, execute, local_layout

    calls = list(calls)
    if not calls:
        raise ValueError("calls: the study has no calls")
    for k, call in enumerate(calls):
        if not isinstance(call, Call):
            raise TypeError(f"calls[{k}]: expected a sphflow.studies.Call, got {call!r}")
    keys = [c.key for c in calls]
    if len(set(keys)) != len(keys):
        raise ValueError("calls: the same call twice (same function and keywords): give each once")
    if scheduler is None:
        local_layout(workers, threads_per_run, available_cores(), len(calls))
    out = Path(out_dir)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    outcome = execute(calls, out / "runs", scheduler=scheduler, workers=workers, threads_per_run=threads_per_run, progress=progress,
                      task=run_call, lost=lost_call)
    rows, values = [], []
    for call in calls:
        got = outcome.results.get(call.key)
        if got is None:
            continue
        rows.append(got["row"])
        values.append(decode(got["value"]) if got["value"] is not None else None)
    write_json(out / "tasks.json", {"scheduler": scheduler or "LocalCluster", "reused": len(outcome.reused),
                                    "interrupted": outcome.interrupted, "rows": rows})
    if outcome.interrupted:
        raise KeyboardInterrupt(f"study interrupted: {len(rows)} of {len(calls)} calls complete in {out}; run it again to resume")
    return CallsResult(rows, values, len(outcome.reused), outcome.interrupted, out)
