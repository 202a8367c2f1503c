"""The ULog topics PX4 Flight Review draws its health plots from: the sensors (magnetometer,
barometer, IMU vibration), the controls (thrust and torque setpoints, motors and servos), the
process's CPU and RAM, and the failsafe flags, with PX4's names, fields and types (a subset of
PX4's msg/ definitions; tests/unit/test_px4_msg_fields.py checks them against PX4's files).

Why a module of its own: `autopilot.ulog.topics` writes the flight's state and setpoints; these
are what PX4's logger adds by default, and what Flight Review's "Vibration Metrics", "Raw
Magnetic Field", "Thrust and Magnetic Field", "Actuator Controls", "CPU & RAM", "Temperature"
and "Failsafe Flags" plots read (docs/logs.md).
"""

from __future__ import annotations

import math
import os
import time
from typing import Final

F, F3, U64, U32, U8, B = "float", "float[3]", "uint64_t", "uint32_t", "uint8_t", "bool"

#: the simulated IMU / magnetometer / barometer's device ids (gcs_params' CAL_*_ID for the first two)
IMU_DEVICE_ID: Final = 1310988
MAG_DEVICE_ID: Final = 197388
BARO_DEVICE_ID: Final = 6620172
VIBRATION_ALPHA: Final = 0.01  # PX4's VehicleIMU: metric = 0.99 · metric + 0.01 · |Δ sample|

HEALTH_TOPICS: Final[dict[str, list[tuple[str, str]]]] = {
    "vehicle_thrust_setpoint": [(U64, "timestamp_sample"), (F3, "xyz")],
    "vehicle_torque_setpoint": [(U64, "timestamp_sample"), (F3, "xyz")],
    "actuator_motors": [(U64, "timestamp_sample"), ("uint16_t", "reversible_flags"),
                        ("float[12]", "control")],
    "actuator_servos": [(U64, "timestamp_sample"), ("float[8]", "control")],
    "vehicle_magnetometer": [(U64, "timestamp_sample"), (U32, "device_id"), (F3, "magnetometer_ga"),
                             (U8, "calibration_count")],
    "vehicle_air_data": [(U64, "timestamp_sample"), (U32, "baro_device_id"), (F, "baro_alt_meter"),
                         (F, "baro_pressure_pa"), (F, "ambient_temperature"), (U8, "temperature_source"),
                         (F, "rho"), (U8, "calibration_count")],
    "sensor_baro": [(U64, "timestamp_sample"), (U32, "device_id"), (F, "pressure"), (F, "temperature"),
                    (U32, "error_count")],
    "vehicle_imu_status": [(U32, "accel_device_id"), (U32, "gyro_device_id"),
                           ("uint32_t[3]", "accel_clipping"), ("uint32_t[3]", "gyro_clipping"),
                           (U32, "accel_error_count"), (U32, "gyro_error_count"),
                           (F, "accel_rate_hz"), (F, "gyro_rate_hz"), (F, "accel_raw_rate_hz"),
                           (F, "gyro_raw_rate_hz"), (F, "accel_vibration_metric"),
                           (F, "gyro_vibration_metric"), (F, "delta_angle_coning_metric"),
                           (F3, "mean_accel"), (F3, "mean_gyro"), (F3, "var_accel"), (F3, "var_gyro"),
                           (F, "temperature_accel"), (F, "temperature_gyro")],
    "cpuload": [(F, "load"), (F, "ram_usage")],
    # the sticks (Flight Review's "Manual Control Inputs"): PX4's axes, throttle in [−1, 1]
    "manual_control_setpoint": [(U64, "timestamp_sample"), (B, "valid"), (U8, "data_source"),
                                (F, "roll"), (F, "pitch"), (F, "yaw"), (F, "throttle"), (F, "flaps"),
                                (F, "aux1"), (F, "aux2"), (B, "sticks_moving")],
    # no switches are mapped (a joystick through MAVLink): mode slot and kill switch "none"
    "manual_control_switches": [(U64, "timestamp_sample"), (U8, "mode_slot"), (U8, "kill_switch"),
                                (U32, "switch_changes")],
    "failsafe_flags": [(B, "angular_velocity_invalid"), (B, "attitude_invalid"),
                       (B, "local_altitude_invalid"), (B, "local_position_invalid"),
                       (B, "local_velocity_invalid"), (B, "global_position_invalid"),
                       (B, "home_position_invalid"), (B, "manual_control_signal_lost"),
                       (B, "gcs_connection_lost"), (U8, "battery_warning"), (B, "battery_unhealthy"),
                       (B, "fd_critical_failure"), (B, "geofence_breached")],
}
CPULOAD_US: Final = 500_000  # PX4's load_mon publishes cpuload at 2 Hz
SOURCE_MAVLINK_0: Final = 2  # manual_control_setpoint.data_source: MAVLink instance 0


