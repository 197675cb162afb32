"""Paths (tireroad.roads.path), the roads' reference paths and starts on the road (fast, no driving)."""

import math
from pathlib import Path as FilePath

import numpy as np
import pytest

import tireroad as tr
from tireroad.vehicle.driver import Driver, circle_path, dlc_centerline, make_maneuver
from tireroad.errors import SimulationError, TireRoadError
from tireroad.roads.path import line, load_path_csv, road_path
from tireroad.vehicle.simulation import START_MARGIN, car_reach, start_pose, wheels_off_road
from tireroad.vehicle.model import load_vehicle

ROOT = FilePath(__file__).resolve().parent.parent
SHIPPED = sorted(p for p in (ROOT / "roads").rglob("*") if p.suffix in (".rdf", ".crg", ".ply", ".obj", ".stl"))
FIXTURES = FilePath("/work/shared/fixtures/crg")


def write_curved_crg(path, radius=40.0, length=60.0, straight=5.0, width=3.0, du=0.02, dv=0.02,
                     rough=0.002, seed=3):
    """An OpenCRG road: ``straight`` m straight, then a left curve of ``radius``; 1-2 cm grid,
    Gaussian heights of ``rough`` m RMS (pycrg's writer)."""
    import pycrg

    nu = int(round(length / du)) + 1
    u = np.arange(nu) * du
    v = np.round(np.arange(-width / 2, width / 2 + 1e-9, dv), 9)
    mid = u[1:] - du / 2               # a chord of a circle has the heading of the arc's middle
    phi = np.maximum(mid - straight, 0.0) / radius
    z = np.random.default_rng(seed).normal(0.0, rough, (nu, len(v)))
    pycrg.write(str(path), z, du, v, phi)
    return path


@pytest.fixture(scope="module")
def curved_crg(tmp_path_factory):
    return write_curved_crg(tmp_path_factory.mktemp("crg") / "curve_r40.crg")


@pytest.fixture(scope="module")
def car():
    return load_vehicle(ROOT / "vehicles" / "passenger_car.toml")


# ---------------------------------------------------------------------------- Path geometry
def test_projection_on_a_circle_matches_the_radius_difference():
    r = 40.0
    p = circle_path(r)                       # left circle through the origin, centre (0, r)
    assert p.length == pytest.approx(2 * math.pi * r, rel=1e-5) and p.closed
    th = np.linspace(0.1, 6.0, 60)
    for radius in (35.0, 45.0):              # inside (left of travel) is +, outside -
        s, e = p.project(radius * np.sin(th), r - radius * np.cos(th))
        np.testing.assert_allclose(e, r - radius, atol=2e-3)
        np.testing.assert_allclose(s, r * th, atol=0.02)
        one = [p.nearest(x, y) for x, y in zip(radius * np.sin(th), r - radius * np.cos(th))]
        np.testing.assert_allclose(np.array(one), np.column_stack([s, e]), atol=1e-9)


def test_nearest_follows_a_point_around_a_loop_across_the_seam():
    p = circle_path(10.0)
    th = np.linspace(0.0, 4 * math.pi, 2000)          # two laps: the station wraps at the seam
    got = np.array([p.nearest(9.0 * math.sin(t), 10.0 - 9.0 * math.cos(t)) for t in th])
    np.testing.assert_allclose(got[:, 1], 1.0, atol=5e-3)
    lap = p.length
    assert got[:, 0].min() >= 0.0 and got[:, 0].max() <= lap
    np.testing.assert_allclose((got[:, 0] - 10.0 * th + lap / 2) % lap - lap / 2, 0.0, atol=0.01)


def test_offset_keeps_stations_and_distance():
    p = circle_path(30.0)
    q = p.offset(2.0)
    np.testing.assert_array_equal(q.s, p.s)
    r = np.hypot(q.x, q.y - 30.0)
    np.testing.assert_allclose(r, 28.0, atol=1e-3)     # left of a left circle: towards the centre
    x, y, h = line().pose(5.0, offset=1.5)
    assert (x, y, h) == pytest.approx((5.0, 1.5, 0.0))


