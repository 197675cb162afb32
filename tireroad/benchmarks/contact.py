"""Contact evaluation speed: one call for 4 wheels, per method, on 2D, CRG, grid and mesh roads.

Goal (issue 4): a 4-wheel evaluation costs at most 50 µs for the one-point follower
and at most 200 µs for equivalent volume and enveloping, default resolution, on
this machine. Each row also reports the share of the call spent in road queries
(timed by wrapping the road) and the road samples per wheel.

Roads: ``roads/plank_cleat_10x50.rdf`` (2D), the shipped CRGs
``roads/opencrg/handmade_straight.crg`` and ``handmade_curved_banked_sloped.crg`` (our
compiled OpenCRG evaluation, `tireroad.roads.crg_kernel`), the straight one again
evaluated by pycrg (``evaluator="pycrg"``, the reference), a grid road holding the same
surface as the straight CRG (its heights at the CRG's nodes: same cells, same bilinear
interpolation, in x-y), the 3D spline ``roads/spline_s_curve.rdf`` (its wheels on the
curve's middle) and the 200 000-triangle terrain of `tireroad.benchmarks.roads` built in
memory.

Ratio rows (issue 15's goal: a CRG contact call <= 1.2x the same method's call on a
grid or mesh road), per method: the straight CRG's call over the grid's and over the
mesh's, and the curved CRG's over the grid's, from the best bursts of this run.

The figures are those of the compiled kernels (`tireroad.jit`, numba) when numba is
installed, which the note says; ``TIREROAD_JIT=0 tireroad bench --only contact`` gives
the numpy path's figures for comparison. Compiled, a call on a road with a record (every
road here but the pycrg one) is one kernel with the road's queries inside
(`tireroad.contact.fused`); the share of road queries is measured through a wrapped road,
which has no record, so on the staged path (the same kernels, Python queries between them).

Two figures per row: the value is `tireroad.benchmarks.measure` (mean over long runs, as
every area reports); the note adds the best of many short bursts, the cost of a call
when no other process holds the core. The machine is shared by several sessions, so
the mean can be two to three times the burst figure; the goal is judged on the burst.
"""

from __future__ import annotations

import math
import time

import numpy as np

from tireroad.benchmarks import measure
from tireroad.data import DATA_ROOT
from tireroad.roads.base import Road

ROOT = DATA_ROOT               # the shipped roads/ and vehicles/, checkout or install
TIRE = ROOT / "vehicles/tires/passenger_235_45r17.tir"
GOALS_US = {"one_point": 50.0, "equivalent_volume": 200.0, "enveloping": 200.0}
CRG_RATIO_GOAL = 1.2           # a CRG contact call over the same method's call on a grid or mesh road


class TimedRoad(Road):
    """A road whose `query` time is summed in ``seconds``."""

    def __init__(self, road):
        self.road, self.seconds, self.calls, self.points = road, 0.0, 0, 0

    def query(self, x, y):
        t0 = time.perf_counter()
        q = self.road.query(x, y)
        self.seconds += time.perf_counter() - t0
        self.calls += 1
        self.points += len(x)
        return q


def crg_as_grid(road):
    """A `GridRoad` of a straight, unrotated CRG's surface: its heights at the CRG's nodes."""
    from tireroad.roads.grid import GridRoad

    du, dv = road.increments
    (u0, u1), (v0, v1) = road.u_range, road.v_range
    x = np.linspace(u0, u1, int(round((u1 - u0) / du)) + 1)
    y = np.linspace(v0, v1, int(round((v1 - v0) / dv)) + 1)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    return GridRoad(road.height(gx, gy), (du, dv), origin=(u0, v0))


def bench_roads():
    """(name, road or None, note) for the road kinds."""
    from tireroad.roads import load_road
    from tireroad.roads.crg import CrgRoad

    out = []
    straight = ROOT / "roads/opencrg/handmade_straight.crg"
    for name, make in (("2D plank", lambda: load_road(ROOT / "roads/plank_cleat_10x50.rdf")),
                       ("CRG", lambda: load_road(straight)),
                       ("CRG curved", lambda: load_road(ROOT / "roads/opencrg/handmade_curved_banked_sloped.crg")),
                       ("CRG by pycrg", lambda: CrgRoad(straight, evaluator="pycrg")),
                       ("grid of the CRG", lambda: crg_as_grid(load_road(straight))),
                       ("3D spline S curve", lambda: load_road(ROOT / "roads/spline_s_curve.rdf"))):
        try:
            out.append((name, make(), ""))
        except Exception as exc:            # a road kind not in this build: say so in the row
            out.append((name, None, f"skipped: {exc}"))
    try:
        from tireroad.roads.mesh import MeshRoad
        from tireroad.benchmarks.roads import terrain_mesh
        out.append(("mesh 200k triangles", MeshRoad(*terrain_mesh()), ""))
    except Exception as exc:
        out.append(("mesh 200k triangles", None, f"skipped: {exc}"))
    return out


