"""Regions of a scene: boxes, circles, spheres, cylinders, polygons and closed meshes.

Every shape answers four questions about points (an (N, D) array [m]): is a
point inside (``contains``, the boundary counts as inside), where is the
nearest point of the surface (``closest``), which points lie within a band
of the surface (``near_surface``), and how far a point outside lies from the
shape for the layers of a wall around it (``outside_distance``: Euclidean,
but the Chebyshev distance for a box, so that the walls of a tank are a box
shell with square corners, as the built-in tanks have). Besides: ``dim``,
``bounds`` (lo, hi), ``volume`` (an area in 2D) and ``surface_area`` (a
perimeter in 2D). 2D polygons and mesh sections use shapely; 3D meshes use
trimesh (containment by ray tests, embree where installed).
"""

from __future__ import annotations

import math
import os
from abc import ABC, abstractmethod
from typing import Any, Optional, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

Points = NDArray[np.float64]


def _vector(name: str, value: Any, dim: Optional[int] = None) -> NDArray[np.float64]:
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a list of numbers, got {value!r}") from None
    if v.ndim != 1 or (dim is not None and len(v) != dim) or len(v) not in (2, 3):
        want = f"{dim} numbers" if dim else "2 or 3 numbers"
        raise ValueError(f"{name}: expected {want}, got {value!r}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    return v


def _positive(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name}: expected a number, got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name}: must be a positive finite number, got {value!r}")
    return v


