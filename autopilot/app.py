"""`coax-autopilot`: the onboard software as a process, clocked by the simulator in SITL.

Each exchange from the simulator (`autopilot.sim_client`) runs the fixed-rate loop
(`autopilot.loop.AutopilotCore`: commander → guidance → controller → mixer), answers with the
actuator controls at once, then does the bounded non-critical work: the tick's log row
(`autopilot.flightlog`), the ground-station links (`autopilot.mavlink`), the flight script.

A flight script (`--script`, see `autopilot.flightscript`) drives the commander's internal command
interface without a ground station (scripted SITL runs and tests).
"""

from __future__ import annotations

import argparse
import logging
import math
import select
import signal
import sys
import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, cast

from autopilot.flightlog import FlightLog
from autopilot.flightscript import EXIT_REFUSED, FlightScript, ScriptError, load_script
from autopilot.loop import AutopilotCore
from autopilot.mavlink.links import LinkError
from autopilot.mavlink.signing import load_key_file
from autopilot.mavlink.wiring import GcsServices
from autopilot.options import add_log_options, add_port_options
from autopilot.parts import AutopilotParts
from autopilot.sim_client import SimLinkClient
from autopilot.ulog.topics import flight_topics
from simlink.build import BuildVersion
from simlink.home import DEFAULT_HOME, format_home, parse_home
from simlink.ports import LOCALHOST, PortError, endpoints
from simlink.realtime import pin_to_cpu, quiet_gc, set_realtime_priority

if TYPE_CHECKING:
    from autopilot.control import AirframeModel, Controller
    from autopilot.control.types import Reference
    from autopilot.control_params import ControllerParams
    from autopilot.params import ParamRegistry
    from autopilot.sensors import SensorInput

log = logging.getLogger("coax-autopilot")


#: the autopilot's own model of its vehicle (autopilot/data/), used when no --vehicle is given.
#: Why its own copy: the flight software never reads the simulator's files (a real autopilot has
#: its airframe as its own parameters); tests/unit/test_airframe_data.py keeps it equal to the
#: simulator's nominal vehicle.
DEFAULT_AIRFRAME = "airframe.yaml"


def _vehicle_dict(path: str | None) -> tuple[dict, str]:
    """The vehicle YAML (the packaged autopilot/data/airframe.yaml by default) as a dict, for
    AirframeModel.from_dict."""
    import yaml

    if path is None:
        from importlib import resources

        ref = resources.files("autopilot").joinpath("data", DEFAULT_AIRFRAME)
        return yaml.safe_load(ref.read_text(encoding="utf-8")), str(ref)
    try:
        with open(path, encoding="utf-8") as fh:
            return yaml.safe_load(fh), path
    except OSError as e:
        raise ValueError(f"--vehicle {path}: cannot read: {e.strerror}") from None


def bind_controller_params(core: AutopilotCore, registry: ParamRegistry,
                           airframe: AirframeModel) -> ControllerParams:
    """CTL_* parameters that follow and steer `core.controller` (gains and CTL_TYPE, live).
    The core must fly a `Controller` (what `build_autopilot` gives it): the parameters read and
    set its gains."""
    from autopilot.control_params import ControllerParams

    def context() -> tuple[float, SensorInput, Reference] | None:
        sp = core.setpoint
        return None if core.measurement is None or sp is None else (core.t, core.measurement, sp.reference)

    return ControllerParams(registry, airframe, lambda: cast("Controller", core.controller),
                            lambda c: setattr(core, "controller", c), context)


