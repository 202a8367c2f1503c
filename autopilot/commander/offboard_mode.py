"""The offboard mode: streamed setpoints, either position-level (any subset of position,
velocity, acceleration, yaw, yaw rate, through the C² offboard filter,
autopilot/guidance/offboard.py) or attitude-level (an `AttitudeTarget`: attitude or body rates
with a collective thrust, SET_ATTITUDE_TARGET, flown by the controller's inner loop). The last
kind streamed is flown, as PX4 flies the last `offboard_control_mode`. The mode owns the filter,
the last accepted setpoint of each kind and when the last one arrived; a stale stream is the
failsafe supervisor's `offboard_loss` row, which reads that time in its snapshot.
"""

from __future__ import annotations

import logging
import math

from autopilot.control.types import AttitudeTarget, Reference
from autopilot.guidance import OffboardFilter, OffboardTarget

from . import parameters as P
from .common import Vec3
from .mode_base import Liftoff, Mode, ModeHost, ModeTick, Phase, measured_reference
from .modes import FlightMode

log = logging.getLogger(__name__)


class OffboardMode(Mode):
    """See the module docstring."""

    def __init__(self, host: ModeHost, hover_thrust: float = math.nan) -> None:
        super().__init__(FlightMode.OFFBOARD, host)
        self.hover_thrust = hover_thrust  # m g [N]: the thrust of an attitude setpoint without one
        params = host.params
        self.filter = OffboardFilter(P.offboard_limits(params), params.get_float("OFB_FILT_W"))
        self.setpoint: OffboardTarget | None = None  # the last accepted position-level setpoint
        self.att_setpoint: AttitudeTarget | None = None  # the last accepted attitude-level one
        self.setpoint_t = -math.inf  # when the last accepted setpoint (either kind) arrived
        params.on_change(None, lambda *_: self._refresh())

    def _refresh(self) -> None:
        params = self.host.params
        self.filter.limits = P.offboard_limits(params)
        self.filter.omega = params.get_float("OFB_FILT_W")

    def accept(self, t: float, target: OffboardTarget, active: bool) -> None:
        """A streamed setpoint accepted (checked by the commander); flown at once if `active`."""
        was_attitude = self.att_setpoint is not None
        self.setpoint = target
        self.att_setpoint = None
        self.setpoint_t = t
        if active:
            if was_attitude:  # back from the inner loop: the filter starts where the vehicle is
                self.attitude = None
                ref = measured_reference(self.host.meas)
                if ref is not None:
                    self.filter.reset(t, ref)
            self.filter.set_target(target, t)

    def accept_attitude(self, t: float, euler: Vec3 | None, rates: Vec3 | None,
                        thrust: float | None, active: bool) -> str | None:
        """An attitude-level setpoint: ηd (internal NWU/FLU ZYX Euler angles) or Ω_d (FLU), None
        = not given, and Tz [N] (None: the last one given, else the hover thrust m g). Accepted
        (None returned) or refused (why; nothing changes). Flown at once if `active`; the
        position-level stream, if any, is forgotten (PX4's last `offboard_control_mode` wins)."""
        if thrust is None:
            last = self.att_setpoint
            thrust = last.thrust if last is not None else self.hover_thrust
        try:
            target = AttitudeTarget.make(euler, rates, thrust)
        except ValueError as e:
            return str(e)
        self.att_setpoint = target
        self.setpoint = None
        self.setpoint_t = t
        if active:
            self.attitude = target
        return None

    def fresh(self, t: float) -> bool:
        """A setpoint (either kind) recent enough to enter Offboard."""
        return ((self.setpoint is not None or self.att_setpoint is not None)
                and t - self.setpoint_t <= self.host.params.get_float("COM_OF_LOSS_T"))

    def activate(self, t: float, from_ref: Reference) -> None:
        self.phase = Phase.NONE
        self.traj = None
        self._restart(t, from_ref)

    def _restart(self, t: float, ref: Reference) -> None:
        self.attitude = self.att_setpoint
        self.filter.reset(t, ref)
        if self.setpoint is not None:
            self.filter.set_target(self.setpoint, self.setpoint_t)

    def stop(self) -> None:
        super().stop()
        self.attitude = None

    def liftoff_z(self) -> float | None:
        return math.nan  # lift off, then fly the stream (no climb of its own)

    def lifted_off(self, t: float, ref: Reference, z: float) -> Liftoff:
        self._restart(t, ref)
        return Liftoff.FLY

    def reference(self, t: float) -> Reference | None:
        if self.attitude is not None:
            return measured_reference(self.host.meas)
        return self.filter.step(t)

    def update(self, tick: ModeTick) -> Reference | None:
        if self.attitude is not None:
            return measured_reference(self.host.meas)
        return self.filter.step(tick.t)
