"""TOML scene files: every example parses, builds its registry twin and runs;
bad files fail in one line naming the file, the key and the value."""

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from sphflow import WALL as WALL_KIND
from sphflow.cli import main
from sphflow.scenarios import REGISTRY
from sphflow.scenes.scene_file import load_scene_file

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCENE_FILES = sorted(EXAMPLES.glob("*.toml"))

#: Examples that describe a registry case's scene.
TWINS = {"dam_break_obstacle.toml": "dam-break-obstacle", "sloshing.toml": "sloshing", "spheric_test2.toml": "spheric-test2",
         "mesh_obstacle.toml": "mesh-obstacle", "dam_break.toml": "dam-break", "still_tank.toml": "still-tank",
         "poiseuille.toml": "poiseuille", "couette.toml": "couette"}


def test_there_are_examples():
    assert {p.name for p in SCENE_FILES} >= set(TWINS)


@pytest.mark.parametrize("path", SCENE_FILES, ids=[p.name for p in SCENE_FILES])
def test_example_parses_and_runs_a_few_steps(path):
    spec = load_scene_file(path)
    scene = spec.scene()
    assert scene.n_fluid > 0 and scene.n_wall > 0
    sim = scene.simulation()
    sim.step(3)
    assert sim.n_steps == 3
    assert np.all(np.isfinite(sim.positions())) and np.all(np.isfinite(sim.velocities()))
    assert sim.masses().sum() == scene.masses.sum()
    spec.probes(scene)  # the control volumes build against the scene


@pytest.mark.parametrize("name", sorted(TWINS))
def test_example_is_its_registry_case(name):
    mine = load_scene_file(EXAMPLES / name).scene()
    case = REGISTRY[TWINS[name]].builder()
    np.testing.assert_array_equal(mine.positions, case.positions)
    np.testing.assert_array_equal(mine.densities, case.densities)
    np.testing.assert_array_equal(mine.kinds, case.kinds)
    # Not compared: SPHERIC's case also points its box's edge particles at the
    # edges; the pier's STL stores float32 vertices, which moves its normals by
    # 1e-9 m and breaks ties between equally near faces the other way.
    if name not in ("spheric_test2.toml", "mesh_obstacle.toml"):
        np.testing.assert_array_equal(mine.wall_normals, case.wall_normals)
    assert mine.motions == case.motions
    assert mine.config.alpha == case.config.alpha and mine.config.c0 == case.config.c0


def test_shipped_pier_is_the_generated_mesh():
    from sphflow.scenarios.mesh_obstacle import pier_mesh

    shipped = trimesh.load(EXAMPLES / "pier.stl", force="mesh")
    made = pier_mesh()
    assert shipped.is_watertight
    # STL stores float32 vertices: the same solid to 1e-6 m.
    assert shipped.volume == pytest.approx(made.volume, rel=1e-5)
    np.testing.assert_allclose(shipped.bounds, made.bounds, atol=1e-6)


GOOD = """
[scene]
dim = 2
dx = 0.01
t_end = 0.01

[[fluid]]
box = { min = [0.0, 0.0], max = [0.3, 0.2] }

[[wall]]
tank = { min = [0.0, 0.0], max = [0.5, 0.4] }
"""


