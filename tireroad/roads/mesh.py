"""Mesh roads: a triangle surface (``.obj``, ``.stl``, ``.ply`` through trimesh, or an Adams
3D shell ``.rdf``, see `shell`) queried for the top surface under each point.

Height is what a ray cast straight down from above the mesh's highest point hits
first, so a bridge deck wins over the ground beneath it. Normals are the (upward)
face normals, friction is a factor per face (the PLY face property ``mu`` when the
file carries one, else 1).

Units and orientation. Mesh files carry no units and no up axis, so a file's
coordinates are metres with z up unless told otherwise, by the `load_mesh` options
``units`` (any length unit of `tireroad.formats.units`: 'm', 'cm', 'mm', 'in', ...) and
``up`` ('z', or 'y' for the y-up exports of many 3D tools), or by a sidecar file
next to the mesh, the mesh's name plus ``.toml`` (``pave.obj.toml``)::

    units = "mm"
    up = "y"

An option given to `load_mesh` (``--road-units``/``--road-up`` on the command line)
wins over the sidecar. A y-up file is turned to z up by a +90 deg rotation about x:
(x, y, z) -> (x, -z, y), which keeps x forward and the triangles' winding. A mesh
that is implausible as a road in metres (`check_scale`: longer than `MAX_LENGTH`,
or more than `MAX_RELIEF` of relief within `RELIEF_TILE`) gets a `RoadUnitsWarning`
naming the unit that fits and the option to set; a mesh whose triangles are all
vertical and face y is refused with "looks y-up".

Two backends answer "which face is on top at (x, y)" behind one interface, as in
trimesh's ``ray`` module:

* ``"grid"`` (exact, pure numpy): a regular 2D grid of cells in x-y, each listing
  the triangles whose bounding box overlaps it; a query gathers the candidates of
  its cell and tests them all at once with barycentric coordinates.
* ``"embree"``: embreex through ``trimesh.ray.ray_pyembree`` (single precision
  rays; only the face index is taken from Embree, the height is computed in double
  precision on that face).

Both give the height on the chosen face from the same double-precision formula,
so they agree to rounding wherever Embree picks the right face. Embree picks it in
single precision, so within ~1e-7 of the mesh size of an edge (2 µm at x = 30 m)
it may take the neighbour: the same height on a smooth surface, the other side of
a step at a cleat edge. The grid is the default (`DEFAULT_BACKEND`): it decides in
double precision and measured as fast as the raw Embree cast for batches of
thousands of points (``tireroad bench --only roads``).
"""

from __future__ import annotations

import math
import re
import tomllib
import warnings
from pathlib import Path

import numpy as np

from tireroad import jit
from tireroad.errors import RoadError, UnitError
from tireroad.formats.units import unit_factor
from tireroad.roads.base import Road, RoadQuery, off_road
from tireroad.roads.load import register

# A face whose upward normal component is below this is vertical: it has no area in
# x-y and is never "the surface under a point" (cleat sides, pothole walls).
VERTICAL_NZ = 1e-9
# Barycentric tolerance of the inside test (dimensionless), so a point on an edge
# shared by two triangles is inside both rather than neither.
BARY_EPS = 1e-10
# Points per chunk of the grid backend (bounds the candidate arrays' memory).
CHUNK = 65536
# Friction column names looked for in a PLY face element.
MU_NAMES = ("mu", "friction", "mu_factor")

DEFAULT_BACKEND = "grid"

# Units and up axis (see the module doc).
UP_AXES = ("z", "y")
SIDECAR_SUFFIX = ".toml"             # pave.obj -> pave.obj.toml
SIDECAR_KEYS = ("units", "up")
# A road mesh in metres is at most this long (m; the longest proving-ground loops are
# ~10 km) ...
MAX_LENGTH = 10_000.0
# ... and has at most this relief (m) within a RELIEF_TILE x RELIEF_TILE m tile, measured
# about the tile's best-fit plane, so that the grade of a hill road does not count.
MAX_RELIEF = 5.0
RELIEF_TILE = 100.0
# Units a file that is implausible in metres is tested in, to name the likely one.
GUESS_UNITS = ("mm", "cm", "in")
# A typical test road length (m): of the units that make a mesh plausible, the one
# whose length comes closest to it (in ratio) is named first.
TYPICAL_LENGTH = 50.0


class RoadUnitsWarning(UserWarning):
    """A mesh whose size, relief or orientation suggests wrong units or a wrong up axis."""


