"""The path follower's compiled step (`tireroad.vehicle.driver.follow_kernel`,
`tireroad.roads.path.point_at_kernel`) against the Python methods it replaces.

Two drivers see the same observations, one compiled, one with numba off: every output
(controls, station, lateral error, distance travelled) must be the same to the bit, on an
open curved path (a lane change along it, a lateral offset), on a closed loop driven across
its seam and over several laps, and after jumps that outrun the hint walk."""

import math
from pathlib import Path as FilePath

import numpy as np
import pytest

from tireroad import jit
from tireroad.roads import path as path_module
from tireroad.roads.path import Path
from tireroad.vehicle import driver as driver_module
from tireroad.vehicle.driver import Driver, DriverInput, make_maneuver
from tireroad.vehicle.model import load_vehicle

ROOT = FilePath(__file__).resolve().parent.parent

pytestmark = pytest.mark.skipif(not jit.ENABLED, reason="compares the compiled driver with the Python one")


@pytest.fixture(scope="module")
def car():
    return load_vehicle(ROOT / "vehicles/passenger_car.toml")


def s_curve() -> Path:
    """An open path: 20 m straight, then curves of 40 m radius left and right, 0.5 m samples."""
    s = np.arange(0.0, 160.0, 0.5)
    kappa = np.where(s < 20, 0.0, np.where(s < 80, 1 / 40, -1 / 40))
    heading = np.concatenate([[0.0], np.cumsum(kappa[:-1] * 0.5)])
    return Path(np.cumsum(np.cos(heading)) * 0.5, np.cumsum(np.sin(heading)) * 0.5, name="s curve")


def observations(path: Path, n: int, speed: float, seed: int, jumps=()):
    """A car 1 ms apart along ``path`` at ``speed``, wandering +-0.6 m to the side and +-3 deg in
    yaw; at the steps in ``jumps`` it is put 30 m further on (longer than the hint walk)."""
    rng = np.random.default_rng(seed)
    wander = np.cumsum(rng.normal(0, 0.004, n))
    at, out = path.start + 1.0, []
    for k in range(n):
        at += speed * 1e-3 + (30.0 if k in jumps else 0.0)
        x, y, h = path.pose(at, offset=0.6 * math.tanh(wander[k]))
        out.append(DriverInput(k * 1e-3, x, y, h + math.radians(3.0) * math.sin(k / 300), speed))
    return out


def drive(car, maneuver, path, obs, compiled, monkeypatch):
    with monkeypatch.context() as m:
        if not compiled:
            m.setattr(driver_module.jit, "ENABLED", False)
            m.setattr(path_module.jit, "ENABLED", False)
        d = Driver(maneuver, car, obs[0].x, obs[0].y, obs[0].yaw, path=path)
        rows = []
        for o in obs:
            c = d.control(o, 1e-3)
            rows.append((c.steer, c.drive_torque, c.brake_torque, c.target_speed, d.station, d.lateral_error,
                         d.travelled))
    return np.array(rows)


@pytest.mark.parametrize("case", ["straight offset", "lane change", "circle", "straight with jumps"])
def test_compiled_follower_equals_the_python_one(car, case, monkeypatch):
    if case == "circle":
        maneuver = make_maneuver("circle", 40.0, radius=30.0)
        path = None                                   # the driver lays its circle from the start
        loop = driver_module.circle_path(30.0)
        obs = observations(loop, 12000, 22.0, seed=1)  # 264 m: the loop's seam, laps
    else:
        path = s_curve()
        name, extra = {"straight offset": ("straight", {"lateral_offset": 1.0}),
                       "lane change": ("double_lane_change", {}),
                       "straight with jumps": ("straight", {})}[case]
        maneuver = make_maneuver(name, 60.0, **extra)
        obs = observations(path, 6000, 16.7, seed=2, jumps=(1500, 4000) if "jumps" in case else ())
    fast = drive(car, maneuver, path, obs, True, monkeypatch)
    slow = drive(car, maneuver, path, obs, False, monkeypatch)
    assert np.ptp(fast[:, 0]) > 0.01                 # it steers
    np.testing.assert_array_equal(fast, slow)


def test_point_at_kernel_equals_point_at_on_a_loop_and_past_the_ends():
    loop = driver_module.circle_path(25.0)
    line = s_curve()
    rng = np.random.default_rng(5)
    for p in (loop, line):
        hint = 0
        for at in np.concatenate([rng.uniform(p.start - 50, p.end + 300, 400), np.linspace(p.start, p.end, 300)]):
            x, y, hint = path_module.point_at_kernel(p.x, p.y, p.s, p.closed, hint, float(at))
            assert (x, y) == p.point_at(float(at))
