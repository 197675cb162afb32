"""The simulation loop's own per-step arithmetic, batched over the four wheels.

Everything between the PyBullet calls, the contact method and the Fiala model:

- `wheel_kinematics`: chassis and joint states (PyBullet) -> wheel centres, spin axes,
  velocities, knuckle rates, spin, suspension travel and steer (the URDF's forward kinematics);
- `contact_kinematics`: contact frame (ISO-W) and the velocity of the wheel's material at
  the contact point in it;
- `tire_loads_to_world`: Fiala forces and moments from the contact frame to the world;
- `suspension_forces`: spring, damper, bump/rebound stops and anti-roll bar;
- `spin_torques`: what the tire loads do to the wheel spin (the implicit slip of steady-state
  tires, `tireroad.vehicle.simulation`);
- `wheel_channels`: the recorded per-wheel channels (wheel-centre loads, as a wheel force
  transducer reads them, and the rest) written into a channel row;
- `tire_step`: all of the above between the contact patch and PyBullet in one compiled call
  (contact kinematics, Fiala with its transient state, the implicit slip with the brake,
  the world loads, suspension forces, the channel row), compiled only: its numpy
  counterpart is the sequence of the separate functions (`tireroad.vehicle.simulation`).

Each function has a numpy version (the reference, used where numba is missing or
``TIREROAD_JIT=0``) and a compiled one (`tireroad.jit.kernel`) with the same formulas in
the same order; four wheels are a few dozen numbers, where numpy spends its time in per-call
overhead (about 1 us per operation) rather than arithmetic. ``tests/test_simulation_kernels.py``
holds the two against each other. The public functions dispatch on `tireroad.jit.ENABLED`.
"""

from __future__ import annotations

import math

import numpy as np

from tireroad import jit
from tireroad.jit import kernel
from tireroad.tire.fiala import (SMOOTHING_END, fiala_kernel, implicit_kernel, scalar_max, scalar_min,
                                  scalar_sign)
from tireroad.vehicle.monitor import checks_kernel

_XI = np.array([1, 2, 0])
_YI = np.array([2, 0, 1])
ARB_SIDE = np.array([1.0, -1.0, 1.0, -1.0])     # anti-roll bar push: + on the left wheels
ARB_LEFT = np.array([0, 0, 2, 2])
ARB_RIGHT = np.array([1, 1, 3, 3])


# ------------------------------------------------------------------ numpy reference
def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (N,3) arrays (cheaper than np.cross for small N)."""
    return a[:, _XI] * b[:, _YI] - a[:, _YI] * b[:, _XI]


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (N,3) arrays, (N,)."""
    return np.einsum("ij,ij->i", a, b)


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.sqrt(dot(v, v))[:, None]


