"""The failsafe supervisor: the failsafe table's conditions (one method per row of
`failsafe.FAILSAFES`, in the table's order), the geofence the fence row checks and every field
those rows keep (timers, the frozen-measurement key, the last good measurement, the GCS clock).

Why an object of its own (PX4's failsafe framework beside its Commander): the rows are tested
without a commander (tests/unit/test_failsafe_supervisor.py), and no other part writes their
state. Each tick the commander hands it a snapshot (`FailsafeTick`); a row whose action is due
returns a `FailsafeAction` to the commander's `FailsafeHost.apply`, which applies it (mode
change, blind descent, disarm) and answers with the snapshot as it is after the action, so the
rows after it see what the earlier row did — in the table's order, as before.
"""

from __future__ import annotations

import logging
import math
from typing import Any, Protocol

from autopilot.estimation.faults import FAULT_POSITION, fault_text
from autopilot.params import ParamRegistry
from autopilot.sensors import SensorInput

from . import parameters as P
from .common import FENCE_PERIOD, SEV_CRIT, SEV_INFO, SEV_WARN, M, Vec3, finite3, meas_finite
from .descend_mode import LevelTrim
from .failsafe import SPECS, Action, Due, FailsafeMonitor
from .geofence import FenceLimits, Geofence, parse_fence
from .gyro_bias import GyroBias
from .manual_input import RCL_HOLD, RCL_LAND, RCL_RETURN, RCL_TERMINATE, define_manual_params
from .mission import MissionItem
from .modes import FlightMode

log = logging.getLogger(__name__)

# parameters the rows read every tick: a plain dict refreshed on any change
_TICK_PARAMS = ("COM_DL_LOSS_T", "COM_MEAS_TMO", "COM_MEAS_FRZ_T", "COM_MEAS_REC_T", "COM_OF_LOSS_T",
                "COM_OBL_RTL_T", "COM_SAT_T", "BAT_LOW_THR", "BAT_CRIT_THR", "NAV_DLL_ACT", "COM_RC_LOSS_T",
                "NAV_RCL_ACT")
#: NAV_RCL_ACT (PX4's values) → the table's action
_RCL_ACTIONS = {RCL_HOLD: Action.HOLD, RCL_RETURN: Action.RETURN, RCL_LAND: Action.LAND,
                RCL_TERMINATE: Action.TERMINATE}

END_BLIND = "end_blind"  # FailsafeAction.key: the measurement is good again, end the blind descent
END_DESCEND = "end_descend"  # FailsafeAction.key: the position is valid again, Descend becomes Land


class FrozenMeasurement:
    """The frozen-measurement test of row `meas_loss`: how long the state sample has not changed
    while the IMU has (a simulator link repeating one sample while the vehicle moves)."""

    def __init__(self) -> None:
        self._key: tuple[Vec3, Vec3, Vec3, Vec3] | None = None  # (pos, vel, euler, rates) last changed
        self._t = math.nan  # sample time of the last state sample
        self._since = 0.0
        self._gyro: Vec3 | None = None
        self._imu_moved = False

    def frozen_for(self, t: float, m: SensorInput) -> float:
        """[s] the state has been frozen while the IMU moved (0 when it has not moved)."""
        gyro = m.gyro
        if m.t != self._t:  # a new state sample
            self._t = m.t
            k = self._key
            if k is None or m.pos != k[0] or m.vel != k[1] or m.euler != k[2] or m.rates != k[3]:
                self._key = (m.pos, m.vel, m.euler, m.rates)
                self._since = t
                self._gyro = gyro
                self._imu_moved = False
        if gyro is not None and gyro != self._gyro:
            self._imu_moved = True
        return t - self._since if self._imu_moved else 0.0


class FailsafeTick:
    """What the rows read of the commander, at the start of a tick or right after an action."""

    __slots__ = ("t", "meas", "tick_fin", "link_ok", "armed", "flying", "mode", "home", "battery",
                 "saturated", "blind", "ofb_t", "rc_t", "sticks")

    def __init__(self, t: float, meas: SensorInput, tick_fin: bool | None, link_ok: bool, armed: bool,
                 flying: bool, mode: FlightMode, home: Vec3 | None, battery: float, saturated: bool,
                 blind: bool, ofb_t: float, rc_t: float = -math.inf, sticks: bool = False) -> None:
        self.t = t
        self.meas = meas
        self.tick_fin = tick_fin  # the measurement all finite (None: not checked in a tick)
        self.link_ok = link_ok
        self.armed = armed
        self.flying = flying  # armed and airborne (the rows' "in the air")
        self.mode = mode
        self.home = home
        self.battery = battery  # remaining fraction (NaN: unknown)
        self.saturated = saturated
        self.blind = blind  # a blind descent is flown
        self.ofb_t = ofb_t  # when the last offboard setpoint arrived
        self.rc_t = rc_t  # when the last stick input arrived (−inf: never)
        self.sticks = sticks  # the mode flies the sticks (Position piloted, Altitude)


