"""The failsafe table's conditions and actions: one method per row of
`failsafe.FAILSAFES`, in the table's order, plus the geofence the fence row checks and the blind
descent the measurement-loss row starts.

`failsafe.py` holds the rows (trigger, action parameter, clearing rule) and the episodes; this
module computes each row's condition from the commander's state and applies the due action.
"""

from __future__ import annotations

import logging
import math

from autopilot.estimation.faults import FAULT_POSITION, fault_text
from autopilot.sensors import SensorInput

from . import parameters as P
from .blind import BlindConfig
from .failsafe import ACTION_NAMES, BLIND_RANK, SPECS, Action, Due
from .geofence import FenceLimits, Geofence, parse_fence
from .mission import (
    MissionItem,
)
from .modes import FlightMode
from .state import (
    FENCE_PERIOD,
    SEV_CRIT,
    SEV_EMERG,
    SEV_WARN,
    CommanderState,
    Ground,
    M,
    Phase,
    Vec3,
    finite3,
    meas_finite,
)
from .types import CommandResult

log = logging.getLogger(__name__)


class FailsafeChecks(CommanderState):
    """The failsafe rows, geofence and blind descent (the chain's first part: state.py)."""

    def gcs_heartbeat(self, t: float | None = None) -> None:
        """A ground station's HEARTBEAT arrived (the MAVLink layer calls this for MAV_TYPE_GCS
        senders). `t` is on the commander's clock (simulator time); None = the last tick's time.
        The GCS-loss row counts from the first one (no GCS ever seen: no GCS failsafe)."""
        self._gcs_seen = True
        self._gcs_t = self._t if t is None else float(t)

    @property
    def fence(self) -> Geofence:
        return self._fence

    @property
    def blind_descent(self) -> bool:
        return self._blind is not None

    def set_fence(self, items: list[MissionItem]) -> tuple[int, str]:
        """Validate and accept fence items (mission_type FENCE), replacing the old fence, or
        refuse them whole: returns (MAV_MISSION_RESULT, reason). An empty list clears it."""
        fence, chk = parse_fence(list(items), self.origin)
        if fence is None:
            self._event(f"Geofence rejected: {chk.reason}", SEV_WARN)
            return chk.result, chk.reason
        self._fence = fence
        self._fence_t = -math.inf
        if chk.reason:  # accepted with a note (geofence.parse_fence: a zero-radius circle)
            self._event(f"Geofence: {chk.reason}", SEV_WARN)
        if fence.items:
            self._event(f"Geofence accepted: {len(fence.polygons)} polygons, {len(fence.circles)} circles")
        else:
            self._event("Geofence cleared")
        return M.MAV_MISSION_ACCEPTED, ""

    def fence_limits(self) -> FenceLimits:
        g = self.params.get_float
        return FenceLimits(g("GF_MAX_HOR_DIST"), g("GF_MAX_VER_DIST"))

    def _fence_home(self) -> Vec3 | None:
        if self._home is not None:
            return self._home
        if self._meas is not None and finite3(self._meas.pos):
            return self._meas.pos  # home will be set here at arming
        return None

    def target_violation(self, x: float, y: float, z: float) -> str | None:
        """Why a target (local NWU; NaN = that part unknown, not checked) is outside the
        geofence or its limits around home, or None if it is allowed."""
        home = self._fence_home()
        lim = self.fence_limits()
        if math.isfinite(z) and home is not None and lim.max_ver > 0.0 and z - home[2] > lim.max_ver:
            return f"{z - home[2]:.1f} m above home > GF_MAX_VER_DIST {lim.max_ver:g} m"
        if not (math.isfinite(x) and math.isfinite(y)):
            return None
        return self._fence.violation((x, y, home[2] if home is not None else 0.0), home,
                                     FenceLimits(lim.max_hor, 0.0))

    def _failsafe_tick(self, t: float, m: SensorInput) -> None:
        """Evaluate every row of the table (failsafe.FAILSAFES) and apply what is due.

        The measurement row goes first (its blind descent or disarm outranks the others); the
        rest see whether the vehicle was flying when the tick began. A row whose condition does
        not hold and that is not active is skipped without calling `FailsafeMonitor.condition`
        (which would do nothing), and its detail text is built only while the condition holds.
        """
        flying = self._armed and self._ground is Ground.AIRBORNE  # self.airborne, inlined
        dt = t - self._fs_last_t if t > self._fs_last_t else 0.0
        self._fs_last_t = t
        self._row_meas_loss(t, m)
        # A row whose condition cannot hold now and that is not active (nor acted) does nothing:
        # its call is skipped (a hover runs every row each tick). Each guard is the row's own
        # condition, weakened, so the flight is the same bit for bit.
        st = self._fs.state
        if self._gcs_seen or st["gcs_loss"].active:
            self._row_gcs_loss(t, flying)
        ofb = st["offboard_loss"]
        if ofb.active or ofb.acted or self._mode is FlightMode.OFFBOARD:
            self._row_offboard_loss(t, flying)
        fence_t = self._fence_t
        if not (flying and self._tick_fin and self._fence_breach is None and fence_t <= t
                and t - fence_t < FENCE_PERIOD and not st["geofence"].active):
            self._row_geofence(t, m, flying)  # (skipped: flying between two checks, no breach)
        b = self._battery
        p = self._fsp
        if b < p["BAT_LOW_THR"] or b < p["BAT_CRIT_THR"] or st["battery_low"].active \
                or st["battery_crit"].active:  # NaN (no battery yet) compares False
            self._row_battery(t)
        if flying and (self._saturated or self._sat_time != 0.0) or st["authority"].active:
            self._row_authority(t, dt, flying)
        elif not flying:
            self._sat_time = 0.0  # what the row does on the ground
        self._row_attitude(t, m, flying)  # unguarded: it keeps its own timers (failure_detector)
        if self._est_status is not None:
            self._row_estimator(t, flying)

    def attach_estimator(self, status: object) -> None:
        """The estimator's `EstimatorStatus` (autopilot.estimation): arming reads whether it is
        ready, the gps_loss / est_fault rows whether it dead-reckons or diverged."""
        self._est_status = status

    def _row_estimator(self, t: float, flying: bool) -> None:
        """Rows `gps_loss` (dead reckoning while flying → warn, then COM_GPS_LOSS_ACT after
        COM_GPS_LOSS_T) and `est_fault` (diverged while armed → COM_EST_ACT)."""
        es = self._est_status
        texts = es.sensor_faults
        if texts != self._sensor_faults_said:  # the sensor checks' findings: new, and cleared
            said = self._sensor_faults_said
            for f in texts:
                if f not in said:
                    self._event(f + ("!" if "#0 fail" in f else ""),
                                SEV_CRIT if "#0 fail" in f else SEV_WARN)
            for f in said:
                if f not in texts:
                    self._event(f"{f.split(' fail')[0]} recovered" if "#0 fail" in f else f"{f}: cleared")
            self._sensor_faults_said = texts
        fs = self._fs
        faults: int = es.faults
        pos_fault = flying and faults & FAULT_POSITION != 0
        dr = flying and es.dead_reckoning
        if dr or pos_fault or fs.state["gps_loss"].active:
            why = (f"dead reckoning for {es.aiding_lost_s:.1f} s" if dr else
                   f"{fault_text(faults & FAULT_POSITION)} faulty" if pos_fault else "")
            due = fs.condition("gps_loss", t, dr or pos_fault, why)
            if due is not None:
                self._apply_failsafe(due)
        other = self._armed and faults & ~FAULT_POSITION != 0
        if other or fs.state["est_sensor"].active:
            due = fs.condition("est_sensor", t, other,
                               f"{fault_text(faults & ~FAULT_POSITION)} innovations rejected" if other else "")
            if due is not None:
                self._apply_failsafe(due)
        bad = self._armed and es.diverged
        if bad or fs.state["est_fault"].active:
            due = fs.condition("est_fault", t, bad, "covariance or state out of bounds" if bad else "")
            if due is not None:
                self._apply_failsafe(due)

    def _row_meas_loss(self, t: float, m: SensorInput) -> None:
        """Row `meas_loss`: stale, non-finite or frozen measurement → blind descent in the air,
        disarm on the ground; good again for COM_MEAS_REC_T ends the blind descent (Land)."""
        p = self._fsp
        fs = self._fs
        bad = self._meas_problem(t, m)
        if bad is None:
            if self._meas_good_since is None:
                self._meas_good_since = t
            self._last_good = m
        else:
            self._meas_good_since = None
        recovering = (self._blind is not None and bad is None
                      and t - self._meas_good_since < p["COM_MEAS_REC_T"])  # type: ignore[operator]
        cond = self._armed and (bad is not None or recovering)
        if cond or fs.state["meas_loss"].active:
            due = fs.condition("meas_loss", t, cond, bad or "")
            if due is not None:
                self._apply_failsafe(due)
        if self._blind is not None and not cond:
            self._end_blind()

    def _meas_problem(self, t: float, m: SensorInput) -> str | None:
        """Why the state measurement cannot be flown on (None: it is fine)."""
        fin = self._tick_fin
        if fin is None:  # called outside a tick
            fin = meas_finite(m)
        if not fin:
            return "not finite"
        if not self._link_ok:
            return "simulator link not healthy"
        p = self._fsp
        age = t - m.t
        if age > p["COM_MEAS_TMO"]:
            return f"stale: {age:.2f} s old > COM_MEAS_TMO {p['COM_MEAS_TMO']:g} s"
        gyro = m.gyro
        if m.t != self._frz_t:  # a new state sample
            self._frz_t = m.t
            k = self._frz_key  # (pos, vel, euler, rates) of the last changed sample
            if k is None or m.pos != k[0] or m.vel != k[1] or m.euler != k[2] or m.rates != k[3]:
                self._frz_key = (m.pos, m.vel, m.euler, m.rates)
                self._frz_since = t
                self._frz_gyro = gyro
                self._frz_imu_moved = False
        if gyro is not None and gyro != self._frz_gyro:
            self._frz_imu_moved = True
        if self._frz_imu_moved and self.airborne and t - self._frz_since >= p["COM_MEAS_FRZ_T"]:
            return f"frozen for {t - self._frz_since:.2f} s while the IMU moves"
        return None

    def _row_gcs_loss(self, t: float, flying: bool) -> None:
        """Row `gcs_loss`: no GCS HEARTBEAT for COM_DL_LOSS_T in the air, once a GCS was seen;
        disabled (never holds) with NAV_DLL_ACT = 0, PX4's default."""
        fs = self._fs
        since = t - self._gcs_t
        holds = (self._gcs_seen and flying and since > self._fsp["COM_DL_LOSS_T"]
                 and self._fsp["NAV_DLL_ACT"] != float(Action.NONE))
        if holds or fs.state["gcs_loss"].active:
            due = fs.condition("gcs_loss", t, holds, f"no GCS heartbeat for {since:.1f} s" if holds else "")
            if due is not None:
                self._apply_failsafe(due)

    def _row_offboard_loss(self, t: float, flying: bool) -> None:
        """Row `offboard_loss`: no setpoint for COM_OF_LOSS_T in Offboard (or in the fallback it
        put us in) → COM_OBL_ACT, then Return after COM_OBL_RTL_T if the stream is still lost."""
        p = self._fsp
        fs = self._fs
        st = fs.state["offboard_loss"]
        stale = t - self._ofb_t > p["COM_OF_LOSS_T"]
        in_fallback = st.acted and self._mode == self._ofb_fs_mode
        holds = flying and stale and (self._mode == FlightMode.OFFBOARD or in_fallback)
        due = None
        if holds or st.active:
            due = fs.condition("offboard_loss", t, holds,
                               f"no setpoint for {min(t - self._ofb_t, 1e9):.1f} s" if holds else "")
        if due is not None:
            act = int(self.params.get("COM_OBL_ACT"))
            due = Due(due.key, {P.OBL_HOLD: Action.HOLD, P.OBL_LAND: Action.LAND,
                                P.OBL_RETURN: Action.RETURN}[act], due.detail)
            self._apply_failsafe(due, legacy="Offboard setpoints lost")
            self._ofb_fs_mode = self._mode
            self._ofb_escalated = False
        elif (st.active and not self._ofb_escalated and st.action == Action.HOLD
              and self._mode == FlightMode.HOLD and fs.escalate_due("offboard_loss", t, p["COM_OBL_RTL_T"])):
            self._ofb_escalated = True
            self._apply_failsafe(Due("offboard_loss", Action.RETURN, "still lost"),
                                 legacy="Offboard setpoints still lost", force=True)
            self._ofb_fs_mode = self._mode

    def _row_geofence(self, t: float, m: SensorInput, flying: bool) -> None:
        """Row `geofence`: the position (checked every FENCE_PERIOD of simulated time) outside
        the fence; Return becomes Land above GF_MAX_VER_DIST (the Return would climb)."""
        if flying and m is not None and (self._tick_fin or finite3(m.pos)):
            if t - self._fence_t >= FENCE_PERIOD or t < self._fence_t:
                self._fence_t = t
                self._fence_breach = self._fence.violation(m.pos, self._home, self.fence_limits())
        else:
            self._fence_breach = None
        breach = self._fence_breach
        fs = self._fs
        if breach is not None or fs.state["geofence"].active:
            due = fs.condition("geofence", t, breach is not None, breach or "")
            if due is not None:
                if due.action == Action.RETURN and "GF_MAX_VER_DIST" in due.detail:
                    due = Due(due.key, Action.LAND, due.detail)  # above the altitude limit: land here
                self._apply_failsafe(due)

    def _row_battery(self, t: float) -> None:
        """Rows `battery_low`, `battery_crit`: remaining fraction below the threshold, latched
        while armed (the charge reads higher again once the load drops)."""
        p = self._fsp
        fs = self._fs
        b = self._battery
        for key, thr in (("battery_low", "BAT_LOW_THR"), ("battery_crit", "BAT_CRIT_THR")):
            row = fs.state[key]
            low = math.isfinite(b) and b < p[thr]
            holds = low or (row.active and self._armed)  # latched while armed
            if holds or row.active:
                due = fs.condition(key, t, holds, f"{100 * b:.0f} % remaining" if holds and low else "")
                if due is not None:
                    self._apply_failsafe(due)

    def _row_authority(self, t: float, dt: float, flying: bool) -> None:
        """Row `authority`: leaky saturated time (up while the mixer saturates, down when not)
        above COM_SAT_T."""
        sat_t = self._fsp["COM_SAT_T"]
        if flying:
            self._sat_time += dt if self._saturated else -dt
            self._sat_time = min(max(self._sat_time, 0.0), 2.0 * sat_t)
        else:
            self._sat_time = 0.0
        fs = self._fs
        row = fs.state["authority"]
        holds = self._sat_time > sat_t or (row.active and self._sat_time > 0.0)
        if holds or row.active:
            due = fs.condition("authority", t, holds, f"mixer saturated {self._sat_time:.1f} s" if holds else "")
            if due is not None:
                self._apply_failsafe(due)

    def _row_attitude(self, t: float, m: SensorInput, flying: bool) -> None:
        """Row `attitude` (failure_detector.py, PX4's failure detector): |φ| or |θ| beyond
        FD_FAIL_R / FD_FAIL_P for FD_FAIL_*_TTRI while flying → Terminate; with CBRK_FLIGHTTERM =
        121212 only a warning, except within COM_LKDOWN_TKO of lift-off (PX4's lockdown)."""
        fs = self._fs
        fd = fs.attitude
        if fs.terminated and self._armed:  # armed again after a termination
            fs.terminated = False
        e = m.euler
        failed = fd.update(t, e[0], e[1], flying)
        if failed or fs.state["attitude"].active:
            due = fs.condition("attitude", t, failed, fd.detail(t) if failed else "")
            if due is not None:
                act = Action.TERMINATE if fd.term_enabled or fd.in_lockdown_window(t) else Action.WARN
                self._apply_failsafe(Due(due.key, act, due.detail), legacy=f"Critical failure detected ({due.detail})")

    def _apply_failsafe(self, due: Due, legacy: str | None = None, force: bool = False) -> None:
        """Apply a due action once, unless a stronger failsafe action is already in effect."""
        spec = SPECS[due.key]
        act = Action(due.action)
        blind = due.key == "meas_loss" and act == Action.LAND
        rank = BLIND_RANK if blind else float(act)
        self._fs.mark_acted(due.key, self._t, act)
        if act <= Action.WARN or not self._armed:
            return
        title = legacy or spec.title[0].upper() + spec.title[1:]
        name = "blind descent" if blind else ACTION_NAMES[act]
        in_effect = self._fs_rank if (self._mode == self._fs_mode or self._blind is not None) else 0.0
        if rank <= in_effect and not force:
            self._event(f"{title}: {name} not applied, a failsafe {ACTION_NAMES.get(int(in_effect), 'action')} "
                        "is in effect", SEV_WARN)
            return
        self._event(f"{title}: {name}", spec.severity)
        if act == Action.TERMINATE:
            self._disarm(f"Flight termination: {spec.title}")
            self._fs.terminated = True  # HEARTBEAT MAV_STATE_FLIGHT_TERMINATION until a restart
            self._terminated_by = f"{spec.title}: {due.detail}" if due.detail else spec.title
            return
        if not self.airborne:
            if due.key == "meas_loss":
                self._disarm("Disarmed: measurement lost on the ground")
            return
        if blind:
            self._start_blind()
        elif act == Action.LAND:
            self.land()
        elif act == Action.RETURN:
            if self._home is not None:
                self.return_to_launch()
            else:
                self.land()
        elif act == Action.HOLD:
            self._start_hold(FlightMode.HOLD)
        self._fs_rank = rank
        self._fs_mode = self._mode

    def _start_blind(self) -> None:
        g = self.params.get_float
        last = self._last_good
        euler = last.euler if last is not None else (0.0, 0.0, 0.0)
        vz = last.vel[2] if last is not None else 0.0
        cfg = BlindConfig(g("FS_BLIND_THR"), g("FS_BLIND_VZ"), g("LND_VZ_MAX"), g("LND_TRIG_T"))
        self._blind_ctl.start(self._t, euler, vz, cfg)
        self._blind = self._blind_ctl
        self._set_mode(FlightMode.LAND)
        self._phase = Phase.LANDING
        self._traj = None
        self._target = None
        self._climbing = False
        self._event(f"Blind descent at {100 * cfg.thr_min:.0f} % hover thrust, {cfg.vz:g} m/s", SEV_EMERG)

    def _blind_tick(self, t: float, m: SensorInput) -> tuple[float, float, float, float] | None:
        """One tick of the blind descent: its open-loop demand (None once it has landed)."""
        b = self._blind
        assert b is not None
        self._spool = 1.0
        ol: tuple[float, float, float, float] | None = b.step(t, m.gyro, m.accel, m.pressure_alt,
                                                              m.baro_fresh)
        if b.landed:
            self._blind = None
            ol = None
            self._event("Blind descent: on the ground", SEV_CRIT)
            self._disarm("Disarmed: landed blind")
        self._open_loop = ol
        return ol

    def _end_blind(self) -> None:
        """The measurement is good again for COM_MEAS_REC_T: land normally from here."""
        self._blind = None
        self._open_loop = None
        self._ref = self._ref_at_measurement(keep_motion=True)
        self._reset_once = True
        self._event("Measurement back: blind descent ends, landing", SEV_WARN)
        self.land()
        self._fs_rank = float(Action.LAND)
        self._fs_mode = self._mode

    def _blind_refusal(self, what: str) -> CommandResult | None:
        if self._blind is None:
            return None
        return CommandResult.rejected(f"{what} rejected: blind descent (measurement lost)")
