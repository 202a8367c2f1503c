"""`coax-gcs`: a scriptable ground station (pymavlink) for the SITL and PX4-mode vehicles.

    coax-gcs [--connect URL] [--sysid N] [--timeout S] [--instance N] COMMAND ...

Defaults: ``--instance 0``; instance N is reached on its API link (PX4's port map,
docs/mavlink.md#links-and-ports): ``--connect udpout:127.0.0.1:14580+N`` (the vehicle's own port: it answers
whoever speaks, so QGroundControl may hold 14550 and MAVSDK 14540+N meanwhile), system N + 1,
simulator 127.0.0.1:4560+N. ``--connect udpin:0.0.0.0:14550 --sysid K`` listens where every
vehicle's GCS link sends and picks vehicle K. Every command exits 0 on success and 1 with one
line ``coax-gcs: error: ...`` on failure (2 for a usage error); read commands take ``--json``.

Commands: status, watch, arm, disarm, takeoff, land, rtl, hold, mode, goto, mission
{upload,download,clear,start,status}, fly, traj {circle,figure8,helix,line,csv}, param
{list,get,set,save,load}, sticks, disturb {force,torque,force-sine,torque-sine,wind,gust,paper,off,
failure,failure-off}, relay, log {list,plot,csv,download}. ``coax-gcs COMMAND --help`` explains
each.

User-facing units: metres, m/s, degrees (yaw clockwise from north, lat/lon); altitudes are
metres above home.
"""

from __future__ import annotations

import argparse
import os
import sys

from gcs_tools import lossy_relay, missionfiles
from gcs_tools.cli.common import PROG, CliError, OneLineParser
from gcs_tools.cli.disturb import FAILURE_TYPES, cmd_disturb
from gcs_tools.cli.logs import cmd_log
from gcs_tools.cli.mission import cmd_fly, cmd_mission
from gcs_tools.cli.params import cmd_param
from gcs_tools.cli.status import cmd_status, cmd_watch
from gcs_tools.cli.sticks import QGC_RATE_HZ, cmd_sticks
from gcs_tools.cli.traj import cmd_traj
from gcs_tools.cli.vehicle import (
    cmd_arm,
    cmd_disarm,
    cmd_goto,
    cmd_hold,
    cmd_land,
    cmd_mode,
    cmd_rtl,
    cmd_takeoff,
)
from gcs_tools.client import MODE_NAMES, CommandError, GcsError
from gcs_tools.flights import FlightError
from gcs_tools.tracking import KINDS, TrajectoryError
from simlink.ports import LOCALHOST, endpoints

#: the entry points; each command and its helpers are in its own module (gcs_tools.cli.*)
__all__ = ["build_parser", "main"]


def _common(p: argparse.ArgumentParser, suppress: bool) -> None:
    d = argparse.SUPPRESS if suppress else None
    p.add_argument("--connect", default=d if suppress else None,
                   help="MAVLink connection (default udpout:127.0.0.1:14580+instance, the "
                        "vehicle's API link)")
    p.add_argument("--sysid", type=int, default=d if suppress else None,
                   help="vehicle system id (default 1 + instance)")
    p.add_argument("--timeout", type=float, default=d if suppress else 10.0,
                   help="seconds to wait for the vehicle (default 10)")
    p.add_argument("--instance", type=int, default=d if suppress else 0,
                   help="SITL instance N: its API link udpout:127.0.0.1:14580+N, system N+1, "
                        "simulator 4560+N")
    p.add_argument("--sim", default=d if suppress else None,
                   help="simulator HOST:PORT for disturb (default 127.0.0.1:4560 + instance)")
    p.add_argument("--signing-key", default=d if suppress else None, metavar="FILE",
                   help="sign every message with this MAVLink 2 key file (64 hex digits or a "
                        "passphrase, as coax-autopilot --signing-key)")


