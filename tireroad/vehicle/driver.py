"""The driver: a speed controller on drive and brake torque, and the steering maneuvers.

Maneuvers (parameters with defaults; angles of the steering wheel unless said otherwise):

=====================  ==========================================================================
constant               constant steering-wheel angle ``swa_deg`` (0: straight, open loop)
step_steer             ISO 7401 step: ramp to ``swa_deg`` at ``rate_deg_s`` from ``t_start``
sine                   ``swa_deg`` sin(2 pi ``freq_hz`` (t - t_start)), ``cycles`` (0: endless)
sine_sweep             sine of amplitude ``swa_deg``, frequency linear from ``f_start_hz`` to
                       ``f_end_hz`` over ``sweep_time`` s from ``t_start``
circle                 ISO 4138 constant radius: follow a left circle of ``radius`` m from the
                       start with the preview driver; speed raised by ``speed_ramp_kmh_s``
                       (0: constant speed)
double_lane_change     ISO 3888-1 course followed with the preview driver (``lane_offset`` m),
                       laid along the road's path from the start
straight               follow the road at constant speed with the preview driver (durability
                       runs): the road's path (reference line, user path) ``lateral_offset`` m
                       to its left; on a road without one the line along the start heading
                       through the world origin (the world line y = ``lateral_offset`` for a
                       start heading 0)
braking                speed held until ``t_brake``, then ``brake_share`` of the maximum brake
                       torque (wheels lock on dry roads), steering wheel held straight
parked                 standing, ``brake_share`` of the maximum brake torque held
=====================  ==========================================================================

A maneuver comes from the command line (name, speed, ``--param key=value``) or from a
small TOML file::

    maneuver = "step_steer"
    speed_kmh = 80
    duration = 6          # s, optional
    swa_deg = 40          # any parameter of the maneuver
"""

from __future__ import annotations

import math
import pathlib
import tomllib
from dataclasses import dataclass, field

import numpy as np

from tireroad import jit
from tireroad.errors import TireRoadError
from tireroad.roads.path import MAX_WALK, Path, line, nearest_kernel, point_at_kernel

KMH = 1.0 / 3.6

# name -> (default speed km/h, default duration s, {parameter: default})
MANEUVERS: dict[str, tuple[float, float | None, dict[str, float]]] = {
    "constant": (80.0, 10.0, {"swa_deg": 0.0}),
    "step_steer": (80.0, 5.0, {"swa_deg": 30.0, "t_start": 1.0, "rate_deg_s": 400.0}),
    "sine": (80.0, 8.0, {"swa_deg": 30.0, "freq_hz": 0.5, "t_start": 1.0, "cycles": 0.0}),
    "sine_sweep": (80.0, None, {"swa_deg": 20.0, "f_start_hz": 0.1, "f_end_hz": 2.0, "t_start": 1.0,
                                "sweep_time": 20.0}),
    "circle": (50.0, 20.0, {"radius": 40.0, "speed_ramp_kmh_s": 0.0, "preview_time": 0.6}),
    "double_lane_change": (80.0, None, {"lane_offset": 3.5, "preview_time": 0.6}),
    "straight": (60.0, 10.0, {"lateral_offset": 0.0, "preview_time": 0.5}),
    "braking": (100.0, 8.0, {"t_brake": 1.0, "brake_share": 1.0}),
    "parked": (0.0, 10.0, {"brake_share": 1.0}),
}

# Speed controller (force per unit mass): a = KP e + KI int(e), Milliken ch. 19 style PI
SPEED_KP = 2.0                  # 1/s
SPEED_KI = 0.5                  # 1/s^2
SPEED_INTEGRAL_LIMIT = 5.0      # m (anti-windup on int(e) dt)
MIN_PREVIEW = 4.0               # m, shortest preview distance of the path follower
STOPPED_SPEED = 0.05            # m/s: below this a braking car counts as stopped

