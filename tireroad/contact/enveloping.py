"""3D enveloping contact with tandem elliptical cams (the MF-Swift road-enveloping model).

Across the tread, ELLIPS_NWIDTH lanes (equal strips of WIDTH) each carry a front
and a rear cam, a super-ellipse ``(x/a_e)^c_e + (z/b_e)^c_e = 1``, at ±l_s/2 from the
wheel centre along the heading. Each cam is lowered, in the wheel plane, onto the
road profile of its lane sampled every ROAD_INCREMENT ("Lowering a cam" below), over
the reach where the cam contour is within ELLIPS_MAX_STEP of its lowest point
(higher obstacles are not enveloped). Per lane the cams give an effective height (their mean) and a
forward slope (their difference over l_s); across the lanes a least-squares plane
gives the effective road plane — height, forward slope, camber slope — whose
normal and height feed the Fiala model.

Penetration is that of the tire's section (``[SHAPE]``, a rectangle without) against
the effective plane under the wheel centre (where MF-Swift defines the effective
height), as an equivalent penetration: per lane, the area of the disc of radius r(w)
below the depth of the plane under the centre, summed over the lanes and converted to
the upright flat-road penetration giving the same volume (tabulated per tire). On a
plane with the wheel upright this is exactly R0 − centre height; cambered, it grows
as the shoulder dips, as the equivalent-volume method's does. The forward slope
tilts the normal (the force direction) but is not counted as extra deflection, so
the penetration rises monotonically over a step like the effective height. The
contact point is the plane's point under the centre (at the area-weighted lane).

Parameters and their scaling (TNO MF-Swift names in ``[CONTACT_PATCH]``; dimensionless
values are those of the TNO files, e.g. 0.83 / 1.46 / 0.96 / 1.53 for a 205/60 R15):

==================  ==========================  ======================================
parameter           used as                     default when absent
==================  ==========================  ======================================
ELLIPS_LENGTH       a_e = ELLIPS_LENGTH · R0    1.0  (a cam as long as the tire radius)
ELLIPS_HEIGHT       b_e = ELLIPS_HEIGHT · R0    1.0
ELLIPS_SHIFT        l_s = ELLIPS_SHIFT · a_ref  0.8  (a_ref: see below)
ELLIPS_ORDER        c_e (an exponent, > 1)      1.8
ELLIPS_NWIDTH       number of lanes             10 (lane pitch WIDTH/10: scales with width)
ELLIPS_MAX_STEP     m                           0.025 m · R0 / 0.3135 m
ROAD_INCREMENT      sample spacing, m           0.01 m · R0 / 0.3135 m
ELLIPS_NLENGTH      not used: the samples per cam follow from MAX_STEP and ROAD_INCREMENT
==================  ==========================  ======================================

The cam semi-axes scale with the radius (the cams are tire-sized ellipses); the cam
distance scales, as in Pacejka's tandem model (l_s = p_ls · a), with the half contact
length a. A Fiala tire file carries no nominal load, so a is taken at a reference
deflection of 5 % of R0 (a passenger tire at its nominal load: 16 mm of 0.32 m):
a_ref = sqrt(2 R0 · 0.05 R0) = 0.316 R0 (0.102 m for R0 = 0.3217 m, l_s = 0.084 m at
SHIFT 0.83). Scaling l_s with R0 instead would put the cams 0.27 m apart, each
rising separately over a step (a plateau at half the step height between).

The dimensionless defaults are the common readers' (0.8, 1, 1, 1.8, 10); the two
lengths are those readers' 25 mm and 10 mm, scaled from the 0.3135 m radius of the
205/60 R15 they belong to so that a tire of any size gets the same cam shape, the
same number of samples per cam and the same enveloped step height relative to its size.

Lowering a cam. Road samples lie on a lattice fixed in the world, every
ROAD_INCREMENT Δ along the heading; between them the lane's profile is linear. The
cam is lowered onto that profile exactly: its bottom rises to
max over |u| <= reach of (contour(u) − depth(u)), found per profile segment — the
function is concave on a segment (ELLIPS_ORDER > 1: a rounded cam; 1 or less is
rejected), so its top is at a sample, at ±reach, or where the contour's slope equals
the segment's, a closed form (`Enveloping._stationary`). The cam height is then a
continuous function of the wheel position whose rate per metre of travel is bounded
by the contour's steepest slope within the reach (0.33 for the TNO 205/60 R15
values), and it sits exactly on a plane. (Lowering cam points fixed every Δ on the
cam instead gave a staircase: over a cleat the height rose in steps of up to 0.5 mm
per mm of travel, which the damping turned into teeth on Fz.) Two batched road
queries per evaluation: the stencil that orients the wheel frame, then all samples of
all wheels.

The frame follows the road plane fitted over ±0.6 R0 around the centre, as in
`equivalent_volume` (the reference road the obstacles stand on, not the grid cell under
the centre). Off the road a lattice sample carries nothing, and nothing changes at once
where samples leave the road (a ragged NaN edge, a NaN hole): each sample within a cam's
reach is weighted by (1 − (u/reach)²)², which is 0 where samples enter or leave the
reach; a cam counts in the plane fit by the weighted share of its samples on the road
(0 with none: a cam lowered only onto the ramp toward off-road samples); each lane's area
is scaled by that share over its two cams; the cams' missing weight pulls the plane's
slopes toward the frame's (`kernels.OFF_ROAD_PULL`), so that the lane or two left on the
road at its edge, too narrow to tell a camber slope, cannot swing the plane; and the
contact point moves to the on-road part. A wheel leaving the road fades out instead of
extrapolating the plane (which had put contact points at z = 4 m and 12 m). (Before the
weights, a cam holding on to one sample at the far end of its reach, the rest of it over
no road, hung 70 mm low and entered the plane with full weight: on a ragged cobblestone
edge the penetration fell from 8.5 to 2.6 mm in 1 mm of travel, Fz from 1.8 kN to 0.) The cams are
longer and flatter than the tire, so a step at the far end of their reach can lift the
effective height above the rigid disc's deepest overlap (`Enveloping._cam_excess`); the
`base.guard` cap allows that much, and counts any correction beyond.
"""

