"""3D equivalent-volume contact: the overlap of the tire's solid of revolution with the road.

The tire is the solid of revolution of its carcass section about the spin axis:
``[SHAPE]`` radius fractions (of UNLOADED_RADIUS) against width fractions (of the
half width), symmetric about the centre plane; a rectangle without ``[SHAPE]``.

Discretisation (the resolution, settable): in the wheel frame (ξ along the
heading, w along the spin axis, ζ depth in the wheel plane; `geometry`), the
footprint region is cut into ``strips`` lateral strips of equal width across
WIDTH and covers |ξ| ≤ ``half_length`` + spacing/2. In each strip the tire is the
disc of radius r(w); the road crosses the chord at ξ at a depth found from the
road's tangent plane at a sample (`geometry.chord_depth`).

The road is sampled on a lattice fixed in the world (``spacing`` apart along the
heading, `geometry.lattice_phase`) and taken as linear between samples. Along each
strip the overlap — the part of the disc below that piecewise-linear road — is
integrated exactly: each lattice segment is cut where its road line crosses the
circle ξ² + ζ² = r², and each piece's area is 0, the chord integral, or the chord
integral less the line's (closed form). The plane fit, centroid and mu use
``gauss``-point Gauss–Legendre samples on the same pieces. No integration point is
fixed to the wheel or to the world, so the volume and its moments vary smoothly
with the wheel position over a step edge (no ripple at the sample spacing). All
wheels and all samples go to the road in one batched query, after one query of the
stencil that orients the frame: two road queries per evaluation.

The frame (its heading and chords) follows the road plane fitted over ±0.6 R0 around
the centre (`geometry.patch_plane_at` with `geometry.FRAME_REACH`; joints bridged, walls
higher than `geometry.FRAME_RISE` left out): the road the obstacles stand on. Taken from
the grid cell under the centre, as before, a block edge on a 1 cm scan turned the whole
lattice by 60° about the spin axis, and the samples landed where the tire is not (zero
penetration over 1-5 mm of travel at 20 mm of overlap, normals at 36-54°, contact points
0.4 m behind the centre). The lattice phase is taken at the query points' horizontal
position, so the samples stay fixed in the world while the frame turns with the road.

Off the road a sample carries no overlap: a wheel leaving the road (a CRG's or a mesh's
edge, NaN cells) integrates the part still on it, and the volume fades with it. The
effective plane's fit leans toward the frame's plane (ridge `geometry.FIT_RIDGE`) where
the overlap spans little, a sliver on the road. `base.guard` caps the penetration at the
deepest vertical overlap of the rigid tire that the samples allow plus
`geometry.VOLUME_ALLOWANCE` (the equivalent penetration of a spread-out overlap exceeds
its depth a little), and counts any correction.

From the volume:

- penetration: the equivalent penetration — the penetration of the upright wheel
  on a flat road that gives the same volume, from a table built once per tire in
  the same discretisation (so it is exact on any plane when the wheel is upright);
- normal: of the overlap-weighted least-squares plane through the road crossing
  points (``normal="fit"``, default). On a plane this is the plane; on a smooth
  road it is the overlap-weighted mean road normal to first order. Unlike a
  literal mean of queried normals it sees sharp edges — a step or a cleat reports
  vertical normals on both of its levels, so only the fit gives the forward slope
  of a step and the camber slope of a cleat under one shoulder.
  ``normal="weighted"`` gives the overlap-weighted mean of the queried normals;
- contact point: the overlap centroid brought onto that effective plane along its normal;
- mu: overlap-weighted.
"""

from __future__ import annotations

import numpy as np

from tireroad.errors import ContactError
from tireroad.contact.base import ContactMethod, ContactPatch, guard
from tireroad.contact import geometry as g
from tireroad.contact import fused
from tireroad.contact import kernels as K
from tireroad.contact.one_point import disc_patch, patch_of, staged_patch

# Longitudinal reach of the default grid: the half contact length of the upright tire
# at a deflection of 10 % of UNLOADED_RADIUS, sqrt(2 R0 · 0.1 R0) = 0.447 R0.
DEFAULT_REACH_DEFLECTION = 0.10


