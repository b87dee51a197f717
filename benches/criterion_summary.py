"""Collect `cargo bench --bench core` results into benches/results/core.json,
with a roofline estimate of the force pass.

    cargo bench --bench core && .venv/bin/python benches/criterion_summary.py

Reads criterion's target/criterion/*/*/new/{benchmark,estimates}.json. A
"pair interaction" is an ordered neighbour pair (a, b), wall-wall excluded, as
Simulation::interaction_count counts them; the pass evaluates each unordered
pair once and writes both particles. The roofline: flops per interaction
(counted from forces.rs: about 59 per evaluated pair with the square root and
the division counted as one each, so 29.5 per interaction; the candidate
filter not counted) times the measured interactions/s, against the cores' peak
(2 cores x an assumed 2.9 GHz, since this VM reports no clock, x 16
double-precision flops per cycle with AVX2 FMA: about 93 GFlop/s; 4 per cycle
with the SSE2 baseline the wheel is built for: 23 GFlop/s). The pair loop
runs its AVX2 build where the CPU has it (without FMA, which would round
differently from the baseline).

A step rebuilds the pair list only once the skin may be used up, and the
bench's settled state moves slowly, so its steps rebuild less often than a
run does (the bench writes how often: target/criterion/*_step_builds_*.json).
Each step row therefore also gives the step with one neighbour build every
REBUILD_INTERVAL steps: the rate of the 2D dam break at PySPH's spacing to
0.8 s (4 370 steps, 433 builds).
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
CRITERION = HERE.parent / "target" / "criterion"
FLOPS_PER_PAIR = 29.5
PEAK_AVX2_FMA = 2 * 2.9e9 * 16
PEAK_SSE2 = 2 * 2.9e9 * 4
REBUILD_INTERVAL = 10


def main() -> int:
    rows = []
    for bench in sorted(CRITERION.glob("[23]d_*/*/new/benchmark.json")):
        meta = json.loads(bench.read_text())
        estimate = json.loads((bench.parent / "estimates.json").read_text())
        seconds = estimate["mean"]["point_estimate"] * 1e-9
        elements = (meta.get("throughput") or {}).get("Elements")
        row = {"id": meta["full_id"], "seconds": seconds, "elements": elements,
               "per_second": elements / seconds if elements else None}
        if "force_pass" in meta["full_id"] and elements:
            flops = FLOPS_PER_PAIR * row["per_second"]
            row["pair_interactions_per_s"] = row["per_second"]
            row["gflops_estimate"] = flops / 1e9
            row["fraction_of_avx2_peak"] = flops / PEAK_AVX2_FMA
            row["fraction_of_sse2_peak"] = flops / PEAK_SSE2
        if "/step/" in meta["full_id"] and elements:
            row["particle_steps_per_s"] = row["per_second"]
        rows.append(row)
    by_id = {r["id"]: r for r in rows}
    for r in rows:
        label, group, size = r["id"].split("/")
        build = by_id.get(f"{label}/neighbor_build/{size}")
        counts = CRITERION / f"{label}_step_builds_{size}.json"
        if group != "step" or build is None or not counts.exists():
            continue
        c = json.loads(counts.read_text())
        builds_per_step = c["neighbor_builds"] / max(c["steps"], 1)
        without = r["seconds"] - builds_per_step * build["seconds"]
        amortised = without + build["seconds"] / REBUILD_INTERVAL
        r["neighbor_builds_per_step_measured"] = builds_per_step
        r[f"seconds_with_a_build_every_{REBUILD_INTERVAL}_steps"] = amortised
        r[f"particle_steps_per_s_with_a_build_every_{REBUILD_INTERVAL}_steps"] = r["elements"] / amortised
    out = {
        "machine": {"platform": platform.platform(), "processor": platform.processor() or "unknown", "cpus": os.cpu_count()},
        "date": time.strftime("%Y-%m-%d"),
        "rebuild_interval_steps": REBUILD_INTERVAL,
        "roofline": {"flops_per_interaction": FLOPS_PER_PAIR, "assumed_clock_hz": 2.9e9, "peak_avx2_fma_flops": PEAK_AVX2_FMA, "peak_sse2_flops": PEAK_SSE2},
        "benchmarks": rows,
    }
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "core.json").write_text(json.dumps(out, indent=2) + "\n")
    for r in rows:
        extra = f", {r['gflops_estimate']:.2f} GFlop/s ({r['fraction_of_avx2_peak']:.1%} of the AVX2 peak)" if "gflops_estimate" in r else ""
        rate = f"{r['per_second'] / 1e6:.1f} M/s" if r["per_second"] else ""
        key = f"particle_steps_per_s_with_a_build_every_{REBUILD_INTERVAL}_steps"
        if key in r:
            extra = (f" ({r['neighbor_builds_per_step_measured']:.2f} builds per step); with a build every {REBUILD_INTERVAL} steps "
                     f"{r[f'seconds_with_a_build_every_{REBUILD_INTERVAL}_steps'] * 1e3:.3f} ms, {r[key] / 1e6:.1f} M/s")
        print(f"{r['id']:<28} {r['seconds'] * 1e3:9.3f} ms  {rate}{extra}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
