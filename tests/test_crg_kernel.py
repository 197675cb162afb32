"""Our OpenCRG kernels (`tireroad.roads.crg_kernel`) against pycrg, the OpenCRG C library.

On every OpenCRG sample at hand (the OpenCRG examples in tests/data/crg and
/work/shared/fixtures/crg when present, the shipped roads/*.crg and roads/opencrg/*.crg)
and on generated files that reach what the samples do not (a tight S curve with
uneven long sections, NaN holes and modifiers; a closed circle), at 1e5 random points
each, inside the road, near its edges and far outside it (where the border modes
decide), the kernels' x-y to u-v, height, heading and curvature and the whole
`CrgRoad.query` (height, normal, friction, on-road flag) equal pycrg's to 1e-9 (m,
rad, 1/m, unit normal components).

The x-y to u-v search starts from a history of earlier answers, as OpenCRG's: each
comparison feeds the same points in the same order to a fresh kernel table and a fresh
pycrg contact point, so even points where the search could end on two parts of a curved
line must agree.
"""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pycrg
import pycrg.constants as pc
import pytest

import tireroad as tr
from tireroad import jit
from tireroad.roads import crg_kernel as ck
from tireroad.roads.crg import CrgRoad

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = Path("/work/shared/fixtures/crg")
TOL = 1e-9
N_POINTS = 100_000


def sample_files():
    """The OpenCRG sample files, each content once."""
    files = sorted((ROOT / "tests/data/crg").glob("*.crg")) + sorted((ROOT / "roads").glob("*.crg")) \
        + sorted((ROOT / "roads/opencrg").glob("*.crg"))
    if FIXTURES.is_dir():
        files += sorted(FIXTURES.glob("*.crg"))
    unique = {}
    for f in files:
        unique.setdefault(f.read_bytes(), f)
    return list(unique.values())


GENERATED = ("s_curve", "s_curve_opts", "circle", "circle_continued", "straight_nan_kept", "straight_nan_zero",
             "straight_rotated")
CASES = [pytest.param(str(p), id=p.name) for p in sample_files()] + [pytest.param(g, id=g) for g in GENERATED]


def s_curve(path, **kw):
    """A 30 m S curve (radius 8 m left, then right) with uneven long sections, rough
    heights with NaN at the borders, slope, banking and modifiers."""
    rng = np.random.default_rng(11)
    du, nu = 0.25, 121
    v = np.array([-1.5, -1.2, -0.5, 0.0, 0.4, 1.1, 1.5])
    z = rng.normal(0.0, 0.01, (nu, v.size))
    z[10:14, 0] = np.nan                          # a road narrower for 1 m on the right
    z[70:72, -1] = np.nan                         # and on the left
    kappa = np.where(np.arange(nu - 1) < 60, 1 / 8.0, -1 / 8.0)
    phi = 0.3 + np.cumsum(kappa * du)
    options = dict(phi=phi, x0=2.0, y0=-1.0, slope=0.03, banking=np.linspace(0.0, 0.04, nu),
                   mods={"grid_nan_mode": 0, "scale_z_grid": 1.5, "refline_offset_phi": 0.4,
                         "refline_offset_x": 5.0, "refline_offset_z": 0.2})
    options.update(kw)
    pycrg.write(path, z, du, v, **options)
    return path


def circle(path, **kw):
    """A closed circle of radius 12 m, even long sections over 3 m."""
    rng = np.random.default_rng(12)
    nu = 151
    du = 2 * math.pi * 12.0 / (nu - 1)
    phi = np.arange(1, nu) * (2 * math.pi / (nu - 1))
    pycrg.write(path, rng.normal(0.0, 0.005, (nu, 7)), du, np.linspace(-1.5, 1.5, 7), phi=phi, mods={}, **kw)
    return path


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    d = tmp_path_factory.mktemp("crg")
    nan_kept = d / "straight_nan_kept.crg"        # the NaN example with its holes kept (NaN mode 0)
    src = (ROOT / "tests/data/crg/handmade_straight_NaN.crg").read_text()
    nan_kept.write_text(src.replace("$KD_Definition", "$ROAD_CRG_MODS\nGRID_NAN_MODE = 0\n$\n$KD_Definition", 1))
    nan_zero = d / "straight_nan_zero.crg"        # ... set to zero plus an offset (NaN mode 1)
    nan_zero.write_text(src.replace("$KD_Definition", "$ROAD_CRG_MODS\nGRID_NAN_MODE = 1\nGRID_NAN_OFFSET = "
                                    "-0.05\n$\n$KD_Definition", 1))
    files = [s_curve(d / "s_curve.crg"),
             s_curve(d / "s_curve_opts.crg", opts={"border_mode_u": 3, "border_mode_v": 4,
                                                    "border_offset_v": 0.02, "border_smooth_ubeg": 2.0,
                                                    "border_smooth_uend": 1.0, "refline_search_far": 0.5,
                                                   "refline_search_close": 0.1}),
             circle(d / "circle.crg"),
             circle(d / "circle_continued.crg", opts={"refline_continuation": 1, "border_mode_u": 1}),
             nan_kept, nan_zero]
    rng = np.random.default_rng(13)                # a straight line at 0.7 rad from (3, -2), 5 cm grid
    files.append(d / "straight_rotated.crg")
    pycrg.write(files[-1], rng.normal(0.0, 0.003, (201, 41)), 0.05, np.linspace(-1.0, 1.0, 41), phi=0.7,
                x0=3.0, y0=-2.0, slope=0.02, banking=-0.01, mods={})
    return dict(zip(GENERATED, files))


