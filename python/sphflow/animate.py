"""Animations of a finished run: every frame rendered off screen into a GIF or an MP4.

2D runs are drawn with matplotlib (:class:`sphflow.plot.ParticleFigure`), 3D
runs frame by frame with PyVista in a child process (see :mod:`sphflow.render`).
The colour range and the view are fixed across the run
(:func:`sphflow.render.run_view`), so a colour means one value throughout.
GIFs go through imageio and Pillow; MP4s need imageio-ffmpeg (which ships its
own ffmpeg binary, a large wheel): the optional extra ``sphflow[video]``.
"""

from __future__ import annotations

import importlib.util
import os
import tempfile
from pathlib import Path
from typing import Literal, Optional

import numpy as np

from .fields import CMAPS, FIELDS, check_field, frame_values
from .io import open_run
from .render import render_frame, run_view

#: Video encoders work on 16 x 16 pixel blocks: frames are padded (white) to multiples of it.
MACRO_BLOCK = 16

Format = Literal["gif", "mp4"]


def video_available() -> bool:
    """Whether MP4 can be written here (imageio-ffmpeg is installed)."""
    return importlib.util.find_spec("imageio_ffmpeg") is not None


def _pad(image: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    H, W = -(-h // MACRO_BLOCK) * MACRO_BLOCK, -(-w // MACRO_BLOCK) * MACRO_BLOCK
    if (H, W) == (h, w):
        return image
    out = np.full((H, W, 3), 255, np.uint8)
    out[:h, :w] = image
    return out


def _writer(path: Path, fmt: Format, fps: float):
    import imageio.v2 as imageio

    if fmt == "mp4":
        if not video_available():
            raise ValueError("MP4 needs imageio-ffmpeg, an optional extra: pip install 'sphflow[video]' (or write a GIF with --gif)")
        return imageio.get_writer(str(path), format="FFMPEG", fps=fps, codec="libx264", quality=7, macro_block_size=MACRO_BLOCK,
                                  ffmpeg_log_level="error")
    # Pillow's GIF writer takes the frame duration in milliseconds; loop=0 repeats forever.
    return imageio.get_writer(str(path), format="GIF", mode="I", duration=1000.0 / fps, loop=0)


def render_video(run_dir: os.PathLike | str, out: Optional[os.PathLike | str] = None, *, field: str = "speed",
                 fmt: Optional[Format] = None, fps: float = 10.0, progress: bool = True, width_in: float = 8.0, dpi: int = 100,
                 surface: bool = False) -> Path:
    """Render every frame of the run in ``run_dir`` into one animation and return its path.

    ``field``: speed, pressure, density or vorticity. ``fmt``: "gif" or "mp4"
    (default: from the suffix of ``out``, else mp4 where imageio-ffmpeg is installed, else gif; MP4 without it
    raises ValueError saying how to install it). ``out``: the file (default
    RUN_DIR/<scene>_<field>.<fmt>, e.g. runs/dam-break/dam_break_speed.gif).
    ``fps``: frames per second of the animation. ``width_in`` and ``dpi``: the
    size of 2D frames (inches, dots per inch). ``surface``: draw the fluid of a
    3D run as its free surface coloured by speed, from the surfaces ``sphflow
    surface`` wrote (reconstructed first, with a message, where they are
    missing); a ValueError for a 2D run or another field.
    """
    check_field(field)
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps: must be a positive number, got {fps}")
    if fmt is None and out is not None and Path(out).suffix.lower() in (".gif", ".mp4"):
        fmt = Path(out).suffix.lower()[1:]  # type: ignore[assignment]
    fmt = fmt or ("mp4" if video_available() else "gif")
    if fmt not in ("gif", "mp4"):
        raise ValueError(f"fmt: expected gif or mp4, got {fmt!r}")
    frames = open_run(run_dir, None)
    config = frames.config
    meshes = _surfaces(frames, field, progress) if surface else None
    scene = str(frames.summary.get("scene", "run"))
    path = Path(out) if out is not None else frames.run_dir / f"{scene}_{field}.{fmt}"
    limits, bounds = run_view(frames.paths, field, config)
    writer = _writer(path, fmt, fps)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(frames), unit="frame", desc=f"render {path.name}", mininterval=0.5)
    try:
        if frames.dim == 2:
            _write_2d(frames, writer, field, limits, bounds, scene, width_in, dpi, bar)
        else:
            _write_3d(frames, writer, field, limits, scene, config, bar, meshes)
    finally:
        writer.close()
        if bar is not None:
            bar.close()
    return path


def _write_2d(frames, writer, field, limits, bounds, scene, width_in, dpi, bar) -> None:
    import pyvista as pv

    from .plot import ParticleFigure

    figure = ParticleFigure(float(frames.spacing), limits, FIELDS[field], cmap=CMAPS[field], bounds=bounds, width_in=width_in, dpi=dpi)
    try:
        for t, frame in zip(frames.times, frames.paths):
            cloud = pv.read(str(frame))
            values = frame_values(cloud, field, frames.config)
            figure.draw(np.asarray(cloud.points)[:, :2], values, np.asarray(cloud.point_data["kind"]), f"{scene}, t = {t:.3f} s")
            writer.append_data(_pad(figure.rgb()))
            if bar is not None:
                bar.update(1)
    finally:
        figure.close()


def _surfaces(frames, field: str, progress: bool) -> list[Path]:
    """The surface file of every frame, for ``render --surface``; written
    first (sphflow surface) where they are missing."""
    import sys

    from .fluid_surface import surface_files, write_surfaces

    if frames.dim != 3:
        raise ValueError(f"--surface: free surfaces are reconstructed for 3D runs; {frames.run_dir} is {frames.dim}D "
                         "(render it without --surface)")
    if field != "speed":
        raise ValueError(f"--surface: the surface carries the speed only; drop --field {field} or --surface")
    files = surface_files(frames.run_dir)
    if files is None:
        print(f"sphflow: {frames.run_dir} has no surface for every frame; reconstructing them first (as `sphflow surface` does)",
              file=sys.stderr)
        write_surfaces(frames.run_dir, progress=progress)
        files = surface_files(frames.run_dir)
        assert files is not None, "write_surfaces wrote one surface per frame"
    return files


def _write_3d(frames, writer, field, limits, scene, config, bar, meshes=None) -> None:
    import imageio.v2 as imageio

    with tempfile.TemporaryDirectory(prefix="sphflow-render-") as tmp:
        for k, (t, frame) in enumerate(zip(frames.times, frames.paths)):
            png = Path(tmp) / f"{k:05d}.png"
            # Particles, or the surfaces when asked for (config would reconstruct them again here).
            render_frame(frame, png, title=f"{scene}, t = {t:.3f} s", field=field, limits=limits,
                         config=None if meshes is None else config, surface_mesh=None if meshes is None else meshes[k])
            writer.append_data(_pad(np.asarray(imageio.imread(png))[..., :3]))
            if bar is not None:
                bar.update(1)
