"""The contact evaluation in one compiled call (`tireroad.contact.fused`, the road's query
inside, `tireroad.roads.compiled`) against each method's own compiled path.

Both run the same kernels on the same arrays, so the patches must be equal to the bit, on
every road type that has a record: rough 1 cm grids with NaN holes and ragged NaN edges,
an OpenCRG road on a curved reference line, meshes, 2D roads (rotated and offset), 3D
spline roads (open, closed, a hairpin whose branches share a search reach), the curved view of a
test drum (bare and at a cleat), with random poses (yaw, camber, overlap 0..60 mm, wheels half off the road).
"""

from pathlib import Path

import numpy as np
import pytest

import tireroad as tr
from tireroad import jit
from tireroad.errors import ContactError, RoadError
from tireroad.contact.fused import fused_patch, method_record
from tireroad.roads import load_road, rough
from tireroad.roads.compiled import kernel_road
from tireroad.roads.grid import GridRoad
from tireroad.roads.mesh import MeshRoad
from tireroad.roads.rdf2d import Flat, Road2D
from tireroad.roads.spline import SplineRoad

ROOT = Path(__file__).resolve().parents[1]
METHODS = ("one_point", "equivalent_volume", "enveloping")
FIELDS = ("point", "normal", "penetration", "in_contact", "mu", "on_road", "effective_height", "forward_slope",
          "camber_slope", "volume", "clamped")

pytestmark = pytest.mark.skipif(not jit.ENABLED, reason="the fused path is compiled only (TIREROAD_JIT=0)")


@pytest.fixture(scope="module")
def roads(tmp_path_factory):
    setts = rough.cobblestone(length=3.0, width=2.0, seed=7, edge_nan=0.08, hole_fraction=0.02)
    crg = rough.write_crg(tmp_path_factory.mktemp("fused") / "setts.crg", setts, curvature=0.05)
    return {"cobblestone grid, NaN holes and edges": rough.as_grid_road(setts),
            "cobblestone CRG, curved": load_road(crg),
            "cobblestone mesh, curved": MeshRoad(*rough.surface_mesh(setts, curvature=0.05)),
            "ISO 8608 class E grid": rough.as_grid_road(rough.iso8608("E", length=3.0, width=2.0, seed=3)),
            "flat 2D road": load_road(ROOT / "roads/flat.rdf"),
            "flat 2D road, turned and lifted": Road2D(Flat(), offset=0.05, rotation=0.3, mu_road=0.9),
            "2D plank (cleat)": load_road(ROOT / "roads/plank_cleat_10x50.rdf"),
            "2D pothole": load_road(ROOT / "roads/pothole_2d.rdf"),
            "2D stochastic uneven": load_road(ROOT / "roads/stochastic_uneven_class_d.rdf"),
            "3D spline S curve": load_road(ROOT / "roads/spline_s_curve.rdf"),
            "3D spline banked circle (closed)": load_road(ROOT / "roads/spline_circle_banked.rdf"),
            "3D spline hairpin": hairpin(),
            "test drum's view, a cleat at the top": drum_view(ROOT / "roads/drum_cleat.rdf", 0.02),
            "bare test drum's view": drum_view(ROOT / "roads/drum.rdf", 0.5)}


def drum_view(path, after_lead):
    """The curved view of a test drum (what the rig's wheel queries) with its top
    ``after_lead`` m past the first cleat's leading edge."""
    drum = load_road(path)
    return drum.view(drum.x_center + drum.radius * drum.start_angle + after_lead)


def hairpin():
    """An open 3D spline road: straight, a 180-degree bend of radius 4 m, straight back 8 m
    apart (two branches within one search reach), climbing 1 m, banked."""
    a = np.linspace(-np.pi / 2, np.pi / 2, 9)
    xy = np.vstack([np.column_stack([np.linspace(-20, -2, 10), np.full(10, -4.0)]),
                    np.column_stack([4 * np.cos(a), 4 * np.sin(a)]),
                    np.column_stack([np.linspace(-2, -20, 10), np.full(10, 4.0)])])
    n = len(xy)
    pts = np.column_stack([xy, np.linspace(0.0, 1.0, n)])
    return SplineRoad(pts, np.full(n, 6.0), np.radians(np.linspace(-4, 4, n)), np.full(n, 0.9), np.ones(n))


