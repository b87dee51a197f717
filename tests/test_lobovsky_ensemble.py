"""The Lobovský ensemble: its members (the scene perturbed far below the
resolution) and its statistics against the experiment's ensemble."""

import numpy as np
import pytest

from sphflow.scenarios import lobovsky
from sphflow.scenarios.lobovsky.ensemble import JITTER, statistics
from sphflow.scenarios.lobovsky.reference import peak_pressures, sensor2_band
from sphflow.state import FLUID


def test_a_member_moves_only_the_fluid_and_by_less_than_its_amplitude():
    scene = lobovsky(dx=0.01)
    member = scene.perturbed(JITTER, seed=3)
    fluid = scene.kinds == FLUID
    shift = np.abs(member.positions - scene.positions)
    assert np.array_equal(member.positions[~fluid], scene.positions[~fluid])
    assert shift[fluid].max() <= JITTER * scene.config.spacing and shift[fluid].min() >= 0.0
    # Every fluid particle moves (uniform offsets are almost never exactly 0).
    assert np.count_nonzero(shift[fluid].max(axis=1)) == np.count_nonzero(fluid)
    assert np.array_equal(member.positions, scene.perturbed(JITTER, seed=3).positions)
    assert not np.array_equal(member.positions, scene.perturbed(JITTER, seed=4).positions)
    assert member.params["perturbation"] == {"amplitude": JITTER, "seed": 3}
    # The scene it came from is untouched.
    assert "perturbation" not in scene.params


@pytest.mark.parametrize("amplitude", [-0.01, 0.5, float("nan")])
def test_an_amplitude_outside_a_cell_is_refused_by_name(amplitude):
    with pytest.raises(ValueError, match="amplitude"):
        lobovsky(dx=0.01).perturbed(amplitude, seed=0)


@pytest.mark.parametrize("seed", [-1, 1.5, True])
def test_a_seed_that_is_no_whole_number_is_refused_by_name(seed):
    with pytest.raises(ValueError, match="seed"):
        lobovsky(dx=0.01).perturbed(JITTER, seed=seed)


def _member(peaks, sensor2, arrival=0.01, lowest=-0.2, share=0.5):
    """A comparison and a record as compare() and record() give them: sensor
    2's pressure the function ``sensor2`` of T, the others zero."""
    T = np.linspace(0.0, 7.0, 3001)
    p = np.zeros((len(T), 4))
    p[:, 1] = sensor2(T)
    comparison = {"peaks": {s: {"value": v} for s, v in zip((1, 2, 3), peaks)}, "arrival": {"error": arrival},
                  "min_pressure": lowest, "band_fraction": share}
    return comparison, {"T": T, "p": p}


def test_the_statistics_are_the_members_percentiles_against_the_experiment_s():
    Tb, _, median, _ = sensor2_band()
    on_median = lambda T: np.interp(T, Tb, median)  # noqa: E731
    members = [_member((v, 2.0 * v, 0.5 * v), on_median, arrival=0.01 * v, lowest=-v) for v in (1.0, 2.0, 3.0, 4.0, 5.0)]
    stats = statistics(*zip(*members))
    assert stats["n"] == 5
    assert stats["peaks"][1]["median"] == pytest.approx(3.0) and stats["peaks"][2]["median"] == pytest.approx(6.0)
    # np.percentile's linear rule: 2.5% of the way from the first to the fifth of five.
    assert stats["peaks"][1]["p2.5"] == pytest.approx(1.1) and stats["peaks"][1]["p97.5"] == pytest.approx(4.9)
    assert stats["peaks"][3]["experiment"] == {k: peak_pressures()[3][k] for k in ("median", "p2.5", "p97.5")}
    assert stats["arrival_error"] == pytest.approx(0.03) and stats["lowest"] == -5.0 and stats["lowest_median"] == -3.0
    # Every member on the experiment's median: the members' median is inside the band throughout.
    assert stats["band_fraction_of_median"] == pytest.approx(1.0)


def test_members_off_the_band_on_either_side_have_a_median_inside_it():
    """The band share is of the members' median, not of each member: two
    members far above and below and one on the median give a median on it;
    two far above (5 rho g H, beyond the band's widest) one above it."""
    Tb, _, median, _ = sensor2_band()
    on = lambda T: np.interp(T, Tb, median)  # noqa: E731
    members = [_member((3.0, 2.0, 1.5), lambda T, d=d: on(T) + d) for d in (-1.0, 0.0, 1.0)]
    assert statistics(*zip(*members))["band_fraction_of_median"] == pytest.approx(1.0)
    above = [_member((3.0, 2.0, 1.5), lambda T, d=d: on(T) + d) for d in (5.0, 5.0, 0.0)]
    assert statistics(*zip(*above))["band_fraction_of_median"] == pytest.approx(0.0)


def test_an_empty_ensemble_is_refused():
    with pytest.raises(ValueError, match="member"):
        statistics([], [])
