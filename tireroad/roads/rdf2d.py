"""Adams 2D roads (``.rdf`` with ``[MODEL] METHOD = '2D'``): analytic obstacles on a flat plane.

A 2D road is an infinite plane with one obstacle profile along the road's x axis.
``[MODEL] ROAD_TYPE`` picks the profile; ``[PARAMETERS]`` holds its data in the
file's ``[UNITS]`` (lengths in LENGTH, angles in ANGLE). Parameter names follow
the Adams Tire 2D road model and the TeimOrbit/COSIN road-type tables (Adams Tire
help "2D Road Model"; Altair "TeimOrbit 2D Road Type: plank, pot_hole, ramp, roof,
sine, sine_sweep"; Altair "2D Roads" for POLY_LINE and the common keys).

Common keys (all optional)
--------------------------
OFFSET : length, default 0
    Vertical offset of the road surface, added to every height (Adams: "vertical
    offset of the ground with respect to the inertial frame").
ROTATION_ANGLE_XY_PLANE : angle, default 0
    The road x axis is the world x axis turned counter-clockwise by this angle
    about world z through the origin. Road coordinates ``(xr, yr)`` of a world
    point are ``xr = x cos a + y sin a``, ``yr = -x sin a + y cos a``.
MU : -, default 1
    Friction scale of the whole road.

Obstacle types take ``START`` (travel distance along road x where the obstacle
begins). PLANK and POT_HOLE take ``DIRECTION`` (angle of the obstacle's long edge
from the road y axis, counter-clockwise, 0 = crosswise); the other obstacles
accept it too (an extension). With a direction the profile coordinate is
``xi = xr + yr tan(DIRECTION)`` and lengths stay measured along x (TeimOrbit:
"length ... measured along x axis"), so the obstacle is sheared, not rotated.

``ROAD_TYPE = 'STOCHASTIC_UNEVEN'`` (`tireroad.roads.stochastic`) and ``'DRUM'``
(`tireroad.roads.drum`) build on these profiles; `tireroad.roads.adams2d` reads the file
and picks the one its ROAD_TYPE names.

Choices where no public definition was found are written in each profile's
docstring. Heights are exact analytic functions; normals come from the analytic
height gradient (vertical step faces of planks and potholes have no gradient: the
normal there is that of the surface on either side, the step is a jump in height).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tireroad import jit
from tireroad.formats import units as U
from tireroad.formats.propfile import Block
from tireroad.roads import profile_kernel as PK
from tireroad.roads.profile_kernel import profile_values_kernel
from tireroad.roads.base import Road, RoadQuery, normals_from_gradient

# A direction at or past this is an obstacle parallel to the road x axis: no 2D profile.
MAX_DIRECTION = math.radians(89.0)


@dataclass
class ProfileValues:
    """A profile evaluated at N points of the road frame.

    ``z`` m, ``dz_dxr``/``dz_dyr`` (-) slopes along road x and y, ``mu_factor`` (-).
    """

    z: np.ndarray
    dz_dxr: np.ndarray
    dz_dyr: np.ndarray
    mu_factor: np.ndarray


def _values(z, dz_dxi, tan_dir, mu_factor=None) -> ProfileValues:
    """Profile values of a sheared profile z(xi), xi = xr + yr tan(direction)."""
    mu = np.ones_like(z) if mu_factor is None else mu_factor
    return ProfileValues(z, dz_dxi, dz_dxi * tan_dir, mu)


def positive(block: Block, key: str, dimension, default=None, allow_zero=False) -> float:
    """A number that must be > 0 (or >= 0): an error naming the key otherwise."""
    value = block.number(key, dimension) if default is None else block.number(key, dimension, default)
    if value < 0 or (value == 0 and not allow_zero):
        raise block.error(f"value {value:g} (SI) must be {'>= 0' if allow_zero else '> 0'}", key)
    return value


def _direction(block: Block) -> float:
    """tan(DIRECTION) of a sheared obstacle; |DIRECTION| must stay below 89 degrees."""
    angle = block.number("DIRECTION", U.ANGLE, 0.0)
    if abs(angle) >= MAX_DIRECTION:
        raise block.error(f"direction {math.degrees(angle):g} deg is too close to 90 deg; expected "
                          "|DIRECTION| < 89 deg (0 = crosswise)", "DIRECTION")
    return math.tan(angle)


# --------------------------------------------------------------------------------------
# Profiles: each reads its [PARAMETERS] and evaluates z(xr, yr) and its gradient.
# --------------------------------------------------------------------------------------
class Profile:
    """A 2D road profile in road coordinates."""

    name = "FLAT"

    def evaluate(self, xr: np.ndarray, yr: np.ndarray) -> ProfileValues:
        raise NotImplementedError

    def parameters(self) -> dict:
        """The profile's parameters in SI, for `describe`."""
        return {}

    def kernel_params(self) -> tuple[int, np.ndarray] | None:
        """Kind and float64 parameters for `profile_kernel.profile_values_kernel` (layouts in
        that module's doc), or None: this profile has no compiled form (use `evaluate`)."""
        return None


