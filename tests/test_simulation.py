"""The simulation loop against hand-derived vehicle dynamics (flat road unless said).

Every expected value is derived in the test from the numbers of vehicles/passenger_car.toml and
vehicles/tires/passenger_235_45r17.tir (repeated here, so a changed file fails loudly):
sprung mass 1340 kg, CG 1.08 m behind the front axle, wheelbase 2.70 m, unsprung 40 kg front /
35 kg rear per corner; springs 30/24 kN/m, dampers (bump/rebound) 1600/2800 and 1200/2000 N s/m;
tire R0 0.3217 m, Kz 250 kN/m, CALPHA 91.7 kN/rad, CSLIP 110 kN, UMIN 0.9, WIDTH 0.235 m.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import find_peaks

import tireroad as tr
from tireroad.formats.channels import read_channels
from tireroad.vehicle.driver import make_maneuver
from tireroad.errors import SimulationError
from tireroad.roads.base import Road, RoadQuery
from tireroad.vehicle.simulation import Simulation, channel_layout
from tireroad.vehicle.model import load_vehicle

ROOT = Path(__file__).resolve().parents[1]
G = 9.81


@pytest.fixture(scope="module")
def car():
    v = load_vehicle(ROOT / "vehicles" / "passenger_car.toml")
    # the numbers the derivations below use
    assert (v.chassis.mass, v.chassis.cg_to_front_axle, v.wheelbase) == (1340.0, 1.08, 2.70)
    assert (v.front.unsprung_mass, v.rear.unsprung_mass) == (40.0, 35.0)
    t = v.front.tire
    assert (t.vertical_stiffness, t.calpha, t.cslip, t.umin, t.width) == (250000.0, 91700.0, 110000.0, 0.9, 0.235)
    return v


@pytest.fixture(scope="module")
def flat():
    return tr.load_road(ROOT / "roads" / "flat.rdf")


class Plane(Road):
    """z = grade * x (a constant slope along x), optionally only where x < x_end."""

    kind = "test plane"

    def __init__(self, grade=0.0, x_end=np.inf):
        self.grade, self.x_end = grade, x_end

    def query(self, x, y):
        x = np.asarray(x, float)
        n = np.tile(np.array([-self.grade, 0.0, 1.0]) / math.hypot(1.0, self.grade), (len(x), 1))
        inside = x < self.x_end
        q = RoadQuery(self.grade * x, n, np.ones(len(x)), inside)
        q.z = np.where(inside, q.z, np.nan)
        q.mu = np.where(inside, 1.0, 0.0)
        return q


def simulate(car, road, maneuver, duration, settle=0.5, **kw):
    with Simulation(car, road, maneuver, settle_time=settle, **kw) as sim:
        res = sim.run(duration)
    return res.channels, res


def test_parked_wheel_loads_are_the_static_shares(car, flat):
    ch, _ = simulate(car, flat, "parked", 0.5)
    # front wheel: 1340 g (2.70 - 1.08)/2.70 / 2 + 40 g = 3943.62 + 392.40 = 4336.02 N
    # rear wheel:  1340 g 1.08/2.70 / 2 + 35 g = 2629.08 + 343.35 = 2972.43 N
    expected = {"FL": 4336.02, "FR": 4336.02, "RL": 2972.43, "RR": 2972.43}
    for c, fz in expected.items():
        np.testing.assert_allclose(ch[f"{c}_Fz"], fz, rtol=0.01)
    # settled before t = 0: no drop at the start, the body stays within 0.1 mm
    assert abs(ch["chassis_vz"][0]) < 1e-3
    assert np.ptp(ch["chassis_z"]) < 1e-4


def test_drop_from_50_mm_bounces_at_the_ride_frequency_and_decays(car, flat):
    with Simulation(car, flat, "parked", settle_time=0.5) as sim:
        sim.settle()
        z_eq = sim.mb.chassis_state().position[2]
        sim.lift(0.05)
        ch = sim.run(3.0).channels
    z, t = ch["chassis_z"] - z_eq, ch["time"]
    # ride rates, spring and tire in series: front 30000*250000/280000 = 26785.7 N/m,
    # rear 24000*250000/274000 = 21897.8 N/m; heave: sum K = 2 (26785.7 + 21897.8) = 97367 N/m on
    # the sprung 1340 kg -> wn = sqrt(97367/1340) = 8.524 rad/s (1.357 Hz). Mean damper rates
    # 2 (2200 + 1600) = 7600 N s/m -> zeta = 7600 / (2 sqrt(97367 * 1340)) = 0.333 and the damped
    # frequency 1.357 sqrt(1 - 0.333^2) = 1.280 Hz.
    k_sum = 2 * (30000 * 250000 / 280000 + 24000 * 250000 / 274000)
    wn = math.sqrt(k_sum / 1340.0)
    zeta = 7600.0 / (2 * math.sqrt(k_sum * 1340.0))
    f_pred = wn * math.sqrt(1 - zeta ** 2) / (2 * math.pi)
    troughs, _ = find_peaks(-z)
    peaks, _ = find_peaks(z)
    periods = np.concatenate([np.diff(t[troughs[:3]]), np.diff(t[peaks[:3]])])
    f = 1.0 / periods.mean()
    assert f == pytest.approx(f_pred, rel=0.10)
    amp = np.abs(z[troughs[:3]])
    assert amp[0] > 0.02 and amp[1] < 0.3 * amp[0] and amp[2] < 0.3 * amp[1]   # decays
    assert abs(z[-1]) < 1e-3


def straight_line(car, flat, duration):
    ch, _ = simulate(car, flat, make_maneuver("constant", 72.0, swa_deg=0.0), duration)
    drift = abs(math.degrees(ch["chassis_yaw"][-1] - ch["chassis_yaw"][0]))
    speed_err = np.max(np.abs(ch["chassis_speed"] * 3.6 - 72.0))
    return drift, speed_err


def test_straight_line_short(car, flat):
    drift, speed_err = straight_line(car, flat, 2.0)
    assert drift < 0.02 and speed_err < 0.5


@pytest.mark.slow
def test_straight_line_10_s(car, flat):
    drift, speed_err = straight_line(car, flat, 10.0)
    assert drift < 0.1 and speed_err < 0.5


def test_steady_cornering_matches_the_linear_bicycle_model(car, flat):
    delta = math.radians(0.5)                       # road-wheel angle, steering ratio 15
    ch, _ = simulate(car, flat, make_maneuver("constant", 72.0, swa_deg=math.degrees(delta) * 15.0), 3.0)
    r_sim = ch["chassis_yaw_rate"][-200:].mean()
    v = ch["chassis_speed"][-200:].mean()
    # Linear bicycle model from the same data. Total CG: (1340*1.08 + 2*35*2.70) / 1490 = 1.0981 m
    # behind the front axle, b = 1.6019 m. Axle cornering stiffness 2 * CALPHA = 183400 N/rad.
    # Fiala's linear aligning moment Mz = U Fz W (1 - H) H^3 ~ W CALPHA tan(alpha) / 3 = Fy W / 3
    # acts as a pneumatic trail W/3 = 0.0783 m: each lateral force sits that far aft of its
    # contact point, so the front arm is a' = a - W/3 and the rear arm b' = b + W/3.
    # K_us = m/L (b'/Cf - a'/Cr) = 551.85 * 0.6598 / 183400 = 1.985e-3 rad/(m/s^2).
    m, L = 1490.0, 2.70
    a = (1340 * 1.08 + 2 * 35 * 2.70) / m
    b = L - a
    trail = 0.235 / 3
    a1, b1 = a - trail, b + trail
    c_axle = 2 * 91700.0
    k_us = m / L * (b1 / c_axle - a1 / c_axle)      # understeer gradient, rad per m/s^2
    r_model = v * delta / (L + k_us * v * v)
    assert r_sim == pytest.approx(r_model, rel=0.05)
    assert r_model == pytest.approx(0.0500, abs=0.001)        # 20 m/s: 0.17453 / (2.7 + 0.794)


def test_braking_with_locked_wheels_decelerates_at_mu_g_and_stops_straight(car, flat):
    ch, _ = simulate(car, flat, make_maneuver("braking", 100.0, t_brake=0.3), 4.5)
    t, v = ch["time"], ch["chassis_speed"]
    # locked wheels: kappa = -1 -> U = UMIN = 0.9; Fx = U Fz (1 - U Fz / (4 CSLIP)), with U Fz about
    # 3.3 to 5.2 kN per wheel the bracket is 0.99: deceleration ~ 0.9 * 0.99 * 9.81 = 8.74 m/s^2
    sel = (t > 0.6) & (v > 3.0)
    decel = -np.polyfit(t[sel], v[sel], 1)[0]
    assert decel == pytest.approx(0.9 * G, rel=0.03)
    omega = np.column_stack([ch[f"{c}_omega"][sel] for c in ("FL", "FR", "RL", "RR")])
    assert np.all(np.abs(omega) < 0.5)                         # all four locked
    assert v[-1] < 0.05                                        # stopped (27.8 m/s / 8.7 = 3.2 s)
    assert abs(math.degrees(ch["chassis_yaw"][-1])) < 0.1 and abs(ch["chassis_y"][-1]) < 0.02


def parked_on_slope(car, duration):
    ch, _ = simulate(car, Plane(grade=0.10), "parked", duration, settle=1.0)
    dx = ch["chassis_x"] - ch["chassis_x"][0]
    dz = ch["chassis_z"] - ch["chassis_z"][0]
    # holding force: m g sin(atan 0.1) = 1490 * 9.81 * 0.0995 = 1454 N, shared by the tires
    fx_sum = sum(ch[f"{c}_Fx"][-1] for c in ("FL", "FR", "RL", "RR"))
    return float(np.max(np.hypot(dx, dz))), fx_sum


def test_parked_on_slope_short(car):
    creep, fx_sum = parked_on_slope(car, 2.0)
    assert creep < 0.002
    assert abs(fx_sum) == pytest.approx(1490 * G * math.sin(math.atan(0.1)), rel=0.03)


@pytest.mark.slow
def test_parked_on_slope_10_s_creeps_less_than_1_cm(car):
    creep, _ = parked_on_slope(car, 10.0)
    assert creep < 0.01


def test_same_run_twice_gives_identical_channels(car, flat):
    m = make_maneuver("step_steer", 60.0, swa_deg=40.0, t_start=0.1)
    a, _ = simulate(car, flat, m, 0.6, settle=0.2)
    b, _ = simulate(car, flat, m, 0.6, settle=0.2)
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    assert np.ptp(a["chassis_yaw_rate"]) > 0.05                  # it did steer


def test_wheel_leaving_the_road_is_logged_and_has_no_force(car):
    # road ends at x = 4 m; the CG starts at 0, the front wheels (1.08 m ahead) leave after
    # (4 - 1.08) / 10 m/s = 0.29 s
    ch, res = simulate(car, Plane(x_end=4.0), make_maneuver("constant", 36.0), 0.5, settle=0.3)
    left = [e for e in res.events if e["event"] == "left the road"]
    assert {e["wheel"] for e in left} == {"FL", "FR"}
    t_left = left[0]["t"]
    assert t_left == pytest.approx(0.29, abs=0.02)
    after = ch["time"] > t_left + 0.002
    for c in ("FL", "FR"):
        assert np.all(ch[f"{c}_Fz"][after] == 0.0) and np.all(ch[f"{c}_Fx"][after] == 0.0)
        assert np.all(ch[f"{c}_in_contact"][after] == 0.0)
    assert res.stop_reason is None


def test_step_too_large_for_the_tire_is_refused(car, flat):
    # stiffest mode: wheel spin on the tread spring, sqrt(CSLIP/sigma_x R0^2 / I) =
    # sqrt(1.1e6 * 0.3217^2 / 1.1) = 321.7 rad/s -> dt <= 0.5 / 321.7 = 1.55 ms
    with pytest.raises(SimulationError, match=r"too large.*dt <= 1.55 ms"):
        Simulation(car, flat, "parked", dt=0.004)


def test_on_frame_hook_every_frame_period(car, flat):
    times = []
    with Simulation(car, flat, "parked", settle_time=0.2, on_frame=lambda s: times.append(s.t),
                    fps=10.0, channels=False) as sim:
        sim.run(0.5)
    np.testing.assert_allclose(times, [0.0, 0.1, 0.2, 0.3, 0.4], atol=1.5e-3)


def test_channels_stream_to_csv_and_read_back(car, flat, tmp_path):
    path = tmp_path / "channels.csv"
    with Simulation(car, flat, "parked", settle_time=0.2, channels=path) as sim:
        res = sim.run(0.3)
    names, units = channel_layout()
    data, got_units = read_channels(path)
    assert list(data) == names and [got_units[n] for n in names] == units
    assert len(data["time"]) == 300 and data["time"][1] == pytest.approx(0.001)
    assert data["FL_Fz"][-1] == pytest.approx(4336.02, rel=0.01)
    assert res.path == str(path) and res.channels is None
    # a run killed mid-write leaves a cut-off last line: the reader keeps the whole rows
    text = path.read_text()
    cut = tmp_path / "cut.csv"
    cut.write_text(text[: len(text) - 40])
    d2, _ = read_channels(cut)
    assert len(d2["time"]) == 299


def test_circle_follower_holds_the_radius(car, flat):
    from tireroad.vehicle.driver import make_maneuver as mm
    ch, _ = simulate(car, flat, mm("circle", 40.0, radius=40.0), 3.0, settle=0.2)
    # circle through the origin, centre (0, 40 m); ay = v^2 / R = 11.11^2 / 40 = 3.09 m/s^2
    r = np.hypot(ch["chassis_x"], ch["chassis_y"] - 40.0)
    assert np.all(np.abs(r[-500:] - 40.0) < 0.5)
    assert ch["chassis_ay"][-1] == pytest.approx((40 / 3.6) ** 2 / 40.0, rel=0.05)


@pytest.mark.slow
def test_double_lane_change_follows_the_iso_3888_course(car, flat):
    from tireroad.vehicle.driver import dlc_centerline
    ch, _ = simulate(car, flat, make_maneuver("double_lane_change", 60.0), None)
    err = ch["chassis_y"] - dlc_centerline(ch["chassis_x"], 3.5)
    assert np.abs(err).max() < 0.5           # the ISO lanes are ~1.1-1.3 vehicle widths + 0.25 m


def test_ackermann_and_powertrain_split(car):
    from tireroad.vehicle.driver import Powertrain, ackermann_angles
    # 0.2 rad mean, share 0.5, T/2 = 0.78: tan(d_left) = 2.7 sin 0.2 / (2.7 cos 0.2 - 0.39 sin 0.2)
    d = ackermann_angles(0.2, car)
    assert d[0] == pytest.approx(math.atan2(2.7 * math.sin(0.2), 2.7 * math.cos(0.2) - 0.39 * math.sin(0.2)))
    assert d[0] > 0.2 > d[1] > 0 and d[2] == d[3] == 0.0
    pt = Powertrain(car)
    # front drive, 1000 N m: 500 per front wheel; power cap 110 kW at 100 rad/s -> 1100 N m total
    np.testing.assert_allclose(pt.drive(1000.0, np.full(4, 10.0)), [500, 500, 0, 0])
    np.testing.assert_allclose(pt.drive(3000.0, np.full(4, 100.0)), [550, 550, 0, 0])
    # brakes 70 % front of at most 9000 N m
    np.testing.assert_allclose(pt.brake(20000.0), [3150, 3150, 1350, 1350])


def test_steer_targets_are_ackermann_angles_of_the_steered_joints(car):
    """The loop's steering targets (`steer_targets`) are `ackermann_angles` at the steering
    joints' corners, to the bit, for the front-steered car and an all-wheel-steered one."""
    import dataclasses
    from tireroad.vehicle.driver import ackermann_angles, steer_targets

    four = dataclasses.replace(car, axles=tuple(dataclasses.replace(a, steered=True) for a in car.axles))
    for vehicle, slots in ((car, [0, 1]), (four, [0, 1, 2, 3])):
        targets = steer_targets(vehicle)
        for d in np.linspace(-0.6, 0.6, 25):
            assert targets(float(d)) == ackermann_angles(float(d), vehicle)[slots].tolist()


def test_straight_holds_the_world_line_at_the_lateral_offset(car, flat):
    # start on y = 1.0 m with lateral_offset 1.0: the line is the world line y = 1.0, not 2.0
    with Simulation(car, flat, make_maneuver("straight", 50.0, lateral_offset=1.0), settle_time=0.2,
                    start=(0.0, 1.0, 0.0)) as sim:
        ch = sim.run(1.5).channels
    assert np.all(np.abs(ch["chassis_y"] - 1.0) < 0.01)
