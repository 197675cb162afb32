"""One-point follower contact: a rigid disc against the patch-scale road plane.

The tire and rim are a disc of radius UNLOADED_RADIUS in the wheel centre plane (with
WIDTH only where a shoulder meets the road, below). Three steps, two road queries:

1. The road plane at the scale of the contact patch (`geometry.patch_plane`): a weighted
   least-squares plane through a world-fixed stencil of road samples ±0.3 R0 ahead and
   behind and ±0.45 WIDTH aside of the point under the centre, joints and holes bridged.
   Its normal n is the contact normal. Not the normal of the grid cell under one point:
   on a 1 cm scan that tilts by 60° at a block edge, and a tangent plane that steep put
   the disc's "lowest point" 0.2 m off and gave 245 mm of penetration at 27 mm of overlap.
   With ``iterations`` > 1 the plane is fitted again around the previous contact point.
   Where part of the stencil is off the road (a ragged edge, a NaN hole) the missing part
   counts as level (`geometry.PATCH_PULL`): the column or two left on the road at an edge
   cannot tell a slope across, and a plane they tilted (by 13-17°, up to 50°, across level
   setts) made the shoulder rule of step 2 discount the overlap under the shoulder still
   on the road: no contact of a tire pressed 15-20 mm into it.
2. The disc's lowest point along −n, l = c − R0 z_w (z_w: n projected onto the wheel
   plane), and samples of the tire's bottom around it: on the disc at arc positions
   ξ = CONTOUR_ROWS · R0 (±0.35 R0, denser near l) and, across the tread, at
   CONTOUR_COLUMNS · WIDTH along the spin axis. At each the road's height above the
   sample, the vertical gap G, is queried; at the shoulders it counts only beyond what
   the wheel's lean to the plane puts there (G + w (n·y)/n_z, never more than G).
3. Penetration pen = n_z · max(G), Chrono::Vehicle's single-point measure (the vertical
   gap at the disc's lowest point times the normal's vertical component) taken at the
   deepest sample. On any plane the deepest sample is l and pen is the disc's
   deflection along n, R0 (n·z_w) − height, whatever the slope, camber and yaw (=
   R0 − height upright, R0 cos γ − height cambered on a flat road: Adams' disc). On any
   road it is at most the rigid disc's deepest vertical overlap with the road (each G
   is one, and n_z ≤ 1), and it is > 0 wherever the disc overlaps the road within
   ±0.35 R0 of l. The contact point lies in the wheel plane on the disc's contour at the
   middle ξ̄, w̄ of the samples on the road (0, 0 when all are: l), pen / (n·z_w) above
   the disc's bottom; mu is the road's at the deepest sample.

The character of a one-point follower stays: no enveloping, the penetration traces a
cleat or a step with jumps where the samples cross its edges (by the step less the
disc's rise at that sample) and the normal leans over its flanks (a longitudinal force).
Off the road samples drop out: a wheel leaving the road uses the part still on it, its
plane leaning toward level by the share of the stencil off the road, and has no contact
once no sample is on it. `base.guard` caps the penetration at the deepest
gap sampled (which the method never exceeds) and counts any correction.

Penetration rate (what the damping of Fz should see; callers compute it, the patch
carries the geometry): −n · v_p, the velocity of the contact point moving with the
wheel carrier along the normal, which is how `tireroad.vehicle.simulation` and the rig take
it. On a smooth road it is the exact time derivative of the penetration above (the
contact point slides along the surface, n·ṗ = 0, and c − p ∥ n for an upright wheel).
Where a sample crosses a wall (a cleat's edge, a height-field step) the penetration
jumps with the wheel centre: the spring force jumps with it — the sharp trace of the
obstacle that the Adams one-point method is known for — but a jump has no finite rate.
A finite difference (pen − pen_prev)/dt turns it into a damping impulse c·Δpen/dt in
one step, growing without bound as the step shrinks: an artefact of the step size. With
−n · v_p the peak is the spring's whatever the step.
"""

from __future__ import annotations

import numpy as np

from tireroad.errors import ContactError
from tireroad.contact.base import ContactMethod, ContactPatch, guard
from tireroad.contact import geometry as g
from tireroad.contact import fused
from tireroad.contact import kernels as K