# ----------------------------------------------------------------------------- checks
def check_mesh(vertices: np.ndarray, faces: np.ndarray, face_mu: np.ndarray | None,
               path=None, vertex_names=None) -> None:
    """Raise a `RoadError` for an empty, NaN, badly indexed or degenerate mesh.

    Parameters
    ----------
    vertices : ndarray, m, shape (V, 3)
    faces : ndarray of int, shape (F, 3)
    face_mu : ndarray, shape (F,), or None
    vertex_names : ndarray, optional
        How vertices are called in messages (shell node ids); default the index.
    """
    if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0:
        raise RoadError("mesh has no vertices; expected a triangle surface", path)
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
        raise RoadError("mesh has no triangles; expected a triangle surface", path)
    name = (lambda i: f"vertex {i}") if vertex_names is None else \
        (lambda i: f"node {int(vertex_names[i])}")
    bad = ~np.isfinite(vertices).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise RoadError(f"{int(bad.sum())} vertices have NaN or infinite coordinates "
                        f"(first: {name(i)} = {vertices[i].tolist()}); expected finite numbers",
                        path)
    if faces.min() < 0 or faces.max() >= len(vertices):
        i = int(np.flatnonzero((faces < 0).any(axis=1) | (faces >= len(vertices)).any(axis=1))[0])
        raise RoadError(f"triangle {i} refers to vertex {faces[i].tolist()} but the mesh has "
                        f"{len(vertices)} vertices", path)
    # Zero area: the triangle's height over its longest edge is below rounding (1e-12).
    area2 = np.linalg.norm(face_cross(vertices, faces), axis=1)
    v0, v1, v2 = (vertices[faces[:, k]] for k in range(3))
    longest2 = np.max([((v1 - v0) ** 2).sum(1), ((v2 - v1) ** 2).sum(1), ((v0 - v2) ** 2).sum(1)], axis=0)
    degenerate = area2 <= 1e-12 * longest2
    if degenerate.all():
        raise RoadError(f"mesh is degenerate: all {len(faces)} triangles have zero area; "
                        "expected a surface", path)
    if degenerate.any():
        i = int(np.flatnonzero(degenerate)[0])
        raise RoadError(f"{int(degenerate.sum())} degenerate (zero-area) triangles, first is "
                        f"triangle {i} with " + ", ".join(name(j) for j in faces[i])
                        + "; expected three distinct, non-collinear corners", path)
    if face_mu is not None:
        badmu = ~np.isfinite(face_mu) | (face_mu < 0)
        if badmu.any():
            i = int(np.flatnonzero(badmu)[0])
            raise RoadError(f"triangle {i} has friction factor mu = {float(face_mu[i])!r}; "
                            "expected a finite number >= 0", path)


