"""TOML scene files: ``sphflow run SCENE.toml`` (every key: docs/scene-file.md).

A file holds ``[scene]`` (dimension, spacing, end time, gravity, ...),
``[solver]`` (any model or run setting of sphflow.SolverConfig),
``[[fluid]]`` and ``[[wall]]`` regions (one shape each), ``[output]``,
``[[control_volume]]``, ``[[probe]]`` and ``[sweep]`` (a study of the file:
sweep_table.py). Paths are relative to the file.
An unknown key or a wrong value raises ValueError (TypeError for a wrong
type) in one line naming the file, the table, the key and the value.
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional

from ..config import SETTINGS, SolverConfig
from .builder import SceneBuilder
from .shapes import Ball, Box, Cylinder, Mesh, Polygon, mesh_section

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

_REQUIRED = object()

#: The keys naming a region's shape, and the tables they may appear in.
FLUID_SHAPES = ("box", "circle", "sphere", "cylinder", "polygon", "mesh")
WALL_SHAPES = ("tank",) + FLUID_SHAPES

#: The motions of a [[wall]] (the key of its motion table) and their
#: sphflow.motion types: sine and rotation are sinusoidal (a shake table, a flap).
MOTIONS = {"fixed": "fixed", "translation": "translation", "sine": "sine_translation", "rotation": "sine_rotation"}

#: The keys of [scene].
SCENE_KEYS = ("dim", "dx", "t_end", "gravity", "h_over_dx", "rho0", "c0", "gamma", "origin", "domain", "periodic", "max_particles",
              "name", "perturb", "seed")

#: [solver] takes the model and run settings; the scene settings come from [scene].
SOLVER_KEYS = {s.name: s for s in SETTINGS if s.group in ("model", "run")}


def _show(value: Any) -> str:
    text = repr(value) if not isinstance(value, str) else f'"{value}"'
    return text if len(text) <= 80 else text[:77] + "..."


class _Table:
    """A TOML table being read: takes keys with their types, then refuses the rest."""

    def __init__(self, data: Any, where: str, file: Path, keys: tuple[str, ...] = ()) -> None:
        if not isinstance(data, dict):
            raise TypeError(f"{file.name}: {where} must be a table, got {_show(data)}")
        self.data = dict(data)
        self.where = where
        self.file = file
        self.known: list[str] = list(keys)
        if keys:  # unknown keys first: a misspelt key is the likelier mistake than a missing one
            self.done()

    def error(self, key: str, value: Any, what: str, kind: type = ValueError) -> Exception:
        err = kind(f"{self.file.name}: {self.where} {key} = {_show(value)}: {what}")
        err.located = True  # type: ignore[attr-defined]  (a nested table's error keeps its own place)
        return err

    def has(self, key: str) -> bool:
        return key in self.data

    def take(self, key: str, check: Callable[[Any], Any], default: Any = _REQUIRED) -> Any:
        if key not in self.known:
            self.known.append(key)
        if key not in self.data:
            if default is _REQUIRED:
                raise ValueError(f"{self.file.name}: {self.where} needs the key {key}")
            return default
        value = self.data.pop(key)
        try:
            return check(value)
        except (TypeError, ValueError) as err:
            if getattr(err, "located", False):
                raise
            if isinstance(err, ValueError):
                raise self.error(key, value, str(err)) from None
            raise self.error(key, value, str(err), TypeError) from None

    def done(self) -> None:
        import difflib

        for key, value in self.data.items():
            if key in self.known:
                continue
            close = difflib.get_close_matches(key, self.known, n=1)
            hint = f"did you mean {close[0]}? " if close else ""
            raise self.error(key, value, f"unknown key ({hint}known here: {', '.join(self.known)})")


def _number(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError("expected a number")
    if not math.isfinite(value):
        raise ValueError("expected a finite number")
    return float(value)


def _positive(value: Any) -> float:
    v = _number(value)
    if v <= 0:
        raise ValueError("expected a positive number")
    return v


def _count(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError("expected a whole number")
    if value < 1:
        raise ValueError("expected a whole number >= 1")
    return value


def _whole(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError("expected a whole number")
    if value < 0:
        raise ValueError("expected a whole number >= 0")
    return value


def _perturbation(value: Any) -> float:
    from ..scenarios.scene import check_perturbation

    return check_perturbation(_number(value), "perturb")


def _boolean(value: Any) -> bool:
    if not isinstance(value, bool):
        raise TypeError("expected true or false")
    return value


def _text(value: Any) -> str:
    if not isinstance(value, str):
        raise TypeError("expected a string")
    return value


def _vector(dim: int) -> Callable[[Any], list[float]]:
    def check(value: Any) -> list[float]:
        if not isinstance(value, list) or len(value) != dim:
            raise ValueError(f"expected a list of {dim} numbers")
        return [_number(v) for v in value]

    return check


def _face_names(dim: int) -> Callable[[Any], list[str]]:
    """A container's open faces: a list of "x-", "x+", ... (up to the dimension), "top", "bottom"."""
    known = [f"{a}{sign}" for a in "xyz"[:dim] for sign in "-+"] + ["top", "bottom"]

    def check(value: Any) -> list[str]:
        if not isinstance(value, list) or not all(isinstance(v, str) and v in known for v in value):
            raise ValueError(f"expected a list of face names, some of {', '.join(map(repr, known))}")
        return value

    return check


