"""A path in the x-y plane: what a vehicle follows and what distances are measured along.

A `Path` is a polyline of points ``(x(s), y(s))`` at increasing stations ``s`` (m). The
station is the path's own coordinate, not always the polyline's arc length from 0:

* a road's reference line (`tireroad.roads.base.Road.reference_path`) keeps the road's
  station: u of an OpenCRG reference line, the 3D station of a spline centre line, x on
  a road without a reference line (the line along x, see `road_path`);
* a path offset sideways (`Path.offset`) keeps the stations of the path it came from, so
  a car driving 1 m left of a CRG reference line still reads the road's u;
* a user path file (CSV of x, y; `load_path_csv`) starts at s = 0 and measures arc length.

Heading (rad, from world x, counter-clockwise) is the direction of the polyline between
samples. Nearest-point projection gives the station of the foot point and the signed
lateral error (m, + to the left of the travel direction). A closed path (a loop) wraps
its stations.
"""

from __future__ import annotations

import bisect
import csv
import math

import numpy as np

from tireroad import jit
from tireroad.errors import TireRoadError

LINE_SPACING = 1.0           # m between the samples of a straight line
LINE_HALF_LENGTH = 1.0e4     # m either side of the origin of an unbounded straight line
PATH_SPACING = 0.25          # m at most between samples of a user path (linear resampling)
MAX_WALK = 200               # samples walked from the last nearest vertex before a full search


