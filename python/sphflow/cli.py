"""Command line: ``sphflow scenes``, ``sphflow run NAME [options] --out DIR``,
``sphflow flux RUN_DIR (--cv FILE | --box ...) --out FILE.csv``,
``sphflow sweep CASE --param NAME=V1,V2 ... [--out DIR]`` (or ``sphflow sweep SCENE.toml``: its [sweep] table),
``sphflow render RUN_DIR [--field F] [--mp4|--gif] [--fps N] [--surface]``, ``sphflow surface RUN_DIR`` and
``sphflow validate [--quick] --out DIR``.

``sphflow run SCENE.toml [--out DIR]`` runs a scene file (docs/scene-file.md).

``sphflow resume RUN_DIR [--t-end T]`` continues a stopped run from its
checkpoint.

Every error is one line on stderr, with a documented exit code
(:data:`EXIT_CODES`); a genuine bug prints one line and the path of a log
holding the traceback.

``sphflow run`` has one subcommand per entry of
:data:`sphflow.scenarios.REGISTRY`; its case options are the builder's
parameters (names, types, defaults and choices from the signature, units
and text from the docstring: :meth:`sphflow.scenarios.Case.parameters`).
Solver settings go through :func:`add_solver_options` and
:func:`solver_options` only.
"""
from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Optional, Sequence

from ._version import __version__
from .config import SETTINGS, Setting
from .runner import prepare_run_dir, resume, run
from .scenarios import REGISTRY, Case
from .simulation import DivergenceError

if TYPE_CHECKING:
    from .surface import ControlSurface

#: The exit codes of every command (README.md, docs/runs.md).
EXIT_CODES = {0: "done", 1: "failed: a file could not be written, or an internal error (the log named says more)",
              2: "bad usage or input", 3: "the run diverged", 130: "interrupted (Ctrl-C)"}


def _boolean(text: str) -> bool:
    value = {"true": True, "yes": True, "1": True, "false": False, "no": False, "0": False}.get(text.lower())
    if value is None:
        raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")
    return value


def solver_flags(settings: Sequence[Setting] = SETTINGS, case_defaults: Optional[Mapping[str, Any]] = None
                 ) -> list[tuple[str, Setting, dict[str, Any]]]:
    """(flag, setting, argparse keywords) for every model setting: the scene
    builders choose the scene settings, and --threads is a run option. A
    setting in ``case_defaults`` (a case's own choices) shows that default."""
    case_defaults = case_defaults or {}
    out = []
    for s in settings:
        if s.group != "model":
            continue
        kwargs: dict[str, Any] = {"dest": f"setting.{s.name}", "help": s.describe(case_defaults.get(s.name))}
        if s.kind in ("real", "optional_real"):
            kwargs.update(type=float, metavar=s.name.upper())
        elif s.kind == "optional_count":
            kwargs.update(type=int, metavar=s.name.upper())
        elif s.kind == "flag":
            kwargs.update(type=_boolean, metavar="{true,false}")
        elif s.kind == "choice":
            kwargs.update(choices=s.choices)
        elif s.kind == "pair":
            kwargs.update(type=float, nargs=2, metavar=("MIN", "MAX"))
        else:
            raise TypeError(f"{s.name}: no command-line form for a {s.kind} setting")
        out.append(("--" + s.name.replace("_", "-"), s, kwargs))
    return out


def add_solver_options(parser: argparse.ArgumentParser, settings: Sequence[Setting] = SETTINGS,
                       case_defaults: Optional[Mapping[str, Any]] = None) -> None:
    """One option per model setting of the core's declaration (see
    :func:`solver_options`), with a case's own defaults where it has them."""
    heading = ("the core's defaults, except where the case chooses its own (each such option says so)" if case_defaults
               else "the core's defaults") + "; summary.json lists every setting a run used"
    group = parser.add_argument_group("solver settings", heading)
    for flag, _, kwargs in solver_flags(settings, case_defaults):
        group.add_argument(flag, **kwargs)


