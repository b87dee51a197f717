"""The Python face of the Rust simulation: numpy arrays in and out, checked input."""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import Any, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._version import __version__
from .config import SolverConfig
from .io import atomic_path
from .motion import Motion, motion_from_dict
from .state import FLUID, WALL

#: The version of the checkpoint layout (docs/checkpoints.md). A checkpoint
#: of another version is refused: its arrays could mean something else.
CHECKPOINT_FORMAT_VERSION = 3

#: The state entries that are arrays (the rest are scalars, kept in the header).
_STATE_ARRAYS = ("pos", "vel", "rho", "mass", "kind", "id", "sorted_pos", "acc", "drho", "vel_pred", "rho_pred", "body_of",
                 "body_reference", "out_id", "out_time", "out_pos", "out_vel", "out_rho", "out_mass")
#: Arrays a checkpoint may lack (those written before walls had normals).
_OPTIONAL_ARRAYS = ("normal",)

DivergenceError = _core.DivergenceError


def as_real_array(name: str, value: ArrayLike, ndim: int) -> NDArray[np.float64]:
    """``value`` as a C-contiguous float64 array of ``ndim`` dimensions.

    Raises TypeError for non-numeric data and ValueError for a wrong number of
    dimensions, naming the argument. Values are checked by the core.
    """
    array = np.asarray(value)
    if array.dtype.kind not in "iuf":
        raise TypeError(f"{name}: expected a real-valued numeric array, got dtype {array.dtype}")
    if array.ndim != ndim:
        raise ValueError(f"{name}: expected a {ndim}-D array, got shape {array.shape}")
    return np.ascontiguousarray(array, dtype=np.float64)


def as_kind_array(value: ArrayLike) -> NDArray[np.int64]:
    array = np.asarray(value)
    if array.dtype.kind not in "iu":
        raise TypeError(f"kinds: expected an integer array (0 fluid, 1 wall), got dtype {array.dtype}")
    if array.ndim != 1:
        raise ValueError(f"kinds: expected a 1-D array, got shape {array.shape}")
    return np.ascontiguousarray(array, dtype=np.int64)


