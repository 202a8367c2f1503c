"""The commander's core: the state of the tick (the clock, the measurement, the reference flown,
the active mode) and its order, over parts that each own their fields (docs/architecture.md
"The commander"):

- `GroundPhases` (ground.py): armed, spool-up, lift-off, touchdown, spool-down, auto-disarm;
- `FailsafeSupervisor` (failsafe_supervisor.py): the failsafe rows and the geofence; it hands
  the actions due to `_FailsafeHost.apply` here, which applies them with the priority in effect;
- one `Mode` object per flight mode (mode_registry.py): its phase, target and trajectory;
- home and the speed settings (settings.py).

The tick (`update`): the failsafe rows first (their actions may change the mode), then, if armed,
the blind descent or the ground phases, the active mode's `update` (its reference) and the land
detector. `Commander` (commander.py) is the command interface over this core.
"""

from __future__ import annotations

import logging
import math

from autopilot.control.types import Reference
from autopilot.geo import GeoOrigin
from autopilot.guidance import Limits, wrap_pi
from autopilot.params import ParamRegistry
from autopilot.sensors import SensorInput

from . import parameters as P
from .common import SEV_CRIT, SEV_INFO, SEV_WARN, Vec3, finite3, meas_finite, no_attitude_path
from .failsafe import ACTION_NAMES, BLIND_RANK, DESCEND_RANK, SPECS, Action
from .failsafe_supervisor import (
    END_BLIND,
    END_DESCEND,
    FailsafeAction,
    FailsafeSupervisor,
    FailsafeTick,
)
from .ground import Ground, GroundPhases, GroundStep
from .manual_input import ManualControl, ManualInput
from .mission import FrameContext
from .mode_base import Liftoff, Mode, ModeTick, Phase
from .mode_registry import ModeSet
from .modes import FlightMode, LandedState
from .settings import Home, SpeedSettings
from .types import CommandResult, Event, Setpoint

log = logging.getLogger("autopilot.commander.commander")


