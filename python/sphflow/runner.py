"""Running a scene to a time: frames, probes, progress, a summary and a picture.

Python touches the state only between samples (a few hundred times per run),
never inside the step loop. Everything written is kept if the run diverges,
is interrupted, fails or is killed: every file is written atomically, the
frame series stays readable, probes write what they sampled, summary.json
records the status and the error, and checkpoint.npz lets ``resume`` go on.
"""

from __future__ import annotations

import inspect
import json
import math
import numbers
import os
import platform
import signal
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator, Optional, Protocol, Sequence

import numpy as np

from ._version import __version__
from .io import FrameSeries, write_json, write_state
from .motion import Motion
from .render import final_picture
from .scenarios.scene import Scene
from .simulation import DivergenceError, Simulation

#: A fluid density deviation above this (|rho/rho0 - 1|) is reported as a
#: warning: weak compressibility assumes under 1% (c0 >= 10 u_max).
DENSITY_DEVIATION_WARNING = 0.01


class Probe(Protocol):
    """Something measured during a run (e.g. the dam break's surge front).
    Optional attributes the runner uses where present: ``rate`` [Hz] (not
    None: sampled live at that rate, math.inf every step), ``flush(out_dir)``
    (write what was sampled so far; called with every frame and before every
    checkpoint) and ``spec()`` (the probe's table, listed in summary.json's
    ``probes`` and rebuilt by resume); see sphflow.probes."""

    def sample(self, t: float, sim: Simulation) -> None: ...

    def finish(self, out_dir: Path, charts: bool = True) -> dict[str, Any]:
        """Write the probe's files (its charts only if ``charts``: a run
        stopped by Ctrl-C writes data, not pictures, to exit at once);
        return entries for summary.json."""
        ...


#: summary.json's own entries (a probe's entry is keyed by its name).
SUMMARY_KEYS = frozenset({"sphflow_version", "scene", "status", "error", "warnings", "scene_warnings", "dim", "n_particles", "n_fluid",
                          "n_wall", "n_steps", "n_neighbor_builds", "t_end", "t_end_requested", "wall_s", "phase_s", "elapsed_s",
                          "particle_steps_per_s", "dt_min", "dt_max", "max_density_deviation", "n_outside", "outside", "n_frames",
                          "threads", "machine", "params", "config", "plan", "probes", "final_png_renderer"})

#: The checkpoint a run keeps in its directory (replaced atomically each time).
CHECKPOINT_NAME = "checkpoint.npz"

#: What marks a directory as a sphflow run (see :func:`prepare_run_dir`).
RUN_MARKERS = ("summary.json", "run.pvd", CHECKPOINT_NAME, "frames")


def prepare_run_dir(out_dir: os.PathLike | str, overwrite: bool = False) -> Path:
    """The run directory policy of the command line: a new or empty directory
    is used; one holding a sphflow run is refused unless ``overwrite`` (then
    it is cleared first); anything else in the way (a file, a directory of
    other files, one that cannot be written) is a ValueError saying so."""
    import shutil

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: is a file, not a directory; give a new directory")
    if out.is_dir() and any(out.iterdir()):
        if not any((out / name).exists() for name in RUN_MARKERS):
            raise ValueError(f"--out {out}: the directory holds other files (not a sphflow run); give a new or empty directory")
        if not overwrite:
            raise ValueError(f"--out {out}: holds a sphflow run already; add --overwrite to replace it, or "
                             f"`sphflow resume {out}` to continue it")
        for child in out.iterdir():
            shutil.rmtree(child) if child.is_dir() and not child.is_symlink() else child.unlink()
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".sphflow-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise ValueError(f"--out {out}: cannot write there ({err.strerror or err})") from None
    return out


def _count(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name}: expected a whole number, got {value!r}")
    if value < 1:
        raise ValueError(f"{name}: must be at least 1, got {value}")
    return int(value)


