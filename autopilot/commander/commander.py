"""The commander: one state machine for arming, flight modes, take-off, landing, Return, missions
and offboard, producing the controller's C² reference every tick.

Pure logic: no sockets, no clocks. Time enters through `update(t, ...)`; a command called
between ticks takes effect from the last tick's time, planned from the reference flown at that
moment, so no command ever makes the reference jump.

Ground phases (why: the paper's controller must not run against the ground, and motors should
spin up visibly before lift-off):

    disarmed ──arm──▶ IDLE (spool 0, controller held in reset)
    IDLE ──take-off / mission / offboard──▶ SPOOLUP (spool 0→1 over COM_SPOOLUP_T, still reset)
    SPOOLUP ──▶ AIRBORNE (modes fly; landed state TAKEOFF until the lift-off climb is done)
    AIRBORNE ──land detector──▶ SPOOLDOWN (spool 1→0, reset) ──▶ IDLE ──COM_DISARM_LAND──▶ disarmed

Frames: everything is internal NWU (x north, y west, z up), yaw ψ counter-clockwise from north
seen from above; the MAVLink layer converts NED and compass headings at its boundary
(`goto_local` takes north/east/alt as MAVLink users think of them).
"""

from __future__ import annotations

import logging
import math
from enum import Enum

from pymavlink.dialects.v20 import common as mavlink

from autopilot.control.types import Reference
from autopilot.geo import GeoOrigin
from autopilot.guidance import (
    Limits,
    OffboardFilter,
    OffboardTarget,
    Trajectory,
    plan_descent,
    plan_goto,
    plan_hold,
    wrap_pi,
)
from autopilot.params import ParamRegistry
from autopilot.sensors import SensorInput

from . import parameters as P
from .blind import BlindConfig, BlindDescent
from .failsafe import ACTION_NAMES, BLIND_RANK, SPECS, Action, Due, FailsafeMonitor
from .geofence import FenceCheck, FenceLimits, Geofence, parse_fence
from .land_detector import LandDetector, LandDetectorConfig
from .mission import (
    FrameContext,
    MissionItem,
    MissionPlan,
    command_name,
    item_target,
    validate_mission,
)
from .modes import FlightMode, LandedState
from .types import CommanderStatus, CommandResult, Event, Setpoint

log = logging.getLogger(__name__)
Vec3 = tuple[float, float, float]
M = mavlink
SEV_INFO, SEV_WARN, SEV_CRIT = M.MAV_SEVERITY_INFO, M.MAV_SEVERITY_WARNING, M.MAV_SEVERITY_CRITICAL
SEV_EMERG = M.MAV_SEVERITY_EMERGENCY
FENCE_PERIOD = 0.05  # [s] of simulated time between geofence checks of the vehicle position
# parameters read every tick (failsafe rows, ground phases): a plain dict refreshed on any change
_FS_TICK_PARAMS = ("COM_DL_LOSS_T", "COM_MEAS_TMO", "COM_MEAS_FRZ_T", "COM_MEAS_REC_T", "COM_OF_LOSS_T",
                   "COM_OBL_RTL_T", "COM_SAT_T", "BAT_LOW_THR", "BAT_CRIT_THR", "COM_SPOOLUP_T",
                   "COM_DISARM_LAND", "COM_DISARM_PRFLT")


class Ground(Enum):
    IDLE = "idle"
    SPOOLUP = "spool-up"
    AIRBORNE = "airborne"
    SPOOLDOWN = "spool-down"


class Phase(Enum):
    """Sub-phase of the active flight task."""

    NONE = 0
    GOTO = 1  # flying to the item/target
    HOLD = 2  # holding for a time (until _phase_until)
    LOITER = 3  # holding until told otherwise
    LANDING = 4
    RTL_CLIMB = 5
    RTL_CRUISE = 6
    RTL_DELAY = 7
    CLIMB = 8  # climbing to a take-off altitude


def _finite3(v: tuple[float, ...]) -> bool:
    fin = math.isfinite
    return fin(v[0]) and fin(v[1]) and fin(v[2])


def _meas_finite(m: SensorInput) -> bool:
    """pos, vel, euler and rates all finite: one sum per tick instead of four `_finite3`.

    A finite sum means every term is finite (an inf or NaN term never sums back to a finite
    value); a non-finite sum (NaN/inf, or a finite overflow) falls back to the exact check.
    """
    p, v, e, r = m.pos, m.vel, m.euler, m.rates
    s = (p[0] + p[1] + p[2] + v[0] + v[1] + v[2] + e[0] + e[1] + e[2] + r[0] + r[1] + r[2])
    if s - s == 0.0:
        return True
    return _finite3(p) and _finite3(v) and _finite3(e) and _finite3(r)


