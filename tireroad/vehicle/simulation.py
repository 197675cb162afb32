"""The simulation loop: a `Vehicle` in PyBullet, driven through a maneuver over a `Road`.

One fixed step (default 1 ms), batched over the four wheels (Chrono's Synchronize ->
Advance order)::

    wheel states (PyBullet) -> driver: drive and brake torques, steering -> contact patch
    (contact method) -> slip kinematics and Fiala (transient states, smoothing; steady-state
    slip forces implicit in slip) -> tire force and moments at the contact point, world
    frame -> suspension, anti-roll bar and bump-stop forces -> PyBullet step

Steady-state tires (USE_MODE 1/2) have no state of their own: their slip settles as fast as
the wheel spin and the chassis answer the slip force, ``I |Vx| / (CSLIP R^2)`` for the spin
(0.35 ms at 30 km/h for a 0.47 m tire with CSLIP 194 kN on a 1.8 kg m^2 wheel) and far faster
at stand-still, where the slip's denominator is the velocity floor. Applied explicitly that
force alternates from step to step once the time constant is below half the step (below
43 km/h and parked with brakes on, for that tire at 1 ms). So each step's slip force is the
one of the slip the step will end with (`Simulation.implicit_slip`, `tireroad.tire.fiala`):
stable at any step, the steady-state force exact. `check_step_size` refuses the steps the
explicitly integrated modes cannot take (`step_modes`: wheel hop with the tire and
suspension damping, and the transient tires' tread springs with their low-speed damping).

Before t = 0 the vehicle settles on the road at rest (brakes held) so that t = 0 starts
from static equilibrium; the maneuver's speed is then given to the body and wheels.

Per step a row of channels is recorded (`tireroad.formats.channels` documents them), streamed
to ``channels.csv`` when a path is given. A wheel leaving the road (mesh edge, CRG end)
or the ground gets zero tire force; the event is logged with time and wheel. A roll-over
or a numerical blow-up stops the run cleanly with its channels so far. Every recorded step
is checked by the plausibility monitor (`tireroad.vehicle.monitor`): its suspect results are in
``summary["suspects"]``; ``strict=True`` stops the run at the first one.
"""

from __future__ import annotations

import contextlib
import math
import operator
import signal
import threading
import time as _time
import warnings
from dataclasses import dataclass, field, fields

import numpy as np

from tireroad.formats.channels import ChannelWriter
from tireroad.contact import make_contact
from tireroad.contact.fused import method_record
from tireroad.roads.compiled import record_of
from tireroad.vehicle.driver import Controls, Driver, DriverInput, Maneuver, Powertrain, make_maneuver, steer_targets
from tireroad.errors import SimulationError
from tireroad.tire.fiala import Fiala, TransientState, non_finite_input_error
from tireroad.vehicle.monitor import Monitor
from tireroad.jit import PinnedCall
from tireroad.vehicle.multibody import ChassisState, MultibodyVehicle, WheelStates
from tireroad.tire.properties import TirePlausibilityWarning, damping_message
from tireroad.vehicle.kernels import (FLAG_CLAMPED, FLAG_ON_ROAD, FLAG_TOUCHING, SCA_ALPHA, SCA_EFFORTS,
                                      SCA_FZ, SCA_KAPPA, SCA_MEMORY, SCA_MU, SCA_PEN, SCA_SUSPENSION, VEC_FORCE,
                                      VEC_MOMENT, VEC_NORMAL, VEC_POINT, contact_kinematics, contact_tire_step, cross, step_answer, step_wheels, dot, spin_torques,  # noqa: F401
                                      suspension_forces, tire_loads_to_world, tire_step, unit, wheel_centre_loads,
                                      wheel_channels)
from tireroad.formats.channels import CORNERS, WHEEL_LOAD_UNITS, WHEEL_LOADS
from tireroad.vehicle.model import Vehicle

DEFAULT_DT = 1e-3               # s
DEFAULT_SETTLE = 1.0            # s of settling at rest before t = 0
STEP_SAFETY = 0.5               # dt * (fastest natural frequency, rad/s) allowed
ROLLOVER_COS = math.cos(math.radians(80.0))   # body z . world z below this: rolled over
CHASSIS_COLUMNS = 25            # channels before the wheel channels (`channel_layout`)
START_MARGIN = 0.5              # m between the road's start and the rear tires' contact patches
START_SCAN = 0.25               # m steps along the path when the first start has a wheel off the road

@dataclass
class TireGroup:
    """Wheels sharing one tire: indices, Fiala model, contact method, transient state."""

    index: np.ndarray
    fiala: Fiala
    contact: object
    state: object
    record: object = None       # the contact method's record (`tireroad.contact.fused`), or None


@dataclass
class FusedStep:
    """What the one compiled call per step (`tireroad.vehicle.kernels.tire_step`) takes besides
    the step's states: tire groups as consecutive wheels ``starts[g]:starts[g+1]`` and whether
    each smooths (USE_MODE 2/12), per wheel the Fiala constants ``fk`` (`Fiala.kernel_constants`),
    implicit constants ``ik``, ``transient`` and deflections ``u``, ``v`` (the groups' states are
    views of them), the suspension's (8,4) and the implicit slip's mobility x, y and spin inertia (3,4)."""

    starts: np.ndarray
    smoothing: np.ndarray
    fk: np.ndarray
    ik: np.ndarray
    transient: np.ndarray
    u: np.ndarray
    v: np.ndarray
    suspension: np.ndarray
    mobility: np.ndarray
    zeros: np.ndarray = field(default_factory=lambda: np.zeros(4))
    prev: np.ndarray = field(default_factory=lambda: np.zeros((4, 4)))
    row: np.ndarray = field(default_factory=lambda: np.zeros((17, 4)))


@dataclass
class StepLoads:
    """Tire results of one step for the four wheels (world frame unless said).

    force, moment : (4,3) N, N m on the wheel, at/about the contact point
    point, normal : (4,3); penetration, fz, kappa, alpha, mu : (4,); in_contact, on_road : (4,) bool
    centers, spin_axes : (4,3) wheel centres and spin axes; basis : (4,3,3) contact frame rows
    clamped : (4,) bool or None, the contact guard's flag when the method reports it
    """

    force: np.ndarray
    moment: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    penetration: np.ndarray
    fz: np.ndarray
    kappa: np.ndarray
    alpha: np.ndarray
    mu: np.ndarray
    in_contact: np.ndarray
    on_road: np.ndarray
    centers: np.ndarray
    spin_axes: np.ndarray
    basis: np.ndarray
    clamped: np.ndarray | None = None

    def wheel_centre_loads(self) -> tuple[np.ndarray, np.ndarray]:
        """Six wheel-centre loads as a wheel force transducer reads them, (4,3) N and (4,3) N m.

        The tire's force and moment moved to the wheel centre, in the non-rotating wheel frame
        x = contact x (heading), y = spin axis (left), z = x cross y (up in the wheel plane).
        """
        return wheel_centre_loads(self.basis, self.spin_axes, self.force, self.moment, self.point,
                                  self.centers)


@dataclass
class SimulationResult:
    """What a run returns: ``channels`` (dict of arrays: an in-memory run's, or the
    ``keep_channels`` of a streamed one) and the ``path`` they were streamed to; ``events``
    (dicts with t, wheel, event); ``stop_reason`` (None if the run reached its duration);
    ``summary`` (for summary.json; its ``suspects`` counts the plausibility monitor's events
    by kind, `tireroad.vehicle.monitor`); ``suspects`` (the events)."""

    channels: dict | None
    path: str | None
    events: list
    stop_reason: str | None
    summary: dict = field(default_factory=dict)
    suspects: list = field(default_factory=list)