def face_cross(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(v1 - v0) x (v2 - v0) per face: twice the area times the unit normal, shape (F, 3)."""
    v0, v1, v2 = (vertices[faces[:, k]] for k in range(3))
    return np.cross(v1 - v0, v2 - v0)


def rows_of_three(array: np.ndarray, what: str, expected: str, path=None) -> np.ndarray:
    """``array`` as rows of three: (n, 3) as given, flat with a multiple of 3 entries reshaped.

    Anything else (a file whose vertices come back with one or two columns) is a `RoadError`.
    """
    if array.size == 0:
        return array.reshape(0, 3)
    if array.ndim == 2 and array.shape[1] == 3:
        return array
    if array.ndim == 1 and array.size % 3 == 0:
        return array.reshape(-1, 3)
    shape = " x ".join(str(n) for n in array.shape)
    raise RoadError(f"the {what} come as an array of {shape}; expected {expected}", path)


def looks_y_up(path) -> str:
    """The hint for a mesh file that faces y: the options that turn it z up."""
    side = sidecar_path(path).name if path is not None else "NAME.obj.toml"
    return ("the triangles face y: the file looks y-up (as 3D tools often export): use --road-up y "
            f"(or up = \"y\" in {side}, load_road(..., up='y'))")


def faces_y(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Area fraction of the triangles that face more along y than along z (0..1)."""
    cross = face_cross(vertices, faces)
    area = np.linalg.norm(cross, axis=1)
    total = area.sum()
    return float(area[np.abs(cross[:, 1]) > np.abs(cross[:, 2])].sum() / total) if total > 0 else 0.0


# ----------------------------------------------------------------------------- geometry
class FaceTable:
    """Per-face constants for barycentric tests and heights of the non-vertical faces.

    ``coef[k]`` holds, for walkable face ``ids[k]``: x0, y0 of its first corner, the
    rows of the inverse 2x2 matrix of its x-y edges (4 numbers), z0 and the two edge
    height differences, so that for a point (x, y)::

        u = (x - x0) * i00 + (y - y0) * i01      v = (x - x0) * i10 + (y - y0) * i11
        inside = u >= 0, v >= 0, u + v <= 1      z = z0 + u * dz1 + v * dz2
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        cross = face_cross(vertices, faces)
        nz = cross[:, 2] / np.linalg.norm(cross, axis=1)
        self.ids = np.flatnonzero(np.abs(nz) > VERTICAL_NZ)
        f = faces[self.ids]
        p0, p1, p2 = (vertices[f[:, k]] for k in range(3))
        e1, e2 = p1 - p0, p2 - p0
        det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        self.coef = np.column_stack([                  # C-contiguous: grid_query_kernel reads it flat
            p0[:, 0], p0[:, 1],
            e2[:, 1] / det, -e2[:, 0] / det,      # u row
            -e1[:, 1] / det, e1[:, 0] / det,      # v row
            p0[:, 2], e1[:, 2], e2[:, 2]])
        self.lo = np.minimum(np.minimum(p0, p1), p2)[:, :2]
        self.hi = np.maximum(np.maximum(p0, p1), p2)[:, :2]

    def barycentric(self, k: np.ndarray, x: np.ndarray, y: np.ndarray):
        """(u, v, z) of points (x, y) in walkable faces ``k`` (indices into ``ids``)."""
        c = self.coef[k]
        dx, dy = x - c[:, 0], y - c[:, 1]
        u = dx * c[:, 2] + dy * c[:, 3]
        v = dx * c[:, 4] + dy * c[:, 5]
        return u, v, c[:, 6] + u * c[:, 7] + v * c[:, 8]


class GridBackend:
    """Exact top-face search: a uniform x-y grid of cells listing overlapping triangles."""

    name = "grid"

    def __init__(self, table: FaceTable, vertices: np.ndarray, faces: np.ndarray):
        self.table = table
        lo, hi = table.lo, table.hi
        self.origin = lo.min(axis=0)
        span = np.maximum(hi.max(axis=0) - self.origin, 1e-9)
        n = len(lo)
        # Cells about half a typical triangle in each direction (anisotropic, so long thin
        # triangles of a road grid stay ~4.5 candidates per query: 2·(1 + 1/2)²).
        ext = np.maximum(hi - lo, 1e-12)
        h = 0.5 * np.median(ext, axis=0)
        # ... but not more cells than ~4 per triangle, nor more than 4096 along an axis.
        grow = np.sqrt(np.prod(span / h) / (4 * n + 1024))
        h = np.maximum(h * max(1.0, grow), span / 4096)
        while True:
            shape = np.ceil(span / h).astype(np.int64) + 1
            i0 = self._cell(lo, h, shape)
            i1 = self._cell(hi, h, shape)
            counts = np.prod(i1 - i0 + 1, axis=1)
            if counts.sum() <= max(16 * n, 2_000_000):
                break
            h = h * 1.5
        self.h, self.shape = h, shape
        # Expand each face over its cell rectangle (CSR by cell, vectorized).
        total = int(counts.sum())
        face = np.repeat(np.arange(n), counts)
        k = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
        wx = (i1[:, 0] - i0[:, 0] + 1)[face]
        cx = i0[face, 0] + k % wx
        cy = i0[face, 1] + k // wx
        cell = cy * shape[0] + cx
        order = np.argsort(cell, kind="stable")
        self.cell_faces = face[order].astype(np.intp)
        self.uv_cols = tuple(np.ascontiguousarray(table.coef[:, i]) for i in range(6))
        self.z_cols = tuple(np.ascontiguousarray(table.coef[:, i]) for i in range(6, 9))
        self.cell_start = np.concatenate([[0], np.cumsum(np.bincount(cell, minlength=int(np.prod(shape))))])

    def _cell(self, xy: np.ndarray, h: float, shape: np.ndarray) -> np.ndarray:
        return np.clip(np.floor((xy - self.origin) / h).astype(np.int64), 0, shape - 1)

    def top_face(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Index into ``table.ids`` of the highest face containing each point, or -1."""
        out = np.full(len(x), -1, dtype=np.int64)
        for s in range(0, len(x), CHUNK):
            out[s:s + CHUNK] = self._top_chunk(x[s:s + CHUNK], y[s:s + CHUNK])
        return out

    def _top_chunk(self, x, y):
        n = len(x)
        result = np.full(n, -1, dtype=np.int64)
        fx = (x - self.origin[0]) / self.h[0]
        fy = (y - self.origin[1]) / self.h[1]
        ok = (fx >= 0) & (fy >= 0) & (fx < self.shape[0]) & (fy < self.shape[1])  # NaN -> False
        pts = np.flatnonzero(ok)
        if not len(pts):
            return result
        cell = fy[pts].astype(np.int64) * self.shape[0] + fx[pts].astype(np.int64)
        start = self.cell_start[cell]
        count = self.cell_start[cell + 1] - start
        m = int(count.sum())
        if not m:
            return result
        # One (point, candidate face) pair per cell entry, grouped by point.
        seg = np.cumsum(count) - count
        which = np.repeat(np.arange(len(pts)), count)
        cand = self.cell_faces[np.repeat(start - seg, count) + np.arange(m)]
        px, py = x[pts][which], y[pts][which]
        x0, y0, a, b, c, d = (col[cand] for col in self.uv_cols)
        dx, dy = px - x0, py - y0
        u = dx * a + dy * b
        v = dx * c + dy * d
        ins = np.flatnonzero((u >= -BARY_EPS) & (v >= -BARY_EPS) & (u + v <= 1.0 + BARY_EPS))
        if not len(ins):
            return result
        # Heights only where inside; the highest wins (a bridge deck over the ground).
        wi, ci = which[ins], cand[ins]
        z0, dz1, dz2 = (col[ci] for col in self.z_cols)
        z = z0 + u[ins] * dz1 + v[ins] * dz2
        first = np.flatnonzero(np.concatenate([[True], wi[1:] != wi[:-1]]))
        if len(first) == len(wi):                      # one face per point: nothing to choose
            result[pts[wi]] = ci
            return result
        zmax = np.maximum.reduceat(z, first)
        rank = np.cumsum(np.concatenate([[True], wi[1:] != wi[:-1]])) - 1
        best = np.where(z == zmax[rank], ci, -1)
        result[pts[wi[first]]] = np.maximum.reduceat(best, first)
        return result


@jit.kernel
def grid_query_kernel(x, y, origin, h, shape, cell_start, cell_faces, coef, face_normal, walk_mu):
    """`GridBackend.top_face` and `MeshRoad.query` in one loop over the points (compiled).

    Same candidates in the same order, the same barycentric test and heights, the
    highest face wins and among equal heights the larger index (as ``reduceat`` does).

    Written for the generated code: the grid's constants in locals, ``coef`` (C-contiguous,
    9 per face) read flat at ``9 k + c`` with unsigned indices (no negative-index
    wraparound per read), every output written once per point (no prior fill).
    """
    n = x.shape[0]
    z, normal, mu, inside = np.empty(n), np.empty((n, 3)), np.empty(n), np.empty(n, np.bool_)
    ox, oy, hx, hy = origin[0], origin[1], h[0], h[1]
    nx, ny = shape[0], shape[1]
    fnx, fny, unx = float(nx), float(ny), np.uint64(nx)
    cf = coef.reshape(coef.size)
    nine, one = np.uint64(9), np.uint64(1)
    for i in range(n):
        xi, yi = x[i], y[i]
        fx = (xi - ox) / hx
        fy = (yi - oy) / hy
        best, zbest = -1, -math.inf
        if fx >= 0 and fy >= 0 and fx < fnx and fy < fny:                    # NaN: outside
            cell = np.uint64(np.int64(fy)) * unx + np.uint64(np.int64(fx))
            for j in range(np.uint64(cell_start[cell]), np.uint64(cell_start[cell + one])):
                k = np.int64(cell_faces[j])
                r = np.uint64(k) * nine
                dx, dy = xi - cf[r], yi - cf[r + one]
                u = dx * cf[r + np.uint64(2)] + dy * cf[r + np.uint64(3)]
                v = dx * cf[r + np.uint64(4)] + dy * cf[r + np.uint64(5)]
                if u >= -BARY_EPS and v >= -BARY_EPS and u + v <= 1.0 + BARY_EPS:
                    zk = cf[r + np.uint64(6)] + u * cf[r + np.uint64(7)] + v * cf[r + np.uint64(8)]
                    if best < 0 or zk > zbest or (zk == zbest and k > best):
                        best, zbest = k, zk
        if best >= 0:
            z[i], mu[i], inside[i] = zbest, walk_mu[best], True
            normal[i, 0], normal[i, 1], normal[i, 2] = (face_normal[best, 0], face_normal[best, 1],
                                                        face_normal[best, 2])
        else:
            z[i], mu[i], inside[i] = np.nan, 0.0, False
            normal[i, 0], normal[i, 1], normal[i, 2] = 0.0, 0.0, 1.0
    return z, normal, mu, inside


class EmbreeBackend:
    """Top-face search by Embree rays cast straight down from above the mesh."""

    name = "embree"

    def __init__(self, table: FaceTable, vertices: np.ndarray, faces: np.ndarray):
        try:
            import trimesh
            from trimesh.ray.ray_pyembree import RayMeshIntersector
        except ImportError as exc:  # embreex missing
            raise RoadError(f"mesh backend 'embree' needs embreex ({exc}); "
                            "use backend='grid'") from None
        sub = trimesh.Trimesh(vertices, faces[table.ids], process=False, validate=False)
        self.intersector = RayMeshIntersector(sub)
        self.z_start = float(vertices[:, 2].max()) + 1.0 + 1e-3 * float(np.ptp(vertices))
        self.table = table

    def rays(self, x: np.ndarray, y: np.ndarray):
        """Origins above the mesh and downward directions for points (x, y), float32."""
        origins = np.empty((len(x), 3), dtype=np.float32)
        origins[:, 0], origins[:, 1], origins[:, 2] = x, y, self.z_start
        directions = np.zeros_like(origins)
        directions[:, 2] = -1.0
        return origins, directions

    def top_face(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Index into ``table.ids`` of the first face hit from above, or -1."""
        out = np.full(len(x), -1, dtype=np.int64)
        ok = np.isfinite(x) & np.isfinite(y)
        if ok.any():
            origins, directions = self.rays(x[ok], y[ok])
            out[ok] = self.intersector.intersects_first(origins, directions)
        return out


BACKENDS = {"grid": GridBackend, "embree": EmbreeBackend}


# ----------------------------------------------------------------------------- the road
class MeshRoad(Road):
    """A road given as a triangle surface: top surface under each point.

    Parameters
    ----------
    vertices : array_like, m, shape (V, 3)
    faces : array_like of int, shape (F, 3)
        Corner indices into ``vertices``.
    face_mu : array_like, shape (F,), optional
        Friction factor per face (default 1).
    path : str, optional
        The file it came from (for messages and `describe`).
    backend : {"grid", "embree"}, optional
        Top-face search (default `DEFAULT_BACKEND`).
    kind : str
        Name shown by `describe` ("mesh", "3D shell").
    vertex_names : array_like, optional
        Names of vertices in messages (the node ids of a shell file).
    """

    kind = "mesh"

    def __init__(self, vertices, faces, face_mu=None, path=None, backend=None, kind="mesh",
                 vertex_names=None, units="m (mesh files carry no units; metres assumed)"):
        self.path = None if path is None else str(path)
        self.kind = kind
        self.units = units
        self.warnings: list[str] = []
        try:
            vertices = np.asarray(vertices, dtype=float)
            faces = np.asarray(faces)
        except (TypeError, ValueError) as exc:
            raise RoadError(f"mesh arrays are not numeric ({exc})", path) from None
        if faces.size and not np.issubdtype(faces.dtype, np.integer):
            raise RoadError("triangle corner indices are not integers", path)
        faces = rows_of_three(faces, "triangle corner indices", "three corners per triangle",
                              path).astype(np.int64)
        vertices = rows_of_three(vertices, "vertex coordinates", "x, y, z per vertex", path)
        mu = None if face_mu is None else np.asarray(face_mu, dtype=float).reshape(-1)
        if mu is not None and len(mu) != len(faces):
            raise RoadError(f"{len(mu)} friction factors for {len(faces)} triangles", path)
        check_mesh(vertices, faces, mu, path, vertex_names)
        self.vertices, self.faces = vertices, faces
        self.face_mu = np.ones(len(faces)) if mu is None else mu
        self.table = FaceTable(vertices, faces)
        if not len(self.table.ids):
            raise RoadError("mesh is degenerate: every triangle is vertical, so no surface "
                            "faces up; " + (looks_y_up(path) if kind == "mesh" and faces_y(vertices, faces) > 0.5
                                            else "expected a road surface with z up"), path)
        cross = face_cross(vertices, faces[self.table.ids])
        cross *= np.sign(cross[:, 2:3])                      # upward
        self.face_normal = cross / np.linalg.norm(cross, axis=1, keepdims=True)
        self.walk_mu = self.face_mu[self.table.ids]
        self.backend = self.make_backend(backend or DEFAULT_BACKEND)

    def make_backend(self, name: str):
        """Build the named top-face search over this mesh."""
        if name not in BACKENDS:
            raise RoadError(f"unknown mesh backend {name!r}; expected one of "
                            + ", ".join(repr(b) for b in BACKENDS), self.path)
        return BACKENDS[name](self.table, self.vertices, self.faces)

    def top_face(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Index into ``faces`` of the top face over each point, -1 off the mesh."""
        k = self.backend.top_face(np.asarray(x, float).ravel(), np.asarray(y, float).ravel())
        return np.where(k >= 0, self.table.ids[np.maximum(k, 0)], -1)

    def query(self, x: np.ndarray, y: np.ndarray) -> RoadQuery:
        """Height, upward face normal, face mu and on-mesh flag at flat arrays of points."""
        if jit.ENABLED and isinstance(self.backend, GridBackend):
            b = self.backend
            return RoadQuery(*grid_query_kernel(
                np.asarray(x, dtype=float), np.asarray(y, dtype=float), b.origin, b.h, b.shape,
                b.cell_start, b.cell_faces, self.table.coef, self.face_normal, self.walk_mu))
        k = self.backend.top_face(x, y)
        inside = k >= 0
        kk = np.maximum(k, 0)
        z = np.full(len(x), np.nan)
        z[inside] = self.table.barycentric(k[inside], x[inside], y[inside])[2]
        q = RoadQuery(z=z, normal=self.face_normal[kk], mu=self.walk_mu[kk], inside=inside)
        return off_road(q)

    @property
    def bounds(self):
        lo, hi = self.vertices.min(axis=0), self.vertices.max(axis=0)
        return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))

    def visual_mesh(self, x_range=None, y_range=None, spacing: float = 0.05):
        """The road's own triangles (those with a corner in the region, if one is given)."""
        import trimesh

        keep = np.ones(len(self.faces), bool)
        for axis, rng in ((0, x_range), (1, y_range)):
            if rng is not None:
                c = self.vertices[self.faces, axis]
                keep &= (c.max(axis=1) >= rng[0]) & (c.min(axis=1) <= rng[1])
        return trimesh.Trimesh(self.vertices, self.faces[keep], process=False)

    def describe(self) -> dict:
        d = super().describe()
        d.update({"units": self.units, "triangles": int(len(self.faces)),
                  "vertices": int(len(self.vertices)),
                  "z_range_m": [float(self.vertices[:, 2].min()), float(self.vertices[:, 2].max())],
                  "mu_range": [float(self.face_mu.min()), float(self.face_mu.max())],
                  "backend": self.backend.name})
        if self.warnings:
            d["warnings"] = list(self.warnings)
        return d