def solver_options(args: argparse.Namespace) -> dict[str, Any]:
    """The solver settings given on the command line, as SolverConfig keywords."""
    prefix = "setting."
    values = {key[len(prefix):]: value for key, value in vars(args).items() if key.startswith(prefix) and value is not None}
    return {name: tuple(v) if isinstance(v, list) else v for name, v in values.items()}


def _case_dest(name: str) -> str:
    # A namespace of their own: a case parameter never shadows a common option.
    return f"case.{name}"


def add_case_options(parser: argparse.ArgumentParser, case: Case) -> None:
    """One option per parameter of the case's builder and the ensemble
    member's (omitted: the builder's default)."""
    group = parser.add_argument_group(f"{case.name} (sphflow.scenarios.{case.builder.__name__})")
    for p in case.run_parameters():
        group.add_argument(p.flag, dest=_case_dest(p.name), type=p.kind, choices=p.choices, metavar=None if p.choices else p.name.upper(),
                           help=p.help())


def case_options(args: argparse.Namespace, case: Case) -> dict[str, Any]:
    """The case parameters given on the command line, as builder keywords."""
    values = {p.name: getattr(args, _case_dest(p.name)) for p in case.run_parameters()}
    return {name: value for name, value in values.items() if value is not None}


def _add_run_parser(scenes, case: Case) -> None:
    writes = ", ".join(["frames/*.vtp", "run.pvd", "summary.json", "final.png", *case.outputs])
    p = scenes.add_parser(case.name, help=case.summary, description=f"{case.name}: {case.summary}. Writes {writes}.")
    add_case_options(p, case)
    add_solver_options(p, case_defaults=case.solver_defaults)
    run_group = p.add_argument_group("run")
    run_group.add_argument("--t-end", type=float, default=case.t_end, help=f"simulated time [s] (default {case.t_end:g})")
    frames = run_group.add_mutually_exclusive_group()
    frames.add_argument("--frames", type=int, default=50, help="number of VTK frames after the initial one [-] (default 50)")
    frames.add_argument("--frame-dt", type=float, help="simulated time between frames [s] (default: t-end / frames)")
    run_group.add_argument("--threads", type=int, help="worker threads [-] (default: all cores)")
    run_group.add_argument("--out", type=Path, default=Path("runs") / case.name, help=f"output directory (default runs/{case.name})")
    run_group.add_argument("--overwrite", action="store_true", help="clear --out first if it holds a run (default: refuse)")
    run_group.add_argument("--checkpoint-every", type=float, metavar="SECONDS",
                           help="write checkpoint.npz every this much simulated time [s] (default: only when the run stops)")
    run_group.add_argument("--no-progress", action="store_true", help="no progress bar (default: a progress bar)")
    run_group.add_argument("--no-picture", action="store_true", help="skip final.png (default: write it)")
    _probe_options(p)
    _surface_options(p, live=True)


def _probe_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("probes", "each writes NAME.csv (t [s] and its values, units in the header) and NAME.png into "
                                      "--out; docs/probes.md")
    group.add_argument("--probe", action="append", default=[], metavar="SPEC",
                       help="a probe, repeatable (default: none). SPEC is TYPE:POSITION[:KEY=VALUE]..., positions and lengths in m: "
                            "pressure:X,Y[,Z] [Pa] with optional :d=DIAMETER:n=NX,NY[,NZ] (the mean over a sensor face of that "
                            "diameter on a wall of unit normal n, into the fluid); velocity:X,Y[,Z] [m/s]; level:X[,Y] [m] (the "
                            "water level on the vertical line at X (2D) or X,Y (3D), optional :bottom=Z0:top=Z1, default the "
                            "domain's height). Keys of every type: name=NAME (default TYPE1, TYPE2, ...), rate=HZ or rate=step. "
                            "E.g. --probe pressure:1.61,0.003:d=0.0045:n=-1,0:name=sensor1 --probe level:0.3")
    group.add_argument("--probe-rate", metavar="HZ", type=_probe_rate,
                       help="sampling rate of the probes without their own rate [Hz], or 'step' (every step); samples are taken "
                            "at the end of the first step at or after each 1/HZ, and the run's steps do not change "
                            "(default: 4 samples per frame)")


