"""What the commander returns: command results, events, the per-tick setpoint, the status."""

from __future__ import annotations

from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from autopilot.control.types import Reference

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


@dataclass(slots=True)  # built every tick: no per-instance __dict__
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
    """

    reference: Reference
    armed: bool
    motors_on: bool
    spool: float
    reset_controller: bool
    mode: FlightMode | str = ""
    events: list[Event] = field(default_factory=list)
    reached: list[int] = field(default_factory=list)
    open_loop: tuple[float, float, float, float] | None = None
