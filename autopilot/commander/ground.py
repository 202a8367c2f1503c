"""Ground phases: arming on the ground, spool-up, lift-off, touchdown, spool-down, auto-disarm.

Why: the paper's controller must not run against the ground, and motors should spin up visibly
before lift-off:

    disarmed ──arm──▶ IDLE (spool 0, controller held in reset)
    IDLE ──take-off / mission / offboard──▶ SPOOLUP (spool 0→1 over COM_SPOOLUP_T, still reset)
    SPOOLUP ──▶ AIRBORNE (modes fly; landed state TAKEOFF until the lift-off climb is done)
    AIRBORNE ──land detector──▶ SPOOLDOWN (spool 1→0, reset) ──▶ IDLE ──COM_DISARM_LAND──▶ disarmed
"""

from __future__ import annotations

import logging
import math

from .arming import Arming
from .modes import FlightMode, LandedState
from .state import Ground, M, Phase, finite3

log = logging.getLogger(__name__)


class GroundPhases(Arming):
    """The ground phases (a part of the commander's chain: state.py)."""

    @property
    def landed_state(self) -> LandedState:
        if not self._armed or self._ground in (Ground.IDLE, Ground.SPOOLDOWN):
            return LandedState.ON_GROUND
        if self._ground == Ground.SPOOLUP or self._climbing:
            return LandedState.TAKEOFF
        if self._phase == Phase.LANDING:
            return LandedState.LANDING
        return LandedState.IN_AIR

    def _on_ground_armed(self) -> None:
        """Armed on the ground in a mode that wants to fly: start the spool-up."""
        if not self._armed or self._ground != Ground.IDLE:
            return
        if self._mode == FlightMode.TAKEOFF:
            self._begin_liftoff(self._liftoff_z_for(self._pending_alt))
        elif self._mode == FlightMode.MISSION and self._plan.items and not self._plan.finished:
            idx = self._peek_mission_nav()
            if idx is None:
                return
            it = self._plan.items[idx]
            if it.command == M.MAV_CMD_NAV_TAKEOFF:
                self._begin_liftoff(self._mission_z(it))
            elif it.command in (M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_RETURN_TO_LAUNCH):
                return
            else:
                self._begin_liftoff(self._liftoff_z_for(None))
        elif self._mode == FlightMode.OFFBOARD:
            self._begin_liftoff(None)

    def _liftoff_z_for(self, alt_rel: float | None) -> float:
        alt = self.params.get_float("MIS_TAKEOFF_ALT") if alt_rel is None else alt_rel
        hz = self._home[2] if self._home is not None else (self._meas.pos[2] if self._meas else 0.0)
        return hz + alt

    def _begin_liftoff(self, z_target: float | None) -> None:
        """Spool up, then climb to z_target (None: no climb, the mode takes over)."""
        self._ground = Ground.SPOOLUP
        self._spool_t0 = self._t
        self._liftoff_z = math.nan if z_target is None else z_target
        self._climbing = True
        self._event("Spooling up")

    def _armed_tick(self, t: float) -> None:
        if self._ground is not Ground.AIRBORNE:  # idle, spool-up, spool-down (an airborne tick skips these)
            p = self._fsp
            T_spool = p["COM_SPOOLUP_T"]
            if self._ground == Ground.IDLE:
                self._ref = self._ref_at_measurement()
                self._spool = 0.0
                limit = p["COM_DISARM_LAND"] if self._flown else p["COM_DISARM_PRFLT"]
                if limit >= 0.0 and t - self._ground_since >= limit:
                    self._disarm("Disarmed: " + ("landed" if self._flown else "no take-off") + f" for {limit:g} s")
                return
            if self._ground == Ground.SPOOLUP:
                self._ref = self._ref_at_measurement()
                self._spool = min(1.0, (t - self._spool_t0) / T_spool)
                if self._spool >= 1.0:
                    self._ground = Ground.AIRBORNE
                    self._flown = True
                    self._event("Lift-off")
                    self._after_spoolup()
                    if self._ground != Ground.AIRBORNE:
                        return
                else:
                    return
            if self._ground == Ground.SPOOLDOWN:
                self._ref = self._ref_at_measurement()
                self._spool = max(0.0, 1.0 - (t - self._spool_t0) / T_spool)
                if self._spool <= 0.0:
                    self._ground = Ground.IDLE
                    self._ground_since = self._spool_t0
                return
        # ---- airborne ----
        self._spool = 1.0
        self._fly_tick(t)
        if self._mode is FlightMode.OFFBOARD:
            self._ref = self._ofb.step(t)
        elif self._traj is not None:
            self._ref = self._traj.sample(t)
        self._touchdown_check(t)

    def _after_spoolup(self) -> None:
        if self._mode == FlightMode.OFFBOARD:
            self._climbing = False
            self._ofb.reset(self._t, self._ref)
            if self._ofb_target is not None:
                self._ofb.set_target(self._ofb_target, self._ofb_t)
            return
        if self._mode not in (FlightMode.TAKEOFF, FlightMode.MISSION):
            # the mode changed during the spool-up (Hold, Land, ...): do not take off
            self._event("Take-off aborted")
            self._climbing = False
            self._ground = Ground.SPOOLDOWN
            self._spool_t0 = self._t
            return
        z = self._liftoff_z
        if not math.isfinite(z):
            z = self._liftoff_z_for(None)
        cur = self._ref.pos
        self._fly_to((cur[0], cur[1], z), None, Phase.CLIMB)
        self._climbing = True

    def _touchdown_check(self, t: float) -> None:
        m = self._meas
        if m is None or not (self._tick_fin or (finite3(m.pos) and finite3(m.vel))):
            return
        if self._climbing:
            self._detector.reset()
            return
        home = self._home  # the height above home of self._height(), inlined (every tick)
        alt_rel = m.pos[2] - (home[2] if home is not None else 0.0)
        es = self._est_status
        landed = self._detector.update(t, alt_rel, m.vel, self._thrust, self.hover_thrust, m.rates,
                                       self._ref.vel[2], es is None or not es.dead_reckoning)
        if not landed:
            return
        self._event("Landed")
        if self._mode == FlightMode.MISSION and self._plan.items and not self._plan.finished:
            it = self._plan.items[self._plan.current]
            if it.command in (M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_RETURN_TO_LAUNCH):
                self._reached_item(it.seq)
            self._plan.finished = True
            self._event("Mission finished")
        self._ground = Ground.SPOOLDOWN
        self._spool_t0 = t
        self._traj = None
        self._phase = Phase.NONE
        self._ref = self._ref_at_measurement()
        self._detector.reset()