def crg_path(case, generated):
    return generated.get(case) or Path(case)


def points(cp, ds, n, seed):
    """World points: a third on the road, a third within 1 m of its edges and ends,
    a third up to 20 m past the ends and 10 m beside the road; 1 cm jitter."""
    rng = np.random.default_rng(seed)
    (u0, u1), (v0, v1) = ds.u_range(), ds.v_range()
    k = n // 3
    u = np.concatenate([rng.uniform(u0, u1, k), rng.uniform(u0 - 1, u1 + 1, k), rng.uniform(u0 - 20, u1 + 20, n - 2 * k)])
    v = np.concatenate([rng.uniform(v0, v1, k), rng.uniform(v0 - 1, v1 + 1, k), rng.uniform(v0 - 10, v1 + 10, n - 2 * k)])
    order = rng.permutation(n)
    x, y = cp.uv_to_xy_many(u[order], v[order])
    return x + rng.normal(0, 0.01, n), y + rng.normal(0, 0.01, n), u[order], v[order]


def assert_close(a, b, what, tol=TOL):
    a, b = np.asarray(a), np.asarray(b)
    nan_a, nan_b = np.isnan(a), np.isnan(b)
    assert np.array_equal(nan_a, nan_b), f"{what}: NaN at {np.flatnonzero(nan_a != nan_b)[:5]}"
    err = np.abs(a[~nan_a] - b[~nan_b])
    assert err.size == 0 or err.max() <= tol, f"{what}: max difference {err.max():.3g}"


def open_pair(path):
    ds = pycrg.DataSet.open(path)
    return ds, ds.create_contact_point()


def test_option_ids_are_opencrgs():
    assert (ck.OPT_BORDER_MODE_U, ck.OPT_BORDER_MODE_V, ck.OPT_CURV_MODE, ck.OPT_BORDER_OFFSET_U,
            ck.OPT_BORDER_OFFSET_V, ck.OPT_SMOOTH_U_BEGIN, ck.OPT_SMOOTH_U_END, ck.OPT_REFLINE_CONTINUE) == (
        pc.CP_OPTION_BORDER_MODE_U, pc.CP_OPTION_BORDER_MODE_V, pc.CP_OPTION_CURV_MODE,
        pc.CP_OPTION_BORDER_OFFSET_U, pc.CP_OPTION_BORDER_OFFSET_V, pc.CP_OPTION_SMOOTH_U_BEGIN,
        pc.CP_OPTION_SMOOTH_U_END, pc.CP_OPTION_REF_LINE_CONTINUE)
    assert (ck.BORDER_NONE, ck.BORDER_ZERO, ck.BORDER_KEEP, ck.BORDER_REPEAT, ck.BORDER_REFLECT) == (
        pc.BORDER_MODE_NONE, pc.BORDER_MODE_EX_ZERO, pc.BORDER_MODE_EX_KEEP, pc.BORDER_MODE_REPEAT,
        pc.BORDER_MODE_REFLECT)


