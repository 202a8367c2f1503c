"""The commander: flight modes and commands, producing the controller's C² reference every tick.

`Commander` is the internal command interface the MAVLink services call (autopilot/mavlink/*):
each command checks its arguments (mostly in the mode it enters), then switches the mode on the
core (core.py: the tick's state and order, over the parts that own their fields — ground
phases, failsafe supervisor, one object per mode, arming checks; docs/architecture.md "The
commander").

Pure logic: no sockets, no clocks. Time enters through `update(t, ...)`; a command called
between ticks takes effect from the last tick's time, planned from the reference flown at that
moment, so no command ever makes the reference jump. Frames: everything is internal NWU (x
north, y west, z up), yaw ψ counter-clockwise from north seen from above; the MAVLink layer
converts NED and compass headings at its boundary (`goto_local` takes north/east/alt as MAVLink
users think of them).
"""

from __future__ import annotations

import logging
import math

from autopilot.geo import GeoOrigin
from autopilot.guidance import OffboardTarget
from autopilot.params import ParamRegistry
from autopilot.sensors import SensorInput

from . import arming
from .common import M, Vec3, no_attitude_path
from .core import CommanderCore
from .failsafe_supervisor import FailsafeSupervisor
from .geofence import FenceLimits, Geofence
from .ground import Ground
from .land_detector import LandDetectorConfig
from .mission import MissionItem
from .modes import FlightMode, LandedState
from .streams import StreamedInputs
from .types import CommanderStatus, CommandResult, Event, OrbitState, Setpoint

log = logging.getLogger(__name__)


