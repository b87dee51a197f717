"""The scene builder: fluid volumes, walls without gap or overlap, wall normals,
the hydrostatic start, a still tank with an obstacle and a slanted wall, the
size guard."""

import math

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

import sphflow
from sphflow.eos import tait_density
from sphflow.scenes import Ball, Box, Cylinder, Mesh, Polygon, SceneBuilder, circle, mesh_section, sphere
from sphflow.scenes import lattice as lattice_module

FLUID, WALL = sphflow.FLUID, sphflow.WALL


def fluid_volume(scene):
    return scene.n_fluid * scene.params["dx"] ** scene.dim


# The lattice count of a region misses or adds part of the cells its surface
# cuts; the error has no sign preference, so it grows like the surface's cell
# count to a power below 1 while the volume grows like the cell count: at 25 or
# more particles across a region placed anywhere on the lattice it is below
# 0.3%. A sphere centred exactly on a lattice node is the worst case (its
# errors add up symmetrically): 1.35% at 30 particles across, 0.12% at 40;
# A flat face parallel to a plane of lattice points (a box face off the
# lattice's cell faces, a cylinder's cap across a 45-degree diagonal) moves the
# count by whole planes: up to half a plane of particles per face, 2% for
# that cylinder at 24 across. docs/scene-file.md says so.
@pytest.mark.parametrize("make, dx", [
    (lambda: Box([0.013, 0.021], [0.413, 0.221]), 0.01),
    (lambda: circle([0.31, 0.27], 0.2), 0.01),
    (lambda: Polygon([[0.0, 0.0], [0.5, 0.03], [0.42, 0.37], [0.1, 0.29]]), 0.01),
    (lambda: sphere([0.053, 0.021, 0.007], 0.15), 0.01),
    (lambda: Cylinder([0.003, 0.007, 0.002], 0.12, [1.0, 0.4, 0.25], 0.3), 0.01),
    (lambda: Mesh(trimesh.creation.icosphere(subdivisions=3, radius=0.15)), 0.01),
    (lambda: mesh_section(trimesh.creation.torus(major_radius=0.2, minor_radius=0.08), z=0.01), 0.005),
], ids=["box", "circle", "polygon", "sphere", "cylinder", "mesh", "mesh-section"])
def test_fluid_volume_matches_the_region(make, dx):
    shape = make()
    b = SceneBuilder(dim=shape.dim, dx=dx, gravity=[0.0] * (shape.dim - 1) + [-9.81])
    b.fluid(shape)
    scene = b.build()
    assert fluid_volume(scene) == pytest.approx(shape.volume, rel=0.01)


def test_mesh_file_fills_like_the_mesh(tmp_path):
    path = tmp_path / "capsule.stl"
    trimesh.creation.capsule(height=0.2, radius=0.1).export(path)
    shape = Mesh(path)
    b = SceneBuilder(dim=3, dx=0.01)
    b.fluid(shape)
    scene = b.build()
    assert fluid_volume(scene) == pytest.approx(shape.volume, rel=0.01)
    assert np.all(shape.contains(scene.positions))


def test_open_mesh_is_refused():
    mesh = trimesh.creation.box(extents=[1, 1, 1])
    mesh.update_faces(np.arange(len(mesh.faces)) != 0)  # one triangle missing
    with pytest.raises(ValueError, match="open"):
        Mesh(mesh)


def dam_with_obstacles(dx=0.01):
    """A tank, a slanted ramp and a round obstacle, fluid all around them."""
    b = SceneBuilder(dim=2, dx=dx)
    b.tank([0.0, 0.0], [0.6, 0.3])
    b.fluid(Box([0.0, 0.0], [0.6, 0.2]))
    ramp = Polygon([[0.35, 0.0], [0.6, 0.0], [0.6, 0.12]])
    ball = circle([0.15, 0.08], 0.04)
    b.wall(ramp)
    b.wall(ball)
    return b, ramp, ball


def test_no_fluid_inside_a_wall_body():
    b, ramp, ball = dam_with_obstacles()
    scene = b.build()
    fluid = scene.positions[scene.kinds == FLUID]
    assert not np.any(ramp.contains(fluid))
    assert not np.any(ball.contains(fluid))
    assert np.all(Box([0.0, 0.0], [0.6, 0.3]).contains(fluid))
    # Every particle on its own site: no two closer than the spacing.
    d, _ = cKDTree(scene.positions).query(scene.positions, k=2)
    assert d[:, 1].min() == pytest.approx(0.01, rel=1e-9)


