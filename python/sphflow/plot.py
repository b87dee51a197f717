"""Charts and 2D particle pictures with matplotlib (no display needed)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np
from numpy.typing import NDArray

#: Pixels of the splat grid per particle spacing: enough for round particle edges.
PIXELS_PER_SPACING = 4
#: The splat grid's longest side [pixels], so fine runs stay quick to draw.
MAX_GRID_PIXELS = 1600
#: The colour of wall particles.
WALL_COLOR = "#9a9a9a"


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def typical_spacing(positions: NDArray[np.float64]) -> float:
    """The median distance to the nearest other particle [m] (for frames that do not carry the spacing)."""
    from scipy.spatial import cKDTree

    if len(positions) < 2:
        return 1.0
    distances, _ = cKDTree(positions).query(positions, k=2)
    spacing = float(np.median(distances[:, 1]))
    return spacing if spacing > 0 else 1.0


def splat(points: NDArray[np.float64], values: Optional[NDArray[np.float64]], spacing: float,
          extent: tuple[float, float, float, float]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Particles as Gaussian splats on a pixel grid over ``extent`` (x0, x1, z0, z1) [m].

    Each particle stands for a spacing x spacing cell: its value is spread with
    a Gaussian of sigma = spacing / 2 and normalised by the spread particle
    count (a Shepard average), and a pixel is covered where that count reaches
    half of a full lattice's, which puts the edge of the fluid half a spacing
    beyond the outer particles: the particles' true extent. Returns (field,
    covered), rows along z from the bottom.
    """
    from scipy.ndimage import gaussian_filter

    x0, x1, z0, z1 = extent
    pixel = max(spacing / PIXELS_PER_SPACING, max(x1 - x0, z1 - z0) / MAX_GRID_PIXELS)
    nx, nz = max(1, int(np.ceil((x1 - x0) / pixel))), max(1, int(np.ceil((z1 - z0) / pixel)))
    # Cloud-in-cell deposit (each particle shared among its four nearest pixel
    # centres): rounding to one pixel would notch the edges of a regular lattice.
    fx = np.clip((points[:, 0] - x0) / pixel - 0.5, 0.0, nx - 1.0)
    fz = np.clip((points[:, 1] - z0) / pixel - 0.5, 0.0, nz - 1.0)
    ix, iz = np.minimum(fx.astype(int), max(nx - 2, 0)), np.minimum(fz.astype(int), max(nz - 2, 0))
    wx, wz = fx - ix, fz - iz
    corners = [(0, 0, (1 - wx) * (1 - wz)), (1, 0, wx * (1 - wz)), (0, 1, (1 - wx) * wz), (1, 1, wx * wz)]

    def deposit(weights: NDArray[np.float64]) -> NDArray[np.float64]:
        grid = np.zeros((nz, nx))
        for dx_, dz_, w in corners:
            np.add.at(grid, (np.minimum(iz + dz_, nz - 1), np.minimum(ix + dx_, nx - 1)), w * weights)
        return gaussian_filter(grid, sigma, mode="constant")

    sigma = 0.5 * spacing / pixel
    spread = deposit(np.ones(len(points)))
    # A full lattice puts (pixel / spacing)^2 particles on each pixel.
    covered = spread >= 0.5 * (pixel / spacing) ** 2
    if values is None:
        return spread, covered
    field = deposit(np.asarray(values, np.float64)) / np.maximum(spread, 1e-300)
    return field, covered


def _extent(positions: NDArray[np.float64], spacing: float, bounds: Optional[Sequence[Sequence[float]]]) -> tuple[float, float, float, float]:
    vertical = positions.shape[1] - 1
    if bounds is not None:
        lo, hi = bounds
        x0, x1, z0, z1 = float(lo[0]), float(hi[0]), float(lo[vertical]), float(hi[vertical])
    else:
        x0, x1 = float(positions[:, 0].min()), float(positions[:, 0].max())
        z0, z1 = float(positions[:, vertical].min()), float(positions[:, vertical].max())
    pad = spacing
    return x0 - pad, x1 + pad, z0 - pad, z1 + pad


