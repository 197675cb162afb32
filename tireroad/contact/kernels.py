"""Compiled kernels of the contact methods (`tireroad.jit`): one loop per wheel, no temporaries.

Each kernel computes, with the same formulas in the same order, what the numpy
code of `geometry`, `one_point`, `equivalent_volume` and `enveloping` computes;
those stay the reference and run where numba is missing. ``tests/test_speed_kernels.py``
holds the two against each other. Frames, names and conventions as in `geometry`.
"""

from __future__ import annotations

import math

import numpy as np

from tireroad.jit import kernel

# Mirrors of the `geometry` constants (kept here so the kernels see plain floats).
MIN_CHORD_COSINE = 0.3
LATTICE_OFFSET = 0.381966
NO_ROAD_DEPTH = 1.0e3
# Ridge per missing cam weight that pulls the enveloping plane's slopes toward the frame's
# (`Enveloping._evaluate_numpy`, step 4): a cam off the road counts as a quarter of a cam's
# spread (about that of an average cam: (l_s/2)² along, WIDTH²/12 across) of votes for them.
OFF_ROAD_PULL = 0.25
# Votes for a level plane per unit of the patch stencil's tent weight off the road, spread as the
# whole stencil (`geometry.patch_plane`, `geometry.PATCH_PULL`): the missing part counts as if
# it lay level, so that the column or two left on the road at a ragged edge cannot tilt it.
PATCH_PULL = 1.0
LEAN_COS = math.cos(math.radians(60.0))      # geometry.LEAN_UNCAPPED


# -- small vector helpers (inlined by numba) -------------------------------------------------
@kernel
def _frame(y0, y1, y2, n0, n1, n2):
    """Heading x = normalize(y × n) and wheel-plane up z_w = x × y (`geometry.wheel_frame`)."""
    x0 = y1 * n2 - y2 * n1
    x1 = y2 * n0 - y0 * n2
    x2 = y0 * n1 - y1 * n0
    length = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    if length < 1e-9:                     # wheel flat on the road: world x (or z) off y
        if abs(y0) < 0.9:
            r0, r1, r2 = 1.0, 0.0, 0.0
        else:
            r0, r1, r2 = 0.0, 0.0, 1.0
        d = r0 * y0 + r1 * y1 + r2 * y2
        x0, x1, x2 = r0 - d * y0, r1 - d * y1, r2 - d * y2
        length = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    x0, x1, x2 = x0 / length, x1 / length, x2 / length
    return x0, x1, x2, x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0


@kernel
def _slope(v0, v1, v2):
    """dz per horizontal metre along (v0, v1, v2) (`geometry.slope_along`)."""
    return v2 / max(math.sqrt(v0 * v0 + v1 * v1), 1e-12)


# -- inputs and road answers -------------------------------------------------------------------
@kernel
def unit_axes_if_valid(c, s, y):
    """Write unit spin axes into ``y``; False if a centre is not finite or an axis is bad.

    The caller then re-runs the numpy checks, which raise the error naming the wheel.
    """
    for i in range(c.shape[0]):
        for k in range(3):
            if not math.isfinite(c[i, k]):
                return False
        length = math.sqrt(s[i, 0] * s[i, 0] + s[i, 1] * s[i, 1] + s[i, 2] * s[i, 2])
        if not (math.isfinite(length) and length >= 1e-12):
            return False
        for k in range(3):
            y[i, k] = s[i, k] / length
    return True


@kernel
def sanitize_query(z, normal, mu, inside):
    """`geometry.query_points` after the road call: ok = inside & finite; z 0, normal up, mu 0 elsewhere."""
    n = z.shape[0]
    zo, no, muo, ok = np.empty(n), np.empty((n, 3)), np.empty(n), np.empty(n, np.bool_)
    for i in range(n):                    # no branches: the loop vectorizes
        zi, n0, n1, n2 = z[i], normal[i, 0], normal[i, 1], normal[i, 2]
        good = (inside[i] & math.isfinite(zi) & math.isfinite(n0) & math.isfinite(n1)
                & math.isfinite(n2))
        ok[i] = good
        zo[i] = zi if good else 0.0
        muo[i] = mu[i] if good else 0.0
        no[i, 0] = n0 if good else 0.0
        no[i, 1] = n1 if good else 0.0
        no[i, 2] = n2 if good else 1.0
    return zo, no, muo, ok


@kernel
def _sanitized(z, normal, mu, inside):
    """`sanitize_query` without its normals: (z, mu, ok). The stages read the road's own
    normals only where ok, where they are the sanitized ones."""
    n = z.shape[0]
    zo, muo, ok = np.empty(n), np.empty(n), np.empty(n, np.bool_)
    for i in range(n):                    # no branches: the loop vectorizes
        zi = z[i]
        good = (inside[i] & math.isfinite(zi) & math.isfinite(normal[i, 0]) & math.isfinite(normal[i, 1])
                & math.isfinite(normal[i, 2]))
        ok[i] = good
        zo[i] = zi if good else 0.0
        muo[i] = mu[i] if good else 0.0
    return zo, muo, ok


# -- one-point follower --------------------------------------------------------------------
@kernel
def disc_projection(c, y, z, n, ok, q, radius):
    """One query–project iteration of `OnePoint.evaluate` for road answers (z, n, ok) at ``q``.

    Returns the contact point estimate (the centre where off the road: the next query
    point) and the disc penetration ``max(R0 n·z_w − height, 0)``.
    """
    m = c.shape[0]
    point, pen = np.empty((m, 3)), np.empty(m)
    for i in range(m):
        x0, x1, x2, w0, w1, w2 = _frame(y[i, 0], y[i, 1], y[i, 2], n[i, 0], n[i, 1], n[i, 2])
        height = (n[i, 0] * (c[i, 0] - q[i, 0]) + n[i, 1] * (c[i, 1] - q[i, 1])
                  + n[i, 2] * (c[i, 2] - q[i, 2])) + n[i, 2] * (q[i, 2] - z[i])
        cos_camber = n[i, 0] * w0 + n[i, 1] * w1 + n[i, 2] * w2
        t = height / max(cos_camber, 1e-9)
        if ok[i]:
            point[i, 0], point[i, 1], point[i, 2] = c[i, 0] - t * w0, c[i, 1] - t * w1, c[i, 2] - t * w2
        else:
            point[i, 0], point[i, 1], point[i, 2] = c[i, 0], c[i, 1], c[i, 2]
        pen[i] = max(radius * cos_camber - height, 0.0)
    return point, pen