class Commander:
    """See the module docstring. Public API: the command methods and `update`."""

    def __init__(
        self,
        params: ParamRegistry,
        hover_thrust: float,
        origin: GeoOrigin | None = None,
    ) -> None:
        if not (math.isfinite(hover_thrust) and hover_thrust > 0.0):
            raise ValueError(f"hover_thrust {hover_thrust!r} must be > 0 N")
        P.define_commander_params(params)
        self.params = params
        self.hover_thrust = hover_thrust  # m g [N]
        self.origin = origin
        self._t = 0.0
        self._ticked = False
        self._meas: SensorInput | None = None
        self._link_ok = False
        self._thrust = 0.0
        self._armed = False
        self._mode = FlightMode.HOLD
        self._ground = Ground.IDLE
        self._spool = 0.0
        self._spool_t0 = 0.0
        self._home: Vec3 | None = None
        self._home_by_command = False
        self._home_global: Vec3 | None = None
        self._home_global_key: tuple | None = None
        self._ref = Reference()
        self._traj: Trajectory | None = None
        self._phase = Phase.NONE
        self._phase_until = math.inf
        self._target: Vec3 | None = None  # where the current GOTO is meant to end
        self._acc_rad = 0.0
        self._liftoff_z = 0.0
        self._pending_alt: float | None = None  # take-off altitude asked for while disarmed
        self._yaw_target: float | None = None
        self._climbing = False  # lift-off climb in progress (landed state TAKEOFF)
        self._flown = False  # took off since arming (for the auto-disarm timers)
        self._ground_since = 0.0
        self._plan = MissionPlan()
        self._mission_paused = False
        self._reached_current = False  # the current item's "reached" was already reported
        self._speed_xy: float | None = None
        self._speed_up: float | None = None
        self._speed_dn: float | None = None
        self._ofb = OffboardFilter(P.offboard_limits(params), params.get_float("OFB_FILT_W"))
        self._ofb_target: OffboardTarget | None = None
        self._ofb_t = -math.inf
        self._events: list[Event] = []
        self._reached: list[int] = []
        self._detector = LandDetector()
        # failsafes (autopilot.commander.failsafe: the table), geofence, blind descent
        self._fs = FailsafeMonitor(params)
        self._fs_rank = 0.0  # priority of the failsafe action in effect (0: none)
        self._fs_mode: FlightMode | None = None  # the mode that action put us in
        self._fence = Geofence()
        self._fence_t = -math.inf  # last geofence check (checked at FENCE_PERIOD)
        self._fence_breach: str | None = None
        self._gcs_seen = False
        self._gcs_t = -math.inf
        self._battery = math.nan  # remaining fraction from the simulator link (NaN: unknown)
        self._saturated = False
        self._sat_time = 0.0  # leaky saturated time [s]
        self._meas_bad_since: float | None = None
        self._meas_good_since: float | None = None
        self._frz_key: tuple | None = None
        self._frz_t = math.nan  # sample time of the last state sample
        self._frz_since = 0.0
        self._frz_gyro: tuple | None = None
        self._frz_imu_moved = False
        self._blind: BlindDescent | None = None
        self._blind_ctl = BlindDescent(hover_thrust)
        self._open_loop: tuple[float, float, float, float] | None = None
        self._reset_once = False
        self._last_good: SensorInput | None = None
        self._fs_last_t = 0.0
        self._ofb_fs_mode: FlightMode | None = None
        self._ofb_escalated = False
        self._tick_fin: bool | None = None  # this tick's measurement all finite (None: no tick)
        self._refresh_cfg()
        params.on_change(None, lambda *_: self._refresh_cfg())

    # ============================================================================================
    # configuration
    # ============================================================================================
    def _refresh_cfg(self) -> None:
        g = self.params.get_float
        self._detector.cfg = LandDetectorConfig(
            g("LND_VZ_MAX"), g("LND_VXY_MAX"), g("LND_THR_FRAC"), g("LND_ALT_MAX"), g("LND_TRIG_T")
        )
        self._ofb.limits = P.offboard_limits(self.params)
        self._ofb.omega = g("OFB_FILT_W")
        # the failsafe rows read these every tick: a plain dict, refreshed on any change
        self._fsp = {n: g(n) for n in _FS_TICK_PARAMS}

    def set_origin(self, origin: GeoOrigin | None) -> None:
        """The geodetic point of the local frame's (0, 0, 0), for every global ↔ local step."""
        self.origin = origin

    def _limits(self, climb: float | None = None, descent: float | None = None) -> Limits:
        return P.limits_from(
            self.params,
            v_xy=self._speed_xy,
            v_up=climb if climb is not None else self._speed_up,
            v_down=descent if descent is not None else self._speed_dn,
        )

    # ============================================================================================
    # read-only state
    # ============================================================================================
    @property
    def armed(self) -> bool:
        return self._armed

    @property
    def mode(self) -> FlightMode:
        return self._mode

    @property
    def home(self) -> Vec3 | None:
        return self._home

    @property
    def mission(self) -> list[MissionItem]:
        return list(self._plan.items)

    @property
    def landed_state(self) -> LandedState:
        if not self._armed or self._ground in (Ground.IDLE, Ground.SPOOLDOWN):
            return LandedState.ON_GROUND
        if self._ground == Ground.SPOOLUP or self._climbing:
            return LandedState.TAKEOFF
        if self._phase == Phase.LANDING:
            return LandedState.LANDING
        return LandedState.IN_AIR

    @property
    def mission_paused(self) -> bool:
        return self._mission_paused

    @property
    def airborne(self) -> bool:
        return self._armed and self._ground == Ground.AIRBORNE

    def home_global(self) -> Vec3 | None:
        """Home as (lat°, lon°, alt m); cached, since telemetry asks every tick."""
        if self._home is None or self.origin is None:
            return None
        key = (self._home, self.origin)
        if self._home_global_key != key:
            self._home_global_key = key
            self._home_global = self.origin.to_global(*self._home)
        return self._home_global

    def status(self) -> CommanderStatus:
        """A snapshot of the commander now, built when asked (the MAVLink services poll it)."""
        return CommanderStatus(
            mode=self._mode,
            armed=self._armed,
            landed_state=self.landed_state,
            home=self._home,
            home_global=self.home_global(),
            mission_count=len(self._plan),
            mission_current=min(self._plan.current, max(len(self._plan) - 1, 0)),
            mission_finished=self._plan.finished,
            spooling_up=self._ground == Ground.SPOOLUP,
            mission_paused=self._mission_paused,
            failsafes=self._fs.active(),
            unhealthy_bits=self._fs.unhealthy_bits(),
            system_status=self._fs.system_status(),
            blind_descent=self._blind is not None,
            battery_remaining=self._battery,
        )

    @property
    def pending_events(self) -> tuple[Event, ...]:
        """Events since the last tick (commands between ticks), handed over by the next tick."""
        return tuple(self._events)

    # ============================================================================================
    # events
    # ============================================================================================
    def _event(self, text: str, severity: int = SEV_INFO) -> None:
        log.info("commander: %s", text)
        self._events.append(Event(self._t, text, severity))

    def _set_mode(self, mode: FlightMode) -> None:
        if mode != self._mode:
            self._mode = mode
            self._event(f"Mode {mode.value}")

    # ============================================================================================
    # arming
    # ============================================================================================
    def _height(self) -> float:
        """Height above home (or above the first measured position when there is no home)."""
        if self._meas is None:
            return 0.0
        ref_z = self._home[2] if self._home is not None else 0.0
        return self._meas.pos[2] - ref_z

    def arming_refusals(self) -> list[str]:
        """Reasons arming would be refused now (empty: ready to arm)."""
        out: list[str] = []
        g = self.params.get_float
        if not self._link_ok:
            out.append("simulator link not healthy")
        m = self._meas
        if m is None or not self._ticked:
            out.append("measurement stale: none received")
        elif not (_finite3(m.pos) and _finite3(m.vel) and _finite3(m.euler)):
            out.append("measurement stale: not finite")
        elif self._t - m.t > g("COM_MEAS_TMO"):
            out.append(f"measurement stale: {self._t - m.t:.3f} s old > COM_MEAS_TMO {g('COM_MEAS_TMO'):g} s")
        if m is not None and _finite3(m.euler):
            tilt = max(abs(m.euler[0]), abs(m.euler[1]))
            if tilt > g("COM_ARM_TILT"):
                out.append(f"vehicle not level: tilt {tilt:.2f} rad > COM_ARM_TILT {g('COM_ARM_TILT'):g} rad")
        if m is not None and _finite3(m.vel) and _finite3(m.pos):
            c = self._detector.cfg
            moving = abs(m.vel[2]) >= c.vz_max or math.hypot(m.vel[0], m.vel[1]) >= c.vxy_max
            high = self._home is not None and self._height() >= c.alt_max
            if moving or high:
                out.append("not landed: vehicle moving or above the ground")
        if self._home is None and self.origin is None:
            out.append("no home: no geodetic origin to place home")
        out.extend(self._failsafe_refusals())
        return out

    def arm(self, force: bool = False) -> CommandResult:
        """Arm the motors (idle). Refused with the reasons unless `force`."""
        if self._armed:
            return CommandResult.ok("already armed")
        reasons = self.arming_refusals()
        if reasons and not force:
            text = "Arming denied: " + "; ".join(reasons)
            self._event(text, SEV_CRIT)
            return CommandResult.denied(text)
        if reasons:
            self._event("Arming forced despite: " + "; ".join(reasons), SEV_WARN)
        self._armed = True
        self._flown = False
        self._ground_since = self._t
        if self._meas is not None and _finite3(self._meas.pos) and not self._home_by_command:
            self._set_home_local(self._meas.pos, announce=True)
        self._event("Armed")
        c = self._detector.cfg
        m = self._meas
        in_air = (
            force and m is not None and _finite3(m.pos) and _finite3(m.vel)
            and (abs(m.vel[2]) >= c.vz_max or (self._home is not None and self._height() >= c.alt_max))
        )
        if in_air:
            # forced arming in the air: fly from here, holding position
            self._ground = Ground.AIRBORNE
            self._spool = 1.0
            self._ref = self._ref_at_measurement(keep_motion=True)
            self._flown = True
            self._start_hold(self._mode if self._mode in (FlightMode.HOLD, FlightMode.POSITION) else FlightMode.HOLD)
            return CommandResult.ok("armed in the air (forced)")
        self._ground = Ground.IDLE
        self._spool = 0.0
        self._on_ground_armed()
        return CommandResult.ok()

    def disarm(self, force: bool = False) -> CommandResult:
        """Disarm; refused in the air unless `force` (which stops the motors: the vehicle falls)."""
        if not self._armed:
            return CommandResult.ok("already disarmed")
        if self._ground == Ground.AIRBORNE and not force:
            return CommandResult.denied("Disarm denied: in the air (land first, or force)")
        self._disarm("Disarmed" + (" (forced)" if force else ""))
        return CommandResult.ok()

    def _disarm(self, text: str) -> None:
        self._blind = None
        self._open_loop = None
        self._fs_rank = 0.0
        self._fs_mode = None
        self._armed = False
        self._ground = Ground.IDLE
        self._spool = 0.0
        self._climbing = False
        self._traj = None
        self._phase = Phase.NONE
        self._event(text)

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

    # ============================================================================================
    # home
    # ============================================================================================
    def _set_home_local(self, pos: Vec3, announce: bool = True) -> None:
        self._home = (float(pos[0]), float(pos[1]), float(pos[2]))
        if announce:
            hg = self.home_global()
            where = f"{hg[0]:.7f}, {hg[1]:.7f}, {hg[2]:.2f} m" if hg else f"{self._home}"
            self._event(f"Home set: {where}")

    def set_home(self, lat: float | None = None, lon: float | None = None,
                 alt_amsl: float | None = None) -> CommandResult:
        """Set home: at the current position (no arguments, or all NaN) or at lat/lon/alt."""
        vals = [v for v in (lat, lon, alt_amsl) if v is not None and not math.isnan(v)]
        if not vals:
            if self._meas is None or not _finite3(self._meas.pos):
                return CommandResult.rejected("no position to set home at")
            self._set_home_local(self._meas.pos)
            self._home_by_command = True
            return CommandResult.ok()
        if lat is None or lon is None or alt_amsl is None or len(vals) != 3:
            return CommandResult.denied("set home needs latitude, longitude and altitude")
        if self.origin is None:
            return CommandResult.denied("no geodetic origin: cannot place a global home")
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and math.isfinite(alt_amsl)):
            return CommandResult.denied(f"home {lat}, {lon}, {alt_amsl} out of range")
        self._set_home_local(self.origin.to_local(lat, lon, alt_amsl))
        self._home_by_command = True
        return CommandResult.ok()

    def set_home_local(self, pos: Vec3) -> CommandResult:
        if not _finite3(pos):
            return CommandResult.denied(f"home {pos} not finite")
        self._set_home_local(pos)
        self._home_by_command = True
        return CommandResult.ok()

    # ============================================================================================
    # modes and flight commands
    # ============================================================================================
    def set_mode(self, mode: FlightMode) -> CommandResult:
        """Switch mode as DO_SET_MODE would (each mode's own entry checks apply)."""
        refused = self._blind_refusal(f"mode {mode.value}")
        if refused is not None:
            return refused
        if mode == FlightMode.HOLD:
            return self.hold()
        if mode == FlightMode.POSITION:
            self._mission_paused = False
            self._start_hold(FlightMode.POSITION)
            return CommandResult.ok()
        if mode == FlightMode.TAKEOFF:
            return self.takeoff()
        if mode == FlightMode.LAND:
            return self.land()
        if mode == FlightMode.RETURN:
            return self.return_to_launch()
        if mode == FlightMode.MISSION:
            return self.start_mission()
        if mode == FlightMode.OFFBOARD:
            return self._start_offboard()
        return CommandResult(False, f"mode {mode} unknown", M.MAV_RESULT_UNSUPPORTED)

    def hold(self) -> CommandResult:
        """Stop smoothly and hold position (pauses a mission)."""
        refused = self._blind_refusal("Hold")
        if refused is not None:
            return refused
        if self._mode == FlightMode.MISSION and self.airborne:
            self._mission_paused = True
        self._start_hold(FlightMode.HOLD)
        return CommandResult.ok()

    def _start_hold(self, mode: FlightMode) -> None:
        self._set_mode(mode)
        self._phase = Phase.LOITER
        if self.airborne:
            self._traj = plan_hold(self._t, self._ref, self._limits())
            self._target = None

    def takeoff(self, alt_rel: float | None = None) -> CommandResult:
        """Take off to `alt_rel` metres above home (None or NaN: MIS_TAKEOFF_ALT), then Hold."""
        if alt_rel is not None and math.isnan(alt_rel):
            alt_rel = None
        alt = self.params.get_float("MIS_TAKEOFF_ALT") if alt_rel is None else float(alt_rel)
        top = self.params.get_float("MIS_ALT_MAX")
        if not (math.isfinite(alt) and 0.3 <= alt <= top):
            return CommandResult.denied(f"take-off altitude {alt} m not in [0.3, {top:g}] m above home")
        ceiling = self.params.get_float("GF_MAX_VER_DIST")
        if ceiling > 0.0 and alt > ceiling:
            return CommandResult.denied(f"take-off altitude {alt:g} m above the geofence GF_MAX_VER_DIST {ceiling:g} m")
        refused = self._blind_refusal("take-off")
        if refused is not None:
            return refused
        self._mission_paused = False
        self._set_mode(FlightMode.TAKEOFF)
        z = self._liftoff_z_for(alt)
        if self.airborne:
            self._climbing = False
            self._fly_to((self._ref.pos[0], self._ref.pos[1], z), None, Phase.CLIMB)
        elif self._armed and self._ground == Ground.IDLE:
            self._begin_liftoff(z)
        else:
            self._pending_alt = alt  # disarmed: take off when armed (home is set then)
        return CommandResult.ok()

    def land(self) -> CommandResult:
        """Descend and land where we are; disarms COM_DISARM_LAND after touchdown."""
        refused = self._blind_refusal("Land")
        if refused is not None:
            return refused
        self._mission_paused = False
        self._set_mode(FlightMode.LAND)
        if self.airborne:
            self._start_descent()
        elif self._armed and self._ground == Ground.IDLE:
            self._flown = True  # "landed": COM_DISARM_LAND applies from now
            self._ground_since = self._t
        return CommandResult.ok()

    def return_to_launch(self) -> CommandResult:
        """Climb to RTL_RETURN_ALT above home (if lower), fly home, land."""
        if self._home is None:
            return CommandResult.denied("Return denied: no home")
        refused = self._blind_refusal("Return")
        if refused is not None:
            return refused
        self._mission_paused = False
        self._set_mode(FlightMode.RETURN)
        if self.airborne:
            self._start_rtl()
        return CommandResult.ok()

    def goto_local(self, north: float, east: float, alt_rel: float,
                   yaw: float | None = None) -> CommandResult:
        """Fly to local (north, east) [m, local frame] at alt_rel [m above home] and hold there
        (Position mode). NaN keeps the current value; yaw in the internal sense (rad, CCW from
        north), None/NaN keeps the heading."""
        if not self.airborne:
            return CommandResult.rejected("go-to rejected: not flying (take off first)")
        cur = self._ref.pos
        hz = self._home[2] if self._home is not None else 0.0
        x = cur[0] if math.isnan(north) else float(north)
        y = cur[1] if math.isnan(east) else -float(east)
        z = cur[2] if math.isnan(alt_rel) else hz + float(alt_rel)
        return self._goto_checked((x, y, z), yaw)

    def goto_global(self, lat: float, lon: float, alt: float, yaw: float | None = None,
                    relative_alt: bool = False) -> CommandResult:
        """Fly to a global position (alt AMSL, or above home if `relative_alt`); NaN keeps."""
        if self.origin is None:
            return CommandResult.denied("go-to denied: no geodetic origin")
        if not self.airborne:
            return CommandResult.rejected("go-to rejected: not flying (take off first)")
        cur = self._ref.pos
        if math.isnan(lat) or math.isnan(lon):
            cg = self.origin.to_global(*cur)
            lat, lon = cg[0], cg[1]
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            return CommandResult.denied(f"go-to denied: lat/lon {lat}, {lon} out of range")
        home_amsl = self.home_global()[2] if self._home is not None else self.origin.alt
        if math.isnan(alt):
            z = cur[2]
            loc = self.origin.to_local(lat, lon, self.origin.to_global(*cur)[2])
        else:
            a = alt + home_amsl if relative_alt else alt
            loc = self.origin.to_local(lat, lon, a)
            z = loc[2]
        return self._goto_checked((loc[0], loc[1], z), yaw)

    def _goto_checked(self, target: Vec3, yaw: float | None) -> CommandResult:
        if not _finite3(target):
            return CommandResult.denied(f"go-to denied: target {target} not finite")
        if yaw is not None and not math.isfinite(yaw):
            yaw = None
        home = self._home or (0.0, 0.0, 0.0)
        g = self.params.get_float
        d = math.hypot(target[0] - home[0], target[1] - home[1])
        if d > g("MIS_DIST_MAX"):
            return CommandResult.denied(f"go-to denied: {d:.0f} m from home > MIS_DIST_MAX {g('MIS_DIST_MAX'):g} m")
        rel = target[2] - home[2]
        if not (0.0 <= rel <= g("MIS_ALT_MAX")):
            return CommandResult.denied(f"go-to denied: {rel:.1f} m above home not in [0, MIS_ALT_MAX {g('MIS_ALT_MAX'):g}]")
        why = self.target_violation(*target)
        if why is not None:
            return CommandResult.denied(f"go-to denied: target outside the geofence: {why}")
        refused = self._blind_refusal("go-to")
        if refused is not None:
            return refused
        self._mission_paused = False
        self._set_mode(FlightMode.POSITION)
        self._fly_to(target, yaw, Phase.GOTO)
        return CommandResult.ok()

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

    # ============================================================================================
    # missions
    # ============================================================================================
    def _frame_ctx(self) -> FrameContext:
        if self._home is not None:
            home = self._home
        elif self._meas is not None and _finite3(self._meas.pos):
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
        if chk.ok:
            chk = self._mission_fence_check(items)  # type: ignore[assignment]
        if not chk.ok:
            self._event(f"Mission rejected: {chk.reason}", SEV_WARN)
            return chk.result, chk.reason
        start = next((i for i, it in enumerate(items) if it.current), 0)
        flying_it = self._mode == FlightMode.MISSION and self.airborne
        self._plan = MissionPlan(items)
        self._plan.reset(start)
        self._mission_paused = False
        self._event(f"Mission accepted: {len(items)} items")
        if flying_it:
            self._start_hold(FlightMode.HOLD)
        return M.MAV_MISSION_ACCEPTED, ""

    def clear_mission(self) -> None:
        self.set_mission([])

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
        target = tuple(cur[i] if math.isnan(tgt[i]) else tgt[i] for i in range(3))
        yaw = None if math.isnan(it.param4) else wrap_pi(-math.radians(it.param4))  # compass → NWU
        if it.command == M.MAV_CMD_NAV_TAKEOFF:
            z = target[2] if math.isfinite(tgt[2]) else self._liftoff_z_for(None)
            self._fly_to((cur[0], cur[1], max(z, cur[2])), yaw, Phase.CLIMB)
            self._acc_rad = math.inf
        elif it.command in (M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_TIME,
                            M.MAV_CMD_NAV_LOITER_UNLIM):
            self._fly_to(target, yaw, Phase.GOTO)  # type: ignore[arg-type]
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

    # ============================================================================================
    # offboard
    # ============================================================================================
    def offboard_setpoint(
        self,
        t: float,
        pos: Vec3 | None = None,
        vel: Vec3 | None = None,
        acc: Vec3 | None = None,
        yaw: float | None = None,
        yaw_rate: float | None = None,
    ) -> CommandResult:
        """A streamed setpoint (internal NWU frame, yaw CCW); None = masked out. `t` is the time
        it arrived (the autopilot's clock). Entering Offboard needs a recent one."""
        try:
            target = OffboardTarget(pos, vel, acc, yaw, yaw_rate)
        except ValueError as e:
            return CommandResult.denied(f"offboard setpoint refused: {e}")
        if pos is not None:
            why = self.target_violation(*pos)
            if why is not None:
                return CommandResult.denied(f"offboard setpoint refused: outside the geofence: {why}")
        self._ofb_target = target
        self._ofb_t = t
        if self._mode == FlightMode.OFFBOARD:
            self._ofb.set_target(target, t)
        return CommandResult.ok()

    def _start_offboard(self) -> CommandResult:
        if self._ofb_target is None or self._t - self._ofb_t > self.params.get_float("COM_OF_LOSS_T"):
            return CommandResult.rejected("Offboard rejected: no recent setpoints (stream first)")
        self._mission_paused = False
        self._set_mode(FlightMode.OFFBOARD)
        self._phase = Phase.NONE
        self._traj = None
        self._ofb.reset(self._t, self._ref)
        self._ofb.set_target(self._ofb_target, self._ofb_t)
        if self._armed and self._ground == Ground.IDLE:
            self._on_ground_armed()
        return CommandResult.ok()

    def _offboard_tick(self) -> None:
        """The stale-stream fallback is the failsafe table's offboard-loss row (_failsafe_tick)."""

    # ============================================================================================
    # flight tasks
    # ============================================================================================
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

    # ============================================================================================
    # failsafes (the table and the episodes: autopilot.commander.failsafe), geofence
    # ============================================================================================
    def gcs_heartbeat(self, t: float | None = None) -> None:
        """A ground station's HEARTBEAT arrived (the MAVLink layer calls this for MAV_TYPE_GCS
        senders). `t` is on the commander's clock (simulator time); None = the last tick's time.
        The GCS-loss row counts from the first one (no GCS ever seen: no GCS failsafe)."""
        self._gcs_seen = True
        self._gcs_t = self._t if t is None else float(t)

    @property
    def gcs_seen(self) -> bool:
        return self._gcs_seen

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
        if self._meas is not None and _finite3(self._meas.pos):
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

    def _failsafe_refusals(self) -> list[str]:
        """Arming is refused while a failsafe condition holds."""
        out: list[str] = []
        g = self.params.get_float
        b = self._battery
        if math.isfinite(b) and b < g("BAT_LOW_THR"):
            out.append(f"battery low: {100 * b:.0f} % < BAT_LOW_THR {100 * g('BAT_LOW_THR'):g} %")
        if self._gcs_seen and self._t - self._gcs_t > g("COM_DL_LOSS_T"):
            out.append(f"GCS link lost: no GCS heartbeat for {self._t - self._gcs_t:.1f} s")
        m = self._meas
        if m is not None and _finite3(m.pos):
            why = self._fence.violation(m.pos, self._fence_home(), self.fence_limits())
            if why is not None:
                out.append(f"outside the geofence: {why}")
        if self._fs.state["meas_loss"].active and not any(r.startswith("measurement") for r in out):
            out.append("measurement lost")
        return out

    def _meas_problem(self, t: float, m: SensorInput) -> str | None:
        """Why the state measurement cannot be flown on (None: it is fine)."""
        fin = self._tick_fin
        if fin is None:  # called outside a tick
            fin = _meas_finite(m)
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

    def _failsafe_tick(self, t: float, m: SensorInput) -> None:
        """Evaluate every row of the table (see failsafe.FAILSAFES) and apply what is due.

        A row whose condition does not hold and that is not active is skipped without calling
        `FailsafeMonitor.condition` (which would do nothing), and its detail text is built only
        while the condition holds.
        """
        p = self._fsp
        fs = self._fs
        rows = fs.state
        flying = self.airborne
        dt = t - self._fs_last_t if t > self._fs_last_t else 0.0
        self._fs_last_t = t
        # --- measurement loss: blind descent in the air, disarm on the ground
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
        if cond or rows["meas_loss"].active:
            due = fs.condition("meas_loss", t, cond, bad or "")
            if due is not None:
                self._apply_failsafe(due)
        if self._blind is not None and not cond:
            self._end_blind()
        # --- GCS link loss
        since = t - self._gcs_t
        holds = self._gcs_seen and flying and since > p["COM_DL_LOSS_T"]
        if holds or rows["gcs_loss"].active:
            fs_due = fs.condition("gcs_loss", t, holds, f"no GCS heartbeat for {since:.1f} s" if holds else "")
            if fs_due is not None:
                self._apply_failsafe(fs_due)
        # --- offboard loss: first action, then Return after COM_OBL_RTL_T
        st = rows["offboard_loss"]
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
        # --- geofence (checked every FENCE_PERIOD of simulated time)
        if flying and m is not None and (self._tick_fin or _finite3(m.pos)):
            if t - self._fence_t >= FENCE_PERIOD or t < self._fence_t:
                self._fence_t = t
                self._fence_breach = self._fence.violation(m.pos, self._home, self.fence_limits())
        else:
            self._fence_breach = None
        breach = self._fence_breach
        if breach is not None or rows["geofence"].active:
            due = fs.condition("geofence", t, breach is not None, breach or "")
            if due is not None:
                if due.action == Action.RETURN and "GF_MAX_VER_DIST" in due.detail:
                    due = Due(due.key, Action.LAND, due.detail)  # above the altitude limit: land here
                self._apply_failsafe(due)
        # --- battery
        b = self._battery
        for key, thr in (("battery_low", "BAT_LOW_THR"), ("battery_crit", "BAT_CRIT_THR")):
            row = rows[key]
            low = math.isfinite(b) and b < p[thr]
            holds = low or (row.active and self._armed)  # latched while armed
            if holds or row.active:
                due = fs.condition(key, t, holds, f"{100 * b:.0f} % remaining" if holds and low else "")
                if due is not None:
                    self._apply_failsafe(due)
        # --- loss of control authority: leaky saturated time
        sat_t = p["COM_SAT_T"]
        if flying:
            self._sat_time += dt if self._saturated else -dt
            self._sat_time = min(max(self._sat_time, 0.0), 2.0 * sat_t)
        else:
            self._sat_time = 0.0
        row = rows["authority"]
        holds = self._sat_time > sat_t or (row.active and self._sat_time > 0.0)
        if holds or row.active:
            due = fs.condition("authority", t, holds, f"mixer saturated {self._sat_time:.1f} s" if holds else "")
            if due is not None:
                self._apply_failsafe(due)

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

    def _blind_tick(self, t: float, m: SensorInput) -> None:
        b = self._blind
        assert b is not None
        self._spool = 1.0
        self._open_loop = b.step(t, m.gyro, m.accel, m.pressure_alt)
        if b.landed:
            self._blind = None
            self._open_loop = None
            self._event("Blind descent: on the ground", SEV_CRIT)
            self._disarm("Disarmed: landed blind")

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

    # ============================================================================================
    # the tick
    # ============================================================================================
    def _ref_at_measurement(self, keep_motion: bool = False) -> Reference:
        m = self._meas
        fin = self._tick_fin  # True: inside a tick whose measurement is all finite
        if m is None or not (fin or (_finite3(m.pos) and _finite3(m.euler))):
            return self._ref
        vel = m.vel if keep_motion and (fin or _finite3(m.vel)) else (0.0, 0.0, 0.0)
        return Reference(tuple(m.pos), tuple(vel), (0.0, 0.0, 0.0), wrap_pi(m.euler[2]), 0.0, 0.0)

    def update(self, t: float, measurement: SensorInput, link_ok: bool, thrust: float,
               saturated: bool = False) -> Setpoint:
        """One commander tick: returns the setpoint for the controller at time t.

        `measurement` is the latest sensor input (internal frame: the state sample, plus the
        battery fraction for its rows and the IMU and barometer for the blind descent and the
        frozen-measurement row); `link_ok` says whether the simulator link is healthy; `thrust`
        is the controller's Tz [N] of the previous tick (land detector); `saturated` whether the
        mixer saturated on the previous tick (control-authority row).
        """
        if self._ticked and t < self._t:
            log.warning("commander: time went backwards (%.6f < %.6f)", t, self._t)
        self._t = t
        self._ticked = True
        self._meas = measurement
        self._link_ok = bool(link_ok)
        self._thrust = float(thrust) if math.isfinite(thrust) else self._thrust
        self._saturated = bool(saturated)
        self._battery = measurement.battery_remaining
        # one finite check of the measurement for everything in this tick (the object may be
        # updated in place between ticks, so the flag lives only while update runs)
        meas_ok = _meas_finite(measurement)
        self._tick_fin = meas_ok
        try:
            self._failsafe_tick(t, measurement)
            self._open_loop = None
            if not self._armed:
                self._ref = self._ref_at_measurement()
                self._spool = 0.0
            elif self._blind is not None:
                self._blind_tick(t, measurement)
            else:
                self._armed_tick(t)
        finally:
            self._tick_fin = None
        for text, sev in self._fs.drain():
            self._events.append(Event(t, text, sev))
        events, self._events = self._events, []
        reached, self._reached = self._reached, []
        on_ground = self._ground != Ground.AIRBORNE or not self._armed
        reset = (on_ground or self._reset_once) and meas_ok and self._blind is None
        self._reset_once = False
        return Setpoint(
            reference=self._ref,
            armed=self._armed,
            motors_on=self._armed,
            spool=self._spool,
            reset_controller=reset,
            mode=self._mode,
            events=events,
            reached=reached,
            open_loop=self._open_loop,
        )

    def _armed_tick(self, t: float) -> None:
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
        if self._mode == FlightMode.OFFBOARD:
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

    def _fly_tick(self, t: float) -> None:
        # lift-off climb: landed state TAKEOFF until it is done
        if self._climbing and self._phase == Phase.CLIMB and self._traj is not None and self._traj.done(t):
            self._climbing = False
            if self._mode == FlightMode.TAKEOFF:
                self._event("Take-off complete")
                self._start_hold(FlightMode.HOLD)
                return
            if self._mode == FlightMode.MISSION:
                self._mission_liftoff_done()
                return
        elif self._climbing and self._phase != Phase.CLIMB:
            self._climbing = False
        mode = self._mode
        if mode == FlightMode.TAKEOFF and self._phase == Phase.CLIMB and self._traj is not None \
                and self._traj.done(t):
            self._event("Take-off complete")
            self._start_hold(FlightMode.HOLD)
        elif mode == FlightMode.MISSION and not self._mission_paused:
            self._mission_tick()
        elif mode == FlightMode.RETURN:
            self._rtl_tick()
        elif mode == FlightMode.OFFBOARD:
            self._offboard_tick()
        if self._mode == FlightMode.MISSION and self._phase in (
            Phase.RTL_CLIMB, Phase.RTL_CRUISE, Phase.RTL_DELAY
        ):
            self._rtl_tick()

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

    def _touchdown_check(self, t: float) -> None:
        m = self._meas
        if m is None or not (self._tick_fin or (_finite3(m.pos) and _finite3(m.vel))):
            return
        if self._climbing:
            self._detector.reset()
            return
        landed = self._detector.update(t, self._height(), m.vel, self._thrust, self.hover_thrust)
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
