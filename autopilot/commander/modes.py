"""The commander's flight modes: the PX4-compatible identities are the link contract's
(`simlink.modes`, shared with any ground station); the commander names them from here."""

from __future__ import annotations

from simlink.modes import (
    MODE_IDS,
    PX4_MAIN_ALTCTL,
    PX4_MAIN_AUTO,
    PX4_MAIN_OFFBOARD,
    PX4_MAIN_POSCTL,
    PX4_MAIN_STABILIZED,
    PX4_SUB_AUTO_LAND,
    PX4_SUB_AUTO_LOITER,
    PX4_SUB_AUTO_MISSION,
    PX4_SUB_AUTO_RTL,
    PX4_SUB_AUTO_TAKEOFF,
    PX4_SUB_POSCTL_ORBIT,
    PX4_UNFLOWN,
    FlightMode,
    LandedState,
    ModeId,
    custom_mode,
    mode_from_custom,
    mode_from_name,
    mode_from_px4,
    mode_from_standard,
)

__all__ = [
    "MODE_IDS",
    "PX4_MAIN_ALTCTL",
    "PX4_MAIN_AUTO",
    "PX4_MAIN_OFFBOARD",
    "PX4_MAIN_POSCTL",
    "PX4_MAIN_STABILIZED",
    "PX4_SUB_AUTO_LAND",
    "PX4_SUB_AUTO_LOITER",
    "PX4_SUB_AUTO_MISSION",
    "PX4_SUB_AUTO_RTL",
    "PX4_SUB_AUTO_TAKEOFF",
    "PX4_SUB_POSCTL_ORBIT",
    "PX4_UNFLOWN",
    "FlightMode",
    "LandedState",
    "ModeId",
    "custom_mode",
    "mode_from_custom",
    "mode_from_name",
    "mode_from_px4",
    "mode_from_standard",
]