@dataclass
class Flat(Profile):
    """FLAT: z = 0 everywhere (no further parameters)."""

    name = "FLAT"

    def evaluate(self, xr, yr):
        zero = np.zeros_like(xr)
        return ProfileValues(zero, zero.copy(), zero.copy(), np.ones_like(xr))

    @classmethod
    def read(cls, block: Block | None) -> "Flat":
        return cls()

    def kernel_params(self):
        return PK.FLAT, np.zeros(0)


@dataclass
class Plank(Profile):
    """PLANK (or CLEAT): a block of HEIGHT over [START, START + LENGTH) along xi.

    Parameters (TeimOrbit plank/cleat table): HEIGHT (negative = a groove), START,
    LENGTH (total, including bevels, along x), BEVEL_EDGE_LENGTH (default 0),
    EDGE_ROUNDED (0/1, default 0), DIRECTION (default 0), MU_FACTOR_CLEAT (friction
    factor on the plank top, default 1; alias MU_PLANK).

    Edges: a bevel is a 45-degree chamfer of the top corners: the wall rises
    vertically to ``HEIGHT - b``, then the chamfer climbs with slope 1 to HEIGHT at
    ``START + b`` (mirrored at the far edge). With EDGE_ROUNDED = 1, or a negative
    BEVEL_EDGE_LENGTH (the 3D-spline convention), the corners are quarter circles of
    radius ``r = |BEVEL_EDGE_LENGTH|`` centred at ``(START + r, HEIGHT - r)``:
    ``z = HEIGHT - r + sqrt(r^2 - (START + r - xi)^2)``. Both need
    ``b <= |HEIGHT|`` and ``2 b <= LENGTH`` (checked).
    """

    height: float
    start: float
    length: float
    edge: float = 0.0
    rounded: bool = False
    tan_dir: float = 0.0
    mu_factor: float = 1.0
    name = "PLANK"

    def evaluate(self, xr, yr):
        u = xr + yr * self.tan_dir - self.start
        on = (u >= 0.0) & (u < self.length)
        h, b, L = abs(self.height), self.edge, self.length
        z = np.where(on, h, 0.0)
        slope = np.zeros_like(u)
        if b > 0.0:
            rise = on & (u < b)
            fall = on & (u > L - b)
            if self.rounded:
                # distance from the corner circle's centre along xi, then the circle height
                dx = np.where(rise, b - u, np.where(fall, u - (L - b), 0.0))
                edge = rise | fall
                root = np.sqrt(np.maximum(b * b - dx * dx, 0.0))
                z = np.where(edge, h - b + root, z)
                safe = np.maximum(root, 1e-9 * b)
                slope = np.where(rise, dx / safe, np.where(fall, -dx / safe, 0.0))
            else:
                z = np.where(rise, h - b + u, np.where(fall, h - (u - (L - b)), z))
                slope = np.where(rise, 1.0, np.where(fall, -1.0, 0.0))
        sign = 1.0 if self.height >= 0 else -1.0
        mu = np.where(on, self.mu_factor, 1.0)
        return _values(sign * z, sign * slope, self.tan_dir, mu)

    @classmethod
    def read(cls, block: Block) -> "Plank":
        height = block.number("HEIGHT", U.LENGTH)
        start = block.number("START", U.LENGTH)
        length = positive(block, "LENGTH", U.LENGTH)
        bevel = block.number("BEVEL_EDGE_LENGTH", U.LENGTH, 0.0)
        rounded_flag = block.number("EDGE_ROUNDED", None, 0.0)
        if rounded_flag not in (0.0, 1.0):
            raise block.error(f"value {rounded_flag:g}; expected 0 (bevel) or 1 (rounded)", "EDGE_ROUNDED")
        rounded = rounded_flag == 1.0 or bevel < 0
        edge = abs(bevel)
        if edge > abs(height):
            raise block.error(f"edge {edge:g} m is larger than the plank height {abs(height):g} m; "
                              "expected BEVEL_EDGE_LENGTH <= |HEIGHT|", "BEVEL_EDGE_LENGTH")
        if 2 * edge > length:
            raise block.error(f"two edges of {edge:g} m do not fit in LENGTH {length:g} m; "
                              "expected 2 BEVEL_EDGE_LENGTH <= LENGTH", "BEVEL_EDGE_LENGTH")
        key = "MU_PLANK" if "MU_PLANK" in block and "MU_FACTOR_CLEAT" not in block else "MU_FACTOR_CLEAT"
        mu_factor = positive(block, key, None, 1.0, allow_zero=True)
        return cls(height, start, length, edge, rounded, _direction(block), mu_factor)

    def kernel_params(self):
        return PK.PLANK, np.array([self.height, self.start, self.length, self.edge,
                                   float(self.rounded), self.tan_dir, self.mu_factor])

    def parameters(self):
        return {"height_m": self.height, "start_m": self.start, "length_m": self.length,
                "edge_m": self.edge, "edge": "rounded" if self.rounded else "bevel",
                "direction_deg": math.degrees(math.atan(self.tan_dir)), "mu_factor": self.mu_factor}


