"""The compiled contact stages (`tireroad.contact.kernels`) read a road's answers only where
they are good: inside the road with finite height and normal.

The stages take the road's answers raw and sanitize only z and mu; the normals are read where
a sample is good only. So answers that are garbage where they are not good (NaN, inf, huge
heights, NaN normals and mu outside the road; a finite height with a NaN normal inside it)
must give the same bits as the answers `sanitize_query` cleaned, for every method, on a rough
grid road with random poses.
"""

import numpy as np
import pytest

import tireroad as tr
from tireroad import jit
from tireroad.contact import kernels as K
from tireroad.contact.fused import method_record
from tireroad.roads import rough

METHODS = ("one_point", "equivalent_volume", "enveloping")

pytestmark = pytest.mark.skipif(not jit.ENABLED, reason="compiled stages only (TIREROAD_JIT=0)")


@pytest.fixture(scope="module")
def road():
    return rough.as_grid_road(rough.cobblestone(length=3.0, width=2.0, seed=5, edge_nan=0.05, hole_fraction=0.02))


def answers(road, x, y, rng, garbage):
    """The road's answers at (x, y); with ``garbage``, a third of them turned bad (outside the
    road with NaN, inf or huge heights, NaN normals and mu; or inside with a NaN normal), else
    those same answers cleaned by `sanitize_query` (the reference)."""
    q = road.query(x, y)
    z, normal = np.array(q.z, dtype=float), np.array(q.normal, dtype=float).reshape(-1, 3)
    mu, inside = np.array(q.mu, dtype=float), np.array(q.inside, dtype=bool)
    pick = rng.uniform(size=z.size)
    out = pick < 0.25
    inside[out] = False
    z[out] = rng.choice([np.nan, np.inf, -np.inf, 1e300, -5.0], size=out.sum())
    normal[out] = np.nan
    mu[out] = np.nan
    bad_normal = (pick >= 0.25) & (pick < 0.33)
    normal[bad_normal, 1] = np.nan
    if garbage:
        return z, normal, mu, inside
    return K.sanitize_query(z, normal, mu, inside)


def staged(road, m, c, s, seed, garbage):
    """`tireroad.contact.fused`'s stages of the method record ``m`` with Python road queries."""
    rng = np.random.default_rng(seed)
    valid, y, px, py, xi, w, tent, hf = K.stencil_stage(c, s, m.dx, m.rx, m.kx, m.dw, m.rw, m.kw, m.offset)
    assert valid
    z, nq, mu, inside = answers(road, px, py, rng, garbage)
    head = (c, y, z, nq, mu, inside, hf, xi, w, tent, m.r0, m.width, m.passes, m.bridge, m.rise, m.ridge)
    kind = type(m).__name__
    if kind == "OnePointRecord":
        n, mu_p, any_ok, frames, cos, qx, qy, qz = K.one_point_plane(*head, m.cxi, m.czeta, m.cw)
        z, nq, mu, inside = answers(road, qx, qy, rng, garbage)
        return K.one_point_contact(c, y, n, frames, cos, qz, z, nq, mu, inside, m.cxi, m.cw, mu_p, any_ok, m.r0,
                                   m.width)
    if kind == "VolumeRecord":
        n0, mu0, ok0, frames, cos0, height0, depth_q, phase, xi_l, qx, qy, qz = K.volume_frame(
            *head, m.xi_lattice, m.spacing, m.w)
        z, nq, mu, inside = answers(road, qx, qy, rng, garbage)
        return K.volume_stage(c, y, qx, qy, qz, z, nq, mu, inside, n0, mu0, ok0, frames, cos0, height0, depth_q,
                              phase, xi_l, m.r0, m.width, m.along, m.strips, m.spacing, m.w, m.r2, m.xi_hi,
                              m.strip_width, m.gauss_t, m.gauss_w, m.table_volume, m.table_pen, m.half_length,
                              m.fit_ridge, m.allowance)
    n0, mu0, ok0, frames, cos0, depth_q, phase, xi_l, qx, qy, qz = K.cam_frame(*head, m.cams, m.xi_lattice,
                                                                               m.spacing, m.w)
    z, nq, mu, inside = answers(road, qx, qy, rng, garbage)
    return K.enveloping_stage(c, y, qx, qy, qz, z, nq, mu, inside, n0, mu0, ok0, frames, cos0, depth_q, phase,
                              m.r0, m.width, m.along, m.lanes, m.cams, m.w, m.r_lane, m.u_lattice, m.reach, m.a_e,
                              m.b_e, m.c_e, m.l_s, m.lane_width, m.spacing, m.table_volume, m.table_pen,
                              m.fit_ridge, m.allowance)


@pytest.mark.parametrize("method", METHODS)
def test_bad_answers_are_never_read(road, tire, method):
    m = method_record(tr.make_contact(method, tire))
    rng = np.random.default_rng(len(method))
    x0, x1, y0, y1 = road.bounds
    touching = 0
    for seed in range(30):
        xy = np.column_stack([rng.uniform(x0 + 0.3, x1 - 0.3, 4), rng.uniform(y0 + 0.2, y1 - 0.2, 4)])
        q = road.query(xy[:, 0], xy[:, 1])
        c = np.column_stack([xy, np.where(q.inside, q.z, 0.0) + 0.3217 - rng.uniform(0.0, 0.04, 4)])
        yaw, camber = rng.uniform(-np.pi, np.pi, 4), np.radians(rng.uniform(-4, 4, 4))
        s = np.column_stack([-np.sin(yaw) * np.cos(camber), np.cos(yaw) * np.cos(camber), np.sin(camber)])
        got = staged(road, m, c, s, seed, garbage=True)
        ref = staged(road, m, c, s, seed, garbage=False)
        for a, b in zip(got, ref):
            np.testing.assert_array_equal(a, b)
            if a.dtype.kind == "f":
                assert np.isfinite(a).all()
        touching += int(ref[3].sum())
    assert touching > 40            # most wheels touch (a quarter of the samples is off the road)