def _probe_rate(text: str) -> float:
    import math

    if text == "step":
        return math.inf
    try:
        rate = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a rate in Hz or 'step', got {text!r}") from None
    if not (math.isfinite(rate) and rate > 0):
        raise argparse.ArgumentTypeError(f"expected a positive rate in Hz or 'step', got {text!r}")
    return rate


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sphflow", description="Weakly compressible SPH: run scenes, write VTK frames, charts and pictures.")
    parser.add_argument("--version", action="version", version=f"sphflow {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("scenes", help="list the built-in cases, one line each")
    run_parser = commands.add_parser("run", help="run a built-in case (sphflow scenes lists them), or a scene file: sphflow run SCENE.toml",
                                     description="Run a built-in case, sphflow run NAME [options], or a TOML scene file, "
                                                 "sphflow run SCENE.toml [--out DIR] (docs/scene-file.md; "
                                                 "sphflow run SCENE.toml --help lists its options).")
    scenes = run_parser.add_subparsers(dest="scenario", required=True, metavar="NAME")
    for case in REGISTRY.values():
        _add_run_parser(scenes, case)
    resume_parser = commands.add_parser("resume", help="continue a stopped run from its checkpoint, bit for bit")
    resume_parser.add_argument("run_dir", type=Path, help="the --out directory of a run")
    resume_parser.add_argument("--t-end", type=float, help="simulated time to reach [s] (default: the run's own)")
    resume_parser.add_argument("--threads", type=int, help="worker threads [-] (default: all cores; the results do not depend on it)")
    resume_parser.add_argument("--no-progress", action="store_true", help="no progress bar (default: a progress bar)")
    resume_parser.add_argument("--no-picture", action="store_true", help="skip final.png (default: write it)")
    flux_parser = commands.add_parser("flux", help="fluxes and forces on a control volume over a finished run's frames")
    flux_parser.add_argument("run_dir", type=Path, help="the --out directory of a run")
    _surface_options(flux_parser, live=False)
    flux_parser.add_argument("--out", type=Path, help="CSV time series to write (default RUN_DIR/flux.csv)")
    flux_parser.add_argument("--chart", type=Path, help="chart to write (default: the CSV's name with .png)")
    _add_render_parser(commands)
    _add_surface_parser(commands)
    validate_parser = commands.add_parser("validate", help="run every validation case; write report.md and one chart per case")
    validate_parser.add_argument("--quick", action="store_true", help="CI resolutions instead of the report's (default: the report's)")
    validate_parser.add_argument("--out", type=Path, default=Path("runs") / "validation", help="output directory (default runs/validation)")
    validate_parser.add_argument("--only", nargs="+", metavar="CASE", help="run only these case groups (default: all)")
    validate_parser.add_argument("--scheduler", metavar="ADDRESS", help="run every group's runs on a running Dask scheduler, e.g. "
                                 "tcp://10.0.0.5:8786 (default: a LocalCluster here, shared by the groups)")
    validate_parser.add_argument("--workers", type=int, help="LocalCluster workers [-] (default: cores / threads per run)")
    validate_parser.add_argument("--threads-per-run", type=int, help="core threads of each run [-] (default 1, or cores / workers; "
                                 "the results do not depend on it)")
    _add_sweep_parser(commands)
    return parser


def _add_render_parser(commands) -> None:
    p = commands.add_parser("render", help="animate a finished run's frames into a GIF or an MP4",
                            description="Render every frame of a run off screen into one animation, with one colour range for the "
                            "whole run. MP4 needs the optional extra sphflow[video] (imageio-ffmpeg).")
    p.add_argument("run_dir", type=Path, help="the --out directory of a run")
    from .fields import FIELDS

    p.add_argument("--field", choices=tuple(FIELDS), default="speed", help="what colours the fluid (default speed)")
    kind = p.add_mutually_exclusive_group()
    kind.add_argument("--mp4", dest="fmt", action="store_const", const="mp4", help="write an MP4 (needs sphflow[video])")
    kind.add_argument("--gif", dest="fmt", action="store_const", const="gif", help="write a GIF")
    p.add_argument("--fps", type=float, default=10.0, help="frames per second of the animation [1/s] (default 10)")
    p.add_argument("--out", type=Path, help="file to write (default RUN_DIR/SCENE_FIELD.mp4, or .gif without imageio-ffmpeg)")
    p.add_argument("--dpi", type=int, default=100, help="dots per inch of 2D frames, 8 inches wide [-] (default 100)")
    p.add_argument("--surface", action="store_true", help="3D runs: draw the fluid as its free surface coloured by speed, from "
                   "sphflow surface's files (reconstructed first where missing) (default: the particles)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: a progress bar)")


def _render(args: argparse.Namespace) -> int:
    from .animate import render_video

    path = render_video(args.run_dir, args.out, field=args.field, fmt=args.fmt, fps=args.fps, progress=not args.no_progress,
                        dpi=args.dpi, surface=args.surface)
    print(f"sphflow: {path} ({path.stat().st_size / 1e6:.2f} MB)", file=sys.stderr)
    return 0


def _add_surface_parser(commands) -> None:
    p = commands.add_parser("surface", help="reconstruct the fluid's free surface in every frame of a 3D run",
                            description="Writes RUN_DIR/surfaces/surface_*.vtp (triangle meshes with the speed) and their "
                            "index RUN_DIR/surface.pvd, and adds them to run.pvd as part 1 of each time step: ParaView opens the "
                            "particles and the surface together from run.pvd.")
    p.add_argument("run_dir", type=Path, help="the --out directory of a 3D run")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: a progress bar)")


