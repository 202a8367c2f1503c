"""Commander: flight modes, arming, take-off/landing, Return, missions, offboard (`commander.py`
over its parts), with the PX4-compatible mode identities of the link contract (`simlink.modes`,
named in `modes.py`).

The internal command interface the MAVLink services call is the public methods of `Commander`.

Lean on purpose: importing the package (or `autopilot.commander.modes`) loads no part of the
commander; each name below is imported from its module on first use (PEP 562), so
``from autopilot.commander import Commander`` still works and a tool that needs only the mode
ids pays for nothing else.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: public name → the module of this package that defines it
_HOME = {
    "Commander": "commander",
    "LandDetector": "land_detector", "LandDetectorConfig": "land_detector",
    "MissionCheck": "mission", "MissionItem": "mission", "MissionPlan": "mission",
    "validate_mission": "mission",
    "MODE_IDS": "modes", "FlightMode": "modes", "LandedState": "modes", "ModeId": "modes",
    "custom_mode": "modes", "mode_from_custom": "modes", "mode_from_name": "modes",
    "mode_from_px4": "modes", "mode_from_standard": "modes",
    "COMMANDER_PARAMS": "parameters", "define_commander_params": "parameters",
    "CommanderStatus": "types", "CommandResult": "types", "Event": "types", "Setpoint": "types",
}

__all__ = [
    "COMMANDER_PARAMS",
    "CommandResult",
    "Commander",
    "CommanderStatus",
    "Event",
    "FlightMode",
    "LandDetector",
    "LandDetectorConfig",
    "LandedState",
    "MODE_IDS",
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

if TYPE_CHECKING:  # what static tools see; at run time `__getattr__` below imports on demand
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


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{home}", __name__), name)
    globals()[name] = value  # once: later lookups do not come here
    return value
