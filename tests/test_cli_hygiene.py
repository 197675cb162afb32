"""CLI hygiene: every user mistake a test can provoke is one line on stderr, a non-zero exit,
and no traceback — wrong file types, missing files, bad numbers in options, unwritable outputs.

Each case runs `tireroad.cli.main.main` in this process (an escaping exception fails the test
as a traceback would); the console script itself is checked for ``--help`` on every
command and for a few errors end to end. Each case names a word the message must carry,
so an error that says nothing useful fails too.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tireroad.cli import main as cli

ROOT = Path(__file__).resolve().parents[1]
CAR = str(ROOT / "vehicles" / "passenger_car.toml")
TIR = str(ROOT / "vehicles" / "tires" / "passenger_235_45r17.tir")
FLAT = str(ROOT / "roads" / "flat.rdf")
CRG = str(ROOT / "tests" / "data" / "crg" / "handmade_straight.crg")
SHORT = ["--duration", "0.05", "--settle", "0.05", "--no-plots"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli_inputs")
    (d / "empty.tir").write_text("")
    (d / "junk.ply").write_bytes(bytes(range(256)) * 2)
    (d / "junk.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(200)))
    (d / "junk.toml").write_text("this is = not [toml")
    (d / "road.xyz").write_text("1 2 3")
    (d / "adir.tir").mkdir()
    (d / "afile").write_text("x")
    (d / "bad_speed.toml").write_text('maneuver = "constant"\nspeed_kmh = "x"\n')
    (d / "bad_duration.toml").write_text('maneuver = "constant"\nduration = "x"\n')
    return d


# (argv with {d} for the inputs folder and {o} for an output folder, word the message must contain)
CASES = {
    # tire
    "tire: missing file": (["tire", "{d}/nope.tir", "--out", "{o}"], "not found"),
    "tire: a road file": (["tire", FLAT, "--out", "{o}"], "PROPERTY_FILE_FORMAT"),
    "tire: empty file": (["tire", "{d}/empty.tir", "--out", "{o}"], "empty"),
    "tire: a directory": (["tire", "{d}/adir.tir", "--out", "{o}"], "directory"),
    "tire: binary junk": (["tire", "{d}/junk.png", "--out", "{o}"], "binary"),
    "tire: --loads abc": (["tire", TIR, "--loads", "abc", "--out", "{o}"], "--loads"),
    "tire: --out is a file": (["tire", TIR, "--out", "{d}/afile"], "afile"),
    # road
    "road: missing file": (["road", "{d}/nope.rdf", "--out", "{o}"], "not found"),
    "road: a tire file": (["road", TIR, "--out", "{o}"], "unknown road file type"),
    "road: junk ply": (["road", "{d}/junk.ply", "--out", "{o}"], "junk.ply"),
    "road: junk png": (["road", "{d}/junk.png", "--out", "{o}"], "PNG"),
    "road: unknown extension": (["road", "{d}/road.xyz", "--out", "{o}"], ".xyz"),
    "road: --resolution -1": (["road", FLAT, "--resolution", "-1", "--out", "{o}"], "resolution"),
    "road: --resolution nan": (["road", FLAT, "--resolution", "nan", "--out", "{o}"], "resolution"),
    "road: --resolution abc": (["road", FLAT, "--resolution", "abc", "--out", "{o}"], "--resolution"),
    "road: --line 3 numbers": (["road", FLAT, "--line", "1", "2", "3", "--out", "{o}"], "--line"),
    "road make: unknown kind": (["road", "make", "bogus", "--out", "{d}/m.rdf"], "bogus"),
    "road make: -p height=abc": (["road", "make", "cleat", "-p", "height=abc", "--out", "{d}/m.rdf"], "height"),
    "road make: -p nonsense": (["road", "make", "cleat", "-p", "nonsense", "--out", "{d}/m.rdf"], "NAME=VALUE"),
    # render
    "render: missing road": (["render", "--road", "{d}/nope.rdf", "--duration", "0.05", "--out", "{o}"], "not found"),
    "render: --fov abc": (["render", "--fov", "abc", "--out", "{o}"], "--fov"),
    "render: --size 0": (["render", "--road", FLAT, "--duration", "0.05", "--size", "0", "--out", "{o}"], "--size"),
    "render: --speed nan": (["render", "--road", FLAT, "--duration", "0.05", "--speed", "nan", "--out", "{o}"], "--speed"),
    "render: --duration 0": (["render", "--road", FLAT, "--duration", "0", "--out", "{o}"], "--duration"),
    # durability
    "durability: missing vehicle": (["durability", "nope.toml", "cleat", "--out", "{o}"], "nope.toml"),
    "durability: unknown road": (["durability", CAR, "bogus_road", "--out", "{o}"], "bogus_road"),
    "durability: --speed -30": (["durability", CAR, "cleat", "--speed", "-30", "--out", "{o}"], "speed"),
    "durability: --speed nan": (["durability", CAR, "cleat", "--speed", "nan", "--out", "{o}"], "nan"),
    "durability: --speed abc": (["durability", CAR, "cleat", "--speed", "abc", "--out", "{o}"], "--speed"),
    "durability: --dt 0": (["durability", CAR, "cleat", "--dt", "0", "--out", "{o}"], "dt"),
    "durability: --wohler abc": (["durability", CAR, "cleat", "--wohler", "abc", "--out", "{o}"], "wohler"),
    "durability: --wohler -3": (["durability", CAR, "cleat", "--wohler", "-3", "--out", "{o}"], "> 0"),
    "durability: --n-ref -1": (["durability", CAR, "cleat", "--n-ref", "-1", "--out", "{o}"], "n_ref"),
    "durability: bogus contact": (["durability", CAR, "cleat", "--contact", "bogus", "--out", "{o}"], "bogus"),
    "durability: --distance -5": (["durability", CAR, "cleat", "--distance", "-5", "--out", "{o}"], "distance"),
    "durability: --out is a file": (["durability", CAR, "cleat", "--out", "{d}/afile"], "afile"),
    # compare
    "compare: missing road": (["compare", "{d}/nope.rdf", "--out", "{o}"], "nope.rdf"),
    "compare: bogus contact": (["compare", "cleat", "--contacts", "bogus", "--out", "{o}"], "bogus"),
    "compare: --speed 0": (["compare", "cleat", "--speed", "0", "--out", "{o}"], "speed"),
    "compare: --load -1": (["compare", "cleat", "--load", "-1", "--out", "{o}"], "load"),
    "compare: --workers 0": (["compare", "cleat", "--workers", "0", "--out", "{o}"], "workers"),
    "compare: --dt abc": (["compare", "cleat", "--dt", "abc", "--out", "{o}"], "--dt"),
    "compare: missing tire": (["compare", "cleat", "--tire", "nope.tir", "--out", "{o}"], "nope.tir"),
    # run
    "run: missing vehicle": (["run", "nope.toml", FLAT, "--out", "{o}", *SHORT], "not found"),
    "run: missing road": (["run", CAR, "nope.rdf", "--out", "{o}", *SHORT], "not found"),
    "run: junk vehicle": (["run", "{d}/junk.toml", FLAT, "--out", "{o}", *SHORT], "TOML"),
    "run: a tire as vehicle": (["run", TIR, FLAT, "--out", "{o}", *SHORT], "TOML"),
    "run: a vehicle as road": (["run", CAR, CAR, "--out", "{o}", *SHORT], ".toml"),
    "run: junk png road": (["run", CAR, "{d}/junk.png", "--out", "{o}", *SHORT], "PNG"),
    "run: bogus maneuver": (["run", CAR, FLAT, "--maneuver", "bogus", "--out", "{o}", *SHORT], "bogus"),
    "run: --param swa": (["run", CAR, FLAT, "--param", "swa", "--out", "{o}", *SHORT], "KEY=VALUE"),
    "run: --param swa_deg=abc": (["run", CAR, FLAT, "--param", "swa_deg=abc", "--out", "{o}", *SHORT], "abc"),
    "run: --param bogus=1": (["run", CAR, FLAT, "--param", "bogus=1", "--out", "{o}", *SHORT], "bogus"),
    "run: --speed -10": (["run", CAR, FLAT, "--speed", "-10", "--out", "{o}", *SHORT], "speed"),
    "run: --speed nan": (["run", CAR, FLAT, "--speed", "nan", "--out", "{o}", *SHORT], "nan"),
    "run: --speed inf": (["run", CAR, FLAT, "--speed", "inf", "--out", "{o}", *SHORT], "inf"),
    "run: --duration 0": (["run", CAR, FLAT, "--duration", "0", "--settle", "0.05", "--out", "{o}"], "duration"),
    "run: --duration nan": (["run", CAR, FLAT, "--duration", "nan", "--settle", "0.05", "--out", "{o}"], "duration"),
    "run: --dt 0": (["run", CAR, FLAT, "--dt", "0", "--out", "{o}", *SHORT], "step"),
    "run: --dt 1": (["run", CAR, FLAT, "--dt", "1", "--out", "{o}", *SHORT], "too large"),
    "run: --start 1,2,3,4": (["run", CAR, FLAT, "--start", "1,2,3,4", "--out", "{o}", *SHORT], "--start"),
    "run: --start a,0": (["run", CAR, FLAT, "--start", "a,0", "--out", "{o}", *SHORT], "--start"),
    "run: --start nan": (["run", CAR, FLAT, "--start", "nan", "--out", "{o}", *SHORT], "--start"),
    "run: start off the road": (["run", CAR, CRG, "--start", "1000,0,0", "--out", "{o}", *SHORT],
                                "a start that works: --start"),
    "rig: --start with a heading": (["rig", "--start", "0,0,5", "--out", "{o}"], "S[,OFFSET]"),
    "rig: --speed 0": (["rig", "--speed", "0", "--out", "{o}"], "km/h"),
    "rig: unknown tire name": (["rig", "--tire", "bogus_tire", "--out", "{o}"], "passenger_235_45r17"),
    "durability: --start 1,x": (["durability", "passenger_car", "cleat", "--start", "1,x", "--out", "{o}"],
                                "--start"),
    "run: --record-every abc": (["run", CAR, FLAT, "--record-every", "abc", "--out", "{o}", *SHORT], "--record-every"),
    "run: bogus contact": (["run", CAR, FLAT, "--contact", "bogus", "--out", "{o}", *SHORT], "bogus"),
    "run: missing maneuver file": (["run", CAR, FLAT, "--maneuver-file", "nope.toml", "--out", "{o}", *SHORT], "not found"),
    "run: junk maneuver file": (["run", CAR, FLAT, "--maneuver-file", "{d}/junk.toml", "--out", "{o}", *SHORT], "TOML"),
    "run: --out is a file": (["run", CAR, FLAT, "--out", "{d}/afile", *SHORT], "afile"),
    # vehicle
    "vehicle: missing file": (["vehicle", "nope.toml"], "not found"),
    "vehicle: junk file": (["vehicle", "{d}/junk.toml"], "TOML"),
    "vehicle: a tire file": (["vehicle", TIR], "TOML"),
    "vehicle: --urdf under a file": (["vehicle", CAR, "--urdf", "{d}/afile/x.urdf"], "afile"),
    # fixed gaps (issue 8): each was accepted silently or ended in a traceback or a second line
    "bench: --only bogus": (["bench", "--only", "bogus", "--quick", "--out", "{o}"], "bogus"),
    "bench: --only names the known areas": (["bench", "--only", "fiala,bogus", "--quick", "--out", "{o}"],
                                            "fiala, roads, contact"),
    "run: --settle -1": (["run", CAR, FLAT, "--settle", "-1", "--duration", "0.05", "--no-plots", "--out", "{o}"],
                         "settle"),
    "run: --settle nan": (["run", CAR, FLAT, "--settle", "nan", "--duration", "0.05", "--no-plots", "--out", "{o}"],
                          "--settle"),
    "run: --record-every 0": (["run", CAR, FLAT, "--record-every", "0", "--out", "{o}", *SHORT], "record"),
    "run: --record-every -3": (["run", CAR, FLAT, "--record-every", "-3", "--out", "{o}", *SHORT],
                               "--record-every"),
    "run: maneuver file with speed_kmh = 'x'": (["run", CAR, FLAT, "--maneuver-file", "{d}/bad_speed.toml",
                                                 "--out", "{o}", *SHORT], "speed"),
    "run: maneuver file with duration = 'x'": (["run", CAR, FLAT, "--maneuver-file", "{d}/bad_duration.toml",
                                                "--out", "{o}", "--settle", "0.05", "--no-plots"], "duration"),
    "durability: a tire as vehicle": (["durability", TIR, "cleat", "--out", "{o}"], "TOML"),
    # top level
    "unknown command": (["bogus"], "bogus"),
}

# Known gaps, reported: the mistake is accepted silently or ends in a traceback.


def run_main(argv, capsys):
    """(exit status, stderr lines) of one command line, in this process."""
    try:
        status = cli.main(argv)
    except SystemExit as exc:               # argparse usage errors
        status = exc.code
    return status, [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]


def expand(argv, files, tmp_path):
    return [a.replace("{d}", str(files)).replace("{o}", str(tmp_path / "out")) for a in argv]


def check_one_line_error(status, lines, word):
    assert status not in (0, None), "a mistake must exit non-zero"
    assert len(lines) == 1, lines
    assert lines[0].startswith("tireroad") and "error: " in lines[0], lines[0]
    assert "Traceback" not in lines[0]
    assert word.lower() in lines[0].lower(), (word, lines[0])


@pytest.mark.parametrize("name", sorted(CASES))
def test_user_mistake_is_one_line_with_non_zero_exit(name, files, tmp_path, capsys):
    argv, word = CASES[name]
    status, lines = run_main(expand(argv, files, tmp_path), capsys)
    check_one_line_error(status, lines, word)


def test_usage_errors_exit_2_and_data_errors_exit_1(files, tmp_path, capsys):
    status, _ = run_main(["run", CAR, FLAT, "--speed", "abc", "--out", str(tmp_path)], capsys)
    assert status == 2
    status, _ = run_main(["run", "nope.toml", FLAT, "--out", str(tmp_path)], capsys)
    assert status == 1


def tireroad_exe():
    exe = Path(sys.executable).with_name("tireroad")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "tireroad.cli.main"]


HELP_SCRIPT = r"""
import sys
from tireroad.cli import main as cli
for name in ["", *cli.COMMANDS]:
    try:
        cli.main([name, "--help"] if name else ["--help"])
    except SystemExit as exc:
        print(f"@@ {name} {exc.code}", flush=True)