# The tire's bottom that the follower measures (module doc): arc positions around the
# lowest point (CONTOUR_ROWS · R0, dense within ±0.06 R0 for the cleat's trace, then to
# ±0.35 R0, where the disc has risen 19 % of R0: beyond, no road a tire rolls on reaches
# it) and offsets along the spin axis (CONTOUR_COLUMNS · WIDTH: centre, mid-tread, shoulders).
CONTOUR_ROWS = np.array([-0.35, -0.25, -0.18, -0.12, -0.06, -0.03, 0.0, 0.03, 0.06, 0.12, 0.18, 0.25, 0.35])
CONTOUR_COLUMNS = np.array([-0.5, -0.25, 0.0, 0.25, 0.5])


class OnePoint(ContactMethod):
    """One-point follower: the disc against the patch-scale road plane (module doc).

    Parameters
    ----------
    tire : TireProperties
        Uses UNLOADED_RADIUS and WIDTH (m).
    iterations : int, >= 1
        Plane fits per evaluation (default 1: around the point under the centre; each
        further one around the previous contact point).
    """

    name = "one_point"

    def __init__(self, tire, iterations: int = 1):
        self.radius, self.width = g.check_tire_size(tire)
        if int(iterations) != iterations or iterations < 1:
            raise ContactError(f"iterations = {iterations!r}; expected a whole number >= 1")
        self.iterations = int(iterations)
        xi = CONTOUR_ROWS * self.radius
        self.contour_xi = np.repeat(xi, len(CONTOUR_COLUMNS))
        self.contour_zeta = np.sqrt(self.radius ** 2 - self.contour_xi ** 2)
        self.contour_w = np.tile(CONTOUR_COLUMNS * self.width, len(CONTOUR_ROWS))
        self._stencil = g.stencil_args(self.radius, self.width)

    def fused_record(self):
        """`fused.OnePointRecord` (one plane iteration only; more: None)."""
        if self.iterations != 1:
            return None
        return fused.OnePointRecord(*fused.stencil_head(self), np.inf, self.contour_xi, self.contour_zeta,
                                    self.contour_w)

    def _plane(self, road, c, y):
        """The patch plane (`geometry.patch_plane`), ``iterations`` times re-centred on the contact point."""
        at = c
        for _ in range(self.iterations):
            n, height, mu_p, any_ok = g.patch_plane_at(road, at, y, self.radius, self.width)
            x, z_w = g.wheel_frame(y, n)
            cos = np.maximum(g.dot(n, z_w), 1e-9)
            h_c = g.dot(n, c - np.column_stack([at[:, 0], at[:, 1], height]))
            at = np.where(any_ok[:, None], c - (h_c / cos)[:, None] * z_w, c)
        return n, x, z_w, cos, mu_p, any_ok

    def _evaluate_numpy(self, road, centers, spin_axes) -> ContactPatch:
        c = g.wheel_centers(centers)
        y = g.unit_spin_axes(spin_axes, len(c))
        n, x, z_w, cos, mu_p, plane_ok = self._plane(road, c, y)
        # the cylinder's bottom around the disc's lowest point along -n
        pts = (c[:, None, :] + self.contour_xi[None, :, None] * x[:, None, :]
               - self.contour_zeta[None, :, None] * z_w[:, None, :]
               + self.contour_w[None, :, None] * y[:, None, :])
        k = pts.shape[1]
        z, _, mu, ok = g.query_points(road, pts.reshape(-1, 3))
        z, mu, ok = z.reshape(-1, k), mu.reshape(-1, k), ok.reshape(-1, k)
        gap = np.where(ok, z - pts[..., 2], -np.inf)
        # measured from the plane through the lowest point parallel to the patch plane
        # across the width (not from the cambered cylinder), but never beyond the cylinder
        along = gap + self.contour_w[None, :] * (g.dot(n, y) / n[:, 2])[:, None]
        best_gap = np.minimum(gap, along)
        best = np.argmax(best_gap, axis=1)
        rows = np.arange(len(c))
        deepest = best_gap[rows, best]
        on_road = plane_ok | ok.any(axis=1)
        pen = np.where(np.isfinite(deepest), n[:, 2] * np.maximum(deepest, 0.0), 0.0)
        # at the middle of the samples on the road (the lowest point where all are): along the
        # disc's contour to ξ̄, along the spin axis to w̄, and pen / cos up from the disc
        count = np.maximum(ok.sum(axis=1), 1)
        xi_bar = np.where(ok, self.contour_xi[None, :], 0.0).sum(axis=1) / count
        w_bar = np.where(ok, self.contour_w[None, :], 0.0).sum(axis=1) / count
        depth = np.sqrt(self.radius ** 2 - xi_bar ** 2) - pen / cos
        point = c + xi_bar[:, None] * x + w_bar[:, None] * y - depth[:, None] * z_w
        mu_eff = np.where(ok[rows, best], mu[rows, best], mu_p)
        patch = disc_patch(c, y, n, point, pen, mu_eff, on_road, self.radius, x)
        return guard(patch, c, y, self.radius, self.width, gap.max(axis=1))

    def _evaluate_compiled(self, road, centers, spin_axes) -> ContactPatch:
        """`_evaluate_numpy` with the per-wheel geometry in `kernels` (same results): one
        compiled call before, between and after the two road queries where it can
        (`geometry.staged_stencil`, one iteration), else the kernels one by one."""
        staged = g.staged_stencil(road, centers, spin_axes, self._stencil) if self.iterations == 1 else None
        if staged is not None:
            c, y, answers, stencil = staged
            n, mu_p, any_ok, frames, cos, px, py, pz = K.one_point_plane(
                c, y, *answers, *stencil, self.radius, self.width, g.PATCH_PASSES, g.BRIDGE_DEPTH, np.inf,
                g.PATCH_RIDGE, self.contour_xi, self.contour_zeta, self.contour_w)
            return staged_patch(K.one_point_contact(c, y, n, frames, cos, pz, *g.query_raw(road, px, py),
                                                    self.contour_xi, self.contour_w, mu_p, any_ok,
                                                    self.radius, self.width))
        c, y = g.wheel_inputs(centers, spin_axes)
        at = c
        for _ in range(self.iterations):
            n, height, mu_p, any_ok = g.patch_plane_at(road, at, y, self.radius, self.width)
            frames, cos, at = K.plane_step(c, y, at, n, height, any_ok)
        px, py, pz = K.contour_points(c, y, frames, self.contour_xi, self.contour_zeta, self.contour_w)
        z, _, mu, ok = g.query_xy(road, px, py)
        point, pen, mu_eff, on_road, cap = K.contour_contact(c, y, n, frames, cos, pz, z, mu, ok, self.contour_xi,
                                                             self.contour_w, mu_p, any_ok, self.radius)
        patch = patch_of(K.disc_patch(c, y, n, point, pen, mu_eff, on_road, self.radius), on_road)
        return guard(patch, c, y, self.radius, self.width, cap)