@pytest.mark.parametrize("which", ["flat", "slanted", "curved"])
def test_fluid_meets_the_wall_one_spacing_apart(which):
    """Along a flat floor, a slanted ramp and a curved obstacle: no fluid
    particle nearer a wall particle than dx (no overlap), and every fluid
    particle within dx/2 of the wall surface has a wall particle exactly dx
    away on the lattice line towards the wall (no gap)."""
    dx = 0.01
    b, ramp, ball = dam_with_obstacles(dx)
    scene = b.build()
    body = {"flat": 0, "slanted": 1, "curved": 2}[which]
    surface = {"flat": None, "slanted": ramp, "curved": ball}[which]
    fluid = scene.positions[scene.kinds == FLUID]
    walls = scene.positions[scene.bodies == body]
    nearest, _ = cKDTree(walls).query(fluid)
    # The tank floor (y = 0) away from the ramp and the ball; the ramp's slanted face; the ball.
    if surface is None:
        foot = np.column_stack([fluid[:, 0], np.zeros(len(fluid))])
        near = (fluid[:, 1] < dx / 2 + 1e-12) & (fluid[:, 0] > dx) & (fluid[:, 0] < 0.35 - dx)
    else:
        foot = surface.closest(fluid)
        near = np.linalg.norm(foot - fluid, axis=1) <= dx / 2
    assert np.count_nonzero(near) >= 5
    assert nearest.min() == pytest.approx(dx, rel=0.05)
    towards = foot[near] - fluid[near]
    axis = np.argmax(np.abs(towards), axis=1)
    step = np.zeros_like(towards)
    step[np.arange(len(step)), axis] = np.sign(towards[np.arange(len(step)), axis]) * dx
    # (Where the ramp meets the floor the neighbour may be the floor's.)
    any_wall = cKDTree(scene.positions[scene.kinds == WALL])
    gap, _ = any_wall.query(fluid[near] + step)
    assert gap.max() < 1e-9 * dx  # a wall particle sits exactly on the neighbouring site
    assert np.all(any_wall.query(fluid[near])[0] <= dx * (1 + 1e-9))


def test_wall_normals_point_to_the_surface():
    dx = 0.01
    b, ramp, ball = dam_with_obstacles(dx)
    scene = b.build()
    n = scene.wall_normals
    x = scene.positions
    assert np.all(n[scene.kinds == FLUID] == 0)
    # Tank floor under the middle: straight up, the distance to y = 0.
    floor = (scene.bodies == 0) & (x[:, 1] < 0) & (x[:, 0] > 0) & (x[:, 0] < 0.3)
    assert np.allclose(n[floor, 0], 0.0) and np.allclose(n[floor, 1], -x[floor, 1])
    # Tank corner: to the corner point.
    corner = (scene.bodies == 0) & (x[:, 0] < 0) & (x[:, 1] < 0)
    assert np.allclose(x[corner] + n[corner], 0.0)
    # The ball: radially outwards, length R - |x - c|.
    mine = scene.bodies == 2
    r = x[mine] - ball.center
    dist = np.linalg.norm(r, axis=1)
    assert np.allclose(np.linalg.norm(n[mine], axis=1), ball.radius - dist)
    assert np.allclose(np.einsum("ij,ij->i", n[mine], r), (ball.radius - dist) * dist)
    # The ramp's hypotenuse particles: along its outward normal.
    ramp_x = x[scene.bodies == 1]
    assert np.all(ramp.contains(ramp_x + scene.wall_normals[scene.bodies == 1] * (1 - 1e-9)))


def test_start_is_hydrostatic_under_an_obstacle():
    """Fluid below a submerged obstacle feels the whole column above it:
    the depth is taken through the wall to the free surface."""
    dx, depth = 0.01, 0.3
    b = SceneBuilder(dim=2, dx=dx)
    b.tank([0.0, 0.0], [0.4, 0.4])
    b.fluid(Box([0.0, 0.0], [0.4, depth]))
    b.wall(Box([0.1, 0.1], [0.3, 0.15]))  # a submerged plate, fluid above and below it
    scene = b.build()
    p = scene.params
    fluid = scene.kinds == FLUID
    x = scene.positions[fluid]
    expected = tait_density(p["rho0"] * p["g"] * (depth - x[:, 1]), p["rho0"], p["c0"], 7.0)
    assert np.allclose(scene.densities[fluid], expected, rtol=1e-12)
    assert np.allclose(scene.masses, scene.densities * dx**2, rtol=1e-12)
    assert p["c0"] == pytest.approx(10 * math.sqrt(2 * 9.81 * depth))


def test_velocity_field_of_position():
    b = SceneBuilder(dim=2, dx=0.01, c0=20.0)
    b.tank([0.0, 0.0], [1.0, 0.5])
    b.fluid(Box([0.0, 0.0], [1.0, 0.2]), velocity=lambda x: np.column_stack([x[:, 1], np.zeros(len(x))]))
    scene = b.build()
    fluid = scene.kinds == FLUID
    assert np.allclose(scene.velocities[fluid, 0], scene.positions[fluid, 1])
    assert np.all(scene.velocities[~fluid] == 0)


