"""Scenes of your own: fluid regions and wall bodies from shapes (boxes,
circles, spheres, cylinders, polygons, closed meshes), filled with one
particle lattice, started hydrostatic (:class:`SceneBuilder`), or read from a
TOML scene file (:func:`load_scene_file`; docs/scene-file.md)."""

from .builder import SceneBuilder, SceneWarning
from .estimate import Estimate
from .shapes import Ball, Box, Cylinder, Mesh, Polygon, Shape, circle, mesh_section, sphere

__all__ = ["SceneBuilder", "SceneWarning", "Estimate", "Shape", "Box", "Ball", "Cylinder", "Mesh", "Polygon", "circle", "sphere",
           "mesh_section"]
