"""Free fall: a block of fluid released in gravity with nothing to hold it.

No pressure builds inside a freely falling body, so every particle follows
z = z0 - g t^2 / 2 exactly: a check of the integrator and of the force pass
(a uniform velocity field gives zero density rate, pressure and viscosity).
"""

from __future__ import annotations

from typing import Any, Literal, Optional

import numpy as np

from ..config import SolverConfig, as_tuple
from ..state import FLUID
from ._builders import GRAVITY, cells, check_positive, lattice
from .case import Case
from .scene import Scene


#: The fall time [s] of a free-fall scene built without one (and the case's default t_end).
DEFAULT_FALL_TIME = 0.5


#: The solver settings the case chooses over the core's defaults (``sphflow run``'s
#: help shows them).
SOLVER_DEFAULTS: dict[str, Any] = {"diffusion": "molteni"}


def free_fall(
    *,
    dx: float = 0.05,
    width: float = 0.5,
    height: float = 0.5,
    fall_time: Optional[float] = None,
    dim: Literal[2, 3] = 2,
    h_over_dx: float = 1.5,
    c0: Optional[float] = None,
    rho0: float = 1000.0,
    g: float = GRAVITY,
    **solver_options: Any,
) -> Scene:
    """A rectangular block (a box in 3D), its bottom at z = 0, with room to fall.

    Density diffusion defaults to "molteni": the hydrostatic correction of
    "fourtakas" assumes the fluid is supported, which a falling body is not.

    Args:
        dx: particle spacing [m].
        width: block width along x (and y in 3D) [m].
        height: block height [m].
        fall_time: time the domain leaves room to fall for [s]; default 0.5 (sphflow run: its --t-end); a run past it leaves the domain.
        dim: dimension [-].
        h_over_dx: smoothing length over spacing [-].
        c0: speed of sound [m/s]; default 10 g fall_time (10 times the speed reached).
        rho0: rest density [kg/m^3].
        g: gravity [m/s^2], along -y (2D) or -z (3D).
        **solver_options: any other SolverConfig field (kernel, alpha, ...).
    """
    dx = check_positive("dx", dx)
    fall_time = check_positive("fall_time", DEFAULT_FALL_TIME if fall_time is None else fall_time)
    g = check_positive("g", g)
    if dim not in (2, 3):
        raise ValueError(f"dim: must be 2 or 3, got {dim}")
    n = [cells("width", width, dx)] * (dim - 1) + [cells("height", height, dx)]
    positions = lattice(n, dx)
    if c0 is None:
        c0 = 10.0 * g * fall_time
    drop = 0.5 * g * fall_time**2
    margin = 4.0 * dx
    lo = [-margin] * (dim - 1) + [-drop - margin - 0.1 * height]
    hi = [k * dx + margin for k in n]
    solver_options = {**SOLVER_DEFAULTS, **solver_options}
    config = SolverConfig(h=h_over_dx * dx, spacing=dx, c0=c0, domain_lo=as_tuple(lo), domain_hi=as_tuple(hi), rho0=rho0,
                          gravity=as_tuple([0.0] * (dim - 1) + [-g]), **solver_options)
    count = len(positions)
    params = dict(dx=dx, g=g, fall_time=fall_time, c0=c0, h_over_dx=h_over_dx, drop=drop)
    return Scene("free_fall", positions, np.zeros_like(positions), np.full(count, rho0 * dx**dim), np.full(count, rho0),
                 np.full(count, FLUID, np.uint8), config, params)


CASE = Case(
    name="free-fall",
    builder=free_fall,
    t_end=DEFAULT_FALL_TIME,
    summary="a block of water falls freely: every particle follows z0 - g t^2 / 2",
    t_end_parameter="fall_time",
    solver_defaults=SOLVER_DEFAULTS,
)