# ----------------------------------------------------------------------------- files
def ply_face_mu(mesh) -> np.ndarray | None:
    """The friction column of a PLY file's face element, if it has one."""
    raw = getattr(mesh, "metadata", {}).get("_ply_raw")
    if not raw or "face" not in raw:
        return None
    data = raw["face"].get("data")
    names = data.keys() if isinstance(data, dict) else (data.dtype.names or ())
    for n in MU_NAMES:
        if n in names:
            return np.asarray(data[n], dtype=float).reshape(-1)
    return None


def sidecar_path(path) -> Path:
    """The options file of a mesh: its name plus ``.toml`` (``pave.obj`` -> ``pave.obj.toml``)."""
    return Path(str(path) + SIDECAR_SUFFIX)


def read_sidecar(path) -> dict:
    """``units`` and ``up`` from the mesh's sidecar file, {} when there is none.

    Raises
    ------
    RoadError
        Invalid TOML (with its line), an unknown key or a value that is not a string.
    """
    side = sidecar_path(path)
    if not side.is_file():
        return {}
    try:
        data = tomllib.loads(side.read_text(encoding="utf-8", errors="replace"))
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        raise RoadError(f"not valid TOML ({exc}); expected lines such as units = \"mm\" and "
                        "up = \"y\"", side, line=int(m.group(1)) if m else None) from None
    for key, value in data.items():
        if key not in SIDECAR_KEYS:
            raise RoadError(f"unknown key {key!r}; expected " + ", ".join(SIDECAR_KEYS), side, key=key)
        if not isinstance(value, str):
            raise RoadError(f"value {value!r} is not a string; expected e.g. "
                            + ('units = "mm"' if key == "units" else 'up = "y"'), side, key=key)
    return {k: (v, side) for k, v in data.items()}


