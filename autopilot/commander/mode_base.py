"""What every flight mode is: an object that owns its phase, its target and its trajectory
(PX4's FlightTasks), entered with `activate(t, from_ref)` and advanced by `update(tick)`, which
returns the reference to fly (None: keep the last one).

Why objects: a mode is tested alone (tests/unit/test_modes_*.py build no `Commander`), and a new
mode is a new class registered in `mode_registry.py`, not an edit of shared state. What a mode
needs of the rest of the commander (the clock, home, the speed limits, events, the geofence) it
asks through `ModeHost`. Each task plans a C² trajectory from the reference flown now (never from
the measurement), so entering a mode never makes the reference jump.

The tasks every mode may fly are methods of `Mode`, each writing only the mode's own fields:
`fly_to` (a go-to leg), `hold_here`, `descend` (the landing descent) and `start_return` /
`return_tick` (climb → cruise → delay → descent).
"""

from __future__ import annotations

import logging
import math
from enum import Enum, IntEnum
from typing import Protocol

from autopilot.control.types import AttitudeTarget, Reference
from autopilot.guidance import Limits, Trajectory, plan_descent, plan_goto, plan_hold
from autopilot.params import ParamRegistry
from autopilot.sensors import SensorInput

from .common import SEV_INFO, SEV_WARN, Vec3
from .manual_input import ManualInput
from .mission import FrameContext
from .modes import FlightMode

log = logging.getLogger(__name__)


class Phase(Enum):
    """Sub-phase of a mode's task."""

    NONE = 0
    GOTO = 1  # flying to the item/target
    HOLD = 2  # holding for a time (until phase_until)
    LOITER = 3  # holding until told otherwise
    LANDING = 4
    RTL_CLIMB = 5
    RTL_CRUISE = 6
    RTL_DELAY = 7
    CLIMB = 8  # climbing to a take-off altitude
    ORBIT = 9  # flying to, then round, the orbit circle


class Liftoff(IntEnum):
    """What a mode does when the spool-up ends (`Mode.lifted_off`)."""

    ABORT = 0  # the mode does not fly: spool down again
    CLIMB = 1  # a lift-off climb (landed state TAKEOFF until it is done)
    FLY = 2  # fly at once (no climb)


def measured_reference(m: SensorInput | None) -> Reference | None:
    """The reference while the inner loop flies (Offboard on attitude setpoints, Stabilized):
    the measured position, velocity and yaw (what a switch to a position-level mode plans from,
    without a jump), None when not finite. Not at rest, nor the velocity cut to the planners'
    limits: tried on offboard_attitude.py, a reference at rest made the position loop brake a
    19 m/s climb with a 5 m/s drift at the thrust floor and lose the attitude (roll −136°,
    terminated); cut to MPC_Z_VEL_MAX_UP it braked at the thrust floor for 1.5 s. A plan from
    beyond the speed limits brakes harder instead (guidance/planner.py, OVERSPEED)."""
    if m is None:
        return None
    p, v, e = m.pos, m.vel, m.euler
    s = p[0] + p[1] + p[2] + v[0] + v[1] + v[2] + e[2]
    if s - s != 0.0:
        return None
    yaw = (e[2] + math.pi) % (2.0 * math.pi) - math.pi
    return Reference((p[0], p[1], p[2]), (v[0], v[1], v[2]), (0.0, 0.0, 0.0), yaw, 0.0, 0.0)


class ModeHost(Protocol):
    """What a mode asks of the commander (the commander's adapter; a small fake in tests)."""

    @property
    def params(self) -> ParamRegistry: ...

    @property
    def home(self) -> Vec3 | None: ...

    @property
    def meas(self) -> SensorInput | None: ...

    @property
    def airborne(self) -> bool: ...

    def event(self, text: str, severity: int = SEV_INFO) -> None: ...

    def limits(self, climb: float | None = None, descent: float | None = None) -> Limits: ...

    def height(self) -> float: ...

    def landing_started(self) -> None: ...

    def reached_item(self, seq: int) -> None: ...

    def set_speed(self, speed: float, speed_type: int) -> None: ...

    def target_violation(self, x: float, y: float, z: float) -> str | None: ...

    def frame_ctx(self) -> FrameContext: ...

    def liftoff_z_for(self, alt_rel: float | None) -> float: ...

    def sticks(self) -> ManualInput | None:
        """The stick input to fly now (None: none, or lost: older than COM_RC_LOSS_T)."""
        ...


class ModeTick:
    """One tick as a mode sees it: the time, the measurement, and the reference flown now."""

    __slots__ = ("t", "meas", "ref", "liftoff_done")

    def __init__(self, t: float, meas: SensorInput, ref: Reference, liftoff_done: bool) -> None:
        self.t = t
        self.meas = meas
        self.ref = ref
        self.liftoff_done = liftoff_done  # the lift-off climb ended on this tick


