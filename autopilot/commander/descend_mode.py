"""Descend (PX4's NAVIGATION_STATE_DESCEND, nav_state 12): the landing when the horizontal
position estimate is lost but the height estimate is not (the failsafe row `pos_invalid`,
docs/safety.md).

Why a mode of its own and not Land: Land flies the position loop on the estimate, and after a
GPS loss that estimate is dead reckoning; holding it, the vehicle flew wherever the drift went
(3.3–33.5 m from where the GPS went off at 20 m in six SITL flights, docs/safety.md "Descend").
PX4's FlightTaskDescend (read, not copied) asks for no horizontal acceleration (level attitude),
MPC_LAND_SPEED on the height estimate and the yaw held; so does this mode, through the
controller's attitude path (`AttitudeTarget`, as Stabilized): ηd = (the trim, ψ held), Tz from
the climb-rate law of the blind descent (blind.vz_demand) on the estimator's v̂z, which the
barometer keeps (without one: a thrust a little below hover, as PX4's constant-acceleration
"crash landing"). Two deviations, each measured (docs/safety.md): "level" is `LevelTrim`'s
(the estimate's hover attitude, below), and the speed is Land's profile (MPC_Z_VEL_MAX_DN down
to MPC_LAND_ALT1, then MPC_LAND_SPEED), since the tilt error nothing observes grows with the time
aloft: 191 m at 0.4 m/s from 20 m, 3.3 m at 1.5 m/s.

The reference (what a later mode plans from, the land detector's "hit ground" test, the flight
log's setpoint) is the measured position with the commanded descent speed; the land detector
then sees the touchdown as in Land and the commander disarms after COM_DISARM_LAND. On the wire
Descend is AUTO / LAND, as PX4 reports it (HEARTBEAT custom_mode 100925440); the flight log's
vehicle_status.nav_state says 12.
"""

from __future__ import annotations

import math

from autopilot.control.types import AttitudeTarget, Reference

from .blind import THR_MAX, vz_demand
from .mode_base import Mode, ModeHost, ModeTick, Phase
from .modes import FlightMode

G = 9.81
THR_MIN = 0.5  # lower thrust clamp, fraction of hover (the climb rate is measured: room to brake)
NO_VZ_THR = 0.9  # thrust without a climb rate, fraction of hover (PX4: a slow constant descent)
K_H = 1.0  # [1/s] descent speed per metre above MPC_LAND_ALT1 (the blend to MPC_LAND_SPEED)


class LevelTrim:
    """What "level" reads in the estimate: (φ̂, θ̂) averaged (τ = TAU) while the position is
    valid and the vehicle nearly still (|v̂_xy| < V_STILL), so the position loop is holding the
    truth level. Why: in a hover an accelerometer offset and a tilt are the same to the EKF, so its
    attitude can be a degree off the truth (0.8° roll on the rtk profile's turn-on bias, measured
    in tests/closed_loop/test_sensor_faults.py's hover); held level on that estimate, the vehicle
    accelerated at g tan 0.8° and landed 118 m away. PX4's Descend has no trim: its EKF2's tilt
    is better (and its vehicles drift with the wind anyway)."""

    TAU = 10.0  # [s]
    V_STILL = 1.0  # [m/s]

    def __init__(self) -> None:
        self.value: tuple[float, float] = (0.0, 0.0)
        self._t = math.nan
        self._n = 0.0  # the weight gathered [s] (a short average is the mean so far)

    def update(self, t: float, phi: float, theta: float, vx: float, vy: float) -> None:
        dt = t - self._t if t > self._t else 0.0
        self._t = t
        if not (vx * vx + vy * vy < self.V_STILL * self.V_STILL) or not (abs(phi) + abs(theta) < 0.3):
            return
        self._n = min(self._n + dt, self.TAU)
        if self._n <= 0.0:
            return
        k = dt / self._n
        v = self.value
        self.value = (v[0] + k * (phi - v[0]), v[1] + k * (theta - v[1]))

    def reset(self) -> None:
        self.value = (0.0, 0.0)
        self._t = math.nan
        self._n = 0.0


class DescendMode(Mode):
    """See the module docstring. `hover_thrust`: m g [N]."""

    def __init__(self, host: ModeHost, hover_thrust: float) -> None:
        super().__init__(FlightMode.DESCEND, host)
        self.hover = hover_thrust
        self.yaw_sp = 0.0  # ψ held [rad]
        self.trim: tuple[float, float] = (0.0, 0.0)  # (φ, θ) "level" in the estimate (LevelTrim)
        self.v_sp = 0.0  # descent speed set-point [m/s, down]
        self._t = 0.0
        self._ref: Reference | None = None

    def activate(self, t: float, from_ref: Reference) -> None:
        self.phase = Phase.LANDING
        self.traj = None
        self.target = None
        m = self.host.meas
        yaw = m.euler[2] if m is not None else math.nan
        self.yaw_sp = yaw if math.isfinite(yaw) else from_ref.yaw
        self.attitude = None
        self._ref = None
        self._t = t
        vz = m.vel[2] if m is not None else math.nan
        self.v_sp = max(0.0, -vz) if math.isfinite(vz) else 0.0
        if self.host.airborne:
            self.host.landing_started()
            self.host.event("Descending level, without a horizontal position")

    def hold_level(self, trim: tuple[float, float]) -> None:
        """The (φ, θ) this Descend holds as level (`LevelTrim.value`, kept by the supervisor)."""
        self.trim = trim

    def stop(self) -> None:
        super().stop()
        self.attitude = None
        self._ref = None

    def update(self, tick: ModeTick) -> Reference | None:
        m = tick.meas
        if m is None:
            return None
        h = self.host
        g = h.params.get_float
        v_land = g("MPC_LAND_SPEED")
        # Land's height profile on the height estimate: MPC_Z_VEL_MAX_DN down to MPC_LAND_ALT1
        # (blended over K_H), MPC_LAND_SPEED below; the set-point slews at the vertical
        # acceleration limit (no thrust step at the entry)
        v_target = min(g("MPC_Z_VEL_MAX_DN"), max(v_land, v_land + K_H * (h.height() - g("MPC_LAND_ALT1"))))
        dt = tick.t - self._t if tick.t > self._t else 0.0
        self._t = tick.t
        step = h.limits().a_z * dt
        v_sp = self.v_sp
        self.v_sp = v_sp = min(v_sp + step, v_target) if v_sp < v_target else max(v_sp - step, v_target)
        phi, theta = m.euler[0], m.euler[1]
        tilt = math.cos(phi) * math.cos(theta) if math.isfinite(phi + theta) else 1.0
        vz = m.vel[2]
        if math.isfinite(vz):
            tz = vz_demand(self.hover, G, -v_sp, vz) / max(0.5, tilt)
            tz = min(max(tz, THR_MIN * self.hover), THR_MAX * self.hover)
        else:
            tz = NO_VZ_THR * self.hover
        tr = self.trim
        self.attitude = AttitudeTarget((tr[0], tr[1], self.yaw_sp), (0.0, 0.0, 0.0), tz, True, False)
        p, v = m.pos, m.vel
        if math.isfinite(p[0] + p[1] + p[2] + v[0] + v[1]):
            self._ref = Reference((p[0], p[1], p[2]), (v[0], v[1], -v_sp), (0.0, 0.0, 0.0),
                                  self.yaw_sp, 0.0, 0.0)
        return self._ref

    def reference(self, t: float) -> Reference | None:
        return self._ref
