"""Linear sloshing theory of a 2D rectangular tank on a shake table: the
reference of the moving-wall validation (tests/test_sloshing.py, docs/motion.md).

Fluid of depth h at rest in a tank of length L whose table moves along x as
X(t) = A (cos(w t) - 1) (``SineTranslation(axis=0, amplitude=A, period=2 pi/w,
phase=pi/2)``: it starts at rest). Linear potential flow in the tank's frame,
x in [0, L] measured from the left wall, z up from the still surface: the
potential is X'(t) (x - L/2) + sum_n a_n(t) cos(k_n x) cosh(k_n (z + h)) /
cosh(k_n h), k_n = n pi / L, whose modes obey the forced oscillator

    a_n'' + w_n^2 a_n = -c_n X'''(t),   w_n^2 = g k_n tanh(k_n h),

with c_n = -4 L / (n pi)^2 for odd n (the cosine series of x - L/2; even
modes are not forced), from a_n(0) = 0 and a_n'(0) = -c_n X''(0) (surface
flat and at rest at t = 0). The surface elevation is
eta = -(X''(t) (x - L/2) + sum_n a_n'(t) cos(k_n x)) / g (Faltinsen &
Timokha 2009, Sloshing, Cambridge University Press, Ch. 5, linear modal
theory; Ibrahim 2005, Liquid Sloshing Dynamics, Ch. 1). With ``viscosity``
nu each mode's amplitude also decays at 2 nu k_n^2 (Lamb 1932,
Hydrodynamics, Art. 348).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray


def natural_frequency(n: int, length: float, depth: float, g: float = 9.81) -> float:
    """w_n [rad/s] of the n-th sloshing mode: w_n^2 = g k tanh(k h), k = n pi / L."""
    k = n * math.pi / length
    return math.sqrt(g * k * math.tanh(k * depth))


def shake_table_response(t: ArrayLike, x: ArrayLike, *, length: float, depth: float, amplitude: float, period: float,
                         g: float = 9.81, viscosity: float = 0.0, modes: int = 400) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The linear response to X(t) = A (cos(2 pi t / period) - 1), from rest.

    t: times (M,) [s]; x: positions along the tank (K,) [m], 0 at the left wall.
    Returns (eta, shift): the free-surface elevation (M, K) [m] at x in the
    tank's frame, and the horizontal shift (M,) [m] of the fluid's centre of
    mass relative to the tank (the integral of x eta over the surface, over
    L h). Modes 1, 3, ... up to ``modes`` are summed.
    """
    t = np.asarray(t, dtype=float)
    xc = np.asarray(x, dtype=float) - 0.5 * length
    w = 2 * math.pi / period
    x_acc = -amplitude * w**2 * np.cos(w * t)  # X''
    eta = x_acc[:, None] * xc[None, :]
    moment = x_acc * length**3 / 12  # integral of X'' (x - L/2)^2 over the surface
    for n in range(1, modes + 1, 2):
        k = n * math.pi / length
        wn = natural_frequency(n, length, depth, g)
        c = -4 * length / (n * math.pi) ** 2
        gamma = 2 * viscosity * k * k
        # Forcing -c X''' = -c A w^3 sin(w t) = Re(F e^{i w t}); particular solution Re(P e^{i w t}).
        forcing = 1j * c * amplitude * w**3
        p = forcing / (wn**2 - w**2 + 2j * gamma * w)
        # The free part from the initial values a(0) = 0, a'(0) = -c X''(0) = c A w^2.
        root = np.sqrt(complex(gamma**2 - wn**2))
        r1, r2 = -gamma + root, -gamma - root
        a0 = -p.real
        da0 = c * amplitude * w**2 - (1j * w * p).real
        c2 = (da0 - r1 * a0) / (r2 - r1)
        c1 = a0 - c2
        da = (1j * w * p * np.exp(1j * w * t)).real + (r1 * c1 * np.exp(r1 * t) + r2 * c2 * np.exp(r2 * t)).real
        eta = eta + da[:, None] * np.cos(k * (xc[None, :] + 0.5 * length))
        moment = moment + da * c * length / 2  # integral of (x - L/2) cos(k x) = c L / 2
    return -eta / g, -moment / (g * length * depth)
