"""Wheel-frame geometry shared by the contact methods.

Frames (ISO-W, docs/design.md): the spin axis ``y`` points to the vehicle's left; for a
road normal ``n`` the wheel heading is ``x = normalize(y × n)`` and the wheel-plane
"up" direction is ``z_w = x × y`` — the projection of ``n`` onto the wheel centre
plane, so ``z_w = n`` for a wheel upright on the road and ``n · z_w = cos(camber)``.

The sampled methods place road samples at ``c + ξ x + w y − ζ z_w`` (ξ along the
heading, w along the spin axis, ζ depth below the centre in the wheel plane). The
three directions are orthonormal, so volumes in (ξ, w, ζ) are volumes in the world,
and the tire, a solid of revolution about ``y``, is a stack of discs of radius
``r(w)`` in that frame whatever the normal used to build it.

The normal that builds the frames is the patch-scale road plane's (`patch_plane`), never
the normal of the one road cell under a point. The bound every method keeps is the rigid
tire's vertical overlap (`cylinder_bottom`, `sampled_overlap`; `base.guard`).
"""

from __future__ import annotations

import numpy as np

from tireroad import jit
from tireroad.errors import ContactError, TireError
from tireroad.contact import kernels as K

UP = np.array([0.0, 0.0, 1.0])

# A road sample whose normal is within this cosine of perpendicular to the chord
# (a wall steeper than ~72° to the wheel plane) is intersected as if the wall were at
# this cosine: the tangent-plane step below would otherwise divide by ~0.
MIN_CHORD_COSINE = 0.3

# The world lattice of road samples sits at (k − LATTICE_OFFSET)·spacing along the heading,
# off the round numbers where test obstacles, CRG grids and mesh vertices put their
# edges: a sample exactly on an edge would flip sides with rounding as the wheel moves.
LATTICE_OFFSET = 0.381966      # the golden-section fraction: far from any simple ratio

# Allowance (m) of `base.guard` over the deepest sampled overlap for the volume-based
# methods (equivalent volume, enveloping): their equivalent penetration (that of a flat road
# giving the same overlap) exceeds the overlap's depth where overlap is spread out: thin and
# long on a concave road (measured on random roads: up to 0.4 mm), or a sliver at the far
# end of the patch added to the overlap under the centre (a step entering: 0.2 mm).
VOLUME_ALLOWANCE = 0.001

# Ridge of the equivalent-volume method's effective-plane fit (`solve_plane`): the fit is
# pulled toward the frame's plane (the patch plane) where the overlap spans little (a sliver
# on the road at its edge would otherwise tilt it by any angle); on a plane the two agree.
FIT_RIDGE = 1e-2

# Depth (m) standing for "no road along this chord" (off the road): far below any tire.
NO_ROAD_DEPTH = 1.0e3


# -- input checks ---------------------------------------------------------------------------
def wheel_centers(centers) -> np.ndarray:
    """Wheel centres as a finite (N, 3) float array, or a `ContactError`."""
    c = np.asarray(centers, dtype=float)
    if c.ndim == 1 and c.shape == (3,):
        c = c[None, :]
    if c.ndim != 2 or c.shape[1] != 3:
        raise ContactError(f"wheel centres have shape {c.shape}; expected (N, 3) in m")
    if not np.all(np.isfinite(c)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(c), axis=1))[0])
        raise ContactError(f"wheel centre {bad} is {c[bad].tolist()}; expected finite coordinates (m)")
    return c


def unit_spin_axes(spin_axes, n: int) -> np.ndarray:
    """Unit spin axes (N, 3); a zero-length or non-finite axis is a `ContactError`."""
    s = np.asarray(spin_axes, dtype=float)
    if s.ndim == 1 and s.shape == (3,):
        s = s[None, :]
    if s.shape != (n, 3):
        raise ContactError(f"spin axes have shape {s.shape}; expected ({n}, 3), one per wheel centre")
    length = np.sqrt(np.einsum("ij,ij->i", s, s))
    bad = ~np.isfinite(length) | (length < 1e-12)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ContactError(f"spin axis of wheel {i} is {s[i].tolist()}; expected a finite, non-zero "
                           "vector along the wheel's axle pointing to the vehicle's left")
    return s / length[:, None]


def wheel_inputs(centers, spin_axes) -> tuple[np.ndarray, np.ndarray]:
    """`wheel_centers` and `unit_spin_axes` together, compiled when `tireroad.jit` is on."""
    if jit.ENABLED:
        c = np.asarray(centers, dtype=float)
        s = np.asarray(spin_axes, dtype=float)
        if c.ndim == 2 and c.shape[1] == 3 and s.shape == c.shape:
            y = np.empty(c.shape)
            if K.unit_axes_if_valid(c, s, y):
                return c, y
    c = wheel_centers(centers)                       # the numpy checks name the bad input
    return c, unit_spin_axes(spin_axes, len(c))


