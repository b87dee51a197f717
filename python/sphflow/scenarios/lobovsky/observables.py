"""What the Lobovský case compares with the experiment, from a record of
``sensors.record`` (T = t sqrt(g/H), p / (rho g H), h / H) and the data of
``reference``: the first impact's peak at each sensor (and their largest
relative error), its arrival, the lowest wall pressure (the ringing), the
share of time sensor 2 spends inside the experiment's ensemble band, and
the gauges' RMS error."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .reference import GAUGES, peak_pressures, sensor2_band, single_event, water_levels

#: The first impact lies before this T at sensors 1-3 (the single event's
#: peaks are at T = 2.45-2.67; the backward-breaking wave's later impacts come after T ~ 5).
FIRST_IMPACT_END = 3.2

#: The arrival: sensor 1's pressure first reaching this level [rho g H], on
#: the rising edge of the impact in the simulation and in the measured event alike.
ARRIVAL_LEVEL = 0.5

#: Sensor 2's comparison window (the bound of issue #13) and the level gauges' end.
BAND_WINDOW = (2.3, 7.0)
LEVELS_END = 7.0


def first_crossing(T: NDArray[np.float64], p: NDArray[np.float64], level: float) -> float:
    """The first T where p reaches ``level`` (linear between samples), NaN if never."""
    above = np.nonzero(p >= level)[0]
    if len(above) == 0:
        return float("nan")
    k = int(above[0])
    if k == 0:
        return float(T[0])
    return float(T[k - 1] + (level - p[k - 1]) * (T[k] - T[k - 1]) / (p[k] - p[k - 1]))


def compare(rec: dict[str, NDArray[np.float64]]) -> dict[str, Any]:
    """Every observable of the module doc, against the data."""
    T, p = rec["T"], rec["p"]
    out: dict[str, Any] = {"T_end": float(T[-1])}
    first = T <= FIRST_IMPACT_END
    peaks = peak_pressures()
    out["peaks"] = {s: {"value": float(np.max(p[first, s - 1])), **peaks[s]} for s in (1, 2, 3)}
    # One number for the three: the largest relative deviation from the experiment's median peak.
    out["peak_error"] = max(abs(v["value"] - v["median"]) / v["median"] for v in out["peaks"].values())
    T_exp, p_exp = single_event()
    out["arrival"] = {"value": first_crossing(T, p[:, 0], ARRIVAL_LEVEL), "experiment": first_crossing(T_exp, p_exp[1], ARRIVAL_LEVEL)}
    out["arrival"]["error"] = out["arrival"]["value"] - out["arrival"]["experiment"]
    out["min_pressure"] = float(np.min(p[T >= out["arrival"]["value"] - 0.1])) if np.isfinite(out["arrival"]["value"]) else float(np.min(p))
    Tb, lo, med, hi = sensor2_band()
    window = (Tb >= BAND_WINDOW[0]) & (Tb <= min(BAND_WINDOW[1], T[-1]))
    p2 = np.interp(Tb[window], T, p[:, 1])
    out["band_fraction"] = float(np.mean((p2 >= lo[window]) & (p2 <= hi[window]))) if window.any() else float("nan")
    out["band_window"] = (BAND_WINDOW[0], float(min(BAND_WINDOW[1], T[-1])))
    Tl, levels = water_levels()
    rms = {}
    for k, gauge in enumerate(GAUGES):
        use = Tl <= min(LEVELS_END, rec["T_gauge"][-1])
        h = np.interp(Tl[use], rec["T_gauge"], rec["h"][:, k])
        rms[gauge] = float(np.sqrt(np.mean((h - levels[gauge][use]) ** 2)))
    out["level_rms"] = rms
    return out
