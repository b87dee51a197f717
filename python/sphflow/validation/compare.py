"""Two validation reports, row by row: did a change move any number?

``python -m sphflow.validation.compare BEFORE/results.json AFTER/results.json``
compares every field of every row (value, bound, resolution, details, ...)
of the groups both reports hold, bit for bit, but the wall times and the
value of the timing rows (particle-steps per second); prints each field
that differs and exits 1 if any does (2 if the rows do not pair up).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

#: Rows whose value is a timing, not a result.
TIMING_METRICS = ("particle-steps per second",)


def comparable(row: dict[str, Any]) -> dict[str, Any]:
    """A results.json row without what depends on the machine's load."""
    out = {k: v for k, v in row.items() if k != "wall_s"}
    if out.get("metric") in TIMING_METRICS:
        out.pop("value", None)
    return out


def differences(before: list[dict[str, Any]], after: list[dict[str, Any]]) -> list[str]:
    """One line per field that differs between rows paired in order (the
    rows of ``before`` restricted to the cases ``after`` has); ValueError if
    the rows do not pair up (another case or metric in the same place)."""
    cases = {r["case"] for r in after}
    before = [r for r in before if r["case"] in cases]
    if len(before) != len(after):
        raise ValueError(f"{len(before)} rows before and {len(after)} after for the same cases")
    out = []
    for a, b in zip(before, after):
        if (a["case"], a["metric"]) != (b["case"], b["metric"]):
            raise ValueError(f"rows do not pair up: {a['case']}: {a['metric']} against {b['case']}: {b['metric']}")
        x, y = comparable(a), comparable(b)
        for key in sorted(set(x) | set(y)):
            if x.get(key) != y.get(key):
                out.append(f"{a['case']}: {a['metric']}: {key}: {x.get(key)!r} -> {y.get(key)!r}")
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: python -m sphflow.validation.compare BEFORE/results.json AFTER/results.json", file=sys.stderr)
        return 2
    before, after = (json.loads(Path(p).read_text(encoding="utf-8"))["results"] for p in argv)
    try:
        lines = differences(before, after)
    except ValueError as err:
        print(f"sphflow: error: {err}", file=sys.stderr)
        return 2
    for line in lines:
        print(line)
    print(f"{len(after)} rows compared, {len(lines)} field(s) differ (wall times and timing rows aside)")
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