@kernel
def disc_patch(c, y, n, point, pen, mu, ok, radius):
    """The arrays of `one_point.disc_patch`: off-road wheels zeroed, slopes of the plane of ``n``.

    Returns point, normal, penetration, in_contact, mu, effective_height, forward, camber.
    """
    m = c.shape[0]
    p_o, n_o = np.empty((m, 3)), np.empty((m, 3))
    pen_o, mu_o, height_o = np.empty(m), np.empty(m), np.empty(m)
    fwd, cam, touch = np.empty(m), np.empty(m), np.empty(m, np.bool_)
    for i in range(m):
        if not ok[i]:
            p_o[i, 0], p_o[i, 1], p_o[i, 2] = c[i, 0], c[i, 1], c[i, 2]
            n_o[i, 0], n_o[i, 1], n_o[i, 2] = 0.0, 0.0, 1.0
            fwd[i], cam[i], touch[i], pen_o[i], mu_o[i] = 0.0, 0.0, False, 0.0, 0.0
            height_o[i] = c[i, 2] - radius
            continue
        n0, n1, n2 = n[i, 0], n[i, 1], n[i, 2]
        x0, x1, x2, _, _, _ = _frame(y[i, 0], y[i, 1], y[i, 2], n0, n1, n2)
        fwd[i] = _slope(x0, x1, x2)
        cam[i] = _slope(n1 * x2 - n2 * x1, n2 * x0 - n0 * x2, n0 * x1 - n1 * x0)
        p_o[i, 0], p_o[i, 1], p_o[i, 2] = point[i, 0], point[i, 1], point[i, 2]
        n_o[i, 0], n_o[i, 1], n_o[i, 2] = n0, n1, n2
        touch[i] = pen[i] > 0
        pen_o[i] = pen[i] if touch[i] else 0.0
        mu_o[i] = mu[i]
        height_o[i] = point[i, 2]
    return p_o, n_o, pen_o, touch, mu_o, height_o, fwd, cam


# -- shared by the sampled methods ---------------------------------------------------------
@kernel
def centre_frames(c, y, z0, n0, radius):
    """Step 1 of the sampled methods: frame, cos, height and query depth under the centres.

    Returns frames (N, 6): x then z_w; cos0 = max(n0·z_w, 1e-9); height0 = n0·(c − p0);
    depth_q = clip(height0 / cos0, 0, R0).
    """
    m = c.shape[0]
    frames, cos0, height0, depth_q = np.empty((m, 6)), np.empty(m), np.empty(m), np.empty(m)
    for i in range(m):
        f = _frame(y[i, 0], y[i, 1], y[i, 2], n0[i, 0], n0[i, 1], n0[i, 2])
        for k in range(6):
            frames[i, k] = f[k]
        cos0[i] = max(n0[i, 0] * f[3] + n0[i, 1] * f[4] + n0[i, 2] * f[5], 1e-9)
        height0[i] = n0[i, 0] * (c[i, 0] - c[i, 0]) + n0[i, 1] * (c[i, 1] - c[i, 1]) + n0[i, 2] * (c[i, 2] - z0[i])
        depth_q[i] = min(max(height0[i] / cos0[i], 0.0), radius)
    return frames, cos0, height0, depth_q


@kernel
def _lattice_phase(p0, p1, p2, x0, x1, x2, y0, y1, y2, spacing):
    """`geometry.lattice_phase` of one point p on a wheel of heading x, spin axis y."""
    e0, e1, e2 = y1 * 1.0 - y2 * 0.0, y2 * 0.0 - y0 * 1.0, y0 * 0.0 - y1 * 0.0     # y × up
    length = math.sqrt(e0 * e0 + e1 * e1)
    ok = length > 1e-9
    if ok:
        e0, e1, e2 = e0 / length, e1 / length, e2 / length
    xe = x0 * e0 + x1 * e1 + x2 * e2
    if not (ok and xe > 1e-6):
        return 0.0
    step = spacing * xe
    return ((p0 * e0 + p1 * e1 + p2 * e2 + LATTICE_OFFSET * step) % step) / xe


@kernel
def sample_points(c, y, frames, depth_q, xi, w):
    """Road sample points c + ξ x + w y − depth_q z_w for ξ = ``xi[i, j]`` (N, J) and lanes ``w`` (L,).

    Returns px, py, pz, each (N·J·L,) in (wheel, ξ, lane) order.
    """
    m, J, L = xi.shape[0], xi.shape[1], w.shape[0]
    size = m * J * L
    px, py, pz = np.empty(size), np.empty(size), np.empty(size)
    for i in range(m):
        c0, c1, c2 = c[i, 0], c[i, 1], c[i, 2]
        x0, x1, x2 = frames[i, 0], frames[i, 1], frames[i, 2]
        y0, y1, y2 = y[i, 0], y[i, 1], y[i, 2]
        d0, d1, d2 = depth_q[i] * frames[i, 3], depth_q[i] * frames[i, 4], depth_q[i] * frames[i, 5]
        for j in range(J):
            t = xi[i, j]
            a0, a1, a2 = c0 + t * x0, c1 + t * x1, c2 + t * x2
            k0 = (i * J + j) * L
            for l in range(L):
                wl = w[l]
                px[k0 + l] = a0 + wl * y0 - d0
                py[k0 + l] = a1 + wl * y1 - d1
                pz[k0 + l] = a2 + wl * y2 - d2
    return px, py, pz


@kernel
def _chord_depth(pz, depth0, z, n0, n1, n2, ok, w0, w1, w2):
    """`geometry.chord_depth` of one sample."""
    if not ok:
        return NO_ROAD_DEPTH
    cosine = max(n0 * w0 + n1 * w1 + n2 * w2, MIN_CHORD_COSINE)
    return depth0 + n2 * (pz - z) / cosine


@kernel
def _equivalent_penetration(volume, table_volume, table_pen):
    """`geometry.equivalent_penetration` of one volume."""
    if volume > table_volume[-1]:
        slope = (table_pen[-1] - table_pen[-2]) / (table_volume[-1] - table_volume[-2])
        return table_pen[-1] + (volume - table_volume[-1]) * slope
    return np.interp(volume, table_volume, table_pen)


@kernel
def _camber_prior(n0, n1, n2, y0, y1, y2, cos0):
    """`geometry.camber_prior` of one wheel."""
    return (n0 * y0 + n1 * y1 + n2 * y2) / max(cos0, MIN_CHORD_COSINE)


@kernel
def _solve_plane(wgt, xi, w, depth, prior_b, prior_c, xi_scale, w_scale, ridge, votes_b, votes_c):
    """`geometry.solve_plane` for one wheel: samples (M,) → (a, b, c), centred sums."""
    s0 = xm = wm = dm = 0.0
    for k in range(wgt.shape[0]):
        q = wgt[k]
        s0 += q
        xm += q * xi[k]
        wm += q * w[k]
        dm += q * depth[k]
    s0 = max(s0, 1e-300)
    xm, wm, dm = xm / s0, wm / s0, dm / s0
    lb, lc = ridge * s0 * xi_scale ** 2 + votes_b, ridge * s0 * w_scale ** 2 + votes_c
    sxx = sww = sxw = rb = rc = 0.0
    for k in range(wgt.shape[0]):
        q = wgt[k]
        dx, dw, dd = xi[k] - xm, w[k] - wm, depth[k] - dm
        sxx += q * dx * dx
        sww += q * dw * dw
        sxw += q * dx * dw
        rb += q * dx * dd
        rc += q * dw * dd
    sxx += lb
    sww += lc
    rb += lb * prior_b
    rc += lc * prior_c
    det = sxx * sww - sxw * sxw
    b = (rb * sww - rc * sxw) / det
    c = (sxx * rc - sxw * rb) / det
    return dm - b * xm - c * wm, b, c


