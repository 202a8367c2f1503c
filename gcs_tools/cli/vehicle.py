"""Single vehicle commands: arm, disarm, takeoff, land, rtl, hold, mode, goto."""

from __future__ import annotations

import math
import sys
import time

from gcs_tools.cli.common import CliError, fmt3, open_client
from gcs_tools.cli.limits import check_altitude
from gcs_tools.cli.waits import fresh_heartbeat, stalled, watch
from gcs_tools.client import M as MAV
from gcs_tools.client import mode_id
from simlink.geo import GeoOrigin

#: how long arm / takeoff wait for the vehicle's pre-arm checks before sending anyway [s]
READY_TIMEOUT_S = 30.0
#: the modes a take-off passes through (Takeoff, then Hold at the altitude)
TAKEOFF_MODES = frozenset({"Takeoff", "Hold"})


def wait_ready(c) -> None:
    """Before an arming command: wait for SYS_STATUS's pre-arm bit (the estimator aligning after
    a start), saying so once on stderr."""
    c.wait_ready_to_arm(READY_TIMEOUT_S, lambda: print(
        "waiting for the vehicle to be ready to arm (pre-arm checks: the estimator aligns after a "
        "start)", file=sys.stderr, flush=True))


def cmd_arm(a) -> int:
    with open_client(a) as c:
        if not a.force:
            wait_ready(c)
        c.arm(a.force)
        c.wait_until(lambda tm: tm.armed, 5.0, "the heartbeat to show armed")
        print("armed")
    return 0


def cmd_disarm(a) -> int:
    with open_client(a) as c:
        c.disarm(a.force)
        c.wait_until(lambda tm: not tm.armed, 5.0, "the heartbeat to show disarmed")
        print("disarmed")
    return 0


def arm_for_takeoff(c) -> None:
    """As QGroundControl's take-off on a disarmed vehicle: wait for the pre-arm checks (saying
    so), arm, see it armed. NAV_TAKEOFF alone is PX4's mode switch: a disarmed vehicle would sit
    in Takeoff mode on the ground."""
    c.pump(0.3)
    if c.tm.armed:
        return
    wait_ready(c)
    c.arm()
    c.wait_until(lambda tm: tm.armed, 5.0, "the heartbeat to show armed")
    print("armed")


def cmd_takeoff(a) -> int:
    if a.alt is not None and not (math.isfinite(a.alt) and 0 < a.alt):
        raise CliError(f"take-off altitude must be > 0 m above home, got {a.alt}")
    with open_client(a) as c:
        if a.alt is not None:
            check_altitude(c, a.alt, "take-off altitude")  # the vehicle's limit
        arm_for_takeoff(c)
        since = time.monotonic()
        c.takeoff(a.alt)
        print(f"taking off to {a.alt:g} m" if a.alt else "taking off (default altitude)")
        if a.wait:
            fresh_heartbeat(c, time.monotonic())
            watch(c, lambda tm: tm.landed_state == MAV.MAV_LANDED_STATE_IN_AIR and tm.mode == "Hold",
                  a.wait_timeout, "take-off", since, TAKEOFF_MODES)
            print(f"airborne at {c.tm.alt_rel:.2f} m, holding")
    return 0


def cmd_land(a) -> int:
    with open_client(a) as c:
        since = time.monotonic()
        c.land()
        print("landing")
        if a.wait:
            fresh_heartbeat(c, time.monotonic())
            # done = disarmed (the vehicle disarms COM_DISARM_LAND after touchdown); leaving
            # Land while still armed (a pilot's mode, a failsafe) ends the wait at once
            watch(c, lambda tm: not tm.armed, a.wait_timeout, "landing", since,
                  frozenset({"Land"}), armed=False)
            c.wait_until(lambda tm: tm.landed_state == MAV.MAV_LANDED_STATE_ON_GROUND, 3.0,
                         "the landed state to show on the ground")
            print("landed and disarmed")
    return 0


def cmd_rtl(a) -> int:
    with open_client(a) as c:
        c.rtl()
        print("returning to launch")
    return 0


def cmd_hold(a) -> int:
    with open_client(a) as c:
        c.hold()
        print("holding")
    return 0


def cmd_mode(a) -> int:
    mode = mode_id(a.name)  # unknown name: error before connecting
    with open_client(a) as c:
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
    with open_client(a) as c:
        if a.alt is not None:
            check_altitude(c, a.alt, "--alt")  # the vehicle's limit
        c.pump(0.3)
        if not c.tm.armed:
            raise CliError("goto: the vehicle is disarmed (nothing would fly); take off first: "
                           "coax-gcs takeoff ALT")
        if not math.isfinite(c.tm.alt_rel):
            c.pump(0.5)
        since = time.monotonic()
        if local:
            n, e = a.north or 0.0, a.east or 0.0
            alt = a.alt if a.alt is not None else c.tm.alt_rel
            c.goto_local(n, e, alt, yaw)
            print(f"going to {n:g} m north, {e:g} m east, {alt:g} m above home")
        else:
            home = c.home_or_fail()
            n, e, _ = GeoOrigin(*home).to_local_ned(a.lat, a.lon, home[2])
            alt = a.alt if a.alt is not None else c.tm.alt_rel
            c.goto_global(a.lat, a.lon, a.alt, yaw)
            print(f"going to {a.lat:.7f}, {a.lon:.7f}"
                  + (f", {a.alt:g} m above home" if a.alt is not None else ""))
        if a.wait:
            h = c.tm.home_local_ned or (0.0, 0.0, 0.0)
            tgt = (h[0] + n, h[1] + e, h[2] - alt)
            fresh_heartbeat(c, time.monotonic())
            watch(c, lambda tm: math.dist(tm.pos_ned, tgt) < a.radius
                  and math.hypot(*tm.vel_ned) < 0.2, a.wait_timeout, "goto", since,
                  frozenset({c.tm.mode}),
                  abort=stalled(lambda tm: math.dist(tm.pos_ned, tgt), max(a.radius, 0.5)))
            print(f"arrived: {fmt3(c.tm.pos_ned, ' m')} NED")
    return 0
