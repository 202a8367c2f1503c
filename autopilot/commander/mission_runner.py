"""The mission runner: flying the accepted mission's items (the store and the items are
`mission.py`): take-off, waypoints with acceptance radius and hold time, loiter, land, Return,
DO_JUMP / DO_CHANGE_SPEED on the way, pause and resume, MISSION_ITEM_REACHED.
"""

from __future__ import annotations

import logging
import math

from autopilot.guidance import (
    plan_hold,
    wrap_pi,
)

from . import parameters as P
from .common import SEV_WARN, M, finite3
from .geofence import FenceCheck
from .ground import GroundPhases
from .mission import (
    FrameContext,
    MissionItem,
    MissionPlan,
    command_name,
    item_target,
    validate_mission,
)
from .modes import FlightMode
from .state import Ground, Phase
from .types import CommandResult

log = logging.getLogger(__name__)


class MissionRunner(GroundPhases):
    """The mission runner (a part of the commander's chain: state.py)."""

    @property
    def mission(self) -> list[MissionItem]:
        return list(self._plan.items)

    @property
    def mission_paused(self) -> bool:
        return self._mission_paused

    def _frame_ctx(self) -> FrameContext:
        if self._home is not None:
            home = self._home
        elif self._meas is not None and finite3(self._meas.pos):
            home = self._meas.pos
        else:
            home = (0.0, 0.0, 0.0)
        if self.origin is not None:
            home_amsl = self.origin.to_global(*home)[2]
        else:
            home_amsl = 0.0
        return FrameContext(self.origin, home, home_amsl)

    def set_mission(self, items: list[MissionItem]) -> tuple[int, str]:
        """Validate and accept a mission (replacing the old one), or refuse it whole.

        Returns (MAV_MISSION_RESULT, reason). The current item is the one flagged `current`
        (or 0). A mission being flown is stopped (Hold); start it again with `start_mission`.
        """
        items = list(items)
        chk = validate_mission(items, self._frame_ctx(), P.mission_limits(self.params))
        ok, result, reason = chk.ok, chk.result, chk.reason
        if ok:  # a FenceCheck, not a MissionCheck: its own variable (a compiled local is typed)
            fence = self._mission_fence_check(items)
            ok, result, reason = fence.ok, fence.result, fence.reason
        if not ok:
            self._event(f"Mission rejected: {reason}", SEV_WARN)
            return result, reason
        start = next((i for i, it in enumerate(items) if it.current), 0)
        flying_it = self._mode == FlightMode.MISSION and self.airborne
        self._plan = MissionPlan(items)
        self._plan.reset(start)
        self._mission_paused = False
        self._event(f"Mission accepted: {len(items)} items")
        if flying_it:
            self._start_hold(FlightMode.HOLD)
        return M.MAV_MISSION_ACCEPTED, ""

    def start_mission(self) -> CommandResult:
        """Fly the mission from its current item (from the start if it had finished)."""
        if not self._plan.items:
            return CommandResult.denied("Mission denied: no mission")
        refused = self._blind_refusal("Mission")
        if refused is not None:
            return refused
        if self._plan.finished:
            self._plan.reset(0)
        resuming = self._mission_paused
        self._mission_paused = False
        self._set_mode(FlightMode.MISSION)
        if self.airborne:
            self._mission_next_item(resume=resuming)
        elif self._armed and self._ground == Ground.IDLE:
            self._on_ground_armed()
        return CommandResult.ok()

    def pause(self) -> CommandResult:
        """Pause a mission (Hold where it is); `resume` continues the current item."""
        if self._mode != FlightMode.MISSION:
            return CommandResult.rejected("pause rejected: no mission running")
        return self.hold()

    def resume(self) -> CommandResult:
        if not self._mission_paused:
            return CommandResult.rejected("resume rejected: no paused mission")
        return self.start_mission()

    def set_current_item(self, seq: int) -> CommandResult:
        """Jump to item `seq` (MISSION_SET_CURRENT); flown at once when in Mission mode."""
        n = len(self._plan)
        if not (0 <= seq < n):
            return CommandResult.denied(f"item {seq} not in [0, {n - 1}]")
        self._plan.current = int(seq)
        self._plan.finished = False
        self._event(f"Mission current item {seq}")
        if self._mode == FlightMode.MISSION and self.airborne:
            self._mission_next_item()
        return CommandResult.ok()

    def _peek_mission_nav(self) -> int | None:
        """The next nav item index without changing DO_JUMP counters."""
        saved = (self._plan.current, dict(self._plan.jumps_done), self._plan.finished)
        idx, _ = self._plan.resolve()
        self._plan.current, self._plan.jumps_done, self._plan.finished = saved[0], saved[1], saved[2]
        return idx

    def _mission_z(self, it: MissionItem) -> float:
        tgt = item_target(it, self._frame_ctx())
        if math.isfinite(tgt[2]):
            return tgt[2]
        return self._liftoff_z_for(None)

    def _mission_next_item(self, resume: bool = False) -> None:
        """Start the current item (running DO items on the way); `resume` re-flies it after a
        pause without reporting it reached twice."""
        if not resume:
            self._reached_current = False
        idx, speeds = self._plan.resolve()
        for sp in speeds:
            self.set_speed(sp.param2, int(sp.param1))
        if idx is None:
            self._event("Mission finished")
            self._phase = Phase.LOITER
            self._traj = plan_hold(self._t, self._ref, self._limits())
            self._target = None
            return
        it = self._plan.items[idx]
        self._event(f"Mission item {idx}: {command_name(it.command)}")
        if it.command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self._start_rtl()
            return
        tgt = item_target(it, self._frame_ctx())
        cur = self._ref.pos
        target = (cur[0] if math.isnan(tgt[0]) else tgt[0], cur[1] if math.isnan(tgt[1]) else tgt[1],
                  cur[2] if math.isnan(tgt[2]) else tgt[2])
        yaw = None if math.isnan(it.param4) else wrap_pi(-math.radians(it.param4))  # compass → NWU
        if it.command == M.MAV_CMD_NAV_TAKEOFF:
            z = target[2] if math.isfinite(tgt[2]) else self._liftoff_z_for(None)
            self._fly_to((cur[0], cur[1], max(z, cur[2])), yaw, Phase.CLIMB)
            self._acc_rad = math.inf
        elif it.command in (M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_TIME,
                            M.MAV_CMD_NAV_LOITER_UNLIM):
            self._fly_to(target, yaw, Phase.GOTO)
            r = it.param2 if it.command == M.MAV_CMD_NAV_WAYPOINT and it.param2 > 0 else 0.0
            self._acc_rad = r if r > 0 else self.params.get_float("MIS_ACC_RAD")
        elif it.command == M.MAV_CMD_NAV_LAND:
            if math.isnan(tgt[0]) or math.isnan(tgt[1]) or math.hypot(target[0] - cur[0], target[1] - cur[1]) < 0.05:
                self._start_descent()
            else:
                self._fly_to((target[0], target[1], cur[2]), yaw, Phase.GOTO)
                self._acc_rad = self.params.get_float("MIS_ACC_RAD")

    def _mission_tick(self) -> None:
        if self._plan.finished or not self._plan.items:
            return
        it = self._plan.items[self._plan.current]
        t = self._t
        if self._phase in (Phase.GOTO, Phase.CLIMB):
            if self._traj is not None and self._traj.done(t) and self._vehicle_at_target():
                if it.command == M.MAV_CMD_NAV_LAND:
                    self._start_descent()
                    return
                self._reached_item(it.seq)
                if it.command == M.MAV_CMD_NAV_LOITER_UNLIM:
                    self._phase = Phase.LOITER
                    return
                hold = it.param1 if it.command in (M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_TIME) else 0.0
                self._phase = Phase.HOLD
                self._phase_until = t + max(hold, 0.0)
        if self._phase == Phase.HOLD and t >= self._phase_until:
            if not it.autocontinue:
                self._phase = Phase.LOITER
                self._event(f"Mission item {it.seq}: waiting (autocontinue off)")
                return
            self._plan.current = it.seq + 1
            self._mission_next_item()

    def _mission_liftoff_done(self) -> None:
        """The lift-off climb of a mission ended: a take-off item is reached; otherwise fly the
        current item from here."""
        idx = self._peek_mission_nav()
        if idx is not None and self._plan.items[idx].command == M.MAV_CMD_NAV_TAKEOFF:
            _, speeds = self._plan.resolve()
            for sp in speeds:
                self.set_speed(sp.param2, int(sp.param1))
            self._reached_item(idx)
            self._plan.current = idx + 1
        self._mission_next_item()

    def _reached_item(self, seq: int) -> None:
        if self._reached_current:
            return
        self._reached_current = True
        self._reached.append(seq)
        self._event(f"Mission item {seq} reached")

    def _vehicle_at_target(self) -> bool:
        if self._target is None or self._meas is None:
            return True
        p = self._meas.pos
        dxy = math.hypot(p[0] - self._target[0], p[1] - self._target[1])
        dz = abs(p[2] - self._target[2])
        return dxy <= self._acc_rad and dz <= self.params.get_float("MIS_ACC_ALT")

    def _mission_fence_check(self, items: list[MissionItem]) -> FenceCheck:
        ctx = self._frame_ctx()
        for it in items:
            if not it.is_nav or it.command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
                continue
            tgt = item_target(it, ctx)
            why = self.target_violation(*tgt)
            if why is not None:
                code = M.MAV_MISSION_INVALID_PARAM7 if "GF_MAX_VER_DIST" in why else M.MAV_MISSION_DENIED
                return FenceCheck(code, f"item {it.seq} ({command_name(it.command)}) outside the geofence: {why}", it.seq)
        return FenceCheck(M.MAV_MISSION_ACCEPTED)
