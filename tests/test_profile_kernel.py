"""The compiled 2D road profiles (`tireroad.roads.profile_kernel`) against each profile's numpy `evaluate`.

Every Profile subclass, with parameters as Adams files give them (the shipped roads/*.rdf,
mm and m units, bevels, rounded edges, directions, friction factors, rotations), at
>= 1e4 random points plus the points exactly on each obstacle's edges, kinks and nodes
(and one ulp either side), inside and outside the obstacle. The kernel runs the same
operations as `evaluate` in the same order, so the answers agree to round-off (1e-12).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tireroad as tr
from tireroad import jit
from tireroad.roads import rdf2d
from tireroad.roads.profile_kernel import profile_values_kernel
from tireroad.roads.stochastic import StochasticUneven

ROOT = Path(__file__).resolve().parents[1]
RTOL, ATOL = 1e-12, 1e-12
N_RANDOM = 10_000

PLANK_MM = " HEIGHT = 20.0\n START = 1000.0\n LENGTH = 100.0\n"
SWEEP_M = (" START = 2.0\n END = 12.0\n AMPLITUDE_AT_START = 0.010\n AMPLITUDE_AT_END = 0.030\n"
           " WAVE_LENGTH_AT_START = 2.0\n WAVE_LENGTH_AT_END = 0.5\n")
POLY_M = " TRACK_WIDTH = 1.5\n(XZ_DATA)\n{ x z_left z_right }\n 0 0 0\n 10 0.05 0\n 10.5 0.05 0.1\n 20 -0.02 0.1\n"

# (case name, shipped file or (ROAD_TYPE, [PARAMETERS] body, length unit))
CASES = [
    ("flat.rdf", "flat.rdf"),
    ("plank_cleat_10x50.rdf", "plank_cleat_10x50.rdf"),
    ("pothole_2d.rdf", "pothole_2d.rdf"),
    ("sine.rdf", "sine.rdf"),
    ("poly_line.rdf", "poly_line.rdf"),
    ("stochastic_uneven_class_d.rdf", "stochastic_uneven_class_d.rdf"),
    ("plank 45° bevel, mu factor", ("plank", PLANK_MM + " BEVEL_EDGE_LENGTH = 5.0\n MU = 0.9\n"
                                    " MU_FACTOR_CLEAT = 0.5\n", "mm")),
    ("plank rounded, 30° direction", ("plank", PLANK_MM + " BEVEL_EDGE_LENGTH = 8.0\n EDGE_ROUNDED = 1\n"
                                      " DIRECTION = 30.0\n ROTATION_ANGLE_XY_PLANE = 20.0\n", "mm")),
    ("plank negative bevel = rounded, m", ("plank", " HEIGHT = 0.05\n START = 3.0\n LENGTH = 0.1\n"
                                           " BEVEL_EDGE_LENGTH = -0.05\n MU_PLANK = 0.7\n", "meter")),
    ("groove (negative height), bevel", ("plank", " HEIGHT = -20.0\n START = 1000.0\n LENGTH = 100.0\n"
                                         " BEVEL_EDGE_LENGTH = 10.0\n DIRECTION = -15.0\n", "mm")),
    ("plank, binary-exact edges", ("plank", " HEIGHT = 0.03125\n START = 2.0\n LENGTH = 0.125\n"
                                   " BEVEL_EDGE_LENGTH = 0.015625\n MU_FACTOR_CLEAT = 0.8\n", "meter")),
    ("plank rounded, binary-exact edges", ("plank", " HEIGHT = 0.03125\n START = 2.0\n LENGTH = 0.125\n"
                                           " BEVEL_EDGE_LENGTH = -0.015625\n", "meter")),
    ("pot hole, binary-exact edges", ("pot_hole", " DEPTH = 0.0625\n START = 4.0\n LENGTH = 0.5\n", "meter")),
    ("pot hole, -40° direction", ("pot_hole", " DEPTH = 100.0\n START = 2000.0\n LENGTH = 600.0\n"
                                  " DIRECTION = -40.0\n OFFSET = 12.0\n", "mm")),
    ("bump (negative depth)", ("pot_hole", " DEPTH = -0.03\n START = 1.0\n LENGTH = 0.2\n", "meter")),
    ("ramp up, rotated 180°", ("ramp", " HEIGHT = 50.0\n START = 1000.0\n SLOPE = 0.5\n"
                               " ROTATION_ANGLE_XY_PLANE = 180.0\n", "mm")),
    ("ramp down, 20° direction", ("ramp", " HEIGHT = -0.08\n START = 2.0\n SLOPE = 2.0\n"
                                  " DIRECTION = 20.0\n", "meter")),
    ("roof, rotated 90°", ("roof", " HEIGHT = 40.0\n START = 0.0\n LENGTH = 200.0\n"
                           " ROTATION_ANGLE_XY_PLANE = 90.0\n OFFSET = 5.0\n", "mm")),
    ("roof dip, 10° direction", ("roof", " HEIGHT = -0.02\n START = 5.0\n LENGTH = 1.0\n"
                                 " DIRECTION = 10.0\n", "meter")),
    ("sine, endless", ("sine", " AMPLITUDE = 0.02\n WAVE_LENGTH = 1.3\n", "meter")),
    ("sine, ends mid-wave, direction", ("sine", " AMPLITUDE = 15.0\n WAVE_LENGTH = 700.0\n"
                                        " START = 500.0\n LENGTH = 2450.0\n DIRECTION = 25.0\n", "mm")),
    ("sine sweep linear", ("sine_sweep", SWEEP_M + " SWEEP_TYPE = 0\n", "meter")),
    ("sine sweep constant factor", ("sine_sweep", SWEEP_M + " SWEEP_TYPE = 'constant_factor'\n"
                                    " DIRECTION = 12.0\n", "meter")),
    ("sine sweep, one wave length (mm)", ("sine_sweep", " START = 1000.0\n END = 4000.0\n"
                                          " AMPLITUDE_AT_START = 10.0\n AMPLITUDE_AT_END = 5.0\n"
                                          " WAVE_LENGTH_AT_START = 500.0\n WAVE_LENGTH_AT_END = 500.0\n"
                                          " SWEEP_TYPE = 1\n", "mm")),
    ("poly line, tracks apart", ("poly_line", POLY_M, "meter")),
    ("stochastic, no fade (steps at the ends)", ("stochastic_uneven", " INTENSITY = 256.0\n START = 5000.0\n"
                                                 " LENGTH = 3000.0\n SAMPLE_INTERVAL = 10.0\n FADE_LENGTH = 0.0\n"
                                                 " CORRELATION_RELATION = 0.2\n SEED = 11\n", "mm")),
]


def load(case, tmp_path_factory):
    if isinstance(case, str):
        return tr.load_road(ROOT / "roads" / case)
    road_type, params, length = case
    path = tmp_path_factory.mktemp("rdf") / "road.rdf"
    path.write_text(f"[UNITS]\n LENGTH = '{length}'\n FORCE = 'newton'\n ANGLE = 'degree'\n MASS = 'kg'\n"
                    f" TIME = 'sec'\n[MODEL]\n METHOD = '2D'\n ROAD_TYPE = '{road_type}'\n"
                    f"[PARAMETERS]\n{params}")
    return tr.load_road(path)


@pytest.fixture(scope="module")
def roads(tmp_path_factory):
    return {name: load(case, tmp_path_factory) for name, case in CASES}


def edges(profile) -> tuple[np.ndarray, float]:
    """Profile coordinates xi (m) of the edges, kinks and nodes of a profile, and its tan(direction)."""
    tan_dir = getattr(profile, "tan_dir", 0.0)
    if isinstance(profile, rdf2d.Plank):
        s, b, L = profile.start, profile.edge, profile.length
        return np.array([s, s + b, s + L - b, s + L]), tan_dir
    if isinstance(profile, (rdf2d.PotHole, rdf2d.Roof)):
        s, L = profile.start, profile.length
        return np.array([s, s + 0.5 * L, s + L]), tan_dir
    if isinstance(profile, rdf2d.Ramp):
        return np.array([profile.start, profile.start + abs(profile.height) / profile.slope]), tan_dir
    if isinstance(profile, rdf2d.Sine):
        end = profile.start + (profile.length if math.isfinite(profile.length) else 10 * profile.wave_length)
        return np.array([profile.start, end]), tan_dir
    if isinstance(profile, rdf2d.SineSweep):
        return np.array([profile.start, profile.end]), tan_dir
    if isinstance(profile, StochasticUneven):
        x = profile.x
        return np.concatenate([x[:3], x[len(x) // 2:len(x) // 2 + 3], x[-3:]]), 0.0
    if isinstance(profile, rdf2d.PolyLine):
        return profile.x, 0.0
    return np.array([-1.0, 1.0]), 0.0


def sample_points(profile, seed):
    """>= 1e4 random road-frame points over and around the obstacle, plus every edge exactly,
    one ulp either side, and along the sheared edge lines."""
    rng = np.random.default_rng(seed)
    e, tan_dir = edges(profile)
    span = max(e[-1] - e[0], 0.5)
    track = getattr(profile, "track", 1.6)
    xr = rng.uniform(e[0] - 0.3 * span, e[-1] + 0.3 * span, N_RANDOM)
    yr = rng.uniform(-0.8 * track, 0.8 * track, N_RANDOM)
    on_edge = np.concatenate([e, np.nextafter(e, -np.inf), np.nextafter(e, np.inf)])
    ys = rng.uniform(-1.5, 1.5, (len(e), 20))
    sheared = (e[:, None] - ys * tan_dir).ravel()              # xi = edge up to round-off
    near = (e[:, None] + rng.normal(0.0, 1e-4 * span, (len(e), 20))).ravel()
    xr = np.concatenate([xr, on_edge, sheared, near, e])
    yr = np.concatenate([yr, np.zeros(len(on_edge)), ys.ravel(), rng.uniform(-1, 1, near.size),
                         np.full(len(e), 0.5 * track)])       # the last: on the left track line
    return xr, yr


def kernel_values(profile, xr, yr):
    kind, params = profile.kernel_params()
    out = [np.full(len(xr), np.nan) for _ in range(4)]
    profile_values_kernel(kind, params, xr, yr, *out)
    return out


@pytest.mark.parametrize("name", [c[0] for c in CASES])
def test_kernel_equals_evaluate(roads, name):
    profile = roads[name].profile
    xr, yr = sample_points(profile, seed=len(name))
    assert len(xr) >= 1e4
    ref = profile.evaluate(xr, yr)
    got = kernel_values(profile, xr, yr)
    for field, a in zip(("z", "dz_dxr", "dz_dyr", "mu_factor"), got):
        b = np.broadcast_to(np.asarray(getattr(ref, field), dtype=float), a.shape)
        assert np.isfinite(a).all(), field                     # every output element written
        np.testing.assert_allclose(a, b, rtol=RTOL, atol=ATOL, err_msg=f"{name}: {field}")
    z = got[0]
    if not isinstance(profile, rdf2d.Flat) and math.isfinite(getattr(profile, "length", 0.0)):
        assert 0.02 < np.mean(z != 0.0) < 0.98, name           # the sample is on and off the obstacle
    scale = max(np.max(np.abs(z)), 1e-12)
    assert scale < 0.2, name                                   # heights in m, not mm


def test_every_profile_class_is_compiled_and_tested(roads):
    def subclasses(cls):
        return {cls} | {s for c in cls.__subclasses__() for s in subclasses(c)}
    tested = {type(r.profile) for r in roads.values()}
    assert subclasses(rdf2d.Profile) - {rdf2d.Profile} == tested
    kinds = {r.profile.kernel_params()[0] for r in roads.values()}
    assert kinds == set(range(8))
    assert rdf2d.Profile().kernel_params() is None
    for r in roads.values():
        kind, params = r.profile.kernel_params()
        assert isinstance(kind, int) and params.dtype == np.float64 and params.ndim == 1
        assert params.flags.c_contiguous


def test_edges_exactly(roads):
    # hand-derived values at the obstacle edges (independent of both implementations)
    p = roads["plank 45° bevel, mu factor"].profile           # 20 mm high, 1.0 .. 1.1 m, 5 mm bevels
    xr = np.array([0.999, 1.0, 1.0025, 1.006, 1.05, 1.0975, 1.1001, 1.2])
    z, dzx, dzy, mu = kernel_values(p, xr, np.zeros_like(xr))
    np.testing.assert_allclose(z, [0, 0.015, 0.0175, 0.02, 0.02, 0.0175, 0, 0], atol=1e-15)
    np.testing.assert_array_equal(dzx, [0, 1, 1, 0, 0, -1, 0, 0])
    np.testing.assert_array_equal(mu, [1, 0.5, 0.5, 0.5, 0.5, 0.5, 1, 1])
    r = roads["plank negative bevel = rounded, m"].profile    # 50 mm high, quarter circles r = 50 mm
    z, dzx, _, _ = kernel_values(r, np.array([3.0 + 0.05 * (1 - math.sqrt(0.5)), 3.05]), np.zeros(2))
    np.testing.assert_allclose(z, [0.05 * math.sqrt(0.5), 0.05], atol=1e-15)
    np.testing.assert_allclose(dzx, [1.0, 0.0], atol=1e-12)


@jit.kernel
def _called_from_a_kernel(kind, params, xr, yr):
    """A caller's kernel: preallocates and calls the profile kernel (as the fused step does)."""
    n = xr.shape[0]
    z, dzx, dzy, muf = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    profile_values_kernel(kind, params, xr, yr, z, dzx, dzy, muf)
    return z, dzx, dzy, muf


