"""The Adams 2D road profiles of `tireroad.roads.rdf2d` as one compiled function.

`profile_values_kernel` evaluates a profile given as an integer kind and a float64
parameter array (``Profile.kernel_params()``) at N road-frame points, writing into
four preallocated arrays: no allocation, plain positional arguments, so a numba
kernel can call it every step (and `Road2D.query` does). Each kind's numpy
``evaluate`` is the reference; the operations here are the same, in the same order,
so the answers agree to round-off (``tests/test_profile_kernel.py``).

Kinds and parameter layouts (all SI: lengths m, slopes and factors dimensionless;
``tan_dir`` is tan(DIRECTION), the shear ``xi = xr + yr tan_dir``):

======================  =====  ===================================================
kind                    value  params
======================  =====  ===================================================
``FLAT``                0      ``[]`` (any length; unused)
``PLANK``               1      ``[height, start, length, edge, rounded (0/1), tan_dir, mu_factor]``
``POT_HOLE``            2      ``[depth, start, length, tan_dir]``
``RAMP``                3      ``[height, start, slope, tan_dir]``
``ROOF``                4      ``[height, start, length, tan_dir]``
``SINE``                5      ``[amplitude, wave_length, start, length (inf: endless), tan_dir]``
``SINE_SWEEP``          6      ``[start, end, amp0, amp1, lam0, lam1, sweep (0 linear, 1 constant factor), tan_dir]``
``POLY_LINE``           7      ``[track, flat_outside (0/1), x[0..n), z_left[0..n), z_right[0..n)]``, n = (size - 2) / 3
======================  =====  ===================================================

``flat_outside = 1`` (STOCHASTIC_UNEVEN) makes the road flat (z = 0, no slope)
before the first and after the last x instead of holding the end heights.
"""

from __future__ import annotations

import math

from tireroad import jit

FLAT, PLANK, POT_HOLE, RAMP, ROOF, SINE, SINE_SWEEP, POLY_LINE = range(8)
SWEEP_LINEAR, SWEEP_CONSTANT_FACTOR = 0, 1


@jit.kernel
def profile_values_kernel(kind, params, xr, yr, z, dz_dxr, dz_dyr, mu_factor):
    """Evaluate a 2D profile at N points into preallocated arrays (`ProfileValues` in place).

    Parameters
    ----------
    kind : int
        Profile kind (module doc: FLAT 0 .. POLY_LINE 7).
    params : ndarray (P,), float64
        The kind's parameters, SI (module doc).
    xr, yr : ndarray (N,), m
        Road-frame coordinates (finite; the caller masks non-finite points).
    z : ndarray (N,), m, out
        Profile height (without the road's OFFSET).
    dz_dxr, dz_dyr : ndarray (N,), out
        Slopes along road x and y (-).
    mu_factor : ndarray (N,), out
        Friction factor of the profile (-), 1 but on a plank's top.
    """
    if kind == FLAT:
        for i in range(xr.shape[0]):
            z[i], dz_dxr[i], dz_dyr[i], mu_factor[i] = 0.0, 0.0, 0.0, 1.0
    elif kind == PLANK:
        _plank(params, xr, yr, z, dz_dxr, dz_dyr, mu_factor)
    elif kind == POT_HOLE:
        _pot_hole(params, xr, yr, z, dz_dxr, dz_dyr, mu_factor)
    elif kind == RAMP:
        _ramp(params, xr, yr, z, dz_dxr, dz_dyr, mu_factor)
    elif kind == ROOF:
        _roof(params, xr, yr, z, dz_dxr, dz_dyr, mu_factor)
    elif kind == SINE:
        _sine(params, xr, yr, z, dz_dxr, dz_dyr, mu_factor)
    elif kind == SINE_SWEEP:
        _sine_sweep(params, xr, yr, z, dz_dxr, dz_dyr, mu_factor)
    elif kind == POLY_LINE:
        _poly_line(params, xr, yr, z, dz_dxr, dz_dyr, mu_factor)
    else:
        raise ValueError("unknown 2D profile kind; expected 0 (FLAT) .. 7 (POLY_LINE)")