@kernel
def _plane_normal(frames, i, b, cc, y):
    """normalize(z_w + b x + cc y) of wheel i."""
    v0 = frames[i, 3] + b * frames[i, 0] + cc * y[i, 0]
    v1 = frames[i, 4] + b * frames[i, 1] + cc * y[i, 1]
    v2 = frames[i, 5] + b * frames[i, 2] + cc * y[i, 2]
    length = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    if not length > 0:
        length = 1.0
    return v0 / length, v1 / length, v2 / length


# -- equivalent volume -----------------------------------------------------------------------
@kernel
def volume_phase(c, y, frames, xi_lattice, spacing):
    """Per-wheel lattice phase and the lattice offsets ξ (N, C+1) of `EquivalentVolume`."""
    m, J = c.shape[0], xi_lattice.shape[0]
    phase, xi = np.empty(m), np.empty((m, J))
    for i in range(m):
        phase[i] = _lattice_phase(c[i, 0], c[i, 1], c[i, 2], frames[i, 0], frames[i, 1], frames[i, 2],
                                  y[i, 0], y[i, 1], y[i, 2], spacing)
        for j in range(J):
            xi[i, j] = xi_lattice[j] - phase[i]
    return phase, xi


@kernel
def _disc_integral(u, r, r2):
    """∫ζb dξ of a chord half length ζb = sqrt(r² − ξ²), from 0 to ``u``."""
    v = min(max(u / r, -1.0), 1.0)
    return 0.5 * (u * math.sqrt(max(r2 - u * u, 0.0)) + r2 * math.asin(v))


@kernel
def volume_contact(c, y, frames, cos0, height0, depth_q, n0, mu0, ok0, phase, pz, z, nq, mu, ok,
                   xi_l, w, r2, spacing, xi_hi, strip_width, gauss_t, gauss_w,
                   table_volume, table_pen, half_length, width, fit_ridge):
    """Steps 3–5 of `EquivalentVolume.evaluate` (normal = 'fit') from the lattice samples.

    `EquivalentVolume._column_samples` per wheel: each lattice segment (ξ ``xi_l`` (N, L))
    of each strip cut where the road line crosses the circle, exact piece areas, and
    Gauss–Legendre samples (``gauss_t``, ``gauss_w``) for the plane, centroid and mu.
    Returns what `disc_patch` takes (normal, point, penetration, mu) and the volume.
    The road's normals ``nq`` are read where ``ok`` only (they may be raw answers).

    Only what can carry weight is computed: segments outside |ξ| ≤ xi_hi or with the
    road below the deepest chord of the segment (no overlap: zero area and weight),
    zero-length pieces and pieces without overlap are skipped, the asin
    primitives are taken only at the ends of overlapping pieces (once per end: a
    piece's upper end is the next one's lower end, also across segments), and the samples
    are kept only where the overlap is > 0 (a wheel clear of the road uses none
    of them). The numpy path adds exact zeros there (or round-off-size weights at a
    crossing), so the results agree to round-off.
    """
    m, L, S, G = c.shape[0], xi_l.shape[1], w.shape[0], gauss_t.shape[0]
    P = (L - 1) * 3 * G * S
    normal, point = np.empty((m, 3)), np.empty((m, 3))
    pen_o, mu_o, volume_o = np.empty(m), np.empty(m), np.empty(m)
    dl, ml = np.empty(L * S), np.empty(L * S)
    xs, ws, ds, cen, mus, wgt = np.empty(P), np.empty(P), np.empty(P), np.empty(P), np.empty(P), np.empty(P)
    rs, last_x, last_p = np.empty(S), np.empty(S), np.empty(S)
    for s in range(S):
        rs[s] = math.sqrt(r2[s])
    for i in range(m):
        x0, x1, x2, w0, w1, w2 = frames[i, 0], frames[i, 1], frames[i, 2], frames[i, 3], frames[i, 4], frames[i, 5]
        for q in range(L * S):
            k = i * L * S + q
            dl[q] = _chord_depth(pz[k], depth_q[i], z[k], nq[k, 0], nq[k, 1], nq[k, 2], ok[k], w0, w1, w2)
            ml[q] = mu[k]
        volume = 0.0
        n_s = 0                                   # samples kept
        for s in range(S):                        # last primitive taken per strip, and where
            last_x[s], last_p[s] = np.nan, 0.0
        for l in range(L - 1):
            xa, xb = xi_l[i, l], xi_l[i, l + 1]
            p0 = min(max(xa, -xi_hi), xi_hi)
            p3 = min(max(xb, -xi_hi), xi_hi)
            if not p3 > p0:                       # segment outside the reach: zero-length pieces
                continue
            near = 0.0 if p0 <= 0.0 <= p3 else min(p0 * p0, p3 * p3)    # min ξ² on the segment
            for s in range(S):
                da, db = dl[l * S + s], dl[(l + 1) * S + s]
                r2s, r = r2[s], rs[s]
                low = min(da, db)
                if low >= 0.0 and low * low >= r2s - near:    # road below the disc on the whole segment
                    continue
                beta = (db - da) / spacing
                alpha = da - beta * xa
                aq = 1.0 + beta * beta
                bq = alpha * beta
                disc = bq * bq - aq * (alpha * alpha - r2s)
                sq = math.sqrt(max(disc, 0.0))
                p1 = min(max((-bq - sq) / aq, p0), p3)
                p2 = min(max((-bq + sq) / aq, p1), p3)
                mua, mub = ml[l * S + s], ml[(l + 1) * S + s]
                for piece in range(3):
                    if piece == 0:
                        lo, hi = p0, p1
                    elif piece == 1:
                        lo, hi = p1, p2
                    else:
                        lo, hi = p2, p3
                    if not hi > lo:
                        continue
                    mid = 0.5 * (hi + lo)
                    zm = math.sqrt(max(r2s - mid * mid, 0.0))
                    dm = alpha + beta * mid
                    if dm >= zm:                  # no overlap on this piece
                        continue
                    # the same primitive at the same ξ as the piece before (same value)
                    prim_lo = last_p[s] if lo == last_x[s] else _disc_integral(lo, r, r2s)
                    prim_hi = _disc_integral(hi, r, r2s)
                    last_x[s], last_p[s] = hi, prim_hi
                    chord = prim_hi - prim_lo
                    if dm <= -zm:
                        area = 2.0 * chord
                    else:
                        area = chord - (alpha * (hi - lo) + 0.5 * beta * (hi * hi - lo * lo))
                    volume += area
                    half = 0.5 * (hi - lo)
                    for gi in range(G):
                        t = mid + half * gauss_t[gi]
                        h2 = r2s - t * t
                        if not h2 > 0:
                            continue
                        zb = math.sqrt(h2)
                        d = alpha + beta * t
                        over = min(max(zb - d, 0.0), 2.0 * zb)
                        if not over > 0:
                            continue
                        xs[n_s], ws[n_s] = t, w[s]
                        wgt[n_s] = over * (half * gauss_w[gi])
                        ds[n_s] = min(d, NO_ROAD_DEPTH)
                        mus[n_s] = mua + (mub - mua) * ((t - xa) / spacing)
                        cen[n_s] = 0.5 * (max(d, -zb) + zb)
                        n_s += 1
        volume *= strip_width
        touching = ok0[i] and volume > 0
        if touching:
            pen = _equivalent_penetration(volume, table_volume, table_pen)
            total = 0.0
            for q in range(n_s):
                total += wgt[q]
            total = max(total, 1e-300)
            prior_c = _camber_prior(n0[i, 0], n0[i, 1], n0[i, 2], y[i, 0], y[i, 1], y[i, 2], cos0[i])
            a, b, cc = _solve_plane(wgt[:n_s], xs[:n_s], ws[:n_s], ds[:n_s], 0.0, prior_c,
                                    half_length, 0.5 * width, fit_ridge, 0.0, 0.0)
            nx, ny, nz = _plane_normal(frames, i, b, cc, y)
            gx = gw = gd = mu_sum = 0.0
            for q in range(n_s):
                gx += wgt[q] * xs[q]
                gw += wgt[q] * ws[q]
                gd += wgt[q] * cen[q]
                mu_sum += wgt[q] * mus[q]
            gx, gw, gd = gx / total, gw / total, gd / total
            a0, a1, a2 = c[i, 0] - a * w0, c[i, 1] - a * w1, c[i, 2] - a * w2      # plane point at ξ = w = 0
            p0 = c[i, 0] + gx * x0 + gw * y[i, 0] - gd * w0
            p1 = c[i, 1] + gx * x1 + gw * y[i, 1] - gd * w1
            p2 = c[i, 2] + gx * x2 + gw * y[i, 2] - gd * w2
            t = (p0 - a0) * nx + (p1 - a1) * ny + (p2 - a2) * nz
            point[i, 0], point[i, 1], point[i, 2] = p0 - t * nx, p1 - t * ny, p2 - t * nz
            normal[i, 0], normal[i, 1], normal[i, 2] = nx, ny, nz
            mu_o[i], pen_o[i] = mu_sum / total, pen
        else:                                   # clear of the road: the plane under the centre
            t = height0[i] / cos0[i]
            point[i, 0], point[i, 1], point[i, 2] = c[i, 0] - t * w0, c[i, 1] - t * w1, c[i, 2] - t * w2
            normal[i, 0], normal[i, 1], normal[i, 2] = n0[i, 0], n0[i, 1], n0[i, 2]
            mu_o[i], pen_o[i] = mu0[i], 0.0
        volume_o[i] = volume if ok0[i] else 0.0
    return normal, point, pen_o, mu_o, volume_o


