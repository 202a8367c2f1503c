"""The commander: flight modes and commands over its parts, producing the controller's C²
reference every tick.

Pure logic: no sockets, no clocks. Time enters through `update(t, ...)`; a command called
between ticks takes effect from the last tick's time, planned from the reference flown at that
moment, so no command ever makes the reference jump.

The parts (one job each, all sharing the state declared in `state.py`; one chain of
subclasses, in this order, the last of them `Commander`: why, in `state.py`):

- `failsafe_checks.py`: the failsafe table's conditions and actions (the table: `failsafe.py`);
- `tasks.py`: the trajectories flown (go-to, hold, descent, Return);
- `arming.py`: pre-arm checks, arming, home;
- `ground.py`: spool-up, lift-off, touchdown, spool-down, auto-disarm;
- `mission_runner.py`: flying the mission items;
- here: the modes, the command methods the MAVLink services call, and the tick.

Frames: everything is internal NWU (x north, y west, z up), yaw ψ counter-clockwise from north
seen from above; the MAVLink layer converts NED and compass headings at its boundary
(`goto_local` takes north/east/alt as MAVLink users think of them).
"""

from __future__ import annotations

import logging
import math

from autopilot.geo import GeoOrigin
from autopilot.guidance import OffboardTarget
from autopilot.sensors import SensorInput

from .common import M, Vec3, finite3, meas_finite
from .land_detector import LandDetectorConfig
from .mission_runner import MissionRunner
from .modes import FlightMode
from .state import Ground, Phase
from .types import CommanderStatus, CommandResult, Event, Setpoint

log = logging.getLogger(__name__)


class Commander(MissionRunner):
    """See the module docstring. Public API: the command methods, `status` and `update`."""

    def set_origin(self, origin: GeoOrigin | None) -> None:
        """The geodetic point of the local frame's (0, 0, 0), for every global ↔ local step."""
        self.origin = origin

    @property
    def armed(self) -> bool:
        return self._armed

    @property
    def mode(self) -> FlightMode:
        return self._mode

    @property
    def t(self) -> float:
        """Time of the last tick [s] (commands between ticks take effect from it)."""
        return self._t

    @property
    def offboard_target(self) -> OffboardTarget | None:
        """The last accepted offboard setpoint (None: none streamed yet)."""
        return self._ofb_target

    @property
    def gcs_heard_at(self) -> float:
        """Commander time of the last GCS HEARTBEAT (−inf: none yet)."""
        return self._supervisor.gcs_t

    @property
    def land_detector_config(self) -> LandDetectorConfig:
        """The land detector's thresholds (follow the LND_* parameters live)."""
        return self._detector.cfg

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
        if mode == FlightMode.ORBIT:
            if self._mode == FlightMode.ORBIT:
                return CommandResult.ok()
            return CommandResult.denied("Orbit is entered with DO_ORBIT (a centre and a radius)")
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
        hg = self.home_global()
        home_amsl = hg[2] if hg is not None else self.origin.alt
        if math.isnan(alt):
            z = cur[2]
            loc = self.origin.to_local(lat, lon, self.origin.to_global(*cur)[2])
        else:
            a = alt + home_amsl if relative_alt else alt
            loc = self.origin.to_local(lat, lon, a)
            z = loc[2]
        return self._goto_checked((loc[0], loc[1], z), yaw)

    def _goto_checked(self, target: Vec3, yaw: float | None) -> CommandResult:
        if not finite3(target):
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
        # finite, tested as x - x == 0.0 (NaN and ±inf give NaN): math.isfinite is a Python-level
        # call in the compiled build
        self._thrust = float(thrust) if thrust - thrust == 0.0 else self._thrust
        self._saturated = bool(saturated)
        self._battery = measurement.battery_remaining
        # one finite check of the measurement for everything in this tick (the object may be
        # updated in place between ticks, so the flag lives only while update runs): the sum of
        # state.meas_finite, inlined (a call less per tick), the exact check only if it is not
        p, v, e, r = measurement.pos, measurement.vel, measurement.euler, measurement.rates
        s = p[0] + p[1] + p[2] + v[0] + v[1] + v[2] + e[0] + e[1] + e[2] + r[0] + r[1] + r[2]
        meas_ok = s - s == 0.0 or meas_finite(measurement)
        self._tick_fin = meas_ok
        # the blind descent's open-loop demand of this tick, in a local: mypy narrows a field
        # to None once it is assigned None and keeps that across the calls that set it, and the
        # compiled build trusts the narrowed type (it raised TypeError on the first blind tick)
        open_loop: tuple[float, float, float, float] | None = None
        try:
            self._failsafe_tick(t, measurement)
            if not self._armed:
                self._ref = self._ref_at_measurement()
                self._spool = 0.0
            elif self._blind is not None:
                open_loop = self._blind_tick(t, measurement)
            else:
                self._armed_tick(t)
        finally:
            self._tick_fin = None
        self._open_loop = open_loop
        fs = self._fs
        if fs._announce:  # the monitor's queue; announcements are rare: no drain() call (and
            for text, sev in fs.drain():  # no new list) on a quiet tick
                self._events.append(Event(t, text, sev))
        events, self._events = self._events, []
        reached, self._reached = self._reached, []
        armed = self._armed
        reset = ((self._ground is not Ground.AIRBORNE or not armed or self._reset_once)
                 and meas_ok and self._blind is None)
        self._reset_once = False
        # positional: (reference, armed, motors_on, spool, reset_controller, mode, events,
        # reached, open_loop, landed)
        landed = not armed or self._ground is Ground.IDLE or self._ground is Ground.SPOOLDOWN
        return Setpoint(self._ref, armed, armed, self._spool, reset, self._mode, events, reached,
                        open_loop, landed)

    def _fly_tick(self, t: float) -> None:
        # lift-off climb: landed state TAKEOFF until it is done
        if self._climbing and self._phase is Phase.CLIMB and self._traj is not None and self._traj.done(t):
            self._climbing = False
            if self._mode is FlightMode.TAKEOFF:
                self._event("Take-off complete")
                self._start_hold(FlightMode.HOLD)
                return
            if self._mode is FlightMode.MISSION:
                self._mission_liftoff_done()
                return
        elif self._climbing and self._phase is not Phase.CLIMB:
            self._climbing = False
        mode = self._mode
        if mode is FlightMode.TAKEOFF and self._phase is Phase.CLIMB and self._traj is not None \
                and self._traj.done(t):
            self._event("Take-off complete")
            self._start_hold(FlightMode.HOLD)
        elif mode is FlightMode.MISSION and not self._mission_paused:
            self._mission_tick()
        elif mode is FlightMode.RETURN:
            self._rtl_tick()
        elif mode is FlightMode.ORBIT and self._traj is not None and self._traj.done(t):
            self._event("Orbit complete")  # a finite orbit (DO_ORBIT param4 > 0) swept
            self._start_hold(FlightMode.HOLD)
        # Offboard: the filter steps in _armed_tick; a stale stream is the offboard-loss row
        if self._mode is FlightMode.MISSION and self._phase in (
            Phase.RTL_CLIMB, Phase.RTL_CRUISE, Phase.RTL_DELAY
        ):
            self._rtl_tick()
