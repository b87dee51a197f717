"""What a live pressure record costs: a run with 10 kHz pressure sensors
against the same run without them (docs/performance.md quotes it).

    .venv/bin/python benches/probe_overhead.py [--dx 0.005] [--t-end 0.2] [--repeats 2] [--threads 1]

The run: Lobovský et al.'s (2014) dam break geometry, a 0.6 m x 0.3 m column
in a 1.61 m tank, at spacing ``--dx`` to ``--t-end``, 4 frames, no picture,
on ``--threads`` core threads. Its variants, run ``--repeats`` times in turn:

- ``plain``: no probe;
- ``pauses_10khz``: a live probe at 10 kHz that reads nothing (what the
  pauses alone cost: the returns from the step loop to Python);
- ``sensor_10khz``: one PressureProbe on the downstream wall, a 4.5 mm
  sensor face (9 quadrature points), live at 10 kHz;
- ``sensors4_10khz``: Lobovský's four sensors in one probe (36 points);
- ``sensor_every_step``: the one sensor after every step.

Measured for each (the least of the repeats): ``elapsed_s`` (wall clock of
the sphflow.run call) and ``cpu_s`` (the process's CPU time: on a machine
shared with other work it moves much less than the wall clock, and on one
thread it is the run's own work). ``overhead`` is (cpu_s - plain's) /
plain's, ``per_sample_us`` the extra CPU time per sample. Apart from the
runs, ``point_sums_us`` times one sample's sums in the core directly
(Simulation.point_sums at the final state, 2000 calls, warm caches: a lower
bound of what a sample costs inside the step loop) for 1 and 4 sensors, and
``step_us`` is the plain run's CPU time per step, and ``finish_s`` the CPU
time of writing one probe's CSV and chart of that many samples (once per
run, in the probed runs' cpu_s). Each probed run is checked
to take exactly the plain run's steps. Writes
benches/results/probe_overhead.json.

    .venv/bin/python benches/probe_overhead.py --smoke

runs the same path at a tiny size into a temporary directory and checks it.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import smoke
from machine import describe

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"

#: Lobovský's geometry [m]: the column and the tank.
WIDTH, HEIGHT, TANK = 0.6, 0.3, 1.61
#: Lobovský's sensor heights on the downstream wall [m] (sensors 1-4) and their diameter.
SENSOR_Z = (0.003, 0.015, 0.03, 0.08)
SENSOR_D = 0.0045


class _Quiet:
    """A live probe that reads nothing: the run pauses for it, nothing more."""

    def __init__(self, rate: float) -> None:
        self.rate, self.t = rate, []

    def sample(self, t, sim) -> None:
        self.t.append(t)

    def finish(self, out_dir) -> dict:
        return {"sensors": {"samples": len(self.t)}}


def measure(dx: float, t_end: float, repeats: int, threads: int, work: Path) -> dict:
    import os

    import sphflow
    from sphflow.probes import PressureProbe
    from sphflow.scenarios import dam_break

    scene = dam_break(dx=dx, width=WIDTH, height=HEIGHT, tank_length=TANK)
    config = scene.config
    def sensors(n: int, rate: float) -> list:
        points = [[TANK, z] for z in SENSOR_Z[:n]]
        return [PressureProbe(config, points, sensor_diameter=SENSOR_D, normal=[-1.0, 0.0], rate=rate, name="sensors")]

    variants = {"plain": lambda: [], "pauses_10khz": lambda: [_Quiet(1e4)], "sensor_10khz": lambda: sensors(1, 1e4),
                "sensors4_10khz": lambda: sensors(4, 1e4), "sensor_every_step": lambda: sensors(1, math.inf)}
    runs: dict[str, dict[str, list[float]]] = {name: {"elapsed_s": [], "cpu_s": []} for name in variants}
    samples: dict[str, int] = {}
    steps: dict[str, int] = {}
    load = {"before": os.getloadavg()[0]}
    for k in range(repeats):
        for name, probes in variants.items():
            out = work / f"{name}_{k}"
            started, cpu = time.perf_counter(), time.process_time()
            summary = sphflow.run(scene, out, t_end, n_frames=4, threads=threads, progress=False, picture=False, probes=probes())
            runs[name]["elapsed_s"].append(time.perf_counter() - started)
            runs[name]["cpu_s"].append(time.process_time() - cpu)
            steps[name] = summary["n_steps"]
            samples[name] = summary["sensors"]["samples"] if "sensors" in summary else 0
            shutil.rmtree(out, ignore_errors=True)
    load["after"] = os.getloadavg()[0]
    sim = scene.simulation(threads=threads)
    sim.advance_to(t_end)
    point_sums_us = {}
    for n in (1, 4):
        query = sensors(n, 1e4)[0]._query
        started = time.thread_time()
        for _ in range(2000):
            sim.point_sums(query)
        point_sums_us[f"sensors{n}"] = 1e6 * (time.thread_time() - started) / 2000
    # What a probe's files cost once per run (the CSV and the chart), for the record of the 1-sensor run.
    probe = sensors(1, 1e4)[0]
    for k in range(samples["sensor_10khz"]):
        probe._append(k * 1e-4, np.array([1000.0 + k]))
    started = time.process_time()
    probe.finish(work)
    finish_s = time.process_time() - started
    for name in variants:
        assert steps[name] == steps["plain"], f"{name}: {steps[name]} steps, the plain run {steps['plain']}: the probes changed the run"
    best = {name: {key: min(values) for key, values in r.items()} for name, r in runs.items()}
    plain = best["plain"]["cpu_s"]
    probed = [name for name in variants if name != "plain"]
    return {"dx": dx, "t_end": t_end, "repeats": repeats, "threads": threads, "n_particles": scene.n_fluid + scene.n_wall,
            "n_steps": steps["plain"], "mean_dt_s": t_end / steps["plain"], "samples": samples, "runs": runs, "best": best,
            "overhead": {name: (best[name]["cpu_s"] - plain) / plain for name in probed},
            "per_sample_us": {name: 1e6 * (best[name]["cpu_s"] - plain) / samples[name] for name in probed},
            "point_sums_us": point_sums_us, "finish_s": finish_s,
            "step_us": 1e6 * plain / steps["plain"], "load_average_1min": load, "machine": describe()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dx", type=float, default=0.005)
    parser.add_argument("--t-end", type=float, default=0.2)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--smoke", action="store_true", help="a tiny run into a temporary directory, then check the output")
    args = parser.parse_args()
    if args.smoke:
        where = smoke.directory("probe_overhead")
        data = measure(0.01, 0.005, 1, 1, where / "work")
        path = where / "probe_overhead.json"
        path.write_text(json.dumps(data, indent=2))
        for name in ("plain", "pauses_10khz", "sensor_10khz", "sensors4_10khz", "sensor_every_step"):
            smoke.number(data, f"best.{name}.cpu_s", "probe_overhead", where)
        for name in ("sensors1", "sensors4"):
            smoke.number(data, f"point_sums_us.{name}", "probe_overhead", where)
        smoke.number(data, "finish_s", "probe_overhead", where)
        for name in ("pauses_10khz", "sensor_10khz", "sensors4_10khz", "sensor_every_step"):
            smoke.number(data, f"samples.{name}", "probe_overhead", where)
            smoke.number(data, f"overhead.{name}", "probe_overhead", where, positive=False)
        smoke.passed("probe_overhead", where, [path])
        return
    work = Path(tempfile.mkdtemp(prefix="sphflow-probe-overhead-"))
    try:
        data = measure(args.dx, args.t_end, args.repeats, args.threads, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "probe_overhead.json").write_text(json.dumps(data, indent=2) + "\n")
    print(json.dumps({k: v for k, v in data.items() if k != "machine"}, indent=2))


if __name__ == "__main__":
    main()
