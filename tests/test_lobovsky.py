"""The Lobovský et al. (2014) dam break at CI size (H/dx = 30, up to the
first impact, T = 3.2): what fits there against the experiment: the
impact's arrival at sensor 1 and the water levels at the four gauges, for
the case's default (its impact scheme) and the core's symmetric scheme,
and what tension at the free surface does to the first-impact peaks over
ensemble members. The peaks, the ringing and sensor 2's band are bounds of
the full report (H/dx >= 60, `sphflow validate`; docs/validation/walls.md)."""

import math

import numpy as np
import pytest

import sphflow
from sphflow.scenarios import REGISTRY, lobovsky
from sphflow.scenarios.lobovsky.observables import compare
from sphflow.scenarios.lobovsky.reference import BREADTH, HEIGHT, SENSOR_HEIGHTS, WIDTH, peak_pressures
from sphflow.scenarios.lobovsky.sensors import gauge_probe, record, sensor_probe
from sphflow.scenarios.lobovsky.validation import RINGING_MIN, SLAB_ACROSS, SYMMETRIC, run_one, slab_settings
from sphflow.state import ParticleState

DX = 0.01
T_END = 3.2


def _first_impact(**settings):
    """The case at DX up to T_END with ``settings``: scene, record, comparison."""
    scene = lobovsky(dx=DX, **settings)
    rec = record(scene, scene.simulation(), T_END / math.sqrt(scene.params["g"] / HEIGHT))
    return scene, rec, compare(rec)


@pytest.fixture(scope="module")
def impact():
    return _first_impact()


def test_the_scene_is_the_experiment():
    scene = lobovsky(dx=DX)
    assert scene.params["width"] == pytest.approx(0.6) and scene.params["height"] == pytest.approx(0.3)
    assert scene.params["tank_length"] == pytest.approx(1.61)
    assert scene.config.wall_model == "mdbc" and scene.wall_normals is not None
    assert (scene.config.pressure_scheme, scene.config.diffusion, scene.config.alpha, scene.config.tension) == ("riemann", "riemann", 0.0, "bulk")
    assert "lobovsky" in REGISTRY
    assert sorted(peak_pressures()) == [1, 2, 3, 4] and len(SENSOR_HEIGHTS) == 4


def test_the_3d_tank_spans_the_experiment_s_breadth_with_the_instruments_on_its_mid_plane():
    dx = 0.01  # the coarsest spacing of which the tank's and the column's sides are multiples
    flat, deep = lobovsky(dx=dx, tank_height=0.35), lobovsky(dx=dx, tank_height=0.35, dim=3)
    assert deep.dim == 3 and deep.params["tank"][1] == pytest.approx(BREADTH)
    fluid = deep.positions[deep.kinds == 0]
    assert fluid[:, 1].min() == pytest.approx(dx / 2) and fluid[:, 1].max() == pytest.approx(BREADTH - dx / 2)
    assert len(fluid) == (BREADTH / dx) * np.count_nonzero(flat.kinds == 0)
    sensors = sensor_probe(deep)
    assert np.allclose(sensors.points[:, 1], BREADTH / 2) and np.allclose(sensors.points[:, 2], list(SENSOR_HEIGHTS.values()))
    # At rest the gauges read the column in the reservoir (H1) and the dry bed
    # downstream, the same on the 3D mid-plane as in 2D; the sensors are dry.
    at_rest = {s.dim: ParticleState.from_simulation(s.simulation()) for s in (flat, deep)}
    levels = [gauge_probe(s).measure(at_rest[s.dim]) for s in (flat, deep)]
    assert levels[0][0] == pytest.approx(HEIGHT, abs=dx / 4) and np.all(levels[0][1:] < dx)
    assert np.allclose(levels[1], levels[0], atol=dx / 10)
    assert np.all(sensors.measure(at_rest[3]) == 0)
    with pytest.raises(ValueError, match="dim"):
        lobovsky(dx=dx, dim=4)