def _points(points: ArrayLike, dim: int) -> Points:
    x = np.asarray(points, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != dim:
        raise ValueError(f"points: expected an (N, {dim}) array, got shape {x.shape}")
    return x


class Shape(ABC):
    """A closed region of the plane (dim 2) or of space (dim 3)."""

    dim: int
    name: str

    @property
    @abstractmethod
    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(lo, hi), each (D,) [m]: the axis-aligned bounding box."""

    @property
    @abstractmethod
    def volume(self) -> float:
        """Enclosed volume [m^3] (area [m^2] in 2D)."""

    @property
    @abstractmethod
    def surface_area(self) -> float:
        """Surface area [m^2] (perimeter [m] in 2D)."""

    @abstractmethod
    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """(N,) True where a point lies inside or on the surface."""

    @abstractmethod
    def closest(self, points: ArrayLike) -> Points:
        """(N, D) the nearest point of the surface to each point (inside or out)."""

    def near_surface(self, points: ArrayLike, width: float) -> NDArray[np.bool_]:
        """(N,) True where a point lies within ``width`` [m] of the surface."""
        x = _points(points, self.dim)
        return np.linalg.norm(self.closest(x) - x, axis=1) <= width

    def outside_distance(self, points: ArrayLike) -> NDArray[np.float64]:
        """(N,) distance [m] from the shape of points outside it (0 inside), as
        the layers of a wall around the shape count it."""
        x = _points(points, self.dim)
        return np.where(self.contains(x), 0.0, np.linalg.norm(self.closest(x) - x, axis=1))

    def __repr__(self) -> str:
        return self.name


class Box(Shape):
    """The box lo <= x <= hi ((D,) each, [m])."""

    def __init__(self, lo: ArrayLike, hi: ArrayLike) -> None:
        self.lo = _vector("box min", lo)
        self.hi = _vector("box max", hi, len(self.lo))
        if np.any(self.hi <= self.lo):
            raise ValueError(f"box: max must exceed min on every axis, got min {self.lo.tolist()}, max {self.hi.tolist()}")
        self.dim = len(self.lo)
        self.name = f"box {self.lo.tolist()} to {self.hi.tolist()}"

    @property
    def bounds(self):
        return self.lo.copy(), self.hi.copy()

    @property
    def volume(self) -> float:
        return float(np.prod(self.hi - self.lo))

    @property
    def surface_area(self) -> float:
        e = self.hi - self.lo
        return float(2 * (e[0] + e[1])) if self.dim == 2 else float(2 * (e[0] * e[1] + e[1] * e[2] + e[0] * e[2]))

    def contains(self, points):
        x = _points(points, self.dim)
        return np.all((x >= self.lo) & (x <= self.hi), axis=1)

    def closest(self, points):
        x = _points(points, self.dim)
        out = np.clip(x, self.lo, self.hi)
        inside = self.contains(x)
        if np.any(inside):
            xi = x[inside]
            gaps = np.concatenate([xi - self.lo, self.hi - xi], axis=1)
            face = np.argmin(gaps, axis=1)
            axis = face % self.dim
            rows = np.arange(len(xi))
            snapped = xi.copy()
            snapped[rows, axis] = np.where(face < self.dim, self.lo[axis], self.hi[axis])
            out[inside] = snapped
        return out

    def outside_distance(self, points):
        x = _points(points, self.dim)
        return np.max(np.maximum(np.maximum(self.lo - x, x - self.hi), 0.0), axis=1)


class Ball(Shape):
    """A circle (2D) or sphere (3D): centre (D,) [m], radius [m]."""

    def __init__(self, center: ArrayLike, radius: float) -> None:
        self.center = _vector("center", center)
        self.radius = _positive("radius", radius)
        self.dim = len(self.center)
        self.name = f"{'circle' if self.dim == 2 else 'sphere'} at {self.center.tolist()}, radius {self.radius:g}"

    @property
    def bounds(self):
        return self.center - self.radius, self.center + self.radius

    @property
    def volume(self) -> float:
        return math.pi * self.radius**2 if self.dim == 2 else 4.0 / 3.0 * math.pi * self.radius**3

    @property
    def surface_area(self) -> float:
        return 2 * math.pi * self.radius if self.dim == 2 else 4 * math.pi * self.radius**2

    def contains(self, points):
        x = _points(points, self.dim)
        return np.linalg.norm(x - self.center, axis=1) <= self.radius

    def closest(self, points):
        x = _points(points, self.dim)
        r = x - self.center
        norm = np.linalg.norm(r, axis=1, keepdims=True)
        # At the centre every direction is nearest: take +x.
        direction = np.where(norm > 0, r / np.where(norm > 0, norm, 1.0), np.eye(self.dim)[0])
        return self.center + self.radius * direction


def circle(center: ArrayLike, radius: float) -> Ball:
    """A disc of the plane: centre (2,) [m], radius [m]."""
    shape = Ball(center, radius)
    if shape.dim != 2:
        raise ValueError(f"circle center: expected 2 numbers, got {list(np.asarray(center))}")
    return shape


def sphere(center: ArrayLike, radius: float) -> Ball:
    """A ball of space: centre (3,) [m], radius [m]."""
    shape = Ball(center, radius)
    if shape.dim != 3:
        raise ValueError(f"sphere center: expected 3 numbers, got {list(np.asarray(center))}")
    return shape


class Cylinder(Shape):
    """A solid circular cylinder (3D): centre of its axis (3,) [m], radius [m],
    axis (0, 1, 2 or a 3-vector), length along the axis [m]."""

    def __init__(self, center: ArrayLike, radius: float, axis: Union[int, ArrayLike], length: float) -> None:
        self.center = _vector("cylinder center", center, 3)
        self.radius = _positive("cylinder radius", radius)
        self.length = _positive("cylinder length", length)
        if isinstance(axis, (int, np.integer)) and not isinstance(axis, bool):
            if axis not in (0, 1, 2):
                raise ValueError(f"cylinder axis: expected 0, 1, 2 or a 3-vector, got {axis!r}")
            e = np.eye(3)[int(axis)]
        else:
            e = _vector("cylinder axis", axis, 3)
            if not np.linalg.norm(e) > 0:
                raise ValueError(f"cylinder axis: must not be zero, got {axis!r}")
        self.axis = e / np.linalg.norm(e)
        self.dim = 3
        self.name = f"cylinder at {self.center.tolist()}, radius {self.radius:g}, length {self.length:g}"

    def _local(self, x: Points) -> tuple[NDArray[np.float64], Points, NDArray[np.float64]]:
        r = x - self.center
        a = r @ self.axis
        radial = r - a[:, None] * self.axis
        return a, radial, np.linalg.norm(radial, axis=1)

    @property
    def bounds(self):
        # Each end disc reaches radius * sqrt(1 - e_d^2) along axis d.
        reach = self.radius * np.sqrt(np.clip(1.0 - self.axis**2, 0.0, None)) + 0.5 * self.length * np.abs(self.axis)
        return self.center - reach, self.center + reach

    @property
    def volume(self) -> float:
        return math.pi * self.radius**2 * self.length

    @property
    def surface_area(self) -> float:
        return 2 * math.pi * self.radius * (self.radius + self.length)

    def contains(self, points):
        x = _points(points, 3)
        a, _, rho = self._local(x)
        return (np.abs(a) <= 0.5 * self.length) & (rho <= self.radius)

    def closest(self, points):
        x = _points(points, 3)
        a, radial, rho = self._local(x)
        half = 0.5 * self.length
        # A unit radial direction (any perpendicular one on the axis itself).
        fallback = np.cross(self.axis, np.eye(3)[int(np.argmin(np.abs(self.axis)))])
        fallback /= np.linalg.norm(fallback)
        unit = np.where(rho[:, None] > 0, radial / np.where(rho > 0, rho, 1.0)[:, None], fallback)
        # Outside: the nearest point of the solid. Inside: the nearer of the side and the caps.
        a_clip = np.clip(a, -half, half)
        rho_clip = np.minimum(rho, self.radius)
        side = (self.radius - rho) <= (half - np.abs(a))
        inside = (np.abs(a) <= half) & (rho <= self.radius)
        a_out = np.where(inside & ~side, np.sign(a + (a == 0)) * half, a_clip)
        rho_out = np.where(inside & side, self.radius, rho_clip)
        return self.center + a_out[:, None] * self.axis + rho_out[:, None] * unit


class Polygon(Shape):
    """A closed 2D region bounded by straight edges (a shapely Polygon or
    MultiPolygon, holes allowed): from a list of (x, y) vertices [m], a CSV
    polyline (:meth:`from_csv`) or a mesh section (:func:`mesh_section`)."""

    def __init__(self, vertices: Any, name: str = "polygon") -> None:
        import shapely
        from shapely.geometry import MultiPolygon
        from shapely.geometry import Polygon as ShapelyPolygon

        if isinstance(vertices, (ShapelyPolygon, MultiPolygon)):
            geometry = vertices
        else:
            try:
                v = np.asarray(vertices, dtype=np.float64)
            except (TypeError, ValueError):
                raise TypeError(f"{name}: expected a list of [x, y] vertices, got {vertices!r}") from None
            if v.ndim != 2 or v.shape[1] != 2:
                raise ValueError(f"{name}: expected a list of [x, y] vertices, got shape {v.shape}")
            if not np.all(np.isfinite(v)):
                raise ValueError(f"{name}: vertices must be finite")
            if len(v) > 1 and np.allclose(v[0], v[-1]):
                v = v[:-1]
            if len(v) < 3:
                raise ValueError(f"{name}: a polygon needs at least 3 vertices, got {len(v)}")
            geometry = ShapelyPolygon(v)
        if not geometry.is_valid:
            raise ValueError(f"{name}: the polygon is not valid ({shapely.is_valid_reason(geometry)}); are its edges crossing?")
        if not geometry.area > 0:
            raise ValueError(f"{name}: the polygon encloses no area")
        self.geometry = geometry
        self._boundary = geometry.boundary
        shapely.prepare(self.geometry)
        self.dim = 2
        self.name = name

    @classmethod
    def from_csv(cls, path: Union[str, os.PathLike]) -> "Polygon":
        """A polygon from a CSV polyline: one "x, y" vertex [m] per line, an
        optional header line (e.g. "x,y"), # comments; closed or not."""
        path = os.fspath(path)
        name = os.path.basename(path)
        if not os.path.isfile(path):
            raise ValueError(f"polygon file not found: {path}")
        rows = []
        with open(path, encoding="utf-8") as f:
            for k, line in enumerate(f, start=1):
                text = line.split("#", 1)[0].strip()
                if not text:
                    continue
                fields = [t.strip() for t in text.replace(";", ",").split(",") if t.strip()] if "," in text or ";" in text \
                    else text.split()
                try:
                    values = [float(t) for t in fields]
                except ValueError:
                    if not rows and all(t.replace("_", "").isalpha() for t in fields):
                        continue  # a header line such as "x,y"
                    raise ValueError(f"{name}: line {k}: expected two numbers x, y, got {text!r}") from None
                if len(values) != 2:
                    raise ValueError(f"{name}: line {k}: expected two numbers x, y, got {len(values)}")
                rows.append(values)
        return cls(rows, name=name)

    @property
    def bounds(self):
        b = np.asarray(self.geometry.bounds, dtype=np.float64)
        return b[:2], b[2:]

    @property
    def volume(self) -> float:
        return float(self.geometry.area)

    @property
    def surface_area(self) -> float:
        return float(self.geometry.length)

    def contains(self, points):
        import shapely

        x = _points(points, 2)
        return shapely.intersects_xy(self.geometry, x[:, 0], x[:, 1])

    def closest(self, points):
        import shapely

        x = _points(points, 2)
        if len(x) == 0:
            return x.copy()
        lines = shapely.shortest_line(self._boundary, shapely.points(x))
        return shapely.get_coordinates(lines).reshape(-1, 2, 2)[:, 0]

    def near_surface(self, points, width):
        import shapely

        x = _points(points, 2)
        return shapely.dwithin(self._boundary, shapely.points(x), width) if len(x) else np.zeros(0, bool)


def _load_mesh(source: Any, name: str):
    import trimesh

    if isinstance(source, trimesh.Trimesh):
        return source.copy(), name
    path = os.fspath(source)
    name = os.path.basename(path)
    if not os.path.isfile(path):
        raise ValueError(f"mesh file not found: {path}")
    try:
        mesh = trimesh.load(path, force="mesh", process=True)
    except Exception as err:  # trimesh raises many kinds for unreadable files
        raise ValueError(f"{name}: trimesh cannot read it as a mesh: {err}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError(f"{name}: no triangles in the file")
    return mesh, name


def _closed(mesh, name: str):
    """The mesh, checked closed and wound outward (trimesh fixes the winding)."""
    import trimesh

    if not np.all(np.isfinite(mesh.vertices)):
        raise ValueError(f"{name}: non-finite vertex coordinates")
    # No hole filling: which patch closes a hole is the user's to say.
    if not mesh.is_watertight:
        _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
        raise ValueError(f"{name}: the mesh is open (not watertight: {np.count_nonzero(counts == 1)} edges belong to one face "
                         "only); a fluid or wall region must be a closed surface")
    trimesh.repair.fix_normals(mesh)
    if not mesh.volume > 0:
        raise ValueError(f"{name}: the mesh encloses no volume")
    return mesh


class Mesh(Shape):
    """The inside of a closed triangle mesh (3D): a file trimesh reads
    (STL, OBJ, PLY, ...) or a trimesh.Trimesh. An open mesh is refused."""

    def __init__(self, source: Any, name: str = "mesh") -> None:
        mesh, name = _load_mesh(source, name)
        self.mesh = _closed(mesh, name)
        self.dim = 3
        self.name = name
        self._samples: Optional[tuple[Any, float]] = None

    @property
    def bounds(self):
        b = np.asarray(self.mesh.bounds, dtype=np.float64)
        return b[0].copy(), b[1].copy()

    @property
    def volume(self) -> float:
        return float(self.mesh.volume)

    @property
    def surface_area(self) -> float:
        return float(self.mesh.area)

    def contains(self, points):
        x = _points(points, 3)
        return np.asarray(self.mesh.contains(x), dtype=bool) if len(x) else np.zeros(0, bool)

    def closest(self, points):
        import trimesh

        x = _points(points, 3)
        if len(x) == 0:
            return x.copy()
        nearest, _, _ = trimesh.proximity.closest_point(self.mesh, x)
        return np.asarray(nearest, dtype=np.float64)

    def _vertex_tree(self, width: float):
        """A k-d tree of the vertices of the mesh subdivided to edges of at
        most ``width``, and that edge bound: a point within d of a vertex is
        within d of the surface, and the surface within d lies within d + edge
        of a vertex."""
        from scipy.spatial import cKDTree
        import trimesh

        if self._samples is None or self._samples[1] > width:
            vertices, _ = trimesh.remesh.subdivide_to_size(self.mesh.vertices, self.mesh.faces, max_edge=width)
            self._samples = (cKDTree(vertices), width)
        return self._samples

    def near_surface(self, points, width):
        x = _points(points, 3)
        out = np.zeros(len(x), dtype=bool)
        if len(x) == 0:
            return out
        tree, edge = self._vertex_tree(width)
        d, _ = tree.query(x, distance_upper_bound=width + edge)
        maybe = np.isfinite(d)
        if np.any(maybe):
            xm = x[maybe]
            out[maybe] = np.linalg.norm(self.closest(xm) - xm, axis=1) <= width
        return out


def mesh_section(source: Any, z: float = 0.0) -> Polygon:
    """The 2D region where a closed 3D mesh (a file or a trimesh.Trimesh)
    meets the plane z = ``z`` [m]: a Polygon (holes kept)."""
    import shapely

    mesh, name = _load_mesh(source, "mesh")
    mesh = _closed(mesh, name)
    lo, hi = mesh.bounds[:, 2]
    if not lo < z < hi:
        raise ValueError(f"{name}: the mesh does not cross the plane z = {z:g} (it spans z = {lo:.4g} to {hi:.4g} m)")
    path = mesh.section(plane_origin=[0.0, 0.0, z], plane_normal=[0.0, 0.0, 1.0])
    if path is None:
        raise ValueError(f"{name}: the mesh does not cross the plane z = {z:g}")
    flatten = getattr(path, "to_2D", None) or path.to_planar  # to_planar: trimesh < 4.6
    planar, _ = flatten(to_2D=np.eye(4), check=False)
    polygons = list(planar.polygons_full)
    if not polygons:
        raise ValueError(f"{name}: its section by the plane z = {z:g} has no closed loop")
    return Polygon(shapely.union_all(polygons), name=f"{name} at z = {z:g}")

