"""Results do not depend on the number of threads (pairs evaluated once, in a
fixed stripe schedule: rust/stripes.rs)."""

import numpy as np

from sphflow.scenarios import dam_break


def test_dam_break_is_identical_on_one_and_two_threads():
    scene = dam_break(dx=0.04)
    states = []
    for threads in (1, 2):
        sim = scene.simulation(threads=threads)
        sim.step(300)
        states.append((sim.positions(), sim.velocities(), sim.densities(), sim.time))
    (x1, v1, r1, t1), (x2, v2, r2, t2) = states
    assert t1 == t2
    np.testing.assert_array_equal(x1, x2)
    np.testing.assert_array_equal(v1, v2)
    np.testing.assert_array_equal(r1, r2)
    # The run did move: the test would not pass trivially.
    assert np.abs(v1).max() > 0.5
