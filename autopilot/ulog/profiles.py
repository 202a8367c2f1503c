"""Which ULog topics are logged at what rate: PX4's logging profiles (`SDLOG_PROFILE` bits).

Why: logging every control topic at the 500 Hz control rate wrote ≈ 10 MB per simulated minute,
3–10× what PX4's default profile writes, and a log that size takes minutes to download over
MAVLink. PX4's logger (src/modules/logger/logged_topics.cpp) gives each topic a minimum interval
[ms] per profile (0 = every update); the profiles are bits of `SDLOG_PROFILE`, applied in bit
order, a later profile's interval replacing an earlier one's. The intervals below are PX4's for
the topics we log (its `SYS_HITL` ground-truth rates for the `*_groundtruth` topics); our own
topics get the rate of the PX4 topic closest to them (docs/logs.md, "Profiles").
"""

from __future__ import annotations

from typing import Final

from autopilot.params import Param, param

DEFAULT: Final = 1 << 0
ESTIMATOR_REPLAY: Final = 1 << 1
THERMAL_CALIBRATION: Final = 1 << 2
SYSTEM_IDENTIFICATION: Final = 1 << 3
HIGH_RATE: Final = 1 << 4
DEBUG_TOPICS: Final = 1 << 5
SENSOR_COMPARISON: Final = 1 << 6
VISION_AND_AVOIDANCE: Final = 1 << 7
RAW_IMU_GYRO_FIFO: Final = 1 << 8
RAW_IMU_ACCEL_FIFO: Final = 1 << 9
MAVLINK_TUNNEL: Final = 1 << 10
HIGH_RATE_SENSORS: Final = 1 << 11
ALL_BITS: Final = (1 << 12) - 1

#: PX4's add_default_topics() rates [ms] for the topics we have
_DEFAULT: Final[dict[str, int]] = {
    "vehicle_attitude": 50,
    "vehicle_angular_velocity": 20,
    "vehicle_attitude_setpoint": 50,
    "vehicle_rates_setpoint": 20,
    "vehicle_thrust_setpoint": 20,
    "vehicle_torque_setpoint": 20,
    "actuator_motors": 100,
    "actuator_servos": 100,
    "actuator_outputs": 100,
    "vehicle_local_position": 100,
    "vehicle_local_position_setpoint": 100,
    "trajectory_setpoint": 200,
    "vehicle_global_position": 200,
    "vehicle_gps_position": 100,
    "sensor_combined": 5,  # every update: PX4's IMU_INTEG_RATE of 200 Hz (here the tick is 2 ms)
    "vehicle_acceleration": 50,
    "vehicle_air_data": 200,
    "vehicle_magnetometer": 200,
    "sensor_baro": 1000,
    "vehicle_imu_status": 1000,
    "battery_status": 200,
    "vehicle_status": 0,
    "vehicle_land_detected": 0,
    "failsafe_flags": 0,
    "cpuload": 0,
    "estimator_status": 200,
    "estimator_status_flags": 10,
    "yaw_estimator_status": 1000,
    "manual_control_setpoint": 200,
    "manual_control_switches": 0,  # on change: here once, when the first sticks arrive
    # SYS_HITL (simulation) ground truth
    "vehicle_angular_velocity_groundtruth": 10,
    "vehicle_attitude_groundtruth": 10,
    "vehicle_local_position_groundtruth": 20,
    # ours: the paper's quantities at the rate of the PX4 topic they sit beside
    "mixer_status": 20,  # thrust / torque commanded and achieved: as vehicle_thrust_setpoint
    "tracking_errors": 20,  # δ1…δ4: as vehicle_rates_setpoint
    "ftdo_estimates": 20,
    "tick_timing": 100,
}
#: add_estimator_replay_topics(): what the estimator reads, every update
_ESTIMATOR_REPLAY: Final[dict[str, int]] = {
    "sensor_combined": 0, "vehicle_air_data": 0, "vehicle_gps_position": 0,
    "vehicle_land_detected": 0, "vehicle_magnetometer": 0, "vehicle_status": 0,
}
#: add_system_identification_topics(): IMU and controls at full rate
_SYSTEM_IDENTIFICATION: Final[dict[str, int]] = {
    "sensor_combined": 0, "vehicle_angular_velocity": 0, "vehicle_torque_setpoint": 0,
    "vehicle_acceleration": 0, "actuator_motors": 0, "mixer_status": 0,
}
#: add_high_rate_topics(): the control topics at full rate (our own control topics with them)
_HIGH_RATE: Final[dict[str, int]] = {
    "manual_control_setpoint": 0, "sensor_combined": 0, "vehicle_angular_velocity": 0,
    "vehicle_attitude": 0, "vehicle_attitude_setpoint": 0, "vehicle_rates_setpoint": 0,
    "actuator_motors": 0, "actuator_servos": 0, "vehicle_thrust_setpoint": 0, "vehicle_torque_setpoint": 0,
    "mixer_status": 0, "tracking_errors": 0, "ftdo_estimates": 0, "tick_timing": 0,
}
#: add_thermal_calibration_topics() / add_sensor_comparison_topics(): raw sensors at 10 Hz
_RAW_SENSORS: Final[dict[str, int]] = {"sensor_baro": 100}

#: (bit, topic → interval [ms]) in PX4's order of application
PROFILES: Final[tuple[tuple[int, dict[str, int]], ...]] = (
    (DEFAULT, _DEFAULT),
    (ESTIMATOR_REPLAY, _ESTIMATOR_REPLAY),
    (THERMAL_CALIBRATION, _RAW_SENSORS),
    (SYSTEM_IDENTIFICATION, _SYSTEM_IDENTIFICATION),
    (HIGH_RATE, _HIGH_RATE),
    (SENSOR_COMPARISON, _RAW_SENSORS),
)

LOG_PARAMS: tuple[Param, ...] = (
    param("SDLOG_PROFILE", int, DEFAULT, 0, ALL_BITS, "",
          "Logging topics, PX4's bits: 1 default set (PX4's rates, <= 3 MB/min), 2 estimator "
          "replay, 4 thermal calibration, 8 system identification, 16 high rate (the control "
          "topics every tick), 64 sensor comparison; 0 = the default set. Read at arming"),
)


def intervals(profile: int) -> dict[str, int]:
    """topic → minimum interval [ms] (0 = every update) of the topics `profile` logs; a topic
    not in the result is not logged. 0 (no bit set) is the default set, as PX4's logger does."""
    if profile & ALL_BITS == 0:
        profile = DEFAULT
    out: dict[str, int] = {}
    for bit, table in PROFILES:
        if profile & bit:
            out.update(table)
    return out


def every_ticks(interval_ms: int, period_us: int) -> int:
    """Ticks between two records of a topic updated every tick: PX4's logger writes an update
    when at least `interval_ms` passed since the last record it wrote."""
    if interval_ms <= 0:
        return 1
    return max(1, -(-interval_ms * 1000 // period_us))
