"""The patch stencil (`geometry.patch_layout`) holds exactly the nodes that can weigh something.

A node k sits at k d − φ from the stencil's centre (φ in [0, d) its lattice phase) and
weighs max(1 − |k d − φ| / r, 0). With m = ceil(r / d), k = 1 − m … m: every one of those
weighs > 0 at most phases, and a node beyond (k = −m, m + 1) never does, so a stencil
with those extra rows and columns gives the same plane to the bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from tireroad.contact import geometry as g
from tireroad.contact import kernels as K
from tireroad.roads import rough

SIZES = [(0.3135, 0.205), (0.3165, 0.235), (0.3600, 0.255), (0.4500, 0.320), (0.2500, 0.120)]   # R0, WIDTH m


def tent(k, d, r, phase):
    return np.maximum(1.0 - np.abs(k * d - phase) / r, 0.0)


@pytest.mark.parametrize("r0, width", SIZES)
@pytest.mark.parametrize("reach", [g.PATCH_REACH[0], g.FRAME_REACH])
def test_every_node_can_weigh_and_none_beyond_ever_does(r0, width, reach):
    phases = np.random.default_rng(7).uniform(0.0, 1.0, 20000)
    for d, r, k in g.patch_layout(r0, width, reach):
        m = int(np.ceil(r / d - 1e-9))
        assert np.array_equal(k, np.arange(1 - m, m + 1))
        w = tent(k[None, :], d, r, phases[:, None] * d)
        assert np.all((w > 0).mean(axis=0) > 0.99), "a node of the stencil that never weighs"
        outer = tent(np.array([-m, m + 1])[None, :], d, r, phases[:, None] * d)
        assert outer.max() <= 1e-12, "a node outside the stencil that weighs"


def _stencil_fit(road, c, y, r0, width, kx, kw):
    dx, rx, _, dw, rw, _ = g.stencil_args(r0, width)
    px, py, xi, w, tent_w, hf = K.patch_stencil(c, y, dx, rx, kx.astype(float), dw, rw, kw.astype(float),
                                                g.LATTICE_OFFSET)
    z, _, mu, ok = g.query_xy(road, px, py)
    return K.patch_fit(z, ok, mu, hf, xi, w, tent_w, r0, width, g.PATCH_PASSES, g.BRIDGE_DEPTH, np.inf,
                       g.PATCH_RIDGE)


def test_a_stencil_with_the_outer_nodes_gives_the_same_plane_to_the_bit():
    road = rough.as_grid_road(rough.cobblestone(length=3.0, width=2.0, seed=3, hole_fraction=0.02, edge_nan=0.1))
    rng = np.random.default_rng(3)
    n, (r0, width) = 3000, SIZES[1]
    c = np.column_stack([rng.uniform(-0.2, 3.2, n), rng.uniform(-1.2, 1.2, n), np.full(n, r0)])
    yaw = rng.uniform(-np.pi, np.pi, n)
    y = np.column_stack([-np.sin(yaw), np.cos(yaw), rng.uniform(-0.1, 0.1, n)])
    y /= np.linalg.norm(y, axis=1)[:, None]
    (_, _, kx), (_, _, kw) = g.patch_layout(r0, width)
    wide = [np.arange(k[0] - 1, k[-1] + 2) for k in (kx, kw)]
    plain, padded = _stencil_fit(road, c, y, r0, width, kx, kw), _stencil_fit(road, c, y, r0, width, *wide)
    assert plain[3].mean() > 0.5 and not plain[3].all(), "poses must be on and off the road"
    for a, b in zip(plain, padded):
        assert np.array_equal(a, b)
