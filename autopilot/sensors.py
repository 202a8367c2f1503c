"""What the autopilot's flight software consumes from its sensors, in its own types.

Why here and not in the simulator link: flight software must not depend on the simulator. The
simulator-link decoder fills a `SensorInput` (it is handed the type), a real vehicle's drivers
would fill the same fields, and the commander, guidance, controller and (later) an estimator
read only these. Frames: NWU world, FLU body, ZYX Euler angles (docs/frames).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]


@dataclass(slots=True)
class SensorInput:
    """One exchange's measurements: the state sample, the IMU, magnetometer, barometer, GPS, battery.

    The state sample (t, pos, vel, euler, rates) has the field names of
    `autopilot.control.types.Measurement`, so it is handed to a controller as is.
    """

    time_usec: int = 0  # the exchange's clock [µs] (lockstep time)
    t: float = 0.0  # time the state sample was taken [s]
    pos: Vec3 = (0.0, 0.0, 0.0)  # ξ [m], NWU
    vel: Vec3 = (0.0, 0.0, 0.0)  # υ [m/s], NWU world
    euler: Vec3 = (0.0, 0.0, 0.0)  # η = (φ, θ, ψ) [rad], ZYX, NWU/FLU
    rates: Vec3 = (0.0, 0.0, 0.0)  # Ω_b [rad/s], FLU
    accel: Vec3 = (0.0, 0.0, 0.0)  # IMU specific force [m/s²], FLU
    gyro: Vec3 = (0.0, 0.0, 0.0)  # IMU angular rate [rad/s], FLU
    pressure_alt: float = 0.0  # barometric altitude [m] AMSL
    have_state: bool = False  # a state sample has been received at least once
    state_fresh: bool = False  # a new state sample (ODOMETRY) in this exchange: external vision
    battery_voltage: float = math.nan  # [V] pack, under load
    battery_current: float = math.nan  # [A]
    battery_consumed_mah: float = math.nan
    battery_remaining: float = math.nan  # 0..1; NaN until the battery has reported
    # magnetometer, barometer, GPS receiver (the estimator's inputs; the *_fresh flags are per
    # exchange: True only in the exchange that brought a new sample)
    mag: Vec3 = (math.nan, math.nan, math.nan)  # magnetic field, body FLU [gauss]
    mag_fresh: bool = False  # a new magnetometer sample in this exchange
    baro_pressure: float = math.nan  # static pressure [Pa]
    baro_temp: float = math.nan  # [°C]
    baro_fresh: bool = False  # a new barometer sample in this exchange (pressure_alt too)
    gps_fresh: bool = False  # a new GPS fix in this exchange
    gps_time_usec: int = 0  # the fix's output time [µs] (its position is the receiver latency old)
    gps_lat_e7: int = 0  # [degE7]
    gps_lon_e7: int = 0
    gps_alt_mm: int = 0  # [mm] AMSL
    gps_vel_nwu: Vec3 = (math.nan, math.nan, math.nan)  # [m/s] NWU
    gps_eph: float = math.nan  # horizontal accuracy [m]
    gps_epv: float = math.nan  # vertical accuracy [m]
    gps_fix: int = 0  # GPS_FIX_TYPE
    gps_sats: int = 0  # satellites visible
