"""Linear sloshing theory (sphflow.sloshing) in its limits. The SPH tank on
a shake table against it is the validation group ``sloshing``
(sphflow/validation/sloshing.py), which tests/test_validation.py runs at
the CI resolution and asserts."""

import math

import numpy as np
import pytest

from sphflow.sloshing import natural_frequency, shake_table_response

LENGTH, DEPTH, G = 1.0, 0.5, 9.81


def test_the_linear_theory_in_its_limits():
    """Slow shaking tilts the surface quasi-statically (slope -X''/g) once
    the free oscillation the start leaves has decayed; the surface starts
    flat; the first mode's frequency is sqrt(g k tanh(k h))."""
    assert natural_frequency(1, 1.0, 0.5) == pytest.approx(math.sqrt(G * math.pi * math.tanh(math.pi / 2)))
    w1 = natural_frequency(1, LENGTH, DEPTH)
    period = 2 * math.pi / (0.05 * w1)
    # nu = 0.05 m^2/s damps mode 1 at 2 nu k^2 ~ 1/s: gone after 0.4 period (9 s).
    t = np.array([0.4, 0.5]) * period
    x = np.array([0.0, 0.3, LENGTH])
    eta, shift = shake_table_response(t, x, length=LENGTH, depth=DEPTH, amplitude=0.01, period=period, viscosity=0.05)
    x_acc = -0.01 * (2 * math.pi / period) ** 2 * np.cos(2 * math.pi * t / period)
    static = -x_acc[:, None] * (x[None, :] - LENGTH / 2) / G
    # The dynamic correction is of order (w / w1)^2 = 0.25%.
    assert np.abs(eta - static).max() < 0.01 * np.abs(static).max()
    assert shift == pytest.approx(-x_acc * LENGTH**2 / (12 * G * DEPTH), rel=0.01)
    eta0, shift0 = shake_table_response([0.0], x, length=LENGTH, depth=DEPTH, amplitude=0.01, period=period)
    # Flat at the start; at the walls the cosine series of x - L/2 converges
    # as 1/n: 200 odd modes leave 0.1%.
    assert np.abs(eta0[0, 1]) < 1e-6 * np.abs(static).max() and abs(shift0[0]) < 1e-12, "flat at the start"
    assert np.abs(eta0).max() < 2e-3 * np.abs(static).max()