# -- enveloping ------------------------------------------------------------------------------
@kernel
def cam_phase(c, y, frames, cams, xi_lattice, spacing):
    """Per-wheel, per-cam lattice phase (N, 2) and lattice offsets ξ (N, 2·J) of `Enveloping`."""
    m, K, J = c.shape[0], cams.shape[0], xi_lattice.shape[1]
    phase, xi = np.empty((m, K)), np.empty((m, K * J))
    for i in range(m):
        for k in range(K):
            p0 = c[i, 0] + cams[k] * frames[i, 0]
            p1 = c[i, 1] + cams[k] * frames[i, 1]
            p2 = c[i, 2] + cams[k] * frames[i, 2]
            phase[i, k] = _lattice_phase(p0, p1, p2, frames[i, 0], frames[i, 1], frames[i, 2],
                                         y[i, 0], y[i, 1], y[i, 2], spacing)
            for j in range(J):
                xi[i, k * J + j] = xi_lattice[k, j] - phase[i, k]
    return phase, xi


@kernel
def _segment_area(r, depth):
    """`geometry.segment_area` of one disc."""
    d = min(max(depth, 0.0), 2.0 * r)
    cosang = (r - d) / r if r > 0 else 1.0
    return r * r * math.acos(min(max(cosang, -1.0), 1.0)) - (r - d) * math.sqrt(max(2.0 * r * d - d * d, 0.0))


@kernel
def _cam_contour(u, a_e, b_e, c_e):
    """`Enveloping._contour` at one offset u (m)."""
    t = min(max(abs(u) / a_e, 0.0), 1.0)
    return b_e * (1.0 - t ** c_e) ** (1.0 / c_e)


@kernel
def _cam_contour_and_slope(u, a_e, b_e, c_e):
    """`Enveloping._contour_and_slope` at one offset u (m)."""
    t = min(max(abs(u) / a_e, 0.0), 1.0)
    tc = t ** c_e
    rest = max(1.0 - tc, 1e-300)
    root = rest ** (1.0 / c_e)
    t_c1 = tc / t if t > 0 else 0.0
    sign = 1.0 if u > 0 else (-1.0 if u < 0 else 0.0)
    return b_e * root, -sign * (b_e / a_e) * t_c1 * (root / rest)


@kernel
def _cam_stationary(slope, a_e, b_e, c_e):
    """`Enveloping._stationary` of one slope."""
    big = (abs(slope) * (a_e / b_e)) ** (c_e / (c_e - 1.0))
    q = 1.0 - 1.0 / (1.0 + big)
    sign = 1.0 if slope > 0 else (-1.0 if slope < 0 else 0.0)
    return -sign * a_e * q ** (1.0 / c_e)


