"""Waiting on the vehicle without hanging: `--wait` returns at once, non-zero with the reason,
when the vehicle disarms, changes mode or refuses, instead of waiting out its timeout."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from gcs_tools.cli.common import CliError
from gcs_tools.client import M, Telemetry, VehicleClient

#: how long a fresh HEARTBEAT (sent after our command took effect) may take [s]: the vehicle
#: sends one at once on a mode or arming change and one a second anyway, but one may be lost
FRESH_HEARTBEAT_S = 3.0


def fresh_heartbeat(c: VehicleClient, after: float, timeout: float = FRESH_HEARTBEAT_S) -> None:
    """Pump until a HEARTBEAT newer than wall time `after` arrived (or `timeout`), so what
    `watch` judges is the vehicle's state after the command, not before it."""
    end = time.monotonic() + timeout
    while not c.tm.heartbeat_t > after and time.monotonic() < end:
        c.pump(0.05)


def _why(c: VehicleClient, since: float) -> str:
    lines = c.recent_text(since, M.MAV_SEVERITY_WARNING)
    if not lines:
        c.pump(0.3)  # the STATUSTEXT saying why may trail the HEARTBEAT
        lines = c.recent_text(since, M.MAV_SEVERITY_WARNING)
    return f" ({lines[-1]})" if lines else ""


#: a goto whose vehicle rests this long [s, vehicle time: a slow SITL is not a stall] short of
#: its target was taken over (a Position mode command holds it where it is: the mode does not
#: change)
STALL_S = 3.0


def stalled(target_dist: Callable[[Telemetry], float], radius: float,
            rest_mps: float = 0.2) -> Callable[[Telemetry], str | None]:
    """An `abort` for `watch`: the vehicle at rest for STALL_S, more than `radius` from the target."""
    box = {"since": math.inf}

    def check(tm: Telemetry) -> str | None:
        now = tm.time_boot_s if math.isfinite(tm.time_boot_s) else time.monotonic()
        d = target_dist(tm)
        if not (math.hypot(*tm.vel_ned) < rest_mps and d > radius):
            box["since"] = math.inf
            return None
        box["since"] = min(box["since"], now)
        if now - box["since"] < STALL_S:
            return None
        return f"the vehicle stopped {d:.2f} m from the target (another command took over?)"

    return check


def watch(c: VehicleClient, done: Callable[[Telemetry], bool], timeout: float, what: str,
          since: float, modes: frozenset[str] | None = None, armed: bool = True,
          abort: Callable[[Telemetry], str | None] | None = None) -> None:
    """Wait until `done(telemetry)`; CliError at once if the vehicle disarms (`armed`) or is
    in none of `modes` or `abort` names a reason, with the mode and the vehicle's last warning
    since `since`, and on `timeout` [s]."""
    end = time.monotonic() + timeout
    while True:
        tm = c.tm
        if done(tm):
            return
        why = abort(tm) if abort is not None else None
        if why is not None:
            raise CliError(f"{what}: {why}{_why(c, since)}")
        if armed and not tm.armed:
            raise CliError(f"{what}: the vehicle disarmed{_why(c, since)}")
        if modes is not None and tm.mode not in modes:
            raise CliError(f"{what}: the vehicle switched to {tm.mode}{_why(c, since)}")
        if time.monotonic() > end:
            raise CliError(f"{what}: timed out after {timeout:g} s (mode {tm.mode}, "
                           f"altitude {tm.alt_rel:.2f} m above home)")
        c.pump(0.05)