def write(tmp_path, text, name="bad.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("edit, error, pattern", [
    (("dx = 0.01", "dxx = 0.01"), ValueError, r"bad.toml: \[scene\] dxx = 0.01: unknown key"),
    (("dx = 0.01", 'dx = "fine"'), TypeError, r'bad.toml: \[scene\] dx = "fine": expected a number'),
    (("dim = 2", "dim = 4"), ValueError, r"bad.toml: \[scene\] dim = 4: expected one of 2, 3"),
    (("t_end = 0.01", "t_end = -1.0"), ValueError, r"\[scene\] t_end = -1.0: expected a positive number"),
    (("[[fluid]]", "[solver]\nalpha = -1.0\n[[fluid]]"), ValueError, r"bad.toml: \[solver\] alpha: must be a non-negative"),
    (("[[fluid]]", "[solver]\nalpah = 0.1\n[[fluid]]"), ValueError, r"\[solver\] alpah = 0.1: unknown solver setting"),
    (("[[fluid]]", "[solver]\nh = 0.1\n[[fluid]]"), ValueError, r"\[solver\] h = 0.1: set from \[scene\]"),
    (("max = [0.3, 0.2] }", "max = [0.3, 0.2], maxx = 1 }"), ValueError, r"\[\[fluid\]\] #1 box maxx = 1: unknown key"),
    (("max = [0.3, 0.2] }", "max = [0.3] }"), ValueError, r"\[\[fluid\]\] #1 box max = \[0.3\]: expected a list of 2 numbers"),
    (("box = {", "circle = { center = [0.1, 0.1], radius = 0.05 }\nbox = {"), ValueError,
     r"\[\[fluid\]\] #1 needs exactly one shape key.*found box, circle"),
    (("max = [0.3, 0.2] }", "max = [0.7, 0.2] }"), ValueError, r"bad.toml: fluid 1 .* overlaps wall 1 .* wall layers"),
    (("[[wall]]", '[[probe]]\ntype = "presure"\npoint = [0.1, 0.1]\n[[wall]]'), ValueError, r"bad.toml: \[\[probe\]\] 1: .*presure"),
    (("max = [0.5, 0.4] }", "max = [0.5, 0.4] }\nmotion = { wobble = { axis = 0 } }"), ValueError,
     r"\[\[wall\]\] #1 motion = .*unknown motion 'wobble'; expected one of fixed, translation, sine, rotation"),
    (("max = [0.5, 0.4] }", "max = [0.5, 0.4] }\nmotion = { sine = { axis = 0, amplitude = 0.01 } }"), ValueError,
     r"\[\[wall\]\] #1 motion = .*period"),
    (("[[wall]]", "[output]\nframes = 10\nframe_dt = 0.1\n[[wall]]"), ValueError, r"frames and frame_dt exclude each other"),
    (("max = [0.5, 0.4] }", 'max = [0.5, 0.4] }\nopen_faces = ["up"]'), ValueError,
     r"\[\[wall\]\] #1 open_faces = .*expected a list of face names, some of 'x-'"),
    (("[[wall]]", '[[wall]]\nbox = { min = [0.8, 0.0], max = [0.9, 0.1] }\nopen_faces = ["top"]\n[[wall]]'), ValueError,
     r'bad.toml: \[\[wall\]\] #1: open_faces = \[.top.\] needs solid = "outside"'),
    (("[[wall]]", "[outptu]\n[[wall]]"), ValueError, r"bad.toml: the file outptu = \{\}: unknown key"),
    (("t_end = 0.01", "t_end = 0.01\nperturb = 0.5"), ValueError, r"\[scene\] perturb = 0.5: perturb must be in \[0, 0.5\)"),
    (("t_end = 0.01", "t_end = 0.01\nperturb = 0.01\nseed = -1"), ValueError, r"\[scene\] seed = -1: expected a whole number >= 0"),
    (("t_end = 0.01", "t_end = 0.01\nseed = 2"), ValueError, r"bad.toml: \[scene\] seed = 2: has no effect without perturb"),
])
def test_bad_scene_files_fail_in_one_line(tmp_path, edit, error, pattern):
    old, new = edit
    assert old in GOOD
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(error, match=pattern) as err:
        load_scene_file(path).scene()
    assert "\n" not in str(err.value)


def test_an_ensemble_member_of_a_scene_file(tmp_path):
    """[scene] perturb and seed: the fluid displaced by up to perturb
    spacings, the walls as built; the same seed, the same member."""
    built = load_scene_file(write(tmp_path, GOOD, "tank.toml")).scene()
    member_file = write(tmp_path, GOOD.replace("t_end = 0.01", "t_end = 0.01\nperturb = 0.02\nseed = 5"), "member.toml")
    member = load_scene_file(member_file).scene()
    fluid = built.kinds == 0
    moved = np.abs(member.positions - built.positions)
    assert np.array_equal(member.positions[~fluid], built.positions[~fluid])
    assert 0 < moved[fluid].max() <= 0.02 * 0.01
    assert member.params["perturbation"] == {"amplitude": 0.02, "seed": 5}
    assert np.array_equal(load_scene_file(member_file).scene().positions, member.positions)
    # A sweep checks each swept value alone (a seed without its perturb
    # reads), and builds the point with both.
    path = write(tmp_path, GOOD, "sweep.toml")
    load_scene_file(path, {"scene.seed": 1})
    swept = load_scene_file(path, {"scene.seed": 5, "scene.perturb": 0.02}).scene()
    assert np.array_equal(swept.positions, member.positions)


def test_missing_files(tmp_path):
    with pytest.raises(ValueError, match="scene file not found: .*nowhere.toml"):
        load_scene_file(tmp_path / "nowhere.toml")
    path = write(tmp_path, GOOD.replace("box = { min = [0.0, 0.0], max = [0.3, 0.2] }", 'polygon = "nowhere.csv"'))
    with pytest.raises(ValueError, match=r"\[\[fluid\]\] #1 polygon = \"nowhere.csv\": file not found: .*nowhere.csv"):
        load_scene_file(path)


