"""A 2D tank sloshing on a sine shake table at small amplitude, against
linear sloshing theory (sphflow.sloshing): the fluid's centre of mass and
the free surface at the wall follow the theory's forced and free response."""

import math

import numpy as np
import pytest

from sphflow.motion import SineTranslation
from sphflow.probes import WaterLevelGauge
from sphflow.scenarios.still_tank import still_tank
from sphflow.sloshing import natural_frequency, shake_table_response
from sphflow.state import FLUID, WALL, ParticleState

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


@pytest.mark.slow
def test_a_tank_on_a_shake_table_sloshes_as_linear_theory_says():
    """Water 0.5 m deep in a 1 m tank, the table moving X = A (cos(w t) - 1)
    with A = 1 cm at w = 0.7 w1 (off resonance), over one forcing period
    (about 1.4 periods of the first mode). dx = 0.025 m (20 particles deep),
    mDBC walls (no gap at the walls, so the tank's length is the theory's),
    alpha = 0.02: the artificial viscosity's equivalent nu = alpha h c0 / 8
    would damp the first mode by 4% over the run."""
    dx, amplitude = 0.025, 0.01
    w = 0.7 * natural_frequency(1, LENGTH, DEPTH)
    period = 2 * math.pi / w
    scene = still_tank(dx=dx, length=LENGTH, depth=DEPTH, wall_model="mdbc", alpha=0.02)
    scene.bodies = np.where(scene.kinds == WALL, 0, -1).astype(np.int32)
    table = SineTranslation(axis=0, amplitude=amplitude, period=period, phase=math.pi / 2)
    scene.motions = [table]
    sim = scene.simulation()
    fluid = scene.kinds == FLUID
    m = scene.masses[fluid]
    x0 = np.sum(m * scene.positions[fluid, 0]) / m.sum()
    gauge_x = LENGTH - 2 * dx  # a gauge line two spacings off the right wall
    times = np.linspace(0, period, 41)[1:]
    shift, level = [], []
    for t in times:
        sim.advance_to(t)
        d = table.positions_at(t, np.zeros((1, 2)))[0, 0]
        x = sim.positions()[fluid, 0]
        shift.append(np.sum(m * x) / m.sum() - x0 - d)
        gauge = WaterLevelGauge(sim.config, [[gauge_x + d]], bottom=0.5 * DEPTH, top=1.5 * DEPTH)
        level.append(gauge.measure(ParticleState.from_simulation(sim))[0] - DEPTH)
    shift, level = np.array(shift), np.array(level)
    eta, shift_theory = shake_table_response(times, [gauge_x], length=LENGTH, depth=DEPTH, amplitude=amplitude, period=period)
    eta = eta[:, 0]
    rms = lambda a: float(np.sqrt(np.mean(a**2)))  # noqa: E731
    # Linear theory at A/L = 1%, eta/h about 4%: nonlinear terms of a few
    # percent; the resolution (20 particles deep) and the level gauge (kernel
    # sum 1/2, good to a fraction of dx ~ 5% of eta here) add as much.
    # Measured at this resolution: 8.9% (centre of mass) and 5.7% (level).
    assert rms(shift - shift_theory) < 0.15 * rms(shift_theory)
    assert rms(level - eta) < 0.15 * rms(eta)
    # The extremes at the wall: the largest rise and fall, within 15% (measured 2% and 6%).
    assert level.max() == pytest.approx(eta.max(), rel=0.15)
    assert level.min() == pytest.approx(eta.min(), rel=0.15)
