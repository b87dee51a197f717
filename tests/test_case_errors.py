"""Case.errors of the cases with a reference besides the dam break: what a
sweep charts for them, from the probes their runs sample (see each case's
validation module for the reference)."""

from __future__ import annotations

import numpy as np
import pytest

from sphflow import run
from sphflow.io import open_run
from sphflow.scenarios import REGISTRY
from sphflow.scenarios.channel import profile_error
from sphflow.scenarios.still_tank import pressure_profile_error
from sphflow.scenarios.taylor_green import T_END, decay


def _run(name, tmp_path, t_end, n_frames=2, **kw):
    case = REGISTRY[name]
    scene = case.builder(**kw)
    summary = run(scene, tmp_path, t_end, n_frames=n_frames, progress=False, picture=False, probes=case.probes(scene))
    return case, scene, summary


@pytest.mark.slow
def test_taylor_green_error_is_the_validations_decay_rate_error(tmp_path):
    """Ten frames to T_END sample the kinetic energy where decay() does: the
    same fitted rate, bit for bit, so a sweep's error is the report's."""
    case, scene, summary = _run("taylor-green", tmp_path, T_END, n_frames=10, n=12)
    _, _, rate, exact = decay(12)
    assert summary["decay"]["rate"] == rate
    assert case.errors(summary) == {"decay_rate": abs(rate - exact) / abs(exact)}


def test_still_tank_errors_are_the_hydrostatic_profile_and_the_rest(tmp_path):
    case, scene, summary = _run("still-tank", tmp_path, 0.2, dx=0.05)
    errors = case.errors(summary)
    last = open_run(tmp_path).state(2)
    fluid = last.kinds == 0
    expected, _ = pressure_profile_error(scene, last.positions[fluid], last.pressures[fluid])
    assert errors["pressure_profile"] == pytest.approx(expected, rel=1e-12)
    # The report's bound is 1% at dx = 0.02 m after settling; 10 layers
    # (dx = 0.05 m) 0.2 s after the start are within twice that.
    assert errors["pressure_profile"] < 0.02
    # At rest: the kinetic energy is a tiny fraction of the potential energy M g H / 2.
    assert 0 <= errors["kinetic_energy"] < 1e-4


@pytest.mark.parametrize("name", ["poiseuille", "couette"])
def test_channel_error_is_the_profile_against_the_series(name, tmp_path):
    case, scene, summary = _run(name, tmp_path, 0.2, dx=1e-4)
    error = case.errors(summary)["profile"]
    last = open_run(tmp_path).state(2)
    fluid = last.kinds == 0
    assert error == pytest.approx(profile_error(scene, name, 0.2, last.positions[fluid], last.velocities[fluid, 0]), rel=1e-12)
    # Morris et al.'s start-up series at tau = 0.2 with 10 particles across:
    # the report asks 2% of u_ref at 40 across; 10 across are within 5%.
    assert 0 < error < 0.05
    assert np.isfinite(summary["profile"]["tau"]) and summary["profile"]["tau"] == pytest.approx(0.2)