def sample_times(plan: dict[str, Any], t_end: float) -> np.ndarray:
    """The times a run samples its probes at, to ``t_end``: the original
    run's grid (``plan``: its t_end and n_samples), continued at the same
    interval beyond it, and ``t_end`` itself last. A resumed run thus stops
    where the uninterrupted run did."""
    t0, n = float(plan["t_end"]), int(plan["n_samples"])
    grid = np.linspace(0.0, t0, n + 1)[1:]
    if t_end > t0:
        interval = t0 / n
        k = np.arange(n + 1, int(math.ceil(t_end / interval)) + 1)
        grid = np.concatenate([grid, k * interval])
    grid = grid[grid < t_end * (1 - 1e-12)]
    return np.append(grid, t_end)


def run(
    scene: Scene,
    out_dir: os.PathLike | str,
    t_end: float,
    *,
    n_frames: int = 50,
    frame_dt: Optional[float] = None,
    samples_per_frame: int = 4,
    threads: Optional[int] = None,
    progress: bool = True,
    probes: Sequence[Probe] = (),
    picture: bool = True,
    checkpoint_every: Optional[float] = None,
    probe_rate: Optional[float] = None,
    **solver_options: Any,
) -> dict[str, Any]:
    """Run ``scene`` to ``t_end`` [s], writing into ``out_dir`` (every file
    atomically: a temporary name, then a rename):

    - ``frames/frame_*.vtp`` (n_frames + 1 of them; or, with ``frame_dt`` [s],
      one every frame_dt and one at t_end) and ``run.pvd``;
    - ``summary.json``, written at the start (status "running") and again
      with every frame, then with the final status (completed, interrupted,
      diverged or failed) and the error;
    - ``checkpoint.npz`` every ``checkpoint_every`` simulated seconds (if
      given) and at every stop but a divergence (see :func:`resume`);
    - ``final.png`` (the last frame coloured by speed), unless picture=False;
    - whatever the probes write. A probe with a ``rate`` [Hz] (the probes
      of :mod:`sphflow.probes`; ``probe_rate`` gives one to those without)
      samples live: at t = 0 and at the end of the first step at or after
      each multiple of 1/rate (math.inf: every step), without changing the
      steps the run takes; the others are sampled n_frames *
      samples_per_frame times. The probes of :mod:`sphflow.probes` (and
      :class:`sphflow.probes.ProbeSpec` tables, built with the scene's
      settings) rewrite their CSV with every frame and checkpoint, are
      listed in summary.json's ``probes``, and are continued by ``resume``.

    Returns the summary. Raises DivergenceError (after writing everything,
    plus ``frames/diverged.vtp`` with the failed state) if the run diverges,
    KeyboardInterrupt (after a last frame and a checkpoint) on Ctrl-C, and
    OSError (after recording it in summary.json, if that can be written) if
    a file cannot be written.
    """
    if isinstance(t_end, bool) or not isinstance(t_end, numbers.Real) or not (np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end: must be a positive finite time, got {t_end!r}")
    n_frames = _count("n_frames", n_frames)
    samples_per_frame = _count("samples_per_frame", samples_per_frame)
    _check_interval(checkpoint_every)
    probes = _run_probes(probes, scene, probe_rate)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sim = scene.simulation(threads=threads, **solver_options)
    if frame_dt is not None:
        _sample_times(float(t_end), n_frames, samples_per_frame, frame_dt)  # checks frame_dt before anything is written
    plan = {"t_end": float(t_end), "n_samples": n_frames * samples_per_frame, "samples_per_frame": samples_per_frame,
            "checkpoint_every": checkpoint_every, "frame_dt": frame_dt, "probe_rate": probe_rate}
    info = {"scene": scene.name, "dim": scene.dim, "n_fluid": scene.n_fluid, "n_wall": scene.n_wall, "params": scene.params,
            "warnings": scene.resolution_warnings()}
    frames = FrameSeries(out)
    return _drive(info, sim, frames, plan, float(t_end), out, progress=progress, probes=probes, picture=picture, first=True)


def resume(run_dir: os.PathLike | str, t_end: Optional[float] = None, *, threads: Optional[int] = None, progress: bool = True,
           picture: bool = True, motions: Optional[list[Motion]] = None) -> dict[str, Any]:
    """Continue the run in ``run_dir`` from its checkpoint to ``t_end`` [s]
    (default: the time it was asked to reach). The steps are those the run
    would have taken had it never stopped, bit for bit, on any thread
    count. Frames after the checkpoint are replaced. The probes listed in
    summary.json's ``probes`` go on: their records are kept up to the
    checkpoint's time and continued, sample for sample as had the run never
    stopped; other probes (the front, a control volume) are not resumed.
    ``motions``: the wall bodies' motions again, needed where one is a
    :class:`~sphflow.motion.Prescribed` Python function (a checkpoint keeps
    the analytic ones; see docs/motion.md)."""
    out = Path(run_dir)
    path = out / CHECKPOINT_NAME
    if not path.is_file():
        raise ValueError(f"{out}: no {CHECKPOINT_NAME} to resume from; is this the --out directory of a run?")
    summary_path = out / "summary.json"
    try:
        old = json.loads(summary_path.read_text(encoding="utf-8"))
        plan = old["plan"]
        info = {key: old[key] for key in ("scene", "dim", "n_fluid", "n_wall", "params")}
        info["warnings"] = old.get("scene_warnings", [])
        # What the probes that do not go on wrote into the summary (the dam
        # break's front, a control volume): kept, and said to cover the first
        # part only. The live probes listed in "probes" go on (below).
        live = {table.get("name") for table in old.get("probes", []) if isinstance(table, dict)}
        info["earlier_entries"] = {key: value for key, value in old.items() if key not in SUMMARY_KEYS and key not in live}
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"{summary_path}: cannot read the run's summary ({type(err).__name__}: {err})") from None
    sim = Simulation.load(path, threads=threads, motions=motions)
    if info["earlier_entries"]:
        info["warnings"] = info["warnings"] + [probes_not_resumed(info["earlier_entries"], sim.time)]
    target = float(old.get("t_end_requested", plan["t_end"])) if t_end is None else t_end
    if isinstance(target, bool) or not isinstance(target, numbers.Real) or not np.isfinite(target):
        raise ValueError(f"--t-end: must be a finite time, got {target!r}")
    if target < sim.time:
        raise ValueError(f"--t-end: {target:g} s is earlier than the checkpoint's time {sim.time:g} s")
    from .probes import probes_from_table

    try:
        probes = probes_from_table(old.get("probes", []), sim.config, where=f"{summary_path}: probes")
        for probe in probes:
            probe.resume(out, sim.time)
    except (ValueError, TypeError, OSError) as err:
        raise ValueError(f"cannot resume the probes: {err}") from None
    frames = FrameSeries(out, keep_until=sim.time)
    return _drive(info, sim, frames, plan, float(target), out, progress=progress, probes=probes, picture=picture, first=False)


