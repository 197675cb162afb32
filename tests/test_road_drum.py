"""The tire test drum (ROAD_TYPE = 'DRUM'): reading, the curved surface, and every contact
method on it against the geometry of two circles, computed here independently.

The drum's top is at z = 0, its centre at (x_top, -Rd). A wheel of radius R0 at
(x_top + u0, zc) overlaps it where the distance between the centres is below R0 + Rd.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import tireroad as tr
from tireroad.vehicle import rig
from tireroad.cli.main import main
from tireroad.contact import geometry as g
from tireroad.contact import make_contact
from tireroad.errors import PropertyFileError
from tireroad.roads.rdf2d import Plank, Road2D

ROOT = Path(__file__).resolve().parents[1]
BARE = ROOT / "roads" / "drum.rdf"
CLEAT = ROOT / "roads" / "drum_cleat.rdf"
RD = 1.25                                  # m, radius of both shipped drums
LEAD = RD * math.pi / 2                    # m, drum_cleat.rdf: leading edge at 90 deg
UP = np.array([[0.0, 1.0, 0.0]])
METHODS = ("one_point", "equivalent_volume", "enveloping")


def drum_file(tmp_path, params, name="drum.rdf"):
    text = ("[UNITS]\n LENGTH = 'mm'\n FORCE = 'newton'\n ANGLE = 'degree'\n MASS = 'kg'\n"
            " TIME = 'sec'\n[MODEL]\n METHOD = '2D'\n ROAD_TYPE = 'drum'\n[PARAMETERS]\n" + params)
    path = tmp_path / name
    path.write_text(text)
    return path


def lens_area(r, rd, zc, u0=0.0, n=40001):
    """Overlap area (m^2) of a disc (radius r, centre (u0, zc)) and the drum circle
    (radius rd, centre (0, -rd)), by the trapezoid rule over the overlap's x range."""
    lo, hi = max(-r + u0, -rd), min(r + u0, rd)
    x = np.linspace(lo, hi, n)
    top = np.sqrt(np.maximum(rd * rd - x * x, 0.0)) - rd
    bottom = zc - np.sqrt(np.maximum(r * r - (x - u0) ** 2, 0.0))
    return np.trapezoid(np.maximum(top - bottom, 0.0), x)


def lens_closed_form(r, rd, d):
    """Area of the lens of two circles (radii r, rd) whose centres are d apart."""
    a = r * r * math.acos((d * d + r * r - rd * rd) / (2 * d * r))
    b = rd * rd * math.acos((d * d + rd * rd - r * r) / (2 * d * rd))
    return a + b - 0.5 * math.sqrt((-d + r + rd) * (d + r - rd) * (d - r + rd) * (d + r + rd))


def lens_volume(tire, method, zc):
    """Overlap volume (m^3) of the tire's strips (the method's strips, [SHAPE] radii) with the drum."""
    w = g.strip_centres(tire.width, method.strips)
    r = g.section_radius(tire, w)
    return sum(lens_area(ri, RD, zc) for ri in r) * tire.width / method.strips


def flat_penetration(method, volume):
    """The upright flat-road penetration (m) that gives ``volume``, from the method's flat volumes."""
    pen = np.linspace(0.0, 0.1, 20001)
    return float(np.interp(volume, method.flat_volume(pen), pen))


# ------------------------------------------------------------------------------ reading
def test_shipped_drums_read_in_si():
    bare, cleat = tr.load_road(BARE), tr.load_road(CLEAT)
    assert bare.kind == cleat.kind == "2D DRUM"
    assert bare.radius == cleat.radius == pytest.approx(RD)
    assert bare.count == 0 and cleat.count == 1
    p = cleat.describe()["parameters"]
    assert p["cleat_height_m"] == pytest.approx(0.010)
    assert p["cleat_length_m"] == pytest.approx(0.050)
    assert p["cleat_leading_edge_x_m"] == pytest.approx(LEAD)
    assert p["surface_speed_m_s"] == pytest.approx(1.0)
    # one turn of the drum round its centre
    assert cleat.bounds[:2] == pytest.approx((-math.pi * RD, math.pi * RD))