def test_samples_are_all_there(generated):
    names = {p.name for p in sample_files()}
    assert {"handmade_straight.crg", "handmade_curved_banked_sloped.crg", "handmade_straight_NaN.crg",
            "cobblestone.crg", "iso8608_class_d.crg"} <= names
    if FIXTURES.is_dir():
        assert {"handmade_banked.crg", "handmade_sloped.crg", "handmade_sloped_opts.crg",
                "handmade_straight_double.crg", "handmade_vtest.crg"} <= names
    # the generated files reach what the samples do not
    ds, _ = open_pair(generated["s_curve"])
    assert ds.increments()[1] == 0 and np.isnan(ds.grid().z).sum() == 6       # uneven v, holes kept
    ds, cp = open_pair(generated["circle"])
    assert ds.closed_track_data()[1]
    assert open_pair(generated["circle_continued"])[1].option_get_int(pc.CP_OPTION_REF_LINE_CONTINUE) == 1
    assert np.isnan(open_pair(generated["straight_nan_kept"])[0].grid().z).sum() > 10
    assert not np.isnan(open_pair(generated["straight_nan_zero"])[0].grid().z).any()
    # the straight-line projection is taken where it should be, and only there
    flags = {name: CrgRoad(path).tables.flags for name, path in generated.items()}
    assert flags["straight_rotated"][ck.F_STRAIGHT] and flags["straight_nan_kept"][ck.F_STRAIGHT]
    assert not (flags["s_curve"][ck.F_STRAIGHT] or flags["circle"][ck.F_STRAIGHT])
    assert not CrgRoad(ROOT / "roads/cobblestone.crg").tables.flags[ck.F_STRAIGHT]      # a gentle curve


@pytest.mark.parametrize("case", CASES)
def test_xy_to_uv_height_heading_curvature_match_pycrg(case, generated):
    path = crg_path(case, generated)
    index = len(str(path))
    ds, cp = open_pair(path)
    tables = ck.CrgTables.from_pycrg(ds, ds.create_contact_point())
    x, y, u_in, v_in = points(cp, ds, N_POINTS, index)
    u, v = tables.xy_to_uv(x, y)
    ur, vr = cp.xy_to_uv_many(x, y)
    assert_close(u, ur, f"{path.name} u")
    assert_close(v, vr, f"{path.name} v")
    (u0, u1), (v0, v1) = ds.u_range(), ds.v_range()
    on_road = (ur >= u0) & (ur <= u1) & (vr >= v0) & (vr <= v1)
    assert 0.2 < on_road.mean() < 0.8, path.name                       # both on and off the road
    for uu, vv, where in ((ur, vr, "from x-y"), (u_in, v_in, "drawn")):
        assert_close(tables.uv_to_z(uu, vv), cp.uv_to_z_many(uu, vv), f"{path.name} z {where}")
        phi, kappa = tables.uv_to_pk(uu, vv)
        phi_r, kappa_r = cp.uv_to_pk_many(uu, vv)
        assert_close(phi, phi_r, f"{path.name} phi {where}")
        assert_close(kappa, kappa_r, f"{path.name} curvature {where}")
    z = tables.uv_to_z(ur, vr)
    assert np.isfinite(z[on_road]).mean() > 0.4          # heights compared (the NaN example: half holes)


# border modes u x v (none, zero, keep, repeat, reflect), with offsets, smoothing zones
# and the curvature mode, set on the contact point the tables are read from
BORDER_CASES = [
    {1: 0, 2: 0}, {1: 1, 2: 1, 5: 0.03, 6: -0.02}, {1: 2, 2: 2, 5: -0.01, 6: 0.04}, {1: 3, 2: 3},
    {1: 4, 2: 4}, {1: 3, 2: 1, 6: 0.01}, {1: 4, 2: 2}, {1: 1, 2: 3, 7: 1.5, 8: 2.5}, {1: 2, 2: 4, 7: 3.0},
    {1: 2, 2: 0, 3: 1}]


@pytest.mark.parametrize("case", CASES)
def test_border_modes_offsets_and_smoothing_match_pycrg(case, generated):
    path = crg_path(case, generated)
    ds, cp = open_pair(path)
    rng = np.random.default_rng(len(case))
    (u0, u1), (v0, v1) = ds.u_range(), ds.v_range()
    n = 20_000
    lu, lv = u1 - u0, v1 - v0
    u = np.concatenate([rng.uniform(u0 - 3.5 * lu, u1 + 3.5 * lu, n), rng.uniform(u0 - 1, u1 + 1, n)])
    v = np.concatenate([rng.uniform(v0 - 3.5 * lv, v1 + 3.5 * lv, n), rng.uniform(v0 - 1, v1 + 1, n)])
    for case in BORDER_CASES:
        cp = ds.create_contact_point()
        for key, value in case.items():
            (cp.option_set_int if key in (1, 2, 3) else cp.option_set_double)(key, value)
        tables = ck.CrgTables.from_pycrg(ds, cp)
        zr = cp.uv_to_z_many(u, v)
        assert_close(tables.uv_to_z(u, v), zr, f"{path.name} z {case}")
        assert_close(tables.uv_to_pk(u, v)[1], cp.uv_to_pk_many(u, v)[1], f"{path.name} curvature {case}")
        if case[1] != 0 and case[2] != 0:
            assert np.isfinite(zr).mean() > 0.25, case         # answers outside the road too (NaN edges: less)


