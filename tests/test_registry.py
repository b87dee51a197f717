"""The registry of cases and the command line derived from it: every case
runs from the CLI, its options are its builder's parameters with units and
defaults, and the dam break compares its front only where the data fits."""

import inspect
import json
import subprocess
import sys
import warnings

import pytest

from sphflow.cli import _parser
from sphflow.scenarios import REGISTRY, dam_break
from sphflow.scenarios.case import MEMBER_PARAMETERS, builder_parameters, docstring_args
from sphflow.scenarios.dam_break.front import SurgeFrontProbe
from sphflow.scenarios.dam_break.reference import front_reference_for

SPHFLOW = [sys.executable, "-m", "sphflow.cli"]

#: The coarsest resolution each case builds at: a few steps take well under a second.
TINY = {
    "still-tank": ["--dx", "0.1"],
    "free-fall": ["--dx", "0.1"],
    "poiseuille": ["--dx", "1e-4"],
    "couette": ["--dx", "1e-4"],
    "taylor-green": ["--n", "12"],
    "dam-break": ["--dx", "0.1"],
    "dam-break-obstacle": ["--dx", "0.02"],
    "sloshing": ["--dx", "0.02"],
    "spheric-test2": ["--dx", "0.08"],
    "mesh-obstacle": ["--dx", "0.05"],
    "lobovsky": ["--dx", "0.01"],
}


def sphflow(*args):
    return subprocess.run([*SPHFLOW, *args], capture_output=True, text=True, timeout=300)


def builder_keywords(builder):
    return {p.name for p in inspect.signature(builder).parameters.values() if p.kind is not inspect.Parameter.VAR_KEYWORD}


def run_subparser(name):
    run_action = next(a for a in _parser()._actions if getattr(a, "choices", None) and "run" in a.choices)
    scenes = next(a for a in run_action.choices["run"]._actions if getattr(a, "choices", None) and name in a.choices)
    return scenes.choices[name]


def test_the_registry_holds_the_cases():
    assert set(REGISTRY) == {"dam-break", "still-tank", "free-fall", "poiseuille", "couette", "taylor-green", "lobovsky",
                             "dam-break-obstacle", "sloshing", "spheric-test2", "mesh-obstacle"}
    assert set(TINY) == set(REGISTRY), "give every case a tiny resolution here"


@pytest.mark.parametrize("name", list(REGISTRY))
def test_every_case_runs_from_the_command_line(name, tmp_path):
    out = tmp_path / name
    done = sphflow("run", name, *TINY[name], "--t-end", "0.002", "--frames", "1", "--no-progress", "--no-picture", "--out", str(out))
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["n_steps"] > 0
    assert summary["t_end"] == pytest.approx(0.002)
    for output in REGISTRY[name].outputs:
        assert (out / output).exists(), output


@pytest.mark.parametrize("name", list(REGISTRY))
def test_every_builder_parameter_has_a_unit_and_a_text(name):
    case = REGISTRY[name]
    params = case.parameters()
    assert [p.name for p in params] == [p for p in inspect.signature(case.builder).parameters if p != "solver_options"]
    for p in params:
        assert p.unit and f"[{p.unit}]" in p.doc, p.name
        assert len(p.doc) > len(p.unit) + 3, p.name
        assert p.default is not None or "default" in p.doc, p.name


@pytest.mark.parametrize("name", list(REGISTRY))
def test_cli_options_are_the_builder_parameters(name):
    sub = run_subparser(name)
    case_dests = {a.dest[len("case."):] for a in sub._actions if a.dest.startswith("case.")}
    # The builder's keywords, and an ensemble member's, which no builder names itself.
    member = {p.name for p in MEMBER_PARAMETERS}
    assert not member & builder_keywords(REGISTRY[name].builder)
    assert case_dests == builder_keywords(REGISTRY[name].builder) | member
    flags = {flag for a in sub._actions for flag in a.option_strings}
    for keyword in builder_keywords(REGISTRY[name].builder) | member:
        assert "--" + keyword.replace("_", "-") in flags
    for common in ("--t-end", "--frames", "--threads", "--out", "--no-progress", "--no-picture", "--cv", "--box",
                   "--kernel", "--alpha", "--cfl", "--fixed-dt"):
        assert common in flags, common


