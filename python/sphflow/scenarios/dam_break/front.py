"""The dam break's observables: the surge front and the residual column
height, Martin & Moyce's scaling, the deviation from their data, the front
chart, and the run probe that writes front.csv and front.png."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import numpy as np
from numpy.typing import NDArray

from ...io import atomic_path
from ...state import FLUID
from .reference import FRONT_REFERENCES, N2_TOLERANCE, front_reference_for, martin_moyce_front, martin_moyce_sources

if TYPE_CHECKING:
    from ...simulation import Simulation
    from ..scene import Scene

#: The customary gate-release shift of Martin & Moyce's time (many codes add
#: it to the simulated T: the experiment's gate took time to open).
GATE_SHIFT_T = 0.175

#: Compare with the experiment up to this T: Martin & Moyce's table reaches
#: further, but the front meets the far wall of a 4a tank near T = 3.
T_COMPARE_MAX = 2.5


def surge_front(positions: NDArray[np.float64], kinds: NDArray[np.integer], dx: float) -> float:
    """Surge front x [m]: the largest x of any fluid particle plus half a
    spacing (the edge of its cell), so it equals the column width at t = 0."""
    return float(positions[kinds == FLUID, 0].max() + 0.5 * dx)


def martin_moyce_scaling(t: NDArray[np.float64], x_front: NDArray[np.float64], width: float, height: float, g: float):
    """Martin & Moyce's variables: T = n t sqrt(g/a), Z = x_front / a, with
    a = width and n^2 = height / width."""
    n = math.sqrt(height / width)
    return n * np.asarray(t) * math.sqrt(g / width), np.asarray(x_front) / width


def front_deviation(
    T_sim: NDArray[np.float64],
    Z_sim: NDArray[np.float64],
    T_ref: NDArray[np.float64],
    Z_ref: NDArray[np.float64],
    shift: float = 0.0,
    T_max: float | None = None,
) -> dict:
    """Relative deviation (Z_sim - Z_ref) / Z_ref at the reference times, with
    the simulated times shifted by ``shift`` (before release, Z = 1).

    Only reference times the run covers (and <= T_max) are compared.
    Returns T, Z_ref, Z_sim, deviation (arrays) and max_abs, mean_abs.
    """
    T_sim = np.asarray(T_sim) + shift
    limit = T_sim.max() if T_max is None else min(T_max, T_sim.max())
    keep = np.asarray(T_ref) <= limit + 1e-12
    T = np.asarray(T_ref)[keep]
    Z_ref = np.asarray(Z_ref)[keep]
    Z_sim = np.interp(T, T_sim, Z_sim, left=1.0)
    deviation = (Z_sim - Z_ref) / Z_ref
    return {
        "T": T,
        "Z_ref": Z_ref,
        "Z_sim": Z_sim,
        "deviation": deviation,
        "max_abs": float(np.abs(deviation).max()) if len(T) else float("nan"),
        "mean_abs": float(np.abs(deviation).mean()) if len(T) else float("nan"),
    }


def column_height(positions: NDArray[np.float64], kinds: NDArray[np.integer], dx: float, band: float | None = None) -> float:
    """Residual column height at the back wall (x = 0) [m]: the highest fluid
    particle within ``band`` (default 2 dx) of the wall, plus half a spacing."""
    band = 2.0 * dx if band is None else band
    fluid = positions[kinds == FLUID]
    near = fluid[:, 0] < band
    return float(fluid[near, -1].max() + 0.5 * dx) if near.any() else 0.0


def height_deviation(tau_sim, H_sim, tau_ref, H_ref, shift: float = 0.0, tau_max: float | None = None) -> dict:
    """Relative deviation of the residual height H(tau) from a reference, the
    simulated times shifted by ``shift`` (in tau units; before release H = 1)."""
    tau_sim = np.asarray(tau_sim) + shift
    limit = tau_sim.max() if tau_max is None else min(tau_max, tau_sim.max())
    keep = np.asarray(tau_ref) <= limit + 1e-12
    tau, ref = np.asarray(tau_ref)[keep], np.asarray(H_ref)[keep]
    sim = np.interp(tau, tau_sim, H_sim, left=1.0)
    dev = (sim - ref) / ref
    return {"tau": tau, "H_ref": ref, "H_sim": sim, "deviation": dev,
            "max_abs": float(np.abs(dev).max()), "mean_abs": float(np.abs(dev).mean())}


def front_axis_end(T: NDArray[np.float64], Z: NDArray[np.float64], z_wall: Optional[float]) -> float:
    """The front chart's last T: shortly after Z first reaches ``z_wall``, or
    just past the run's end if it never does (or z_wall is None)."""
    T, Z = np.asarray(T, np.float64), np.asarray(Z, np.float64)
    end = float(np.max(T)) + 0.2
    if z_wall is not None and np.any(Z >= z_wall):
        end = min(end, 1.15 * float(T[np.argmax(Z >= z_wall)]) + 0.2)
    return end