def mesh_options(path, units=None, up=None):
    """Length factor (to m), unit name, up axis and their sources for one mesh file.

    An option given here wins over the sidecar's (`read_sidecar`); default metres, z up.
    """
    side = read_sidecar(path)
    chosen = {}
    for key, given, default in (("units", units, "m"), ("up", up, "z")):
        value, source = (given, None) if given is not None else side.get(key, (default, None))
        chosen[key] = (str(value).strip(), source)
    (unit, unit_src), (axis, axis_src) = chosen["units"], chosen["up"]
    try:
        factor = unit_factor("length", unit)
    except UnitError as exc:
        raise RoadError(f"units: {exc.message}", unit_src, key="units") from None
    if axis.lower() not in UP_AXES:
        raise RoadError(f"up {axis!r}: expected one of " + ", ".join(repr(a) for a in UP_AXES),
                        axis_src, key="up")
    return factor, unit, axis.lower(), unit_src or axis_src


def to_z_up(vertices: np.ndarray, factor: float, up: str) -> np.ndarray:
    """File coordinates in metres with z up: scaled by ``factor``, y-up turned by (x, -z, y)."""
    v = np.asarray(vertices, dtype=float) * factor
    if up == "y":
        v = np.column_stack([v[:, 0], -v[:, 2], v[:, 1]])
    return v