def _flags(dim: int) -> Callable[[Any], list[bool]]:
    def check(value: Any) -> list[bool]:
        if not isinstance(value, list) or len(value) != dim or not all(isinstance(v, bool) for v in value):
            raise ValueError(f"expected a list of {dim} booleans (true or false)")
        return value

    return check


class _Reader:
    """Reads one scene file into a SceneBuilder and the run's options."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.name = path.name
        self.folder = path.parent

    def file(self, value: Any) -> Path:
        p = Path(_text(value))
        p = p if p.is_absolute() else self.folder / p
        if not p.is_file():
            raise ValueError(f"file not found: {p}")
        return p

    def shape(self, table: _Table, dim: int, allowed: tuple[str, ...]) -> tuple[str, Any]:
        present = [k for k in allowed if table.has(k)]
        if len(present) != 1:
            extra = f" (found {', '.join(present)})" if present else ""
            raise ValueError(f"{self.name}: {table.where} needs exactly one shape key, one of {', '.join(allowed)}{extra}")
        key = present[0]
        z = table.take("z", _number, 0.0) if key == "mesh" and dim == 2 else None
        return key, table.take(key, lambda v: self._make(key, v, dim, table, z))

    def _make(self, key: str, value: Any, dim: int, table: _Table, z: Optional[float]) -> Any:
        if key == "polygon":
            if dim != 2:
                raise ValueError("a polygon is 2D; in 3D use box, sphere, cylinder or mesh")
            return Polygon.from_csv(self.file(value)) if isinstance(value, str) else Polygon(value, name="polygon")
        if key == "mesh":
            path = self.file(value)
            return mesh_section(path, z) if dim == 2 else Mesh(path)
        sub_keys = {"box": ("min", "max"), "tank": ("min", "max", "open_top"), "circle": ("center", "radius"),
                    "sphere": ("center", "radius"), "cylinder": ("center", "radius", "axis", "length")}[key]
        sub = _Table(value, f"{table.where} {key}", self.path, sub_keys)
        vec = _vector(dim)
        shape: Any
        if key in ("box", "tank"):
            lo, hi = sub.take("min", vec), sub.take("max", vec)
            open_top = sub.take("open_top", _boolean, True) if key == "tank" else None
            shape = (Box(lo, hi), open_top) if key == "tank" else Box(lo, hi)
        elif key in ("circle", "sphere"):
            if (key == "circle") != (dim == 2):
                raise ValueError(f"a {key} is {'2D' if key == 'circle' else '3D'}; use {'sphere' if key == 'circle' else 'circle'}")
            shape = Ball(sub.take("center", vec), sub.take("radius", _positive))
        else:  # cylinder
            if dim != 3:
                raise ValueError("a cylinder is 3D; in 2D use box or polygon")
            axis = sub.take("axis", lambda v: v if isinstance(v, int) and not isinstance(v, bool) else _vector(3)(v), 2)
            shape = Cylinder(sub.take("center", vec), sub.take("radius", _positive), axis, sub.take("length", _positive))
        sub.done()
        return shape

    def motion(self, value: Any, where: str) -> Any:
        """A motion table with one key naming the motion (MOTIONS), its table
        the motion's arguments, e.g. { sine = { axis = 0, amplitude = 0.01, period = 1.0 } }."""
        try:
            from ..motion import motion_from_dict
        except ImportError:
            raise ValueError("moving walls are not available in this version of sphflow yet; leave motion out") from None
        if not isinstance(value, dict) or len(value) != 1:
            raise ValueError(f"expected a table with one key, one of {', '.join(MOTIONS)}")
        (kind, args), = value.items()
        if kind not in MOTIONS:
            raise ValueError(f"unknown motion {kind!r}; expected one of {', '.join(MOTIONS)}")
        if not isinstance(args, dict):
            raise TypeError(f"{kind}: expected a table of the motion's arguments")
        return motion_from_dict({"type": MOTIONS[kind], **args})


