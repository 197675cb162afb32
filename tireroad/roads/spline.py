"""Adams 3D spline roads (``.rdf`` with ``[MODEL] METHOD = '3D_SPLINE'``).

A smooth centre line through ``[DATA_POINTS]`` with a flat, banked cross-section
of a given width and a friction level on each side (Adams Tire "3D Spline Road";
Altair "3D Spline Road" sample file). The file as read here::

    [MODEL]
     METHOD = '3D_SPLINE'
    [GLOBAL_PARAMETERS]              ! optional
     CLOSED_ROAD = 'YES'             ! 'YES'/'NO' (default 'NO')
     WIDTH       = 8.0               ! length; used where a row's WIDTH is <= 0
     MU_LEFT     = 1.0               ! used where a row's MU_LEFT is <= 0 (default 1)
     MU_RIGHT    = 1.0
     ROAD_VERTICAL = '0.0 0.0 1.0'   ! only z up is supported
     FORWARD_DIR = 'NORMAL'          ! only NORMAL is supported
    [DATA_POINTS]
    { x  y  z  width  bank  mu_left  mu_right }
    ...

Columns X, Y, Z are required; WIDTH (length), BANK (angle), MU_LEFT, MU_RIGHT are
optional (global value, or 0 bank). An OBSTACLES column must be empty: obstacles
on spline roads are not supported (an error says so, never a silently flat road).

Geometry (our definitions where the Adams text gives none):

- The centre line C(u) = (x, y, z)(u) is a C2 cubic spline (scipy ``CubicSpline``;
  periodic for a closed road, not-a-knot for an open one) in the cumulative
  horizontal chord length u. BANK is a cubic spline too; WIDTH and MU_LEFT/RIGHT
  are linear between points.
- Station s is the 3D arc length along C from the first point (m). The lateral
  offset d is the horizontal signed distance from the centre line, positive to
  the left of the travel direction (first point to last).
- Height at (s, d): ``z = zc(s) + d tan(bank(s))``. Positive BANK turns the
  cross-section about the forward tangent by the right-hand rule: it raises the
  left edge (a left-hand curve is banked with a negative BANK).
- On road: ``|d| / cos(bank) <= width / 2`` (width measured along the banked
  cross-section) and, on an open road, the foot point lies between the ends.
  ``mu`` is MU_LEFT for d >= 0 and MU_RIGHT for d < 0.

Projection (x, y) -> (u, d): nearest of a dense sampling of the centre line
(spacing at most a tenth of the tightest radius and 0.5 m), then a few vectorized
safeguarded Newton steps on ``f(u) = (C(u) - P) . C'(u) = 0`` inside the bracket of
the neighbouring samples, each point's until its own step is within `NEWTON_TOL`: a
point's answer is that of the point alone, whatever else the query holds.

The nearest sample comes from a KD-tree (numpy path) or, compiled, from square
buckets of the samples searched ring by ring (`nearest_sample_kernel`): the same
sample (the nearest; equal distances aside), so the same answers. Compiled callers
(`tireroad.roads.compiled`) query a spline road from its record in the same kernels.
"""

from __future__ import annotations

import math

import numpy as np

from tireroad import jit
from tireroad.formats import units as U
from tireroad.errors import RoadError
from tireroad.formats.propfile import Block, PropertyFile
from tireroad.roads.base import Road, RoadQuery, normals_from_gradient, off_road
from tireroad.roads.load import register

MIN_POINTS_OPEN = 2
MIN_POINTS_CLOSED = 3
NEWTON_STEPS = 8
BUCKET_SAMPLES = 2.0   # bucket side in sample spacings (at least a quarter of the reach)
MAX_BUCKETS = 4_000_000
CLUSTER = 0.3          # m: points this close to where candidates were gathered reuse them
CANDIDATES = 4096      # gathered at most (more: the next point searches anew)
NEWTON_TOL = 1e-10     # m of centre-line parameter: converged
MAX_SAMPLES = 400_000
COLUMNS = ("X", "Y", "Z", "WIDTH", "BANK", "MU_LEFT", "MU_RIGHT", "OBSTACLES")


