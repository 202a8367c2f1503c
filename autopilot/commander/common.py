"""Small things every part of the commander uses: the vector alias, the STATUSTEXT severities,
the geofence check period, the finite checks of a measurement, and whether the controller
has an attitude path (the modes that fly one: Stabilized, Offboard attitude, Descend).

Frames: everything is internal NWU (x north, y west, z up), yaw ψ counter-clockwise from north
seen from above; the MAVLink layer converts NED and compass headings at its boundary.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from autopilot.control.registry import CONTROLLER_NAMES, attitude_capable
from autopilot.params import ParamRegistry
from autopilot.sensors import SensorInput

Vec3 = tuple[float, float, float]
M = mavlink
SEV_INFO, SEV_WARN, SEV_CRIT = M.MAV_SEVERITY_INFO, M.MAV_SEVERITY_WARNING, M.MAV_SEVERITY_CRITICAL
SEV_EMERG = M.MAV_SEVERITY_EMERGENCY
FENCE_PERIOD = 0.05  # [s] of simulated time between geofence checks of the vehicle position


def finite3(v: tuple[float, ...]) -> bool:
    fin = math.isfinite
    return fin(v[0]) and fin(v[1]) and fin(v[2])


def meas_finite(m: SensorInput) -> bool:
    """pos, vel, euler and rates all finite: one sum per tick instead of four `finite3`.

    A finite sum means every term is finite (an inf or NaN term never sums back to a finite
    value); a non-finite sum (NaN/inf, or a finite overflow) falls back to the exact check.
    """
    p, v, e, r = m.pos, m.vel, m.euler, m.rates
    s = (p[0] + p[1] + p[2] + v[0] + v[1] + v[2] + e[0] + e[1] + e[2] + r[0] + r[1] + r[2])
    if s - s == 0.0:
        return True
    return finite3(p) and finite3(v) and finite3(e) and finite3(r)


def no_attitude_path(params: ParamRegistry) -> str | None:
    """Why the controller flying now (CTL_TYPE) cannot fly an attitude target, or None (also
    None without CTL_TYPE: a commander without the controller's parameters, in tests)."""
    if "CTL_TYPE" not in params:
        return None
    i = int(params.get("CTL_TYPE"))
    name = CONTROLLER_NAMES[i] if 0 <= i < len(CONTROLLER_NAMES) else str(i)
    return None if attitude_capable(name) else f"the controller {name!r} has no attitude path"
