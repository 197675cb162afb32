"""OpenCRG roads through pycrg: node heights, modifiers, text/binary, normals, extent, errors.

tests/data/crg/handmade_*.crg are ASAM OpenCRG sample files (Apache 2.0, see the
LICENSE and NOTICE beside them).
"""

from pathlib import Path

import numpy as np
import pycrg
import pytest

import tireroad as tr
from tireroad.errors import RoadError

DATA = Path(__file__).parent / "data" / "crg"
STRAIGHT = DATA / "handmade_straight.crg"
CURVED = DATA / "handmade_curved_banked_sloped.crg"


def lrfi_values(path):
    """The data rows of an LRFI file read by hand: 10 characters per value, '*...' = NaN."""
    lines = path.read_text().splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("$$$$")) + 1
    rows = []
    for ln in lines[start:]:
        if not ln.strip():
            continue
        fields = [ln[k:k + 10] for k in range(0, len(ln.rstrip()), 10)]
        rows.append([np.nan if f.strip().startswith("*") else float(f) for f in fields])
    return np.array(rows)


def test_heights_at_grid_nodes_equal_the_file_values():
    road = tr.load_road(STRAIGHT)
    z = lrfi_values(STRAIGHT)
    assert z.shape == (23, 7)
    # header: u from 0 to 22 step 1.0; v from -1.5 to 1.5 step 0.5; straight reference line
    # starting at x = y = 0 with heading 0, so x = u and y = v.
    u = np.arange(23) * 1.0
    v = -1.5 + 0.5 * np.arange(7)
    gx, gy = np.meshgrid(u, v, indexing="ij")
    h = road.height(gx, gy)
    known = np.isfinite(z)
    # the file's *missing* values: u = 7 m at v = -1.5 and +1.5, u = 8 m at v = -1.5
    assert (~known).sum() == 3 and np.isnan(z[7, [0, 6]]).all() and np.isnan(z[8, 0])
    np.testing.assert_allclose(h[known], z[known], atol=1e-6, rtol=0)   # float32 storage
    assert np.isfinite(h).all()                     # missing nodes filled by the default modifiers


def test_file_modifiers_are_applied(tmp_path):
    # z grid 0.01 * k over 4 x 3 nodes; modifiers: scale the grid by 2, then lift by 0.5 m,
    # so a node's height is 2 z + 0.5 (straight reference line at the origin, slope 0)
    z = (np.arange(12.0) * 0.01).reshape(4, 3)
    pycrg.write(tmp_path / "mods.crg", z, 1.0, [-1.0, 0.0, 1.0],
                mods={"scale_z_grid": 2.0, "refline_offset_z": 0.5})
    road = tr.load_road(tmp_path / "mods.crg")
    u = np.array([0.0, 1.0, 2.0, 3.0, 3.0])
    j = np.array([0, 1, 2, 0, 2])
    np.testing.assert_allclose(road.height(u, j - 1.0), 2 * z[u.astype(int), j] + 0.5, atol=1e-6)


def test_default_modifiers_put_the_reference_point_at_zero(tmp_path):
    # Without a modifier section OpenCRG's defaults move the reference line start
    # (u = 0, v = 0) to z = 0. With v nodes at -0.6, -0.2, 0.2, 0.6 the height at v = 0 is
    # the mean of the two middle nodes of the first cross section, so every height
    # is shifted by minus that mean.
    z = np.array([[0.01, 0.02, 0.04, 0.05], [0.0, 0.01, 0.03, 0.02], [0.02, 0.0, 0.01, 0.0]])
    pycrg.write(tmp_path / "dflt.crg", z, 1.0, [-0.6, -0.2, 0.2, 0.6])
    road = tr.load_road(tmp_path / "dflt.crg")
    gx, gy = np.meshgrid([0.0, 1.0, 2.0], [-0.6, -0.2, 0.2, 0.6], indexing="ij")
    np.testing.assert_allclose(road.height(gx, gy), z - 0.5 * (0.02 + 0.04), atol=1e-6)