class Simulation:
    """A weakly compressible SPH simulation in 2D or 3D.

    Parameters (N particles, D = 2 or 3 from the shape of ``positions``):
        positions: (N, D) [m]
        velocities: (N, D) [m/s]; walls keep theirs (0 for fixed walls)
        masses: (N,) [kg] (per unit depth in 2D, kg/m)
        densities: (N,) [kg/m^3]
        kinds: (N,) integers, FLUID (0) or WALL (1)
        config: the solver settings
        wall_normals: (N, D) [m] or None: for each wall particle the vector to the
            nearest point of the wall surface (on the fluid side; its length the
            distance); rows of fluid particles are ignored. Needed by
            ``wall_model="mdbc"``, whose ghost node is x + 2 wall_normal. The
            normals of a turning body turn with it.
        bodies: (N,) integers, the wall body of each particle (0, 1, ...; -1
            for fluid and for walls without a body), or None
        motions: one :mod:`sphflow.motion` motion per body (body k moves by
            ``motions[k]``; its particles take their positions and
            velocities from it at every step). Walls without a body keep
            the velocity given in ``velocities``.

    Rows keep their order: every array read back is in the order given here.
    A fluid particle that leaves the domain (on a non-periodic axis) is taken
    out of the computation with the default setting ``outside="remove"``:
    its rows then hold its state as it left, its kind is OUTSIDE (2), and
    :meth:`exits` lists it with the time it left (``outside="stop"`` stops
    the run with a DivergenceError instead).
    Bad input raises ValueError or TypeError naming the argument; a diverging
    run raises DivergenceError naming the step, time and worst particle.
    """

    def __init__(
        self,
        positions: ArrayLike,
        velocities: ArrayLike,
        masses: ArrayLike,
        densities: ArrayLike,
        kinds: ArrayLike,
        config: SolverConfig,
        wall_normals: Optional[ArrayLike] = None,
        bodies: Optional[ArrayLike] = None,
        motions: Optional[list[Motion]] = None,
    ) -> None:
        if not isinstance(config, SolverConfig):
            raise TypeError(f"config: expected a SolverConfig, got {type(config).__name__}")
        x = as_real_array("positions", positions, 2)
        if x.shape[1] not in (2, 3):
            raise ValueError(f"positions: expected shape (N, 2) or (N, 3), got {x.shape}")
        v = as_real_array("velocities", velocities, 2)
        if v.shape != x.shape:
            raise ValueError(f"velocities: expected shape {x.shape} like positions, got {v.shape}")
        m = as_real_array("masses", masses, 1)
        rho = as_real_array("densities", densities, 1)
        k = as_kind_array(kinds)
        for name, arr in (("masses", m), ("densities", rho), ("kinds", k)):
            if arr.shape[0] != x.shape[0]:
                raise ValueError(f"{name}: expected {x.shape[0]} rows like positions, got {arr.shape[0]}")
        normals = None
        if wall_normals is not None:
            normals = as_real_array("wall_normals", wall_normals, 2)
            if normals.shape != x.shape:
                raise ValueError(f"wall_normals: expected shape {x.shape} like positions, got {normals.shape}")
        self.config = config
        body_array, self.motions = check_bodies(bodies, motions, x.shape[0], x.shape[1])
        specs = [mo._spec(x.shape[1]) for mo in self.motions] if body_array is not None else None
        self._sim = _core.Simulation(x, v, m, rho, k, wall_normals=normals, bodies=body_array, motions=specs, **config.core_kwargs())

    # Stepping (the GIL is released inside; Ctrl-C stops at a step boundary
    # within a fraction of a second, raising KeyboardInterrupt).
    def step(self, n: int = 1) -> None:
        """Take ``n`` time steps."""
        self._sim.step(n)

    def advance_to(self, t_end: float, max_steps: Optional[int] = None, *, pause_at: Optional[float] = None) -> None:
        """Step until the simulated time is ``t_end`` [s] (landing on it exactly;
        an earlier time than now is a ValueError). With ``pause_at`` [s],
        return after the first step that ends at or after it: the steps are
        those of the call without it (each dt depends on the state and t_end
        only), so sampling at pauses leaves the run bit for bit unchanged."""
        self._sim.advance_to(t_end, max_steps, pause_at=pause_at)

    def particles_near(self, points: ArrayLike, radius: float) -> dict[str, NDArray[Any]]:
        """The particles within ``radius`` [m] (at most the kernel support)
        of each of ``points`` (M, D) [m], found in the core's cells around
        each point (the cost is the neighbours found, not N). A dict: per pair
        (P, point by point) ``point`` (P,) the point's row, ``index`` (P,) the
        particle's row in the per-particle arrays, ``offset`` (P, D)
        x_b - point [m] at the nearest periodic image; per particle found (K)
        ``id`` (K,) its row in positions(), ``position`` (K, D) [m],
        ``velocity`` (K, D) [m/s], ``density`` (K,) [kg/m^3], ``pressure``
        (K,) [Pa], ``mass`` (K,) [kg, kg/m in 2D], ``kind`` (K,)."""
        return self._sim.particles_near(as_real_array("points", points, 2), radius)

    def point_sums(self, points: ArrayLike) -> dict[str, NDArray[np.float64]]:
        """What the probes read at ``points`` (M, D) [m] from the particles
        within the kernel support (sphflow.probes.PointSums): ``c_fluid``
        (M,), ``c_wall`` (M,) kernel sums, ``pressure`` (M,) [Pa] (corrected
        interpolant of the fluid's), ``velocity`` (M, D) [m/s] (Shepard's)."""
        return self._sim.point_sums(as_real_array("points", points, 2))

    def add_recorder(self, points: ArrayLike, rate: float, last: Optional[float] = None) -> int:
        """Sample ``points`` (Q, D) [m] as point_sums does, at the end of the
        first step at or after each multiple of 1/``rate`` [Hz] (math.inf:
        every step) after ``last`` [s] (default: now), inside the step loop:
        the run's steps do not change. Returns the index for take_records."""
        return self._sim.add_recorder(as_real_array("points", points, 2), rate, last)

    def take_records(self, index: int) -> dict[str, NDArray[np.float64]]:
        """The samples recorder ``index`` took since the last call: ``time``
        (S,) [s]; ``c_fluid``, ``c_wall``, ``pressure`` (S, Q); ``velocity`` (S, Q, D)."""
        return self._sim.take_records(index)

    # Checkpoints (docs/checkpoints.md).
    def save(self, path: os.PathLike | str) -> Path:
        """Write the whole state to ``path`` (an .npz checkpoint, written
        atomically): ``Simulation.load(path)`` goes on bit for bit as this one."""
        path = Path(path)
        state = self._sim.state()
        header = {
            "format": "sphflow-checkpoint",
            "format_version": CHECKPOINT_FORMAT_VERSION,
            "sphflow_version": __version__,
            "config": self.config.to_dict(),
            "motions": [mo.to_dict() for mo in self.motions],
            "state": {k: v for k, v in state.items() if k not in _STATE_ARRAYS + _OPTIONAL_ARRAYS},
        }
        arrays = {k: state[k] for k in _STATE_ARRAYS + _OPTIONAL_ARRAYS}
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as f:
                np.savez(f, header=np.array(json.dumps(header)), **arrays)
        return path

    @classmethod
    def load(cls, path: os.PathLike | str, threads: Optional[int] = None, motions: Optional[list[Motion]] = None) -> "Simulation":
        """The simulation saved in ``path`` by :meth:`save`, with its settings
        (``threads``, if given, replaces the saved thread count: the results do
        not depend on it) and its bodies' motions (rebuilt from the file;
        ``motions``, if given, replaces them: needed for a
        :class:`~sphflow.motion.Prescribed` motion, whose Python function a
        file cannot hold). Raises ValueError naming the file if it is not a
        readable checkpoint of this format version."""
        path = Path(path)
        header, arrays = read_checkpoint(path)
        saved = header.get("motions", [])
        if motions is None:
            prescribed = [k for k, spec in enumerate(saved) if spec.get("type") == "prescribed"]
            if prescribed:
                raise ValueError(f"checkpoint {path}: motion {prescribed[0]} is a Prescribed Python function, which a checkpoint "
                                 f"cannot hold; pass the motions again: Simulation.load(path, motions=[...])")
            motions = [motion_from_dict(spec) for spec in saved]
        elif len(motions) != len(saved):
            raise ValueError(f"motions: the checkpoint {path} has {len(saved)} bodies, {len(motions)} motions were given")
        config = SolverConfig.from_dict(header["config"])
        if threads is not None:
            config = config.with_options(threads=threads)
        state = {k: tuple(v) if isinstance(v, list) else v for k, v in header["state"].items()}
        state.update(arrays)
        sim = cls.__new__(cls)
        sim.config = config
        sim.motions = list(motions)
        dim = int(state["dim"])
        for mo in sim.motions:
            if not isinstance(mo, Motion):
                raise TypeError(f"motions: expected sphflow.motion motions, got {mo!r}")
        specs = [mo._spec(dim) for mo in sim.motions] if sim.motions else None
        try:
            sim._sim = _core.Simulation.restore(state, motions=specs, **config.core_kwargs())
        except ValueError as err:
            raise ValueError(f"checkpoint {path}: {err}") from None
        return sim

    # State, in the order the particles were given.
    @property
    def dim(self) -> int:
        return self._sim.dim

    @property
    def n_particles(self) -> int:
        return self._sim.n_particles

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self._sim.time

    @property
    def n_steps(self) -> int:
        return self._sim.n_steps

    @property
    def next_dt(self) -> float:
        """The step the solver would take next [s]."""
        return self._sim.next_dt

    def positions(self) -> NDArray[np.float64]:
        """(N, D) [m]."""
        return self._sim.positions()

    def velocities(self) -> NDArray[np.float64]:
        """(N, D) [m/s]."""
        return self._sim.velocities()

    def accelerations(self) -> NDArray[np.float64]:
        """(N, D) [m/s^2] from the last force evaluation."""
        return self._sim.accelerations()

    def densities(self) -> NDArray[np.float64]:
        """(N,) [kg/m^3]."""
        return self._sim.densities()

    def pressures(self) -> NDArray[np.float64]:
        """(N,) [Pa], from the Tait equation of state."""
        return self._sim.pressures()

    def masses(self) -> NDArray[np.float64]:
        """(N,) [kg] (kg/m in 2D)."""
        return self._sim.masses()

    def kinds(self) -> NDArray[np.uint8]:
        """(N,) FLUID (0), WALL (1) or OUTSIDE (2: taken out of the run, having left the domain)."""
        return self._sim.kinds()

    @property
    def n_outside(self) -> int:
        """How many fluid particles left the domain and were taken out of the run."""
        return int(len(self._sim.exits()["id"]))

    def exits(self) -> dict[str, NDArray[Any]]:
        """The particles taken out of the run, in the order they left:
        ``id`` (M,) (the row in the arrays given), ``time`` (M,) [s] (the end of
        the step after which each was outside the domain), ``position`` (M, D)
        [m] and ``velocity`` (M, D) [m/s] as each left."""
        return self._sim.exits()

    def stats(self) -> dict[str, Any]:
        """n_steps, n_neighbor_builds (pair-list rebuilds, the first included), time [s],
        dt_min [s], dt_max [s], max_density_deviation [-], wall_s [s], and phase_s: wall_s
        by phase of the step [s] (begin: predictions, half kicks and drift; neighbors:
        sort and pair lists; records: per-particle part of the force evaluation; pairs:
        the pair loop; end: the closing half kicks; shifting)."""
        return self._sim.stats()