@kernel
def enveloping_contact(c, y, frames, cos0, depth_q, n0, mu0, ok0, phase, pz, z, nq, mu, ok,
                       cams, w, r_lane, u_lattice, reach, a_e, b_e, c_e, l_s, width, lane_width, spacing,
                       table_volume, table_pen, fit_ridge, radius):
    """Steps 3–6 of `Enveloping.evaluate` from the lattice samples (cams lowered as `_lower_cams`).

    Returns what `disc_patch` takes (normal, point, penetration, mu, on_road) and the volume.
    The road's normals ``nq`` count where ``ok`` only (they may be raw answers, NaN elsewhere).
    """
    m, K, L, J = c.shape[0], cams.shape[0], w.shape[0], u_lattice.shape[0]
    normal, point = np.empty((m, 3)), np.empty((m, 3))
    pen_o, mu_o, volume_o, on_road = np.empty(m), np.empty(m), np.empty(m), np.empty(m, np.bool_)
    cam_depth, cam_mu = np.empty(K * L), np.empty(K * L)
    valid, wgt = np.empty(K * L, np.bool_), np.empty(K * L)
    xi_pts, w_pts, d_pts = np.empty(K * L), np.empty(K * L), np.empty(K * L)
    area = np.empty(L)
    u, v, lift_v, slope_v = np.empty(J), np.empty(J), np.empty(J), np.empty(J)
    xw, f_start, f_end = np.empty(J), np.empty(J), np.empty(J)
    seg_ok = np.empty(J - 1, np.bool_)
    dn, mun = np.empty(J), np.empty(J)
    d_blk, s_blk = np.empty(J * L), np.empty(J * L)
    for k in range(K):
        for l in range(L):
            xi_pts[k * L + l], w_pts[k * L + l] = cams[k], w[l]
    lane_in, lane_on, xi_in, xi_on = np.empty(L), np.empty(L), np.empty(L), np.empty(L)
    reach_w = np.empty(J)
    for i in range(m):
        w0, w1, w2 = frames[i, 3], frames[i, 4], frames[i, 5]
        dq = depth_q[i]
        n_valid = 0
        for l in range(L):
            lane_in[l], lane_on[l], xi_in[l], xi_on[l] = 0.0, 0.0, 0.0, 0.0
        for k in range(K):
            cam_in = 0.0
            for j in range(J):                   # lattice nodes on this cam, clipped to its reach
                u[j] = u_lattice[j] - phase[i, k]
                v[j] = min(max(u[j], -reach), reach)
                lift_v[j], slope_v[j] = _cam_contour_and_slope(v[j], a_e, b_e, c_e)
                t = min(max(1.0 - (u[j] / reach) ** 2, 0.0), 1.0)      # Enveloping._reach_weight
                reach_w[j] = t * t
                cam_in += reach_w[j]
                xw[j] = reach_w[j] * (cams[k] + u[j])
            for j in range(J - 1):
                seg_ok[j] = u[j + 1] >= -reach and u[j] <= reach
                f_start[j] = (v[j] - u[j]) / spacing
                f_end[j] = (v[j + 1] - u[j]) / spacing
            blk = (i * K + k) * J * L
            for q in range(J * L):               # `_chord_depth` of the cam's samples, without branches
                kk = blk + q
                na, nb, nc = nq[kk, 0], nq[kk, 1], nq[kk, 2]
                cosine = max(na * w0 + nb * w1 + nc * w2, MIN_CHORD_COSINE)
                d = dq + nc * (pz[kk] - z[kk]) / cosine
                d_blk[q] = d if ok[kk] else NO_ROAD_DEPTH
            for q in range((J - 1) * L):         # the segments' slopes
                s_blk[q] = (d_blk[q + L] - d_blk[q]) / spacing
            for l in range(L):
                cam_on = 0.0
                x_in, x_on = xi_in[l], xi_on[l]          # the lane's sums, in registers
                for j in range(J):
                    dn[j] = d_blk[j * L + l]
                    mun[j] = mu[blk + j * L + l]
                    x_in += xw[j]
                    if dn[j] < 0.5 * NO_ROAD_DEPTH:
                        cam_on += reach_w[j]
                        x_on += xw[j]
                xi_in[l], xi_on[l] = x_in, x_on
                lane_in[l] += cam_in
                lane_on[l] += cam_on
                best, best_mu = -math.inf, 0.0
                for j in range(J - 1):           # per segment: start, end, stationary point; first max wins
                    if not seg_ok[j]:
                        continue
                    d0, d1 = dn[j], dn[j + 1]
                    dd, dm = d1 - d0, mun[j + 1] - mun[j]
                    s = s_blk[j * L + l]
                    frac = f_start[j]                                   # start
                    top = lift_v[j] - (d0 + dd * frac)
                    if top > best:
                        best, best_mu = top, mun[j] + dm * frac
                    if u[j + 1] >= reach:                               # end, at the reach only
                        frac = f_end[j]
                        top = lift_v[j + 1] - (d0 + dd * frac)
                        if top > best:
                            best, best_mu = top, mun[j] + dm * frac
                    if slope_v[j] > s and s > slope_v[j + 1]:           # stationary, inside
                        uc = min(max(_cam_stationary(s, a_e, b_e, c_e), v[j]), v[j + 1])
                        frac = (uc - u[j]) / spacing
                        top = _cam_contour(uc, a_e, b_e, c_e) - (d0 + dd * frac)
                        if top > best:
                            best, best_mu = top, mun[j] + dm * frac
                q = k * L + l
                cam_depth[q] = b_e - best
                cam_mu[q] = best_mu
                wgt[q] = cam_on / cam_in                               # the cam's weight in the plane
                valid[q] = wgt[q] > 0
                n_valid += valid[q]
        lane_ok = n_valid > 0
        s0 = 0.0
        for q in range(K * L):
            if not lane_ok:
                wgt[q] = 1.0
            s0 += wgt[q]
            d_pts[q] = cam_depth[q] if valid[q] else 0.0
        prior_c = _camber_prior(n0[i, 0], n0[i, 1], n0[i, 2], y[i, 0], y[i, 1], y[i, 2], cos0[i])
        ridge = fit_ridge + OFF_ROAD_PULL * (K * L - s0) / s0
        a, b, cc = _solve_plane(wgt, xi_pts, w_pts, d_pts, 0.0, prior_c, l_s, 0.5 * width, ridge, 0.0, 0.0)
        nx, ny, nz = _plane_normal(frames, i, b, cc, y)
        on_road[i] = ok0[i] and lane_ok
        volume = 0.0
        for l in range(L):
            share = lane_on[l] / lane_in[l]
            area[l] = _segment_area(r_lane[l], r_lane[l] - (a + cc * w[l])) * share
            volume += area[l]
        volume *= lane_width
        pen = _equivalent_penetration(volume, table_volume, table_pen)
        touching = on_road[i] and volume > 0
        total = 0.0
        for l in range(L):
            total += area[l] if touching else 1.0
        w_bar = xi_bar = mu_eff = 0.0
        for l in range(L):
            share = (area[l] if touching else 1.0) / total
            w_bar += share * w[l]
            if lane_on[l] > 0:
                xi_bar += share * (xi_on[l] / lane_on[l] - xi_in[l] / lane_in[l])
            lane_sum, lane_w = 0.0, 0.0
            for k in range(K):
                if valid[k * L + l]:
                    lane_sum += wgt[k * L + l] * cam_mu[k * L + l]
                    lane_w += wgt[k * L + l]
            mu_eff += share * (lane_sum / lane_w if lane_w > 0 else 0.0)
        t = a + b * xi_bar + cc * w_bar
        if touching:
            t = min(t, math.sqrt(radius * radius - xi_bar * xi_bar))
        for k in range(3):
            point[i, k] = c[i, k] + xi_bar * frames[i, k] + w_bar * y[i, k] - t * frames[i, 3 + k]
        normal[i, 0], normal[i, 1], normal[i, 2] = nx, ny, nz
        pen_o[i] = pen if touching else 0.0
        mu_o[i] = mu_eff if on_road[i] else mu0[i]
        volume_o[i] = volume if touching else 0.0
    return normal, point, pen_o, mu_o, on_road, volume_o


# -- the patch plane, the one-point follower and the guard (issue 12) --------------------------
@kernel
def _horizontal_frame(y0, y1, y2):
    """`geometry.horizontal_frame` of one spin axis: e = normalize(y × up), p = up × e."""
    e0, e1 = y1, -y0
    length = math.sqrt(e0 * e0 + e1 * e1)
    if length < 1e-9:
        e0, e1 = 1.0, 0.0
    else:
        e0, e1 = e0 / length, e1 / length
    return e0, e1, -e1, e0