class Commander:
    """See the module docstring. Public API: the command methods, `status` and `update`."""

    def __init__(self, params: ParamRegistry, hover_thrust: float, origin: GeoOrigin | None = None,
                 thrust_max: float | None = None) -> None:
        self._core = CommanderCore(params, hover_thrust, origin, thrust_max)
        self._streams = StreamedInputs(self._core, params)
        self.params = params
        self.hover_thrust = hover_thrust  # m g [N]

    # ---- what the services read ---------------------------------------------------------------
    @property
    def core(self) -> CommanderCore:
        """The tick's state and parts (read-only use: tests, benchmarks)."""
        return self._core

    @property
    def origin(self) -> GeoOrigin | None:
        return self._core.origin

    def set_origin(self, origin: GeoOrigin | None) -> None:
        """The geodetic point of the local frame's (0, 0, 0), for every global ↔ local step."""
        self._core.set_origin(origin)

    @property
    def armed(self) -> bool:
        return self._core.ground.armed

    @property
    def airborne(self) -> bool:
        return self._core.airborne

    @property
    def mode(self) -> FlightMode:
        return self._core.mode

    @property
    def t(self) -> float:
        """Time of the last tick [s] (commands between ticks take effect from it)."""
        return self._core.t

    @property
    def home(self) -> Vec3 | None:
        return self._core.home_state.pos

    def home_global(self) -> Vec3 | None:
        """Home as (lat°, lon°, alt m); cached, since telemetry asks every tick."""
        return self._core.home_state.global_pos(self._core.origin)

    @property
    def landed_state(self) -> LandedState:
        return self._core.landed_state

    @property
    def failsafe(self) -> FailsafeSupervisor:
        """The failsafe rows and their state (read-only use: tests, benchmarks)."""
        return self._core.supervisor

    @property
    def fence(self) -> Geofence:
        return self._core.supervisor.fence

    @property
    def blind_descent(self) -> bool:
        return self._core.modes.land.blind is not None

    @property
    def offboard_target(self) -> OffboardTarget | None:
        """The last accepted offboard setpoint (None: none streamed yet)."""
        return self._core.modes.offboard.setpoint

    @property
    def gcs_heard_at(self) -> float:
        """Commander time of the last GCS HEARTBEAT (−inf: none yet)."""
        return self._core.supervisor.gcs_t

    @property
    def land_detector_config(self) -> LandDetectorConfig:
        """The land detector's thresholds (follow the LND_* parameters live)."""
        return self._core.ground.detector.cfg

    @property
    def mission(self) -> list[MissionItem]:
        return list(self._core.modes.mission.plan.items)

    @property
    def mission_paused(self) -> bool:
        return self._core.modes.mission.paused

    @property
    def pending_events(self) -> tuple[Event, ...]:
        """Events since the last tick (commands between ticks), handed over by the next tick."""
        return self._core.pending_events()

    def orbit_status(self) -> OrbitState | None:
        """The orbit flown now (None outside Orbit mode, or when not flying)."""
        c = self._core
        return c.modes.orbit.orbit if c.mode == FlightMode.ORBIT and c.airborne else None

    def status(self) -> CommanderStatus:
        """A snapshot of the commander now, built when asked (the MAVLink services poll it)."""
        c = self._core
        plan = c.modes.mission.plan
        fs = c.supervisor.monitor
        return CommanderStatus(
            mode=c.mode, armed=c.ground.armed, landed_state=c.landed_state, home=c.home_state.pos,
            home_global=self.home_global(), mission_count=len(plan),
            mission_current=min(plan.current, max(len(plan) - 1, 0)), mission_finished=plan.finished,
            spooling_up=c.ground.state == Ground.SPOOLUP, mission_paused=c.modes.mission.paused,
            failsafes=fs.active(), unhealthy_bits=fs.unhealthy_bits(), system_status=fs.system_status(),
            blind_descent=c.modes.land.blind is not None, battery_remaining=c.battery,
        )

    def update(self, t: float, measurement: SensorInput, link_ok: bool, thrust: float,
               saturated: bool = False) -> Setpoint:
        """One commander tick: the setpoint for the controller at time t (core.update)."""
        return self._core.update(t, measurement, link_ok, thrust, saturated)

    def _failsafe_tick(self, t: float, m: SensorInput) -> None:  # bench/failsafe_tick.py times the rows
        self._core.failsafe_tick(t, m)

    # ---- modes --------------------------------------------------------------------------------
    def set_mode(self, mode: FlightMode) -> CommandResult:
        """Switch mode as DO_SET_MODE would (each mode's own entry checks apply)."""
        c = self._core
        refused = c.blind_refusal(f"mode {mode.value}",
                                  mode is not FlightMode.ALTITUDE and mode is not FlightMode.STABILIZED)
        if refused is not None:
            return refused
        if mode == FlightMode.HOLD:
            return self.hold()
        if mode in (FlightMode.POSITION, FlightMode.ALTITUDE, FlightMode.STABILIZED):  # PX4: only with sticks
            if c.manual.current(c.t) is None:
                return CommandResult.denied(f"Switching to {mode.value} is currently not possible: No manual control input")
            if mode is FlightMode.STABILIZED and (why := no_attitude_path(self.params)):
                return CommandResult.denied(f"Stabilized denied: {why}")
            c.modes.mission.set_paused(False)
            c.start_hold(mode)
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
            if c.mode == FlightMode.ORBIT:
                return CommandResult.ok()
            return CommandResult.denied("Orbit is entered with DO_ORBIT (a centre and a radius)")
        return CommandResult(False, f"mode {mode} unknown", M.MAV_RESULT_UNSUPPORTED)

    def hold(self) -> CommandResult:
        """Stop smoothly and hold position (pauses a mission)."""
        c = self._core
        refused = c.blind_refusal("Hold")
        if refused is not None:
            return refused
        if c.mode == FlightMode.MISSION and c.airborne:
            c.modes.mission.set_paused(True)
        c.start_hold(FlightMode.HOLD)
        return CommandResult.ok()

    def takeoff(self, alt_rel: float | None = None) -> CommandResult:
        """Take off to `alt_rel` metres above home (None or NaN: MIS_TAKEOFF_ALT), then Hold."""
        c = self._core
        tko = c.modes.takeoff
        why, alt = tko.check_alt(alt_rel)
        if why is not None:
            return why
        refused = c.blind_refusal("take-off")
        if refused is not None:
            return refused
        c.modes.mission.set_paused(False)
        c.set_mode(FlightMode.TAKEOFF)
        z = c.liftoff_z_for(alt)
        if c.airborne:
            c.ground.set_climbing(False)
            tko.climb(c.t, c.ref, z)
        elif c.ground.armed and c.ground.state == Ground.IDLE:
            c.ground.begin_liftoff(c.t, z)
            c.event("Spooling up")
        else:
            tko.remember(alt)  # disarmed: take off when armed (home is set then)
        return CommandResult.ok()

    def land(self) -> CommandResult:
        """Descend and land where we are; disarms COM_DISARM_LAND after touchdown."""
        return self._core.land()

    def return_to_launch(self) -> CommandResult:
        """Climb to RTL_RETURN_ALT above home (if lower), fly home, land."""
        return self._core.return_to_launch()

    def goto_local(self, north: float, east: float, alt_rel: float,
                   yaw: float | None = None) -> CommandResult:
        """Fly to local (north, east) [m, local frame] at alt_rel [m above home] and hold there
        (Position mode). NaN keeps the current value; yaw in the internal sense (rad, CCW from
        north), None/NaN keeps the heading."""
        c = self._core
        if not c.airborne:
            return CommandResult.rejected("go-to rejected: not flying (take off first)")
        cur = c.ref.pos
        home = c.home_state.pos
        hz = home[2] if home is not None else 0.0
        x = cur[0] if math.isnan(north) else float(north)
        y = cur[1] if math.isnan(east) else -float(east)
        z = cur[2] if math.isnan(alt_rel) else hz + float(alt_rel)
        return self._goto_checked((x, y, z), yaw)

    def goto_global(self, lat: float, lon: float, alt: float, yaw: float | None = None,
                    relative_alt: bool = False) -> CommandResult:
        """Fly to a global position (alt AMSL, or above home if `relative_alt`); NaN keeps."""
        c = self._core
        origin = c.origin
        if origin is None:
            return CommandResult.denied("go-to denied: no geodetic origin")
        if not c.airborne:
            return CommandResult.rejected("go-to rejected: not flying (take off first)")
        hg = self.home_global()
        why, target = c.modes.position.global_target(c.ref, origin, hg[2] if hg is not None else origin.alt,
                                                     lat, lon, alt, relative_alt)
        return why if why is not None else self._goto_checked(target, yaw)

    def _goto_checked(self, target: Vec3, yaw: float | None) -> CommandResult:
        c = self._core
        pos = c.modes.position
        why = pos.check_target(target)
        if why is not None:
            return why
        if yaw is not None and not math.isfinite(yaw):
            yaw = None
        refused = c.blind_refusal("go-to")
        if refused is not None:
            return refused
        c.modes.mission.set_paused(False)
        c.set_mode(FlightMode.POSITION)
        pos.goto(c.t, c.ref, target, yaw)
        return CommandResult.ok()

    def orbit(self, centre: Vec3 | None, radius: float | None, speed: float | None,
              behaviour: int | None, angle: float | None) -> CommandResult:
        """Fly round `centre` (local NWU; None keeps the current orbit's centre, or orbits
        round where the vehicle is). None for any other argument: the current orbit's value, or
        the default (radius: none; speed: the horizontal speed setting; yaw: towards the centre;
        angle: forever). docs/mavlink.md#orbit."""
        c = self._core
        if not c.airborne:
            return CommandResult.rejected("Orbit rejected: not flying (take off first)")
        om = c.modes.orbit
        why, ask = om.check(c.ref, c.mode == FlightMode.ORBIT, centre, radius, speed, behaviour, angle)
        if why is not None or ask is None:
            return why or CommandResult.denied("Orbit denied")
        refused = c.blind_refusal("Orbit")
        if refused is not None:
            return refused
        c.modes.mission.set_paused(False)
        c.set_mode(FlightMode.ORBIT)
        om.start(c.t, c.ref, ask)
        return CommandResult.ok()

    def set_speed(self, speed: float, speed_type: int = 1) -> CommandResult:
        """DO_CHANGE_SPEED: speed_type 0/1 horizontal, 2 climb, 3 descent; −1 keep, −2 default."""
        return self._core.set_speed(speed, speed_type)

    # ---- what a ground station streams (streams.py) -------------------------------------------
    def manual_control(self, t: float, x: float, y: float, z: float, r: float) -> CommandResult:
        """MANUAL_CONTROL's axes at `t`; refused, nothing changed, if out of range."""
        return self._streams.manual_control(t, x, y, z, r)

    def offboard_setpoint(self, t: float, pos: Vec3 | None = None, vel: Vec3 | None = None,
                          acc: Vec3 | None = None, yaw: float | None = None,
                          yaw_rate: float | None = None) -> CommandResult:
        """A streamed setpoint (internal NWU frame, yaw CCW); None = masked out. `t` is the time
        it arrived (the autopilot's clock). Entering Offboard needs a recent one."""
        return self._streams.offboard_setpoint(t, pos, vel, acc, yaw, yaw_rate)

    def offboard_attitude_setpoint(self, t: float, euler: Vec3 | None = None, rates: Vec3 | None = None,
                                   thrust: float | None = None) -> CommandResult:
        """SET_ATTITUDE_TARGET's setpoint, for the inner loop."""
        return self._streams.offboard_attitude_setpoint(t, euler, rates, thrust)

    def _start_offboard(self) -> CommandResult:
        c = self._core
        if not c.modes.offboard.fresh(c.t):
            return CommandResult.rejected("Offboard rejected: no recent setpoints (stream first)")
        if c.modes.offboard.att_setpoint is not None and (why := no_attitude_path(self.params)):
            return CommandResult.denied(f"Offboard denied: {why}")
        c.modes.mission.set_paused(False)
        c.enter(FlightMode.OFFBOARD)
        c.on_ground_armed()
        return CommandResult.ok()

    # ---- mission ------------------------------------------------------------------------------
    def set_mission(self, items: list[MissionItem]) -> tuple[int, str]:
        """Validate and accept a mission (replacing the old one), or refuse it whole.

        Returns (MAV_MISSION_RESULT, reason). The current item is the one flagged `current`
        (or 0). A mission being flown is stopped (Hold); start it again with `start_mission`.
        """
        c = self._core
        flying_it = c.mode == FlightMode.MISSION and c.airborne
        ok, result, reason = c.modes.mission.accept(list(items))
        if ok and flying_it:
            c.start_hold(FlightMode.HOLD)
        return result, reason

    def start_mission(self) -> CommandResult:
        """Fly the mission from its current item (from the start if it had finished)."""
        c = self._core
        mm = c.modes.mission
        if not mm.plan.items:
            return CommandResult.denied("Mission denied: no mission")
        refused = c.blind_refusal("Mission")
        if refused is not None:
            return refused
        resuming = mm.prepare_start()
        c.set_mode(FlightMode.MISSION)
        if c.airborne:
            mm.next_item(c.t, c.ref, resume=resuming)
        else:
            c.on_ground_armed()
        return CommandResult.ok()

    def pause(self) -> CommandResult:
        """Pause a mission (Hold where it is); `resume` continues the current item."""
        if self._core.mode != FlightMode.MISSION:
            return CommandResult.rejected("pause rejected: no mission running")
        return self.hold()

    def resume(self) -> CommandResult:
        if not self._core.modes.mission.paused:
            return CommandResult.rejected("resume rejected: no paused mission")
        return self.start_mission()

    def set_current_item(self, seq: int) -> CommandResult:
        """Jump to item `seq` (MISSION_SET_CURRENT); flown at once when in Mission mode."""
        c = self._core
        mm = c.modes.mission
        n = len(mm.plan)
        if not (0 <= seq < n):
            return CommandResult.denied(f"item {seq} not in [0, {n - 1}]")
        mm.set_current(seq)
        c.event(f"Mission current item {seq}")
        if c.mode == FlightMode.MISSION and c.airborne:
            mm.next_item(c.t, c.ref)
        return CommandResult.ok()

    # ---- failsafes and the geofence -----------------------------------------------------------
    def gcs_heartbeat(self, t: float | None = None) -> None:
        """A ground station's HEARTBEAT arrived (the MAVLink layer calls this for MAV_TYPE_GCS
        senders). `t` is on the commander's clock (simulator time); None = the last tick's time.
        The GCS-loss row counts from the first one (no GCS ever seen: no GCS failsafe)."""
        self._core.supervisor.gcs_heartbeat(self._core.t if t is None else float(t))

    def attach_estimator(self, status: object) -> None:
        """The estimator's `EstimatorStatus` (autopilot.estimation): arming reads whether it is
        ready, the gps_loss / est_fault rows whether it dead-reckons or diverged."""
        self._core.supervisor.attach_estimator(status)

    def set_fence(self, items: list[MissionItem]) -> tuple[int, str]:
        """Validate and accept fence items (mission_type FENCE), replacing the old fence, or
        refuse them whole: returns (MAV_MISSION_RESULT, reason). An empty list clears it."""
        c = self._core
        return c.supervisor.set_fence(items, c.origin, c.fs_host)

    def fence_limits(self) -> FenceLimits:
        return self._core.supervisor.fence_limits()

    def target_violation(self, x: float, y: float, z: float) -> str | None:
        """Why a target (local NWU; NaN = that part unknown, not checked) is outside the
        geofence or its limits around home, or None if it is allowed."""
        return self._core.target_violation(x, y, z)

    # ---- arming and home (arming.py) -------------------------------------------------------
    def arming_refusals(self) -> list[str]:
        """Reasons arming would be refused now (empty: ready to arm): arming.ARMING_CHECKS."""
        return arming.refusals(self._core)

    def arm(self, force: bool = False) -> CommandResult:
        """Arm the motors (idle). Refused with the reasons unless `force`; a forced arming in
        the air flies on from where the vehicle is."""
        return arming.arm(self._core, force)

    def disarm(self, force: bool = False) -> CommandResult:
        """Disarm; refused in the air unless `force` (which stops the motors: the vehicle falls)."""
        return arming.disarm(self._core, force)

    def set_home(self, lat: float | None = None, lon: float | None = None,
                 alt_amsl: float | None = None) -> CommandResult:
        """Set home: at the current position (no arguments, or all NaN) or at lat/lon/alt."""
        return arming.set_home(self._core, lat, lon, alt_amsl)

    def set_home_local(self, pos: Vec3) -> CommandResult:
        return arming.set_home_local(self._core, pos)
