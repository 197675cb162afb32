"""Durability runs over a real-looking cobblestone road: every load bounded by the physics.

The road is generated (`tireroad.roads.rough.cobblestone`: 1 cm grid, 10-15 cm blocks with
rounded edges, 1-3 cm joints 20-60 mm deep, 0.5 mm noise, NaN drop-outs) and written as an
OpenCRG file, so the run goes through the same reader, contact and vehicle as a scan would.
The bounds hold on any road, not only this one:

- no wheel load above 5x the wheel's static share (m g split by the CG position);
- no Fz drop-out: a wheel carrying > 3 kN does not go to 0 and back above 3 kN within 3 ms
  (each such drop-out would be a false full-range cycle in the rainflow count);
- wheel-centre |Mz| below 5 kN m (a passenger-car tire's aligning moment is a few hundred N m).
"""

from pathlib import Path

import numpy as np
import pytest

from tireroad.formats.channels import read_channels
from tireroad.jobs.durability import durability_job
from tireroad.roads import rough
from tireroad.vehicle.model import load_vehicle

ROOT = Path(__file__).resolve().parents[1]
CORNERS = ("FL", "FR", "RL", "RR")


@pytest.fixture(scope="module")
def cobblestone_crg(tmp_path_factory):
    surface = rough.cobblestone(length=9.0, width=3.0, seed=11)
    path = tmp_path_factory.mktemp("cobble") / "cobblestone_9m.crg"
    rough.write_crg(path, surface)
    return path


def dropouts(fz: np.ndarray, dt: float, high: float = 3000.0, window: float = 0.003) -> int:
    """Count the samples where Fz falls from > ``high`` to 0 and is back above ``high``
    within ``window`` s."""
    n = max(1, int(round(window / dt)))
    count = 0
    for i in np.flatnonzero(fz[:-1] > high):
        seg = fz[i + 1:i + 1 + n + 1]
        zero = np.flatnonzero(seg <= 0.0)
        if zero.size and np.any(seg[zero[0]:] > high):
            count += 1
    return count


@pytest.mark.parametrize("method", ["one_point", "equivalent_volume", "enveloping"])
def test_cobblestone_durability_loads_are_bounded(method, cobblestone_crg, tmp_path):
    car = load_vehicle(ROOT / "vehicles" / "passenger_car.toml")
    static = car.static_wheel_loads()                                  # N, FL FR RL RR
    assert static.sum() == pytest.approx(car.total_mass * 9.81, rel=1e-9)   # the reference is m g
    durability_job({"roads": [str(cobblestone_crg)], "speeds_kmh": [30.0], "contact": method,
                    "settle_s": 0.5, "plots": False}, tmp_path)
    run = next(p for p in tmp_path.iterdir() if p.is_dir())
    names = ["time"] + [f"{c}_{q}" for c in CORNERS for q in ("Fz", "Mz")]
    ch = read_channels(run / "channels.csv", names)[0]
    dt = float(np.median(np.diff(ch["time"])))
    assert ch["time"][-1] > 0.5                                        # it drove over the road
    for k, corner in enumerate(CORNERS):
        fz, mz = ch[f"{corner}_Fz"], ch[f"{corner}_Mz"]
        assert np.all(np.isfinite(fz)) and np.all(np.isfinite(mz))
        assert fz.max() < 5.0 * static[k], f"{corner} Fz {fz.max():.0f} N > 5 x static {static[k]:.0f} N"
        assert dropouts(fz, dt) == 0, f"{corner} Fz drops out on the cobblestones"
        assert np.abs(mz).max() < 5000.0, f"{corner} |Mz| {np.abs(mz).max():.0f} N m"


@pytest.fixture(scope="module")
def ragged_crg(tmp_path_factory):
    """The ragged-edge cobblestone of the enveloping drop-out: ``tireroad road make cobblestone
    --length 14 --width 3 -p curvature=0.02 -p hole_fraction=0.01 -p edge_nan=0.1 -p seed=3``."""
    from tireroad.roads.make import make_rough

    return make_rough("cobblestone", tmp_path_factory.mktemp("ragged") / "cob.crg", length=14.0, width=3.0,
                      curvature=0.02, hole_fraction=0.01, edge_nan=0.1, seed=3)


def step_bound(tire, speed: float, dt: float, wheel_speed: float = 1.0) -> float:
    """Largest change of a tire's Fz (N) in one step ``dt`` (s) at ``speed`` (m/s) over a road
    the enveloping cams see: k_z·Δpen + c_z·Δ(pen rate).

    The effective road under the cams rises at most at the cam contour's steepest slope within
    its reach, s (0.33 for the 235/45 R17), so over one step of travel the penetration changes
    by at most (s·v + w)·dt, w (m/s) the wheel centre's vertical speed (1 m/s: a wheel hopping
    5 mm at 30 Hz). The forward slope of the plane, the difference of the two cams over l_s,
    turns by at most 2·s·v·dt / l_s, which changes the penetration rate by v times that.
    """
    from tireroad.contact import make_contact

    m = make_contact("enveloping", tire)
    s = float(abs(m._contour_and_slope(np.array([m.reach]))[1][0]))
    d_pen = (s * speed + wheel_speed) * dt
    d_rate = speed * 2.0 * s * speed * dt / m.l_s
    return tire.vertical_stiffness * d_pen + tire.vertical_damping * d_rate


def test_enveloping_fz_changes_per_step_within_the_physics_at_a_ragged_edge(ragged_crg, tmp_path):
    # The outer wheels run within ~0.1 m of the ragged NaN edge: RL went from 1771 N to 0 in one
    # 1 ms step at t = 0.555 s (a cam holding on to one sample at the end of its reach
    # entered the effective plane with full weight) and took ~10 ms to come back.
    car = load_vehicle(ROOT / "vehicles" / "passenger_car.toml")
    static = car.static_wheel_loads()
    speed = 30.0
    durability_job({"roads": [str(ragged_crg)], "speeds_kmh": [speed], "contact": "enveloping",
                    "start_s": 2.5, "lateral_offset": 0.6, "distance_m": 5.0, "plots": False}, tmp_path)
    run = next(p for p in tmp_path.iterdir() if p.is_dir())
    ch = read_channels(run / "channels.csv", ["time"] + [f"{c}_Fz" for c in CORNERS])[0]
    dt = float(np.median(np.diff(ch["time"])))
    assert ch["time"][-1] > 0.58                           # past the old drop-out
    bound = step_bound(car.tires[2], speed / 3.6, dt)
    assert 900.0 < bound < 1500.0                          # 1.2 kN for this tire at 30 km/h
    for k, corner in enumerate(CORNERS):
        fz = ch[f"{corner}_Fz"]
        jump = np.abs(np.diff(fz))
        i = int(np.argmax(jump))
        assert jump[i] <= bound, (f"{corner} Fz {fz[i]:.0f} -> {fz[i + 1]:.0f} N in one step at "
                                  f"t = {ch['time'][i + 1]:.3f} s, more than {bound:.0f} N")
        unloads = (fz[:-1] > 0.5 * static[k]) & (fz[1:] <= 0.05 * static[k])
        assert not unloads.any(), f"{corner} drops from half its static load to 0 in one step"