def test_builder_matches_the_still_tank_builder():
    """The builder's tank and column give the built-in still tank's particles,
    densities, masses, wall normals, c0 and domain exactly, and its run."""
    from sphflow.scenarios import still_tank

    ref = still_tank(dx=0.02, length=1.0, depth=0.5)
    b = SceneBuilder(dim=2, dx=0.02)
    b.tank([0.0, 0.0], [1.0, 0.6])
    b.fluid(Box([0.0, 0.0], [1.0, 0.5]))
    scene = b.build()

    def rows(s):
        order = np.lexsort(s.positions.T[::-1])
        return s.positions[order], s.densities[order], s.masses[order], s.kinds[order], s.wall_normals[order]

    for mine, theirs in zip(rows(scene), rows(ref)):
        np.testing.assert_array_equal(mine, theirs)
    assert scene.config.c0 == ref.config.c0
    assert np.allclose(scene.config.domain_lo, ref.config.domain_lo) and np.allclose(scene.config.domain_hi, ref.config.domain_hi)
    # In the same order too, so the runs are the same bit for bit (its walls a fixed body here).
    mine, theirs = scene.simulation(), ref.simulation()
    mine.step(200)
    theirs.step(200)
    np.testing.assert_array_equal(mine.positions(), theirs.positions())
    np.testing.assert_array_equal(mine.densities(), theirs.densities())


@pytest.mark.slow
@pytest.mark.parametrize("wall_model", ["dbc", "mdbc"])
def test_still_tank_with_obstacle_and_ramp_stays_at_rest(wall_model):
    """Hydrostatic start around a round obstacle and a slanted ramp: after
    settling (t in [2, 3] s) no fluid particle moves faster than 1% of
    sqrt(g H); total mass is exact and no particle leaks (none lies more
    than dx/2 inside a wall body: the lattice starts fluid particles at any
    distance above 0 from a slanted surface, 0.02 dx here, and mDBC lets the
    fluid touch its staircase). With mDBC the wall normals come from the
    builder's geometry."""
    b, ramp, ball = dam_with_obstacles(0.01)
    scene = b.build(wall_model=wall_model)
    sim = scene.simulation()
    fluid = scene.kinds == FLUID
    scale = math.sqrt(9.81 * 0.2)
    sim.advance_to(2.0)
    worst = 0.0
    for t in np.arange(2.25, 3.0 + 1e-9, 0.25):
        sim.advance_to(t)
        worst = max(worst, float(np.linalg.norm(sim.velocities()[fluid], axis=1).max()))
    assert worst <= 0.01 * scale
    assert sim.masses().sum() == scene.masses.sum()
    x = sim.positions()[fluid]
    for body in (ramp, ball):
        inside = body.contains(x)
        assert np.all(np.linalg.norm(body.closest(x[inside]) - x[inside], axis=1) < 0.005)
    assert np.all(Box([0.0, 0.0], [0.6, 0.3]).contains(x))


def test_memory_guard_refuses_before_allocating(monkeypatch):
    def no_lattice(*args, **kwargs):
        raise AssertionError("the builder allocated a lattice before refusing the scene")

    monkeypatch.setattr(lattice_module.Lattice, "cells", no_lattice)
    b = SceneBuilder(dim=3, dx=1e-4)
    b.tank([0.0, 0.0, 0.0], [1.0, 1.0, 1.0])
    b.fluid(Box([0.0, 0.0, 0.0], [1.0, 1.0, 0.5]))
    with pytest.raises(ValueError, match=r"about 500,000,000,000 fluid .* above the limit of 20,000,000"):
        b.build()
    small = SceneBuilder(dim=2, dx=0.01, max_particles=1000)
    small.fluid(Box([0.0, 0.0], [1.0, 0.5]))
    with pytest.raises(ValueError, match=r"5,000 fluid \+ 0 wall particles.*limit of 1,000"):
        small.build()
    monkeypatch.setenv("SPHFLOW_MAX_PARTICLES", "100")
    env = SceneBuilder(dim=2, dx=0.01)
    env.fluid(Box([0.0, 0.0], [1.0, 0.5]))
    with pytest.raises(ValueError, match="limit of 100 particles"):
        env.build()


def test_settings_without_physical_sense():
    with pytest.raises(ValueError, match="h_over_dx: 0.8 is below 1"):
        SceneBuilder(dim=2, dx=0.01, h_over_dx=0.8)
    b = SceneBuilder(dim=2, dx=0.01)
    b.fluid(Box([0.0, 0.0], [1.0, 0.05]))
    with pytest.warns(sphflow.scenes.SceneWarning, match="only about 5 particles across"):
        b.build()
    with pytest.raises(ValueError, match="dim: must be 2 or 3"):
        SceneBuilder(dim=4, dx=0.01)
    b = SceneBuilder(dim=2, dx=0.01)
    with pytest.raises(ValueError, match="3D shape in a 2D scene"):
        b.fluid(Ball([0.0, 0.0, 0.0], 1.0))
    b = SceneBuilder(dim=2, dx=0.01)
    b.tank([0.0, 0.0], [0.5, 0.5])
    b.fluid(Box([0.0, 0.0], [0.6, 0.3]))  # 0.1 m beyond the wall: its 3 layers x 30 rows
    with pytest.raises(ValueError, match=r"overlaps tank 0 .*90 fluid particles would sit in its wall layers"):
        b.build()
    b = SceneBuilder(dim=2, dx=0.01, gravity=[0.0, 0.0])
    b.fluid(Box([0.0, 0.0], [0.5, 0.5]))
    with pytest.raises(ValueError, match="c0: there is neither gravity"):
        b.build()