def channel_layout() -> tuple[list[str], list[str]]:
    """Names and units of the recorded channels, in column order."""
    names = ["time", "distance",
             "chassis_x", "chassis_y", "chassis_z", "chassis_roll", "chassis_pitch", "chassis_yaw",
             "chassis_vx", "chassis_vy", "chassis_vz", "chassis_speed",
             "chassis_roll_rate", "chassis_pitch_rate", "chassis_yaw_rate",
             "chassis_ax", "chassis_ay", "chassis_az",
             "steer_angle", "steering_wheel_angle", "drive_torque", "brake_torque", "target_speed",
             "station", "lateral_error"]
    units = ["s", "m", "m", "m", "m", "rad", "rad", "rad", "m/s", "m/s", "m/s", "m/s",
             "rad/s", "rad/s", "rad/s", "m/s^2", "m/s^2", "m/s^2", "rad", "rad", "N m", "N m", "m/s",
             "m", "m"]
    per_wheel = [*zip(WHEEL_LOADS, WHEEL_LOAD_UNITS),
                 ("contact_x", "m"), ("contact_y", "m"), ("contact_z", "m"), ("penetration", "m"),
                 ("kappa", "-"), ("alpha", "rad"), ("omega", "rad/s"), ("travel", "m"),
                 ("suspension_force", "N"), ("steer", "rad"), ("in_contact", "-")]
    # wheel channels grouped by quantity, corners inside: FL_Fx, FR_Fx, RL_Fx, RR_Fx, FL_Fy, ...
    for q, u in per_wheel:
        for c in CORNERS:
            names.append(f"{c}_{q}")
            units.append(u)
    return names, units


def euler_zyx(rot: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) rad of a body-to-world rotation matrix, z-y-x convention."""
    return euler_zyx_rows(tuple(np.asarray(rot, float).ravel()))


def euler_zyx_rows(m) -> tuple[float, float, float]:
    """`euler_zyx` of a rotation matrix given as 9 floats row by row (PyBullet's form)."""
    pitch = -math.asin(max(-1.0, min(1.0, m[6])))
    return math.atan2(m[7], m[8]), pitch, math.atan2(m[3], m[0])


def to_body(m, v) -> tuple[float, float, float]:
    """R^T v: world vector ``v`` (3 floats) in the body frame of rotation ``m`` (9 floats, rows)."""
    return (m[0] * v[0] + m[3] * v[1] + m[6] * v[2],
            m[1] * v[0] + m[4] * v[1] + m[7] * v[2],
            m[2] * v[0] + m[5] * v[1] + m[8] * v[2])


def quaternion_from_matrix(r: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix (Shepperd's method)."""
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        return ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s)
    i = int(np.argmax([r[0, 0], r[1, 1], r[2, 2]]))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k]) * 2
    q = [0.0, 0.0, 0.0, 0.0]
    q[i] = 0.25 * s
    q[j] = (r[j, i] + r[i, j]) / s
    q[k] = (r[k, i] + r[i, k]) / s
    q[3] = (r[k, j] - r[j, k]) / s
    return tuple(q)


def _copied(ws: WheelStates) -> WheelStates:
    """Wheel states of arrays of their own (copies of ``ws``'s)."""
    return WheelStates(*(getattr(ws, f.name).copy() for f in fields(ws)))


def interrupted(exc: BaseException) -> bool:
    """True when ``exc`` was caused by a KeyboardInterrupt.

    A Ctrl-C that lands while numba-compiled code calls back into Python (boxing the arrays a
    kernel returns) surfaces as ``SystemError: ... returned a result with an exception set``
    with the KeyboardInterrupt as its cause.
    """
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


