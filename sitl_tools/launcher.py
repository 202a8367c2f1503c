"""Starting the simulator and the autopilot as two child processes, as a PX4 SITL does
(`coax-sitl start`), and the port check every SITL front end runs first.

The children stop on Ctrl-C / SIGTERM (SIGTERM, then SIGKILL after a grace period; they also get
SIGTERM if the launcher itself dies, via PR_SET_PDEATHSIG on Linux). A taken port, a bad option
or a child that dies ends the launcher non-zero with one line saying which and why; a flight
script's ``quit`` ends it with 0.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import signal
import socket
import subprocess
import sys
import time

from autopilot.options import add_log_options, add_port_options
from simlink.home import DEFAULT_HOME as HOME
from simlink.ports import LOCALHOST, Endpoints, bind_error, endpoints
from sitl_tools.children import child_command
from sitl_tools.fleet import FleetVehicle, fleet
from vehicle_sim.sensor_config import DEFAULT_SENSOR_PROFILE, SENSOR_PROFILES, resolve_sensors

DEFAULT_HOME = ",".join(f"{v:.10g}" for v in HOME)  # "47.397742,8.545594,488"
GRACE_S = 3.0

_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """Linux: the child gets SIGTERM when the launcher dies, so no orphan survives a SIGKILL."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


def check_ports(ep: Endpoints, host: str = "0.0.0.0") -> str | None:
    """The first port of the instance that cannot be bound, as one line; None if all are free."""
    for what, port in (("simulator link", ep.sim_port), ("GCS link", ep.gcs_local),
                       ("API link", ep.api_local)):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.bind((host, port))
        except OSError as e:
            return f"coax-sitl: {bind_error(what, host, port, e)} (instance {ep.instance}; " \
                   f"try --instance N)"
        finally:
            s.close()
    return None


