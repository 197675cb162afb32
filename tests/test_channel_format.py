"""The compiled CSV formatting of channel rows (`tireroad.formats.channels.format_rows`)
against Python's ``%`` formatting it replaces: the same bytes, value for value.

The kernel scales in floating point and leaves the values it cannot certify (near a rounding
tie, out of its range) to Python; the values here are chosen to sit on those edges: exact and
decimal ties, powers of ten and their neighbours, the 9.9999995e-5 kind of value that rounds
up to the next power, subnormals, the largest doubles, random bit patterns, and channel-like
data (wheel forces with noise, times on a 1 ms grid up to 1e5 s).
"""

from decimal import Decimal, localcontext

import numpy as np
import pytest

from tireroad import jit
from tireroad.formats import channels as C

pytestmark = pytest.mark.skipif(not jit.ENABLED, reason="numba off: format_rows is Python's % itself")

G, F = C.VALUE_FORMAT, C.TIME_FORMAT


def python_text(block, formats):
    fmt = ",".join(formats) + "\n"
    return "".join(fmt % tuple(r) for r in block.tolist())


def assert_same(block, formats):
    """format_rows(block) == Python's %, with the first differing value named."""
    block = np.ascontiguousarray(block, dtype=float)
    fixed = np.array([f == F for f in formats])
    fmt = ",".join(formats) + "\n"
    got, want = C.format_rows(block, fixed, fmt).decode("ascii"), python_text(block, formats)
    if got != want:
        for i, (g, w) in enumerate(zip(got.splitlines(), want.splitlines())):
            if g != w:
                bad = [(repr(v), a, b) for v, a, b in zip(block[i], g.split(","), w.split(",")) if a != b]
                pytest.fail(f"row {i}: value, kernel, Python: {bad[:5]}")
        pytest.fail(f"{len(got)} characters, expected {len(want)}")


def left_to_python(block, formats):
    """Rows the kernel leaves to Python (it could not certify a value)."""
    block = np.ascontiguousarray(block, dtype=float)
    out = np.empty(block.shape[0] * (block.shape[1] * C.VALUE_BYTES + 1), dtype=np.uint8)
    ends = np.empty(block.shape[0], dtype=np.int64)
    return C.format_kernel(block, np.array([f == F for f in formats]), out, ends)


def neighbours(x, steps=2):
    """x and its `steps` nearest doubles either side."""
    x = np.asarray(x, dtype=float)
    out, up, down = [x], x.copy(), x.copy()
    for _ in range(steps):
        up, down = np.nextafter(up, np.inf), np.nextafter(down, -np.inf)
        out += [up, down]
    return np.concatenate(out)