@contextlib.contextmanager
def keyboard_interrupts():
    """A Ctrl-C inside the block surfaces as one KeyboardInterrupt at a step boundary.

    Yields a list that gets an entry when SIGINT arrives; the loop raises KeyboardInterrupt
    when it is not empty (`Simulation.run`), and leaving the block with one pending raises it.
    Python's own handler would raise where the signal lands, and numba swallows an exception
    raised while it types a call's arguments in Python (a namedtuple record: 1 interrupt in
    40 was lost in a tight loop), so the run would go on; this handler only takes note. It is
    installed in the main thread when SIGINT has Python's default handler, else the block
    runs as before. A Ctrl-C that a compiled kernel turned into a SystemError is re-raised as
    KeyboardInterrupt."""
    pending: list[int] = []
    previous = None
    if (threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
        previous = signal.signal(signal.SIGINT, lambda signum, frame: pending.append(signum))
    try:
        yield pending
    except SystemError as exc:
        if interrupted(exc):
            raise KeyboardInterrupt from None
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    if pending:
        raise KeyboardInterrupt


def check_settle_time(settle_time, key: str = "settle_time") -> float:
    """``settle_time`` as a float, s, finite and >= 0 (0: no settling).

    Raises
    ------
    SimulationError
        Not a number, negative, NaN or infinite; ``key`` names the option in the message.
    """
    try:
        value = float(settle_time)
    except (TypeError, ValueError):
        raise SimulationError(f"settling time {settle_time!r}; expected a number of seconds >= 0",
                              key=key) from None
    if not (math.isfinite(value) and value >= 0.0):
        raise SimulationError(f"settling time {value!r} s; expected a finite time >= 0 s (0: no settling)",
                              key=key)
    return value


def check_record_every(record_every, key: str = "record_every") -> int:
    """``record_every`` as an int >= 1 (record one step in this many).

    Raises
    ------
    SimulationError
        Not a whole number, or < 1; ``key`` names the option in the message.
    """
    try:
        value = operator.index(record_every)              # int, numpy integers; not 2.5, not "3"
    except TypeError:
        value = None
    if isinstance(record_every, bool) or value is None or value < 1:
        raise SimulationError(f"record every {record_every!r} steps; expected a whole number >= 1 "
                              "(1: every step)", key=key)
    return value


def explicit_step_limit(omega: float, beta: float = 0.0) -> float:
    """Largest step (s) allowed for an explicitly integrated mode: natural frequency ``omega``
    (rad/s), damping rate ``beta`` = c/m (1/s).

    PyBullet's semi-implicit Euler is stable for ``(omega dt)^2 + 2 beta dt < 4``. The step is
    held to ``omega dt <= STEP_SAFETY`` (a quarter of the undamped limit, the accuracy margin)
    and ``(omega dt)^2 + 2 beta dt <= 2`` (half the damped limit).
    """
    limits = [math.inf]
    if omega > 0.0:
        limits.append(STEP_SAFETY / omega)
    if omega > 0.0 or beta > 0.0:       # positive root of omega^2 dt^2 + 2 beta dt = 2
        limits.append(2.0 / (beta + math.sqrt(beta * beta + 2.0 * omega * omega)))
    return min(limits)


def step_modes(vehicle: Vehicle) -> list[tuple[str, float, float]]:
    """The explicitly integrated modes of the vehicle on its tires, (description, omega rad/s,
    beta 1/s) per axle.

    - wheel hop: tire and suspension springs, tire and (stiffer) suspension damper, on the
      unsprung mass;
    - transient tires (USE_MODE 11/12) at stand-still: the wheel spin, and the chassis fore-aft
      and sideways (`chassis_mobility`), on the tread springs CSLIP/RELAX_LENGTH_X and
      CALPHA/RELAX_LENGTH_Y with the low-speed damping of `tireroad.tire.fiala`.

    The slip of steady-state tires (USE_MODE 1/2) is not among them: it is integrated
    implicitly and is stable at any step (`tireroad.tire.fiala` module doc).
    """
    mob_x, mob_y = chassis_mobility(vehicle)
    out = []
    for ax in vehicle.axles:
        t = ax.tire
        m = ax.unsprung_mass
        c_susp = max(ax.damper_bump, ax.damper_rebound)
        out.append((f"{ax.name} wheel hop on the tire", math.sqrt((t.vertical_stiffness + ax.spring_rate) / m),
                    (t.vertical_damping + c_susp) / m))
        if t.transient:
            fiala = Fiala(t)
            kx, ky = t.cslip / t.relax_length_x, t.calpha / t.relax_length_y
            cx, cy = fiala.low_speed_damping
            spin = t.unloaded_radius ** 2 / ax.wheel_spin_inertia
            out.append((f"{ax.name} wheel spin on the tread's longitudinal stiffness", math.sqrt(kx * spin), cx * spin))
            out.append((f"{ax.name} chassis fore-aft on the tread's longitudinal stiffness",
                        math.sqrt(kx * mob_x), cx * mob_x))
            out.append((f"{ax.name} chassis sideways on the tread's lateral stiffness",
                        math.sqrt(ky * mob_y), cy * mob_y))
    return out


def check_step_size(vehicle: Vehicle, dt: float) -> None:
    """Refuse a step too large for the explicitly integrated modes (`step_modes`) before it
    can blow up, and warn (`TirePlausibilityWarning`) about tires whose vertical damping
    ratio on the corner's unsprung mass is outside what real tires show
    (`tireroad.tire.properties.damping_message`; unless reading the file warned about it already)."""
    if not (math.isfinite(dt) and dt > 0):
        raise SimulationError(f"time step {dt!r} s; expected a finite step > 0")
    seen = set()
    for ax in vehicle.axles:
        message = damping_message(ax.tire, ax.unsprung_mass)
        told = any(w.startswith("VERTICAL_DAMPING") for w in ax.tire.warnings)    # at load already
        if message and not told and (ax.tire.path, ax.unsprung_mass) not in seen:
            seen.add((ax.tire.path, ax.unsprung_mass))
            warnings.warn(f"{ax.tire.path}: {message} ({ax.name} axle of {vehicle.path})",
                          TirePlausibilityWarning, stacklevel=3)
    limit, what = math.inf, ""
    for name, omega, beta in step_modes(vehicle):
        lim = explicit_step_limit(omega, beta)
        if lim < limit:
            limit, what = lim, f"{name} ({omega / 2 / math.pi:.1f} Hz, damping rate {beta:.3g}/s)"
    if dt > limit:
        raise SimulationError(f"time step {dt * 1e3:g} ms is too large for the {what}: "
                              f"expected dt <= {limit * 1e3:.3g} ms", vehicle.path)


def chassis_mobility(vehicle: Vehicle) -> tuple[float, float]:
    """Bounds on how fast the tire contact points move under tire forces, (x, y) in 1/kg.

    The vehicle as one rigid body (total mass m, the sprung inertia Ixx, Iyy, Izz about the
    CG, the contact points a CG height h below it at the wheel positions (x_j, y_j)): a force
    Fx at wheel j changes wheel i's forward contact velocity by ``(1/m + h^2/Iyy + y_i y_j/Izz)
    Fx dt``, a lateral force its lateral one by ``(1/m + h^2/Ixx + x_i x_j/Izz) Fy dt``. The
    largest eigenvalue of these 4 x 4 matrices (all wheels pushing together is the fastest
    mode) is bounded by the largest absolute row sum, returned here; an overestimate is the
    safe side of the implicit slip (`tireroad.tire.fiala` module doc). The unsprung masses'
    own inertia is left out (also an overestimate).
    """
    c = vehicle.chassis
    m = vehicle.total_mass
    ixx, iyy, izz = c.inertia
    h = c.cg_height
    pos = vehicle.wheel_positions()
    x, y = np.abs(pos[:, 0]), np.abs(pos[:, 1])
    mx = 4.0 / m + 4.0 * h * h / iyy + float(np.max(y * y.sum())) / izz
    my = 4.0 / m + 4.0 * h * h / ixx + float(np.max(x * x.sum())) / izz
    return mx, my


class ImplicitSlip:
    """What the implicit slip of the steady-state tires keeps from one step to the next.

    Attributes
    ----------
    mobility_x, mobility_y : ndarray (4,), 1/kg
        `chassis_mobility`, per wheel.
    inertia : ndarray (4,), kg m^2
        Wheel spin inertias.
    vx, vy, fx, fy : ndarray (4,) or None
        Contact-point velocities (m/s, contact frame) and the applied slip forces (N) of the
        last step; None after a reset (start, a velocity set, a lift),
        when the next step is explicit (no drift, previous force = current force).
    """

    def __init__(self, mobility_x: float, mobility_y: float, inertia):
        self.mobility_x, self.mobility_y = np.full(4, float(mobility_x)), np.full(4, float(mobility_y))
        self.inertia = np.asarray(inertia, dtype=float)
        self.zeros = np.zeros(4)
        self.reset()

    def reset(self) -> None:
        self.vx = self.vy = self.fx = self.fy = None
        self.memory = None              # (4,4) rows vx, vy, fx, fy: the compiled step's form

    def remember(self, vx, vy, fx, fy) -> None:
        self.vx, self.vy, self.fx, self.fy = vx.copy(), vy.copy(), fx.copy(), fy.copy()


def wheels_off_road(road, vehicle: Vehicle, pose) -> list[str]:
    """Corners (FL, FR, RL, RR) whose static contact point is off the road for a CG pose
    (x, y, yaw) m, m, rad."""
    x0, y0, yaw = pose
    pos = vehicle.wheel_positions()
    c, s = math.cos(yaw), math.sin(yaw)
    z = road.height(x0 + c * pos[:, 0] - s * pos[:, 1], y0 + s * pos[:, 0] + c * pos[:, 1])
    return [CORNERS[i] for i in np.flatnonzero(~np.isfinite(z))]


def car_reach(vehicle: Vehicle) -> tuple[float, float]:
    """(behind, ahead) m: from the CG to the rear and front tires' outer edges along x."""
    r0 = max(t.unloaded_radius for t in vehicle.tires)
    return vehicle.cg_to_rear_axle + r0, vehicle.chassis.cg_to_front_axle + r0


def default_station(road, vehicle: Vehicle, path, offset: float = 0.0) -> float:
    """Station (m) of the CG at the default start on ``path``: the rear tires `START_MARGIN`
    past the path's start (x = 0 on a road without a start), moved on by `START_SCAN` steps
    until all four wheels are on the road.

    Raises
    ------
    SimulationError
        No station of the path puts the four wheels on the road.
    """
    behind, ahead = car_reach(vehicle)
    first = 0.0 if path.unbounded[0] else path.start + behind + START_MARGIN
    if path.closed:
        last = first + path.length
    else:
        last = path.end - (0.0 if path.unbounded[1] else ahead)
    for s in np.arange(first, max(first, last) + 1e-9, START_SCAN):
        if not wheels_off_road(road, vehicle, path.pose(float(s), offset)):
            return float(s)
    raise SimulationError(f"no start along the {path.name} puts all four wheels on the road "
                          f"(offset {offset:g} m); expected a road at least as long and wide as the car")


def start_pose(road, vehicle: Vehicle, path, s: float | None = None, offset: float | None = None,
               heading: float = 0.0) -> tuple[float, float, float, float, float]:
    """The CG's start on ``path``: (x, y, yaw) m, m, rad in the world and (s, offset) m.

    Parameters
    ----------
    s : float, m, optional
        Station of the CG along the path (default `default_station`).
    offset : float, m, optional
        To the left of the path (default the path's ``centre_offset``: 0 but for a
        reference line along a road's edge).
    heading : float, rad
        Relative to the path's heading at ``s``.

    Raises
    ------
    SimulationError
        A wheel off the road at the start; the message names a start that works.
    """
    offset = path.centre_offset if offset is None else float(offset)
    if s is None:
        try:
            s = default_station(road, vehicle, path, offset)
        except SimulationError:
            if offset == path.centre_offset:
                raise
            ok = default_station(road, vehicle, path, path.centre_offset)
            raise SimulationError(f"no start along the {path.name} at offset {offset:g} m puts all four "
                                  f"wheels on the road; a start that works: --start {ok:.2f},"
                                  f"{path.centre_offset:g}", key="start") from None
    s = float(s)
    x, y, h = path.pose(s, offset)
    pose = (x, y, h + heading)
    off = wheels_off_road(road, vehicle, pose)
    if off:
        try:
            hint = f"a start that works: --start {default_station(road, vehicle, path, offset):.2f},{offset:g}"
        except SimulationError:
            ok = default_station(road, vehicle, path, path.centre_offset)
            hint = f"a start that works: --start {ok:.2f},{path.centre_offset:g}"
        raise SimulationError(f"start s = {s:g} m, offset {offset:g} m along the {path.name} "
                              f"(x, y = {x:.2f}, {y:.2f} m) puts wheel(s) {', '.join(off)} off the road; "
                              f"expected all four wheels on the road ({hint})", key="start")
    return (*pose, s, offset)


class Simulation:
    """A vehicle on a road under a driver, stepped at a fixed rate.

    Parameters
    ----------
    vehicle : Vehicle
    road : Road
    maneuver : Maneuver or str, optional
        Default a constant-speed straight run with the steering wheel held (``constant``).
    contact : str
        Contact method name (`tireroad.make_contact`), the same for every wheel.
    dt : float, s
        Fixed step.
    settle_time : float, s, >= 0
        Settling at rest before t = 0 (0: none). Negative or non-finite: `SimulationError`.
    channels : str or Path or None or False
        CSV path to stream to; None records in memory; False records nothing.
    keep_channels : sequence of str, optional
        With a CSV path: the channels also kept in memory for `SimulationResult.channels`
        (e.g. the wheel loads a durability analysis takes), so nothing is read back.
    record_every : int, >= 1
        Record one step in this many. Below 1 or not whole: `SimulationError`.
    on_frame : callable, optional
        ``on_frame(sim)`` at t = 0 and every ``1/fps`` simulated seconds (renderer hook).
    fps : float
    start : (x, y, yaw), m, m, rad, optional
        Start of the sprung CG over the road and the heading (world frame). Default: on
        the road at the start of ``path`` (`start_pose`): all four wheels on it, the rear
        tires `START_MARGIN` past the road's start, heading along the path.
    path : tireroad.roads.path.Path, optional
        The road's path the driver follows (``straight``), lays the lane change along, and
        measures the ``station`` and ``lateral_error`` channels on. Default the road's
        `reference_path` (a CRG reference line, a spline centre line); a road without one:
        the line along the start heading through the world origin.
    contact_options : dict, optional
        Passed to the contact method.
    client_setup : callable, optional
        ``client_setup(client_id)`` run right after the PyBullet client connects, before the
        vehicle's bodies exist: where a renderer loads the EGL plugin, which only shows bodies
        created after it (`tireroad.render.renderer.prepare_client`, `tireroad.render.renderer.RenderSession`).
    strict : bool
        Stop with `tireroad.vehicle.monitor.SuspectError` at the first suspect result of the
        plausibility monitor (which checks every recorded step, `tireroad.vehicle.monitor`).

    Notes
    -----
    Per step the loop reads the chassis and the wheels from PyBullet once each (batched calls:
    getBasePositionAndOrientation, getBaseVelocity, getMatrixFromQuaternion, one getJointStates
    of all joints), runs the driver, the contact method (its compiled stages around its two
    batched road queries for the four wheels) and then one compiled call for the rest of the
    tire and suspension arithmetic and the wheel channels (`tireroad.vehicle.kernels.tire_step`;
    the separate functions of `tireroad.vehicle.kernels` without numba), applies one force and
    one torque per wheel (PyBullet has no batched form: 4 + 4 calls after one getLinkState that
    updates the link frames) and one array of joint efforts, sends steering and brake commands
    only when they change, and steps: 15 PyBullet calls.
    """

    def __init__(self, vehicle: Vehicle, road, maneuver: Maneuver | str | None = None,
                 contact: str = "one_point", dt: float = DEFAULT_DT, settle_time: float = DEFAULT_SETTLE,
                 channels=None, record_every: int = 1, on_frame=None, fps: float = 30.0,
                 start=None, contact_options: dict | None = None, client_setup=None, path=None,
                 strict: bool = False, keep_channels=None):
        check_step_size(vehicle, dt)
        settle_time = check_settle_time(settle_time)
        record_every = check_record_every(record_every)
        if isinstance(maneuver, str) or maneuver is None:
            maneuver = make_maneuver(maneuver or "constant")
        self.vehicle, self.road, self.maneuver = vehicle, road, maneuver
        self.dt = float(dt)
        self.settle_time = float(settle_time)
        self.contact_name = contact
        if path is None:
            path = road.reference_path()
        if start is None:
            from tireroad.roads.path import road_path
            start = start_pose(road, vehicle, path if path is not None else road_path(road))[:3]
        self.start = tuple(float(v) for v in start)
        self.path = path
        self.initial_pose()          # a start off the road: refused before any client or file exists
        self._road_record = record_of(road)
        self.groups = self._tire_groups(contact, contact_options or {})
        steady = any(not g.fiala.tire.transient for g in self.groups)
        self._implicit = (ImplicitSlip(*chassis_mobility(vehicle), vehicle.corner_axle("wheel_spin_inertia"))
                          if steady else None)
        self.mb = MultibodyVehicle(vehicle, dt=self.dt, client_setup=client_setup)
        self._setup_suspension()
        self._fused = self._fused_setup()
        # the loop's step call: its argument types never change within a simulation
        self._step_call = PinnedCall(contact_tire_step.state_kernel) if self._one_call() else None
        self._out = step_answer(len(CORNERS)) if self._one_call() else None    # the loop's step answer
        if self._out is not None:          # ... and its rows PyBullet and the event log take, as views
            vec, _, sca, flags = self._out
            self._rows = (vec[:3], sca[SCA_EFFORTS].ravel(), flags[FLAG_ON_ROAD], flags[FLAG_TOUCHING])
            assert np.shares_memory(self._rows[1], sca)
            # the wheel states the step computes from the multibody's state vector, and their views
            wvec, wsca = step_wheels(len(CORNERS))
            self._kinematics = (*self.mb.kinematics_constants(), wvec, wsca)
            self._ws = WheelStates(*wvec, *wsca)
        self.driver = Driver(maneuver, vehicle, *self.start, path=path)
        self.warnings: list[str] = self._circle_warnings()
        self.powertrain = Powertrain(vehicle)
        self._steer_targets = steer_targets(vehicle)
        self._power = self.powertrain.kernel_constants()
        self.record_every = record_every
        names, units = channel_layout()
        self.writer = None if channels is False else ChannelWriter(names, units, path=channels,
                                                                   keep=keep_channels)
        self.on_frame = on_frame
        self.fps = float(fps)
        self.t = 0.0
        self.tire_time = 0.0             # time seen by the tire model (smoothing), from settling on
        self.distance = 0.0
        self.steps = 0
        self.events: list[dict] = []
        self.monitor = Monitor.for_vehicle(vehicle, strict)
        self.stop_reason = None
        self._loads: StepLoads | None = None
        self._loads_pending = False        # the last step's loads are in `_out` (and its wheels in `_ws`)
        self._wheels: WheelStates | None = None
        self._chassis_raw = None
        self._chassis = None
        self.controls = None
        self.suspension_force = np.zeros(4)
        self._prev_velocity = None
        self._prev_on_road = np.ones(4, bool)
        self._prev_contact = np.ones(4, bool)
        self._flags = np.ones(4, bool).tobytes() * 2       # on_road, touching of the last step
        self._commanded: dict[str, float] = {}             # last steer / brake sent to PyBullet
        self._next_frame = 0.0
        self._fresh = None                                 # the compiled step's monitor answer
        self.settled = False
        self.wall_time = 0.0

    # -- construction -------------------------------------------------------------------
    def _circle_warnings(self) -> list[str]:
        """A warning when the circle maneuver's circle leaves the road (wheel tracks checked)."""
        from tireroad.roads.path import first_off_road

        if self.maneuver.name != "circle":
            return []
        half = max(ax.track for ax in self.vehicle.axles) / 2.0
        off = first_off_road(self.road, self.driver.path, half)
        if off is None:
            return []
        r, v = self.maneuver.params["radius"], max(self.maneuver.speed, 1e-9)
        return [f"the circle of radius {r:g} m from the start leaves the road after {off:.1f} m "
                f"(t = {off / v:.1f} s at {v * 3.6:.0f} km/h): off the road the tires carry no force; "
                "expected a road (or a radius) the circle fits on"]

    def _tire_groups(self, contact: str, options: dict) -> list[TireGroup]:
        groups: dict[str, list[int]] = {}
        tires = self.vehicle.tires
        for i, t in enumerate(tires):
            groups.setdefault(t.path, []).append(i)
        out = []
        for path, idx in groups.items():
            tire = tires[idx[0]]
            fiala = Fiala(tire)
            method = make_contact(contact, tire, **options)
            record = method_record(method) if self._road_record is not None else None
            out.append(TireGroup(np.array(idx), fiala, method, fiala.new_state(len(idx)), record))
        return out

    def _setup_suspension(self) -> None:
        v = self.vehicle
        self.preload = v.static_spring_loads()
        self.k_spring = v.corner_axle("spring_rate")
        self.c_bump = v.corner_axle("damper_bump")
        self.c_rebound = v.corner_axle("damper_rebound")
        self.k_arb = v.corner_axle("antiroll_rate")
        self.bump_limit = v.corner_axle("travel_bump")
        self.rebound_limit = v.corner_axle("travel_rebound")
        self.k_stop = v.corner_axle("bump_stop_rate")
        self.radius = np.array([t.unloaded_radius for t in v.tires])
        self._suspension = (self.preload, self.k_spring, self.c_bump, self.c_rebound, self.k_arb,
                            self.bump_limit, self.rebound_limit, self.k_stop)

    def _fused_setup(self) -> "FusedStep | None":
        """The arrays of the one compiled call per step (`tireroad.vehicle.kernels.tire_step`),
        or None where it does not apply (numba off, a tire with a load curve, tire groups not
        in consecutive wheels): then the step runs the separate functions (the reference).
        The groups' transient states become views of one (4,) pair."""
        from tireroad import jit

        if not jit.ENABLED:
            return None
        groups = sorted(self.groups, key=lambda g: int(g.index[0]))
        starts = [0]
        for g in groups:
            a, b = starts[-1], starts[-1] + len(g.index)
            if not g.fiala.compiled or not np.array_equal(g.index, np.arange(a, b)):
                return None
            starts.append(b)
        n = starts[-1]
        u, v = np.zeros(n), np.zeros(n)
        fk, ik, transient = np.empty((n, 15)), np.empty((n, 5)), np.empty(n, bool)
        for g, a, b in zip(groups, starts, starts[1:]):
            u[a:b], v[a:b] = g.state.u, g.state.v
            g.state = TransientState(u[a:b], v[a:b])
            fk[a:b] = g.fiala.kernel_constants()
            ik[a:b] = g.fiala.implicit_constants()
            transient[a:b] = g.fiala.tire.transient
        h = self._implicit
        mob = (np.zeros((3, n)) if h is None else np.array([h.mobility_x, h.mobility_y, h.inertia]))
        return FusedStep(np.array(starts), np.array([g.fiala.tire.smoothing for g in groups], bool), fk, ik,
                         transient, u, v, np.array(self._suspension, float), mob)

    # -- physics of one step ------------------------------------------------------------
    def suspension_forces(self, travel: np.ndarray, rate: np.ndarray) -> np.ndarray:
        """Spring + damper + bump/rebound stops + anti-roll bar, (4,) N, + in compression.

        Spring preloaded to the static corner load at zero travel; damper rate by the sign of
        the travel rate (bump > 0); stops linear beyond the travel limits; the anti-roll bar
        pushes each wheel of an axle by ``antiroll_rate`` times the left-right travel difference
        (`tireroad.vehicle.kernels.suspension_forces`).
        """
        return suspension_forces(travel, rate, *self._suspension)

    def tire_loads(self, ws, drive=None, brake=None, row=None, check: bool = False) -> StepLoads:
        """Contact, slip and Fiala forces of the four wheels from their states.

        ``drive`` and ``brake`` (4,) N m, the drive torques and brake capacities of the coming
        step, make the steady-state tires' slip forces implicit (`implicit_slip`); without
        them (a look at the state, not a step), or with transient tires only, the forces are
        those of the current slip.

        Compiled (`FusedStep`): the contact methods' calls, then one `tire_step`, which also
        gives the suspension forces (``self.suspension_force``), with ``row`` (17,4) fills the
        wheel channels of the step's row and with ``check`` runs the plausibility monitor's
        checks (reported by `_monitor`). Else the separate functions below.
        """
        if drive is None and self._one_call():
            wheels = (ws.centers, ws.spin_axes, ws.velocities, ws.carrier_rates, ws.omega, ws.travel,
                      ws.travel_rate, ws.steer)
            out = self._contact_tire_loads(wheels, 0.0, 0.0, False, row, check)
            if out is not None:
                return self._packed_loads(out, ws)
        point, normal, pen, mu, in_contact, on_road, clamped = self._patches(ws)
        if self._fused is not None:
            return self._fused_loads(ws, point, normal, pen, mu, in_contact, on_road, clamped, drive, brake, row,
                                     check)
        touching = in_contact & on_road
        return self._separate_loads(ws, point, normal, pen, mu, touching, on_road, clamped, drive, brake)

    def _fused_loads(self, ws, point, normal, pen, mu, in_contact, on_road, clamped, drive, brake, row, check):
        f, h = self._fused, self._implicit
        implicit = h is not None and drive is not None
        valid = implicit and h.memory is not None
        if drive is None:
            drive = brake = f.zeros
        record = row is not None
        which, index, group, value, basis, world, sca, touching, fresh = tire_step(
            ws.spin_axes, normal, point, ws.centers, ws.velocities, ws.carrier_rates, in_contact, on_road,
            pen, mu, ws.omega, ws.travel, ws.travel_rate, f.suspension, f.fk, f.ik, f.transient, f.smoothing,
            f.starts, f.u, f.v, self.tire_time, self.dt, implicit, h.memory if valid else f.prev, valid,
            f.mobility, drive, brake, ws.steer, record, row if record else f.row,
            self.monitor if check else None, clamped)
        return self._step_loads(which, index, value, basis, world, sca, touching, fresh, point, normal, mu,
                                on_road, clamped, ws, implicit, check)

    def _one_call(self) -> bool:
        """Whether a step is one compiled call (`contact_tire_step`): the compiled step, one
        contact method for all wheels, and records of the road and the method."""
        return self._fused is not None and len(self.groups) == 1 and self.groups[0].record is not None

    def _contact_tire_loads(self, wheels, drive_total, brake_total, implicit, row, check, call=None, out=None):
        """The step's contact, tire and suspension in one compiled call (`contact_tire_step`)
        from the driver's total torques: its packed answer (vec, basis, sca, flags), in
        ``out`` or in new arrays, and the step taken (`_take_step`). ``wheels``, ``call`` as
        `contact_tire_step`'s; ``implicit`` (a step, not a look, with steady-state tires): the
        slip forces implicit in the torques. None where the contact method refuses the inputs
        (the caller's path then raises)."""
        f, h = self._fused, self._implicit
        valid = implicit and h.memory is not None
        record = row is not None
        ok, which, index, _, value, fresh, *out = contact_tire_step(
            self._road_record, self.groups[0].record, wheels, f.suspension, f.fk, f.ik, f.transient, f.smoothing,
            f.starts, f.u, f.v, self.tire_time, self.dt, implicit, h.memory if valid else f.prev, valid,
            f.mobility, drive_total, brake_total, *self._power, record, row if record else f.row,
            self.monitor if check else None, call, out)
        if not ok:
            return None
        self._take_step(which, index, value, fresh, out[2], implicit, check)
        return out

    @staticmethod
    def _packed_loads(out, ws) -> StepLoads:
        """`StepLoads` of `contact_tire_step`'s packed answer ``out`` (views of its arrays)."""
        vec, basis, sca, flags = out
        return StepLoads(vec[VEC_FORCE], vec[VEC_MOMENT], vec[VEC_POINT], vec[VEC_NORMAL], sca[SCA_PEN], sca[SCA_FZ],
                         sca[SCA_KAPPA], sca[SCA_ALPHA], sca[SCA_MU], flags[FLAG_TOUCHING], flags[FLAG_ON_ROAD],
                         ws.centers, ws.spin_axes, basis, flags[FLAG_CLAMPED])

    def _take_step(self, which, index, value, fresh, sca, implicit, check) -> None:
        """A compiled step's answer taken: its non-finite Fiala input raised, the monitor's
        news kept for `_monitor`, the implicit memory and the suspension forces kept (copies:
        the loop's next step refills ``sca``, `tire_step`'s rows)."""
        h = self._implicit
        self._fresh = fresh if check else None
        if which >= 0:
            raise non_finite_input_error(which, index, value)
        if implicit:
            h.memory = sca[SCA_MEMORY].copy()
            h.vx, h.vy, h.fx, h.fy = h.memory
        self.suspension_force = sca[SCA_SUSPENSION].copy()

    def _step_loads(self, which, index, value, basis, world, sca, touching, fresh, point, normal, mu, on_road,
                    clamped, ws, implicit, check) -> StepLoads:
        """`StepLoads` of a compiled step's answer (`tire_step`'s: ``world`` the force and
        moment (N, N m, world), ``sca`` its rows), the step taken (`_take_step`)."""
        self._take_step(which, index, value, fresh, sca, implicit, check)
        return StepLoads(world[0], world[1], point, normal, sca[SCA_PEN], sca[SCA_FZ], sca[SCA_KAPPA],
                         sca[SCA_ALPHA], mu, touching, on_road, ws.centers, ws.spin_axes, basis, clamped)

    def _patches(self, ws):
        """The contact methods' answers for the four wheels: point, normal, penetration, mu,
        in_contact, on_road, clamped (None when the method does not say)."""
        if len(self.groups) == 1:
            g = self.groups[0]
            patch = g.contact.evaluate(self.road, ws.centers, ws.spin_axes)
            return (patch.point, patch.normal, patch.penetration, patch.mu, patch.in_contact, patch.on_road,
                    getattr(patch, "clamped", None))
        n4 = len(ws.centers)
        point, normal = np.empty((n4, 3)), np.empty((n4, 3))
        pen, mu = np.empty(n4), np.empty(n4)
        in_contact, on_road = np.empty(n4, bool), np.empty(n4, bool)
        clamped = np.zeros(n4, bool)
        for g in self.groups:
            i = g.index
            patch = g.contact.evaluate(self.road, ws.centers[i], ws.spin_axes[i])
            point[i], normal[i], pen[i], mu[i] = patch.point, patch.normal, patch.penetration, patch.mu
            in_contact[i], on_road[i] = patch.in_contact, patch.on_road
            clamped[i] = getattr(patch, "clamped", False)
        return point, normal, pen, mu, in_contact, on_road, clamped

    def _separate_loads(self, ws, point, normal, pen, mu, touching, on_road, clamped, drive, brake) -> StepLoads:
        """`tire_loads` by the separate functions (numpy or compiled each): the reference of
        `tire_step`."""
        g = self.groups[0]
        # ISO-W contact frame and the velocity of the wheel's material at the contact point
        basis, vx, vy, pen_rate, pen = contact_kinematics(ws.spin_axes, normal, point, ws.centers,
                                                          ws.velocities, ws.carrier_rates, touching, pen)
        implicit = self._implicit if drive is not None else None
        if len(self.groups) == 1:
            out = g.fiala.evaluate(pen, pen_rate, vx, vy, ws.omega,
                                   mu=mu, t=self.tire_time, dt=self.dt, state=g.state)
            fz, fx, fy, mz, my, kappa, alpha = out.fz, out.fx, out.fy, out.mz, out.my, out.kappa, out.alpha
            if implicit is not None and not g.fiala.tire.transient:
                lever, torque = spin_torques(basis, ws.spin_axes, point, ws.centers, fy, fz, my, mz)
                fx, fy = self.implicit_slip(g, out, vx, vy, ws.omega, pen, mu, drive, brake, lever, torque)
        else:
            res = np.empty((7, len(pen)))
            for g in self.groups:
                i = g.index
                out = g.fiala.evaluate(pen[i], pen_rate[i], vx[i], vy[i], ws.omega[i],
                                       mu=mu[i], t=self.tire_time, dt=self.dt, state=g.state)
                res[:, i] = (out.fz, out.fx, out.fy, out.mz, out.my, out.kappa, out.alpha)
                if implicit is not None and not g.fiala.tire.transient:
                    lever, torque = spin_torques(basis[i], ws.spin_axes[i], point[i], ws.centers[i],
                                                 out.fy, out.fz, out.my, out.mz)
                    res[1:3, i] = self.implicit_slip(g, out, vx[i], vy[i], ws.omega[i], pen[i], mu[i],
                                                     drive[i], brake[i], lever, torque)
            fz, fx, fy, mz, my, kappa, alpha = res
        if implicit is not None:
            implicit.remember(vx, vy, fx, fy)
        force, moment = tire_loads_to_world(basis, fx, fy, fz, my, mz)
        return StepLoads(force, moment, point, normal, pen, fz, kappa, alpha, mu, touching, on_road,
                         ws.centers, ws.spin_axes, basis, clamped)

    def _reset_implicit(self) -> None:
        if self._implicit is not None:
            self._implicit.reset()

    def implicit_slip(self, g: TireGroup, out, vx, vy, omega, pen, mu, drive, brake, lever, torque):
        """Fx, Fy of a steady-state tire group implicit in slip (`tireroad.tire.fiala` module doc).

        Mobility and drift of the slip velocities (`Fiala.implicit_forces`):

        - Vsy: the chassis' `chassis_mobility` bound; drift the change of Vy over the last step;
        - Vsx of a wheel the brake holds this step: the chassis' bound; drift the change of Vx
          over the last step plus ``Re omega`` (the spin the brake takes away);
        - Vsx of a turning wheel: the chassis' bound plus ``-Re lever / I`` (Re^2/I of the spin);
          drift the change of Vx over the last step minus Re times the spin change the known
          torques give at the last step's Fx in this step: ``dt (drive + brake + tire torque
          + lever Fx_prev) / I`` (`tireroad.vehicle.kernels.spin_torques`).

        The brake is the Coulomb friction PyBullet's spin motor is (target 0, force-limited):
        it holds the wheel when the torque that stops it within the step, ``-I omega/dt - drive -
        tire torque - lever Fx`` (Fx of the held wheel), is within its capacity, and gives the
        capacity with that torque's sign otherwise. On the first step after a reset the drift
        of Vx and Vy is zero and the previous force is the current one (an explicit step).
        """
        h, i, dt = self._implicit, g.index, self.dt
        n = len(i)
        r0 = g.fiala.tire.unloaded_radius
        re = r0 - np.minimum(np.maximum(pen, 0.0), r0)
        inertia = h.inertia[i]
        if h.vx is None:
            fx_prev, fy_prev, dvx, dvy = out.fx, out.fy, h.zeros[:n], h.zeros[:n]
        else:
            fx_prev, fy_prev, dvx, dvy = h.fx[i], h.fy[i], vx - h.vx[i], vy - h.vy[i]
        my = h.mobility_y[:n]

        slip = (vx - omega * re, vy)

        def forces(mx, dx):
            return g.fiala.implicit_forces(out, vx, slip, mu, self.tire_time, dt, (mx, my), (dx, dvy),
                                           (fx_prev, fy_prev))

        known = drive + torque
        free_mx = h.mobility_x[:n] - re * lever / inertia
        # a brake can hold a wheel only if it can stop it within the step (the tire's force
        # is below 2 Fz): else the wheel turns and the held case need not be solved
        stoppable = (brake > 0.0) & (np.abs(inertia * omega / dt) <= brake + np.abs(known)
                                     + 2.0 * np.abs(lever) * out.fz)
        if not stoppable.any():
            brake_torque = -np.sign(omega) * brake
            return forces(free_mx, dvx - re * dt * (known + brake_torque + lever * fx_prev) / inertia)
        fx_held, fy_held = forces(h.mobility_x[:n], dvx + re * omega)
        stop = -inertia * omega / dt - known - lever * fx_held
        held = (brake > 0.0) & (np.abs(stop) <= brake)
        brake_torque = np.minimum(np.maximum(stop, -brake), brake)
        fx, fy = forces(free_mx, dvx - re * dt * (known + brake_torque + lever * fx_prev) / inertia)
        return np.where(held, fx_held, fx), np.where(held, fy_held, fy)

    def _log_wheel_events(self, on_road, in_contact) -> None:
        """Events of wheels that left or came back on the road, lost or found contact this
        step (``in_contact``: touching, in contact and on the road, (4,) bool each)."""
        flags = on_road.tobytes() + in_contact.tobytes()
        if flags == self._flags:            # the usual step: nothing changed, one bytes compare
            return
        self._flags = flags
        for flag, prev, off_text, on_text in ((on_road, self._prev_on_road, "left the road",
                                               "back on the road"),
                                              (in_contact | ~on_road, self._prev_contact,
                                               "lost contact", "back in contact")):
            changed = flag != prev
            if changed.any():
                for i in np.flatnonzero(changed):
                    self.events.append({"t": round(self.t, 9), "wheel": CORNERS[i],
                                        "event": on_text if flag[i] else off_text})
                prev[...] = flag

    def _monitor(self, loads: StepLoads, ws, drive, brake) -> None:
        """The plausibility checks of this step (`tireroad.vehicle.monitor`); tire Fx, Fz in the
        contact frame (basis row 0 is its x axis). The compiled step ran them already
        (`tire_step`): then only its answer is reported (and ``loads`` may be None)."""
        if self._fresh is not None:
            fresh, self._fresh = self._fresh, None
            self.monitor.checked(self.t, fresh)
            return
        f = loads.force
        fx = np.einsum("ij,ij->i", f, loads.basis[:, 0])
        self.monitor.check(self.t, loads.penetration, loads.point, loads.centers, loads.spin_axes,
                           loads.in_contact, fx, loads.fz, ws.omega, ws.velocities,
                           drive + brake, loads.clamped)

    @property
    def loads(self) -> StepLoads | None:
        """The last step's tire loads (for the loop's one compiled call: copies of its answer,
        made on first access)."""
        if self._loads is None and self._loads_pending:
            self._loads = self._packed_loads([a.copy() for a in self._out], self.wheels)
        return self._loads

    @loads.setter
    def loads(self, value: StepLoads | None) -> None:
        self._loads, self._loads_pending = value, False

    @property
    def wheels(self) -> WheelStates | None:
        """The last step's wheel states (for the loop's one compiled call: copies of the rows
        it fills, made on first access)."""
        if self._wheels is None and self._loads_pending:
            self._wheels = _copied(self._ws)
        return self._wheels

    @property
    def chassis(self) -> ChassisState | None:
        """Chassis state of the last step (arrays, made on first access)."""
        if self._chassis is None and self._chassis_raw is not None:
            self._chassis = ChassisState.from_raw(self._chassis_raw)
        return self._chassis

    def _command(self, controls: Controls) -> None:
        """Steering and brake commands to PyBullet, only when they changed (both are kept by
        PyBullet's motors until changed)."""
        last = self._commanded
        if controls.steer != last.get("steer"):
            self.mb.set_steer_targets(self._steer_targets(controls.steer))
            last["steer"] = controls.steer
        self._set_brake_total(controls.brake_torque)

    def _set_brake_total(self, torque: float) -> None:
        if torque != self._commanded.get("brake"):
            self.mb.set_brakes(self.powertrain.brake(torque))
            self._commanded["brake"] = torque

    def _advance(self, controls=None, record: bool = True) -> None:
        """Compute every force from the current state, record, and step PyBullet once."""
        mb = self.mb
        raw = mb.chassis_raw()
        pos, _, rot, vel, _ = raw
        one = self._one_call()
        if one:                           # the step's call computes the wheel states into `_ws`
            state, ws = mb.state_vector(raw), self._ws
        else:
            ws = mb.wheel_states(raw)
        yaw = math.atan2(rot[3], rot[0])
        speed_fwd = rot[0] * vel[0] + rot[3] * vel[1] + rot[6] * vel[2]     # (R^T v)_x
        if controls is None:
            obs = DriverInput(self.t, pos[0], pos[1], yaw, speed_fwd)
            controls = self.driver.control(obs, self.dt)
        recording = record and self.writer is not None and self.steps % self.record_every == 0
        row = (self.writer.next_row()[CHASSIS_COLUMNS:].reshape(17, 4)
               if recording and self._fused is not None else None)
        loads = out = None
        if one:
            out = self._contact_tire_loads((state, *self._kinematics), controls.drive_torque,
                                           controls.brake_torque, self._implicit is not None, row, record,
                                           self._step_call, self._out)
        if out is not None:               # the answer's rows (views made once), one list each for PyBullet
            wheel_rows, efforts, on_road, touching = self._rows
            mb.apply_wheel_load_rows(*wheel_rows.tolist())
            self._command(controls)
            mb.apply_joint_effort_list(efforts.tolist())
            self._loads = self._wheels = None       # `loads`, `wheels` made from the answer when asked for
            self._loads_pending = True
            drive = brake = None          # the compiled step ran the monitor: `_monitor` reports only
        else:
            drive = self.powertrain.drive(controls.drive_torque, ws.omega)
            brake = self.powertrain.brake(controls.brake_torque)
            if self._implicit is None:
                loads = self.tire_loads(ws, row=row, check=record)
            else:
                loads = self.tire_loads(ws, drive, brake, row=row, check=record)
            mb.apply_wheel_loads(loads.force, loads.point, loads.moment)
            if self._fused is None:
                self.suspension_force = suspension_forces(ws.travel, ws.travel_rate, *self._suspension)
            self._command(controls)
            mb.apply_joint_efforts(-self.suspension_force, drive)
            self.loads, on_road, touching = loads, loads.on_road, loads.in_contact
        susp = self.suspension_force
        self._chassis_raw, self._chassis = raw, None
        if out is None:
            self._wheels = _copied(ws) if one else ws
        self.controls = controls
        if record:
            self._log_wheel_events(on_road, touching)
            self._monitor(loads, ws, drive, brake)
            if recording:
                self._record(raw, ws, loads, susp, controls, wheels_done=row is not None)
            if self.on_frame is not None and self.t >= self._next_frame - 1e-9:
                self.on_frame(self)
                self._next_frame += 1.0 / self.fps
        mb.step()
        self.tire_time += self.dt
        if record:
            self.distance += self.dt * math.hypot(vel[0], vel[1])
            self.t = (self.steps + 1) * self.dt
            self.steps += 1

    def _record(self, raw, ws, loads, susp, controls, wheels_done: bool = False) -> None:
        """Fill and commit the step's channel row (its wheel channels already in it when
        ``wheels_done``: `tire_step` wrote them)."""
        pos, _, rot, vel, ang = raw
        if self._prev_velocity is None:
            acc = (0.0, 0.0, 0.0)
        else:
            h = self.dt * self.record_every
            prev = self._prev_velocity
            acc = to_body(rot, ((vel[0] - prev[0]) / h, (vel[1] - prev[1]) / h, (vel[2] - prev[2]) / h))
        self._prev_velocity = vel
        row = self.writer.next_row()
        row[:CHASSIS_COLUMNS] = (self.t, self.distance, *pos, *euler_zyx_rows(rot), *to_body(rot, vel),
                                 math.hypot(vel[0], vel[1]), *to_body(rot, ang), *acc,
                                 controls.steer, controls.steer * self.vehicle.steering.ratio,
                                 controls.drive_torque, controls.brake_torque, controls.target_speed,
                                 self.driver.station, self.driver.lateral_error)
        # wheel channels grouped by quantity, corners inside (channel_layout)
        if not wheels_done:
            wheel_channels(row[CHASSIS_COLUMNS:].reshape(17, 4), loads.basis, ws.spin_axes, loads.force, loads.moment,
                           loads.point, loads.centers, loads.penetration, loads.kappa, loads.alpha, ws.omega,
                           ws.travel, susp, ws.steer, loads.in_contact)
        self.writer.commit()

    # -- settling and running -----------------------------------------------------------
    def initial_pose(self):
        """Chassis CG position and orientation on the road's plane under the static wheel positions."""
        x0, y0, yaw = self.start
        pos = self.vehicle.wheel_positions()
        c, s = math.cos(yaw), math.sin(yaw)
        wx = x0 + c * pos[:, 0] - s * pos[:, 1]
        wy = y0 + s * pos[:, 0] + c * pos[:, 1]
        z = self.road.height(wx, wy)
        if not np.all(np.isfinite(z)):
            from tireroad.roads.path import road_path
            off = [CORNERS[i] for i in np.flatnonzero(~np.isfinite(z))]
            try:
                ok = start_pose(self.road, self.vehicle, self.path or road_path(self.road))
                hint = f", e.g. start = ({ok[0]:.2f}, {ok[1]:.2f}, {ok[2]:.4f}) (the default start)"
            except SimulationError:
                hint = ""
            raise SimulationError(f"start position ({x0:g}, {y0:g}) m puts wheel(s) {', '.join(off)} off "
                                  f"the road; expected all four wheels on the road at the start{hint}",
                                  key="start")
        a = np.column_stack([np.ones(4), wx, wy])
        coef = np.linalg.lstsq(a, z, rcond=None)[0]
        n = np.array([-coef[1], -coef[2], 1.0])
        n /= np.linalg.norm(n)
        h = np.array([c, s, 0.0])
        xb = h - h.dot(n) * n
        xb /= np.linalg.norm(xb)
        yb = np.cross(n, xb)
        rot = np.column_stack([xb, yb, n])
        ground = np.array([x0, y0, coef[0] + coef[1] * x0 + coef[2] * y0])
        return ground + self.vehicle.chassis.cg_height * n, quaternion_from_matrix(rot), rot

    def settle(self) -> None:
        """Place the vehicle on the road at rest and let it settle (brakes held) before t = 0,
        then give it the maneuver's speed."""
        position, quat, rot = self.initial_pose()
        self.mb.reset(position, quat)
        self._reset_implicit()
        self._commanded.clear()                       # reset() dropped PyBullet's motor targets
        hold = Controls(0.0, 0.0, self.vehicle.brakes.max_torque, 0.0)
        for _ in range(int(round(self.settle_time / self.dt))):
            self._advance(hold, record=False)
        speed = self.maneuver.speed
        if speed > 0.0:
            cs = self.mb.chassis_state()
            ws = self.mb.wheel_states()
            heading = cs.rotation[:, 0]
            loads = self.tire_loads(ws)
            re = self.radius - loads.penetration
            self.mb.set_velocity(speed * heading, np.zeros(3), speed / re)
            self._reset_implicit()
            for g in self.groups:
                g.state.u[...] = 0.0
                g.state.v[...] = 0.0
        self._set_brake_total(0.0)
        self.settled = True

    def lift(self, height: float) -> None:
        """Raise the vehicle by ``height`` m along world z, at rest (drop tests)."""
        cs = self.mb.chassis_state()
        self.mb.move_base(cs.position + (0.0, 0.0, height), cs.quaternion)
        self._reset_implicit()
        for g in self.groups:
            g.state.u[...] = 0.0
            g.state.v[...] = 0.0

    def step(self) -> None:
        """One step of the maneuver (settles first if not done)."""
        if not self.settled:
            self.settle()
        self._advance()

    def run(self, duration: float | None = None, progress=None, distance: float | None = None) -> SimulationResult:
        """Run the maneuver for ``duration`` s (default the maneuver's) from t = 0.

        Parameters
        ----------
        progress : callable, optional
            ``progress(t, duration)`` about every 0.1 simulated s.
        distance : float, m, optional
            End the run as soon as the CG has moved this far along the driver's path
            (`Driver.travelled`), ``duration`` being the longest it may take.
        """
        duration = self.maneuver.duration if duration is None else float(duration)
        if not (math.isfinite(duration) and duration > 0):
            raise SimulationError(f"duration {duration!r} s; expected > 0")
        if not self.settled:
            with keyboard_interrupts():
                self.settle()
        n = int(round(duration / self.dt))
        every = max(1, int(round(0.1 / self.dt)))
        t0 = _time.perf_counter()
        with keyboard_interrupts() as pending:
            try:
                for k in range(n):
                    if pending:
                        raise KeyboardInterrupt
                    self._advance()
                    if distance is not None and self.driver.travelled >= distance:
                        self._healthy()
                        break
                    if k % every == 0:
                        if not self._healthy():
                            break
                        if progress is not None:
                            progress(self.t, duration)
                else:
                    self._healthy()
            finally:
                self.wall_time += _time.perf_counter() - t0
                if self.writer is not None:
                    self.writer.flush()
        return self.result()

    def _healthy(self) -> bool:
        cs = self.mb.chassis_state()
        if not (np.all(np.isfinite(cs.position)) and np.all(np.isfinite(cs.velocity))):
            self.stop_reason = f"numerical instability at t = {self.t:.3f} s (non-finite chassis state)"
        elif cs.rotation[2, 2] < ROLLOVER_COS:
            self.stop_reason = f"vehicle rolled over at t = {self.t:.3f} s"
        if self.stop_reason:
            self.events.append({"t": round(self.t, 9), "wheel": None, "event": self.stop_reason})
            return False
        return True

    def result(self) -> SimulationResult:
        channels, path = None, None
        if self.writer is not None:
            if self.writer.kept:
                channels = self.writer.arrays()
            if self.writer.path is not None:
                path = str(self.writer.path)
        return SimulationResult(channels, path, list(self.events), self.stop_reason, self.summary(),
                                list(self.monitor.events))

    def summary(self) -> dict:
        sim_time = self.t
        return {"vehicle": self.vehicle.name, "vehicle_file": self.vehicle.path,
                "road": getattr(self.road, "path", None), "road_kind": getattr(self.road, "kind", None),
                "maneuver": self.maneuver.name, "maneuver_params": dict(self.maneuver.params),
                "speed_kmh": self.maneuver.speed * 3.6, "contact": self.contact_name,
                "dt_s": self.dt, "settle_s": self.settle_time, "simulated_s": sim_time,
                "steps": self.steps, "wall_s": self.wall_time,
                "real_time_factor": sim_time / self.wall_time if self.wall_time > 0 else None,
                "distance_m": self.distance, "start_x_y_yaw": list(self.start),
                "path": self.driver.track.name, "warnings": list(self.warnings),
                "stop_reason": self.stop_reason,
                "events": len(self.events), "suspects": self.monitor.summary()}

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
        self.mb.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def simulate(vehicle: Vehicle, road, maneuver: Maneuver | str | None = None, duration: float | None = None,
             **options) -> SimulationResult:
    """Build a `Simulation`, settle, run it and close it; options as `Simulation`."""
    with Simulation(vehicle, road, maneuver, **options) as sim:
        return sim.run(duration)
