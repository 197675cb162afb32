"""Every contact method is continuous where the road ends in NaN: a ragged edge, scan holes.

A generated cobblestone road (`tireroad.roads.rough.cobblestone`: 1 cm grid, 10-15 cm
blocks, joints 20-60 mm deep, NaN holes over 2 % of it, both edges ragged over 10 cm)
and a wheel moved in 1 mm steps at a fixed height: sideways from the road over a ragged
edge until it is off the road, and along the road with its outer shoulder in the ragged
zone or through the holes. Over 1 mm the tire's geometry changes by 1 mm of travel, so
the penetration may change by little:

- the sampled methods (equivalent volume, enveloping) by at most 0.3 mm plus a tenth of
  the on-road part's deepest overlap per mm: a tenth of the tread (one of the
  ELLIPS_NWIDTH = 10 enveloping lanes) leaving the road at once; a road sample stepping
  off the road takes far less. Before the enveloping cams were weighted by their smooth
  on-road share, a cam holding on to one sample at the end of its reach counted fully
  and the plane jumped: 12.5 mm of penetration over 1 mm sideways, 2.5 mm along;
- the one-point follower by the road's own change under the footprint over that mm
  (+0.3 mm, `test_contact_bounds`), its jumps at block walls, or by the overlap of a piece
  of the footprint that leaves (or enters) the road over that mm: its deepest sample can
  step off the road;
- none to 0 while the on-road part overlaps the rigid tire by > 5 mm with a fifth of the
  footprint's bottom on the road (the one-point follower: with the middle half of its
  tread overlapping by > 5 mm, its shoulders count only beyond the wheel's lean).

The reference (deepest overlap, on-road share of the footprint) is the rigid cylinder's
dense bottom line of `test_contact_bounds`, independent of the methods.
"""

from __future__ import annotations

import numpy as np
import pytest

import tireroad as tr
from tireroad.contact import geometry as g
from tireroad.roads import rough

from test_contact_bounds import cylinder_bottom, deepest_overlap, road_change, wheel_axes

METHODS = ("one_point", "equivalent_volume", "enveloping")
STEP = 0.001                 # m of travel between poses
OVERLAP = 0.02               # m, rigid overlap at the line's start (its highest point)
LINES = {   # start (x, y) m, direction, length m, heading rad
    "sideways over the left edge, x = 0.6": ((0.6, 0.5), (0.0, 1.0), 0.6, 0.05),
    "sideways over the right edge, x = 0.6": ((0.6, -0.5), (0.0, -1.0), 0.6, -0.05),
    "sideways over the left edge, x = 2.3": ((2.3, 0.5), (0.0, 1.0), 0.6, 0.05),
    "sideways over the right edge, x = 1.7": ((1.7, -0.5), (0.0, -1.0), 0.6, -0.05),
    "along the left edge": ((0.5, 0.9), (1.0, 0.0), 2.0, 0.0),
    "along the right edge, yawed": ((0.5, -0.88), (1.0, -0.01), 2.0, -0.01),
    "along the middle, through holes": ((0.5, 0.0), (1.0, 0.0), 2.0, 0.0),
}


def edge_change(road, c, y, r0, width, step):
    """Deepest overlap (m, >= 0) of the footprint's bottom-line points that are on the road
    at exactly one of the poses ``c`` and ``c + step``: what a 1 mm move takes off or puts
    on the road."""
    pts = cylinder_bottom(c, y, r0, width)
    x, yy, zz = pts[..., 0].ravel(), pts[..., 1].ravel(), pts[..., 2].ravel()
    a = road.query(x, yy)
    b = road.query(x + np.repeat(step[:, 0], pts.shape[1]), yy + np.repeat(step[:, 1], pts.shape[1]))
    gap = np.maximum(np.where(a.inside, a.z, b.z) - zz, 0.0)
    return np.where(a.inside != b.inside, gap, 0.0).reshape(pts.shape[:2]).max(axis=1)


@pytest.fixture(scope="module")
def road():
    surface = rough.cobblestone(length=3.0, width=2.0, seed=3, hole_fraction=0.02, edge_nan=0.1)
    assert np.isnan(surface.z).mean() > 0.05            # holes and ragged edges are there
    return rough.as_grid_road(surface)


@pytest.fixture(scope="module")
def methods(tire):
    return {m: tr.make_contact(m, tire) for m in METHODS}


