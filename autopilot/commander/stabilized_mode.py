"""Stabilized (PX4's main mode 7): the sticks are an attitude and a collective thrust, flown by
the controller's inner (attitude) loop through the attitude path (`AttitudeTarget`,
docs/controller.md "The attitude path"); no position or velocity is held.

PX4's mapping (mc Stabilized, read, not copied): the roll and pitch sticks tilt the vehicle up to
MPC_MAN_TILT_MAX (the tilt's size bounded, so a diagonal stick tilts no further than a straight
one), the yaw stick turns the yaw setpoint at up to MPC_MAN_Y_MAX, and the throttle is the
thrust through PX4's throttle curve: MPC_MANTHR_MIN at zero stick, the hover thrust at the
centre, MPC_THR_MAX at full stick (two linear pieces). Deviation: PX4 anchors the centre on
MPC_THR_HOVER (its hover-thrust estimate); here the centre is the vehicle's own hover thrust
m g, what that estimate converges to, so the centre stick holds the height in level flight.

On the ground it lifts off on the throttle as the other stick modes do (PX4 lets the throttle
spin the rotors up; the spool-up here is the commander's); a lost input is centred sticks and
level attitude (the RC-loss row acts after COM_RC_LOSS_T, failsafe_supervisor.py).
"""

from __future__ import annotations

import math

from autopilot.control.types import AttitudeTarget, Reference
from autopilot.params import Param, param

from .manual_input import ManualInput, define_manual_params, expo_deadzone
from .mode_base import Liftoff, Mode, ModeHost, ModeTick, Phase, measured_reference
from .modes import FlightMode

STABILIZED_PARAMS: tuple[Param, ...] = (
    param("MPC_MANTHR_MIN", float, 0.08, 0.0, 1.0, "", "Stabilized: thrust at zero throttle (fraction of the maximum)"),
    param("MPC_THR_MAX", float, 1.0, 0.0, 1.0, "", "Stabilized: thrust at full throttle (fraction of the maximum)"),
)


def throttle_curve(throttle: float, hover: float, t_min: float, t_max: float) -> float:
    """Tz [N] for a throttle stick in 0..1: t_min at 0, `hover` at 0.5, t_max at 1 (PX4's
    two-piece curve with the centre on the hover thrust)."""
    s = min(1.0, max(0.0, throttle))
    if s <= 0.5:
        return t_min + (hover - t_min) * 2.0 * s
    return hover + (t_max - hover) * (2.0 * s - 1.0)


class StabilizedMode(Mode):
    """See the module docstring. `thrust_max`: the largest thrust (κα + κβ) Ω_max² [N]."""

    def __init__(self, host: ModeHost, hover_thrust: float, thrust_max: float) -> None:
        super().__init__(FlightMode.STABILIZED, host)
        define_manual_params(host.params)
        host.params.define_all(STABILIZED_PARAMS)
        self.hover_thrust = hover_thrust  # m g [N]
        self.thrust_max = thrust_max
        self.yaw_sp = 0.0  # ψd [rad], turned by the yaw stick
        self._t = 0.0

    def activate(self, t: float, from_ref: Reference) -> None:
        self.phase = Phase.LOITER
        self.traj = None
        self.target = None
        self.yaw_sp = from_ref.yaw
        self._t = t
        self.attitude = None

    def stop(self) -> None:
        super().stop()
        self.attitude = None

    def target_for(self, inp: ManualInput | None, dt: float) -> AttitudeTarget:
        """The attitude and thrust the sticks ask for; advances ψd by the yaw stick over dt."""
        g = self.host.params.get_float
        dz = g("MPC_HOLD_DZ")
        roll, pitch, yaw, thr = (inp.roll, inp.pitch, inp.yaw, inp.throttle) if inp is not None else (0.0, 0.0, 0.0, 0.5)
        tilt = math.radians(g("MPC_MAN_TILT_MAX"))
        sx, sy = pitch, roll
        n = math.hypot(sx, sy)
        if n > 1.0:
            sx, sy = sx / n, sy / n
        # FLU: φ > 0 rolls the right side down (a right stick), θ > 0 pitches the nose down (forward)
        phi, theta = sy * tilt, sx * tilt
        # yaw: a clockwise stick is a negative (counter-clockwise) rate in NWU
        rate = -expo_deadzone(yaw, g("MPC_YAW_EXPO"), dz) * math.radians(g("MPC_MAN_Y_MAX"))
        self.yaw_sp = math.remainder(self.yaw_sp + rate * dt, 2.0 * math.pi)
        tz = throttle_curve(thr, self.hover_thrust, g("MPC_MANTHR_MIN") * self.thrust_max,
                            g("MPC_THR_MAX") * self.thrust_max)
        return AttitudeTarget((phi, theta, self.yaw_sp), (0.0, 0.0, 0.0), tz, True, False)

    def update(self, tick: ModeTick) -> Reference | None:
        dt = tick.t - self._t if tick.t > self._t else 0.0
        self._t = tick.t
        self.attitude = self.target_for(self.host.sticks(), dt)
        return measured_reference(self.host.meas)

    def reference(self, t: float) -> Reference | None:
        return measured_reference(self.host.meas) if self.attitude is not None else None

    def liftoff_z(self) -> float | None:
        """Lift off (NaN: no climb of its own) once the throttle is above the centre's deadzone."""
        inp = self.host.sticks()
        return math.nan if inp is not None and inp.climb > self.host.params.get_float("MPC_HOLD_DZ") else None

    def lifted_off(self, t: float, ref: Reference, z: float) -> Liftoff:
        self.yaw_sp = ref.yaw
        self._t = t
        return Liftoff.FLY
