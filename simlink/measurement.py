"""Simulator → autopilot on the link: the measurements of one exchange.

One UDP datagram per exchange:

- ``HIL_SENSOR`` then, when the state sample changed, ``ODOMETRY``.
  ``HIL_SENSOR.time_usec`` is the simulator's current time: the lockstep clock of the exchange.
  ``ODOMETRY.time_usec`` is the time the state sample was taken (it lags with a sensor delay or a
  lower sensor rate). ODOMETRY carries float32 position (``MAV_FRAME_LOCAL_NED``), the attitude
  quaternion (body FRD → NED), linear velocity and body rates in ``MAV_FRAME_BODY_FRD`` (the
  MAVLink definition: velocity in the child frame), so nothing is quantised to 1 cm as the
  integer fields of HIL_STATE_QUATERNION would be.
- every `BATTERY_PERIOD_S` of simulated time (and with every forced state): ``BATTERY_STATUS``
  from the simulated battery: pack voltage in voltages[0] (mV; others UINT16_MAX), current (cA),
  consumed mAh and hJ, remaining % (floored, so a threshold is crossed when the charge really is
  below it). It is what the autopilot's battery failsafe and its BATTERY_STATUS / SYS_STATUS
  telemetry read.

The decoder fills a type it is handed (`MeasurementDecoder(factory)`): the autopilot passes its
own sensor-input type, so flight software never depends on this link's `LinkMeasurement`.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from simlink.channels import SIM_COMPID
from simlink.codec import FrameCodec, iter_frames
from simlink.frames import euler_to_quat, quat_rotate, quat_rotate_inverse, quat_to_euler

Vec3 = tuple[float, float, float]

# HIL_SENSOR.fields_updated: accel, gyro, mag, abs pressure, pressure altitude, temperature
IMU_FIELDS = 0x7 | 0x38 | 0x1C0 | 0x200 | 0x800 | 0x1000


@dataclass(slots=True)
class LinkMeasurement:
    """What the autopilot decodes from one exchange, in the internal frames (NWU world, FLU body).

    The link's own record of the fields the decoder writes (the simulator side and tests use it;
    the autopilot hands the decoder its `SensorInput`, which must have the same fields and
    defaults: tests/unit/test_link_protocol.py checks it).
    """

    time_usec: int = 0  # the exchange's lockstep time (HIL_SENSOR.time_usec)
    t: float = 0.0  # time the state sample was taken [s] (ODOMETRY.time_usec)
    pos: Vec3 = (0.0, 0.0, 0.0)  # ξ [m], NWU
    vel: Vec3 = (0.0, 0.0, 0.0)  # υ [m/s], NWU world
    euler: Vec3 = (0.0, 0.0, 0.0)  # η = (φ, θ, ψ) [rad], ZYX, NWU/FLU
    rates: Vec3 = (0.0, 0.0, 0.0)  # Ω_b [rad/s], FLU
    accel: Vec3 = (0.0, 0.0, 0.0)  # IMU specific force [m/s²], FLU
    gyro: Vec3 = (0.0, 0.0, 0.0)  # IMU angular rate [rad/s], FLU
    pressure_alt: float = 0.0  # [m] AMSL
    have_state: bool = False  # an ODOMETRY has been received at least once
    battery_voltage: float = math.nan  # [V] pack, under load (BATTERY_STATUS)
    battery_current: float = math.nan  # [A]
    battery_consumed_mah: float = math.nan
    battery_remaining: float = math.nan  # 0..1 (1 % steps); NaN until a BATTERY_STATUS arrived


_NAN21 = (math.nan,) + (0.0,) * 20  # covariance "unknown" (first element NaN, MAVLink spec)
# ODOMETRY wire order: time_usec, x, y, z, q[4], vx, vy, vz, p, q, r | 42 covariances, frame ids,
# reset_counter, estimator_type, quality (constant, packed once)
_ODOM_HEAD = "<Q13f"
_ODOM_TAIL = (
    *_NAN21, *_NAN21, mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_FRD, 0,
    mavlink.MAV_ESTIMATOR_TYPE_MOCAP, 100,
)
_P0_HPA = 1013.25
BATTERY_PERIOD_S = 0.1  # simulated seconds between BATTERY_STATUS frames on the link
_U16_NONE = (0xFFFF,) * 9
_MAG_NED = (0.21, 0.015, 0.43)  # Earth field near Zurich [gauss], NED (for the mag channels)


class MeasurementEncoder:
    """Simulator side: encodes the IMU sample and the state sample of an exchange."""

    def __init__(self, sysid: int = 1, home_alt: float = 0.0) -> None:
        self._sensor = FrameCodec(mavlink.MAVLink_hil_sensor_message, sysid, SIM_COMPID)
        self._odom = FrameCodec(mavlink.MAVLink_odometry_message, sysid, SIM_COMPID)
        self._odom.set_constant_tail(_ODOM_HEAD, _ODOM_TAIL)
        self.home_alt = home_alt
        self._last_state_usec = -1
        self._last_odom = b""
        self._bat = FrameCodec(mavlink.MAVLink_battery_status_message, sysid, SIM_COMPID)
        self._next_bat_usec = 0

    def battery_frame(self, bat: object) -> bytes:
        """BATTERY_STATUS of a battery model (the simulator's `Battery`) (wire order: current_consumed,
        energy_consumed, temperature, voltages[10], current_battery, id, function, type,
        remaining, time_remaining, charge_state, voltages_ext[4], mode, fault_bitmask)."""
        v_mv = min(65534, max(0, int(bat.voltage * 1000.0)))  # type: ignore[attr-defined]
        cur = max(-32768, min(32767, int(round(bat.current * 100.0))))  # type: ignore[attr-defined]
        pct = int(math.floor(100.0 * bat.charge))  # type: ignore[attr-defined]
        state = (mavlink.MAV_BATTERY_CHARGE_STATE_EMERGENCY if pct <= 0 else
                 mavlink.MAV_BATTERY_CHARGE_STATE_OK)
        return self._bat.pack(
            int(bat.consumed_mah), int(bat.consumed_wh * 36.0), 32767,  # type: ignore[attr-defined]
            v_mv, *_U16_NONE, cur, 0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO,
            pct, 0, state, 0, 0, 0, 0, 0, 0,
        )

    def encode(self, time_usec: int, meas: object, accel: Vec3, gyro: Vec3, true_alt: float,
               force_state: bool = False, battery: object = None) -> bytes:
        """One datagram: HIL_SENSOR (+ ODOMETRY when the state sample is new or forced,
        + BATTERY_STATUS of `battery` every BATTERY_PERIOD_S or when forced).

        `meas` has t, pos, vel, euler, rates in NWU/FLU (the simulator's measurement);
        `accel`/`gyro` are the IMU sample in FLU; `true_alt` is the height above home [m].
        """
        ax, ay, az = accel[0], -accel[1], -accel[2]  # FLU → FRD (frames.vec_flip)
        gx, gy, gz = gyro[0], -gyro[1], -gyro[2]
        p_alt = self.home_alt + true_alt
        # ISA barometric pressure at that altitude [hPa]
        p_hpa = _P0_HPA * (1.0 - 2.25577e-5 * p_alt) ** 5.25588 if p_alt < 44000.0 else 0.0
        phi, theta, psi = meas.euler  # type: ignore[attr-defined]
        q = euler_to_quat(phi, -theta, -psi)  # frames.euler_flip, without the wrap (q is periodic)
        mx, my, mz = quat_rotate_inverse(q, _MAG_NED)
        out = self._sensor.pack(
            time_usec, ax, ay, az, gx, gy, gz, mx, my, mz, p_hpa, 0.0, p_alt, 15.0, IMU_FIELDS, 0,
        )
        if battery is not None and (force_state or time_usec >= self._next_bat_usec
                                    or time_usec < self._next_bat_usec - 2_000_000 * BATTERY_PERIOD_S):
            out += self.battery_frame(battery)
            self._next_bat_usec = time_usec + int(BATTERY_PERIOD_S * 1e6)
        t_usec = int(round(meas.t * 1e6))  # type: ignore[attr-defined]
        if force_state or t_usec != self._last_state_usec:
            pos, vel, rates = meas.pos, meas.vel, meas.rates  # type: ignore[attr-defined]
            # NWU/FLU → NED/FRD (frames.vec_flip); velocity rotated into the body frame
            vx, vy, vz = quat_rotate_inverse(q, (vel[0], -vel[1], -vel[2]))
            self._last_odom = self._odom.pack_head(
                t_usec, pos[0], -pos[1], -pos[2], q[0], q[1], q[2], q[3], vx, vy, vz,
                rates[0], -rates[1], -rates[2],
            )
            self._last_state_usec = t_usec
            return out + self._last_odom
        return out


_ID_SENSOR = mavlink.MAVLINK_MSG_ID_HIL_SENSOR
_ID_ODOM = mavlink.MAVLINK_MSG_ID_ODOMETRY
_ID_BATTERY = mavlink.MAVLINK_MSG_ID_BATTERY_STATUS


# the used fields of HIL_SENSOR (wire order time_usec, acc[3], gyro[3], mag[3], abs_pressure,
# diff_pressure, pressure_alt, temperature, fields_updated, id)
_SENSOR_USED = struct.Struct("<Q6f20xf9x")
if _SENSOR_USED.size != mavlink.MAVLink_hil_sensor_message.unpacker.size:  # pragma: no cover
    raise ImportError("HIL_SENSOR layout changed in this pymavlink")


class MeasurementDecoder:
    """Autopilot side: decodes exchanges into one reused measurement (the state persists).

    `factory` makes that measurement (called once, no arguments): any type with the fields of
    `LinkMeasurement` (the decoder writes them by name), e.g. the autopilot's `SensorInput`.
    """

    def __init__(self, factory: Callable[[], Any] = LinkMeasurement) -> None:
        self._odom = FrameCodec(mavlink.MAVLink_odometry_message, 0, 0)
        self._odom.set_constant_tail(_ODOM_HEAD, _ODOM_TAIL)
        self._bat = FrameCodec(mavlink.MAVLink_battery_status_message, 0, 0)
        self.m = factory()

    def decode(self, data: bytes) -> Any | None:
        """Update and return the measurement; None when the datagram holds no HIL_SENSOR."""
        m = self.m
        got_clock = False
        for msgid, _s, _c, payload in iter_frames(data):
            if msgid == _ID_SENSOR:
                if len(payload) < _SENSOR_USED.size:  # MAVLink 2 truncated trailing zeros
                    payload = payload + bytes(_SENSOR_USED.size - len(payload))
                f = _SENSOR_USED.unpack_from(payload)  # time_usec, acc, gyro, pressure_alt
                m.time_usec = f[0]
                m.accel = (f[1], -f[2], -f[3])  # FRD → FLU
                m.gyro = (f[4], -f[5], -f[6])
                m.pressure_alt = f[7]
                got_clock = True
            elif msgid == _ID_ODOM:
                f = self._odom.unpack_head(payload)
                qw, qx, qy, qz = f[4], f[5], f[6], f[7]  # body FRD → NED, float32 on the wire:
                n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz) or 1.0  # renormalise
                q = (qw / n, qx / n, qy / n, qz / n)
                m.t = f[0] * 1e-6
                m.pos = (f[1], -f[2], -f[3])
                vn = quat_rotate(q, (f[8], f[9], f[10]))  # body FRD velocity → NED
                m.vel = (vn[0], -vn[1], -vn[2])
                phi, theta, psi = quat_to_euler(*q)
                m.euler = (phi, -theta, -psi)  # frames.euler_flip (ψ stays in (−π, π])
                m.rates = (f[11], -f[12], -f[13])
                m.have_state = True
            elif msgid == _ID_BATTERY:
                f = self._bat.unpack(payload)
                m.battery_consumed_mah = float(f[0])
                m.battery_voltage = f[3] * 1e-3 if f[3] != 0xFFFF else math.nan
                m.battery_current = f[13] * 0.01 if f[13] != -1 else math.nan
                m.battery_remaining = f[17] * 0.01 if f[17] >= 0 else math.nan
        return m if got_clock else None