@pytest.mark.parametrize("case", CASES)
def test_road_query_matches_the_pycrg_evaluator(case, generated):
    path = crg_path(case, generated)
    road, ref = CrgRoad(path), CrgRoad(path, evaluator="pycrg")
    ds, cp = open_pair(path)
    x, y, _, _ = points(cp, ds, N_POINTS, 200 + len(case))
    x[:3], y[3] = np.nan, np.inf
    a = road.query(x, y)
    b = ref.query(x, y) if not jit.ENABLED else ref._query_pycrg(x, y)
    assert np.array_equal(a.inside, b.inside), path.name
    assert 0.2 < a.inside.mean() < 0.8 and not a.inside[:4].any(), path.name
    assert_close(a.z, b.z, f"{path.name} z")
    assert_close(a.normal, b.normal, f"{path.name} normal")
    assert_close(a.mu, b.mu, f"{path.name} mu")
    n = a.normal[a.inside]
    assert np.all(n[:, 2] > 0.0) and np.allclose(np.linalg.norm(n, axis=1), 1.0)   # unit, upward, finite
    # small batches (a 4-wheel query) carry the history on, as one contact point does
    for i in range(0, 400, 4):
        qa, qb = road.query(x[i:i + 4], y[i:i + 4]), ref._query_pycrg(x[i:i + 4], y[i:i + 4])
        assert_close(qa.z, qb.z, f"{path.name} z, 4 points")
        assert_close(qa.normal, qb.normal, f"{path.name} normal, 4 points")


def wheel_patches(cp, ds, calls, per_wheel, seed):
    """Query points as contact calls give them: per call 4 patches (a car's corners, 2.7 m
    x 1.6 m) of ``per_wheel`` points a few cm apart in rows across the road, the car a bit
    further along and turned at each call; wheels that reach past the road's edges or ends
    too."""
    rng = np.random.default_rng(seed)
    (u0, u1), (v0, v1) = ds.u_range(), ds.v_range()
    k = int(math.sqrt(per_wheel))
    a, b = np.meshgrid(np.linspace(-0.15, 0.15, k), np.linspace(-0.1, 0.1, k), indexing="ij")
    corners = np.array([[1.35, 0.8], [1.35, -0.8], [-1.35, 0.8], [-1.35, -0.8]])
    out = []
    for uc in np.linspace(u0 - 1.0, u1 + 1.0, calls):
        vc = rng.uniform(v0 - 0.5, v1 + 0.5) if v1 > v0 else 0.0
        turn = rng.uniform(-0.3, 0.3)
        c, s = math.cos(turn), math.sin(turn)
        du = (corners[:, :1] + a.ravel()) * c - (corners[:, 1:] + b.ravel()) * s
        dv = (corners[:, :1] + a.ravel()) * s + (corners[:, 1:] + b.ravel()) * c
        x, y = cp.uv_to_xy_many((uc + du).ravel(), (vc + dv).ravel())
        out.append((np.asarray(x), np.asarray(y)))
    return out


@pytest.mark.parametrize("case", CASES)
def test_contact_like_queries_match_the_pycrg_evaluator(case, generated):
    # patches of close points in calls one after another: the search's history and the
    # query's reuse of the last point's long-section cell (uneven spacing) at work
    path = crg_path(case, generated)
    road, ref = CrgRoad(path), CrgRoad(path, evaluator="pycrg")
    ds, cp = open_pair(path)
    on = 0
    for x, y in wheel_patches(cp, ds, 40, 36, 300 + len(case)):
        a, b = road.query(x, y), ref._query_pycrg(x, y)
        assert np.array_equal(a.inside, b.inside), path.name
        assert_close(a.z, b.z, f"{path.name} z, wheel patches")
        assert_close(a.normal, b.normal, f"{path.name} normal, wheel patches")
        on += a.inside.sum()
    assert on > 1000, path.name            # the patches are on the road, mostly