@dataclass
class PotHole(Profile):
    """POT_HOLE: a rectangular trench of DEPTH over [START, START + LENGTH) along xi.

    Positive DEPTH is a hole (z = -DEPTH), negative a bump: the Adams 3D-spline
    obstacle definition ("positive = depression"). (Altair's 2D page says the
    opposite; we follow the name.) DIRECTION (default 0) shears it like a plank.
    The hole spans the whole road width, as every 2D profile does.
    """

    depth: float
    start: float
    length: float
    tan_dir: float = 0.0
    name = "POT_HOLE"

    def evaluate(self, xr, yr):
        u = xr + yr * self.tan_dir - self.start
        on = (u >= 0.0) & (u < self.length)
        return _values(np.where(on, -self.depth, 0.0), np.zeros_like(u), self.tan_dir)

    @classmethod
    def read(cls, block: Block) -> "PotHole":
        return cls(block.number("DEPTH", U.LENGTH), block.number("START", U.LENGTH),
                   positive(block, "LENGTH", U.LENGTH), _direction(block))

    def kernel_params(self):
        return PK.POT_HOLE, np.array([self.depth, self.start, self.length, self.tan_dir])

    def parameters(self):
        return {"depth_m": self.depth, "start_m": self.start, "length_m": self.length,
                "direction_deg": math.degrees(math.atan(self.tan_dir))}


@dataclass
class Ramp(Profile):
    """RAMP: from START the road climbs with SLOPE (rise/run, 1 = 45 deg) up to HEIGHT, then stays.

    A negative HEIGHT is a falling ramp (down to HEIGHT). SLOPE is dimensionless as
    in the TeimOrbit table ("1 means 45 degree") and must be > 0.
    """

    height: float
    start: float
    slope: float
    tan_dir: float = 0.0
    name = "RAMP"

    def evaluate(self, xr, yr):
        u = xr + yr * self.tan_dir - self.start
        h = abs(self.height)
        rise = np.clip(self.slope * u, 0.0, h)
        on_slope = (u > 0.0) & (self.slope * u < h)
        sign = 1.0 if self.height >= 0 else -1.0
        return _values(sign * rise, np.where(on_slope, sign * self.slope, 0.0), self.tan_dir)

    @classmethod
    def read(cls, block: Block) -> "Ramp":
        return cls(block.number("HEIGHT", U.LENGTH), block.number("START", U.LENGTH),
                   positive(block, "SLOPE", None), _direction(block))

    def kernel_params(self):
        return PK.RAMP, np.array([self.height, self.start, self.slope, self.tan_dir])

    def parameters(self):
        return {"height_m": self.height, "start_m": self.start, "slope": self.slope}


