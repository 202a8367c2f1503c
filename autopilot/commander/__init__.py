"""Commander: flight modes, arming, take-off/landing, Return, missions, offboard, failsafes.

`Commander` (commander.py) is the command interface over `CommanderCore` (core.py: the tick)
and its parts, each owning its fields: `GroundPhases` (ground.py), `FailsafeSupervisor`
(failsafe_supervisor.py), one `Mode` object per flight mode (mode_registry.py), the arming
checks (arming.py), home and the speed settings (settings.py); PX4-compatible mode identities
in `modes.py`. docs/architecture.md "Commander and guidance".

The internal command interface the MAVLink services call is the public methods of `Commander`.
"""

from .commander import Commander
from .land_detector import LandDetector, LandDetectorConfig
from .mission import MissionCheck, MissionItem, MissionPlan, validate_mission
from .modes import (
    MODE_IDS,
    FlightMode,
    LandedState,
    ModeId,
    custom_mode,
    mode_from_custom,
    mode_from_name,
    mode_from_px4,
    mode_from_standard,
)
from .parameters import COMMANDER_PARAMS, define_commander_params
from .types import CommanderStatus, CommandResult, Event, Setpoint

__all__ = [
    "COMMANDER_PARAMS",
    "MODE_IDS",
    "CommandResult",
    "Commander",
    "CommanderStatus",
    "Event",
    "FlightMode",
    "LandDetector",
    "LandDetectorConfig",
    "LandedState",
    "MissionCheck",
    "MissionItem",
    "MissionPlan",
    "ModeId",
    "Setpoint",
    "custom_mode",
    "define_commander_params",
    "mode_from_custom",
    "mode_from_name",
    "mode_from_px4",
    "mode_from_standard",
    "validate_mission",
]
