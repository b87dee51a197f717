"""Pictures of particle frames: 2D with matplotlib, 3D with PyVista off screen.

2D frames are drawn with matplotlib (:class:`sphflow.plot.ParticleFigure`):
axes in metres, smooth splats at the particles' true size, the colour bar
beside the tank; it needs no GL at all. 3D frames are drawn with PyVista.

Without GL libraries VTK does not raise: the process dies with a segfault at
the first render. So PyVista renders in a child process; if it fails for any
reason the picture is drawn with matplotlib instead (the x-z projection),
with a warning. Off-screen rendering uses VTK's EGL window (no X server
needed); it needs the system libraries libegl1 and libgl1-mesa-dri.

The child is ``python -m sphflow._render_child FRAME.vtp OUT.png [--title T]
[--field F] [--limits LO HI]``.
"""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from .fields import CMAPS, FIELDS, check_field, color_limits, frame_values

#: Seconds a child render may take before it is given up.
RENDER_TIMEOUT_S = 180


def render_in_child(frame: Path, png: Path, title: str = "", field: str = "speed",
                    limits: Optional[tuple[float, float]] = None, config: Optional[Mapping[str, Any]] = None,
                    surface_mesh: Optional[Path] = None) -> tuple[bool, str]:
    """Render ``frame`` to ``png`` with PyVista in a child process: (ok, reason if not).
    With ``config`` (spacing, h, rho0) the fluid is drawn as its free surface,
    reconstructed here; with ``surface_mesh``, as that surface file."""
    cmd = [sys.executable, "-m", "sphflow._render_child", str(frame), str(png), "--title", title, "--field", field]
    if limits is not None:
        cmd += ["--limits", repr(float(limits[0])), repr(float(limits[1]))]
    if surface_mesh is not None:
        cmd += ["--surface-mesh", str(surface_mesh)]
    if config is not None and all(key in config for key in ("spacing", "h", "rho0")):
        cmd += ["--surface", *(repr(float(config[key])) for key in ("spacing", "h", "rho0"))]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=RENDER_TIMEOUT_S)
    except (OSError, subprocess.TimeoutExpired) as err:
        return False, f"{type(err).__name__}: {err}"
    if done.returncode != 0 or not png.exists():
        tail = (done.stderr or "").strip().splitlines()[-1:] or [""]
        return False, f"exit code {done.returncode} {tail[0]}".strip()
    return True, ""


def _frame_dim(cloud: Any) -> int:
    return 3 if np.ptp(cloud.points[:, 2]) > 0 else 2


def render_frame(frame: Path, png: Path, title: str = "", *, field: str = "speed", limits: Optional[tuple[float, float]] = None,
                 config: Optional[Mapping[str, Any]] = None, bounds: Optional[Sequence[Sequence[float]]] = None,
                 surface_mesh: Optional[Path] = None) -> str:
    """Picture of a frame coloured by ``field`` over ``limits`` (default: this
    frame's range). ``config`` (a run's settings: spacing, domain, h, kernel)
    sizes the particles (without it, their spacing is measured) and, for a 3D
    speed picture, lets the fluid be drawn as its free surface; ``bounds``
    (lo, hi) [m] frame a 2D picture (default: this frame's particles); ``surface_mesh``
    (a 3D frame's surface file) is drawn as the fluid. Returns the renderer used: "matplotlib" for 2D,
    "pyvista" for 3D, or "matplotlib" for 3D when GL rendering is not available
    here (with a RuntimeWarning)."""
    import pyvista as pv

    check_field(field)
    frame, png = Path(frame), Path(png)
    cloud = pv.read(str(frame))
    dim = _frame_dim(cloud)
    if dim == 3:
        ok, reason = render_in_child(frame, png, title, field, limits, config, surface_mesh)
        if ok:
            return "pyvista"
        warnings.warn(f"PyVista off-screen rendering is not available here ({reason}); drawing {png.name} with matplotlib instead "
                      "(the x-z projection). Install libegl1 and libgl1-mesa-dri for GL pictures.", RuntimeWarning, stacklevel=2)
    from .plot import particles_png

    if config is None:
        config = {"h": None}
    values = _values(cloud, field, config, dim)
    kinds = np.asarray(cloud.point_data["kind"])
    if limits is None:
        limits = color_limits([values[kinds == 0]], field)
    particles_png(cloud.points[:, :dim], values, kinds, png, label=FIELDS[field], title=title, spacing=config.get("spacing"),
                  limits=limits, bounds=bounds, cmap=CMAPS[field])
    return "matplotlib"


def _values(cloud: Any, field: str, config: Mapping[str, Any], dim: int) -> np.ndarray:
    if field == "vorticity" and config.get("h") is None:
        raise ValueError("field: vorticity needs the run's h and kernel (pass config)")
    return frame_values(cloud, field, config)


def run_view(paths: Sequence[Path], field: str, config: Mapping[str, Any]) -> tuple[tuple[float, float], tuple[list[float], list[float]]]:
    """What every picture of a run shares: one colour range for all its frames
    (see :func:`sphflow.fields.color_limits`) and the box (lo, hi) [m] the
    particles fill over the run, so a falling block is seen to fall and a
    dam break is framed by its tank, not its much taller domain."""
    import pyvista as pv

    values, lo, hi = [], None, None
    for path in paths:
        cloud = pv.read(str(path))
        values.append(frame_values(cloud, field, config)[np.asarray(cloud.point_data["kind"]) == 0])
        pts = np.asarray(cloud.points)
        lo = pts.min(axis=0) if lo is None else np.minimum(lo, pts.min(axis=0))
        hi = pts.max(axis=0) if hi is None else np.maximum(hi, pts.max(axis=0))
    dim = len(config["domain_lo"])
    assert lo is not None and hi is not None, "a run has at least one frame"
    return color_limits(values, field), (list(lo[:dim]), list(hi[:dim]))


def final_picture(out_dir: Path, entries: Sequence[tuple[float, str]], config: Mapping[str, Any], name: str,
                  field: str = "speed") -> str:
    """``final.png`` of a run: its last frame, coloured over the range the
    field takes across all its frames, framed by the domain, the time in the
    title. Returns the renderer used (see :func:`render_frame`)."""
    out_dir = Path(out_dir)
    paths = [out_dir / f for _, f in entries]
    t, last = entries[-1]
    limits, bounds = run_view(paths, field, config)
    return render_frame(out_dir / last, out_dir / "final.png", title=f"{name}, t = {t:.3f} s", field=field, limits=limits,
                        config=config, bounds=bounds)