class FailsafeAction:
    """An action due now: the row (`key`, or END_BLIND), the table's action, the detail text,
    the announcement title when not the row's own (`legacy`), `force` past the priority check."""

    __slots__ = ("key", "action", "detail", "legacy", "force")

    def __init__(self, key: str, action: int, detail: str, legacy: str | None = None,
                 force: bool = False) -> None:
        self.key = key
        self.action = action
        self.detail = detail
        self.legacy = legacy
        self.force = force


class FailsafeHost(Protocol):
    """The side that applies actions (the commander; a recorder in the unit tests)."""

    def apply(self, action: FailsafeAction) -> FailsafeTick:
        """Apply `action`; return the snapshot as it is after it."""

    def event(self, text: str, severity: int) -> None:
        """Announce (STATUSTEXT)."""


class FailsafeSupervisor:
    """The failsafe rows and their state (see the module docstring)."""

    def __init__(self, params: ParamRegistry) -> None:
        self.params = params
        define_manual_params(params)  # COM_RC_LOSS_T, NAV_RCL_ACT (manual_input.py)
        self.monitor = FailsafeMonitor(params)  # the episodes (failsafe.py)
        self.fence = Geofence()
        self._fence_t = -math.inf  # last geofence check (checked at FENCE_PERIOD)
        self._fence_breach: str | None = None
        self.gcs_seen = False
        self.gcs_t = -math.inf
        self._sat_time = 0.0  # leaky saturated time [s]
        self._meas_good_since: float | None = None
        self._frozen = FrozenMeasurement()
        self.last_good: SensorInput | None = None  # the blind descent starts from it
        self.gyro_bias = GyroBias()  # b̂g of the good measurements (the blind descent takes it out)
        self.level_trim = LevelTrim()  # "level" in the estimate while the position is valid (Descend)
        self._last_t = 0.0
        self._ofb_fs_mode: FlightMode | None = None
        self._ofb_escalated = False
        self._rcl_fs_mode: FlightMode | None = None  # the mode the RC-loss action put us in
        self._rcl = self.monitor.state["rc_loss"]  # its row's state (read every tick)
        self.est_status: Any = None  # the estimator's status (attach_estimator); None: none attached
        self._sensor_faults_said: tuple[str, ...] = ()  # the estimator's sensor faults announced
        self._gsf_resets_said = 0  # the estimator's emergency yaw resets announced
        # why the flight was terminated ('' : it was not): arming is refused until the autopilot
        # restarts, as on PX4 (a termination is latched; docs/safety.md)
        self.terminated_by = ""
        self._p: dict[str, float] = {}
        self._refresh()
        params.on_change(None, lambda *_: self._refresh())

    def _refresh(self) -> None:
        g = self.params.get_float
        self._p = {n: g(n) for n in _TICK_PARAMS}

    # ---- inputs between ticks ---------------------------------------------------------------
    def gcs_heartbeat(self, t: float) -> None:
        self.gcs_seen = True
        self.gcs_t = t

    def attach_estimator(self, status: object) -> None:
        self.est_status = status

    def set_fence(self, items: list[MissionItem], origin: Any, host: FailsafeHost) -> tuple[int, str]:
        """Validate and accept fence items, replacing the old fence, or refuse them whole."""
        fence, chk = parse_fence(list(items), origin)
        if fence is None:
            host.event(f"Geofence rejected: {chk.reason}", SEV_WARN)
            return chk.result, chk.reason
        self.fence = fence
        self._fence_t = -math.inf
        if chk.reason:  # accepted with a note (geofence.parse_fence: a zero-radius circle)
            host.event(f"Geofence: {chk.reason}", SEV_WARN)
        if fence.items:
            host.event(f"Geofence accepted: {len(fence.polygons)} polygons, {len(fence.circles)} circles", SEV_INFO)
        else:
            host.event("Geofence cleared", SEV_INFO)
        return M.MAV_MISSION_ACCEPTED, ""

    def fence_limits(self) -> FenceLimits:
        g = self.params.get_float
        return FenceLimits(g("GF_MAX_HOR_DIST"), g("GF_MAX_VER_DIST"))

    @staticmethod
    def fence_home(home: Vec3 | None, meas: SensorInput | None) -> Vec3 | None:
        if home is not None:
            return home
        if meas is not None and finite3(meas.pos):
            return meas.pos  # home will be set here at arming
        return None

    def target_violation(self, x: float, y: float, z: float, home: Vec3 | None) -> str | None:
        """Why a target (local NWU; NaN = that part unknown) is outside the geofence or its
        limits around `home` (the fence's home: `fence_home`), or None if it is allowed."""
        lim = self.fence_limits()
        if math.isfinite(z) and home is not None and lim.max_ver > 0.0 and z - home[2] > lim.max_ver:
            return f"{z - home[2]:.1f} m above home > GF_MAX_VER_DIST {lim.max_ver:g} m"
        if not (math.isfinite(x) and math.isfinite(y)):
            return None
        return self.fence.violation((x, y, home[2] if home is not None else 0.0), home,
                                    FenceLimits(lim.max_hor, 0.0))

    # ---- the tick ---------------------------------------------------------------------------
    def tick(self, s: FailsafeTick, host: FailsafeHost) -> None:
        """Evaluate every row of the table (failsafe.FAILSAFES) and hand over what is due.

        The measurement row goes first (its blind descent or disarm outranks the others); the
        rest see whether the vehicle was flying when the tick began. A row whose condition does
        not hold and that is not active is skipped without calling `FailsafeMonitor.condition`
        (which would do nothing), and its detail text is built only while the condition holds.
        """
        t = s.t
        flying = s.flying
        dt = t - self._last_t if t > self._last_t else 0.0
        self._last_t = t
        s = self._row_meas_loss(s, host)
        # A row whose condition cannot hold now and that is not active (nor acted) does nothing:
        # its call is skipped (a hover runs every row each tick). Each guard is the row's own
        # condition, weakened, so the flight is the same bit for bit.
        st = self.monitor.state
        if self.gcs_seen or st["gcs_loss"].active:
            s = self._row_gcs_loss(s, host)
        ofb = st["offboard_loss"]
        if ofb.active or ofb.acted or s.mode is FlightMode.OFFBOARD:
            s = self._row_offboard_loss(s, host)
        if s.sticks or self._rcl.active:
            s = self._row_rc_loss(s, host)
        fence_t = self._fence_t
        if not (flying and s.tick_fin and self._fence_breach is None and fence_t <= t
                and t - fence_t < FENCE_PERIOD and not st["geofence"].active):
            s = self._row_geofence(s, host)  # (skipped: flying between two checks, no breach)
        b = s.battery
        p = self._p
        if b < p["BAT_LOW_THR"] or b < p["BAT_CRIT_THR"] or st["battery_low"].active \
                or st["battery_crit"].active:  # NaN (no battery yet) compares False
            s = self._row_battery(s, host)
        if flying and (s.saturated or self._sat_time != 0.0) or st["authority"].active:
            s = self._row_authority(s, dt, host)
        elif not flying:
            self._sat_time = 0.0  # what the row does on the ground
        s = self._row_attitude(s, host)  # unguarded: it keeps its own timers (failure_detector)
        if self.est_status is not None:
            self._row_estimator(s, host)

    def _act(self, host: FailsafeHost, s: FailsafeTick, due: Due, legacy: str | None = None,
             force: bool = False) -> FailsafeTick:
        """Mark the row acted and have the host apply it; a Terminate applied is latched here."""
        self.monitor.mark_acted(due.key, s.t, Action(due.action))
        armed = s.armed
        after = host.apply(FailsafeAction(due.key, due.action, due.detail, legacy, force))
        if due.action == Action.TERMINATE and armed:
            self.monitor.set_terminated(True)  # HEARTBEAT MAV_STATE_FLIGHT_TERMINATION until a restart
            title = SPECS[due.key].title
            self.terminated_by = f"{title}: {due.detail}" if due.detail else title
        return after

    def _row_estimator(self, s: FailsafeTick, host: FailsafeHost) -> FailsafeTick:
        """Rows `gps_loss` (dead reckoning while flying → warn, then COM_GPS_LOSS_ACT after
        COM_GPS_LOSS_T), `pos_invalid` (beyond EKF2_NOAID_TOUT → Descend), `est_sensor` and
        `est_fault` (diverged while armed → COM_EST_ACT)."""
        es = self.est_status
        texts = es.sensor_faults
        if texts != self._sensor_faults_said:  # the sensor checks' findings: new, and cleared
            said = self._sensor_faults_said
            for f in texts:
                if f not in said:
                    host.event(f + ("!" if "#0 fail" in f else ""), SEV_CRIT if "#0 fail" in f else SEV_WARN)
            for f in said:
                if f not in texts:
                    host.event(f"{f.split(' fail')[0]} recovered" if "#0 fail" in f else f"{f}: cleared", SEV_INFO)
            self._sensor_faults_said = texts
        if es.gsf_reset_count != self._gsf_resets_said:  # a yaw reset to the GSF (emergency_yaw.py)
            if es.gsf_reset_count > self._gsf_resets_said:
                host.event(es.gsf_reset_text, SEV_WARN)
            self._gsf_resets_said = es.gsf_reset_count
        fs = self.monitor
        faults: int = es.faults
        pos_fault = s.flying and faults & FAULT_POSITION != 0
        dr = s.flying and es.dead_reckoning
        if dr or pos_fault or fs.state["gps_loss"].active:
            why = (f"dead reckoning for {es.aiding_lost_s:.1f} s" if dr else
                   f"{fault_text(faults & FAULT_POSITION)} faulty" if pos_fault else "")
            due = fs.condition("gps_loss", s.t, dr or pos_fault, why)
            if due is not None:
                s = self._act(host, s, due)
        s = self._row_pos_invalid(s, host)
        other = s.armed and faults & ~FAULT_POSITION != 0
        if other or fs.state["est_sensor"].active:
            due = fs.condition("est_sensor", s.t, other,
                               f"{fault_text(faults & ~FAULT_POSITION)} innovations rejected" if other else "")
            if due is not None:
                s = self._act(host, s, due)
        bad = s.armed and es.diverged
        if bad or fs.state["est_fault"].active:
            due = fs.condition("est_fault", s.t, bad, "covariance or state out of bounds" if bad else "")
            if due is not None:
                s = self._act(host, s, due)
        return s

    def _row_pos_invalid(self, s: FailsafeTick, host: FailsafeHost) -> FailsafeTick:
        """Row `pos_invalid` (PX4: the local position's xy_valid drops after EKF2_NOAID_TOUT of
        dead reckoning): the host flies Descend where a mode needs the position; valid again
        while descending: Land there (END_DESCEND)."""
        es = self.est_status
        st = self.monitor.state["pos_invalid"]
        lost = (s.armed and es.dead_reckoning
                and es.aiding_lost_s > self.params.get_float("EKF2_NOAID_TOUT"))
        if not (lost or st.active):
            if s.flying and not es.dead_reckoning and s.tick_fin:
                m = s.meas
                self.level_trim.update(s.t, m.euler[0], m.euler[1], m.vel[0], m.vel[1])
            return s
        was = st.active
        due = self.monitor.condition("pos_invalid", s.t, lost,
                                     f"dead reckoning for {es.aiding_lost_s:.1f} s" if lost else "")
        if due is not None:
            s = self._act(host, s, Due(due.key, Action.LAND, due.detail))
        elif was and not lost and s.flying and s.mode is FlightMode.DESCEND:
            s = host.apply(FailsafeAction(END_DESCEND, int(Action.LAND), ""))
        return s

    def position_lost(self) -> bool:
        """The `pos_invalid` row holds: no horizontal position to fly on."""
        return self.monitor.state["pos_invalid"].active

    def _row_meas_loss(self, s: FailsafeTick, host: FailsafeHost) -> FailsafeTick:
        """Row `meas_loss`: stale, non-finite or frozen measurement → blind descent in the air,
        disarm on the ground; good again for COM_MEAS_REC_T ends the blind descent (Land)."""
        t, m = s.t, s.meas
        p = self._p
        fs = self.monitor
        bad = self.meas_problem(s)
        if bad is None:
            if self._meas_good_since is None:
                self._meas_good_since = t
            self.last_good = m
            self.gyro_bias.update(t, m.gyro, m.rates)
        else:
            self._meas_good_since = None
        recovering = (s.blind and bad is None
                      and t - self._meas_good_since < p["COM_MEAS_REC_T"])  # type: ignore[operator]
        cond = s.armed and (bad is not None or recovering)
        if cond or fs.state["meas_loss"].active:
            due = fs.condition("meas_loss", t, cond, bad or "")
            if due is not None:
                s = self._act(host, s, due)
        if s.blind and not cond:
            s = host.apply(FailsafeAction(END_BLIND, int(Action.LAND), ""))
        return s

    def meas_problem(self, s: FailsafeTick) -> str | None:
        """Why the state measurement cannot be flown on (None: it is fine)."""
        m = s.meas
        t = s.t
        fin = s.tick_fin
        if fin is None:  # called outside a tick
            fin = meas_finite(m)
        if not fin:
            return "not finite"
        if not s.link_ok:
            return "simulator link not healthy"
        p = self._p
        age = t - m.t
        if age > p["COM_MEAS_TMO"]:
            return f"stale: {age:.2f} s old > COM_MEAS_TMO {p['COM_MEAS_TMO']:g} s"
        frozen = self._frozen.frozen_for(t, m)
        if s.flying and frozen >= p["COM_MEAS_FRZ_T"]:
            return f"frozen for {frozen:.2f} s while the IMU moves"
        return None

    def _row_gcs_loss(self, s: FailsafeTick, host: FailsafeHost) -> FailsafeTick:
        """Row `gcs_loss`: no GCS HEARTBEAT for COM_DL_LOSS_T in the air, once a GCS was seen;
        disabled (never holds) with NAV_DLL_ACT = 0, PX4's default."""
        fs = self.monitor
        t = s.t
        since = t - self.gcs_t
        holds = (self.gcs_seen and s.flying and since > self._p["COM_DL_LOSS_T"]
                 and self._p["NAV_DLL_ACT"] != float(Action.NONE))
        if holds or fs.state["gcs_loss"].active:
            due = fs.condition("gcs_loss", t, holds, f"no GCS heartbeat for {since:.1f} s" if holds else "")
            if due is not None:
                s = self._act(host, s, due)
        return s

    def _row_offboard_loss(self, s: FailsafeTick, host: FailsafeHost) -> FailsafeTick:
        """Row `offboard_loss`: no setpoint for COM_OF_LOSS_T in Offboard (or in the fallback it
        put us in) → COM_OBL_ACT, then Return after COM_OBL_RTL_T if the stream is still lost."""
        p = self._p
        fs = self.monitor
        st = fs.state["offboard_loss"]
        t = s.t
        stale = t - s.ofb_t > p["COM_OF_LOSS_T"]
        in_fallback = st.acted and s.mode == self._ofb_fs_mode
        holds = s.flying and stale and (s.mode == FlightMode.OFFBOARD or in_fallback)
        due = None
        if holds or st.active:
            due = fs.condition("offboard_loss", t, holds,
                               f"no setpoint for {min(t - s.ofb_t, 1e9):.1f} s" if holds else "")
        if due is not None:
            act = int(self.params.get("COM_OBL_ACT"))
            due = Due(due.key, {P.OBL_HOLD: Action.HOLD, P.OBL_LAND: Action.LAND,
                                P.OBL_RETURN: Action.RETURN}[act], due.detail)
            s = self._act(host, s, due, legacy="Offboard setpoints lost")
            self._ofb_fs_mode = s.mode
            self._ofb_escalated = False
        elif (st.active and not self._ofb_escalated and st.action == Action.HOLD
              and s.mode == FlightMode.HOLD and fs.escalate_due("offboard_loss", t, p["COM_OBL_RTL_T"])):
            self._ofb_escalated = True
            s = self._act(host, s, Due("offboard_loss", Action.RETURN, "still lost"),
                          legacy="Offboard setpoints still lost", force=True)
            self._ofb_fs_mode = s.mode
        return s

    def _row_rc_loss(self, s: FailsafeTick, host: FailsafeHost) -> FailsafeTick:
        """Row `rc_loss` (PX4's manual control loss): in a mode that flies the sticks (or in the
        fallback it put us in), no stick input for COM_RC_LOSS_T while flying → NAV_RCL_ACT."""
        p = self._p
        fs = self.monitor
        st = fs.state["rc_loss"]
        t = s.t
        act = int(p["NAV_RCL_ACT"])
        age = t - s.rc_t
        stale = age > p["COM_RC_LOSS_T"]
        holds = (s.flying and stale and act in _RCL_ACTIONS
                 and (s.sticks or (st.acted and s.mode == self._rcl_fs_mode)))
        if st.active and not stale:
            host.event(f"Manual control regained after {t - st.since:.1f} s", SEV_INFO)
        if holds or st.active:
            due = fs.condition("rc_loss", t, holds, f"no stick input for {min(age, 1e9):.1f} s" if holds else "")
            if due is not None:
                s = self._act(host, s, Due(due.key, _RCL_ACTIONS[act], due.detail), legacy="Manual control lost")
                self._rcl_fs_mode = s.mode
        return s

    def _row_geofence(self, s: FailsafeTick, host: FailsafeHost) -> FailsafeTick:
        """Row `geofence`: the position (checked every FENCE_PERIOD of simulated time) outside
        the fence; Return becomes Land above GF_MAX_VER_DIST (the Return would climb)."""
        t, m = s.t, s.meas
        if s.flying and m is not None and (s.tick_fin or finite3(m.pos)):
            if t - self._fence_t >= FENCE_PERIOD or t < self._fence_t:
                self._fence_t = t
                self._fence_breach = self.fence.violation(m.pos, s.home, self.fence_limits())
        else:
            self._fence_breach = None
        breach = self._fence_breach
        fs = self.monitor
        if breach is not None or fs.state["geofence"].active:
            due = fs.condition("geofence", t, breach is not None, breach or "")
            if due is not None:
                if due.action == Action.RETURN and "GF_MAX_VER_DIST" in due.detail:
                    due = Due(due.key, Action.LAND, due.detail)  # above the altitude limit: land here
                s = self._act(host, s, due)
        return s

    def _row_battery(self, s: FailsafeTick, host: FailsafeHost) -> FailsafeTick:
        """Rows `battery_low`, `battery_crit`: remaining fraction below the threshold, latched
        while armed (the charge reads higher again once the load drops)."""
        p = self._p
        fs = self.monitor
        b = s.battery
        for key, thr in (("battery_low", "BAT_LOW_THR"), ("battery_crit", "BAT_CRIT_THR")):
            row = fs.state[key]
            low = math.isfinite(b) and b < p[thr]
            holds = low or (row.active and s.armed)  # latched while armed
            if holds or row.active:
                due = fs.condition(key, s.t, holds, f"{100 * b:.0f} % remaining" if holds and low else "")
                if due is not None:
                    s = self._act(host, s, due)
        return s

    def _row_authority(self, s: FailsafeTick, dt: float, host: FailsafeHost) -> FailsafeTick:
        """Row `authority`: leaky saturated time (up while the mixer saturates, down when not)
        above COM_SAT_T."""
        sat_t = self._p["COM_SAT_T"]
        if s.flying:
            self._sat_time += dt if s.saturated else -dt
            self._sat_time = min(max(self._sat_time, 0.0), 2.0 * sat_t)
        else:
            self._sat_time = 0.0
        fs = self.monitor
        row = fs.state["authority"]
        holds = self._sat_time > sat_t or (row.active and self._sat_time > 0.0)
        if holds or row.active:
            due = fs.condition("authority", s.t, holds, f"mixer saturated {self._sat_time:.1f} s" if holds else "")
            if due is not None:
                s = self._act(host, s, due)
        return s

    def _row_attitude(self, s: FailsafeTick, host: FailsafeHost) -> FailsafeTick:
        """Row `attitude` (failure_detector.py, PX4's failure detector): |φ| or |θ| beyond
        FD_FAIL_R / FD_FAIL_P for FD_FAIL_*_TTRI while flying → Terminate; with CBRK_FLIGHTTERM =
        121212 only a warning, except within COM_LKDOWN_TKO of lift-off (PX4's lockdown)."""
        fs = self.monitor
        fd = fs.attitude
        t = s.t
        if fs.terminated and s.armed:  # armed again after a termination
            fs.set_terminated(False)
        e = s.meas.euler
        failed = fd.update(t, e[0], e[1], s.flying)
        if failed or fs.state["attitude"].active:
            due = fs.condition("attitude", t, failed, fd.detail(t) if failed else "")
            if due is not None:
                act = Action.TERMINATE if fd.term_enabled or fd.in_lockdown_window(t) else Action.WARN
                s = self._act(host, s, Due(due.key, act, due.detail),
                              legacy=f"Critical failure detected ({due.detail})")
        return s

    # ---- arming ---------------------------------------------------------------------------
    def termination_refusal(self) -> str:
        return f"flight terminated ({self.terminated_by}): restart the autopilot to arm again"
