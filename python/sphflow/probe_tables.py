"""Probes from tables (the scene file's ``[[probe]]``, summary.json's
``probes``) and from the command line's ``--probe`` (docs/probes.md).

A table is a dict with ``type`` = "pressure" | "level" | "velocity", and:

- pressure: ``point`` (D numbers) or ``points`` (a list of them) [m];
  optional ``diameter`` [m] and ``normal`` (D numbers, the wall's unit normal
  into the fluid): the mean over a sensor's face;
- velocity: ``point`` or ``points`` [m];
- level: the vertical line's horizontal position ``point`` (D-1 numbers: x in
  2D, x, y in 3D; a bare number in 2D) or ``points``, optional ``bottom`` and
  ``top`` [m] (default: the domain's extent along the last axis); or
  ``start`` and ``end`` (D numbers each), the bottom and top of the line;
- any type: ``name`` (the file stem of NAME.csv and NAME.png; default the
  type and a count: pressure1, level1, ...), ``rate`` [Hz] (or "step": every
  step; default: the run's probe rate, else the run's sample grid).

Errors are ValueError or TypeError naming the probe and the key.
"""

from __future__ import annotations

import math
import numbers
from typing import TYPE_CHECKING, Any, Optional, Sequence, Union

from .config import SolverConfig

if TYPE_CHECKING:
    from .probes import _Probe

#: The keys each type of probe takes.
KEYS = {
    "pressure": ("type", "name", "point", "points", "diameter", "normal", "rate"),
    "velocity": ("type", "name", "point", "points", "rate"),
    "level": ("type", "name", "point", "points", "start", "end", "bottom", "top", "rate"),
}


def _number(where: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{where}: {key}: expected a finite number, got {value!r}")
    return float(value)


def _vector(where: str, key: str, value: Any, length: Optional[int] = None) -> list[float]:
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, (list, tuple)) or not value:
        raise ValueError(f"{where}: {key}: expected a list of numbers, got {value!r}")
    out = [_number(where, key, v) for v in value]
    if length is not None and len(out) != length:
        raise ValueError(f"{where}: {key}: expected {length} numbers, got {len(out)}")
    return out


def _rate(where: str, value: Any) -> Optional[float]:
    if value is None:
        return None
    if value == "step":
        return math.inf
    rate = _number(where, "rate", value)
    if rate <= 0:
        raise ValueError(f"{where}: rate: must be a positive rate in Hz (or \"step\"), got {value!r}")
    return rate


class ProbeSpec:
    """A checked probe table, built into a probe once the run's settings are
    known (:meth:`build`); ``sphflow.run`` accepts these among its probes."""

    def __init__(self, table: dict[str, Any], where: str) -> None:
        if not isinstance(table, dict):
            raise TypeError(f"{where}: expected a table (dict), got {type(table).__name__}")
        kind = table.get("type")
        if kind not in KEYS:
            raise ValueError(f"{where}: type: expected one of {', '.join(KEYS)}, got {kind!r}")
        unknown = [k for k in table if k not in KEYS[kind]]
        if unknown:
            raise ValueError(f"{where}: {unknown[0]}: not a key of a {kind} probe; expected {', '.join(KEYS[kind])}")
        self.table, self.where, self.kind = dict(table), where, kind
        self.name = table.get("name")
        if self.name is not None and (not isinstance(self.name, str) or not self.name or any(c in self.name for c in "/\\")
                                      or self.name.startswith(".")):
            raise ValueError(f"{where}: name: must be a plain file stem, got {self.name!r}")
        self.rate = _rate(where, table.get("rate"))
        if kind == "level" and ("start" in table or "end" in table):
            if "start" not in table or "end" not in table:
                raise ValueError(f"{where}: {'end' if 'start' in table else 'start'}: a level line needs both start and end")
            for key in ("point", "points", "bottom", "top"):
                if key in table:
                    raise ValueError(f"{where}: {key}: give start and end, or point(s) with bottom and top, not both")
        elif "point" in table and "points" in table:
            raise ValueError(f"{where}: points: give point or points, not both")
        elif "point" not in table and "points" not in table:
            raise ValueError(f"{where}: point: missing (the probe's position [m])" + (", or start and end" if kind == "level" else ""))
        if kind == "pressure" and ("diameter" in table) != ("normal" in table):
            raise ValueError(f"{where}: {'normal' if 'diameter' in table else 'diameter'}: a sensor face needs both diameter and normal")
        for key in ("diameter", "bottom", "top"):
            if key in table:
                _number(where, key, table[key])
        if kind == "pressure" and "diameter" in table and not table["diameter"] > 0:
            raise ValueError(f"{where}: diameter: must be a positive length [m], got {table['diameter']!r}")

    def _points(self, length: int) -> list[list[float]]:
        if "point" in self.table:
            return [_vector(self.where, "point", self.table["point"], length)]
        points = self.table["points"]
        if not isinstance(points, (list, tuple)) or not points:
            raise ValueError(f"{self.where}: points: expected a list of points, got {points!r}")
        return [_vector(self.where, "points", p, length) for p in points]

    def build(self, config: SolverConfig, name: Optional[str] = None) -> "_Probe":
        """The probe for a run with ``config`` (``name`` if the table has none)."""
        from .probes import PressureProbe, VelocityProbe, WaterLevelGauge

        dim, where, t = len(config.domain_lo), self.where, self.table
        name = self.name or name or self.kind
        try:
            if self.kind == "pressure":
                face = {}
                if "diameter" in t:
                    face = {"sensor_diameter": float(t["diameter"]), "normal": _vector(where, "normal", t["normal"], dim)}
                return PressureProbe(config, self._points(dim), name=name, rate=self.rate, **face)
            if self.kind == "velocity":
                return VelocityProbe(config, self._points(dim), name=name, rate=self.rate)
            if "start" in t:
                start, end = _vector(where, "start", t["start"], dim), _vector(where, "end", t["end"], dim)
                if start[:-1] != end[:-1] or not end[-1] > start[-1]:
                    raise ValueError(f"{where}: end: a level line is vertical, from start up to end (the last axis); "
                                     f"got start {start}, end {end}")
                positions, bottom, top = [start[:-1]], start[-1], end[-1]
            else:
                positions = self._points(dim - 1)
                bottom = float(t.get("bottom", config.domain_lo[-1]))
                top = float(t.get("top", config.domain_hi[-1]))
            return WaterLevelGauge(config, positions, bottom=bottom, top=top, name=name, rate=self.rate)
        except (ValueError, TypeError) as err:
            message = str(err)
            if message.startswith(where):
                raise
            message = message.replace("sensor_diameter:", "diameter:").replace("positions:", "point:").replace("bottom, top:", "bottom/top:")
            raise type(err)(f"{where}: {message}") from None