@dataclass
class Roof(Profile):
    """ROOF: a triangle of HEIGHT over [START, START + LENGTH], peak at the middle."""

    height: float
    start: float
    length: float
    tan_dir: float = 0.0
    name = "ROOF"

    def kernel_params(self):
        return PK.ROOF, np.array([self.height, self.start, self.length, self.tan_dir])

    def evaluate(self, xr, yr):
        u = xr + yr * self.tan_dir - self.start
        half = 0.5 * self.length
        on = (u >= 0.0) & (u <= self.length)
        z = np.where(on, self.height * (1.0 - np.abs(u - half) / half), 0.0)
        slope = np.where(on & (u < half), self.height / half,
                         np.where(on & (u > half), -self.height / half, 0.0))
        return _values(z, slope, self.tan_dir)

    @classmethod
    def read(cls, block: Block) -> "Roof":
        return cls(block.number("HEIGHT", U.LENGTH), block.number("START", U.LENGTH),
                   positive(block, "LENGTH", U.LENGTH), _direction(block))

    def parameters(self):
        return {"height_m": self.height, "start_m": self.start, "length_m": self.length}


@dataclass
class Sine(Profile):
    """SINE: z = AMPLITUDE sin(2 pi (xi - START) / WAVE_LENGTH) for START <= xi <= START + LENGTH.

    LENGTH is optional (no LENGTH: the waves go on for ever). START defaults to 0.
    A LENGTH that is not a whole number of half waves leaves a step at the end.
    """

    amplitude: float
    wave_length: float
    start: float = 0.0
    length: float = math.inf
    tan_dir: float = 0.0
    name = "SINE"

    def kernel_params(self):
        return PK.SINE, np.array([self.amplitude, self.wave_length, self.start, self.length,
                                  self.tan_dir])

    def evaluate(self, xr, yr):
        u = xr + yr * self.tan_dir - self.start
        on = (u >= 0.0) & (u <= self.length)
        k = 2.0 * math.pi / self.wave_length
        z = np.where(on, self.amplitude * np.sin(k * u), 0.0)
        slope = np.where(on, self.amplitude * k * np.cos(k * u), 0.0)
        return _values(z, slope, self.tan_dir)

    @classmethod
    def read(cls, block: Block) -> "Sine":
        return cls(block.number("AMPLITUDE", U.LENGTH), positive(block, "WAVE_LENGTH", U.LENGTH),
                   block.number("START", U.LENGTH, 0.0),
                   positive(block, "LENGTH", U.LENGTH, math.inf), _direction(block))

    def parameters(self):
        return {"amplitude_m": self.amplitude, "wave_length_m": self.wave_length,
                "start_m": self.start, "length_m": self.length}


SWEEP_TYPES = {"0": "linear", "linear": "linear", "1": "constant_factor",
               "constant_factor": "constant_factor", "logarithmic": "constant_factor"}