@pytest.mark.filterwarnings("ignore:tank_width", "ignore:tank_height")  # 1.61 m and 0.45 m round at dx = 0.02
def test_the_report_s_3d_members_are_a_periodic_slab_of_its_breadth_in_spacings():
    dx = 0.02
    slab = lobovsky(dx=dx, **slab_settings(dx))
    assert slab.dim == 3 and slab.config.periodic == (False, True, False)
    assert slab.config.domain_hi[1] - slab.config.domain_lo[1] == pytest.approx(SLAB_ACROSS * dx)
    fluid = slab.positions[slab.kinds == 0]
    assert len(np.unique(np.round(fluid[:, 1] / dx, 6))) == SLAB_ACROSS
    assert np.allclose(sensor_probe(slab).points[:, 1], SLAB_ACROSS * dx / 2)


@pytest.mark.timeout(90)
@pytest.mark.filterwarnings("ignore:tank_width")  # 1.61 m rounds to 1.60 m at dx = 0.02, in 2D and 3D alike
def test_a_periodic_3d_tank_runs_the_2d_flow_until_something_breaks_the_symmetry():
    dx, t_end = 0.02, 0.08  # H/dx = 15: 7 344 particles in 3D; the front has moved 2.5 dx
    breadth = 9 * dx  # the narrowest period the cell grid takes: three kernel supports
    flat = lobovsky(dx=dx, tank_height=0.36)
    slab = lobovsky(dx=dx, tank_height=0.36, dim=3, breadth=breadth, sides="periodic")
    assert slab.config.periodic == (False, True, False)
    assert slab.config.domain_lo[1] == 0.0 and slab.config.domain_hi[1] == pytest.approx(breadth)
    walls = slab.kinds != 0
    # No side walls: every wall particle lies within the period, and none faces across y.
    assert np.all((slab.positions[walls, 1] > 0) & (slab.positions[walls, 1] < breadth))
    assert np.all(slab.wall_normals[walls, 1] == 0)
    runs = {}
    for scene in (flat, slab):
        sim = scene.simulation(threads=1)
        sim.advance_to(t_end)
        fluid = scene.kinds == 0
        runs[scene.dim] = (sim.positions()[fluid], sim.velocities()[fluid],
                           gauge_probe(scene).measure(ParticleState.from_simulation(sim)))
    (pos2, _, level2), (pos3, vel3, level3) = runs[2], runs[3]
    # Nothing varies along y, so nothing moves along it: round-off only, against a flow at metres per second.
    assert np.abs(vel3[:, 1]).max() < 1e-9 * np.abs(vel3).max()
    # The same column collapses: the 3D kernel's sums differ from the 2D one's
    # on the lattice, which moves the front by a small part of a spacing.
    assert pos2[:, 0].max() - dx / 2 > WIDTH + dx  # the column has begun to collapse
    assert pos3[:, 0].max() == pytest.approx(pos2[:, 0].max(), abs=dx / 4)
    assert level3[0] == pytest.approx(level2[0], abs=dx / 10)
    with pytest.raises(ValueError, match="sides"):
        lobovsky(dx=dx, sides="periodic")
    with pytest.raises(ValueError, match="sides"):
        lobovsky(dx=dx, dim=3, sides="open")


@pytest.mark.slow
def test_the_impact_arrives_when_it_did_in_the_experiment(impact):
    scene, rec, c = impact
    # Sensor 1 crossing 0.5 rho g H on the rising edge, the same definition on
    # the measured event. A sensor reads the fluid within the kernel's reach,
    # which the front (u ~ 2 sqrt(g H)) crosses in a time h / H in T: at
    # H/dx = 30 that is 0.05; the 0.03 is the full report's bound
    # (H/dx = 60, h/H = 0.025).
    assert abs(c["arrival"]["error"]) <= scene.params["h"] / HEIGHT, c["arrival"]
    # Sensor 1 is wet (reads non-zero) from the impact on (the mDBC walls let the fluid reach
    # the wall face; DBC's gap left sensor 1 dry).
    after = rec["T"] > c["arrival"]["value"] + 0.05
    assert (rec["p"][after, 0] != 0).mean() > 0.9


@pytest.mark.slow
def test_the_water_levels_follow_the_gauges(impact):
    _, _, c = impact
    # The bound, RMS <= 5% of H, here up to the impact (T <= 3.2).
    for gauge, rms in c["level_rms"].items():
        assert rms <= 0.05, (gauge, rms)