def test_unrolled_surface_puts_the_cleat_on_the_circumference():
    road = tr.load_road(CLEAT)
    s = np.array([LEAD - 1e-3, LEAD + 1e-3, LEAD + 0.049, LEAD + 0.051,
                  LEAD + 1e-3 + 2 * math.pi * RD])              # ... and once more a turn later
    z = road.height(s, np.zeros_like(s))
    assert z == pytest.approx([0.0, 0.010, 0.010, 0.0, 0.010], abs=1e-12)
    assert np.allclose(road.normal(s, np.zeros_like(s)), [0.0, 0.0, 1.0])
    assert tr.load_road(BARE).height(s, s).max() == 0.0


def test_flat_top_two_cleats_direction_and_mu(tmp_path):
    # Two cleats 180 deg apart on a 2 m drum (R = 1 m), flat tops, 30 deg oblique, mu 0.5.
    road = tr.load_road(drum_file(tmp_path, (
        " DIAMETER = 2000\n NUMBER_CLEATS = 2\n CLEAT_STARTING_ANGLE = 0\n CLEAT_HEIGHT = 20\n"
        " CLEAT_LENGTH = 100\n CLEAT_DIRECTION = 30\n MU_FACTOR_CLEAT = 0.5\n OFFSET = 5\n")))
    mid = 0.05                                  # middle of the first cleat at y = 0
    # flat top through the edges: the middle is L^2 / (8 R) = 1.25 mm lower than the edges
    assert road.height(mid, 0.0) == pytest.approx(0.005 + 0.020 - 0.1 ** 2 / 8.0, abs=1e-9)
    assert road.height(mid + math.pi, 0.0) == pytest.approx(road.height(mid, 0.0), abs=1e-12)
    assert road.mu(mid, 0.0) == pytest.approx(0.5) and road.mu(1.0, 0.0) == 1.0
    # the oblique cleat is sheared: at y = 0.05 m its middle sits 0.05 tan 30 earlier, so at
    # s = mid the point is ``shift`` past the middle, u = mid + shift from the leading edge
    shift = 0.05 * math.tan(math.radians(30))
    assert road.height(mid - shift, 0.05) == pytest.approx(road.height(mid, 0.0), abs=1e-12)
    assert road.height(mid, 0.05) == pytest.approx(0.005 + 0.020 - (0.05 + shift) * (0.05 - shift) / 2.0,
                                                   abs=1e-9)
    assert road.height(mid, 0.2) == pytest.approx(0.005, abs=1e-12)    # 0.165 m from the edge: off


DRUM_VARIANTS = {
    "flat tops, two oblique cleats": (" DIAMETER = 2000\n NUMBER_CLEATS = 2\n CLEAT_STARTING_ANGLE = 30\n"
                                      " CLEAT_HEIGHT = 20\n CLEAT_LENGTH = 100\n CLEAT_DIRECTION = 30\n"
                                      " MU_FACTOR_CLEAT = 0.5\n OFFSET = 5\n MU = 0.9\n"),
    "curved tops, bevels, three cleats": (" DIAMETER = 2500\n NUMBER_CLEATS = 3\n CLEAT_HEIGHT = 15\n"
                                          " CLEAT_LENGTH = 40\n CLEAT_BEVEL_EDGE_LENGTH = 5\n"
                                          " CURVED_CLEAT_SURFACE = 1\n Y_COORD_DRUM_CENTER = 30\n"),
    "rounded edges, a groove": (" DIAMETER = 1700\n NUMBER_CLEATS = 1\n CLEAT_HEIGHT = -10\n"
                                " CLEAT_LENGTH = 30\n CLEAT_BEVEL_EDGE_LENGTH = 5\n CLEAT_EDGE_ROUNDED = 1\n"
                                " X_COORD_DRUM_CENTER = 400\n"),
}


