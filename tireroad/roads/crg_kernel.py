"""OpenCRG evaluation in compiled loops, from arrays read back from pycrg once at load.

pycrg (the OpenCRG C library) costs a few microseconds per call, more than the
arithmetic of a 4-wheel query; `CrgRoad` therefore evaluates the road itself with the
kernels here and keeps pycrg for reading the file and as the reference
(``tests/test_crg_kernel.py`` compares the two at >= 1e5 points per sample file).

What is read back (`CrgTables.from_pycrg`), all after the file's modifiers (scale,
offset, re-positioning, NaN mode) are applied, as OpenCRG evaluates them:

* ``DataSet.grid()``: the reference line x, y (m) and heading (rad) at each cross
  section, its elevation (slope integrated, m) and banking (m/m), the long-section
  positions v (m) and the grid of heights relative to the reference line (m; NaN where
  the file's NaN mode kept holes).
* The contact point's options: border modes in u and v (none = not evaluated, zero,
  keep last, repeat, reflect) and offsets (m), smoothing zones at the start and end (m),
  curvature mode, reference line continuation (closed tracks).
* The reference line's end headings and end points that OpenCRG extrapolates with
  beyond either end (read from ``uv_to_xy`` there: they are OpenCRG's header values,
  which can differ from the last grid heading).

What is computed, each as OpenCRG's C code does it (crgEvalz.c, crgEvalxy2uv.c,
crgEvalpk.c; pycrg's copy, with its fix of the reflect mode's repetition count), the
same formulas, equal to pycrg's answers to round-off (where the hot path multiplies by
a reciprocal tabulated at load where OpenCRG divides):

* `uv_to_z`: the cell (u evenly spaced; v evenly spaced or not, by bisection),
  OpenCRG's bilinear form ``(z11 fv + z10) fu + z01 fv + z00`` (a NaN corner makes the
  cell NaN), the border modes and offsets, smoothing, the reference line elevation and
  banking (banking at v clipped to the road).
* `xy_to_uv`: OpenCRG's local search along the reference polyline (walk forward while
  the point is ahead of the normal at a point, back while behind), its start taken from
  a history of the last 50 answers (within 0.3 m of one: that one's segment; within
  2.2 m: the first such) or a coarse scan of every 10th reference point; v is the
  distance to the segment, u interpolated between the normals at its ends; linear
  extrapolation past either end. The history is state kept between calls (`CrgTables`
  ``hist_*``), as OpenCRG's contact point keeps it: the same sequence of points gives
  the same answers. A closed line's search that would wrap round for ever (a point
  ahead of every reference point) answers NaN instead of hanging. On a straight
  reference line the search's answer is the projection on it, taken directly.
* `uv_to_pk`: heading (not interpolated: constant per segment) and curvature from the
  cross product of reference points 0.5 m apart (lateral mode: 1 / (1 / kappa - v)).

`crg_query_kernel` is `CrgRoad`'s query in one call: (x, y) -> (u, v) -> on-road mask,
height, the difference normal `CrgRoad` takes (heights at u +- h_u and v +- h_v,
one-sided at the borders and at holes, turned into x-y with the heading and curvature
at (u, v)), friction 1. The kernels run as plain Python when numba is missing
(`tireroad.jit`); `CrgRoad` then takes its pycrg path.

Speed (numba): a call between compiled functions that passes arrays costs 100-200 ns
(the callee takes a reference to each array and drops it on return), more than a
few points' arithmetic, so the hot loops are written flat, the query's passes are
inlined into it (`_inlined`) and the heights of its rare cases are written out in its
full path rather than called; the faithful per-point cores (`_z_at`, `_index_v`,
`_pk_at`) serve the rest. In the hot loops the scalars are read into locals once per
call, what is the same for every point is tabulated at load (`search_directions`), a
reference point's entries sit side by side in its row of ``line``, and the four
difference heights of a point are no searches: they are taken at u +- h_u, v +- h_v of
the centre's (u, v), mostly from the centre's cell. The query is three passes: the
search (`crg_xy_to_uv`), a lean pass over the points in the core whose difference
steps stay in their cell, most of a contact patch (`_core_pass`), and the full path for
the rest (`_full_pass`: road edges, holes, border modes, cell edges), the same formulas
in the same order, so the same bits (one loop for all cases, or the search and the lean
pass in one, spills registers at every point); then the normals are scaled to length
1 apart (`_unit_normals`: the square roots and divisions, which in the passes waited at
the end of each point's chain, taken several points at a time). Where a shortcut
replaces one of OpenCRG's operations it gives the same double: the search's second
interpolation term is the negated product its walk took at the answer's index; the
lean pass tests a difference step against the cell's edges by the fraction where a
margin shows that the full path's test holds (`_core_margins`), and looks for a point's
long-section cell (uneven spacing) in the last point's and its neighbours before the
bins. A curved query costs more than a straight one by the search (three walk steps,
the interpolation's division, the history) and by the banking and stretch terms
(1 / (1 - kappa v), a division, `_upward`); the rest is the grid's arithmetic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tireroad import jit


def _inlined(func):
    """`jit.kernel`, but inlined into its compiled callers (numba's ``inline="always"``).

    A compiled call that passes arrays costs 100-200 ns: the callee takes a reference to
    each array on entry and drops it on return. Inlined, the passes of `crg_query_kernel`
    cost nothing to call; called from Python (the tests), they compile on their own.
    """
    if jit.numba is None:
        return func
    return jit.numba.njit(inline="always", cache=True, nogil=True, error_model="numpy")(func)

# Border modes (OpenCRG's dCrgBorderMode*)
BORDER_NONE, BORDER_ZERO, BORDER_KEEP, BORDER_REPEAT, BORDER_REFLECT = 0, 1, 2, 3, 4
# Contact point option ids (dCrgCpOption*)
OPT_BORDER_MODE_U, OPT_BORDER_MODE_V, OPT_CURV_MODE = 1, 2, 3
OPT_BORDER_OFFSET_U, OPT_BORDER_OFFSET_V, OPT_SMOOTH_U_BEGIN, OPT_SMOOTH_U_END = 5, 6, 7, 8
OPT_REFLINE_CONTINUE = 13
HISTORY_SIZE = 50                 # dCrgHistoryStdSize
HISTORY_CLOSE, HISTORY_FAR = 0.3, 2.2   # m, the contact point's defaults (REFLINE_SEARCH_CLOSE / _FAR)
MAX_BORDER_ERROR = 1.0e-8         # m, OpenCRG's tolerance at the v border of unevenly spaced long sections

# Index of each scalar in `CrgTables.par` (float64) and `CrgTables.flags` (int64)
(P_U0, P_U1, P_DU, P_V0, P_V1, P_DV, P_OFFSET_U, P_OFFSET_V, P_SMOOTH_BEGIN, P_SMOOTH_END,
 P_CLOSE_MIN, P_CLOSE_MAX, P_X_FIRST, P_Y_FIRST, P_COS_FIRST, P_SIN_FIRST, P_X_LAST, P_Y_LAST,
 P_COS_LAST, P_SIN_LAST, P_PHI_FIRST, P_PHI_LAST, P_CLOSE_DIST2, P_FAR_DIST2, P_REFZ_FIRST,
 P_REFZ_LAST, P_ROAD_V0, P_ROAD_V1, P_LINE_X0, P_LINE_Y0, P_LINE_TX, P_LINE_TY, P_VBIN_INV) = range(33)
(F_NU, F_NV, F_V_EVEN, F_MODE_U, F_MODE_V, F_CURV_LATERAL, F_CLOSED, F_CONTINUE_CLOSED, F_HAS_BANK,
 F_SMOOTH_BEGIN, F_SMOOTH_END, F_SEARCH_CLOSED, F_FAST, F_STRAIGHT) = range(14)
# Columns of `CrgTables.line`
(L_X, L_Y, L_PHI, L_REFZ, L_BANK, L_PK_PHI, L_PK_COS, L_PK_SIN, L_PK_CURV, L_INV_LEN, L_INV_TA,
 L_INV_TB, L_FWD_X, L_FWD_Y, L_BACK_X, L_BACK_Y, L_SEG_X, L_SEG_Y) = range(18)


@dataclass
class CrgTables:
    """The arrays and scalars the kernels evaluate an OpenCRG data set from.

    Attributes
    ----------
    z : ndarray (nu, nv), m
        Heights relative to the reference line (NaN = hole), cross section first.
    v : ndarray (2, nv)
        Long-section positions (m) and the reciprocal width of the cell that starts at
        each (1/m; the last unused).
    line : ndarray (nu, 18)
        Reference line, a row per cross section (columns ``L_*``; a reference point's
        entries side by side, which the search and the query read together): x (m), y (m), heading of the
        segment that starts there (rad, OpenCRG's phi channel), elevation (m), banking
        (m/m); then per u cell what OpenCRG's heading and curvature evaluation answers
        there (heading, its cosine and sine, curvature of the reference line in 1/m);
        then per search interval the reciprocals of the x-y search's segment length and
        of its two interpolation denominators (`search_reciprocals`) and the differences
        of reference points its walks take (`search_directions`, m).
    par, flags : ndarray
        Scalars (index names ``P_*``, ``F_*`` of this module).
    vbin : ndarray (int64)
        Unevenly spaced long sections: the cell index at the start of each of equal v
        bins half the narrowest cell wide (``par[P_VBIN_INV]`` bins per m), a start for
        the cell search that is at most one cell off.
    hist_x, hist_y, hist_index, hist_state : ndarray
        The x-y search history (OpenCRG's contact point history, newest first), kept as
        a ring (``hist_state`` = entries used, position of the newest), updated by `xy_to_uv`.
    """

    z: np.ndarray
    v: np.ndarray
    line: np.ndarray
    par: np.ndarray
    flags: np.ndarray
    vbin: np.ndarray
    hist_x: np.ndarray
    hist_y: np.ndarray
    hist_index: np.ndarray
    hist_state: np.ndarray

    @classmethod
    def from_pycrg(cls, dataset, cp) -> "CrgTables":
        """Read the tables back from a loaded pycrg data set (modifiers applied) and a contact point."""
        g = dataset.grid()
        nu, nv = g.z.shape
        (u0, u1), (v0, v1) = dataset.u_range(), dataset.v_range()
        du, dv = dataset.increments()
        phi = np.append(g.phi[1:], g.phi[-1])          # OpenCRG's phi[i]: heading of segment i -> i+1
        closed = dataset.closed_track_data()

        def opt_int(key, default):
            value = cp.option_get_int(key)
            return default if value is None else int(value)

        def opt_float(key):
            value = cp.option_get_double(key)
            return (value is not None), (0.0 if value is None else float(value))

        # the end points and headings OpenCRG extrapolates with (its header values), read
        # where it extrapolates: past the ends, on a contact point that does not wrap u round
        probe = dataset.create_contact_point()
        probe.option_remove(OPT_REFLINE_CONTINUE)
        ends = []
        for u, step in ((u0, -du), (u1, du)):
            (xa, ya), (xb, yb) = probe.uv_to_xy(u + step, 0.0), probe.uv_to_xy(u + step, 1.0)
            c, s = yb - ya, xa - xb
            ends.append((xa - step * c, ya - step * s, c, s))
        has_sb, smooth_begin = opt_float(OPT_SMOOTH_U_BEGIN)
        has_se, smooth_end = opt_float(OPT_SMOOTH_U_END)
        par = np.zeros(33)
        par[[P_U0, P_U1, P_DU, P_DV, P_ROAD_V0, P_ROAD_V1]] = u0, u1, du, dv, v0, v1
        par[P_V0], par[P_V1] = core_v_range(dataset, dv > 0)
        par[P_OFFSET_U], par[P_OFFSET_V] = opt_float(OPT_BORDER_OFFSET_U)[1], opt_float(OPT_BORDER_OFFSET_V)[1]
        par[P_SMOOTH_BEGIN], par[P_SMOOTH_END] = smooth_begin, smooth_end
        par[P_CLOSE_MIN], par[P_CLOSE_MAX] = (closed[2], closed[3]) if closed[1] else (u0, u1)
        par[[P_X_FIRST, P_Y_FIRST, P_COS_FIRST, P_SIN_FIRST]] = ends[0]
        par[[P_X_LAST, P_Y_LAST, P_COS_LAST, P_SIN_LAST]] = ends[1]
        par[P_PHI_FIRST] = probe.uv_to_pk(u0 - 1.0, 0.0)[0]       # before the start: phi(first)
        # past the end: phi(last) where OpenCRG's curvature stencil (0.5 m) has more than one
        # segment; with one it never answers phi(last)
        par[P_PHI_LAST] = probe.uv_to_pk(u1 + 1.0, 0.0)[0] if int(0.5 / du) >= 2 else math.nan
        par[P_CLOSE_DIST2], par[P_FAR_DIST2] = HISTORY_CLOSE ** 2, HISTORY_FAR ** 2
        par[P_REFZ_FIRST], par[P_REFZ_LAST] = g.ref_z[0], g.ref_z[-1]
        flags = np.zeros(14, np.int64)
        flags[F_NU], flags[F_NV], flags[F_V_EVEN] = nu, nv, dv > 0
        flags[F_MODE_U] = opt_int(OPT_BORDER_MODE_U, BORDER_NONE)
        flags[F_MODE_V] = opt_int(OPT_BORDER_MODE_V, BORDER_KEEP)
        flags[F_CURV_LATERAL] = opt_int(OPT_CURV_MODE, -1) == 0
        flags[F_CLOSED] = bool(closed[1])
        flags[F_CONTINUE_CLOSED] = opt_int(OPT_REFLINE_CONTINUE, 0) == 1
        flags[F_HAS_BANK] = bool(np.any(g.bank != 0.0))
        flags[F_SMOOTH_BEGIN], flags[F_SMOOTH_END] = has_sb, has_se
        # OpenCRG's search takes the closed-track branch when border mode u is 1 (it tests
        # option id 1, the u border mode, for the value 1 where the continuation was meant)
        flags[F_SEARCH_CLOSED] = flags[F_MODE_U] == 1
        # the query's shortcut (`crg_query_kernel`) holds where no smoothing or closed line
        # changes the heights and the road's v range is OpenCRG's core range
        flags[F_FAST] = not (has_sb or has_se or closed[1]) and par[P_V0] <= v0 and v1 <= par[P_V1]
        flags[F_STRAIGHT] = not closed[1] and straight_line(g.x, g.y, g.u, par)
        pk_phi, pk_curv = heading_curvature(g.x, g.y, phi, du, par[P_PHI_FIRST], par[P_PHI_LAST])
        line = np.ascontiguousarray(np.column_stack([g.x, g.y, phi, g.ref_z, g.bank, pk_phi, np.cos(pk_phi),
                                                     np.sin(pk_phi), pk_curv, *search_reciprocals(g.x, g.y),
                                                     *search_directions(g.x, g.y)]),
                                    dtype=float)
        with np.errstate(divide="ignore"):
            vgrid = np.vstack([g.v, np.append(1.0 / np.diff(g.v), np.nan)])
        width = float(np.min(np.diff(g.v)))
        nbin = int(min(4096, math.ceil((g.v[-1] - g.v[0]) / (0.5 * width)) + 1))
        par[P_VBIN_INV] = (nbin - 1) / (g.v[-1] - g.v[0])
        starts = g.v[0] + np.arange(nbin) / par[P_VBIN_INV]
        vbin = np.minimum(np.searchsorted(g.v, starts, side="right") - 1, nv - 2).astype(np.int64)
        return cls(np.ascontiguousarray(g.z, dtype=float), np.ascontiguousarray(vgrid, dtype=float), line,
                   par, flags, np.maximum(vbin, 0), np.zeros(HISTORY_SIZE), np.zeros(HISTORY_SIZE),
                   np.zeros(HISTORY_SIZE, np.int64), np.zeros(2, np.int64))

    def reset_history(self):
        """Forget the search history (as a new OpenCRG contact point)."""
        self.hist_index[:] = 0
        self.hist_state[:] = 0

    def args(self):
        """The arrays in the order the kernels take them (`crg_query_kernel` also takes ``vbin``)."""
        return (self.z, self.v, self.line, self.par, self.flags,
                self.hist_x, self.hist_y, self.hist_index, self.hist_state)

    def xy_to_uv(self, x, y):
        """(u, v) in m of world points (history updated); NaN where the search would not end."""
        return crg_xy_to_uv(np.asarray(x, dtype=float), np.asarray(y, dtype=float), *self.args())

    def uv_to_z(self, u, v):
        """Heights (m) at (u, v), border modes applied; NaN where OpenCRG evaluates none."""
        return crg_uv_to_z(np.asarray(u, dtype=float), np.asarray(v, dtype=float), *self.args()[:5])

    def uv_to_pk(self, u, v):
        """Heading (rad) and curvature (1/m) at (u, v)."""
        return crg_uv_to_pk(np.asarray(u, dtype=float), np.asarray(v, dtype=float), *self.args()[:5])


def heading_curvature(x, y, phi, du, phi_first, phi_last):
    """OpenCRG's heading (rad) and reference-line curvature (1/m) in each u cell (crgEvalpk.c).

    Curvature from the cross product of the reference points n = 0.5 m / du cells before
    and after (at least 1); within n cells of the start, the start heading and 0; within
    n of the end, the end heading and 0; else the heading of the cell's segment (``phi``,
    OpenCRG's phi channel). The last entry (no cell starts there) repeats the one before.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    nu = len(x)
    n = max(1, int(0.5 / du))
    hd = 1.0 / math.pow(du * n, 3.0)
    iu = np.arange(nu - 1)
    mid = (iu >= n) & (iu + n < nu)
    k = iu[mid]
    curv = np.zeros(nu)
    curv[:-1][mid] = ((x[k] - x[k - n]) * (y[k + n] - y[k]) - (y[k] - y[k - n]) * (x[k + n] - x[k])) * hd
    heading = np.where(iu < n, phi_first, np.where(mid, np.asarray(phi, dtype=float)[:-1], phi_last))
    heading = np.append(heading, heading[-1])
    curv[-1] = curv[-2]
    return heading, curv


STRAIGHT_TOL = 1e-11     # m: a reference line this close to a straight, evenly spaced one is straight


def straight_line(x, y, u, par) -> bool:
    """Whether the reference line is straight (`STRAIGHT_TOL`), its points at their u along
    it and OpenCRG's extrapolation at both ends along it too; then sets the line's start
    and direction in ``par``.

    OpenCRG's x-y to u-v search on such a line answers the projection on it, u = u0 +
    (P - X0).t and v = t x (P - X0), whatever segment it starts from (all normals are
    parallel): `crg_xy_to_uv` then takes the projection directly (equal to round-off).
    """
    x, y, u = (np.asarray(a, dtype=float) for a in (x, y, u))
    length = math.hypot(x[-1] - x[0], y[-1] - y[0])
    if not length > 0.0:
        return False
    tx, ty = (x[-1] - x[0]) / length, (y[-1] - y[0]) / length
    along = (x - x[0]) * tx + (y - y[0]) * ty
    across = (y - y[0]) * tx - (x - x[0]) * ty
    ok = (np.abs(across).max() <= STRAIGHT_TOL and np.abs(along - (u - u[0])).max() <= STRAIGHT_TOL
          and max(abs(par[P_COS_FIRST] - tx), abs(par[P_SIN_FIRST] - ty), abs(par[P_COS_LAST] - tx),
                  abs(par[P_SIN_LAST] - ty)) <= STRAIGHT_TOL / max(1.0, length)
          and math.hypot(par[P_X_FIRST] - x[0], par[P_Y_FIRST] - y[0]) <= STRAIGHT_TOL
          and math.hypot(par[P_X_LAST] - x[-1], par[P_Y_LAST] - y[-1]) <= STRAIGHT_TOL)
    par[[P_LINE_X0, P_LINE_Y0, P_LINE_TX, P_LINE_TY]] = x[0], y[0], tx, ty
    return bool(ok)


def search_reciprocals(x, y):
    """Per reference point i (the search interval i - 1 .. i): 1 / |P_i - P_(i-1)| (1/m) and
    the reciprocals of crgEvalxy2uv.c's denominators (P_i - P_(i-2)).(P_i - P_(i-1)) and
    (P_(i+1) - P_(i-1)).(P_i - P_(i-1)) (1/m^2; indices clipped to the line), so that the
    search multiplies where OpenCRG divides (equal to round-off). Entry 0 is unused.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    nu = len(x)
    i = np.arange(1, nu)
    im2, nxt = np.maximum(i - 2, 0), np.minimum(i + 1, nu - 1)
    x2x1, y2y1 = x[i] - x[i - 1], y[i] - y[i - 1]
    x2x0, y2y0 = x[i] - x[im2], y[i] - y[im2]
    x3x1, y3y1 = x[nxt] - x[i - 1], y[nxt] - y[i - 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        rows = [1.0 / np.sqrt(x2x1 * x2x1 + y2y1 * y2y1), 1.0 / (x2x0 * x2x1 + y2y0 * y2y1),
                1.0 / (x3x1 * x2x1 + y3y1 * y2y1)]
    return [np.append(np.nan, r) for r in rows]


def search_directions(x, y):
    """Per reference point i the differences of reference points that crgEvalxy2uv.c's
    walks and answer take at i (m; indices clipped to the line as there): the forward
    walk's normal direction P_(i+1) - P_(i-1) (also the answer's P_(i+1) - P_(i-1)), the
    backward walk's P_i - P_(i-2) and the segment P_i - P_(i-1), x rows then y rows.

    A difference of two doubles tabulated is the same double as computed in the loop, so
    the search answers the same bits with two loads where it took four and a subtraction.
    Entry 0 is unused (the search's index is >= 1).
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    nu = len(x)
    i = np.arange(1, nu)
    im2, nxt = np.maximum(i - 2, 0), np.minimum(i + 1, nu - 1)
    rows = [x[nxt] - x[i - 1], y[nxt] - y[i - 1], x[i] - x[im2], y[i] - y[im2], x[i] - x[i - 1], y[i] - y[i - 1]]
    return [np.append(np.nan, r) for r in rows]


def core_v_range(dataset, even: bool) -> tuple[float, float]:
    """The v range OpenCRG's height evaluation takes as the road's core (its border modes
    apply outside), m.

    Mostly ``dataset.v_range()``, the extent of the long sections. A file with evenly
    spaced long sections but no ``LONG_SECTION_V_RIGHT`` / ``_LEFT`` (OpenCRG's minimal
    example handmade_straight_NaN.crg) keeps OpenCRG's core range at v = 0 .. 0 while
    its long sections run 0 .. 3 m: every v but 0 is then outside the core, where the
    default mode (keep last) still interpolates but others (none, zero, repeat, reflect,
    offsets) do not. Each end is found where OpenCRG's height, with border mode v
    'none', starts to exist: at the long sections' end or at 0.
    """
    lo, hi = (float(a) for a in dataset.v_range())
    if not even:
        return lo, hi
    probe = dataset.create_contact_point()
    probe.option_set_int(OPT_BORDER_MODE_U, BORDER_KEEP)
    probe.option_set_int(OPT_BORDER_MODE_V, BORDER_NONE)
    u = 0.5 * sum(dataset.u_range())

    def edge(candidates, outward):
        for c in candidates:
            if probe.try_uv_to_z(u, c) is not None and probe.try_uv_to_z(u, np.nextafter(c, outward)) is None:
                return c
        return candidates[0]

    return edge((lo, 0.0, hi), -np.inf), edge((hi, 0.0, lo), np.inf)


# --------------------------------------------------------------------------------------
# Scalar cores (one point), as crgEvalz.c / crgEvalpk.c / crgEvalxy2uv.c
# --------------------------------------------------------------------------------------
@jit.kernel
def _fmod(a, b):
    """C's fmod (exact, the sign of ``a``; NaN for b = 0 or infinite a), without numpy's
    ufunc, which slows every loop that may call it in numba."""
    if b == 0.0 or not math.isfinite(a) or b != b:
        return math.nan
    return math.copysign(abs(a) % abs(b), a)


@jit.kernel
def _floor(a):
    """floor as a float (C's floor: infinities stay)."""
    if not math.isfinite(a) or abs(a) >= 4503599627370496.0:      # 2**52: already integral
        return a
    return float(math.floor(a))


@jit.kernel
def _fold(x, x0, x1, dx, frac, mode):
    """OpenCRG's REPEAT and REFLECT border modes along one axis: the position ``x`` (m) folded
    into the core [x0, x1] with cell size ``dx``; returns (fraction in cells, folded x)."""
    max_frac = (x1 - x0) / dx
    if mode == BORDER_REPEAT:
        frac = _fmod((x - x0) / dx, max_frac)
        if frac < 0.0:
            frac += max_frac
    else:
        rep = _floor(abs((x - x0) / (x1 - x0)))
        frac = abs(frac) - rep * max_frac
        if _fmod(rep, 2.0) != 0.0:
            frac = max_frac - frac
    return frac, x0 + frac * dx


@jit.kernel
def _valid_u(u, par, flags):
    """crgEvalu2uvalid: u wrapped into the closed range (continuation mode 'close track')."""
    lo, hi = par[P_CLOSE_MIN], par[P_CLOSE_MAX]
    if flags[F_CLOSED] and flags[F_CONTINUE_CLOSED] and (u < lo or u > hi):
        u = _fmod(u - lo, hi - lo)
        u = u + lo if u > 0.0 else u + hi
    return u


@jit.kernel
def _index_v(v, vgrid, par, flags):
    """(outside, in core area, calc value, index, fraction, v, mode) of v; index -1: not evaluated."""
    nv = flags[F_NV]
    mode = flags[F_MODE_V]
    v0, v1 = par[P_V0], par[P_V1]
    core, calc = True, True
    outside = v < v0 or v > v1
    if flags[F_V_EVEN]:
        dv = par[P_DV]
        frac = (v - v0) / dv
        calc_index = True
        if v < v0 or v > v1:
            core = False
            if mode == BORDER_NONE:
                return outside, core, calc, -1, 0.0, v, mode
            elif mode == BORDER_KEEP:
                if frac < 0.0:
                    frac, calc_index = 0.0, False
            elif mode == BORDER_ZERO:
                calc = False
            elif mode == BORDER_REPEAT or mode == BORDER_REFLECT:
                frac, v = _fold(v, v0, v1, dv, frac, mode)
                core = True
        index = 0
        if calc_index:
            if frac < 0.0:
                frac = 0.0
            if not frac < nv - 1:                 # (NaN as C's size_t cast on x86: past the end)
                index, frac = nv - 2, 1.0
            else:
                index = int(frac)
                frac -= index
        return outside, core, calc, index, frac, v, mode
    # unevenly spaced long sections: bisection
    pos = v
    if pos < v0 or pos > v1:
        core = False
        mode = BORDER_KEEP
        if abs(pos - v0) < MAX_BORDER_ERROR:
            pos = v0
        elif abs(pos - v1) < MAX_BORDER_ERROR:
            pos = v1
        else:
            mode = flags[F_MODE_V]
            if mode == BORDER_NONE:
                return outside, core, calc, -1, 0.0, v, mode
            if mode == BORDER_ZERO:
                calc = False
        span = v1 - v0
        if mode == BORDER_REPEAT:
            if pos > v1:
                pos = v0 + _fmod(pos - v1, span)
            elif pos < v0:
                pos = v1 + _fmod(pos - v0, span)
            core = True
            if abs(pos - v0) < MAX_BORDER_ERROR:
                pos = v0
            elif abs(pos - v1) < MAX_BORDER_ERROR:
                pos = v1
        elif mode == BORDER_REFLECT:
            if pos > v1:
                rem = _fmod(pos - v1, span)
                rep = _floor(abs((pos - v1) / span))
                pos = v1 - rem if _fmod(rep, 2.0) == 0.0 else v0 + rem
            elif pos < v0:
                rem = _fmod(pos - v0, span)
                rep = _floor(abs((pos - v0) / span))
                pos = v1 + rem if _fmod(rep, 2.0) != 0.0 else v0 - rem
            core = True
    lo, hi = 0, nv - 1
    while True:
        mid = (lo + hi) // 2
        if mid <= lo:
            break
        if pos < vgrid[0, mid]:
            hi = mid
        else:
            lo = mid
    frac = (pos - vgrid[0, lo]) / (vgrid[0, lo + 1] - vgrid[0, lo])
    if frac > 1.0:
        frac = 1.0
    elif frac < 0.0:
        frac = 0.0
    return outside, core, calc, lo, frac, v, mode


@jit.kernel
def _z_at(u, v, z, vgrid, line, par, flags):
    """crgDataEvaluv2z: height (m) at (u, v), NaN where OpenCRG evaluates none."""
    nu = flags[F_NU]
    u0, u1, du = par[P_U0], par[P_U1], par[P_DU]
    if u != u or v != v:                          # NaN in: no answer (OpenCRG's is undefined)
        return math.nan
    if flags[F_CLOSED]:
        u = _valid_u(u, par, flags)
    mode_u = flags[F_MODE_U]
    core_u, calc, calc_bank, smooth_base_at = True, True, True, 0
    z_offset = 0.0
    frac_u = (u - u0) / du
    calc_index = True
    if u < u0 or u > u1:
        core_u = False
        if mode_u == BORDER_NONE:
            return math.nan
        elif mode_u == BORDER_KEEP:
            if frac_u < 0.0:
                frac_u, calc_index, smooth_base_at = 0.0, False, 1
            else:
                smooth_base_at = 2
        elif mode_u == BORDER_ZERO:
            calc, calc_bank = False, False
            smooth_base_at = 1 if frac_u < 0.0 else 2
        elif mode_u == BORDER_REPEAT or mode_u == BORDER_REFLECT:
            frac_u, u = _fold(u, u0, u1, du, frac_u, mode_u)
            core_u = True
        z_offset += par[P_OFFSET_U]
    iu = 0
    if calc_index:
        if frac_u < 0.0:
            frac_u = 0.0
        if not frac_u < nu - 1:
            iu, frac_u = nu - 2, 1.0
        else:
            iu = int(frac_u)
            frac_u -= iu
    out_v, core_v, calc_v, iv, frac_v, v, mode_v = _index_v(v, vgrid, par, flags)
    if iv < 0:
        return math.nan
    calc = calc and calc_v
    if out_v:
        z_offset += par[P_OFFSET_V]
    out = 0.0
    if calc:
        z00 = z[iu, iv]
        z10 = z[iu + 1, iv] - z00
        z01 = z[iu, iv + 1]
        z11 = z[iu + 1, iv + 1] - (z10 + z01)
        z01 -= z00
        out = (z11 * frac_v + z10) * frac_u + z01 * frac_v + z00
    smooth, scale, base = False, 1.0, 0.0
    if flags[F_SMOOTH_BEGIN] or flags[F_SMOOTH_END]:
        if core_u or smooth_base_at:
            if flags[F_SMOOTH_BEGIN]:
                zone = par[P_SMOOTH_BEGIN]
                if u - u0 <= zone:
                    scale = 0.0 if u < u0 else (u - u0) / zone
                    smooth_base_at, smooth = 1, True
            if flags[F_SMOOTH_END]:
                zone = par[P_SMOOTH_END]
                if u1 - u <= zone:
                    scale = 0.0 if u > u1 else (u1 - u) / zone
                    smooth_base_at, smooth = 2, True
        if smooth_base_at == 1:
            base += par[P_REFZ_FIRST]
        elif smooth_base_at == 2:
            base += par[P_REFZ_LAST]
    if frac_u < 0.0:
        frac_u = 0.0
    elif frac_u > 1.0:
        frac_u = 1.0
    out += line[iu, L_REFZ] + frac_u * (line[iu + 1, L_REFZ] - line[iu, L_REFZ])
    if flags[F_HAS_BANK] and calc_bank:
        b = line[iu, L_BANK] + frac_u * (line[iu + 1, L_BANK] - line[iu, L_BANK])
        vb = min(max(v, par[P_V0]), par[P_V1])
        out += b * vb
    if not core_u:
        if mode_u == BORDER_ZERO:
            out = z_offset
        elif mode_u == BORDER_KEEP:
            out += z_offset
    elif not core_v:
        if mode_v == BORDER_ZERO:
            out = z_offset
        elif mode_v == BORDER_KEEP:
            out += z_offset
    if smooth:
        out = base + (out - base) * scale
    return out


@jit.kernel
def _pk_at(u, v, line, par, flags):
    """crgDataEvaluv2pk: heading (rad) and curvature (1/m) at (u, v), from the u cell's
    entry of `heading_curvature` (lateral mode: 1 / (1 / kappa - v))."""
    nu = flags[F_NU]
    if u != u:
        return math.nan, math.nan
    if flags[F_CLOSED]:
        u = _valid_u(u, par, flags)
    frac = (u - par[P_U0]) / par[P_DU]
    if frac < 0.0:
        iu = 0
    elif frac >= nu - 1:
        iu = nu - 2
    else:
        iu = int(frac)
    return line[iu, L_PK_PHI], _lateral(line[iu, L_PK_CURV], v, flags[F_CURV_LATERAL] != 0)


@jit.kernel
def _lateral(curv, v, lateral):
    """Curvature at lateral position v (m) of a reference-line curvature (``lateral``: OpenCRG's
    default mode, else the reference line's)."""
    if lateral and abs(curv) > 1.0e-10:
        radius = 1.0 / curv - v
        curv = 1.0e6 if abs(radius) < 1.0e-6 else 1.0 / radius
    return curv




@jit.kernel
def _slope(za, zc, zb, a, c, b):
    """Difference quotient (zb - za) / (b - a), one-sided from (c, zc) where za or zb is NaN,
    0 where both are or the step is 0 (as `slope_with_holes`)."""
    if za == za and zb == zb and b != a:
        return (zb - za) / (b - a)
    if zb == zb and b != c:
        return (zb - zc) / (b - c)
    if za == za and c != a:
        return (zc - za) / (c - a)
    return 0.0


def slope_with_holes(za, zc, zb, a, c, b):
    """`_slope` on arrays (the pycrg path of `CrgRoad`)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(np.isfinite(za) & np.isfinite(zb) & (b != a), (zb - za) / (b - a), np.nan)
        right = np.isnan(out) & np.isfinite(zb) & (b != c)
        out[right] = ((zb - zc) / (b - c))[right]
        left = np.isnan(out) & np.isfinite(za) & (c != a)
        out[left] = ((zc - za) / (c - a))[left]
    out[np.isnan(out)] = 0.0
    return out


# --------------------------------------------------------------------------------------
# Array kernels
# --------------------------------------------------------------------------------------
@jit.kernel
def crg_uv_to_z(u, v, z, vgrid, line, par, flags):
    """Heights (m) at arrays of (u, v) (`_z_at` per point)."""
    out = np.empty(u.shape[0])
    for i in range(u.shape[0]):
        out[i] = _z_at(u[i], v[i], z, vgrid, line, par, flags)
    return out


@jit.kernel
def crg_uv_to_pk(u, v, z, vgrid, line, par, flags):
    """Heading (rad) and curvature (1/m) at arrays of (u, v)."""
    phi, curv = np.empty(u.shape[0]), np.empty(u.shape[0])
    for i in range(u.shape[0]):
        phi[i], curv[i] = _pk_at(u[i], v[i], line, par, flags)
    return phi, curv


@_inlined
def crg_xy_to_uv(x, y, z, vgrid, line, par, flags, hist_x, hist_y, hist_index, hist_state):
    """crgEvalxy2uvPtr on arrays: (u, v) in m of world points, in order, the history carried
    from one point to the next (and to the next call).

    NaN, NaN where OpenCRG's closed-line search would wrap round for ever (the history is
    then untouched), and for non-finite points (skipped). On a straight reference line
    the projection on it (`straight_line`; the history is not used). One flat loop:
    numba calls to helpers taking arrays cost more than the search itself.
    """
    n = x.shape[0]
    uo, vo = np.empty(n), np.empty(n)
    nu, closed, size = flags[F_NU], flags[F_CLOSED] != 0, hist_x.shape[0]
    straight, ux0, uy0, tx, ty = flags[F_STRAIGHT] != 0, par[P_LINE_X0], par[P_LINE_Y0], par[P_LINE_TX], par[P_LINE_TY]
    # a history entry within REFLINE_SEARCH_CLOSE, else the first within _FAR, starts the search
    dist_hist = max(par[P_CLOSE_DIST2], par[P_FAR_DIST2])
    # the ring's state and its newest entry live in locals during the loop (written back
    # when a newer entry is pushed and at the end): no round trip through memory per point
    used, head = hist_state[0], hist_state[1]
    hx0, hy0, hi0 = hist_x[head], hist_y[head], hist_index[head]
    # the walks read a reference point's entries from its row of ``line``, the reference
    # points' differences tabulated (`search_directions`: the same doubles)
    # the scalars in locals: read once, not after each store of the loop (which, to the
    # compiler, might have changed ``par``)
    u0, u1, du_cell = par[P_U0], par[P_U1], par[P_DU]
    wrap_closed = flags[F_SEARCH_CLOSED] != 0 and closed
    lo_u, hi_u = (par[P_CLOSE_MAX], par[P_CLOSE_MIN]) if wrap_closed else (u0, u1)
    xf, yf, cf, sf = par[P_X_FIRST], par[P_Y_FIRST], par[P_COS_FIRST], par[P_SIN_FIRST]
    xl, yl, cl, sl = par[P_X_LAST], par[P_Y_LAST], par[P_COS_LAST], par[P_SIN_LAST]
    for p in range(n):
        px, py = x[p], y[p]
        if not (math.isfinite(px) and math.isfinite(py)):
            uo[p], vo[p] = math.nan, math.nan
            continue
        if straight:                                  # the projection (`straight_line`), no history
            dx, dy = px - ux0, py - uy0
            uo[p], vo[p] = u0 + dx * tx + dy * ty, dy * tx - dx * ty
            continue
        use_hist, index = False, 0
        if used > 0:
            dx, dy = px - hx0, py - hy0
            if dx * dx + dy * dy < dist_hist:
                use_hist, index = True, hi0
        if not use_hist:
            for j in range(1, used):                      # the older entries, newest first
                k = head + j
                if k >= size:
                    k -= size
                dx, dy = px - hist_x[k], py - hist_y[k]
                if dx * dx + dy * dy < dist_hist:
                    use_hist, index = True, hist_index[k]
                    break
        if not use_hist:                              # every 10th reference point and the last
            i, best = 0, 0.0
            while i < nu:
                dx, dy = px - line[i, L_X], py - line[i, L_Y]
                d2 = dx * dx + dy * dy
                if d2 < best or i == 0:
                    index, best = i, d2
                if nu < 10 or i < nu - 10:            # (size_t arithmetic: nu - 10 wraps when nu < 10)
                    i += 10
                elif i < nu - 1:
                    i = nu - 1
                else:
                    break
        if index < 1:
            index = 1
        endless = False
        t_prod = 0.0
        wraps = 0
        while True:                                   # forward while P is ahead of the normal at `index`
            prod = (px - line[index, L_X]) * line[index, L_FWD_X] + (py - line[index, L_Y]) * line[index, L_FWD_Y]
            if prod > 0.0:
                if index < nu - 1:
                    index += 1
                elif closed:
                    t_prod = ((px - line[0, L_X]) * (line[1, L_X] - line[0, L_X])
                              + (py - line[0, L_Y]) * (line[1, L_Y] - line[0, L_Y]))
                    if t_prod <= 0.0:
                        break
                    wraps += 1
                    if wraps > 1:
                        endless = True
                        break
                    index = 1
                else:
                    break
            else:
                break
        if endless:                                   # the same walk again: OpenCRG loops for ever
            uo[p], vo[p] = math.nan, math.nan
            continue
        # the product at `index` (its normal, P_(index+1) - P_(index-1)): the forward walk's last
        # one, or the backward walk's at index + 1 (the same doubles: `search_directions`)
        at_index, known = prod, True
        while True:                                   # back while P is behind the normal at index - 1
            xxx1, yyy1 = px - line[index - 1, L_X], py - line[index - 1, L_Y]
            prod = xxx1 * line[index, L_BACK_X] + yyy1 * line[index, L_BACK_Y]
            if prod < 0.0:
                if index > 1:
                    index -= 1
                    at_index = prod
                elif closed:
                    if t_prod != 0.0:
                        break
                    known = False
                    last = nu - 1
                    t_prod = ((px - line[last, L_X]) * (line[last, L_X] - line[last - 1, L_X])
                              + (py - line[last, L_Y]) * (line[last, L_Y] - line[last - 1, L_Y]))
                    if t_prod >= 0.0:
                        break
                    index = last
                else:
                    break
            else:
                break
        v = (line[index, L_SEG_X] * yyy1 - line[index, L_SEG_Y] * xxx1) * line[index, L_INV_LEN]
        nxt = index + 1
        if nxt >= nu:
            nxt = nu - 1
        ta = prod * line[index, L_INV_TA]
        if not known:                                 # (a closed line's walk round its start)
            at_index = (px - line[index, L_X]) * line[index, L_FWD_X] + (py - line[index, L_Y]) * line[index, L_FWD_Y]
        tb = -at_index * line[index, L_INV_TB]        # OpenCRG's (P_index - P).normal: the same double
        du = ta / (ta + tb) * du_cell
        u = (index - 1) * du_cell + du + u0
        # past either end: extrapolated along the end's heading (past the closed range of a
        # closed line's search: from the other end, `lo_u` > `hi_u` then)
        if (u > lo_u) if wrap_closed else (u < lo_u):
            dx1, dy1 = px - xf, py - yf
            u = u0 + dx1 * cf + dy1 * sf
            v = dy1 * cf - dx1 * sf
        elif (u < hi_u) if wrap_closed else (u > hi_u):
            dx1, dy1 = px - xl, py - yl
            u = u1 + dx1 * cl + dy1 * sl
            v = dy1 * cl - dx1 * sl
        if size > 1:                                  # a new newest entry, unless the newest has this segment
            if used == 0 or hi0 != nxt:
                if used > 0:
                    hist_x[head], hist_y[head], hist_index[head] = hx0, hy0, hi0
                head = head - 1 if head > 0 else size - 1
                if used < size:
                    used += 1
            hx0, hy0, hi0 = px, py, nxt
        uo[p], vo[p] = u, v
    if used > 0:
        hist_x[head], hist_y[head], hist_index[head] = hx0, hy0, hi0
    hist_state[0], hist_state[1] = used, head
    return uo, vo


@jit.kernel
def _cell(f, n):
    """Cell index and fraction of a position ``f`` in cells (OpenCRG's clamping: last cell, 1)."""
    if f < 0.0:
        return 0, 0.0
    if not f < n - 1:
        return n - 2, 1.0
    i = int(f)
    return i, f - i


@jit.kernel
def _core_margins(step, lo, hi, inv):
    """The fractions of a cell (-) between which a step of ``step`` cells either way stays in
    the cell (positions in [lo, hi], m, cells ``1 / inv`` m wide), with a margin: there the
    full path's test (the step's ends, clipped to the road, in cells from ``lo``, against the
    cell's index) is true, whatever its rounding (a few ulp of the position in cells; the
    margin, 1e-6 cells and 1e-12 of the range, is orders of magnitude more)."""
    margin = 1e-6 + 1e-12 * (abs(lo) + abs(hi)) * inv
    return step + margin, 1.0 - step - margin


@jit.kernel
def _upward(dzdu, dzdv, curv, v, c, s):
    """(-g_x, -g_y, 1): the upward normal, not yet of length 1 (`_unit_normals`), of the
    surface whose slopes are ``dzdu`` along the reference line (per m of u) and ``dzdv``
    across it (m/m) at lateral position ``v`` (m), on a reference line of curvature
    ``curv`` (1/m) and heading cosine ``c``, sine ``s``.

    The x-y gradient g: a u step at v is 1 - kappa v long, so the slope along the line is
    dzdu times 1 / (1 - kappa v) (1 on a straight line; the reciprocal taken off the
    slope's chain: it is known as soon as the u cell is), then (along, dzdv) turned by the
    heading.
    """
    along = dzdu * (1.0 / (1.0 - curv * v) if curv != 0.0 else 1.0)
    return -(along * c - dzdv * s), -(along * s + dzdv * c), 1.0


@jit.kernel
def _unit_normals(normal):
    """Each row (-g_x, -g_y, 1) of ``normal`` (n, 3, C order) scaled to length 1, in place, as
    `normals_from_gradient` (1 / sqrt(g_x^2 + g_y^2 + 1), times each component: the same
    doubles).

    The query's passes leave their normals unscaled (`_upward`; (0, 0, 1) off the road and
    at holes) and these two loops scale them all: the first, without branches on the rows'
    flat view, takes the lengths' reciprocals several points at a time (SIMD square roots
    and divisions, which in the passes each waited at the end of a point's chain).
    """
    n = normal.shape[0]
    flat = normal.reshape(3 * n)
    for p in range(n):
        a, b = flat[3 * p], flat[3 * p + 1]
        flat[3 * p + 2] = 1.0 / math.sqrt(a * a + b * b + 1.0)
    for p in range(n):
        flat[3 * p] *= flat[3 * p + 2]
        flat[3 * p + 1] *= flat[3 * p + 2]


@_inlined
def _binned_cell(v, vpos, vbin, vbin_inv, vbin_last, nv):
    """The long-section cell of v on uneven long sections (the one `_index_v`'s bisection
    finds): from the bins ``vbin`` (`CrgTables.vbin`), walked down or up to the cell that
    holds v (inlined: no call)."""
    iv = vbin[min(max(int((v - vpos[0]) * vbin_inv), 0), vbin_last)]
    while iv > 0 and v < vpos[iv]:
        iv -= 1
    while iv < nv - 2 and v >= vpos[iv + 1]:
        iv += 1
    return iv


@_inlined
def _core_pass(uu, vv, hu, hv, z, vgrid, line, par, flags, vbin, zq, normal, mu, inside):
    """The points of `crg_query_kernel` that its shortcut answers from their own cell alone:
    answered here into ``zq``, ``normal``, ``mu``, ``inside`` (m, -, -, -; the normals
    unscaled, `_upward`: the query scales them, `_unit_normals`); the rest listed
    (``pending[:npend]``, indices into ``uu``, ``vv``) for the query's full path.

    Answered here: ``F_FAST`` tables, (u, v) (m) inside OpenCRG's core and on the road, and
    both difference steps of each direction (u +- hu, v +- hv, m) in the centre's cell (most
    points of a contact stencil). The same formulas, in the same order, as the full path's
    shortcut, so the same bits. A lean loop of its own: the full path's rare branches
    (border modes, cell edges, holes) in the same loop cost every point registers; the
    indices are unsigned, which spares numba's negative-index handling per array read.
    """
    n = uu.shape[0]
    pending, npend = np.empty(n, np.int64), 0
    if flags[F_FAST] == 0:
        for p in range(n):
            pending[p] = p
        return pending, n
    u0, u1, v0, v1 = par[P_U0], par[P_U1], par[P_ROAD_V0], par[P_ROAD_V1]
    cv0, inv_du, inv_dv = par[P_V0], 1.0 / par[P_DU], 1.0 / par[P_DV]
    nu, nv = flags[F_NU], flags[F_NV]
    bank_on, even = flags[F_HAS_BANK] != 0, flags[F_V_EVEN] != 0
    vpos, vinv, vbin_inv, vbin_last = vgrid[0], vgrid[1], par[P_VBIN_INV], vbin.shape[0] - 1
    tol = 1e-9 * max(1.0, abs(u1 - u0))
    # on the road (as `crg_query_kernel`) and in the core v range
    lo_v, hi_v = max(v0 - tol, cv0), min(v1 + tol, par[P_V1])
    zero, one, iv_top = np.uint64(0), np.uint64(1), np.uint64(max(nv - 2, 0))
    iv_last = zero       # the long-section cell of the last point (uneven spacing)
    fu_lo, fu_hi = _core_margins(hu * inv_du, u0, u1, inv_du)
    fv_lo, fv_hi = _core_margins(hv * inv_dv, cv0, par[P_V1], inv_dv)
    for p in range(n):
        u, v = uu[p], vv[p]
        if not (u >= u0 and u <= u1 and v >= lo_v and v <= hi_v):
            pending[npend] = p
            npend += 1
            continue
        cell_u, fu = _cell((u - u0) * inv_du, nu)
        iu = np.uint64(cell_u)
        iu1 = iu + one
        if even:
            cell_v, fv = _cell((v - cv0) * inv_dv, nv)
            iv = np.uint64(cell_v)
            iv1 = iv + one
        else:                                        # as in `crg_query_kernel`
            iv = iv_last
            iv1 = iv + one
            if not (v >= vpos[iv] and v < vpos[iv1]):
                if v >= vpos[iv1] and iv < iv_top and v < vpos[iv1 + one]:
                    iv = iv1                         # the next cell up (mostly, when not the last one)
                elif v < vpos[iv] and iv > zero and v >= vpos[iv - one]:
                    iv -= one                        # or down
                else:
                    iv = np.uint64(_binned_cell(v, vpos, vbin, vbin_inv, vbin_last, nv))   # else from the bins
                iv_last = iv
                iv1 = iv + one
            fv = min(max((v - vpos[iv]) * vinv[iv], 0.0), 1.0)
            cell_v = np.int64(iv)
        # the full path's tests whether the difference steps stay in the cell, skipped where the
        # fraction alone shows they do (`_core_margins`)
        if even:
            inv_cell = inv_dv
            same_v = (fv >= fv_lo and fv <= fv_hi) or ((max(v - hv, v0) - cv0) * inv_dv >= cell_v
                                                       and (min(v + hv, v1) - cv0) * inv_dv <= cell_v + 1)
        else:
            inv_cell = vinv[iv]
            same_v = max(v - hv, v0) >= vpos[iv] and min(v + hv, v1) <= vpos[iv1]
        same_u = (fu >= fu_lo and fu <= fu_hi) or ((max(u - hu, u0) - u0) * inv_du >= cell_u
                                                   and (min(u + hu, u1) - u0) * inv_du <= cell_u + 1)
        if not (same_v and same_u):
            pending[npend] = p                       # a step into the next cell
            npend += 1
            continue
        z00 = z[iu, iv]
        z10 = z[iu1, iv] - z00
        z01 = z[iu, iv1]
        z11 = z[iu1, iv1] - (z10 + z01)
        z01 -= z00
        r0, r1 = line[iu, L_REFZ], line[iu1, L_REFZ]
        dzdu_cell = z11 * fv + z10
        zc = dzdu_cell * fu + z01 * fv + z00 + (r0 + fu * (r1 - r0))
        dzdv = (z11 * fu + z01) * inv_cell
        if bank_on:
            b0, db = line[iu, L_BANK], line[iu1, L_BANK] - line[iu, L_BANK]
            bank_u = b0 + fu * db
            zc += bank_u * v
            dzdu = (dzdu_cell + (r1 - r0) + db * v) * inv_du
            dzdv += bank_u
        else:
            dzdu = (dzdu_cell + (r1 - r0) + 0.0) * inv_du
        if not math.isfinite(zc):
            normal[p, 0], normal[p, 1], normal[p, 2] = 0.0, 0.0, 1.0      # a hole
            continue
        nx, ny, nz = _upward(dzdu, dzdv, line[iu, L_PK_CURV], v, line[iu, L_PK_COS], line[iu, L_PK_SIN])
        zq[p], mu[p], inside[p] = zc, 1.0, True
        normal[p, 0], normal[p, 1], normal[p, 2] = nx, ny, nz
    return pending, npend


@jit.kernel
def crg_query_kernel(x, y, hu, hv, z, vgrid, line, par, flags, hist_x, hist_y, hist_index, hist_state, vbin):
    """`CrgRoad.query` in one loop: height, difference normal, mu 1 and on-road flag.

    On the road: 0 <= u - u_min <= u_max - u_min and v_min <= v <= v_max (tolerance 1e-9
    of the length) and a finite height. The normal: central differences of the height
    at u +- hu and v +- hv (m), one-sided where they would leave the road, along the
    reference line divided by (1 - kappa v) (kappa: the reference line's curvature, the
    stretch of a u step at v), turned by the heading at (u, v). Where one
    of the two difference heights is NaN (the edge of a hole) the difference is
    one-sided from the centre; where both are, or the step is zero, the slope is 0
    (`_slope`). Non-finite points are off the road and skip the search (the history is
    untouched).

    Shortcut (``F_FAST``: no smoothing, no closed line, the road inside OpenCRG's core v
    range): inside the core and where both difference points of a direction lie in the
    centre's cell, the difference is that of the cell's bilinear form, (z(b) - z(a)) /
    (b - a) = dz/du of the cell, taken from its four corners once (equal to the two
    evaluations to round-off); across a cell edge, the two heights (each as `_z_at` in the
    core); outside the core, each height is OpenCRG's (`_z_at`).
    """
    n = x.shape[0]
    zq, normal = np.full(n, np.nan), np.empty((n, 3))
    mu, inside = np.zeros(n), np.zeros(n, np.bool_)
    uu, vv = crg_xy_to_uv(x, y, z, vgrid, line, par, flags, hist_x, hist_y, hist_index, hist_state)
    pending, npend = _core_pass(uu, vv, hu, hv, z, vgrid, line, par, flags, vbin, zq, normal, mu, inside)
    _full_pass(pending, npend, uu, vv, hu, hv, z, vgrid, line, par, flags, vbin, zq, normal, mu, inside)
    _unit_normals(normal)
    return zq, normal, mu, inside


@_inlined
def _full_pass(points, count, uu, vv, hu, hv, z, vgrid, line, par, flags, vbin, zq, normal, mu, inside):
    """`crg_query_kernel`'s answers at the points ``points[:count]`` (indices into ``uu``,
    ``vv``, m), every case: off the road, holes, border modes, the shortcut across cell
    edges; written into ``zq``, ``normal``, ``mu``, ``inside`` (the normals unscaled, as
    `_core_pass`'s)."""
    # the scalars in locals, read once (not after each store of the loop, which to the
    # compiler might have changed ``par``)
    u0, u1, v0, v1 = par[P_U0], par[P_U1], par[P_ROAD_V0], par[P_ROAD_V1]
    cv0, cv1, du, dv = par[P_V0], par[P_V1], par[P_DU], par[P_DV]
    inv_du, inv_dv = 1.0 / du, 1.0 / par[P_DV]
    nu, nv = flags[F_NU], flags[F_NV]
    fast, bank_on, even = flags[F_FAST] != 0, flags[F_HAS_BANK] != 0, flags[F_V_EVEN] != 0
    closed = flags[F_CLOSED] != 0
    vpos, vinv, vbin_inv, vbin_last = vgrid[0], vgrid[1], par[P_VBIN_INV], vbin.shape[0] - 1
    tol = 1e-9 * max(1.0, abs(u1 - u0))
    iv_last = 0          # the long-section cell of the last point in the core (uneven spacing)
    for k in range(count):
        p = points[k]
        u, v = uu[p], vv[p]
        if not (u >= u0 - tol and u <= u1 + tol and v >= v0 - tol and v <= v1 + tol):
            normal[p, 0], normal[p, 1], normal[p, 2] = 0.0, 0.0, 1.0          # off the road
            continue
        ua, ub = max(u - hu, u0), min(u + hu, u1)
        va, vb = max(v - hv, v0), min(v + hv, v1)
        if fast and u >= u0 and u <= u1 and v >= cv0 and v <= cv1:
            iu, fu = _cell((u - u0) * inv_du, nu)   # (times the reciprocal: equal to round-off)
            if even:
                iv, fv = _cell((v - cv0) * inv_dv, nv)
            else:                                    # the cell `_index_v`'s bisection finds:
                iv = iv_last                         # the last point's if v is in it (mostly),
                if not (v >= vpos[iv] and v < vpos[iv + 1]):
                    iv = _binned_cell(v, vpos, vbin, vbin_inv, vbin_last, nv)      # else from the bins
                    iv_last = iv
                fv = min(max((v - vpos[iv]) * vinv[iv], 0.0), 1.0)
            z00 = z[iu, iv]
            z10 = z[iu + 1, iv] - z00
            z01 = z[iu, iv + 1]
            z11 = z[iu + 1, iv + 1] - (z10 + z01)
            z01 -= z00
            r0, r1 = line[iu, L_REFZ], line[iu + 1, L_REFZ]
            dzdu_cell = z11 * fv + z10                # the cell's dz/du (per cell), at fv
            zc = dzdu_cell * fu + z01 * fv + z00 + (r0 + fu * (r1 - r0))
            if bank_on:
                b0, db = line[iu, L_BANK], line[iu + 1, L_BANK] - line[iu, L_BANK]
                bank_u = b0 + fu * db                 # the banking at u (m/m)
                zc += bank_u * v
            if not math.isfinite(zc):
                normal[p, 0], normal[p, 1], normal[p, 2] = 0.0, 0.0, 1.0      # a hole
                continue
            same_u = (ua - u0) * inv_du >= iu and (ub - u0) * inv_du <= iu + 1
            if same_u:
                dzdu = (dzdu_cell + (r1 - r0) + (db * v if bank_on else 0.0)) * inv_du
            if even:
                same_v, inv_cell = (va - cv0) * inv_dv >= iv and (vb - cv0) * inv_dv <= iv + 1, inv_dv
            else:
                same_v, inv_cell = va >= vpos[iv] and vb <= vpos[iv + 1], vinv[iv]
            if same_v:
                dzdv = (z11 * fu + z01) * inv_cell
                if bank_on:
                    dzdv += bank_u
            for d in range(2):                       # a difference across a cell edge: its two heights,
                if same_u if d == 0 else same_v:     # each as `_z_at` in the core (written out here: a
                    continue                         # call that passes the arrays costs more than the sum)
                ha = hb = 0.0
                for k in range(2):
                    pu = (ua if k == 0 else ub) if d == 0 else u
                    pv = v if d == 0 else (va if k == 0 else vb)
                    ku, kfu = _cell((pu - u0) / du, nu)
                    if even:
                        kv, kfv = _cell((pv - cv0) / dv, nv)
                    else:
                        kv = _binned_cell(pv, vpos, vbin, vbin_inv, vbin_last, nv)
                        kfv = min(max((pv - vpos[kv]) * vinv[kv], 0.0), 1.0)
                    h00 = z[ku, kv]
                    h10 = z[ku + 1, kv] - h00
                    h01 = z[ku, kv + 1]
                    h11 = z[ku + 1, kv + 1] - (h10 + h01)
                    h01 -= h00
                    h = (h11 * kfv + h10) * kfu + h01 * kfv + h00 + (line[ku, L_REFZ] + kfu * (line[ku + 1, L_REFZ]
                                                                                          - line[ku, L_REFZ]))
                    if bank_on:
                        h += (line[ku, L_BANK] + kfu * (line[ku + 1, L_BANK] - line[ku, L_BANK])) * pv
                    if k == 0:
                        ha = h
                    else:
                        hb = h
                if d == 0:
                    dzdu = _slope(ha, zc, hb, ua, u, ub)
                else:
                    dzdv = _slope(ha, zc, hb, va, v, vb)
        else:
            zc = _z_at(u, v, z, vgrid, line, par, flags)
            if not math.isfinite(zc):
                normal[p, 0], normal[p, 1], normal[p, 2] = 0.0, 0.0, 1.0      # a hole, no height
                continue
            dzdu = _slope(_z_at(ua, v, z, vgrid, line, par, flags), zc,
                          _z_at(ub, v, z, vgrid, line, par, flags), ua, u, ub)
            dzdv = _slope(_z_at(u, va, z, vgrid, line, par, flags), zc,
                          _z_at(u, vb, z, vgrid, line, par, flags), va, v, vb)
            if closed:
                u = _valid_u(u, par, flags)
            iu, _ = _cell((u - u0) / du, nu)
        nx, ny, nz = _upward(dzdu, dzdv, line[iu, L_PK_CURV], v, line[iu, L_PK_COS], line[iu, L_PK_SIN])
        zq[p], mu[p], inside[p] = zc, 1.0, True
        normal[p, 0], normal[p, 1], normal[p, 2] = nx, ny, nz
