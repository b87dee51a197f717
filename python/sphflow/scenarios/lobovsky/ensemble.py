"""An ensemble of Lobovský runs, to compare with the experiment's ensemble.

Lobovský et al. repeated the dam break 100 times and tabulate the first
impact's peak pressure as a distribution (median and 2.5-97.5% band), and
sensor 2's pressure as a band at every instant. The simulated first-impact
peak is as much a draw: displacing the fluid particles by 1% of a spacing
moves sensor 1's peak over 3.3-5.8 rho g H at H/dx = 30, about as widely
for 5% and 20% (docs/validation/walls.md, "The first impact as a
distribution"). So the ensemble's statistics, not one run's peak, are what
compares with the experiment's. Each member is the case's scene
perturbed by :meth:`sphflow.scenarios.scene.Scene.perturbed`.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from .observables import BAND_WINDOW
from .reference import peak_pressures, sensor2_band

#: Each member's fluid particles are displaced by up to this many spacings:
#: far below the resolution, so that a member is the same flow, and large
#: enough to be well above round-off.
JITTER = 0.01

#: The experiment's percentiles, applied to the members alike.
PERCENTILES = (2.5, 50.0, 97.5)


def _percentiles(values: Sequence[float]) -> dict[str, float]:
    lo, mid, hi = np.percentile(np.asarray(values, np.float64), PERCENTILES)
    return {"p2.5": float(lo), "median": float(mid), "p97.5": float(hi)}


def sensor2_series(records: Sequence[dict[str, NDArray[np.float64]]]) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Each member's sensor 2 pressure at the experiment band's instants
    inside the comparison window that every member reached: (the window as
    a mask of the band's instants, the pressures (members, instants) in
    p / (rho g H))."""
    Tb = sensor2_band()[0]
    T_end = min(BAND_WINDOW[1], min(float(r["T"][-1]) for r in records))
    window = (Tb >= BAND_WINDOW[0]) & (Tb <= T_end)
    return window, np.array([np.interp(Tb[window], r["T"], r["p"][:, 1]) for r in records])


def statistics(comparisons: Sequence[dict[str, Any]], records: Sequence[dict[str, NDArray[np.float64]]]) -> dict[str, Any]:
    """The ensemble's statistics from its members' comparisons
    (:func:`.observables.compare`) and records (:func:`.sensors.record`):

    - ``peaks``: per sensor 1-3, the members' median and 2.5/97.5th
      percentiles of the first-impact peak, their ``values``, and the
      experiment's (``experiment``: median, p2.5, p97.5);
    - ``arrival_error``: the members' median arrival error at sensor 1 (T);
    - ``lowest``: the lowest wall pressure of any member, and ``lowest_median``;
    - ``band_fraction_of_median``: the share of the window in which the
      members' median of sensor 2 is inside the experiment's band (the
      band is the experiment's ensemble statistic at each instant), and
      ``band_fraction_median``, the members' median share;
    - ``n``, the number of members.
    """
    if not comparisons or len(comparisons) != len(records):
        raise ValueError(f"need one comparison per record and at least one member, got {len(comparisons)} and {len(records)}")
    experiment = peak_pressures()
    out: dict[str, Any] = {"n": len(comparisons), "peaks": {}}
    for s in (1, 2, 3):
        values = [c["peaks"][s]["value"] for c in comparisons]
        out["peaks"][s] = {**_percentiles(values), "values": values,
                           "experiment": {k: experiment[s][k] for k in ("median", "p2.5", "p97.5")}}
    out["arrival_error"] = float(np.median([c["arrival"]["error"] for c in comparisons]))
    lowest = [c["min_pressure"] for c in comparisons]
    out["lowest"], out["lowest_median"] = float(np.min(lowest)), float(np.median(lowest))
    _, lo, _, hi = sensor2_band()
    window, series = sensor2_series(records)
    p2 = np.median(series, axis=0)
    out["band_fraction_of_median"] = float(np.mean((p2 >= lo[window]) & (p2 <= hi[window]))) if window.any() else float("nan")
    out["band_fraction_median"] = float(np.median([c["band_fraction"] for c in comparisons]))
    return out


def ensemble_chart(path, stats: dict[str, Any], records: Sequence[dict[str, NDArray[np.float64]]]) -> None:
    """lobovsky_ensemble.png: the members' first-impact peaks at sensors 1-3
    against the experiment's median and 95% band of peaks, and sensor 2
    over time, the members' median and range against the experiment's band."""
    from ...validation.common import pyplot

    plt = pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.5), dpi=110, gridspec_kw={"width_ratios": [1, 2]})
    for k, (s, peak) in enumerate(stats["peaks"].items()):
        exp = peak["experiment"]
        left.add_patch(plt.Rectangle((k - 0.3, exp["p2.5"]), 0.6, exp["p97.5"] - exp["p2.5"], color="0.85",
                                     label="experiment, 95% of 100 runs" if k == 0 else None))
        left.plot([k - 0.3, k + 0.3], [exp["median"]] * 2, "k-", label="experiment, median" if k == 0 else None)
        offsets = np.linspace(-0.15, 0.15, len(peak["values"]))
        left.plot(k + offsets, peak["values"], "o", color="C0", ms=4, mfc="none", label="members" if k == 0 else None)
        left.plot([k - 0.3, k + 0.3], [peak["median"]] * 2, "-", color="C0", lw=2, label="members' median" if k == 0 else None)
    left.set_xticks(range(len(stats["peaks"])), [f"sensor {s}" for s in stats["peaks"]])
    left.set_ylabel("first-impact peak, p / (rho g H)")
    left.set_title(f"first impact: {stats['n']} runs, fluid displaced by up to {JITTER:g} dx")
    left.legend(fontsize=7)
    Tb, lo, med, hi = sensor2_band()
    right.fill_between(Tb, lo, hi, color="0.85", label="experiment 2.5-97.5%")
    right.plot(Tb, med, "k-", lw=0.8, label="experiment, median")
    window, series = sensor2_series(records)
    T, p2 = Tb[window], np.median(series, axis=0)
    right.fill_between(T, np.percentile(series, 2.5, axis=0), np.percentile(series, 97.5, axis=0), color="C0", alpha=0.25,
                       label="members 2.5-97.5%")
    right.plot(T, p2, "-", color="C0", lw=0.9, label="members' median")
    right.set_xlim(BAND_WINDOW[0] - 0.3, BAND_WINDOW[1])
    right.set_ylim(-0.5, 4.0)
    right.set_xlabel("T = t sqrt(g/H)")
    right.set_ylabel("p / (rho g H)")
    right.set_title("sensor 2 (z = 15 mm)")
    right.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
