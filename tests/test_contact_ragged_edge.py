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


def test_compiled_and_numpy_agree_at_the_ragged_edge(road, sweeps, methods, monkeypatch):
    from tireroad import jit

    if not jit.ENABLED:
        pytest.skip("numba is off (TIREROAD_JIT=0): nothing to compare")
    c, y, _, on_share = sweeps("sideways over the left edge, x = 0.6")
    edge = (on_share > 0.0) & (on_share < 1.0)            # the poses with samples off the road
    c, y = c[edge][::5], y[edge][::5]
    m = methods["enveloping"]
    fast = m.evaluate(road, c, y)
    with monkeypatch.context() as mp:
        mp.setattr(jit, "ENABLED", False)
        slow = m.evaluate(road, c, y)
    for field in ("point", "normal", "penetration", "in_contact", "mu", "on_road", "volume", "clamped"):
        np.testing.assert_allclose(np.asarray(getattr(fast, field), float), np.asarray(getattr(slow, field), float),
                                   rtol=1e-9, atol=1e-9, err_msg=field)
