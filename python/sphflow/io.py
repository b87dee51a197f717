"""A run directory's files, written and read back.

Writing: VTK frames (``frames/frame_*.vtp``) with a ParaView series index
(``run.pvd``) and JSON summaries (``summary.json``), each written atomically.

Reading: :func:`open_run` opens a finished (or stopped) run and gives its
frames as particle states. A run directory (written by ``sphflow.run`` /
``sphflow run``) holds ``run.pvd`` (the frame series with its times),
``frames/frame_*.vtp`` and ``summary.json`` (dimension, smoothing length,
kernel, spacing, rho0).

Masses, in order of preference: the ``masses`` given to :func:`open_run`,
the frame's ``mass`` point array (sphflow writes one), or, for frames
without it, the rule of the built-in scenes: each particle holds the mass of
its lattice cell at its initial density, m = rho(t = 0) * spacing^dim, with
rho(t = 0) read from the first frame (rows keep their order across frames).
"""

from __future__ import annotations

import json
import math
import os
import xml.etree.ElementTree as ElementTree
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Optional, Sequence
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .state import ParticleState


def temporary_name(path: Path) -> Path:
    """Where ``path`` is written before it is renamed into place: beside it
    (a rename within one directory is atomic), keeping the extension, which
    VTK and matplotlib read the format from."""
    path = Path(path)
    return path.with_name(f"{path.stem}.tmp{path.suffix}")


@contextmanager
def atomic_path(path: os.PathLike | str) -> Iterator[Path]:
    """A temporary path to write ``path`` through: renamed onto ``path`` when
    the block succeeds, removed when it fails (a full disk, an interrupt), so
    that ``path`` is either the old file or the whole new one."""
    path = Path(path)
    tmp = temporary_name(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextmanager
def _vtk_quiet() -> Iterator[None]:
    """Hold back VTK's error and warning output (printed from C++) for a block."""
    from vtkmodules.vtkCommonCore import vtkObject

    previous = vtkObject.GetGlobalWarningDisplay()
    vtkObject.GlobalWarningDisplayOff()
    try:
        yield
    finally:
        vtkObject.SetGlobalWarningDisplay(previous)


def _points3(positions: NDArray[np.float64]) -> NDArray[np.float64]:
    """VTK points are 3D: pad 2D positions with z = 0."""
    if positions.shape[1] == 3:
        return positions
    return np.hstack([positions, np.zeros((len(positions), 3 - positions.shape[1]))])


def write_vtp(path: Path, positions, velocities, densities, pressures, kinds, masses) -> None:
    """One frame as VTK PolyData: points with vertex cells and the fields
    velocity (N, 3) [m/s], speed [m/s], pressure [Pa], density [kg/m^3],
    mass [kg, kg/m in 2D], kind, id."""
    import pyvista as pv

    cloud = pv.PolyData(_points3(positions))
    cloud.point_data["velocity"] = _points3(velocities)
    cloud.point_data["speed"] = np.linalg.norm(velocities, axis=1)
    cloud.point_data["pressure"] = pressures
    cloud.point_data["density"] = densities
    cloud.point_data["mass"] = masses
    cloud.point_data["kind"] = np.asarray(kinds, dtype=np.uint8)
    cloud.point_data["id"] = np.arange(len(positions), dtype=np.int64)
    with atomic_path(path) as tmp:
        cloud.save(str(tmp), binary=True)


class FrameSeries:
    """Frames under ``out_dir/frames`` and the ``run.pvd`` index that ParaView
    and PyVista open as a time series. The index is rewritten after every
    frame, so a run that stops early leaves a readable series."""

    def __init__(self, out_dir: Path, keep_until: Optional[float] = None) -> None:
        """A new series, or with ``keep_until`` [s] the series already in
        ``out_dir`` up to that time (a resumed run): later frames, and frame
        files the index does not list, are removed."""
        self.out_dir = Path(out_dir)
        self.frames_dir = self.out_dir / "frames"
        self.frames_dir.mkdir(parents=True, exist_ok=True)
        self.entries: list[tuple[float, str]] = []
        #: Other blocks of the index (the free surfaces of `sphflow surface`, part 1): (part, time, file).
        self.others: list[tuple[int, float, str]] = []
        if keep_until is not None and self.pvd_path.is_file():
            listing = read_pvd(self.pvd_path)
            self.entries = [(t, f) for part, t, f in listing if part == FRAME_PART and t <= keep_until and (self.out_dir / f).is_file()]
            self.others = [(part, t, f) for part, t, f in listing if part != FRAME_PART and t <= keep_until]
            listed = {self.out_dir / f for _, f in self.entries}
            for path in self.frames_dir.glob("frame_*.vtp"):
                if path not in listed:
                    path.unlink()
            self._write_index()

    @property
    def pvd_path(self) -> Path:
        return self.out_dir / "run.pvd"

    def write(self, t: float, sim) -> Path:
        """Write the simulation's current state as the next frame at time t [s]."""
        name = f"frame_{self._next_number():05d}.vtp"
        path = self.frames_dir / name
        write_state(path, sim)
        self.entries.append((t, f"frames/{name}"))
        self._write_index()
        return path

    def _next_number(self) -> int:
        numbers = [int(Path(f).stem.split("_")[-1]) for _, f in self.entries if Path(f).stem.split("_")[-1].isdigit()]
        return max(numbers, default=-1) + 1

    def _write_index(self) -> None:
        write_pvd(self.pvd_path, [(FRAME_PART, t, f) for t, f in self.entries] + self.others)


#: The block of a run.pvd entry: the particle frames are part 0; `sphflow
#: surface` adds the free surfaces as part 1, so that ParaView opens both
#: as one multiblock series (readers of the frames take part 0 only).
FRAME_PART = 0
SURFACE_PART = 1


def read_pvd(path: Path) -> list[tuple[int, float, str]]:
    """The (part, time [s], file) entries of a .pvd index (a missing part is 0);
    ValueError naming the file if it cannot be read."""
    try:
        datasets = ElementTree.parse(path).getroot().iter("DataSet")
        return [(int(e.attrib.get("part", "0") or 0), float(e.attrib["timestep"]), e.attrib["file"]) for e in datasets]
    except (ElementTree.ParseError, KeyError, ValueError) as err:
        raise ValueError(f"cannot read the frame index {path}: {err}") from None


def write_pvd(path: Path, entries: Sequence[tuple[int, float, str]]) -> None:
    """A .pvd index of (part, time [s], file) entries, in time order (parts in
    order within a time), written atomically."""
    lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">', "  <Collection>"]
    lines += [f'    <DataSet timestep="{t:.9g}" group="" part="{part}" file={quoteattr(f)}/>'
              for part, t, f in sorted(entries, key=lambda e: (e[1], e[0]))]
    lines += ["  </Collection>", "</VTKFile>", ""]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines), encoding="utf-8")