def check_bodies(bodies: Optional[ArrayLike], motions: Optional[list[Motion]], n: int,
                 dim: int) -> tuple[Optional[NDArray[np.int64]], list[Motion]]:
    """``bodies`` as an (n,) int64 array (or None when there are no motions)
    and ``motions`` as a list, checked against each other: TypeError or
    ValueError naming the argument."""
    motions = [] if motions is None else list(motions)
    for k, mo in enumerate(motions):
        if not isinstance(mo, Motion):
            raise TypeError(f"motions[{k}]: expected a motion of sphflow.motion (Fixed, Translation, SineTranslation, "
                            f"SineRotation, Prescribed), got {mo!r}")
        try:
            mo.check(dim)
        except ValueError as err:
            raise ValueError(f"motions[{k}]: {err}") from None
    if bodies is None:
        if motions:
            raise ValueError(f"bodies: {len(motions)} motions were given without bodies (the body index of each particle)")
        return None, []
    array = np.asarray(bodies)
    if array.dtype.kind not in "iu":
        raise TypeError(f"bodies: expected an integer array (body index, -1 for none), got dtype {array.dtype}")
    if array.shape != (n,):
        raise ValueError(f"bodies: expected shape ({n},) like positions, got {array.shape}")
    if not motions:
        if np.any(array >= 0):
            raise ValueError("motions: bodies were given without motions (one per body)")
        return None, []
    return np.ascontiguousarray(array, dtype=np.int64), motions


