"""`coax-sitl`: start the simulator and the autopilot as two processes, as a PX4 SITL does.

    coax-sitl [--speed S] [--scenario FILE] [--home LAT,LON,ALT] [--instance N] [--script ...]

prints the endpoints a ground station uses and runs until Ctrl-C / SIGTERM, which stop both
children (SIGTERM, then SIGKILL after a grace period; the children also get SIGTERM if the
launcher itself dies, via PR_SET_PDEATHSIG on Linux). A taken port, a bad option or a child that
dies ends the launcher non-zero with one line saying which and why; a flight script's ``quit``
ends it with 0.

Subcommands: plain ``coax-sitl [options]`` (= ``coax-sitl start [options]``) starts the SITL
(`sitl_tools.launcher`); ``demo``, ``run FILE``, ``reproduce``, ``sweep`` are in `SUBCOMMANDS`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from gcs_tools.cli.common import OneLineParser
from sitl_tools.demo import add_demo_arguments, run_demo
from sitl_tools.launcher import DEFAULT_HOME, add_start_arguments, cmd_start
from sitl_tools.reproduce import add_reproduce_arguments, cmd_reproduce
from sitl_tools.runner import add_run_arguments, cmd_run
from sitl_tools.sweep_cli import add_sweep_arguments, cmd_sweep

__all__ = ["DEFAULT_HOME", "SUBCOMMANDS", "build_parser", "main"]


# name → (help, add_arguments, run)
SUBCOMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None],
                             Callable[[argparse.Namespace], int]]] = {
    "start": ("start the simulator and the autopilot (the default)", add_start_arguments, cmd_start),
    "run": ("fly a scenario headless and print its metrics", add_run_arguments, cmd_run),
    "reproduce": ("the paper's cases and the controller comparison: report.md + figures",
                  add_reproduce_arguments, cmd_reproduce),
    "sweep": ("a scenario over N seeded variations: success rate, error percentiles",
              add_sweep_arguments, cmd_sweep),
    "demo": ("fly the built-in mission with the paper's disturbances: table + figures",
             add_demo_arguments, run_demo),
}


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="coax-sitl", description=__doc__.split("\n")[0],
        epilog="Plain `coax-sitl [options]` is `coax-sitl start [options]` "
               "(see `coax-sitl start --help`).")
    p.add_argument("--version", action="store_true",
                   help="print the version and which build runs (compiled or pure Python): this "
                        "process's and each child's own answer (coax-sim, coax-autopilot, the "
                        "scenario pilot, started as the SITL starts them), then exit")
    sub = p.add_subparsers(dest="command", metavar="{" + ",".join(SUBCOMMANDS) + "}",
                           parser_class=OneLineParser)
    for name, (help_, add, _run) in SUBCOMMANDS.items():
        add(sub.add_parser(name, help=help_))
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv == ["--version"]:
        from simlink.build import loaded_build
        from sitl_tools.build import build_info
        from sitl_tools.children import children_builds

        print(build_info().describe())
        print(loaded_build().describe("coax-sitl"), flush=True)
        for line in children_builds():
            print(line)
        return 0
    if not argv or argv[0] not in SUBCOMMANDS and argv[0] not in ("-h", "--help"):
        argv = ["start", *argv]  # plain `coax-sitl [options]` starts the SITL
    args = build_parser().parse_args(argv)
    return SUBCOMMANDS[args.command][2](args)


if __name__ == "__main__":
    sys.exit(main())