def sweep(road, tire, start, direction, length, heading):
    """Wheel centres (N, 3) every `STEP` along a line at one height (`OVERLAP` at the
    highest of its first 50 poses), spin axes, the rigid deepest overlap of the on-road
    part (m, -inf off the road) and the share of the footprint's bottom line on the road."""
    d = np.asarray(direction, float) / np.hypot(*direction)
    s = np.arange(0.0, length + 1e-9, STEP)
    c = np.column_stack([np.asarray(start)[None, :] + s[:, None] * d[None, :], np.zeros(len(s))])
    y = wheel_axes(np.full(len(s), heading), np.zeros(len(s)))
    r0, width = tire.unloaded_radius, tire.width
    c[:, 2] = np.max(deepest_overlap(road, c[:50], y[:50], r0, width)) - OVERLAP
    pts = cylinder_bottom(c, y, r0, width)
    on = road.query(pts[..., 0].ravel(), pts[..., 1].ravel()).inside.reshape(pts.shape[:2])
    return c, y, deepest_overlap(road, c, y, r0, width), on.mean(axis=1)


CASES = [(line, m) for line in LINES for m in METHODS]


@pytest.fixture(scope="module")
def sweeps(road, tire):
    cache = {}

    def get(line):
        if line not in cache:
            cache[line] = sweep(road, tire, *LINES[line])
        return cache[line]
    return get


@pytest.mark.parametrize("line, name", CASES)
def test_a_millimetre_over_nan_edges_changes_the_penetration_by_little(road, sweeps, methods, tire, line, name):
    c, y, ref, on_share = sweeps(line)
    r0, width = tire.unloaded_radius, tire.width
    if line.startswith("sideways"):
        assert ref[0] > 0.01 and on_share[0] > 0.9 and not np.isfinite(ref[-1]), "must cross the edge"
    else:
        assert np.all(on_share > 0.3) and np.any(on_share < 1.0), "must run over NaN"
    ref_on = np.where(np.isfinite(ref), np.maximum(ref, 0.0), 0.0)
    step = np.diff(c, axis=0)
    p = methods[name].evaluate(road, c, y)
    pen = np.where(p.in_contact, p.penetration, 0.0)
    change = np.abs(np.diff(pen))
    if name == "one_point":
        allowed = np.maximum(road_change(road, c[:-1], y[:-1], r0, width, step),
                             edge_change(road, c[:-1], y[:-1], r0, width, step)) + 0.0003
        holds = deepest_overlap(road, c, y, r0, 0.5 * width) > 0.005
    else:
        allowed = 0.0003 + 0.1 * np.maximum(ref_on[:-1], ref_on[1:])
        holds = (ref > 0.005) & (on_share >= 0.2)
    failures = []
    bad = np.flatnonzero(change > allowed)
    if bad.size:
        i = bad[np.argmax(change[bad])]
        failures.append(f"{bad.size} steps too large, the largest at {i} mm: pen {pen[i]:.4f} -> "
                        f"{pen[i + 1]:.4f} m, allowed {allowed[i]:.4f} m")
    drop = np.flatnonzero(holds & (pen <= 0.0))
    if drop.size:
        failures.append(f"{drop.size} drop-outs, the first at {drop[0]} mm: overlap "
                        f"{ref[drop[0]]:.4f} m, {on_share[drop[0]]:.0%} of the footprint on the road")
    assert not failures, "; ".join(failures)


@pytest.mark.parametrize("name", METHODS)
def test_compiled_and_numpy_agree_at_the_ragged_edge(road, sweeps, methods, monkeypatch, name):
    from tireroad import jit

    if not jit.ENABLED:
        pytest.skip("numba is off (TIREROAD_JIT=0): nothing to compare")
    c, y, _, on_share = sweeps("sideways over the left edge, x = 0.6")
    edge = (on_share > 0.0) & (on_share < 1.0)            # the poses with samples off the road
    c, y = c[edge][::5], y[edge][::5]
    m = methods[name]
    fast = m.evaluate(road, c, y)
    with monkeypatch.context() as mp:
        mp.setattr(jit, "ENABLED", False)
        slow = m.evaluate(road, c, y)
    for field in ("point", "normal", "penetration", "in_contact", "mu", "on_road", "volume", "clamped"):
        np.testing.assert_allclose(np.asarray(getattr(fast, field), float), np.asarray(getattr(slow, field), float),
                                   rtol=1e-9, atol=1e-9, err_msg=field)


# -- the patch plane where its stencil leaves the road ----------------------------------------
@pytest.fixture(scope="module")
def level_setts():
    """Setts with level tops at one height (no tilt, crown or height scatter; joints 20-60 mm
    deep, 0.5 mm noise) and ragged NaN edges over 10 cm: every patch plane on it should be
    level but for what the joints and the noise lean it."""
    surface = rough.cobblestone(length=3.0, width=2.0, seed=5, tilt_sd=0.0, height_sd=0.0, crown=0.0,
                                hole_fraction=0.0, edge_nan=0.1)
    return rough.as_grid_road(surface)


