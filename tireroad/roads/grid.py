"""Regular-grid roads: a height map sampled on an evenly spaced x-y grid.

The natural form of scanned or generated surfaces. Three file forms, one convention:

``.npz`` (self-contained)
    ``z``        2D float array, shape (nx, ny), m; ``z[i, j]`` is the height at
                 ``x = origin[0] + i dx``, ``y = origin[1] + j dy`` (numpy
                 ``indexing='ij'``: first index along x). NaN marks a hole in the data.
    ``spacing``  m, a scalar (dx = dy) or [dx, dy]; **required**.
    ``origin``   m, [x0, y0] of node z[0, 0]; default [0, 0].
    ``mu``       friction scale: a scalar or an (nx, ny) array; default 1.
    ``interpolation``  'bilinear' (default) or 'bicubic'.
``.npy`` + sidecar
    the array ``z`` as above; everything else in a JSON sidecar with the same stem,
    ``name.npy`` -> ``name.json``: ``{"spacing": 0.01, "origin": [0, -2]}``.
``.png`` + sidecar (16-bit greyscale)
    heights as counts: ``z = z_offset + z_scale * count`` with ``z_scale`` (m per
    count, **required**) and ``z_offset`` (m, default 0) in the sidecar ``name.json``
    beside ``spacing`` (required), ``origin``, ``mu`` (scalar), ``interpolation``.
    The picture is a map: image column c is x index i = c, and the bottom image row
    is y index j = 0 (so +x points right and +y up when the image is viewed).

A height map without ``spacing`` is an error: there is no sensible default scale.

Interpolation: bilinear (exact at the nodes, continuous, gradient constant along
each cell edge direction) or bicubic (scipy ``RectBivariateSpline`` fit, ``NdBSpline`` evaluation; C2,
through the nodes; needs at least 4 x 4 nodes and no NaN). The road covers the rectangle
spanned by the nodes, edges included; outside it, or in a cell touching a NaN node
(bilinear), points are off the road.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from tireroad import jit
from tireroad.errors import RoadError
from tireroad.roads.base import Road, RoadQuery, normals_from_gradient, off_road
from tireroad.roads.load import register

INTERPOLATIONS = ("bilinear", "bicubic")


class GridRoad(Road):
    """A height map on a regular grid.

    Parameters
    ----------
    z : ndarray (nx, ny), m
        Heights at the nodes, first index along x; NaN = no data.
    spacing : (float, float), m, > 0
        Node spacing dx, dy.
    origin : (float, float), m
        Position of node z[0, 0].
    mu : float or ndarray (nx, ny)
        Friction scale (a grid is interpolated bilinearly).
    interpolation : {'bilinear', 'bicubic'}
    path : str, optional
    """

    kind = "grid"

    def __init__(self, z, spacing, origin=(0.0, 0.0), mu=1.0, interpolation="bilinear", path=None):
        self.path = path
        self.z = np.asarray(z, dtype=float)
        self.dx, self.dy = (float(spacing[0]), float(spacing[1]))
        self.x0, self.y0 = (float(origin[0]), float(origin[1]))
        self.nx, self.ny = self.z.shape
        self.mu_grid = np.asarray(mu, dtype=float)
        if interpolation not in ("bilinear", "bicubic"):
            raise RoadError(f"unknown interpolation {interpolation!r}; expected 'bilinear' or 'bicubic'", path,
                            key="interpolation")
        self.interpolation = interpolation
        self._zflat = self.z.ravel()
        self._muflat = self.mu_grid.ravel() if self.mu_grid.ndim == 2 else None
        self._spline = None
        if interpolation == "bicubic":
            from scipy.interpolate import NdBSpline, RectBivariateSpline

            xs = self.x0 + self.dx * np.arange(self.nx)
            ys = self.y0 + self.dy * np.arange(self.ny)
            # FITPACK fits the interpolating spline; NdBSpline evaluates it and its derivatives
            # per point (FITPACK's own derivative call re-differentiates the whole grid each time)
            tx, ty, coef = RectBivariateSpline(xs, ys, self.z, kx=3, ky=3, s=0).tck
            self._spline = NdBSpline((tx, ty), coef.reshape(len(tx) - 4, len(ty) - 4), 3)

    @property
    def bounds(self):
        return (self.x0, self.x0 + self.dx * (self.nx - 1), self.y0, self.y0 + self.dy * (self.ny - 1))

    def _cells(self, x, y):
        """Cell indices (i, j), fractions (tx, ty) in [0, 1] and the inside-the-grid flag."""
        fx = (x - self.x0) / self.dx
        fy = (y - self.y0) / self.dy
        inside = (fx >= 0.0) & (fx <= self.nx - 1) & (fy >= 0.0) & (fy <= self.ny - 1)
        fx = np.where(inside, fx, 0.0)
        fy = np.where(inside, fy, 0.0)
        i = np.minimum(fx.astype(np.intp), self.nx - 2)
        j = np.minimum(fy.astype(np.intp), self.ny - 2)
        return i, j, fx - i, fy - j, inside

    def _bilinear(self, flat, i, j, tx, ty):
        """Bilinear value and its x, y derivatives (per unit of x, y) of a node array."""
        k = i * self.ny + j
        z00, z01 = flat[k], flat[k + 1]
        z10, z11 = flat[k + self.ny], flat[k + self.ny + 1]
        value = (1 - tx) * ((1 - ty) * z00 + ty * z01) + tx * ((1 - ty) * z10 + ty * z11)
        ddx = ((1 - ty) * (z10 - z00) + ty * (z11 - z01)) / self.dx
        ddy = ((1 - tx) * (z01 - z00) + tx * (z11 - z10)) / self.dy
        return value, ddx, ddy

    def query(self, x, y) -> RoadQuery:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if jit.ENABLED and self._spline is None and x.ndim == 1:
            mu_grid = self._muflat if self._muflat is not None else self._zflat[:0]
            return RoadQuery(*bilinear_query_kernel(x, y, self.x0, self.y0, self.dx, self.dy, self.nx, self.ny,
                                                    self._zflat, mu_grid, float(np.ravel(self.mu_grid)[0])))
        with np.errstate(invalid="ignore"):
            i, j, tx, ty, inside = self._cells(x, y)
        if self._spline is None:
            z, gx, gy = self._bilinear(self._zflat, i, j, tx, ty)
            inside &= np.isfinite(z)
        else:
            xi = np.column_stack([np.where(inside, x, self.x0), np.where(inside, y, self.y0)])
            z = self._spline(xi)
            gx = self._spline(xi, nu=(1, 0))
            gy = self._spline(xi, nu=(0, 1))
        gx = np.where(inside, gx, 0.0)
        gy = np.where(inside, gy, 0.0)
        if self._muflat is None:
            mu = np.full(len(x), float(self.mu_grid))
        else:
            mu = self._bilinear(self._muflat, i, j, tx, ty)[0]
        return off_road(RoadQuery(np.array(z, dtype=float), normals_from_gradient(gx, gy), mu, inside))

    def visual_mesh(self, x_range=None, y_range=None, spacing: float | None = None):
        """Triangles of the height map over its whole extent (or a region), at the grid's spacing or coarser."""
        xmin, xmax, ymin, ymax = self.bounds
        spacing = max(spacing or 0.0, self.dx, self.dy,
                      ((xmax - xmin) * (ymax - ymin) / 250_000.0) ** 0.5)
        return super().visual_mesh(x_range or (xmin, xmax), y_range or (ymin, ymax), spacing)

    def describe(self) -> dict:
        d = super().describe()
        finite = self.z[np.isfinite(self.z)]
        d.update({"units": "m", "nodes": [self.nx, self.ny], "spacing_m": [self.dx, self.dy],
                  "origin_m": [self.x0, self.y0], "interpolation": self.interpolation,
                  "z_range_m": [float(finite.min()), float(finite.max())] if finite.size else None,
                  "no_data_nodes": int(self.z.size - finite.size),
                  "mu": float(self.mu_grid) if self._muflat is None
                  else [float(np.nanmin(self.mu_grid)), float(np.nanmax(self.mu_grid))]})
        return d


