"""Prescribed motion of wall bodies.

A *body* is a set of wall particles that moves rigidly: a piston, a tank on
a shake table, a flap. A scene gives each wall particle a body index
(``bodies``, (N,) int, -1 for fluid and for walls without a body) and one
motion per body (``motions``). At every step the solver sets the positions
AND velocities of each body's particles from its motion at the time the
step's force evaluation sees, so the fluid feels the wall's true velocity.

Every motion is a displacement from the positions the scene gives (those at
t = 0): a body particle that starts at x0 is at

    x(t) = x0 + d(t)                                  (translations)
    x(t) = c + d(t) + R(theta(t)) (x0 - c)            (rotations about c)

with velocity d'(t) + theta'(t) k x R(theta) (x0 - c), k the axis of rotation
(the z axis in 2D). The analytic motions are evaluated in the Rust core
exactly at each step's time; :class:`Prescribed` calls a Python function of
time once per step. Units are SI: m, s, rad.

Example, a 2D tank on a shake table x(t) = 0.01 sin(2 pi t / 0.8)::

    from sphflow.motion import SineTranslation
    motions = [SineTranslation(axis=0, amplitude=0.01, period=0.8)]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Motion", "Fixed", "Translation", "SineTranslation", "SineRotation", "Prescribed", "motion_from_dict"]

Vector = Union[Sequence[float], NDArray[np.float64]]


def _vector(name: str, value: ArrayLike, dims: Sequence[int] = (2, 3)) -> tuple[float, ...]:
    array = np.asarray(value, dtype=float) if not isinstance(value, (str, bytes)) else np.asarray([])
    if array.ndim != 1 or array.shape[0] not in dims or not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: expected {' or '.join(map(str, dims))} finite numbers, got {value!r}")
    return tuple(float(v) for v in array)


def _real(name: str, value: Any, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0):
        raise ValueError(f"{name}: must be a {'positive' if positive else 'finite'} number, got {value!r}")
    return v


def _sine(amplitude: float, period: float, phase: float, t: float) -> tuple[float, float]:
    """A (sin(w t + phi) - sin phi) and its rate, w = 2 pi / period."""
    w = 2.0 * math.pi / period
    return amplitude * (math.sin(w * t + phase) - math.sin(phase)), amplitude * w * math.cos(w * t + phase)


class Motion:
    """The motion of one wall body (the base of the classes below)."""

    def check(self, dim: int) -> None:
        """Raise ValueError if this motion does not fit a ``dim``-dimensional scene."""

    def _spec(self, dim: int) -> dict[str, Any]:
        """The dict the core reads (``_core.Simulation(..., motions=[...])``)."""
        raise NotImplementedError

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready description (checkpoints, summaries); :func:`motion_from_dict` reverses it."""
        raise NotImplementedError

    def positions_at(self, t: float, x0: ArrayLike) -> NDArray[np.float64]:
        """Positions (M, D) [m] at time ``t`` [s] of body points that start at ``x0`` (M, D)."""
        raise NotImplementedError

    def velocities_at(self, t: float, x0: ArrayLike) -> NDArray[np.float64]:
        """Velocities (M, D) [m/s] at time ``t`` of body points that start at ``x0``."""
        raise NotImplementedError


@dataclass(frozen=True)
class Fixed(Motion):
    """A body that never moves (velocity zero)."""

    def _spec(self, dim: int) -> dict[str, Any]:
        return {"type": "fixed"}

    def to_dict(self) -> dict[str, Any]:
        return {"type": "fixed"}

    def positions_at(self, t: float, x0: ArrayLike) -> NDArray[np.float64]:
        return np.array(x0, dtype=float)

    def velocities_at(self, t: float, x0: ArrayLike) -> NDArray[np.float64]:
        return np.zeros_like(np.asarray(x0, dtype=float))