def _surface(args: argparse.Namespace) -> int:
    from .fluid_surface import write_surfaces

    index = write_surfaces(args.run_dir, progress=not args.no_progress)
    print(f"sphflow: surfaces of every frame -> {index} and {index.parent / 'surfaces'}", file=sys.stderr)
    return 0


def _scenes(args: argparse.Namespace) -> int:
    width = max(len(name) for name in REGISTRY)
    for case in REGISTRY.values():
        print(f"{case.name:<{width}}  {case.summary}")
    return 0


def _validate(args: argparse.Namespace) -> int:
    from .validation import run_all

    try:
        results = run_all(args.out, quick=args.quick, only=args.only, scheduler=args.scheduler, workers=args.workers,
                          threads_per_run=args.threads_per_run)
    except ConnectionError as err:
        print(f"sphflow: error: {err}", file=sys.stderr)
        return 2
    failed = [r for r in results if r.passed is False]
    print(f"sphflow validate: {len(results) - len(failed)} of {len(results)} rows pass or report; report in {args.out / 'report.md'}",
          file=sys.stderr)
    for r in failed:
        print(f"sphflow validate: FAILED {r}", file=sys.stderr)
    return 1 if failed else 0


def _add_sweep_parser(commands) -> None:
    p = commands.add_parser("sweep", help="a study: the cross product of case parameters and solver settings, on dask.distributed",
                            description="Run every combination of the --param values (any option of `sphflow run CASE`; for a "
                                        "scene file, scene.KEY and solver.KEY, default its [sweep] table), each run a Dask task "
                                        "writing DIR/runs/KEY; then sweep.csv, sweep.json, convergence.png, speed_accuracy.png "
                                        "and report.md. Re-running skips the runs complete in DIR.")
    p.add_argument("case", metavar="CASE|SCENE.toml", help="a built-in case (sphflow scenes lists them) or a scene file")
    p.add_argument("--param", action="append", default=[], metavar="NAME=V1,V2,...",
                   help="a case parameter or solver setting and its values, e.g. dx=0.04,0.02 (a scene file: scene.dx=0.02,0.01, "
                        "solver.alpha=0.02,0.1; replaces its [sweep] points) (repeat for a cross product)")
    p.add_argument("--repeat", type=int, help="runs of each combination [-] (default: [sweep] repeat, else 1)")
    p.add_argument("--t-end", type=float, help="simulated time of each run [s] (default: the case's, or [scene] t_end)")
    p.add_argument("--frames", type=int, help="VTK frames of each run after the initial one [-] (default 50, or [output] frames)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler, e.g. tcp://10.0.0.5:8786 (default: [sweep] "
                                                          "scheduler, else a LocalCluster here)")
    p.add_argument("--workers", type=int, help="LocalCluster workers [-] (default: [sweep] workers, else cores / threads per run)")
    p.add_argument("--threads-per-run", type=int, help="core threads of each run [-] (default: [sweep] threads_per_run, else 1, "
                                                       "or cores / workers)")
    p.add_argument("--out", type=Path, help="the study's directory (default runs/NAME-sweep)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: a progress bar)")


