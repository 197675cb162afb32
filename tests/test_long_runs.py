"""Long runs: a killed run leaves readable channels, identical inputs give identical bits.

- kill: `tireroad run` in a subprocess, SIGKILL at a random moment once rows are being
  streamed, then `read_channels` on what is on disk; SIGINT gives exit 130, a summary
  marked interrupted and the channels so far; a file cut at every byte of its last rows
  reads back as its whole rows.
- determinism: the same simulation in this process and in two fresh processes with
  different hash seeds gives bit-identical channel arrays (and byte-identical CSV).
- slow: a 2-minute simulated drive whose resident memory must not grow
  (tools/longrun.py runs the full 10 minutes and reports the figures).
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tireroad.formats.channels import ChannelWriter, read_channels
from tireroad.errors import TireRoadError
from tireroad.vehicle.simulation import channel_layout

ROOT = Path(__file__).resolve().parents[1]
CAR = str(ROOT / "vehicles" / "passenger_car.toml")
DT = 1e-3


def cli(*args):
    return [sys.executable, "-m", "tireroad.cli.main", *args]


def wait_for_rows(csv: Path, proc, min_bytes: int, timeout: float = 90.0) -> None:
    t0 = time.monotonic()
    while not (csv.exists() and csv.stat().st_size >= min_bytes):
        if proc.poll() is not None:
            pytest.fail(f"run ended early: {proc.returncode} {proc.stderr.read()}")
        if time.monotonic() - t0 > timeout:
            proc.kill()
            pytest.fail("no rows streamed in time")
        time.sleep(0.05)


def check_partial_channels(csv: Path) -> dict:
    """Whole rows only, consecutive steps from t = 0, every value finite."""
    names, units = channel_layout()
    data, got_units = read_channels(csv)
    assert list(data) == names and [got_units[n] for n in names] == units
    t = data["time"]
    assert len(t) >= 1 and t[0] == 0.0
    np.testing.assert_allclose(np.diff(t), DT, atol=1.5e-6)            # no missing or torn rows
    for name, values in data.items():
        assert np.all(np.isfinite(values)), name
    return data


def test_run_killed_at_a_random_moment_leaves_readable_channels(tmp_path):
    out = tmp_path / "run"
    csv = out / "channels.csv"
    proc = subprocess.Popen(cli("run", CAR, str(ROOT / "roads" / "sine.rdf"), "--duration", "60",
                                "--settle", "0.2", "--no-plots", "--out", str(out)),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        wait_for_rows(csv, proc, 4096)           # the first chunk (2000 rows) is on disk
        time.sleep(random.Random().uniform(0.0, 2.5))   # then any moment, mid-chunk or mid-write
        size_before = csv.stat().st_size
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    data = check_partial_channels(csv)
    assert len(data["time"]) >= 2000 and csv.stat().st_size >= size_before
    assert not (out / "summary.json").exists()     # a killed process writes nothing more


def test_interrupted_run_keeps_channels_and_says_so(tmp_path):
    out = tmp_path / "run"
    csv = out / "channels.csv"
    # the child starts with SIGINT's default disposition even where the test runner was
    # started with it ignored (a background job of a non-interactive shell: children inherit that)
    proc = subprocess.Popen(cli("run", CAR, str(ROOT / "roads" / "flat.rdf"), "--duration", "60",
                                "--settle", "0.2", "--no-plots", "--out", str(out)),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        wait_for_rows(csv, proc, 4096)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("pybullet build time")]
    assert len(lines) == 1 and "interrupted" in lines[0] and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True
    data = check_partial_channels(csv)
    # the interrupt flushes the buffered rows: the file has every completed step, plus the row of
    # the step PyBullet was in when the interrupt came (recorded before the physics step)
    assert len(data["time"]) in (summary["steps"], summary["steps"] + 1)
    assert len(data["time"]) >= 2000


def test_a_file_cut_at_any_byte_reads_back_as_its_whole_rows(tmp_path):
    names = ["time", "a", "b"]
    path = tmp_path / "c.csv"
    with ChannelWriter(names, ["s", "N", "m"], path=path, chunk_rows=3) as w:
        for i in range(7):
            w.append([i * 1e-3, -1.5e5 * i, 1e-9 * i])
    text = path.read_bytes()
    header_end = text.index(b"\n", text.index(b"\n") + 1) + 1      # end of the units line
    row_ends = [i + 1 for i in range(header_end, len(text)) if text[i:i + 1] == b"\n"]
    assert len(row_ends) == 7
    cut = tmp_path / "cut.csv"
    for n in range(header_end, len(text) + 1):
        cut.write_bytes(text[:n])
        data, _ = read_channels(cut)
        whole = sum(1 for e in row_ends if e <= n)        # rows whose newline made it to disk
        assert len(data["time"]) == whole, n
        np.testing.assert_allclose(data["a"], -1.5e5 * np.arange(whole))
    for n in range(0, header_end):                           # cut inside the two header lines
        cut.write_bytes(text[:n])
        with pytest.raises(TireRoadError):
            read_channels(cut)



def test_an_interrupt_inside_a_chunk_write_does_not_write_the_chunk_twice(tmp_path):
    # the CI failure this pins: Ctrl-C landed between the chunk's write and the buffer reset, and
    # close() wrote the same 2000 rows again (time jumping from 1.999 s back to 0)
    path = tmp_path / "c.csv"
    w = ChannelWriter(["time", "a"], ["s", "N"], path=path, chunk_rows=4)
    real_flush, calls = w._fh.flush, []

    def interrupted_flush():
        real_flush()
        calls.append(1)
        if len(calls) == 1:
            raise KeyboardInterrupt
    w._fh.flush = interrupted_flush
    with pytest.raises(KeyboardInterrupt):
        for i in range(6):
            w.append([i * 1e-3, float(i)])
    w.close()
    data, _ = read_channels(path)
    np.testing.assert_array_equal(data["a"], [0.0, 1.0, 2.0, 3.0])

# ---------------------------------------------------------------------------- determinism
DETERMINISM_SCRIPT = r"""
import sys, numpy as np, tireroad as tr
from tireroad.vehicle.simulation import Simulation
from tireroad.vehicle.driver import make_maneuver
from tireroad.vehicle.model import load_vehicle
car = load_vehicle(sys.argv[1])
road = tr.load_road(sys.argv[2])
m = make_maneuver("sine", 40.0, swa_deg=60.0, freq_hz=2.0, t_start=0.05)
with Simulation(car, road, m, contact="enveloping", settle_time=0.1, start=(28.5, 0.3, 0.0)) as sim:
    ch = sim.run(0.3).channels