"""


def test_help_on_every_command_from_the_console_script():
    # the console script's own --help, then every command's --help in one fresh interpreter
    p = subprocess.run(tireroad_exe() + ["--help"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.startswith("usage: tireroad") and p.stderr == ""
    for name in cli.COMMANDS:
        assert name in p.stdout
    p = subprocess.run([sys.executable, "-c", HELP_SCRIPT], capture_output=True, text=True, timeout=120)
    assert p.stderr == ""
    blocks = re.split(r"^@@ .*$", p.stdout, flags=re.M)[:-1]         # the text before each marker
    assert len(blocks) == len(cli.COMMANDS) + 1
    for block, name in zip(blocks, ["", *cli.COMMANDS]):
        assert block.strip().startswith("usage: tireroad" + (" " + name if name else "")), block[:80]
    status = [ln.split() for ln in p.stdout.splitlines() if ln.startswith("@@ ")]
    assert [s[-1] for s in status] == ["0"] * (len(cli.COMMANDS) + 1)
    assert [s[1] for s in status[1:]] == list(cli.COMMANDS)


def test_top_level_help_loads_no_command_module():
    """``tireroad --help`` lists the commands from their table: no command's module (nor
    numba, pybullet) is imported, so it answers in a fraction of a second; a command's own
    ``--help`` still has its options."""
    code = ("import sys; from tireroad.cli import main as cli\n"
            "try:\n    cli.main(['--help'])\nexcept SystemExit:\n    pass\n"
            "loaded = [m for m in cli.COMMANDS.values() if m[0] in sys.modules]\n"
            "print('LOADED', len(loaded), 'numba' in sys.modules, 'pybullet' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "LOADED 0 False False" in out, out
    assert all(name in out for name in cli.COMMANDS)
    args = cli.build_parser(only={"run"}).parse_args(["run", CAR, FLAT, "--maneuver", "constant", "--out", "o"])
    assert args.command == "run" and args.maneuver == "constant"


def test_console_script_errors_end_to_end(files, tmp_path):
    # the real entry point, stderr as a user sees it (C-level output included)
    cases = [(["run", "nope.toml", FLAT, "--out", str(tmp_path / "a")], 1, "not found"),
             (["durability", CAR, "cleat", "--speed", "abc", "--out", str(tmp_path / "b")], 2, "--speed"),
             (["tire", TIR, "--out", str(files / "afile")], 1, "afile")]
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    procs = [(subprocess.Popen(tireroad_exe() + argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               text=True, env=env), code, word) for argv, code, word in cases]
    for p, code, word in procs:
        _, err = p.communicate(timeout=120)
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert p.returncode == code, err
        check_one_line_error(p.returncode, lines, word)


# ------------------------------------------------------------------ behind the CLI (issue 8 fixes)
@pytest.mark.parametrize("kwargs,match", [({"settle_time": -1.0}, "settling time -1.0 s"),
                                          ({"settle_time": float("nan")}, "settling time nan s"),
                                          ({"settle_time": "abc"}, "settling time 'abc'"),
                                          ({"record_every": 0}, "record every 0 steps"),
                                          ({"record_every": 2.5}, "record every 2.5 steps"),
                                          ({"record_every": True}, "record every True steps")])
def test_simulation_refuses_bad_settle_time_and_record_every(kwargs, match):
    # the library raises what the CLI reports: a SimulationError, before PyBullet is started
    import tireroad as tr
    from tireroad.errors import SimulationError
    from tireroad.vehicle.simulation import Simulation
    from tireroad.vehicle.model import load_vehicle

    with pytest.raises(SimulationError, match=match):
        Simulation(load_vehicle(CAR), tr.load_road(FLAT), "parked", **kwargs)


def test_settle_time_zero_and_numpy_record_every_are_accepted():
    import numpy as np
    from tireroad.vehicle.simulation import check_record_every, check_settle_time

    assert check_settle_time(0) == 0.0 and check_settle_time("0.5") == 0.5
    assert check_record_every(np.int64(3)) == 3 and check_record_every(1) == 1


def test_durability_progress_bar_is_erased_by_an_error_and_kept_otherwise(capsys):
    from tireroad.cli.durability import ProgressBar
    from tireroad.errors import TireRoadError

    with ProgressBar() as bar:                       # no report yet: nothing drawn
        pass
    assert capsys.readouterr().err == ""
    with pytest.raises(TireRoadError):
        with ProgressBar() as bar:
            bar.update(0.5, 2.0, "cleat_30kmh")
            raise TireRoadError("boom")
    assert capsys.readouterr().err.strip() == ""     # the error will be the only line
    with ProgressBar() as bar:
        bar.update(2.0, 2.0, "cleat_30kmh")
    err = capsys.readouterr().err
    assert "cleat_30kmh" in err and "2.0/2.0 s simulated" in err


def test_pybullet_import_prints_no_banner():
    # in a fresh interpreter (the banner comes once, from the C module, on file descriptor 2)
    script = ("from tireroad.vehicle.multibody import import_pybullet\n"
              "p = import_pybullet()\n"
              "assert import_pybullet() is p\n"
              "print('client', p.connect(p.DIRECT))\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == "" and proc.stdout == "client 0\n"


def test_c_output_filter_passes_other_lines_on(capfd):
    from tireroad.vehicle.bullet import c_output_without

    with c_output_without(b"pybullet build time:"):
        os.write(2, b"pybullet build time: Jan 29 2025\nb3Warning: kept\n")
        os.write(1, b"out kept\n")
    out, err = capfd.readouterr()
    assert err == "b3Warning: kept\n" and out == "out kept\n"
