"""Flight-mode identities on the wire, built on the commander's one table (commander/modes.py).

Why here: the HEARTBEAT base_mode flags, CURRENT_MODE's standard mode, the AVAILABLE_MODES list
and the decoding of DO_SET_MODE / SET_MODE / DO_SET_STANDARD_MODE are MAVLink encoding, not
commander logic. DO_SET_MODE is read both ways clients send it: MAVSDK and QGC send param2 =
main mode, param3 = sub mode; pymavlink/MAVProxy with a custom mode map send param2 = the whole
custom_mode number (exact in float32, as every PX4 custom_mode is main·2¹⁶ + sub·2²⁴).
"""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import development as mavlink

from autopilot.commander.modes import (
    MODE_IDS,
    PX4_MAIN_ALTCTL,
    PX4_MAIN_AUTO,
    PX4_MAIN_OFFBOARD,
    PX4_MAIN_POSCTL,
    PX4_MAIN_STABILIZED,
    PX4_UNFLOWN,
    FlightMode,
    custom_mode,
    mode_from_custom,
    mode_from_px4,
    mode_from_standard,
)

M = mavlink


@dataclass(frozen=True, slots=True)
class ModeEntry:
    mode: FlightMode
    custom_mode: int
    standard: int
    name: str
    properties: int


class ModeTable:
    """Encode/decode flight modes for HEARTBEAT, CURRENT_MODE, AVAILABLE_MODES, DO_SET_MODE."""

    def __init__(self) -> None:
        self.entries = [
            ModeEntry(
                mode,
                mid.custom_mode,
                mid.standard,
                mode.value,
                # Takeoff and Orbit are entered through NAV_TAKEOFF / DO_ORBIT, not from a menu.
                M.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE
                if mode in (FlightMode.TAKEOFF, FlightMode.ORBIT) else 0,
            )
            for mode, mid in MODE_IDS.items()
            if mode is not FlightMode.DESCEND  # (Land's custom_mode, as PX4: not offered)
        ]
        self._by_custom = {e.custom_mode: e for e in self.entries}

    def custom_mode(self, mode: FlightMode) -> int:
        return custom_mode(mode)

    def standard_of(self, value: int) -> int:
        e = self._by_custom.get(value)
        return e.standard if e is not None else M.MAV_STANDARD_MODE_NON_STANDARD

    def base_mode_flags(self, value: int) -> int:
        """base_mode bits besides CUSTOM_MODE_ENABLED and SAFETY_ARMED, as PX4 sets them."""
        main = (value >> 16) & 0xFF
        flags = M.MAV_MODE_FLAG_STABILIZE_ENABLED
        if main == PX4_MAIN_AUTO:
            flags |= M.MAV_MODE_FLAG_AUTO_ENABLED | M.MAV_MODE_FLAG_GUIDED_ENABLED
        elif main == PX4_MAIN_OFFBOARD:
            flags |= M.MAV_MODE_FLAG_GUIDED_ENABLED
        elif main == PX4_MAIN_POSCTL and (value >> 24) & 0xFF == 0:  # Position (not Orbit)
            flags |= M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | M.MAV_MODE_FLAG_GUIDED_ENABLED
        elif main in (PX4_MAIN_ALTCTL, PX4_MAIN_STABILIZED):
            flags |= M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        return flags

    def is_mission(self, value: int) -> bool:
        return mode_from_custom(value) is FlightMode.MISSION

    def from_set_mode(self, p2: float, p3: float) -> FlightMode | None:
        """DO_SET_MODE param2/param3 (or SET_MODE custom_mode in p2) → FlightMode."""
        if p2 != p2 or p2 < 0:  # NaN / negative
            return None
        if p2 >= 65536:  # a whole custom_mode number
            return mode_from_custom(int(p2))
        sub = 0 if p3 != p3 else int(p3)
        return mode_from_px4(int(p2), sub)

    def unflown_name(self, p2: float) -> str | None:
        """DO_SET_MODE param2 (a main mode, or a whole custom_mode) naming one of PX4's modes
        this vehicle does not fly (Manual, Acro) → its name, else None."""
        if p2 != p2 or p2 < 0:
            return None
        main = (int(p2) >> 16) & 0xFF if p2 >= 65536 else int(p2)
        return PX4_UNFLOWN.get(main)

    def from_standard(self, std: float) -> FlightMode | None:
        if std != std:
            return None
        return mode_from_standard(int(std))

    def available_modes(self) -> list:
        """AVAILABLE_MODES messages, mode_index 1..N (the message's own indexing)."""
        n = len(self.entries)
        return [
            M.MAVLink_available_modes_message(
                n, i + 1, e.standard, e.custom_mode, e.properties, e.name.encode("ascii")
            )
            for i, e in enumerate(self.entries)
        ]

    def mavproxy_map(self) -> dict[str, dict[str, str]]:
        """The pymavlink custom_mode_map.json content for MAV_TYPE_COAXIAL."""
        return {
            str(M.MAV_TYPE_COAXIAL): {
                str(e.custom_mode): e.name.upper() for e in self.entries
            }
        }