np.savez(sys.argv[3], **ch)
with Simulation(car, road, m, contact="enveloping", settle_time=0.1, start=(28.5, 0.3, 0.0),
                channels=sys.argv[4]) as sim:
    sim.run(0.3)
"""


def test_identical_inputs_give_bit_identical_channels_across_processes(tmp_path):
    # a bumpy mesh road (Belgian blocks), the enveloping method and a steering sine: most of
    # the code paths, run in two fresh interpreters with different hash seeds and here
    road = str(ROOT / "roads" / "pave_belgian.ply")
    procs = []
    for k, seed in enumerate(("1", "12345")):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        procs.append(subprocess.Popen([sys.executable, "-c", DETERMINISM_SCRIPT, CAR, road,
                                       str(tmp_path / f"p{k}.npz"), str(tmp_path / f"p{k}.csv")],
                                      env=env, stderr=subprocess.PIPE, text=True))
    exec_globals = {"__name__": "__det__"}
    argv = sys.argv
    sys.argv = ["-c", CAR, road, str(tmp_path / "here.npz"), str(tmp_path / "here.csv")]
    try:
        exec(DETERMINISM_SCRIPT, exec_globals)
    finally:
        sys.argv = argv
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    runs = [np.load(tmp_path / f"{n}.npz") for n in ("here", "p0", "p1")]
    ref = runs[0]
    assert len(ref["time"]) == 300 and np.ptp(ref["chassis_yaw_rate"]) > 0.1   # it did steer
    assert np.ptp(ref["FL_Fz"]) > 500.0                                          # and it was bumpy
    for other in runs[1:]:
        assert list(other.keys()) == list(ref.keys())
        for name in ref:
            assert ref[name].tobytes() == other[name].tobytes(), name
    csvs = [(tmp_path / f"{n}.csv").read_bytes() for n in ("here", "p0", "p1")]
    assert csvs[0] == csvs[1] == csvs[2]


# ---------------------------------------------------------------------------- memory
@pytest.mark.slow
def test_two_minute_drive_keeps_memory_flat(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "longrun.py"), "--minutes", "2",
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr
    report = json.loads((tmp_path / "longrun.json").read_text())
    s = report["samples"]
    assert report["simulated_s"] == pytest.approx(120.0, abs=0.01)
    assert s[0]["sim_s"] == pytest.approx(60.0, abs=0.01)
    # 60 000 more rows streamed between the samples; in memory they would be 60 000 x 91 x 8 B =
    # 44 MB: the resident set may not grow by a tenth of that
    assert s[-1]["rss_mib"] - s[0]["rss_mib"] < 4.0
    assert report["rows_read_back"] == 120000


def test_a_ctrl_c_that_lands_where_it_would_be_swallowed_still_stops_the_run(monkeypatch):
    """numba types a namedtuple argument in Python and swallows an exception raised there, so a
    KeyboardInterrupt raised where the signal lands can be lost. Here the signal lands inside a
    block that swallows KeyboardInterrupt (as numba's typing does): the run must still stop
    at the next step with KeyboardInterrupt, not run to its end."""
    from tireroad.roads import load_road
    from tireroad.vehicle.driver import make_maneuver
    from tireroad.vehicle.model import load_vehicle
    from tireroad.vehicle.simulation import Simulation

    sim = Simulation(load_vehicle(ROOT / "vehicles/passenger_car.toml"), load_road(ROOT / "roads/flat.rdf"),
                     make_maneuver("constant", 36.0), settle_time=0.05, channels=False, start=(0.0, 0.0, 0.0))
    advance = sim._advance
    calls = []

    def swallowing_advance(*args, **kwargs):
        calls.append(1)
        if len(calls) == 100:
            try:
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.01)                       # the handler runs here
            except KeyboardInterrupt:                  # what numba's argument typing does with it
                pass
        return advance(*args, **kwargs)

    monkeypatch.setattr(sim, "_advance", swallowing_advance)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)   # as Python starts, unless
    try:                                                                  # started with SIGINT ignored
        with pytest.raises(KeyboardInterrupt):
            sim.run(2.0)
        assert len(calls) < 110 + int(0.05 / 1e-3)     # stopped right after, not after 2000 steps
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler     # handler given back
    finally:
        signal.signal(signal.SIGINT, previous)
        sim.close()
