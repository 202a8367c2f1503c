"""The mode registry: one object per flight mode, looked up by its id.

Adding a mode means writing a
`Mode` subclass (mode_base.py) and adding it to `ModeSet.__init__`'s table; nothing else holds
a mode's state. The typed attributes are for the commander's few mode-specific commands
(go-to, orbit, mission, offboard, the blind descent); everything else goes through `get`.
"""

from __future__ import annotations

from .descend_mode import DescendMode
from .flight_modes import HoldMode, LandMode, OrbitMode, PositionMode, ReturnMode, TakeoffMode
from .manual_modes import AltitudeMode
from .mission_mode import MissionMode
from .mode_base import Mode, ModeHost
from .modes import FlightMode
from .offboard_mode import OffboardMode
from .stabilized_mode import StabilizedMode


class ModeSet:
    """The flight modes of one commander (see the module docstring)."""

    def __init__(self, host: ModeHost, hover_thrust: float, thrust_max: float) -> None:
        self.hold = HoldMode(host)
        self.position = PositionMode(host)
        self.takeoff = TakeoffMode(host)
        self.land = LandMode(host, hover_thrust)
        self.rtl = ReturnMode(host)
        self.orbit = OrbitMode(host)
        self.mission = MissionMode(host)
        self.offboard = OffboardMode(host, hover_thrust)
        self.altitude = AltitudeMode(host)
        self.stabilized = StabilizedMode(host, hover_thrust, thrust_max)
        self.descend = DescendMode(host, hover_thrust)
        self._by_id: dict[FlightMode, Mode] = {
            m.mode_id: m for m in (self.hold, self.position, self.takeoff, self.land, self.rtl, self.orbit,
                                   self.mission, self.offboard, self.altitude, self.stabilized,
                                   self.descend)
        }

    def get(self, mode: FlightMode) -> Mode:
        """The mode object for `mode` (a mode id without one — a manual mode not built yet —
        is flown as Hold)."""
        m = self._by_id.get(mode)
        return m if m is not None else self.hold

    def ids(self) -> tuple[FlightMode, ...]:
        return tuple(self._by_id)