@pytest.mark.parametrize("fmt", ["LRFI", "LDFI", "KRBI", "KDBI"])
def test_text_and_binary_formats_give_the_same_heights(tmp_path, fmt):
    # millimetre-step heights (exact in every format's precision); 6 x 4 nodes, du 0.5
    rng = np.random.default_rng(2)
    z = rng.integers(-20, 20, (6, 4)) * 1e-3
    # mods={}: an empty modifier section, so the data stay exactly as stored
    pycrg.write(tmp_path / f"g_{fmt}.crg", z, 0.5, [-0.6, -0.2, 0.2, 0.6], fmt=fmt, mods={})
    road = tr.load_road(tmp_path / f"g_{fmt}.crg")
    assert road.describe()["data_format"] == fmt
    gx, gy = np.meshgrid(0.5 * np.arange(6), [-0.6, -0.2, 0.2, 0.6], indexing="ij")
    np.testing.assert_allclose(road.height(gx, gy), z, atol=1e-7)
    # between nodes: bilinear, e.g. the centre of cell (0, 0) is the mean of its corners
    c = road.height([0.25], [-0.4])[0]
    assert c == pytest.approx(z[:2, :2].mean(), abs=1e-7)


def test_inclined_plane_with_heading_heights_and_normals(tmp_path):
    # A flat grid on a reference line starting at (3, 4) with heading phi = 0.5 rad,
    # slope 0.05 along u and banking 0.02 across (left higher); mods={} keeps it in place.
    # By hand: x = 3 + u cos(phi) - v sin(phi), y = 4 + u sin(phi) + v cos(phi),
    # z = 0.05 u + 0.02 v; grad z = 0.05 t + 0.02 n, t = (cos, sin), n = (-sin, cos);
    # normal = (-grad, 1)/|.|
    phi, slope, bank = 0.5, 0.05, 0.02
    pycrg.write(tmp_path / "plane.crg", np.zeros((11, 5)), 0.5, np.linspace(-1, 1, 5),
                phi=phi, x0=3.0, y0=4.0, slope=slope, banking=bank, mods={}, fmt="KRBI")
    road = tr.load_road(tmp_path / "plane.crg")
    rng = np.random.default_rng(4)
    u, v = rng.uniform(0.1, 4.9, 50), rng.uniform(-0.9, 0.9, 50)
    c, s = np.cos(phi), np.sin(phi)
    x, y = 3 + u * c - v * s, 4 + u * s + v * c
    np.testing.assert_allclose(road.height(x, y), slope * u + bank * v, atol=1e-6)
    g = slope * np.array([c, s]) + bank * np.array([-s, c])
    n = np.array([-g[0], -g[1], 1.0]) / np.sqrt(1 + g @ g)
    np.testing.assert_allclose(road.normal(x, y), np.tile(n, (50, 1)), atol=1e-6)
    np.testing.assert_allclose(road.mu(x, y), 1.0)


def test_curved_fixture_normals_match_height_differences():
    # Consistency on a curved, banked, sloped line: the normal from OpenCRG's (u, v)
    # differences equals the one from x-y differences of the height at cell centres.
    road = tr.load_road(CURVED)
    ds = pycrg.DataSet.open(CURVED)
    cp = ds.create_contact_point()
    uu, vv = np.meshgrid(np.arange(1, 21) + 0.5, [-1.125, -0.375, 0.375, 1.125], indexing="ij")
    x, y = cp.uv_to_xy_many(uu.ravel(), vv.ravel())
    h = 1e-5
    gx = (road.height(x + h, y) - road.height(x - h, y)) / (2 * h)
    gy = (road.height(x, y + h) - road.height(x, y - h)) / (2 * h)
    n = np.column_stack([-gx, -gy, np.ones_like(gx)])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    np.testing.assert_allclose(road.normal(x, y), n, atol=2e-3)


