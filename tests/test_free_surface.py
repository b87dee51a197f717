"""`tension="bulk"`: no tension at a free surface (rust/free_surface.rs;
docs/validation/walls.md). The Lobovsky impact with it is in
test_lobovsky.py; here the rule's bookkeeping on a collapsing column."""

import numpy as np

import sphflow
from sphflow.scenarios import dam_break

RHO0 = 1000.0


def test_a_collapsing_column_s_surface_holds_no_tension_and_resumes_bit_for_bit(tmp_path):
    # The front and the top of a collapsing column stretch: under the plain
    # equation of state some of their particles fall below rho0 (tension);
    # under tension = "bulk" those at the surface sit at rho0 (p = 0) at each
    # step's end, and a checkpoint goes on bit for bit.
    scene = dam_break(dx=0.1)
    plain = scene.simulation(threads=1)
    plain.step(450)
    fluid = plain.kinds() == 0
    assert (plain.densities()[fluid] < RHO0).any()
    sim = scene.simulation(threads=1, tension="bulk")
    sim.step(200)
    path = sim.save(tmp_path / "state.npz")
    sim.step(250)
    rho = sim.densities()[fluid]
    assert (rho == RHO0).any(), "no surface particle was raised to rho0"
    assert (rho < RHO0).sum() < (plain.densities()[fluid] < RHO0).sum()
    again = sphflow.Simulation.load(path)
    again.step(250)
    assert np.array_equal(sim.positions(), again.positions())
    assert np.array_equal(sim.densities(), again.densities())