def check_tire_size(tire) -> tuple[float, float]:
    """(UNLOADED_RADIUS, WIDTH) in m, both finite and > 0, or a `TireError`."""
    r0, w = float(tire.unloaded_radius), float(tire.width)
    if not (np.isfinite(r0) and r0 > 0):
        raise TireError(f"UNLOADED_RADIUS = {r0!r} m; expected a finite value > 0",
                        getattr(tire, "path", None), key="[DIMENSION] UNLOADED_RADIUS")
    if not (np.isfinite(w) and w > 0):
        raise TireError(f"WIDTH = {w!r} m; expected a finite value > 0",
                        getattr(tire, "path", None), key="[DIMENSION] WIDTH")
    return r0, w


def checked_shape(tire) -> np.ndarray | None:
    """The tire's ``[SHAPE]`` table (radius fraction, width fraction), checked again.

    `tire.load_tire` already rejects bad tables in files; this catches hand-built
    `TireProperties`. Width fractions must rise strictly from the centre plane, both
    columns must lie in the unit range (radius fraction in (0, 1]).
    """
    shape = getattr(tire, "shape", None)
    if shape is None:
        return None
    path = getattr(tire, "path", None)
    table = np.asarray(shape, dtype=float)
    if table.ndim != 2 or table.shape[1] != 2 or len(table) < 2:
        raise TireError(f"[SHAPE] table has shape {table.shape}; expected at least 2 rows of "
                        "(radius fraction, width fraction)", path, key="[SHAPE]")
    radial, width = table[:, 0], table[:, 1]
    for i in range(len(table)):
        if not (0.0 < radial[i] <= 1.0 and 0.0 <= width[i] <= 1.0):
            raise TireError(f"row {i + 1} ({radial[i]:g}, {width[i]:g}) outside the unit range; expected "
                            "radius fraction in (0, 1] and width fraction in [0, 1]", path, key="[SHAPE]")
        if i and not width[i] > width[i - 1]:
            raise TireError(f"row {i + 1}: width fraction {width[i]:g} is not above the previous "
                            f"{width[i - 1]:g}; expected width fractions increasing from the centre plane",
                            path, key="[SHAPE]")
    return table


# -- the tire's cross-section --------------------------------------------------------------
def section_radius(tire, w: np.ndarray) -> np.ndarray:
    """Radius (m) of the tire's solid of revolution at lateral offsets ``w`` (m) from the centre plane.

    ``[SHAPE]`` gives radius fractions of UNLOADED_RADIUS against width fractions of
    the half width, symmetric about the centre plane, linearly interpolated; without
    ``[SHAPE]`` the section is a rectangle. Outside the section the radius is 0.
    """
    r0, width = check_tire_size(tire)
    shape = checked_shape(tire)
    frac = np.abs(np.asarray(w, dtype=float)) / (0.5 * width)
    if shape is None:
        r = np.full(frac.shape, r0)
        last = 1.0
    else:
        r = r0 * np.interp(frac, shape[:, 1], shape[:, 0])
        last = shape[-1, 1]
    return np.where(frac <= last + 1e-12, r, 0.0)


def strip_centres(width: float, n: int) -> np.ndarray:
    """Centres (m) of ``n`` equal lateral strips across ``width``, symmetric about 0."""
    return (np.arange(n) + 0.5) * (width / n) - 0.5 * width