@pytest.mark.parametrize("case", CASES)
def test_the_lean_pass_answers_the_full_paths_bits(case, generated):
    # the query answers most points of a contact patch in a lean pass of its own
    # (`_core_pass`) and the rest on the full path (`_full_pass`); each point of the lean
    # pass must be the full path's answer there, to the bit
    path = crg_path(case, generated)
    road = CrgRoad(path)
    t = road.tables
    ds, cp = open_pair(path)
    hu, hv = 0.01 * road.increments[0], 0.01 * road.increments[1]
    lean = total = 0
    for x, y in wheel_patches(cp, ds, 20, 36, 500 + len(case)):
        u, v = t.xy_to_uv(x, y)
        u[:2], v[2] = np.nan, np.inf
        n = len(u)
        answers = []
        for shortcut in (True, False):
            out = np.full(n, np.nan), np.empty((n, 3)), np.zeros(n), np.zeros(n, np.bool_)
            if shortcut:
                rest, count = ck._core_pass(u, v, hu, hv, t.z, t.v, t.line, t.par, t.flags, t.vbin, *out)
                lean += n - count
            else:
                rest, count = np.arange(n), n
            ck._full_pass(rest, count, u, v, hu, hv, t.z, t.v, t.line, t.par, t.flags, t.vbin, *out)
            answers.append(out)
        for a, b in zip(*answers):
            assert np.array_equal(a, b, equal_nan=True), path.name
        total += n
    # the lean pass takes the points in the core wherever the shortcut holds (on a 1 cm grid,
    # as the generated cobblestone's, a patch's difference steps leave their cell often: 28 %)
    assert (lean > 0.2 * total) if t.flags[ck.F_FAST] else lean == 0, (path.name, lean, total)


@pytest.mark.parametrize("case", CASES)
def test_difference_steps_across_cell_edges_match_the_pycrg_evaluator(case, generated):
    # points less than a difference step from a cross section or a long section: their steps
    # cross into the next cell, where the query's full path takes two heights (written out
    # there, as OpenCRG evaluates them) rather than the cell's slope
    path = crg_path(case, generated)
    road, ref = CrgRoad(path), CrgRoad(path, evaluator="pycrg")
    ds, cp = open_pair(path)
    g = ds.grid()
    (u0, u1), (v0, v1) = ds.u_range(), ds.v_range()
    hu, hv = 0.01 * road.increments[0], 0.01 * road.increments[1]
    rng = np.random.default_rng(700 + len(case))
    n = 20_000
    u = np.concatenate([rng.choice(g.u[1:-1], n) + rng.uniform(-0.9, 0.9, n) * hu, rng.uniform(u0, u1, n)])
    v = np.concatenate([rng.uniform(v0, v1, n), rng.choice(g.v[1:-1], n) + rng.uniform(-0.9, 0.9, n) * hv])
    x, y = cp.uv_to_xy_many(u, v)
    a = road.query(x, y)
    b = ref.query(x, y) if not jit.ENABLED else ref._query_pycrg(x, y)
    assert np.array_equal(a.inside, b.inside), path.name
    assert a.inside.mean() > 0.3, path.name
    assert_close(a.z, b.z, f"{path.name} z, cell edges")
    assert_close(a.normal, b.normal, f"{path.name} normal, cell edges")
    t = road.tables
    if jit.ENABLED and t.flags[ck.F_FAST]:        # the lean pass leaves (nearly) all of them to the full path
        uu, vv = ck.CrgTables.from_pycrg(ds, ds.create_contact_point()).xy_to_uv(x, y)
        m = len(uu)
        _, count = ck._core_pass(uu, vv, hu, hv, t.z, t.v, t.line, t.par, t.flags, t.vbin, np.full(m, np.nan),
                                 np.empty((m, 3)), np.zeros(m), np.zeros(m, np.bool_))
        assert count > 0.95 * m, (path.name, count, m)


def test_closed_line_past_its_end_is_off_road_in_the_kernel(tmp_path):
    # OpenCRG takes this straight line as closed (END_X = -22): its search wraps round
    # for ever for points past the end; the kernel answers u = v = NaN there, off road
    src = (ROOT / "roads/opencrg/handmade_straight.crg").read_text()
    path = tmp_path / "closed.crg"
    path.write_text(src.replace("REFERENCE_LINE_END_X     = 22.0", "REFERENCE_LINE_END_X     = -22.0"))
    road = CrgRoad(path)
    assert road.dataset.closed_track_data()[1]
    x = np.array([0.5, 10.0, 21.9, 22.1, 30.0, 1e6, -5.0])
    u, v = road.tables.xy_to_uv(x, np.zeros(7))
    assert np.isfinite(u[:3]).all() and np.isnan(u[3:6]).all()
    assert list(road.query(x, np.zeros(7)).inside) == [True] * 3 + [False] * 4