def test_extent_and_describe():
    road = tr.load_road(STRAIGHT)
    assert road.kind == "OpenCRG"
    # straight line u 0..22 at y = 0, v -1.5..1.5
    np.testing.assert_allclose(road.bounds, (0.0, 22.0, -1.5, 1.5), atol=1e-9)
    d = road.describe()
    assert d["data_format"] == "LRFI" and d["u_range_m"] == [0.0, 22.0]
    assert d["v_range_m"] == [-1.5, 1.5] and d["units"].startswith("m")


def test_off_the_crg_is_nan():
    road = tr.load_road(STRAIGHT)
    x = np.array([-0.5, 22.5, 10.0, 10.0, np.nan, 10.0])
    y = np.array([0.0, 0.0, 1.6, -1.6, 0.0, 1.4])
    q = road.query(x, y)
    np.testing.assert_array_equal(q.inside, [False] * 5 + [True])
    assert np.isnan(q.z[:5]).all() and np.isfinite(q.z[5])
    np.testing.assert_array_equal(q.mu, [0, 0, 0, 0, 0, 1.0])
    np.testing.assert_array_equal(q.normal[:5], np.tile([0, 0, 1.0], (5, 1)))


def test_visual_mesh_covers_the_grid():
    road = tr.load_road(STRAIGHT)
    mesh = road.visual_mesh(spacing=1.0)
    # 23 x 7 nodes -> 22 x 6 cells, two triangles each
    assert len(mesh.faces) == 2 * 22 * 6
    np.testing.assert_allclose(mesh.bounds[:, :2], [[0, -1.5], [22, 1.5]], atol=1e-9)


def test_file_pycrg_rejects_passes_its_reason(tmp_path):
    bad = tmp_path / "bad.crg"
    bad.write_text("hello, not a crg file\n")
    with pytest.raises(RoadError) as err:
        tr.load_road(bad)
    msg = str(err.value)
    assert "bad.crg" in msg and "pycrg rejects the file" in msg
    assert "no data section" in msg                  # OpenCRG's own words


def test_crg_header_without_data_is_rejected(tmp_path):
    text = STRAIGHT.read_text().split("$$$$")[0]
    (tmp_path / "nodata.crg").write_text(text)
    with pytest.raises(RoadError, match="pycrg rejects the file: .*"):
        tr.load_road(tmp_path / "nodata.crg")


@pytest.mark.parametrize("zero_width", [
    # every long section at v = 0 (right = left = 0, no increment): v range (0, 0)
    (("LONG_SECTION_V_RIGHT     =-1.50", "LONG_SECTION_V_RIGHT     = 0"),
     ("LONG_SECTION_V_LEFT      = 1.50", "LONG_SECTION_V_LEFT      = 0"),
     ("LONG_SECTION_V_INCREMENT = 0.50", "LONG_SECTION_V_INCREMENT = 0")),
    # no increment: OpenCRG puts all 7 long sections at the right edge, v range (-1.5, -1.5)
    (("LONG_SECTION_V_INCREMENT = 0.50", "LONG_SECTION_V_INCREMENT = 0"),)])
def test_crg_of_zero_width_is_rejected_at_load(tmp_path, zero_width):
    # OpenCRG loads these; on the reference line its heights are finite but the lateral
    # difference dz/dv is 0/0 (both difference points at v = 0), so normals would be NaN
    text = STRAIGHT.read_text()
    for old, new in zero_width:
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "zero_width.crg"
    path.write_text(text)
    with pytest.raises(RoadError) as err:
        tr.load_road(path)
    msg = str(err.value)
    assert "zero_width.crg" in msg and "LONG_SECTION_V_LEFT" in msg
    assert "the v range is (" in msg and "expected v_min < v_max" in msg and "\n" not in msg


# --------------------------------------------------------------------------- channel units
def _with_line(tmp_path, src, old, new, name="units.crg"):
    text = src.read_text()
    assert old in text
    lines = text.splitlines()
    line = next(i for i, ln in enumerate(lines) if old in ln) + 1
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path, line