def tile_relief(vertices: np.ndarray, tile: float = RELIEF_TILE) -> float:
    """Largest peak-to-peak height (m) about the best-fit plane of a ``tile`` x ``tile`` m tile.

    Tiles are a regular x-y grid from the mesh's corner; the plane of each tile is the
    least-squares z = a + b dx + c dy of its vertices (dx, dy from the tile centre).
    """
    xy, z = vertices[:, :2], vertices[:, 2]
    ij = np.floor((xy - xy.min(axis=0)) / tile).astype(np.int64)
    _, t = np.unique(ij[:, 0] * (ij[:, 1].max() + 1) + ij[:, 1], return_inverse=True)
    t = t.ravel()
    d = xy - (xy.min(axis=0) + (ij + 0.5) * tile)
    basis = np.column_stack([np.ones(len(z)), d])                      # (V, 3)
    n = t.max() + 1
    normal = np.zeros((n, 3, 3))
    rhs = np.zeros((n, 3))
    for a in range(3):
        rhs[:, a] = np.bincount(t, basis[:, a] * z, n)
        for b in range(3):
            normal[:, a, b] = np.bincount(t, basis[:, a] * basis[:, b], n)
    coef = np.einsum("tij,tj->ti", np.linalg.pinv(normal), rhs)
    resid = z - (basis * coef[t]).sum(axis=1)
    hi, lo = np.full(n, -np.inf), np.full(n, np.inf)
    np.maximum.at(hi, t, resid)
    np.minimum.at(lo, t, resid)
    return float((hi - lo).max())