def disc_patch(c, y, n, point, pen, mu, ok, radius, x=None) -> ContactPatch:
    """A `ContactPatch` from a contact point, normal and penetration; off-road wheels zeroed.

    ``x`` is the heading y × n (normalized) when the caller has it.
    """
    forward, camber = g.plane_slopes(n, y, x)
    in_contact = ok & (pen > 0)
    off = ~ok
    if off.any():
        point = np.where(off[:, None], c, point)
        n = np.where(off[:, None], g.UP, n)
        forward, camber = np.where(off, 0.0, forward), np.where(off, 0.0, camber)
    return ContactPatch(point=point, normal=n, penetration=np.where(in_contact, pen, 0.0),
                        in_contact=in_contact, mu=np.where(ok, mu, 0.0), on_road=ok,
                        effective_height=np.where(ok, point[:, 2], c[:, 2] - radius),
                        forward_slope=forward, camber_slope=camber, volume=np.zeros(len(c)))


def patch_of(arrays, on_road, volume=None) -> ContactPatch:
    """A `ContactPatch` from the arrays of `kernels.disc_patch`."""
    point, normal, pen, in_contact, mu, height, forward, camber = arrays
    return ContactPatch(point=point, normal=normal, penetration=pen, in_contact=in_contact, mu=mu,
                        on_road=on_road, effective_height=height, forward_slope=forward,
                        camber_slope=camber, volume=np.zeros(len(pen)) if volume is None else volume)


def staged_patch(arrays, volume=None) -> ContactPatch:
    """A `ContactPatch` from a staged kernel's (point, normal, pen, in_contact, mu, height,
    forward, camber, on_road, clamped)."""
    point, normal, pen, in_contact, mu, height, forward, camber, on_road, clamped = arrays
    return ContactPatch(point=point, normal=normal, penetration=pen, in_contact=in_contact, mu=mu,
                        on_road=on_road, effective_height=height, forward_slope=forward,
                        camber_slope=camber, volume=np.zeros(len(pen)) if volume is None else volume,
                        clamped=clamped)