def test_callable_from_another_kernel(roads):
    p = roads["plank rounded, 30° direction"].profile
    xr, yr = sample_points(p, 3)
    ref = p.evaluate(xr, yr)
    out = _called_from_a_kernel(*p.kernel_params(), xr, yr)
    for a, field in zip(out, ("z", "dz_dxr", "dz_dyr", "mu_factor")):
        np.testing.assert_allclose(a, getattr(ref, field), rtol=RTOL, atol=ATOL)


def test_unknown_kind_is_an_error():
    out = [np.empty(1) for _ in range(4)]
    with pytest.raises(ValueError, match="kind"):
        profile_values_kernel(99, np.zeros(1), np.zeros(1), np.zeros(1), *out)


@pytest.mark.parametrize("name", [c[0] for c in CASES])
def test_road_query_compiled_equals_numpy(roads, name, monkeypatch):
    road = roads[name]
    xr, yr = sample_points(road.profile, seed=7)
    c, s = math.cos(road.rotation), math.sin(road.rotation)
    x, y = c * xr - s * yr, s * xr + c * yr                   # world points of the road-frame sample
    x[:2], y[2] = np.nan, np.inf
    a = road.query(x, y)
    with monkeypatch.context() as m:
        m.setattr(jit, "ENABLED", False)
        b = road.query(x, y)
    for field in ("z", "normal", "mu", "inside"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=RTOL, atol=ATOL,
                                   err_msg=f"{name}: {field}")
    assert not a.inside[:3].any() and a.inside[3:].all()
    assert np.all(a.normal[3:, 2] > 0) and np.allclose(np.linalg.norm(a.normal, axis=1), 1.0)