def wheel_poses(road, radius: float):
    """Four wheel centres (a car's corners, 2.7 m x 1.6 m) over the middle of the road, 15 mm deep."""
    x0, x1, y0, y1 = road.bounds
    xm = 0.5 * (max(x0, -50.0) + min(x1, 50.0))
    ym = 0.5 * (max(y0, -5.0) + min(y1, 5.0))
    xy = np.array([[xm + 1.35, ym + 0.8], [xm + 1.35, ym - 0.8], [xm - 1.35, ym + 0.8], [xm - 1.35, ym - 0.8]])
    z = road.height(xy[:, 0], xy[:, 1])
    centers = np.column_stack([xy, np.nan_to_num(z) + radius - 0.015])
    return centers, np.tile([0.0, 1.0, 0.0], (4, 1))


def best_burst(func, bursts: int = 200, calls: int = 10) -> float:
    """Seconds per call of ``func()``: the fastest of ``bursts`` runs of ``calls`` calls each."""
    best = float("inf")
    for _ in range(bursts):
        t0 = time.perf_counter()
        for _ in range(calls):
            func()
        best = min(best, (time.perf_counter() - t0) / calls)
    return best


def run(quick: bool = False) -> list[dict]:
    from tireroad import jit
    from tireroad.tire.properties import load_tire
    from tireroad.contact import METHODS, make_contact

    tire = load_tire(TIRE)
    min_time = 0.05 if quick else 0.3
    rows = []
    bursts = {}
    for road_name, road, note in bench_roads():
        for method in METHODS:
            case = f"{method}, 4 wheels, {road_name}"
            if road is None:
                rows.append({"case": case, "value": float("nan"), "unit": "us/call", "note": note})
                continue
            contact = make_contact(method, tire)
            centers, axes = wheel_poses(road, tire.unloaded_radius)
            dt = measure(lambda: contact.evaluate(road, centers, axes), min_time=min_time)
            timed = TimedRoad(road)
            n = max(20, int(min_time / max(dt, 1e-6)))
            t0 = time.perf_counter()
            for _ in range(n):
                contact.evaluate(timed, centers, axes)
            total = time.perf_counter() - t0
            goal = GOALS_US[method]
            us = dt * 1e6
            burst = best_burst(lambda: contact.evaluate(road, centers, axes), 50 if quick else 200) * 1e6
            bursts[road_name, method] = burst
            rows.append({"case": case, "value": us, "unit": "us/call",
                         "note": f"best burst {burst:.0f} us, goal <= {goal:g} us "
                                 f"({'met' if burst <= goal else 'NOT met'}); "
                                 f"road queries {timed.seconds / total:.0%} of the call, "
                                 f"{timed.calls // n} queries of {timed.points // n // 4} points/wheel; "
                                 f"{'compiled kernels (numba)' if jit.ENABLED else 'numpy path (no numba)'}"})
    return rows + ratio_rows(bursts, METHODS)


def ratio_rows(bursts: dict, methods) -> list[dict]:
    """Per method, a CRG call over a grid or mesh call (best bursts), against the 1.2x goal."""
    rows = []
    for method in methods:
        for crg, other in (("CRG", "grid of the CRG"), ("CRG", "mesh 200k triangles"),
                           ("CRG curved", "grid of the CRG")):
            a, b = bursts.get((crg, method), math.nan), bursts.get((other, method), math.nan)
            ratio = a / b
            rows.append({"case": f"{method}, 4 wheels: {crg} / {other} call", "value": ratio, "unit": "x",
                         "note": f"{a:.1f} us / {b:.1f} us (best bursts); goal <= {CRG_RATIO_GOAL:g}x "
                                 f"({'met' if ratio <= CRG_RATIO_GOAL else 'NOT met'})"})
    return rows