def write_state(path: Path, sim) -> None:
    write_vtp(path, sim.positions(), sim.velocities(), sim.densities(), sim.pressures(), sim.kinds(), sim.masses())


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


def write_json(path: Path, data: dict) -> None:
    """JSON with numpy values converted and non-finite numbers as null."""
    text = json.dumps(_jsonable(data), indent=2) + "\n"
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


@dataclass(frozen=True)
class RunFrames:
    """The frames of a run: ``times`` [s] and ``paths`` in order, with the
    run's ``summary`` (from summary.json)."""

    run_dir: Path
    times: tuple[float, ...]
    paths: tuple[Path, ...]
    summary: dict[str, Any]
    given_masses: Optional[np.ndarray] = None

    @property
    def dim(self) -> int:
        return int(self.summary["dim"])

    @property
    def config(self) -> dict[str, Any]:
        return self.summary["config"]

    @property
    def h(self) -> float:
        return float(self.config["h"])

    @property
    def kernel(self) -> str:
        return str(self.config["kernel"])

    @property
    def spacing(self) -> float:
        return float(self.config["spacing"])

    def masses(self) -> np.ndarray:
        """(N,) [kg, kg/m in 2D]: the given masses, or rho(t = 0) * spacing^dim
        from the first frame (see the module doc)."""
        if self.given_masses is not None:
            return self.given_masses
        cached = self.__dict__.get("_rule_masses")
        if cached is None:
            first = self._read(0)
            if "mass" in first.point_data:
                cached = np.asarray(first.point_data["mass"], np.float64)
            else:
                cached = np.asarray(first.point_data["density"], np.float64) * self.spacing**self.dim
            object.__setattr__(self, "_rule_masses", cached)
        return cached

    def _read(self, index: int):
        import pyvista as pv

        path = self.paths[index]
        try:
            # VTK prints a damaged file's errors from C++; this names the file instead.
            with pv.vtk_verbosity("off"), _vtk_quiet():
                frame = pv.read(str(path))
        except Exception as err:  # VTK reports unreadable files in many ways
            raise ValueError(f"cannot read frame {path}: {err}") from None
        if frame.n_points == 0 or "kind" not in frame.point_data:
            raise ValueError(f"cannot read frame {path}: truncated or not a sphflow frame (no particles with their point arrays)")
        return frame

    @property
    def domain(self) -> tuple[list[float], list[float]]:
        return list(self.config["domain_lo"]), list(self.config["domain_hi"])

    def __len__(self) -> int:
        return len(self.paths)

    def state(self, index: int) -> ParticleState:
        """Frame ``index`` as a ParticleState."""
        path = self.paths[index]
        frame = self._read(index)
        data = frame.point_data
        missing = [name for name in ("velocity", "density", "pressure", "kind") if name not in data]
        if missing:
            raise ValueError(f"frame {path} lacks the point arrays {missing}")
        d = self.dim
        n = frame.n_points
        # Masses given explicitly win; then the frame's own; then the scenes' rule.
        if self.given_masses is not None:
            masses = self.given_masses
        elif "mass" in data:
            masses = np.asarray(data["mass"], np.float64)
        else:
            masses = self.masses()
        if len(masses) != n:
            raise ValueError(f"frame {path} has {n} particles but {len(masses)} masses were given")
        return ParticleState(np.asarray(frame.points, np.float64)[:, :d], np.asarray(data["velocity"], np.float64)[:, :d],
                             np.asarray(data["density"], np.float64), np.asarray(data["pressure"], np.float64), masses,
                             np.asarray(data["kind"]).astype(np.uint8), self.times[index])

    def states(self) -> Iterator[ParticleState]:
        for k in range(len(self)):
            yield self.state(k)