# --------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------
@jit.kernel
def bilinear_query_kernel(x, y, x0, y0, dx, dy, nx, ny, zflat, muflat, mu_value):
    """`GridRoad.query` (bilinear) in one loop: the same cells, fractions and formulas.

    ``muflat`` is the friction grid, or empty for the constant ``mu_value``.
    """
    n = x.shape[0]
    z, normal = np.full(n, np.nan), np.empty((n, 3))
    mu, inside = np.zeros(n), np.zeros(n, np.bool_)
    for p in range(n):
        normal[p, 0], normal[p, 1], normal[p, 2] = 0.0, 0.0, 1.0
        fx = (x[p] - x0) / dx
        fy = (y[p] - y0) / dy
        if not (fx >= 0.0 and fx <= nx - 1 and fy >= 0.0 and fy <= ny - 1):
            continue
        i, j = min(int(fx), nx - 2), min(int(fy), ny - 2)
        tx, ty = fx - i, fy - j
        k = i * ny + j
        z00, z01, z10, z11 = zflat[k], zflat[k + 1], zflat[k + ny], zflat[k + ny + 1]
        value = (1 - tx) * ((1 - ty) * z00 + ty * z01) + tx * ((1 - ty) * z10 + ty * z11)
        if not math.isfinite(value):
            continue
        gx = ((1 - ty) * (z10 - z00) + ty * (z11 - z01)) / dx
        gy = ((1 - tx) * (z01 - z00) + tx * (z11 - z10)) / dy
        length = math.sqrt(gx * gx + gy * gy + 1.0)        # as `normals_from_gradient`
        z[p], inside[p] = value, True
        normal[p, 0], normal[p, 1], normal[p, 2] = -gx / length, -gy / length, 1.0 / length
        if muflat.shape[0]:
            m00, m01, m10, m11 = muflat[k], muflat[k + 1], muflat[k + ny], muflat[k + ny + 1]
            mu[p] = (1 - tx) * ((1 - ty) * m00 + ty * m01) + tx * ((1 - ty) * m10 + ty * m11)
        else:
            mu[p] = mu_value
    return z, normal, mu, inside