@dataclass(frozen=True)
class Translation(Motion):
    """Constant velocity: d(t) = velocity t. ``velocity`` (D,) [m/s] (a piston)."""

    velocity: tuple[float, ...]

    def __init__(self, velocity: Vector) -> None:
        object.__setattr__(self, "velocity", _vector("velocity", velocity))

    def check(self, dim: int) -> None:
        if len(self.velocity) != dim:
            raise ValueError(f"Translation.velocity: expected {dim} components, got {len(self.velocity)}")

    def _spec(self, dim: int) -> dict[str, Any]:
        self.check(dim)
        return {"type": "translation", "velocity": list(self.velocity)}

    def to_dict(self) -> dict[str, Any]:
        return {"type": "translation", "velocity": list(self.velocity)}

    def positions_at(self, t: float, x0: ArrayLike) -> NDArray[np.float64]:
        return np.asarray(x0, dtype=float) + np.asarray(self.velocity) * t

    def velocities_at(self, t: float, x0: ArrayLike) -> NDArray[np.float64]:
        return np.broadcast_to(np.asarray(self.velocity, dtype=float), np.shape(x0)).copy()


@dataclass(frozen=True)
class SineTranslation(Motion):
    """A shake table: d(t) = amplitude (sin(w t + phase) - sin(phase)) e,
    w = 2 pi / period, so that d(0) = 0 and, for phase 0, x = x0 + A sin(w t) e.

    axis: an axis index (0 = x, 1 = y, 2 = z) or a direction vector (D,), made unit.
    amplitude [m], period [s], phase [rad].
    """

    axis: Union[int, tuple[float, ...]]
    amplitude: float
    period: float
    phase: float = 0.0

    def __init__(self, axis: Union[int, Vector], amplitude: float, period: float, phase: float = 0.0) -> None:
        if isinstance(axis, (int, np.integer)) and not isinstance(axis, bool):
            if not 0 <= int(axis) <= 2:
                raise ValueError(f"axis: expected 0, 1 or 2 (or a direction vector), got {axis}")
            object.__setattr__(self, "axis", int(axis))
        else:
            direction = _vector("axis", axis)
            if not any(direction):
                raise ValueError("axis: the direction must not be zero")
            object.__setattr__(self, "axis", direction)
        object.__setattr__(self, "amplitude", _real("amplitude", amplitude))
        object.__setattr__(self, "period", _real("period", period, positive=True))
        object.__setattr__(self, "phase", _real("phase", phase))

    def direction(self, dim: int) -> NDArray[np.float64]:
        """The unit direction (D,) of the motion."""
        self.check(dim)
        if isinstance(self.axis, int):
            e = np.zeros(dim)
            e[self.axis] = 1.0
            return e
        e = np.asarray(self.axis, dtype=float)
        return e / np.linalg.norm(e)

    def check(self, dim: int) -> None:
        if isinstance(self.axis, int):
            if self.axis >= dim:
                raise ValueError(f"SineTranslation.axis: {self.axis} is not an axis of a {dim}D scene")
        elif len(self.axis) != dim:
            raise ValueError(f"SineTranslation.axis: expected {dim} components, got {len(self.axis)}")

    def _spec(self, dim: int) -> dict[str, Any]:
        return {"type": "sine_translation", "direction": list(self.direction(dim)), "amplitude": self.amplitude,
                "period": self.period, "phase": self.phase}

    def to_dict(self) -> dict[str, Any]:
        axis = self.axis if isinstance(self.axis, int) else list(self.axis)
        return {"type": "sine_translation", "axis": axis, "amplitude": self.amplitude, "period": self.period, "phase": self.phase}

    def positions_at(self, t: float, x0: ArrayLike) -> NDArray[np.float64]:
        x = np.array(x0, dtype=float)
        d, _ = _sine(self.amplitude, self.period, self.phase, t)
        return x + d * self.direction(x.shape[-1])

    def velocities_at(self, t: float, x0: ArrayLike) -> NDArray[np.float64]:
        x = np.asarray(x0, dtype=float)
        _, v = _sine(self.amplitude, self.period, self.phase, t)
        return np.broadcast_to(v * self.direction(x.shape[-1]), x.shape).copy()


def _rotation_matrix(angle: float, dim: int, axis: Optional[NDArray[np.float64]]) -> NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    if dim == 2:
        return np.array([[c, -s], [s, c]])
    assert axis is not None
    k = axis / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return c * np.eye(3) + s * kx + (1 - c) * np.outer(k, k)


