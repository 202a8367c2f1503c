"""The commander's state, shared by its parts (ground phases, flight tasks, mission runner,
arming, failsafe checks, mode orchestration): every field declared and initialised here, once,
with the few helpers every part uses (events, mode changes, the reference at the measurement).

The parts are one chain of single inheritance, each part a subclass of the one before:
CommanderState → FailsafeChecks → FlightTasks → Arming → GroundPhases → MissionRunner →
Commander. Why a chain and not mixins: mypyc compiles single inheritance (multiple only through
traits, whose attribute access and calls go through a lookup), and the parts have no state of
their own, so the chain is the same object with the same methods. A part calls the parts after
it through the few methods declared at the end of `CommanderState` (each overridden by its
part; a native virtual call in the compiled build).

Frames: everything is internal NWU (x north, y west, z up), yaw ψ counter-clockwise from north
seen from above; the MAVLink layer converts NED and compass headings at its boundary.
"""

from __future__ import annotations

import logging
import math
from enum import Enum

from autopilot.control.types import Reference
from autopilot.geo import GeoOrigin
from autopilot.guidance import Limits, OffboardFilter, OffboardTarget, Trajectory, wrap_pi
from autopilot.params import ParamRegistry
from autopilot.sensors import SensorInput

from . import parameters as P
from .blind import BlindDescent
from .common import (
    SEV_INFO,
    Vec3,
    finite3,
)
from .failsafe_supervisor import FailsafeSupervisor
from .land_detector import LandDetector, LandDetectorConfig
from .mission import MissionItem, MissionPlan
from .modes import FlightMode
from .types import CommandResult, Event, OrbitState

log = logging.getLogger("autopilot.commander.commander")
# parameters read every tick (failsafe rows, ground phases): a plain dict refreshed on any change
_FS_TICK_PARAMS = ("COM_SPOOLUP_T", "COM_DISARM_LAND", "COM_DISARM_PRFLT")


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
    ORBIT = 9  # flying to, then round, the orbit circle (tasks.py)


class CommanderState:
    """Every field of the commander (see the module docstring); the parts are its subclasses."""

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
        self._home_global_key: tuple[Vec3, GeoOrigin] | None = None
        self._ref = Reference()
        self._traj: Trajectory | None = None
        self._phase = Phase.NONE
        self._phase_until = math.inf
        self._target: Vec3 | None = None  # where the current GOTO is meant to end
        self._acc_rad = 0.0
        self._liftoff_z = 0.0
        self._pending_alt: float | None = None  # take-off altitude asked for while disarmed
        self._yaw_target: float | None = None
        self._orbit: OrbitState | None = None  # the orbit flown while in Orbit mode (tasks.py)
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
        # the failsafe rows and their state (failsafe_supervisor.py); the action in effect
        self._supervisor = FailsafeSupervisor(params)
        self._fs = self._supervisor.monitor
        self._fs_rank = 0.0  # priority of the failsafe action in effect (0: none)
        self._fs_mode: FlightMode | None = None  # the mode that action put us in
        self._battery = math.nan  # remaining fraction from the simulator link (NaN: unknown)
        self._saturated = False
        self._blind: BlindDescent | None = None
        self._blind_ctl = BlindDescent(hover_thrust)
        self._open_loop: tuple[float, float, float, float] | None = None
        self._reset_once = False
        self._tick_fin: bool | None = None  # this tick's measurement all finite (None: no tick)
        self._refresh_cfg()
        params.on_change(None, lambda *_: self._refresh_cfg())

    def _refresh_cfg(self) -> None:
        g = self.params.get_float
        self._detector.cfg = LandDetectorConfig(
            g("LND_VZ_MAX"), g("LND_VXY_MAX"), g("LND_THR_FRAC"), g("LND_ALT_MAX"), g("LND_TRIG_T")
        )
        self._ofb.limits = P.offboard_limits(self.params)
        self._ofb.omega = g("OFB_FILT_W")
        # the failsafe rows read these every tick: a plain dict, refreshed on any change
        self._fsp = {n: g(n) for n in _FS_TICK_PARAMS}

    def _limits(self, climb: float | None = None, descent: float | None = None) -> Limits:
        return P.limits_from(
            self.params,
            v_xy=self._speed_xy,
            v_up=climb if climb is not None else self._speed_up,
            v_down=descent if descent is not None else self._speed_dn,
        )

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

    def _event(self, text: str, severity: int = SEV_INFO) -> None:
        log.info("commander: %s", text)
        self._events.append(Event(self._t, text, severity))

    def _set_mode(self, mode: FlightMode) -> None:
        if mode != self._mode:
            self._mode = mode
            self._event(f"Mode {mode.value}")

    def _height(self) -> float:
        """Height above home (or above the first measured position when there is no home)."""
        if self._meas is None:
            return 0.0
        ref_z = self._home[2] if self._home is not None else 0.0
        return self._meas.pos[2] - ref_z

    def _ref_at_measurement(self, keep_motion: bool = False) -> Reference:
        m = self._meas
        fin = self._tick_fin  # True: inside a tick whose measurement is all finite
        if m is None or not (fin or (finite3(m.pos) and finite3(m.euler))):
            return self._ref
        p = m.pos
        v = m.vel if keep_motion and (fin or finite3(m.vel)) else (0.0, 0.0, 0.0)
        return Reference((p[0], p[1], p[2]), (v[0], v[1], v[2]), (0.0, 0.0, 0.0), wrap_pi(m.euler[2]),
                         0.0, 0.0)

    # ---- implemented by a later part of the chain (see the module docstring) ----------------
    def _start_hold(self, mode: FlightMode) -> None:
        """tasks.FlightTasks."""
        raise NotImplementedError

    def _disarm(self, text: str) -> None:
        """arming.Arming."""
        raise NotImplementedError

    def _on_ground_armed(self) -> None:
        """ground.GroundPhases."""
        raise NotImplementedError

    def _peek_mission_nav(self) -> int | None:
        """mission_runner.MissionRunner."""
        raise NotImplementedError

    def _mission_z(self, it: MissionItem) -> float:
        """mission_runner.MissionRunner."""
        raise NotImplementedError

    def _reached_item(self, seq: int) -> None:
        """mission_runner.MissionRunner."""
        raise NotImplementedError

    def _fly_tick(self, t: float) -> None:
        """commander.Commander."""
        raise NotImplementedError

    def hold(self) -> CommandResult:
        """commander.Commander."""
        raise NotImplementedError

    def land(self) -> CommandResult:
        """commander.Commander."""
        raise NotImplementedError

    def return_to_launch(self) -> CommandResult:
        """commander.Commander."""
        raise NotImplementedError