class EquivalentVolume(ContactMethod):
    """Overlap volume of the tire's solid of revolution with the road.

    Parameters
    ----------
    tire : TireProperties
        UNLOADED_RADIUS, WIDTH, ``shape`` ([SHAPE] or None for a rectangle).
    strips : int, default 8
        Lateral strips across WIDTH.
    spacing : float, m, default 0.02
        Road-sample spacing along the heading (the tire's ROAD_INCREMENT is the
        enveloping cams' sampling; here the road is linear between samples and the
        overlap is integrated exactly along it, so it is smooth at any spacing).
    half_length : float, m, optional
        Reach of the columns ahead and behind the centre (default 0.447·R0, the
        half contact length at 10 % deflection; deeper contacts are truncated the
        same way in the flat-road table).
    normal : {'fit', 'weighted'}
        How the effective normal is formed (see module doc).
    gauss : int, default 2
        Gauss–Legendre points per piece for the plane fit, centroid and mu (1 .. 5).
    """

    name = "equivalent_volume"

    def __init__(self, tire, strips: int = 8, spacing: float = 0.02,
                 half_length: float | None = None, normal: str = "fit",
                 gauss: int = 2):
        self.radius, self.width = g.check_tire_size(tire)
        g.checked_shape(tire)
        if int(strips) != strips or strips < 1:
            raise ContactError(f"strips = {strips!r}; expected a whole number >= 1")
        if not (np.isfinite(spacing) and spacing > 0):
            raise ContactError(f"spacing = {spacing!r} m; expected a length > 0")
        if half_length is None:
            half_length = self.radius * np.sqrt(2.0 * DEFAULT_REACH_DEFLECTION)
        if not (np.isfinite(half_length) and half_length > 0):
            raise ContactError(f"half_length = {half_length!r} m; expected a length > 0")
        if normal not in ("fit", "weighted"):
            raise ContactError(f"normal = {normal!r}; expected 'fit' or 'weighted'")
        if int(gauss) != gauss or not 1 <= gauss <= 5:
            raise ContactError(f"gauss = {gauss!r}; expected a whole number 1 .. 5")
        self.normal_mode = normal
        self.strips = int(strips)
        self.spacing = float(spacing)
        m = max(1, int(np.ceil(half_length / spacing - 1e-9)))
        self.half_length = m * self.spacing
        self.xi_hi = (m + 0.5) * self.spacing                            # reach of the columns (m)
        # lattice points k·spacing − φ for k = −m−1 .. m+2 cover −xi_hi .. xi_hi for any φ
        self.xi_lattice = (np.arange(2 * m + 4) - m - 1) * self.spacing  # minus φ per wheel
        self.w = g.strip_centres(self.width, self.strips)               # strip centres (m)
        self.strip_width = self.width / self.strips
        self.r2 = g.section_radius(tire, self.w) ** 2                    # (S,) m²
        self.gauss_t, self.gauss_w = np.polynomial.legendre.leggauss(int(gauss))
        self.table = g.flat_volume_table(self._flat_volume, self.radius)
        self._stencil = g.stencil_args(self.radius, self.width, g.FRAME_REACH)

    # -- integration along the columns -------------------------------------------------------
    def _column_samples(self, xi_l, depth_l, mu_l):
        """Quadrature samples of the overlap along each strip's column, exact in the breaks.

        The road depth is linear between lattice points (ξ ``xi_l`` (N, L), depths
        ``depth_l`` and mu ``mu_l`` (N, L, S)); on each lattice segment, clipped to
        |ξ| ≤ ``xi_hi``, the overlap clip(ζb − d, 0, 2ζb) is smooth between the line's
        two crossings of the circle ξ² + ζ² = r², so the segment is cut there and each
        piece gets a Gauss–Legendre rule. Returns, each (N, P, S): ξ (m), length weight
        (m), depth (m), overlap (m), centroid depth of the overlap (m) and mu.
        """
        xa, xb = xi_l[:, :-1, None], xi_l[:, 1:, None]                   # (N, L-1, 1)
        da, db = depth_l[:, :-1], depth_l[:, 1:]                         # (N, L-1, S)
        beta = (db - da) / self.spacing
        alpha = da - beta * xa
        p0 = np.minimum(np.maximum(xa, -self.xi_hi), self.xi_hi)
        p3 = np.minimum(np.maximum(xb, -self.xi_hi), self.xi_hi)
        aq = 1.0 + beta * beta
        bq = alpha * beta
        disc = bq * bq - aq * (alpha * alpha - self.r2)
        sq = np.sqrt(np.maximum(disc, 0.0))
        p1 = np.minimum(np.maximum((-bq - sq) / aq, p0), p3)
        p2 = np.minimum(np.maximum((-bq + sq) / aq, p1), p3)
        lo = np.stack([np.broadcast_to(p0, p1.shape), p1, p2], axis=2)  # (N, L-1, 3, S)
        hi = np.stack([p1, p2, np.broadcast_to(p3, p1.shape)], axis=2)
        half, mid = 0.5 * (hi - lo), 0.5 * (hi + lo)
        t, gw = self.gauss_t[:, None], self.gauss_w[:, None]
        xi = mid[:, :, :, None] + half[:, :, :, None] * t                # (N, L-1, 3, G, S)
        length = half[:, :, :, None] * gw
        al, be = alpha[:, :, None, None], beta[:, :, None, None]
        depth = al + be * xi
        frac = (xi - xa[:, :, :, None, None]) / self.spacing
        mua, mub = mu_l[:, :-1, None, None], mu_l[:, 1:, None, None]
        mu = mua + (mub - mua) * frac
        h2 = self.r2 - xi * xi
        zb = np.where(h2 > 0, np.sqrt(np.maximum(h2, 0.0)), -np.inf)
        over = np.clip(zb - depth, 0.0, np.where(np.isfinite(zb), 2.0 * zb, 0.0))
        cen = 0.5 * (np.maximum(depth, -zb) + zb)
        cen = np.where(np.isfinite(cen), cen, 0.0)
        n, S = len(xi_l), self.strips
        area = self._piece_areas(lo, hi, alpha, beta).reshape(n, -1, S).sum(axis=1)
        return area, tuple(v.reshape(n, -1, S) for v in (xi, length, depth, over, cen, mu))

    def _piece_areas(self, lo, hi, alpha, beta):
        """Exact overlap area (m²) of each piece (N, L-1, 3, S): 0, 2·∫ζb or ∫(ζb − d) dξ.

        Which one holds on a piece is decided at its midpoint (the road line does not
        cross the circle inside a piece); ∫ζb dξ = (ξ ζb + r² asin(ξ/r)) / 2.
        """
        r2 = self.r2
        r = np.sqrt(r2)
        al, be = alpha[:, :, None], beta[:, :, None]

        def disc_integral(u):
            v = np.minimum(np.maximum(u / r, -1.0), 1.0)
            return 0.5 * (u * np.sqrt(np.maximum(r2 - u * u, 0.0)) + r2 * np.arcsin(v))

        m = 0.5 * (lo + hi)
        zm = np.sqrt(np.maximum(r2 - m * m, 0.0))
        dm = al + be * m
        chord = disc_integral(hi) - disc_integral(lo)
        line = al * (hi - lo) + 0.5 * be * (hi * hi - lo * lo)
        return np.where(dm >= zm, 0.0, np.where(dm <= -zm, 2.0 * chord, chord - line))

    # -- the flat-road table ----------------------------------------------------------------
    def _flat_volume(self, pen: np.ndarray) -> np.ndarray:
        """Closed form of `_column_samples`' exact areas on a flat road under the upright wheel.

        Road depth d = R0 − pen ≥ 0 (pen ≤ R0): each strip's overlap is the disc segment
        ζ > d cut to |ξ| ≤ xi_hi, area 2·(∫₀ᵘ ζb dξ − d·u) with u = min(sqrt(r² − d²), xi_hi).
        """
        d = np.maximum(self.radius - pen, 0.0)[:, None]                 # (n, 1)
        r2 = self.r2[None, :]
        u = np.minimum(np.sqrt(np.maximum(r2 - d * d, 0.0)), self.xi_hi)
        r = np.sqrt(r2)
        zu = np.sqrt(np.maximum(r2 - u * u, 0.0))
        area = (u * zu + r2 * np.arcsin(np.minimum(u / r, 1.0))) - 2.0 * d * u
        return np.maximum(area, 0.0).sum(axis=1) * self.strip_width

    def flat_volume(self, pen) -> np.ndarray:
        """Overlap volume (m³) of the upright wheel on a flat road at penetrations ``pen`` (m)."""
        return self._flat_volume(np.atleast_1d(np.asarray(pen, dtype=float)))

    # -- evaluation ------------------------------------------------------------------------
    def compiled(self) -> bool:
        """The kernels implement the fitted normal only (``normal='weighted'`` runs numpy)."""
        return self.normal_mode == "fit"

    def fused_record(self):
        """`fused.VolumeRecord` of this method (normal = 'fit')."""
        return fused.VolumeRecord(*fused.stencil_head(self), g.FRAME_RISE, self.xi_lattice, self.spacing, self.w,
                                  len(self.xi_lattice), self.strips, self.r2, self.xi_hi, self.strip_width,
                                  self.gauss_t, self.gauss_w, *self.table, self.half_length, g.FIT_RIDGE,
                                  g.VOLUME_ALLOWANCE)

    def _evaluate_compiled(self, road, centers, spin_axes) -> ContactPatch:
        """`_evaluate_numpy` (normal = 'fit') with the per-wheel work in `kernels` (same results):
        one compiled call before, between and after the two road queries where it can
        (`geometry.staged_stencil`), else the kernels one by one."""
        staged = g.staged_stencil(road, centers, spin_axes, self._stencil)
        if staged is not None:
            c, y, answers, stencil = staged
            n0, mu0, ok0, frames, cos0, height0, depth_q, phase, xi_l, px, py, pz = K.volume_frame(
                c, y, *answers, *stencil, self.radius, self.width, g.PATCH_PASSES, g.BRIDGE_DEPTH, g.FRAME_RISE,
                g.PATCH_RIDGE, self.xi_lattice, self.spacing, self.w)
            *arrays, volume = K.volume_stage(
                c, y, px, py, pz, *g.query_raw(road, px, py), n0, mu0, ok0, frames, cos0, height0, depth_q,
                phase, xi_l, self.radius, self.width, len(self.xi_lattice), self.strips, self.spacing, self.w,
                self.r2, self.xi_hi, self.strip_width, self.gauss_t, self.gauss_w, *self.table, self.half_length,
                g.FIT_RIDGE, g.VOLUME_ALLOWANCE)
            return staged_patch(arrays, volume)
        c, y = g.wheel_inputs(centers, spin_axes)
        n0, z0, mu0, ok0 = g.patch_plane_at(road, c, y, self.radius, self.width, g.FRAME_REACH, g.FRAME_RISE)
        frames, cos0, height0, depth_q = K.centre_frames(c, y, z0, n0, self.radius)
        phase, xi_l = K.volume_phase(c - depth_q[:, None] * frames[:, 3:6], y, frames, self.xi_lattice, self.spacing)
        px, py, pz = K.sample_points(c, y, frames, depth_q, xi_l, self.w)
        z, nq, mu, ok = g.query_xy(road, px, py)
        cap, any_ok = K.line_overlap(c, y, self.radius, self.width, px, py, z, ok, 1, len(self.xi_lattice),
                                     self.strips, self.spacing)
        on_road = ok0 | any_ok
        normal, point, pen, mu_eff, volume = K.volume_contact(
            c, y, frames, cos0, height0, depth_q, n0, mu0, on_road, phase, pz, z, nq, mu, ok,
            xi_l, self.w, self.r2, self.spacing, self.xi_hi, self.strip_width, self.gauss_t, self.gauss_w, *self.table,
            self.half_length, self.width, g.FIT_RIDGE)
        patch = patch_of(K.disc_patch(c, y, normal, point, pen, mu_eff, on_road, self.radius), on_road, volume)
        return guard(patch, c, y, self.radius, self.width, cap + g.VOLUME_ALLOWANCE)

    def _evaluate_numpy(self, road, centers, spin_axes) -> ContactPatch:
        c = g.wheel_centers(centers)
        y = g.unit_spin_axes(spin_axes, len(c))
        n_wheels, L, S = len(c), len(self.xi_lattice), self.strips

        # 1. the patch-scale road plane under the centres orients the wheel frame
        n0, z0, mu0, ok0 = g.patch_plane_at(road, c, y, self.radius, self.width, g.FRAME_REACH, g.FRAME_RISE)
        x, z_w = g.wheel_frame(y, n0)
        cos0 = np.maximum(g.dot(n0, z_w), 1e-9)
        height0 = n0[:, 2] * (c[:, 2] - z0)
        depth_q = np.clip(height0 / cos0, 0.0, self.radius)            # query depth (m)

        # 2. road samples on the world-fixed lattice, one batched query
        # phase of the query points' horizontal position: they stay fixed in the world as the
        # wheel moves even while the frame turns with the road
        phase = g.lattice_phase(c - depth_q[:, None] * z_w, x, y, self.spacing)   # (N,)
        xi_l = self.xi_lattice[None, :] - phase[:, None]                 # (N, L)
        pts = (c[:, None, None, :] + xi_l[:, :, None, None] * x[:, None, None, :]
               + self.w[None, None, :, None] * y[:, None, None, :]
               - depth_q[:, None, None, None] * z_w[:, None, None, :])   # (N, L, S, 3)
        flat = pts.reshape(-1, 3)
        z, nq, mu, ok = g.query_points(road, flat)
        zw_rep = np.repeat(z_w, L * S, axis=0)
        depth_l = g.chord_depth(flat, np.repeat(depth_q, L * S), z, nq, ok, zw_rep)
        depth_l = depth_l.reshape(n_wheels, L, S)
        mu_l = mu.reshape(n_wheels, L, S)

        # 3. integrate the overlap along each strip over the piecewise-linear road
        area, (xi_q, length, depth, over, cen, mu_q) = self._column_samples(xi_l, depth_l, mu_l)
        volume = area.sum(axis=1) * self.strip_width
        pen = g.equivalent_penetration(volume, self.table)
        on_road = ok0 | ok.reshape(n_wheels, -1).any(axis=1)
        touching = on_road & (volume > 0)

        # 4. effective plane, contact point, mu (overlap-weighted)
        wgt = np.where(touching[:, None, None], over * length, length).reshape(n_wheels, -1)
        xi_grid = xi_q.reshape(n_wheels, -1)
        w_grid = np.broadcast_to(self.w, xi_q.shape).reshape(n_wheels, -1)
        d_flat = np.minimum(depth, g.NO_ROAD_DEPTH).reshape(n_wheels, -1)
        total = np.maximum(wgt.sum(axis=1), 1e-300)
        if self.normal_mode == "fit":
            prior_c = g.camber_prior(n0, y, cos0)
            a, b, cc = g.solve_plane(wgt, xi_grid, w_grid, d_flat, np.zeros(n_wheels), prior_c,
                                     self.half_length, 0.5 * self.width, g.FIT_RIDGE)
            normal = g.normalize(z_w + b[:, None] * x + cc[:, None] * y)
            anchor = c - a[:, None] * z_w                                # plane point at ξ = w = 0
        else:
            nq3 = nq.reshape(n_wheels, L, S, 3)
            frac = (xi_q - xi_l[:, :-1].repeat(3 * len(self.gauss_t), axis=1)[:, :, None]) / self.spacing
            seg = np.arange(L - 1).repeat(3 * len(self.gauss_t))
            n_c = ((1.0 - frac[..., None]) * nq3[:, seg] + frac[..., None] * nq3[:, seg + 1])
            normal = g.normalize(np.einsum("nk,nkj->nj", wgt, n_c.reshape(n_wheels, -1, 3)))
            xs = (wgt * xi_grid).sum(axis=1) / total
            ws = (wgt * w_grid).sum(axis=1) / total
            ds = (wgt * d_flat).sum(axis=1) / total
            anchor = c + xs[:, None] * x + ws[:, None] * y - ds[:, None] * z_w
        mid = cen.reshape(n_wheels, -1)
        gx = (wgt * xi_grid).sum(axis=1) / total
        gw = (wgt * w_grid).sum(axis=1) / total
        gd = (wgt * mid).sum(axis=1) / total
        centroid = c + gx[:, None] * x + gw[:, None] * y - gd[:, None] * z_w
        point = centroid - g.dot(centroid - anchor, normal)[:, None] * normal
        mu_eff = (wgt * mu_q.reshape(n_wheels, -1)).sum(axis=1) / total

        # 5. wheels clear of the road: the plane under the centre, no load
        clear = ~touching
        if clear.any():
            normal = np.where(clear[:, None], n0, normal)
            point = np.where(clear[:, None], c - (height0 / cos0)[:, None] * z_w, point)
            mu_eff = np.where(clear, mu0, mu_eff)
        patch = disc_patch(c, y, normal, point, np.where(touching, pen, 0.0), mu_eff, on_road, self.radius)
        patch.volume = np.where(on_road, volume, 0.0)
        # lines along the heading: (N, L, S) -> strips of L samples
        order = lambda a: np.moveaxis(a.reshape(n_wheels, L, S), 1, 2).ravel()
        cap = g.sampled_overlap(c, y, self.radius, self.width, order(flat[:, 0]), order(flat[:, 1]),
                                order(z), order(ok), (S, L), self.spacing)
        return guard(patch, c, y, self.radius, self.width, cap + g.VOLUME_ALLOWANCE)
