"""The parts of one autopilot, as the process (`autopilot.app`), the MAVLink services
(`autopilot.mavlink.wiring`) and the one-process runs (`sitl_tools`) hand them around.

Why a module of its own: the services' wiring needs the type and the application builds it;
here neither imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from autopilot.loop import AutopilotCore

if TYPE_CHECKING:
    from autopilot.control import AirframeModel
    from autopilot.control_params import ControllerParams
    from autopilot.params import ParamRegistry
    from autopilot.stages import CommanderStage, ControllerStage


@dataclass(slots=True)
class AutopilotParts:
    """Everything the loop needs, built the same way for a process and for one-process runs."""

    core: AutopilotCore
    commander: CommanderStage  # the Commander; a scenario's pilot in `coax-sitl run`
    registry: ParamRegistry | None  # None: a scenario's run has no parameters
    airframe: AirframeModel
    controller_params: ControllerParams | None = None  # CTL_* live (with a registry)

    @property
    def controller(self) -> ControllerStage:
        """The controller flying now (CTL_TYPE may swap it in flight)."""
        return self.core.controller