class ParticleFigure:
    """A matplotlib figure of a 2D state (or the x-z projection of a 3D one):
    axes in metres, fluid as smooth splats coloured by a field over a fixed
    range ``limits``, walls grey, the colour bar beside the tank, the time in
    the title. :meth:`draw` redraws it for another frame of the same run,
    keeping the axes and the colour range (what an animation needs)."""

    def __init__(self, spacing: float, limits: tuple[float, float], label: str, *, cmap: str = "viridis",
                 bounds: Optional[Sequence[Sequence[float]]] = None, width_in: float = 8.0, dpi: int = 120) -> None:
        self.plt = pyplot()
        self.spacing, self.limits, self.label, self.cmap, self.bounds = spacing, limits, label, cmap, bounds
        self.width_in, self.dpi = width_in, dpi
        self.fig: Any = None

    def _setup(self, extent: tuple[float, float, float, float], dim: int) -> None:
        x0, x1, z0, z1 = extent
        aspect = (z1 - z0) / max(x1 - x0, 1e-12)
        self.fig, self.ax = self.plt.subplots(figsize=(self.width_in, float(np.clip(self.width_in * 0.8 * aspect + 1.0, 2.5, 9.0))),
                                              dpi=self.dpi)
        self.ax.set_aspect("equal")
        self.ax.set_xlabel("x [m]")
        self.ax.set_ylabel("z [m]" if dim == 3 else "y [m]")
        self.ax.set_xlim(x0, x1)
        self.ax.set_ylim(z0, z1)
        from matplotlib.colors import ListedColormap

        blank = np.zeros((1, 1))
        self.walls = self.ax.imshow(np.ma.masked_all((1, 1)), extent=extent, origin="lower", cmap=ListedColormap([WALL_COLOR]),
                                    vmin=0, vmax=1, interpolation="bilinear")
        self.fluid = self.ax.imshow(np.ma.masked_array(blank, mask=True), extent=extent, origin="lower", cmap=self.cmap,
                                    vmin=self.limits[0], vmax=self.limits[1], interpolation="bilinear")
        # The colour bar in its own axes beside the tank, never over it.
        self.colorbar = self.fig.colorbar(self.fluid, ax=self.ax, label=self.label, fraction=0.046, pad=0.03)
        self.extent = extent

    def draw(self, positions: NDArray[np.float64], values: NDArray[np.float64], kinds: NDArray[np.integer], title: str = "") -> Any:
        """Draw one frame; returns the figure."""
        vertical = positions.shape[1] - 1
        xz = positions[:, [0, vertical]]
        if self.fig is None:
            self._setup(_extent(positions, self.spacing, self.bounds), positions.shape[1])
        fluid = kinds == 0
        field, covered = splat(xz[fluid], values[fluid], self.spacing, self.extent)
        self.fluid.set_data(np.ma.masked_array(field, mask=~covered))
        wall = kinds == 1  # not the particles taken out of the run (kind 2)
        if np.any(wall):
            _, wall_covered = splat(xz[wall], None, self.spacing, self.extent)
            self.walls.set_data(np.ma.masked_array(np.ones(wall_covered.shape), mask=~wall_covered))
        self.ax.set_title(title)
        return self.fig

    def save(self, path: Path) -> None:
        self.fig.savefig(path, bbox_inches="tight")

    def rgb(self) -> NDArray[np.uint8]:
        """The figure as an (H, W, 3) image, the same size for every frame."""
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        if self.fig is not None:
            self.plt.close(self.fig)


def particles_png(positions: NDArray[np.float64], values: NDArray[np.float64], kinds: NDArray[np.integer], path: Path,
                  label: str = "speed [m/s]", title: str = "", *, spacing: Optional[float] = None,
                  limits: Optional[tuple[float, float]] = None, bounds: Optional[Sequence[Sequence[float]]] = None,
                  cmap: str = "viridis") -> None:
    """Particles of a 2D state (or the x-z projection of a 3D one) coloured by
    ``values`` over ``limits`` (default: the fluid's range) and drawn at their
    true size ``spacing`` [m] (default: from the nearest-neighbour distances);
    ``bounds`` (lo, hi) [m], e.g. the domain, frames the picture (default: the particles)."""
    fluid = kinds == 0
    if spacing is None:
        spacing = typical_spacing(positions)
    if limits is None:
        from .fields import color_limits

        limits = color_limits([values[fluid]], "speed" if label.startswith("speed") else "density")
    figure = ParticleFigure(spacing, limits, label, cmap=cmap, bounds=bounds)
    try:
        figure.draw(positions, values, kinds, title)
        figure.save(path)
    finally:
        figure.close()