# ISO 3888-1 double lane change: section lengths (m) along the path and the lane of each section.
DLC_SECTIONS = ((15.0, 0.0), (30.0, None), (25.0, 1.0), (25.0, None), (15.0, 0.0), (60.0, 0.0))


class ManeuverError(TireRoadError):
    """A maneuver name, parameter or file is wrong."""


@dataclass
class Maneuver:
    """A maneuver: ``name``, initial/target ``speed`` m/s, ``duration`` s, ``params`` (see module)."""

    name: str
    speed: float
    duration: float
    params: dict = field(default_factory=dict)


def _number(value, what: str, source: str | None, key: str) -> float:
    """``value`` as a finite float, else a `ManeuverError` naming ``source``, ``key`` and ``what``
    was expected (TOML strings, booleans, arrays and tables are not numbers)."""
    if isinstance(value, bool):
        number = None
    else:
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = None
    if number is None:
        raise ManeuverError(f"value {value!r} is not a number; expected {what}", source, key=key)
    if not math.isfinite(number):
        raise ManeuverError(f"value {value!r} is not finite; expected {what}", source, key=key)
    return number


def make_maneuver(name: str, speed_kmh: float | None = None, duration: float | None = None,
                  source: str | None = None, **params) -> Maneuver:
    """Build a `Maneuver` with defaults filled in and parameters checked.

    Parameters
    ----------
    name : str
        One of `MANEUVERS`.
    speed_kmh : float, km/h, optional
    duration : float, s, optional
    source : str, optional
        File the values came from (for error messages).
    **params
        Maneuver parameters (see the module docstring).
    """
    key = str(name).strip().lower().replace("-", "_")
    if key not in MANEUVERS:
        raise ManeuverError(f"unknown maneuver {name!r}; expected one of " + ", ".join(MANEUVERS),
                            source, key="maneuver")
    v_default, d_default, defaults = MANEUVERS[key]
    unknown = set(params) - set(defaults)
    if unknown:
        raise ManeuverError(f"unknown parameter(s) {', '.join(sorted(unknown))} for {key}; expected "
                            + (", ".join(defaults) or "none"), source, key=sorted(unknown)[0])
    values = dict(defaults)
    for k, v in params.items():
        values[k] = _number(v, "a number", source, k)
    speed = v_default if speed_kmh is None else _number(speed_kmh, "a speed of 0 to 400 km/h", source,
                                                          "speed_kmh")
    if not 0.0 <= speed <= 400.0:
        raise ManeuverError(f"speed {speed_kmh!r} km/h; expected 0 to 400 km/h", source, key="speed_kmh")
    if key == "parked" and speed != 0.0:
        raise ManeuverError("a parked vehicle has speed 0", source, key="speed_kmh")
    for k in ("radius", "rate_deg_s", "freq_hz", "sweep_time", "f_start_hz", "f_end_hz"):
        if k in values and values[k] <= 0:
            raise ManeuverError(f"value {values[k]:g} must be > 0", source, key=k)
    for k in ("brake_share",):
        if k in values and not 0.0 <= values[k] <= 1.0:
            raise ManeuverError(f"value {values[k]:g}; expected 0 to 1", source, key=k)
    v = speed * KMH
    if duration is None:
        duration = d_default
        if key == "sine_sweep":
            duration = values["t_start"] + values["sweep_time"] + 1.0
        if key == "double_lane_change":
            course = sum(length for length, _ in DLC_SECTIONS)
            duration = course / max(v, 1.0)
    duration = _number(duration, "a duration > 0 s", source, "duration")
    if not duration > 0:
        raise ManeuverError(f"duration {duration!r} s; expected > 0", source, key="duration")
    return Maneuver(key, v, duration, values)


