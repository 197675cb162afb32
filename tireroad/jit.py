"""Optional compilation of the hot per-step kernels with numba.

A simulation step evaluates 4 wheels: arrays of 4 to a few thousand numbers, where
numpy spends its time in per-call overhead (about 1 µs per operation), not in
arithmetic. The modules on that path (contact methods, mesh and 2D roads, Fiala)
keep their numpy code as the reference and, where numba is installed, run one
compiled loop per concept instead (`kernel`). Each kernel is tested against the
numpy path it replaces (``tests/test_speed_kernels.py``).

- ``ENABLED`` is True when numba imports and the environment variable
  ``TIREROAD_JIT`` is not ``0``; otherwise every caller takes its numpy path.
- Kernels are compiled lazily on first call and cached on disk (``cache=True``,
  in ``__pycache__`` beside the source): the first process pays the compile time
  (a few seconds for all kernels), later ones load them in milliseconds.
- numba checks a cached kernel against its own source file only, not against the
  kernels it calls: a kernel cached before a change to a callee in another module
  (an upgrade, an edit) would run the old callee, silently. So the caches carry a
  stamp of every module that holds compiled code (`source_stamp`), and on import all
  of tireroad's cached kernels are dropped when it changed (`drop_stale_caches`).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
STAMP_FILE = "tireroad_kernels.stamp"      # in the package's top __pycache__


def source_stamp(root: Path = PACKAGE) -> str:
    """A hash of the package's modules that hold compiled code (their text mentions
    ``kernel`` or ``overload``), with their paths: any change to one changes it."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        text = path.read_bytes()
        if b"kernel" in text or b"overload" in text:
            h.update(path.relative_to(root).as_posix().encode() + b"\0" + text)
    return h.hexdigest()[:20]


def drop_stale_caches(root: Path = PACKAGE) -> int:
    """Delete every cached kernel (``__pycache__/*.nbi``, ``*.nbc``) under ``root`` unless the
    stamp written beside them is today's `source_stamp`; then write it. Returns the number
    of files deleted. A read-only install is left as it is (numba then caches elsewhere)."""
    stamp = source_stamp(root)
    stamp_path = root / "__pycache__" / STAMP_FILE
    try:
        if stamp_path.read_text() == stamp:
            return 0
    except OSError:
        pass
    dropped = 0
    try:
        for pattern in ("*.nbi", "*.nbc"):
            for path in root.rglob(f"__pycache__/{pattern}"):
                path.unlink(missing_ok=True)
                dropped += 1
        stamp_path.parent.mkdir(exist_ok=True)
        stamp_path.write_text(stamp)
    except OSError:
        pass
    return dropped


try:
    if os.environ.get("TIREROAD_JIT", "1") == "0":
        raise ImportError("disabled by TIREROAD_JIT=0")
    import numba
except ImportError:          # numba missing or disabled: the numpy paths run
    numba = None
else:
    drop_stale_caches()

ENABLED = numba is not None


def kernel(func):
    """Compile ``func`` with numba (no Python objects, cached on disk), or return it unchanged.

    Callers branch on `ENABLED` and never call an uncompiled kernel on a hot path
    (as plain Python its loops would be slow); tests may.
    """
    if numba is None:
        return func
    return numba.njit(cache=True, nogil=True, error_model="numpy")(func)


class PinnedCall:
    """A kernel called by the compiled function for its first call's argument types.

    numba's dispatcher types every argument on every call to pick the compiled function; a
    namedtuple (the road's and the contact method's records) is typed in Python, field by
    field: about 5 us of the step's 40-argument call. This resolves the compiled function
    once (compiling it or loading it from the cache if needed) and then calls it directly.

    Only for a caller whose every call passes the same types (the same records, C-contiguous
    float64 arrays of the same dimensions, bools, floats): the compiled function unboxes by
    the first call's types without checking them. The vehicle step's own loop is one
    (`tireroad.vehicle.simulation.Simulation._advance`); a look at a user's wheel states is not.
    """

    def __init__(self, dispatcher):
        self.dispatcher = dispatcher
        self.entry = None

    def __call__(self, *args):
        if self.entry is None:
            sig = tuple(self.dispatcher.typeof_pyval(a) for a in args)
            self.entry = self.dispatcher.compile(sig)
        return self.entry(*args)