def probes_from_table(tables: Sequence[dict[str, Any]], config: Optional[SolverConfig] = None,
                      where: str = "probe") -> list[Union["_Probe", ProbeSpec]]:
    """The probes of ``tables`` (the scene file's ``[[probe]]`` list; keys in
    the module doc and docs/probes.md). With the run's ``config``, built
    probes; without, :class:`ProbeSpec` objects that ``sphflow.run`` builds
    with its scene's settings. Errors name the table (``where`` and its
    number, from 1) and the key; two probes of one name are refused."""
    if isinstance(tables, dict) or not isinstance(tables, (list, tuple)):
        raise TypeError(f"{where}: expected a list of tables, got {type(tables).__name__}")
    specs = _named([ProbeSpec(table, f"{where} {k + 1}") for k, table in enumerate(tables)])
    if config is None:
        return list(specs)
    return [spec.build(config) for spec in specs]


def probes_from_options(options: Sequence[str], config: SolverConfig) -> list["_Probe"]:
    """The probes of the command line's ``--probe`` options (:func:`parse_probe_option`)."""
    return [spec.build(config) for spec in _named([ProbeSpec(parse_probe_option(text), f"--probe {text!r}") for text in options])]


def _named(specs: list[ProbeSpec]) -> list[ProbeSpec]:
    """Default names (the type and a count), and no two probes of one name."""
    counts: dict[str, int] = {}
    names: list[str] = []
    for spec in specs:
        if spec.name is None:
            counts[spec.kind] = counts.get(spec.kind, 0) + 1
            spec.name = f"{spec.kind}{counts[spec.kind]}"
        if spec.name in names:
            raise ValueError(f"{spec.where}: name: {spec.name!r} is the name of another probe (each writes NAME.csv)")
        names.append(spec.name)
    return specs


def parse_probe_option(text: str) -> dict[str, Any]:
    """The table of one ``--probe`` option: ``TYPE:COORDS[:KEY=VALUE]...``,
    COORDS comma-separated numbers [m] (a level gauge: its horizontal
    position), keys ``name``, ``rate`` [Hz or step], ``d`` or ``diameter``
    [m], ``n`` or ``normal`` (comma-separated), ``bottom``, ``top`` [m].
    ValueError naming the option otherwise."""
    where = f"--probe {text!r}"
    parts = text.split(":")
    kind = parts[0].strip()
    if kind not in KEYS:
        raise ValueError(f"{where}: the type must be one of {', '.join(KEYS)}, e.g. pressure:1.6,0.003")
    if len(parts) < 2 or not parts[1].strip():
        raise ValueError(f"{where}: no position; write {kind}:X,Y[,Z]" if kind != "level" else f"{where}: no position; write level:X[,Y]")
    table: dict[str, Any] = {"type": kind, "point": _numbers(where, "position", parts[1])}
    aliases = {"d": "diameter", "n": "normal"}
    for part in parts[2:]:
        key, sep, value = part.partition("=")
        key = aliases.get(key.strip(), key.strip())
        if not sep or not value.strip():
            raise ValueError(f"{where}: {part!r}: expected KEY=VALUE (keys: name, rate, d, n, bottom, top)")
        if key not in KEYS[kind] or key in ("type", "point", "points", "start", "end"):
            keys = [k for k in KEYS[kind] if k not in ("type", "point", "points", "start", "end")]
            raise ValueError(f"{where}: {key}: not an option of a {kind} probe; expected {', '.join(keys)}")
        if key == "name":
            table[key] = value.strip()
        elif key == "rate" and value.strip() == "step":
            table[key] = "step"
        elif key == "normal":
            table[key] = _numbers(where, key, value)
        else:
            table[key] = _numbers(where, key, value, single=True)
    return table


def _numbers(where: str, key: str, text: str, single: bool = False) -> Any:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"{where}: {key}: expected comma-separated numbers, got {text!r}") from None
    if single:
        if len(values) != 1:
            raise ValueError(f"{where}: {key}: expected one number, got {text!r}")
        return values[0]
    return values
