"""Control surfaces for control-volume analysis: closed, outward-oriented, checked.

A control surface bounds a control volume (CV). In 3D it is a closed triangle
mesh (any STL/OBJ/PLY that trimesh reads, a box, an icosphere); in 2D a closed
polyline (a vertex loop, a rectangle, a circle, or a closed 3D mesh cut by the
z = 0 plane of a 2D run). Either way it yields a quadrature: points on the
surface, the area each stands for (a length in 2D, so 2D integrals are per
unit depth) and the outward unit normal there.

Every surface is checked when it is built:

- not closed (a mesh that is not watertight, a polyline with loose ends, or
  ∮ n dA ≠ 0 beyond round-off): ValueError "control surface is not closed";
- inconsistent face winding (fixed by trimesh) and inward normals (flipped):
  a SurfaceWarning saying what was fixed;
- degenerate faces (zero area or length): dropped from the quadrature with a
  SurfaceWarning (they contribute nothing, and have no normal);
- outside the simulation domain (``check_domain``): ValueError if wholly
  outside, SurfaceWarning with the fraction outside if partly.

Coordinates follow the scenes: the origin at the tank's inner bottom-left
corner, gravity along the last axis.
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: |∮ n dA| / A above this means the surface is not closed (round-off is ~1e-15).
CLOSURE_TOLERANCE = 1e-9

#: A face whose area (length in 2D) is below this fraction of the surface's
#: size squared (size in 2D) is degenerate.
DEGENERATE_FRACTION = 1e-12

#: Points handled at once by the 2D point-in-polygon test (bounds memory).
_CONTAINS_CHUNK = 8192


class SurfaceWarning(UserWarning):
    """A control surface was repaired (winding, orientation, degenerate faces)
    or lies partly outside the simulation domain."""


@dataclass(frozen=True)
class Quadrature:
    """Quadrature of a control surface (M points, D = 2 or 3).

    points (M, D) [m], areas (M,) [m^2, or m in 2D], normals (M, D) outward
    unit normals, patch (M,) index into ``patch_names`` (e.g. a box's sides).
    """

    points: NDArray[np.float64]
    areas: NDArray[np.float64]
    normals: NDArray[np.float64]
    patch: NDArray[np.int64]
    patch_names: tuple[str, ...]

    @property
    def dim(self) -> int:
        return self.points.shape[1]

    def __len__(self) -> int:
        return len(self.areas)

    @property
    def area(self) -> float:
        """Total area [m^2] (length [m] in 2D)."""
        return float(self.areas.sum())

    def closure(self) -> NDArray[np.float64]:
        """∮ n dA (D,): zero for a closed surface."""
        return self.normals.T @ self.areas


def _vector(name: str, value: ArrayLike, dim: Optional[int] = None) -> NDArray[np.float64]:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim != 1 or (dim is not None and len(array) != dim) or len(array) not in (2, 3):
        want = f"{dim}" if dim is not None else "2 or 3"
        raise ValueError(f"{name}: expected {want} coordinates, got {np.shape(value)}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: must be finite, got {array}")
    return array


def _fmt(v: NDArray[np.float64]) -> str:
    return "(" + ", ".join(f"{x:.4g}" for x in v) + ")"


class ControlSurface:
    """A closed, outward-oriented control surface in 2D or 3D (see the module doc).

    Build one with :func:`box`, :func:`sphere`, :func:`polyline`,
    :func:`from_mesh`, :func:`load` or :func:`section`.
    """

    dim: int
    patch_names: tuple[str, ...]

    def quadrature(self, refine: int = 0, max_edge: Optional[float] = None) -> Quadrature:
        """Midpoint-rule quadrature: first faces are split until no edge is
        longer than ``max_edge`` [m] (None: as they are), then ``refine`` more
        times (each time halving every edge: 2 pieces per segment in 2D, 4
        triangles per triangle in 3D). The Riemann sum converges as 4^-refine
        for smooth integrands."""
        raise NotImplementedError

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Which of the points (N, D) lie inside (boxes: lo <= x < hi on each axis)."""
        raise NotImplementedError

    @property
    def bounds(self) -> NDArray[np.float64]:
        """(2, D): the lower and upper corners of the bounding box [m]."""
        raise NotImplementedError

    @property
    def volume(self) -> float:
        """Enclosed volume [m^3] (area [m^2] in 2D)."""
        raise NotImplementedError

    def check_domain(self, lo: ArrayLike, hi: ArrayLike, what: str = "the simulation domain", max_edge: Optional[float] = None) -> float:
        """The fraction of the surface's area outside the box [lo, hi].

        Raises ValueError if the whole surface is outside; warns
        (SurfaceWarning) if part of it is: no particle can be there, so those
        faces contribute nothing.
        """
        lo = _vector("lo", lo, self.dim)
        hi = _vector("hi", hi, self.dim)
        size = float(np.max(self.bounds[1] - self.bounds[0]))
        q = self.quadrature(max_edge=max_edge if max_edge else size / 64)
        outside = np.any((q.points < lo) | (q.points > hi), axis=1)
        fraction = float(q.areas[outside].sum() / q.area)
        box = f"{what} [{_fmt(lo)}, {_fmt(hi)}] m"
        if fraction >= 1.0 - 1e-12:
            raise ValueError(f"control surface lies wholly outside {box}: its bounds are [{_fmt(self.bounds[0])}, {_fmt(self.bounds[1])}] m")
        if fraction > 0.0:
            warnings.warn(f"{fraction:.1%} of the control surface lies outside {box}: no particle can be there, "
                          "so those faces contribute nothing", SurfaceWarning, stacklevel=2)
        return fraction

    def _check_closed(self, q: Quadrature, extra: str = "") -> None:
        closure = q.closure()
        relative = float(np.linalg.norm(closure) / q.area)
        if not relative <= CLOSURE_TOLERANCE or extra:
            unit = "m^2" if self.dim == 3 else "m"
            raise ValueError(f"control surface is not closed: ∮ n dA = {_fmt(closure)} {unit} "
                             f"({relative:.3g} of its area {q.area:.6g} {unit})" + (f"; {extra}" if extra else ""))


class MeshSurface(ControlSurface):
    """A closed triangle mesh (3D). ``mesh`` is the checked trimesh.Trimesh
    (watertight, consistently wound, normals outward)."""

    def __init__(self, mesh, patch: Optional[ArrayLike] = None, patch_names: Sequence[str] = ("surface",),
                 box_bounds: Optional[ArrayLike] = None, name: str = "mesh") -> None:
        import trimesh

        if not isinstance(mesh, trimesh.Trimesh):
            raise TypeError(f"mesh: expected a trimesh.Trimesh, got {type(mesh).__name__}")
        if len(mesh.faces) == 0:
            raise ValueError(f"control surface {name!r} has no faces")
        if not np.all(np.isfinite(mesh.vertices)):
            raise ValueError(f"control surface {name!r} has non-finite vertex coordinates")
        self.dim = 3
        self.name = name
        mesh = mesh.copy()
        self.patch_names = tuple(patch_names)
        patch = np.zeros(len(mesh.faces), np.int64) if patch is None else np.asarray(patch, np.int64).copy()
        if patch.shape != (len(mesh.faces),):
            raise ValueError(f"patch: expected one label per face ({len(mesh.faces)}), got shape {patch.shape}")

        size = float(np.linalg.norm(mesh.extents))
        degenerate = mesh.area_faces <= DEGENERATE_FRACTION * size * size
        if not mesh.is_watertight:
            edges = mesh.edges_sorted
            _, counts = np.unique(edges, axis=0, return_counts=True)
            q = self._faces_quadrature(mesh, ~degenerate, patch)
            self._check_closed(q, extra=f"the mesh is not watertight ({np.count_nonzero(counts == 1)} edges belong to one face only, "
                                        f"{np.count_nonzero(counts > 2)} to more than two)")
        if not mesh.is_winding_consistent:
            trimesh.repair.fix_winding(mesh)
            if not mesh.is_winding_consistent:
                raise ValueError(f"control surface {name!r}: inconsistent face winding that trimesh cannot fix "
                                 "(is the surface orientable?)")
            warnings.warn(f"control surface {name!r}: inconsistent face winding (normals pointing both ways) fixed by trimesh",
                          SurfaceWarning, stacklevel=3)
        if mesh.volume < 0:
            mesh.invert()
            warnings.warn(f"control surface {name!r}: normals pointed inward (enclosed volume < 0); flipped them outward",
                          SurfaceWarning, stacklevel=3)
        if np.any(degenerate):
            warnings.warn(f"control surface {name!r}: {np.count_nonzero(degenerate)} degenerate faces (zero area) "
                          "ignored in the quadrature", SurfaceWarning, stacklevel=3)
        if not mesh.volume > 0:
            raise ValueError(f"control surface {name!r} encloses no volume (volume = {mesh.volume:.3g} m^3)")
        self.mesh = mesh
        self._keep = ~degenerate
        self._patch = patch
        self._box = None if box_bounds is None else np.asarray(box_bounds, np.float64)
        self._check_closed(self._faces_quadrature(mesh, self._keep, patch))

    def _faces_quadrature(self, mesh, keep, patch) -> Quadrature:
        return Quadrature(mesh.triangles_center[keep], mesh.area_faces[keep], mesh.face_normals[keep], patch[keep], self.patch_names)

    def quadrature(self, refine: int = 0, max_edge: Optional[float] = None) -> Quadrature:
        refine = _levels(refine)
        triangles = self.mesh.triangles[self._keep]
        normals = self.mesh.face_normals[self._keep]
        parent = np.arange(len(triangles))
        if max_edge is not None:
            max_edge = _positive("max_edge", max_edge)
            while True:
                longest = np.max(np.linalg.norm(triangles - np.roll(triangles, 1, axis=1), axis=2), axis=1)
                split = longest > max_edge
                if not np.any(split):
                    break
                children = _split_triangles(triangles[split])
                triangles = np.concatenate([triangles[~split], children])
                parent = np.concatenate([parent[~split], np.repeat(parent[split], 4)])
        for _ in range(refine):
            triangles = _split_triangles(triangles)
            parent = np.repeat(parent, 4)
        edge1, edge2 = triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
        areas = 0.5 * np.linalg.norm(np.cross(edge1, edge2), axis=1)
        return Quadrature(triangles.mean(axis=1), areas, normals[parent], self._patch[self._keep][parent], self.patch_names)

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        x = _points(points, 3)
        if self._box is not None:
            return np.all((x >= self._box[0]) & (x < self._box[1]), axis=1)
        lo, hi = self.bounds
        near = np.all((x >= lo) & (x <= hi), axis=1)
        inside = np.zeros(len(x), bool)
        if np.any(near):
            inside[near] = self.mesh.contains(x[near])
        return inside

    @property
    def bounds(self) -> NDArray[np.float64]:
        return np.asarray(self.mesh.bounds, np.float64)

    @property
    def volume(self) -> float:
        return float(self.mesh.volume)

    def __repr__(self) -> str:
        return f"MeshSurface({self.name!r}, {len(self.mesh.faces)} faces, area {self.mesh.area:.4g} m^2, volume {self.volume:.4g} m^3)"


class PolylineSurface(ControlSurface):
    """A closed polyline (2D): segments a -> b, oriented counter-clockwise so
    the outward normal of each is (dy, -dx) / length, d = b - a. Several
    loops are allowed (e.g. an annulus: inner loop clockwise)."""

    def __init__(self, segments: ArrayLike, patch: Optional[ArrayLike] = None, patch_names: Sequence[str] = ("surface",),
                 box_bounds: Optional[ArrayLike] = None, name: str = "polyline") -> None:
        seg = np.array(segments, dtype=np.float64)
        if seg.ndim != 3 or seg.shape[1:] != (2, 2):
            raise ValueError(f"segments: expected shape (S, 2, 2), got {seg.shape}")
        if len(seg) == 0:
            raise ValueError(f"control surface {name!r} has no segments")
        if not np.all(np.isfinite(seg)):
            raise ValueError(f"control surface {name!r} has non-finite coordinates")
        self.dim = 2
        self.name = name
        self.patch_names = tuple(patch_names)
        patch = np.zeros(len(seg), np.int64) if patch is None else np.asarray(patch, np.int64).copy()
        if patch.shape != (len(seg),):
            raise ValueError(f"patch: expected one label per segment ({len(seg)}), got shape {patch.shape}")
        size = float(np.linalg.norm(seg.reshape(-1, 2).max(axis=0) - seg.reshape(-1, 2).min(axis=0)))
        length = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
        degenerate = length <= DEGENERATE_FRACTION * size
        if np.all(degenerate):
            raise ValueError(f"control surface {name!r}: every segment has zero length")
        if np.any(degenerate):
            warnings.warn(f"control surface {name!r}: {np.count_nonzero(degenerate)} degenerate segments (zero length) dropped",
                          SurfaceWarning, stacklevel=3)
            seg, patch = seg[~degenerate], patch[~degenerate]
        loose = _loose_ends(seg, 1e-9 * size)
        if loose:
            self._segments, self._patch = seg, patch
            self._check_closed(self.quadrature(), extra=f"{loose} segment ends meet no segment start "
                                                        "(an open polyline, or segments pointing both ways)")
        signed = 0.5 * float(np.sum(seg[:, 0, 0] * seg[:, 1, 1] - seg[:, 1, 0] * seg[:, 0, 1]))
        if not abs(signed) > DEGENERATE_FRACTION * size * size:
            raise ValueError(f"control surface {name!r} encloses no area (signed area {signed:.3g} m^2)")
        if signed < 0:
            seg = seg[:, ::-1]
            warnings.warn(f"control surface {name!r}: normals pointed inward (clockwise loop, enclosed area < 0); flipped them outward",
                          SurfaceWarning, stacklevel=3)
        self._segments = seg
        self._patch = patch
        self._area = abs(signed)
        self._box = None if box_bounds is None else np.asarray(box_bounds, np.float64)
        self._check_closed(self.quadrature())

    @property
    def segments(self) -> NDArray[np.float64]:
        """(S, 2, 2): segment start and end points, counter-clockwise."""
        return self._segments.copy()

    def quadrature(self, refine: int = 0, max_edge: Optional[float] = None) -> Quadrature:
        refine = _levels(refine)
        a, b = self._segments[:, 0], self._segments[:, 1]
        length = np.linalg.norm(b - a, axis=1)
        pieces = np.ones(len(a), np.int64)
        if max_edge is not None:
            pieces = np.maximum(1, np.ceil(length / _positive("max_edge", max_edge) - 1e-9)).astype(np.int64)
        pieces = pieces * 2**refine
        parent = np.repeat(np.arange(len(a)), pieces)
        # Position of each piece along its segment: (k + 1/2) / pieces.
        first = np.concatenate([[0], np.cumsum(pieces)[:-1]])
        k = np.arange(parent.size) - first[parent]
        s = ((k + 0.5) / pieces[parent])[:, None]
        d = b - a
        points = a[parent] + s * d[parent]
        normals = np.stack([d[:, 1], -d[:, 0]], axis=1) / length[:, None]
        return Quadrature(points, (length / pieces)[parent], normals[parent], self._patch[parent], self.patch_names)

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Even-odd rule over all segments (any number of loops), vectorised
        in chunks; boxes use lo <= x < hi."""
        x = _points(points, 2)
        if self._box is not None:
            return np.all((x >= self._box[0]) & (x < self._box[1]), axis=1)
        lo, hi = self.bounds
        near = np.flatnonzero(np.all((x >= lo) & (x <= hi), axis=1))
        inside = np.zeros(len(x), bool)
        a, b = self._segments[:, 0], self._segments[:, 1]
        for start in range(0, len(near), _CONTAINS_CHUNK):
            idx = near[start:start + _CONTAINS_CHUNK]
            px, py = x[idx, 0:1], x[idx, 1:2]
            straddles = (a[:, 1] > py) != (b[:, 1] > py)
            with np.errstate(divide="ignore", invalid="ignore"):
                x_cross = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
            crossings = np.count_nonzero(straddles & (px < x_cross), axis=1)
            inside[idx] = crossings % 2 == 1
        return inside

    @property
    def bounds(self) -> NDArray[np.float64]:
        pts = self._segments.reshape(-1, 2)
        return np.stack([pts.min(axis=0), pts.max(axis=0)])

    @property
    def volume(self) -> float:
        return self._area

    def __repr__(self) -> str:
        length = np.linalg.norm(self._segments[:, 1] - self._segments[:, 0], axis=1).sum()
        return f"PolylineSurface({self.name!r}, {len(self._segments)} segments, length {length:.4g} m, area {self._area:.4g} m^2)"


def _levels(refine: int) -> int:
    if isinstance(refine, bool) or not isinstance(refine, (int, np.integer)) or refine < 0:
        raise ValueError(f"refine: expected a non-negative integer, got {refine!r}")
    if refine > 12:
        raise ValueError(f"refine: {refine} levels would make far too many quadrature points (at most 12)")
    return int(refine)


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: must be a positive finite length, got {value}")
    return value


def _points(points: ArrayLike, dim: int) -> NDArray[np.float64]:
    x = np.asarray(points, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != dim:
        raise ValueError(f"points: expected shape (N, {dim}), got {x.shape}")
    return x


def _split_triangles(t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Each triangle (F, 3, 3) into 4 by its edge midpoints (same orientation)."""
    a, b, c = t[:, 0], t[:, 1], t[:, 2]
    ab, bc, ca = 0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)
    return np.stack([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1), np.stack([ca, bc, c], 1), np.stack([ab, bc, ca], 1)],
                    axis=1).reshape(-1, 3, 3)


