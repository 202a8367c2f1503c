"""The mission mode: flying the accepted mission's items (the store and the items are
`mission.py`): take-off, waypoints with acceptance radius and hold time, loiter, land, Return,
DO_JUMP / DO_CHANGE_SPEED on the way, pause and resume, MISSION_ITEM_REACHED.

It owns the plan, the pause flag and the per-item phase, target and trajectory (mode_base.py);
a Return item flies the base mode's Return task, a Land item its descent.
"""

from __future__ import annotations

import logging
import math

from autopilot.control.types import Reference
from autopilot.guidance import wrap_pi

from . import parameters as P
from .common import SEV_WARN, M
from .geofence import FenceCheck
from .mission import MissionItem, MissionPlan, command_name, item_target, validate_mission
from .mode_base import Liftoff, Mode, ModeHost, ModeTick, Phase
from .modes import FlightMode

log = logging.getLogger(__name__)

_RTL_PHASES = (Phase.RTL_CLIMB, Phase.RTL_CRUISE, Phase.RTL_DELAY)


class MissionMode(Mode):
    """See the module docstring."""

    def __init__(self, host: ModeHost) -> None:
        super().__init__(FlightMode.MISSION, host)
        self.plan = MissionPlan()
        self.paused = False  # paused by Hold; `resume` continues the current item
        self._reached_current = False  # the current item's "reached" was already reported

    # ---- the store ------------------------------------------------------------------------
    def accept(self, items: list[MissionItem]) -> tuple[bool, int, str]:
        """Validate a mission and, if it is good, make it the plan: (accepted, result, reason)."""
        h = self.host
        chk = validate_mission(items, h.frame_ctx(), P.mission_limits(h.params))
        ok, result, reason = chk.ok, chk.result, chk.reason
        if ok:  # a FenceCheck, not a MissionCheck: its own variable (a compiled local is typed)
            fence = self._fence_check(items)
            ok, result, reason = fence.ok, fence.result, fence.reason
        if not ok:
            h.event(f"Mission rejected: {reason}", SEV_WARN)
            return False, result, reason
        start = next((i for i, it in enumerate(items) if it.current), 0)
        self.plan = MissionPlan(items)
        self.plan.reset(start)
        self.paused = False
        h.event(f"Mission accepted: {len(items)} items")
        return True, M.MAV_MISSION_ACCEPTED, ""

    def _fence_check(self, items: list[MissionItem]) -> FenceCheck:
        h = self.host
        ctx = h.frame_ctx()
        for it in items:
            if not it.is_nav or it.command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
                continue
            tgt = item_target(it, ctx)
            why = h.target_violation(*tgt)
            if why is not None:
                code = M.MAV_MISSION_INVALID_PARAM7 if "GF_MAX_VER_DIST" in why else M.MAV_MISSION_DENIED
                return FenceCheck(code, f"item {it.seq} ({command_name(it.command)}) outside the geofence: {why}", it.seq)
        return FenceCheck(M.MAV_MISSION_ACCEPTED)

    def set_paused(self, paused: bool) -> None:
        self.paused = paused

    def prepare_start(self) -> bool:
        """Before flying: from the start if it had finished; True if it resumes a pause."""
        if self.plan.finished:
            self.plan.reset(0)
        resuming = self.paused
        self.paused = False
        return resuming

    def set_current(self, seq: int) -> None:
        self.plan.current = int(seq)
        self.plan.finished = False

    # ---- the life of the mode ---------------------------------------------------------------
    def activate(self, t: float, from_ref: Reference) -> None:
        """Entered by `start_mission` (which flies the current item), never by a plain change."""

    def liftoff_z(self) -> float | None:
        plan = self.plan
        if not plan.items or plan.finished:
            return None
        idx = self._peek_nav()
        if idx is None:
            return None
        it = plan.items[idx]
        if it.command == M.MAV_CMD_NAV_TAKEOFF:
            return self._item_z(it)
        if it.command in (M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_RETURN_TO_LAUNCH):
            return None
        return self.host.liftoff_z_for(None)

    def lifted_off(self, t: float, ref: Reference, z: float) -> Liftoff:
        self.fly_to(t, ref, (ref.pos[0], ref.pos[1], z), None, Phase.CLIMB)
        return Liftoff.CLIMB

    def update(self, tick: ModeTick) -> Reference | None:
        t, ref = tick.t, tick.ref
        if tick.liftoff_done:
            self._liftoff_done(t, ref)
            return self.reference(t)
        if not self.paused:
            self._tick(t, ref)
        if self.phase in _RTL_PHASES:
            self.return_tick(t, ref)
        return self.reference(t)

    def touched_down(self) -> None:
        plan = self.plan
        if plan.items and not plan.finished:
            it = plan.items[plan.current]
            if it.command in (M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_RETURN_TO_LAUNCH):
                self._reached(it.seq)
            plan.finished = True
            self.host.event("Mission finished")

    # ---- the items --------------------------------------------------------------------------
    def _peek_nav(self) -> int | None:
        """The next nav item index without changing DO_JUMP counters."""
        plan = self.plan
        saved = (plan.current, dict(plan.jumps_done), plan.finished)
        idx, _ = plan.resolve()
        plan.current, plan.jumps_done, plan.finished = saved[0], saved[1], saved[2]
        return idx

    def _item_z(self, it: MissionItem) -> float:
        tgt = item_target(it, self.host.frame_ctx())
        if math.isfinite(tgt[2]):
            return tgt[2]
        return self.host.liftoff_z_for(None)

    def next_item(self, t: float, ref: Reference, resume: bool = False) -> None:
        """Start the current item (running DO items on the way); `resume` re-flies it after a
        pause without reporting it reached twice."""
        h = self.host
        if not resume:
            self._reached_current = False
        idx, speeds = self.plan.resolve()
        for sp in speeds:
            h.set_speed(sp.param2, int(sp.param1))
        if idx is None:
            h.event("Mission finished")
            self.hold_here(t, ref)
            return
        it = self.plan.items[idx]
        h.event(f"Mission item {idx}: {command_name(it.command)}")
        if it.command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self.start_return(t, ref)
            return
        tgt = item_target(it, h.frame_ctx())
        cur = ref.pos
        target = (cur[0] if math.isnan(tgt[0]) else tgt[0], cur[1] if math.isnan(tgt[1]) else tgt[1],
                  cur[2] if math.isnan(tgt[2]) else tgt[2])
        yaw = None if math.isnan(it.param4) else wrap_pi(-math.radians(it.param4))  # compass → NWU
        if it.command == M.MAV_CMD_NAV_TAKEOFF:
            z = target[2] if math.isfinite(tgt[2]) else h.liftoff_z_for(None)
            self.fly_to(t, ref, (cur[0], cur[1], max(z, cur[2])), yaw, Phase.CLIMB)
            self.acc_rad = math.inf
        elif it.command in (M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_TIME,
                            M.MAV_CMD_NAV_LOITER_UNLIM):
            self.fly_to(t, ref, target, yaw, Phase.GOTO)
            r = it.param2 if it.command == M.MAV_CMD_NAV_WAYPOINT and it.param2 > 0 else 0.0
            self.acc_rad = r if r > 0 else h.params.get_float("MIS_ACC_RAD")
        elif it.command == M.MAV_CMD_NAV_LAND:
            if math.isnan(tgt[0]) or math.isnan(tgt[1]) or math.hypot(target[0] - cur[0], target[1] - cur[1]) < 0.05:
                self.descend(t, ref)
            else:
                self.fly_to(t, ref, (target[0], target[1], cur[2]), yaw, Phase.GOTO)
                self.acc_rad = h.params.get_float("MIS_ACC_RAD")

    def _tick(self, t: float, ref: Reference) -> None:
        plan = self.plan
        if plan.finished or not plan.items:
            return
        it = plan.items[plan.current]
        if self.phase in (Phase.GOTO, Phase.CLIMB):
            if self.traj is not None and self.traj.done(t) and self._at_target():
                if it.command == M.MAV_CMD_NAV_LAND:
                    self.descend(t, ref)
                    return
                self._reached(it.seq)
                if it.command == M.MAV_CMD_NAV_LOITER_UNLIM:
                    self.phase = Phase.LOITER
                    return
                hold = it.param1 if it.command in (M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_TIME) else 0.0
                self.phase = Phase.HOLD
                self.phase_until = t + max(hold, 0.0)
        if self.phase == Phase.HOLD and t >= self.phase_until:
            if not it.autocontinue:
                self.phase = Phase.LOITER
                self.host.event(f"Mission item {it.seq}: waiting (autocontinue off)")
                return
            plan.current = it.seq + 1
            self.next_item(t, ref)

    def _liftoff_done(self, t: float, ref: Reference) -> None:
        """The lift-off climb ended: a take-off item is reached; otherwise fly the current item
        from here."""
        plan = self.plan
        idx = self._peek_nav()
        if idx is not None and plan.items[idx].command == M.MAV_CMD_NAV_TAKEOFF:
            _, speeds = plan.resolve()
            for sp in speeds:
                self.host.set_speed(sp.param2, int(sp.param1))
            self._reached(idx)
            plan.current = idx + 1
        self.next_item(t, ref)

    def _reached(self, seq: int) -> None:
        if self._reached_current:
            return
        self._reached_current = True
        self.host.reached_item(seq)

    def _at_target(self) -> bool:
        m = self.host.meas
        if self.target is None or m is None:
            return True
        p = m.pos
        dxy = math.hypot(p[0] - self.target[0], p[1] - self.target[1])
        dz = abs(p[2] - self.target[2])
        return dxy <= self.acc_rad and dz <= self.host.params.get_float("MIS_ACC_ALT")