def _sweep(args: argparse.Namespace) -> int:
    from .studies import parse_param, sweep

    scene_file = args.case.lower().endswith(".toml")
    if scene_file:
        from .scenes.sweep_table import parse_param as parse_scene_param

        path = Path(args.case)
        if not path.is_file():
            raise ValueError(f"scene file not found: {path}")
        subject: Any = path
        params = dict(parse_scene_param(path, text) for text in args.param) if args.param else None
    else:
        if args.case not in REGISTRY:
            raise ValueError(f"unknown case {args.case!r}: a built-in case ({', '.join(REGISTRY)}) or a scene file SCENE.toml")
        subject = REGISTRY[args.case]
        if not args.param:
            raise ValueError("give at least one --param NAME=V1,V2,...")
        params = dict(parse_param(subject, text) for text in args.param)
    try:
        result = sweep(subject, params, repeat=args.repeat, out_dir=args.out, t_end=args.t_end, n_frames=args.frames,
                       scheduler=args.scheduler, workers=args.workers, threads_per_run=args.threads_per_run,
                       progress=not args.no_progress)
    except ConnectionError as err:
        print(f"sphflow: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        print(f"sphflow: {err}", file=sys.stderr)
        return 130
    name = path.name if scene_file else subject.name
    counts = ", ".join(f"{result.count(s)} {s}" for s in ("completed", "diverged", "refused", "lost") if result.count(s))
    print(f"sphflow: sweep of {name}: {len(result.rows)} runs ({counts}; {result.reused} reused) -> "
          + ", ".join(str(f) for f in result.files), file=sys.stderr)
    for row in result.rows:
        for text in row.get("warnings") or ():
            print(f"sphflow: warning: {row['settings']}: {text}", file=sys.stderr)
        if row["status"] != "completed":
            print(f"sphflow: {row['status']}: {row['settings']}: {row['error']}", file=sys.stderr)
    return 0


def _surface_options(p: argparse.ArgumentParser, live: bool) -> None:
    """Control-volume options (see sphflow.flux): required for ``flux``, optional for ``run``."""
    what = "measure a control volume during the run (writes flux.csv, flux.png): " if live else ""
    none = " (default: none)" if live else ""
    options = p.add_argument_group("control volume")
    group = options.add_mutually_exclusive_group(required=not live)
    group.add_argument("--cv", type=Path, help=what + "closed surface file (STL/OBJ/PLY; cut at z = 0 in 2D; or a CSV polyline x,y)" + none)
    group.add_argument("--box", help=what + "box XMIN,YMIN[,ZMIN],XMAX,YMAX[,ZMAX] [m]" + none)
    options.add_argument("--refine", type=int, default=0, help="extra quadrature refinement levels, each halving every face edge [-] (default 0)")
    options.add_argument("--max-edge", type=float, help="split faces to at most this edge [m] first (default: half the particle spacing; 0: as they are)")
    options.add_argument("--interpolation", choices=("shepard", "linear"), default="shepard",
                         help="shepard or linear (first-order corrected: for pressures on walls) (default shepard)")
    options.add_argument("--free-surface", choices=("taper", "cut", "none"), default="taper",
                         help="how the interpolant ends at a free surface: taper, cut or none (for wholly submerged surfaces) (default taper)")


def parse_box(text: str) -> tuple[list[float], list[float]]:
    """"XMIN,YMIN[,ZMIN],XMAX,YMAX[,ZMAX]" as (lo, hi): 4 numbers for 2D, 6 for 3D."""
    try:
        values = [float(v) for v in str(text).replace(" ", "").split(",") if v != ""]
    except ValueError:
        raise ValueError(f"--box: expected numbers XMIN,YMIN[,ZMIN],XMAX,YMAX[,ZMAX], got {text!r}") from None
    if len(values) not in (4, 6):
        raise ValueError(f"--box: expected 4 numbers (2D) or 6 (3D), got {len(values)} in {text!r}")
    half = len(values) // 2
    return values[:half], values[half:]


def control_surface(dim: int, cv: Optional[Path] = None, box_text: Optional[str] = None, z: float = 0.0) -> "ControlSurface":
    """The control surface a command line asks for: a file (``cv``, cut at
    z in 2D) or a box ("XMIN,YMIN[,ZMIN],XMAX,YMAX[,ZMAX]"), for a run of ``dim``."""
    from .surface import box, load

    if (cv is None) == (box_text is None):
        raise ValueError("give exactly one control surface: --cv FILE or --box XMIN,YMIN[,ZMIN],XMAX,YMAX[,ZMAX]")
    if cv is not None:
        return load(cv, dim=dim, z=z)
    lo, hi = parse_box(box_text)
    if len(lo) != dim:
        raise ValueError(f"--box: {len(lo) * 2} numbers describe a {len(lo)}D box, but the run is {dim}D")
    return box(lo, hi)


def _cv_options(args: argparse.Namespace, spacing: float) -> dict[str, Any]:
    from .flux import default_max_edge

    max_edge = default_max_edge(spacing) if args.max_edge is None else (args.max_edge or None)
    return {"refine": args.refine, "max_edge": max_edge, "method": args.interpolation, "free_surface": args.free_surface}


def _flux(args: argparse.Namespace) -> int:
    from .flux import describe, flux_from_run, write_outputs
    from .io import open_run

    frames = open_run(args.run_dir)
    surface = control_surface(frames.dim, args.cv, args.box)
    series = flux_from_run(args.run_dir, surface, **_cv_options(args, frames.spacing))
    out = args.out or args.run_dir / "flux.csv"
    if out.is_dir():
        raise ValueError(f"--out {out}: is a directory; give the CSV file to write, e.g. {out / 'flux.csv'}")
    chart = args.chart or out.with_suffix(".png")
    written = write_outputs(series, out, chart, title=f"{args.run_dir.resolve().name}: {describe(surface)}")
    check = series.reynolds_check()
    print(f"sphflow: {surface!r}, {len(series)} frames from t = {series.t[0]:.4g} to {series.t[-1]:.4g} s -> "
          + ", ".join(str(p) for p in written), file=sys.stderr)
    if check.get("relative_residual") is not None:
        print(f"sphflow: mass balance: M(t) - M(0) = {check['mass_change']:.6g}, -∫ mass flux dt = {check['minus_flux_integral']:.6g}; "
              f"largest mismatch {check['relative_residual']:.1%} of the {check['entered']:.6g} that entered", file=sys.stderr)
    return 0


def _run(args: argparse.Namespace) -> int:
    case = REGISTRY[args.scenario]
    from .probe_tables import probes_from_options

    scene = case.build(**case.options_for(args.t_end, case_options(args, case)), **solver_options(args))
    asked = probes_from_options(args.probe, scene.config)
    for probe in asked:
        if f"{probe.name}.csv" in case.outputs or probe.name in ("flux", "final"):
            raise ValueError(f"--probe: name={probe.name} would overwrite a file the run writes; give another name")
    prepare_run_dir(args.out, overwrite=args.overwrite)
    probes: list[Any] = list(case.probes(scene)) + asked
    if args.cv is not None or args.box is not None:
        from .flux import ControlVolumeProbe

        surface = control_surface(scene.dim, args.cv, args.box)
        probes.append(ControlVolumeProbe(surface, scene.config, **_cv_options(args, scene.config.spacing)))
    print(f"sphflow: {scene.name}, {scene.dim}D, {scene.n_fluid} fluid + {scene.n_wall} wall particles, "
          f"dx = {scene.config.spacing:g} m, h = {scene.config.h:g} m, c0 = {scene.config.c0:.4g} m/s -> {args.out}", file=sys.stderr)
    for text in scene.resolution_warnings():
        print(f"sphflow: warning: {text}", file=sys.stderr)
    summary = run(scene, args.out, args.t_end, n_frames=args.frames, frame_dt=args.frame_dt, threads=args.threads,
                  progress=not args.no_progress, probes=probes, picture=not args.no_picture, checkpoint_every=args.checkpoint_every,
                  probe_rate=args.probe_rate)
    _report(summary)
    for probe in asked:
        entry = summary.get(probe.name, {})
        print(f"sphflow: probe {probe.name}: {entry.get('samples', 0)} samples in {probe.name}.csv", file=sys.stderr)
    for probe in probes:
        for line in getattr(probe, "report", list)():
            print(f"sphflow: {line}", file=sys.stderr)
    if "flux" in summary and summary["flux"].get("reynolds", {}).get("relative_residual") is not None:
        r = summary["flux"]["reynolds"]
        print(f"sphflow: control volume: {summary['flux']['samples']} samples in flux.csv; mass balance mismatch "
              f"{r['relative_residual']:.1%} of the {r['entered']:.6g} that entered", file=sys.stderr)
    for text in summary["warnings"]:
        if text not in summary["scene_warnings"]:  # those were printed before the run
            print(f"sphflow: warning: {text}", file=sys.stderr)
    return 0


def is_scene_file(argv: Sequence[str]) -> bool:
    """Whether a command line is ``run SCENE.toml ...`` (not a built-in case)."""
    return len(argv) >= 2 and argv[0] == "run" and argv[1] not in REGISTRY and argv[1].lower().endswith(".toml")


def _scene_file_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sphflow run", description="Run a TOML scene file: its [scene], [solver], [[fluid]], "
                                "[[wall]], [output], [[control_volume]] and [[probe]] tables (docs/scene-file.md). Writes "
                                "frames/*.vtp, run.pvd, summary.json, final.png, scene.toml (a copy of the file) and what the "
                                "control volumes write.")
    p.add_argument("run", choices=["run"], help=argparse.SUPPRESS)
    p.add_argument("scene_file", type=Path, metavar="SCENE.toml", help="the scene file")
    add_solver_options(p)
    group = p.add_argument_group("run")
    group.add_argument("--t-end", type=float, help="simulated time [s] (default: [scene] t_end)")
    group.add_argument("--threads", type=int, help="worker threads [-] (default: all cores)")
    group.add_argument("--out", type=Path, help="output directory (default runs/NAME, NAME the file's name without .toml)")
    group.add_argument("--overwrite", action="store_true", help="clear --out first if it holds a run (default: refuse)")
    group.add_argument("--no-progress", action="store_true", help="no progress bar (default: a progress bar)")
    group.add_argument("--no-picture", action="store_true", help="skip final.png (default: [output] picture)")
    _probe_options(p)
    return p