def edge_values(rng, n):
    """About n values on the edges of %.7g and %.6f, both signs."""
    k = np.arange(-323, 309)
    ties = np.array([float(f"{d}e{e}") for d, e in zip(rng.integers(10**7, 10**8, n // 16) // 10 * 10 + 5,
                                                      rng.integers(-330, 300, n // 16))])    # %.7g
    fixed_ties = np.array([float(f"{d}5e-7") for d in rng.integers(0, 10**15, n // 16)])     # %.6f
    ulps = np.array([-10**5, -3000, -1000, -600, -500, -400, -100, 100, 400, 500, 600, 1000, 3000, 10**5])
    parts = [
        neighbours([float(f"1e{e}") for e in k]),                                   # powers of ten
        neighbours([float(f"{m}e{e}") for e in k for m in ("9.9999995", "9.999999", "9.9999994999999",
                                                             "9.99999950000001", "1.0000005", "0.5")]),
        neighbours(ties), neighbours(fixed_ties),                              # decimal ties
        (ties[:, None] * (1 + ulps * 2.0**-52)).ravel(),               # near them: where certifying is
        (fixed_ties[:, None] * (1 + ulps * 2.0**-52)).ravel(),         # decided (the margin ~ 450 ulp)
        rng.uniform(-1e9, 1e9, n // 16), 10.0 ** rng.uniform(-8, 9, n // 16),       # %.6f's range
        (rng.integers(10**6, 10**7, n // 8) + 0.5) * 10.0 ** rng.integers(0, 9, n // 8),   # exact ties
        rng.integers(1, 2**20, n // 16) * 2 - 1 / 2.0 ** rng.integers(1, 30, n // 16),    # odd/2**j
        (rng.integers(0, 10**6, n // 16) * 2 + 1) / 128.0,                             # %.6f exact ties
        rng.normal(size=n // 8) * 10.0 ** rng.uniform(-300, 300, n // 8),              # every scale
        rng.integers(-10**9, 10**9, n // 16).astype(float),                            # integers
        rng.integers(0, np.iinfo(np.int64).max, n // 8, dtype=np.int64).view(float),                     # random bits
        rng.integers(0, 2**52, n // 32, dtype=np.int64).view(float),                    # subnormals
        np.array([0.0, np.nan, np.inf, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
                  1e9, 999999999.9999995, 999999999.999999, 0.0000005, 4.999999999999999e-07]),
    ]
    v = np.concatenate(parts)
    return np.concatenate([v, -v])


def channel_like(rng, rows):
    """A block laid out as a run's channels.csv: time, distance, 24 wheel loads, the rest."""
    t = np.arange(rows) * 1e-3 + rng.integers(0, 10**8) * 1e-3        # up to 1e5 s
    loads = rng.uniform(0.0, 20000.0, (rows, 24)) + rng.normal(0, 1e-3, (rows, 24))
    rest = rng.normal(size=(rows, 67)) * 10.0 ** rng.integers(-6, 4, 67)
    rest[:, ::9] = np.round(rest[:, ::9])                                  # flags, integer channels
    rest[:, 5] = 0.0
    return np.column_stack([t, t * 13.9, loads, rest])


def as_block(values, columns):
    return values[:len(values) // columns * columns].reshape(-1, columns)


def values_for(form, values):
    """The values for ``form``: %.6f's beyond 1e10 (Python's, hundreds of digits) but a few."""
    if form == F:
        values = np.concatenate([values[~(np.abs(values) >= 1e10)], [1e300, -1.7976931348623157e308, 1e17]])
    return values


@pytest.mark.parametrize("form", [G, F])
def test_edge_values_as_python(form):
    rng = np.random.default_rng(7)
    values = values_for(form, edge_values(rng, 100_000))
    assert_same(values[:, None], [form])                 # each value on its own: the kernel's where it can
    rng.shuffle(values)
    assert_same(as_block(values, 7), [form] * 7)          # rows written and rows left to Python, mixed


def test_ties_are_left_to_python_and_plain_values_are_not():
    exact_ties = np.array([[1234567.5, 0.0078125], [12345675.0, 1.0078125]])   # exact in binary
    assert left_to_python(exact_ties, [G, F]) == 2
    assert left_to_python(exact_ties, [G, G]) == 2
    assert left_to_python(np.array([[0.25, 1.5], [1e-3, 20000.0]]), [F, G]) == 0
    assert_same(exact_ties, [G, F])
    assert C.format_rows(exact_ties, np.array([False, True]), f"{G},{F}\n") == \
        b"1234568,0.007812\n1.234568e+07,1.007812\n"                  # half to even, the exact value


def test_channel_rows_need_no_python():
    """On a run's data every row is written compiled, and as Python writes it."""
    rng = np.random.default_rng(3)
    block = channel_like(rng, 3000)
    formats = [F] + [G] * 92
    assert left_to_python(block, formats) == 0
    assert_same(block, formats)


def test_special_values_and_rows():
    block = np.array([[0.0, -0.0, np.nan, -np.nan, np.inf, -np.inf, 5e-324, -5e-324]])
    assert C.format_rows(block, np.zeros(8, bool), ",".join([G] * 8) + "\n") == \
        b"0,-0,nan,nan,inf,-inf,4.940656e-324,-4.940656e-324\n"
    assert C.format_rows(block, np.ones(8, bool), ",".join([F] * 8) + "\n") == \
        b"0.000000,-0.000000,nan,nan,inf,-inf,0.000000,-0.000000\n"
    assert C.format_rows(np.empty((0, 3)), np.zeros(3, bool), f"{G},{G},{G}\n") == b""


def write_run(path, names, units, block):
    with C.ChannelWriter(names, units, path=path, chunk_rows=100, keep=["time", "FL_Fz"]) as w:
        for row in block[:500]:
            w.append(row)
        for row in block[500:]:
            w.next_row()[:] = row
            w.commit()
    return w


def test_writer_file_bytes_as_python(tmp_path, monkeypatch):
    """A ChannelWriter's file, several chunks, a row left to Python, kept columns: byte for byte
    the file Python's % writes, and the kept columns unchanged."""
    rng = np.random.default_rng(5)
    names = ["time", "distance"] + [f"{c}_{q}" for c in C.CORNERS for q in C.WHEEL_LOADS] + \
        [f"x{i}" for i in range(67)]
    units = ["s", "m"] + ["N"] * 24 + ["-"] * 67
    block = channel_like(rng, 1003)
    block[17, 40] = 1234567.5                       # a tie: that row is Python's
    w = write_run(tmp_path / "channels.csv", names, units, block)
    header = ",".join(names) + "\n" + ",".join(units) + "\n"
    want = header + python_text(block, [F] + [G] * 92)
    assert (tmp_path / "channels.csv").read_bytes() == want.encode("ascii")
    monkeypatch.setattr(jit, "ENABLED", False)                 # the Python path: the same file
    write_run(tmp_path / "python.csv", names, units, block)
    assert (tmp_path / "python.csv").read_bytes() == want.encode("ascii")
    kept = w.arrays()
    np.testing.assert_array_equal(kept["time"], block[:, 0])
    np.testing.assert_array_equal(kept["FL_Fz"], block[:, names.index("FL_Fz")])
    channels, _ = C.read_channels(tmp_path / "channels.csv", ["FL_Fx"])
    np.testing.assert_allclose(channels["FL_Fx"], block[:, 2], rtol=1e-6)


@pytest.mark.slow
def test_ten_million_values_as_python():
    """>= 1e7 values, edges and channel-like rows, both formats."""
    rng = np.random.default_rng(11)
    total = 0
    for _ in range(3):
        for form in (G, F):
            values = values_for(form, edge_values(rng, 300_000))
            assert_same(values[:, None], [form])
            total += values.size
        block = channel_like(rng, 5000)
        assert_same(block, [F] + [G] * 92)
        total += block.size
    assert total >= 10_000_000, total


def far_from_tie(x, form):
    """True for a finite x farther than 2**-46 (relative) from a rounding tie of ``form``."""
    if not np.isfinite(x) or x == 0 or (form == F and abs(x) >= 1e8):
        return False
    exact = Decimal(float(abs(x)))                 # the double's exact value
    s = exact.scaleb(6 - exact.adjusted() if form == G else 6)
    return abs(s - int(s) - Decimal("0.5")) > s * Decimal(2) ** -46


def test_only_values_near_a_tie_are_left_to_python():
    """What the kernel leaves to Python is a value within 2**-46 (relative) of a rounding tie,
    measured on its exact decimal expansion, or a time beyond the kernel's range (1e8 s)."""
    rng = np.random.default_rng(13)
    values = edge_values(rng, 20_000)
    for form in (G, F):
        block = values[:, None].copy()
        out = np.empty(block.shape[0] * (C.VALUE_BYTES + 1), dtype=np.uint8)
        ends = np.empty(block.shape[0], dtype=np.int64)
        C.format_kernel(block, np.array([form == F]), out, ends)
        left = values[np.diff(ends, prepend=0) == 0]
        assert 0 < left.size < values.size
        with localcontext() as ctx:
            ctx.prec = 1200                         # exact for every double's expansion
            far = [x for x in left if far_from_tie(x, form)]
        assert not far, f"{form}: {len(far)} values left to Python far from a tie, e.g. {far[:5]}"
