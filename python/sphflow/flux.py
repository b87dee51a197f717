"""Control-volume analysis: fluxes through a closed surface and forces on it.

For a control volume (CV) bounded by a closed surface S with outward unit
normal n (a :class:`sphflow.surface.ControlSurface`), from the particles:

- volume flux       Q   = ∮ u·n dA                [m^3/s; m^2/s in 2D]
- mass flux         F_m = ∮ rho u·n dA            [kg/s; kg/(m s) in 2D], positive outward
- mass inflow rate        ∮ max(0, -rho u·n) dA   (what enters; same unit)
- momentum flux     F_p = ∮ rho u (u·n) dA        [N; N/m in 2D]
- pressure force    F_P = ∮ p n dA                [N; N/m in 2D]: the force the fluid
                    inside exerts on the surface; the fluid outside pushes the fluid
                    inside with -F_P
- mass inside  M  = sum of the masses of the fluid particles inside S, and the
  momentum inside sum m u, from containment (trimesh in 3D, even-odd rule in 2D).

Reynolds transport for mass: dM/dt = -F_m, so M(t) - M(0) = -∫ F_m dt
(:meth:`FluxSeries.reynolds_check`).

The integrands are interpolated at the surface's quadrature points with the
solver's kernel (:mod:`sphflow.interpolation`: Shepard over the fluid
particles, tapered by the colour function at a free surface) and summed
(midpoint rule). The
flux densities rho u and rho u u are interpolated as particle quantities
(sum m_b u_b W / sum V_b W), so the mass flux is the rate at which particle
mass crosses S. Points with no fluid particle within 2h contribute nothing;
``coverage`` is the fraction of the area that has one, ``wet_fraction`` the
area-weighted mean wetness (the free-surface factor, see
:mod:`sphflow.interpolation`). Pressures are gauge pressures (zero at rest density).

Live: :class:`ControlVolumeProbe` for ``sphflow.run(probes=...)``, or
:func:`track` (a sample every k steps). Afterwards: :func:`flux_from_run`
over a run directory's frames.
"""

from __future__ import annotations

import csv
import math
import os
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal, Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from .config import KernelName, SolverConfig
from .io import atomic_path
from .interpolation import FreeSurface, InterpolationMethod, KernelInterpolator
from .state import ParticleState
from .surface import ControlSurface, Quadrature, SurfaceWarning

AXES = "xyz"


def field_columns(state: ParticleState) -> NDArray[np.float64]:
    """Per-particle integrands (N, K): u (D), rho, p, rho u (D), rho u_a u_b (D*D)."""
    u, rho, p = state.velocities, state.densities, state.pressures
    rho_u = rho[:, None] * u
    rho_uu = (rho_u[:, :, None] * u[:, None, :]).reshape(len(u), -1)
    return np.concatenate([u, rho[:, None], p[:, None], rho_u, rho_uu], axis=1)


@dataclass(frozen=True)
class FluxSample:
    """The CV's fluxes and contents at time ``t`` [s] (see the module doc for
    signs and units). ``patches`` holds the same surface integrals per patch
    (e.g. per side of a box): {name: {"volume_flux", "mass_flux",
    "momentum_flux", "pressure_force", "area"}}."""

    t: float
    volume_flux: float
    mass_flux: float
    mass_inflow: float
    momentum_flux: NDArray[np.float64]
    pressure_force: NDArray[np.float64]
    mass_inside: float
    momentum_inside: NDArray[np.float64]
    n_inside: int
    coverage: float
    wet_fraction: float
    patches: dict[str, dict[str, Any]] = field(default_factory=dict, repr=False)


