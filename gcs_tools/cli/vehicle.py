"""Single vehicle commands: arm, disarm, takeoff, land, rtl, hold, mode, goto."""

from __future__ import annotations

import math
import sys

from gcs_tools.cli.common import CliError, _client, _fmt3
from gcs_tools.cli.limits import check_altitude
from gcs_tools.client import M as MAV
from gcs_tools.client import mode_id

#: how long arm / takeoff wait for the vehicle's pre-arm checks before sending anyway [s]
READY_TIMEOUT_S = 30.0


def wait_ready(c) -> None:
    """Before an arming command: wait for SYS_STATUS's pre-arm bit (the estimator aligning after
    a start), saying so once on stderr."""
    c.wait_ready_to_arm(READY_TIMEOUT_S, lambda: print(
        "waiting for the vehicle to be ready to arm (pre-arm checks: the estimator aligns after a "
        "start)", file=sys.stderr, flush=True))


def cmd_arm(a) -> int:
    with _client(a) as c:
        if not a.force:
            wait_ready(c)
        c.arm(a.force)
        c.wait_until(lambda tm: tm.armed, 5.0, "the heartbeat to show armed")
        print("armed")
    return 0


def cmd_disarm(a) -> int:
    with _client(a) as c:
        c.disarm(a.force)
        c.wait_until(lambda tm: not tm.armed, 5.0, "the heartbeat to show disarmed")
        print("disarmed")
    return 0


def cmd_takeoff(a) -> int:
    if a.alt is not None and not (math.isfinite(a.alt) and 0 < a.alt):
        raise CliError(f"take-off altitude must be > 0 m above home, got {a.alt}")
    with _client(a) as c:
        if a.alt is not None:
            check_altitude(c, a.alt, "take-off altitude")  # the vehicle's limit
        if not c.tm.armed:
            c.pump(0.3)
            wait_ready(c)
        c.takeoff(a.alt)
        print(f"taking off to {a.alt:g} m" if a.alt else "taking off (default altitude)")
        if a.wait:
            c.wait_until(lambda tm: tm.landed_state == MAV.MAV_LANDED_STATE_IN_AIR
                         and tm.mode == "Hold", a.wait_timeout, "the take-off to finish")
            print(f"airborne at {c.tm.alt_rel:.2f} m, holding")
    return 0


def cmd_land(a) -> int:
    with _client(a) as c:
        c.land()
        print("landing")
        if a.wait:
            c.wait_landed(a.wait_timeout)
            print("landed and disarmed")
    return 0


def cmd_rtl(a) -> int:
    with _client(a) as c:
        c.rtl()
        print("returning to launch")
    return 0


def cmd_hold(a) -> int:
    with _client(a) as c:
        c.hold()
        print("holding")
    return 0


def cmd_mode(a) -> int:
    mode = mode_id(a.name)  # unknown name: error before connecting
    with _client(a) as c:
        c.set_mode(mode)
        c.wait_until(lambda tm: tm.mode == mode.value, 5.0, f"the heartbeat to show {mode.value}")
        print(f"mode {mode.value}")
    return 0


def cmd_goto(a) -> int:
    local = a.north is not None or a.east is not None
    glob_ = a.lat is not None or a.lon is not None
    if local == glob_:
        raise CliError("goto needs either --north/--east (metres from home) or --lat/--lon")
    if glob_ and (a.lat is None or a.lon is None):
        raise CliError("goto: give both --lat and --lon")
    if a.alt is not None and not (0 < a.alt):
        raise CliError(f"--alt must be > 0 m above home, got {a.alt}")
    yaw = math.radians(a.yaw) if a.yaw is not None else None
    with _client(a) as c:
        if a.alt is not None:
            check_altitude(c, a.alt, "--alt")  # the vehicle's limit
        if local:
            n, e = a.north or 0.0, a.east or 0.0
            alt = a.alt if a.alt is not None else c.tm.alt_rel
            if not math.isfinite(alt):
                c.pump(0.5)
                alt = c.tm.alt_rel
            c.goto_local(n, e, alt, yaw)
            target_ned = (n, e, -alt)
            print(f"going to {n:g} m north, {e:g} m east, {alt:g} m above home")
        else:
            c.goto_global(a.lat, a.lon, a.alt, yaw)
            target_ned = None
            print(f"going to {a.lat:.7f}, {a.lon:.7f}"
                  + (f", {a.alt:g} m above home" if a.alt is not None else ""))
        if a.wait and target_ned is not None:
            home = c.tm.home_local_ned or (0.0, 0.0, 0.0)
            tgt = (home[0] + target_ned[0], home[1] + target_ned[1], home[2] + target_ned[2])
            c.wait_until(lambda tm: math.dist(tm.pos_ned, tgt) < a.radius
                         and math.hypot(*tm.vel_ned) < 0.2, a.wait_timeout, "the vehicle to arrive")
            print(f"arrived: {_fmt3(c.tm.pos_ned, ' m')} NED")
    return 0