@pytest.mark.parametrize("name", ["bare", "shipped cleat", *DRUM_VARIANTS])
def test_the_compiled_view_answers_as_the_numpy_view_to_the_bit(tmp_path, name, monkeypatch):
    """`drum_view_kernel` (the curved view a contact method queries every step) against
    `DrumView.query`'s numpy formulas: random points round the top (on and off the drum,
    on the cleats' walls, tops and bevels), a top on a cleat and between them, NaN and inf."""
    from tireroad import jit

    if not jit.ENABLED:
        pytest.skip("numba is off (TIREROAD_JIT=0): the numpy view is the only one")
    path = {"bare": BARE, "shipped cleat": CLEAT}.get(name) or drum_file(tmp_path, DRUM_VARIANTS[name])
    drum = tr.load_road(path)
    rng = np.random.default_rng(4)
    lead = drum.x_center + drum.radius * drum.start_angle
    for top in (lead + 0.01, lead - 0.3, lead + 1.7):
        x = np.concatenate([top + rng.uniform(-1.5 * drum.radius, 1.5 * drum.radius, 3000),
                            top + rng.uniform(-0.15, 0.15, 3000), [np.nan, np.inf, top]])
        y = np.concatenate([rng.uniform(-0.3, 0.3, 6000), [0.0, 0.0, -np.inf]])
        view = drum.view(top)
        fast = view.query(x, y)
        with monkeypatch.context() as mp:
            mp.setattr(jit, "ENABLED", False)
            slow = view.query(x, y)
        assert 0.3 < slow.inside.mean() < 0.9
        for field in ("z", "normal", "mu", "inside"):
            np.testing.assert_array_equal(getattr(fast, field), getattr(slow, field), err_msg=f"{field}, top {top}")
    if drum.count:
        on_cleat = drum.view(lead + 0.01).query(np.array([lead + 0.01]), np.array([0.0]))
        assert on_cleat.z[0] > drum.offset + 0.5 * abs(drum.cleat.height) or drum.cleat.height < 0


@pytest.mark.parametrize("params, key", [
    (" DIAMETER = -2500\n", "DIAMETER"),
    (" DIAMETER = 2500\n NUMBER_CLEATS = 1.5\n", "NUMBER_CLEATS"),
    (" DIAMETER = 2500\n NUMBER_CLEATS = 1\n CLEAT_LENGTH = 50\n", "CLEAT_HEIGHT"),
    (" DIAMETER = 200\n NUMBER_CLEATS = 20\n CLEAT_HEIGHT = 10\n CLEAT_LENGTH = 50\n", "CLEAT_LENGTH"),
    (" DIAMETER = 2500\n NUMBER_CLEATS = 1\n CLEAT_HEIGHT = 10\n CLEAT_LENGTH = 50\n"
     " CLEAT_BEVEL_EDGE_LENGTH = 30\n", "CLEAT_BEVEL_EDGE_LENGTH"),
    (" DIAMETER = 2500\n CURVED_CLEAT_SURFACE = 2\n", "CURVED_CLEAT_SURFACE"),
    (" DIAMETER = 2500\n ROTATION_ANGLE_XY_PLANE = 10\n", "ROTATION_ANGLE_XY_PLANE"),
    (" DIAMETER = 2500\n V = -3\n", "V"),
    (" DIAMETER = 2500\n(TV_DATA)\n{t v}\n0 0\n1 1000\n", "TV_DATA"),
])
def test_bad_drum_files_name_file_line_and_key(tmp_path, params, key):
    path = drum_file(tmp_path, params)
    with pytest.raises(PropertyFileError) as err:
        tr.load_road(path)
    text = str(err.value)
    assert "drum.rdf" in text and key in text
    assert err.value.line is not None and err.value.line > 1


def test_unknown_road_type_lists_drum(tmp_path):
    path = drum_file(tmp_path, " DIAMETER = 2500\n").read_text().replace("'drum'", "'barrel'")
    (tmp_path / "barrel.rdf").write_text(path)
    with pytest.raises(PropertyFileError, match="drum"):
        tr.load_road(tmp_path / "barrel.rdf")


# ------------------------------------------------------------------------- the curved view
def test_view_is_the_cylinder_with_radial_normals():
    view = tr.load_road(BARE).view(3.0)
    u = np.array([-0.9, -0.3, 0.0, 0.1, 0.6, 1.2])
    q = view.query(3.0 + u, np.full(u.shape, 0.4))
    assert q.inside.all()
    assert q.z == pytest.approx(np.sqrt(RD * RD - u * u) - RD, abs=1e-12)
    radial = np.column_stack([u, np.zeros_like(u), np.sqrt(RD * RD - u * u)]) / RD
    assert np.allclose(q.normal, radial, atol=1e-12)
    off = view.query(np.array([3.0 + RD, 3.0 - 1.3, np.nan]), np.zeros(3))
    assert not off.inside.any() and np.isnan(off.z).all()


def test_view_of_a_cleat_on_top_is_the_cleat_height():
    drum = tr.load_road(CLEAT)
    view = drum.view(LEAD + 0.025)                 # the cleat's middle at the top
    assert view.height(LEAD + 0.025, 0.0) == pytest.approx(0.010, abs=1e-12)
    # 20 mm from the middle the curved cleat top is sqrt((R + h)^2 - u^2) - R
    assert view.height(LEAD + 0.045, 0.0) == pytest.approx(math.sqrt((RD + 0.01) ** 2 - 0.02 ** 2) - RD,
                                                           abs=1e-12)
    assert view.height(LEAD + 0.06, 0.0) == pytest.approx(math.sqrt(RD ** 2 - 0.035 ** 2) - RD, abs=1e-12)


