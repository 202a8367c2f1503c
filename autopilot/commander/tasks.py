"""Flight tasks: the trajectories the commander flies (go-to, hold, descent, Return).

Each task plans a C² trajectory from the reference flown now (never from the measurement), so
starting one never makes the reference jump; `_rtl_tick` advances the Return phases
(climb → cruise → delay → descent).
"""

from __future__ import annotations

import logging
import math

from autopilot.guidance import (
    plan_descent,
    plan_goto,
    plan_hold,
)
from autopilot.guidance.orbit import (
    YAW_TO_CENTRE,
    YAW_UNCHANGED,
    orbit_speed_limit,
    plan_orbit,
    replan_speed,
)

from .failsafe_checks import FailsafeChecks
from .modes import FlightMode
from .state import SEV_WARN, Phase, Vec3
from .types import CommandResult, OrbitState

log = logging.getLogger(__name__)


ORBIT_RADIUS_MIN = 1.0  # [m] smaller radii are raised to this (PX4's minimum)


class FlightTasks(FailsafeChecks):
    """The flight tasks (the chain's second part after the state: state.py)."""

    def _start_hold(self, mode: FlightMode) -> None:
        self._set_mode(mode)
        self._phase = Phase.LOITER
        if self.airborne:
            self._traj = plan_hold(self._t, self._ref, self._limits())
            self._target = None

    def _fly_to(self, target: Vec3, yaw: float | None, phase: Phase) -> None:
        lim = self._limits()
        if phase == Phase.CLIMB:
            lim = self._limits(climb=self.params.get_float("MPC_TKO_SPEED"))
        self._traj = plan_goto(self._t, self._ref, target, yaw, lim)
        self._target = target
        self._yaw_target = yaw
        self._phase = phase
        self._acc_rad = self.params.get_float("MIS_ACC_RAD")

    def _start_descent(self) -> None:
        hz = self._home[2] if self._home is not None else self._ref.pos[2] - self._height()
        slow_z = hz + self.params.get_float("MPC_LAND_ALT1")
        self._traj = plan_descent(
            self._t, self._ref, self._limits(), self.params.get_float("MPC_LAND_SPEED"), slow_z
        )
        self._target = None
        self._phase = Phase.LANDING
        self._detector.reset()
        self._event("Landing")

    def _start_rtl(self) -> None:
        if self._home is None:  # cannot happen after arming on a valid position; land instead
            self._event("Return without home: landing here", SEV_WARN)
            self._start_descent()
            return
        z_ret = max(self._ref.pos[2], self._home[2] + self.params.get_float("RTL_RETURN_ALT"))
        ceiling = self.params.get_float("GF_MAX_VER_DIST")
        if ceiling > 0.0:  # never climb through the geofence ceiling (a margin below it)
            z_cap = self._home[2] + ceiling - min(1.0, 0.2 * ceiling)
            z_ret = max(self._ref.pos[2], min(z_ret, z_cap))
        self._fly_to((self._ref.pos[0], self._ref.pos[1], z_ret), None, Phase.RTL_CLIMB)
        self._event("Returning home")

    def _rtl_tick(self) -> bool:
        """Advance the Return phases; True when in the landing phase (handled elsewhere)."""
        assert self._home is not None
        t = self._t
        if self._traj is None or not self._traj.done(t):
            return self._phase == Phase.LANDING
        if self._phase == Phase.RTL_CLIMB:
            tgt = (self._home[0], self._home[1], self._ref.pos[2])
            self._fly_to(tgt, None, Phase.RTL_CRUISE)
        elif self._phase == Phase.RTL_CRUISE:
            self._phase = Phase.RTL_DELAY
            self._phase_until = t + self.params.get_float("RTL_LAND_DELAY")
        elif self._phase == Phase.RTL_DELAY and t >= self._phase_until:
            self._start_descent()
        return self._phase == Phase.LANDING

    def set_speed(self, speed: float, speed_type: int = 1) -> CommandResult:
        """DO_CHANGE_SPEED: speed_type 0/1 horizontal, 2 climb, 3 descent; −1 keep, −2 default."""
        st = int(speed_type)
        if st not in (0, 1, 2, 3):
            return CommandResult.denied(f"speed type {speed_type} not 0..3")
        if speed == -1.0:
            return CommandResult.ok("speed unchanged")
        g = self.params.get_float
        top = {0: g("MPC_XY_VEL_MAX"), 1: g("MPC_XY_VEL_MAX"), 2: g("MPC_Z_VEL_MAX_UP"),
               3: g("MPC_Z_VEL_MAX_DN")}[st]
        default = speed == -2.0
        if not default and not (math.isfinite(speed) and speed >= 0.05):
            return CommandResult.denied(f"speed {speed} m/s below 0.05 m/s")
        if not default and speed > top:
            # PX4 clamps a cruise speed above the maximum (it does not refuse it): so do we
            self._event(f"Speed {speed:g} m/s above the maximum: {top:g} m/s", SEV_WARN)
            speed = top
        val = None if default else float(speed)
        if st in (0, 1):
            self._speed_xy = val
        elif st == 2:
            self._speed_up = val
        else:
            self._speed_dn = val
        self._event(f"Speed {'default' if default else f'{speed:g} m/s'} ({['air', 'ground', 'climb', 'descent'][st]})")
        if st in (0, 1) and self._mode == FlightMode.ORBIT:
            self._orbit_speed(self._limits().v_xy)
        # re-plan a go-to in progress so the new speed applies now
        if self.airborne and self._phase in (Phase.GOTO, Phase.RTL_CRUISE) and self._target is not None:
            self._traj = plan_goto(self._t, self._ref, self._target, self._yaw_target, self._limits())
        return CommandResult.ok()

    # ------------------------------------------------------------------ orbit
    def orbit_status(self) -> OrbitState | None:
        """The orbit flown now (None outside Orbit mode, or when not flying)."""
        return self._orbit if self._mode == FlightMode.ORBIT and self.airborne else None

    def orbit(self, centre: Vec3 | None, radius: float | None, speed: float | None,
              behaviour: int | None, angle: float | None) -> CommandResult:
        """Fly round `centre` (local NWU; None keeps the current orbit's centre, or orbits
        round where the vehicle is). None for any other argument: the current orbit's value, or
        the default (radius: none; speed: the horizontal speed setting; yaw: towards the centre;
        angle: forever). docs/mavlink.md#orbit."""
        if not self.airborne:
            return CommandResult.rejected("Orbit rejected: not flying (take off first)")
        cur = self._orbit if self._mode == FlightMode.ORBIT else None
        if radius is None or radius == 0.0:
            if cur is None:
                return CommandResult.denied("Orbit denied: no radius given and not orbiting")
            radius = cur.radius
        if centre is None:
            centre = cur.centre if cur is not None else self._ref.pos
        elif math.isnan(centre[2]):  # NaN height: the current orbit's, or the height flown now
            centre = (centre[0], centre[1], cur.centre[2] if cur is not None else self._ref.pos[2])
        if behaviour is None or behaviour == YAW_UNCHANGED:
            behaviour = cur.behaviour if cur is not None else YAW_TO_CENTRE
        if angle is None:
            angle = cur.angle if cur is not None else 0.0
        if speed is None:
            speed = cur.speed if cur is not None else min(self._limits().v_xy, 1e9)
        if not (math.isfinite(speed) and speed > 0.0):
            return CommandResult.denied(f"Orbit denied: speed {speed} m/s must be > 0")
        if abs(radius) < ORBIT_RADIUS_MIN:
            radius = math.copysign(ORBIT_RADIUS_MIN, radius)
            self._event(f"Orbit: radius raised to {ORBIT_RADIUS_MIN:g} m", SEV_WARN)
        lim = self._limits()
        top = min(self.params.get_float("MPC_XY_VEL_MAX"), orbit_speed_limit(radius, lim.a_xy))
        if speed > top:
            self._event(f"Orbit: speed {speed:g} m/s limited to {top:.2f} m/s (radius {abs(radius):g} m)",
                        SEV_WARN)
            speed = top
        why = self._orbit_violation(centre, abs(radius))
        if why is not None:
            return CommandResult.denied(f"Orbit denied: {why}")
        refused = self._blind_refusal("Orbit")
        if refused is not None:
            return refused
        self._mission_paused = False
        self._set_mode(FlightMode.ORBIT)
        traj, circle, yaw = plan_orbit(self._t, self._ref, (centre[0], centre[1]), centre[2],
                                       radius, speed, int(behaviour), abs(angle), lim)
        self._traj = traj
        self._target = None
        self._phase = Phase.ORBIT
        self._orbit = OrbitState(radius, speed, int(behaviour), abs(angle), centre, circle, yaw)
        self._event(f"Orbit: radius {abs(radius):g} m {'clockwise' if radius > 0 else 'counter-clockwise'}"
                    f" at {speed:.2f} m/s")
        return CommandResult.ok()

    def _orbit_violation(self, centre: Vec3, r: float) -> str | None:
        """Why the circle cannot be flown (MIS_DIST_MAX, MIS_ALT_MAX, geofence), or None."""
        g = self.params.get_float
        home = self._home or (0.0, 0.0, 0.0)
        pts = [(centre[0] + r * math.cos(k * math.pi / 4), centre[1] + r * math.sin(k * math.pi / 4), centre[2])
               for k in range(8)]
        # the distance first: far away the local frame's height of an AMSL altitude is mostly
        # the Earth's curvature (-785 m at 100 km), not what was asked for
        for p in pts:
            d = math.hypot(p[0] - home[0], p[1] - home[1])
            if d > g("MIS_DIST_MAX"):
                return f"circle reaches {d:.0f} m from home > MIS_DIST_MAX {g('MIS_DIST_MAX'):g} m"
        rel = centre[2] - home[2]
        if not (0.0 <= rel <= g("MIS_ALT_MAX")):
            return f"{rel:.1f} m above home not in [0, MIS_ALT_MAX {g('MIS_ALT_MAX'):g}]"
        for p in pts:
            why = self.target_violation(*p)
            if why is not None:
                return f"circle outside the geofence: {why}"
        return None

    def _orbit_speed(self, speed: float) -> None:
        """A new horizontal speed while orbiting: change the tangential speed on the circle."""
        o = self._orbit
        if o is None or self._mode != FlightMode.ORBIT or self._traj is None:
            return
        top = min(self.params.get_float("MPC_XY_VEL_MAX"), orbit_speed_limit(o.radius, self._limits().a_xy))
        o.speed = min(speed, top)
        if self._t < o.circle.t0:  # still flying to the circle: the circle starts at the new speed
            traj, o.circle, o.yaw = plan_orbit(self._t, self._ref, (o.centre[0], o.centre[1]), o.centre[2],
                                               o.radius, o.speed, o.behaviour, o.angle, self._limits())
        else:
            traj, o.circle, o.yaw = replan_speed(self._t, o.circle, o.yaw, o.speed, self._limits())
            o.angle = 0.0
        self._traj = traj
