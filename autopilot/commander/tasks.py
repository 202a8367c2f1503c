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

from .modes import FlightMode
from .state import SEV_WARN, CommanderState, Phase, Vec3
from .types import CommandResult

log = logging.getLogger(__name__)


class FlightTasks(CommanderState):
    """The flight tasks (mixin of the Commander)."""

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
        if not default and not (math.isfinite(speed) and 0.05 <= speed <= top):
            return CommandResult.denied(f"speed {speed} m/s not in [0.05, {top:g}]")
        val = None if default else float(speed)
        if st in (0, 1):
            self._speed_xy = val
        elif st == 2:
            self._speed_up = val
        else:
            self._speed_dn = val
        self._event(f"Speed {'default' if default else f'{speed:g} m/s'} ({['air', 'ground', 'climb', 'descent'][st]})")
        # re-plan a go-to in progress so the new speed applies now
        if self.airborne and self._phase in (Phase.GOTO, Phase.RTL_CRUISE) and self._target is not None:
            self._traj = plan_goto(self._t, self._ref, self._target, self._yaw_target, self._limits())
        return CommandResult.ok()
