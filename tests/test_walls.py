"""The wall models: mDBC (English et al. 2022) against the still tank's
hydrostatics and the gap at its walls, its normals from the builders, and
the error without them; the Riemann term's wall pairs against Martin &
Moyce's dam break."""

import math

import numpy as np
import pytest

import sphflow
from sphflow.probes import PressureProbe, WaterLevelGauge
from sphflow.scenarios import dam_break, poiseuille, still_tank
from sphflow.scenarios.dam_break.front import GATE_SHIFT_T, front_deviation, height_deviation, martin_moyce_scaling, surge_front
from sphflow.scenarios.dam_break.reference import martin_moyce_front, martin_moyce_height
from sphflow.state import ParticleState

DX = 0.02
DEPTH = 0.5
LENGTH = 1.0
SETTLE_S = 1.0


#: Points on the wall surfaces: the floor's middle, the left wall at half and
#: three quarters of the depth, the right wall near the bottom.
WALL_POINTS = np.array([[LENGTH / 2, 0.0], [0.0, DEPTH / 2], [0.0, DEPTH / 4], [LENGTH, 0.1 * DEPTH]])


def settle(**options):
    """The still tank under mDBC with ``options``, settled; its wall probe sampled over the second half."""
    scene = still_tank(dx=DX, length=LENGTH, depth=DEPTH, wall_model="mdbc", no_slip=False, **options)
    sim = scene.simulation()
    probe = PressureProbe(scene.config, WALL_POINTS)
    # The static pressure: the mean of ten samples over the second half of the
    # run (a still tank's particles jitter by a fraction of a percent of rho g depth).
    for t in np.linspace(SETTLE_S / 2, SETTLE_S, 10):
        sim.advance_to(float(t))
        probe.sample(sim.time, sim)
    return scene, sim, probe


@pytest.fixture(scope="module")
def settled():
    return settle()


def test_the_tank_builder_gives_each_wall_particle_its_vector_to_the_surface():
    scene = still_tank(dx=DX, length=LENGTH, depth=DEPTH)
    walls = scene.kinds == sphflow.WALL
    n = scene.wall_normals[walls]
    ghost = scene.positions[walls] + 2 * n
    # The surface point x + n lies on the tank's inner box, the ghost node inside it.
    surface = scene.positions[walls] + n
    on_box = np.isclose(surface[:, 0], 0) | np.isclose(surface[:, 0], LENGTH) | np.isclose(surface[:, 1], 0)
    assert on_box.all()
    assert (ghost[:, 1] > 0).all() and (ghost[:, 0] > 0).all() and (ghost[:, 0] < LENGTH).all()
    # The first layer sits half a spacing off the surface, the next ones a spacing further each.
    lengths = np.linalg.norm(n, axis=1)
    assert lengths.min() == pytest.approx(DX / 2)
    assert np.allclose(scene.wall_normals[~walls], 0)


def test_channel_plates_have_normals_across_the_gap():
    scene = poiseuille(dx=1e-4)
    walls = scene.kinds == sphflow.WALL
    n = scene.wall_normals[walls]
    assert np.allclose(n[:, 0], 0)
    surface_y = scene.positions[walls, 1] + n[:, 1]
    assert np.all(np.isclose(surface_y, 0, atol=1e-12) | np.isclose(surface_y, scene.params["gap"]))


def test_mdbc_without_normals_is_refused_naming_them():
    scene = dam_break(dx=0.1)
    scene.wall_normals = None
    with pytest.raises(ValueError, match="wall_normals.*mdbc"):
        scene.simulation(wall_model="mdbc")
    scene.simulation(wall_model="dbc")


def test_mdbc_reads_the_hydrostatic_pressure_on_the_wall_face(settled):
    assert_hydrostatic_wall_pressure(*settled)


def test_the_riemann_scheme_keeps_the_hydrostatic_wall_pressure():
    """Zhang, Hu & Adams' scheme whole (the Riemann pressure and its density
    dissipation, no artificial viscosity): its dissipation acts on the
    dynamic pressure only, so the column stays hydrostatic to the same bound."""
    assert_hydrostatic_wall_pressure(*settle(pressure_scheme="riemann", diffusion="riemann", alpha=0.0))


def assert_hydrostatic_wall_pressure(scene, sim, probe):
    rho_g = scene.params["rho0"] * scene.params["g"]
    # The static pressure of the column's actual weight: its fluid is compressed
    # by up to g depth / c0^2 = 0.5% at the bottom, so it weighs about 0.25% more
    # than rho0 depth; the floor carries all of it (vertical walls).
    fluid = scene.kinds == sphflow.FLUID
    mean_density = scene.masses[fluid].sum() / (LENGTH * DEPTH)
    expected = mean_density * scene.params["g"] * (DEPTH - WALL_POINTS[:, 1])
    # The bound, 0.5% of rho g depth: the mDBC walls carry the fluid's
    # linear pressure, so the probe's linear fit spans the wall face.
    measured = np.mean(probe.values, axis=0)
    assert np.abs(measured - expected).max() <= 0.005 * rho_g * DEPTH, (measured - expected) / (rho_g * DEPTH)