def _pair(value, path, key, where, positive):
    """A scalar or 2-vector of finite floats (a scalar repeated), checked."""
    try:
        arr = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        raise RoadError(f"value {value!r} is not numeric; expected a number or [x, y] {where}",
                        path, key=key) from None
    if arr.size == 1:
        arr = np.repeat(arr, 2)
    if arr.size != 2 or not np.all(np.isfinite(arr)) or (positive and np.any(arr <= 0)):
        raise RoadError(f"value {value!r}; expected {'a positive' if positive else 'a finite'} "
                        f"number or [x, y] pair (m) {where}", path, key=key)
    return tuple(float(a) for a in arr)


def _sidecar(path: Path) -> tuple[dict, Path]:
    """The JSON sidecar ``<stem>.json`` of a ``.npy``/``.png`` height map (missing: empty)."""
    side = path.with_suffix(".json")
    if not side.exists():
        return {}, side
    try:
        meta = json.loads(side.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        line = getattr(exc, "lineno", None)
        raise RoadError(f"sidecar is not readable JSON ({exc.__class__.__name__}: "
                        f"{getattr(exc, 'msg', exc)})", side, line) from None
    if not isinstance(meta, dict):
        raise RoadError("sidecar must be a JSON object {\"spacing\": ..., ...}", side)
    return meta, side


def _build(z, meta: dict, path: Path, meta_file: Path, where: str) -> GridRoad:
    """A `GridRoad` from heights and metadata, every field checked."""
    z = np.asarray(z)
    if z.ndim != 2 or z.dtype.kind not in "fiu":
        raise RoadError(f"height array has shape {z.shape} and dtype {z.dtype}; expected a 2D "
                        "numeric array (nx, ny)", path, key="z")
    z = z.astype(float)
    if min(z.shape) < 2:
        raise RoadError(f"height array has shape {z.shape}; expected at least 2 x 2 nodes", path, key="z")
    if np.isinf(z).any():
        raise RoadError("height array holds infinite values; expected finite heights (NaN = no data)",
                        path, key="z")
    if meta.get("spacing") is None:
        raise RoadError(f"height map has no spacing; expected 'spacing' (m: a number or [dx, dy]) "
                        f"{where}", meta_file, key="spacing")
    spacing = _pair(meta["spacing"], meta_file, "spacing", where, positive=True)
    origin = _pair(meta.get("origin", 0.0), meta_file, "origin", where, positive=False)
    interp = str(np.asarray(meta.get("interpolation", "bilinear"))).strip().lower()
    if interp not in INTERPOLATIONS:
        raise RoadError(f"unknown interpolation {interp!r}; expected 'bilinear' or 'bicubic'",
                        meta_file, key="interpolation")
    if interp == "bicubic" and (min(z.shape) < 4 or np.isnan(z).any()):
        raise RoadError(f"bicubic interpolation needs at least 4 x 4 nodes and no NaN (got "
                        f"{z.shape}, {int(np.isnan(z).sum())} NaN); use 'bilinear'", path,
                        key="interpolation")
    try:
        mu = np.asarray(meta.get("mu", 1.0), dtype=float)
    except (TypeError, ValueError):
        mu = None
    if mu is None or not (mu.ndim == 0 or mu.shape == z.shape) or not np.all(np.isfinite(mu)) \
            or np.any(mu < 0):
        raise RoadError(f"mu must be a number >= 0 or an array of the heights' shape {z.shape}",
                        meta_file, key="mu")
    if np.isnan(z).all():
        raise RoadError("height array is all NaN; expected heights", path, key="z")
    return GridRoad(z, spacing, origin, mu, interp, str(path))


@register(extensions=(".npz",))
def load_npz(path: str) -> GridRoad:
    """Read a self-contained ``.npz`` height map (keys z, spacing, origin, mu, interpolation)."""
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as data:
            meta = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError) as exc:
        raise RoadError(f"not a readable .npz archive ({exc})", p) from None
    if "z" not in meta:
        raise RoadError(f"archive has no array 'z' (has: {', '.join(sorted(meta)) or 'nothing'}); "
                        "expected z (nx, ny) heights", p, key="z")
    for key in ("spacing", "origin", "mu"):
        if key in meta and meta[key].dtype.kind not in "fiu":
            raise RoadError(f"'{key}' has dtype {meta[key].dtype}; expected numbers", p, key=key)
    return _build(meta.pop("z"), meta, p, p, "in the .npz archive")


