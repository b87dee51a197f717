"""Type stub of the Rust extension module ``sphflow._core`` (PyO3).

Shapes: N particles, D = 2 or 3. Units: SI. Every array returned is a new
numpy array in the order the particles were given.
"""

from typing import Any, Optional, Sequence

import numpy as np
from numpy.typing import NDArray

FLUID: int
WALL: int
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

class Simulation:
    def __init__(
        self,
        positions: NDArray[np.float64],
        velocities: NDArray[np.float64],
        masses: NDArray[np.float64],
        densities: NDArray[np.float64],
        kinds: NDArray[np.int64],
        *,
        h: float,
        spacing: float,
        c0: float,
        domain_lo: Sequence[float],
        domain_hi: Sequence[float],
        rho0: float = 1000.0,
        gamma: float = 7.0,
        kernel: str = "wendland_c2",
        density_method: str = "continuity",
        diffusion: str = "fourtakas",
        delta: float = 0.1,
        alpha: float = 0.1,
        viscosity: float = 0.0,
        no_slip: bool = True,
        background_pressure: float = 0.0,
        shifting: float = 0.0,
        gravity: Optional[Sequence[float]] = None,
        cfl: float = 0.3,
        force_factor: float = 0.25,
        fixed_dt: Optional[float] = None,
        periodic: Optional[Sequence[bool]] = None,
        density_window: tuple[float, float] = (0.7, 1.3),
        threads: Optional[int] = None,
    ) -> None: ...
    def step(self, n: int = 1) -> None: ...
    def advance_to(self, t_end: float, max_steps: Optional[int] = None) -> None: ...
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

def kernel_w(r: NDArray[np.float64], h: float, dim: int, kernel: str = "wendland_c2") -> NDArray[np.float64]: ...
def kernel_dw(r: NDArray[np.float64], h: float, dim: int, kernel: str = "wendland_c2") -> NDArray[np.float64]: ...
def neighbor_pairs(
    positions: NDArray[np.float64],
    support: float,
    domain_lo: Sequence[float],
    domain_hi: Sequence[float],
    periodic: Optional[Sequence[bool]] = None,
) -> NDArray[np.int64]: ...
