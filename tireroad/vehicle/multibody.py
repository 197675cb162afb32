"""The vehicle as a PyBullet multibody: URDF built from a `Vehicle`, forces applied explicitly.

Structure (one URDF, the chassis is the base, its frame at the sprung CG)::

    chassis ─┬─ {c}_suspension (prismatic, chassis z, + = bump) ─ {c}_upright
             │     └─ {c}_steer (revolute, z through the wheel centre; steered axles only) ─ {c}_knuckle
             │           └─ {c}_spin (continuous, y = the vehicle's left) ─ {c}_wheel
             └─ ... for c in FL, FR, RL, RR

Nothing has a collision shape and no ground is loaded: PyBullet computes no contact
at all, the tire forces (applied here, at the contact point, in the world frame) are
the only road forces. Springs, dampers, anti-roll bars and bump stops are joint forces
computed by the caller (`tireroad.vehicle.simulation`) and applied with TORQUE_CONTROL every
step; the default velocity motors are switched off. Two joints keep a motor on purpose:
the steering joints are position servos (a steering rack is stiff), and a brake is the
spin joint's velocity motor with target 0 and its force limit set to the brake torque
(an implicit Coulomb friction that holds a locked wheel exactly, with no chatter).

PyBullet traps guarded here (each has a test in tests/test_multibody.py):

- joints are capped at ``maxJointVelocity`` = 100 rad/s by default (115 km/h on a 0.32 m
  wheel): raised to `MAX_JOINT_VELOCITY`;
- links without a collision shape get a near-zero inertia unless the URDF inertia is used,
  and ``changeDynamics(localInertiaDiagonal=...)`` together with other arguments silently
  drops it: inertia is set alone and read back (`MultibodyError` if it does not stick);
- multibodies have default linear and angular damping (0.04): set to zero, a coasting car
  or a spinning wheel would otherwise lose speed to a force that is not in the model;
- ``applyExternalForce`` and TORQUE_CONTROL efforts are cleared after every step: applied
  again every step;
- in ``LINK_FRAME`` a force position is relative to the link's centre-of-mass frame: only
  ``WORLD_FRAME`` is used;
- ``applyExternalForce`` in ``WORLD_FRAME`` takes the moment arm from the link's cached
  frame, one step old on links without a collision shape: `apply_wheel_loads` refreshes the
  frames first (one ``getLinkState`` with forward kinematics). The wheel states themselves
  are computed from the chassis and joint states (`wheel_states`), not read from the links.
"""

from __future__ import annotations

import os
import tempfile
from itertools import chain
from operator import itemgetter
from dataclasses import dataclass

import numpy as np

from tireroad.vehicle.bullet import disconnect_quietly, import_pybullet
from tireroad.errors import SimulationError
from tireroad.vehicle.kernels import spin_axes_from_quaternions, wheel_kinematics  # noqa: F401
from tireroad.formats.channels import CORNERS
from tireroad.vehicle.model import AXLE_OF_CORNER, GRAVITY, Vehicle

MAX_JOINT_VELOCITY = 1000.0     # rad/s on every joint (PyBullet default 100 rad/s)
STEER_SERVO_TORQUE = 1.0e4      # N m, force limit of the steering position servos
STEER_POSITION_GAIN = 0.3       # PyBullet position-servo gains (dimensionless, per step)
STEER_VELOCITY_GAIN = 1.0
KNUCKLE_MASS_SHARE = 0.1        # share of the unsprung mass in the steering knuckle
UPRIGHT_RADIUS_OF_GYRATION = 0.15   # m, inertia of the non-spinning unsprung parts
TRAVEL_LIMIT_MARGIN = 0.05      # m: hard joint limits this far beyond the bump stops
_POSITION_AND_RATE = itemgetter(0, 1)   # of a getJointStates entry


class MultibodyError(SimulationError):
    """PyBullet did not take a setting the model depends on."""


@dataclass
class WheelStates:
    """World-frame kinematics of the four wheels (FL, FR, RL, RR).

    Attributes
    ----------
    centers : ndarray (4,3), m
    spin_axes : ndarray (4,3), unit, pointing to the vehicle's left
    velocities : ndarray (4,3), m/s, of the wheel centres
    carrier_rates : ndarray (4,3), rad/s, angular velocity of the non-spinning knuckle
    omega : ndarray (4,), rad/s, spin relative to the knuckle, > 0 rolling forward
    travel, travel_rate : ndarray (4,), m and m/s, suspension (+ bump)
    steer : ndarray (4,), rad, road-wheel angle (+ left), 0 on unsteered corners
    """

    centers: np.ndarray
    spin_axes: np.ndarray
    velocities: np.ndarray
    carrier_rates: np.ndarray
    omega: np.ndarray
    travel: np.ndarray
    travel_rate: np.ndarray
    steer: np.ndarray