@dataclass
class SceneFile:
    """A scene file read and checked: the builder, the solver settings, the
    run's options and the probe and control-volume tables."""

    path: Path
    builder: SceneBuilder
    solver: dict[str, Any]
    t_end: float
    member: tuple[float, int] = (0.0, 0)  # an ensemble member's (perturb [dx], seed); perturb 0: the scene as built
    n_frames: int = 50
    frame_dt: Optional[float] = None
    checkpoint_every: Optional[float] = None
    picture: bool = True
    control_volumes: list[dict[str, Any]] = field(default_factory=list)
    probe_tables: list[dict[str, Any]] = field(default_factory=list)
    sweep: Any = None  # the [sweep] table (sweep_table.SweepTable), if any

    def scene(self, t_end: Optional[float] = None, **solver_options: Any):
        """The built Scene (``solver_options`` override [solver]; ``t_end``
        [s], the run's end time if not the file's, sizes the domain for the
        moving bodies)."""
        if t_end is not None:
            self.builder.t_end = float(t_end)
        try:
            built = self.builder.build(**{**self.solver, **solver_options})
        except (ValueError, TypeError) as err:
            raise type(err)(f"{self.path.name}: {err}") from None
        # Checked here, not on reading: a sweep checks each swept value alone.
        perturb, seed = self.member
        if perturb == 0.0 and seed != 0:
            raise ValueError(f"{self.path.name}: [scene] seed = {seed}: has no effect without perturb > 0 (the ensemble member's displacement)")
        return built.perturbed(perturb, seed) if perturb else built

    def probes(self, scene) -> list:
        """The run's probes: one ControlVolumeProbe per [[control_volume]], and
        the [[probe]] tables through sphflow.probes.probes_from_table
        (docs/probes.md)."""
        from ..flux import ControlVolumeProbe, default_max_edge

        out: list = []
        for k, cv in enumerate(self.control_volumes):
            name = cv["name"] or ("flux" if len(self.control_volumes) == 1 else f"flux_{k + 1}")
            options = dict(cv["options"])
            options.setdefault("max_edge", default_max_edge(scene.config.spacing))
            probe = ControlVolumeProbe(cv["surface"], scene.config, csv_name=f"{name}.csv", chart_name=f"{name}.png", **options)
            out.append(probe if name == "flux" else _Named(probe, name))
        if self.probe_tables:
            from ..probes import probes_from_table

            out.extend(probes_from_table(self.probe_tables, scene.config, where=f"{self.path.name}: [[probe]]"))
        return out


class _Named:
    """A control-volume probe whose summary entry is its own name (several in one run)."""

    def __init__(self, probe: Any, name: str) -> None:
        self.probe, self.name = probe, name

    def sample(self, t: float, sim) -> None:
        self.probe.sample(t, sim)

    def finish(self, out_dir, charts: bool = True) -> dict[str, Any]:
        return {self.name: self.probe.finish(out_dir, charts)["flux"]}