def test_the_kernel_as_plain_python(roads):
    # TIREROAD_JIT=0: profile_values_kernel is plain Python (numba not imported) and gives the same values
    code = ("import sys, numpy as np\n"
            "from tireroad import jit\n"
            "assert not jit.ENABLED\n"
            "import tireroad as tr\n"
            "from tireroad.roads.profile_kernel import profile_values_kernel\n"
            "assert not hasattr(profile_values_kernel, 'py_func')\n"
            "road = tr.load_road(sys.argv[1])\n"
            "kind, params = road.profile.kernel_params()\n"
            "x, y = np.array([0.999, 1.0, 1.0025, 1.05, 1.0975, 1.1]), np.linspace(-0.01, 0.01, 6)\n"
            "out = [np.empty(6) for _ in range(4)]\n"
            "profile_values_kernel(kind, params, x, y, *out)\n"
            "np.savetxt(sys.stdout, np.array(out))\n")
    path = Path(roads["plank rounded, 30° direction"].path)
    run = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True,
                         timeout=120, env={**os.environ, "TIREROAD_JIT": "0"})
    assert run.returncode == 0, run.stderr[-3000:]
    got = np.loadtxt(run.stdout.splitlines())
    p = roads["plank rounded, 30° direction"].profile
    ref = p.evaluate(np.array([0.999, 1.0, 1.0025, 1.05, 1.0975, 1.1]), np.linspace(-0.01, 0.01, 6))
    want = np.array([ref.z, ref.dz_dxr, ref.dz_dyr, ref.mu_factor])
    np.testing.assert_allclose(got, want, rtol=1e-15, atol=0)   # savetxt keeps 18 digits
    assert np.ptp(got[0]) > 0.005                                # the points reach the plank