def front_chart(T: NDArray[np.float64], Z: NDArray[np.float64], path: Path, title: str = "Dam break surge front",
                reference: Optional[str] = "MM1952_table2_via_Ocellaris", z_wall: Optional[float] = None) -> None:
    """Z(T) of a run, unshifted and with the gate shift, against Martin &
    Moyce's ``reference`` transcription and the others of the same data file
    (reference=None: the run alone, for a column shape without data). With
    ``z_wall`` (Z of the far wall) the T axis ends shortly after the front
    reaches it: past that Z is a flat line."""
    from ...plot import pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    if reference is not None:
        for source in martin_moyce_sources():
            if source == reference:
                continue
            Tr, Zr = martin_moyce_front(source)
            ax.plot(Tr, Zr, ".", color="0.7", ms=4, label=f"M&M, other transcription ({source.split('_via_')[-1]})")
        Tr, Zr = martin_moyce_front(reference)
        ax.plot(Tr, Zr, "ks", ms=5, mfc="none", label="Martin & Moyce (1952), Table 2")
    ax.plot(T, Z, "-", color="C0", lw=1.8, label="sphflow")
    ax.plot(np.asarray(T) + GATE_SHIFT_T, Z, "--", color="C1", lw=1.5, label=f"sphflow, T + {GATE_SHIFT_T} (gate release)")
    ax.set_xlabel(r"$T = n\,t\,\sqrt{g/a}$")
    ax.set_ylabel(r"$Z = x_{front}/a$")
    ax.set_xlim(0, front_axis_end(T, Z, z_wall))
    ax.set_ylim(1, max(1.2, float(np.max(Z)) + 0.2) if z_wall is not None else max(4.2, float(np.max(Z)) + 0.2))
    ax.grid(alpha=0.3)
    # Keep the legend readable: one entry per label.
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), fontsize=8, loc="upper left")
    ax.set_title(title)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp)
    plt.close(fig)


class SurgeFrontProbe:
    """Samples x_front(t) of a dam break; writes ``front.csv`` (t, x_front, T, Z)
    and ``front.png``. Compares with Martin & Moyce only if the column as
    built has the aspect ratio of their data (see :func:`front_reference_for`);
    otherwise ``finish`` says why in the summary's ``front.no_comparison``."""

    def __init__(self, scene: "Scene") -> None:
        p = scene.params
        self.width, self.height, self.g, self.dx = p["width"], p["height"], p["g"], p["dx"]
        self.tank_length = p["tank_length"]
        self.n2 = self.height / self.width
        self.reference = front_reference_for(self.n2)
        self.t: list[float] = []
        self.x: list[float] = []
        self._kinds = scene.kinds
        self._lines: list[str] = []

    def sample(self, t: float, sim: "Simulation") -> None:
        self.t.append(t)
        self.x.append(surge_front(sim.positions(), self._kinds, self.dx))

    def series(self):
        """(t [s], x_front [m], T, Z) as arrays."""
        t, x = np.array(self.t), np.array(self.x)
        T, Z = martin_moyce_scaling(t, x, self.width, self.height, self.g)
        return t, x, T, Z

    def no_comparison_reason(self) -> Optional[str]:
        """Why the front is not compared with an experiment (None if it is)."""
        if self.reference is not None:
            return None
        return (f"no front comparison: the column as built has n^2 = height / width = {self.n2:.4g}, and Martin & Moyce data "
                f"is shipped only for n^2 = " + ", ".join(f"{n2:g}" for n2 in sorted(FRONT_REFERENCES))
                + f" (within {N2_TOLERANCE:.0%})")

    def deviations(self, T_max: float = T_COMPARE_MAX) -> dict[str, Any]:
        """Deviation from Martin & Moyce's data until the front reaches the far
        wall. Raises ValueError if the column's shape has no data."""
        reason = self.no_comparison_reason()
        if reason is not None:
            raise ValueError(reason)
        ref_n2, source = self.reference
        t, x, T, Z = self.series()
        free = x < self.tank_length - self.dx
        T, Z = T[free], Z[free]
        T_ref, Z_ref = martin_moyce_front(source)
        out = {}
        for label, shift in (("shifted", GATE_SHIFT_T), ("unshifted", 0.0)):
            d = front_deviation(T, Z, T_ref, Z_ref, shift=shift, T_max=T_max)
            out[label] = {"shift_T": shift, "max_abs": d["max_abs"], "mean_abs": d["mean_abs"],
                          "T": d["T"], "Z_ref": d["Z_ref"], "Z_sim": d["Z_sim"], "deviation": d["deviation"]}
        return {"reference": f"Martin & Moyce (1952), Table 2 ({source}), n^2 = {ref_n2:g}", "T_max": T_max, **out}

    def finish(self, out_dir: Path, charts: bool = True) -> dict[str, Any]:
        t, x, T, Z = self.series()
        with atomic_path(Path(out_dir) / "front.csv") as tmp, open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t", "x_front", "T", "Z"])
            w.writerows(zip(t, x, T, Z))
        reason = self.no_comparison_reason()
        title = f"Dam break surge front (a = {self.width:g} m, n$^2$ = {self.n2:.4g}, dx = {self.dx:g} m)"
        # "Reaches the wall": within 2 dx of it, as the wall particles keep the fluid about 1.3 dx off.
        if charts:
            front_chart(T, Z, Path(out_dir) / "front.png", title=title if reason is None else title + "\nno experiment of this shape",
                        reference=None if reason is not None else self.reference[1], z_wall=(self.tank_length - 2 * self.dx) / self.width)
        if reason is not None:
            self._lines = [reason + ("; front.csv and front.png written" if charts else "; front.csv written")]
            return {"front": {"n2": self.n2, "no_comparison": reason}}
        front = self.deviations()
        self._lines = [f"surge front vs Martin & Moyce (n^2 = {self.reference[0]:g}, T <= {front['T_max']}): max deviation "
                       f"{front['shifted']['max_abs']:.1%} with the gate shift T + {front['shifted']['shift_T']}, "
                       f"{front['unshifted']['max_abs']:.1%} without"]
        return {"front": {"n2": self.n2, **front}}

    def report(self) -> list[str]:
        """Lines for the command line, after ``finish``."""
        return list(self._lines)