@jit.kernel
def _plank(p, xr, yr, z, dzx, dzy, muf):
    """PLANK: a block of HEIGHT on [START, START + LENGTH), bevelled or rounded edges."""
    height, start, length, b, rounded, tan_dir, mu_top = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    h = abs(height)
    sign = 1.0 if height >= 0 else -1.0
    for i in range(xr.shape[0]):
        u = xr[i] + yr[i] * tan_dir - start
        on = u >= 0.0 and u < length
        zi = h if on else 0.0
        slope = 0.0
        if b > 0.0 and on:
            rise, fall = u < b, u > length - b
            if rounded != 0.0:
                dx = b - u if rise else (u - (length - b) if fall else 0.0)
                root = math.sqrt(max(b * b - dx * dx, 0.0))
                safe = max(root, 1e-9 * b)
                if rise or fall:
                    zi = h - b + root
                slope = dx / safe if rise else (-dx / safe if fall else 0.0)
            elif rise:
                zi, slope = h - b + u, 1.0
            elif fall:
                zi, slope = h - (u - (length - b)), -1.0
        z[i], dzx[i] = sign * zi, sign * slope
        dzy[i] = dzx[i] * tan_dir
        muf[i] = mu_top if on else 1.0


@jit.kernel
def _pot_hole(p, xr, yr, z, dzx, dzy, muf):
    """POT_HOLE: z = -DEPTH on [START, START + LENGTH), flat elsewhere."""
    depth, start, length, tan_dir = p[0], p[1], p[2], p[3]
    for i in range(xr.shape[0]):
        u = xr[i] + yr[i] * tan_dir - start
        z[i] = -depth if (u >= 0.0 and u < length) else 0.0
        dzx[i], dzy[i], muf[i] = 0.0, 0.0, 1.0


@jit.kernel
def _ramp(p, xr, yr, z, dzx, dzy, muf):
    """RAMP: rises with SLOPE from START to HEIGHT, then holds."""
    height, start, slope, tan_dir = p[0], p[1], p[2], p[3]
    h = abs(height)
    sign = 1.0 if height >= 0 else -1.0
    for i in range(xr.shape[0]):
        u = xr[i] + yr[i] * tan_dir - start
        su = slope * u
        z[i] = sign * min(max(su, 0.0), h)
        dzx[i] = sign * slope if (u > 0.0 and su < h) else 0.0
        dzy[i], muf[i] = dzx[i] * tan_dir, 1.0


@jit.kernel
def _roof(p, xr, yr, z, dzx, dzy, muf):
    """ROOF: a triangle of HEIGHT on [START, START + LENGTH], peak in the middle."""
    height, start, length, tan_dir = p[0], p[1], p[2], p[3]
    half = 0.5 * length
    for i in range(xr.shape[0]):
        u = xr[i] + yr[i] * tan_dir - start
        on = u >= 0.0 and u <= length
        z[i] = height * (1.0 - abs(u - half) / half) if on else 0.0
        dzx[i] = (height / half if u < half else (-height / half if u > half else 0.0)) if on else 0.0
        dzy[i], muf[i] = dzx[i] * tan_dir, 1.0


@jit.kernel
def _sine(p, xr, yr, z, dzx, dzy, muf):
    """SINE: AMPLITUDE sin(2 pi (xi - START) / WAVE_LENGTH) on [START, START + LENGTH]."""
    amplitude, wave_length, start, length, tan_dir = p[0], p[1], p[2], p[3], p[4]
    k = 2.0 * math.pi / wave_length
    for i in range(xr.shape[0]):
        u = xr[i] + yr[i] * tan_dir - start
        on = u >= 0.0 and u <= length
        z[i] = amplitude * math.sin(k * u) if on else 0.0
        dzx[i] = amplitude * k * math.cos(k * u) if on else 0.0
        dzy[i], muf[i] = dzx[i] * tan_dir, 1.0