def test_mdbc_keeps_the_fluid_half_a_spacing_off_the_wall(settled):
    scene, sim, _ = settled
    fluid = sim.kinds() == sphflow.FLUID
    x = sim.positions()[fluid]
    below = x[:, 1] < 0.8 * DEPTH  # the first layer near the free surface is left to the surface's own motion
    gaps = {
        "left": x[below & (x[:, 0] < DX), 0],
        "right": LENGTH - x[below & (x[:, 0] > LENGTH - DX), 0],
        "floor": x[(x[:, 1] < DX) & (x[:, 0] > 2 * DX) & (x[:, 0] < LENGTH - 2 * DX), 1],
    }
    for name, gap in gaps.items():
        # The bound: dx/2 +- 10% between the wall surface and the nearest fluid.
        assert gap.mean() == pytest.approx(DX / 2, rel=0.1), name
        assert gap.min() >= 0.4 * DX, name


def test_a_mdbc_checkpoint_goes_on_bit_for_bit(tmp_path):
    scene = dam_break(dx=0.1)
    sim = scene.simulation(wall_model="mdbc")
    sim.step(20)
    path = sim.save(tmp_path / "state.npz")
    sim.step(20)
    again = sphflow.Simulation.load(path)
    again.step(20)
    assert np.array_equal(sim.positions(), again.positions())
    assert np.array_equal(sim.densities(), again.densities())


@pytest.mark.slow
def test_the_riemann_walls_let_the_dam_break_run_and_drain():
    # mDBC with the Riemann pressure and no artificial viscosity, 20 particles
    # across the column. Its wall pairs damp only the wall-normal approach
    # (Zhang, Hu & Adams 2017, Sec. 3.3), so the surge along the floor is not
    # braked and the column is not held at the back wall.
    dx = 0.05
    scene = dam_break(dx=dx, wall_model="mdbc", pressure_scheme="riemann", alpha=0.0)
    sim = scene.simulation()
    a, g = scene.params["width"], scene.params["g"]
    tau_max = 2.5
    gauge = WaterLevelGauge(scene.config, [[dx]], bottom=0.0, top=scene.params["tank"][-1])
    t = np.arange(0.0, tau_max / math.sqrt(g / a) + 0.01, 0.01)
    front = []
    for ti in t:
        sim.advance_to(float(ti))
        front.append(surge_front(sim.positions(), sim.kinds(), dx))
        gauge.record(float(ti), ParticleState.from_simulation(sim))
    T, Z = martin_moyce_scaling(t, np.array(front), a, scene.params["height"], g)
    T_ref, Z_ref = martin_moyce_front()
    # The dam-break validation's bound on the front with the gate shift (T <= 2.5).
    d = front_deviation(T, Z, T_ref, Z_ref, shift=GATE_SHIFT_T, T_max=2.5)
    assert d["max_abs"] <= 0.10, d["deviation"]
    # Issue #13's bound on the residual height read by a level gauge one
    # spacing off the back wall: within 10% of Martin & Moyce up to tau = 2.5,
    # with the gate shift (0.175 in T is 0.175 / n in tau).
    tau_ref, H_ref = martin_moyce_height()
    H = gauge.table()[1][:, 0] / scene.params["height"]
    d = height_deviation(t * math.sqrt(g / a), H, tau_ref, H_ref, shift=GATE_SHIFT_T / math.sqrt(scene.params["n2"]), tau_max=tau_max)
    assert d["max_abs"] <= 0.10, d["deviation"]


def test_density_reinitialisation_keeps_the_hydrostatic_column_and_resumes_bit_for_bit(tmp_path):
    # Every 5 steps the fluid's densities become their first-order corrected
    # interpolation (Colagrossi & Landrini 2003), which keeps a linear field
    # at the floor and the free surface: the still tank's floor pressure stays
    # the column's weight within 0.5% of rho g depth (the wall-pressure bound).
    # (After 200 steps, past the start's acoustic transient.)
    dx = 0.05
    scene = still_tank(dx=dx, wall_model="mdbc", density_reinit=5)
    sim = scene.simulation()
    sim.step(200)
    probe = PressureProbe(scene.config, [[LENGTH / 2, 0.0], [0.0, DEPTH / 2]])
    probe.sample(sim.time, sim)
    rho_g = scene.params["rho0"] * scene.params["g"]
    fluid = scene.kinds == sphflow.FLUID
    weight = scene.masses[fluid].sum() / (LENGTH * DEPTH) * scene.params["g"] * (DEPTH - np.array([0.0, DEPTH / 2]))
    error = (probe.values[-1] - weight) / (rho_g * DEPTH)
    assert np.abs(error).max() <= 0.005, error
    # The filter runs by the step's number: a resumed run filters at the same steps.
    path = sim.save(tmp_path / "state.npz")
    sim.step(12)
    again = sphflow.Simulation.load(path)
    again.step(12)
    assert np.array_equal(sim.densities(), again.densities())
    assert np.array_equal(sim.positions(), again.positions())