def free_udp_port(host: str = LOCALHOST) -> int:
    """A UDP port free right now on `host` (the kernel's pick), for the autopilot's end of the
    simulator link; taken again between this and the autopilot's bind is a clear bind error."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind((host, 0))
        return int(s.getsockname()[1])
    finally:
        s.close()


def add_start_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--speed", type=float, default=1.0,
                   help="1 = real time (default), N = N× real time, 0 = as fast as possible")
    p.add_argument("--scenario", default=None, help="scenario YAML for the simulator's reset")
    p.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    p.add_argument("--estimator", choices=("ekf", "truth"), default="ekf",
                   help="the state the autopilot flies on: ekf (default: the onboard EKF on the "
                        "simulated IMU, GPS, baro, mag) or truth (the simulator's full state)")
    p.add_argument("--sensors", choices=tuple(SENSOR_PROFILES), default=None,
                   help="simulated sensors: field (the realistic choice: every sensor as a flying "
                        "vehicle's, an M8-class GPS with correlated error and multipath), field_rtk "
                        "(the same with RTK float/fix and dropouts), rtk or standard (the datasheet "
                        "suite with that GPS receiver) or ideal (noise-free); default: the scenario's, "
                        f"{DEFAULT_SENSOR_PROFILE} without --scenario")
    p.add_argument("--home", default=DEFAULT_HOME, help=f"LAT,LON,ALT (default {DEFAULT_HOME})")
    add_port_options(p)  # the autopilot's own (passed on to it)
    p.add_argument("--count", type=int, default=1, metavar="N",
                   help="N vehicles: instances --instance .. --instance + N − 1, each its own "
                        "simulator and autopilot (default 1)")
    p.add_argument("--spacing", type=float, default=2.0, metavar="M",
                   help="with --count: vehicle k starts (its home) k·M metres east of --home "
                        "(default 2)")
    p.add_argument("--script", default=None, help="flight script for the autopilot "
                   "(see coax-autopilot --help)")
    p.add_argument("--controller", default="ftdo")
    add_log_options(p)  # the autopilot's own (passed on to it)
    p.add_argument("--duration", type=float, default=None, help="stop at this simulated time [s]")
    p.add_argument("--rt-priority", type=int, default=0,
                   help="SCHED_FIFO priority for both children in paced runs (root/CAP_SYS_NICE)")
    p.add_argument("--cpu", type=int, default=None,
                   help="run both children on this CPU, handing it to each other instead of "
                        "sleeping (lowest real-time jitter; keeps that core busy)")
    p.add_argument("--log-level", default="INFO", help="children's log level")
    p.add_argument("--state-dir", default=None,
                   help="where the autopilot keeps parameters, missions, the signing key "
                        "(default ./coax-state)")
    p.add_argument("--mavlink", action="append", default=[], metavar="udp:HOST:PORT",
                   help="extra MAVLink output of the autopilot (repeatable)")
    p.add_argument("--signing-key", default=None, metavar="FILE",
                   help="MAVLink 2 signing key file for the autopilot")
    p.add_argument("--signing-trusted", action="append", default=[], metavar="LINK",
                   help="a link of the autopilot on which an unsigned SETUP_SIGNING may set the "
                        "first key (gcs, api or a --mavlink endpoint; repeatable)")
    p.add_argument("--identity", choices=("px4", "generic"), default=None,
                   help="the autopilot's HEARTBEAT identity (MAV_IDENTITY; default: stored, px4)")


def start_sensors(a: argparse.Namespace) -> str | None:
    """The `--sensors` to hand coax-sim: the one given; with `--estimator truth` and neither
    `--sensors` nor `--scenario`, ``ideal`` (the full state needs no sensors, and it is the SITL
    as it was before the EKF default); else None (coax-sim's own default or the scenario's)."""
    sensors = getattr(a, "sensors", None)
    if sensors is None and getattr(a, "estimator", "ekf") == "truth" and not a.scenario:
        return "ideal"
    return sensors


def profile_param_defaults(a: argparse.Namespace) -> dict[str, float]:
    """The autopilot parameter defaults of the sensor profile flown (as a PX4 airframe sets its
    own): on ``rtk`` the RTK receiver's tuning, `RTK_TUNING`, what a PX4 user of an RTK receiver
    sets (docs/parameters.md); PX4's defaults on every other profile. With a scenario and no
    --sensors nothing is passed (its sensors are the simulator's to read)."""
    from autopilot.estimation.params import RTK_TUNING

    if resolve_sensors(a.scenario, start_sensors(a)) == "rtk":
        return dict(RTK_TUNING)
    return {}


class Launcher:
    """The child processes (a simulator and an autopilot per vehicle) and the rules for
    stopping them."""

    def __init__(self, args: argparse.Namespace, ep: Endpoints,
                 vehicles: list[FleetVehicle] | None = None) -> None:
        self.args = args
        self.ep = ep
        self.vehicles = vehicles or [FleetVehicle(ep, args.home)]
        self.children: list[tuple[str, subprocess.Popen]] = []
        self.stop_requested = False

    def _spawn(self, name: str, module: str, extra: list[str]) -> None:
        cmd = child_command(module, *extra)  # the build this process runs, whatever the cwd
        proc = subprocess.Popen(cmd, preexec_fn=_die_with_parent if sys.platform == "linux" else None)
        self.children.append((name, proc))

    def start(self) -> None:
        for v in self.vehicles:
            self._start_vehicle(v)

    def _start_vehicle(self, v: FleetVehicle) -> None:
        a = self.args
        tag = "" if len(self.vehicles) == 1 else f"[{v.ep.sysid}]"  # which vehicle, in messages
        common = ["--instance", str(v.ep.instance), "--speed", repr(a.speed), "--home", v.home,
                  "--log-level", a.log_level, "--rt-priority", str(a.rt_priority)]
        if a.cpu is not None:
            common += ["--cpu", str(a.cpu)]
        sim = list(common)
        if a.scenario:
            sim += ["--scenario", a.scenario]
        if a.seed is not None:
            sim += ["--seed", str(a.seed)]
        sensors = start_sensors(a)
        if sensors:
            sim += ["--sensors", sensors]
        if a.duration is not None:
            sim += ["--duration", repr(a.duration)]
        # the simulator serves this autopilot port only (docs/architecture.md: one autopilot
        # per simulator, no start-up race for a local stranger)
        port = free_udp_port()
        sim += ["--autopilot-port", str(port)]
        self._spawn("coax-sim" + tag, "vehicle_sim.server", sim)
        ap = [*common, "--log-dir", a.log_dir, "--controller", a.controller,
              "--estimator", getattr(a, "estimator", "ekf"), "--sim-local-port", str(port)]
        if getattr(a, "gcs_port", None) is not None:
            ap += ["--gcs-port", str(a.gcs_port)]
        if getattr(a, "api_port", None) is not None:
            ap += ["--api-port", str(a.api_port)]
        for name, value in profile_param_defaults(a).items():
            ap += ["--param-default", f"{name}={value!r}"]
        if a.script:
            ap += ["--script", a.script]
        if getattr(a, "csv", False):
            ap += ["--csv"]
        if getattr(a, "csv_gz", False):
            ap += ["--csv-gz"]
        if a.state_dir:
            ap += ["--state-dir", a.state_dir]
        for out in a.mavlink:
            ap += ["--mavlink", out]
        if a.signing_key:
            ap += ["--signing-key", a.signing_key]
        for link in a.signing_trusted:
            ap += ["--signing-trusted", link]
        if a.identity:
            ap += ["--identity", a.identity]
        if a.duration is not None:
            ap += ["--duration", repr(a.duration)]
        self._spawn("coax-autopilot" + tag, "autopilot.app", ap)

    def request_stop(self, *_: object) -> None:
        self.stop_requested = True

    def stop_all(self) -> None:
        """SIGTERM every live child, wait up to GRACE_S, then SIGKILL."""
        self._stop([p for _, p in self.children])

    @staticmethod
    def _stop(procs: list[subprocess.Popen]) -> None:
        for p in procs:
            if p.poll() is None:
                p.terminate()
        deadline = time.monotonic() + GRACE_S
        for p in procs:
            try:
                p.wait(max(deadline - time.monotonic(), 0.01))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()

    def supervise(self) -> int:
        """Wait for a stop request or a child's exit; return the launcher's exit code. An
        autopilot that finishes (its script's ``quit``) stops its own simulator; the launcher
        ends 0 when every vehicle has finished, 1 when a flight script had refused commands
        (the autopilot's EXIT_REFUSED). A child that dies stops them all (exit 1)."""
        from autopilot.flightscript import EXIT_REFUSED

        finished: set[int] = set()  # vehicle indices whose autopilot ended with 0
        while not self.stop_requested:
            for i, (name, p) in enumerate(self.children):
                rc = p.poll()
                if rc is None or i // 2 in finished:
                    continue
                time.sleep(0.05)  # a terminal's Ctrl-C reaches the children too: let our handler run
                if self.stop_requested:
                    break
                if rc == 0 and name.startswith("coax-autopilot"):
                    print(f"coax-sitl: the autopilot{name[len('coax-autopilot'):]} finished; "
                          "stopping its simulator", flush=True)
                    self._stop([self.children[i - 1][1]])
                    finished.add(i // 2)
                    if len(finished) == len(self.vehicles):
                        self.stop_all()
                        return 0
                    continue
                if rc == EXIT_REFUSED and name.startswith("coax-autopilot"):
                    print(f"coax-sitl: {name}'s flight script had refused commands (its log says "
                          "which and why); stopping", file=sys.stderr, flush=True)
                    self.stop_all()
                    return 1
                if rc == 0 and self.args.duration is not None:
                    self.stop_all()
                    return 0
                why = f"killed by signal {-rc}" if rc < 0 else f"exit code {rc}"
                print(f"coax-sitl: {name} (pid {p.pid}) died ({why}); stopping", file=sys.stderr,
                      flush=True)
                self.stop_all()
                return 1
            time.sleep(0.1)
        self.stop_all()
        print("coax-sitl: stopped", flush=True)
        return 0


def shipped_plant(name: str, log_dir: str) -> str:
    """`--scenario NAME` of a shipped scenario (as `coax-sitl run` takes): its plant half
    (initial state, disturbances, sensors, failures; coax-sitl flies what it is commanded, not
    the scenario's reference) written to ``LOG_DIR/NAME.plant.yaml`` for coax-sim; ValueError
    with one line for a name that is neither a file nor shipped."""
    import yaml

    from sitl_tools.scenario import find_scenario, load_scenario_file
    from vehicle_sim.schema import ConfigError

    try:
        scn = load_scenario_file(find_scenario(name))
    except ConfigError as e:
        raise ValueError(f"--scenario {e}") from None
    os.makedirs(log_dir, exist_ok=True)
    path = os.path.abspath(os.path.join(log_dir, f"{scn.name}.plant.yaml"))
    with open(path, "w", encoding="utf-8") as fh:
        yaml.safe_dump(scn.plant, fh, sort_keys=False)
    return path


def cmd_start(args: argparse.Namespace) -> int:
    try:
        ep = endpoints(args.instance, getattr(args, "gcs_port", None), getattr(args, "api_port", None))
        if not (args.speed >= 0):
            raise ValueError(f"--speed must be ≥ 0 (0 = as fast as possible), got {args.speed}")
        from autopilot.flightscript import ScriptError, load_script
        from simlink.home import parse_home
        from simlink.realtime import check_cpu
        from vehicle_sim.schema import ConfigError
        from vehicle_sim.sim_config import load_sim_config

        vehicles = fleet(args.instance, getattr(args, "count", 1), getattr(args, "spacing", 0.0),
                         parse_home(args.home), getattr(args, "gcs_port", None),
                         getattr(args, "api_port", None))
        if args.cpu is not None:
            check_cpu(args.cpu)
            if len(vehicles) > 1:
                raise ValueError("--cpu runs one vehicle's two processes on one core; "
                                 "give it with --count 1 only")
        from autopilot.control import CONTROLLER_NAMES

        if args.controller not in CONTROLLER_NAMES:
            raise ValueError(f"--controller: unknown controller {args.controller!r}; one of "
                             f"{', '.join(CONTROLLER_NAMES)}")
        if args.scenario and not os.path.isfile(args.scenario):
            args.scenario = shipped_plant(args.scenario, args.log_dir)
        try:  # validate here, so a bad file is one line from the launcher, not a dying child
            load_sim_config(args.scenario, args.seed, resolve_sensors(args.scenario, start_sensors(args)))
            if args.script:
                load_script(args.script)
        except (ConfigError, ScriptError) as e:
            raise ValueError(str(e)) from None
    except ValueError as e:
        print(f"coax-sitl: error: {e}", file=sys.stderr)
        return 2
    for v in vehicles:
        busy = check_ports(v.ep)
        if busy:
            print(busy, file=sys.stderr)
            return 2
    la = Launcher(args, ep, vehicles)
    signal.signal(signal.SIGTERM, la.request_stop)
    signal.signal(signal.SIGINT, la.request_stop)
    la.start()
    for v in vehicles:
        if len(vehicles) > 1:
            print(f"coax-sitl: vehicle {v.ep.sysid} (instance {v.ep.instance}), home {v.home}",
                  flush=True)
        for line in v.ep.ground_station_lines():
            print(f"coax-sitl: {line}", flush=True)
    sensors = resolve_sensors(args.scenario, start_sensors(args)) or "the scenario's"
    print(f"coax-sitl: estimator {args.estimator}, sensors {sensors}", flush=True)
    print("coax-sitl: pids " + " ".join(f"{n}={p.pid}" for n, p in la.children), flush=True)
    try:
        return la.supervise()
    finally:
        la.stop_all()
