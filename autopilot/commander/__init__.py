"""Commander: flight modes, arming, take-off/landing, Return, missions, offboard, failsafes.

`Commander` (commander.py) is the command interface over `CommanderCore` (core.py: the tick)
and its parts, each owning its fields: `GroundPhases` (ground.py), `FailsafeSupervisor`
(failsafe_supervisor.py), one `Mode` object per flight mode (mode_registry.py), the arming
checks (arming.py), home and the speed settings (settings.py); the PX4-compatible mode
identities of the link contract (`simlink.modes`, named in `modes.py`). docs/architecture.md
"Commander and guidance".

The internal command interface the MAVLink services call is the public methods of `Commander`.

Lean on purpose: importing the package (or `autopilot.commander.modes`) loads no part of the
commander; each name below is imported from its module on first use (PEP 562), so
``from autopilot.commander import Commander`` still works and a tool that needs only the mode
ids pays for nothing else.
"""

from __future__ import annotations

import importlib
from typing import Any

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

__all__ = sorted(_HOME)


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{home}", __name__), name)
    globals()[name] = value  # once: later lookups do not come here
    return value
