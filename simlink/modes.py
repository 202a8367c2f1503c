"""Flight modes and their PX4-compatible MAVLink identities: the vehicle and any ground station
must agree on them, so they are part of the contract (the commander and `gcs_tools` import them
from here; a ground station needs no onboard code to name a mode).

MAVSDK decodes `custom_mode` in PX4's layout for any non-ArduPilot autopilot, and QGC/MAVProxy
learn names from AVAILABLE_MODES, so the one table below is what the MAVLink layer encodes
(HEARTBEAT custom_mode = main << 16 | sub << 24) and decodes (DO_SET_MODE param2/param3,
DO_SET_STANDARD_MODE). See docs/mavlink.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from pymavlink.dialects.v20 import common as mavlink


class FlightMode(Enum):
    POSITION = "Position"
    HOLD = "Hold"
    TAKEOFF = "Takeoff"
    LAND = "Land"
    RETURN = "Return"
    MISSION = "Mission"
    OFFBOARD = "Offboard"
    ORBIT = "Orbit"
    ALTITUDE = "Altitude"
    STABILIZED = "Stabilized"
    # PX4's Descend (nav_state 12): a failsafe mode, never selected; on the wire it is Land
    # (PX4 reports AUTO / LAND for it), so it is listed after Land and decodes as Land
    DESCEND = "Descend"


class LandedState(Enum):
    """EXTENDED_SYS_STATE.landed_state values."""

    UNDEFINED = mavlink.MAV_LANDED_STATE_UNDEFINED
    ON_GROUND = mavlink.MAV_LANDED_STATE_ON_GROUND
    IN_AIR = mavlink.MAV_LANDED_STATE_IN_AIR
    TAKEOFF = mavlink.MAV_LANDED_STATE_TAKEOFF
    LANDING = mavlink.MAV_LANDED_STATE_LANDING


# PX4 main modes (px4_custom_mode.h) and AUTO sub modes
PX4_MAIN_MANUAL = 1
PX4_MAIN_ALTCTL = 2
PX4_MAIN_POSCTL = 3
PX4_MAIN_AUTO = 4
PX4_MAIN_ACRO = 5
PX4_MAIN_OFFBOARD = 6
PX4_MAIN_STABILIZED = 7
#: PX4 main modes this vehicle does not fly (yet), by name: a request is refused with the name
PX4_UNFLOWN = {PX4_MAIN_MANUAL: "Manual", PX4_MAIN_ACRO: "Acro"}
PX4_SUB_AUTO_TAKEOFF = 2
PX4_SUB_AUTO_LOITER = 3
PX4_SUB_AUTO_MISSION = 4
PX4_SUB_AUTO_RTL = 5
PX4_SUB_AUTO_LAND = 6
PX4_SUB_POSCTL_ORBIT = 1  # POSCTL sub mode: QGC names it "Orbit"


@dataclass(frozen=True)
class ModeId:
    main: int
    sub: int
    standard: int  # MAV_STANDARD_MODE, 0 = non-standard

    @property
    def custom_mode(self) -> int:
        return (self.main << 16) | (self.sub << 24)


MODE_IDS: dict[FlightMode, ModeId] = {
    FlightMode.POSITION: ModeId(PX4_MAIN_POSCTL, 0, mavlink.MAV_STANDARD_MODE_POSITION_HOLD),
    FlightMode.HOLD: ModeId(PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER, 0),
    FlightMode.TAKEOFF: ModeId(PX4_MAIN_AUTO, PX4_SUB_AUTO_TAKEOFF, mavlink.MAV_STANDARD_MODE_TAKEOFF),
    FlightMode.LAND: ModeId(PX4_MAIN_AUTO, PX4_SUB_AUTO_LAND, mavlink.MAV_STANDARD_MODE_LAND),
    FlightMode.RETURN: ModeId(PX4_MAIN_AUTO, PX4_SUB_AUTO_RTL, mavlink.MAV_STANDARD_MODE_SAFE_RECOVERY),
    FlightMode.MISSION: ModeId(PX4_MAIN_AUTO, PX4_SUB_AUTO_MISSION, mavlink.MAV_STANDARD_MODE_MISSION),
    FlightMode.OFFBOARD: ModeId(PX4_MAIN_OFFBOARD, 0, 0),
    FlightMode.ORBIT: ModeId(PX4_MAIN_POSCTL, PX4_SUB_POSCTL_ORBIT, 0),
    FlightMode.ALTITUDE: ModeId(PX4_MAIN_ALTCTL, 0, mavlink.MAV_STANDARD_MODE_ALTITUDE_HOLD),
    FlightMode.STABILIZED: ModeId(PX4_MAIN_STABILIZED, 0, 0),
    FlightMode.DESCEND: ModeId(PX4_MAIN_AUTO, PX4_SUB_AUTO_LAND, 0),
}
#: the modes a ground station is offered and may ask for (Descend shares Land's custom_mode)
SELECTABLE: tuple[FlightMode, ...] = tuple(m for m in MODE_IDS if m is not FlightMode.DESCEND)


def custom_mode(mode: FlightMode) -> int:
    """HEARTBEAT.custom_mode for `mode` (PX4 layout)."""
    return MODE_IDS[mode].custom_mode


def mode_from_px4(main: int, sub: int = 0) -> FlightMode | None:
    """DO_SET_MODE (param2 main, param3 sub) → FlightMode, or None if not one of ours.

    AUTO and POSCTL read `sub` (PX4 does the same; POSCTL with a sub mode other than Orbit is
    Position); any other main mode ignores it; AUTO with sub 0 is not a mode.
    """
    main, sub = int(main), int(sub)
    for mode, mid in MODE_IDS.items():
        if mid.main == main and (main not in (PX4_MAIN_AUTO, PX4_MAIN_POSCTL) or mid.sub == sub):
            return mode
    if main == PX4_MAIN_POSCTL:
        return FlightMode.POSITION
    return None


def mode_from_custom(value: int) -> FlightMode | None:
    """HEARTBEAT.custom_mode → FlightMode (the inverse of `custom_mode`)."""
    return mode_from_px4((value >> 16) & 0xFF, (value >> 24) & 0xFF)


def mode_from_standard(std: int) -> FlightMode | None:
    """MAV_CMD_DO_SET_STANDARD_MODE param1 → FlightMode."""
    for mode, mid in MODE_IDS.items():
        if mid.standard and mid.standard == int(std):
            return mode
    return None


def mode_from_name(name: str) -> FlightMode | None:
    """Case-insensitive name ("hold", "Return", ...) → FlightMode (CLI convenience; the
    selectable modes only)."""
    for mode in SELECTABLE:
        if mode.value.lower() == name.strip().lower() or mode.name.lower() == name.strip().lower():
            return mode
    return None
