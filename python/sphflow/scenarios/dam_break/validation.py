"""The dam break's validation rows (Martin & Moyce 1952, n^2 = 2): surge front
and residual column height, with and without the gate-release shift, at
several resolutions."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import numpy as np

from ...validation.common import pyplot
from ...validation.result import CaseResult
from .front import GATE_SHIFT_T, column_height, front_deviation, height_deviation, martin_moyce_scaling, surge_front
from .reference import martin_moyce_front, martin_moyce_height
from ...probes import WaterLevelGauge
from ...state import ParticleState

#: Compare the front up to T = 2.5 (the 4 a tank's far wall is near T = 3) and
#: the height up to tau = 3.44 (t = 1.1 s for a = 1 m), before the bore
#: reflected from the far wall can reach the back wall.
T_MAX, TAU_MAX = 2.5, 3.44


#: The residual height by a level gauge is compared up to this tau too (the
#: bound of issue #13 is on tau <= 2.5; beyond it the column is thin).
TAU_GAUGE = 2.5


#: The runs' sampling: a frame every 0.02 s, four samples a frame (every
#: 0.005 s), to a little past tau = TAU_MAX (t = 1.098 s for a = 1 m).
SAMPLE_DT, FRAMES = 0.005, 56
T_RUN = 4 * FRAMES * SAMPLE_DT


class ColumnProbe:
    """The column of a dam-break run at every sample (the summary's "column"):
    the surge front x_front [m], the residual height at the back wall by the
    particles [m], and by a level gauge one spacing off the back wall (the
    wetted length of the line, as the experiments' wave gauges read it:
    :class:`sphflow.probes.WaterLevelGauge`) [m]."""

    def __init__(self, scene) -> None:
        self.kinds, self.dx = scene.kinds, float(scene.params["dx"])
        self.gauge = WaterLevelGauge(scene.config, [[self.dx]], bottom=0.0, top=scene.params["tank"][-1])
        self.t: list[float] = []
        self.x: list[float] = []
        self.h: list[float] = []

    def sample(self, t: float, sim) -> None:
        pos = sim.positions()
        self.t.append(float(t))
        self.x.append(surge_front(pos, self.kinds, self.dx))
        self.h.append(column_height(pos, self.kinds, self.dx))
        self.gauge.record(float(t), ParticleState.from_simulation(sim))

    def finish(self, out_dir, charts: bool = True) -> dict:
        return {"column": {"t": self.t, "x_front": self.x, "height": self.h, "gauge": self.gauge.table()[1][:, 0].tolist()}}


def validation_probes(scene) -> list:
    """The probes a validation run adds to the case's (sphflow.sweep's ``probes``)."""
    return [ColumnProbe(scene)]


def run_all(out: Path, spacings, scheduler: Optional[str] = None, threads_per_run: Optional[int] = None) -> dict:
    """The runs at ``spacings``, as one study on the sweep engine
    (out/sweeps/dam_break, cleared first: a validation measures the code as
    it is), on ``scheduler`` (a shared cluster's address) or a LocalCluster
    of its own: {dx: the observables in Martin & Moyce's variables,
    particles, steps, elapsed seconds}."""
    import shutil

    from ...studies import sweep
    from ...studies.engine import available_cores

    where = out / "sweeps" / "dam_break"
    shutil.rmtree(where, ignore_errors=True)
    # On a cluster of its own: the finest run costs most of the study, so one
    # worker on every core, the runs one after another.
    layout = {"scheduler": scheduler, "threads_per_run": threads_per_run or 1} if scheduler is not None else \
        {"workers": 1, "threads_per_run": threads_per_run or available_cores()}
    result = sweep("dam-break", points=[{"dx": dx} for dx in spacings], t_end=T_RUN, n_frames=FRAMES, out_dir=where,
                   probes=validation_probes, progress=False, **layout)
    runs = {}
    for dx, row in zip(spacings, result.rows):
        if row["status"] != "completed":
            raise RuntimeError(f"dam-break dx = {dx}: {row['status']}: {row['error']}")
        summary = result.summaries[row["key"]]
        p, c = summary["params"], summary["column"]
        a, g = p["width"], p["g"]
        t, x = np.array(c["t"]), np.array(c["x_front"])
        T, Z = martin_moyce_scaling(t, x, a, p["height"], g)
        free = x < p["tank_length"] - dx
        runs[dx] = dict(T=T[free], Z=Z[free], tau=t * math.sqrt(g / a), H=np.array(c["height"]) / p["height"],
                        H_gauge=np.array(c["gauge"]) / p["height"], n=summary["n_particles"], steps=summary["n_steps"],
                        wall=float(row["elapsed_s"]))
    return runs


def run(out: Path, quick: bool, *, scheduler: Optional[str] = None, threads_per_run: Optional[int] = None) -> list[CaseResult]:
    spacings = (0.025,) if quick else (0.04, 0.02, 0.01)
    T_ref, Z_ref = martin_moyce_front()
    tau_ref, H_ref = martin_moyce_height()
    # The gate shift is 0.175 in T = n t sqrt(g/a); in tau = t sqrt(g/a) it is 0.175 / n.
    tau_shift = GATE_SHIFT_T / math.sqrt(2.0)
    results = []
    runs = run_all(out, spacings, scheduler, threads_per_run)
    for dx, r in runs.items():
        wall = r["wall"]
        res = f"dx = {dx} m ({round(1.0 / dx)} across), {r['n']} particles"
        for label, shift in (("shifted", GATE_SHIFT_T), ("unshifted", 0.0)):
            d = front_deviation(r["T"], r["Z"], T_ref, Z_ref, shift=shift, T_max=T_MAX)
            tol = 0.10 if label == "shifted" else None
            results.append(CaseResult(f"dam break front, {label}", "Martin & Moyce (1952) Table 2", f"max |Z - Z_exp| / Z_exp, T <= {T_MAX}",
                                      d["max_abs"], tol, res, wall, kind="max" if tol else "info", chart="dam_break.png"))
            results.append(CaseResult(f"dam break front, {label}", "Martin & Moyce (1952) Table 2", "mean |Z - Z_exp| / Z_exp",
                                      d["mean_abs"], None, res, wall, kind="info", chart="dam_break.png"))
        for label, shift in (("shifted", tau_shift), ("unshifted", 0.0)):
            d = height_deviation(r["tau"], r["H"], tau_ref, H_ref, shift=shift, tau_max=TAU_MAX)
            note = ("the column drains more slowly than in the experiment after tau ~ 2 while the front runs ahead, and the "
                    "height error grows towards the end of the comparison. It shrinks with resolution and with a smaller "
                    "artificial viscosity, so the viscous term, which scales with h, holds the column back; reported, not "
                    "hidden") if label == "shifted" else None
            results.append(CaseResult(f"dam break height, {label}", "Martin & Moyce (1952) Table 2", f"max |H - H_exp| / H_exp, tau <= {TAU_MAX}",
                                      d["max_abs"], None, res, wall, kind="info", chart="dam_break.png",
                                      details={"note": note} if note else {}))
            results.append(CaseResult(f"dam break height, {label}", "Martin & Moyce (1952) Table 2", "mean |H - H_exp| / H_exp",
                                      d["mean_abs"], None, res, wall, kind="info", chart="dam_break.png"))
        for label, shift in (("shifted", tau_shift), ("unshifted", 0.0)):
            for tau_max in (TAU_GAUGE, TAU_MAX) if label == "shifted" else (TAU_GAUGE,):
                d = height_deviation(r["tau"], r["H_gauge"], tau_ref, H_ref, shift=shift, tau_max=tau_max)
                results.append(CaseResult(f"dam break height by level gauge at x = dx, {label}", "Martin & Moyce (1952) Table 2",
                                          f"max |H - H_exp| / H_exp, tau <= {tau_max}", d["max_abs"], None, res, wall, kind="info",
                                          chart="dam_break.png"))
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    a1.plot(T_ref, Z_ref, "ks", mfc="none", ms=5, label="Martin & Moyce (1952)")
    a2.plot(tau_ref, H_ref, "ks", mfc="none", ms=5, label="Martin & Moyce (1952)")
    for i, (dx, r) in enumerate(runs.items()):
        a1.plot(r["T"] + GATE_SHIFT_T, r["Z"], "-", color=f"C{i}", label=f"dx = {dx} m, T + {GATE_SHIFT_T}")
        a1.plot(r["T"], r["Z"], ":", color=f"C{i}", lw=1)
        a2.plot(r["tau"] + tau_shift, r["H"], "-", color=f"C{i}", label=f"dx = {dx} m, shifted")
        a2.plot(r["tau"], r["H"], ":", color=f"C{i}", lw=1)
        a2.plot(r["tau"] + tau_shift, r["H_gauge"], "--", color=f"C{i}", lw=1, label=f"dx = {dx} m, level gauge, shifted")
    a1.set_xlim(0, 3.4)
    a1.set_xlabel("T = n t sqrt(g/a)")
    a1.set_ylabel("Z = x_front / a")
    a1.set_title("Surge front (dotted: unshifted)")
    a1.legend(fontsize=8)
    a2.set_xlim(0, 4.0)
    a2.set_xlabel("tau = t sqrt(g/a)")
    a2.set_ylabel("H = eta / (2a)")
    a2.set_title("Residual column height (dotted: unshifted; dashed: level gauge)")
    a2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "dam_break.png")
    plt.close(fig)
    return results
