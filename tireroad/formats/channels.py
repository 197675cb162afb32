"""Channel recording: time histories streamed to ``channels.csv`` in chunks, and read back.

File layout (shared by simulation, durability and comparison)::

    line 1   column names, comma separated: time,distance,chassis_x,...,FL_Fx,...
    line 2   units, same order: s,m,m,...,N,...
    line 3+  one row per recorded step

Rows are buffered and written a chunk at a time (`ChannelWriter.chunk_rows`), each
chunk flushed to the operating system, so memory stays flat with duration and a
killed run leaves a readable file (`read_channels` drops a cut-off last line).
Values are written as Python's ``%`` writes them (`TIME_FORMAT`, `VALUE_FORMAT`), byte for
byte, by a compiled kernel where numba is installed (`format_rows`).

Columns written by `tireroad.vehicle.simulation` (units in line 2):

==========================  =====  ================================================
name                        unit   meaning
==========================  =====  ================================================
time                        s      simulation time (0 after settling)
distance                    m      path length of the sprung CG in the x-y plane
chassis_x/_y/_z             m      sprung CG position, world frame
chassis_roll/_pitch/_yaw    rad    Euler angles z-y-x (yaw, then pitch, then roll)
chassis_vx/_vy/_vz          m/s    CG velocity in the chassis frame (x fwd, y left, z up)
chassis_speed               m/s    horizontal speed of the CG
chassis_roll_rate/...       rad/s  angular velocity in the chassis frame (p, q, r)
chassis_ax/_ay/_az          m/s^2  CG acceleration (dv/dt, gravity not included), chassis frame
steer_angle                 rad    mean road-wheel angle commanded
steering_wheel_angle        rad    steering-wheel angle (road-wheel angle x ratio)
drive_torque, brake_torque  N m    totals at the wheels
target_speed                m/s    speed the driver aims at
station                     m      CG's station on the path (the line followed, else the
                                   road's path; `tireroad.roads.path`)
lateral_error               m      CG's distance to the left of that path
{c}_Fx .. {c}_Mz            N, N m wheel-centre loads, non-rotating wheel frame (x heading,
                                   y spin axis = left, z up in the wheel plane)
{c}_contact_x/_y/_z         m      contact point, world frame
{c}_penetration             m      tire deflection along the road normal
{c}_kappa, {c}_alpha        -, rad slip the forces were computed with
{c}_omega                   rad/s  wheel spin (> 0 rolling forward)
{c}_travel                  m      suspension travel from static ride (+ bump)
{c}_suspension_force        N      spring + damper + bump stop + anti-roll force (+ compression)
{c}_steer                   rad    road-wheel angle of the corner
{c}_in_contact              -      1 touching the road, 0 airborne or off the road
==========================  =====  ================================================

with ``{c}`` in FL, FR, RL, RR.
"""

from __future__ import annotations

import io
import math
import re
from pathlib import Path

import numpy as np

from tireroad import jit
from tireroad.errors import TireRoadError

DEFAULT_CHUNK_ROWS = 2000
VALUE_FORMAT = "%.7g"          # 7 significant digits: 0.1 N in 1 MN, 1 um in 10 m
TIME_FORMAT = "%.6f"           # us resolution for any duration
VALUE_BYTES = 18               # room for a value and its separator ("-99999999.999999," the longest)

AXES = ("time", "distance")                 # the abscissa columns (s, m)
CORNERS = ("FL", "FR", "RL", "RR")          # the wheels, in this order in every array of four
WHEEL_LOADS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
WHEEL_LOAD_UNITS = ("N", "N", "N", "N m", "N m", "N m")
# The 24 wheel-centre load channels, corner by corner: FL_Fx, FL_Fy, ..., RR_Mz.
WHEEL_LOAD_CHANNELS = tuple(f"{c}_{q}" for c in CORNERS for q in WHEEL_LOADS)
WHEEL_CENTRE_CHANNEL = re.compile(rf"^({'|'.join(CORNERS)})_({'|'.join(WHEEL_LOADS)})$")