@pytest.mark.parametrize("name", list(REGISTRY))
def test_run_help_shows_units_defaults_and_choices(name):
    done = sphflow("run", name, "--help")
    assert done.returncode == 0, done.stderr
    text = " ".join(done.stdout.split())
    case = REGISTRY[name]
    assert f"(default {case.t_end:g})" in text
    for p in case.parameters():
        help_text = " ".join(p.help().replace("%%", "%").split())
        assert help_text in text, p.name
        assert f"[{p.unit}]" in help_text
        if p.default is not None:
            assert "(default " in help_text
        if p.choices:
            assert "{" + ",".join(str(c) for c in p.choices) + "}" in text


def test_every_help_string_states_its_default():
    for name in REGISTRY:
        for action in run_subparser(name)._actions:
            if action.option_strings and action.dest != "help":
                assert "default" in (action.help or ""), f"{name}: {action.option_strings[0]}"


def test_scenes_lists_every_case_on_one_line():
    done = sphflow("scenes")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert len(lines) == len(REGISTRY)
    for line, case in zip(lines, REGISTRY.values()):
        assert line.split()[0] == case.name and case.summary in line


def test_a_builder_parameter_without_a_unit_or_an_entry_is_refused():
    def documented(*, dx: float = 0.1, width: float = 1.0):
        """A scene.

        Args:
            dx: particle spacing [m].
            width: column width, no unit given.
        """

    def undocumented(*, dx: float = 0.1, depth: float = 1.0):
        """A scene.

        Args:
            dx: particle spacing [m].
        """

    def positional(dx: float = 0.1):
        """Args:
            dx: particle spacing [m].
        """

    with pytest.raises(TypeError, match="'width' gives no unit"):
        builder_parameters(documented)
    with pytest.raises(TypeError, match="'depth' has no entry"):
        builder_parameters(undocumented)
    with pytest.raises(TypeError, match="keyword-only"):
        builder_parameters(positional)


def test_docstring_entries_join_their_continuation_lines():
    entries = docstring_args("""Title.

    Args:
        a: first [m],
            continued.
        b: second [-].

    Returns nothing.
    """)
    assert entries == {"a": "first [m], continued.", "b": "second [-]."}


def test_builders_take_keywords_only():
    with pytest.raises(TypeError):
        dam_break(0.05)


def test_front_reference_only_for_the_shape_of_the_data():
    assert front_reference_for(2.0)[0] == 2.0
    assert front_reference_for(2.0 * 1.04) is not None
    assert front_reference_for(2.0 * 1.06) is None
    assert front_reference_for(1.0) is None
    # The default column at dx = 0.03 m rounds to 33 x 67 spacings (n^2 = 2.03): still Martin & Moyce's shape.
    with pytest.warns(UserWarning, match="not a multiple of dx"):
        rounded = dam_break(dx=0.03)
    assert SurgeFrontProbe(rounded).no_comparison_reason() is None
    probe = SurgeFrontProbe(dam_break(dx=0.1, width=0.5, height=0.5))
    assert probe.no_comparison_reason() is not None and "n^2 = height / width = 1" in probe.no_comparison_reason()
    with pytest.raises(ValueError, match="no front comparison"):
        probe.deviations()