@kernel
def patch_stencil(at, y, dx, rx, kx, dw, rw, kw, offset):
    """`geometry.patch_stencil`: flat px, py (N·K,), offsets xi, w and tent weights (N, K),
    and the horizontal frames (N, 4): e0, e1, p0, p1."""
    m, R, C = at.shape[0], kx.shape[0], kw.shape[0]
    K = R * C
    px, py = np.empty(m * K), np.empty(m * K)
    xi, w, tent, hf = np.empty((m, K)), np.empty((m, K)), np.empty((m, K)), np.empty((m, 4))
    b_col, tent_col = np.empty(C), np.empty(C)
    for i in range(m):
        e0, e1, p0, p1 = _horizontal_frame(y[i, 0], y[i, 1], y[i, 2])
        hf[i, 0], hf[i, 1], hf[i, 2], hf[i, 3] = e0, e1, p0, p1
        sx = at[i, 0] * e0 + at[i, 1] * e1
        sw = at[i, 0] * p0 + at[i, 1] * p1
        phx = (sx + offset * dx) % dx
        phw = (sw + offset * dw) % dw
        for col in range(C):                  # the columns' offsets and tent factors, once a wheel
            b = kw[col] * dw - phw
            b_col[col], tent_col[col] = b, max(1.0 - abs(b) / rw, 0.0)
        for r in range(R):
            a = kx[r] * dx - phx
            tent_a = max(1.0 - abs(a) / rx, 0.0)
            ax, ay = at[i, 0] + a * e0, at[i, 1] + a * e1
            for col in range(C):
                k = r * C + col
                b = b_col[col]
                xi[i, k], w[i, k] = a, b
                tent[i, k] = tent_a * tent_col[col]
                px[i * K + k] = ax + b * p0
                py[i * K + k] = ay + b * p1
    return px, py, xi, w, tent, hf


@kernel
def _spread(q, v):
    """Weighted variance (m²) of ``v`` (K,) about its weighted mean, weights ``q`` (`geometry.stencil_spread`)."""
    s = t = 0.0
    for k in range(q.shape[0]):
        s += q[k]
        t += q[k] * v[k]
    mean = t / s
    var = 0.0
    for k in range(q.shape[0]):
        d = v[k] - mean
        var += q[k] * d * d
    return var / s


@kernel
def patch_fit(z, ok, mu, hf, xi, w, tent, r0, width, passes, bridge, rise, ridge):
    """`geometry.patch_plane`: normal (N, 3), height, mu (N,) and any_ok (N,) from the stencil."""
    m, K = xi.shape[0], xi.shape[1]
    normal, height, mu_o, any_ok = np.empty((m, 3)), np.empty(m), np.empty(m), np.empty(m, np.bool_)
    base, wgt, zz = np.empty(K), np.empty(K), np.empty(K)
    for i in range(m):
        found = False
        total = mu_sum = missing = 0.0
        for k in range(K):
            q = i * K + k
            base[k] = tent[i, k] if ok[q] else 0.0
            zz[k] = z[q] if ok[q] else 0.0
            found = found or base[k] > 0
            total += base[k]
            mu_sum += base[k] * (mu[q] if ok[q] else 0.0)
            missing += 0.0 if ok[q] else tent[i, k]
        a = b = c = 0.0
        if found:                                   # off the road the plane is level (not fitted)
            missing *= PATCH_PULL                   # the weight off the road votes for level
            votes_b = missing * _spread(tent[i], xi[i]) if missing > 0 else 0.0
            votes_c = missing * _spread(tent[i], w[i]) if missing > 0 else 0.0
            for k in range(K):
                wgt[k] = base[k]
            for p in range(passes):
                a, b, c = _solve_plane(wgt, xi[i], w[i], zz, 0.0, 0.0, r0, width, ridge, votes_b, votes_c)
                if p == passes - 1:                 # the last pass's weights are not used
                    break
                for k in range(K):
                    r = zz[k] - (a + b * xi[i, k] + c * w[i, k])
                    keep = min(max(1.0 + r / bridge, 0.0), 1.0) * min(max(2.0 - r / rise, 0.0), 1.0)
                    wgt[k] = base[k] * keep
        any_ok[i] = found
        mu_o[i] = mu_sum / max(total, 1e-300)
        if found:
            v0 = -b * hf[i, 0] - c * hf[i, 2]
            v1 = -b * hf[i, 1] - c * hf[i, 3]
            v2 = 1.0
            length = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
            normal[i, 0], normal[i, 1], normal[i, 2] = v0 / length, v1 / length, v2 / length
            height[i] = a
        else:
            normal[i, 0], normal[i, 1], normal[i, 2] = 0.0, 0.0, 1.0
            height[i] = 0.0
    return normal, height, mu_o, any_ok


@kernel
def plane_step(c, y, at, n, height, any_ok):
    """One `OnePoint._plane` step: frames (N, 6), cos = max(n·z_w, 1e-9) and the next stencil
    centre c − (h_c / cos) z_w (the centre where no sample was on the road)."""
    m = c.shape[0]
    frames, cos_o, nxt = np.empty((m, 6)), np.empty(m), np.empty((m, 3))
    for i in range(m):
        f = _frame(y[i, 0], y[i, 1], y[i, 2], n[i, 0], n[i, 1], n[i, 2])
        for k in range(6):
            frames[i, k] = f[k]
        cos = max(n[i, 0] * f[3] + n[i, 1] * f[4] + n[i, 2] * f[5], 1e-9)
        cos_o[i] = cos
        h_c = (n[i, 0] * (c[i, 0] - at[i, 0]) + n[i, 1] * (c[i, 1] - at[i, 1])
               + n[i, 2] * (c[i, 2] - height[i]))
        for k in range(3):
            nxt[i, k] = c[i, k] - (h_c / cos) * f[3 + k] if any_ok[i] else c[i, k]
    return frames, cos_o, nxt


@kernel
def contour_points(c, y, frames, xi, zeta, w):
    """The one-point follower's samples c + ξ x − ζ z_w + w y: px, py, pz (N·K,)."""
    m, K = c.shape[0], xi.shape[0]
    px, py, pz = np.empty(m * K), np.empty(m * K), np.empty(m * K)
    for i in range(m):
        for k in range(K):
            q = i * K + k
            px[q] = c[i, 0] + xi[k] * frames[i, 0] - zeta[k] * frames[i, 3] + w[k] * y[i, 0]
            py[q] = c[i, 1] + xi[k] * frames[i, 1] - zeta[k] * frames[i, 4] + w[k] * y[i, 1]
            pz[q] = c[i, 2] + xi[k] * frames[i, 2] - zeta[k] * frames[i, 5] + w[k] * y[i, 2]
    return px, py, pz


@kernel
def contour_contact(c, y, n, frames, cos, pz, z, mu, ok, xi, w, mu_p, plane_ok, radius):
    """`OnePoint._evaluate_numpy` after the contour query: point, pen, mu, on_road and the
    guard's cap (the deepest vertical gap at the samples)."""
    m, K = c.shape[0], w.shape[0]
    point, pen_o, mu_o = np.empty((m, 3)), np.empty(m), np.empty(m)
    on_road, cap = np.empty(m, np.bool_), np.empty(m)
    for i in range(m):
        ny = n[i, 0] * y[i, 0] + n[i, 1] * y[i, 1] + n[i, 2] * y[i, 2]
        lean = ny / n[i, 2]
        best, best_k, top, any_ok = -math.inf, -1, -math.inf, False
        xi_sum, w_sum, count = 0.0, 0.0, 0
        for k in range(K):
            q = i * K + k
            if not ok[q]:
                continue
            any_ok = True
            xi_sum += xi[k]
            w_sum += w[k]
            count += 1
            gap = z[q] - pz[q]
            top = max(top, gap)
            g2 = min(gap, gap + w[k] * lean)
            if g2 > best:
                best, best_k = g2, k
        on_road[i] = plane_ok[i] or any_ok
        pen = n[i, 2] * max(best, 0.0) if best_k >= 0 else 0.0
        pen_o[i] = pen
        xi_bar, w_bar = xi_sum / max(count, 1), w_sum / max(count, 1)
        t = math.sqrt(radius * radius - xi_bar * xi_bar) - pen / cos[i]
        for k in range(3):
            point[i, k] = c[i, k] + xi_bar * frames[i, k] + w_bar * y[i, k] - t * frames[i, 3 + k]
        mu_o[i] = mu[i * K + best_k] if best_k >= 0 else mu_p[i]
        cap[i] = top
    return point, pen_o, mu_o, on_road, cap