from __future__ import annotations

import numpy as np

from tireroad.errors import ContactError
from tireroad.contact.base import ContactMethod, ContactPatch, guard
from tireroad.contact import geometry as g
from tireroad.contact import fused
from tireroad.contact import kernels as K
from tireroad.contact.one_point import disc_patch, patch_of, staged_patch

REFERENCE_RADIUS = 0.3135      # m, UNLOADED_RADIUS of the TNO 205/60 R15 example tire
REFERENCE_DEFLECTION = 0.05    # of R0: sets the half contact length a_ref that scales ELLIPS_SHIFT
DEFAULTS = {"shift": 0.8, "length": 1.0, "height": 1.0, "order": 1.8, "nwidth": 10,
            "max_step": 0.025, "road_increment": 0.01}   # the last two in m at REFERENCE_RADIUS
FIT_RIDGE = 1e-6               # of the cams' plane (`geometry.solve_plane`) on the road


class Enveloping(ContactMethod):
    """Tandem elliptical cams per lane, least-squares effective plane across lanes.

    Parameters
    ----------
    tire : TireProperties
        UNLOADED_RADIUS, WIDTH, ``shape``, ``road_increment`` and the ``ellips_*``
        values of ``[CONTACT_PATCH]`` (defaults in the module doc).
    **overrides
        ``shift, length, height, order`` (dimensionless), ``nwidth`` (lanes),
        ``max_step, road_increment`` (m) replace the tire's values.
    """

    name = "enveloping"

    def __init__(self, tire, **overrides):
        self.radius, self.width = g.check_tire_size(tire)
        g.checked_shape(tire)
        unknown = set(overrides) - set(DEFAULTS)
        if unknown:
            raise ContactError(f"unknown enveloping option(s) {sorted(unknown)}; expected "
                               + ", ".join(sorted(DEFAULTS)))
        scale = self.radius / REFERENCE_RADIUS
        p = {"shift": tire.ellips_shift, "length": tire.ellips_length, "height": tire.ellips_height,
             "order": tire.ellips_order, "nwidth": tire.ellips_nwidth,
             "max_step": tire.ellips_max_step, "road_increment": tire.road_increment}
        self.defaulted = sorted(k for k, v in p.items() if v is None and k not in overrides)
        for k, v in p.items():
            if v is None:
                p[k] = DEFAULTS[k] * (scale if k in ("max_step", "road_increment") else 1.0)
        p.update(overrides)
        for k, v in p.items():
            if not (np.isfinite(v) and v > 0):
                raise ContactError(f"enveloping {k} = {v!r}; expected a value > 0")
        if not p["order"] > 1.0:
            from_file = "order" not in overrides and tire.ellips_order is not None
            raise ContactError(f"enveloping order = {p['order']!r}; expected a value > 1 (a convex cam: "
                               "the super-ellipse is pointed, not rounded, at 1 and below)",
                               getattr(tire, "path", None) if from_file else None,
                               key="[CONTACT_PATCH] ELLIPS_ORDER" if from_file else None)
        if int(p["nwidth"]) != p["nwidth"]:
            raise ContactError(f"nwidth = {p['nwidth']!r}; expected a whole number of lanes")
        self.params = p
        self.a_e = p["length"] * self.radius           # m, cam half length
        self.b_e = p["height"] * self.radius           # m, cam half height
        self.c_e = float(p["order"])
        self.a_ref = self.radius * np.sqrt(2.0 * REFERENCE_DEFLECTION)   # m, half contact length
        self.l_s = p["shift"] * self.a_ref             # m, front-to-rear cam distance
        self.spacing = float(p["road_increment"])
        self.lanes = int(p["nwidth"])
        self.w = g.strip_centres(self.width, self.lanes)
        self.lane_width = self.width / self.lanes
        self.r_lane = g.section_radius(tire, self.w)
        self.reach = self._reach(p["max_step"])
        m = max(1, int(np.ceil(self.reach / self.spacing)))            # lattice nodes each side
        # lattice node offsets from a cam's centre before the per-wheel phase φ: (k − m)·Δ,
        # k = 0 .. 2m + 1, so that (k − m)·Δ − φ spans [−reach, reach] for any φ in [0, Δ)
        self.u_lattice = (np.arange(2 * m + 2) - m) * self.spacing
        cams = np.array([0.5 * self.l_s, -0.5 * self.l_s])             # front, rear
        self.cams = cams
        self.xi_lattice = cams[:, None] + self.u_lattice[None, :]      # the same, from the centre
        self.table = g.flat_volume_table(self._flat_volume, self.radius)
        self.allowance = g.VOLUME_ALLOWANCE + 0.5 * self._cam_excess()
        self._stencil = g.stencil_args(self.radius, self.width, g.FRAME_REACH)

    # -- cam geometry ------------------------------------------------------------------
    def _contour(self, u: np.ndarray) -> np.ndarray:
        """Distance (m) from the cam centre down to its lower contour at offset ``u`` (m):
        b_e (1 − |u / a_e|^c_e)^(1/c_e), which is b_e at u = 0."""
        t = np.clip(np.abs(u) / self.a_e, 0.0, 1.0)
        return self.b_e * (1.0 - t ** self.c_e) ** (1.0 / self.c_e)

    def _contour_and_slope(self, u: np.ndarray):
        """`_contour` at ``u`` (m) and its slope d(contour)/du (-), two powers per point:
        slope = −sign(u) (b_e/a_e) t^(c_e − 1) (1 − t^c_e)^(1/c_e − 1), t = |u|/a_e
        (0 at the centre; steepening outward, −∞ at |u| = a_e).
        """
        t = np.clip(np.abs(u) / self.a_e, 0.0, 1.0)
        tc = t ** self.c_e
        rest = np.maximum(1.0 - tc, 1e-300)
        root = rest ** (1.0 / self.c_e)
        t_c1 = np.where(t > 0, tc / np.where(t > 0, t, 1.0), 0.0)          # t^(c_e − 1)
        return self.b_e * root, -np.sign(u) * (self.b_e / self.a_e) * t_c1 * (root / rest)

    def _stationary(self, slope: np.ndarray) -> np.ndarray:
        """Offset u* (m) where the contour's slope equals ``slope`` (-): the top of
        contour(u) − (a line of that slope), which is concave for c_e > 1.

        With q = t^c_e the slope magnitude is (b_e/a_e) (q / (1 − q))^((c_e − 1)/c_e), so
        q = 1 − 1/(1 + P), P = (|slope| a_e / b_e)^(c_e/(c_e − 1)), and u* = −sign(slope) a_e q^(1/c_e).
        """
        big = (np.abs(slope) * (self.a_e / self.b_e)) ** (self.c_e / (self.c_e - 1.0))
        q = 1.0 - 1.0 / (1.0 + big)
        return -np.sign(slope) * self.a_e * q ** (1.0 / self.c_e)

    def _reach(self, max_step: float) -> float:
        """Offset (m) where the cam contour has risen ``max_step`` above its lowest point."""
        if max_step >= self.b_e:
            return self.a_e
        return self.a_e * (1.0 - (1.0 - max_step / self.b_e) ** self.c_e) ** (1.0 / self.c_e)

    def _cam_excess(self) -> float:
        """How far (m) a cam's bottom can rise above the rigid disc's at the same penetration:
        max over |u| <= reach of (disc rise at ξ = ±l_s/2 + u) − (cam rise at u), ≥ 0.

        The cams are longer and flatter than the tire (a_e = ELLIPS_LENGTH · R0 against the
        disc's R0): a step at the far end of a cam's reach lifts the cam where the disc is
        still clear of it. The effective height under the centre is the mean of the two
        cams, so the penetration can exceed the rigid disc's deepest overlap by half this
        (17.9 mm for the 235/45 R17 tire: up to 9 mm; 1 mm on a 20 mm step);
        `base.guard` allows that much.
        """
        u = np.linspace(-self.reach, self.reach, 2001)
        rise = self.b_e - self._contour(u)
        xi = 0.5 * self.l_s + np.abs(u)
        disc = self.radius - np.sqrt(np.maximum(self.radius ** 2 - xi ** 2, 0.0))
        return float(max(np.max(disc - rise), 0.0))

    # -- penetration against the effective plane ----------------------------------------
    def _lane_area(self, distance: np.ndarray) -> np.ndarray:
        """Areas (m²) of the lane discs below a line ``distance`` (m) from their centres."""
        return g.segment_area(self.r_lane, self.r_lane - distance)

    def _flat_volume(self, pen: np.ndarray) -> np.ndarray:
        return self._lane_area((self.radius - pen)[:, None]).sum(axis=1) * self.lane_width

    def flat_volume(self, pen) -> np.ndarray:
        """Lane-summed overlap volume (m³) of the upright wheel on a flat road at ``pen`` (m)."""
        return self._flat_volume(np.atleast_1d(np.asarray(pen, dtype=float)))

    # -- lowering the cams ---------------------------------------------------------------
    def _lower_cams(self, phase: np.ndarray, depth_l: np.ndarray, mu_l: np.ndarray):
        """Depth (m) and mu of each cam lowered onto its lane's piecewise-linear profile.

        Parameters
        ----------
        phase : ndarray (N, 2), m
            Lattice phase φ of each cam: node k sits at u_k = (k − m)·Δ − φ from the cam centre.
        depth_l, mu_l : ndarray (N, 2, J, L)
            Chord depth (m) and mu at the lattice nodes, per lane.

        Returns
        -------
        cam_depth, cam_mu : ndarray (N, 2, L)
            b_e − max over |u| <= reach of (contour(u) − depth(u)), depth linear between
            nodes; mu (linear likewise) where that maximum is. On each segment the
            function is concave (c_e > 1), so its top is at an end of the segment (the
            node, or ±reach) or at the stationary point `_stationary` when the slope of
            contour − depth changes sign inside; candidates are taken in the order
            segment, then (start, end, stationary), the first maximum wins. A segment's
            end counts only at +reach: elsewhere it is the next segment's start.
        """
        R, D = self.reach, self.spacing
        u = self.u_lattice[None, None, :] - phase[:, :, None]             # (N, 2, J)
        v = np.clip(u, -R, R)
        lift_v, slope_v = self._contour_and_slope(v)
        seg_ok = (u[:, :, 1:] >= -R) & (u[:, :, :-1] <= R)              # (N, 2, J-1)
        d0, d1 = depth_l[:, :, :-1], depth_l[:, :, 1:]                    # (N, 2, J-1, L)
        m0, m1 = mu_l[:, :, :-1], mu_l[:, :, 1:]
        s = (d1 - d0) / D
        u0 = u[:, :, :-1, None]
        lo, hi = v[:, :, :-1, None], v[:, :, 1:, None]
        interior = (seg_ok[..., None] & (slope_v[:, :, :-1, None] > s) & (s > slope_v[:, :, 1:, None]))
        star = np.clip(self._stationary(np.where(interior, s, 0.0)), lo, hi)
        cand = np.stack([np.broadcast_to(lo, s.shape), np.broadcast_to(hi, s.shape), star], axis=3)
        frac = (cand - u0[:, :, :, None]) / D                               # (N, 2, J-1, 3, L)
        lift = np.stack([np.broadcast_to(lift_v[:, :, :-1, None], s.shape),
                         np.broadcast_to(lift_v[:, :, 1:, None], s.shape), self._contour(star)], axis=3)
        top = lift - (d0[:, :, :, None] + (d1 - d0)[:, :, :, None] * frac)
        at_node = np.broadcast_to(seg_ok[..., None], s.shape)
        # a segment's end is the next segment's start (the same sample) unless it is the reach
        at_reach = np.broadcast_to((seg_ok & (u[:, :, 1:] >= R))[..., None], s.shape)
        usable = np.stack([at_node, at_reach, interior], axis=3)
        top = np.where(usable, top, -np.inf)
        n, k, jm, _, lanes = top.shape
        flat = top.reshape(n, k, jm * 3, lanes)
        best = np.argmax(flat, axis=2)[:, :, None, :]                      # (N, 2, 1, L)
        cam_depth = self.b_e - np.take_along_axis(flat, best, axis=2)[:, :, 0, :]
        mu_c = (m0[:, :, :, None] + (m1 - m0)[:, :, :, None] * frac).reshape(n, k, jm * 3, lanes)
        cam_mu = np.take_along_axis(mu_c, best, axis=2)[:, :, 0, :]
        return cam_depth, cam_mu

    def _reach_weight(self, u: np.ndarray) -> np.ndarray:
        """Weight (-) of a lattice sample ``u`` (m) from its cam's centre: (1 − (u/reach)²)²,
        1 at the centre, falling to 0 (with zero slope) at ±reach and 0 beyond, so that a
        sample entering or leaving the reach changes nothing at once."""
        t = np.clip(1.0 - (u / self.reach) ** 2, 0.0, 1.0)
        return t * t

    def _on_road_share(self, phase: np.ndarray, depth_l: np.ndarray):
        """How much of each cam's reach is on the road, weighted by `_reach_weight`.

        A sample is on the road where its depth is below `geometry.NO_ROAD_DEPTH` / 2.

        Returns
        -------
        cam_share : ndarray (N, 2, L)
            Weighted share of each cam's samples that are on the road: 1 on the road, 0
            with none within reach; the cam's weight in the effective plane.
        lane_share : ndarray (N, L)
            The same over both cams of a lane: the share of the lane's area that counts.
        xi_shift : ndarray (N, L), m
            How far along the heading the weighted mean of the lane's on-road samples lies
            from that of all its samples (0 on the road): where its contact moves as it
            leaves the road.
        """
        u = self.u_lattice[None, None, :] - phase[:, :, None]              # (N, 2, J)
        xi = (self.cams[None, :, None] + u)[..., None]                       # (N, 2, J, 1)
        wt = self._reach_weight(u)[..., None]                                # (N, 2, J, 1)
        on = np.where(depth_l < 0.5 * g.NO_ROAD_DEPTH, wt, 0.0)             # (N, 2, J, L)
        cam_in, cam_on = wt.sum(axis=2), on.sum(axis=2)                      # (N, 2, 1), (N, 2, L)
        lane_in, lane_on = cam_in.sum(axis=1), cam_on.sum(axis=1)            # (N, 1), (N, L)
        mean_in = (wt * xi).sum(axis=(1, 2)) / lane_in
        mean_on = (on * xi).sum(axis=(1, 2)) / np.where(lane_on > 0, lane_on, 1.0)
        return cam_on / cam_in, lane_on / lane_in, np.where(lane_on > 0, mean_on - mean_in, 0.0)

    # -- evaluation ------------------------------------------------------------------------
    def fused_record(self):
        """`fused.EnvelopingRecord` of this method."""
        return fused.EnvelopingRecord(*fused.stencil_head(self), g.FRAME_RISE, self.cams, self.xi_lattice,
                                      self.spacing, self.w, len(self.u_lattice), self.lanes, self.r_lane,
                                      self.u_lattice, self.reach, self.a_e, self.b_e, self.c_e, self.l_s,
                                      self.lane_width, *self.table, FIT_RIDGE, self.allowance)

    def _evaluate_compiled(self, road, centers, spin_axes) -> ContactPatch:
        """`_evaluate_numpy` with the per-wheel work in `kernels` (same results): one compiled
        call before, between and after the two road queries where it can
        (`geometry.staged_stencil`), else the kernels one by one."""
        staged = g.staged_stencil(road, centers, spin_axes, self._stencil)
        if staged is not None:
            c, y, answers, stencil = staged
            n0, mu0, ok0, frames, cos0, depth_q, phase, xi_l, px, py, pz = K.cam_frame(
                c, y, *answers, *stencil, self.radius, self.width, g.PATCH_PASSES, g.BRIDGE_DEPTH, g.FRAME_RISE,
                g.PATCH_RIDGE, self.cams, self.xi_lattice, self.spacing, self.w)
            *arrays, volume = K.enveloping_stage(
                c, y, px, py, pz, *g.query_raw(road, px, py), n0, mu0, ok0, frames, cos0, depth_q, phase,
                self.radius, self.width, len(self.u_lattice), self.lanes, self.cams, self.w, self.r_lane,
                self.u_lattice, self.reach, self.a_e, self.b_e, self.c_e, self.l_s, self.lane_width, self.spacing,
                *self.table, FIT_RIDGE, self.allowance)
            return staged_patch(arrays, volume)
        c, y = g.wheel_inputs(centers, spin_axes)
        n0, z0, mu0, ok0 = g.patch_plane_at(road, c, y, self.radius, self.width, g.FRAME_REACH, g.FRAME_RISE)
        frames, cos0, height0, depth_q = K.centre_frames(c, y, z0, n0, self.radius)
        phase, xi_l = K.cam_phase(c - depth_q[:, None] * frames[:, 3:6], y, frames, self.cams, self.xi_lattice,
                                  self.spacing)
        px, py, pz = K.sample_points(c, y, frames, depth_q, xi_l, self.w)
        z, nq, mu, ok = g.query_xy(road, px, py)
        cap, any_ok = K.line_overlap(c, y, self.radius, self.width, px, py, z, ok, 2, len(self.u_lattice),
                                     self.lanes, self.spacing)
        normal, point, pen, mu_eff, on_road, volume = K.enveloping_contact(
            c, y, frames, cos0, depth_q, n0, mu0, ok0 | any_ok, phase, pz, z, nq, mu, ok,
            self.cams, self.w, self.r_lane, self.u_lattice, self.reach, self.a_e, self.b_e, self.c_e,
            self.l_s, self.width,
            self.lane_width, self.spacing, *self.table, FIT_RIDGE, self.radius)
        patch = patch_of(K.disc_patch(c, y, normal, point, pen, mu_eff, on_road, self.radius), on_road, volume)
        return guard(patch, c, y, self.radius, self.width, cap + self.allowance)

    def _evaluate_numpy(self, road, centers, spin_axes) -> ContactPatch:
        c = g.wheel_centers(centers)
        y = g.unit_spin_axes(spin_axes, len(c))
        n_wheels, L, J = len(c), self.lanes, len(self.u_lattice)

        # 1. the patch-scale road plane under the centres orients the wheel frame
        n0, z0, mu0, ok0 = g.patch_plane_at(road, c, y, self.radius, self.width, g.FRAME_REACH, g.FRAME_RISE)
        x, z_w = g.wheel_frame(y, n0)
        cos0 = np.maximum(g.dot(n0, z_w), 1e-9)
        height0 = n0[:, 2] * (c[:, 2] - z0)
        depth_q = np.clip(height0 / cos0, 0.0, self.radius)

        # 2. lane profiles on the world-fixed lattice, one batched query: (N, cam, J, lane)
        c_q = c - depth_q[:, None] * z_w          # the query points' phase: world-fixed as the frame turns
        phase = np.stack([g.lattice_phase(c_q + cam * x, x, y, self.spacing) for cam in self.cams], 1)
        xi_l = self.xi_lattice[None, :, :] - phase[:, :, None]          # (N, 2, J)
        pts = (c[:, None, None, None, :] + xi_l[..., None, None] * x[:, None, None, None, :]
               + self.w[None, None, None, :, None] * y[:, None, None, None, :]
               - depth_q[:, None, None, None, None] * z_w[:, None, None, None, :])
        flat = pts.reshape(-1, 3)
        per_wheel = 2 * J * L
        z, nq, mu, ok = g.query_points(road, flat)
        depth_l = g.chord_depth(flat, np.repeat(depth_q, per_wheel), z, nq, ok,
                                np.repeat(z_w, per_wheel, axis=0)).reshape(n_wheels, 2, J, L)
        mu_l = mu.reshape(n_wheels, 2, J, L)

        # 3. lower each cam onto its lane's profile, linear between the lattice samples:
        #    cam top H = max over |u| <= reach of contour(u) − depth(u), exactly per segment
        cam_depth, cam_mu = self._lower_cams(phase, depth_l, mu_l)     # (N, 2, L)
        # each cam counts in the plane by the weighted share of its reach on the road
        # (`_on_road_share`): a cam resting on a few samples at the end of its reach, the rest
        # of it over no road, hangs low and must not pull the plane down at once; with no
        # sample within reach it rests on the ramp toward `geometry.NO_ROAD_DEPTH` and counts 0
        cam_w, share_l, xi_shift = self._on_road_share(phase, depth_l)  # (N, 2, L), (N, L), (N, L)
        valid = cam_w > 0

        # 4. weighted least-squares plane through the 2·L cam points: depth = a + b ξ + c w
        wgt = cam_w.reshape(n_wheels, -1).copy()
        lane_ok = valid.reshape(n_wheels, -1).any(axis=1)
        wgt[~lane_ok] = 1.0
        xi_pts = np.repeat(self.cams, L)[None, :]
        w_pts = np.tile(self.w, 2)[None, :]
        prior_c = g.camber_prior(n0, y, cos0)
        # the cams' missing weight pulls the slopes toward the frame's (a ridge of
        # `kernels.OFF_ROAD_PULL` per missing cam): the cams left on the road at its edge may span a
        # lane or two, too narrow to tell a camber slope, and must not swing the plane as
        # their weights change
        s0 = wgt.sum(axis=1)
        ridge = FIT_RIDGE + K.OFF_ROAD_PULL * (2 * L - s0) / s0
        a, b, cc = g.solve_plane(wgt, xi_pts, w_pts, np.where(valid, cam_depth, 0.0).reshape(n_wheels, -1),
                                 np.zeros(n_wheels), prior_c, self.l_s, 0.5 * self.width, ridge)
        normal = g.normalize(z_w + b[:, None] * x + cc[:, None] * y)
        on_road = (ok0 | ok.reshape(n_wheels, -1).any(axis=1)) & lane_ok

        # 5. the tire's section against the effective plane under the centre (ξ = 0), per
        #    lane: the plane's depth a + c·w below the centre in the wheel plane, times the
        #    weighted share of the lane's samples within the cams' reach that are on the road
        #    (a lane leaving the road fades out; the plane is not extrapolated over its edge)
        depth_lane = a[:, None] + cc[:, None] * self.w[None, :]                        # (N, L)
        area = self._lane_area(depth_lane) * share_l
        volume = area.sum(axis=1) * self.lane_width
        pen = g.equivalent_penetration(volume, self.table)
        touching = on_road & (volume > 0)

        # 6. contact point: on the plane under the centre, at the area-weighted lane; mu likewise
        share = np.where(touching[:, None], area, 1.0)
        share = share / share.sum(axis=1, keepdims=True)
        w_bar = share @ self.w
        xi_bar = (share * xi_shift).sum(axis=1)
        # (the point on the plane, but not below the tire's bottom where the plane passes under it)
        depth_p = a + b * xi_bar + cc * w_bar
        depth_p = np.where(touching, np.minimum(depth_p, np.sqrt(self.radius ** 2 - xi_bar ** 2)), depth_p)
        point = c + xi_bar[:, None] * x + w_bar[:, None] * y - depth_p[:, None] * z_w
        cam_sum = cam_w.sum(axis=1)                                      # (N, L)
        lane_mu = (cam_w * np.where(valid, cam_mu, 0.0)).sum(axis=1) / np.where(cam_sum > 0, cam_sum, 1.0)
        mu_eff = (share * lane_mu).sum(axis=1)

        patch = disc_patch(c, y, normal, point, np.where(touching, pen, 0.0),
                           np.where(on_road, mu_eff, mu0), on_road, self.radius)
        patch.volume = np.where(touching, volume, 0.0)
        # lines along the heading: (N, cam, J, lane) -> (cam, lane) lines of J samples
        order = lambda a: np.moveaxis(a.reshape(n_wheels, 2, J, L), 2, 3).ravel()
        cap = g.sampled_overlap(c, y, self.radius, self.width, order(flat[:, 0]), order(flat[:, 1]),
                                order(z), order(ok), (2, L, J), self.spacing)
        return guard(patch, c, y, self.radius, self.width, cap + self.allowance)