def build_autopilot(vehicle: str | None = None, controller: str = "ftdo",
                    gains: str | dict | None = None, rate_hz: float = 500.0,
                    script: str | list | None = None, speed: float = 0.0,
                    home: tuple[float, float, float] = DEFAULT_HOME,
                    estimator: str | None = "truth",
                    param_defaults: Mapping[str, float] | None = None) -> AutopilotParts:
    """Airframe model, controller, parameter registry, commander, estimator and the loop core.

    `param_defaults` replace parameters' defaults before the estimator is built (an airframe's
    `param set-default`: `coax-sitl` on the `rtk` profile passes `RTK_TUNING`).

    `estimator` (truth | ekf) sets EST_TYPE; None keeps the parameter's value (default ekf, what
    `coax-autopilot` flies). This function's own default is truth: the in-process harnesses,
    benches and one-process flights that call it fly the paper's full state unless they ask for
    the EKF (docs/estimation.md, "Defaults")."""
    from autopilot.commander.commander import Commander
    from autopilot.control import AirframeModel, make_controller
    from autopilot.estimation import (
        EST_NAMES,
        define_estimator_params,
        estimator_index,
        make_estimator,
    )
    from autopilot.estimation.reset_blend import ResetBlender
    from autopilot.geo import GeoOrigin
    from autopilot.params import ParamRegistry
    from autopilot.ulog.profiles import LOG_PARAMS

    d, src = _vehicle_dict(vehicle)
    airframe = AirframeModel.from_dict(d, source=src)
    ctl = make_controller(controller, airframe, gains)
    registry = ParamRegistry()
    commander = Commander(registry, hover_thrust=airframe.mass * airframe.g,
                          origin=GeoOrigin(*home), thrust_max=airframe.thrust_max)
    if isinstance(script, str):
        script = load_script(script)
    fs = FlightScript(list(script)) if script else None
    core = AutopilotCore(commander, ctl, airframe, rate_hz=rate_hz, script=fs, speed=speed)
    cparams = bind_controller_params(core, registry, airframe)
    # defined last: the parameters defined before keep their MAVLink indices
    define_estimator_params(registry)
    registry.define_all(LOG_PARAMS)  # SDLOG_PROFILE (autopilot/ulog/profiles.py)
    for name, value in (param_defaults or {}).items():
        registry.set_default(name, value)
    if estimator is not None:
        registry.set("EST_TYPE", estimator_index(estimator))
    core.estimator = make_estimator(EST_NAMES[int(registry.get("EST_TYPE"))], registry, GeoOrigin(*home))
    if core.estimator.name != "truth":  # truth: the full state is always "aligned" (as before)
        commander.attach_estimator(core.estimator.status)
        blender = core.reset_blender = ResetBlender(core.estimator.status,
                                                    registry.get_float("COM_RST_BLEND_T"))
        # followed live: a stored value (loaded by the MAVLink services after this) applies too
        registry.on_change("COM_RST_BLEND_T", lambda _n, _o, new: setattr(blender, "blend_s", float(new)))
    return AutopilotParts(core, commander, registry, airframe, cparams)