class ChannelWriter:
    """Append rows of named channels; stream them to a CSV file, or keep them in memory.

    Parameters
    ----------
    names, units : sequence of str
        Column names and their units (same length).
    path : str or Path, optional
        CSV file to stream to; None keeps the rows in memory (`arrays`).
    chunk_rows : int
        Rows buffered between writes.
    keep : sequence of str, optional
        With a ``path``: these columns are also kept in memory (`arrays`), at full precision,
        for an analysis of the run that needs no reading back; memory grows with them only
        (8 bytes a value), the other columns stay on disk.
    """

    def __init__(self, names, units, path=None, chunk_rows: int = DEFAULT_CHUNK_ROWS, keep=None):
        self.names = list(names)
        self.units = list(units)
        if len(self.names) != len(self.units):
            raise ValueError("names and units differ in length")
        if len(set(self.names)) != len(self.names):
            raise ValueError("duplicate channel names")
        self.path = None if path is None else Path(path)
        self.chunk_rows = int(chunk_rows)
        self._buffer = np.empty((self.chunk_rows, len(self.names)))
        self._n = 0
        self.rows = 0
        self._chunks: list[np.ndarray] = []
        self.kept = list(self.names) if self.path is None else list(keep or ())
        unknown = [n for n in self.kept if n not in self.names]
        if unknown:
            raise ValueError(f"kept channels not recorded: {', '.join(unknown)}")
        self._kept_cols = None if self.path is None or not self.kept else \
            [self.names.index(n) for n in self.kept]
        self._fh = None
        self._fmt = ",".join([TIME_FORMAT if n == "time" else VALUE_FORMAT for n in self.names]) + "\n"
        self._fixed = np.array([n == "time" for n in self.names])
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.path, "wb")
            self._fh.write((",".join(self.names) + "\n" + ",".join(self.units) + "\n").encode("ascii"))
            self._fh.flush()

    def append(self, row) -> None:
        """Add one row (len(names) values)."""
        self._buffer[self._n] = row
        self._n += 1
        self.rows += 1
        if self._n == self.chunk_rows:
            self.flush()

    def next_row(self) -> np.ndarray:
        """The buffer row the next `append` would fill, to write in place; then call `commit`."""
        return self._buffer[self._n]

    def commit(self) -> None:
        """Take the row filled through `next_row`."""
        self._n += 1
        self.rows += 1
        if self._n == self.chunk_rows:
            self.flush()

    def flush(self) -> None:
        """Write (or keep) the buffered rows."""
        if not self._n:
            return
        block = self._buffer[:self._n]
        if self._fh is None:
            self._chunks.append(block.copy())
            self._n = 0
            return
        text = format_rows(block, self._fixed, self._fmt)
        kept = None if self._kept_cols is None else block[:, self._kept_cols]   # a copy
        # The buffer is emptied before the write: a Ctrl-C inside write or flush must not leave
        # the rows pending, or close() would write them a second time (time jumping back).
        self._n = 0
        if kept is not None:
            self._chunks.append(kept)
        self._fh.write(text)
        self._fh.flush()

    def close(self) -> None:
        self.flush()
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def arrays(self) -> dict[str, np.ndarray]:
        """The rows kept in memory as name -> (rows,) array: every column without a ``path``,
        the ``keep`` columns with one (after `flush`, all rows appended so far)."""
        if self.path is not None and not self.kept:
            raise ValueError("rows were streamed to a file; use read_channels(path)")
        pending = self._buffer[:self._n] if self._kept_cols is None else \
            self._buffer[:self._n, self._kept_cols]
        data = np.concatenate(self._chunks + [pending]) if self._chunks or self._n else \
            np.empty((0, len(self.kept)))
        return {n: data[:, i].copy() for i, n in enumerate(self.kept)}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def format_rows(block, fixed, fmt: str) -> bytes:
    """The CSV text of a block of rows, ASCII: ``fmt % row`` for each row, joined.

    Parameters
    ----------
    block : ndarray (rows, columns) of float64
    fixed : ndarray (columns,) of bool
        True for a `TIME_FORMAT` column, False for a `VALUE_FORMAT` one.
    fmt : str
        The row format, `TIME_FORMAT` / `VALUE_FORMAT` by ``fixed``, comma separated, newline ended.

    Returns
    -------
    bytes
        Byte for byte Python's ``%`` formatting. Compiled (`jit.ENABLED`): `format_kernel`
        writes every value it can certify (about 5x faster than ``%``) and leaves the rows
        it cannot to ``%``.
    """
    if not jit.ENABLED:
        return "".join(fmt % tuple(r) for r in block.tolist()).encode("ascii")
    block = np.ascontiguousarray(block, dtype=np.float64)
    out = np.empty(block.shape[0] * (block.shape[1] * VALUE_BYTES + 1), dtype=np.uint8)
    ends = np.empty(block.shape[0], dtype=np.int64)
    if not format_kernel(block, np.asarray(fixed, dtype=np.bool_), out, ends):
        return out[:ends[-1] if len(ends) else 0].tobytes()
    parts, start = [], 0
    for i in np.flatnonzero(np.diff(ends, prepend=0) == 0):      # the rows left to Python
        parts += [out[start:ends[i]].tobytes(), (fmt % tuple(block[i].tolist())).encode("ascii")]
        start = ends[i]
    parts.append(out[start:ends[-1]].tobytes())
    return b"".join(parts)


