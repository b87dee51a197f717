"""Property tests of the Python API's input checks (hypothesis): random
shapes, dtypes and values for the arrays of ``Simulation``, its settings,
and the arguments of ``step``, ``advance_to`` and ``run``. Each call either
works or raises ValueError/TypeError naming what was wrong (a diverging
state may raise DivergenceError); nothing else, never a panic or a hang.

The runs are kept short (a few dozen particles, a bounded number of steps)
and the examples few, so the module takes seconds. HYPOTHESIS_PROFILE=explore
runs many more, with fresh random examples each time."""

from __future__ import annotations

import math
import os
import tempfile
from datetime import timedelta

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from sphflow import DivergenceError, Simulation, SolverConfig, _core, run
from sphflow.config import SETTINGS
from sphflow.scenarios import Scene

# A fixed seed in CI (a failure reproduces); `explore` for new examples. The
# deadline is per example: each takes well under a second; a slow one is
# printed by hypothesis with its inputs.
settings.register_profile("ci", max_examples=40, deadline=timedelta(seconds=10), derandomize=True, database=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("explore", max_examples=2000, deadline=timedelta(seconds=10), database=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

SPACING = 0.05
#: Steps an example may take at most: stepping is bounded, so a slow (valid)
#: input costs a fraction of a second, and only a loop that never ends hangs.
MAX_STEPS = 30


def block(n: int = 6) -> dict:
    """n x n fluid particles at rest in the middle of a 1 m box, no gravity."""
    g = (np.arange(n) + 0.5) * SPACING + 0.35
    x = np.array([(a, b) for b in g for a in g])
    m = len(x)
    return dict(positions=x, velocities=np.zeros_like(x), masses=np.full(m, 1000.0 * SPACING**2), densities=np.full(m, 1000.0),
                kinds=np.zeros(m, dtype=np.int64))


def config(**options) -> SolverConfig:
    base = dict(spacing=SPACING, h=1.3 * SPACING, c0=10.0, domain_lo=(0.0, 0.0), domain_hi=(1.0, 1.0), gravity=(0.0, 0.0), threads=1)
    return SolverConfig(**{**base, **options})


def names(err: BaseException, *what: str) -> bool:
    """Whether the message names one of ``what`` (a setting's name or its
    first word: "domain" for domain_lo)."""
    text = str(err)
    return any(w in text or w.split("_")[0] in text for w in what)


# Values of every sort: the numbers that break naive code first.
weird_floats = st.sampled_from([0.0, -0.0, -1.0, 1e-300, 5e-324, 1e300, 1.7e308, math.inf, -math.inf, math.nan, 1e-12, 1e12])
numbers = st.one_of(weird_floats, st.floats(allow_nan=True, allow_infinity=True), st.integers(-2**70, 2**70))
anything = st.one_of(numbers, st.booleans(), st.none(), st.text(max_size=4), st.lists(numbers, max_size=4).map(tuple))
dtypes = st.sampled_from([np.float64, np.float32, np.int64, np.int8, np.uint8, np.bool_, np.complex128, np.str_, object])


@st.composite
def arrays(draw):
    """Any array: any dtype, 0 to 3 dimensions, up to 40 rows."""
    dtype = draw(dtypes)
    shape = draw(hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=40).filter(lambda s: math.prod(s) <= 400))
    if dtype in (np.str_, object):
        return np.full(shape, "x", dtype=dtype)
    values = draw(hnp.arrays(np.float64, shape, elements=st.one_of(weird_floats, st.floats(-2.0, 2.0))))
    with np.errstate(all="ignore"):
        return values.astype(dtype)


ARRAY_NAMES = ("positions", "velocities", "masses", "densities", "kinds")


@given(name=st.sampled_from(ARRAY_NAMES), value=arrays())
def test_any_array_builds_or_is_refused_by_name(name, value):
    kw = block()
    kw[name] = value
    try:
        sim = Simulation(**kw, config=config())
    except (ValueError, TypeError) as err:
        assert names(err, name), err
        return
    # Accepted: then it is a state the core can step (or that diverges).
    try:
        sim.step(2)
    except DivergenceError:
        pass


@given(name=st.sampled_from([s.name for s in SETTINGS]), value=anything)
def test_any_setting_value_is_taken_or_refused_by_name(name, value):
    try:
        cfg = config().with_options(**{name: value})
    except (ValueError, TypeError) as err:
        # A value that clashes with another setting may name that one too.
        assert names(err, name, "spacing", "cfl", "delta", "h"), err
        return
    assert getattr(cfg, name) is not None or value is None


# Physical nonsense that is not a type error: the state and settings an
# impatient user might give. The run is bounded; nothing may loop for ever.
perturbed = st.fixed_dictionaries({
    "h": st.one_of(st.none(), weird_floats, st.floats(0.05, 5.0)),
    "c0": st.one_of(st.none(), weird_floats, st.floats(0.1, 1e6)),
    "gamma": st.one_of(st.none(), st.sampled_from([1.0, 7.0, 50.0, 2000.0, 1e6])),
    "fixed_dt": st.one_of(st.none(), weird_floats),
    "cfl": st.one_of(st.none(), st.sampled_from([1e-9, 0.3, 2.0, 100.0])),
    "shifting": st.one_of(st.none(), st.sampled_from([0.0, 1.0, 1e6])),
})


@st.composite
def states(draw):
    """A block with some rows changed: speeds up to overflow, densities off
    the rest value, particles piled onto one point, masses tiny or huge."""
    kw = block()
    n = len(kw["masses"])
    rows = draw(st.lists(st.integers(0, n - 1), min_size=0, max_size=n, unique=True))
    what = draw(st.sampled_from(["velocities", "densities", "masses", "pile", "positions"]))
    value = draw(weird_floats | st.floats(-1e3, 1e3))
    if what == "velocities":
        kw["velocities"][rows] = value
    elif what == "densities":
        kw["densities"][rows] = 1000.0 * value
    elif what == "masses":
        kw["masses"][rows] = value
    elif what == "pile":
        kw["positions"][rows] = kw["positions"][0] + 1e-9 * draw(st.floats(0.0, 1e6)) * np.arange(len(rows))[:, None]
    else:
        kw["positions"][rows] = value
    return kw, what


@given(state=states(), options=perturbed, how=st.sampled_from(["step", "advance_to"]),
       t_end=st.one_of(weird_floats, st.floats(0.0, 10.0)))
def test_nonsense_states_and_settings_run_bounded_or_are_refused(state, options, how, t_end):
    kw, what = state
    options = {k: v for k, v in options.items() if v is not None}
    try:
        sim = Simulation(**kw, config=config(**options))
    except (ValueError, TypeError) as err:
        assert names(err, what, *options, "positions", "spacing", "domain"), err
        return
    except DivergenceError:
        return
    try:
        if how == "step":
            sim.step(MAX_STEPS)
        else:
            sim.advance_to(t_end, max_steps=MAX_STEPS)
    except (ValueError, TypeError) as err:
        assert names(err, "t_end", "fixed_dt", "time step"), err
        return
    except DivergenceError:
        return
    assert sim.n_steps <= MAX_STEPS
    # Every step advances the time: a step that does not would repeat for
    # ever in a call without max_steps (the hang this test was written for).
    assert sim.time > 0 or (how == "advance_to" and t_end == 0), (sim.time, sim.n_steps)


def _inputs_that_looped_for_ever():
    """(name, arrays, settings, the error's start): each once made
    ``advance_to`` loop without end, because its time step was zero or below
    the resolution of the time."""
    def fast(speed):
        kw = block()
        kw["velocities"][7] = speed
        return kw

    dense = block()
    dense["densities"][:] = 1299.0
    return [
        # |v|^2 overflows: the speed was infinite and the adaptive step zero.
        ("speed overflows", fast(1e300), {}, ValueError, "velocities: row 7 is not finite or its magnitude overflows"),
        # Finite speed, a step of ~1e-151 s: far below the resolution of t = 0.01 s.
        ("speed 1e150", fast(1e150), {}, ValueError, "time step: the adaptive step"),
        # The Tait sound speed c0 (rho/rho0)^((gamma-1)/2) overflows: a zero step.
        ("gamma 2000", dense, {"gamma": 2000.0}, ValueError, "time step: the adaptive step 0.000e0 s"),
        ("c0 1e300", block(), {"c0": 1e300}, ValueError, "time step: the adaptive step"),
        ("fixed_dt 1e-300", block(), {"fixed_dt": 1e-300}, ValueError, "fixed_dt: 1.000e-300 s is below the floating-point resolution"),
    ]


@pytest.mark.parametrize("name, kw, options, error, start", _inputs_that_looped_for_ever(), ids=[c[0] for c in _inputs_that_looped_for_ever()])
def test_inputs_that_looped_for_ever_are_refused(name, kw, options, error, start):
    with pytest.raises(error) as info:
        sim = Simulation(**kw, config=config(**options))
        sim.advance_to(0.01)
    assert str(info.value).startswith(start), info.value


counts = st.one_of(st.integers(-5, 5), st.sampled_from([2**64, 2**100, -2**70]), st.floats(allow_nan=True), st.booleans(),
                   st.text(max_size=3), st.none())


@given(n=counts)
def test_step_takes_a_whole_number_or_names_n(n):
    sim = Simulation(**block(), config=config())
    try:
        sim.step() if n is None else sim.step(n)
    except (ValueError, TypeError) as err:
        assert str(err).startswith("n: "), err
        return
    assert isinstance(n, int) and not isinstance(n, bool) and 0 <= n <= 5 or n is None
    assert sim.n_steps == (1 if n is None else n)


@given(t_end=anything, max_steps=counts)
def test_advance_to_takes_a_time_and_a_count_or_names_them(t_end, max_steps):
    sim = Simulation(**block(), config=config())
    sim.step(1)
    try:
        sim.advance_to(t_end, max_steps=max_steps)
    except (ValueError, TypeError) as err:
        assert names(err, "t_end", "max_steps"), err
        return
    assert sim.time <= float(t_end) or sim.time == pytest.approx(float(t_end))


@settings(max_examples=15)
@given(t_end=st.one_of(st.sampled_from([2e-3, 0.0, -1.0, math.nan, math.inf]), st.text(max_size=2)),
       n_frames=st.one_of(st.integers(-2, 3), st.floats(0.0, 3.0), st.text(max_size=2)),
       samples_per_frame=st.one_of(st.integers(-1, 3), st.sampled_from([2.5, "4", None])),
       frame_dt=st.one_of(st.none(), st.sampled_from([1e-3, 0.0, -1.0, math.nan, 10.0])),
       checkpoint_every=st.one_of(st.none(), st.sampled_from([1e-3, 0.0, -1.0, math.inf, "1"])))
def test_run_arguments_work_or_are_named_before_anything_is_written(t_end, n_frames, samples_per_frame, frame_dt, checkpoint_every):
    kw = block()
    scene = Scene("block", kw["positions"], kw["velocities"], kw["masses"], kw["densities"], kw["kinds"].astype(np.uint8), config())
    args = dict(n_frames=n_frames, samples_per_frame=samples_per_frame, frame_dt=frame_dt, checkpoint_every=checkpoint_every)
    with tempfile.TemporaryDirectory() as tmp:
        try:
            summary = run(scene, tmp, t_end, progress=False, picture=False, **args)
        except (ValueError, TypeError) as err:
            assert names(err, "t_end", *args), err
            assert not os.listdir(tmp), "refused before writing"
            return
        assert summary["status"] == "completed" and summary["t_end"] == t_end


def test_the_core_refuses_a_non_array_by_name():
    """The bindings' own conversion errors name the argument too."""
    kw = block()
    cfg = config().core_kwargs()
    with pytest.raises(TypeError, match="positions"):
        _core.Simulation("not an array", kw["velocities"], kw["masses"], kw["densities"], kw["kinds"], **cfg)