def edge_poses(tire, n=3000, seed=11):
    """Wheel centres near both edges of the 2 m wide test roads (|y| 0.7..1.0 m), yawed up to
    0.3 rad either way and a third of them driving backwards; spin axes level."""
    rng = np.random.default_rng(seed)
    side = rng.choice([-1.0, 1.0], n)
    c = np.column_stack([rng.uniform(0.4, 2.6, n), side * rng.uniform(0.7, 1.0, n),
                         np.full(n, tire.unloaded_radius - 0.01)])
    yaw = rng.uniform(-0.3, 0.3, n) + np.where(rng.uniform(size=n) < 0.3, np.pi, 0.0)
    return c, wheel_axes(yaw, np.zeros(n))


def stencil_share(road, c, y, r0, width):
    """Share of the patch stencil's tent weight on the road (`geometry.patch_stencil`)."""
    e, p = g.horizontal_frame(y)
    px, py, _, _, tent = g.patch_stencil(c, e, p, r0, width)
    q = road.query(px, py)
    ok = (np.asarray(q.inside) & np.isfinite(q.z)).reshape(tent.shape)
    return np.where(ok, tent, 0.0).sum(axis=1) / tent.sum(axis=1)


def test_the_patch_plane_stays_level_over_level_setts_where_its_stencil_leaves_the_road(level_setts, tire):
    """A column or two of the stencil left on the road cannot tell a slope across: the missing
    weight votes for level (`geometry.PATCH_PULL`). Before, the plane tilted by up to 50 deg
    here, which the one-point follower's shoulder rule turned into drop-outs."""
    r0, width = tire.unloaded_radius, tire.width
    c, y = edge_poses(tire)
    share = stencil_share(level_setts, c, y, r0, width)
    n, _, _, any_ok = g.patch_plane_at(level_setts, c, y, r0, width)
    tilt = np.degrees(np.arccos(np.clip(n[:, 2], -1.0, 1.0)))
    full, part = share == 1.0, any_ok & (share < 1.0)
    assert full.sum() > 500 and part.sum() > 1000 and (part & (share < 0.5)).sum() > 300, "must cut the stencil"
    # 40 % or more of the stencil off the road: level within 3 deg
    worst = tilt[part & (share < 0.6)].max()
    assert worst < 3.0, f"tilt {worst:.1f} deg with 40 % or more of the stencil off the road"
    # any part off the road: no more tilt than whole stencils show (where the joints lean the
    # plane by up to 7 deg, at the 99th percentile by 3 deg)
    assert tilt[part].max() <= tilt[full].max(), (tilt[part].max(), tilt[full].max())
    p_part, p_full = np.percentile(tilt[part], 99), np.percentile(tilt[full], 99)
    assert p_part < p_full + 1.0, f"99 % of partial stencils tilt < {p_part:.1f} deg, of whole ones {p_full:.1f} deg"


def test_the_one_point_follower_keeps_the_contact_of_the_setts_at_a_ragged_edge(level_setts, tire):
    """No drop-out: on level setts at a ragged edge the one-point follower's penetration is
    the deepest vertical overlap of its samples on the road (its plane is level, so the
    shoulder rule discounts ~nothing): > 0 wherever the rigid tire's middle half overlaps
    the road by 5 mm, and not above the rigid tire's deepest overlap (that of its dense
    bottom line, `test_contact_bounds`, which allows 2 mm for what lies between its points)."""
    r0, width = tire.unloaded_radius, tire.width
    c, y = edge_poses(tire, n=1500, seed=12)
    c[:, 2] += 0.01 - np.random.default_rng(13).uniform(0.0, 0.03, len(c))    # overlaps 0-30 mm
    share = stencil_share(level_setts, c, y, r0, width)
    p = tr.make_contact("one_point", tire).evaluate(level_setts, c, y)
    pen = np.where(p.in_contact, p.penetration, 0.0)
    middle = deepest_overlap(level_setts, c, y, r0, 0.5 * width)
    ref = deepest_overlap(level_setts, c, y, r0, width)
    edge = (share < 1.0) & (middle > 0.005)
    assert edge.sum() > 200, "must press the tire into the setts at the edge"
    drop = np.flatnonzero(edge & (pen <= 0.0))
    assert not drop.size, (f"{drop.size} drop-outs, e.g. overlap {middle[drop[0]]:.4f} m of the middle, "
                           f"{share[drop[0]]:.0%} of the stencil on the road")
    assert np.all(pen <= np.where(np.isfinite(ref), ref, 0.0) + 0.002)
