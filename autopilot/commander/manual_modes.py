"""The stick modes' flight: sticks → a moving setpoint → the offboard filter's C² reference, and
the Altitude mode (ALTCTL). Position (POSCTL) is `flight_modes.PositionMode`, which flies the
sticks with a `StickFlight` when the pilot has them and a go-to otherwise.

Why a moving setpoint (a "carrot") rather than the sticks straight into the filter: the filter
(autopilot/guidance/offboard.py) tracks a position with velocity and acceleration feed-forward
and holds its own corrections to the planner's limits, so a carrot that moves as the sticks ask
gives a C² reference that never jumps, and a carrot that stops gives PX4's "brake, then hold":
the carrot's velocity goes to the stick's at up to MPC_ACC_HOR (MPC_ACC_VERT vertically; a √
law near the end, so it does not overshoot), its acceleration turning at MPC_JERK_MAX and
passed to the filter as feed-forward, and where it stops is the position (altitude) held. PX4's semantics (FlightTaskManualPosition /
ManualAltitude, read, not copied):

- Position: forward/right sticks → horizontal velocity up to MPC_VEL_MANUAL (within
  MPC_XY_VEL_MAX) in the heading frame; throttle → climb up to MPC_Z_VEL_MAX_UP / descent up
  to MPC_Z_VEL_MAX_DN (0.5 the centre); yaw stick → yaw rate up to MPC_MAN_Y_MAX; each axis
  through MPC_HOLD_DZ and its expo (MPC_XY_MAN_EXPO, MPC_Z_MAN_EXPO, MPC_YAW_EXPO); centred,
  the axis brakes and holds.
- Altitude: the throttle and the yaw as in Position; the horizontal sticks are a tilt, up to
  MPC_MAN_TILT_MAX (within the controller's CTL_TILT_MAX), i.e. a horizontal acceleration
  g tan(tilt), against a drag that makes MPC_VEL_MANUAL the full-stick speed. Centred, the
  vehicle coasts and slows by that drag: no position hold (it stops where the drag stops it).

A lost input (None) is flown as centred sticks; the RC-loss failsafe row acts after
COM_RC_LOSS_T (failsafe_supervisor.py). The Stabilized mode (sticks → attitude and thrust) is
not here: it needs the inner-loop attitude path, and will read the same `ManualInput`.
"""

from __future__ import annotations

import math

from autopilot.control.types import Reference
from autopilot.guidance import Limits, OffboardFilter, OffboardTarget
from autopilot.params import ParamRegistry

from . import parameters as P
from .manual_input import ManualInput, define_manual_params, expo_deadzone
from .mode_base import Liftoff, Mode, ModeHost, ModeTick, Phase
from .modes import FlightMode

GRAVITY = 9.80665  # [m/s²]


def manual_limits(params: ParamRegistry) -> Limits:
    """The filter's limits in a stick mode: the offboard ones, with the manual yaw rate."""
    lim = P.offboard_limits(params)
    yaw_rate = max(lim.yaw_rate, math.radians(params.get_float("MPC_MAN_Y_MAX")))
    return Limits(lim.v_xy, lim.v_up, lim.v_down, lim.a_xy, lim.a_z, lim.j_max, yaw_rate, lim.yaw_acc)


def _slew(cur: float, want: float, step: float) -> float:
    d = want - cur
    return want if abs(d) <= step else cur + math.copysign(step, d)


def _towards(wx: float, wy: float, a_max: float, j_max: float, k: float) -> tuple[float, float]:
    """The acceleration that closes a velocity error (wx, wy) without overshoot under a jerk
    limit: along the error, min(a_max, √(2 j_max |w|), k |w|) (linear near zero: no chatter)."""
    w = math.hypot(wx, wy)
    if w <= 0.0:
        return 0.0, 0.0
    a = min(a_max, math.sqrt(2.0 * j_max * w), k * w) / w
    return a * wx, a * wy