class AutopilotApp:
    """The process: simulator link + loop core + logs + GCS links."""

    def __init__(self, parts: AutopilotParts, link: SimLinkClient, flightlog: FlightLog,
                 gcs: GcsServices | None, duration: float | None = None,
                 speed: float = 0.0, on_row: Callable[[tuple], None] | None = None) -> None:
        self.parts = parts
        self.link = link
        self.flightlog = flightlog
        self.gcs = gcs
        self.duration = duration
        self.speed = speed
        #: called with every tick's row as well as the flight log (as `run_inprocess`'s on_row):
        #: the scenario runner's pilot keeps its rows so, instead of formatting a CSV line per tick
        self.on_row = on_row
        self.stopping = False
        #: (simulated s, wall s) from the first exchange to the last, once run() has returned:
        #: the flight's own real-time factor, without process start-up or log post-processing
        self.flight_time: tuple[float, float] | None = None

    def stop(self, *_: Any) -> None:
        self.stopping = True

    def run(self) -> int:
        core = self.parts.core
        link = self.link
        flog = self.flightlog
        gcs = self.gcs
        perf = time.perf_counter
        receive = link.receive
        send = link.send_controls
        on_measurement = core.on_measurement
        after_tick = core.after_tick
        on_row = self.on_row
        connected = False
        silent_warned = False
        link.announce()
        log.info("autopilot sysid %d: simulator link to udp %s:%d", link.encoder.sysid,
                 *link.sim_addr)
        sim_sock = link.sock

        def behind() -> bool:
            """The simulator's next exchange is already here: the loop has no time to spare for
            a log download's extra pass (GcsServices.service)."""
            return bool(select.select([sim_sock], [], [], 0.0)[0])

        t_now = t_first = w_first = 0.0
        # a paced simulator releases exchanges every period/speed: expect the next one then
        pace = core.period_usec * 1e-6 / self.speed if self.speed > 0 else 0.0
        expect_at = None
        while not self.stopping:
            m = receive(0.5, expect_at)
            if m is None:
                if connected and not silent_warned:
                    log.warning("simulator silent for 0.5 s at t=%.3f s; waiting for it", t_now)
                    silent_warned = True
                if gcs is not None:
                    gcs.service(perf())
                flog.flush()
                continue
            w0 = perf()
            if pace:
                # perf_counter and monotonic are the same clock on Linux; due, not arrival, so
                # a late exchange does not push the next expectation back
                expect_at = (expect_at + pace) if expect_at is not None and w0 - expect_at < pace else w0 + pace
            if not connected:
                log.info("simulator connected at t=%.3f s", m.time_usec * 1e-6)
                connected = True
                w_first, t_first = w0, m.time_usec * 1e-6
            if silent_warned:
                log.info("simulator back at t=%.3f s", m.time_usec * 1e-6)
                silent_warned = False
            u0, u1, u2, u3, armed = on_measurement(m, w0)
            send(m.time_usec, u0, u1, u2, u3, armed)
            row = after_tick(perf())
            if row is not None:
                flog.on_tick(row, armed, w0)
                if on_row is not None:
                    on_row(row)
            t_now = m.time_usec * 1e-6
            if gcs is not None:
                gcs.service(w0, behind)
            if core.quit_requested:
                log.info("script: quit at t=%.3f s", t_now)
                break
            if self.duration is not None and t_now >= self.duration:
                log.info("reached t=%.3f s; stopping", t_now)
                break
        flog.close()
        script = getattr(core, "script", None)
        refused = script.refused if script is not None and core.quit_requested else []
        if connected and t_now > t_first:
            wall = perf() - w_first
            self.flight_time = (t_now - t_first, wall)
            st = core.stats
            log.info("ran %.3f simulated s in %.3f wall s (%.2f× real time); %d ticks, %d missed, "
                     "compute max %.3f ms", t_now - t_first, wall, (t_now - t_first) / wall,
                     st.ticks, st.missed, st.compute_max * 1e3)
        if refused:  # the script could not do what it says: not a success (flightscript.py)
            r = refused[0]
            log.error("script: %d of %d commands refused (first: %s at t=%.3f: %s)", len(refused),
                      len(script.results), r.command, r.t, r.reason)
            return EXIT_REFUSED
        return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="coax-autopilot", description=__doc__.split("\n")[0])
    p.add_argument("--version", action=BuildVersion)  # which build: asked by coax-sitl --version
    add_port_options(p)
    p.add_argument("--sim-host", default=LOCALHOST)
    p.add_argument("--sim-port", type=int, default=None, help="default 4560 + instance")
    p.add_argument("--sim-local-port", type=int, default=0,
                   help="UDP port of the autopilot's end of the simulator link (default 0: any; "
                        "coax-sitl passes the one it gives coax-sim --autopilot-port)")
    p.add_argument("--rate", type=float, default=500.0, help="control rate [Hz] (default 500)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="the simulator's speed factor, for tick lateness (0 = unpaced)")
    p.add_argument("--vehicle", default=None,
                   help="vehicle YAML (default: the packaged autopilot/data/airframe.yaml)")
    p.add_argument("--controller", default="ftdo", help="controller name (default ftdo)")
    p.add_argument("--gains", default=None, help="gains YAML for the controller")
    p.add_argument("--estimator", default=None, choices=("ekf", "truth"),
                   help="state estimator for this run: ekf (the onboard EKF on the IMU, GPS, baro, "
                        "mag) or truth (the simulator's full state); default: EST_TYPE as stored "
                        "in --state-dir, else ekf")
    p.add_argument("--param-default", action="append", default=[], metavar="NAME=VALUE",
                   help="replace a parameter's default (PX4's param set-default in an airframe "
                        "file; a stored value still wins; repeatable). coax-sitl passes RTK_TUNING "
                        "on the rtk sensors (docs/parameters.md)")
    p.add_argument("--script", default=None,
                   help='flight script, e.g. "t=3 arm; t=3.5 takeoff 2; t=11 goto 1 1 2; '
                        't=18 land" or a YAML file (see autopilot.flightscript)')
    p.add_argument("--home", default=format_home(DEFAULT_HOME),
                   help="LAT,LON,ALT of home / the local origin")
    add_log_options(p)
    p.add_argument("--no-logs", action="store_true", help="write no flight logs")
    p.add_argument("--no-gcs", action="store_true", help="open no ground-station links")
    p.add_argument("--mavlink", action="append", default=[], metavar="udp:HOST:PORT",
                   help="extra MAVLink output (repeatable; udpin:HOST:PORT listens instead)")
    p.add_argument("--state-dir", default="./coax-state",
                   help="where parameters and the mission persist (default ./coax-state)")
    p.add_argument("--signing-key", default=None, metavar="FILE",
                   help="MAVLink 2 signing key file (64 hex digits, or a passphrase hashed with "
                        "SHA-256 as MAVProxy does); stored in --state-dir, so it stays on after "
                        "a restart without this option")
    p.add_argument("--signing-trusted", action="append", default=[], metavar="LINK",
                   help="a link on which an unsigned SETUP_SIGNING may set the first key: gcs, "
                        "api or a --mavlink endpoint (repeatable; default none: keys come only "
                        "from --signing-key or a signed SETUP_SIGNING)")
    p.add_argument("--identity", choices=("px4", "generic"), default=None,
                   help="HEARTBEAT autopilot type: px4 (QGC's PX4 plugin: guided actions) or generic; "
                        "sets the parameter MAV_IDENTITY (default: its stored value, px4)")
    p.add_argument("--duration", type=float, default=None, help="exit at this simulated time [s]")
    p.add_argument("--rt-priority", type=int, default=0,
                   help="SCHED_FIFO priority 1..99 for paced runs (needs root/CAP_SYS_NICE; 0 = off)")
    p.add_argument("--cpu", type=int, default=None,
                   help="run on this CPU only, busy-waiting with sched_yield instead of sleeping "
                        "(give coax-sim the same --cpu: lowest jitter in real time)")
    p.add_argument("--spin", type=float, default=None,
                   help="busy-poll the simulator link this long [s] before sleeping "
                        "(default: 0.0003 unpaced; 0 paced, sleeping until the datagram wakes "
                        "it; a paced run given --spin polls around the expected arrival only)")
    p.add_argument("--log-level", default="INFO")
    return p


def _spin_s(spin: float | None, shared_core: bool, paced: bool = False) -> float:
    """How long the simulator link busy-polls before sleeping: 0.3 ms unpaced (the reply comes
    within ~100 µs); sharing a core with the simulator (`--cpu`), up to 0.5 s (the receive
    timeout), handing the core over with sched_yield meanwhile (`simlink.realtime.pin_to_cpu`
    says why); paced on cores of its own, 0: the datagram wakes it. A paced poll around each
    expected arrival was 0.3 ms of every 2 ms period, 15 % of a core per vehicle, the largest
    share of the autopilot's CPU (docs/benchmarks.md, "Ten vehicles at real time")."""
    if spin is not None:
        return spin
    if shared_core:
        return 0.5
    return 0.0 if paced else 0.0003


def parse_param_defaults(items: list[str]) -> dict[str, float]:
    """``NAME=VALUE`` items of --param-default (ValueError: one line naming the bad one)."""
    out: dict[str, float] = {}
    for item in items:
        name, sep, raw = item.partition("=")
        try:
            if not sep or not name:
                raise ValueError
            out[name.strip().upper()] = float(raw)
        except ValueError:
            raise ValueError(f"--param-default {item!r}: expected NAME=VALUE (a number)") from None
    return out


def start_estimator(args: argparse.Namespace, sysid: int) -> str:
    """`--estimator`, else the EST_TYPE stored by an earlier run (PX4 applies its estimator
    selection at the next boot; without ground-station links no store is loaded), else ekf."""
    if args.estimator is not None:
        return cast(str, args.estimator)
    if args.no_gcs:
        return "ekf"
    from autopilot.estimation import EST_NAMES, define_estimator_params
    from autopilot.mavlink.params import stored_value
    from autopilot.mavlink.wiring import param_file_path
    from autopilot.params import ParamError, ParamRegistry

    raw = stored_value(param_file_path(args.state_dir, sysid), "EST_TYPE")
    reg = ParamRegistry()
    define_estimator_params(reg)
    try:  # the parameter's own reading of a stored value (its index or its name)
        return EST_NAMES[int(reg.spec("EST_TYPE").coerce(raw))]
    except ParamError:  # none stored, or not a value EST_TYPE takes
        return "ekf"


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=args.log_level.upper(), stream=sys.stderr,
                        format="%(asctime)s coax-autopilot %(levelname)s %(message)s")
    gcs = None
    try:
        pin_to_cpu(args.cpu, "coax-autopilot")
        ep = endpoints(args.instance, args.gcs_port, args.api_port)
        home = parse_home(args.home)
        if not (math.isfinite(args.speed) and args.speed >= 0):
            raise ValueError(f"--speed must be ≥ 0, got {args.speed}")
        parts = build_autopilot(args.vehicle, args.controller, args.gains, args.rate,
                                args.script, args.speed, home, start_estimator(args, ep.sysid),
                                parse_param_defaults(args.param_default))
        flog = FlightLog(args.log_dir, ep.sysid, enabled=not args.no_logs,
                         csv=args.csv, csv_gzip=args.csv_gz,
                         ulog=flight_topics(parts))
        if not args.no_gcs:
            # the MAVLink services (autopilot.mavlink) on 18570+N / 14580+N (+ --mavlink outputs)
            key = load_key_file(args.signing_key) if args.signing_key else None
            gcs = GcsServices(ep, parts, home, state_dir=args.state_dir, extra=args.mavlink,
                              tap=flog.tap, signing_key=key,
                              signing_trusted=args.signing_trusted, log_dir=args.log_dir,
                              identity=args.identity,
                              sim_addr=(args.sim_host, args.sim_port if args.sim_port is not None
                                        else ep.sim_port))
            gcs.services.text.listeners.append(flog.statustext)
        link = SimLinkClient(args.sim_port if args.sim_port is not None else ep.sim_port,
                             ep.sysid, args.sim_host,
                             spin_s=_spin_s(args.spin, args.cpu is not None, args.speed > 0),
                             spin_yield=args.speed == 0 or args.cpu is not None,
                             local_port=args.sim_local_port)
    except (ValueError, ScriptError, PortError, OSError, LinkError) as e:
        if gcs is not None:
            gcs.close()
        print(f"coax-autopilot: error: {e}", file=sys.stderr)
        return 2
    app = AutopilotApp(parts, link, flog, gcs, args.duration, args.speed)
    signal.signal(signal.SIGTERM, app.stop)
    signal.signal(signal.SIGINT, app.stop)
    set_realtime_priority(args.rt_priority, "coax-autopilot")
    if gcs is not None:
        log.info("GCS link udp :%d -> %s:%d, API link udp :%d -> %s:%d", ep.gcs_local, LOCALHOST,
                 ep.gcs_remote, ep.api_local, LOCALHOST, ep.api_remote)
    try:
        with quiet_gc():
            return app.run()
    finally:
        link.close()
        if gcs is not None:
            gcs.close()


if __name__ == "__main__":
    sys.exit(main())