@kernel
def line_overlap(c, y, r0, width, px, py, z, ok, outer, along, inner, spacing):
    """`geometry.sampled_overlap` for samples laid out per wheel as [outer][along][inner],
    lines along the middle index; also whether any sample of the wheel is on the road.

    The cylinder's bottom is taken at every sample of a wheel first (a loop without
    branches, which vectorizes), then the lines are walked."""
    m = c.shape[0]
    per = outer * along * inner
    cap, any_ok = np.empty(m), np.empty(m, np.bool_)
    bottom, top_z = np.empty(per), np.empty(per)
    half = 0.5 * width + 1e-9
    for i in range(m):
        e0, e1, p0, p1 = _horizontal_frame(y[i, 0], y[i, 1], y[i, 2])
        cos_g = max(y[i, 0] * p0 + y[i, 1] * p1, 1e-6)
        sin_g = y[i, 2]
        c0, c1, c2 = c[i, 0], c[i, 1], c[i, 2]
        found = False
        for k in range(per):
            q = i * per + k
            sx, sy = px[q] - c0, py[q] - c1        # `geometry.cylinder_bottom` (+inf off the cylinder)
            xi = sx * e0 + sy * e1
            sp = sx * p0 + sy * p1
            h2 = r0 * r0 - xi * xi
            zeta = math.sqrt(max(h2, 0.0))
            lateral = (sp - zeta * sin_g) / cos_g
            b = c2 + sp * sin_g / cos_g - zeta / cos_g
            bottom[k] = b if (h2 > 0) & (abs(lateral) <= half) else math.inf
            top_z[k] = z[q] if ok[q] else -math.inf
            found = found | ok[q]
        best = -math.inf
        for o in range(outer if along > 0 else 0):
            for s in range(inner):
                k = o * along * inner + s
                prev_z, prev_b = top_z[k], bottom[k]
                for j in range(1, along):
                    k += inner
                    zj, bj = top_z[k], bottom[k]
                    top, low = max(zj, prev_z), min(bj, prev_b)
                    if math.isfinite(top) and math.isfinite(low):
                        best = max(best, top - low)
                    prev_z, prev_b = zj, bj
        cap[i] = best + spacing * spacing / (8.0 * r0) if cos_g >= LEAN_COS else math.inf
        any_ok[i] = found
    return cap, any_ok


@kernel
def guard_patch(c, y, radius, width, cap, point, normal, pen, touch):
    """`base.guard` in place on the arrays of `disc_patch`; returns the clamped flags."""
    m = c.shape[0]
    clamped = np.zeros(m, np.bool_)
    for i in range(m):
        cp = 0.0 if math.isnan(cap[i]) else max(cap[i], 0.0)       # +inf: no cap
        deep = pen[i] > cp + 1e-12
        o0, o1, o2 = point[i, 0] - c[i, 0], point[i, 1] - c[i, 1], point[i, 2] - c[i, 2]
        lat = o0 * y[i, 0] + o1 * y[i, 1] + o2 * y[i, 2]
        q0, q1, q2 = o0 - lat * y[i, 0], o1 - lat * y[i, 1], o2 - lat * y[i, 2]
        dist = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
        far = touch[i] and not (dist <= radius * (1.0 + 1e-9) and abs(lat) <= 0.5 * width * (1.0 + 1e-9))
        n0, n1, n2 = normal[i, 0], normal[i, 1], normal[i, 2]
        length = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        bad_n = not (math.isfinite(length) and abs(length - 1.0) < 1e-9 and n2 > 0)
        if not (deep or far or bad_n):
            continue
        clamped[i] = True
        if deep:
            pen[i] = cp
        touch[i] = touch[i] and pen[i] > 0
        if far:
            if math.isfinite(dist) and math.isfinite(lat):
                scale = radius / (dist if dist > 0 else 1.0) if dist > radius else 1.0
                lc = min(max(lat, -0.5 * width), 0.5 * width)
                for k in range(3):
                    qk = (q0, q1, q2)[k]
                    point[i, k] = c[i, k] + qk * scale + lc * y[i, k]
            else:
                for k in range(3):
                    point[i, k] = c[i, k]
        if bad_n:
            if math.isfinite(length) and length > 0 and n2 / length > 0:
                normal[i, 0], normal[i, 1], normal[i, 2] = n0 / length, n1 / length, n2 / length
            else:
                normal[i, 0], normal[i, 1], normal[i, 2] = 0.0, 0.0, 1.0
    return clamped


# -- staged evaluation: one compiled call between two road queries -----------------------------
# Each stage is the kernels above called in the order of the methods' `_evaluate_compiled`
# (same formulas, same results); the road's answers come in raw (`geometry.query_raw`) and are
# sanitized here as `sanitize_query` does (`_sanitized`: z and mu; the normals are read where ok only).
@kernel
def stencil_stage(centers, spin_axes, dx, rx, kx, dw, rw, kw, offset):
    """Unit spin axes (`unit_axes_if_valid`) and the patch stencil around the centres
    (`patch_stencil`): (valid, y, px, py, xi, w, tent, hf); the rest is garbage if not valid."""
    y = np.zeros(centers.shape)
    valid = unit_axes_if_valid(centers, spin_axes, y)
    px, py, xi, w, tent, hf = patch_stencil(centers, y, dx, rx, kx, dw, rw, kw, offset)
    return valid, y, px, py, xi, w, tent, hf


@kernel
def one_point_plane(c, y, z, normal, mu, inside, hf, xi, w, tent, r0, width, passes, bridge, rise, ridge,
                    cxi, czeta, cw):
    """One-point follower after the stencil query: `patch_fit`, `plane_step` (one iteration) and
    `contour_points`: (n, mu_p, any_ok, frames, cos, px, py, pz)."""
    z, mu, ok = _sanitized(z, normal, mu, inside)
    n, height, mu_p, any_ok = patch_fit(z, ok, mu, hf, xi, w, tent, r0, width, passes, bridge, rise, ridge)
    frames, cos, _ = plane_step(c, y, c, n, height, any_ok)
    px, py, pz = contour_points(c, y, frames, cxi, czeta, cw)
    return n, mu_p, any_ok, frames, cos, px, py, pz


@kernel
def _patch_and_guard(c, y, normal, point, pen, mu, on_road, radius, width, cap):
    """`disc_patch` then `guard_patch` (the clamped flags appended)."""
    p, nn, pen_o, touch, mu_o, height, fwd, cam = disc_patch(c, y, normal, point, pen, mu, on_road, radius)
    clamped = guard_patch(c, y, radius, width, cap, p, nn, pen_o, touch)
    return p, nn, pen_o, touch, mu_o, height, fwd, cam, clamped


