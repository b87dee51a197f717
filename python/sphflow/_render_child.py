"""The child process that renders a 3D frame with PyVista off screen.

Kept apart from the package's imports: if GL is missing, VTK kills this
process (a segfault at the first render), not the caller. VTK's EGL window
needs no X server.

Usage: ``python -m sphflow._render_child FRAME.vtp OUT.png [--title T] [--field F] [--limits LO HI]
[--surface SPACING H RHO0] [--surface-mesh SURFACE.vtp]``. With ``--surface`` (and the field speed) the
fluid is drawn as its reconstructed free surface (:mod:`sphflow.fluid_surface`)
coloured by the interpolated speed, instead of as particles; with
``--surface-mesh``, as that surface (written by ``sphflow surface``).
"""

from __future__ import annotations

import os

# Must be set before VTK creates a window.
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

import argparse  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

#: Window size in pixels (multiples of 16, as video encoders want).
WINDOW_SIZE = (1280, 720)
#: Wall particles are drawn this opaque: the tank is seen, the water through it.
WALL_OPACITY = 0.08


def render(frame: Path, png: Path, title: str, field: str = "speed", limits: tuple[float, float] | None = None,
           surface: tuple[float, float, float] | None = None, surface_mesh: Path | None = None) -> None:
    import numpy as np
    import pyvista as pv

    from sphflow.fields import CMAPS, FIELDS

    pv.OFF_SCREEN = True
    cloud = pv.read(str(frame))
    kind = np.asarray(cloud.point_data["kind"])
    fluid = cloud.extract_points(kind == 0, adjacent_cells=False)
    walls = cloud.extract_points(kind == 1, adjacent_cells=False)
    plotter = pv.Plotter(off_screen=True, window_size=list(WINDOW_SIZE))
    plotter.set_background("white")
    size = max(2.0, min(12.0, 1500.0 / np.sqrt(max(cloud.n_points, 1))))
    if walls.n_points:
        # The tank as an outline and faint wall particles, so the fluid inside is what is seen.
        plotter.add_mesh(walls.outline(), color="#505050", line_width=2)
        plotter.add_mesh(walls, color="#8a8a8a", point_size=max(1.0, size / 2), opacity=WALL_OPACITY, render_points_as_spheres=False)
    bar = {"title": FIELDS[field].replace("$^3$", "^3"), "color": "black", "vertical": True, "position_x": 0.88, "position_y": 0.2,
           "height": 0.6}
    if surface_mesh is not None:
        plotter.add_mesh(pv.read(str(surface_mesh)), scalars="speed", cmap=CMAPS["speed"], clim=limits, smooth_shading=True,
                         specular=0.3, scalar_bar_args=bar)
    elif surface is not None and field == "speed" and fluid.n_points:
        from sphflow.fluid_surface import reconstruct

        spacing, h, rho0 = surface
        mesh = reconstruct(np.asarray(fluid.points), np.asarray(fluid.point_data["speed"]), spacing=spacing, h=h, rho0=rho0)
        plotter.add_mesh(mesh, scalars="speed", cmap=CMAPS[field], clim=limits, smooth_shading=True, specular=0.3,
                         scalar_bar_args=bar)
    else:
        plotter.add_mesh(fluid, scalars=field, cmap=CMAPS[field], clim=limits, point_size=size, render_points_as_spheres=True,
                         scalar_bar_args=bar)
    plotter.show_bounds(color="black", xtitle="x [m]", ytitle="y [m]", ztitle="z [m]", location="outer", font_size=10)
    if title:
        plotter.add_text(title, font_size=12, color="black")
    plotter.view_isometric()
    plotter.screenshot(str(png))
    plotter.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Render a VTK particle frame to PNG off screen.")
    parser.add_argument("frame", type=Path)
    parser.add_argument("png", type=Path)
    parser.add_argument("--title", default="")
    parser.add_argument("--field", default="speed")
    parser.add_argument("--limits", type=float, nargs=2)
    parser.add_argument("--surface", type=float, nargs=3, metavar=("SPACING", "H", "RHO0"))
    parser.add_argument("--surface-mesh", type=Path)
    args = parser.parse_args(argv)
    render(args.frame, args.png, args.title, args.field, tuple(args.limits) if args.limits else None,
           tuple(args.surface) if args.surface else None, args.surface_mesh)
    return 0


if __name__ == "__main__":
    sys.exit(main())