class SplineRoad(Road):
    """A 3D spline road: centre line, bank, width and side friction along the station.

    Parameters
    ----------
    points : ndarray (n, 3), m
        Centre-line points x, y, z (a closed road without the repeated first point).
    width : ndarray (n,), m, > 0
    bank : ndarray (n,), rad
    mu_left, mu_right : ndarray (n,), >= 0
    closed : bool
    path : str, optional
    """

    kind = "3D spline"

    def __init__(self, points, width, bank, mu_left, mu_right, closed=False, path=None):
        # scipy is imported by the spline roads that use it: every process that loads a road
        # of any kind imports this module (to register its reader), and scipy.interpolate
        # with scipy.spatial cost about 0.4 s of CPU to import (each campaign worker, each command).
        from scipy.interpolate import CubicSpline

        self.path = path
        self.closed = bool(closed)
        pts = np.asarray(points, dtype=float)
        chord = np.hypot(*np.diff(np.vstack([pts, pts[:1]]) if closed else pts, axis=0)[:, :2].T)
        self.u_nodes = np.concatenate([[0.0], np.cumsum(chord)])
        self.u_total = float(self.u_nodes[-1])
        wrap = (lambda a: np.concatenate([a, a[:1]])) if closed else (lambda a: a)
        bc = "periodic" if closed else "not-a-knot"
        self.centre = CubicSpline(self.u_nodes, wrap(pts), bc_type=bc, axis=0)
        self.bank = CubicSpline(self.u_nodes, wrap(np.asarray(bank, float)), bc_type=bc)
        self.width_nodes = wrap(np.asarray(width, float))
        self.mu_left_nodes = wrap(np.asarray(mu_left, float))
        self.mu_right_nodes = wrap(np.asarray(mu_right, float))
        self.n_points = len(pts)
        self._coef_xy = np.ascontiguousarray(self.centre.c[..., :2])
        self._build_samples()

    # -- set-up: dense samples, station table, KD-tree ---------------------------------
    def _build_samples(self):
        from scipy.spatial import cKDTree

        coarse = np.linspace(0.0, self.u_total, max(200, 20 * self.n_points))
        radius = float(np.min(1.0 / np.maximum(np.abs(self._curvature(coarse)), 1e-12)))
        spacing = min(0.5, 0.1 * radius, self.u_total / 50.0)
        m = int(min(MAX_SAMPLES, math.ceil(self.u_total / spacing) + 1))
        u = np.linspace(0.0, self.u_total, m)
        if self.closed:
            u = u[:-1]
        self.h = self.u_total / (m - 1)
        self.u_samples = u
        xyz = self.centre(u)
        speed = np.linalg.norm(self.centre(u, 1), axis=1)
        # station at each sample: 3D arc length by Simpson on each interval (midpoint speed)
        mid = np.linalg.norm(self.centre(u[:-1] + 0.5 * self.h, 1), axis=1)
        ds = self.h / 6.0 * (speed[:-1] + 4.0 * mid + speed[1:])
        self.s_samples = np.concatenate([[0.0], np.cumsum(ds)])
        self.speed_samples = speed
        if self.closed:
            last = self.centre(np.array([u[-1] + 0.5 * self.h, self.u_total]), 1)
            tail = self.h / 6.0 * (speed[-1] + 4 * np.linalg.norm(last[0]) + np.linalg.norm(last[1]))
            self.length = float(self.s_samples[-1] + tail)
        else:
            self.length = float(self.s_samples[-1])
        self.tree = cKDTree(xyz[:, :2])
        self.min_radius = radius
        self._reach = 0.5 * float(np.max(self.width_nodes)) + 2.0 * self.h
        self._buckets = sample_buckets(xyz[:, 0], xyz[:, 1], max(BUCKET_SAMPLES * self.h, 0.25 * self._reach))
        half = 0.5 * float(np.max(self.width_nodes))
        self._bounds = (float(xyz[:, 0].min() - half), float(xyz[:, 0].max() + half),
                        float(xyz[:, 1].min() - half), float(xyz[:, 1].max() + half))

    def _centre_derivatives(self, u, dims: int = 3):
        """C(u), C'(u), C''(u), each (N, dims), from one interval search of the spline's pieces.

        ``dims = 2`` gives only x, y (the projection needs no z).
        """
        knots = self.centre.x
        coef = self.centre.c if dims == 3 else self._coef_xy   # (4, n_intervals, dims)
        i = np.minimum(np.maximum(np.searchsorted(knots, u, side="right") - 1, 0), len(knots) - 2)
        t = (u - knots[i])[:, None]
        a, b, c, d = coef[0, i], coef[1, i], coef[2, i], coef[3, i]
        value = ((a * t + b) * t + c) * t + d
        first = (3.0 * a * t + 2.0 * b) * t + c
        second = 6.0 * a * t + 2.0 * b
        return value, first, second

    def _curvature(self, u):
        """Signed horizontal curvature (1/m, > 0 turning left) at parameters u."""
        d1 = self.centre(u, 1)
        d2 = self.centre(u, 2)
        speed = np.hypot(d1[:, 0], d1[:, 1])
        return (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed ** 3

    def _wrap(self, u):
        return np.mod(u, self.u_total) if self.closed else u

    def _interp(self, u, nodes):
        return np.interp(self._wrap(u), self.u_nodes, nodes)

    # -- projection ----------------------------------------------------------------------
    def project(self, x, y, nearest=None):
        """Foot point parameter u, station s (m) and lateral offset d (m, + left) of points.

        ``nearest`` (optional) is the index of each point's nearest centre-line sample.

        Returns
        -------
        u, s, d : ndarray (N,)
        beyond_end : ndarray (N,), bool
            True where the nearest centre-line point of an open road is an end
            point and the point lies past it (no perpendicular foot on the road).
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        k = self.tree.query(np.column_stack([x, y]))[1] if nearest is None else nearest
        u0 = self.u_samples[k]
        lo, hi = u0 - self.h, u0 + self.h
        if not self.closed:
            lo, hi = np.maximum(lo, 0.0), np.minimum(hi, self.u_total)
        u = u0.copy()
        todo = np.arange(len(u))                  # the points still iterating
        for _ in range(NEWTON_STEPS):
            ut, lt, ht = u[todo], lo[todo], hi[todo]
            c, d1, d2 = self._centre_derivatives(self._wrap(ut), 2)
            rx, ry = c[:, 0] - x[todo], c[:, 1] - y[todo]
            f = rx * d1[:, 0] + ry * d1[:, 1]
            fp = d1[:, 0] ** 2 + d1[:, 1] ** 2 + rx * d2[:, 0] + ry * d2[:, 1]
            # keep the root bracketed: f < 0 below the foot point, > 0 above it
            lt = np.where(f < 0, ut, lt)
            ht = np.where(f > 0, ut, ht)
            step = np.where(fp > 0, ut - f / np.where(fp > 0, fp, 1.0), np.nan)
            ok = (step >= lt) & (step <= ht)
            new = np.where(ok, step, 0.5 * (lt + ht))
            u[todo], lo[todo], hi[todo] = new, lt, ht
            todo = todo[np.abs(new - ut) > NEWTON_TOL]
            if not todo.size:
                break
        uw = self._wrap(u)
        c, d1, _ = self._centre_derivatives(uw)
        speed_xy = np.hypot(d1[:, 0], d1[:, 1])
        tx, ty = d1[:, 0] / speed_xy, d1[:, 1] / speed_xy
        dx, dy = x - c[:, 0], y - c[:, 1]
        d = -ty * dx + tx * dy
        beyond = np.zeros(len(x), dtype=bool)
        if not self.closed:
            # an open road's foot point must lie between the ends: past the first (last)
            # sample the point is off the road when it lies behind (ahead of) the end's tangent
            last = len(self.u_samples) - 1
            beyond = ((k == 0) & (self._along_at(0.0, x, y) < 0)) | \
                     ((k == last) & (self._along_at(self.u_total, x, y) > 0))
        speed = np.sqrt(speed_xy ** 2 + d1[:, 2] ** 2)
        return uw, self.station(uw, speed), d, beyond

    def _along_at(self, u, x, y):
        """Signed distance of points ahead of the centre-line point C(u) along its tangent."""
        c = self.centre(np.array([u]))[0]
        d1 = self.centre(np.array([u]), 1)[0]
        t = d1[:2] / math.hypot(d1[0], d1[1])
        return (x - c[0]) * t[0] + (y - c[1]) * t[1]

    def station(self, u, speed=None):
        """Station s (m, 3D arc length) at centre-line parameters u (``speed``: |C'(u)| if known)."""
        uw = self._wrap(np.asarray(u, dtype=float))
        k = np.clip(np.floor(uw / self.h).astype(np.intp), 0, len(self.u_samples) - 1)
        if not self.closed:
            k = np.minimum(k, len(self.u_samples) - 2)
        uk = self.u_samples[k]
        # trapezoid over the short remainder [uk, u] (error O(h^3) of a smooth speed)
        v0 = self.speed_samples[k]
        v1 = np.linalg.norm(self.centre(uw, 1), axis=1) if speed is None else speed
        return self.s_samples[k] + 0.5 * (uw - uk) * (v0 + v1)

    # -- the Road interface -----------------------------------------------------------------
    def query(self, x, y) -> RoadQuery:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if jit.ENABLED:
            xs, ys, k, near = nearest_sample_kernel(x, y, *self._buckets, self._reach)
            return RoadQuery(*spline_query_kernel(xs, ys, k, near, *self._kernel_data()))
        n_pts = len(x)
        finite = np.isfinite(x) & np.isfinite(y)
        xs, ys = np.where(finite, x, 0.0), np.where(finite, y, 0.0)
        dist, k = self.tree.query(np.column_stack([xs, ys]))
        # a point farther than the widest half-width (+ sampling slack) from every sample is off road
        near = np.nonzero(finite & (dist <= self._reach))[0]
        out = RoadQuery(np.full(n_pts, np.nan), np.tile([0.0, 0.0, 1.0], (n_pts, 1)),
                        np.zeros(n_pts), np.zeros(n_pts, dtype=bool))
        if near.size:
            z, normal, mu, inside = self._surface(xs[near], ys[near], k[near])
            out.z[near], out.normal[near], out.mu[near], out.inside[near] = z, normal, mu, inside
        return off_road(out)

    def _kernel_data(self):
        """The road's arrays and constants in the order `spline_query_kernel` takes them (cached)."""
        if getattr(self, "_kernel_args", None) is None:
            ends = np.zeros((2, 4))
            if not self.closed:          # the end points and tangents `_along_at` uses
                for row, u in enumerate((0.0, self.u_total)):
                    c = self.centre(np.array([u]))[0]
                    d1 = self.centre(np.array([u]), 1)[0]
                    ends[row] = (c[0], c[1], *(d1[:2] / math.hypot(d1[0], d1[1])))
            self._kernel_args = (
                np.ascontiguousarray(self.centre.x), np.ascontiguousarray(self.centre.c),
                np.ascontiguousarray(self.bank.c), self.u_samples, self.u_total, self.closed, ends,
                self.u_nodes, self.width_nodes, self.mu_left_nodes, self.mu_right_nodes, self.h)
        return self._kernel_args

    def _surface(self, x, y, nearest):
        """Height, normal, mu and on-road flag of points near the centre line."""
        u, _, d, beyond = self.project(x, y, nearest)
        c, d1, d2 = self._centre_derivatives(u)
        speed_xy = np.hypot(d1[:, 0], d1[:, 1])
        t = np.column_stack([d1[:, 0], d1[:, 1]]) / speed_xy[:, None]
        n = np.column_stack([-t[:, 1], t[:, 0]])
        bank = self.bank(u)
        tan_b = np.tan(bank)
        z = c[:, 2] + d * tan_b
        # gradient: z(u(P), d(P)); du/dP = t / (|C'_xy| (1 - kappa d)), dd/dP = n
        kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed_xy ** 3
        scale = 1.0 - kappa * d
        dz_du = d1[:, 2] + d * self.bank(u, 1) / np.cos(bank) ** 2
        g = (dz_du / (speed_xy * np.where(scale > 1e-9, scale, 1e-9)))[:, None] * t + tan_b[:, None] * n
        half = 0.5 * self._interp(u, self.width_nodes)
        inside = ~beyond & (np.abs(d) <= half * np.cos(bank)) & (scale > 0)
        mu = np.where(d >= 0, self._interp(u, self.mu_left_nodes), self._interp(u, self.mu_right_nodes))
        return z, normals_from_gradient(g[:, 0], g[:, 1]), mu, inside

    @property
    def bounds(self):
        return self._bounds

    def reference_path(self):
        """The centre line as a `tireroad.roads.path.Path` through the dense samples, station = s."""
        from tireroad.roads.path import Path

        if getattr(self, "_reference", None) is None:
            xy = self.centre(self.u_samples)
            self._reference = Path(xy[:, 0], xy[:, 1], self.s_samples, closed=self.closed,
                              name="3D spline centre line")
        return self._reference

    def visual_mesh(self, x_range=None, y_range=None, spacing: float = 0.5):
        """A ribbon of triangles along the centre line (the cross-section is flat: 3 vertices wide)."""
        import trimesh

        m = int(min(20000, max(8, math.ceil(self.u_total / max(spacing, 1e-3)))))
        u = np.linspace(0.0, self.u_total, m + 1)
        if self.closed:
            u = u[:-1]
        c = self.centre(u)
        d1 = self.centre(u, 1)
        t = d1[:, :2] / np.hypot(d1[:, 0], d1[:, 1])[:, None]
        n = np.column_stack([-t[:, 1], t[:, 0]])
        half = 0.5 * self._interp(u, self.width_nodes) * np.cos(self.bank(u))
        tan_b = np.tan(self.bank(u))
        rows = []
        for side in (-1.0, 0.0, 1.0):
            d = side * half
            rows.append(np.column_stack([c[:, 0] + d * n[:, 0], c[:, 1] + d * n[:, 1], c[:, 2] + d * tan_b]))
        vertices = np.stack(rows, axis=1).reshape(-1, 3)
        k = len(u)
        i = np.arange(k if self.closed else k - 1)
        j = (i + 1) % k
        faces = []
        for col in (0, 1):
            a, b = 3 * i + col, 3 * i + col + 1
            a2, b2 = 3 * j + col, 3 * j + col + 1
            faces += [np.column_stack([a, a2, b2]), np.column_stack([a, b2, b])]
        mesh = trimesh.Trimesh(vertices, np.concatenate(faces), process=False)
        if x_range or y_range:
            xr = x_range or (-np.inf, np.inf)
            yr = y_range or (-np.inf, np.inf)
            v = mesh.vertices[mesh.faces].mean(axis=1)
            keep = (v[:, 0] >= xr[0]) & (v[:, 0] <= xr[1]) & (v[:, 1] >= yr[0]) & (v[:, 1] <= yr[1])
            mesh.update_faces(keep)
            mesh.remove_unreferenced_vertices()
        return mesh

    def describe(self) -> dict:
        d = super().describe()
        d.update({"units": "SI (converted from the file's [UNITS])", "closed": self.closed,
                  "points": self.n_points, "length_m": self.length,
                  "min_radius_m": self.min_radius,
                  "width_m": [float(self.width_nodes.min()), float(self.width_nodes.max())],
                  "mu_left": [float(self.mu_left_nodes.min()), float(self.mu_left_nodes.max())],
                  "mu_right": [float(self.mu_right_nodes.min()), float(self.mu_right_nodes.max())]})
        return d


# --------------------------------------------------------------------------------------
# Reading the file
# --------------------------------------------------------------------------------------
# ---------------------------------------------------------------------------- compiled path
def sample_buckets(sx: np.ndarray, sy: np.ndarray, side: float) -> tuple:
    """Square buckets of the centre-line samples for `nearest_sample_kernel`.

    Parameters
    ----------
    sx, sy : ndarray (m,), m
        The samples' positions.
    side : float, m
        A bucket's side (grown where the road's extent would need more than `MAX_BUCKETS`).

    Returns
    -------
    tuple
        sx, sy (contiguous copies), x0, y0 (m, the buckets' corner), side (m), nx, ny, start
        (nx ny + 1,) and items (m,): the samples of bucket ``i + nx j`` are
        ``items[start[b]:start[b + 1]]``, in ascending order.
    """
    sx, sy = np.ascontiguousarray(sx, dtype=float), np.ascontiguousarray(sy, dtype=float)
    x0, y0 = float(sx.min()), float(sy.min())
    span = max(float(sx.max()) - x0, float(sy.max()) - y0, 1e-9)
    side = max(float(side), span / math.sqrt(MAX_BUCKETS))
    nx = int((float(sx.max()) - x0) // side) + 1
    ny = int((float(sy.max()) - y0) // side) + 1
    i = np.minimum(((sx - x0) // side).astype(np.int64), nx - 1)
    j = np.minimum(((sy - y0) // side).astype(np.int64), ny - 1)
    bucket = i + nx * j
    items = np.argsort(bucket, kind="stable").astype(np.int64)
    start = np.concatenate([[0], np.cumsum(np.bincount(bucket, minlength=nx * ny))]).astype(np.int64)
    return sx, sy, x0, y0, side, nx, ny, start, items


@jit.kernel
def _ring_search(px, py, radius, nearest_only, sx, sy, x0, y0, side, nx, ny, start, items, found):
    """The samples within ``radius`` of (px, py) (and a hair more) into ``found``, searched
    in rings about the point's bucket (`sample_buckets`), and
    the nearest: (count, nearest index or -1, its squared distance). After ring r every
    unsearched sample is at least r ``side`` away: ``nearest_only`` ends the search there
    once that reaches the nearest found. A count over ``found``'s size stops filling it
    (the nearest is still right)."""
    ci, cj = int(math.floor((px - x0) / side)), int(math.floor((py - y0) / side))
    best, best_k, count = math.inf, -1, 0
    keep = radius * radius * (1.0 + 1e-9)
    r = 0
    while True:
        for j in range(max(cj - r, 0), min(cj + r, ny - 1) + 1):
            edge_row = j == cj - r or j == cj + r
            i = max(ci - r, 0)
            while i <= min(ci + r, nx - 1):
                if edge_row or i == ci - r or i == ci + r:        # inside the ring: only its sides are new
                    b = i + nx * j
                    for q in range(start[b], start[b + 1]):
                        k = items[q]
                        dx, dy = px - sx[k], py - sy[k]
                        d2 = dx * dx + dy * dy
                        if d2 < best or (d2 == best and k < best_k):
                            best, best_k = d2, k
                        if d2 <= keep:
                            if count < found.shape[0]:
                                found[count] = k
                            count += 1
                i = i + 1 if edge_row or i >= ci + r else ci + r
        reached = (r - 1e-6) * side               # (less a hair: a bucket's edge rounded either way)
        if reached > radius or (nearest_only and reached * reached >= best):
            break
        r += 1
    return count, best_k, best


@jit.kernel
def nearest_sample_kernel(x, y, sx, sy, x0, y0, side, nx, ny, start, items, reach):
    """Each point's nearest centre-line sample, as the KD-tree's query finds it.

    A point's nearest sample comes from a ring search of the buckets (`_ring_search`),
    which also gathers the candidates within ``rho`` = its distance + 2 `CLUSTER` of it.
    The next points within `CLUSTER` of that one (a contact patch's) take the nearest of
    those candidates when it is provably the nearest of all (its distance plus the point's
    offset from the gathering point within ``rho``: every other sample is farther), else
    search anew; the same answer either way, for a fraction of the cost.

    Returns
    -------
    xs, ys : ndarray (N,)
        The points, 0 where not finite (as `SplineRoad.query` hands them on).
    nearest : ndarray (N,) int
        The nearest sample (the lowest index among equal distances); 0 where none is near.
    near : ndarray (N,) bool
        A finite point with a sample within ``reach`` (the distance as scipy's: the square
        root of dx^2 + dy^2).
    """
    n = x.shape[0]
    xs, ys = np.zeros(n), np.zeros(n)
    nearest, near = np.zeros(n, np.int64), np.zeros(n, np.bool_)
    rings = int(reach / side) + 2                   # past these every sample is beyond reach
    cand = np.empty(CANDIDATES, np.int64)
    count, ax, ay, rho = -1, 0.0, 0.0, 0.0          # no candidates gathered yet
    for p in range(n):
        px, py = x[p], y[p]
        if not (math.isfinite(px) and math.isfinite(py)):
            continue
        xs[p], ys[p] = px, py
        fx, fy = (px - x0) / side, (py - y0) / side
        if fx < -rings or fy < -rings or fx > nx + rings or fy > ny + rings:
            continue                                # farther than reach from every sample
        best_k, best, done = -1, math.inf, False
        if 0 <= count <= CANDIDATES:
            ex, ey = px - ax, py - ay
            e = math.sqrt(ex * ex + ey * ey)
            if e <= CLUSTER:
                for q in range(count):
                    k = cand[q]
                    dx, dy = px - sx[k], py - sy[k]
                    d2 = dx * dx + dy * dy
                    if d2 < best or (d2 == best and k < best_k):
                        best, best_k = d2, k
                # every sample not gathered is farther than rho - e from this point
                done = math.sqrt(best) + e <= rho or rho - e > reach
        if not done:
            _, best_k, best = _ring_search(px, py, reach, True, sx, sy, x0, y0, side, nx, ny, start, items, cand)
            rho = (math.sqrt(best) if best_k >= 0 else reach) + 2.0 * CLUSTER
            count, _, _ = _ring_search(px, py, rho, False, sx, sy, x0, y0, side, nx, ny, start, items, cand)
            ax, ay = px, py
        if best_k >= 0 and math.sqrt(best) <= reach:
            nearest[p], near[p] = best_k, True
    return xs, ys, nearest, near


@jit.kernel
def _piece(knots, u):
    """Index of the spline piece holding u (as `SplineRoad._centre_derivatives`: side='right')."""
    lo, hi = 0, knots.shape[0]                  # count of knots <= u by bisection
    while lo < hi:
        mid = (lo + hi) // 2
        if knots[mid] <= u:
            lo = mid + 1
        else:
            hi = mid
    return min(max(lo - 1, 0), knots.shape[0] - 2)


@jit.kernel
def _piece_from(knots, u, hint):
    """`_piece` of u, trying piece ``hint`` first: the same answer, without the bisection
    where the hint holds u (a Newton step, a point's width and mu, mostly stay in one)."""
    last = knots.shape[0] - 2
    if 0 <= hint <= last and knots[hint] <= u and (u < knots[hint + 1] or hint == last):
        return hint
    return _piece(knots, u)


@jit.kernel
def _local_piece(knots, u, u_total, closed, hint=-1):
    """u wrapped into one lap on a closed road, the index of its spline piece and
    the parameter within that piece (u - its first knot), in m. ``hint``: as `_piece_from`'s."""
    uw = u % u_total if closed else u
    j = _piece_from(knots, uw, hint)
    return uw, j, uw - knots[j]


@jit.kernel
def _interp_at(x, xp, fp, hint):
    """``np.interp(x, xp, fp)`` at one x (xp increasing, at least 2 nodes): numba's
    np.interp, which follows numpy's C code, to the bit, without its arrays (about 0.1 us a
    call). ``hint``: the piece of xp to try first (`_piece_from`)."""
    n = xp.shape[0]
    if math.isnan(x):
        return x
    if x < xp[0]:
        return fp[0]
    if x >= xp[n - 1]:
        return fp[n - 1]
    j = _piece_from(xp, x, hint)
    if xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    value = slope * (x - xp[j]) + fp[j]
    if math.isnan(value):                       # numpy tries the other end
        value = slope * (x - xp[j + 1]) + fp[j + 1]
        if math.isnan(value) and fp[j] == fp[j + 1]:
            value = fp[j]
    return value


@jit.kernel
def spline_query_kernel(x, y, nearest, near, knots, coef, bank_coef, u_samples, u_total, closed, ends,
                        u_nodes, width_nodes, mu_left_nodes, mu_right_nodes, h):
    """`SplineRoad.query` after the KD-tree search: projection, height, normal, mu, on-road.

    The same safeguarded Newton iterations (each point's until its own step is within
    `NEWTON_TOL`, as the numpy code does), the same formulas; the bank spline is evaluated in Horner form
    (scipy sums its powers otherwise: round-off).
    """
    n = x.shape[0]
    z, normal = np.full(n, np.nan), np.empty((n, 3))
    mu, inside = np.zeros(n), np.zeros(n, np.bool_)
    for i in range(n):
        normal[i, 0], normal[i, 1], normal[i, 2] = 0.0, 0.0, 1.0
        if not near[i]:
            continue
        u0 = u_samples[nearest[i]]
        lo, hi, u, j = u0 - h, u0 + h, u0, -1          # j: the point's last spline piece
        if not closed:
            lo, hi = max(lo, 0.0), min(hi, u_total)
        for _ in range(NEWTON_STEPS):
            _, j, t = _local_piece(knots, u, u_total, closed, j)
            a0, b0, c0, d0 = coef[0, j, 0], coef[1, j, 0], coef[2, j, 0], coef[3, j, 0]
            a1, b1, c1, d1 = coef[0, j, 1], coef[1, j, 1], coef[2, j, 1], coef[3, j, 1]
            rx = (((a0 * t + b0) * t + c0) * t + d0) - x[i]
            ry = (((a1 * t + b1) * t + c1) * t + d1) - y[i]
            f0, f1 = (3.0 * a0 * t + 2.0 * b0) * t + c0, (3.0 * a1 * t + 2.0 * b1) * t + c1
            s0, s1 = 6.0 * a0 * t + 2.0 * b0, 6.0 * a1 * t + 2.0 * b1
            f = rx * f0 + ry * f1
            fp = f0 ** 2 + f1 ** 2 + rx * s0 + ry * s1
            if f < 0:
                lo = u
            if f > 0:
                hi = u
            step = u - f / fp if fp > 0 else np.nan
            new = step if (step >= lo and step <= hi) else 0.5 * (lo + hi)
            change = abs(new - u)
            u = new
            if not change > NEWTON_TOL:
                break
        uw, j, t = _local_piece(knots, u, u_total, closed, j)
        cx = cy = cz = dx = dy = dz = ex = ey = 0.0
        for k in range(3):
            a, b, c, d = coef[0, j, k], coef[1, j, k], coef[2, j, k], coef[3, j, k]
            value, first, second = ((a * t + b) * t + c) * t + d, (3.0 * a * t + 2.0 * b) * t + c, 6.0 * a * t + 2.0 * b
            if k == 0:
                cx, dx, ex = value, first, second
            elif k == 1:
                cy, dy, ey = value, first, second
            else:
                cz, dz = value, first
        speed_xy = math.hypot(dx, dy)
        tx, ty = dx / speed_xy, dy / speed_xy
        d = -ty * (x[i] - cx) + tx * (y[i] - cy)
        beyond = False
        if not closed:
            last = u_samples.shape[0] - 1
            beyond = ((nearest[i] == 0 and (x[i] - ends[0, 0]) * ends[0, 2] + (y[i] - ends[0, 1]) * ends[0, 3] < 0)
                      or (nearest[i] == last
                          and (x[i] - ends[1, 0]) * ends[1, 2] + (y[i] - ends[1, 1]) * ends[1, 3] > 0))
        # `_surface` at the foot point (uw is already wrapped; the bank spline has the same knots)
        jb, tb = j, t
        a, b, c, e = bank_coef[0, jb], bank_coef[1, jb], bank_coef[2, jb], bank_coef[3, jb]
        bank = ((a * tb + b) * tb + c) * tb + e
        bank_rate = (3.0 * a * tb + 2.0 * b) * tb + c
        tan_b = math.tan(bank)
        kappa = (dx * ey - dy * ex) / speed_xy ** 3
        scale = 1.0 - kappa * d
        dz_du = dz + d * bank_rate / math.cos(bank) ** 2
        g = dz_du / (speed_xy * (scale if scale > 1e-9 else 1e-9))
        gx, gy = g * tx + tan_b * -ty, g * ty + tan_b * tx
        wrapped = uw % u_total if closed else uw
        half = 0.5 * _interp_at(wrapped, u_nodes, width_nodes, j)
        if not beyond and abs(d) <= half * math.cos(bank) and scale > 0:
            inside[i] = True
            z[i] = cz + d * tan_b
            mu[i] = _interp_at(wrapped, u_nodes, mu_left_nodes if d >= 0 else mu_right_nodes, j)
            length = math.sqrt(gx * gx + gy * gy + 1.0)      # as `normals_from_gradient`
            normal[i, 0], normal[i, 1], normal[i, 2] = -gx / length, -gy / length, 1.0 / length
    return z, normal, mu, inside


def _yes_no(block: Block, key: str, default: bool) -> bool:
    raw = block.raw(key, None)
    if raw is None:
        return default
    token = (f"{raw:g}" if isinstance(raw, float) else str(raw)).strip().upper()
    if token in ("YES", "Y", "TRUE", "1", "CLOSED"):
        return True
    if token in ("NO", "N", "FALSE", "0", "OPEN"):
        return False
    raise block.error(f"value {raw!r}; expected 'YES' or 'NO'", key)


def _check_globals(glob: Block):
    vertical = glob.raw("ROAD_VERTICAL", None)
    if vertical is not None:
        try:
            v = np.array([float(t) for t in str(vertical).replace(",", " ").split()])
        except ValueError:
            v = np.zeros(0)
        if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) == 0 \
                or not np.allclose(v / np.linalg.norm(v), (0, 0, 1)):
            raise glob.error(f"value {vertical!r}; only '0.0 0.0 1.0' (z up) is supported", "ROAD_VERTICAL")
    forward = glob.raw("FORWARD_DIR", None)
    if forward is not None and str(forward).strip().upper() != "NORMAL":
        raise glob.error(f"value {forward!r}; only 'NORMAL' is supported", "FORWARD_DIR")


def _data_points(block: Block) -> tuple[dict[str, np.ndarray], list[int]]:
    """Columns of ``[DATA_POINTS]`` by name, in file units, and the rows' line numbers."""
    if not block.tables:
        raise block.error("missing data table; expected a {x y z width bank mu_left mu_right} "
                          "header followed by rows")
    table = block.tables[0]
    unknown = [c for c in table.columns if c not in COLUMNS]
    if unknown:
        raise block.error(f"unknown column {unknown[0].lower()!r} in the table header; expected "
                          + ", ".join(c.lower() for c in COLUMNS), line=table.line)
    for need in ("X", "Y", "Z"):
        if need not in table.columns:
            raise block.error(f"table header has no column {need.lower()!r}; expected x, y, z "
                              "(and optionally width, bank, mu_left, mu_right)", line=table.line)
    cols: dict[str, list[float]] = {c: [] for c in table.columns if c != "OBSTACLES"}
    for row, line in zip(table.rows, table.row_lines):
        for name, value in zip(table.columns, row):
            if name == "OBSTACLES":
                if str(value).strip():
                    raise block.error(f"obstacle {value!r}: obstacles on 3D spline roads are not "
                                      "supported; expected no OBSTACLES entries", line=line)
                continue
            if isinstance(value, str) or not math.isfinite(value):
                raise block.error(f"{name.lower()} = {value!r} is not a finite number; expected numbers",
                                  line=line)
            cols[name].append(value)
    return {k: np.asarray(v, dtype=float) for k, v in cols.items()}, table.row_lines


@register(rdf_methods=("3D_SPLINE",))
def load_spline(pf: PropertyFile) -> SplineRoad:
    """Read an Adams 3D spline road file (already parsed) into a `SplineRoad`.

    Raises
    ------
    PropertyFileError, RoadError
        Too few points, repeated points, non-positive widths, unsupported keys,
        with file, line and key.
    """
    glob = pf.section("GLOBAL_PARAMETERS", required=False)
    if glob is None:
        glob = Block("GLOBAL_PARAMETERS", 0, pf.path, pf.units)
    _check_globals(glob)
    closed = _yes_no(glob, "CLOSED_ROAD", False)
    block = pf.section("DATA_POINTS")
    cols, lines = _data_points(block)
    n = len(cols["X"])
    need = MIN_POINTS_CLOSED if closed else MIN_POINTS_OPEN
    length = pf.units.factor(U.LENGTH)
    angle = pf.units.factor(U.ANGLE)
    pts = np.column_stack([cols["X"], cols["Y"], cols["Z"]]) * length
    if closed and n > need and np.allclose(pts[0], pts[-1], rtol=0, atol=1e-9 * (1 + np.abs(pts).max())):
        pts, n, lines = pts[:-1], n - 1, lines[:-1]
        cols = {k: v[:-1] for k, v in cols.items()}
    if n < need:
        raise block.error(f"{n} data point(s); a {'closed' if closed else 'open'} 3D spline road "
                          f"needs at least {need}")
    seg = np.hypot(*np.diff(np.vstack([pts, pts[:1]]) if closed else pts, axis=0)[:, :2].T)
    if np.any(seg <= 1e-9 * (1 + np.abs(pts).max())):
        i = int(np.nonzero(seg <= 1e-9 * (1 + np.abs(pts).max()))[0][0])
        raise block.error("point has the same x, y as the one before; expected distinct "
                          "consecutive points", line=lines[(i + 1) % n])

    def per_point(name, factor, default, key_default=None):
        values = cols.get(name, np.zeros(n)) * factor
        glob_value = glob.number(name, U.LENGTH if name == "WIDTH" else None, key_default)
        if glob_value is not None and (not math.isfinite(glob_value) or glob_value <= 0):
            raise glob.error(f"value {glob_value:g} must be > 0", name)
        use = values <= 0
        if use.any():
            if glob_value is None:
                raise block.error(f"{name.lower()} <= 0 and no [GLOBAL_PARAMETERS] {name}; "
                                  f"expected a positive {name.lower()}", line=lines[int(np.argmax(use))])
            values = np.where(use, glob_value, values)
        return values

    width = per_point("WIDTH", length, None)
    mu_left = per_point("MU_LEFT", 1.0, None, 1.0)
    mu_right = per_point("MU_RIGHT", 1.0, None, 1.0)
    bank = cols.get("BANK", np.zeros(n)) * angle
    if np.any(np.abs(bank) >= math.radians(80)):
        i = int(np.argmax(np.abs(bank) >= math.radians(80)))
        raise block.error(f"bank {math.degrees(bank[i]):g} deg; expected |BANK| < 80 deg", line=lines[i])
    try:
        return SplineRoad(pts, width, bank, mu_left, mu_right, closed, pf.path)
    except (ValueError, ZeroDivisionError, FloatingPointError) as exc:
        raise RoadError(f"cannot build a spline through [DATA_POINTS] ({exc})", pf.path,
                        block.line, "[DATA_POINTS]") from None