# ------------------------------------------------------------------------- contact methods
@pytest.mark.parametrize("u0", [0.0, 0.04, -0.1])
@pytest.mark.parametrize("deflection", [0.005, 0.02, 0.035])
def test_one_point_penetration_is_the_two_circle_overlap(tire, u0, deflection):
    drum = tr.load_road(BARE)
    r0 = tire.unloaded_radius
    top = 0.7
    # centre placed so the two circles overlap by ``deflection`` along their line of centres
    dist = r0 + RD - deflection
    zc = math.sqrt(dist * dist - u0 * u0) - RD
    patch = make_contact("one_point", tire).evaluate(drum.view(top), np.array([[top + u0, 0.0, zc]]), UP)
    assert patch.penetration[0] == pytest.approx(deflection, abs=1e-4)
    if u0 == 0.0:
        # vertical on top, to 0.6°: the patch plane is fitted to samples on a world-fixed
        # lattice, not centred on the top of the drum
        assert patch.normal[0] == pytest.approx([0.0, 0.0, 1.0], abs=0.01)


@pytest.mark.parametrize("deflection", [0.010, 0.020, 0.030])
def test_equivalent_volume_sees_the_smaller_overlap_of_two_circles(tire, deflection):
    method = make_contact("equivalent_volume", tire)
    r0 = tire.unloaded_radius
    zc = r0 - deflection                       # wheel on the top, centre line through the drum axis
    # independent check of the numeric lens against the closed form, centre strip (radius R0)
    assert lens_area(r0, RD, zc) == pytest.approx(lens_closed_form(r0, RD, zc + RD), rel=1e-6)
    along = ((zc + RD) ** 2 + r0 ** 2 - RD ** 2) / (2 * (zc + RD))   # chord's distance below the wheel centre
    lens_half_chord = math.sqrt(r0 ** 2 - along ** 2)
    assert lens_half_chord < method.half_length         # the method's reach holds the whole lens
    expected = flat_penetration(method, lens_volume(tire, method, zc))
    centre = np.array([[0.7, 0.0, zc]])
    on_drum = method.evaluate(tr.load_road(BARE).view(0.7), centre, UP).penetration[0]
    on_flat = method.evaluate(Road2D(Plank(0.0, 100.0, 1.0)), centre, UP).penetration[0]
    assert on_flat == pytest.approx(deflection, abs=1e-6)
    assert deflection - expected > 5e-4                 # the curvature matters: ~0.7 .. 2 mm
    assert on_drum == pytest.approx(expected, abs=1e-4)
    assert on_flat - on_drum == pytest.approx(deflection - expected, rel=0.1)


def test_enveloping_on_the_drum_is_below_the_flat_road(tire):
    method = make_contact("enveloping", tire)
    zc = tire.unloaded_radius - 0.02
    centre = np.array([[0.7, 0.0, zc]])
    on_drum = method.evaluate(tr.load_road(BARE).view(0.7), centre, UP)
    on_flat = method.evaluate(Road2D(Plank(0.0, 100.0, 1.0)), centre, UP)
    assert on_flat.penetration[0] == pytest.approx(0.02, abs=1e-6)
    # the cams sit on the drum on either side of the top: lower than the top, never below
    # the drum surface at the reach of a tire-sized cam (R0 from the top)
    assert -tire.unloaded_radius ** 2 / (2 * RD) < on_drum.effective_height[0] < -1e-4
    assert 0.0 < on_drum.penetration[0] < on_flat.penetration[0]
    # the cams see the drum through road samples every ROAD_INCREMENT, linear between: the
    # chords' sagitta (1e-5 m) tilts the plane by ~1e-5 depending on where the samples fall
    assert on_drum.normal[0] == pytest.approx([0.0, 0.0, 1.0], abs=1e-4)