def spin_axes_from_quaternions(q: np.ndarray) -> np.ndarray:
    """Local y axis of frames with quaternions ``q`` (N,4) x y z w, in the world, (N,3)."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.column_stack([2.0 * (x * y - w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + w * x)])


def _wheel_kinematics_numpy(s, offsets, steer_slots):
    pos, rot, v, w = s[0:3], s[3:12].reshape(3, 3), s[12:15], s[15:18]
    qs = s[18:].reshape(-1, 2)
    travel, rate, omega = qs[:4, 0], qs[:4, 1], qs[4:8, 1]
    steer, steer_rate = np.zeros(4), np.zeros(4)
    steer[steer_slots] = qs[8:, 0]
    steer_rate[steer_slots] = qs[8:, 1]
    ez = rot[:, 2]
    lz = offsets[:, 2] + travel
    # chassis CG -> wheel centre, R (offset + travel z), summed in the kernel's order
    arm = offsets[:, 0:1] * rot[:, 0] + offsets[:, 1:2] * rot[:, 1] + lz[:, None] * rot[:, 2]
    centers = pos + arm
    vel = v + cross(np.broadcast_to(w, arm.shape), arm) + rate[:, None] * ez
    axes = -np.sin(steer)[:, None] * rot[:, 0] + np.cos(steer)[:, None] * rot[:, 1]
    rates = w + steer_rate[:, None] * ez
    return (centers, axes, vel, rates, omega, travel.copy(), rate.copy(), steer)


def _contact_kinematics_numpy(spin_axes, normal, point, centers, velocities, carrier_rates,
                              touching, pen):
    ex = unit(cross(spin_axes, normal))
    basis = np.stack([ex, cross(normal, ex), normal], axis=1)       # (4, 3 axes, 3)
    r = point - centers
    vc = velocities + cross(carrier_rates, r)
    v = np.einsum("nij,nj->ni", basis, vc)                           # vx, vy, vn
    return basis, v[:, 0].copy(), v[:, 1].copy(), -v[:, 2], np.where(touching, pen, 0.0)


def _tire_loads_to_world_numpy(basis, fx, fy, fz, my, mz):
    force = np.einsum("ni,nij->nj", np.column_stack([fx, fy, fz]), basis)
    moment = np.einsum("ni,nij->nj", np.column_stack([np.zeros_like(my), my, mz]), basis)
    return force, moment


def _suspension_forces_numpy(travel, rate, preload, k_spring, c_bump, c_rebound, k_arb,
                             bump_limit, rebound_limit, k_stop):
    spring = preload + k_spring * travel
    damper = np.where(rate > 0.0, c_bump, c_rebound) * rate
    stops = k_stop * (np.maximum(travel - bump_limit, 0.0) - np.maximum(-travel - rebound_limit, 0.0))
    diff = travel[ARB_LEFT] - travel[ARB_RIGHT]
    arb = k_arb * diff * ARB_SIDE
    return spring + damper + stops + arb


def _wheel_centre_loads_numpy(basis, spin_axes, force, moment, point, centers):
    ex = basis[:, 0]
    frame = np.stack([ex, spin_axes, cross(ex, spin_axes)], axis=1)
    m_centre = moment + cross(point - centers, force)
    return np.einsum("nij,nj->ni", frame, force), np.einsum("nij,nj->ni", frame, m_centre)


def _spin_torques_numpy(basis, spin_axes, point, centers, fy, fz, my, mz):
    r = point - centers
    lever = dot(spin_axes, cross(r, basis[:, 0]))
    rest = fy[:, None] * basis[:, 1] + fz[:, None] * basis[:, 2]
    torque = dot(spin_axes, cross(r, rest)) + my * dot(spin_axes, basis[:, 1]) + mz * dot(spin_axes, basis[:, 2])
    return lever, torque


def _wheel_channels_numpy(out, basis, spin_axes, force, moment, point, centers, pen, kappa, alpha,
                          omega, travel, susp, steer, in_contact):
    wf, wm = _wheel_centre_loads_numpy(basis, spin_axes, force, moment, point, centers)
    out[0:3] = wf.T
    out[3:6] = wm.T
    out[6:9] = point.T
    out[9:17] = (pen, kappa, alpha, omega, travel, susp, steer, in_contact)


# ------------------------------------------------------------------ compiled kernels
@kernel
def _wheel_kinematics_kernel(s, offsets, steer_slots):
    n = offsets.shape[0]
    vec = np.empty((4, n, 3))           # centers, axes, velocities, carrier rates: one box, views
    sca = np.empty((4, n))              # omega, travel, travel rate, steer
    _wheel_kinematics_into(s, offsets, steer_slots, vec, sca)
    return vec, sca


@kernel
def _wheel_kinematics_into(s, offsets, steer_slots, vec, sca):
    """`wheel_kinematics` into ``vec`` (4, n, 3) and ``sca`` (4, n), its rows as `step_wheels`'."""
    n = offsets.shape[0]
    steer_rate = np.zeros(n)
    for i in range(n):
        sca[3, i] = 0.0
    for k in range(steer_slots.shape[0]):
        sca[3, steer_slots[k]] = s[18 + 2 * (8 + k)]
        steer_rate[steer_slots[k]] = s[19 + 2 * (8 + k)]
    w0, w1, w2 = s[15], s[16], s[17]
    for i in range(n):
        travel, rate = s[18 + 2 * i], s[19 + 2 * i]
        sca[0, i] = s[19 + 2 * (4 + i)]
        sca[1, i] = travel
        sca[2, i] = rate
        l0, l1, l2 = offsets[i, 0], offsets[i, 1], offsets[i, 2] + travel
        c, sn = math.cos(sca[3, i]), math.sin(sca[3, i])
        for k in range(3):              # row k of the body-to-world matrix
            r0, r1, r2 = s[3 + 3 * k], s[4 + 3 * k], s[5 + 3 * k]
            vec[0, i, k] = l0 * r0 + l1 * r1 + l2 * r2      # arm, world (centre added below)
            vec[1, i, k] = -sn * r0 + c * r1
        a0, a1, a2 = vec[0, i, 0], vec[0, i, 1], vec[0, i, 2]
        vec[2, i, 0] = s[12] + (w1 * a2 - w2 * a1) + rate * s[5]
        vec[2, i, 1] = s[13] + (w2 * a0 - w0 * a2) + rate * s[8]
        vec[2, i, 2] = s[14] + (w0 * a1 - w1 * a0) + rate * s[11]
        for k in range(3):
            vec[0, i, k] = s[k] + vec[0, i, k]
            vec[3, i, k] = s[15 + k] + steer_rate[i] * s[5 + 3 * k]


@kernel
def _contact_kinematics_kernel(spin_axes, normal, point, centers, velocities, carrier_rates,
                               touching, pen):
    n = spin_axes.shape[0]
    basis = np.empty((n, 3, 3))
    rows = np.empty((4, n))             # vx, vy, pen_rate, pen: one box, row views
    vx, vy, pen_rate, pen_out = rows[0], rows[1], rows[2], rows[3]
    for i in range(n):
        s0, s1, s2 = spin_axes[i, 0], spin_axes[i, 1], spin_axes[i, 2]
        n0, n1, n2 = normal[i, 0], normal[i, 1], normal[i, 2]
        e0 = s1 * n2 - s2 * n1
        e1 = s2 * n0 - s0 * n2
        e2 = s0 * n1 - s1 * n0
        length = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        e0, e1, e2 = e0 / length, e1 / length, e2 / length
        l0 = n1 * e2 - n2 * e1
        l1 = n2 * e0 - n0 * e2
        l2 = n0 * e1 - n1 * e0
        basis[i, 0, 0], basis[i, 0, 1], basis[i, 0, 2] = e0, e1, e2
        basis[i, 1, 0], basis[i, 1, 1], basis[i, 1, 2] = l0, l1, l2
        basis[i, 2, 0], basis[i, 2, 1], basis[i, 2, 2] = n0, n1, n2
        r0 = point[i, 0] - centers[i, 0]
        r1 = point[i, 1] - centers[i, 1]
        r2 = point[i, 2] - centers[i, 2]
        w0, w1, w2 = carrier_rates[i, 0], carrier_rates[i, 1], carrier_rates[i, 2]
        v0 = velocities[i, 0] + (w1 * r2 - w2 * r1)
        v1 = velocities[i, 1] + (w2 * r0 - w0 * r2)
        v2 = velocities[i, 2] + (w0 * r1 - w1 * r0)
        vx[i] = e0 * v0 + e1 * v1 + e2 * v2
        vy[i] = l0 * v0 + l1 * v1 + l2 * v2
        pen_rate[i] = -(n0 * v0 + n1 * v1 + n2 * v2)
        pen_out[i] = pen[i] if touching[i] else 0.0
    return basis, rows


