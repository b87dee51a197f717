"""A scene: the particles of a case and the solver settings chosen for it."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Optional

import numpy as np
from numpy.typing import NDArray

from ..config import SolverConfig
from ..motion import Motion
from ..simulation import Simulation
from ..state import FLUID, WALL


#: Fewer particle layers than this across the fluid get a warning (Scene.resolution_warnings).
MIN_PARTICLES_ACROSS = 10


def check_perturbation(amplitude: float, name: str = "amplitude") -> float:
    """``amplitude`` [spacings] if it is in [0, 0.5), so that each perturbed
    particle stays inside its own cell; else ValueError naming ``name``."""
    if not (isinstance(amplitude, (int, float)) and np.isfinite(amplitude) and 0.0 <= amplitude < 0.5):
        raise ValueError(f"{name} must be in [0, 0.5) spacings (a particle stays in its own cell), got {amplitude!r}")
    return float(amplitude)


@dataclass
class Scene:
    """Particles (N of them, D = 2 or 3) and settings for one case.

    positions (N, D) [m], velocities (N, D) [m/s], masses (N,) [kg, or kg/m in
    2D], densities (N,) [kg/m^3], kinds (N,) FLUID/WALL. ``params`` holds the
    case's own parameters (for reports and observables). ``wall_normals``
    (N, D) [m], where the builder knows the geometry: for each wall particle
    the vector to the nearest point of the wall surface (zeros for fluid
    rows); ``wall_model="mdbc"`` needs them.
    """

    name: str
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    masses: NDArray[np.float64]
    densities: NDArray[np.float64]
    kinds: NDArray[np.uint8]
    config: SolverConfig
    params: dict[str, Any] = field(default_factory=dict)
    wall_normals: Optional[NDArray[np.float64]] = None
    bodies: Optional[NDArray[np.int32]] = None
    motions: list[Motion] = field(default_factory=list)

    @property
    def dim(self) -> int:
        return self.positions.shape[1]

    @property
    def n_fluid(self) -> int:
        return int(np.count_nonzero(self.kinds == FLUID))

    @property
    def n_wall(self) -> int:
        return int(np.count_nonzero(self.kinds == WALL))

    def resolution_warnings(self) -> list[str]:
        """Warnings about a fluid too coarse to resolve: fewer than
        :data:`MIN_PARTICLES_ACROSS` particle layers along some axis (a
        kernel reaches about 3 spacings, so thinner fluid is mostly free
        surface and its results are not to be trusted)."""
        fluid = self.positions[self.kinds == FLUID]
        if len(fluid) == 0:
            return []
        layers = np.rint((fluid.max(axis=0) - fluid.min(axis=0)) / self.config.spacing).astype(int) + 1
        axis = int(np.argmin(layers))
        if layers[axis] >= MIN_PARTICLES_ACROSS:
            return []
        return [f"the fluid is only {layers[axis]} particles across along {'xyz'[axis]} (dx = {self.config.spacing:g} m): "
                f"fewer than {MIN_PARTICLES_ACROSS}, too coarse to trust; use a smaller dx"]

    def perturbed(self, amplitude: float, seed: int) -> "Scene":
        """A copy whose fluid particles are each displaced by independent
        uniform offsets in [-amplitude, amplitude] spacings along every axis
        (walls, velocities, masses and densities as built): one member of an
        ensemble of runs, for observables that a flow amplifies from
        perturbations far below the resolution (an impact's peak pressure).
        The same seed gives the same copy."""
        check_perturbation(amplitude)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a whole number >= 0, got {seed!r}")
        rng = np.random.default_rng(seed)
        positions = self.positions.copy()
        fluid = self.kinds == FLUID
        positions[fluid] += rng.uniform(-amplitude, amplitude, size=positions[fluid].shape) * self.config.spacing
        return replace(self, positions=positions, params={**self.params, "perturbation": {"amplitude": amplitude, "seed": seed}})

    def simulation(self, threads: Optional[int] = None, **solver_options: Any) -> Simulation:
        """A fresh simulation of this scene (optionally with other settings)."""
        config = self.config
        if threads is not None:
            solver_options["threads"] = threads
        if solver_options:
            config = config.with_options(**solver_options)
        return Simulation(self.positions, self.velocities, self.masses, self.densities, self.kinds, config,
                          wall_normals=self.wall_normals, bodies=self.bodies, motions=self.motions)
