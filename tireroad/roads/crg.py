"""OpenCRG roads (``.crg``, text and binary formats): read by ``pycrg``, evaluated in our kernels.

pycrg (the OpenCRG C library's binding) loads the file and applies the file's modifiers
(``$ROAD_CRG_MODS``, or OpenCRG's defaults, which move the start of the reference line
to x = y = z = 0 with heading 0). Queries are then evaluated by `crg_kernel` (OpenCRG's
algorithms in compiled loops, on the grid and reference line read back from pycrg
after the modifiers: one call per query instead of three pycrg calls); pycrg stays the
reference (``evaluator="pycrg"``, and the path taken without numba), and the two agree
to round-off (``tests/test_crg_kernel.py``). This module adds the on-road mask, normals
and the `Road` interface.

* Height: OpenCRG's height at the point's (u, v) from its x-y to u-v search (OpenCRG's
  own bilinear interpolation, modifiers applied).
* On road: 0 <= u - u_min <= u_max - u_min and v_min <= v <= v_max; outside, OpenCRG
  would extrapolate (border mode) but tireroad reports NaN, as for every road.
* Normal: pycrg offers no gradient, so dz/du and dz/dv come from central
  differences of ``uv_to_z`` (one-sided at the border and where the other side's height
  is NaN, the edge of a hole: no NaN normal on the road; step `DIFF_STEP` of a cell),
  turned into x-y with the reference heading phi at (u, v) and the reference line's
  curvature kappa at u: dz/ds_along = (dz/du) / (1 - kappa v), dz/ds_across = dz/dv
  (a u step at v is 1 - kappa v long; OpenCRG's own curvature at v, 1 / (1/kappa - v),
  would make the along slope 4-5 % too steep at 1.4 m from an 8 m radius line).
* Friction: OpenCRG files carry no friction channel; mu = 1 on the road.
* Units: OpenCRG defines one unit per channel (ASAM OpenCRG 1.2, data definition
  section): long sections (heights) and the reference line's u, x, y in ``m``, its
  heading phi in ``rad``, banking and slope in ``m/m``, so the only conversion is
  the identity. Any other unit in a ``D:`` or ``U:`` channel definition (``mm``,
  ``km``, ``deg``) is a `RoadError` naming the file, line and channel
  (`check_channel_units`): OpenCRG's MATLAB reader refuses such a file, while its C
  library (pycrg's) takes any long-section unit starting with "m" (``mm``) as metres
  and ignores ``U:`` lines, so the heights would silently be 1000 times too large.
* Header values: OpenCRG reads them with C's ``atof``, which takes ``nan``, ``inf`` and
  hex or overflowing numbers; a non-finite one in ``$ROAD_CRG``, ``$ROAD_CRG_OPTS`` or
  ``$ROAD_CRG_MODS`` is a `RoadError` naming the file, line and key, checked before the
  file goes to OpenCRG (which loads e.g. REFERENCE_LINE_END_PHI = nan, then answers
  NaN normals on the road).
* Reference lines OpenCRG guesses closed (``closed_track_data``: start and end
  headings within 60°, which a long gently curving road or a header whose END point
  disagrees with its straight line also gets): OpenCRG's x-y to u-v search
  (crgEvalxy2uv.c) then wraps from the last reference point to the first and back
  for ever for a point ahead of every point of the line (past an open end). Such
  points are reported off the road (the kernel stops at the second wrap; the pycrg
  path finds them first, `CrgRoad._endless_search`).
"""

from __future__ import annotations

import math
import re

import numpy as np

from tireroad import jit
from tireroad.errors import RoadError
from tireroad.roads.base import Road, RoadQuery, normals_from_gradient, off_road
from tireroad.roads.crg_kernel import CrgTables, crg_query_kernel, slope_with_holes
from tireroad.roads.load import register