def cmd_relay(a) -> int:
    return lossy_relay.run(a)


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog=PROG, description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n".join(__doc__.split("\n")[4:]))
    _common(p, False)
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True,
                           parser_class=OneLineParser)

    def add(name: str, fn, help_: str, json_: bool = False) -> argparse.ArgumentParser:
        sp = sub.add_parser(name, help=help_, description=help_)
        _common(sp, True)
        if json_:
            sp.add_argument("--json", action="store_true", help="machine-readable output")
        sp.set_defaults(fn=fn, json=False) if not json_ else sp.set_defaults(fn=fn)
        return sp

    add("status", cmd_status, "one-shot vehicle status", True)
    sp = add("watch", cmd_watch, "live, refreshing status view (Ctrl-C to stop)", True)
    sp.add_argument("--rate", type=float, default=2.0, help="refreshes per second (default 2)")
    sp.add_argument("--count", type=int, default=0, help="stop after N refreshes (0 = never)")
    for name, fn, h in (("arm", cmd_arm, "arm the motors"), ("disarm", cmd_disarm, "disarm")):
        sp = add(name, fn, h)
        sp.add_argument("--force", action="store_true", help="skip the vehicle's checks (21196)")
    sp = add("takeoff", cmd_takeoff, "take off to ALT metres above home (vehicle default if omitted)")
    sp.add_argument("alt", type=float, nargs="?", default=None)
    sp.add_argument("--wait", action="store_true", help="wait until airborne and holding")
    sp.add_argument("--wait-timeout", type=float, default=120.0)
    sp = add("land", cmd_land, "land where it is")
    sp.add_argument("--wait", action="store_true", help="wait until landed and disarmed")
    sp.add_argument("--wait-timeout", type=float, default=180.0)
    add("rtl", cmd_rtl, "return to launch and land")
    add("hold", cmd_hold, "hold position (Hold mode)")
    sp = add("mode", cmd_mode, f"switch flight mode ({', '.join(MODE_NAMES)})")
    sp.add_argument("name")
    sp = add("goto", cmd_goto, "fly to a point: --north/--east (m from home) or --lat/--lon")
    for k in ("north", "east", "lat", "lon", "alt", "yaw"):
        sp.add_argument(f"--{k}", type=float, default=None,
                        help={"alt": "metres above home", "yaw": "degrees clockwise from north"}.get(k))
    sp.add_argument("--wait", action="store_true", help="wait until arrived (local goto)")
    sp.add_argument("--radius", type=float, default=0.15, help="arrival radius [m] for --wait")
    sp.add_argument("--wait-timeout", type=float, default=120.0)
    sp = add("sticks", cmd_sticks, "send a scripted stick input (MANUAL_CONTROL at QGC's 25 Hz): "
             '--script "t=0 pitch=0.5; t=2 pitch=0" (roll, pitch, yaw in ±1, throttle 0..1)')
    sp.add_argument("--script", default=None, help="segments 't=S key=V ...' separated by ';', or @FILE")
    sp.add_argument("--keys", action="store_true", help="interactive: w/s pitch, a/d roll, q/e yaw, "
                    "r/f throttle (a step per key), space centre, x end")
    sp.add_argument("--duration", type=float, default=None, help="[s] (default: last t + 1)")
    sp.add_argument("--rate", type=float, default=QGC_RATE_HZ, help="messages per second (default 25)")
    sp.add_argument("--mode", default=None, help="switch to this mode once the sticks flow (position, altitude, stabilized)")
    sp.add_argument("--then", default="hold", help="switch to this mode at the end (default hold; '' none)")
    sp = add("mission", cmd_mission, "mission upload FILE | download [FILE] | clear | start | status",
             True)
    sp.add_argument("action", choices=("upload", "download", "clear", "start", "status"))
    sp.add_argument("file", nargs="?", default=None)
    sp = add("fly", cmd_fly, "upload FILE, arm, take off, fly it to the end, land, summarise", True)
    sp.add_argument("file")
    sp.add_argument("--alt", type=float, default=None, help="take-off altitude if the mission has no take-off item")
    sp.add_argument("--flight-timeout", type=float, default=600.0, help="wall seconds (default 600)")
    sp = add("traj", cmd_traj, "stream an Offboard trajectory with feed-forward, then hold", True)
    sp.add_argument("kind", choices=KINDS)
    sp.add_argument("file", nargs="?", default=None, help="CSV file for `traj csv`")
    sp.add_argument("--radius", type=float, default=1.0, help="[m] (circle, figure8, helix)")
    sp.add_argument("--period", type=float, default=10.0, help="[s] one lap (default 10)")
    sp.add_argument("--climb", type=float, default=0.1, help="helix climb rate [m/s] (up)")
    sp.add_argument("--duration", type=float, default=None,
                    help="[s] streaming time (default one period; line: until arrival)")
    sp.add_argument("--north", type=float, default=None, help="line end [m from home]")
    sp.add_argument("--east", type=float, default=None)
    sp.add_argument("--alt", type=float, default=None, help="line end altitude [m above home]")
    sp.add_argument("--speed", type=float, default=1.0, help="line speed [m/s]")
    sp.add_argument("--relative", action="store_true", help="csv: start the path where the vehicle is")
    sp.add_argument("--rate", type=float, default=30.0, help="setpoints per second (≥ 20)")
    sp.add_argument("--force", action="store_true", help="fly a path past the vehicle's limits "
                    "anyway: the vehicle slows it along the path (error = distance to the path)")
    sp = add("param", cmd_param, "param list [PATTERN] | get NAME | set NAME VALUE | save FILE | "
             "load FILE", True)
    sp.add_argument("action", choices=("list", "get", "set", "save", "load"))
    sp.add_argument("name", nargs="?", default=None)
    sp.add_argument("value", nargs="?", default=None)
    sp.add_argument("--format", choices=("qgc", "mavproxy"), default="qgc",
                    help="param save file format (load detects it)")
    sp = add("disturb", cmd_disturb, "inject a disturbance or a failure into the running "
             "simulation (failure TYPE; failure-off [#N|TYPE])")
    sp.add_argument("kind", choices=("force", "torque", "force-sine", "torque-sine", "wind", "gust",
                                     "paper", "off", "failure", "failure-off"))
    sp.add_argument("which", nargs="?", default=None, metavar="TYPE",
                    help=f"failure: {', '.join(FAILURE_TYPES)}; failure-off: #N, a TYPE, or "
                    "nothing for all")
    for k, h in (("north", "force [N] world NED (force, force-sine amplitude)"), ("east", None),
                 ("down", None), ("roll", "torque [N·m] body FRD (torque, torque-sine)"),
                 ("pitch", None), ("yaw", None)):
        sp.add_argument(f"--{k}", type=float, default=0.0, help=h)
    sp.add_argument("--freq", type=float, default=0.5, help="sine frequency [Hz] (default 0.5)")
    sp.add_argument("--speed", type=float, default=3.0, help="wind speed [m/s] (default 3)")
    sp.add_argument("--direction", type=float, default=0.0,
                    help="wind FROM this direction [deg clockwise from north] (default 0)")
    sp.add_argument("--up", type=float, default=0.0, help="vertical air velocity [m/s] (wind)")
    sp.add_argument("--sigma", type=float, default=1.0, help="gust σ [m/s] horizontal (default 1)")
    sp.add_argument("--sigma-z", type=float, default=None, help="gust σ vertical (default 0.3 σ)")
    sp.add_argument("--length", type=float, default=50.0, help="gust length scale [m] (default 50)")
    sp.add_argument("--scale", type=float, default=1.0, help="paper: amplitude scale (default 1)")
    sp.add_argument("--omega", type=float, default=0.1, help="paper: ω [rad/s] (default 0.1)")
    sp.add_argument("--force-only", action="store_true", help="paper: the force profile only")
    sp.add_argument("--moment-only", action="store_true", help="paper: the moment profile only")
    sp.add_argument("--duration", type=float, default=None, help="[s] (default: until off)")
    sp.add_argument("--delay", type=float, default=None, help="[s] simulated delay before it starts")
    sp.add_argument("--all", action="store_true", help="off: also the scenario's own schedule")
    sp.add_argument("--rotor", choices=("1", "2", "both"), default="both",
                    help="failure rotor: 1 upper, 2 lower, both (default)")
    sp.add_argument("--efficiency", type=float, default=None,
                    help="failure rotor: thrust and drag torque × E, 0..1")
    sp.add_argument("--axis", choices=("cx", "cy", "both"), default="both",
                    help="failure servo-stuck/servo-slow: swashplate axis (default both)")
    sp.add_argument("--angle", type=float, default=None,
                    help="failure servo-stuck: stuck at this δ [deg] (default: where it is)")
    sp.add_argument("--rate-max", type=float, default=None,
                    help="failure servo-slow: rate limit [deg/s]")
    sp.add_argument("--tau", type=float, default=None, help="failure servo-slow: lag [s]")
    sp.add_argument("--silent", action="store_true",
                    help="failure gps-loss: no GPS message at all (default: NO_FIX messages)")
    sp.add_argument("--noise-scale", type=float, default=None,
                    help="failure gps-degrade: GPS errors and eph/epv × S (default 10); --pos N E D "
                    "[m] adds a position jump")
    sp.add_argument("--sensor", choices=("accel", "gyro", "mag", "baro", "battery", "gps"), default=None,
                    help="failure sensor: which sensor fails")
    sp.add_argument("--mode", choices=("off", "stuck", "wrong"), default=None,
                    help="failure sensor: off (no samples), stuck (the last value), wrong "
                    "(an offset; battery: off or wrong; gps: stuck)")
    sp.add_argument("--magnitude", type=float, default=None,
                    help="failure sensor wrong: the offset (m/s², rad/s, gauss, m; battery: the "
                    "fraction of the charge read); default: vehicle_sim.sensor_faults")
    for k, h in (("pos", "N E D [m]"), ("vel", "N E D [m/s]"), ("euler", "ROLL PITCH YAW [deg]"),
                 ("rates", "P Q R [deg/s] (FRD)")):
        sp.add_argument(f"--{k}", type=float, nargs=3, default=None, metavar=("X", "Y", "Z"),
                        help=f"failure bias/noise: {k} channel, {h}; bias: the offset, noise: σ")
    sp = add("relay", cmd_relay, "a seeded lossy UDP relay between a ground station and the "
             "vehicle (drops, duplicates, reorders, delays; see gcs_tools.lossy_relay)")
    lossy_relay.add_arguments(sp)
    sp = add("log", cmd_log, "log list [--dir DIR] | log plot FILE [--out DIR] | "
             "log csv FILE.ulg [--out DIR] | log download [N|--latest] [--out FILE]", True)
    sp.add_argument("action", choices=("list", "plot", "csv", "download"))
    sp.add_argument("file", nargs="?", default=None,
                    help="plot: a flight's .ulg, .csv or .csv.gz; csv: a .ulg; "
                         "download: the log number N")
    sp.add_argument("--dir", default="./logs", help="flight logs directory (default ./logs)")
    sp.add_argument("--out", default=None, help="plot: figures directory (default FILE_plots/); "
                    "csv: directory (default FILE_csv/); download: file (default log_N.ulg)")
    sp.add_argument("--latest", action="store_true", help="download: the vehicle's newest log")
    return p


def _resolve(a: argparse.Namespace) -> None:
    try:
        ep = endpoints(a.instance)
    except ValueError as e:
        raise CliError(str(e)) from None
    if a.connect is None:  # the API link's bound port: no port of ours to bind, none to share
        a.connect = f"udpout:{LOCALHOST}:{ep.api_local}"
    if a.sysid is None:
        a.sysid = ep.sysid
    if a.sim is None:
        a.sim = f"{LOCALHOST}:{ep.sim_port}"
    if not 1 <= a.sysid <= 255:
        raise CliError(f"--sysid must be in [1, 255], got {a.sysid}")
    if not (a.timeout > 0):
        raise CliError(f"--timeout must be > 0, got {a.timeout}")


def main(argv: list[str] | None = None) -> int:
    import logging

    logging.basicConfig(level=logging.WARNING, format=f"{PROG}: %(message)s")
    args = build_parser().parse_args(argv)
    try:
        _resolve(args)
        return args.fn(args)
    except (CliError, FlightError, GcsError, CommandError, missionfiles.MissionFileError,
            TrajectoryError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `coax-gcs ... | head`: the reader left; not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