def _cross_axis(r: NDArray[np.float64], omega: float, axis: Optional[NDArray[np.float64]]) -> NDArray[np.float64]:
    if r.shape[-1] == 2:
        return omega * np.stack([-r[..., 1], r[..., 0]], axis=-1)
    assert axis is not None
    return omega * np.cross(axis / np.linalg.norm(axis), r)


@dataclass(frozen=True)
class SineRotation(Motion):
    """A flap or a rolling tank: the body turns by theta(t) = amplitude
    (sin(w t + phase) - sin(phase)), w = 2 pi / period, about ``centre``.

    centre (D,) [m]; amplitude [rad]; period [s]; phase [rad]; axis (3,):
    the axis of rotation in 3D (required there; 2D turns about z,
    counter-clockwise for a positive angle).
    """

    centre: tuple[float, ...]
    amplitude: float
    period: float
    phase: float = 0.0
    axis: Optional[tuple[float, ...]] = None

    def __init__(self, centre: Vector, amplitude: float, period: float, phase: float = 0.0, axis: Optional[Vector] = None) -> None:
        object.__setattr__(self, "centre", _vector("centre", centre))
        object.__setattr__(self, "amplitude", _real("amplitude", amplitude))
        object.__setattr__(self, "period", _real("period", period, positive=True))
        object.__setattr__(self, "phase", _real("phase", phase))
        a = None if axis is None else _vector("axis", axis, dims=(3,))
        if a is not None and not any(a):
            raise ValueError("axis: must not be zero")
        object.__setattr__(self, "axis", a)

    def check(self, dim: int) -> None:
        if len(self.centre) != dim:
            raise ValueError(f"SineRotation.centre: expected {dim} components, got {len(self.centre)}")
        if dim == 3 and self.axis is None:
            raise ValueError("SineRotation.axis: a 3D rotation needs its axis (3 numbers)")

    def _spec(self, dim: int) -> dict[str, Any]:
        self.check(dim)
        return {"type": "sine_rotation", "centre": list(self.centre), "axis": list(self.axis or (0.0, 0.0, 1.0)),
                "amplitude": self.amplitude, "period": self.period, "phase": self.phase}

    def to_dict(self) -> dict[str, Any]:
        return {"type": "sine_rotation", "centre": list(self.centre), "amplitude": self.amplitude, "period": self.period,
                "phase": self.phase, "axis": None if self.axis is None else list(self.axis)}

    def angle(self, t: float) -> tuple[float, float]:
        """The angle [rad] and angular velocity [rad/s] at time ``t``."""
        return _sine(self.amplitude, self.period, self.phase, t)

    def positions_at(self, t: float, x0: ArrayLike) -> NDArray[np.float64]:
        x = np.asarray(x0, dtype=float)
        c = np.asarray(self.centre)
        axis = None if self.axis is None else np.asarray(self.axis)
        return c + (x - c) @ _rotation_matrix(self.angle(t)[0], x.shape[-1], axis).T

    def velocities_at(self, t: float, x0: ArrayLike) -> NDArray[np.float64]:
        x = np.asarray(x0, dtype=float)
        c = np.asarray(self.centre)
        axis = None if self.axis is None else np.asarray(self.axis)
        angle, omega = self.angle(t)
        return _cross_axis((x - c) @ _rotation_matrix(angle, x.shape[-1], axis).T, omega, axis)