# ------------------------------------------------------------------------------- the rig
def test_rig_at_fixed_load_gives_the_smaller_loaded_radius_of_the_lens(tire):
    drum = tr.load_road(BARE)
    method = make_contact("equivalent_volume", tire)
    r0 = tire.unloaded_radius
    res = rig.roll(tire, drum, "equivalent_volume", mode="fixed_load", start=-0.6, stop=0.6, step=0.002)
    pen0 = res.info["static_penetration_m"]
    flat_res = rig.roll(tire, Road2D(Plank(0.0, 100.0, 1.0)), "equivalent_volume", mode="fixed_load",
                        start=-0.6, stop=0.6, step=0.002)
    # the axle height d below R0 whose lens volume equals the flat volume at pen0 (bisection)
    target = float(method.flat_volume(pen0)[0])
    lo, hi = pen0, 3 * pen0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if lens_volume(tire, method, r0 - mid) < target else (lo, mid)
    expected_radius = r0 - 0.5 * (lo + hi)
    settled = res.axle_height[-100:]
    assert np.ptp(settled) < 2e-5                       # at rest after the start
    assert np.mean(settled) == pytest.approx(expected_radius, abs=1e-4)
    assert np.mean(flat_res.axle_height[-100:]) == pytest.approx(r0 - pen0, abs=2e-5)
    assert r0 - pen0 - np.mean(settled) > 5e-4          # smaller than on the flat by ~1 mm
    assert res.fz[-100:] == pytest.approx(4000.0, rel=1e-3)


@pytest.fixture(scope="module")
def cleat_runs(tire):
    """The three methods at fixed axle height over the drum cleat and the same cleat on flat ground."""
    drum = tr.load_road(CLEAT)
    flat = Road2D(Plank(0.010, LEAD, 0.050))
    kw = dict(mode="fixed_height", speed=1.0, start=LEAD - 0.5, stop=LEAD + 0.55, step=0.002)
    return {m: (rig.roll(tire, drum, m, **kw), rig.roll(tire, flat, m, **kw)) for m in METHODS}


@pytest.mark.parametrize("method", METHODS)
def test_rig_over_the_drum_cleat(cleat_runs, method):
    drum, flat = cleat_runs[method]
    assert np.isfinite(drum.fz).all() and np.isfinite(drum.fx).all()
    runin = drum.fz[drum.distance < LEAD - 0.3]
    # steady on the bare drum; the enveloping cams ripple by 2 N (0.05 %) with the phase of
    # their road samples on the curved surface (chords of 10 mm sag 1e-5 m)
    assert np.ptp(runin) < 5.0
    # the rig starts at the requested load with every method (rig.start_height)
    assert runin[0] == pytest.approx(4000.0, abs=1.0)
    if method == "one_point":                                  # the disc meets the drum as the flat
        # (to 1 µm: the follower's patch plane leans by up to 0.6° on top of the drum)
        assert drum.axle_height[0] == pytest.approx(flat.axle_height[0], abs=1e-6)
    else:                                                      # less overlap on the curved drum:
        assert drum.axle_height[0] < flat.axle_height[0] - 2e-4   # the axle sits lower for the load
    peak = int(np.argmax(drum.fz))
    assert drum.fz[peak] > runin[0] + 400.0
    assert abs(drum.distance[peak] - (LEAD + 0.025)) < 0.06
    assert drum.fz.max() < 2.0 * flat.fz.max()                 # no spikes the flat cleat has not

    def onset(r, threshold=5.0):
        return r.distance[np.argmax(np.abs(r.fz - r.fz[0]) > threshold)]

    # the cleat stands up from a surface falling away from the top: the tire meets it later.
    # (The sampled methods' frame, the road plane over ±0.6 R0, leans as the drum turns and
    # sees the cleat before the tire does: a few N; the tire's own onset is taken at 50 N.)
    if method == "one_point":
        assert onset(drum) == pytest.approx(onset(flat), abs=0.0021)
    else:
        assert onset(drum, 50.0) > onset(flat, 50.0) + 0.005


def test_compare_rig_runs_on_the_drum(tmp_path):
    out = tmp_path / "cmp"
    code = main(["compare", str(CLEAT), "--rig", "--speed", "3.6", "--dt", "0.002",
                 "--start", str(LEAD - 0.4), "--distance", "0.9", "--out", str(out)])
    assert code == 0
    import csv
    with open(out / "compare.csv") as f:
        rows = list(csv.DictReader(f))
    assert {(r["mode"], r["method"]) for r in rows} == {(m, k) for m in rig.MODES for k in METHODS}
    for r in rows:
        assert 4000.0 < float(r["peak_Fz_N"]) < 8000.0
    assert (out / "compare_fixed_height.png").stat().st_size > 10_000