def poses(road, n, seed):
    """Centres (n, 3) and spin axes of wheels over the road and past its edges, 0..60 mm deep."""
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = road.bounds
    if not np.isfinite([x0, x1, y0, y1]).all():         # a 2D road: around its obstacle
        start = getattr(getattr(road, "profile", None), "start", 0.0)
        x0, x1, y0, y1 = start - 1.0, start + 2.0, -2.0, 2.0
    x = rng.uniform(x0 - 0.2, x1 + 0.2, n)
    y = rng.uniform(y0 - 0.2, y1 + 0.2, n)
    q = road.query(x, y)
    ground = np.where(q.inside, q.z, 0.0)
    r0 = 0.3
    z = ground + r0 - rng.uniform(0.0, 0.06, n)
    yaw, camber = rng.uniform(-np.pi, np.pi, n), np.radians(rng.uniform(-5, 5, n))
    axes = np.column_stack([-np.sin(yaw) * np.cos(camber), np.cos(yaw) * np.cos(camber), np.sin(camber)])
    return np.column_stack([x, y, z]), axes


def test_every_road_of_the_test_has_a_record(roads):
    for name, road in roads.items():
        assert kernel_road(road) is not None, name


@pytest.mark.parametrize("method", METHODS)
def test_the_fused_patch_is_the_methods_patch_to_the_bit(roads, tire, method):
    m = tr.make_contact(method, tire)
    record = method_record(m)
    assert record is not None
    touching = 0
    for name, road in roads.items():
        c, s = poses(road, 200, seed=len(name))
        for k in range(0, len(c), 4):            # four wheels a call, as a step
            got = m.evaluate(road, c[k:k + 4], s[k:k + 4])            # fused: the road has a record
            ref = m._evaluate_compiled(road, c[k:k + 4], s[k:k + 4])  # the staged kernels
            for f in FIELDS:
                np.testing.assert_array_equal(getattr(got, f), getattr(ref, f), err_msg=f"{name}: {f}")
            touching += int(ref.in_contact.sum())
    assert touching > 300            # the poses are not all in the air


def test_the_crg_search_history_is_the_roads_own(roads, tire):
    """OpenCRG's x-y to u-v search starts from its history: the fused call updates the road's
    own, so fused and Python queries can alternate and agree."""
    road = roads["cobblestone CRG, curved"]
    m = tr.make_contact("one_point", tire)
    rec, record = kernel_road(road), method_record(m)
    c, s = poses(road, 40, seed=11)
    for k in range(0, 40, 4):
        a = fused_patch(rec, record, c[k:k + 4], s[k:k + 4])
        b = m._evaluate_compiled(road, c[k:k + 4], s[k:k + 4])
        np.testing.assert_array_equal(a.penetration, b.penetration)
    assert rec.hist_state is road.tables.hist_state


def test_inputs_the_method_refuses_fall_back_to_its_error(roads, tire):
    m = tr.make_contact("enveloping", tire)
    rec, record = kernel_road(roads["flat 2D road"]), method_record(m)
    c = np.array([[0.0, 0.0, 0.28], [np.nan, 0.0, 0.28]])
    s = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    assert fused_patch(rec, record, c, s) is None
    with pytest.raises(ContactError):
        m.evaluate(roads["flat 2D road"], c, s)
    s0 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    assert fused_patch(rec, record, np.array([[0.0, 0.0, 0.28], [1.0, 0.0, 0.28]]), s0) is None


def test_roads_and_methods_without_a_record_say_so(tmp_path, tire):
    """A grid with spline interpolation, a one-point follower with more than one plane
    iteration: None (the Python path runs)."""
    bicubic = GridRoad(np.random.default_rng(1).normal(0.0, 0.01, (20, 10)), (0.1, 0.1), interpolation="bicubic")
    assert kernel_road(bicubic) is None
    with pytest.raises(RoadError, match="interpolation 'spline'; expected 'bilinear' or 'bicubic'"):
        GridRoad(np.zeros((20, 10)), (0.1, 0.1), interpolation="spline")
    assert method_record(tr.make_contact("one_point", tire, iterations=2)) is None
