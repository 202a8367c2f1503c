"""The offboard mode: streamed setpoints (any subset of position, velocity, acceleration, yaw,
yaw rate) through the C² offboard filter (autopilot/guidance/offboard.py). It owns the filter,
the last accepted setpoint and when it arrived; a stale stream is the failsafe supervisor's
`offboard_loss` row, which reads that time in its snapshot.
"""

from __future__ import annotations

import logging
import math

from autopilot.control.types import Reference
from autopilot.guidance import OffboardFilter, OffboardTarget

from . import parameters as P
from .mode_base import Liftoff, Mode, ModeHost, ModeTick, Phase
from .modes import FlightMode

log = logging.getLogger(__name__)


class OffboardMode(Mode):
    """See the module docstring."""

    def __init__(self, host: ModeHost) -> None:
        super().__init__(FlightMode.OFFBOARD, host)
        params = host.params
        self.filter = OffboardFilter(P.offboard_limits(params), params.get_float("OFB_FILT_W"))
        self.setpoint: OffboardTarget | None = None  # the last accepted setpoint
        self.setpoint_t = -math.inf  # when the last accepted setpoint arrived
        params.on_change(None, lambda *_: self._refresh())

    def _refresh(self) -> None:
        params = self.host.params
        self.filter.limits = P.offboard_limits(params)
        self.filter.omega = params.get_float("OFB_FILT_W")

    def accept(self, t: float, target: OffboardTarget, active: bool) -> None:
        """A streamed setpoint accepted (checked by the commander); flown at once if `active`."""
        self.setpoint = target
        self.setpoint_t = t
        if active:
            self.filter.set_target(target, t)

    def fresh(self, t: float) -> bool:
        """A setpoint recent enough to enter Offboard."""
        return self.setpoint is not None and t - self.setpoint_t <= self.host.params.get_float("COM_OF_LOSS_T")

    def activate(self, t: float, from_ref: Reference) -> None:
        self.phase = Phase.NONE
        self.traj = None
        self._restart(t, from_ref)

    def _restart(self, t: float, ref: Reference) -> None:
        self.filter.reset(t, ref)
        if self.setpoint is not None:
            self.filter.set_target(self.setpoint, self.setpoint_t)

    def liftoff_z(self) -> float | None:
        return math.nan  # lift off, then fly the stream (no climb of its own)

    def lifted_off(self, t: float, ref: Reference, z: float) -> Liftoff:
        self._restart(t, ref)
        return Liftoff.FLY

    def reference(self, t: float) -> Reference | None:
        return self.filter.step(t)

    def update(self, tick: ModeTick) -> Reference | None:
        return self.filter.step(tick.t)