class CommanderCore:
    """See the module docstring."""

    def __init__(self, params: ParamRegistry, hover_thrust: float, origin: GeoOrigin | None = None,
                 thrust_max: float | None = None) -> None:
        if not (math.isfinite(hover_thrust) and hover_thrust > 0.0):
            raise ValueError(f"hover_thrust {hover_thrust!r} must be > 0 N")
        # the largest thrust [N] (Stabilized's throttle curve); unknown: twice the hover thrust,
        # PX4's default MPC_THR_HOVER of 0.5
        t_max = 2.0 * hover_thrust if thrust_max is None else thrust_max
        if not (math.isfinite(t_max) and t_max > hover_thrust):
            raise ValueError(f"thrust_max {thrust_max!r} must exceed the hover thrust {hover_thrust} N")
        P.define_commander_params(params)
        self.params = params
        self.hover_thrust = hover_thrust  # m g [N]
        self.origin = origin
        self.t = 0.0
        self.ticked = False
        self.meas: SensorInput | None = None
        self.link_ok = False
        self._thrust = 0.0
        self._saturated = False
        self.battery = math.nan  # remaining fraction from the simulator link (NaN: unknown)
        self._tick_fin: bool | None = None  # this tick's measurement all finite (None: no tick)
        self.ref = Reference()
        self._reset_once = False
        self._events: list[Event] = []
        self._reached: list[int] = []
        self.home_state = Home()
        self.speeds = SpeedSettings()
        self.ground = GroundPhases(params)
        self.supervisor = FailsafeSupervisor(params)
        self.manual = ManualControl(params)  # the stick input (manual_input.py)
        self.fs_host = _FailsafeHost(self)  # applies the supervisor's actions
        self.modes = ModeSet(_ModeHost(self), hover_thrust, t_max)
        self.mode = FlightMode.HOLD
        self.active: Mode = self.modes.get(FlightMode.HOLD)
        self._land = self.modes.land  # read every tick (the blind descent)
        self._offboard = self.modes.offboard  # read every tick (the offboard-loss row's clock)
        self._position = self.modes.position  # read every tick (the RC-loss row: piloted)

    @property
    def airborne(self) -> bool:
        return self.ground.armed and self.ground.state == Ground.AIRBORNE

    @property
    def landed_state(self) -> LandedState:
        gr = self.ground
        if not gr.armed or gr.state in (Ground.IDLE, Ground.SPOOLDOWN):
            return LandedState.ON_GROUND
        if gr.state == Ground.SPOOLUP or gr.climbing:
            return LandedState.TAKEOFF
        if self.active.landing:
            return LandedState.LANDING
        return LandedState.IN_AIR

    def set_origin(self, origin: GeoOrigin | None) -> None:
        self.origin = origin

    def restart_reference(self, keep_motion: bool) -> None:
        """Fly on from the measurement (a forced arming in the air)."""
        self.ref = self.ref_at_measurement(keep_motion=keep_motion)

    def pending_events(self) -> tuple[Event, ...]:
        return tuple(self._events)

    # ---- helpers the parts call (through _ModeHost, _FailsafeHost below) ----------------------
    def event(self, text: str, severity: int = SEV_INFO) -> None:
        log.info("commander: %s", text)
        self._events.append(Event(self.t, text, severity))

    def limits(self, climb: float | None = None, descent: float | None = None) -> Limits:
        return self.speeds.limits(self.params, climb, descent)

    def height(self) -> float:
        """Height above home (or above the first measured position when there is no home)."""
        if self.meas is None:
            return 0.0
        home = self.home_state.pos
        return self.meas.pos[2] - (home[2] if home is not None else 0.0)

    def reached_item(self, seq: int) -> None:
        self._reached.append(seq)
        self.event(f"Mission item {seq} reached")

    def frame_ctx(self) -> FrameContext:
        home = self.home_state.pos
        if home is None:
            m = self.meas
            home = m.pos if m is not None and finite3(m.pos) else (0.0, 0.0, 0.0)
        home_amsl = self.origin.to_global(*home)[2] if self.origin is not None else 0.0
        return FrameContext(self.origin, home, home_amsl)

    def liftoff_z_for(self, alt_rel: float | None) -> float:
        alt = self.params.get_float("MIS_TAKEOFF_ALT") if alt_rel is None else alt_rel
        home = self.home_state.pos
        hz = home[2] if home is not None else (self.meas.pos[2] if self.meas else 0.0)
        return hz + alt

    def ref_at_measurement(self, keep_motion: bool = False) -> Reference:
        m = self.meas
        fin = self._tick_fin  # True: inside a tick whose measurement is all finite
        if m is None or not (fin or (finite3(m.pos) and finite3(m.euler))):
            return self.ref
        p = m.pos
        v = m.vel if keep_motion and (fin or finite3(m.vel)) else (0.0, 0.0, 0.0)
        return Reference((p[0], p[1], p[2]), (v[0], v[1], v[2]), (0.0, 0.0, 0.0), wrap_pi(m.euler[2]),
                         0.0, 0.0)

    # ---- mode switches ------------------------------------------------------------------------
    def set_mode(self, mode: FlightMode) -> None:
        if mode != self.mode:
            self.mode = mode
            self.event(f"Mode {mode.value}")
        self.active = self.modes.get(mode)

    def enter(self, mode: FlightMode) -> None:
        """Switch to `mode` and let it start from the reference flown now."""
        self.set_mode(mode)
        self.active.activate(self.t, self.ref)

    def start_hold(self, mode: FlightMode) -> None:
        self.enter(mode)

    def blind_refusal(self, what: str, needs_position: bool = True) -> CommandResult | None:
        """A command refused during a blind descent, or (`needs_position`) while the horizontal
        position is lost (the `pos_invalid` row holds: PX4 refuses a mode it cannot run)."""
        if self._land.blind is not None:
            return CommandResult.rejected(f"{what} rejected: blind descent (measurement lost)")
        if needs_position and self.supervisor.position_lost():
            return CommandResult.rejected(f"{what} rejected: no horizontal position (Descend)")
        return None

    def needs_position(self) -> bool:
        """The active mode flies on the horizontal position (not Altitude, Stabilized, Offboard
        on attitude setpoints, Descend)."""
        mode = self.mode
        return not (mode is FlightMode.ALTITUDE or mode is FlightMode.STABILIZED
                    or mode is FlightMode.DESCEND or self.active.attitude is not None)

    def on_ground_armed(self) -> None:
        """Armed on the ground in a mode that wants to fly: start the spool-up."""
        if not self.ground.armed or self.ground.state != Ground.IDLE:
            return
        z = self.active.liftoff_z()
        if z is not None:
            self.ground.begin_liftoff(self.t, None if math.isnan(z) else z)
            self.event("Spooling up")

    def after_spoolup(self) -> None:
        gr = self.ground
        z = gr.liftoff_z
        if not math.isfinite(z):
            z = self.liftoff_z_for(None)
        how = self.active.lifted_off(self.t, self.ref, z)
        if how == Liftoff.ABORT:
            self.event("Take-off aborted")
            gr.abort_liftoff(self.t)
        else:
            gr.set_climbing(how == Liftoff.CLIMB)

    # ---- the commands a failsafe or a mode applies too ---------------------------------------
    def set_speed(self, speed: float, speed_type: int = 1) -> CommandResult:
        """DO_CHANGE_SPEED (settings.SpeedSettings); the active mode re-plans with it."""
        said: list[tuple[str, int]] = []
        res = self.speeds.change(self.params, speed, speed_type, said)
        for text, sev in said:
            self.event(text, sev)
        if res.accepted and res.reason == "":
            self.active.speed_changed(self.t, self.ref, int(speed_type) in (0, 1))
        return res

    def land(self) -> CommandResult:
        """Descend and land where we are; disarms COM_DISARM_LAND after touchdown."""
        refused = self.blind_refusal("Land")
        if refused is not None:
            return refused
        self.modes.mission.set_paused(False)
        self.enter(FlightMode.LAND)
        if not self.airborne and self.ground.armed and self.ground.state == Ground.IDLE:
            self.ground.landed_here(self.t)  # "landed": COM_DISARM_LAND applies from now
        return CommandResult.ok()

    def return_to_launch(self) -> CommandResult:
        """Climb to RTL_RETURN_ALT above home (if lower), fly home, land."""
        if self.home_state.pos is None:
            return CommandResult.denied("Return denied: no home")
        refused = self.blind_refusal("Return")
        if refused is not None:
            return refused
        self.modes.mission.set_paused(False)
        self.enter(FlightMode.RETURN)
        return CommandResult.ok()

    # ---- the tick -----------------------------------------------------------------------------
    def update(self, t: float, measurement: SensorInput, link_ok: bool, thrust: float,
               saturated: bool = False) -> Setpoint:
        """One commander tick: returns the setpoint for the controller at time t.

        `measurement` is the latest sensor input (internal frame: the state sample, plus the
        battery fraction for its rows and the IMU and barometer for the blind descent and the
        frozen-measurement row); `link_ok` says whether the simulator link is healthy; `thrust`
        is the controller's Tz [N] of the previous tick (land detector); `saturated` whether the
        mixer saturated on the previous tick (control-authority row).
        """
        if self.ticked and t < self.t:
            log.warning("commander: time went backwards (%.6f < %.6f)", t, self.t)
        self.t = t
        self.ticked = True
        self.meas = measurement
        self.link_ok = bool(link_ok)
        # finite, tested as x - x == 0.0 (NaN and ±inf give NaN): math.isfinite is a Python-level
        # call in the compiled build
        self._thrust = float(thrust) if thrust - thrust == 0.0 else self._thrust
        self._saturated = bool(saturated)
        self.battery = measurement.battery_remaining
        # one finite check of the measurement for everything in this tick (the object may be
        # updated in place between ticks, so the flag lives only while update runs): the sum of
        # common.meas_finite, inlined (a call less per tick), the exact check only if it is not
        p, v, e, r = measurement.pos, measurement.vel, measurement.euler, measurement.rates
        s = p[0] + p[1] + p[2] + v[0] + v[1] + v[2] + e[0] + e[1] + e[2] + r[0] + r[1] + r[2]
        meas_ok = s - s == 0.0 or meas_finite(measurement)
        self._tick_fin = meas_ok
        # the blind descent's open-loop demand of this tick, in a local (mypy narrows a field to
        # None once assigned, and the compiled build trusts the narrowed type)
        open_loop: tuple[float, float, float, float] | None = None
        gr = self.ground
        try:
            self.failsafe_tick(t, measurement)
            if not gr.armed:
                self.ref = self.ref_at_measurement()  # (the spool is 0 from the disarm on)
            elif self._land.blind is not None:
                open_loop = self.blind_tick(t, measurement)
            else:
                self.armed_tick(t, measurement)
        finally:
            self._tick_fin = None
        fs = self.supervisor.monitor
        if fs._announce:  # the monitor's queue; announcements are rare: no drain() call (and
            for text, sev in fs.drain():  # no new list) on a quiet tick
                self._events.append(Event(t, text, sev))
        events, self._events = self._events, []
        reached, self._reached = self._reached, []
        armed = gr.armed
        state = gr.state
        reset = ((state is not Ground.AIRBORNE or not armed or self._reset_once)
                 and meas_ok and self._land.blind is None)
        self._reset_once = False
        # positional: (reference, armed, motors_on, spool, reset_controller, mode, events,
        # reached, open_loop, landed, attitude, sticks)
        landed = not armed or state is Ground.IDLE or state is Ground.SPOOLDOWN
        # the inner-loop target of a mode that flies one (Offboard attitude), only airborne
        att = self.active.attitude if state is Ground.AIRBORNE and armed and open_loop is None else None
        return Setpoint(self.ref, armed, armed, gr.spool, reset, self.mode, events, reached,
                        open_loop, landed, att, self.manual.latest)

    def armed_tick(self, t: float, m: SensorInput) -> None:
        gr = self.ground
        if gr.state is not Ground.AIRBORNE:  # idle, spool-up, spool-down
            self.ref = self.ref_at_measurement()
            step = gr.step(t)
            if step == GroundStep.DISARM:
                self.disarm(gr.disarm_reason)
                return
            if gr.state is Ground.IDLE and self.flies_sticks():
                self.on_ground_armed()  # a stick mode lifts off on the throttle (as PX4)
            if step != GroundStep.LIFTOFF:
                return
            self.event("Lift-off")
            self.after_spoolup()
            if not gr.airborne:  # the mode did not take off (the spool-up was aborted)
                return
        # ---- airborne ----
        if gr.spool != 1.0:
            gr.full_spool()
        mode = self.active
        traj = mode.traj
        climb_done = False
        if gr.climbing:  # the lift-off climb: landed state TAKEOFF until it is done
            if mode.phase is Phase.CLIMB:
                if traj is not None and traj.done(t):
                    gr.set_climbing(False)
                    climb_done = True
            else:
                gr.set_climbing(False)
        ref = mode.update(ModeTick(t, m, self.ref, climb_done))
        if mode.handover is not None:  # (read first: a call less on the usual tick)
            nxt = mode.take_handover()
            if nxt is not None:
                self.start_hold(nxt)
                ref = self.active.reference(t)
        if ref is not None:
            self.ref = ref
        es = self.supervisor.est_status  # (dead reckoning: no valid horizontal velocity)
        if gr.touchdown_check(t, m, self._tick_fin, self.home_state.pos, self._thrust, self.hover_thrust,
                              self.ref.vel[2], es is None or not es.dead_reckoning):
            self.event("Landed")
            self.active.touched_down()
            gr.touchdown(t)
            self.active.stop()
            self.ref = self.ref_at_measurement()

    # ---- failsafes ----------------------------------------------------------------------------
    def target_violation(self, x: float, y: float, z: float) -> str | None:
        """Why a target (local NWU; NaN = that part unknown, not checked) is outside the
        geofence or its limits around home, or None if it is allowed."""
        sup = self.supervisor
        return sup.target_violation(x, y, z, sup.fence_home(self.home_state.pos, self.meas))

    def fs_snapshot(self, t: float, m: SensorInput) -> FailsafeTick:
        gr = self.ground
        mode = self.mode
        sticks = self.flies_sticks()
        inp = self.manual.latest  # (ManualControl.last_t, inlined: every tick)
        return FailsafeTick(t, m, self._tick_fin, self.link_ok, gr.armed,
                            gr.armed and gr.state is Ground.AIRBORNE, mode, self.home_state.pos,
                            self.battery, self._saturated, self._land.blind is not None,
                            self._offboard.setpoint_t, inp.t if inp is not None else -math.inf, sticks)

    def flies_sticks(self) -> bool:
        """The active mode flies the sticks (the RC-loss row acts only then, as PX4)."""
        mode = self.mode
        return (mode is FlightMode.ALTITUDE or mode is FlightMode.STABILIZED
                or (mode is FlightMode.POSITION and self._position.piloted))

    def failsafe_tick(self, t: float, m: SensorInput) -> None:
        """Hand the supervisor this tick's snapshot (it calls `fs_host.apply` for what is due)."""
        self.supervisor.tick(self.fs_snapshot(t, m), self.fs_host)


    def start_blind(self) -> None:
        land = self.modes.land
        land.start_blind(self.t, self.supervisor.last_good, self.supervisor.gyro_bias.bias)
        self.set_mode(FlightMode.LAND)
        self.ground.set_climbing(False)
        land.announce_blind()

    def start_descend(self) -> float:
        """Descend (descend_mode.py) where the position is lost; Land, as before, with a
        controller that cannot fly an attitude target. Returns the rank now in effect."""
        why = no_attitude_path(self.params)
        if why is not None:
            self.event(f"Descend impossible ({why}): landing on the estimate", SEV_CRIT)
            self.modes.mission.set_paused(False)
            self.enter(FlightMode.LAND)  # (not `land`: it refuses while the position is lost)
            return float(Action.LAND)
        self.modes.mission.set_paused(False)
        self.modes.descend.hold_level(self.supervisor.level_trim.value)
        self.enter(FlightMode.DESCEND)
        self.ground.set_climbing(False)
        return DESCEND_RANK

    def end_descend(self) -> None:
        """The position is valid again during a Descend: land there on it (a normal Land)."""
        self.event("Local position back: Descend ends, landing", SEV_WARN)
        self.land()
        self.fs_host.in_effect(float(Action.LAND), self.mode)

    def blind_tick(self, t: float, m: SensorInput) -> tuple[float, float, float, float] | None:
        self.ground.full_spool()
        ol = self._land.blind_step(t, m)
        if self._land.blind is None:
            self.event("Blind descent: on the ground", SEV_CRIT)
            self.disarm("Disarmed: landed blind")
        return ol

    def end_blind(self) -> None:
        """The measurement is good again for COM_MEAS_REC_T: land normally from here."""
        self.modes.land.end_blind()
        self.ref = self.ref_at_measurement(keep_motion=True)
        self._reset_once = True
        self.event("Measurement back: blind descent ends, landing", SEV_WARN)
        self.land()
        self.fs_host.in_effect(float(Action.LAND), self.mode)

    def disarm(self, text: str) -> None:
        self.modes.land.end_blind()
        self.fs_host.in_effect(0.0, None)
        self.ground.disarm()
        self.active.stop()
        self.event(text)

    def set_home(self, pos: Vec3, by_command: bool) -> None:
        self.home_state.set(pos, by_command)
        self.event(f"Home set: {self.home_state.describe(self.origin)}")