@kernel
def _tire_loads_to_world_kernel(basis, fx, fy, fz, my, mz):
    n = basis.shape[0]
    force = np.empty((n, 3))
    moment = np.empty((n, 3))
    for i in range(n):
        for k in range(3):
            force[i, k] = fx[i] * basis[i, 0, k] + fy[i] * basis[i, 1, k] + fz[i] * basis[i, 2, k]
            moment[i, k] = 0.0 * basis[i, 0, k] + my[i] * basis[i, 1, k] + mz[i] * basis[i, 2, k]
    return force, moment


@kernel
def _suspension_forces_kernel(travel, rate, preload, k_spring, c_bump, c_rebound, k_arb,
                              bump_limit, rebound_limit, k_stop):
    n = travel.shape[0]
    out = np.empty(n)
    for i in range(n):
        t, r = travel[i], rate[i]
        spring = preload[i] + k_spring[i] * t
        damper = (c_bump[i] if r > 0.0 else c_rebound[i]) * r
        stops = k_stop[i] * (max(t - bump_limit[i], 0.0) - max(-t - rebound_limit[i], 0.0))
        left = (i // 2) * 2
        side = 1.0 if i % 2 == 0 else -1.0
        arb = k_arb[i] * (travel[left] - travel[left + 1]) * side
        out[i] = spring + damper + stops + arb
    return out


@kernel
def _spin_torques_kernel(basis, spin_axes, point, centers, fy, fz, my, mz):
    n = basis.shape[0]
    out = np.empty((2, n))
    for i in range(n):
        s0, s1, s2 = spin_axes[i, 0], spin_axes[i, 1], spin_axes[i, 2]
        r0 = point[i, 0] - centers[i, 0]
        r1 = point[i, 1] - centers[i, 1]
        r2 = point[i, 2] - centers[i, 2]
        e0, e1, e2 = basis[i, 0, 0], basis[i, 0, 1], basis[i, 0, 2]
        out[0, i] = s0 * (r1 * e2 - r2 * e1) + s1 * (r2 * e0 - r0 * e2) + s2 * (r0 * e1 - r1 * e0)
        f0 = fy[i] * basis[i, 1, 0] + fz[i] * basis[i, 2, 0]
        f1 = fy[i] * basis[i, 1, 1] + fz[i] * basis[i, 2, 1]
        f2 = fy[i] * basis[i, 1, 2] + fz[i] * basis[i, 2, 2]
        out[1, i] = (s0 * (r1 * f2 - r2 * f1) + s1 * (r2 * f0 - r0 * f2) + s2 * (r0 * f1 - r1 * f0)
                     + my[i] * (s0 * basis[i, 1, 0] + s1 * basis[i, 1, 1] + s2 * basis[i, 1, 2])
                     + mz[i] * (s0 * basis[i, 2, 0] + s1 * basis[i, 2, 1] + s2 * basis[i, 2, 2]))
    return out


@kernel
def _wheel_channels_kernel(out, basis, spin_axes, force, moment, point, centers, pen, kappa, alpha,
                           omega, travel, susp, steer, in_contact):
    for i in range(basis.shape[0]):
        e0, e1, e2 = basis[i, 0, 0], basis[i, 0, 1], basis[i, 0, 2]
        s0, s1, s2 = spin_axes[i, 0], spin_axes[i, 1], spin_axes[i, 2]
        z0 = e1 * s2 - e2 * s1
        z1 = e2 * s0 - e0 * s2
        z2 = e0 * s1 - e1 * s0
        f0, f1, f2 = force[i, 0], force[i, 1], force[i, 2]
        r0 = point[i, 0] - centers[i, 0]
        r1 = point[i, 1] - centers[i, 1]
        r2 = point[i, 2] - centers[i, 2]
        m0 = moment[i, 0] + (r1 * f2 - r2 * f1)
        m1 = moment[i, 1] + (r2 * f0 - r0 * f2)
        m2 = moment[i, 2] + (r0 * f1 - r1 * f0)
        out[0, i] = e0 * f0 + e1 * f1 + e2 * f2
        out[1, i] = s0 * f0 + s1 * f1 + s2 * f2
        out[2, i] = z0 * f0 + z1 * f1 + z2 * f2
        out[3, i] = e0 * m0 + e1 * m1 + e2 * m2
        out[4, i] = s0 * m0 + s1 * m1 + s2 * m2
        out[5, i] = z0 * m0 + z1 * m1 + z2 * m2
        out[6, i] = point[i, 0]
        out[7, i] = point[i, 1]
        out[8, i] = point[i, 2]
        out[9, i] = pen[i]
        out[10, i] = kappa[i]
        out[11, i] = alpha[i]
        out[12, i] = omega[i]
        out[13, i] = travel[i]
        out[14, i] = susp[i]
        out[15, i] = steer[i]
        out[16, i] = 1.0 if in_contact[i] else 0.0


@kernel
def _implicit_group(out_fx, out_fy, fz, alpha, vx, vy, omega, pen, mu, lever, torque, drive, brake,
                    mob_x, mob_y, inertia, prev, valid, r0, smooth, dt, ik):
    """`Simulation.implicit_slip` of one steady-state tire group: (fx, fy), the same formulas
    in the same order (``prev`` rows: last step's vx, vy, fx, fy; ``valid`` False after a reset)."""
    n = fz.shape[0]
    re, dvx, dvy = np.empty(n), np.zeros(n), np.zeros(n)
    fx_prev, fy_prev = np.empty(n), np.empty(n)
    vsx, free_mx, known = np.empty(n), np.empty(n), np.empty(n)
    any_stop = False
    for i in range(n):
        re[i] = r0 - scalar_min(scalar_max(pen[i], 0.0), r0)
        if valid:
            fx_prev[i], fy_prev[i] = prev[2, i], prev[3, i]
            dvx[i], dvy[i] = vx[i] - prev[0, i], vy[i] - prev[1, i]
        else:
            fx_prev[i], fy_prev[i] = out_fx[i], out_fy[i]
        vsx[i] = vx[i] - omega[i] * re[i]
        known[i] = drive[i] + torque[i]
        free_mx[i] = mob_x[i] - re[i] * lever[i] / inertia[i]
        if brake[i] > 0.0 and abs(inertia[i] * omega[i] / dt) <= brake[i] + abs(known[i]) + 2.0 * abs(lever[i]) * fz[i]:
            any_stop = True
    drift = np.empty(n)
    if not any_stop:
        for i in range(n):
            brake_torque = -scalar_sign(omega[i]) * brake[i]
            drift[i] = dvx[i] - re[i] * dt * (known[i] + brake_torque + lever[i] * fx_prev[i]) / inertia[i]
        return implicit_kernel(fz, alpha, vx, vsx, vy, mu, free_mx, mob_y, drift, dvy, fx_prev, fy_prev,
                               smooth, dt, ik)
    held_dx = np.empty(n)
    for i in range(n):
        held_dx[i] = dvx[i] + re[i] * omega[i]
    fx_held, fy_held = implicit_kernel(fz, alpha, vx, vsx, vy, mu, mob_x, mob_y, held_dx, dvy, fx_prev,
                                       fy_prev, smooth, dt, ik)
    held = np.empty(n, np.bool_)
    for i in range(n):
        stop = -inertia[i] * omega[i] / dt - known[i] - lever[i] * fx_held[i]
        held[i] = brake[i] > 0.0 and abs(stop) <= brake[i]
        brake_torque = scalar_min(scalar_max(stop, -brake[i]), brake[i])
        drift[i] = dvx[i] - re[i] * dt * (known[i] + brake_torque + lever[i] * fx_prev[i]) / inertia[i]
    fx, fy = implicit_kernel(fz, alpha, vx, vsx, vy, mu, free_mx, mob_y, drift, dvy, fx_prev, fy_prev,
                             smooth, dt, ik)
    for i in range(n):
        if held[i]:
            fx[i], fy[i] = fx_held[i], fy_held[i]
    return fx, fy


@kernel
def _tire_step_kernel(spin_axes, normal, point, centers, velocities, carrier_rates, in_contact, on_road,
                      pen_in, mu, omega, travel, travel_rate, susp, fk, ik, transient, smoothing, starts,
                      u, v, t, dt, implicit, prev, valid, mob, drive, brake, steer, record, row,
                      check, clamped, has_clamped, stepped, lim, prev_f, prev_d, runs, active, new, values):
    n = spin_axes.shape[0]
    touching = np.empty(n, np.bool_)
    for i in range(n):
        touching[i] = in_contact[i] and on_road[i]
    basis, kin = _contact_kinematics_kernel(spin_axes, normal, point, centers, velocities, carrier_rates,
                                            touching, pen_in)
    vx, vy, pen_rate, pen = kin[0], kin[1], kin[2], kin[3]
    sca = np.empty((10, n))             # pen fz kappa alpha susp | vx vy fx fy (the implicit memory) | my
    fz, kappa, alpha = sca[1], sca[2], sca[3]
    fx, fy, my = sca[7], sca[8], sca[9]
    mz = np.empty(n)
    sca[0] = pen
    sca[5] = vx
    sca[6] = vy
    for gi in range(starts.shape[0] - 1):
        a, b = starts[gi], starts[gi + 1]
        smooth = 1.0
        if smoothing[gi]:
            d = min(max(t / SMOOTHING_END, 0.0), 1.0)
            smooth = d * d * (3.0 - 2.0 * d)
        which, index, g_fz, g_fx, g_fy, g_mz, g_my, g_kappa, g_alpha = fiala_kernel(
            pen[a:b], pen_rate[a:b], vx[a:b], vy[a:b], omega[a:b], mu[a:b], pen[a:b], False,
            u[a:b], v[a:b], transient[a], dt, smooth, fk[a])
        if which >= 0:
            value = (pen[a + index] if which == 0 else pen_rate[a + index] if which == 1 else
                     vx[a + index] if which == 2 else vy[a + index] if which == 3 else
                     omega[a + index] if which == 4 else mu[a + index])
            return which, index, gi, value, basis, np.zeros((2, n, 3)), sca, touching, False
        if implicit and not transient[a]:
            lt = _spin_torques_kernel(basis[a:b], spin_axes[a:b], point[a:b], centers[a:b], g_fy, g_fz,
                                      g_my, g_mz)
            g_fx, g_fy = _implicit_group(g_fx, g_fy, g_fz, g_alpha, vx[a:b], vy[a:b], omega[a:b], pen[a:b],
                                         mu[a:b], lt[0], lt[1], drive[a:b], brake[a:b], mob[0, a:b],
                                         mob[1, a:b], mob[2, a:b], prev[:, a:b], valid, fk[a, 0], smooth,
                                         dt, ik[a])
        for k in range(b - a):
            fz[a + k], fx[a + k], fy[a + k] = g_fz[k], g_fx[k], g_fy[k]
            mz[a + k], my[a + k] = g_mz[k], g_my[k]
            kappa[a + k], alpha[a + k] = g_kappa[k], g_alpha[k]
    force, moment = _tire_loads_to_world_kernel(basis, fx, fy, fz, my, mz)
    sca[4] = _suspension_forces_kernel(travel, travel_rate, susp[0], susp[1], susp[2], susp[3], susp[4],
                                       susp[5], susp[6], susp[7])
    loads = np.empty((2, n, 3))
    loads[0] = force
    loads[1] = moment
    if record:
        _wheel_channels_kernel(row, basis, spin_axes, force, moment, point, centers, pen, kappa, alpha,
                               omega, travel, sca[4], steer, touching)
    fresh = False
    if check:
        fx_c, torque = np.empty(n), np.empty(n)
        for i in range(n):
            fx_c[i] = force[i, 0] * basis[i, 0, 0] + force[i, 1] * basis[i, 0, 1] + force[i, 2] * basis[i, 0, 2]
            torque[i] = drive[i] + brake[i]
        fresh = checks_kernel(pen, point, centers, spin_axes, touching, fx_c, fz, omega, velocities, torque,
                              clamped, True, has_clamped, stepped, lim, prev_f, prev_d, runs, active, new,
                              values) > 0
    return -1, -1, -1, 0.0, basis, loads, sca, touching, fresh


# ------------------------------------------------------------------ public, dispatching
def wheel_kinematics(s: np.ndarray, offsets: np.ndarray, steer_slots: np.ndarray):
    """Wheel kinematics from the chassis state and the joint states (forward kinematics of the
    vehicle's URDF, `tireroad.vehicle.multibody.build_urdf`).

    Chain per corner: chassis -> prismatic suspension along chassis z at ``offsets`` -> steering
    revolute about z (steered corners) -> spin about y, all joint frames unrotated and the
    steering and spin joints at the wheel centre. So the wheel centre is the CG plus
    ``R (offset + travel z)``, its velocity ``v + w x arm + travel_rate R z``, the spin axis
    ``R Rz(steer) y`` and the knuckle's angular velocity ``w + steer_rate R z``.

    Parameters
    ----------
    s : ndarray (18 + 2 (8 + S),)
        Chassis CG position (m), body-to-world rotation (9, row by row), velocity (m/s) and
        angular velocity (rad/s), world frame; then position and rate of the 4 suspension
        (m, m/s), 4 spin (rad, rad/s) and S steering joints (rad, rad/s), in that order.
    offsets : ndarray (4,3), m
        Suspension joint origins in the chassis frame (wheel centres at zero travel).
    steer_slots : ndarray (S,) int
        Corners of the steering joints.

    Returns
    -------
    centers, spin_axes, velocities, carrier_rates : ndarray (4,3)
        m, unit, m/s, rad/s (the knuckle's rate: wheel rate minus the spin about its axis).
    omega, travel, travel_rate, steer : ndarray (4,)
        rad/s, m, m/s, rad.
    """
    if jit.ENABLED:
        vec, sca = _wheel_kinematics_kernel(s, offsets, steer_slots)
        return vec[0], vec[1], vec[2], vec[3], sca[0], sca[1], sca[2], sca[3]
    return _wheel_kinematics_numpy(s, offsets, steer_slots)


def contact_kinematics(spin_axes, normal, point, centers, velocities, carrier_rates, touching, pen):
    """Contact frame and contact-point velocities of the four wheels.

    Parameters
    ----------
    spin_axes, normal, point, centers, velocities, carrier_rates : ndarray (4,3)
        Unit, unit, m, m, m/s, rad/s (world frame).
    touching : ndarray (4,) bool
    pen : ndarray (4,), m

    Returns
    -------
    basis : ndarray (4,3,3)
        Rows x (heading, normalize(spin x normal)), y = normal x x, z = normal.
    vx, vy : ndarray (4,), m/s
        Velocity of the wheel's (non-spinning) material at the contact point, contact frame.
    pen_rate : ndarray (4,), m/s
        Minus its normal component (> 0 compressing).
    pen : ndarray (4,), m
        Penetration, 0 where not touching.
    """
    if jit.ENABLED:
        basis, rows = _contact_kinematics_kernel(spin_axes, normal, point, centers, velocities,
                                                 carrier_rates, touching, pen)
        return basis, rows[0], rows[1], rows[2], rows[3]
    return _contact_kinematics_numpy(spin_axes, normal, point, centers, velocities, carrier_rates,
                                     touching, pen)


def tire_loads_to_world(basis, fx, fy, fz, my, mz):
    """Force (Fx, Fy, Fz) and moment (0, My, Mz) of the contact frame in the world, (4,3) each."""
    if jit.ENABLED:
        return _tire_loads_to_world_kernel(basis, fx, fy, fz, my, mz)
    return _tire_loads_to_world_numpy(basis, fx, fy, fz, my, mz)


def suspension_forces(travel, rate, preload, k_spring, c_bump, c_rebound, k_arb, bump_limit,
                      rebound_limit, k_stop) -> np.ndarray:
    """Spring + damper + bump/rebound stops + anti-roll bar, (4,) N, + in compression.

    Parameters
    ----------
    travel, rate : ndarray (4,), m and m/s, + bump
    preload : ndarray (4,), N, spring force at zero travel (the static corner load)
    k_spring, k_arb, k_stop : ndarray (4,), N/m
    c_bump, c_rebound : ndarray (4,), N s/m, damper rate for rate > 0 and rate <= 0
    bump_limit, rebound_limit : ndarray (4,), m, travel where the stops begin

    The anti-roll bar pushes each wheel of an axle (FL/FR, RL/RR) by ``k_arb`` times the
    left-right travel difference, + on the left wheel.
    """
    if jit.ENABLED:
        return _suspension_forces_kernel(travel, rate, preload, k_spring, c_bump, c_rebound, k_arb,
                                         bump_limit, rebound_limit, k_stop)
    return _suspension_forces_numpy(travel, rate, preload, k_spring, c_bump, c_rebound, k_arb,
                                    bump_limit, rebound_limit, k_stop)


def spin_torques(basis, spin_axes, point, centers, fy, fz, my, mz):
    """How the tire loads turn each wheel about its spin axis, (4,) each.

    Parameters
    ----------
    basis : ndarray (4,3,3)
        Contact frames (`contact_kinematics`).
    spin_axes, point, centers : ndarray (4,3)
        Unit, m, m (world).
    fy, fz, my, mz : ndarray (4,)
        N, N, N m, N m in the contact frame.

    Returns
    -------
    lever : ndarray (4,), m
        Spin-axis torque per N of Fx at the contact point, ``s . (r x x_c)`` (about -Re).
    torque : ndarray (4,), N m
        Spin-axis torque of everything but Fx: ``s . (r x (Fy y_c + Fz n) + My y_c + Mz n)``.
    """
    if jit.ENABLED:
        out = _spin_torques_kernel(basis, spin_axes, point, centers, fy, fz, my, mz)
        return out[0], out[1]
    return _spin_torques_numpy(basis, spin_axes, point, centers, fy, fz, my, mz)


def wheel_centre_loads(basis, spin_axes, force, moment, point, centers):
    """Six wheel-centre loads as a wheel force transducer reads them, (4,3) N and (4,3) N m.

    The tire's force and moment (world, at the contact point) moved to the wheel centre, in the
    non-rotating wheel frame x = contact x (heading), y = spin axis (left), z = x cross y.
    (numpy; the recording path uses `wheel_channels`.)
    """
    return _wheel_centre_loads_numpy(basis, spin_axes, force, moment, point, centers)


def wheel_channels(out, basis, spin_axes, force, moment, point, centers, pen, kappa, alpha, omega,
                   travel, susp, steer, in_contact) -> None:
    """Write the 17 recorded quantities of each wheel into ``out`` (17, 4), quantity-major.

    Rows: Fx Fy Fz Mx My Mz (`wheel_centre_loads`), contact x y z, penetration, kappa, alpha,
    omega, travel, suspension force, steer, in_contact (1.0 / 0.0), in the order of
    `tireroad.vehicle.simulation.channel_layout`.
    """
    if jit.ENABLED:
        _wheel_channels_kernel(out, basis, spin_axes, force, moment, point, centers, pen, kappa, alpha,
                               omega, travel, susp, steer, in_contact)
    else:
        _wheel_channels_numpy(out, basis, spin_axes, force, moment, point, centers, pen, kappa, alpha,
                              omega, travel, susp, steer, in_contact)


def tire_step(spin_axes, normal, point, centers, velocities, carrier_rates, in_contact, on_road, pen, mu,
              omega, travel, travel_rate, susp, fk, ik, transient, smoothing, starts, u, v, t, dt,
              implicit, prev, valid, mob, drive, brake, steer, record, row, monitor=None, clamped=None):
    """Everything of one step between the contact patch and PyBullet, in one compiled call.

    In order, the same formulas as the separate functions: `contact_kinematics`; per tire group
    (wheels ``starts[g]:starts[g+1]``) the Fiala model (`tireroad.tire.fiala.fiala_kernel`,
    transient deflections ``u``, ``v`` (4,) updated in place) and, for steady-state tires when
    ``implicit``, `spin_torques` and the implicit slip with the brake
    (`tireroad.vehicle.simulation.Simulation.implicit_slip`); `tire_loads_to_world`;
    `suspension_forces`; when ``record`` the wheel channels into ``row`` (17, 4) as
    `wheel_channels`; and with a ``monitor`` (`tireroad.vehicle.monitor.Monitor`) its checks of
    the step (`Monitor.check`: Fx along the contact x axis, drive plus brake torque,
    ``clamped`` the contact guard's flags or None), whose new events the caller then reports
    with ``monitor.checked(t, fresh)``.

    Parameters
    ----------
    spin_axes, normal, point, centers, velocities, carrier_rates : ndarray (4,3)
    in_contact, on_road : ndarray (4,) bool; pen, mu, omega, travel, travel_rate : ndarray (4,)
    susp : ndarray (8,4)
        `suspension_forces`' preload ... k_stop, one row each.
    fk : ndarray (4,15); ik : ndarray (4,5)
        Each wheel's `Fiala.kernel_constants` and implicit constants.
    transient : ndarray (4,) bool; smoothing : ndarray (G,) bool; starts : ndarray (G+1,) int
    t, dt : float, s
        Tire time (smoothing) and step.
    implicit : bool
        Steady-state slip implicit (drive and brake given).
    prev : ndarray (4,4)
        Last step's vx, vy, fx, fy; ``valid`` False after a reset (an explicit step).
    mob : ndarray (3,4)
        Mobility x, y (1/kg) and wheel spin inertia (kg m^2).
    drive, brake : ndarray (4,), N m
    steer : ndarray (4,), rad (recorded only)
    record : bool; row : ndarray (17,4)

    Returns
    -------
    which, index, group, value
        -1, -1, -1, 0.0, or the first non-finite Fiala input (`fiala.INPUTS` position, tire index
        within its group, group, value): then nothing else is valid.
    basis : ndarray (4,3,3)
    loads : ndarray (2,4,3)
        World force (N) and moment (N m) at the contact point.
    sca : ndarray (10,4)
        pen, fz, kappa, alpha, suspension force, then vx, vy, fx, fy (the next step's ``prev``), my.
    touching : ndarray (4,) bool
    fresh : bool
        The monitor found new suspect events (False without a monitor).
    """
    check = monitor is not None
    state = monitor.kernel_state() if check else _NO_MONITOR
    has_clamped = clamped is not None
    return _tire_step_kernel(spin_axes, normal, point, centers, velocities, carrier_rates, in_contact,
                             on_road, pen, mu, omega, travel, travel_rate, susp, fk, ik, transient, smoothing,
                             starts, u, v, float(t), float(dt), implicit, prev, valid, mob, drive, brake,
                             steer, record, row, check, clamped if has_clamped else in_contact, has_clamped,
                             *state)


# `Monitor.kernel_state` of no monitor (4 wheels): the compiled step's arguments when it checks nothing
_NO_MONITOR = (False, np.zeros((8, 4)), np.zeros((2, 4)), np.zeros((2, 4)), np.zeros((2, 4), np.int64),
               np.zeros((6, 4), bool), np.zeros((6, 4), bool), np.zeros((6, 4)))


@kernel
def powertrain_torques(drive_total, brake_total, omega, shares, limits):
    """`tireroad.vehicle.driver.Powertrain`'s drive and brake: per-wheel drive torques (4,) N m
    from the total (>= 0, at most the maximum torque and, at the driven wheels' mean spin,
    the maximum power) and brake torque capacities (4,) N m; ``shares``, ``limits`` as
    `Powertrain.kernel_constants`."""
    n = omega.shape[0]
    torque = min(max(drive_total, 0.0), limits[0])
    if torque > 0.0:
        w = 0.0
        for i in range(n):
            w += abs(omega[i]) * shares[1, i]
        if w > 1e-6:
            torque = min(torque, limits[1] / w)
    brake = min(max(brake_total, 0.0), limits[2])
    drive_out, brake_out = np.empty(n), np.empty(n)
    for i in range(n):
        drive_out[i] = torque * shares[0, i]
        brake_out[i] = brake * shares[2, i]
    return drive_out, brake_out


# rows of `contact_tire_step`'s packed answer: ``vec`` (4, n, 3), ``sca`` (14, n), ``flags`` (4, n)
VEC_FORCE, VEC_POINT, VEC_MOMENT, VEC_NORMAL = range(4)     # force, point, moment: applyExternalForce's order
SCA_PEN, SCA_FZ, SCA_KAPPA, SCA_ALPHA, SCA_SUSPENSION = range(5)
SCA_MEMORY = slice(5, 9)                                   # vx, vy, fx, fy: the next step's ``prev``
SCA_MY, SCA_MU = 9, 10
SCA_EFFORTS = slice(11, 13)                                # -suspension force, drive: the joint efforts
SCA_DRIVE, SCA_BRAKE = 12, 13
FLAG_IN_CONTACT, FLAG_ON_ROAD, FLAG_CLAMPED, FLAG_TOUCHING = range(4)


def step_answer(n: int):
    """New arrays for `contact_tire_step`'s packed answer of ``n`` wheels: vec (4, n, 3),
    basis (n, 3, 3), sca (14, n), flags (4, n) bool, zeros."""
    return np.zeros((4, n, 3)), np.zeros((n, 3, 3)), np.zeros((14, n)), np.zeros((4, n), np.bool_)


def step_wheels(n: int):
    """New arrays for the wheel states `contact_tire_step` computes from the multibody's
    state: vec (4, n, 3) (centers, spin axes, velocities, carrier rates) and sca (4, n)
    (omega, travel, travel rate, steer), `wheel_kinematics`' arrays in rows."""
    return np.zeros((4, n, 3)), np.zeros((4, n))


def contact_tire_step(road, method, wheels, susp, fk, ik, transient, smoothing, starts, u, v, t, dt, implicit,
                      prev, valid, mob, drive_total, brake_total, shares, limits, record, row, monitor=None,
                      call=None, out=None):
    """The powertrain (`powertrain_torques`), the contact patch
    (`tireroad.contact.fused.contact_patch`, the road's query inside) and `tire_step` in one
    compiled call: the step of a vehicle whose wheels share one contact method, from the
    wheel states and the driver's total torques to the loads.

    ``wheels``: the wheel states, `tireroad.vehicle.multibody.WheelStates`' arrays (centers,
    spin_axes, velocities, carrier_rates, omega, travel, travel_rate, steer); or (s, offsets,
    steer_slots, vec, sca): the multibody's state vector and its geometry, from which the call
    computes them first (`wheel_kinematics`) into `step_wheels`' vec, sca. The loop's form:
    it saves the kinematics' own call and its arrays.

    ``road``, ``method``: the records of `tireroad.roads.compiled.kernel_road` and
    `tireroad.contact.fused.method_record`; ``drive_total``, ``brake_total`` (N m) and
    ``shares``, ``limits`` (`Powertrain.kernel_constants`) for the per-wheel torques, which
    `tire_step` takes when ``implicit`` (else zeros, as for a look at the state); the rest
    as `tire_step`.

    The answer comes packed in four arrays, their rows named by the ``VEC_``, ``SCA_`` and
    ``FLAG_`` constants of this module: ``out`` (`step_answer`'s arrays, filled in place), or
    new ones. Each array a compiled call hands back costs about 0.6 us (the allocation, the
    boxing): a loop passes the same ``out`` every step and makes its views of the rows once.

    Returns
    -------
    ok : bool
        False where the contact method refuses the inputs: nothing else is valid, and the
        caller evaluates the method, which raises.
    which, index, group, value
        As `tire_step`: the first non-finite Fiala input, or -1, -1, -1, 0.0.
    fresh : bool
        As `tire_step`.
    vec : ndarray (4, n, 3)
        World force (N) and point (m) of the contact, moment (N m) about it, road normal.
    basis : ndarray (n, 3, 3)
        Contact frame rows.
    sca : ndarray (14, n)
        `tire_step`'s ``sca`` (pen, fz, kappa, alpha, suspension force, vx, vy, fx, fy, my),
        then mu, the suspension joint effort (-suspension force, N), the drive and brake
        torques (N m, `powertrain_torques`).
    flags : ndarray (4, n) bool
        in_contact, on_road, clamped (the contact guard's), touching (in contact and on the road).

    ``call``: what calls the kernel, by default its dispatcher; a loop whose every call has
    the same argument types passes a `tireroad.jit.PinnedCall` of ``contact_tire_step.kernel``
    (``contact_tire_step.state_kernel`` for the state vector's form of ``wheels``).
    """
    check = monitor is not None
    state = monitor.kernel_state() if check else _NO_MONITOR
    out = step_answer(fk.shape[0]) if out is None else out
    kernel = call or (_contact_tire_step_kernel if len(wheels) == 8 else _state_step_kernel)
    answer = kernel(road, method, *wheels, susp, fk, ik, transient, smoothing, starts, u, v, float(t), float(dt),
                    implicit, prev, valid, mob, float(drive_total), float(brake_total), shares, limits, record, row,
                    check, *state, *out)
    return (*answer, *out)


if jit.ENABLED:
    from tireroad.contact.fused import contact_patch

    @kernel
    def _contact_tire_step_kernel(road, method, centers, spin_axes, velocities, carrier_rates, omega, travel,
                                  travel_rate, steer, susp, fk, ik, transient, smoothing, starts, u, v, t, dt,
                                  implicit, prev, valid, mob, drive_total, brake_total, shares, limits, record, row,
                                  check, stepped, lim, prev_f, prev_d, runs, active, new, values,
                                  vec, basis_o, sca, flags):
        n = omega.shape[0]
        drive, brake = powertrain_torques(drive_total, brake_total, omega, shares, limits)
        ok, point, normal, pen, in_contact, mu, height, fwd, cam, on_road, clamped, volume = contact_patch(
            road, method, centers, spin_axes)
        if not ok:
            vec[:] = 0.0
            basis_o[:] = 0.0
            sca[:] = 0.0
            flags[:] = False
            return False, np.int64(-1), np.int64(-1), np.int64(-1), 0.0, False
        tire_drive, tire_brake = drive, brake
        if not implicit:                 # as `tire_step` is given for a look or transient tires
            tire_drive, tire_brake = np.zeros(n), np.zeros(n)
        which, index, group, value, basis, loads, step_sca, touching, fresh = _tire_step_kernel(
            spin_axes, normal, point, centers, velocities, carrier_rates, in_contact, on_road, pen, mu, omega,
            travel, travel_rate, susp, fk, ik, transient, smoothing, starts, u, v, t, dt, implicit, prev, valid,
            mob, tire_drive, tire_brake, steer, record, row, check, clamped, True, stepped, lim, prev_f, prev_d,
            runs, active, new, values)
        for i in range(n):
            for k in range(3):
                vec[0, i, k], vec[1, i, k] = loads[0, i, k], point[i, k]
                vec[2, i, k], vec[3, i, k] = loads[1, i, k], normal[i, k]
            for k in range(10):
                sca[k, i] = step_sca[k, i]
            sca[10, i], sca[11, i], sca[12, i], sca[13, i] = mu[i], -step_sca[4, i], drive[i], brake[i]
            flags[0, i], flags[1, i], flags[2, i], flags[3, i] = in_contact[i], on_road[i], clamped[i], touching[i]
            for j in range(3):
                for k in range(3):
                    basis_o[i, j, k] = basis[i, j, k]
        return True, which, index, group, value, fresh

    @kernel
    def _state_step_kernel(road, method, s, offsets, steer_slots, wvec, wsca, susp, fk, ik, transient, smoothing,
                           starts, u, v, t, dt, implicit, prev, valid, mob, drive_total, brake_total, shares, limits,
                           record, row, check, stepped, lim, prev_f, prev_d, runs, active, new, values,
                           vec, basis_o, sca, flags):
        _wheel_kinematics_into(s, offsets, steer_slots, wvec, wsca)
        return _contact_tire_step_kernel(road, method, wvec[0], wvec[1], wvec[2], wvec[3], wsca[0], wsca[1],
                                         wsca[2], wsca[3], susp, fk, ik, transient, smoothing, starts, u, v, t, dt,
                                         implicit, prev, valid, mob, drive_total, brake_total, shares, limits,
                                         record, row, check, stepped, lim, prev_f, prev_d, runs, active, new,
                                         values, vec, basis_o, sca, flags)

    contact_tire_step.kernel = _contact_tire_step_kernel
    contact_tire_step.state_kernel = _state_step_kernel