def _loose_ends(seg: NDArray[np.float64], tol: float) -> int:
    """How many segment ends have no segment start at the same point (a
    closed, consistently oriented set of loops has none)."""
    from scipy.spatial import cKDTree

    starts = cKDTree(seg[:, 0])
    distance, index = starts.query(seg[:, 1], distance_upper_bound=max(tol, 1e-300))
    matched = np.isfinite(distance)
    # Each start may serve one end only.
    used = np.bincount(index[matched], minlength=len(seg))
    return int(np.count_nonzero(~matched) + np.sum(np.clip(used - 1, 0, None)))


# Builders ---------------------------------------------------------------------------------------

def box(lo: ArrayLike, hi: ArrayLike) -> ControlSurface:
    """An axis-aligned box [lo, hi] (2 or 3 coordinates each): a rectangle
    (4 segments) in 2D, a 12-triangle trimesh box in 3D. Patches are named
    after the sides: xmin, xmax, ymin, ymax (, zmin, zmax)."""
    lo = _vector("lo", lo)
    hi = _vector("hi", hi, len(lo))
    if not np.all(hi > lo):
        raise ValueError(f"box: every upper coordinate must exceed the lower one, got lo = {_fmt(lo)}, hi = {_fmt(hi)}")
    axes = "xyz"[: len(lo)]
    names = tuple(f"{a}{side}" for a in axes for side in ("min", "max"))
    bounds = np.stack([lo, hi])
    if len(lo) == 2:
        (x0, y0), (x1, y1) = lo, hi
        corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        seg = np.stack([corners, np.roll(corners, -1, axis=0)], axis=1)
        # Segment k: bottom (ymin), right (xmax), top (ymax), left (xmin).
        patch = [names.index(n) for n in ("ymin", "xmax", "ymax", "xmin")]
        return PolylineSurface(seg, patch, names, box_bounds=bounds, name="box")
    import trimesh

    mesh = trimesh.creation.box(bounds=bounds)
    normals = mesh.face_normals
    axis = np.argmax(np.abs(normals), axis=1)
    patch = 2 * axis + (normals[np.arange(len(axis)), axis] > 0)
    return MeshSurface(mesh, patch, names, box_bounds=bounds, name="box")