# Difference step as a fraction of the grid increment (u and v separately).
DIFF_STEP = 0.01
EVALUATORS = ("kernel", "pycrg")
PATH_STEP = 0.1        # m between the samples of the reference path (`CrgRoad.reference_path`)
MIN_INCREMENT = 1e-6    # m: the finest grid step read (no scan is finer; 1e-320 m overflows cell counts)

# Header sections as pycrg's header reader names them (most specific first), and the
# ones whose values are numbers OpenCRG uses.
HEADER_SECTIONS = (("$ROAD_CRG_MODS", "mods"), ("$ROAD_CRG_OPTS", "opts"), ("$ROAD_CRG_FILE", "file"),
                   ("$ROAD_CRG_MPRO", "mpro"), ("$ROAD_CRG", "road"), ("$CT", "comment"),
                   ("$KD_DEFINITION", "definition"), ("$$$$", "data"))
NUMERIC_SECTIONS = {"road": "$ROAD_CRG", "opts": "$ROAD_CRG_OPTS", "mods": "$ROAD_CRG_MODS"}
# Channel (D:) and virtual channel (U:) names, most specific first, with the one unit
# OpenCRG defines for each (see the module doc).
CHANNEL_UNITS = (("reference line phi", "rad"), ("reference line banking", "m/m"),
                 ("reference line slope", "m/m"), ("reference line", "m"), ("long section", "m"))

# The prefix of a value that C's strtod/atof reads (pycrg's header reader takes decimal
# numbers only, and a D exponent as E): infinities, NaN, hex and decimal numbers.
_ATOF = re.compile(r"\s*([+-]?(?:inf(?:inity)?|nan(?:\([0-9a-z_]*\))?"
                   r"|0x(?:[0-9a-f]+\.?[0-9a-f]*|\.[0-9a-f]+)(?:p[+-]?\d+)?"
                   r"|(?:\d+\.?\d*|\.\d+)(?:[ed][+-]?\d+)?))", re.IGNORECASE)


