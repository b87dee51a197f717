"""The fluid's free surface of a 3D frame, reconstructed with splashsurf (pysplashsurf).

splashsurf interpolates the SPH "colour field" (sum of m_b / rho0 W) on a
marching-cubes grid and extracts its iso surface: a closed triangle mesh
around the fluid, the speed interpolated onto its vertices.
:func:`write_surfaces` writes one ``surfaces/surface_*.vtp`` per frame and a
``surface.pvd`` index, and adds the surfaces to the run's ``run.pvd`` as part
1 of each time step, so that ParaView opens particles and surface together
(docs/runs.md; the readers of the frames take part 0).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from .io import SURFACE_PART, read_pvd, write_pvd

#: Marching-cubes voxel edge in particle radii (spacing / 2): half a radius
#: resolves a spacing with four voxels.
CUBE_SIZE_RADII = 0.5
#: The colour-field level of the surface, splashsurf's default: a half-filled kernel support sits near 0.5.
ISO_THRESHOLD = 0.6


def reconstruct(positions: NDArray[np.float64], speed: NDArray[np.float64], *, spacing: float, h: float, rho0: float) -> Any:
    """The surface around fluid particles ``positions`` (N, 3) [m] of lattice
    ``spacing`` [m] and smoothing length ``h`` [m], as a PyVista PolyData of
    triangles with the point array ``speed`` [m/s]. Raises ValueError if there
    is nothing to reconstruct."""
    import pysplashsurf
    import pyvista as pv

    positions = np.ascontiguousarray(positions, dtype=np.float64)
    if positions.ndim != 2 or positions.shape[1] != 3:
        raise ValueError(f"positions: surface reconstruction is for 3D frames, got shape {positions.shape}")
    if len(positions) == 0:
        raise ValueError("positions: no fluid particles to reconstruct a surface around")
    radius = 0.5 * spacing
    mesh, _ = pysplashsurf.reconstruction_pipeline(
        positions, attributes_to_interpolate={"speed": np.ascontiguousarray(speed, dtype=np.float64)},
        particle_radius=radius, rest_density=rho0, smoothing_length=h / radius, cube_size=CUBE_SIZE_RADII,
        iso_surface_threshold=ISO_THRESHOLD, mesh_cleanup=True)
    vertices = np.asarray(mesh.mesh.vertices, dtype=np.float64)
    triangles = np.asarray(mesh.mesh.triangles, dtype=np.int64)
    surface = pv.PolyData(vertices, np.column_stack([np.full(len(triangles), 3), triangles]).ravel())
    surface.point_data["speed"] = np.asarray(mesh.point_attributes["speed"], dtype=np.float64)
    return surface


def frame_surface(cloud: Any, config: Mapping[str, Any]) -> Any:
    """The surface of a frame (a PolyData of particles, as the run writes them)."""
    fluid = np.asarray(cloud.point_data["kind"]) == 0
    return reconstruct(np.asarray(cloud.points)[fluid], np.asarray(cloud.point_data["speed"])[fluid],
                       spacing=float(config["spacing"]), h=float(config["h"]), rho0=float(config["rho0"]))


def write_surfaces(run_dir: os.PathLike | str, progress: bool = False) -> Path:
    """Reconstruct the surface of every frame of a 3D run: ``surfaces/surface_*.vtp``
    and their index ``surface.pvd``. Returns the index's path."""
    import pyvista as pv

    from .io import open_run

    frames = open_run(run_dir)
    if frames.dim != 3:
        raise ValueError(f"run_dir: surfaces are reconstructed for 3D runs; {frames.run_dir} is {frames.dim}D")
    out = frames.run_dir / "surfaces"
    out.mkdir(exist_ok=True)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(frames), unit="frame", desc="surfaces", mininterval=0.5)
    entries = []
    try:
        for k, (t, path) in enumerate(zip(frames.times, frames.paths)):
            name = f"surface_{k:05d}.vtp"
            frame_surface(pv.read(str(path)), frames.config).save(str(out / name), binary=True)
            entries.append((t, f"surfaces/{name}"))
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    index = frames.run_dir / "surface.pvd"
    write_pvd(index, [(0, t, f) for t, f in entries])
    # run.pvd lists the surfaces too, as part 1 beside each frame's particles
    # (part 0): ParaView opens both as one multiblock series.
    run_pvd = frames.run_dir / "run.pvd"
    kept = [e for e in read_pvd(run_pvd) if e[0] != SURFACE_PART]
    write_pvd(run_pvd, kept + [(SURFACE_PART, t, f) for t, f in entries])
    return index


def surface_files(run_dir: os.PathLike | str) -> list[Path] | None:
    """The surface file of every frame of a run, in frame order, from its
    surface.pvd (written by :func:`write_surfaces`), or None if that index is
    missing or does not cover every frame with an existing file."""
    from .io import open_run

    frames = open_run(run_dir)
    index = frames.run_dir / "surface.pvd"
    if not index.is_file():
        return None
    by_time = {t: frames.run_dir / f for _, t, f in read_pvd(index)}
    files = [by_time.get(t) for t in frames.times]
    if any(f is None or not f.is_file() for f in files):
        return None
    return files  # type: ignore[return-value]