def air_density(pressure_pa: float, temp_c: float) -> float:
    """ρ = p / (R T) of dry air (PX4's VehicleAirData does the same)."""
    return pressure_pa / (287.1 * (temp_c + 273.15))


class ImuStats:
    """What vehicle_imu_status reports of the IMU between two of its records: PX4's vibration
    metrics (a low-passed norm of the sample-to-sample change) and the mean and variance."""

    def __init__(self) -> None:
        self.accel_vib = 0.0
        self.gyro_vib = 0.0
        self._last_a = (math.nan, math.nan, math.nan)
        self._last_g = (math.nan, math.nan, math.nan)
        self.n = 0
        self.sa = [0.0, 0.0, 0.0]
        self.sg = [0.0, 0.0, 0.0]
        self.qa = [0.0, 0.0, 0.0]
        self.qg = [0.0, 0.0, 0.0]

    def add(self, a: tuple[float, float, float], g: tuple[float, float, float]) -> None:
        la, lg = self._last_a, self._last_g
        if la[0] == la[0]:
            da = math.sqrt((a[0] - la[0]) ** 2 + (a[1] - la[1]) ** 2 + (a[2] - la[2]) ** 2)
            dg = math.sqrt((g[0] - lg[0]) ** 2 + (g[1] - lg[1]) ** 2 + (g[2] - lg[2]) ** 2)
            self.accel_vib = (1.0 - VIBRATION_ALPHA) * self.accel_vib + VIBRATION_ALPHA * da
            self.gyro_vib = (1.0 - VIBRATION_ALPHA) * self.gyro_vib + VIBRATION_ALPHA * dg
        self._last_a, self._last_g = a, g
        self.n += 1
        for i in range(3):
            self.sa[i] += a[i]
            self.sg[i] += g[i]
            self.qa[i] += a[i] * a[i]
            self.qg[i] += g[i] * g[i]

    def take(self) -> tuple[list[float], list[float], list[float], list[float]]:
        """(mean accel, mean gyro, var accel, var gyro) since the last take; then reset."""
        n = max(1, self.n)
        ma = [s / n for s in self.sa]
        mg = [s / n for s in self.sg]
        va = [max(0.0, q / n - m * m) for q, m in zip(self.qa, ma, strict=True)]
        vg = [max(0.0, q / n - m * m) for q, m in zip(self.qg, mg, strict=True)]
        self.n = 0
        self.sa, self.sg, self.qa, self.qg = [0.0] * 3, [0.0] * 3, [0.0] * 3, [0.0] * 3
        return ma, mg, va, vg


class CpuLoad:
    """The autopilot process's own CPU load (its CPU time over the wall time since the last
    sample, 0..1 of one core) and RAM usage (resident set over the machine's memory)."""

    def __init__(self) -> None:
        self._cpu = time.process_time()
        self._wall = time.monotonic()
        self._page = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096
        try:
            self._total = float(os.sysconf("SC_PHYS_PAGES")) * self._page
        except (ValueError, OSError, AttributeError):
            self._total = 0.0

    def sample(self) -> tuple[float, float]:
        cpu, wall = time.process_time(), time.monotonic()
        dw = wall - self._wall
        load = (cpu - self._cpu) / dw if dw > 0.0 else 0.0
        self._cpu, self._wall = cpu, wall
        ram = 0.0
        if self._total > 0.0:
            try:
                with open("/proc/self/statm", "rb") as fh:
                    ram = float(fh.read().split()[1]) * self._page / self._total
            except (OSError, IndexError, ValueError):
                ram = 0.0
        return min(1.0, max(0.0, load)), ram
