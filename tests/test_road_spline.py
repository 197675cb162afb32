"""3D spline roads: projection (station s, lateral offset d), height, normal, edge mu, off road.

The analytic references are the geometries the shipped files sample: a banked circle
(roads/spline_circle_banked.rdf) and a straight-arc-arc-straight S-curve
(roads/spline_s_curve.rdf). The spline through the samples is not the exact circle:
tolerances are set by that interpolation error (72 points on R = 30 m: ~1e-5 m).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import tireroad as tr
from tireroad.errors import TireRoadError
from tireroad.roads.spline import SplineRoad

ROOT = Path(__file__).resolve().parents[1]
BAD = ROOT / "tests" / "data" / "roads2d"
CIRCLE = ROOT / "roads" / "spline_circle_banked.rdf"
S_CURVE = ROOT / "roads" / "spline_s_curve.rdf"
BANK = math.radians(-10.0)


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@pytest.fixture(scope="module")
def circle():
    return tr.load_road(CIRCLE)


@pytest.fixture(scope="module")
def s_curve():
    return tr.load_road(S_CURVE)


def polar_points(n, rho_lo, rho_hi, seed=0):
    rng = np.random.default_rng(seed)
    phi = rng.uniform(0.0, 2.0 * math.pi, n)
    rho = rng.uniform(rho_lo, rho_hi, n)
    return phi, rho, rho * np.cos(phi), rho * np.sin(phi)


# --------------------------------------------------------------------- banked closed circle
def test_circle_projection_matches_the_analytic_circle(circle):
    phi, rho, x, y = polar_points(2000, 26.2, 33.8)
    _, s, d, beyond = circle.project(x, y)
    # counter-clockwise from (30, 0): station s = 30 phi; left (+d) is toward the centre: d = 30 - rho
    np.testing.assert_allclose(d, 30.0 - rho, atol=1e-4)
    np.testing.assert_allclose(s, 30.0 * phi, atol=1e-3)
    assert not beyond.any()
    assert circle.length == pytest.approx(2 * math.pi * 30.0, abs=1e-3)


def test_circle_height_normal_and_edge_mu(circle):
    phi, rho, x, y = polar_points(2000, 26.2, 33.8, seed=1)
    q = circle.query(x, y)
    d = 30.0 - rho
    # flat cross-section banked -10 deg: z = d tan(-10 deg) (outside edge, d < 0, is up)
    assert q.inside.all()
    np.testing.assert_allclose(q.z, d * math.tan(BANK), atol=2e-5)
    # z = (30 - rho) tan(b) -> grad z = -tan(b) (cos phi, sin phi) -> n ~ (tan b cos, tan b sin, 1)
    expected = unit(np.column_stack([math.tan(BANK) * np.cos(phi), math.tan(BANK) * np.sin(phi),
                                     np.ones_like(phi)]))
    np.testing.assert_allclose(q.normal, expected, atol=1e-3)
    # MU_LEFT = 1.0 on the inside (d >= 0), MU_RIGHT = 0.8 outside
    np.testing.assert_allclose(q.mu, np.where(d >= 0, 1.0, 0.8))


def test_circle_edges_are_measured_along_the_banked_section(circle):
    # half width 4 m along the section = 4 cos(10 deg) = 3.9392 m horizontally
    phi = np.array([0.3, 1.0, 2.0, 4.0])
    rho = np.array([30 - 3.93, 30 - 3.95, 30 + 3.93, 30 + 3.95])
    on = circle.on_road(rho * np.cos(phi), rho * np.sin(phi))
    assert on.tolist() == [True, False, True, False]


def test_circle_off_road_points(circle):
    x = np.array([0.0, 45.0, 25.0, np.nan])
    y = np.array([0.0, 0.0, 0.0, 1.0])
    q = circle.query(x, y)
    # the centre of the circle, far outside, just past the inner edge (d = 5 > 3.94), NaN
    assert not q.inside.any()
    assert np.isnan(q.z).all()
    np.testing.assert_array_equal(q.mu, 0.0)
    np.testing.assert_array_equal(q.normal, [[0, 0, 1]] * 4)


def test_circle_bounds_and_describe(circle):
    xmin, xmax, ymin, ymax = circle.bounds
    # centre-line radius 30 + half width 4
    assert xmax == pytest.approx(34.0, abs=1e-3) and ymin == pytest.approx(-34.0, abs=1e-2)
    d = circle.describe()
    assert d["closed"] is True and d["points"] == 72 and d["mu_right"] == [0.8, 0.8]


def test_circle_visual_mesh_is_a_closed_ribbon(circle):
    mesh = circle.visual_mesh(spacing=1.0)
    r = np.hypot(mesh.vertices[:, 0], mesh.vertices[:, 1])
    # vertices at the centre line and both edges: radii 30 -/+ 3.9392
    assert r.min() == pytest.approx(30 - 4 * math.cos(BANK), abs=1e-3)
    assert r.max() == pytest.approx(30 + 4 * math.cos(BANK), abs=1e-3)
    # one station per metre of centre-line parameter, 2 quads (4 triangles) per station, closed
    assert len(mesh.faces) == 4 * math.ceil(circle.u_total / 1.0)


# ------------------------------------------------------------------------------ S-curve
R = 25.0


def left_arc(theta, d):
    """Point at angle theta along the left arc (centre (20, 25)) with lateral offset d (+ inside)."""
    rho = R - d
    return 20 + rho * np.sin(theta), 25 - rho * np.cos(theta)


def right_arc(theta, d):
    """Point on the right arc (centre (70, 25)); + d (left) is the outside here."""
    rho = R + d
    return 70 - rho * np.cos(theta), 25 + rho * np.sin(theta)


@pytest.mark.parametrize("theta", [math.pi / 8, math.pi / 4, 3 * math.pi / 8])
@pytest.mark.parametrize("d", [-3.0, 0.0, 2.5])
def test_s_curve_projection(s_curve, theta, d):
    # station: 20 m of straight, then R theta on the left arc; 20 + R pi/2 + R theta on the right.
    # The spline through samples of the arcs is within ~1e-5 m of them laterally; its arc length
    # exceeds the arcs' by up to ~1.5 cm at the end (the C2 spline rounds the curvature steps).
    x, y = left_arc(theta, d)
    _, s, dd, beyond = s_curve.project([x], [y])
    assert dd[0] == pytest.approx(d, abs=1e-4)
    assert s[0] == pytest.approx(20 + R * theta, abs=0.02)
    x, y = right_arc(theta, d)
    _, s, dd, beyond = s_curve.project([x], [y])
    assert dd[0] == pytest.approx(d, abs=1e-4)
    assert s[0] == pytest.approx(20 + R * math.pi / 2 + R * theta, abs=0.02)


def test_s_curve_height_and_normal(s_curve):
    # the file's centre line climbs z = 0.75 (1 - cos(pi s / S)), S = 40 + 25 pi; no bank, so the
    # height does not depend on d. Left arc, theta = pi/4, d = 2.5: s = 20 + 25 pi/4 = 39.635
    S = 40 + R * math.pi
    s = 20 + R * math.pi / 4
    x, y = left_arc(math.pi / 4, 2.5)
    assert s_curve.height([x], [y])[0] == pytest.approx(0.75 * (1 - math.cos(math.pi * s / S)), abs=1e-3)
    # grad z = z'(s) grad s = z'(s) t / (1 - kappa d), kappa = 1/25 (left turn), t = (cos, sin)(pi/4)
    g = 0.75 * math.pi / S * math.sin(math.pi * s / S) / (1 - 2.5 / R)
    t = np.array([math.cos(math.pi / 4), math.sin(math.pi / 4)])
    np.testing.assert_allclose(s_curve.normal([x], [y])[0], unit([-g * t[0], -g * t[1], 1]), atol=2e-4)
    # on the right arc (kappa = -1/25), theta = pi/4, d = -3 (inside): 1 - kappa d = 1 - 3/25
    s = 20 + R * 3 * math.pi / 4
    x, y = right_arc(math.pi / 4, -3.0)
    g = 0.75 * math.pi / S * math.sin(math.pi * s / S) / (1 - 3.0 / R)
    t = np.array([math.sin(math.pi / 4), math.cos(math.pi / 4)])    # heading at theta: (sin, cos)
    np.testing.assert_allclose(s_curve.normal([x], [y])[0], unit([-g * t[0], -g * t[1], 1]), atol=2e-4)


def test_s_curve_ends_and_edges_are_off_road(s_curve):
    # before the start, after the end, past the 3.5 m half width, inside the bends' centres
    x = np.array([-0.5, 90.5, 10.0, 10.0, 20.0, 70.0, 0.5, 89.5, 10.0])
    y = np.array([0.0, 50.0, 3.6, -3.6, 25.0, 25.0, 0.0, 50.0, 3.4])
    assert s_curve.on_road(x, y).tolist() == [False] * 6 + [True] * 3


def assert_minimal_distance(road, x, y, d, n_dense):
    """|d| is the distance to the nearest centre-line point: compare with a brute force.

    The brute force takes the nearest of ``n_dense`` samples of the same spline (an independent
    search); a sample spacing delta makes it overestimate by at most delta^2 / (8 |d|) + its
    chord error, so: never below |d|, and above it by no more than that.
    """
    from scipy.spatial import cKDTree

    u = np.linspace(0, road.u_total, n_dense)
    dense = road.centre(u)[:, :2]
    delta = float(np.max(np.hypot(*np.diff(dense, axis=0).T)))
    ref = cKDTree(dense).query(np.column_stack([x, y]))[0]
    ad = np.abs(d)
    assert np.all(ad <= ref + 1e-9)
    assert np.all(ref - ad <= delta ** 2 / (8 * np.maximum(ad, 1e-12)) + 1e-9)
    assert np.all(ref - ad <= delta)


def test_tight_closed_curve_projection_is_robust():
    # a closed circle of radius 3 m, 6 m wide (inner edge 0.05 m from the centre), 12 points
    th = np.arange(12) * 2 * math.pi / 12
    pts = np.column_stack([3 * np.cos(th), 3 * np.sin(th), np.zeros(12)])
    road = SplineRoad(pts, np.full(12, 5.9), np.zeros(12), np.ones(12), np.ones(12), closed=True)
    phi, rho, x, y = polar_points(5000, 0.2, 5.9, seed=3)
    _, _, d, _ = road.project(x, y)
    # reference: distance to a dense sampling of the same spline (an independent brute force)
    assert_minimal_distance(road, x, y, d, 200_001)
    # and the spline is a circle to within the 12-point interpolation error (~1 mm on R = 3 m)
    np.testing.assert_allclose(d, 3.0 - rho, atol=3e-3)


def test_hairpin_open_road_projection_is_robust():
    # an open hairpin: straight, a 180-degree bend of radius 4 m, straight back (8 m apart)
    a = np.linspace(-math.pi / 2, math.pi / 2, 9)
    pts = np.vstack([np.column_stack([np.linspace(-20, -2, 10), np.full(10, -4.0)]),
                     np.column_stack([4 * np.cos(a), 4 * np.sin(a)]),
                     np.column_stack([np.linspace(-2, -20, 10), np.full(10, 4.0)])])
    pts = np.column_stack([pts, np.zeros(len(pts))])
    n = len(pts)
    road = SplineRoad(pts, np.full(n, 6.0), np.zeros(n), np.ones(n), np.ones(n), closed=False)
    rng = np.random.default_rng(4)
    x, y = rng.uniform(-18, 7, 5000), rng.uniform(-7, 7, 5000)
    _, _, d, beyond = road.project(x, y)
    assert_minimal_distance(road, x, y, d, 400_001)
    assert not beyond.any()


# ---------------------------------------------------------------- compiled nearest sample
def tight_roads():
    """A closed 3 m circle 5.9 m wide (its far side within one reach) and an open hairpin
    whose branches run 8 m apart: where a search could stop at the wrong branch."""
    th = np.arange(12) * 2 * math.pi / 12
    ring = SplineRoad(np.column_stack([3 * np.cos(th), 3 * np.sin(th), np.zeros(12)]), np.full(12, 5.9),
                      np.zeros(12), np.ones(12), np.ones(12), closed=True)
    a = np.linspace(-math.pi / 2, math.pi / 2, 9)
    xy = np.vstack([np.column_stack([np.linspace(-20, -2, 10), np.full(10, -4.0)]),
                    np.column_stack([4 * np.cos(a), 4 * np.sin(a)]),
                    np.column_stack([np.linspace(-2, -20, 10), np.full(10, 4.0)])])
    n = len(xy)
    hairpin = SplineRoad(np.column_stack([xy, np.zeros(n)]), np.full(n, 6.0), np.zeros(n), np.ones(n), np.ones(n))
    return {"tight circle": ring, "hairpin": hairpin}


@pytest.mark.parametrize("name", ["circle", "s curve", "tight circle", "hairpin"])
def test_the_compiled_nearest_sample_is_the_kd_trees(circle, s_curve, name):
    """`nearest_sample_kernel` (buckets searched in rings, candidates reused for a patch's
    points) must find the KD-tree's sample wherever one is within reach, and say near
    exactly where the KD-tree's distance is within reach: at scattered points in and far
    beyond the road, at contact-patch clusters (the reuse) and at non-finite points."""
    from tireroad import jit
    from tireroad.roads.spline import nearest_sample_kernel

    if not jit.ENABLED:
        pytest.skip("numba is off (TIREROAD_JIT=0): the KD-tree is the only search")
    road = {"circle": circle, "s curve": s_curve, **tight_roads()}[name]
    rng = np.random.default_rng(5)
    x0, x1, y0, y1 = road.bounds
    span = max(x1 - x0, y1 - y0)
    x = rng.uniform(x0 - 0.3 * span, x1 + 0.3 * span, 40_000)
    y = rng.uniform(y0 - 0.3 * span, y1 + 0.3 * span, 40_000)
    path = road.reference_path()
    s = rng.uniform(0.0, path.s[-1], 400)               # 400 patches of 112 points, 0..5 m aside
    cx = np.interp(s, path.s, path.x) + rng.uniform(-5.0, 5.0, 400)
    cy = np.interp(s, path.s, path.y) + rng.uniform(-5.0, 5.0, 400)
    px = (cx[:, None] + rng.uniform(-0.2, 0.2, (400, 112))).ravel()
    py = (cy[:, None] + rng.uniform(-0.2, 0.2, (400, 112))).ravel()
    x, y = np.concatenate([x, px, road.tree.data[:, 0], [np.nan, np.inf, 0.0, 1e300]]), \
        np.concatenate([y, py, road.tree.data[:, 1], [0.0, 0.0, -np.inf, 1e300]])
    xs, ys, k, near = nearest_sample_kernel(x, y, *road._buckets, road._reach)
    finite = np.isfinite(x) & np.isfinite(y)
    dist, kt = road.tree.query(np.column_stack([np.where(finite, x, 0.0), np.where(finite, y, 0.0)]))
    np.testing.assert_array_equal(near, finite & (dist <= road._reach))
    np.testing.assert_array_equal(k[near], kt[near])
    np.testing.assert_array_equal(xs, np.where(finite, x, 0.0))
    assert 0.1 < near.mean() < 0.9                      # both kinds are there


@pytest.mark.parametrize("name", ["s curve", "tight circle"])
def test_a_points_answer_is_its_own_whatever_else_the_query_holds(circle, s_curve, name, monkeypatch):
    """Each point's Newton iteration stops on its own step: a contact patch's points queried
    together (with 100 far points in the same call) answer to the bit what each answers
    alone, in the compiled and in the numpy path, and the two paths agree to round-off."""
    from tireroad import jit

    road = {"s curve": s_curve, **tight_roads()}[name]
    rng = np.random.default_rng(21)
    path = road.reference_path()
    s = rng.uniform(0.0, path.s[-1], 30)
    cx = np.interp(s, path.s, path.x) + rng.uniform(-2.0, 2.0, 30)
    cy = np.interp(s, path.s, path.y) + rng.uniform(-2.0, 2.0, 30)
    x = np.concatenate([(cx[:, None] + rng.uniform(-0.2, 0.2, (30, 36))).ravel(), rng.uniform(-30, 30, 100)])
    y = np.concatenate([(cy[:, None] + rng.uniform(-0.2, 0.2, (30, 36))).ravel(), rng.uniform(-30, 30, 100)])
    answers = {}
    for compiled in (True, False) if jit.ENABLED else (False,):
        with monkeypatch.context() as mp:
            mp.setattr(jit, "ENABLED", compiled)
            together = road.query(x, y)
            pick = rng.choice(len(x), 150, replace=False)
            for i in pick:
                alone = road.query(x[i:i + 1], y[i:i + 1])
                for field in ("z", "normal", "mu", "inside"):
                    np.testing.assert_array_equal(getattr(alone, field)[0], getattr(together, field)[i],
                                                  err_msg=f"{field} of point {i}")
        answers[compiled] = together
    assert 0.3 < answers[False].inside.mean() < 0.95
    if jit.ENABLED:
        np.testing.assert_array_equal(answers[True].inside, answers[False].inside)
        np.testing.assert_allclose(answers[True].z, answers[False].z, rtol=0, atol=1e-12)
        np.testing.assert_allclose(answers[True].normal, answers[False].normal, rtol=0, atol=1e-12)


def test_the_compiled_interpolation_is_numpys_to_the_bit():
    """`_interp_at` (the spline query's width and mu between rows) against np.interp at
    random points, at the nodes, outside both ends, at inf and NaN, on uneven nodes."""
    from tireroad.roads.spline import _interp_at

    rng = np.random.default_rng(9)
    xp = np.cumsum(rng.uniform(0.01, 3.0, 40))
    fp = rng.normal(0.0, 2.0, 40)
    x = np.concatenate([rng.uniform(xp[0] - 1, xp[-1] + 1, 20_000), xp, np.nextafter(xp, np.inf),
                        np.nextafter(xp, -np.inf), [np.inf, -np.inf, np.nan]])
    for hint in (-1, 0, 17, 38, 39):
        got = np.array([_interp_at(v, xp, fp, hint) for v in x])
        np.testing.assert_array_equal(got, np.interp(x, xp, fp))


# ------------------------------------------------------------------------------ bad input
def test_too_few_points_open():
    path = BAD / "spline_too_few_points.rdf"
    with pytest.raises(TireRoadError) as err:
        tr.load_road(path)
    msg = str(err.value)
    # [DATA_POINTS] header is on line 10
    assert str(path) in msg and ":10:" in msg and "[DATA_POINTS]" in msg
    assert "1 data point(s)" in msg and "needs at least 2" in msg


def test_too_few_points_closed():
    with pytest.raises(TireRoadError, match=r"2 data point\(s\); a closed 3D spline road needs at least 3"):
        tr.load_road(BAD / "spline_closed_two_points.rdf")


def spline_file(tmp_path, rows, header="{ x y z width bank mu_left mu_right }", glob=" WIDTH = 6.0\n"):
    text = ("[UNITS]\n LENGTH = 'meter'\n ANGLE = 'degree'\n[MODEL]\n METHOD = '3D_SPLINE'\n"
            f"[GLOBAL_PARAMETERS]\n{glob}[DATA_POINTS]\n{header}\n" + "\n".join(rows) + "\n")
    path = tmp_path / "spline.rdf"
    path.write_text(text)
    return path


def test_repeated_point_names_its_line(tmp_path):
    rows = ["0 0 0 6 0 1 1", "10 0 0 6 0 1 1", "10 0 0 6 0 1 1", "20 0 0 6 0 1 1"]
    # header on line 9, rows on 10..13: the repeat is line 12
    with pytest.raises(TireRoadError, match=r":12: .*same x, y as the one before"):
        tr.load_road(spline_file(tmp_path, rows))


def test_obstacles_column_is_refused(tmp_path):
    rows = ["0 0 0 6 0 1 1 ''", "10 0 0 6 0 1 1 OBSTACLE1", "20 0 0 6 0 1 1 ''"]
    with pytest.raises(TireRoadError, match=r":11: .*obstacles on 3D spline roads are not supported"):
        tr.load_road(spline_file(tmp_path, rows, "{ x y z width bank mu_left mu_right obstacles }"))


def test_zero_width_without_global_width(tmp_path):
    rows = ["0 0 0 0 0 1 1", "10 0 0 6 0 1 1"]
    with pytest.raises(TireRoadError, match=r":10: .*width <= 0 and no \[GLOBAL_PARAMETERS\] WIDTH"):
        tr.load_road(spline_file(tmp_path, rows, glob=" CLOSED_ROAD = 'NO'\n"))


def test_zero_row_values_take_the_global_ones(tmp_path):
    # the Altair sample writes 0 for width and mu in rows and gives them globally
    rows = ["0 0 0 0 0 0 0", "10 0 0 0 0 0 0", "20 0 0 0 0 0 0"]
    road = tr.load_road(spline_file(tmp_path, rows, glob=" WIDTH = 6.0\n MU_LEFT = 1.2\n MU_RIGHT = 0.9\n"))
    # straight along +x: (5, 2) is left, (5, -2) right, (5, 3.1) past the 3 m half width
    np.testing.assert_allclose(road.mu([5, 5, 5], [2, -2, 3.1]), [1.2, 0.9, 0.0])