@pytest.fixture(scope="module")
def symmetric_impact():
    return _first_impact(**SYMMETRIC, tension="everywhere")


@pytest.mark.slow
def test_the_core_s_symmetric_scheme_on_mdbc_walls_brings_the_impact_in_time(symmetric_impact):
    # The core's pressure term, delta-SPH and alpha = 0.1 on mDBC walls: the
    # surge reaches sensor 1 when it did in the experiment, within h / H as
    # for the default above, and the gauges are within 5% of H up to the impact.
    scene, _, c = symmetric_impact
    assert abs(c["arrival"]["error"]) <= scene.params["h"] / HEIGHT, c["arrival"]
    for gauge, rms in c["level_rms"].items():
        assert rms <= 0.05, (gauge, rms)


def test_a_diverging_variant_gives_its_record_so_far_and_a_failing_row():
    """A variant that diverges (here a density window, 0.995-1.006, that
    the collapsing column leaves within a few hundred steps) is a result of the full report, not an abort
    of the validation: its record up to the divergence, and a "time
    reached" row below the planned end that fails, with the error's message."""
    from sphflow.scenarios.lobovsky.validation import _rows

    r = run_one(DX, T_END, {"density_window": (0.995, 1.006)}, threads=1)
    assert "diverged" in r["rec"]["diverged"] and len(r["rec"]["T"]) >= 1
    rows = _rows("narrow window", r, "H/dx = 30", {"run"}, 0.05, T_END)
    reached, = [row for row in rows if row.metric.startswith("time reached")]
    assert reached.value < T_END and not reached.passed and "diverged" in reached.details["note"]




def _members(out, variants, seeds):
    """Ensemble members (the scene perturbed by JITTER spacings) at DX up to
    T_END, each variant's {name: settings} at each seed: one task each on
    the sweep engine, as many side by side as there are cores. Their
    comparisons, per variant."""
    from sphflow.studies.calls import Call
    from sphflow.validation.tasks import run_tasks

    calls = [Call(run_one, {"dx": DX, "T_end": T_END, "settings": settings, "seed": seed}, f"{name}, member {seed}")
             for name, settings in variants.items() for seed in seeds]
    done = iter(r["cmp"] for r in run_tasks("members", out, calls))
    return {name: [next(done) for _ in seeds] for name in variants}


@pytest.mark.slow
@pytest.mark.timeout(180)
def test_tension_at_the_free_surface_lifts_sensor_3_s_peak_above_the_band_and_rings(tmp_path):
    """The thin sheet that the surge throws up the wall goes into tension
    under the continuity equation and drags itself back, ringing; under the
    default's `tension="bulk"` its particles (support cut by the surface)
    hold none. A first-impact peak is one draw of a distribution (a member
    displaced by 1% of a spacing reads sensor 1 anywhere in 3.3-5.8 rho g H
    at this size: docs/validation/walls.md), so the test compares members
    (seeds 0 and 1). With tension everywhere they read sensor 3 above the
    experiment's 95% band of peaks (1.73 and 1.75 against its 1.69; 1.59-2.00
    over six members) and ring below -2 rho g H (-4.3 and -4.0; -3.0 to -4.4
    over six); the default's read sensor 3 lower (1.61 and 1.65) and stay
    above the issue's -0.5 rho g H (-0.12 and -0.11; -0.43 to -0.07 over
    twelve members)."""
    members = _members(tmp_path, {"tension everywhere": {"tension": "everywhere"}, "default": {}}, seeds=(0, 1))
    tension, default = members["tension everywhere"], members["default"]
    for c in tension:
        assert c["peaks"][3]["value"] > c["peaks"][3]["p97.5"], c["peaks"][3]
        assert c["min_pressure"] < -2.0, c["min_pressure"]
    for c in default:
        assert c["peaks"][3]["value"] < min(t["peaks"][3]["value"] for t in tension), c["peaks"][3]
        assert c["min_pressure"] > max(t["min_pressure"] for t in tension), c["min_pressure"]
        assert c["min_pressure"] >= RINGING_MIN, c["min_pressure"]