def _run_scene_file(args: argparse.Namespace) -> int:
    import shutil

    from .io import atomic_path
    from .scenes.scene_file import load_scene_file

    spec = load_scene_file(args.scene_file)
    scene = spec.scene(t_end=args.t_end, **solver_options(args))
    out = args.out or Path("runs") / args.scene_file.stem
    args.out = out
    prepare_run_dir(out, overwrite=args.overwrite)
    from .probe_tables import probes_from_options

    asked = probes_from_options(args.probe, scene.config)
    probes = spec.probes(scene) + asked
    with atomic_path(out / "scene.toml") as tmp:
        shutil.copyfile(args.scene_file, tmp)
    print(f"sphflow: {args.scene_file.name}, {scene.dim}D, {scene.n_fluid} fluid + {scene.n_wall} wall particles, "
          f"dx = {scene.config.spacing:g} m, h = {scene.config.h:g} m, c0 = {scene.config.c0:.4g} m/s -> {out}", file=sys.stderr)
    summary = run(scene, out, args.t_end or spec.t_end, n_frames=spec.n_frames, frame_dt=spec.frame_dt, threads=args.threads,
                  progress=not args.no_progress, probes=probes, picture=spec.picture and not args.no_picture,
                  checkpoint_every=spec.checkpoint_every, probe_rate=args.probe_rate)
    _report(summary)
    for probe in probes:
        name = getattr(probe, "name", None)
        if name is not None and isinstance(summary.get(name), dict) and "samples" in summary[name]:
            print(f"sphflow: probe {name}: {summary[name]['samples']} samples in {name}.csv", file=sys.stderr)
    for text in summary["warnings"]:
        print(f"sphflow: warning: {text}", file=sys.stderr)
    return 0


