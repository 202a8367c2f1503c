"""Parameters ground stations read: the MAVLink identity, and what QGroundControl's PX4 plugin
reads on connect and in its setup and battery pages (docs/mavlink.md#identity).

Why the fixed ones exist: with the PX4 identity QGC asks for these by name, and a name the
vehicle does not have is reported to the user in a "parameters are missing" message. Each is
answered with the one value that is true of this vehicle, and fixed (min = max, or a single enum
choice): a PARAM_SET to any other value is refused with a STATUSTEXT rather than accepted and
ignored. The parameters that act (battery, link loss, Return; the sticks' COM_RC_IN_MODE,
COM_RC_LOSS_T, NAV_RCL_ACT: commander/manual_input.py) are the vehicle's own (docs/safety.md).
"""

from __future__ import annotations

from autopilot.params import Param, param

IDENTITY_GENERIC, IDENTITY_PX4 = 0, 1
IDENTITY_NAMES = {IDENTITY_GENERIC: "generic", IDENTITY_PX4: "px4"}


def _fixed(name: str, value: float, unit: str, description: str) -> Param:
    return param(name, float, value, value, value, unit, f"Fixed, read by QGC's PX4 plugin: {description}")


GCS_PARAMS: tuple[Param, ...] = (
    param("MAV_IDENTITY", "enum", IDENTITY_PX4, unit="",
          description="HEARTBEAT autopilot: px4 (MAV_AUTOPILOT_PX4, QGC's PX4 plugin with guided actions) "
                      "or generic (MAV_AUTOPILOT_GENERIC); ground stations read it when they connect",
          choices=IDENTITY_NAMES),
    # QGC's setup pages count these as "configured" when non-zero (no setup page applies here)
    _fixed("SYS_AUTOSTART", 4001, "", "an airframe number so the airframe counts as set up "
           "(4001, PX4's generic multicopter: PX4 has no coaxial airframe)"),
    _fixed("CAL_ACC0_ID", 1310988, "", "accelerometer id (the simulated IMU needs no calibration)"),
    _fixed("CAL_GYRO0_ID", 1310988, "", "gyroscope id (the simulated IMU needs no calibration)"),
    _fixed("CAL_MAG0_ID", 197388, "", "magnetometer id (the heading is measured, no calibration)"),
    # safety and battery pages
    _fixed("COM_LOW_BAT_ACT", 3, "", "3 = Return, then land: the battery rows' actions are "
           "BAT_LOW_ACT and BAT_CRIT_ACT"),
    _fixed("BAT_EMERGEN_THR", 0.05, "", "emergency level; the critical row (BAT_CRIT_THR) already lands"),
    _fixed("RTL_DESCEND_ALT", 5.0, "m", "Return loiter height; the delay is flown at the return "
           "height (RTL_RETURN_ALT)"),
)