def load_scene_file(path: os.PathLike | str, overrides: Optional[dict[str, Any]] = None) -> SceneFile:
    """Read and check a TOML scene file (see docs/scene-file.md); ``overrides``
    ({"scene.dx": 0.01, ...}: one point of its sweep) are set in the file's
    tables first, and its [sweep] table is then left out."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"scene file not found: {path}")
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"{path.name}: not valid TOML: {err}") from None
    from .sweep_table import apply_overrides, read_sweep_table

    data = apply_overrides(data, overrides) if overrides else data
    reader = _Reader(path)
    top = _Table(data, "the file", path, ("scene", "solver", "fluid", "wall", "output", "control_volume", "probe", "sweep"))
    scene = _Table(top.take("scene", lambda v: v), "[scene]", path, SCENE_KEYS)
    dim = scene.take("dim", _one_of(2, 3))
    vec = _vector(dim)
    dx = scene.take("dx", _positive)
    t_end = scene.take("t_end", _positive)
    gravity = scene.take("gravity", vec, None)
    domain_table = scene.take("domain", lambda v: _Table(v, "[scene] domain", path, ("min", "max")), None)
    domain = None
    if domain_table is not None:
        domain = (domain_table.take("min", vec), domain_table.take("max", vec))
        domain_table.done()
    builder_args = dict(
        h_over_dx=scene.take("h_over_dx", _positive, 1.5), rho0=scene.take("rho0", _positive, 1000.0),
        c0=scene.take("c0", _positive, None), gamma=scene.take("gamma", _positive, 7.0), origin=scene.take("origin", vec, None),
        max_particles=scene.take("max_particles", _count, None), name=scene.take("name", _text, path.stem),
        periodic=scene.take("periodic", _flags(dim), None))
    member = (scene.take("perturb", _perturbation, 0.0), scene.take("seed", _whole, 0))
    scene.done()
    try:
        builder = SceneBuilder(dim=dim, dx=dx, gravity=gravity, domain=domain, t_end=t_end, **builder_args)
    except (ValueError, TypeError) as err:
        raise type(err)(f"{path.name}: [scene] {err}") from None

    solver_table = _Table(top.take("solver", lambda v: v, {}), "[solver]", path)
    solver = {}
    for key in list(solver_table.data):
        if key not in SOLVER_KEYS:
            scene_keys = {s.name for s in SETTINGS if s.group == "scene"}
            what = "set from [scene] (dx, h_over_dx, c0, rho0, gamma, gravity, domain)" if key in scene_keys else \
                f"unknown solver setting (known: {', '.join(SOLVER_KEYS)})"
            raise solver_table.error(key, solver_table.data[key], what)
        value = solver_table.data.pop(key)
        solver[key] = tuple(value) if isinstance(value, list) else value
    try:  # the core's own checks of every value, before anything is built
        SolverConfig(h=1.0, spacing=1.0, c0=1.0, domain_lo=(0.0,) * dim, domain_hi=(1.0,) * dim, **solver)
    except (ValueError, TypeError) as err:
        raise type(err)(f"{path.name}: [solver] {err}") from None

    for k, item in enumerate(top.take("fluid", _list_of_tables, [])):
        t = _Table(item, f"[[fluid]] #{k + 1}", path, FLUID_SHAPES + ("z", "velocity", "name"))
        _, shape = reader.shape(t, dim, FLUID_SHAPES)
        velocity = t.take("velocity", vec, None)
        name = t.take("name", _text, f"fluid {k + 1}")
        t.done()
        builder.fluid(shape, velocity=velocity, name=name)
    for k, item in enumerate(top.take("wall", _list_of_tables, [])):
        t = _Table(item, f"[[wall]] #{k + 1}", path, WALL_SHAPES + ("z", "layers", "motion", "name", "solid", "open_faces"))
        key, shape = reader.shape(t, dim, WALL_SHAPES)
        layers = t.take("layers", _count, None)
        open_faces = t.take("open_faces", _face_names(dim), [])
        motion = t.take("motion", lambda v: reader.motion(v, t.where), None)
        name = t.take("name", _text, f"wall {k + 1}")
        if key == "tank":
            t.done()
            box, open_top = shape
            builder.wall(box, solid="outside", layers=layers, open_top=open_top, motion=motion, name=name, open_faces=open_faces)
            continue
        solid = t.take("solid", _one_of("inside", "outside"), "inside")
        if open_faces and solid != "outside":
            raise ValueError(f"{path.name}: {t.where}: open_faces = {open_faces} needs solid = \"outside\" (a container)")
        t.done()
        builder.wall(shape, solid=solid, layers=layers, motion=motion, name=name, open_faces=open_faces)

    output = _Table(top.take("output", lambda v: v, {}), "[output]", path, ("frames", "frame_dt", "checkpoint_every", "picture"))
    if output.has("frames") and output.has("frame_dt"):
        raise ValueError(f"{path.name}: [output] frames and frame_dt exclude each other; give one")
    result = SceneFile(path, builder, solver, t_end, member=member, n_frames=output.take("frames", _count, 50),
                       frame_dt=output.take("frame_dt", _positive, None), checkpoint_every=output.take("checkpoint_every", _positive, None),
                       picture=output.take("picture", _boolean, True))
    output.done()

    for k, item in enumerate(top.take("control_volume", _list_of_tables, [])):
        keys = ("box", "file", "z", "refine", "max_edge", "interpolation", "free_surface", "name")
        result.control_volumes.append(_control_volume(_Table(item, f"[[control_volume]] #{k + 1}", path, keys), reader, dim))
    probes = top.take("probe", _list_of_tables, [])
    if probes:
        from ..probes import probes_from_table

        try:  # checked now, built against the scene's settings in SceneFile.probes
            probes_from_table(probes, None, where=f"{path.name}: [[probe]]")
        except (ValueError, TypeError) as err:
            raise type(err)(str(err)) from None
        result.probe_tables = probes
    result.sweep = top.take("sweep", lambda v: read_sweep_table(v, path), None)
    top.done()
    return result


def _list_of_tables(value: Any) -> list:
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise TypeError("expected an array of tables ([[...]])")
    return value


def _control_volume(t: _Table, reader: _Reader, dim: int) -> dict[str, Any]:
    """A [[control_volume]]: box = {min, max} or file = "cv.stl" (cut at z in 2D; or a CSV polyline), with the flux options."""
    from ..surface import box, load

    present = [k for k in ("box", "file") if t.has(k)]
    if len(present) != 1:
        raise ValueError(f"{reader.name}: {t.where} needs exactly one of box, file")
    if present[0] == "box":
        def make_box(v: Any) -> Any:
            sub = _Table(v, f"{t.where} box", reader.path, ("min", "max"))
            lo, hi = sub.take("min", _vector(dim)), sub.take("max", _vector(dim))
            sub.done()
            return box(lo, hi)

        surface = t.take("box", make_box)
    else:
        z = t.take("z", _number, 0.0)
        surface = t.take("file", lambda v: load(reader.file(v), dim=dim, z=z))
    options = {"refine": t.take("refine", _whole, 0)}
    max_edge = t.take("max_edge", _non_negative, None)
    if max_edge is not None:
        options["max_edge"] = max_edge or None
    options["method"] = t.take("interpolation", _one_of("shepard", "linear"), "shepard")
    options["free_surface"] = t.take("free_surface", _one_of("taper", "cut", "none"), "taper")
    name = t.take("name", _text, "")
    t.done()
    return {"surface": surface, "options": options, "name": name}


def _one_of(*choices: Any) -> Callable[[Any], Any]:
    def check(value: Any) -> Any:
        if isinstance(value, bool) or value not in choices or type(value) is not type(choices[0]):
            raise ValueError("expected one of " + ", ".join(_show(c) for c in choices))
        return value

    return check


def _non_negative(value: Any) -> float:
    v = _number(value)
    if v < 0:
        raise ValueError("expected a number >= 0")
    return v