@register(extensions=(".npy",))
def load_npy(path: str) -> GridRoad:
    """Read a ``.npy`` height array with its ``<stem>.json`` sidecar."""
    p = Path(path)
    try:
        z = np.load(p, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise RoadError(f"not a readable .npy array ({exc})", p) from None
    meta, side = _sidecar(p)
    return _build(z, meta, p, side, f"in the sidecar {side.name}")


@register(extensions=(".png",))
def load_png(path: str) -> GridRoad:
    """Read a 16-bit greyscale ``.png`` height map with its ``<stem>.json`` sidecar."""
    import cv2

    p = Path(path)
    counts = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    if counts is None:
        raise RoadError("not a readable PNG image", p)
    if counts.ndim != 2 or counts.dtype != np.uint16:
        raise RoadError(f"image is {counts.dtype} with shape {counts.shape}; expected a 16-bit "
                        "greyscale PNG (one channel, uint16)", p)
    meta, side = _sidecar(p)
    where = f"in the sidecar {side.name}"
    if meta.get("z_scale") is None:
        raise RoadError(f"PNG height map has no height scale; expected 'z_scale' (m per count) {where}",
                        side, key="z_scale")
    scale = _pair(meta["z_scale"], side, "z_scale", where, positive=True)[0]
    offset = _pair(meta.get("z_offset", 0.0), side, "z_offset", where, positive=False)[0]
    # image rows run top to bottom = +y to -y; columns are x: transpose to (x, y) and flip y
    z = offset + scale * counts[::-1, :].T.astype(float)
    return _build(z, meta, p, side, where)