class StickFlight:
    """Sticks → carrot → filter (see the module docstring); `tilt`: Altitude's horizontal axes."""

    def __init__(self, params: ParamRegistry, tilt: bool) -> None:
        define_manual_params(params)
        self.params = params
        self.tilt = tilt
        self.filter = OffboardFilter(manual_limits(params), params.get_float("OFB_FILT_W"))
        self.running = False
        self.t = 0.0
        self.p: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the carrot
        self.v: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.a: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.yaw = 0.0
        self.yaw_rate = 0.0

    def start(self, t: float, ref: Reference) -> None:
        """Start from the reference flown now (its motion too: a moving entry brakes)."""
        self.filter.limits = manual_limits(self.params)
        self.filter.omega = self.params.get_float("OFB_FILT_W")
        self.filter.reset(t, ref)
        self.running = True
        self.t = t
        self.p = ref.pos
        self.v = ref.vel
        self.a = ref.acc
        self.yaw = ref.yaw
        self.yaw_rate = ref.yaw_rate

    def stop(self) -> None:
        self.running = False

    def liftoff_z(self, inp: ManualInput | None) -> float | None:
        """Armed on the ground: lift off (NaN: no climb of its own, the throttle climbs) once the
        throttle is above the centre's deadzone, as PX4's stick modes take off."""
        return math.nan if inp is not None and inp.climb > self.params.get_float("MPC_HOLD_DZ") else None

    def step(self, t: float, inp: ManualInput | None) -> Reference:
        """Advance the carrot by the sticks to time t; the reference there."""
        if not self.running:
            raise RuntimeError("StickFlight.step before start")
        dt = t - self.t if t > self.t else 0.0
        self.t = t
        g = self.params.get_float
        dz = g("MPC_HOLD_DZ")
        roll, pitch, yaw, climb = (inp.roll, inp.pitch, inp.yaw, inp.climb) if inp is not None else (0.0,) * 4
        sx = expo_deadzone(pitch, g("MPC_XY_MAN_EXPO"), dz)  # forward
        sy = expo_deadzone(roll, g("MPC_XY_MAN_EXPO"), dz)  # right
        n = math.hypot(sx, sy)
        if n > 1.0:
            sx, sy = sx / n, sy / n
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        # NWU, yaw counter-clockwise: forward (cos ψ, sin ψ), right (sin ψ, −cos ψ)
        ux, uy = sx * c + sy * s, sx * s - sy * c
        v_max = min(g("MPC_VEL_MANUAL"), g("MPC_XY_VEL_MAX"))
        j_max = g("MPC_JERK_MAX")
        vx, vy, vz = self.v
        ax0, ay0, az0 = self.a
        if self.tilt:  # the tilt's acceleration against a drag (full stick: v_max)
            tilt = math.radians(g("MPC_MAN_TILT_MAX"))
            if "CTL_TILT_MAX" in self.params and g("CTL_TILT_MAX") > 0.0:
                tilt = min(tilt, g("CTL_TILT_MAX"))
            a_tilt = GRAVITY * math.tan(tilt)
            drag = a_tilt / v_max
            awx, awy = a_tilt * ux - drag * vx, a_tilt * uy - drag * vy
        else:  # towards the stick's velocity
            awx, awy = _towards(v_max * ux - vx, v_max * uy - vy, g("MPC_ACC_HOR"), j_max, self.filter.omega)
        sz = expo_deadzone(climb, g("MPC_Z_MAN_EXPO"), dz)
        vz_want = sz * (g("MPC_Z_VEL_MAX_UP") if sz > 0.0 else g("MPC_Z_VEL_MAX_DN"))
        awz, _ = _towards(vz_want - vz, 0.0, g("MPC_ACC_VERT"), j_max, self.filter.omega)
        # the carrot's acceleration turns at MPC_JERK_MAX (as an attitude would): C² all along
        wx, wy, wz = awx - ax0, awy - ay0, awz - az0
        da = math.sqrt(wx * wx + wy * wy + wz * wz)
        k = min(1.0, j_max * dt / da) if da > 0.0 else 0.0
        ax, ay, az = ax0 + k * wx, ay0 + k * wy, az0 + k * wz
        nvx, nvy, nvz = vx + 0.5 * (ax0 + ax) * dt, vy + 0.5 * (ay0 + ay) * dt, vz + 0.5 * (az0 + az) * dt
        p = self.p
        self.p = (p[0] + 0.5 * (vx + nvx) * dt, p[1] + 0.5 * (vy + nvy) * dt, p[2] + 0.5 * (vz + nvz) * dt)
        self.v = (nvx, nvy, nvz)
        self.a = (ax, ay, az)
        # yaw: a clockwise stick is a negative (counter-clockwise) rate in NWU
        sr = expo_deadzone(yaw, g("MPC_YAW_EXPO"), dz)
        r_new = _slew(self.yaw_rate, -sr * math.radians(g("MPC_MAN_Y_MAX")), g("MPC_YAW_ACC") * dt)
        self.yaw = math.remainder(self.yaw + 0.5 * (self.yaw_rate + r_new) * dt, 2.0 * math.pi)
        self.yaw_rate = r_new
        self.filter.set_target(OffboardTarget(self.p, self.v, self.a, self.yaw, r_new), t)
        return self.filter.step(t)


def deflected(inp: ManualInput, dz: float) -> bool:
    """A stick out of its deadzone (the throttle out of the centre's)."""
    return abs(inp.roll) > dz or abs(inp.pitch) > dz or abs(inp.yaw) > dz or abs(inp.climb) > dz


class AltitudeMode(Mode):
    """Altitude (PX4's ALTCTL): the sticks as the module docstring says; entered only with
    manual input present (Commander.set_mode)."""

    def __init__(self, host: ModeHost) -> None:
        super().__init__(FlightMode.ALTITUDE, host)
        self.sticks = StickFlight(host.params, tilt=True)

    def activate(self, t: float, from_ref: Reference) -> None:
        self.phase = Phase.LOITER
        self.traj = None
        self.target = None
        if self.host.airborne:
            self.sticks.start(t, from_ref)

    def update(self, tick: ModeTick) -> Reference | None:
        if not self.sticks.running:
            self.sticks.start(tick.t, tick.ref)
        return self.sticks.step(tick.t, self.host.sticks())

    def reference(self, t: float) -> Reference | None:
        return self.sticks.step(t, self.host.sticks()) if self.sticks.running else None

    def stop(self) -> None:
        super().stop()
        self.sticks.stop()

    def liftoff_z(self) -> float | None:
        return self.sticks.liftoff_z(self.host.sticks())

    def lifted_off(self, t: float, ref: Reference, z: float) -> Liftoff:
        self.sticks.start(t, ref)
        return Liftoff.FLY
