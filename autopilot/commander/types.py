"""What the commander returns: command results, events, the per-tick setpoint, the status."""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from autopilot.control.types import AttitudeTarget, Reference
from autopilot.guidance.orbit import OrbitPos, OrbitYaw

from .manual_input import ManualInput
from .modes import FlightMode, LandedState

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class CommandResult:
    """Outcome of a command: `mav_result` is the MAV_RESULT for COMMAND_ACK."""

    accepted: bool
    reason: str = ""
    mav_result: int = mavlink.MAV_RESULT_ACCEPTED

    @staticmethod
    def ok(reason: str = "") -> CommandResult:
        return CommandResult(True, reason, mavlink.MAV_RESULT_ACCEPTED)

    @staticmethod
    def denied(reason: str) -> CommandResult:
        return CommandResult(False, reason, mavlink.MAV_RESULT_DENIED)

    @staticmethod
    def rejected(reason: str) -> CommandResult:
        """Temporarily rejected: may succeed later (e.g. not yet in the right state)."""
        return CommandResult(False, reason, mavlink.MAV_RESULT_TEMPORARILY_REJECTED)

    @staticmethod
    def failed(reason: str) -> CommandResult:
        return CommandResult(False, reason, mavlink.MAV_RESULT_FAILED)


@dataclass(frozen=True)
class Event:
    """Something a ground station should be told (STATUSTEXT with MAV_SEVERITY)."""

    t: float
    text: str
    severity: int = mavlink.MAV_SEVERITY_INFO


@dataclass
class OrbitState:
    """The orbit being flown: what ORBIT_EXECUTION_STATUS reports and a new DO_ORBIT inherits."""

    radius: float  # [m] signed as MAVLink's: > 0 clockwise seen from above
    speed: float  # [m/s] tangential
    behaviour: int  # ORBIT_YAW_BEHAVIOUR
    angle: float  # [rad] to sweep, 0 = forever
    centre: Vec3  # local NWU (z: the circle's height)
    circle: OrbitPos
    yaw: OrbitYaw


@dataclass(frozen=True)
class CommanderStatus:
    """What the ground station is told about the commander, built when it asks
    (`Commander.status()`); events and reached items are handed over per tick in the Setpoint."""

    mode: FlightMode
    armed: bool
    landed_state: LandedState
    home: Vec3 | None  # local NWU
    home_global: Vec3 | None  # (lat°, lon°, alt m) when a geodetic origin is known
    mission_count: int
    mission_current: int  # seq of the current item (MISSION_CURRENT)
    mission_finished: bool
    spooling_up: bool
    mission_paused: bool = False  # paused by Hold/pause(); `resume` continues the current item
    # failsafes (autopilot.commander.failsafe): active rows, SYS_STATUS health bits they clear,
    # HEARTBEAT system_status they demand (None: no failsafe, the MAVLink layer decides)
    failsafes: tuple[str, ...] = ()
    unhealthy_bits: int = 0
    system_status: int | None = None
    blind_descent: bool = False
    battery_remaining: float = float("nan")  # from the simulator link, 0..1 (NaN: unknown)


class Setpoint:
    """The per-tick output of the commander for the control loop.

    - `reference`: the C² reference for the controller.
    - `armed` / `motors_on`: disarmed means actuators off (zero rotor speed).
    - `spool`: 0..1; the loop commands Ω_i = Ω_min + spool·(Ω_i,cmd − Ω_min). It ramps up over
      COM_SPOOLUP_T before lift-off and down after landing, and is 0 (idle) while armed on the
      ground waiting.
    - `reset_controller`: True while on the ground (idle, spool-up, after touchdown): the loop
      calls `controller.reset(t, meas)` so the observers and integrators do not wind up against
      the ground. Never set with a non-finite measurement (reset would refuse it).
    - `mode`: the flight mode at the end of the tick (the flight log's mode column).
    - `events` / `reached`: the events and the MISSION_ITEM_REACHED seqs of this tick (and of
      the commands since the previous one), each handed over once; the loop queues them for the
      ground-station services (`AutopilotCore.take_events`).
    - `open_loop`: None normally. During a blind descent (measurement lost) it is
      (Tz [N], αφ, αθ, αψ [rad/s²]): the loop bypasses the controller and mixes Tz with
      Γa = J α (nominal J), because the controller cannot run without a measurement.
    - `attitude`: None normally. An `AttitudeTarget` when the mode flies the inner loop itself
      (Offboard on SET_ATTITUDE_TARGET; a Stabilized mode): the loop hands it to
      `controller.update_attitude` instead of the reference, which then only follows the
      measurement (so a switch back to a position mode starts from where the vehicle is).
    - `landed`: the land detector's verdict, the vehicle rests on the ground (disarmed, idle or
      spooling down after a touchdown); the loop hands it to the estimator (its ground
      constraints, docs/estimation.md "On the ground").
    - `sticks`: the latest stick input accepted (MANUAL_CONTROL), None before any: for the
      flight log's manual_control_setpoint (its age says whether it is lost).
    """


    # built every tick: a plain class with its own __init__, not a dataclass (the compiled
    # build would call the __init__ that `dataclasses` generates, interpreted: docs/benchmarks.md)
    __slots__ = ("reference", "armed", "motors_on", "spool", "reset_controller", "mode", "events",
                 "reached", "open_loop", "landed", "attitude", "sticks")

    def __init__(self, reference: Reference, armed: bool, motors_on: bool, spool: float,
                 reset_controller: bool, mode: FlightMode | str = "",
                 events: list[Event] | None = None, reached: list[int] | None = None,
                 open_loop: tuple[float, float, float, float] | None = None,
                 landed: bool = False, attitude: AttitudeTarget | None = None,
                 sticks: ManualInput | None = None) -> None:
        self.reference = reference
        self.armed = armed
        self.motors_on = motors_on
        self.spool = spool
        self.reset_controller = reset_controller
        self.mode = mode
        self.events: list[Event] = [] if events is None else events
        self.reached: list[int] = [] if reached is None else reached
        self.open_loop = open_loop
        self.landed = landed
        self.attitude = attitude
        self.sticks = sticks

    def __repr__(self) -> str:
        return (f"Setpoint(reference={self.reference!r}, armed={self.armed}, motors_on={self.motors_on}, "
                f"spool={self.spool}, reset_controller={self.reset_controller}, mode={self.mode!r}, "
                f"events={self.events!r}, reached={self.reached!r}, open_loop={self.open_loop!r}, "
                f"attitude={self.attitude!r})")