def test_path_csv_header_comments_resampling_and_loop(tmp_path):
    f = tmp_path / "path.csv"
    f.write_text("x,y\n# a comment\n0,0\n10,0\n10,10\n")
    p = load_path_csv(f)
    assert p.start == 0 and p.length == pytest.approx(20.0) and not p.closed
    assert np.diff(p.s).max() <= 0.25 + 1e-12
    assert p.point(15.0) == pytest.approx((10.0, 5.0))
    assert p.heading_at(15.0) == pytest.approx(math.pi / 2)
    loop = tmp_path / "loop.csv"
    loop.write_text("0,0\n10,0\n10,10\n0,10\n0,0\n")
    assert load_path_csv(loop).closed and load_path_csv(loop).length == pytest.approx(40.0)


@pytest.mark.parametrize("text, line_no, word", [("x,y\n0,0\n1,abc\n", 3, "two numbers"),
                                                 ("0,0\n0,0\n", 2, "repeats"),
                                                 ("0,0\n1,nan\n", 2, "finite")])
def test_path_csv_mistakes_are_located(tmp_path, text, line_no, word):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(TireRoadError) as exc:
        load_path_csv(f)
    assert f"bad.csv:{line_no}" in str(exc.value) and word in str(exc.value)


def test_path_csv_with_one_point_or_missing(tmp_path):
    f = tmp_path / "one.csv"
    f.write_text("1,2\n")
    with pytest.raises(TireRoadError, match="at least 2"):
        load_path_csv(f)
    with pytest.raises(TireRoadError, match="cannot read"):
        load_path_csv(tmp_path / "nope.csv")


# ---------------------------------------------------------------------------- roads' paths
def test_crg_reference_path_is_the_written_line(curved_crg):
    road = tr.load_road(curved_crg)
    p = road.reference_path()
    assert p.name == "OpenCRG reference line" and p.start == 0.0 and p.end == pytest.approx(60.0)
    u = np.linspace(0.0, 60.0, 301)
    x, y = p.point(u)
    # independent: straight 5 m, then an arc of 40 m about (5, 40)
    a = np.maximum(u - 5.0, 0.0) / 40.0
    xe = np.where(u <= 5.0, u, 5.0 + 40.0 * np.sin(a))
    ye = np.where(u <= 5.0, 0.0, 40.0 - 40.0 * np.cos(a))
    assert np.hypot(x - xe, y - ye).max() < 2e-3
    assert p.heading_at(59.9) == pytest.approx((59.85 - 5.0) / 40.0, abs=1e-3)   # segment 59.8..59.9


def test_spline_reference_path_is_the_centre_line():
    road = tr.load_road(ROOT / "roads" / "spline_circle_banked.rdf")   # radius 30 m about the origin
    p = road.reference_path()
    assert p.closed and p.length == pytest.approx(2 * math.pi * 30.0, rel=2e-3)
    assert np.abs(np.hypot(p.x, p.y) - 30.0).max() < 0.01
    s, e = p.project([0.0, 27.0], [31.0, 0.0])
    assert e == pytest.approx([-1.0, 3.0], abs=0.01)


def test_roads_without_a_reference_line_follow_x():
    cleat = road_path(tr.load_road(ROOT / "roads" / "cleat_10x50.rdf"))
    assert cleat.name == "x axis" and (cleat.start, cleat.end) == pytest.approx((0.0, 50.05))
    flat = road_path(tr.load_road(ROOT / "roads" / "flat.rdf"))
    assert flat.unbounded == (True, True) and flat.point(3.0) == pytest.approx((3.0, 0.0))


# ---------------------------------------------------------------------------- starts
@pytest.mark.parametrize("file", SHIPPED, ids=lambda p: p.name)
def test_default_start_on_every_shipped_road(file, car):
    road = tr.load_road(file)
    path = road_path(road)
    behind, ahead = car_reach(car)
    if path.length < behind + ahead + START_MARGIN:           # a sample patch smaller than a car
        with pytest.raises(SimulationError, match="at least as long and wide as the car"):
            start_pose(road, car, path)
        return
    x, y, yaw, s, offset = start_pose(road, car, path)
    assert not wheels_off_road(road, car, (x, y, yaw))
    if not path.unbounded[0]:
        assert s - behind >= path.start + START_MARGIN - 1e-9     # rear tires past the start
        assert s - behind <= path.start + START_MARGIN + 1.0      # ... just past it
    else:
        assert s == 0.0