@dataclass
class SineSweep(Profile):
    """SINE_SWEEP: a sine between START and END whose wave length falls from
    WAVE_LENGTH_AT_START to WAVE_LENGTH_AT_END (TeimOrbit sine_sweep table).

    With u = xi - START, Ls = END - START, amplitude A(u) linear from
    AMPLITUDE_AT_START to AMPLITUDE_AT_END (our choice: the table gives only the
    end values), z = A(u) sin(2 pi phi(u)), phi in cycles:

    - SWEEP_TYPE 0 ('linear'): the spatial frequency f = 1/lambda rises linearly,
      f0 = 1/lambda_start to f1 = 1/lambda_end:
      ``phi = f0 u + (f1 - f0) u^2 / (2 Ls)`` (the factor 2 of the TeimOrbit note).
    - SWEEP_TYPE 1 ('constant_factor'): every cycle is shorter than the one before
      by the same factor, i.e. the wave length falls linearly with distance,
      ``lambda(u) = lambda_start (1 - u / s_inf)`` with ``s_inf = Ls lambda_start /
      (lambda_start - lambda_end)`` (where the frequency would become infinite), so
      ``phi = -(s_inf / lambda_start) ln(1 - u / s_inf)``.
    """

    start: float
    end: float
    amp0: float
    amp1: float
    lam0: float
    lam1: float
    sweep: str = "linear"
    tan_dir: float = 0.0
    name = "SINE_SWEEP"

    def phase(self, u):
        """Phase (cycles) and its derivative (1/m) at distance u past START."""
        ls = self.end - self.start
        if self.sweep == "linear" or self.lam0 == self.lam1:
            f0, f1 = 1.0 / self.lam0, 1.0 / self.lam1
            return f0 * u + (f1 - f0) * u * u / (2.0 * ls), f0 + (f1 - f0) * u / ls
        s_inf = ls * self.lam0 / (self.lam0 - self.lam1)
        frac = 1.0 - u / s_inf
        return -(s_inf / self.lam0) * np.log(frac), 1.0 / (self.lam0 * frac)

    def kernel_params(self):
        sweep = PK.SWEEP_LINEAR if self.sweep == "linear" else PK.SWEEP_CONSTANT_FACTOR
        return PK.SINE_SWEEP, np.array([self.start, self.end, self.amp0, self.amp1, self.lam0,
                                        self.lam1, sweep, self.tan_dir])

    def evaluate(self, xr, yr):
        ls = self.end - self.start
        u = xr + yr * self.tan_dir - self.start
        on = (u >= 0.0) & (u <= ls)
        uc = np.clip(u, 0.0, ls)
        amp = self.amp0 + (self.amp1 - self.amp0) * uc / ls
        phi, dphi = self.phase(uc)
        arg = 2.0 * math.pi * phi
        z = np.where(on, amp * np.sin(arg), 0.0)
        slope = np.where(on, (self.amp1 - self.amp0) / ls * np.sin(arg)
                         + amp * 2.0 * math.pi * dphi * np.cos(arg), 0.0)
        return _values(z, slope, self.tan_dir)

    @classmethod
    def read(cls, block: Block) -> "SineSweep":
        start = block.number("START", U.LENGTH)
        end = block.number("END", U.LENGTH)
        if end <= start:
            raise block.error(f"END {end:g} m is not after START {start:g} m; expected END > START", "END")
        lam0 = positive(block, "WAVE_LENGTH_AT_START", U.LENGTH)
        lam1 = positive(block, "WAVE_LENGTH_AT_END", U.LENGTH)
        if lam1 > lam0:
            raise block.error(f"wave length at end {lam1:g} m is longer than at start {lam0:g} m; "
                              "expected WAVE_LENGTH_AT_END <= WAVE_LENGTH_AT_START", "WAVE_LENGTH_AT_END")
        raw = block.raw("SWEEP_TYPE", 0.0)
        token = (f"{raw:g}" if isinstance(raw, float) else str(raw)).strip().lower()
        if token not in SWEEP_TYPES:
            raise block.error(f"unknown sweep type {raw!r}; expected 0 ('linear': frequency rises "
                              "linearly) or 1 ('constant_factor': wave length falls by a constant "
                              "factor per cycle)", "SWEEP_TYPE")
        return cls(start, end, block.number("AMPLITUDE_AT_START", U.LENGTH),
                   block.number("AMPLITUDE_AT_END", U.LENGTH), lam0, lam1, SWEEP_TYPES[token],
                   _direction(block))

    def parameters(self):
        return {"start_m": self.start, "end_m": self.end, "amplitude_at_start_m": self.amp0,
                "amplitude_at_end_m": self.amp1, "wave_length_at_start_m": self.lam0,
                "wave_length_at_end_m": self.lam1, "sweep_type": self.sweep}


# POLY_LINE track width when the file gives none: a passenger-car track (our choice;
# the Adams examples give none and do not say where the left and right tracks are).
DEFAULT_TRACK_WIDTH = 1.6