def _run_probes(probes: Sequence[Any], scene: Scene, probe_rate: Optional[float]) -> list[Any]:
    """The run's probes: tables built with the scene's settings, and
    ``probe_rate`` [Hz] given to the live-capable ones without a rate."""
    from .probes import ProbeSpec, _check_rate, _Probe

    try:
        probe_rate = _check_rate(probe_rate)
    except (TypeError, ValueError) as err:
        raise type(err)(f"probe_rate: {str(err).partition(': ')[2]}") from None
    built = [p.build(scene.config) if isinstance(p, ProbeSpec) else p for p in probes]
    names = [p.name for p in built if isinstance(p, _Probe)]
    for name in names:
        if names.count(name) > 1:
            raise ValueError(f"probes: two probes are named {name!r} (each writes NAME.csv)")
    for p in built:
        if isinstance(p, _Probe):
            if p.name in SUMMARY_KEYS:
                raise ValueError(f"probes: {p.name!r} names an entry of summary.json; give the probe another name")
            if p.dim != scene.dim:
                raise ValueError(f"probes: {p.name!r} is {p.dim}D but the scene is {scene.dim}D")
            if p.rate is None:
                p.rate = probe_rate
    return built


class _LiveSchedule:
    """When the live probes (those with a rate) are due: probe p's k-th
    sample at k / rate_p, taken at the end of the first step that ends at
    or after it (to within TOLERANCE of an interval, so that a due time on
    a frame time is taken there); rate math.inf: after every step. The run
    pauses at those step ends (``advance_to(..., pause_at=)``), which leaves
    its steps unchanged."""

    TOLERANCE = 1e-9

    def __init__(self, probes: Sequence[Any], sim: Simulation) -> None:
        self.probes = [p for p in probes if getattr(p, "rate", None) is not None]
        # From each probe's last sample: a resumed run takes up the records
        # where they end, and a sample missed by an interrupt while the
        # probes were sampling (its state is the checkpoint's) is taken now.
        self.last = [p.t[-1] if getattr(p, "t", None) else sim.time for p in self.probes]
        self.due = [self._next(p.rate, last) for p, last in zip(self.probes, self.last)]
        self.sample_due(sim)

    def _next(self, rate: float, t: float) -> float:
        """The pause time of the first sample due after time t."""
        if math.isinf(rate):
            return math.nextafter(t, math.inf)
        k = math.floor(t * rate + self.TOLERANCE) + 1
        return (k - self.TOLERANCE) / rate

    def pause_at(self) -> float:
        return min(self.due, default=math.inf)

    def sample_due(self, sim: Simulation) -> None:
        t = sim.time
        for n, probe in enumerate(self.probes):
            if t >= self.due[n] and t > self.last[n]:
                probe.sample(t, sim)
                self.last[n] = t
                self.due[n] = self._next(probe.rate, t)