class ControlVolume:
    """A control surface made ready for measurement: its quadrature and the
    interpolation settings of the run.

    Args:
        surface: the closed control surface.
        h: the run's smoothing length [m]; kernel: the run's kernel.
        refine: extra quadrature refinement levels (each halves every edge).
        max_edge: split faces first until no edge exceeds this [m] (None: as
            they are). Half the particle spacing resolves what the particles do.
        method: "shepard" (default) or "linear" (first-order corrected: use it
            for pressures on a wall).
        free_surface: "taper" (default), "cut" or "none": how the
            interpolant ends at a free surface (see sphflow.interpolation).
        domain: (lo, hi) of the simulation domain: checked with
            ``surface.check_domain`` (error if wholly outside, warning if partly).
    """

    def __init__(self, surface: ControlSurface, h: float, kernel: KernelName = "wendland_c2", *, refine: int = 0,
                 max_edge: Optional[float] = None, method: InterpolationMethod = "shepard",
                 free_surface: FreeSurface = "taper", domain: Optional[tuple[Sequence[float], Sequence[float]]] = None) -> None:
        if not isinstance(surface, ControlSurface):
            raise TypeError(f"surface: expected a ControlSurface (sphflow.surface), got {type(surface).__name__}")
        self.surface = surface
        self.h, self.kernel, self.method, self.free_surface = float(h), kernel, method, free_surface
        self.refine, self.max_edge = refine, max_edge
        self.quadrature: Quadrature = surface.quadrature(refine=refine, max_edge=max_edge)
        if domain is not None:
            surface.check_domain(domain[0], domain[1])

    @property
    def dim(self) -> int:
        return self.surface.dim

    def measure(self, state: ParticleState) -> FluxSample:
        """Fluxes and contents for one particle state."""
        if state.dim != self.dim:
            raise ValueError(f"the control surface is {self.dim}D but the particles are {state.dim}D")
        q = self.quadrature
        d = self.dim
        interp = KernelInterpolator(state, self.h, self.kernel, method=self.method, free_surface=self.free_surface)
        got = interp.at(q.points, field_columns(state))
        v = got.values
        u, p = v[:, :d], v[:, d + 1]
        rho_u, rho_uu = v[:, d + 2:2 * d + 2], v[:, 2 * d + 2:].reshape(-1, d, d)
        n, a = q.normals, q.areas
        un = np.einsum("md,md->m", u, n) * a
        mass = np.einsum("md,md->m", rho_u, n) * a
        momentum = np.einsum("mkl,ml->mk", rho_uu, n) * a[:, None]
        pressure = p[:, None] * n * a[:, None]

        fluid = state.fluid
        inside = self.surface.contains(state.positions[fluid])
        m_in = state.masses[fluid][inside]
        patches = {}
        sums = {"volume_flux": un, "mass_flux": mass, "momentum_flux": momentum, "pressure_force": pressure, "area": a}
        per_patch = {k: _by_patch(q.patch, len(q.patch_names), x) for k, x in sums.items()}
        for index, name in enumerate(q.patch_names):
            patches[name] = {k: per_patch[k][index] for k in sums}
        return FluxSample(
            t=float(state.time),
            volume_flux=float(un.sum()),
            mass_flux=float(mass.sum()),
            mass_inflow=float(-mass[mass < 0].sum()) + 0.0,  # + 0.0: no -0 in the CSV
            momentum_flux=momentum.sum(axis=0),
            pressure_force=pressure.sum(axis=0),
            mass_inside=float(m_in.sum()),
            momentum_inside=m_in @ state.velocities[fluid][inside],
            n_inside=int(np.count_nonzero(inside)),
            coverage=float(a[got.covered].sum() / q.area),
            wet_fraction=float(a @ got.wetness / q.area),
            patches=patches,
        )


def _by_patch(patch: NDArray[np.int64], count: int, values: NDArray[np.float64]) -> NDArray[np.float64]:
    if values.ndim == 1:
        return np.bincount(patch, weights=values, minlength=count)
    return np.stack([np.bincount(patch, weights=values[:, k], minlength=count) for k in range(values.shape[1])], axis=1)


def _cumulative_trapezoid(t: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    if len(t) < 2:
        return np.zeros(len(t))
    return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))])