def test_start_off_the_road_names_a_start_that_works(curved_crg, car):
    road = tr.load_road(curved_crg)
    path = road.reference_path()
    with pytest.raises(SimulationError) as exc:
        start_pose(road, car, path, s=0.0)
    text = str(exc.value)
    assert "RL" in text and "RR" in text and "a start that works: --start" in text
    s_ok, off_ok = (float(v) for v in text.split("--start ")[1].rstrip(")").split(","))
    assert not wheels_off_road(road, car, start_pose(road, car, path, s_ok, off_ok)[:3])
    with pytest.raises(SimulationError, match="FL, FR, RL, RR off the road"):
        start_pose(road, car, path, s=20.0, offset=5.0)
    with pytest.raises(SimulationError, match=r"no start .* at offset 5 m .* --start 2.44,0"):
        start_pose(road, car, path, offset=5.0)


def test_reference_line_along_the_edge_starts_in_the_middle(car):
    road = tr.load_road(FIXTURES / "handmade_straight_NaN.crg")     # v from 0 to 3 m
    x, y, yaw, s, offset = start_pose(road, car, road.reference_path())
    assert offset == pytest.approx(1.5) and y == pytest.approx(1.5)


# ---------------------------------------------------------------------------- maneuvers on a path
def test_lane_change_is_laid_along_the_path(car):
    base = circle_path(60.0)
    x0, y0, yaw0 = base.pose(10.0)
    d = Driver(make_maneuver("double_lane_change", 60.0), car, x0, y0, yaw0, path=base)
    for ds in (5.0, 30.0, 57.5, 82.0, 110.0):
        s = 10.0 + ds
        px, py = d.path.point(s)
        _, e = base.project([px], [py])
        assert e[0] == pytest.approx(dlc_centerline([ds], 3.5)[0], abs=0.02)


def test_straight_follows_the_path_at_its_offset_and_circle_starts_at_the_start(car):
    base = circle_path(60.0)
    d = Driver(make_maneuver("straight", 60.0, lateral_offset=-1.0), car, *base.pose(0.0, -1.0), path=base)
    assert d.lateral_error == pytest.approx(0.0, abs=1e-4)
    assert np.hypot(d.path.x, d.path.y - 60.0).max() == pytest.approx(61.0, abs=1e-3)
    c = Driver(make_maneuver("circle", 40.0, radius=20.0), car, 3.0, 4.0, math.pi / 2)
    assert c.path.point(0.0) == pytest.approx((3.0, 4.0))
    assert c.path.heading_at(0.0) == pytest.approx(math.pi / 2, abs=0.01)
    assert np.hypot(c.path.x + 17.0, c.path.y - 4.0) == pytest.approx(20.0)   # centre 20 m left


@pytest.mark.parametrize("closed", [False, True], ids=["open", "loop"])
def test_compiled_nearest_walks_as_the_python_one(closed, monkeypatch):
    """`nearest_kernel` (the driver's per-step search, compiled) against `Path.nearest` in
    Python: a point driving along a wavy path (the walk), jumping across it (the full search
    after MAX_WALK), past its ends and across a loop's seam."""
    from tireroad import jit
    from tireroad.roads import path as path_module

    if not jit.ENABLED:
        pytest.skip("compares the compiled search (TIREROAD_JIT=0 runs Python only)")
    t = np.linspace(0.0, 2 * np.pi if closed else 60.0, 1201)
    x, y = ((30 * np.cos(t), 20 * np.sin(t)) if closed else (t, 2.0 * np.sin(0.3 * t)))
    if closed:
        x[-1], y[-1] = x[0], y[0]
    rng = np.random.default_rng(4)
    k = np.arange(4000)
    pts = np.column_stack([np.interp(k, [0, 3999], [x[0] - 3, x[-1] + 3]) if not closed else 31 * np.cos(k / 600),
                           (np.sin(k / 50.0) if not closed else 21 * np.sin(k / 600))])
    pts[::397] = rng.uniform(-40, 40, (len(pts[::397]), 2))          # jumps: a full search
    compiled, python = path_module.Path(x, y, closed=closed), path_module.Path(x, y, closed=closed)
    got = [compiled.nearest(px, py) for px, py in pts]
    with monkeypatch.context() as m:
        m.setattr(jit, "ENABLED", False)
        want = [python.nearest(px, py) for px, py in pts]
    np.testing.assert_allclose(np.array(got), np.array(want), rtol=0, atol=1e-12)
    assert compiled._hint[0] == python._hint[0]
