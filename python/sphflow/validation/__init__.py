"""Validation: every case against its reference, the report, and its charts.

Each case's rows live with the case (``sphflow.scenarios``: its registry
entry's ``validation``); the groups that are not one case's (conservation,
stability) live here.

``sphflow validate [--quick] --out DIR`` runs :func:`run_all`; the test suite
runs the same cases at the quick (CI) resolutions and asserts every bound.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Iterable, Optional

from ..scenarios import REGISTRY
from . import conservation, sloshing, stability
from .report import write_report
from .result import CaseResult


def _groups() -> dict[str, Callable[[Path, bool], list[CaseResult]]]:
    groups: dict[str, Callable[[Path, bool], list[CaseResult]]] = {}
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
CASES: dict[str, Callable[[Path, bool], list[CaseResult]]] = _groups()


def run_all(out_dir: Path, quick: bool = False, only: Optional[Iterable[str]] = None, progress: bool = True) -> list[CaseResult]:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = list(only) if only else list(CASES)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise ValueError(f"unknown validation case(s) {unknown}; known: {list(CASES)}")
    results: list[CaseResult] = []
    for name in names:
        if progress:
            print(f"sphflow validate: {name} ...", flush=True)
        rows = CASES[name](out_dir, quick)
        if progress:
            for r in rows:
                print(f"  [{ {True: 'pass', False: 'FAIL', None: 'info'}[r.passed] }] {r}", flush=True)
        results += rows
        write_report(results, out_dir, quick)
    return results


__all__ = ["CASES", "CaseResult", "run_all", "write_report"]
