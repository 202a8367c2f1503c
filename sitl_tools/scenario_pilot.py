"""The scenario's pilot: the hook that lets a scenario fly the real autopilot loop.

Why: the paper's experiments start in the air, armed, at ξ(0) = [0, 0, 0.5], and track an
analytic reference (set-point, helix, ...) from t = 0 with a chosen controller and gains. The
commander plans take-offs from the ground and filters streamed setpoints, so a scenario replaces
it with `ScenarioCommander` (`sitl_tools.scenario_commander`), which has the commander's
per-tick interface (`update(t, meas, link_ok, thrust) -> Setpoint`) and nothing else.
Everything below it is the real autopilot path: `AutopilotCore` (fixed-rate loop, ZOH,
normalization), the simulator-link encoders and, with `--processes`, `AutopilotApp` over UDP
lockstep.

`ScenarioMonitor` sits in the loop's script slot (`run_due`, `quit_requested`) and ends the flight
when the *measured* error or tilt says it diverged, so both transports stop at the same tick.

    python -m sitl_tools.scenario_pilot --scenario FILE --instance N --log-dir DIR
is the autopilot process of `coax-sitl run FILE --processes`.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import pickle
import signal
import sys
from typing import Any

from autopilot.app import AutopilotApp
from autopilot.control import AirframeModel, make_controller
from autopilot.flightlog import FlightLog
from autopilot.loop import AutopilotCore
from autopilot.parts import AutopilotParts
from autopilot.sim_client import SimLinkClient
from autopilot.ulog.topics import flight_topics
from simlink.build import BuildVersion
from simlink.ports import endpoints
from simlink.realtime import quiet_gc
from sitl_tools.scenario import Scenario, load_scenario, load_scenario_file
from sitl_tools.scenario_commander import ScenarioCommander, ScenarioMonitor
from vehicle_sim.schema import ConfigError, load_yaml

log = logging.getLogger("coax-scenario-pilot")


#: written by the pilot process into its log directory: the flight's simulated and wall seconds
#: from the first exchange to the last (the real-time factor without the processes' start-up)
FLIGHT_TIME_FILE = "flight_time.json"
#: written by the pilot process into its log directory at the end: every tick's row as the loop
#: made it (a pickled list of tuples), which the runner reads back. A CSV line formatted per tick
#: cost the pilot about as much as the tick itself (docs/benchmarks.md, "The scenario path")
ROWS_FILE = "rows.pickle"


def build_scenario_autopilot(scn: Scenario) -> tuple[AutopilotParts, ScenarioMonitor]:
    """The autopilot core for a scenario: nominal airframe, its controller, the scenario pilot."""
    airframe = AirframeModel.from_dict(scn.vehicle, scn.file)
    ctl = make_controller(scn.controller.name, airframe, scn.controller.gains)
    cmdr = ScenarioCommander(scn.reference)
    mon = ScenarioMonitor(cmdr, scn.metrics.divergence_m, scn.metrics.tilt_limit)
    est = scenario_estimator(scn)
    core = AutopilotCore(cmdr, ctl, airframe, rate_hz=scn.controller.rate_hz, script=mon, speed=0.0,
                         estimator=est)
    if est.name != "truth":
        from autopilot.estimation.reset_blend import ResetBlender
        core.reset_blender = ResetBlender(est.status, float(scn.estimator.params.get("COM_RST_BLEND_T", 3.0)))
    return AutopilotParts(core, cmdr, None, airframe), mon


def scenario_estimator(scn: Scenario) -> Any:
    """The scenario's estimator (`estimator:` key), its EKF2_* overrides applied; the local
    origin is the home both sides are given (simlink.home.DEFAULT_HOME in scenario runs)."""
    from autopilot.estimation import define_estimator_params, make_estimator
    from autopilot.geo import GeoOrigin
    from autopilot.params import ParamRegistry
    from simlink.home import DEFAULT_HOME

    reg = ParamRegistry()
    define_estimator_params(reg)
    for k, v in scn.estimator.params.items():
        reg.set(k, v)
    return make_estimator(scn.estimator.type, reg, GeoOrigin(*DEFAULT_HOME))


def main(argv: list[str] | None = None) -> int:
    """The autopilot process of `coax-sitl run --processes` (no ground-station links)."""
    p = argparse.ArgumentParser(prog="coax-scenario-pilot", description=__doc__.split("\n")[0])
    p.add_argument("--version", action=BuildVersion)  # which build: asked by coax-sitl --version
    p.add_argument("--scenario", required=True)
    p.add_argument("--base-dir", default=None,
                   help="resolve the scenario's relative paths here (default: its directory)")
    p.add_argument("--instance", type=int, default=0)
    p.add_argument("--log-dir", required=True)
    p.add_argument("--log-level", default="WARNING")
    a = p.parse_args(argv)
    logging.basicConfig(level=a.log_level.upper(), stream=sys.stderr,
                        format="%(asctime)s coax-scenario-pilot %(levelname)s %(message)s")
    try:
        if a.base_dir is None:
            scn = load_scenario_file(a.scenario)
        else:
            scn = load_scenario(dict(load_yaml(a.scenario)), a.scenario, a.base_dir)
    except ConfigError as e:
        print(f"coax-scenario-pilot: error: {e}", file=sys.stderr)
        return 2
    ep = endpoints(a.instance)
    parts, _mon = build_scenario_autopilot(scn)
    flog = FlightLog(a.log_dir, ep.sysid, ulog=flight_topics(parts))
    link = SimLinkClient(ep.sim_port, ep.sysid, spin_s=0.0003)
    rows: list[tuple] = []
    app = AutopilotApp(parts, link, flog, None, scn.duration, on_row=rows.append)
    signal.signal(signal.SIGTERM, app.stop)
    try:
        with quiet_gc():
            rc = app.run()
    finally:
        link.close()
    if app.flight_time is not None:  # what `coax-sitl run --processes` reports as its wall time
        with open(os.path.join(a.log_dir, FLIGHT_TIME_FILE), "w", encoding="utf-8") as fh:
            json.dump({"sim_s": app.flight_time[0], "wall_s": app.flight_time[1]}, fh)
    with open(os.path.join(a.log_dir, ROWS_FILE), "wb") as fh:
        pickle.dump(rows, fh, protocol=pickle.HIGHEST_PROTOCOL)
    return rc


if __name__ == "__main__":
    sys.exit(main())
