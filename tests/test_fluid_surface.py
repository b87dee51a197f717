"""The 3D free surface: closed, its volume the fluid's, written as a series beside the frames."""

import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest
import pyvista as pv

import sphflow
from sphflow import cli
from sphflow.fluid_surface import reconstruct
from sphflow.scenarios import still_tank


@pytest.fixture(scope="module")
def tank_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("surf") / "tank"
    scene = still_tank(dim=3, dx=0.05)
    sphflow.run(scene, out, t_end=0.05, n_frames=2, progress=False, picture=False)
    return out, scene


def test_still_tank_surface_series_encloses_the_fluid_volume(tank_run):
    out, scene = tank_run
    assert cli.main(["surface", str(out), "--no-progress"]) == 0
    entries = list(ElementTree.parse(out / "surface.pvd").getroot().iter("DataSet"))
    assert len(entries) == 3
    fluid_volume = scene.n_fluid * scene.config.spacing**3
    for entry in entries:
        mesh = pv.read(str(out / entry.attrib["file"]))
        open_edges = mesh.extract_feature_edges(boundary_edges=True, feature_edges=False, manifold_edges=False, non_manifold_edges=False)
        assert open_edges.n_cells == 0, "the surface is not closed"
        assert mesh.volume == pytest.approx(fluid_volume, rel=0.05)
        assert "speed" in mesh.point_data


def test_surface_of_a_2d_run_is_refused(tmp_path):
    from sphflow.scenarios import dam_break

    sphflow.run(dam_break(dx=0.1), tmp_path, t_end=0.01, n_frames=1, progress=False, picture=False)
    assert cli.main(["surface", str(tmp_path), "--no-progress"]) == 2


def test_reconstruct_checks_its_input():
    with pytest.raises(ValueError, match="3D"):
        reconstruct(np.zeros((4, 2)), np.zeros(4), spacing=0.1, h=0.15, rho0=1000.0)
    with pytest.raises(ValueError, match="no fluid"):
        reconstruct(np.zeros((0, 3)), np.zeros(0), spacing=0.1, h=0.15, rho0=1000.0)


def test_run_pvd_lists_each_surface_beside_its_frame(tank_run):
    """After sphflow surface, run.pvd has two blocks per time step (particles,
    part 0; surface, part 1) that PyVista's PVD reader (ParaView's format)
    opens together, and the frame readers still see the particles only."""
    from sphflow.io import open_run, read_pvd

    out, scene = tank_run
    assert cli.main(["surface", str(out), "--no-progress"]) == 0
    listing = read_pvd(out / "run.pvd")
    times = sorted({t for _, t, _ in listing})
    assert len(times) == 3 and len(listing) == 2 * len(times)
    for t in times:
        files = sorted((part, f) for part, time, f in listing if time == t)
        assert [part for part, _ in files] == [0, 1] and files[0][1].startswith("frames/") and files[1][1].startswith("surfaces/")
    reader = pv.get_reader(str(out / "run.pvd"))
    reader.set_active_time_value(times[-1])
    blocks = reader.read()
    assert blocks.n_blocks == 2
    particles, surface = blocks[0], blocks[1]
    assert particles.n_points == scene.n_fluid + scene.n_wall and surface.n_cells > 0 and "speed" in surface.point_data
    frames = open_run(out)
    assert len(frames) == 3 and all("frames/" in str(p) for p in frames.paths)
    # Running it again replaces the surfaces' entries, not adds to them.
    assert cli.main(["surface", str(out), "--no-progress"]) == 0
    assert len(read_pvd(out / "run.pvd")) == 2 * len(times)


@pytest.mark.slow
def test_render_surface_animates_the_surfaces_or_says_why_not(tank_run, tmp_path, capsys):
    import imageio.v2 as imageio

    out, _ = tank_run
    for stale in (out / "surface.pvd",):
        stale.unlink(missing_ok=True)
    assert cli.main(["render", str(out), "--surface", "--gif", "--no-progress", "--out", str(tmp_path / "s.gif")]) == 0
    err = capsys.readouterr().err
    assert "has no surface for every frame; reconstructing them first" in err
    assert len(imageio.mimread(tmp_path / "s.gif")) == 3
    assert (out / "surface.pvd").is_file()
    assert cli.main(["render", str(out), "--surface", "--field", "pressure", "--gif", "--no-progress",
                     "--out", str(tmp_path / "p.gif")]) == 2
    assert "--surface: the surface carries the speed only" in capsys.readouterr().err


def test_render_surface_of_a_2d_run_says_it_is_2d(tmp_path, capsys):
    from sphflow.scenarios import dam_break

    sphflow.run(dam_break(dx=0.1), tmp_path, t_end=0.01, n_frames=1, progress=False, picture=False)
    assert cli.main(["render", str(tmp_path), "--surface", "--gif", "--no-progress"]) == 2
    assert "--surface: free surfaces are reconstructed for 3D runs" in capsys.readouterr().err