@kernel
def one_point_contact(c, y, n, frames, cos, pz, z, normal, mu, inside, cxi, cw, mu_p, plane_ok, radius,
                      width):
    """One-point follower after the contour query: `contour_contact`, `disc_patch` and the
    guard: (point, normal, pen, in_contact, mu, height, forward, camber, on_road, clamped)."""
    z, mu, ok = _sanitized(z, normal, mu, inside)
    point, pen, mu_eff, on_road, cap = contour_contact(c, y, n, frames, cos, pz, z, mu, ok, cxi, cw, mu_p,
                                                       plane_ok, radius)
    p, nn, pen_o, touch, mu_o, height, fwd, cam, clamped = _patch_and_guard(c, y, n, point, pen, mu_eff,
                                                                            on_road, radius, width, cap)
    return p, nn, pen_o, touch, mu_o, height, fwd, cam, on_road, clamped


@kernel
def _sampled_centre(c, y, z, normal, mu, inside, hf, xi, w, tent, r0, width, passes, bridge, rise, ridge):
    """The sampled methods after the stencil query: `patch_fit`, `centre_frames` and the point
    c − depth_q z_w the lattice phase is taken at."""
    z, mu, ok = _sanitized(z, normal, mu, inside)
    n0, z0, mu0, ok0 = patch_fit(z, ok, mu, hf, xi, w, tent, r0, width, passes, bridge, rise, ridge)
    frames, cos0, height0, depth_q = centre_frames(c, y, z0, n0, r0)
    low = np.empty(c.shape)
    for i in range(c.shape[0]):
        for k in range(3):
            low[i, k] = c[i, k] - depth_q[i] * frames[i, 3 + k]
    return n0, mu0, ok0, frames, cos0, height0, depth_q, low


@kernel
def volume_frame(c, y, z, normal, mu, inside, hf, xi, w, tent, r0, width, passes, bridge, rise, ridge,
                 xi_lattice, spacing, sw):
    """Equivalent volume after the stencil query: `_sampled_centre`, `volume_phase` and
    `sample_points`: (n0, mu0, ok0, frames, cos0, height0, depth_q, phase, xi_l, px, py, pz)."""
    n0, mu0, ok0, frames, cos0, height0, depth_q, low = _sampled_centre(
        c, y, z, normal, mu, inside, hf, xi, w, tent, r0, width, passes, bridge, rise, ridge)
    phase, xi_l = volume_phase(low, y, frames, xi_lattice, spacing)
    px, py, pz = sample_points(c, y, frames, depth_q, xi_l, sw)
    return n0, mu0, ok0, frames, cos0, height0, depth_q, phase, xi_l, px, py, pz


@kernel
def cam_frame(c, y, z, normal, mu, inside, hf, xi, w, tent, r0, width, passes, bridge, rise, ridge,
              cams, xi_lattice, spacing, sw):
    """Enveloping after the stencil query: `_sampled_centre`, `cam_phase` and `sample_points`:
    (n0, mu0, ok0, frames, cos0, depth_q, phase, xi_l, px, py, pz)."""
    n0, mu0, ok0, frames, cos0, height0, depth_q, low = _sampled_centre(
        c, y, z, normal, mu, inside, hf, xi, w, tent, r0, width, passes, bridge, rise, ridge)
    phase, xi_l = cam_phase(low, y, frames, cams, xi_lattice, spacing)
    px, py, pz = sample_points(c, y, frames, depth_q, xi_l, sw)
    return n0, mu0, ok0, frames, cos0, depth_q, phase, xi_l, px, py, pz


@kernel
def lattice_cap(c, y, r0, width, px, py, z, ok, outer, along, inner, spacing, ok0, allowance):
    """`line_overlap` of a method's sample lattice plus its ``allowance`` (m), and which wheels are
    on the road (their patch plane's samples ``ok0`` or any lattice sample): (cap, on_road)."""
    cap, any_ok = line_overlap(c, y, r0, width, px, py, z, ok, outer, along, inner, spacing)
    on_road = np.empty(c.shape[0], np.bool_)
    for i in range(c.shape[0]):
        on_road[i] = ok0[i] or any_ok[i]
        cap[i] = cap[i] + allowance
    return cap, on_road


@kernel
def volume_stage(c, y, px, py, pz, z, normal, mu, inside, n0, mu0, ok0, frames, cos0, height0, depth_q,
                 phase, xi_l, r0, width, along, strips, spacing, w, r2, xi_hi, strip_width, gauss_t, gauss_w,
                 table_volume, table_pen, half_length, fit_ridge, allowance):
    """Equivalent volume after the lattice query: `line_overlap`, `volume_contact`, `disc_patch`
    and the guard: (point, normal, pen, in_contact, mu, height, forward, camber, on_road,
    clamped, volume)."""
    z, mu, ok = _sanitized(z, normal, mu, inside)
    cap, on_road = lattice_cap(c, y, r0, width, px, py, z, ok, 1, along, strips, spacing, ok0, allowance)
    nn, point, pen, mu_eff, volume = volume_contact(
        c, y, frames, cos0, height0, depth_q, n0, mu0, on_road, phase, pz, z, normal, mu, ok, xi_l, w, r2, spacing,
        xi_hi, strip_width, gauss_t, gauss_w, table_volume, table_pen, half_length, width, fit_ridge)
    p, n_o, pen_o, touch, mu_o, height, fwd, cam, clamped = _patch_and_guard(c, y, nn, point, pen, mu_eff,
                                                                             on_road, r0, width, cap)
    return p, n_o, pen_o, touch, mu_o, height, fwd, cam, on_road, clamped, volume


@kernel
def enveloping_stage(c, y, px, py, pz, z, normal, mu, inside, n0, mu0, ok0, frames, cos0, depth_q, phase,
                     r0, width, along, lanes, cams, w, r_lane, u_lattice, reach, a_e, b_e, c_e, l_s,
                     lane_width, spacing, table_volume, table_pen, fit_ridge, allowance):
    """Enveloping after the lattice query: `line_overlap`, `enveloping_contact`, `disc_patch`
    and the guard: (point, normal, pen, in_contact, mu, height, forward, camber, on_road,
    clamped, volume)."""
    z, mu, ok = _sanitized(z, normal, mu, inside)
    cap, on_any = lattice_cap(c, y, r0, width, px, py, z, ok, 2, along, lanes, spacing, ok0, allowance)
    nn, point, pen, mu_eff, on_road, volume = enveloping_contact(
        c, y, frames, cos0, depth_q, n0, mu0, on_any, phase, pz, z, normal, mu, ok, cams, w, r_lane, u_lattice,
        reach, a_e, b_e, c_e, l_s, width, lane_width, spacing, table_volume, table_pen, fit_ridge, r0)
    p, n_o, pen_o, touch, mu_o, height, fwd, cam, clamped = _patch_and_guard(c, y, nn, point, pen, mu_eff,
                                                                             on_road, r0, width, cap)
    return p, n_o, pen_o, touch, mu_o, height, fwd, cam, on_road, clamped, volume