def _catch_up(probes: Sequence[Any], times: np.ndarray, sim: Simulation) -> None:
    """On resume: a probe of the sample grid that misses the sample at the
    checkpoint's time (an interrupt while the probes were sampling) takes it."""
    if not np.any(np.isclose(times, sim.time, rtol=1e-12, atol=0.0)):
        return
    for probe in probes:
        if getattr(probe, "rate", None) is None and getattr(probe, "t", None) and probe.t[-1] < sim.time:
            probe.sample(sim.time, sim)


def _advance(sim: Simulation, target: float, live: _LiveSchedule) -> None:
    """Step to ``target``, sampling the live probes on the way."""
    while sim.time < target:
        pause = live.pause_at()
        if pause < target:
            sim.advance_to(target, pause_at=pause)
        else:
            sim.advance_to(target)
        live.sample_due(sim)


def _flush(probes: Sequence[Any], out: Path) -> None:
    for probe in probes:
        if hasattr(probe, "flush"):
            probe.flush(out)


def probes_not_resumed(entries: dict[str, Any], t: float) -> str:
    """The warning of a resumed run whose probes sampled its first part only."""
    return (f"probes are not resumed: {', '.join(sorted(entries))} in summary.json and the probes' files cover the run until its "
            f"first stop only (t <= {t:g} s, the checkpoint); `sphflow flux` over the frames covers the whole run")


def _check_interval(value: Any) -> None:
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (math.isfinite(value) and value > 0):
        raise ValueError(f"checkpoint_every: must be a positive finite time [s], got {value!r}")