def load_maneuver(path) -> Maneuver:
    """Read a maneuver TOML file (see the module docstring)."""
    path = pathlib.Path(path)
    if not path.exists():
        raise ManeuverError("maneuver file not found", path)
    if path.is_dir():
        raise ManeuverError("is a directory; expected a maneuver TOML file", path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8", errors="replace"))
    except tomllib.TOMLDecodeError as exc:
        raise ManeuverError(f"not valid TOML: {exc}", path) from None
    if "maneuver" not in data:
        raise ManeuverError("missing key 'maneuver'; expected e.g. maneuver = \"step_steer\"", path)
    data = dict(data)
    name = data.pop("maneuver")
    speed = data.pop("speed_kmh", None)
    duration = data.pop("duration", None)
    return make_maneuver(name, speed, duration, source=str(path), **data)


# ---------------------------------------------------------------------------- paths
def circle_path(radius: float, x0: float = 0.0, y0: float = 0.0, yaw0: float = 0.0) -> Path:
    """Left-hand circle of ``radius`` m through (x0, y0), heading ``yaw0`` there (a loop)."""
    n = max(400, int(2 * math.pi * radius / 0.25))
    th = np.linspace(-math.pi / 2, 3 * math.pi / 2, n + 1)[:-1] + yaw0
    cx, cy = x0 - radius * math.sin(yaw0), y0 + radius * math.cos(yaw0)
    return Path(cx + radius * np.cos(th), cy + radius * np.sin(th), closed=True, name=f"circle R {radius:g} m")


def dlc_centerline(x, offset: float = 3.5):
    """ISO 3888-1 course centreline y(x) (m): sections of `DLC_SECTIONS`, cosine transitions
    (x: distance along the path from the start, y: to the left of it).

    Entry lane 0..15 m, change 15..45 m, offset lane 45..70 m at ``offset``, change back
    70..95 m, exit lane from 95 m (the course ends at 125 m; straight beyond).
    """
    x = np.asarray(x, float)
    y = np.zeros_like(x)
    start = 0.0
    level = 0.0
    for length, lane in DLC_SECTIONS:
        end = start + length
        inside = (x >= start) & (x < end)
        if lane is None:           # transition from `level` to the next lane's level
            nxt = 1.0 if level == 0.0 else 0.0
            d = (x[inside] - start) / length
            y[inside] = offset * (level + (nxt - level) * 0.5 * (1 - np.cos(math.pi * d)))
            level = nxt
        else:
            y[inside] = offset * lane
            level = lane
        start = end
    y[x >= start] = offset * level
    return y


# ---------------------------------------------------------------------------- driver
@dataclass
class DriverInput:
    """What the driver sees: time s, CG x y m, yaw rad, forward speed m/s."""

    t: float
    x: float
    y: float
    yaw: float
    speed: float


@dataclass
class Controls:
    """Driver outputs: road-wheel angle rad (+ left), total drive and brake torques N m, target m/s."""

    steer: float
    drive_torque: float
    brake_torque: float
    target_speed: float


class Driver:
    """Speed controller plus the maneuver's steering law.

    Parameters
    ----------
    maneuver : Maneuver
    vehicle : Vehicle
    x0, y0, yaw0 : float
        Start pose (m, m, rad); the circle is laid out from it.
    path : tireroad.roads.path.Path, optional
        The road's path (its reference line, a user path): ``straight`` follows it
        ``lateral_offset`` m to its left, the lane change is laid along it from the start,
        and the station and lateral error channels are measured on it. Without one, the
        line through the world origin along ``yaw0`` (a straight run in x for yaw0 = 0).

    Attributes
    ----------
    path : Path or None
        What the preview driver follows (None: open-loop steering).
    track : Path
        What `station` and `lateral_error` are measured on: the followed path, else ``path``.
    station, lateral_error : float, m
        The CG's station on ``track`` and its distance to the left of it, from the last
        `control` call.
    travelled : float, m
        How far the CG has moved along ``track`` since the start (laps of a loop counted).
    """

    def __init__(self, maneuver: Maneuver, vehicle, x0: float = 0.0, y0: float = 0.0, yaw0: float = 0.0,
                 path: Path | None = None):
        self.m = maneuver
        self.vehicle = vehicle
        self.mass = vehicle.total_mass
        self.radius = float(np.mean([t.unloaded_radius for t in vehicle.tires]))
        self.rolling_force = float(np.mean([t.rolling_resistance / t.unloaded_radius for t in vehicle.tires])) \
            * self.mass * 9.81
        self.integral = 0.0
        base = path if path is not None else line(yaw0, name=f"line at heading {math.degrees(yaw0):g} deg")
        self.path = None
        p = maneuver.params
        if maneuver.name == "circle":
            self.path = circle_path(p["radius"], x0, y0, yaw0)
        elif maneuver.name == "double_lane_change":
            s0, e0 = base.project([x0], [y0])
            self.path = base.offset(e0[0] + dlc_centerline(base.s - s0[0], p["lane_offset"]))
        elif maneuver.name == "straight":
            self.path = base.offset(p["lateral_offset"])
        self.track = self.path if self.path is not None else base
        self.rear = vehicle.cg_to_rear_axle
        if self.path is not None:       # its own copy: its search hint follows the rear axle
            self._pursued = Path(self.path.x, self.path.y, self.path.s, self.path.closed, self.path.name)
        self.station, self.lateral_error = self.track.project([x0], [y0])
        self.station, self.lateral_error = float(self.station[0]), float(self.lateral_error[0])
        self.travelled = 0.0
        self.stopped = False

    # -- speed ---------------------------------------------------------------------------
    def target_speed(self, t: float) -> float:
        m = self.m
        if m.name == "circle":
            return m.speed + m.params["speed_ramp_kmh_s"] * KMH * t
        return m.speed

    def speed_control(self, t: float, speed: float, dt: float) -> tuple[float, float, float]:
        """(drive torque, brake torque, target speed) from a PI controller with feed-forward."""
        m = self.m
        if m.name == "parked" or (m.name == "braking" and t >= m.params["t_brake"]):
            return 0.0, m.params["brake_share"] * self.vehicle.brakes.max_torque, 0.0
        target = self.target_speed(t)
        e = target - speed
        self.integral = min(max(self.integral + e * dt, -SPEED_INTEGRAL_LIMIT), SPEED_INTEGRAL_LIMIT)
        force = self.mass * (SPEED_KP * e + SPEED_KI * self.integral) + self.rolling_force
        torque = force * self.radius
        if torque >= 0.0:
            return torque, 0.0, target
        return 0.0, -torque, target

    # -- steering ------------------------------------------------------------------------
    def steering_wheel_angle(self, obs: DriverInput) -> float:
        """Steering-wheel angle (rad) of the open-loop maneuvers."""
        m, p, t = self.m, self.m.params, obs.t
        if m.name == "constant":
            return math.radians(p["swa_deg"])
        if m.name == "step_steer":
            ramp = math.radians(p["rate_deg_s"]) * max(0.0, t - p["t_start"])
            a = math.radians(p["swa_deg"])
            return math.copysign(min(abs(a), ramp), a)
        if m.name == "sine":
            tau = t - p["t_start"]
            if tau < 0 or (p["cycles"] > 0 and tau * p["freq_hz"] > p["cycles"]):
                return 0.0
            return math.radians(p["swa_deg"]) * math.sin(2 * math.pi * p["freq_hz"] * tau)
        if m.name == "sine_sweep":
            tau = t - p["t_start"]
            if tau < 0 or tau > p["sweep_time"]:
                return 0.0
            k = (p["f_end_hz"] - p["f_start_hz"]) / p["sweep_time"]
            phase = 2 * math.pi * (p["f_start_hz"] * tau + 0.5 * k * tau * tau)
            return math.radians(p["swa_deg"]) * math.sin(phase)
        return 0.0

    def preview_steer(self, obs: DriverInput) -> float:
        """Road-wheel angle of the preview driver: pure pursuit from the rear axle of the
        point max(`MIN_PREVIEW`, preview_time x speed) ahead of the rear axle's foot point
        on the path (stations, m): delta = atan(2 L sin(eta) / distance), eta the target's
        bearing from the heading (the rear axle, not the CG, moves along the arc this
        steer gives)."""
        c, s = math.cos(obs.yaw), math.sin(obs.yaw)
        rx, ry = obs.x - self.rear * c, obs.y - self.rear * s
        s_rear, _ = self._pursued.nearest(rx, ry)
        preview = max(MIN_PREVIEW, self.m.params["preview_time"] * abs(obs.speed))
        tx, ty = self.path.point_at(s_rear + preview)
        ex, ey = tx - rx, ty - ry
        eta = math.atan2(ey, ex) - obs.yaw
        dist = math.sqrt(ex * ex + ey * ey)      # not math.hypot: numba's differs from CPython's in the last bit
        return math.atan2(2.0 * self.vehicle.wheelbase * math.sin(eta), dist)

    def control(self, obs: DriverInput, dt: float) -> Controls:
        st = self.vehicle.steering
        last = self.station
        if self.path is not None and jit.ENABLED:
            self.station, self.lateral_error, steer = self._follow(obs)
        else:
            self.station, self.lateral_error = self.track.nearest(obs.x, obs.y)
            steer = (self.preview_steer(obs) if self.path is not None else
                     self.steering_wheel_angle(obs) / st.ratio)
        ds = self.station - last
        if self.track.closed:                      # across the seam of a loop
            lap = self.track.length
            ds = (ds + 0.5 * lap) % lap - 0.5 * lap
        self.travelled += ds
        steer = min(max(steer, -st.max_angle), st.max_angle)
        drive, brake, target = self.speed_control(obs.t, obs.speed, dt)
        return Controls(steer, drive, brake, target)

    def _follow(self, obs: DriverInput) -> tuple[float, float, float]:
        """The path follower's step in one compiled call (`follow_kernel`): the CG's station
        and lateral error on the path (``track.nearest``) and `preview_steer`, with the
        paths' search hints kept as the Python methods keep them."""
        path = self.path
        station, lateral, steer, path._seg_hint = follow_kernel(
            path.x, path.y, path.s, path.closed, path._hint, self._pursued._hint, path._seg_hint,
            float(obs.x), float(obs.y), float(obs.yaw), float(obs.speed), self.rear,
            float(self.m.params["preview_time"]), self.vehicle.wheelbase, MIN_PREVIEW, MAX_WALK)
        return station, lateral, steer


@jit.kernel
def follow_kernel(x, y, s, closed, track_hint, pursued_hint, seg_hint, cx, cy, yaw, speed, rear, preview_time,
                  wheelbase, min_preview, max_walk):
    """`Driver.control`'s path part compiled: the CG's (station, lateral error) on the path
    (`nearest_kernel` from ``track_hint``), then `Driver.preview_steer` (the rear axle's foot
    point from ``pursued_hint``, the preview point by `point_at_kernel` from segment
    ``seg_hint``): (station m, lateral error m, road-wheel angle rad, segment). Hints are
    updated in place as the Python methods update theirs; the same formulas in the same order."""
    station, lateral = nearest_kernel(x, y, s, closed, track_hint, cx, cy, max_walk)
    c, sn = math.cos(yaw), math.sin(yaw)
    rx, ry = cx - rear * c, cy - rear * sn
    s_rear, _ = nearest_kernel(x, y, s, closed, pursued_hint, rx, ry, max_walk)
    preview = max(min_preview, preview_time * abs(speed))
    tx, ty, seg = point_at_kernel(x, y, s, closed, seg_hint, s_rear + preview)
    ex, ey = tx - rx, ty - ry
    eta = math.atan2(ey, ex) - yaw
    dist = math.sqrt(ex * ex + ey * ey)
    return station, lateral, math.atan2(2.0 * wheelbase * math.sin(eta), dist), seg


def ackermann_angles(steer: float, vehicle) -> np.ndarray:
    """Per-corner road-wheel angles (4,) rad from the mean angle, with the Ackermann share.

    Inner wheel steers more: tan(delta_side) = L sin(d) / (L cos(d) -+ A (T/2) sin(d)) with A
    the Ackermann share (1: both wheels on circles about the rear-axle centre line).
    """
    out = np.zeros(4)
    out[vehicle.steered] = steer_targets(vehicle)(steer)
    return out


def ackermann_pair(steer: float, wheelbase: float, half: float) -> tuple[float, float]:
    """(left, right) road-wheel angles rad of one steered axle (`ackermann_angles`), ``half`` m
    the Ackermann share times half the track."""
    sd, cd = math.sin(steer), math.cos(steer)
    return (math.atan2(wheelbase * sd, wheelbase * cd - half * sd),
            math.atan2(wheelbase * sd, wheelbase * cd + half * sd))


def steer_targets(vehicle):
    """A function of the mean angle giving the steered corners' road-wheel angles, a list in
    corner order (the multibody's steering joints: the steered axles front to back, left then
    right): `ackermann_angles` without the unsteered corners, the vehicle's constants taken once."""
    axles = [(vehicle.wheelbase, vehicle.steering.ackermann * ax.track / 2.0) for ax in vehicle.axles if ax.steered]

    def targets(steer: float) -> list[float]:
        return [a for wheelbase, half in axles for a in ackermann_pair(steer, wheelbase, half)]
    return targets


class Powertrain:
    """Drive and brake torque distribution of a vehicle (shares computed once).

    Drive: axle split by ``front_share``, equal sides (open differentials), limited by
    ``max_torque`` and by ``max_power`` at the driven wheels' mean speed. Brakes: front share,
    equal sides, limited by ``max_torque``.
    """

    def __init__(self, vehicle):
        d, b = vehicle.drivetrain, vehicle.brakes
        self.drive_share = np.array([d.front_share / 2] * 2 + [(1.0 - d.front_share) / 2] * 2)
        driven = self.drive_share > 0
        self.driven_mean = driven / driven.sum()
        self.brake_share = np.array([b.front_share / 2] * 2 + [(1.0 - b.front_share) / 2] * 2)
        self.max_drive, self.max_power, self.max_brake = d.max_torque, d.max_power, b.max_torque
        self._driven_mean = self.driven_mean.tolist()

    def drive(self, torque: float, omega: np.ndarray) -> np.ndarray:
        """Per-wheel drive torque (4,) N m from the total ``torque`` >= 0 and spins (4,) rad/s
        (the mean spin summed wheel by wheel, as `tireroad.vehicle.kernels.powertrain_torques`)."""
        torque = min(max(torque, 0.0), self.max_drive)
        if torque > 0.0:
            w = 0.0
            for o, share in zip(omega.tolist(), self._driven_mean):
                w += abs(o) * share
            if w > 1e-6:
                torque = min(torque, self.max_power / w)
        return torque * self.drive_share

    def kernel_constants(self) -> tuple[np.ndarray, np.ndarray]:
        """(drive share, driven mean, brake share) (3, 4) and (max drive torque, max power, max
        brake torque) (3,): what `tireroad.vehicle.kernels.powertrain_torques` takes."""
        return (np.array([self.drive_share, self.driven_mean, self.brake_share], float),
                np.array([self.max_drive, self.max_power, self.max_brake], float))

    def brake(self, torque: float) -> np.ndarray:
        """Per-wheel brake torque capacity (4,) N m from the total ``torque`` >= 0."""
        return min(max(torque, 0.0), self.max_brake) * self.brake_share