@dataclass
class PolyLine(Profile):
    """POLY_LINE: ``(XZ_DATA)`` rows of x (ascending), z_left, z_right, linear in x.

    Across the road: z_left holds on the line yr = +TRACK_WIDTH/2 and z_right on
    yr = -TRACK_WIDTH/2, linearly interpolated in between and held constant beyond.
    TRACK_WIDTH (length) is our key; default 1.6 m. Before the first and after the
    last x the end heights hold (np.interp's clamping), unless ``flat_outside``
    (not a file key; STOCHASTIC_UNEVEN's section): then the road is flat (z = 0)
    before the first and after the last x.
    """

    x: np.ndarray
    z_left: np.ndarray
    z_right: np.ndarray
    track: float = DEFAULT_TRACK_WIDTH
    flat_outside: bool = False
    name = "POLY_LINE"
    _slopes: np.ndarray = field(init=False, repr=False)
    _kernel_params: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        dx = np.diff(self.x)
        self._slopes = np.column_stack([np.diff(self.z_left) / dx, np.diff(self.z_right) / dx])
        self._kernel_params = np.concatenate([[self.track, float(self.flat_outside)],
                                              self.x, self.z_left, self.z_right]).astype(float)

    def kernel_params(self):
        return PK.POLY_LINE, self._kernel_params

    def evaluate(self, xr, yr):
        zl = np.interp(xr, self.x, self.z_left)
        zr = np.interp(xr, self.x, self.z_right)
        seg = np.clip(np.searchsorted(self.x, xr, side="right") - 1, 0, len(self.x) - 2)
        inside_x = (xr > self.x[0]) & (xr < self.x[-1])
        sl = np.where(inside_x, self._slopes[seg, 0], 0.0)
        sr = np.where(inside_x, self._slopes[seg, 1], 0.0)
        half = 0.5 * self.track
        w = np.clip((yr + half) / self.track, 0.0, 1.0)     # 1 on the left track, 0 on the right
        between = np.abs(yr) < half
        z = w * zl + (1.0 - w) * zr
        v = ProfileValues(z, w * sl + (1.0 - w) * sr,
                          np.where(between, (zl - zr) / self.track, 0.0), np.ones_like(xr))
        if self.flat_outside:
            off = (xr < self.x[0]) | (xr > self.x[-1])
            v = ProfileValues(np.where(off, 0.0, v.z), np.where(off, 0.0, v.dz_dxr),
                              np.where(off, 0.0, v.dz_dyr), v.mu_factor)
        return v

    @classmethod
    def read(cls, block: Block) -> "PolyLine":
        data = block.block("XZ_DATA")
        table = data.table(3)
        if len(table) < 2:
            raise data.error(f"{len(table)} row(s); expected at least 2 rows of x, z_left, z_right")
        rows = data.tables[0].row_lines
        if not np.all(np.isfinite(table)):
            bad = int(np.nonzero(~np.all(np.isfinite(table), axis=1))[0][0])
            raise data.error("row is not finite; expected numbers", line=rows[bad])
        steps = np.diff(table[:, 0])
        if np.any(steps <= 0):
            bad = int(np.nonzero(steps <= 0)[0][0]) + 1
            raise data.error(f"x = {table[bad, 0]:g} does not increase from the row before; "
                             "expected x strictly ascending", line=rows[bad])
        factor = block.units.factor(U.LENGTH) if block.units else 1.0
        track = positive(block, "TRACK_WIDTH", U.LENGTH, DEFAULT_TRACK_WIDTH)
        return cls(table[:, 0] * factor, table[:, 1] * factor, table[:, 2] * factor, track)

    def parameters(self):
        return {"points": int(len(self.x)), "x_range_m": [float(self.x[0]), float(self.x[-1])],
                "track_width_m": self.track}


PROFILES = {"FLAT": Flat, "PLANK": Plank, "CLEAT": Plank, "POT_HOLE": PotHole, "POTHOLE": PotHole,
            "RAMP": Ramp, "ROOF": Roof, "SINE": Sine, "SINE_SWEEP": SineSweep, "SWEEP": SineSweep,
            "POLY_LINE": PolyLine}