@dataclass
class ChassisState:
    """World-frame state of the chassis (sprung CG).

    position (3,) m; quaternion (4,) x y z w; rotation (3,3) body-to-world;
    velocity (3,) m/s; angular_velocity (3,) rad/s.
    """

    position: np.ndarray
    quaternion: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray

    @classmethod
    def from_raw(cls, raw) -> "ChassisState":
        """From `MultibodyVehicle.chassis_raw`'s tuples."""
        pos, q, rot, v, w = raw
        return cls(np.array(pos), np.array(q), np.array(rot).reshape(3, 3), np.array(v), np.array(w))


# ---------------------------------------------------------------------------- URDF
def _inertial(mass: float, ixx: float, iyy: float, izz: float) -> str:
    return (f'<inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{mass:.9g}"/>'
            f'<inertia ixx="{ixx:.9g}" iyy="{iyy:.9g}" izz="{izz:.9g}" ixy="0" ixz="0" iyz="0"/></inertial>')


def link_masses(vehicle: Vehicle) -> dict[str, np.ndarray]:
    """Mass (kg) and inertia diagonal (kg m^2) of each corner's links, (4,) and (4,3) arrays.

    The unsprung mass is split into the wheel (``wheel_mass``, spin inertia from the
    file, the other two axes half of it, a thin disc), the knuckle (steered corners,
    `KNUCKLE_MASS_SHARE`) and the upright (the rest).
    """
    unsprung = vehicle.corner_axle("unsprung_mass")
    wheel = vehicle.corner_axle("wheel_mass")
    steered = vehicle.steered
    knuckle = np.where(steered, KNUCKLE_MASS_SHARE * unsprung, 0.0)
    upright = unsprung - wheel - knuckle
    spin = vehicle.corner_axle("wheel_spin_inertia")
    k2 = UPRIGHT_RADIUS_OF_GYRATION ** 2
    return {"wheel": wheel, "knuckle": knuckle, "upright": upright,
            "wheel_inertia": np.column_stack([spin / 2, spin, spin / 2]),
            "knuckle_inertia": np.column_stack([knuckle * k2] * 3),
            "upright_inertia": np.column_stack([upright * k2] * 3)}