class _ModeHost:
    """The modes' `ModeHost`: what they ask of the core."""

    def __init__(self, core: CommanderCore) -> None:
        self.core = core
        self.rank = 0.0  # priority of the failsafe action in effect (0: none)
        self.mode: FlightMode | None = None  # the mode that action put us in

    @property
    def params(self) -> ParamRegistry:
        return self.core.params

    @property
    def home(self) -> Vec3 | None:
        return self.core.home_state.pos

    @property
    def meas(self) -> SensorInput | None:
        return self.core.meas

    @property
    def airborne(self) -> bool:
        return self.core.airborne

    def event(self, text: str, severity: int = SEV_INFO) -> None:
        self.core.event(text, severity)

    def limits(self, climb: float | None = None, descent: float | None = None) -> Limits:
        return self.core.limits(climb, descent)

    def height(self) -> float:
        return self.core.height()

    def landing_started(self) -> None:
        self.core.ground.detector.reset()

    def reached_item(self, seq: int) -> None:
        self.core.reached_item(seq)

    def set_speed(self, speed: float, speed_type: int) -> None:
        self.core.set_speed(speed, speed_type)

    def target_violation(self, x: float, y: float, z: float) -> str | None:
        return self.core.target_violation(x, y, z)

    def frame_ctx(self) -> FrameContext:
        return self.core.frame_ctx()

    def liftoff_z_for(self, alt_rel: float | None) -> float:
        return self.core.liftoff_z_for(alt_rel)

    def sticks(self) -> ManualInput | None:
        return self.core.manual.current(self.core.t)


