"""The `tireroad` command line: one sub-command per job, errors caught once here.

Each sub-command lives in the module of its concept, which provides
``add_arguments(parser)`` and ``run(args) -> int``; the table below maps names
to modules so that ``tireroad --help`` is fast: a module loads (with numba and the
rest of what its command needs) only when its command is asked for.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from tireroad.errors import TireRoadError

# name -> (module, one-line help). Modules provide add_arguments(parser) and run(args).
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("tireroad.cli.demo", "the three jobs on bundled data: rig, car over an obstacle course, durability, video"),
    "tire": ("tireroad.cli.tire", "print a .tir file in SI units and plot its characteristics"),
    "road": ("tireroad.cli.road", "summarize a road file and plot its height map and a profile"),
    "render": ("tireroad.cli.render", "render a drive off-screen to frames, MP4 video and a contact sheet"),
    "durability": ("tireroad.cli.durability", "drive a vehicle over obstacle roads: wheel-centre loads, RPC III, rainflow, DELs"),
    "compare": ("tireroad.cli.compare", "compare contact methods over a road on the tire rig or with a vehicle"),
    "campaign": ("tireroad.cli.campaign", "run a matrix of durability or comparison runs on Dask (this machine or a cluster)"),
    "bench": ("tireroad.cli.bench", "measure tire, road, contact, simulation and render speed"),
    "rig": ("tireroad.cli.rig", "roll one tire over a road (a cleat by default) with each contact method"),
    "run": ("tireroad.cli.run", "drive a vehicle through a maneuver over a road: channels.csv, summary, plots"),
    "vehicle": ("tireroad.cli.vehicle", "print a vehicle definition in SI units and export its URDF"),
}


class OneLineParser(argparse.ArgumentParser):
    """argparse with its usage errors as one line on stderr (exit status 2), like every other error."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser(only=None) -> argparse.ArgumentParser:
    """The command line's parser; ``only``: the commands whose options are added (their
    modules imported), default all (the others are listed with their help)."""
    parser = OneLineParser(
        prog="tireroad",
        description="Fiala tire model on 2D, 3D spline, OpenCRG and mesh roads, with a PyBullet "
                    "vehicle: durability loads, headless renders and contact-method comparison.",
        epilog="Run 'tireroad COMMAND --help' for the options of one command.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        p.set_defaults(_module=module)
        if only is not None and name not in only:
            continue
        try:
            importlib.import_module(module).add_arguments(p)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
            p.set_defaults(_missing=True)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    named = next((a for a in argv if not a.startswith("-")), None)     # the command, if any
    parser = build_parser(only={named} & COMMANDS.keys())
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help()
        return 2
    if getattr(args, "_missing", False):
        print(f"tireroad: error: command '{args.command}' is not available in this build",
              file=sys.stderr)
        return 2
    try:
        return int(importlib.import_module(args._module).run(args) or 0)
    except TireRoadError as exc:
        print("tireroad: error: " + " ".join(str(exc).split()), file=sys.stderr)     # one line
        return 1
    except KeyboardInterrupt:
        print("tireroad: interrupted; outputs written so far are kept", file=sys.stderr)
        return 130
    except OSError as exc:      # an output path that cannot be written: a user mistake, not a crash
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"tireroad: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
