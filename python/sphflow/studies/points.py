"""The points of a study: which names a sweep may vary, their values parsed
from text, the cross product, and the key that names each run's directory.

A sweep varies any parameter of the case's builder (``dx``, ``width``, ...)
and any model setting of the solver (``alpha``, ``kernel``, ``fixed_dt``,
...): the builders take both as keywords. Scene settings (``h``, ``c0``,
the domain) are the builders' to derive, and the thread count is the
sweep's (``threads_per_run``), so neither is offered.
"""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Optional, Sequence

from .._version import __version__
from ..config import SETTINGS
from ..scenarios import REGISTRY, Case


@dataclass(frozen=True)
class Sweepable:
    """A name a sweep may vary: ``parse`` turns one value's text into the
    keyword's value (raising ValueError), ``where`` says whose it is."""

    name: str
    parse: Callable[[str], Any]
    where: str


def _flag(text: str) -> bool:
    value = {"true": True, "yes": True, "1": True, "false": False, "no": False, "0": False}.get(text.strip().lower())
    if value is None:
        raise ValueError(f"expected true or false, got {text!r}")
    return value


def _choice(kind: Callable[[str], Any], choices: Optional[Sequence[Any]]) -> Callable[[str], Any]:
    def parse(text: str) -> Any:
        value = kind(text.strip())
        if choices and value not in choices:
            raise ValueError(f"expected one of {', '.join(str(c) for c in choices)}, got {text.strip()!r}")
        return value

    return parse


def _setting_parser(kind: str, choices: Sequence[str]) -> Optional[Callable[[str], Any]]:
    if kind in ("real", "optional_real"):
        return _choice(float, None)
    if kind == "optional_count":
        return _choice(int, None)
    if kind == "flag":
        return _flag
    if kind == "choice":
        return _choice(str, choices)
    # vectors and pairs (gravity, density window) have no one-number form
    return None


def sweepables(case: Case) -> dict[str, Sweepable]:
    """Every name a sweep of ``case`` may vary: the builder's parameters and
    the ensemble member's (perturb, seed), then the solver's model settings
    that the builder does not name."""
    out = {p.name: Sweepable(p.name, _choice(p.kind, p.choices), f"a parameter of {case.name}") for p in case.run_parameters()}
    for s in SETTINGS:
        parse = _setting_parser(s.kind, s.choices) or _no_text_form(s.name)
        if s.group == "model" and s.name not in out:
            out[s.name] = Sweepable(s.name, parse, "a solver setting")
    return out


def _no_text_form(name: str) -> Callable[[str], Any]:
    """The parser of a pair or vector setting: swept from Python (points or
    params with tuples), not from a --param's text."""
    def parse(text: str) -> Any:
        raise ValueError(f"a pair or vector has no --param form; sweep it from Python: sphflow.sweep(..., points=[{{{name!r}: (...)}}])")

    return parse


def resolve_case(case: "Case | str") -> Case:
    """The registry entry of ``case`` (a Case or its name)."""
    if isinstance(case, Case):
        return case
    if case not in REGISTRY:
        raise ValueError(f"case: unknown case {case!r}; the cases are {', '.join(REGISTRY)}")
    return REGISTRY[case]


def check_name(case: Case, name: str) -> Sweepable:
    """The Sweepable called ``name``, or ValueError in one line naming the
    nearest names."""
    known = sweepables(case)
    if name in known:
        return known[name]
    near = difflib.get_close_matches(name, list(known), n=3)
    hint = f" (did you mean {' or '.join(near)}?)" if near else ""
    raise ValueError(f"--param {name}: not a parameter of {case.name} nor a solver setting{hint}; "
                     f"`sphflow run {case.name} --help` lists them")


def parse_param(case: Case, text: str) -> tuple[str, list[Any]]:
    """``"dx=0.04,0.02"`` as ("dx", [0.04, 0.02]), each value parsed by the
    name's kind; ValueError in one line for bad syntax, an unknown name or a
    bad value."""
    name, sep, values = text.partition("=")
    name = name.strip().replace("-", "_")
    items = [v for v in values.split(",")]
    if not sep or not name or not values.strip() or any(not v.strip() for v in items):
        raise ValueError(f"--param {text!r}: expected NAME=VALUE[,VALUE...], e.g. dx=0.04,0.02")
    sweepable = check_name(case, name)
    parsed = []
    for item in items:
        try:
            parsed.append(sweepable.parse(item))
        except ValueError as err:
            raise ValueError(f"--param {name}: {err} ({name} is {sweepable.where})") from None
    return name, parsed


