"""Height queries per second of the analytic roads: a 2D road, a 3D spline road, grid roads.

Called by `tireroad.benchmarks.roads` (the roads area of `tireroad bench`); runnable on
its own: ``python -m tireroad.benchmarks.roads_analytic``. Each figure is N points per
call divided by the best time per `Road.height` call (the full query: projection, height,
normal, mu), at batch sizes 4, 1 000 and 100 000.
"""

from __future__ import annotations


import numpy as np

from tireroad.benchmarks import measure
from tireroad.data import DATA_ROOT
from tireroad.roads import load_road
from tireroad.roads.grid import GridRoad

BATCHES = (4, 1000, 100_000)
ROADS_DIR = DATA_ROOT / "roads"


def _points_2d(n, rng):
    """Points around the shipped cleat (x in 19.5..20.5 m, y in +-1 m)."""
    return rng.uniform(19.5, 20.5, n), rng.uniform(-1.0, 1.0, n)


def _points_circle(n, rng):
    """Points on the banked circle's 8 m wide surface (centre-line radius 30 m)."""
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    rho = rng.uniform(26.5, 33.5, n)
    return rho * np.cos(phi), rho * np.sin(phi)


def _grid(interpolation):
    """A 1001 x 1001 node random surface at 1 cm spacing (10 m x 10 m)."""
    rng = np.random.default_rng(0)
    z = 0.01 * rng.standard_normal((1001, 1001))
    return GridRoad(z, (0.01, 0.01), (0.0, 0.0), 1.0, interpolation)


def _points_grid(n, rng):
    return rng.uniform(0.0, 10.0, n), rng.uniform(0.0, 10.0, n)


def cases():
    """(name, road, point generator, note) of each benchmarked road."""
    return [
        ("2D plank (roads/plank_cleat_10x50.rdf)", load_road(ROADS_DIR / "plank_cleat_10x50.rdf"),
         _points_2d, "analytic profile"),
        ("3D spline (roads/spline_circle_banked.rdf)", load_road(ROADS_DIR / "spline_circle_banked.rdf"),
         _points_circle, "nearest sample (compiled buckets; KD-tree without numba) + Newton projection, points on the road"),
        ("grid bilinear 1001x1001", _grid("bilinear"), _points_grid, "random 1 cm height map"),
        ("grid bicubic 1001x1001", _grid("bicubic"), _points_grid, "scipy NdBSpline (tensor B-spline)"),
    ]


def run(quick: bool = False) -> list[dict]:
    """Rows ``{"case", "value", "unit", "note"}``: height queries per second."""
    rng = np.random.default_rng(1)
    rows = []
    min_time = 0.05 if quick else 0.3
    for name, road, points, note in cases():
        for n in BATCHES:
            x, y = points(n, rng)
            dt = measure(lambda: road.height(x, y), min_time=min_time)
            rows.append({"case": f"height {name}, N={n}", "value": n / dt,
                         "unit": "points/s", "note": f"{note}; {dt * 1e6:.1f} us per call"})
    return rows


if __name__ == "__main__":
    import sys

    for row in run(quick="--quick" in sys.argv):
        print(f"{row['case']:<60} {row['value']:>12.4g} {row['unit']:<9} {row['note']}")