def open_run(run_dir: os.PathLike | str, masses: Optional[ArrayLike] = None) -> RunFrames:
    """The frames of the run in ``run_dir``; ``masses`` (N,), if given, are
    the particles' masses (otherwise see the module doc).

    Raises ValueError naming the problem: no such directory, no frames
    (``run.pvd`` missing or empty), or no ``summary.json`` (it is written when
    a run ends, so a run still going has none yet).
    """
    root = Path(run_dir)
    if not root.is_dir():
        raise ValueError(f"run directory not found: {root}")
    pvd = root / "run.pvd"
    if not pvd.is_file():
        found = len(list((root / "frames").glob("*.vtp"))) if (root / "frames").is_dir() else 0
        extra = f" ({found} frames/*.vtp without the index)" if found else ""
        raise ValueError(f"no frames in {root}: run.pvd is missing{extra}; is this the --out directory of a run?")
    entries = [(t, root / f) for part, t, f in read_pvd(pvd) if part == FRAME_PART]
    if not entries:
        raise ValueError(f"no frames in {root}: run.pvd lists none")
    absent = [str(p) for _, p in entries if not p.is_file()]
    if absent:
        raise ValueError(f"{len(absent)} frames listed in {pvd} are missing, e.g. {absent[0]}")
    summary_path = root / "summary.json"
    if not summary_path.is_file():
        raise ValueError(f"{summary_path} is missing: it holds the run's h, kernel, spacing and rho0 "
                         "(a run writes it when it ends; is the run still going?)")
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{summary_path}: cannot read the run's summary: {err}") from None
    if not isinstance(summary, dict):
        raise ValueError(f"{summary_path}: expected a JSON object, got {type(summary).__name__}")
    for key in ("h", "kernel", "spacing", "rho0", "domain_lo", "domain_hi"):
        if key not in summary.get("config", {}):
            raise ValueError(f"{summary_path}: config.{key} is missing")
    if summary.get("dim") not in (2, 3):
        raise ValueError(f"{summary_path}: dim must be 2 or 3, got {summary.get('dim')!r}")
    order = np.argsort([t for t, _ in entries], kind="stable")
    given = None
    if masses is not None:
        given = np.asarray(masses, dtype=np.float64)
        if given.ndim != 1 or not np.all(np.isfinite(given)) or np.any(given <= 0):
            raise ValueError(f"masses: expected a 1-D array of positive masses, got shape {given.shape}")
    return RunFrames(root, tuple(entries[k][0] for k in order), tuple(entries[k][1] for k in order), summary, given)