# --------------------------------------------------------------------------------------
# The road
# --------------------------------------------------------------------------------------
@dataclass
class Road2D(Road):
    """An Adams 2D road: a profile in a road frame turned by ``rotation`` and lifted by ``offset``.

    Parameters
    ----------
    profile : Profile
    offset : float, m
        Added to every height.
    rotation : float, rad
        ROTATION_ANGLE_XY_PLANE (road x axis from world x, counter-clockwise).
    mu : float
        Friction scale of the road (the profile may multiply it, PLANK does).
    path : str, optional
    """

    profile: Profile
    offset: float = 0.0
    rotation: float = 0.0
    mu_road: float = 1.0
    path: str | None = None

    @property
    def kind(self) -> str:
        return f"2D {self.profile.name}"

    def query(self, x, y) -> RoadQuery:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        c, s = math.cos(self.rotation), math.sin(self.rotation)
        if jit.ENABLED and x.ndim == 1 and x.shape == y.shape:
            compiled = self.profile.kernel_params()
            if compiled is not None:
                return RoadQuery(*road_query_kernel(compiled[0], compiled[1], x, y, c, s,
                                                    self.offset, self.mu_road))
            xr, yr, finite = road_frame_kernel(x, y, c, s)
            v = self.profile.evaluate(xr, yr)
            return RoadQuery(*road_answers_kernel(
                np.asarray(v.z, dtype=float), np.asarray(v.dz_dxr, dtype=float),
                np.asarray(v.dz_dyr, dtype=float), np.asarray(v.mu_factor, dtype=float),
                finite, c, s, self.offset, self.mu_road))
        finite = np.isfinite(x) & np.isfinite(y)
        x, y = np.where(finite, x, 0.0), np.where(finite, y, 0.0)
        xr = c * x + s * y
        yr = -s * x + c * y
        v = self.profile.evaluate(xr, yr)
        dzdx = v.dz_dxr * c - v.dz_dyr * s
        dzdy = v.dz_dxr * s + v.dz_dyr * c
        z = np.where(finite, v.z + self.offset, np.nan)
        normal = normals_from_gradient(np.where(finite, dzdx, 0.0), np.where(finite, dzdy, 0.0))
        mu = np.where(finite, self.mu_road * v.mu_factor, 0.0)
        return RoadQuery(z, normal, mu, finite)

    def describe(self) -> dict:
        d = super().describe()
        d.update({"units": "SI (converted from the file's [UNITS])", "mu": self.mu_road,
                  "offset_m": self.offset, "rotation_deg": math.degrees(self.rotation),
                  "parameters": self.profile.parameters()})
        return d


@jit.kernel
def road_frame_kernel(x, y, c, s):
    """Road-frame coordinates of world points (non-finite points at the origin) and the finite mask."""
    n = x.shape[0]
    xr, yr, finite = np.empty(n), np.empty(n), np.empty(n, np.bool_)
    for i in range(n):
        finite[i] = math.isfinite(x[i]) and math.isfinite(y[i])
        xi, yi = (x[i], y[i]) if finite[i] else (0.0, 0.0)
        xr[i] = c * xi + s * yi
        yr[i] = -s * xi + c * yi
    return xr, yr, finite


@jit.kernel
def road_answers_kernel(z, dz_dxr, dz_dyr, mu_factor, finite, c, s, offset, mu_road):
    """`Road2D.query` from the profile values: world gradient, unit normal, offset, friction."""
    n = z.shape[0]
    zo, normal, mu = np.empty(n), np.empty((n, 3)), np.empty(n)
    for i in range(n):
        if finite[i]:
            gx = dz_dxr[i] * c - dz_dyr[i] * s
            gy = dz_dxr[i] * s + dz_dyr[i] * c
            zo[i], mu[i] = z[i] + offset, mu_road * mu_factor[i]
        else:
            gx, gy = 0.0, 0.0
            zo[i], mu[i] = np.nan, 0.0
        length = math.sqrt(gx * gx + gy * gy + 1.0)     # as `normals_from_gradient`
        normal[i, 0], normal[i, 1], normal[i, 2] = -gx / length, -gy / length, 1.0 / length
    return zo, normal, mu, finite


@jit.kernel
def road_query_kernel(kind, params, x, y, c, s, offset, mu_road):
    """`Road2D.query` of world points (N,) in one call: road frame, the profile of ``kind``
    (`profile_kernel.profile_values_kernel`), then `road_answers_kernel`'s answers."""
    xr, yr, finite = road_frame_kernel(x, y, c, s)
    n = x.shape[0]
    z, dz_dxr, dz_dyr, mu_factor = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    profile_values_kernel(kind, params, xr, yr, z, dz_dxr, dz_dyr, mu_factor)
    return road_answers_kernel(z, dz_dxr, dz_dyr, mu_factor, finite, c, s, offset, mu_road)
