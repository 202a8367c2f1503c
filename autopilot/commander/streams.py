"""What a ground station streams at the vehicle: offboard setpoints (position-level and
attitude-level) and sticks. Each is checked here, then handed to the object that flies it
(`OffboardMode`, `ManualInputs`); a refusal changes nothing.

Why apart from `Commander`: these are the high-rate inputs (tens of messages a second), with
checks of their own (the geofence, the controller's attitude path, the sticks' range), while
`Commander` is the command facade; it delegates to this object.
"""

from __future__ import annotations

from autopilot.guidance import OffboardTarget
from autopilot.params import ParamRegistry

from .common import Vec3, no_attitude_path
from .core import CommanderCore
from .manual_input import from_manual_control
from .modes import FlightMode
from .types import CommandResult


class StreamedInputs:
    """See the module docstring."""

    def __init__(self, core: CommanderCore, params: ParamRegistry) -> None:
        self._core = core
        self._params = params

    def manual_control(self, t: float, x: float, y: float, z: float, r: float) -> CommandResult:
        """MANUAL_CONTROL's axes at `t` (manual_input.py); refused, nothing changed, if out of range."""
        inp = from_manual_control(x, y, z, r, t)
        why = inp if isinstance(inp, str) else self._core.manual.accept(inp)
        return CommandResult.ok() if why is None else CommandResult.denied(f"manual control ignored: {why}")

    def offboard_setpoint(self, t: float, pos: Vec3 | None, vel: Vec3 | None, acc: Vec3 | None,
                          yaw: float | None, yaw_rate: float | None) -> CommandResult:
        """A position-level setpoint (internal NWU frame, yaw CCW; None = masked out), arrived at
        `t`: refused outside the geofence."""
        try:
            target = OffboardTarget(pos, vel, acc, yaw, yaw_rate)
        except ValueError as e:
            return CommandResult.denied(f"offboard setpoint refused: {e}")
        c = self._core
        if pos is not None:
            why = c.target_violation(*pos)
            if why is not None:
                return CommandResult.denied(f"offboard setpoint refused: outside the geofence: {why}")
        c.modes.offboard.accept(t, target, c.mode == FlightMode.OFFBOARD)
        return CommandResult.ok()

    def offboard_attitude_setpoint(self, t: float, euler: Vec3 | None, rates: Vec3 | None,
                                   thrust: float | None) -> CommandResult:
        """SET_ATTITUDE_TARGET's setpoint, for the inner loop (`OffboardMode.accept_attitude`)."""
        c = self._core
        why = no_attitude_path(self._params) or c.modes.offboard.accept_attitude(
            t, euler, rates, thrust, c.mode == FlightMode.OFFBOARD)
        return CommandResult.ok() if why is None else CommandResult.denied(f"offboard attitude refused: {why}")