@jit.kernel
def _sine_sweep(p, xr, yr, z, dzx, dzy, muf):
    """SINE_SWEEP: a sine from START to END with amplitude and wave length swept (rdf2d.SineSweep)."""
    start, end, amp0, amp1, lam0, lam1, sweep, tan_dir = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7]
    ls = end - start
    linear = sweep == SWEEP_LINEAR or lam0 == lam1
    f0, f1 = 1.0 / lam0, 1.0 / lam1
    s_inf = ls * lam0 / (lam0 - lam1) if not linear else 0.0
    for i in range(xr.shape[0]):
        u = xr[i] + yr[i] * tan_dir - start
        if not (u >= 0.0 and u <= ls):
            z[i], dzx[i], dzy[i], muf[i] = 0.0, 0.0, 0.0, 1.0
            continue
        amp = amp0 + (amp1 - amp0) * u / ls
        if linear:
            phi, dphi = f0 * u + (f1 - f0) * u * u / (2.0 * ls), f0 + (f1 - f0) * u / ls
        else:
            frac = 1.0 - u / s_inf
            phi, dphi = -(s_inf / lam0) * math.log(frac), 1.0 / (lam0 * frac)
        arg = 2.0 * math.pi * phi
        z[i] = amp * math.sin(arg)
        dzx[i] = (amp1 - amp0) / ls * math.sin(arg) + amp * 2.0 * math.pi * dphi * math.cos(arg)
        dzy[i], muf[i] = dzx[i] * tan_dir, 1.0


@jit.kernel
def _segment(x, n, v):
    """Index j in 0 .. n-2 of the segment [x[j], x[j+1]) holding v (clamped at both ends)."""
    lo, hi = 0, n - 1            # x[lo] <= v (and v < x[hi] unless v is past the end)
    if not v >= x[lo]:
        return 0
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if x[mid] <= v:
            lo = mid
        else:
            hi = mid
    return lo


@jit.kernel
def _interp(x, f, n, j, v):
    """np.interp(v, x, f) on segment j (`_segment`): end values held outside."""
    if v < x[0]:
        return f[0]
    if v >= x[n - 1]:
        return f[n - 1]
    return (f[j + 1] - f[j]) / (x[j + 1] - x[j]) * (v - x[j]) + f[j]


@jit.kernel
def _poly_line(p, xr, yr, z, dzx, dzy, muf):
    """POLY_LINE: left and right tracks linear in x, linear across between them (rdf2d.PolyLine)."""
    track, flat_outside = p[0], p[1] != 0.0
    n = (p.shape[0] - 2) // 3
    x, zl_, zr_ = p[2:2 + n], p[2 + n:2 + 2 * n], p[2 + 2 * n:2 + 3 * n]
    half = 0.5 * track
    for i in range(xr.shape[0]):
        v, w_y = xr[i], yr[i]
        muf[i] = 1.0
        if flat_outside and (v < x[0] or v > x[n - 1]):
            z[i], dzx[i], dzy[i] = 0.0, 0.0, 0.0
            continue
        j = _segment(x, n, v)
        zl, zr = _interp(x, zl_, n, j, v), _interp(x, zr_, n, j, v)
        sl, sr = 0.0, 0.0
        if v > x[0] and v < x[n - 1]:
            dx = x[j + 1] - x[j]
            sl, sr = (zl_[j + 1] - zl_[j]) / dx, (zr_[j + 1] - zr_[j]) / dx
        w = min(max((w_y + half) / track, 0.0), 1.0)       # 1 on the left track, 0 on the right
        z[i] = w * zl + (1.0 - w) * zr
        dzx[i] = w * sl + (1.0 - w) * sr
        dzy[i] = (zl - zr) / track if abs(w_y) < half else 0.0