@pytest.mark.parametrize("src,old,new,key", [
    (STRAIGHT, "D:long section 1,m ", "D:long section 1,mm", "$KD_DEFINITION D:long section 1"),
    (STRAIGHT, "D:long section 4,m ", "D:long section 4,km", "$KD_DEFINITION D:long section 4"),
    (STRAIGHT, "U:reference line u,m,0,1.0", "U:reference line u,km,0,1.0",
     "$KD_DEFINITION U:reference line u"),
    (CURVED, "D:reference line phi,rad", "D:reference line phi,deg",
     "$KD_DEFINITION D:reference line phi"),
    (CURVED, "D:reference line phi,rad", "D:reference line phi,grad",     # C finds "rad" in it
     "$KD_DEFINITION D:reference line phi"),
    (CURVED, "D:reference line slope,m/m", "D:reference line slope,%",
     "$KD_DEFINITION D:reference line slope"),
    (CURVED, "D:long section at v =  0.000,m", "D:long section at v =  0.000,mm",
     "$KD_DEFINITION D:long section at v = 0.000"),
])
def test_channel_units_opencrg_does_not_define_are_refused_with_file_line_and_channel(
        tmp_path, src, old, new, key):
    path, line = _with_line(tmp_path, src, old, new)
    with pytest.raises(RoadError) as exc:
        tr.load_road(path)
    e = exc.value
    assert (e.file, e.line, e.key) == (str(path), line, key)
    unit = new.split(",")[1]
    assert f"has unit {unit!r}; OpenCRG defines it in" in e.message


def test_mm_heights_would_load_1000_times_too_high_without_the_check(tmp_path):
    # What the check prevents: OpenCRG's C library takes "mm" as metres (the unit is only
    # tested to start with "m"), so a file whose heights are written in mm loads unchanged.
    path, _ = _with_line(tmp_path, STRAIGHT, "D:long section 1,m ", "D:long section 1,mm")
    ds = pycrg.DataSet.open(str(path))
    ref = pycrg.DataSet.open(str(STRAIGHT))
    assert np.array_equal(ds.grid().z, ref.grid().z, equal_nan=True)


def test_spec_units_load_and_the_definition_section_is_read_with_its_comments(tmp_path):
    # upper-case channel names, extra blanks and in-line comments are accepted as OpenCRG does
    path, _ = _with_line(tmp_path, STRAIGHT, "D:long section 2,m ", "D:LONG SECTION  2,m ")
    road = tr.load_road(path)
    assert road.height([5.0], [0.0])[0] == pytest.approx(tr.load_road(STRAIGHT).height([5.0], [0.0])[0])
    assert tr.load_road(CURVED).describe()["units"].startswith("m (OpenCRG")


def test_channel_without_unit_is_refused(tmp_path):
    path, line = _with_line(tmp_path, STRAIGHT, "D:long section 3,m ", "D:long section 3 ")
    with pytest.raises(RoadError, match="channel 'long section 3' has no unit") as exc:
        tr.load_road(path)
    assert exc.value.line == line


@pytest.mark.parametrize("value", ["1e-320", "1e-9"])
def test_a_grid_increment_no_scan_has_is_a_located_road_error(tmp_path, value):
    """The fuzzer's mutation REFERENCE_LINE_INCREMENT = 1e-320: OpenCRG reads it (a u range
    of 2.2e-319 m), and the evaluation's cell count overflowed (OverflowError, a traceback)."""
    text = (DATA / "handmade_curved_banked_sloped.crg").read_text(encoding="latin-1")
    assert "REFERENCE_LINE_INCREMENT = 1.0" in text
    path = tmp_path / "tiny_step.crg"
    path.write_text(text.replace("REFERENCE_LINE_INCREMENT = 1.0", f"REFERENCE_LINE_INCREMENT = {value}"),
                    encoding="latin-1")
    with pytest.raises(RoadError, match=r"REFERENCE_LINE_INCREMENT.*grid increment .* m; expected at least 1e-06 m") as exc:
        tr.load_road(path)
    assert str(path) in str(exc.value)