def test_a_square_column_writes_its_front_but_no_deviation(tmp_path):
    out = tmp_path / "square"
    done = sphflow("run", "dam-break", "--dx", "0.05", "--width", "0.5", "--height", "0.5", "--t-end", "0.05", "--frames", "2",
                   "--no-progress", "--no-picture", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert "surge front vs Martin & Moyce" not in done.stderr
    assert "no front comparison" in done.stderr and "n^2 = height / width = 1" in done.stderr
    front = json.loads((out / "summary.json").read_text())["front"]
    assert "shifted" not in front and "unshifted" not in front
    assert front["n2"] == pytest.approx(1.0) and "no front comparison" in front["no_comparison"]
    assert (out / "front.csv").exists() and (out / "front.png").stat().st_size > 10_000


def test_the_default_column_compares_its_front(tmp_path):
    out = tmp_path / "default"
    done = sphflow("run", "dam-break", "--dx", "0.1", "--t-end", "0.05", "--frames", "1", "--no-progress", "--no-picture",
                   "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert "surge front vs Martin & Moyce (n^2 = 2" in done.stderr
    front = json.loads((out / "summary.json").read_text())["front"]
    assert front["n2"] == pytest.approx(2.0) and "shifted" in front


#: Model settings a builder derives from its own parameters (a channel's and
#: the vortex's viscosity from nu and the Reynolds number), not defaults.
DERIVED = {"poiseuille": {"viscosity"}, "couette": {"viscosity"}, "taylor-green": {"viscosity"}}


def tiny_keywords(name):
    flags = TINY[name]
    return {flag[2:].replace("-", "_"): float(value) if "." in value or "e" in value else int(value)
            for flag, value in zip(flags[::2], flags[1::2])}


@pytest.mark.parametrize("name", list(REGISTRY))
def test_a_case_runs_the_core_s_model_settings_but_for_the_defaults_it_declares(name):
    from sphflow.config import SETTINGS
    from sphflow.scenes.builder import SceneWarning

    case = REGISTRY[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)  # the tiny sizes are coarse on purpose
        config = case.builder(**tiny_keywords(name)).config
    for s in SETTINGS:
        if s.group != "model" or s.name in DERIVED.get(name, ()):
            continue
        expected = case.solver_defaults.get(s.name, s.default)
        if expected is not None:
            assert getattr(config, s.name) == pytest.approx(expected) if isinstance(expected, float) else getattr(config, s.name) == expected, \
                f"{name}: {s.name} is {getattr(config, s.name)!r}; declare it in the case's solver_defaults"


def test_the_help_shows_a_case_s_own_solver_defaults_and_the_core_s():
    done = sphflow("run", "lobovsky", "--help")
    text = " ".join(done.stdout.split())
    assert "default 'mdbc' (this case's; the core's is 'dbc')" in text
    assert "default 0.0 (this case's; the core's is 0.1)" in text
    plain = " ".join(sphflow("run", "dam-break", "--help").stdout.split())
    assert "this case's" not in plain and "default 'dbc'" in plain


def test_a_channel_refuses_a_viscosity_naming_its_nu():
    from sphflow.scenarios import poiseuille

    with pytest.raises(ValueError, match="viscosity.*nu"):
        poiseuille(dx=1e-4, viscosity=1e-5)


def test_an_ensemble_member_of_any_case_runs_from_the_command_line(tmp_path):
    """--perturb and --seed make the run one member of an ensemble: the
    summary's params say which, and the same seed gives the same particles."""
    out = tmp_path / "member"
    done = sphflow("run", "still-tank", "--dx", "0.1", "--perturb", "0.01", "--seed", "2", "--t-end", "0.002", "--frames", "1",
                   "--no-progress", "--no-picture", "--out", str(out))
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["params"]["perturbation"] == {"amplitude": 0.01, "seed": 2}
    case = REGISTRY["still-tank"]
    built, member = case.build(dx=0.1), case.build(dx=0.1, perturb=0.01, seed=2)
    moved = abs(member.positions - built.positions).max(axis=1)
    assert (moved[built.kinds == 0] > 0).all() and (moved[built.kinds != 0] == 0).all()
    assert (case.build(dx=0.1, perturb=0.01, seed=2).positions == member.positions).all()


@pytest.mark.parametrize("flags, named", [(["--perturb", "0.5"], "perturb"), (["--perturb", "-0.1"], "perturb"),
                                          (["--seed", "3"], "seed"), (["--perturb", "0.01", "--seed", "-1"], "seed")])
def test_a_bad_ensemble_member_is_one_line_naming_the_option(flags, named, tmp_path):
    done = sphflow("run", "still-tank", "--dx", "0.1", *flags, "--t-end", "0.002", "--no-progress", "--out", str(tmp_path / "r"))
    assert done.returncode != 0
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and named in lines[0] and "Traceback" not in done.stderr, done.stderr


def test_a_sweep_varies_the_ensemble_member():
    from sphflow.studies.points import parse_param

    case = REGISTRY["lobovsky"]
    assert parse_param(case, "seed=0,1,2") == ("seed", [0, 1, 2])
    assert parse_param(case, "perturb=0.01") == ("perturb", [0.01])