class FluxSeries:
    """A time series of :class:`FluxSample` (in the order sampled)."""

    def __init__(self, dim: int, samples: Sequence[FluxSample] = ()) -> None:
        self.dim = int(dim)
        self.samples: list[FluxSample] = list(samples)

    def append(self, sample: FluxSample) -> None:
        self.samples.append(sample)

    def __len__(self) -> int:
        return len(self.samples)

    @property
    def t(self) -> NDArray[np.float64]:
        return np.array([s.t for s in self.samples])

    def column(self, name: str) -> NDArray[np.float64]:
        """One CSV column over time, e.g. "mass_flux", "pressure_force_y", "mass_flux_integral"."""
        table = self.table()
        if name not in table:
            raise KeyError(f"unknown column {name!r}; the columns are {', '.join(table)}")
        return table[name]

    def columns(self) -> list[str]:
        axes = AXES[: self.dim]
        return (["t", "volume_flux", "mass_flux", "mass_inflow"] + [f"momentum_flux_{a}" for a in axes]
                + [f"pressure_force_{a}" for a in axes] + ["mass_inside"] + [f"momentum_inside_{a}" for a in axes]
                + ["n_inside", "coverage", "wet_fraction", "mass_flux_integral", "mass_inflow_integral"])

    def table(self) -> dict[str, NDArray[np.float64]]:
        """Every CSV column as an array; ``mass_flux_integral`` is ∫_0^t F_m dt
        and ``mass_inflow_integral`` the mass that entered by t (trapezoidal rule)."""
        s = self.samples
        out: dict[str, NDArray[np.float64]] = {"t": self.t}
        for name in ("volume_flux", "mass_flux", "mass_inflow"):
            out[name] = np.array([getattr(x, name) for x in s])
        for name in ("momentum_flux", "pressure_force"):
            values = np.array([getattr(x, name) for x in s]).reshape(len(s), self.dim)
            for k, a in enumerate(AXES[: self.dim]):
                out[f"{name}_{a}"] = values[:, k]
        out["mass_inside"] = np.array([x.mass_inside for x in s])
        values = np.array([x.momentum_inside for x in s]).reshape(len(s), self.dim)
        for k, a in enumerate(AXES[: self.dim]):
            out[f"momentum_inside_{a}"] = values[:, k]
        out["n_inside"] = np.array([x.n_inside for x in s], dtype=np.float64)
        out["coverage"] = np.array([x.coverage for x in s])
        out["wet_fraction"] = np.array([x.wet_fraction for x in s])
        out["mass_flux_integral"] = _cumulative_trapezoid(out["t"], out["mass_flux"])
        out["mass_inflow_integral"] = _cumulative_trapezoid(out["t"], out["mass_inflow"])
        return out

    def reynolds_check(self) -> dict[str, Any]:
        """Mass balance of the CV: M(t) - M(0) against -∫_0^t F_m dt.

        Returns mass_change (final) [kg], minus_flux_integral (final), entered
        (the mass that came in: ∫ inflow dt), max_residual = max_t |M(t) -
        M(0) + ∫ F_m dt| and relative_residual = max_residual / entered."""
        if not self.samples:
            return {"samples": 0}
        tab = self.table()
        change = tab["mass_inside"] - tab["mass_inside"][0]
        residual = change + tab["mass_flux_integral"]
        entered = float(tab["mass_inflow_integral"][-1])
        worst = float(np.max(np.abs(residual)))
        return {
            "samples": len(self.samples),
            "mass_change": float(change[-1]),
            "minus_flux_integral": float(-tab["mass_flux_integral"][-1]),
            "entered": entered,
            "max_residual": worst,
            "relative_residual": worst / entered if entered > 0 else None,
        }

    def write_csv(self, path: os.PathLike | str) -> Path:
        path = Path(path)
        tab = self.table()
        names = self.columns()
        with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(names)
            for row in zip(*(tab[n] for n in names)):
                w.writerow([f"{v:.10g}" for v in row])
        return path

    def chart(self, path: os.PathLike | str, title: str = "Control-volume fluxes") -> Path:
        """Three panels over t: the mass flux (out and in), the mass balance
        (M(t) - M(0) against -∫ F_m dt) and the forces (pressure force and
        momentum flux, each component)."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        tab = self.table()
        t = tab["t"]
        per = " (2D: per unit depth)" if self.dim == 2 else ""
        rate_unit, mass_unit, force_unit = ("kg/(m s)", "kg/m", "N/m") if self.dim == 2 else ("kg/s", "kg", "N")
        fig, axes = plt.subplots(3, 1, figsize=(7.5, 8.5), dpi=120, sharex=True)
        ax = axes[0]
        ax.plot(t, tab["mass_flux"], color="C0", lw=1.6, label=r"net outflow $\oint \rho\,u\cdot n\,dA$")
        ax.plot(t, tab["mass_inflow"], color="C1", lw=1.2, ls="--", label="inflow rate")
        ax.axhline(0, color="0.6", lw=0.8)
        ax.set_ylabel(f"mass flux [{rate_unit}]")
        ax.legend(fontsize=8, loc="best")
        ax = axes[1]
        ax.plot(t, tab["mass_inside"] - tab["mass_inside"][0], color="C0", lw=2.0, label=r"$M(t) - M(0)$ (particles inside)")
        ax.plot(t, -tab["mass_flux_integral"], color="C3", lw=1.4, ls="--", label=r"$-\int_0^t \oint \rho\,u\cdot n\,dA\,dt$")
        ax.set_ylabel(f"mass [{mass_unit}]")
        check = self.reynolds_check()
        if check.get("relative_residual") is not None:
            ax.set_title(f"Reynolds transport: largest mismatch {check['relative_residual']:.1%} of the mass that entered", fontsize=9)
        ax.legend(fontsize=8, loc="best")
        ax = axes[2]
        for k, a in enumerate(AXES[: self.dim]):
            ax.plot(t, tab[f"pressure_force_{a}"], color=f"C{k}", lw=1.6, label=rf"$\oint p\,n_{a}\,dA$")
            ax.plot(t, tab[f"momentum_flux_{a}"], color=f"C{k}", lw=1.1, ls=":", label=rf"$\oint \rho u_{a}\,(u\cdot n)\,dA$")
        ax.axhline(0, color="0.6", lw=0.8)
        ax.set_ylabel(f"force [{force_unit}]")
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=8, loc="best", ncol=2)
        for ax in axes:
            ax.grid(alpha=0.3)
        fig.suptitle(title + per, fontsize=11)
        fig.tight_layout()
        with atomic_path(path) as tmp:
            fig.savefig(tmp)
        plt.close(fig)
        return Path(path)

    def summary(self) -> dict[str, Any]:
        """For summary.json: samples, the Reynolds check, the coverage range."""
        if not self.samples:
            return {"samples": 0}
        tab = self.table()
        return {"samples": len(self), "t_first": float(tab["t"][0]), "t_last": float(tab["t"][-1]),
                "reynolds": self.reynolds_check(), "coverage_min": float(tab["coverage"].min()),
                "coverage_max": float(tab["coverage"].max()),
                "units": "SI; 2D values per unit depth" if self.dim == 2 else "SI"}

    def warn_if_never_covered(self) -> None:
        if self.samples and max(s.coverage for s in self.samples) == 0.0:
            warnings.warn(f"no fluid particle came within reach (2h) of the control surface in any of the {len(self)} samples: "
                          "every flux is zero; is the surface where the fluid is?", SurfaceWarning, stacklevel=3)


class ControlVolumeProbe:
    """A run probe (``sphflow.run(scene, out, t_end, probes=[probe])``)
    measuring a control volume at every sample time.

    ``finish`` writes ``flux.csv`` and ``flux.png`` (names configurable) and
    returns {"flux": summary} for summary.json. Keyword arguments are those of
    :class:`ControlVolume`; h, kernel and the domain come from ``config``, and
    ``max_edge`` defaults to half the particle spacing, as on the command line
    (faces left as they are would put one quadrature point on each side of a
    box: None asks for that).
    """

    def __init__(self, surface: ControlSurface, config: SolverConfig, *, csv_name: str = "flux.csv",
                 chart_name: Optional[str] = "flux.png", title: Optional[str] = None, **options: Any) -> None:
        if not isinstance(config, SolverConfig):
            raise TypeError(f"config: expected a SolverConfig (scene.config), got {type(config).__name__}")
        if len(config.domain_lo) != surface.dim:
            raise ValueError(f"the control surface is {surface.dim}D but the run is {len(config.domain_lo)}D")
        options.setdefault("max_edge", default_max_edge(config.spacing))
        self.cv = ControlVolume(surface, config.h, config.kernel, domain=(config.domain_lo, config.domain_hi), **options)
        self.series = FluxSeries(surface.dim)
        self.csv_name, self.chart_name = csv_name, chart_name
        self.title = title or f"Control volume: {describe(surface)}"

    def sample(self, t: float, sim) -> None:
        state = ParticleState.from_simulation(sim)
        sample = self.cv.measure(state)
        self.series.append(replace(sample, t=float(t)))

    def finish(self, out_dir: os.PathLike | str, charts: bool = True) -> dict[str, Any]:
        out = Path(out_dir)
        self.series.warn_if_never_covered()
        files = {}
        if self.series.samples:
            files["csv"] = str(self.series.write_csv(out / self.csv_name).name)
            if self.chart_name and charts:
                files["chart"] = str(self.series.chart(out / self.chart_name, title=self.title).name)
        return {"flux": {**self.series.summary(), "files": files, "surface": repr(self.cv.surface),
                         "quadrature_points": len(self.cv.quadrature), "method": self.cv.method}}


def track(sim, probe: ControlVolumeProbe, steps: int, every: int) -> ControlVolumeProbe:
    """Advance ``sim`` by ``steps`` time steps, sampling the probe every
    ``every`` steps (and first at the current time, if it has no sample yet)."""
    steps, every = int(steps), int(every)
    if every < 1 or steps < 0:
        raise ValueError(f"every must be >= 1 and steps >= 0, got every = {every}, steps = {steps}")
    if not probe.series.samples:
        probe.sample(sim.time, sim)
    done = 0
    while done < steps:
        k = min(every, steps - done)
        sim.step(k)
        done += k
        probe.sample(sim.time, sim)
    return probe


def flux_from_run(run_dir: os.PathLike | str, surface: ControlSurface, *, refine: int = 0,
                  max_edge: Optional[float] | Literal["half_spacing"] = "half_spacing",
                  method: InterpolationMethod = "shepard", free_surface: FreeSurface = "taper",
                  masses: Optional[Any] = None) -> FluxSeries:
    """The CV's flux time series over the frames of a finished run (one
    sample per frame). Masses come from ``masses`` (N,) if given, otherwise
    from the frames' own ``mass`` arrays (see :func:`sphflow.io.open_run`).
    ``max_edge`` [m]: split faces to at most this edge first; by default half
    the run's particle spacing (as on the command line); None leaves them as
    they are."""
    from .io import open_run

    frames = open_run(run_dir, masses=masses)
    if frames.dim != surface.dim:
        raise ValueError(f"the control surface is {surface.dim}D but the run in {run_dir} is {frames.dim}D")
    if max_edge == "half_spacing":
        max_edge = default_max_edge(frames.spacing)
    cv = ControlVolume(surface, frames.h, frames.kernel, refine=refine, max_edge=max_edge, method=method,
                       free_surface=free_surface, domain=frames.domain)
    series = FluxSeries(surface.dim)
    for state in frames.states():
        series.append(cv.measure(state))
    series.warn_if_never_covered()
    return series


def default_max_edge(spacing: float) -> float:
    """Quadrature spacing that resolves what the particles carry: half the particle spacing."""
    if not (math.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing: must be positive, got {spacing}")
    return 0.5 * spacing


def describe(surface: ControlSurface) -> str:
    """A short name for chart titles: the surface's name and bounding box."""
    lo, hi = surface.bounds
    corner = lambda v: "(" + ", ".join(f"{x:g}" for x in v) + ")"  # noqa: E731
    return f"{surface.name} {corner(lo)} to {corner(hi)} m"


def write_outputs(series: FluxSeries, csv_path: os.PathLike | str, chart_path: Optional[os.PathLike | str],
                  title: str = "Control-volume fluxes") -> list[Path]:
    """The series' CSV and (unless chart_path is None) its chart; returns the paths written."""
    csv_path = Path(csv_path)
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    written = [series.write_csv(csv_path)]
    if chart_path is not None and series.samples:
        written.append(series.chart(chart_path, title=title))
    return written