class _FailsafeHost:
    """The failsafe supervisor's `FailsafeHost`: applies its actions to the core, with the
    priority of the action in effect (which it owns: the core sets it only through `in_effect`)."""

    def __init__(self, core: CommanderCore) -> None:
        self.core = core
        self.rank = 0.0  # priority of the failsafe action in effect (0: none)
        self.fs_mode: FlightMode | None = None  # the mode that action put us in

    def apply(self, a: FailsafeAction) -> FailsafeTick:
        """Apply a due action once, unless a stronger failsafe action is already in effect;
        return the snapshot after it (the rows after it read it)."""
        c = self.core
        m = c.meas
        assert m is not None
        if a.key == END_BLIND:
            c.end_blind()
            return c.fs_snapshot(c.t, m)
        if a.key == END_DESCEND:
            c.end_descend()
            return c.fs_snapshot(c.t, m)
        spec = SPECS[a.key]
        act = Action(a.action)
        blind = a.key == "meas_loss" and act == Action.LAND
        # a Land without a horizontal position is a Descend (PX4's fallback of Land)
        descend = not blind and act == Action.LAND and (a.key == "pos_invalid" or c.supervisor.position_lost())
        rank = BLIND_RANK if blind else DESCEND_RANK if descend else float(act)
        if act <= Action.WARN or not c.ground.armed:
            return c.fs_snapshot(c.t, m)
        title = a.legacy or spec.title[0].upper() + spec.title[1:]
        if a.key == "pos_invalid" and c.airborne and not c.needs_position():
            c.event(f"{title}: {c.mode.value} flies on without it", SEV_WARN)
            return c.fs_snapshot(c.t, m)
        name = "blind descent" if blind else "Descend" if descend else ACTION_NAMES[act]
        in_blind = c._land.blind is not None
        in_effect = self.rank if (c.mode == self.fs_mode or in_blind) else 0.0
        if rank <= in_effect and not a.force:
            said = "Descend" if in_effect == DESCEND_RANK else ACTION_NAMES.get(int(in_effect), "action")
            c.event(f"{title}: {name} not applied, a failsafe {said} is in effect", SEV_WARN)
            return c.fs_snapshot(c.t, m)
        c.event(f"{title}: {name}", spec.severity)
        if act == Action.TERMINATE:
            c.disarm(f"Flight termination: {spec.title}")  # latched by the supervisor
        elif not c.airborne:
            if a.key == "meas_loss":
                c.disarm("Disarmed: measurement lost on the ground")
        else:
            if blind:
                c.start_blind()
            elif descend:
                rank = c.start_descend()
            elif act == Action.LAND or (act == Action.RETURN and c.home_state.pos is None):
                c.land()
            elif act == Action.RETURN:
                c.return_to_launch()
            elif act == Action.HOLD:
                c.start_hold(FlightMode.HOLD)
            self.in_effect(rank, c.mode)
        return c.fs_snapshot(c.t, m)

    def in_effect(self, rank: float, mode: FlightMode | None) -> None:
        """The failsafe action now in effect: its priority (0: none) and the mode it put us in."""
        self.rank = rank
        self.fs_mode = mode

    def event(self, text: str, severity: int) -> None:
        self.core.event(text, severity)