def build_urdf(vehicle: Vehicle) -> str:
    """The URDF text of the vehicle (inspection: ``tireroad vehicle FILE --urdf OUT``).

    Visual shapes only (a box body, cylinder wheels); no collision shapes. Renders hide
    these and draw the `tireroad.render.body` meshes at the same frames instead.
    """
    c = vehicle.chassis
    pos = vehicle.wheel_positions()
    m = link_masses(vehicle)
    steered = vehicle.steered
    tracks = vehicle.corner_axle("track")
    length = vehicle.wheelbase + 1.0
    width = float(tracks.max())
    lines = ['<?xml version="1.0"?>', f'<robot name="{vehicle.name}">',
             '  <!-- tireroad: built from ' + os.path.basename(vehicle.path) + '; no collision shapes: '
             'tire forces are the only road forces -->',
             '  <material name="body"><color rgba="0.2 0.4 0.8 1"/></material>',
             '  <material name="tire"><color rgba="0.1 0.1 0.1 1"/></material>',
             f'  <link name="chassis">{_inertial(c.mass, *c.inertia)}'
             f'<visual><origin xyz="{(c.cg_to_front_axle - vehicle.cg_to_rear_axle) / 2:.6g} 0 0.1"/>'
             f'<geometry><box size="{length:.4g} {width:.4g} 0.6"/></geometry>'
             '<material name="body"/></visual></link>']
    for i, corner in enumerate(CORNERS):
        ax = vehicle.axles[AXLE_OF_CORNER[i]]
        tire = ax.tire
        x, y, z = pos[i]
        lo = -(ax.travel_rebound + TRAVEL_LIMIT_MARGIN)
        hi = ax.travel_bump + TRAVEL_LIMIT_MARGIN
        lines.append(f'  <link name="{corner}_upright">{_inertial(m["upright"][i], *m["upright_inertia"][i])}</link>')
        lines.append(f'  <joint name="{corner}_suspension" type="prismatic"><parent link="chassis"/>'
                     f'<child link="{corner}_upright"/><origin xyz="{x:.9g} {y:.9g} {z:.9g}" rpy="0 0 0"/>'
                     f'<axis xyz="0 0 1"/><limit lower="{lo:.6g}" upper="{hi:.6g}" effort="1e7" '
                     f'velocity="{MAX_JOINT_VELOCITY:g}"/><dynamics damping="0" friction="0"/></joint>')
        parent = f"{corner}_upright"
        if steered[i]:
            lim = vehicle.steering.max_angle * 1.2
            lines.append(f'  <link name="{corner}_knuckle">{_inertial(m["knuckle"][i], *m["knuckle_inertia"][i])}</link>')
            lines.append(f'  <joint name="{corner}_steer" type="revolute"><parent link="{parent}"/>'
                         f'<child link="{corner}_knuckle"/><origin xyz="0 0 0" rpy="0 0 0"/>'
                         f'<axis xyz="0 0 1"/><limit lower="{-lim:.6g}" upper="{lim:.6g}" effort="1e7" '
                         f'velocity="{MAX_JOINT_VELOCITY:g}"/><dynamics damping="0" friction="0"/></joint>')
            parent = f"{corner}_knuckle"
        lines.append(f'  <link name="{corner}_wheel">{_inertial(m["wheel"][i], *m["wheel_inertia"][i])}'
                     f'<visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry>'
                     f'<cylinder radius="{tire.unloaded_radius:.6g}" length="{tire.width:.6g}"/></geometry>'
                     '<material name="tire"/></visual></link>')
        lines.append(f'  <joint name="{corner}_spin" type="continuous"><parent link="{parent}"/>'
                     f'<child link="{corner}_wheel"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>'
                     f'<limit effort="1e7" velocity="{MAX_JOINT_VELOCITY:g}"/>'
                     '<dynamics damping="0" friction="0"/></joint>')
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- multibody
class MultibodyVehicle:
    """A `Vehicle` in its own PyBullet DIRECT client.

    Parameters
    ----------
    vehicle : Vehicle
    dt : float, s
        Fixed step.
    gravity : float, m/s^2
    client_setup : callable, optional
        ``client_setup(client_id)``, run right after ``connect`` and before any body is
        created: where a renderer loads its EGL plugin (`tireroad.render.renderer.prepare_client`;
        the plugin only shows bodies created after it). An exception disconnects the
        client and propagates.
    """

    def __init__(self, vehicle: Vehicle, dt: float = 1e-3, gravity: float = GRAVITY, client_setup=None):
        p = import_pybullet()
        self.p = p
        self.vehicle = vehicle
        self.dt = float(dt)
        self.client = p.connect(p.DIRECT)
        cid = self.client
        p.resetSimulation(physicsClientId=cid)
        if client_setup is not None:
            try:
                client_setup(cid)
            except BaseException:
                self.close()
                raise
        p.setGravity(0.0, 0.0, -gravity, physicsClientId=cid)
        p.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSubSteps=0,
                                    deterministicOverlappingPairs=1, physicsClientId=cid)
        self.urdf = build_urdf(vehicle)
        fd, path = tempfile.mkstemp(suffix=".urdf", prefix="tireroad_")
        try:
            with os.fdopen(fd, "w") as fh:
                fh.write(self.urdf)
            self.body = p.loadURDF(path, basePosition=[0, 0, 1], useFixedBase=False,
                                   flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        finally:
            os.unlink(path)
        if self.body < 0:
            raise MultibodyError("PyBullet could not load the vehicle URDF", vehicle.path)
        names = {}
        for j in range(p.getNumJoints(self.body, physicsClientId=cid)):
            info = p.getJointInfo(self.body, j, physicsClientId=cid)
            names[info[1].decode()] = j
        self.joint_index = names
        self.suspension_joints = [names[f"{c}_suspension"] for c in CORNERS]
        self.spin_joints = [names[f"{c}_spin"] for c in CORNERS]
        self.wheel_links = self.spin_joints          # a joint's child link has the joint's index
        self.steered = vehicle.steered
        self.steer_joints = [names[f"{c}_steer"] for c, s in zip(CORNERS, self.steered) if s]
        self._steer_slots = np.flatnonzero(self.steered)
        n = len(self.steer_joints)
        self._steer_servo = dict(targetVelocities=[0.0] * n, forces=[STEER_SERVO_TORQUE] * n,
                                 positionGains=[STEER_POSITION_GAIN] * n, velocityGains=[STEER_VELOCITY_GAIN] * n)
        self._state_joints = self.suspension_joints + self.spin_joints + self.steer_joints
        self._effort_joints = self.suspension_joints + self.spin_joints
        self._state_size = 18 + 2 * len(self._state_joints)       # chassis, then joint states
        self._wheel_offsets = self._joint_frames()
        self._configure_dynamics()
        self._motors_off()
        self._last_brake = None
        self._last_steer = None

    # -- setup --------------------------------------------------------------------------
    def _configure_dynamics(self) -> None:
        """Zero damping, raised velocity cap, inertia set alone and read back (module docstring)."""
        p, cid, body = self.p, self.client, self.body
        m = link_masses(self.vehicle)
        expected = {-1: tuple(self.vehicle.chassis.inertia)}
        for i, c in enumerate(CORNERS):
            expected[self.joint_index[f"{c}_suspension"]] = tuple(m["upright_inertia"][i])
            expected[self.joint_index[f"{c}_spin"]] = tuple(m["wheel_inertia"][i])
            if self.steered[i]:
                expected[self.joint_index[f"{c}_steer"]] = tuple(m["knuckle_inertia"][i])
        p.changeDynamics(body, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=cid)
        for link, inertia in expected.items():
            # alone: combined with other arguments PyBullet drops localInertiaDiagonal
            p.changeDynamics(body, link, localInertiaDiagonal=list(inertia), physicsClientId=cid)
            if link >= 0:
                p.changeDynamics(body, link, maxJointVelocity=MAX_JOINT_VELOCITY, physicsClientId=cid)
                p.changeDynamics(body, link, linearDamping=0.0, angularDamping=0.0,
                                 jointDamping=0.0, physicsClientId=cid)
        for link, inertia in expected.items():
            got = p.getDynamicsInfo(body, link, physicsClientId=cid)[2]
            if not np.allclose(got, inertia, rtol=1e-6):
                raise MultibodyError(f"PyBullet kept inertia {got} on link {link}; expected {inertia}",
                                     self.vehicle.path)
        self.expected_inertia = expected

    def _motors_off(self) -> None:
        """Switch the default velocity motors off on every joint."""
        p = self.p
        joints = list(range(p.getNumJoints(self.body, physicsClientId=self.client)))
        p.setJointMotorControlArray(self.body, joints, p.VELOCITY_CONTROL, targetVelocities=[0.0] * len(joints),
                                    forces=[0.0] * len(joints), physicsClientId=self.client)

    # -- pose ---------------------------------------------------------------------------
    def reset(self, position, quaternion=(0.0, 0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0),
              angular_velocity=(0.0, 0.0, 0.0), travel=None, spin_speed=None, steer=None) -> None:
        """Place the vehicle: chassis CG pose and velocity (world), joint positions and rates.

        travel (4,) m, spin_speed (4,) rad/s, steer (4,) rad; default zeros.
        """
        p, cid, body = self.p, self.client, self.body
        p.resetBasePositionAndOrientation(body, list(map(float, position)), list(map(float, quaternion)),
                                          physicsClientId=cid)
        p.resetBaseVelocity(body, list(map(float, velocity)), list(map(float, angular_velocity)),
                            physicsClientId=cid)
        travel = np.zeros(4) if travel is None else np.asarray(travel, float)
        spin = np.zeros(4) if spin_speed is None else np.asarray(spin_speed, float)
        steer = np.zeros(4) if steer is None else np.asarray(steer, float)
        for i in range(4):
            p.resetJointState(body, self.suspension_joints[i], float(travel[i]), 0.0, physicsClientId=cid)
            p.resetJointState(body, self.spin_joints[i], 0.0, float(spin[i]), physicsClientId=cid)
        for k, i in enumerate(self._steer_slots):
            p.resetJointState(body, self.steer_joints[k], float(steer[i]), 0.0, physicsClientId=cid)
        self._last_steer = None
        self._last_brake = None

    def set_velocity(self, velocity, angular_velocity, spin_speed) -> None:
        """Set the chassis velocity (world, m/s and rad/s) and the wheel spins (4,) rad/s, keeping
        the pose and the joint positions; suspension and steering rates are zeroed."""
        p, cid, body = self.p, self.client, self.body
        p.resetBaseVelocity(body, list(map(float, velocity)), list(map(float, angular_velocity)),
                            physicsClientId=cid)
        for joint, w in zip(self.spin_joints, spin_speed):
            q = p.getJointState(body, joint, physicsClientId=cid)[0]
            p.resetJointState(body, joint, q, float(w), physicsClientId=cid)
        for joint in self.suspension_joints + self.steer_joints:
            q = p.getJointState(body, joint, physicsClientId=cid)[0]
            p.resetJointState(body, joint, q, 0.0, physicsClientId=cid)

    def move_base(self, position, quaternion) -> None:
        """Move the chassis (joint positions kept) and stop everything."""
        p = self.p
        p.resetBasePositionAndOrientation(self.body, list(map(float, position)), list(map(float, quaternion)),
                                          physicsClientId=self.client)
        self.set_velocity((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), np.zeros(4))

    # -- state --------------------------------------------------------------------------
    def chassis_state(self) -> ChassisState:
        return ChassisState.from_raw(self.chassis_raw())

    def chassis_raw(self) -> tuple:
        """Chassis state as PyBullet gives it: (position, quaternion, rotation, velocity,
        angular velocity), tuples of floats; rotation is the body-to-world matrix, 9 floats
        row by row. The cheap form for the loop; `chassis_state` wraps it in arrays."""
        p, cid, body = self.p, self.client, self.body
        pos, q = p.getBasePositionAndOrientation(body, cid)      # positional: keywords cost ~0.2 us a call
        v, w = p.getBaseVelocity(body, cid)
        return pos, q, p.getMatrixFromQuaternion(q, cid), v, w

    def wheel_states(self, chassis=None) -> WheelStates:
        """Wheel kinematics from the chassis state and one getJointStates, by the URDF's forward
        kinematics (`tireroad.vehicle.kernels.wheel_kinematics`; equal to PyBullet's
        ``getLinkStates(computeLinkVelocity=1, computeForwardKinematics=1)`` to round-off
        (tests/test_simulation_kernels.py), without its ~9 us call and the conversion of its
        tuples).

        chassis : `chassis_raw`'s tuple of this instant, if the caller has read it; else read here.
        """
        return WheelStates(*wheel_kinematics(self.state_vector(chassis), self._wheel_offsets, self._steer_slots))

    def state_vector(self, chassis=None) -> np.ndarray:
        """`wheel_kinematics`' input: the chassis state and one getJointStates in one vector
        (``chassis`` as `wheel_states`')."""
        pos, _, rot, v, w = self.chassis_raw() if chassis is None else chassis
        joints = self.p.getJointStates(self.body, self._state_joints, self.client)
        return np.fromiter(chain(pos, rot, v, w, *map(_POSITION_AND_RATE, joints)), float, self._state_size)

    def kinematics_constants(self) -> tuple:
        """`wheel_kinematics`' constants after the state vector: (offsets, steer_slots)."""
        return self._wheel_offsets, self._steer_slots

    def _joint_frames(self) -> np.ndarray:
        """Suspension joint origins (4,3) m in the chassis frame, as PyBullet loaded them, after
        checking the chain `wheel_kinematics` assumes: unrotated joint frames, suspension along
        chassis z, steering about z and spin about y at the wheel centre, links' centres of mass
        at their frames (`MultibodyError` otherwise)."""
        p, cid, body = self.p, self.client, self.body
        expected_axis = {"suspension": (0.0, 0.0, 1.0), "steer": (0.0, 0.0, 1.0), "spin": (0.0, 1.0, 0.0)}
        offsets = np.zeros((4, 3))
        for name, j in self.joint_index.items():
            info = p.getJointInfo(body, j, physicsClientId=cid)
            corner, kind = name.split("_", 1)
            origin, orn = np.array(info[14]), np.array(info[15])
            dyn = p.getDynamicsInfo(body, j, physicsClientId=cid)
            ok = (np.allclose(info[13], expected_axis[kind], rtol=0, atol=1e-15)
                  and np.allclose(orn, (0.0, 0.0, 0.0, 1.0), rtol=0, atol=1e-15)
                  and np.allclose(dyn[3], 0.0, rtol=0, atol=1e-15)
                  and (kind == "suspension" or np.allclose(origin, 0.0, rtol=0, atol=1e-15)))
            if not ok:
                raise MultibodyError(f"joint {name}: frame {tuple(origin)} {tuple(orn)}, axis {info[13]}; "
                                     "expected the chain of build_urdf", self.vehicle.path)
            if kind == "suspension":
                offsets[CORNERS.index(corner)] = origin
        if not np.allclose(p.getDynamicsInfo(body, -1, physicsClientId=cid)[3], 0.0, rtol=0, atol=1e-15):
            raise MultibodyError("chassis centre of mass off its frame; expected build_urdf's", self.vehicle.path)
        return offsets

    # -- inputs -------------------------------------------------------------------------
    def apply_wheel_loads(self, forces: np.ndarray, points: np.ndarray, torques: np.ndarray) -> None:
        """Forces (4,3) N at world points (4,3) m and torques (4,3) N m on the wheels, world frame.

        Cleared by PyBullet after the next step: call every step. PyBullet takes a WORLD_FRAME
        force's moment arm from the link's cached frame, which (no collision shapes) is as of
        the start of the last step: one getLinkState with forward kinematics (it recomputes
        every link's frame) brings the frames to the current state first.
        """
        self.apply_wheel_load_rows(forces.tolist(), points.tolist(), torques.tolist())

    def apply_wheel_load_rows(self, forces: list, points: list, torques: list) -> None:
        """`apply_wheel_loads` of lists (4 lists of 3 floats each): the loop's form."""
        p, cid, body = self.p, self.client, self.body
        p.getLinkState(body, self.wheel_links[0], 0, 1, cid)     # computeForwardKinematics=1
        wf = p.WORLD_FRAME
        apply_force, apply_torque = p.applyExternalForce, p.applyExternalTorque
        for link, f, x, m in zip(self.wheel_links, forces, points, torques):
            apply_force(body, link, f, x, wf, cid)
            apply_torque(body, link, m, wf, cid)

    def apply_joint_efforts(self, suspension_force: np.ndarray, spin_torque: np.ndarray) -> None:
        """Suspension joint forces (4,) N (on the wheel, + up) and spin torques (4,) N m (+ forward).

        Cleared by PyBullet after the next step: call every step.
        """
        self.apply_joint_effort_list(np.asarray(suspension_force, float).tolist()
                                     + np.asarray(spin_torque, float).tolist())

    def apply_joint_effort_list(self, efforts: list) -> None:
        """`apply_joint_efforts` of one list: the 4 suspension forces, then the 4 spin torques."""
        p = self.p
        p.setJointMotorControlArray(self.body, self._effort_joints, p.TORQUE_CONTROL, forces=efforts,
                                    physicsClientId=self.client)

    def set_brakes(self, torque: np.ndarray) -> None:
        """Brake torque capacity (4,) N m >= 0 (velocity motor to 0, force-limited); kept until changed."""
        torque = np.asarray(torque, float)
        if self._last_brake is not None and np.array_equal(torque, self._last_brake):
            return
        p = self.p
        p.setJointMotorControlArray(self.body, self.spin_joints, p.VELOCITY_CONTROL,
                                    targetVelocities=[0.0] * 4, forces=torque.tolist(),
                                    physicsClientId=self.client)
        self._last_brake = torque.copy()

    def set_steer(self, angles: np.ndarray) -> None:
        """Road-wheel angles (4,) rad (+ left); unsteered corners ignored; kept until changed."""
        self.set_steer_targets(np.asarray(angles, float)[self._steer_slots].tolist())

    def set_steer_targets(self, targets: list) -> None:
        """`set_steer` of the steering joints' angles alone, a list in ``steer_joints`` order."""
        if not self.steer_joints or targets == self._last_steer:
            return
        self.p.setJointMotorControlArray(self.body, self.steer_joints, self.p.POSITION_CONTROL,
                                         targetPositions=targets, physicsClientId=self.client, **self._steer_servo)
        self._last_steer = targets

    def step(self) -> None:
        self.p.stepSimulation(self.client)

    def close(self) -> None:
        if self.client is not None:
            try:
                disconnect_quietly(self.p, self.client)
            except Exception:   # already disconnected
                pass
            self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass
