"""How long after `coax-sitl` starts a ground station may arm (the estimator's alignment).

Starts `coax-sitl` (its defaults: the EKF on the `rtk` sensors, unless other options are given
after `--`), listens on its GCS port as QGroundControl would, and reports for each run:

- the simulated time (from ATTITUDE.time_boot_ms) and the wall time since the launcher started
  when SYS_STATUS first shows the pre-arm bit healthy;
- the same for the first LOCAL_POSITION_NED and HOME_POSITION (sent once the estimate is valid);
- whether an arming command sent right then is accepted (it is disarmed again at once).

    python bench/arming_time.py --runs 3
    python bench/arming_time.py --runs 1 -- --estimator truth --sensors ideal
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass

from pymavlink import mavutil

from simlink.ports import endpoints

M = mavutil.mavlink


@dataclass
class Run:
    connected_wall: float = math.nan  # first HEARTBEAT [s after launch]
    prearm_sim: float = math.nan
    prearm_wall: float = math.nan
    local_sim: float = math.nan
    home_sim: float = math.nan
    arm_accepted: bool = False


def one_run(instance: int, extra: list[str], timeout: float = 60.0) -> Run:
    ep = endpoints(instance)
    r = Run()
    with tempfile.TemporaryDirectory() as tmp:
        conn = mavutil.mavlink_connection(f"udpin:0.0.0.0:{ep.gcs_remote}", source_system=255,
                                          source_component=190)
        w0 = time.monotonic()
        p = subprocess.Popen([sys.executable, "-m", "sitl_tools.sitl", "--instance", str(instance),
                              "--log-dir", os.path.join(tmp, "logs"), "--state-dir",
                              os.path.join(tmp, "state"), "--log-level", "WARNING", *extra],
                             cwd=tmp, stdout=subprocess.DEVNULL)
        sim_t = 0.0
        try:
            while time.monotonic() - w0 < timeout:
                m = conn.recv_match(blocking=True, timeout=0.2)
                if m is None or m.get_srcSystem() != ep.sysid:
                    continue
                t = m.get_type()
                if t == "HEARTBEAT" and math.isnan(r.connected_wall):
                    r.connected_wall = time.monotonic() - w0
                    conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                elif t == "ATTITUDE":
                    sim_t = m.time_boot_ms * 1e-3
                elif t == "LOCAL_POSITION_NED" and math.isnan(r.local_sim):
                    r.local_sim = m.time_boot_ms * 1e-3
                elif t == "HOME_POSITION" and math.isnan(r.home_sim):
                    r.home_sim = sim_t
                elif t == "SYS_STATUS" and math.isnan(r.prearm_sim) \
                        and m.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK:
                    r.prearm_sim, r.prearm_wall = sim_t, time.monotonic() - w0
                    conn.mav.command_long_send(ep.sysid, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                               1, 0, 0, 0, 0, 0, 0)
                elif t == "COMMAND_ACK" and m.command == M.MAV_CMD_COMPONENT_ARM_DISARM \
                        and not r.arm_accepted:
                    r.arm_accepted = m.result == M.MAV_RESULT_ACCEPTED
                    conn.mav.command_long_send(ep.sysid, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                               0, 0, 0, 0, 0, 0, 0)
                    if not math.isnan(r.home_sim):
                        break
                if r.arm_accepted and not math.isnan(r.home_sim) and not math.isnan(r.local_sim):
                    break
        finally:
            p.terminate()
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
            conn.close()
    return r


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    extra: list[str] = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--instance", type=int, default=9)
    a = ap.parse_args(argv)
    print(f"coax-sitl {' '.join(extra) or '(defaults)'}")
    print("run | heartbeat [s wall] | pre-arm ok [s sim] | [s wall] | first LOCAL_POSITION_NED [s sim] "
          "| first HOME_POSITION [s sim] | arm accepted")
    for k in range(a.runs):
        r = one_run(a.instance, extra)
        print(f"{k + 1} | {r.connected_wall:.2f} | {r.prearm_sim:.2f} | {r.prearm_wall:.2f} | "
              f"{r.local_sim:.2f} | {r.home_sim:.2f} | {r.arm_accepted}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