def _resume(args: argparse.Namespace) -> int:
    summary = resume(args.run_dir, args.t_end, threads=args.threads, progress=not args.no_progress, picture=not args.no_picture)
    _report(summary)
    for text in summary["warnings"]:
        print(f"sphflow: warning: {text}", file=sys.stderr)
    return 0


def _report(summary: dict[str, Any]) -> None:
    rate = summary["particle_steps_per_s"] or 0.0
    print(f"sphflow: {summary['n_steps']} steps to t = {summary['t_end']:.4g} s in {summary['wall_s']:.1f} s "
          f"({rate / 1e6:.2f} million particle-steps/s); max density deviation {summary['max_density_deviation']:.2%}", file=sys.stderr)
    if summary["wall_s"] > 0:
        shares = ", ".join(f"{name} {seconds / summary['wall_s']:.0%}" for name, seconds in summary["phase_s"].items() if seconds > 0)
        print(f"sphflow: time by phase: {shares}", file=sys.stderr)


_default_showwarning = warnings.showwarning


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Control-surface and scene warnings (what was repaired, what lies outside, a thin region) read as
    the CLI's own; others keep Python's format."""
    from .scenes.builder import SceneWarning
    from .surface import SurfaceWarning

    if issubclass(category, (SurfaceWarning, SceneWarning)):
        print(f"sphflow: warning: {message}", file=sys.stderr)
    else:
        _default_showwarning(message, category, filename, lineno, file, line)


def _run_dir(args: argparse.Namespace) -> Optional[Path]:
    return getattr(args, "out", None) if args.command in ("run", "run-file") else getattr(args, "run_dir", None)


def _log_traceback(args: argparse.Namespace) -> Path:
    """Write the traceback of the exception being handled to a log: in the
    run directory where there is one, else in the temporary directory."""
    import tempfile
    import traceback

    text = traceback.format_exc()
    for folder in (_run_dir(args), Path(tempfile.gettempdir())):
        if folder is None or not Path(folder).is_dir():
            continue
        path = Path(folder) / "sphflow-error.log"
        try:
            path.write_text(text, encoding="utf-8")
            return path
        except OSError:
            continue
    return Path("(no log could be written)")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    scene_file = is_scene_file(argv)
    args = (_scene_file_parser() if scene_file else _parser()).parse_args(argv)
    if scene_file:
        args.command = "run-file"
    warnings.simplefilter("default")
    warnings.showwarning = _show_warning
    try:
        commands = {"flux": _flux, "render": _render, "resume": _resume, "run": _run, "run-file": _run_scene_file, "scenes": _scenes,
                    "surface": _surface, "sweep": _sweep, "validate": _validate}
        return commands[args.command](args)
    except KeyboardInterrupt:
        where = _run_dir(args)
        if args.command in ("run", "run-file", "resume") and where is not None and (Path(where) / "checkpoint.npz").is_file():
            print(f"sphflow: interrupted; frames, summary and checkpoint kept in {where}; continue with: sphflow resume {where}",
                  file=sys.stderr)
        else:
            print("sphflow: interrupted", file=sys.stderr)
        return 130
    except (ValueError, TypeError, OverflowError) as err:
        print(f"sphflow: error: {err}", file=sys.stderr)
        return 2
    except DivergenceError as err:
        print(f"sphflow: the run diverged and stopped ({err}); what was written so far is kept in {_run_dir(args)}", file=sys.stderr)
        return 3
    except OSError as err:
        where = f" {err.filename}" if err.filename else ""
        print(f"sphflow: error: cannot write{where}: {err.strerror or err}; what was written before is kept", file=sys.stderr)
        return 1
    except Exception as err:  # a bug: one line here, the traceback in a log
        log = _log_traceback(args)
        print(f"sphflow: internal error ({type(err).__name__}: {err}); please report it with the traceback in {log}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