def test_the_kernels_as_plain_python_give_the_same_answers(generated):
    # numba off (TIREROAD_JIT=0): the same kernels run as Python, against pycrg
    code = ("import sys, numpy as np, pycrg\n"
            "from tireroad import jit\n"
            "from tireroad.roads.crg_kernel import CrgTables, crg_query_kernel\n"
            "assert not jit.ENABLED\n"
            "from tireroad.roads.crg import CrgRoad\n"
            "for path in sys.argv[1:]:\n"
            "    road = CrgRoad(path)\n"
            "    rng = np.random.default_rng(5)\n"
            "    (x0, x1, y0, y1) = road.bounds\n"
            "    x, y = rng.uniform(x0 - 3, x1 + 3, 1500), rng.uniform(y0 - 3, y1 + 3, 1500)\n"
            "    t = road.tables\n"
            "    z, n, mu, ins = crg_query_kernel(x, y, 0.01 * road.increments[0], 0.01 * road.increments[1],\n"
            "                                     *t.args(), t.vbin)\n"
            "    q = road.query(x, y)\n"
            "    assert np.array_equal(ins, q.inside) and 0.1 < ins.mean() < 0.95, ins.mean()\n"
            "    assert np.nanmax(np.abs(z - q.z)) <= 1e-9 and np.nanmax(np.abs(n - q.normal)) <= 1e-9\n"
            "    print('ok', path)\n")
    paths = [str(generated["s_curve"]), str(generated["circle_continued"]),
             str(ROOT / "tests/data/crg/handmade_curved_banked_sloped.crg")]
    out = subprocess.run([sys.executable, "-c", code, *paths], capture_output=True, text=True, timeout=300,
                         env={**__import__("os").environ, "TIREROAD_JIT": "0"})
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.count("ok ") == 3


def test_query_evaluator_option():
    path = ROOT / "roads/opencrg/handmade_straight.crg"
    with pytest.raises(ValueError, match="evaluator"):
        CrgRoad(path, evaluator="fast")
    road = tr.load_road(path)
    assert isinstance(road, CrgRoad) and road.evaluator == "kernel"
    assert road.describe()["evaluated_by"].startswith("tireroad" if jit.ENABLED else "pycrg")
    assert CrgRoad(path, evaluator="pycrg").describe()["evaluated_by"] == "pycrg"


def test_normals_on_a_sloped_plane_along_a_tight_curve_follow_the_xy_heights(tmp_path):
    # z = 0.05 u on an S curve of radius 8 m: a u step at lateral v is (1 - v / R) long, so
    # the slope seen in x-y is 0.05 / (1 - kappa v) (by hand), 6 % steeper 1.4 m inside
    # the curve; the normals' tilt must follow it, and the x-y differences of the heights
    du, nu = 0.25, 121
    kappa = np.where(np.arange(nu - 1) < 60, 1 / 8.0, -1 / 8.0)
    path = tmp_path / "plane_s.crg"
    pycrg.write(path, np.zeros((nu, 7)), du, np.linspace(-1.5, 1.5, 7), phi=0.3 + np.cumsum(kappa * du),
                slope=0.05, mods={})
    road, ds = CrgRoad(path), pycrg.DataSet.open(path)
    rng = np.random.default_rng(1)
    u = np.concatenate([rng.uniform(2, 13, 500), rng.uniform(17, 28, 500)])
    v = rng.uniform(-1.4, 1.4, 1000)
    x, y = ds.create_contact_point().uv_to_xy_many(u, v)
    for r in (road, CrgRoad(path, evaluator="pycrg")):
        n = r.query(x, y).normal if r is road else r._query_pycrg(x, y).normal
        tilt = np.hypot(n[:, 0], n[:, 1]) / n[:, 2]
        np.testing.assert_allclose(tilt, 0.05 / (1 - np.where(u < 15, 1 / 8, -1 / 8) * v), rtol=3e-3)
        h = 1e-5
        gx = (road.height(x + h, y) - road.height(x - h, y)) / (2 * h)
        gy = (road.height(x, y + h) - road.height(x, y - h)) / (2 * h)
        np.testing.assert_allclose(tilt, np.hypot(gx, gy), rtol=3e-3)