class Mode:
    """A flight mode: its id, phase, target and trajectory (see the module docstring).

    The base class is a mode that holds where it is; a mode overrides what it does otherwise.
    """

    def __init__(self, mode_id: FlightMode, host: ModeHost) -> None:
        self.mode_id = mode_id
        self.host = host
        self.phase = Phase.NONE
        self.traj: Trajectory | None = None
        self.target: Vec3 | None = None  # where the current go-to leg is meant to end
        self.yaw_target: float | None = None
        self.acc_rad = 0.0
        self.phase_until = math.inf
        self.handover: FlightMode | None = None  # the mode to switch to, asked by `update`
        # a mode that flies the controller's inner loop itself (Offboard on attitude setpoints,
        # a Stabilized mode) sets this; the commander hands it to the loop while airborne
        # (`Setpoint.attitude`), and its reference then only follows the measurement
        self.attitude: AttitudeTarget | None = None

    # ---- the life of a mode -----------------------------------------------------------------
    def activate(self, t: float, from_ref: Reference) -> None:
        """Entered: hold where the reference is (when flying)."""
        self.hold_here(t, from_ref)

    def update(self, tick: ModeTick) -> Reference | None:
        """One airborne tick: advance the phases; the reference to fly (None: keep the last, or
        `handover` is set and the next mode flies)."""
        traj = self.traj  # `reference`, inlined (every tick)
        return traj.sample(tick.t) if traj is not None else None

    def reference(self, t: float) -> Reference | None:
        traj = self.traj
        return traj.sample(t) if traj is not None else None

    def stop(self) -> None:
        """Touched down or disarmed: nothing to fly."""
        self.traj = None
        self.phase = Phase.NONE

    def take_handover(self) -> FlightMode | None:
        h, self.handover = self.handover, None
        return h

    @property
    def landing(self) -> bool:
        return self.phase is Phase.LANDING

    def liftoff_z(self) -> float | None:
        """Armed on the ground in this mode: the lift-off height (NaN: lift off, no climb), or
        None (the mode does not take off by itself)."""
        return None

    def lifted_off(self, t: float, ref: Reference, z: float) -> Liftoff:
        """The spool-up ended in this mode (`z`: the lift-off height asked for)."""
        return Liftoff.ABORT

    def speed_changed(self, t: float, ref: Reference, horizontal: bool) -> None:
        """A new speed setting (`horizontal`: the horizontal one): re-plan a go-to in progress
        so it applies now."""
        if self.host.airborne and self.phase in (Phase.GOTO, Phase.RTL_CRUISE) and self.target is not None:
            self.traj = plan_goto(t, ref, self.target, self.yaw_target, self.host.limits())

    def touched_down(self) -> None:
        """The land detector saw the touchdown in this mode."""

    # ---- the tasks --------------------------------------------------------------------------
    def hold_here(self, t: float, ref: Reference) -> None:
        self.phase = Phase.LOITER
        if self.host.airborne:
            self.traj = plan_hold(t, ref, self.host.limits())
            self.target = None

    def fly_to(self, t: float, ref: Reference, target: Vec3, yaw: float | None, phase: Phase) -> None:
        h = self.host
        lim = h.limits()
        if phase == Phase.CLIMB:
            lim = h.limits(climb=h.params.get_float("MPC_TKO_SPEED"))
        self.traj = plan_goto(t, ref, target, yaw, lim)
        self.target = target
        self.yaw_target = yaw
        self.phase = phase
        self.acc_rad = h.params.get_float("MIS_ACC_RAD")

    def descend(self, t: float, ref: Reference) -> None:
        h = self.host
        home = h.home
        hz = home[2] if home is not None else ref.pos[2] - h.height()
        slow_z = hz + h.params.get_float("MPC_LAND_ALT1")
        self.traj = plan_descent(t, ref, h.limits(), h.params.get_float("MPC_LAND_SPEED"), slow_z)
        self.target = None
        self.phase = Phase.LANDING
        h.landing_started()
        h.event("Landing")

    def start_return(self, t: float, ref: Reference) -> None:
        h = self.host
        home = h.home
        if home is None:  # cannot happen after arming on a valid position; land instead
            h.event("Return without home: landing here", SEV_WARN)
            self.descend(t, ref)
            return
        g = h.params.get_float
        z_ret = max(ref.pos[2], home[2] + g("RTL_RETURN_ALT"))
        ceiling = g("GF_MAX_VER_DIST")
        if ceiling > 0.0:  # never climb through the geofence ceiling (a margin below it)
            z_cap = home[2] + ceiling - min(1.0, 0.2 * ceiling)
            z_ret = max(ref.pos[2], min(z_ret, z_cap))
        self.fly_to(t, ref, (ref.pos[0], ref.pos[1], z_ret), None, Phase.RTL_CLIMB)
        h.event("Returning home")

    def return_tick(self, t: float, ref: Reference) -> bool:
        """Advance the Return phases; True when in the landing phase."""
        home = self.host.home
        assert home is not None
        if self.traj is None or not self.traj.done(t):
            return self.phase == Phase.LANDING
        if self.phase == Phase.RTL_CLIMB:
            self.fly_to(t, ref, (home[0], home[1], ref.pos[2]), None, Phase.RTL_CRUISE)
        elif self.phase == Phase.RTL_CRUISE:
            self.phase = Phase.RTL_DELAY
            self.phase_until = t + self.host.params.get_float("RTL_LAND_DELAY")
        elif self.phase == Phase.RTL_DELAY and t >= self.phase_until:
            self.descend(t, ref)
        return self.phase == Phase.LANDING