# Formatting in compiled code, certified: a value is scaled by a power of ten in floating point
# (%.7g: at most 4 roundings, each 2**-53 relative; %.6f: one) and rounded to an integer. C's
# printf (and Python's %) round the exact binary value, half to even; the scaled value s is
# within 4 (1) roundings of the exact one, so where it is farther than a margin of 32 (8)
# roundings, TIE_MARGIN_G * s (TIE_MARGIN_F * s), from a rounding tie (k + 0.5) its rounding
# is the exact one; nearer, the value is left to Python.
# Digits are made with unsigned integers (numba's signed // and % are several times slower).
TIE_MARGIN_G, TIE_MARGIN_F = 2.0 ** -48, 2.0 ** -50
_POW10_MIN, _POW10_MAX = -302, 300
_POW10 = np.array([float(f"1e{k}") for k in range(_POW10_MIN, _POW10_MAX + 1)])   # correctly rounded
_LOG10_2 = math.log10(2.0)
_DIGITS = 7                                            # of VALUE_FORMAT
_LOW, _HIGH = 10.0 ** (_DIGITS - 1), 10.0 ** _DIGITS    # the scaled value's range
_FIXED_LIMIT = 1e8            # |time| (s) TIME_FORMAT writes compiled (its margin < 0.1 us)
_U0, _U1, _U10 = np.uint64(0), np.uint64(1), np.uint64(10)
_UHIGH, _ULOW = np.uint64(10 ** _DIGITS), np.uint64(10 ** (_DIGITS - 1))
_UMICRO, _U10K, _U100 = np.uint64(1_000_000), np.uint64(10_000), np.uint64(100)
_PAIRS = np.frombuffer("".join(f"{i:02d}" for i in range(100)).encode(), dtype=np.uint8).copy()
_ZERO = np.uint64(48)


def _inlined(func):
    """`jit.kernel` for a small helper of `format_kernel`, inlined into it (a numba call costs
    more than the helper's work: the kernel is 1.5x faster so)."""
    if not jit.ENABLED:
        return func
    return jit.numba.njit(inline="always", cache=True, nogil=True, error_model="numpy")(func)


@_inlined
def _scaled(a, k):
    """a * 10**k (a > 0, -302 <= k <= 330), rounded at most 4 times."""
    if k > _POW10_MAX:
        return a * 1e100 * _POW10[k - 100 - _POW10_MIN]
    return a * _POW10[k - _POW10_MIN]


@_inlined
def _put_int(out, p, v, nd, point):
    """Write the ``nd`` decimal digits of the unsigned integer ``v`` at ``out[p]``, a '.' after
    the first ``point`` of them when 0 < point < nd; return the end position."""
    dot = 0 < point < nd
    end = p + nd + (1 if dot else 0)
    q = end
    for i in range(nd):
        if dot and i == nd - point:
            q -= 1
            out[q] = 46
        d = v // _U10
        q -= 1
        out[q] = v - d * _U10 + _ZERO
        v = d
    return end


@_inlined
def _put_special(out, p, x):
    """Write nan, inf, -inf; return the end position."""
    if x != x:
        out[p] = 110
        out[p + 1] = 97
        out[p + 2] = 110
        return p + 3
    if x < 0:
        out[p] = 45
        p += 1
    out[p] = 105
    out[p + 1] = 110
    out[p + 2] = 102
    return p + 3


