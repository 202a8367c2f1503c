"""What the MAVLink services read from the rest of the autopilot, once per poll.

Why a snapshot: the services never reach into the loop, controller or simulator link; the loop
fills one ``VehicleSnapshot`` per tick (internal frame: world NWU, body FLU) and the services
convert it to NED/FRD at the wire. Fields the autopilot does not know yet stay at their defaults.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from autopilot.control.types import ActuatorCommand, ControllerInternals

Vec3 = tuple[float, float, float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)


@dataclass(slots=True)
class HomePosition:
    """Home in geodetic (deg, deg, m AMSL) and in the local NWU frame (m)."""

    lat: float
    lon: float
    alt: float
    local: Vec3 = ZERO3


@dataclass(slots=True)
class VehicleSnapshot:
    """One tick's view of the vehicle, in the internal frame (NWU / FLU, SI units)."""

    t: float = 0.0  # autopilot clock = simulator time [s]
    pos: Vec3 = ZERO3  # ξ [m], NWU, relative to the geodetic origin
    vel: Vec3 = ZERO3  # υ [m/s], NWU
    acc: Vec3 = ZERO3  # specific force / accel if known [m/s²], NWU (unused = zeros)
    euler: Vec3 = ZERO3  # η = (φ, θ, ψ) [rad], ZYX, NWU/FLU
    rates: Vec3 = ZERO3  # Ω_b [rad/s], FLU
    origin: tuple[float, float, float] = (47.397742, 8.545594, 488.0)  # local-frame origin
    home: HomePosition | None = None
    valid: bool = False  # a fresh measurement has been received from the simulator link
    armed: bool = False
    custom_mode: int = 0  # PX4-layout custom_mode of the current flight mode
    intended_custom_mode: int = 0  # the mode last asked for (CURRENT_MODE.intended_custom_mode)
    landed_state: int = 0  # MAV_LANDED_STATE
    prearm_ok: bool = False  # arming would be accepted (SYS_STATUS PREARM_CHECK health bit)
    failsafe: bool = False  # a failsafe row is active (autopilot.commander.failsafe)
    system_status: int | None = None  # MAV_STATE the failsafes demand (None: derive it)
    unhealthy_bits: int = 0  # SYS_STATUS health bits the active failsafes clear
    actuators: ActuatorCommand = field(default_factory=ActuatorCommand)  # physical Ω1, Ω2, δcx, δcy
    actuators_norm: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # as on the sim link
    internals: ControllerInternals | None = None
    controller: str = ""
    mission_seq: int = 0
    mission_total: int = 0
    mission_state: int = 0  # MISSION_STATE
    tick_period: float = 0.0  # [s]
    tick_compute: float = 0.0  # [s]
    tick_late: float = 0.0  # [s]
    tick_missed: int = 0
    # The simulator's battery (vehicle_sim.battery, sent on the sim link); NaN = unknown.
    battery_voltage: float = float("nan")  # [V] pack, under load
    battery_current: float = float("nan")  # [A]
    battery_consumed_mah: float = float("nan")
    battery_remaining: float = float("nan")  # 0..1
    tick_stats: Any = None  # autopilot.loop.TickStats, for the windowed TICK_* values
    # With the `ekf` estimator (docs/estimation.md): the receiver's last fix (the SensorInput's
    # gps_* fields: GPS_RAW_INT) and the estimator's status (ESTIMATOR_STATUS); None with truth
    gps: Any = None
    estimator: Any = None
    # The IMU, magnetometer and barometer as the autopilot receives them (the SensorInput: raw
    # samples, bias included; HIGHRES_IMU) and how many mag / baro samples have arrived
    imu: Any = None
    # the position estimate is valid (truth: always; the EKF: aligned and fusing GPS, or dead
    # reckoning after it had): LOCAL_POSITION_NED, GLOBAL_POSITION_INT, ODOMETRY only then, as PX4
    position_valid: bool = True
    mag_samples: int = 0
    baro_samples: int = 0
    # New since the previous snapshot (the provider hands each one over once):
    events: tuple = ()  # commander Events (.text, .severity) → STATUSTEXT
    reached: tuple[int, ...] = ()  # mission seqs reached → MISSION_ITEM_REACHED