def _drive(info: dict[str, Any], sim: Simulation, frames: "FrameSeries", plan: dict[str, Any], t_end: float, out: Path, *,
           progress: bool, probes: Sequence[Probe], picture: bool, first: bool) -> dict[str, Any]:
    per_frame = int(plan["samples_per_frame"])
    if plan.get("frame_dt") is not None:
        times, is_frame = _sample_times(t_end, 0, per_frame, plan["frame_dt"])
    else:
        times = sample_times(plan, t_end)
        is_frame = (np.arange(1, len(times) + 1) % per_frame == 0) | (np.arange(1, len(times) + 1) == len(times))
    every = plan.get("checkpoint_every")
    started = time.perf_counter()

    specs = [probe.spec() for probe in probes if hasattr(probe, "spec")]

    def summary(status: str, error: Optional[str] = None) -> dict[str, Any]:
        s = _summary(info, sim, t_end, status, error, time.perf_counter() - started, len(frames.entries))
        s["plan"] = plan
        s["probes"] = specs
        s.update(info.get("earlier_entries", {}))
        return s

    status, error = "completed", None
    bar = None
    try:
        if first:
            frames.write(0.0, sim)
            for probe in probes:
                probe.sample(0.0, sim)
        _flush(probes, out)
        write_json(out / "summary.json", summary("running"))
        from .probes import _Probe

        # The probes of sphflow.probes record in the core's step loop; other
        # live probes (a rate, no recorder) are sampled at pauses.
        recorded = [p for p in probes if isinstance(p, _Probe) and p.rate is not None]
        for probe in recorded:
            probe.attach(sim)
        live = _LiveSchedule([p for p in probes if not any(p is q for q in recorded)], sim)
        if not first:
            _catch_up(probes, times, sim)
        next_checkpoint = (math.floor(sim.time / every) + 1) * every if every else math.inf
        bar = _progress_bar(t_end, info["scene"], progress, sim.time)
        for k, t in enumerate(times, start=1):
            if t <= sim.time:
                continue
            _advance(sim, float(t), live)
            for probe in probes:
                if getattr(probe, "rate", None) is None:
                    probe.sample(float(t), sim)
            if is_frame[k - 1]:
                frames.write(float(t), sim)
                _flush(probes, out)
                write_json(out / "summary.json", summary("running"))
            if float(t) >= next_checkpoint:
                # The records reach the checkpoint, so that a resume continues them.
                _flush(probes, out)
                sim.save(out / CHECKPOINT_NAME)
                next_checkpoint = (math.floor(float(t) / every) + 1) * every
            if bar is not None:
                stats = sim.stats()
                rate = sim.n_particles * stats["n_steps"] / max(stats["wall_s"], 1e-9)
                bar.set_postfix_str(f"{stats['n_steps']} steps, {rate / 1e6:.1f} M particle-steps/s", refresh=False)
                bar.update(float(t) - bar.n)
        sim.save(out / CHECKPOINT_NAME)
    except DivergenceError as err:
        status, error = "diverged", str(err)
        _best_effort(lambda: write_state(out / "frames" / "diverged.vtp", sim))
        raise
    except KeyboardInterrupt:
        status, error = "interrupted", "interrupted by the user"
        with _no_interrupts():
            if not frames.entries or frames.entries[-1][0] < sim.time:
                _best_effort(lambda: frames.write(sim.time, sim))
            _best_effort(lambda: sim.save(out / CHECKPOINT_NAME))
        raise
    except OSError as err:
        status, error = "failed", f"{type(err).__name__}: {err}"
        raise
    except Exception as err:  # e.g. a time step the core refuses mid-run: not "completed"
        status, error = "failed", f"{type(err).__name__}: {err}"
        raise
    finally:
        with _no_interrupts():
            if bar is not None:
                bar.close()
            result = summary(status, error)
            for probe in probes:
                entries = _best_effort(lambda: _finish(probe, out, charts=status != "interrupted"))
                result.update(entries or {})
            if picture and frames.entries and status in ("completed", "diverged"):
                renderer = _best_effort(lambda: final_picture(out, frames.entries, sim.config.to_dict(), info["scene"]))
                if renderer is not None:
                    result["final_png_renderer"] = renderer
            _best_effort(lambda: write_json(out / "summary.json", result))
    return result


def _finish(probe: Any, out: Path, charts: bool) -> Any:
    """``probe.finish(out)``, without its charts where it can leave them out
    (a probe of your own may take ``out`` alone)."""
    if "charts" in inspect.signature(probe.finish).parameters:
        return probe.finish(out, charts=charts)
    return probe.finish(out)


def _best_effort(write: Callable[[], Any]) -> Any:
    """``write()``, or None if the disk refuses it: once a run has failed or
    stopped, what can still be written is written, and the first error is
    the one reported."""
    try:
        return write()
    except OSError:
        return None