@dataclass(frozen=True)
class Prescribed(Motion):
    """Any motion, given as a Python function of time ``t`` [s].

    Without ``centre`` (a translation) the function returns a pair
    ``(displacement (D,) [m], velocity (D,) [m/s])``: the body is at x0 +
    displacement. With ``centre`` (D,) [m] (and ``axis`` (3,) in 3D) it
    returns ``(displacement, velocity, angle [rad], angular_velocity
    [rad/s])``: the body turns by ``angle`` about ``centre``, then moves by
    ``displacement``. The solver calls the function once per step, at the
    time the step's forces are evaluated (and once at t = 0). If it raises,
    or returns something of the wrong shape, the run stops with a ValueError
    naming the motion, the time and what went wrong.

    A checkpoint cannot hold a Python function: pass the same motions to
    ``Simulation.load(path, motions=...)`` to resume.
    """

    function: Callable[[float], Any]
    centre: Optional[tuple[float, ...]] = None
    axis: Optional[tuple[float, ...]] = None
    name: str = field(default="")

    def __init__(self, function: Callable[[float], Any], centre: Optional[Vector] = None, axis: Optional[Vector] = None,
                 name: str = "") -> None:
        if not callable(function):
            raise TypeError(f"function: expected a callable of time, got {function!r}")
        object.__setattr__(self, "function", function)
        object.__setattr__(self, "centre", None if centre is None else _vector("centre", centre))
        object.__setattr__(self, "axis", None if axis is None else _vector("axis", axis, dims=(3,)))
        object.__setattr__(self, "name", name or getattr(function, "__name__", "function"))

    @property
    def rotates(self) -> bool:
        return self.centre is not None

    def check(self, dim: int) -> None:
        if self.centre is not None and len(self.centre) != dim:
            raise ValueError(f"Prescribed.centre: expected {dim} components, got {len(self.centre)}")
        if dim == 3 and self.rotates and self.axis is None:
            raise ValueError("Prescribed.axis: a 3D rotation needs its axis (3 numbers)")

    def _spec(self, dim: int) -> dict[str, Any]:
        self.check(dim)
        return {"type": "prescribed", "function": self.function, "rotates": self.rotates,
                "centre": list(self.centre or (0.0,) * dim), "axis": list(self.axis or (0.0, 0.0, 1.0))}

    def to_dict(self) -> dict[str, Any]:
        return {"type": "prescribed", "name": self.name, "centre": None if self.centre is None else list(self.centre),
                "axis": None if self.axis is None else list(self.axis)}

    def _pose(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64], float, float]:
        out = self.function(t)
        if self.rotates:
            d, v, angle, omega = out
            return np.asarray(d, float), np.asarray(v, float), float(angle), float(omega)
        d, v = out
        return np.asarray(d, float), np.asarray(v, float), 0.0, 0.0

    def positions_at(self, t: float, x0: ArrayLike) -> NDArray[np.float64]:
        x = np.asarray(x0, dtype=float)
        d, _, angle, _ = self._pose(t)
        if not self.rotates:
            return x + d
        c = np.asarray(self.centre)
        axis = None if self.axis is None else np.asarray(self.axis)
        return c + d + (x - c) @ _rotation_matrix(angle, x.shape[-1], axis).T

    def velocities_at(self, t: float, x0: ArrayLike) -> NDArray[np.float64]:
        x = np.asarray(x0, dtype=float)
        _, v, angle, omega = self._pose(t)
        if not self.rotates:
            return np.broadcast_to(v, x.shape).copy()
        c = np.asarray(self.centre)
        axis = None if self.axis is None else np.asarray(self.axis)
        return v + _cross_axis((x - c) @ _rotation_matrix(angle, x.shape[-1], axis).T, omega, axis)


def motion_from_dict(spec: dict[str, Any]) -> Motion:
    """The motion a :meth:`Motion.to_dict` (or a scene file's table) describes:
    ``{"type": "fixed" | "translation" | "sine_translation" | "sine_rotation", ...}``
    with the constructor's arguments as keys. A ``prescribed`` motion cannot
    be rebuilt from a dict (ValueError)."""
    if not isinstance(spec, dict) or "type" not in spec:
        raise ValueError(f"motion: expected a dict with a 'type', got {spec!r}")
    args = {k: v for k, v in spec.items() if k != "type"}
    kinds: dict[str, type[Motion]] = {"fixed": Fixed, "translation": Translation, "sine_translation": SineTranslation,
                                      "sine_rotation": SineRotation}
    kind = spec["type"]
    if kind == "prescribed":
        raise ValueError("motion: a prescribed motion is a Python function, which cannot be rebuilt from a description; "
                         "pass the Prescribed motion again")
    if kind not in kinds:
        raise ValueError(f"motion: unknown type {kind!r}; expected one of {', '.join(map(repr, kinds))}")
    try:
        return kinds[kind](**args)
    except TypeError as err:
        raise ValueError(f"motion {kind!r}: {err}") from None
