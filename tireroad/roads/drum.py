"""The tire test drum: Adams 2D ``ROAD_TYPE = 'DRUM'``, a turning cylinder with cleats on it.

A tire on a test drum sits still at the drum's top while the drum turns under it;
a few metres of diameter make its surface visibly curved: a passenger tire of
R0 = 0.32 m at 20 mm of deflection touches a flat road over 223 mm but a 2.5 m drum
over only about 200 mm, and the overlap (volume) is about 10 % smaller.

Parameters
----------
The Adams Tire help page "2D Road Model" lists DRUM but the stored copy we could
read did not show its parameter table; the names, units and defaults below are those
of the TeimOrbit/COSIN drum tables (Altair help "TeimOrbit 2D Road Type: drum" and
"COSIN/io 2D Road Type: drum", which the Adams 2D road format shares), upper case as
in every ``.rdf``. In ``[PARAMETERS]``, lengths in the file's ``[UNITS]`` LENGTH,
angles in ANGLE, time in TIME:

DIAMETER : length, required, > 0
    Drum diameter D; R = D / 2. (COSIN reads a negative diameter as the other
    drum kind, tire inside or outside, the tables do not say which: refused.)
X_COORD_DRUM_CENTER, Y_COORD_DRUM_CENTER : length, default 0
    The drum centre's x and y. ``X_COORD_DRUM_CENTER_WHEEL_1`` etc. (per-wheel
    values) override them; tireroad's rig has one wheel, wheel 1.
NUMBER_CLEATS : -, default 0
    Cleats on the drum, spaced evenly round it (our reading: the tables give one
    starting angle and no spacing).
CLEAT_STARTING_ANGLE : angle, default 0 (``_WHEEL_1`` overrides)
    Drum angle of the first cleat's leading edge, counted in the direction the drum
    turns, so a cleat at angle a reaches the tire after the drum has turned by a.
CLEAT_HEIGHT, CLEAT_LENGTH : length, required with cleats
    Radial height; length along the circumference, bevels included (as PLANK).
CLEAT_BEVEL_EDGE_LENGTH : length, default 0
    45-degree chamfer of the top corners, along the circumference.
CLEAT_EDGE_ROUNDED : 0/1, default 0
    1: the corners are quarter circles of radius CLEAT_BEVEL_EDGE_LENGTH.
CLEAT_DIRECTION : angle, default 0
    Angle of the cleat from the spin axis, counter-clockwise seen from above
    (0 = transversal), sheared as PLANK's DIRECTION: |angle| < 89 deg.
CURVED_CLEAT_SURFACE : 0/1, default 0
    0: the cleat's top is flat (a plane through its edges at CLEAT_HEIGHT, so its
    middle stands L^2 / (8 R) lower than the edges: 0.25 mm for 50 mm on a 2.5 m drum);
    1: the top follows the drum's curvature at CLEAT_HEIGHT.
FLAT_CLEAT_SUPPORT : 0/1, default 0
    Read and checked; curved or flat support changes only what is under the cleat,
    the top the tire touches is the same to first order (H L^2 / R^2), so both are
    one surface here.
MU_FACTOR_CLEAT : -, default 1
    Friction factor on the cleats.
V : length/time, optional; ACCELERATION_TIME : time, default 0
    The drum's surface speed and its run-up time: read, checked and reported; the
    rig turns the drum at the rig's own speed (`tireroad.vehicle.rig`).
OFFSET : length, default 0
    Height of the drum's top above z = 0. MU (default 1) scales the friction.
ROTATION_ANGLE_XY_PLANE must be 0 (the drum's spin axis is y). Not read: the speed
table (TV_DATA), the cleat-section table (XZR_DATA), STOPPER_DISTANCE and the
stopper geometry; a file giving TV_DATA or XZR_DATA is refused.

Geometry: a road with a turning angle
-------------------------------------
The wheel stays at the drum's top; the drum turns under it. The drum is described
by its *unrolled* surface, the cleat profile P(s, y) along the circumference
coordinate s (m, the drum angle times R, plus X_COORD_DRUM_CENTER) — what passes
under the wheel — and two views of it:

- `DrumRoad` itself answers the unrolled surface as a road: z = OFFSET + P(x, y),
  the height at the drum's top when the drum has turned to put s = x there. This
  is what the road summary, the rig's start height and the span scan see; a wheel
  driven over it (a vehicle) gets the cleats on a flat road — the curvature needs
  the wheel held on top, which the rig does. ``bounds``: one turn of the drum
  around X_COORD_DRUM_CENTER (the surface repeats beyond).
- `DrumRoad.view` (s) is the curved surface in the rig's frame when the drum has
  turned so that s is at the top, and the top is at x = s: a cylinder of radius
  R + P whose zenith is at (s, OFFSET),
  ``z = OFFSET + sqrt((R + P(x, y))^2 - (x - s)^2) - R``,
  with the normals of that surface (radial on the bare drum). A wheel centre at
  x = s sits at the top: the one-point normal, the equivalent volume's overlap and
  the enveloping cams all see the true cylinder there.

In a view, the surface point at horizontal distance u = x - s from the top is the
point s + u of the unrolled surface (rather than s + R asin(u / R)): the bare drum is
exact, and a cleat's edges sit within u^3 / (6 R^2) of their true place (0.1 mm at
u = 0.1 m, about a passenger tire's half contact length on a 2.5 m drum; 0.9 mm at
0.2 m), its walls vertical instead of radial. In exchange a road sample the contact
methods take at a fixed world x stays on the same point of the drum surface as the
drum turns (the methods sample on lattices fixed in the world, so that an edge moves
smoothly through their samples: with the exact mapping the samples would drift over
the drum by up to a sample spacing while a cleat passes, and the cleat's edges would
jump by that much).

The rig (`tireroad.vehicle.rig`) turns the drum: `wheel_on_top` wraps a contact method so
that the wheel at rig position x is evaluated on ``view(x)``; the rig's distance axis
is then the drum's circumference coordinate and its speed the drum's surface speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tireroad import jit
from tireroad.formats import units as U
from tireroad.formats.propfile import Block, PropertyFile
from tireroad.roads.base import Road, RoadQuery, normals_from_gradient
from tireroad.roads.profile_kernel import profile_values_kernel
from tireroad.roads.rdf2d import MAX_DIRECTION, Plank, positive

SPEED = {"length": 1, "time": -1}
FLAGS = (0.0, 1.0)


def _flag(block: Block, key: str) -> bool:
    value = block.number(key, None, 0.0)
    if value not in FLAGS:
        raise block.error(f"value {value:g}; expected 0 or 1", key)
    return value == 1.0


def _wheel_1(block: Block, key: str, dimension, default: float) -> float:
    """``KEY_WHEEL_1`` if given, else ``KEY``, else ``default`` (SI)."""
    name = f"{key}_WHEEL_1"
    return block.number(name if name in block else key, dimension, default)


@dataclass
class DrumRoad(Road):
    """A tire test drum (module doc): radius, centre, evenly spaced cleats.

    Parameters
    ----------
    radius : float, m
    x_center, y_center : float, m
    cleat : Plank or None
        The cleat's profile along the circumference from its leading edge (``start``
        0, ``tan_dir`` 0: the direction is ``tan_dir`` here); None: a bare drum.
    count : int
        Number of cleats, spaced 2 pi R / count apart.
    start_angle : float, rad
        Drum angle of the first cleat's leading edge.
    tan_dir : float
        tan(CLEAT_DIRECTION).
    curved_top : bool
        CURVED_CLEAT_SURFACE.
    offset : float, m
    mu_road : float
    speed, acceleration_time : float or None, m/s and s (reported only)
    flat_support : bool
    path : str, optional
    """

    radius: float
    x_center: float = 0.0
    y_center: float = 0.0
    cleat: Plank | None = None
    count: int = 0
    start_angle: float = 0.0
    tan_dir: float = 0.0
    curved_top: bool = False
    offset: float = 0.0
    mu_road: float = 1.0
    speed: float | None = None
    acceleration_time: float = 0.0
    flat_support: bool = False
    path: str | None = None
    kind = "2D DRUM"

    @property
    def circumference(self) -> float:
        return 2.0 * math.pi * self.radius

    @property
    def bounds(self):
        half = 0.5 * self.circumference
        return (self.x_center - half, self.x_center + half, -np.inf, np.inf)

    # -- the unrolled surface ---------------------------------------------------------------
    def profile(self, s, y):
        """Cleat height P (m), dP/ds, dP/dy (-) and friction factor at circumference coordinates.

        Parameters
        ----------
        s, y : ndarray (N,), m
            Circumference coordinate (x of the unrolled surface) and lateral position.
        """
        zero = np.zeros_like(s)
        if self.cleat is None or self.count == 0:
            return zero, zero.copy(), zero.copy(), np.ones_like(s)
        pitch = self.circumference / self.count
        lead = self.x_center + self.radius * self.start_angle
        u = np.mod(s + (y - self.y_center) * self.tan_dir - lead, pitch)   # from a leading edge
        v = self.cleat.evaluate(u, zero)
        h, slope = v.z, v.dz_dxr
        if not self.curved_top and self.cleat.height > 0:
            on = u < self.cleat.length
            sag = np.where(on, u * (self.cleat.length - u) / (2.0 * self.radius), 0.0)
            low = h - sag
            slope = np.where(on & (low > 0), slope - (self.cleat.length - 2.0 * u) / (2.0 * self.radius),
                             np.where(on, 0.0, slope))
            h = np.where(on, np.maximum(low, 0.0), h)
        return h, slope, slope * self.tan_dir, v.mu_factor

    def query(self, x, y) -> RoadQuery:
        """The unrolled surface: z = OFFSET + P(x, y) (the height at the drum's top)."""
        x, y, finite = _finite(x, y)
        h, hs, hy, mu_f = self.profile(x, y)
        return _answers(self, finite, h, hs, hy, mu_f)

    def kernel_constants(self) -> tuple:
        """What `drum_view_kernel` takes after the points and the top (made once): radius,
        centre x, y, cleat count, pitch, leading edge, tan_dir, flat top (sagging), offset,
        mu, and the cleat's `profile_values_kernel` kind and parameters (-1 and none for a
        bare drum) and length."""
        if getattr(self, "_kernel_constants", None) is None:
            bare = self.cleat is None or self.count == 0
            kind, params = (-1, np.zeros(0)) if bare else self.cleat.kernel_params()
            self._kernel_constants = (
                float(self.radius), float(self.x_center), float(self.y_center), int(self.count),
                0.0 if bare else self.circumference / self.count, self.x_center + self.radius * self.start_angle,
                float(self.tan_dir), bool(not bare and not self.curved_top and self.cleat.height > 0),
                float(self.offset), float(self.mu_road), int(kind), np.ascontiguousarray(params, dtype=float),
                0.0 if bare else float(self.cleat.length))
        return self._kernel_constants

    # -- the curved surface -----------------------------------------------------------------
    def view(self, s: float) -> "DrumView":
        """The curved surface with circumference coordinate ``s`` (m) at the top, the top at x = s."""
        return DrumView(self, float(s))

    def wheel_on_top(self, contact) -> "OnTop":
        """``contact`` evaluated with each wheel at the top of the turning drum (`OnTop`)."""
        return OnTop(contact, self)

    def describe(self) -> dict:
        d = super().describe()
        d.update({"units": "SI (converted from the file's [UNITS])", "mu": self.mu_road,
                  "offset_m": self.offset,
                  "parameters": {
                      "diameter_m": 2.0 * self.radius, "circumference_m": self.circumference,
                      "center_m": [self.x_center, self.y_center], "cleats": self.count,
                      **({} if self.cleat is None or self.count == 0 else {
                          "cleat_height_m": self.cleat.height, "cleat_length_m": self.cleat.length,
                          "cleat_edge_m": self.cleat.edge,
                          "cleat_edge": "rounded" if self.cleat.rounded else "bevel",
                          "cleat_starting_angle_deg": math.degrees(self.start_angle),
                          "cleat_leading_edge_x_m": self.x_center + self.radius * self.start_angle,
                          "cleat_direction_deg": math.degrees(math.atan(self.tan_dir)),
                          "cleat_top": "curved" if self.curved_top else "flat",
                          "cleat_support": "flat" if self.flat_support else "curved",
                          "mu_factor_cleat": self.cleat.mu_factor}),
                      "surface_speed_m_s": self.speed, "acceleration_time_s": self.acceleration_time},
                  "note": "x is the drum's circumference coordinate (the unrolled surface); "
                          "the rig holds the wheel on top of the curved drum"})
        return d


@dataclass
class DrumView(Road):
    """The drum's curved surface in the rig's frame, its top at x = ``top`` (module doc)."""

    drum: DrumRoad
    top: float
    kind = "2D DRUM (curved view)"

    @property
    def path(self):
        return self.drum.path

    def query(self, x, y) -> RoadQuery:
        if jit.ENABLED:
            return RoadQuery(*drum_view_kernel(np.asarray(x, dtype=float).reshape(-1),
                                               np.asarray(y, dtype=float).reshape(-1), self.top,
                                               *self.drum.kernel_constants()))
        x, y, finite = _finite(x, y)
        d = self.drum
        h, hs, hy, mu_f = d.profile(x, y)
        u = x - self.top
        r = d.radius + h
        on = finite & (np.abs(u) < d.radius)
        root = np.sqrt(np.maximum(r * r - u * u, (1e-6 * d.radius) ** 2))
        z = root - d.radius
        return _answers(d, on, z, (r * hs - u) / root, r * hy / root, mu_f)


class OnTop:
    """A contact method with each wheel on top of a turning drum: wheel i at x_i is
    evaluated on ``drum.view(x_i)`` (one contact call per wheel); the patches come back
    as one `ContactPatch` in the rig's frame."""

    def __init__(self, contact, drum: DrumRoad):
        self.contact, self.drum = contact, drum
        self.name = contact.name

    def evaluate(self, road, centers, spin_axes):
        centers = np.atleast_2d(np.asarray(centers, dtype=float))
        axes = np.atleast_2d(np.asarray(spin_axes, dtype=float))
        patches = [self.contact.evaluate(self.drum.view(c[0]), centers[i:i + 1], axes[i:i + 1])
                   for i, c in enumerate(centers)]
        if len(patches) == 1:
            return patches[0]
        patch = type(patches[0])          # the method's `ContactPatch`
        return patch(**{k: np.concatenate([getattr(p, k) for p in patches])
                        for k in patch.__dataclass_fields__})


@jit.kernel
def drum_view_kernel(x, y, top, radius, x_center, y_center, count, pitch, lead, tan_dir, sag_top, offset,
                     mu_road, kind, params, length):
    """`DrumView.query` compiled (`DrumRoad.kernel_constants` after ``top``): z, normal, mu,
    inside (N,). The same formulas in the same order: `DrumRoad.profile`, the curved view,
    `_answers`."""
    n = x.shape[0]
    xs, ys, finite = np.empty(n), np.empty(n), np.empty(n, np.bool_)
    for i in range(n):
        finite[i] = math.isfinite(x[i]) and math.isfinite(y[i])
        xs[i], ys[i] = (x[i], y[i]) if finite[i] else (0.0, 0.0)
    h, slope, dz_dyr, mu_f = np.zeros(n), np.zeros(n), np.zeros(n), np.ones(n)
    if kind >= 0 and count > 0:
        u = np.empty(n)
        for i in range(n):
            u[i] = (xs[i] + (ys[i] - y_center) * tan_dir - lead) % pitch      # from a leading edge
        profile_values_kernel(kind, params, u, np.zeros(n), h, slope, dz_dyr, mu_f)
        if sag_top:                       # a flat cleat top: its middle stands lower than its edges
            for i in range(n):
                if u[i] < length:
                    low = h[i] - u[i] * (length - u[i]) / (2.0 * radius)
                    slope[i] = slope[i] - (length - 2.0 * u[i]) / (2.0 * radius) if low > 0 else 0.0
                    h[i] = max(low, 0.0)
    z, normal, mu, inside = np.empty(n), np.empty((n, 3)), np.empty(n), np.empty(n, np.bool_)
    floor = (1e-6 * radius) ** 2
    for i in range(n):
        v = xs[i] - top
        r = radius + h[i]
        on = finite[i] and abs(v) < radius
        root = math.sqrt(max(r * r - v * v, floor))
        gx = (r * slope[i] - v) / root if on else 0.0
        gy = r * (slope[i] * tan_dir) / root if on else 0.0
        length_n = math.sqrt(gx * gx + gy * gy + 1.0)          # as `normals_from_gradient`
        normal[i, 0], normal[i, 1], normal[i, 2] = -gx / length_n, -gy / length_n, 1.0 / length_n
        z[i] = root - radius + offset if on else np.nan
        mu[i] = mu_road * mu_f[i] if on else 0.0
        inside[i] = on
    return z, normal, mu, inside


def _finite(x, y):
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    finite = np.isfinite(x) & np.isfinite(y)
    return np.where(finite, x, 0.0), np.where(finite, y, 0.0), finite


def _answers(drum: DrumRoad, on, z, dzdx, dzdy, mu_factor) -> RoadQuery:
    """A `RoadQuery` from heights (above OFFSET) and slopes; NaN, up and 0 where not ``on``."""
    normal = normals_from_gradient(np.where(on, dzdx, 0.0), np.where(on, dzdy, 0.0))
    return RoadQuery(np.where(on, z + drum.offset, np.nan), normal,
                     np.where(on, drum.mu_road * mu_factor, 0.0), on)


def load_drum(pf: PropertyFile) -> DrumRoad:
    """Read the ``[PARAMETERS]`` of a ``ROAD_TYPE = 'DRUM'`` file (module doc) into a `DrumRoad`.

    Raises
    ------
    PropertyFileError
        Missing or out-of-range parameters, unsupported features (file, line, key).
    """
    p = pf.section("PARAMETERS")
    diameter = p.number("DIAMETER", U.LENGTH)
    if diameter <= 0:
        raise p.error(f"diameter {diameter:g} m; expected > 0 (a negative diameter, COSIN's other "
                      "drum kind, is not supported)", "DIAMETER")
    for sub in ("TV_DATA", "XZR_DATA"):
        if p.block(sub, required=False) is not None:
            raise p.error(f"({sub}) is not supported; give "
                          + ("V and ACCELERATION_TIME" if sub == "TV_DATA" else
                             "CLEAT_HEIGHT, CLEAT_LENGTH and CLEAT_BEVEL_EDGE_LENGTH"),
                          line=p.block(sub).line)
    if p.number("ROTATION_ANGLE_XY_PLANE", U.ANGLE, 0.0) != 0.0:
        raise p.error("a drum's spin axis is the road's y axis; expected 0", "ROTATION_ANGLE_XY_PLANE")
    radius = 0.5 * diameter
    count = p.number("NUMBER_CLEATS", None, 0.0)
    if count < 0 or count != int(count):
        raise p.error(f"value {count:g}; expected a whole number >= 0", "NUMBER_CLEATS")
    count = int(count)
    cleat, tan_dir = None, 0.0
    if count:
        height = p.number("CLEAT_HEIGHT", U.LENGTH)
        if height == 0:
            raise p.error("value 0; expected a cleat height (negative: a groove)", "CLEAT_HEIGHT")
        length = positive(p, "CLEAT_LENGTH", U.LENGTH)
        if count * length > 2.0 * math.pi * radius:
            raise p.error(f"{count} cleats of {length:g} m do not fit round a drum of "
                          f"{2 * math.pi * radius:g} m", "CLEAT_LENGTH")
        bevel = p.number("CLEAT_BEVEL_EDGE_LENGTH", U.LENGTH, 0.0)
        rounded = _flag(p, "CLEAT_EDGE_ROUNDED") or bevel < 0
        edge = abs(bevel)
        if edge > abs(height) or 2 * edge > length:
            raise p.error(f"edge {edge:g} m; expected <= |CLEAT_HEIGHT| and <= CLEAT_LENGTH / 2",
                          "CLEAT_BEVEL_EDGE_LENGTH")
        direction = p.number("CLEAT_DIRECTION", U.ANGLE, 0.0)
        if abs(direction) >= MAX_DIRECTION:
            raise p.error(f"direction {math.degrees(direction):g} deg; expected |CLEAT_DIRECTION| "
                          "< 89 deg (0 = transversal)", "CLEAT_DIRECTION")
        tan_dir = math.tan(direction)
        cleat = Plank(height, 0.0, length, edge, rounded, 0.0,
                      positive(p, "MU_FACTOR_CLEAT", None, 1.0, allow_zero=True))
    speed = p.number("V", SPEED, None)
    if speed is not None and not speed > 0:
        raise p.error(f"value {speed:g} m/s; expected a surface speed > 0", "V")
    return DrumRoad(radius=radius,
                    x_center=_wheel_1(p, "X_COORD_DRUM_CENTER", U.LENGTH, 0.0),
                    y_center=_wheel_1(p, "Y_COORD_DRUM_CENTER", U.LENGTH, 0.0),
                    cleat=cleat, count=count,
                    start_angle=_wheel_1(p, "CLEAT_STARTING_ANGLE", U.ANGLE, 0.0),
                    tan_dir=tan_dir, curved_top=_flag(p, "CURVED_CLEAT_SURFACE"),
                    offset=p.number("OFFSET", U.LENGTH, 0.0),
                    mu_road=positive(p, "MU", None, 1.0, allow_zero=True), speed=speed,
                    acceleration_time=positive(p, "ACCELERATION_TIME", U.TIME, 0.0, allow_zero=True),
                    flat_support=_flag(p, "FLAT_CLEAT_SUPPORT"), path=pf.path)