@_inlined
def _rounded(s, margin):
    """(True, the integer nearest s) for 0 <= s < 2**52, (False, 0) where s is within
    margin * s of a tie."""
    r = math.floor(s)
    f = s - r                      # exact below 2**52
    if abs(f - 0.5) <= margin * s:
        return False, _U0
    return True, np.uint64(r) + (_U1 if f > 0.5 else _U0)


@_inlined
def _put_minus(out, p, x):
    """Write '-' at out[p] if x's sign bit is set (-0.0 too, as C's printf); return the next position."""
    if math.copysign(1.0, x) < 0:
        out[p] = 45
        p += 1
    return p


@_inlined
def _put_g(out, p, x):
    """Write x as VALUE_FORMAT (%.7g) at out[p]; return the end position, or -1 when uncertain."""
    if not math.isfinite(x):
        return _put_special(out, p, x)
    p = _put_minus(out, p, x)
    a = abs(x)
    if a == 0.0:
        out[p] = 48
        return p + 1
    e = np.int64(math.floor((math.frexp(a)[1] - 1) * _LOG10_2))   # floor(log10(a)) or 1 less
    s = _scaled(a, _DIGITS - 1 - e)
    if s >= _HIGH:
        e += 1
        s = _scaled(a, _DIGITS - 1 - e)
    if s < _LOW:                    # a power of ten scaled to just below 1e6: to just below 1e7
        e -= 1
        s = _scaled(a, _DIGITS - 1 - e)
    if not _LOW <= s < _HIGH + 0.5:  # [1e7, 1e7 + 0.5) rounds to 1e7, the next exponent's 1e6
        return -1
    ok, m = _rounded(s, TIE_MARGIN_G)
    if not ok:
        return -1
    if m == _UHIGH:
        m = _ULOW
        e += 1
    if e == _DIGITS - 1:            # fixed notation, as C's %g, 7 digits before the point
        _put_7(out, p, m)
        return p + 7
    if 0 <= e < _DIGITS - 1:        # fixed: d.dddddd to dddddd.d
        _put_7(out, p + 1, m)
        for i in range(e + 1):
            out[p + i] = out[p + i + 1]
        out[p + e + 1] = 46
        return _trimmed(out, p + 8)
    if -4 <= e < 0:                 # fixed: 0.ddddddd to 0.000ddddddd
        out[p] = 48
        out[p + 1] = 46
        for i in range(-e - 1):
            out[p + 2 + i] = 48
        _put_7(out, p + 1 - e, m)
        return _trimmed(out, p + 8 - e)
    _put_7(out, p + 1, m)           # exponent notation: d.dddddde+XX
    out[p] = out[p + 1]
    out[p + 1] = 46
    p = _trimmed(out, p + 8)
    out[p] = 101
    out[p + 1] = 45 if e < 0 else 43
    e = abs(e)
    return _put_int(out, p + 2, np.uint64(e), 3 if e >= 100 else 2, 0)


@_inlined
def _put_7(out, p, m):
    """Write the 7 decimal digits of the unsigned integer m < 1e7 at out[p]."""
    h = m // _UMICRO
    r = m - h * _UMICRO
    out[p] = h + _ZERO
    _put_6(out, p + 1, r)


@_inlined
def _put_6(out, p, r):
    """Write the 6 decimal digits of the unsigned integer r < 1e6 at out[p], by pairs."""
    a = r // _U10K
    r -= a * _U10K
    b = r // _U100
    c = r - b * _U100
    out[p] = _PAIRS[2 * a]
    out[p + 1] = _PAIRS[2 * a + 1]
    out[p + 2] = _PAIRS[2 * b]
    out[p + 3] = _PAIRS[2 * b + 1]
    out[p + 4] = _PAIRS[2 * c]
    out[p + 5] = _PAIRS[2 * c + 1]


@_inlined
def _trimmed(out, end):
    """The end of the number ending at out[end - 1] without its trailing zeros after a '.', and
    without the '.' if nothing follows it (the number has a '.' and a nonzero digit before it)."""
    while out[end - 1] == 48:
        end -= 1
    if out[end - 1] == 46:
        end -= 1
    return end


