"""Type stub of the Rust extension module ``sphflow._core`` (PyO3).

Shapes: N particles, D = 2 or 3. Units: SI. Every array returned is a new
numpy array in the order the particles were given.
"""

from typing import Any, Literal, Optional, Sequence, final

import numpy as np
from numpy.typing import NDArray

__all__ = ["Simulation", "kernel_w", "kernel_dw", "neighbor_pairs", "settings", "check_settings", "tait_pressure", "tait_density", "DivergenceError", "FLUID", "WALL", "OUTSIDE", "SUPPORT_PER_H"]

FLUID: int
WALL: int
OUTSIDE: int
SUPPORT_PER_H: float

class DivergenceError(RuntimeError):
    """The run diverged. Attributes: step, time [s], particle_id, reason
    ("not_finite", "density_out_of_window", "left_domain"), position,
    velocity, density."""

    step: int
    time: float
    particle_id: int
    reason: str
    position: list[float]
    velocity: list[float]
    density: float

@final
class Simulation:
    """A simulation of dimension D = positions.shape[1]; every solver setting
    by keyword (see settings()), None keeping its default."""

    def __new__(
        cls,
        positions: NDArray[np.float64],
        velocities: NDArray[np.float64],
        masses: NDArray[np.float64],
        densities: NDArray[np.float64],
        kinds: NDArray[np.int64],
        *,
        wall_normals: Optional[NDArray[np.float64]] = None,
        bodies: Optional[NDArray[np.int64]] = None,
        motions: Optional[list[dict[str, Any]]] = None,
        # BEGIN settings: generated from the core's declaration by `python -m sphflow.stubs`
        spacing: float,
        h: float,
        c0: float,
        domain_lo: Sequence[float],
        domain_hi: Sequence[float],
        rho0: Optional[float] = ...,
        gamma: Optional[float] = ...,
        gravity: Optional[Sequence[float]] = ...,
        periodic: Optional[Sequence[bool]] = ...,
        kernel: Optional[Literal['wendland_c2', 'cubic_spline']] = ...,
        density_method: Optional[Literal['continuity', 'summation']] = ...,
        diffusion: Optional[Literal['fourtakas', 'molteni', 'riemann', 'none']] = ...,
        delta: Optional[float] = ...,
        alpha: Optional[float] = ...,
        wall_alpha: Optional[float] = ...,
        wall_model: Optional[Literal['dbc', 'mdbc']] = ...,
        pressure_scheme: Optional[Literal['symmetric', 'riemann']] = ...,
        tension: Optional[Literal['everywhere', 'bulk']] = ...,
        density_reinit: Optional[int] = ...,
        viscosity: Optional[float] = ...,
        no_slip: Optional[bool] = ...,
        background_pressure: Optional[float] = ...,
        shifting: Optional[float] = ...,
        cfl: Optional[float] = ...,
        force_factor: Optional[float] = ...,
        fixed_dt: Optional[float] = ...,
        density_window: Optional[tuple[float, float]] = ...,
        outside: Optional[Literal['remove', 'stop']] = ...,
        threads: Optional[int] = ...,
        # END settings
    ) -> Simulation: ...
    def step(self, n: Optional[int] = None) -> None: ...
    def advance_to(self, t_end: float, max_steps: Optional[int] = None, *, pause_at: Optional[float] = None) -> None: ...
    def particles_near(self, points: NDArray[np.float64], radius: float) -> dict[str, NDArray[Any]]: ...
    def point_sums(self, points: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]: ...
    def add_recorder(self, points: NDArray[np.float64], rate: float, last: Optional[float] = None) -> int: ...
    def take_records(self, index: int) -> dict[str, NDArray[np.float64]]: ...
    def state(self) -> dict[str, Any]: ...
    @staticmethod
    def restore(state: dict[str, Any], *, motions: Optional[list[dict[str, Any]]] = None, **settings: Any) -> Simulation: ...
    @property
    def dim(self) -> int: ...
    @property
    def n_particles(self) -> int: ...
    @property
    def time(self) -> float: ...
    @property
    def n_steps(self) -> int: ...
    @property
    def next_dt(self) -> float: ...
    def stats(self) -> dict[str, Any]: ...
    def positions(self) -> NDArray[np.float64]: ...
    def velocities(self) -> NDArray[np.float64]: ...
    def accelerations(self) -> NDArray[np.float64]: ...
    def densities(self) -> NDArray[np.float64]: ...
    def pressures(self) -> NDArray[np.float64]: ...
    def masses(self) -> NDArray[np.float64]: ...
    def kinds(self) -> NDArray[np.uint8]: ...
    def exits(self) -> dict[str, Any]: ...

def kernel_w(r: NDArray[np.float64], h: float, dim: int, kernel: str = "wendland_c2") -> NDArray[np.float64]: ...
def kernel_dw(r: NDArray[np.float64], h: float, dim: int, kernel: str = "wendland_c2") -> NDArray[np.float64]: ...
def neighbor_pairs(
    positions: NDArray[np.float64],
    support: float,
    domain_lo: Sequence[float],
    domain_hi: Sequence[float],
    periodic: Optional[Sequence[bool]] = None,
) -> NDArray[np.int64]: ...
def settings() -> list[dict[str, Any]]:
    """The declaration of every solver setting (see sphflow.config.Setting)."""
    ...

def check_settings(dim: int, **settings: Any) -> None:
    """Check settings for a dim-dimensional scene; raises ValueError or TypeError naming the setting."""
    ...

def tait_pressure(
    density: NDArray[np.float64], rho0: float, c0: float, gamma: float, background_pressure: float = 0.0
) -> NDArray[np.float64]: ...
def tait_density(
    pressure: NDArray[np.float64], rho0: float, c0: float, gamma: float, background_pressure: float = 0.0
) -> NDArray[np.float64]: ...