def read_checkpoint(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The header and arrays of a checkpoint file, checked for its format
    version; ValueError naming the file otherwise."""
    try:
        # Opened here so that the file is closed even when numpy cannot read it.
        with open(path, "rb") as f, np.load(f, allow_pickle=False) as data:
            header = json.loads(str(data["header"][()]))
            if not isinstance(header, dict) or header.get("format") != "sphflow-checkpoint":
                raise ValueError("not a sphflow checkpoint")
            version = header.get("format_version")
            if version != CHECKPOINT_FORMAT_VERSION:
                raise ValueError(f"written by sphflow {header.get('sphflow_version', '?')} in checkpoint format version {version}; "
                                 f"this sphflow ({__version__}) reads format version {CHECKPOINT_FORMAT_VERSION}")
            missing = [k for k in _STATE_ARRAYS if k not in data.files]
            if missing:
                raise ValueError(f"lacks the arrays {missing}")
            present = [k for k in _STATE_ARRAYS + _OPTIONAL_ARRAYS if k in data.files]
            arrays = {k: np.ascontiguousarray(data[k]) for k in present}
    except FileNotFoundError:
        raise ValueError(f"checkpoint {path}: no such file") from None
    except (OSError, KeyError, TypeError, IndexError, zipfile.BadZipFile, json.JSONDecodeError, ValueError, EOFError) as err:
        raise ValueError(f"checkpoint {path}: {err}") from None
    return header, arrays