class CrgRoad(Road):
    """An OpenCRG road surface.

    Parameters
    ----------
    path : str
        The ``.crg`` file.
    apply_modifiers : bool
        Apply the file's modifiers (default True, as the OpenCRG tools do).
    evaluator : {'kernel', 'pycrg'}
        Who evaluates queries: our compiled kernels (`crg_kernel`, the default; without
        numba the pycrg path runs instead) or pycrg itself (the reference, slower).
    """

    kind = "OpenCRG"

    def __init__(self, path: str, apply_modifiers: bool = True, evaluator: str = "kernel"):
        import pycrg

        if evaluator not in EVALUATORS:
            raise ValueError(f"evaluator {evaluator!r}; expected one of {', '.join(EVALUATORS)}")
        self.evaluator = evaluator
        self.path = str(path)
        check_header_values(self.path)
        check_channel_units(self.path)
        try:
            self.dataset = pycrg.DataSet.open(self.path, apply_modifiers=apply_modifiers)
            self.cp = self.dataset.create_contact_point()
            self.header = self.dataset.header
        except pycrg.OpenCRGError as exc:
            # pycrg quotes the offending file line with its newline: keep the message one line
            raise RoadError(f"pycrg rejects the file: {' '.join(str(exc).split())}", self.path) from None
        except (OSError, ValueError) as exc:
            raise RoadError(f"pycrg cannot open the file ({exc})", self.path) from None
        self.u_range = tuple(float(a) for a in self.dataset.u_range())
        self.v_range = tuple(float(a) for a in self.dataset.v_range())
        self._check_extent()
        du, dv = self.dataset.increments()
        grid = self.dataset.grid()
        dv = dv if dv > 0 else float(np.min(np.diff(grid.v)))
        self.increments = (float(du), float(dv))
        self._check_increments()
        self.grid_shape = grid.z.shape
        self._bounds = self._xy_bounds(grid)
        self._loop_guard = self._closed_line_guard(grid)
        # the kernel's own copy of the data set (and of OpenCRG's search history)
        self.tables = CrgTables.from_pycrg(self.dataset, self.dataset.create_contact_point())

    def _closed_line_guard(self, grid):
        """Reference points and search directions of a line OpenCRG takes as closed, else None.

        For index i = 1 .. n-1 the search tests (P − X_i)·(X_min(i+1, n-1) − X_(i−1)) > 0
        (P ahead of the normal through X_i) and, at the end of a closed line, (P − X_0)·(X_1 − X_0).
        """
        closed = self.dataset.closed_track_data()
        if not (closed[0] and closed[1]) or len(grid.x) < 3:
            return None
        x, y = np.asarray(grid.x, dtype=float), np.asarray(grid.y, dtype=float)
        nxt = np.minimum(np.arange(2, len(x) + 1), len(x) - 1)
        return x[1:], y[1:], x[nxt] - x[:-1], y[nxt] - y[:-1], (x[0], y[0], x[1] - x[0], y[1] - y[0])

    def _endless_search(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """True where OpenCRG's x-y to u-v search would never end (see the module doc).

        It wraps only when P is ahead at the last reference point and ahead of the first
        segment, and runs for ever when P is ahead at every point; products within 1e-12
        of their terms' size count as ahead (the C code may round them either way), and so
        do overflowing ones (NaN). Only points past the last point are tested at every
        point, in chunks.
        """
        px, py, tx, ty, (x0, y0, t0x, t0y) = self._loop_guard

        def ahead(dx, dy, ax, ay):
            with np.errstate(over="ignore", invalid="ignore"):
                return ~(dx * ax + dy * ay <= -1e-12 * (np.abs(dx * ax) + np.abs(dy * ay)))

        bad = ahead(x - px[-1], y - py[-1], tx[-1], ty[-1]) & ahead(x - x0, y - y0, t0x, t0y)
        idx = np.flatnonzero(bad)
        chunk = max(1, 2_000_000 // len(px))
        for start in range(0, len(idx), chunk):
            k = idx[start:start + chunk]
            every = ahead(x[k, None] - px[None, :], y[k, None] - py[None, :], tx[None, :], ty[None, :])
            bad[k] = every.all(axis=1)
        return bad

    def _check_extent(self):
        """A road of zero length (u) or zero width (v) is rejected: its normals would be 0/0.

        OpenCRG accepts e.g. LONG_SECTION_V_RIGHT = LONG_SECTION_V_LEFT = 0 with a zero
        V_INCREMENT (every long section at v = 0): heights on the reference line, but no
        lateral difference to take a normal from.
        """
        for name, (lo, hi), keys, what in (
                ("u", self.u_range, "REFERENCE_LINE_START_U / REFERENCE_LINE_END_U, REFERENCE_LINE_INCREMENT",
                 "a reference line at least two cross sections long"),
                ("v", self.v_range, "LONG_SECTION_V_RIGHT / LONG_SECTION_V_LEFT, LONG_SECTION_V_INCREMENT",
                 "a road at least two long sections wide")):
            if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
                raise RoadError(f"the {name} range is ({lo:g}, {hi:g}) m, of zero or no extent; expected "
                                f"{name}_min < {name}_max, {what}", self.path, key=f"$ROAD_CRG {keys}")

    def _check_increments(self):
        """Grid steps below `MIN_INCREMENT` are refused: OpenCRG reads e.g. an increment of
        1e-320 m, which no scan has and which overflows the evaluation's cell counts."""
        for step, key in zip(self.increments, ("REFERENCE_LINE_INCREMENT", "LONG_SECTION_V_INCREMENT (or the "
                                                                          "long sections' spacing)")):
            if not (math.isfinite(step) and step >= MIN_INCREMENT):
                raise RoadError(f"grid increment {step:g} m; expected at least {MIN_INCREMENT:g} m", self.path,
                                key=f"$ROAD_CRG {key}")

    def _xy_bounds(self, grid) -> tuple[float, float, float, float]:
        """x-y box of the road's left and right edges and its reference line."""
        u = grid.u
        ex, ey = [], []
        for v in (self.v_range[0], self.v_range[1], 0.0):
            x, y = self.cp.uv_to_xy_many(u, np.full_like(u, v))
            ex.append(x)
            ey.append(y)
        ex, ey = np.concatenate(ex), np.concatenate(ey)
        return (float(np.nanmin(ex)), float(np.nanmax(ex)), float(np.nanmin(ey)), float(np.nanmax(ey)))

    def uv(self, x: np.ndarray, y: np.ndarray):
        """Reference-line coordinates (u, v) in m of world points, and the on-road mask.

        Points OpenCRG's search would loop on (`_endless_search`) get u = v = NaN, off road.
        """
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        endless = self._endless_search(x, y) if self._loop_guard is not None else None
        if endless is not None and endless.any():
            u, v = np.full(x.shape, np.nan), np.full(x.shape, np.nan)
            keep = ~endless
            if keep.any():
                u[keep], v[keep] = self.cp.xy_to_uv_many(x[keep], y[keep])
        else:
            u, v = self.cp.xy_to_uv_many(x, y)
        (u0, u1), (v0, v1) = self.u_range, self.v_range
        tol = 1e-9 * max(1.0, abs(u1 - u0))
        inside = (u >= u0 - tol) & (u <= u1 + tol) & (v >= v0 - tol) & (v <= v1 + tol)
        return u, v, inside                                  # NaN compares False: off road

    def surface_gradient(self, u: np.ndarray, v: np.ndarray):
        """dz/dx and dz/dy (world) at on-road (u, v), from differences of OpenCRG heights."""
        return self._surface(u, v)[1:]

    def _surface(self, u: np.ndarray, v: np.ndarray):
        """Height and world gradient (z, dz/dx, dz/dy) at on-road (u, v).

        The centre height and the four difference heights go to OpenCRG in one call
        (pycrg's per-call cost is most of a small query; each point is independent).
        """
        (u0, u1), (v0, v1) = self.u_range, self.v_range
        hu, hv = DIFF_STEP * self.increments[0], DIFF_STEP * self.increments[1]
        ua, ub = np.maximum(u - hu, u0), np.minimum(u + hu, u1)
        va, vb = np.maximum(v - hv, v0), np.minimum(v + hv, v1)
        n = len(u)
        zs = self.cp.uv_to_z_many(np.concatenate([u, ub, ua, u, u]), np.concatenate([v, v, v, vb, va]))
        z, z_ub, z_ua, z_vb, z_va = (zs[k * n:(k + 1) * n] for k in range(5))
        dzdu = slope_with_holes(z_ua, z, z_ub, ua, u, ub)
        dzdv = slope_with_holes(z_va, z, z_vb, va, v, vb)
        phi, kappa = self.cp.uv_to_pk_many(u, np.zeros_like(v))     # the reference line's curvature
        along = dzdu / (1.0 - kappa * v)
        c, s = np.cos(phi), np.sin(phi)
        return z, along * c - dzdv * s, along * s + dzdv * c

    def query(self, x: np.ndarray, y: np.ndarray) -> RoadQuery:
        """OpenCRG heights (modifiers applied), difference normals, mu 1, on-road mask.

        One kernel call (`crg_query_kernel`) where numba runs and ``evaluator`` is
        'kernel'; otherwise pycrg evaluates (`_query_pycrg`), the same answers.
        """
        if jit.ENABLED and self.evaluator == "kernel":
            t = self.tables
            return RoadQuery(*crg_query_kernel(np.asarray(x, dtype=float), np.asarray(y, dtype=float),
                                               DIFF_STEP * self.increments[0], DIFF_STEP * self.increments[1],
                                               t.z, t.v, t.line, t.par, t.flags,
                                               t.hist_x, t.hist_y, t.hist_index, t.hist_state, t.vbin))
        return self._query_pycrg(np.asarray(x, dtype=float), np.asarray(y, dtype=float))

    def _query_pycrg(self, x: np.ndarray, y: np.ndarray) -> RoadQuery:
        """`query` by pycrg: heights, then the difference heights and heading and curvature."""
        n = len(x)
        ok = np.isfinite(x) & np.isfinite(y)
        if n and ok.all():                           # the usual case: no masking of the inputs
            u, v, inside = self.uv(x, y)
            if inside.all():
                z, gx, gy = self._surface(u, v)
                inside = np.isfinite(z)
                return off_road(RoadQuery(z=z, normal=normals_from_gradient(gx, gy),
                                          mu=np.ones(n), inside=inside))
        z = np.full(n, np.nan)
        normal = np.tile([0.0, 0.0, 1.0], (n, 1))
        inside = np.zeros(n, bool)
        if ok.any():
            u, v, ins = self.uv(x[ok], y[ok])
            idx = np.flatnonzero(ok)[ins]
            if len(idx):
                z[idx], gx, gy = self._surface(u[ins], v[ins])
                normal[idx] = normals_from_gradient(gx, gy)
            inside[idx] = True
        inside &= np.isfinite(z)
        q = RoadQuery(z=z, normal=normal, mu=np.ones(n), inside=inside)
        return off_road(q)

    @property
    def bounds(self):
        return self._bounds

    def reference_path(self):
        """The reference line (v = 0, modifiers applied) as a `tireroad.roads.path.Path`, station = u.

        Sampled every `PATH_STEP` along u. ``centre_offset`` is the middle of the v range
        (a reference line may run along an edge of the road).
        """
        from tireroad.roads.path import Path

        if getattr(self, "_reference", None) is None:
            u0, u1 = self.u_range
            n = max(2, int(math.ceil((u1 - u0) / PATH_STEP)) + 1)
            u = np.linspace(u0, u1, n)
            x, y = self.cp.uv_to_xy_many(u, np.zeros_like(u))
            closed = math.hypot(x[-1] - x[0], y[-1] - y[0]) < 1e-6
            self._reference = Path(x[:-1] if closed else x, y[:-1] if closed else y,
                                   u[:-1] if closed else u, closed=closed, name="OpenCRG reference line")
            self._reference.centre_offset = 0.5 * (self.v_range[0] + self.v_range[1])
        return self._reference

    def visual_mesh(self, x_range=None, y_range=None, spacing: float = 0.05):
        """Triangles on the CRG grid in (u, v) (at most every ``spacing`` m along u)."""
        import trimesh

        grid = self.dataset.grid()
        step = max(1, int(round(spacing / self.increments[0])))
        u = grid.u[::step]
        if u[-1] != grid.u[-1]:
            u = np.append(u, grid.u[-1])
        uu, vv = np.meshgrid(u, grid.v, indexing="ij")
        x, y = self.cp.uv_to_xy_many(uu.ravel(), vv.ravel())
        zz = self.cp.uv_to_z_many(uu.ravel(), vv.ravel())
        nu, nv = uu.shape
        idx = np.arange(nu * nv).reshape(nu, nv)
        a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
        faces = np.concatenate([np.column_stack([a.ravel(), b.ravel(), c.ravel()]),
                                np.column_stack([a.ravel(), c.ravel(), d.ravel()])])
        keep = np.ones(len(faces), bool)
        for rng, coord in ((x_range, x), (y_range, y)):
            if rng is not None:
                cf = coord[faces]
                keep &= (cf.max(axis=1) >= rng[0]) & (cf.min(axis=1) <= rng[1])
        return trimesh.Trimesh(np.column_stack([x, y, np.nan_to_num(zz)]), faces[keep], process=False)

    def describe(self) -> dict:
        d = super().describe()
        d.update({"units": "m (OpenCRG; channel units checked)", "data_format": self.header.data_format,
                  "u_range_m": list(self.u_range), "v_range_m": list(self.v_range),
                  "increments_m": list(self.increments),
                  "grid": f"{self.grid_shape[0]} cross sections x {self.grid_shape[1]} long sections",
                  "modifiers_in_file": bool(self.header.modifiers), "mu": 1.0,
                  "evaluated_by": "tireroad kernels (OpenCRG's algorithms, compiled)"
                  if jit.ENABLED and self.evaluator == "kernel" else "pycrg"})
        return d


def atof(text: str) -> float | None:
    """The number C's ``atof`` reads from the start of ``text`` (None where it reads none)."""
    match = _ATOF.match(text)
    if match is None:
        return None
    t = match.group(1).lower()
    if "x" in t:
        try:
            return float.fromhex(t)
        except OverflowError:
            return -math.inf if t.startswith("-") else math.inf
    return float(t.split("(")[0].replace("d", "e"))


def header_lines(path: str):
    """(line, section, content) of each line inside a header section, ``!`` comments cut.

    Sections, comments (``*`` lines, ``!`` in-line) and the end at the data section
    (``$$$$``) follow pycrg's header reader; ``section`` is the short name of
    `HEADER_SECTIONS` (None outside a known one). An unreadable file yields nothing
    (pycrg then names the problem).
    """
    try:
        stream = open(path, "rb")
    except OSError:
        return
    section = None
    with stream:
        for number, raw in enumerate(stream, 1):
            try:
                line = raw.decode("utf-8")
            except UnicodeDecodeError:
                line = raw.decode("latin-1")
            line = line.rstrip("\r\n")
            if section is not None:
                ends = line.startswith("$") if section in ("comment", "file") else line.lstrip(" ").startswith("$")
                if ends:
                    section = None
                    continue
                if section == "comment":
                    continue
            elif line.lstrip(" ").startswith("$"):
                upper = line.lstrip(" ").upper()
                section = next((name for keyword, name in HEADER_SECTIONS if upper.startswith(keyword)), None)
                if section == "data":
                    return
                continue
            if not line.strip().startswith("*"):
                yield number, section, line.split("!", 1)[0]


def header_entries(path: str):
    """(line, section, KEY, value text) of each ``KEY = value`` line of the numeric header sections."""
    for number, section, content in header_lines(path):
        if section in NUMERIC_SECTIONS and "=" in content:
            key, value = content.split("=", 1)
            if key.strip():
                yield number, NUMERIC_SECTIONS[section], key.strip().upper(), value.strip()


def check_channel_units(path: str) -> None:
    """A `RoadError` (file, line, channel) for a channel definition in a unit OpenCRG does not define.

    ``D:name,unit`` and ``U:name,unit,...`` lines of ``$KD_DEFINITION``; names are matched
    without regard to case (as OpenCRG does), units exactly (as its MATLAB reader does).
    Channels OpenCRG does not know are left to it.
    """
    for number, section, content in header_lines(path):
        text = content.strip()
        if section != "definition" or text[:2].upper() not in ("D:", "U:"):
            continue
        name, _, rest = text[2:].partition(",")
        name = " ".join(name.split())
        unit = rest.split(",", 1)[0].strip()
        expected = next((u for n, u in CHANNEL_UNITS if name.lower().startswith(n)), None)
        if expected is not None and unit != expected:
            kind = "virtual channel" if text[:2].upper() == "U:" else "channel"
            got = f"unit {unit!r}" if unit else "no unit"
            raise RoadError(f"{kind} {name!r} has {got}; OpenCRG defines it in {expected!r} only "
                            f"(tireroad does not convert other units: rewrite the file in {expected})",
                            path, line=number, key=f"$KD_DEFINITION {text[:2].upper()}{name}")


def check_header_values(path: str) -> None:
    """A `RoadError` (file, line, key) for the first header number OpenCRG would read as NaN or ±inf."""
    for number, section, key, text in header_entries(path):
        value = atof(text)
        if value is not None and not math.isfinite(value):
            raise RoadError(f"value {text!r} reads as {value} (C atof, as OpenCRG reads it); expected a "
                            "finite number", path,
                            line=number, key=f"{section} {key}")


@register(extensions=(".crg",))
def load_crg(path: str) -> CrgRoad:
    """Read an OpenCRG file (any of its text or binary data formats)."""
    return CrgRoad(path)