class Path:
    """A polyline path with stations, headings and nearest-point projection.

    Parameters
    ----------
    x, y : array_like (M,), m
        Points in order of travel, M >= 2, consecutive points distinct.
    s : array_like (M,), m, optional
        Station of each point, increasing (default: arc length from 0).
    closed : bool
        True for a loop: the last point joins the first and stations wrap.
    name : str
        What the path is (for messages): 'OpenCRG reference line', 'x axis', a file name.
    """

    def __init__(self, x, y, s=None, closed: bool = False, name: str = "path"):
        x, y = np.asarray(x, float).ravel(), np.asarray(y, float).ravel()
        if closed and len(x) > 2 and math.hypot(x[-1] - x[0], y[-1] - y[0]) > 1e-9:
            x, y = np.append(x, x[0]), np.append(y, y[0])
            if s is not None:
                s = np.asarray(s, float)
                step = math.hypot(x[-1] - x[-2], y[-1] - y[-2])
                s = np.append(s, s[-1] + step)
        seg = np.hypot(np.diff(x), np.diff(y))
        if len(x) < 2 or not np.all(np.isfinite(x) & np.isfinite(y)) or np.any(seg <= 0):
            raise TireRoadError(f"{name}: a path needs at least 2 finite, distinct consecutive points")
        self.x, self.y = x, y
        self.s = np.concatenate([[0.0], np.cumsum(seg)]) if s is None else np.asarray(s, float).ravel()
        if len(self.s) != len(x) or np.any(np.diff(self.s) <= 0):
            raise TireRoadError(f"{name}: path stations must increase along the points")
        self.closed = bool(closed)
        self.name = name
        self.centre_offset = 0.0        # m: the road's middle to the left of the path (default offset)
        self.unbounded = (False, False)  # the road goes on before the first / after the last point
        self.heading = np.arctan2(np.diff(y), np.diff(x))          # (M-1,) per segment
        self._hint = np.array([-1], np.int64)   # nearest vertex of the last `nearest` call (-1: none)
        self._seg_hint = 0               # segment of the last `point_at` call
        self._xl, self._yl, self._sl = x.tolist(), y.tolist(), self.s.tolist()

    # -- basic geometry ------------------------------------------------------------------
    @property
    def start(self) -> float:
        """Station of the first point, m."""
        return float(self.s[0])

    @property
    def end(self) -> float:
        """Station of the last point, m (a closed path's end is its start plus a lap)."""
        return float(self.s[-1])

    @property
    def length(self) -> float:
        """Station range, m (a lap of a closed path)."""
        return self.end - self.start

    def _wrap(self, s):
        if self.closed:
            return self.start + np.mod(np.asarray(s, float) - self.start, self.length)
        return np.clip(np.asarray(s, float), self.start, self.end)

    def point(self, s):
        """(x, y) m at stations ``s`` (clamped to the ends of an open path)."""
        sw = self._wrap(s)
        return np.interp(sw, self.s, self.x), np.interp(sw, self.s, self.y)

    def heading_at(self, s):
        """Heading (rad) of the segment holding each station."""
        sw = self._wrap(s)
        i = np.clip(np.searchsorted(self.s, sw, side="right") - 1, 0, len(self.heading) - 1)
        return self.heading[i]

    def point_at(self, s: float) -> tuple[float, float]:
        """(x, y) at one station (the driver's per-step call; no numpy overhead)."""
        if self.closed:
            s = self.start + (s - self.start) % self.length
        ss = self._sl
        if s <= ss[0]:
            return self._xl[0], self._yl[0]
        if s >= ss[-1]:
            return self._xl[-1], self._yl[-1]
        i = self._segment(s)
        self._seg_hint = i
        w = (s - ss[i]) / (ss[i + 1] - ss[i])
        return (self._xl[i] + w * (self._xl[i + 1] - self._xl[i]),
                self._yl[i] + w * (self._yl[i + 1] - self._yl[i]))

    def _segment(self, s: float) -> int:
        """Index i of the segment with s[i] <= s < s[i+1]: near the last one, else by bisection."""
        ss, n = self._sl, len(self._sl)
        i = self._seg_hint
        for j in (i, i + 1, i + 2):
            if j < n - 1 and ss[j] <= s < ss[j + 1]:
                return j
        return min(max(bisect.bisect_right(ss, s) - 1, 0), n - 2)

    # -- projection ----------------------------------------------------------------------
    def project(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Station (m) of the foot point on the path and lateral error (m, + left) of points.

        The foot point is the nearest point of the polyline (vertices and segments); beyond
        an open path's ends the error is measured from the end point's tangent line.
        """
        from scipy.spatial import cKDTree

        x, y = np.asarray(x, float).ravel(), np.asarray(y, float).ravel()
        tree = getattr(self, "_tree", None)
        if tree is None:
            tree = self._tree = cKDTree(np.column_stack([self.x, self.y]))
        k = tree.query(np.column_stack([np.nan_to_num(x), np.nan_to_num(y)]))[1]
        best_s, best_e, best_d = np.full(len(x), np.nan), np.full(len(x), np.nan), np.full(len(x), np.inf)
        nseg = len(self.heading)
        for i in (k - 1, k):                       # the two segments at the nearest vertex
            i = i % nseg if self.closed else np.clip(i, 0, nseg - 1)
            s, e, d = self._on_segment(i, x, y)
            better = d < best_d
            best_s, best_e, best_d = (np.where(better, s, best_s), np.where(better, e, best_e),
                                      np.where(better, d, best_d))
        return best_s, best_e

    def _on_segment(self, i, x, y):
        """Foot station, signed error and distance of points on segments ``i`` (arrays)."""
        x0, y0, x1, y1 = self.x[i], self.y[i], self.x[i + 1], self.y[i + 1]
        dx, dy = x1 - x0, y1 - y0
        length2 = dx * dx + dy * dy
        w = ((x - x0) * dx + (y - y0) * dy) / length2
        first, last = i == 0, i == len(self.heading) - 1
        open_ = not self.closed
        lo = np.where(first & open_, -np.inf, 0.0)
        hi = np.where(last & open_, np.inf, 1.0)
        w = np.clip(w, lo, hi)
        fx, fy = x0 + w * dx, y0 + w * dy
        length = np.sqrt(length2)
        e = (-(x - x0) * dy + (y - y0) * dx) / length
        s = self.s[i] + w * (self.s[i + 1] - self.s[i])
        return s, e, np.hypot(x - fx, y - fy)

    def nearest(self, x: float, y: float) -> tuple[float, float]:
        """`project` of one point, found from the last answer (the per-step call).

        From the previous nearest vertex the search walks along the path while the distance
        falls (a car moves a fraction of a sample per step); the first call, and a walk
        longer than `MAX_WALK` samples, search the whole path. Then the foot point on the
        two segments at that vertex.
        """
        if jit.ENABLED:
            return nearest_kernel(self.x, self.y, self.s, self.closed, self._hint, float(x), float(y), MAX_WALK)
        xl, yl, n = self._xl, self._yl, len(self._xl)
        k = int(self._hint[0])
        if k < 0:
            k = int(np.argmin((self.x - x) ** 2 + (self.y - y) ** 2))
        else:
            d = (xl[k] - x) ** 2 + (yl[k] - y) ** 2
            for step in (1, -1):
                moved = 0
                while True:
                    j = k + step
                    if self.closed:
                        j %= n - 1                  # the last point repeats the first
                    elif not 0 <= j < n:
                        break
                    dj = (xl[j] - x) ** 2 + (yl[j] - y) ** 2
                    if dj >= d:
                        break
                    k, d, moved = j, dj, moved + 1
                    if moved > MAX_WALK:
                        k = int(np.argmin((self.x - x) ** 2 + (self.y - y) ** 2))
                        break
                if moved:
                    break
        self._hint[0] = k
        out, dist = (math.nan, math.nan), math.inf
        for i in (k - 1, k):
            i = i % (n - 1) if self.closed else min(max(i, 0), n - 2)
            x0, y0, x1, y1 = xl[i], yl[i], xl[i + 1], yl[i + 1]
            dx, dy = x1 - x0, y1 - y0
            length2 = dx * dx + dy * dy
            w = ((x - x0) * dx + (y - y0) * dy) / length2
            lo_w = -math.inf if (i == 0 and not self.closed) else 0.0
            hi_w = math.inf if (i == n - 2 and not self.closed) else 1.0
            w = min(max(w, lo_w), hi_w)
            d = math.hypot(x - x0 - w * dx, y - y0 - w * dy)
            if d < dist:
                e = (-(x - x0) * dy + (y - y0) * dx) / math.sqrt(length2)
                out, dist = (self._sl[i] + w * (self._sl[i + 1] - self._sl[i]), e), d
        return out

    # -- derived paths -----------------------------------------------------------------
    def offset(self, d) -> "Path":
        """The path moved ``d`` m to the left (a number, or one value per point), same stations.

        Each point moves along the mean normal of its two segments (the bisector), so an
        offset polyline stays at distance ``d`` from a smooth line.
        """
        d = np.broadcast_to(np.asarray(d, float), self.x.shape)
        if not np.any(d):
            return self
        h = self.heading
        if self.closed:
            before, after = np.concatenate([h[-1:], h]), np.concatenate([h, h[:1]])
        else:
            before, after = np.concatenate([h[:1], h]), np.concatenate([h, h[-1:]])
        nx = -(np.sin(before) + np.sin(after))
        ny = np.cos(before) + np.cos(after)
        norm = np.hypot(nx, ny)
        turn = norm < 1e-9                                  # a reversal: the next segment's normal
        nx, ny, norm = np.where(turn, -np.sin(after), nx), np.where(turn, np.cos(after), ny), \
            np.where(turn, 1.0, norm)
        nx, ny = nx / norm, ny / norm
        return Path(self.x + d * nx, self.y + d * ny, self.s, closed=self.closed,
                    name=f"{self.name} offset")

    def pose(self, s: float, offset: float = 0.0) -> tuple[float, float, float]:
        """World (x, y, heading rad) at station ``s``, ``offset`` m to the left."""
        x, y = self.point(s)
        h = float(self.heading_at(s))
        return float(x) - offset * math.sin(h), float(y) + offset * math.cos(h), h


def first_off_road(road, path: Path, half_width: float, step: float = 0.5) -> float | None:
    """Distance (m of station from the path's start) at which a band ``half_width`` m either
    side of ``path`` first leaves ``road``, or None if it stays on it (checked every ``step``)."""
    s = np.arange(path.start, path.end, step)
    x, y = path.point(s)
    h = path.heading_at(s)
    firsts = []
    for side in (-1.0, 0.0, 1.0):
        off = ~road.on_road(x - side * half_width * np.sin(h), y + side * half_width * np.cos(h))
        if off.any():
            firsts.append(float(s[np.argmax(off)] - path.start))
    return min(firsts) if firsts else None


def line(heading: float = 0.0, through=(0.0, 0.0), x_range=None, name: str = "x axis") -> Path:
    """A straight line; station = signed distance from ``through`` along ``heading``.

    ``x_range`` (s_min, s_max) limits it (default +-`LINE_HALF_LENGTH`).
    """
    lo, hi = x_range if x_range is not None else (-LINE_HALF_LENGTH, LINE_HALF_LENGTH)
    n = max(2, int(math.ceil((hi - lo) / LINE_SPACING)) + 1)
    s = np.linspace(lo, hi, n)
    c, sn = math.cos(heading), math.sin(heading)
    return Path(through[0] + c * s, through[1] + sn * s, s, name=name)


def road_path(road) -> Path:
    """The path a vehicle follows on ``road`` by default: its reference line, else the x axis.

    The road's own `reference_path` when it has one (OpenCRG reference line, spline centre
    line); else the line along x at y = 0 (at the middle of the road's y range when y = 0
    is not on it), over the road's x range, station = x.
    """
    ref = getattr(road, "reference_path", None)
    path = ref() if callable(ref) else None
    if path is not None:
        return path
    xmin, xmax, ymin, ymax = road.bounds
    y = 0.0 if not (ymin > 0 or ymax < 0) else 0.5 * (ymin + ymax)
    lo = xmin if math.isfinite(xmin) else -LINE_HALF_LENGTH
    hi = xmax if math.isfinite(xmax) else LINE_HALF_LENGTH
    if not hi > lo:
        lo, hi = lo - 1.0, lo + 1.0
    p = line(0.0, (0.0, y), (lo, hi), name="x axis" if y == 0 else f"line y = {y:g} m")
    p.unbounded = (not math.isfinite(xmin), not math.isfinite(xmax))
    return p


def load_path_csv(file) -> Path:
    """A user path from a CSV file of x, y (m), one point a line, in order of travel.

    An optional first line of column names (``x,y``) is skipped; ``#`` lines are comments.
    Points are resampled linearly to at most `PATH_SPACING` apart (corners kept). Station
    = arc length from the first point. A last point equal to the first makes it a loop.

    Raises
    ------
    TireRoadError
        Missing file, a line that is not two numbers (file and line named), fewer than 2
        points, repeated consecutive points.
    """
    from pathlib import Path as FilePath

    file = FilePath(file)
    try:
        text = file.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise TireRoadError(f"cannot read the path file: {exc.strerror or exc}", file) from None
    pts, lines = [], []
    for number, row in enumerate(csv.reader(text.splitlines()), 1):
        cells = [c.strip() for c in row]
        if not cells or not any(cells) or cells[0].startswith("#"):
            continue
        try:
            if len(cells) < 2:
                raise ValueError
            x, y = float(cells[0]), float(cells[1])
        except ValueError:
            if not pts and not lines and cells[0].lower() in ("x", "x_m", "x [m]"):
                continue                               # the header line
            raise TireRoadError(f"line {', '.join(cells)!r} is not x, y; expected two numbers in m",
                                file, number) from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise TireRoadError("x, y not finite; expected finite numbers in m", file, number)
        if pts and (x, y) == pts[-1]:
            raise TireRoadError("point repeats the one before; expected distinct consecutive points",
                                file, number)
        pts.append((x, y))
        lines.append(number)
    if len(pts) < 2:
        raise TireRoadError(f"{len(pts)} point(s); a path needs at least 2 (x, y per line)", file)
    p = np.asarray(pts)
    closed = len(p) > 3 and np.allclose(p[0], p[-1])
    if closed:
        p = p[:-1]
    loop = np.vstack([p, p[:1]]) if closed else p
    seg = np.hypot(*np.diff(loop, axis=0).T)
    s_nodes = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.unique(np.concatenate([s_nodes, np.arange(0.0, s_nodes[-1], PATH_SPACING)]))
    x, y = np.interp(s, s_nodes, loop[:, 0]), np.interp(s, s_nodes, loop[:, 1])
    if closed:
        x, y, s = x[:-1], y[:-1], s[:-1]
    return Path(x, y, s, closed=closed, name=file.name)


@jit.kernel
def nearest_kernel(x, y, s, closed, hint, px, py, max_walk):
    """`Path.nearest` compiled: the walk from the last nearest vertex ``hint[0]`` (-1: none,
    a full search; updated in place), then the foot point on the two segments at that
    vertex: (station, signed lateral error) m. The same steps and formulas as the Python."""
    n = x.shape[0]
    k = hint[0]
    if k < 0:
        k = _closest_vertex(x, y, px, py)
    else:
        d = (x[k] - px) ** 2 + (y[k] - py) ** 2
        for step in (1, -1):
            moved = 0
            while True:
                j = k + step
                if closed:
                    j %= n - 1                  # the last point repeats the first
                elif not (0 <= j < n):
                    break
                dj = (x[j] - px) ** 2 + (y[j] - py) ** 2
                if dj >= d:
                    break
                k, d, moved = j, dj, moved + 1
                if moved > max_walk:
                    k = _closest_vertex(x, y, px, py)
                    break
            if moved:
                break
    hint[0] = k
    out_s, out_e, dist = math.nan, math.nan, math.inf
    for i in (k - 1, k):
        i = i % (n - 1) if closed else min(max(i, 0), n - 2)
        x0, y0, x1, y1 = x[i], y[i], x[i + 1], y[i + 1]
        dx, dy = x1 - x0, y1 - y0
        length2 = dx * dx + dy * dy
        w = ((px - x0) * dx + (py - y0) * dy) / length2
        lo_w = -math.inf if (i == 0 and not closed) else 0.0
        hi_w = math.inf if (i == n - 2 and not closed) else 1.0
        w = min(max(w, lo_w), hi_w)
        d = math.hypot(px - x0 - w * dx, py - y0 - w * dy)
        if d < dist:
            out_e = (-(px - x0) * dy + (py - y0) * dx) / math.sqrt(length2)
            out_s, dist = s[i] + w * (s[i + 1] - s[i]), d
    return out_s, out_e


@jit.kernel
def point_at_kernel(x, y, s, closed, hint, at):
    """`Path.point_at` compiled: (x, y) m at station ``at`` and the segment it fell in, found
    first among segments ``hint`` .. ``hint + 2`` (the last call's), else by bisection; the
    segment is ``hint`` unchanged where ``at`` is clamped to an end. The same steps and
    formulas as the Python."""
    n = s.shape[0]
    if closed:
        at = s[0] + (at - s[0]) % (s[n - 1] - s[0])
    if at <= s[0]:
        return x[0], y[0], hint
    if at >= s[n - 1]:
        return x[n - 1], y[n - 1], hint
    i = -1
    for j in (hint, hint + 1, hint + 2):
        if j < n - 1 and s[j] <= at < s[j + 1]:
            i = j
            break
    if i < 0:
        i = min(max(np.searchsorted(s, at, side="right") - 1, 0), n - 2)
    w = (at - s[i]) / (s[i + 1] - s[i])
    return x[i] + w * (x[i + 1] - x[i]), y[i] + w * (y[i + 1] - y[i]), i


@jit.kernel
def _closest_vertex(x, y, px, py):
    """Index of the vertex nearest (px, py) (the first of equals, as ``np.argmin``)."""
    best, k = math.inf, 0
    for i in range(x.shape[0]):
        d = (x[i] - px) ** 2 + (y[i] - py) ** 2
        if d < best:
            best, k = d, i
    return k