def cross_product(params: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """Every combination of the values, the first name varying slowest."""
    names = list(params)
    for name in names:
        if isinstance(params[name], (str, bytes)) or not isinstance(params[name], Sequence) or len(params[name]) == 0:
            raise ValueError(f"params[{name!r}]: expected a non-empty list of values, got {params[name]!r}")
    return [dict(zip(names, combo)) for combo in itertools.product(*(params[n] for n in names))]


@dataclass(frozen=True)
class Point:
    """One run of a study: ``settings`` are the builder's keywords (case
    parameters and solver settings), ``repeat`` tells repeats of the same
    settings apart (timings vary; results do not)."""

    case: str
    settings: dict[str, Any]
    repeat: int
    t_end: float
    n_frames: int
    #: A scene file's sweep: {"path", "name", "sha256", "frame_dt"} (``case`` is then the file's name).
    scene_file: Optional[dict[str, Any]] = None
    #: Extra probes of each run: "module:function", function(scene) -> probes.
    probes: Optional[str] = None

    def identity(self) -> dict[str, Any]:
        """What the results depend on (and the version that made them)."""
        out = {"case": self.case, "settings": dict(sorted(self.settings.items())), "repeat": self.repeat, "t_end": self.t_end,
               "n_frames": self.n_frames, "sphflow_version": __version__}
        if self.scene_file is not None:
            # Not its path: the same file elsewhere (another mount of shared storage) gives the same runs.
            out["scene_file"] = {k: v for k, v in sorted(self.scene_file.items()) if k != "path"}
        if self.probes is not None:
            out["probes"] = self.probes
        return out

    def as_dict(self) -> dict[str, Any]:
        """The point as plain data, for a task on any worker."""
        return {"case": self.case, "settings": self.settings, "repeat": self.repeat, "t_end": self.t_end, "n_frames": self.n_frames,
                "scene_file": self.scene_file, "probes": self.probes}

    @property
    def key(self) -> str:
        """16 hex digits of a hash of :meth:`identity`: the run directory's name."""
        text = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"), default=repr)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def label(self) -> str:
        """The settings in one short line (``dx=0.04, alpha=0.1``)."""
        text = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in self.settings.items())
        return text + (f" #{self.repeat}" if self.repeat else "")


def plan(case: Optional[Case], grid: Sequence[Mapping[str, Any]], repeat: int, t_end: float, n_frames: int, *,
         scene_file: Optional[dict[str, Any]] = None, probes: Optional[str] = None) -> list[Point]:
    """The points of ``grid`` (each a dict of settings), each ``repeat`` times;
    every name checked against the case (ValueError naming it); case None:
    a scene file's sweep (its names checked by sphflow.scenes.sweep_table)."""
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise ValueError(f"repeat: must be a whole number of at least 1, got {repeat!r}")
    if not (t_end > 0 and t_end < float("inf")):
        raise ValueError(f"t_end: must be a positive finite time, got {t_end}")
    if not grid:
        raise ValueError("params: the sweep has no points")
    if isinstance(n_frames, bool) or not isinstance(n_frames, int) or n_frames < 1:
        raise ValueError(f"n_frames: must be a whole number of at least 1, got {n_frames!r}")
    if case is not None:
        for settings in grid:
            for name in settings:
                check_name(case, name)
    name = case.name if case is not None else scene_file["name"]  # type: ignore[index]
    return [Point(name, dict(settings), k, float(t_end), int(n_frames), scene_file, probes) for settings in grid for k in range(repeat)]


def probes_name(probes: Any) -> Optional[str]:
    """The "module:function" of a sweep's extra probes (a module-level function
    scene -> list of probes, or its name), checked to import on this machine."""
    if probes is None:
        return None
    if callable(probes):
        text = f"{getattr(probes, '__module__', '?')}:{getattr(probes, '__qualname__', '?')}"
    elif isinstance(probes, str):
        text = probes
    else:
        raise TypeError(f"probes: expected a module-level function scene -> list of probes, or its 'module:function', got {probes!r}")
    try:
        found = load_probes(text)
    except (ImportError, AttributeError, ValueError):
        found = None
    if found is None or (callable(probes) and found is not probes):
        raise ValueError(f"probes: {text} is not a module-level function that workers can import (a lambda or a nested "
                         "function is not); define it at the top of a module")
    return text


def load_probes(text: str) -> Callable[..., Any]:
    """The function named by "module:function"."""
    import importlib

    module, sep, qualname = text.partition(":")
    if not sep or "<" in qualname:
        raise ValueError(text)
    found: Any = importlib.import_module(module)
    for part in qualname.split("."):
        found = getattr(found, part)
    return found