@contextmanager
def _no_interrupts() -> Iterator[None]:
    """Hold off a second Ctrl-C while a stopped run writes its last files
    (in the main thread, where Python delivers signals)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _sample_times(t_end: float, n_frames: int, samples_per_frame: int, frame_dt: Optional[float]):
    """(times of the samples after t = 0, whether each is also a frame):
    ``samples_per_frame`` samples per frame interval, the frames equally spaced
    (n_frames of them) or every ``frame_dt`` [s] with a last one at t_end."""
    if frame_dt is None:
        frame_times = np.linspace(0.0, t_end, n_frames + 1)
    else:
        if not (np.isfinite(frame_dt) and 0 < frame_dt <= t_end):
            raise ValueError(f"frame_dt: must be a positive time no longer than t_end = {t_end} s, got {frame_dt}")
        # A last interval shorter than a thousandth of frame_dt is merged into the one before.
        count = int(np.floor(t_end / frame_dt + 1e-3))
        frame_times = np.append(np.arange(count + 1) * frame_dt, t_end)
        frame_times = frame_times[np.append(np.diff(frame_times) > 1e-3 * frame_dt, True)]
        frame_times[-1] = t_end
    times = np.concatenate([np.linspace(a, b, samples_per_frame + 1)[1:] for a, b in zip(frame_times[:-1], frame_times[1:])])
    is_frame = np.zeros(len(times), dtype=bool)
    is_frame[samples_per_frame - 1::samples_per_frame] = True
    return times, is_frame


def density_warnings(max_density_deviation: float) -> list[str]:
    """The summary's warnings about compressibility (empty when under 1%)."""
    if max_density_deviation > DENSITY_DEVIATION_WARNING:
        return [f"max |rho/rho0 - 1| = {max_density_deviation:.3g} exceeds {DENSITY_DEVIATION_WARNING:g}: "
                "the flow is not weakly compressible everywhere (raise c0, or expect it at impacts)"]
    return []


def _progress_bar(t_end: float, name: str, enabled: bool, start: float = 0.0):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=t_end, initial=start, unit="s", desc=name, mininterval=0.5,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| t = {n:.3f}/{total:.3f} s [{elapsed}<{remaining}{postfix}]")


def outside_list(sim: Simulation) -> list[dict[str, Any]]:
    """The summary's list of the particles that left the domain: {id, t [s]}, by time then id."""
    exits = sim.exits()
    rows = sorted(zip(exits["time"].tolist(), exits["id"].tolist()))
    return [{"id": int(i), "t": float(t)} for t, i in rows]


def _summary(info: dict[str, Any], sim: Simulation, t_end: float, status: str, error: Optional[str], elapsed: float,
             n_frames: int) -> dict[str, Any]:
    stats = sim.stats()
    wall_s = stats["wall_s"]
    steps = stats["n_steps"]
    warnings = info.get("warnings", []) + density_warnings(stats["max_density_deviation"])
    return {
        "sphflow_version": __version__,
        "scene": info["scene"],
        "status": status,
        "error": error,
        "warnings": warnings,
        "scene_warnings": info.get("warnings", []),
        "dim": info["dim"],
        "n_particles": sim.n_particles,
        "n_fluid": info["n_fluid"],
        "n_wall": info["n_wall"],
        "n_steps": steps,
        "n_neighbor_builds": stats["n_neighbor_builds"],
        "t_end": stats["time"],
        "t_end_requested": t_end,
        "wall_s": wall_s,
        "phase_s": stats["phase_s"],
        "elapsed_s": elapsed,
        "particle_steps_per_s": sim.n_particles * steps / wall_s if wall_s > 0 else None,
        "dt_min": stats["dt_min"],
        "dt_max": stats["dt_max"],
        "max_density_deviation": stats["max_density_deviation"],
        "n_outside": sim.n_outside,
        "outside": outside_list(sim),
        "n_frames": n_frames,
        "threads": sim.config.threads or os.cpu_count(),
        "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count()},
        "params": info["params"],
        "config": sim.config.to_dict(),
    }