def sphere(center: ArrayLike, radius: float, subdivisions: int = 3, segments: Optional[int] = None) -> ControlSurface:
    """A sphere of ``radius`` [m] about ``center``: a trimesh icosphere
    (20 * 4^subdivisions faces) in 3D; in 2D a regular polygon (a circle) of
    ``segments`` sides (default 20 * 2^subdivisions). The faces' vertices lie
    on the sphere, so the enclosed volume is slightly less than the sphere's."""
    center = _vector("center", center)
    radius = _positive("radius", radius)
    if len(center) == 2:
        n = int(segments) if segments is not None else 20 * 2**int(subdivisions)
        if n < 3:
            raise ValueError(f"segments: a polygon needs at least 3, got {n}")
        angle = 2 * np.pi * np.arange(n) / n
        return polyline(center + radius * np.stack([np.cos(angle), np.sin(angle)], axis=1), name="circle")
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=int(subdivisions), radius=radius)
    mesh.apply_translation(center)
    return MeshSurface(mesh, name="sphere")


def polyline(vertices: ArrayLike, name: str = "polyline") -> PolylineSurface:
    """A closed 2D polyline through ``vertices`` (V, 2), joined last to first
    (a repeated closing vertex is ignored). Clockwise loops are flipped with a
    SurfaceWarning."""
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 2:
        raise ValueError(f"vertices: expected shape (V, 2), got {v.shape}")
    if len(v) > 1 and np.allclose(v[0], v[-1], rtol=0, atol=1e-12 * max(1.0, float(np.abs(v).max()))):
        v = v[:-1]
    if len(v) < 3:
        raise ValueError(f"vertices: a closed polyline needs at least 3 distinct vertices, got {len(v)}")
    return PolylineSurface(np.stack([v, np.roll(v, -1, axis=0)], axis=1), name=name)