def segment_area(r: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Area (m²) of a disc of radius ``r`` below a chord at ``depth`` above its lowest point.

    A = r² acos((r − d)/r) − (r − d) √(2 r d − d²), d clipped to [0, 2r].
    """
    r = np.asarray(r, dtype=float)
    d = np.clip(depth, 0.0, 2.0 * r)
    with np.errstate(invalid="ignore", divide="ignore"):
        cosang = np.where(r > 0, (r - d) / np.where(r > 0, r, 1.0), 1.0)
    return r * r * np.arccos(np.clip(cosang, -1.0, 1.0)) - (r - d) * np.sqrt(np.maximum(2.0 * r * d - d * d, 0.0))


# -- frames and slopes ---------------------------------------------------------------------
def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (N, 3) arrays."""
    return np.einsum("ij,ij->i", a, b)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (N, 3) arrays (np.cross costs ~15 µs on small arrays)."""
    out = np.empty(a.shape if a.shape[0] >= b.shape[0] else b.shape)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def normalize(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` scaled to unit length (rows of length 0 stay 0)."""
    length = np.sqrt(np.einsum("ij,ij->i", v, v))
    return v / np.where(length > 0, length, 1.0)[:, None]


def wheel_frame(y: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Heading ``x = normalize(y × n)`` and wheel-plane up ``z_w = x × y`` for unit spin axes ``y``.

    A wheel lying flat on the road (y ∥ n) has no heading; it gets the heading of
    the world x axis projected off ``y`` so that the frame stays defined.
    """
    x = cross(y, n)
    length = np.sqrt(np.einsum("ij,ij->i", x, x))
    flat = length < 1e-9
    if flat.any():  # pragma: no branch
        ref = np.where(np.abs(y[flat, 0:1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]])
        x[flat] = ref - dot(ref, y[flat])[:, None] * y[flat]
        length[flat] = np.sqrt(np.einsum("ij,ij->i", x[flat], x[flat]))
    x = x / length[:, None]
    return x, cross(x, y)


def slope_along(v: np.ndarray) -> np.ndarray:
    """dz per horizontal metre along directions ``v`` (N, 3) lying in a road plane."""
    horizontal = np.sqrt(v[:, 0] ** 2 + v[:, 1] ** 2)
    return v[:, 2] / np.maximum(horizontal, 1e-12)


def plane_slopes(n: np.ndarray, y: np.ndarray, x: np.ndarray | None = None):
    """(forward slope, camber slope) of planes of normal ``n`` for wheels of spin axis ``y``.

    Forward slope: dz/dx along the heading x = y × n (pass ``x`` if known); camber
    slope: dz/dy along the plane's lateral direction n × x (the spin axis for an
    upright wheel).
    """
    if x is None:
        x, _ = wheel_frame(y, n)
    return slope_along(x), slope_along(cross(n, x))


def lattice_phase(c: np.ndarray, x: np.ndarray, y: np.ndarray, spacing: float) -> np.ndarray:
    """Offset φ in [0, spacing) of a world-fixed lattice of road samples along the heading.

    Samples at ξ_k = k·spacing − φ (ξ along ``x``) stay at the same world points
    while the wheel translates along ``x``: φ follows the centre's coordinate
    along the horizontal heading ``e = normalize(y × up)`` (which does not depend
    on the road normal), so interpolating between them is continuous in the
    wheel position — a step edge ramps in instead of jumping from sample to sample.
    """
    e = cross(y, UP[None, :])
    length = np.sqrt(e[:, 0] ** 2 + e[:, 1] ** 2)
    ok = length > 1e-9
    e = e / np.where(ok, length, 1.0)[:, None]
    xe = dot(x, e)                                   # horizontal metres per metre along x
    ok &= xe > 1e-6
    xe = np.where(ok, xe, 1.0)
    step = spacing * xe
    s = dot(c, e)
    return np.where(ok, np.mod(s + LATTICE_OFFSET * step, step) / xe, 0.0)


# -- road sampling ---------------------------------------------------------------------------
def query_points(road, points: np.ndarray):
    """One batched road query at the (x, y) of ``points`` (M, 3).

    Returns ``z, normal, mu, ok`` with ``ok = inside & finite``; where not ok,
    z is 0, normal (0, 0, 1) and mu 0 (callers mask with ``ok``).
    """
    return query_xy(road, np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1]))


def query_xy(road, x: np.ndarray, y: np.ndarray):
    """`query_points` at flat coordinate arrays ``x``, ``y`` (M,) m."""
    return _answers(road.query(x, y))


def query_raw(road, x: np.ndarray, y: np.ndarray):
    """One road query at ``x``, ``y`` (M,) m for the staged kernels (`stencil_stage`):
    ``z, normal, mu, inside`` as the road answered (float arrays, bool ``inside``), which the
    kernels sanitize as `query_xy` does; answers of other types are sanitized here."""
    q = road.query(x, y)
    z = np.asarray(q.z, dtype=float).reshape(-1)
    normal = np.asarray(q.normal, dtype=float).reshape(-1, 3)
    mu = np.asarray(q.mu, dtype=float).reshape(-1)
    inside = np.asarray(q.inside).reshape(-1)
    if inside.dtype == np.bool_ and inside.shape == z.shape == mu.shape and normal.shape[0] == z.shape[0]:
        return z, normal, mu, inside
    return _answers(q)


def stencil_args(r0: float, width: float, reach: float = 0.3) -> tuple:
    """`patch_layout` as the compiled stencil takes it: dx, rx, kx, dw, rw, kw (floats);
    ``reach`` of R0 (default `PATCH_REACH`[0])."""
    (dx, rx, kx), (dw, rw, kw) = patch_layout(r0, width, reach)
    return dx, rx, kx.astype(float), dw, rw, kw.astype(float)


def staged_stencil(road, centers, spin_axes, stencil):
    """The first stage of a compiled contact evaluation: unit spin axes, the patch stencil
    (``stencil``: `stencil_args`) and its road query (`query_raw`).

    Returns (c, y, answers, (hf, xi, w, tent)), or None where the inputs need the checks of
    `wheel_inputs` (which then raise the error naming the wheel).
    """
    c = np.asarray(centers, dtype=float)
    s = np.asarray(spin_axes, dtype=float)
    if not (c.ndim == 2 and c.shape[1] == 3 and s.shape == c.shape):
        return None
    valid, y, px, py, xi, w, tent, hf = K.stencil_stage(c, s, *stencil, LATTICE_OFFSET)
    if not valid:
        return None
    return c, y, query_raw(road, px, py), (hf, xi, w, tent)


def _answers(q):
    """`query_xy` of a road's answer ``q``."""
    z = np.asarray(q.z, dtype=float).reshape(-1)
    normal = np.asarray(q.normal, dtype=float).reshape(-1, 3)
    mu = np.asarray(q.mu, dtype=float).reshape(-1)
    if jit.ENABLED:
        inside = np.asarray(q.inside).reshape(-1)
        if inside.dtype == np.bool_ and inside.shape == z.shape == mu.shape:
            return K.sanitize_query(z, normal, mu, inside)
    ok = np.asarray(q.inside, dtype=bool).reshape(-1) & np.isfinite(z) & np.all(np.isfinite(normal), axis=1)
    if not ok.all():
        z = np.where(ok, z, 0.0)
        normal = np.where(ok[:, None], normal, UP)
        mu = np.where(ok, mu, 0.0)
    return z, normal, mu, ok


def chord_depth(points: np.ndarray, depth0, z, normal, ok, z_w: np.ndarray) -> np.ndarray:
    """Depth (m, along −z_w from the centre) where chords along ``z_w`` meet the road.

    Each chord passes through a query point ``points`` at depth ``depth0``; the road
    is replaced by its tangent plane at the queried surface point ``(x, y, z)`` with
    ``normal``, which is exact on any plane and first order elsewhere. Off the road
    the depth is `NO_ROAD_DEPTH`.
    """
    cosine = np.maximum(np.einsum("...j,...j->...", normal, z_w), MIN_CHORD_COSINE)
    d = depth0 + normal[..., 2] * (points[..., 2] - z) / cosine
    return np.where(ok, d, NO_ROAD_DEPTH)


def flat_volume_table(volume_of, r0: float, n: int = 4001, max_fraction: float = 0.3):
    """Tabulate a tire's flat-road overlap volume against penetration.

    Parameters
    ----------
    volume_of : callable
        ``volume_of(pen) -> volume`` for an array of penetrations (m) of the upright
        wheel on a flat road, in the method's own discretisation.
    r0 : float, m
    n, max_fraction : table size and range (penetrations 0 .. max_fraction·r0).

    Returns
    -------
    (volume, penetration) : strictly increasing arrays for `np.interp`.
    """
    pen = np.linspace(0.0, max_fraction * r0, n)
    vol = volume_of(pen)
    keep = np.concatenate([[True], np.diff(vol) > 0])
    return vol[keep], pen[keep]


def equivalent_penetration(volume: np.ndarray, table) -> np.ndarray:
    """Penetration (m) that gives ``volume`` on a flat road, from `flat_volume_table`.

    Beyond the table the last slope is extended (a very deep tire keeps getting deeper).
    """
    vol, pen = table
    out = np.interp(volume, vol, pen)
    beyond = volume > vol[-1]
    if beyond.any():
        slope = (pen[-1] - pen[-2]) / (vol[-1] - vol[-2])
        out = np.where(beyond, pen[-1] + (volume - vol[-1]) * slope, out)
    return out


def camber_prior(n: np.ndarray, y: np.ndarray, cos0: np.ndarray) -> np.ndarray:
    """Camber slope dζ/dw (-) of the road plane of normal ``n`` as `chord_depth` samples see it.

    On a plane the chord depth at lateral offset w rises by ``(n·y) / max(n·z_w,
    MIN_CHORD_COSINE)`` per metre (``cos0`` = n·z_w, m/m): tan(camber) up to a camber of
    72.5°, then the slope of the floored chord. The plane fits are pulled toward this
    where their samples cannot tell; with ``cos0`` itself (→ 0 for a wheel lying flat,
    y ∥ n) the pull would be toward an infinite slope.
    """
    return dot(n, y) / np.maximum(cos0, MIN_CHORD_COSINE)


def solve_plane(weights, xi, w, depth, prior_b, prior_c, xi_scale, w_scale, ridge=1e-6, votes_b=0.0,
                votes_c=0.0):
    """Weighted least-squares depth plane ζ = a + b ξ + c w per wheel, batched.

    Parameters
    ----------
    weights, xi, w, depth : ndarray (N, M)
        Sample weights (≥ 0), positions (m) and depths (m).
    prior_b, prior_c : ndarray (N,)
        Slopes the fit is pulled toward, by a ridge ``ridge`` (default 1e-6) times the
        sample spread, where the samples cannot tell (all in one column or one strip).
    xi_scale, w_scale : float, m
        Extent of the sample grid along ξ and w (sets the ridge).
    votes_b, votes_c : float or ndarray (N,), m²
        Further pull toward ``prior_b``, ``prior_c``, added to the ridge (weight times m²
        of spread: the votes of samples lying on the prior plane; default 0, none).

    Returns
    -------
    a, b, c : ndarray (N,)

    Notes
    -----
    The normal equations with ``a`` eliminated: the slopes solve the 2×2 system of the
    weighted (co)variances about the weighted means (ξ̄, w̄, ζ̄), plus the ridge, by
    Cramer's rule; then a = ζ̄ − b ξ̄ − c w̄. Centred sums keep a fit that the ridge
    decides (all weight in one strip: the w-variance is 0) free of the cancellation
    Σ q w² − (Σ q w)²/Σ q, which the ridge's 1e-6 would amplify 10⁶-fold.
    """
    s0 = np.maximum(weights.sum(axis=1), 1e-300)
    xm = (weights * xi).sum(axis=1) / s0
    wm = (weights * w).sum(axis=1) / s0
    dm = (weights * depth).sum(axis=1) / s0
    dx, dw, dd = xi - xm[:, None], w - wm[:, None], depth - dm[:, None]
    lb, lc = ridge * s0 * xi_scale ** 2 + votes_b, ridge * s0 * w_scale ** 2 + votes_c
    sxx = (weights * dx * dx).sum(axis=1) + lb
    sww = (weights * dw * dw).sum(axis=1) + lc
    sxw = (weights * dx * dw).sum(axis=1)
    rb = (weights * dx * dd).sum(axis=1) + lb * prior_b
    rc = (weights * dw * dd).sum(axis=1) + lc * prior_c
    det = sxx * sww - sxw * sxw
    b = (rb * sww - rc * sxw) / det
    c = (sxx * rc - sxw * rb) / det
    return dm - b * xm - c * wm, b, c


# -- the patch-scale road plane --------------------------------------------------------------
# Stencil of road samples for the plane that orients every method (`patch_plane`): a
# lattice fixed in the world, PATCH_STEP apart (fractions of R0 along the heading, of WIDTH
# across), weighted by a tent that falls to 0 at PATCH_REACH from the stencil's centre.
PATCH_STEP = (0.1, 0.15)
PATCH_REACH = (0.3, 0.45)
# Reach along the heading (of R0) of the stencil whose plane orients the sampled methods'
# frame (equivalent volume, enveloping): the reference road the obstacles stand on more
# than the obstacles, so that a cleat leans the frame by a fraction of a degree only.
FRAME_REACH = 0.6
# ... in which samples this far (m) above the previous fit start to lose weight (the
# enveloping cams' default ELLIPS_MAX_STEP at the reference radius: a higher wall is an
# obstacle on the road, not the road).
FRAME_RISE = 0.025
# A sample this far (m) or more below the previous fit carries no weight in the next: the
# tire bridges joints and holes and rests on the tops around them.
BRIDGE_DEPTH = 0.01
PATCH_PASSES = 3
# Ridge of the patch fit (`solve_plane`): small enough to leave the slope of a plane exact
# to round-off, so that the methods stay exact on planes.
PATCH_RIDGE = 1e-12
# Where part of the stencil is off the road (its edge, a NaN hole), its missing tent weight
# votes for a level plane (`patch_plane`), spread as the whole stencil is (`stencil_spread`),
# this many votes per unit of weight (the value is `kernels.PATCH_PULL`): as if the missing
# part lay level. Level, not the wheel's attitude: a wheel's camber is not the road's.
PATCH_PULL = K.PATCH_PULL


def horizontal_frame(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal heading ``e = normalize(y × up)`` and ``p = up × e`` (the spin axis
    direction, levelled) of wheels with unit spin axes ``y`` (N, 3).

    A wheel lying flat (y vertical) gets the world x axis as heading.
    """
    e = cross(y, UP[None, :])
    length = np.sqrt(e[:, 0] ** 2 + e[:, 1] ** 2)
    flat = length < 1e-9
    e = np.where(flat[:, None], [[1.0, 0.0, 0.0]], e / np.where(flat, 1.0, length)[:, None])
    return e, cross(UP[None, :], e)


def patch_layout(r0: float, width: float, reach: float = PATCH_REACH[0]):
    """Stencil spacing d (m), reach r (m) and lattice node numbers k of the patch stencil,
    along the heading (``reach`` · R0) and across: ((d, r, k), (d, r, k)).

    A node sits at k d − φ from the stencil's centre, φ in [0, d) its lattice phase, and
    weighs max(1 − |k d − φ| / r, 0): with m = ceil(r / d) (r = m d up to round-off) only
    k = 1 − m … m can weigh anything, so those 2m are the nodes. (Nodes beyond, always of
    weight 0, would change no fit, mean or test of `patch_plane`: a term of weight 0 adds
    an exact 0 to each sum.)
    """
    out = []
    for scale, step, reach in ((r0, PATCH_STEP[0], reach), (width, PATCH_STEP[1], PATCH_REACH[1])):
        d, r = step * scale, reach * scale
        m = int(np.ceil(r / d - 1e-9))
        out.append((d, r, np.arange(2 * m) - m + 1))
    return tuple(out)


def patch_stencil(at: np.ndarray, e: np.ndarray, p: np.ndarray, r0: float, width: float,
                  reach: float = PATCH_REACH[0]):
    """The patch stencil around the points ``at`` (N, ≥2), m.

    Returns flat (x, y) arrays (N·K,) in (wheel, row, column) order, the offsets ξ, w
    (N, K) of the nodes from ``at`` along ``e`` and ``p``, and their tent weights (N, K).
    The nodes sit on a lattice fixed in the world (phase from the position of ``at``
    along e and p, as `lattice_phase`), so a node keeps its road height while the wheel
    moves and only its weight changes, continuously: the plane is a continuous function
    of the wheel's position even where the road is not (a step).
    """
    (dx, rx, kx), (dw, rw, kw) = patch_layout(r0, width, reach)
    sx = at[:, 0] * e[:, 0] + at[:, 1] * e[:, 1]
    sw = at[:, 0] * p[:, 0] + at[:, 1] * p[:, 1]
    phx = np.mod(sx + LATTICE_OFFSET * dx, dx)
    phw = np.mod(sw + LATTICE_OFFSET * dw, dw)
    xi = kx[None, :] * dx - phx[:, None]                                # (N, R)
    w = kw[None, :] * dw - phw[:, None]                                 # (N, C)
    n = len(at)
    XI = np.repeat(xi, len(kw), axis=1)
    W = np.tile(w, (1, len(kx)))
    tent = (np.maximum(1.0 - np.abs(XI) / rx, 0.0) * np.maximum(1.0 - np.abs(W) / rw, 0.0))
    px = at[:, 0:1] + XI * e[:, 0:1] + W * p[:, 0:1]
    py = at[:, 1:2] + XI * e[:, 1:2] + W * p[:, 1:2]
    return px.ravel(), py.ravel(), XI, W, tent.reshape(n, -1)


def stencil_spread(tent, xi, w):
    """Tent-weighted variances (m²) of the stencil's offsets ``xi`` and ``w`` (N, K) about their
    weighted means: the spread along and across of a whole stencil, (N,) each."""
    s = tent.sum(axis=1)
    out = []
    for v in (xi, w):
        d = v - ((tent * v).sum(axis=1) / s)[:, None]
        out.append((tent * d * d).sum(axis=1) / s)
    return out


def patch_plane(z, ok, mu, e, p, xi, w, tent, r0, width, rise=np.inf, ridge=PATCH_RIDGE):
    """The patch-scale road plane from the stencil samples: normal, height at the stencil
    centre, mu, and whether any sample was on the road.

    Parameters
    ----------
    z, ok, mu : ndarray (N·K,)
        Road answers at `patch_stencil`'s points (z in m; ok = on the road, finite).
    e, p : ndarray (N, 3)
        `horizontal_frame` of the wheels.
    xi, w, tent : ndarray (N, K)
        Node offsets (m) along ``e`` and ``p`` and tent weights, from `patch_stencil`.
    rise : float, m
        Samples more than ``rise`` above the previous fit lose weight too, none at 2·rise
        (walls and kerbs that stand on the road rather than being it; inf: none).

    Returns
    -------
    normal : ndarray (N, 3), unit, up
    height : ndarray (N,), m
        The plane's z at the stencil centre (0 where no sample is on the road).
    mu : ndarray (N,)
        Tent-weighted friction of the samples on the road.
    any_ok : ndarray (N,), bool
        Some sample with weight on the road.

    Notes
    -----
    Why a plane through a stencil (Chrono::Vehicle's FOUR_POINTS idea, with more
    points): the normal of the grid cell under a point describes 1 cm of a scanned
    road; at a block edge it tilts by 60° and more, which no tire sees. The stencil
    reaches ±0.3 R0 along the heading (`PATCH_REACH`; nodes 0.1 R0 apart, Chrono's dx)
    and ±0.45 WIDTH across (0.15 WIDTH apart; Chrono's dy is 0.3 WIDTH): about the half
    contact length of a loaded tire, so the plane is that of the contact patch, with
    enough samples (6 × 6 with weight, `patch_layout`) that a joint under a row or a
    column does not decide it. `PATCH_PASSES` weighted least-squares fits z = a + b ξ + c w
    (`solve_plane`; where the samples cannot tell a slope, all in one row or column as
    at a road edge, it is level): the first with the tent weights, each next one with
    each sample's weight ramped from its tent weight (on or above the previous plane)
    to 0 at `BRIDGE_DEPTH` below it, so that joints and holes, which the tire bridges,
    drop out. Where part of the stencil is off the road (at its edge, over a NaN hole) the
    tent weight missing there votes for a level plane in every fit (`PATCH_PULL` votes per
    unit of weight, spread along and across as the whole stencil's samples are:
    `stencil_spread`): the road beyond the edge is unknown, roads are built level but for a
    few per cent, and the column or two of samples left at a ragged edge cannot tell a slope
    across, least of all once the bridging passes have dropped those in its joints (the
    plane tilted by up to 50° across level setts there; the one-point follower's shoulder
    rule then lost the contact of a tire pressed 15-20 mm into the setts). On a sloped road
    the plane leans toward level by the share off the road: on a 10 % grade with 3 % cross
    slope (6° of tilt) by 1.7° (median) with more than half of the stencil on the road,
    by 5° with a quarter to a half. Where the whole stencil is on the road nothing votes.
    All weights are continuous, so the plane moves continuously with the wheel. On any
    plane every sample lies on it and, with the whole stencil on the
    road, every fit is the plane exactly, whatever its slope.
    """
    n, k = len(e), xi.shape[1]
    z2, ok2 = z.reshape(n, k), ok.reshape(n, k)
    base = np.where(ok2, tent, 0.0)
    any_ok = (base > 0).any(axis=1)
    zero_z = np.where(ok2, z2, 0.0)
    zeros = np.zeros(n)
    wgt = np.where(any_ok[:, None], base, 1.0)          # off the road: a level plane, unused
    # the stencil's weight off the road votes for level, spread as the whole stencil
    missing = PATCH_PULL * np.where(ok2, 0.0, tent).sum(axis=1)
    spread_xi, spread_w = stencil_spread(tent, xi, w)
    votes_b, votes_c = missing * spread_xi, missing * spread_w
    for _ in range(PATCH_PASSES):
        a, b, c = solve_plane(wgt, xi, w, zero_z, zeros, zeros, r0, width, ridge, votes_b, votes_c)
        residual = zero_z - (a[:, None] + b[:, None] * xi + c[:, None] * w)
        keep = np.clip(1.0 + residual / BRIDGE_DEPTH, 0.0, 1.0) * np.clip(2.0 - residual / rise, 0.0, 1.0)
        wgt = np.where(any_ok[:, None], base * keep, 1.0)
    normal = normalize(UP[None, :] - b[:, None] * e - c[:, None] * p)
    total = np.maximum(base.sum(axis=1), 1e-300)
    mu_mean = (base * np.where(ok2, mu.reshape(n, k), 0.0)).sum(axis=1) / total
    return (np.where(any_ok[:, None], normal, UP), np.where(any_ok, a, 0.0), mu_mean, any_ok)


def patch_plane_at(road, at, y, r0, width, reach=PATCH_REACH[0], rise=np.inf, ridge=PATCH_RIDGE):
    """`patch_plane` of wheels with spin axes ``y`` around the points ``at`` (N, 3), from one
    road query; ``reach`` (of R0), ``rise`` (m) and ``ridge`` as `patch_stencil`, `patch_plane`
    and `solve_plane`.

    Returns normal, height, mu, any_ok (as `patch_plane`).
    """
    if jit.ENABLED:
        (dx, rx, kx), (dw, rw, kw) = patch_layout(r0, width, reach)
        px, py, xi, w, tent, hf = K.patch_stencil(at, y, dx, rx, kx.astype(float), dw, rw, kw.astype(float),
                                                  LATTICE_OFFSET)
        z, _, mu, ok = query_xy(road, px, py)
        return K.patch_fit(z, ok, mu, hf, xi, w, tent, r0, width, PATCH_PASSES, BRIDGE_DEPTH, float(rise),
                           float(ridge))
    e, p = horizontal_frame(y)
    px, py, xi, w, tent = patch_stencil(at, e, p, r0, width, reach)
    z, _, mu, ok = query_xy(road, px, py)
    return patch_plane(z, ok, mu, e, p, xi, w, tent, r0, width, rise, ridge)


# -- the rigid cylinder's vertical overlap (the bound every method keeps) --------------------
# Lean of the spin axis from the horizontal (rad) beyond which `sampled_overlap` sets no cap.
LEAN_UNCAPPED = np.radians(60.0)


def cylinder_bottom(c, y, r0, width, px, py):
    """Height (m) of the rigid tire's bottom, a cylinder of radius ``r0`` and ``width`` about
    the spin axis, over the horizontal points (px, py) (N, M); +inf where the vertical
    through a point misses the cylinder.

    The bottom over the horizontal offset s from the centre is at
    z = c_z + s_p tan γ − sqrt(R0² − ξ²) / cos γ with ξ = s·e, s_p = s·p (`horizontal_frame`)
    and sin γ = y_z (the spin axis' lean); the lateral offset on the cylinder is
    w = (s_p − ζ sin γ)/cos γ, which must lie within ±width/2, and |ξ| < R0.
    """
    e, p = horizontal_frame(y)
    cos_g = np.maximum(dot(y, p), 1e-6)[:, None]
    sin_g = y[:, 2:3]
    sx, sy = px - c[:, 0:1], py - c[:, 1:2]
    xi = sx * e[:, 0:1] + sy * e[:, 1:2]
    sp = sx * p[:, 0:1] + sy * p[:, 1:2]
    h2 = r0 * r0 - xi * xi
    zeta = np.sqrt(np.maximum(h2, 0.0))
    lateral = (sp - zeta * sin_g) / cos_g
    bottom = c[:, 2:3] + sp * sin_g / cos_g - zeta / cos_g
    return np.where((h2 > 0) & (np.abs(lateral) <= 0.5 * width + 1e-9), bottom, np.inf)


def sampled_overlap(c, y, r0, width, px, py, z, ok, shape, spacing):
    """Deepest vertical overlap (m) of the rigid tire with the road that samples along lines
    allow: the bound `base.guard` holds the sampled methods to.

    Parameters
    ----------
    px, py, z, ok : ndarray (N·M,)
        The method's road samples, M per wheel, in an order that ``shape`` (..., K) splits
        into lines of K samples ``spacing`` (m) apart along the heading.

    Between two neighbours of a line the road may rise to the higher of their heights
    (a step between samples), over any point of the tire's bottom between them: each
    segment allows max(z_a, z_b) − min(bottom_a, bottom_b) + spacing²/(8 R0) (the bottom
    may sag below both ends by that much where the segment passes under the centre).
    """
    n = len(c)
    if not len(c):
        return np.zeros(0)
    zz = np.where(ok, z, -np.inf).reshape(n, -1)
    bottom = cylinder_bottom(c, y, r0, width, px.reshape(n, -1), py.reshape(n, -1))
    zz, bottom = zz.reshape((n,) + tuple(shape)), bottom.reshape((n,) + tuple(shape))
    top = np.maximum(zz[..., 1:], zz[..., :-1])
    low = np.minimum(bottom[..., 1:], bottom[..., :-1])
    with np.errstate(invalid="ignore"):
        seg = np.where(np.isfinite(top) & np.isfinite(low), top - low, -np.inf)
    cap = seg.reshape(n, -1).max(axis=1) + spacing ** 2 / (8.0 * r0)
    # a wheel leaning more than LEAN_UNCAPPED: its bottom is the tread's edge or the side
    # wall, not the tread that `cylinder_bottom` describes; no cap
    e, p = horizontal_frame(y)
    return np.where(dot(y, p) < np.cos(LEAN_UNCAPPED), np.inf, cap)
