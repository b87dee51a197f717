"""sphflow: fast, validated weakly compressible SPH with a Rust core.

Quick use::

    import sphflow
    scene = sphflow.scenarios.dam_break(dx=0.02)
    sim = scene.simulation()
    sim.advance_to(0.5)
    x = sim.positions()          # (N, 2) [m]

or ``sphflow.run(scene, "out", t_end=1.0)`` for frames, a summary and a picture;
``sphflow.sweep("dam-break", params={"dx": [0.04, 0.02]}, out_dir="study")``
for a study on dask.distributed (sweep.csv, charts, report.md).
Control volumes (fluxes and forces through a closed surface)::

    cv = sphflow.surface.box([1.5, 0.0], [3.5, 1.5])
    series = sphflow.flux.flux_from_run("out", cv)       # or ControlVolumeProbe live
"""

from ._version import __version__
from . import flux, probes, scenarios, scenes, surface
from ._core import neighbor_pairs
from .kernels import kernel_dw, kernel_w
from .config import SUPPORT_PER_H, SolverConfig
from .flux import ControlVolume, ControlVolumeProbe, flux_from_run
from .runner import run
from .scenes import SceneBuilder
from .simulation import DivergenceError, Simulation
from .studies import sweep
from .state import FLUID, WALL, ParticleState

__all__ = [
    "SUPPORT_PER_H",
    "FLUID",
    "WALL",
    "ParticleState",
    "DivergenceError",
    "Simulation",
    "ControlVolume",
    "ControlVolumeProbe",
    "flux",
    "probes",
    "flux_from_run",
    "surface",
    "SolverConfig",
    "kernel_w",
    "kernel_dw",
    "neighbor_pairs",
    "run",
    "SceneBuilder",
    "scenes",
    "sweep",
    "scenarios",
    "__version__",
]