def test_open_mesh_for_a_fluid_region(tmp_path):
    mesh = trimesh.creation.box(extents=[0.2, 0.2, 0.2])
    mesh.apply_translation([0.2, 0.2, 0.15])
    mesh.update_faces(np.arange(len(mesh.faces)) != 3)
    mesh.export(tmp_path / "open.stl")
    text = "[scene]\ndim = 3\ndx = 0.02\nt_end = 0.1\n[[fluid]]\nmesh = \"open.stl\"\n"
    with pytest.raises(ValueError, match=r"bad.toml: \[\[fluid\]\] #1 mesh = \"open.stl\": open.stl: the mesh is open") as err:
        load_scene_file(write(tmp_path, text))
    assert "\n" not in str(err.value)


def test_not_toml(tmp_path):
    with pytest.raises(ValueError, match="bad.toml: not valid TOML"):
        load_scene_file(write(tmp_path, "[scene\ndim = 2"))


def test_cli_reports_a_bad_file_in_one_line(tmp_path, capsys):
    path = write(tmp_path, GOOD.replace("dx = 0.01", "dxx = 0.01"))
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "dxx = 0.01: unknown key" in err
    assert main(["run", str(tmp_path / "missing.toml")]) == 2
    assert "scene file not found" in capsys.readouterr().err


def test_shaken_tank_follows_its_table():
    """The sloshing example's tank moves as x0 + A sin(2 pi t / T) along x, to round-off."""
    spec = load_scene_file(EXAMPLES / "sloshing.toml")
    scene = spec.scene()
    sim = scene.simulation()
    sim.advance_to(0.1)
    walls = scene.kinds == WALL_KIND
    expected = scene.positions[walls].copy()
    expected[:, 0] += 0.01 * np.sin(2 * np.pi * sim.time / 1.3)
    np.testing.assert_allclose(sim.positions()[walls], expected, rtol=0, atol=1e-12)
    # The domain holds the tank wherever the table takes it.
    assert scene.config.domain_lo[0] < scene.positions[:, 0].min() - 0.01


@pytest.mark.slow
def test_cli_runs_a_scene_file(tmp_path, capsys):
    out = tmp_path / "beach"
    code = main(["run", str(EXAMPLES / "still_beach.toml"), "--out", str(out), "--t-end", "0.01", "--no-progress", "--no-picture"])
    assert code == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["scene"] == "still_beach"
    assert (out / "scene.toml").read_text() == (EXAMPLES / "still_beach.toml").read_text()
    assert (out / "flux.csv").is_file()
    assert (out / "level_beach.csv").is_file() and summary["level_beach"]["samples"] > 0
    # The beach and the cylinder are walls: the scene's walls per body are in the summary.
    assert summary["params"]["walls"] == ["tank", "beach", "cylinder"]


def test_periodic_channel_and_a_piston_sized_by_t_end(tmp_path):
    """[scene] periodic makes x periodic (the domain is the period and the
    plates' end walls are left out); a translating piston is held by the
    default domain until the file's t_end, or --t-end's."""
    channel = write(tmp_path, """
[scene]
dim = 2
dx = 0.01
t_end = 0.1
periodic = [true, false]
c0 = 10.0

[[fluid]]
box = { min = [0.0, 0.0], max = [0.3, 0.15] }

[[wall]]
tank = { min = [0.0, 0.0], max = [0.3, 0.15], open_top = false }
""", "channel.toml")
    scene = load_scene_file(channel).scene()
    assert scene.config.periodic == (True, False)
    assert scene.config.domain_lo[0] == 0.0 and scene.config.domain_hi[0] == pytest.approx(0.3)
    walls = scene.positions[scene.kinds == WALL_KIND]
    assert len(walls) == 2 * 3 * 30 and np.all((walls[:, 0] > 0) & (walls[:, 0] < 0.3))
    bad = write(tmp_path, channel.read_text().replace("periodic = [true, false]", "periodic = [1, 0]"))
    with pytest.raises(ValueError, match=r"bad.toml: \[scene\] periodic = \[1, 0\]: expected a list of 2 booleans"):
        load_scene_file(bad)
    piston = write(tmp_path, GOOD.replace("t_end = 0.01", "t_end = 2.0") + """
[[wall]]
box = { min = [0.35, 0.05], max = [0.38, 0.3] }
motion = { translation = { velocity = [0.1, 0.0] } }
""", "piston.toml")
    spec = load_scene_file(piston)
    x_max = spec.scene().positions[:, 0].max()
    assert spec.scene().config.domain_hi[0] == pytest.approx(max(x_max, 0.375 + 0.2) + 0.025)
    assert spec.scene(t_end=5.0).config.domain_hi[0] == pytest.approx(0.375 + 0.5 + 0.025)