def scale_problem(vertices: np.ndarray) -> tuple[float, float] | None:
    """(length, relief) in m when the mesh is implausible as a road in metres, else None."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    length = float(max(hi[0] - lo[0], hi[1] - lo[1]))
    relief = tile_relief(vertices) if hi[2] - lo[2] > MAX_RELIEF else float(hi[2] - lo[2])
    return (length, relief) if length > MAX_LENGTH or relief > MAX_RELIEF else None


def likely_units(length: float, relief: float, factor: float) -> list[str]:
    """The `GUESS_UNITS` that make the mesh plausible, the length nearest `TYPICAL_LENGTH`
    (in ratio) first. ``factor`` is the unit the file was read in (to m)."""
    found = []
    for name in GUESS_UNITS:
        f = unit_factor("length", name) / factor
        if f != 1.0 and 1.0 <= length * f <= MAX_LENGTH and relief * f <= MAX_RELIEF:
            found.append((abs(math.log(length * f / TYPICAL_LENGTH)), name))
    return [name for _, name in sorted(found)]


def _size(vertices: np.ndarray, f: float = 1.0) -> str:
    """"X x Y m, heights A .. B m" of the mesh scaled by ``f``."""
    lo, hi = vertices.min(axis=0) * f, vertices.max(axis=0) * f
    return (f"{hi[0] - lo[0]:.6g} m x {hi[1] - lo[1]:.6g} m with heights {lo[2]:.4g} .. "
            f"{hi[2]:.4g} m")


def check_scale(vertices: np.ndarray, factor: float, unit: str, path) -> list[str]:
    """A message for a mesh implausible as a road in its units (`scale_problem`), else none."""
    problem = scale_problem(vertices)
    if problem is None:
        return []
    length, relief = problem
    side = sidecar_path(path).name
    what = []
    if length > MAX_LENGTH:
        what.append(f"{length / 1e3:.4g} km long (a road: at most {MAX_LENGTH / 1e3:g} km)")
    if relief > MAX_RELIEF:
        what.append(f"{relief:.3g} m of relief within {RELIEF_TILE:g} m (at most {MAX_RELIEF:g} m)")
    message = (f"read in {unit}, the mesh is " + " and ".join(what) + f": {_size(vertices)}, "
               "implausible for a road")
    guesses = likely_units(length, relief, factor)
    if not guesses:
        return [message + f"; check the file's units (--road-units UNIT, or units = \"UNIT\" in {side})"]
    guess, others = guesses[0], guesses[1:]
    f = unit_factor("length", guess) / factor
    also = "".join(f"; or {u}: {length * unit_factor('length', u) / factor:.4g} m long" for u in others)
    return [message + f"; it looks like {guess} (then {_size(vertices, f)}{also}): use --road-units "
            f"{guess} (or units = \"{guess}\" in {side}, load_road(..., units='{guess}'))"]


@register(extensions=(".obj", ".stl", ".ply"), options=("units", "up"))
def load_mesh(path: str, backend: str | None = None, units: str | None = None,
              up: str | None = None) -> MeshRoad:
    """Read a mesh file through trimesh (no processing: faces keep their file order).

    Parameters
    ----------
    path : str
    backend : {"grid", "embree"}, optional
    units : str, optional
        Length unit of the file's coordinates ('m', 'cm', 'mm', 'in', ... any name of
        `tireroad.formats.units`); default the sidecar's, else metres.
    up : {"z", "y"}, optional
        The file's up axis; default the sidecar's, else z.

    Warns
    -----
    RoadUnitsWarning
        The mesh is implausible as a road in its units, or most of it faces y while z is up.
    """
    import trimesh

    factor, unit, axis, source = mesh_options(path, units, up)
    try:
        loaded = trimesh.load(path, process=False, force="mesh")
    except Exception as exc:  # trimesh raises many types for malformed files
        raise RoadError(f"trimesh cannot read the mesh ({type(exc).__name__}: {exc}); "
                        "expected a valid .obj/.stl/.ply triangle mesh", path) from None
    if not isinstance(loaded, trimesh.Trimesh):
        raise RoadError("file holds no triangle mesh; expected a triangle surface", path)
    mu = ply_face_mu(loaded)
    if mu is None:
        mu = (getattr(loaded, "face_attributes", None) or {}).get("mu")
    if mu is not None and len(mu) != len(loaded.faces):
        # trimesh triangulated polygons: the per-polygon mu no longer lines up.
        raise RoadError(f"face property mu has {len(mu)} values for {len(loaded.faces)} "
                        "triangles; expected triangles only when faces carry mu", path)
    vertices = rows_of_three(np.asarray(loaded.vertices, dtype=float), "vertex coordinates",
                             "x, y, z per vertex", path)
    described = (f"{unit} (converted to m)" if factor != 1.0 else f"{unit}") \
        + ("" if axis == "z" else ", y up (turned to z up)") \
        + (f", from {source.name}" if source is not None else "") \
        + ("" if (factor, axis, source) != (1.0, "z", None) else
           " (mesh files carry no units: metres and z up assumed)")
    try:
        road = MeshRoad(to_z_up(vertices, factor, axis), loaded.faces, mu, path=path, backend=backend,
                        units=described)
    except RoadError as exc:
        if axis != "y" or "every triangle is vertical" not in exc.message:
            raise
        raise RoadError("turned from y up, every triangle is vertical, so no surface faces up; the "
                        f"file looks z-up: leave out --road-up y (and up = \"y\" in "
                        f"{sidecar_path(path).name})", path) from None
    road.warnings = check_scale(road.vertices, factor, unit, path)
    if axis == "z" and faces_y(road.vertices, road.faces) > 0.5:
        road.warnings.append("most of the mesh faces y rather than z: " + looks_y_up(path))
    for message in road.warnings:
        warnings.warn(f"{path}: {message}", RoadUnitsWarning, stacklevel=3)
    return road


def write_ply(path, vertices: np.ndarray, faces: np.ndarray, face_mu: np.ndarray | None = None,
              comment: str = "tireroad road mesh, metres") -> None:
    """Write a binary little-endian PLY with double-precision vertices and a face ``mu``."""
    vertices = np.asarray(vertices, dtype="<f8")
    faces = np.asarray(faces)
    header = ["ply", "format binary_little_endian 1.0", f"comment {comment}",
              f"element vertex {len(vertices)}", "property double x", "property double y",
              "property double z", f"element face {len(faces)}",
              "property list uchar int vertex_indices"]
    fields = [("n", "u1"), ("v", "<i4", (3,))]
    if face_mu is not None:
        header.append("property float mu")
        fields.append(("mu", "<f4"))
    header.append("end_header")
    rec = np.zeros(len(faces), dtype=fields)
    rec["n"], rec["v"] = 3, faces
    if face_mu is not None:
        rec["mu"] = face_mu
    with open(path, "wb") as fh:
        fh.write(("\n".join(header) + "\n").encode("ascii"))
        fh.write(vertices.tobytes())
        fh.write(rec.tobytes())