@_inlined
def _put_f(out, p, x):
    """Write x as TIME_FORMAT (%.6f) at out[p]; return the end position, or -1 when uncertain."""
    if not math.isfinite(x):
        return _put_special(out, p, x)
    p = _put_minus(out, p, x)
    a = abs(x)
    if a >= _FIXED_LIMIT:
        return -1
    ok, m = _rounded(a * 1e6, TIE_MARGIN_F)
    if not ok:
        return -1
    whole = m // _UMICRO
    nd = 1
    v = whole
    while v >= _U10:
        v //= _U10
        nd += 1
    p = _put_int(out, p, whole, nd, 0)
    out[p] = 46
    _put_6(out, p + 1, m - whole * _UMICRO)
    return p + 7


@jit.kernel
def format_kernel(block, fixed, out, ends):
    """Write the rows of ``block`` (float64, rows x columns) into ``out`` (uint8, at least
    rows * (columns * VALUE_BYTES + 1) long), comma separated, each ended by a newline:
    TIME_FORMAT in the ``fixed`` columns, VALUE_FORMAT in the others.

    ``ends[i]`` is the end of row i in ``out``. A row with a value that cannot be certified
    (`_rounded`) is not written (its end is the previous row's): the caller formats it.
    Returns the number of such rows.
    """
    p = 0
    left = 0
    for i in range(block.shape[0]):
        start = p
        for j in range(block.shape[1]):
            if j:
                out[p] = 44
                p += 1
            p = _put_f(out, p, block[i, j]) if fixed[j] else _put_g(out, p, block[i, j])
            if p < 0:
                break
        if p < 0:
            p = start
            left += 1
        else:
            out[p] = 10
            p += 1
        ends[i] = p
    return left


def read_channels(path, names=None) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Read a ``channels.csv``.

    Parameters
    ----------
    path : str or Path
    names : sequence of str, optional
        Only these columns (all by default); an unknown name is an error.

    Returns
    -------
    channels : dict name -> ndarray (rows,)
    units : dict name -> unit string

    Raises
    ------
    TireRoadError
        Missing file, no header or units line, a malformed row (file and line named).
        A last line cut off by a killed run is dropped, not an error.
    """
    path = Path(path)
    if not path.exists():
        raise TireRoadError("channels file not found", path)
    with open(path, encoding="ascii", errors="replace") as fh:
        header = fh.readline()
        unit_line = fh.readline()
        body = fh.read()
    columns = header.strip().split(",")
    units = unit_line.strip().split(",")
    if not header.strip() or not unit_line.endswith("\n"):
        raise TireRoadError("expected a line of column names and a line of units", path, 1)
    if len(units) != len(columns):
        raise TireRoadError(f"{len(units)} units for {len(columns)} columns; expected one unit per column",
                            path, 2)
    keep = list(range(len(columns)))
    if names is not None:
        missing = [n for n in names if n not in columns]
        if missing:
            raise TireRoadError(f"no column(s) {', '.join(missing)} in the file", path, 1)
        keep = [columns.index(n) for n in names]
    if body and not body.endswith("\n"):
        body = body[:body.rfind("\n") + 1]          # a row cut off by a killed run
    ncol = len(columns)
    if body.strip():
        try:
            data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2, usecols=keep)
        except ValueError as exc:
            raise TireRoadError(f"malformed row: {exc}; expected {ncol} numbers per row", path) from None
    else:
        data = np.empty((0, len(keep)))
    return ({columns[i]: data[:, k].copy() for k, i in enumerate(keep)},
            {columns[i]: units[i] for i in keep})


def check_signal(y, name: str = "signal", time=None) -> np.ndarray:
    """A 1-D finite float array, or a TireRoadError naming the channel and the bad sample.

    ``time`` (s), when given, lets the message say when the bad sample was taken.
    """
    y = np.asarray(y, dtype=float)
    if y.ndim != 1:
        raise TireRoadError(f"expected a 1-D array of samples, got shape {y.shape}", key=name)
    if y.size == 0:
        raise TireRoadError("channel has no samples; expected at least 2", key=name)
    bad = ~np.isfinite(y)
    if bad.any():
        i = int(np.argmax(bad))
        when = f", t = {float(time[i]):.6g} s" if time is not None and i < len(time) else ""
        raise TireRoadError(f"{int(bad.sum())} non-finite sample(s) (first: {y[i]} at sample {i}"
                            f"{when}); expected finite values", key=name)
    return y