def from_mesh(mesh, name: str = "mesh") -> MeshSurface:
    """A control surface from a trimesh.Trimesh (checked; repaired where trimesh can)."""
    return MeshSurface(mesh, name=name)


def load(path: os.PathLike | str, dim: int = 3, z: float = 0.0) -> ControlSurface:
    """Read a control surface from a file.

    3D: any mesh format trimesh reads (STL, OBJ, PLY, ...). 2D: a mesh is cut
    by the plane z = ``z`` (see :func:`section`); a .csv/.txt/.dat file is
    read as a closed polyline, one "x, y" vertex per line (lines starting
    with # are comments).
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ValueError(f"control surface file not found: {path}")
    name = os.path.basename(path)
    if dim not in (2, 3):
        raise ValueError(f"dim: must be 2 or 3, got {dim}")
    if os.path.splitext(path)[1].lower() in (".csv", ".txt", ".dat"):
        if dim != 2:
            raise ValueError(f"{name}: a polyline file describes a 2D control surface, but the run is {dim}D")
        vertices = _polyline_vertices(path, name)
        try:
            return polyline(vertices, name=name)
        except ValueError as err:
            raise ValueError(f"{name}: {err}") from None
    import trimesh

    try:
        mesh = trimesh.load(path, force="mesh", process=True)
    except Exception as err:  # trimesh raises many kinds for unreadable files
        raise ValueError(f"{name}: trimesh cannot read it as a mesh: {err}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError(f"{name}: no triangles in the file")
    if dim == 3:
        return MeshSurface(mesh, name=name)
    return section(mesh, z=z, name=name)


def _polyline_vertices(path: str, name: str) -> np.ndarray:
    """The (n, 2) vertices of a polyline file: "x, y" per line (commas in a
    .csv, blanks otherwise), lines starting with # skipped, and a first
    line of column names (such as "x,y") allowed."""
    delimiter = "," if path.lower().endswith(".csv") else None
    with open(path, encoding="utf-8", errors="replace") as f:
        lines = [line for line in f if line.strip() and not line.lstrip().startswith("#")]
    if lines:
        try:
            [float(v) for v in lines[0].replace(",", " ").split()]
        except ValueError:
            lines = lines[1:]  # column names
    try:
        vertices = np.loadtxt(lines, delimiter=delimiter, ndmin=2)
    except ValueError as err:
        raise ValueError(f"{name}: cannot read polyline vertices (x, y per line): {err}") from None
    return vertices


def section(mesh, z: float = 0.0, name: str = "section") -> PolylineSurface:
    """The closed polyline where a closed 3D mesh (a trimesh.Trimesh or a
    MeshSurface) meets the plane z = ``z``: the control surface of a 2D run.
    The mesh is checked (and repaired) first; each segment's outward normal
    comes from the face it cuts."""
    from trimesh.intersections import mesh_plane

    surface = mesh if isinstance(mesh, MeshSurface) else MeshSurface(mesh, name=name)
    m = surface.mesh
    z = float(z)
    scale = float(np.linalg.norm(m.extents))
    flat = np.all(np.abs(m.triangles[:, :, 2] - z) <= 1e-9 * scale, axis=1)
    if np.any(flat):
        raise ValueError(f"control surface {name!r}: {np.count_nonzero(flat)} faces lie in the cutting plane z = {z:g}; "
                         "move the mesh or cut at another z")
    if not (m.bounds[0, 2] < z < m.bounds[1, 2]):
        raise ValueError(f"control surface {name!r} does not cross the plane z = {z:g} of the 2D run "
                         f"(it spans z = {m.bounds[0, 2]:.4g} to {m.bounds[1, 2]:.4g} m)")
    segments, faces = mesh_plane(m, plane_normal=[0.0, 0.0, 1.0], plane_origin=[0.0, 0.0, z], return_faces=True)
    if len(segments) == 0:
        raise ValueError(f"control surface {name!r} does not cross the plane z = {z:g}")
    seg = np.asarray(segments)[:, :, :2]
    d = seg[:, 1] - seg[:, 0]
    normal = m.face_normals[faces][:, :2]
    backwards = d[:, 1] * normal[:, 0] - d[:, 0] * normal[:, 1] < 0
    seg[backwards] = seg[backwards, ::-1]
    return PolylineSurface(seg, name=f"{name} at z = {z:g}")
