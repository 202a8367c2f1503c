"""Simulator → autopilot on the link: the measurements of one exchange.

One UDP datagram per exchange:

- ``HIL_SENSOR`` then, when the state sample changed, ``ODOMETRY``.
  ``HIL_SENSOR.time_usec`` is the simulator's current time: the lockstep clock of the exchange.
  ``ODOMETRY.time_usec`` is the time the state sample was taken (it lags with a sensor delay or a
  lower sensor rate). ODOMETRY carries float32 position (``MAV_FRAME_LOCAL_NED``), the attitude
  quaternion (body FRD → NED), linear velocity and body rates in ``MAV_FRAME_BODY_FRD`` (the
  MAVLink definition: velocity in the child frame), so nothing is quantised to 1 cm as the
  integer fields of HIL_STATE_QUATERNION would be.
- ``HIL_SENSOR`` carries the IMU every exchange and the latest magnetometer and barometer
  samples (held between samples); ``fields_updated`` sets the mag / baro bits only in the exchange
  where that sample is new (MAVLink's HIL_SENSOR_UPDATED_FLAGS). Without a sensor readout
  (`encode(aux=None)`) the mag is a constant Earth field rotated by the measured attitude and the
  barometer the ISA pressure of the true altitude, every bit set (the link before the sensor models).
  An accelerometer or gyro turned off by a sensor fault has its bits cleared and NaN values;
  the NaN is what the autopilot reads (a sender that sets no bits at all still has its IMU read).
- ``HIL_GPS`` when the simulated receiver output a fix since the last exchange: ``time_usec`` is
  the exchange time at which the receiver OUTPUTS it (its position is the receiver's latency old).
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
from typing import Any, Final, Protocol

from pymavlink.dialects.v20 import common as mavlink

from simlink.channels import SIM_COMPID
from simlink.codec import PAYLOAD, FrameCodec, split_frames
from simlink.frames import euler_to_quat, quat_rotate, quat_rotate_inverse, quat_to_euler

Vec3 = tuple[float, float, float]

# HIL_SENSOR.fields_updated (HIL_SENSOR_UPDATED_FLAGS): accel, gyro, mag, abs pressure,
# pressure altitude, temperature
ACCEL_GYRO_BITS: Final = 0x7 | 0x38
MAG_BITS: Final = 0x1C0
BARO_BITS: Final = 0x200 | 0x800 | 0x1000  # abs pressure, pressure altitude, temperature
IMU_FIELDS: Final = ACCEL_GYRO_BITS | MAG_BITS | BARO_BITS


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
    state_fresh: bool = False  # an ODOMETRY (a new state sample) in this exchange
    battery_voltage: float = math.nan  # [V] pack, under load (BATTERY_STATUS)
    battery_current: float = math.nan  # [A]
    battery_consumed_mah: float = math.nan
    battery_remaining: float = math.nan  # 0..1 (1 % steps); NaN until a BATTERY_STATUS arrived
    mag: Vec3 = (math.nan, math.nan, math.nan)  # magnetic field, body FLU [gauss]
    mag_fresh: bool = False  # a new magnetometer sample in this exchange
    baro_pressure: float = math.nan  # static pressure [Pa]
    baro_temp: float = math.nan  # [°C]
    baro_fresh: bool = False  # a new barometer sample in this exchange (pressure_alt too)
    gps_fresh: bool = False  # a HIL_GPS in this exchange
    gps_time_usec: int = 0  # HIL_GPS.time_usec (output time, not time of validity)
    gps_lat_e7: int = 0
    gps_lon_e7: int = 0
    gps_alt_mm: int = 0  # AMSL
    gps_vel_nwu: Vec3 = (math.nan, math.nan, math.nan)  # [m/s] NWU (from vn, ve, vd)
    gps_eph: float = math.nan  # [m]
    gps_epv: float = math.nan  # [m]
    gps_fix: int = 0  # GPS_FIX_TYPE
    gps_sats: int = 0


@dataclass(slots=True)
class GpsFix:
    """One receiver output as HIL_GPS carries it (the simulator's GPS model fills it)."""

    lat_e7: int = 0  # [degE7]
    lon_e7: int = 0
    alt_mm: int = 0  # [mm] AMSL
    vel_nwu: Vec3 = (0.0, 0.0, 0.0)  # [m/s] NWU world
    eph: float = math.nan  # horizontal position accuracy [m] (on the wire cm, as PX4 reads it)
    epv: float = math.nan  # [m]
    fix: int = 0  # GPS_FIX_TYPE (0 no GPS, 1 no fix, 3 3D, 5 RTK float, 6 RTK fixed)
    sats: int = 0


class StateSample(Protocol):
    """The state sample the encoder reads (the simulator's `StateMeasurement`), NWU/FLU."""

    @property
    def t(self) -> float: ...  # [s]

    @property
    def pos(self) -> Vec3: ...

    @property
    def vel(self) -> Vec3: ...  # world

    @property
    def euler(self) -> Vec3: ...  # (φ, θ, ψ), ZYX

    @property
    def rates(self) -> Vec3: ...  # Ω_b, body


class AuxReadout(Protocol):
    """The simulator's mag / baro / GPS outputs the encoder reads (`vehicle_sim` sensor suite).

    The ``*_seq`` counters grow by one per new sample: the encoder marks a sample fresh in the
    first exchange (distinct ``time_usec``) that sees its counter change.
    """

    @property
    def mag(self) -> Vec3: ...  # body FLU [gauss]

    @property
    def mag_seq(self) -> int: ...

    @property
    def baro_pressure(self) -> float: ...  # [Pa]

    @property
    def baro_temp(self) -> float: ...  # [°C]

    @property
    def baro_alt(self) -> float: ...  # pressure altitude [m] AMSL

    @property
    def baro_seq(self) -> int: ...

    @property
    def gps(self) -> GpsFix | None: ...  # the last output fix (None: never)

    @property
    def gps_seq(self) -> int: ...


_NAN21 = (math.nan,) + (0.0,) * 20  # covariance "unknown" (first element NaN, MAVLink spec)
# ODOMETRY wire order: time_usec, x, y, z, q[4], vx, vy, vz, p, q, r | 42 covariances, frame ids,
# reset_counter, estimator_type, quality (constant, packed once)
_ODOM_HEAD = "<Q13f"
_ODOM_TAIL = (
    *_NAN21, *_NAN21, mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_FRD, 0,
    mavlink.MAV_ESTIMATOR_TYPE_MOCAP, 100,
)
_P0_HPA: Final = 1013.25
BATTERY_PERIOD_S: Final = 0.1  # simulated seconds between BATTERY_STATUS frames on the link
_BATTERY_PERIOD_USEC: Final = 100_000  # the same in µs (int(BATTERY_PERIOD_S * 1e6))
_U16_NONE = (0xFFFF,) * 9
_MAG_NED = (0.21, 0.015, 0.43)  # Earth field near Zurich [gauss], NED (for the mag channels)


def _cm_u16(x: float) -> int:
    """[m] → uint16 cm, UINT16_MAX when unknown (NaN), saturated below it."""
    return 0xFFFF if not math.isfinite(x) else max(0, min(0xFFFE, int(round(x * 100.0))))


def _cm_i16(x: float) -> int:
    """[m/s] → int16 cm/s, saturated."""
    return max(-32767, min(32767, int(round(x * 100.0)))) if math.isfinite(x) else 0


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
        self._gps = FrameCodec(mavlink.MAVLink_hil_gps_message, sysid, SIM_COMPID)
        # freshness of the aux samples: counters seen at the last earlier exchange time, so a
        # datagram resent for the same time_usec marks (and carries) the same samples
        self._aux_time = -1
        self._aux_prev = (0, 0, 0)
        self._aux_cur = (0, 0, 0)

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

    def gps_frame(self, time_usec: int, fix: GpsFix) -> bytes:
        """HIL_GPS of one receiver output (wire order: time_usec, lat, lon, alt, eph, epv, vel,
        vn, ve, vd, cog, fix_type, satellites_visible, id, yaw)."""
        vn, vw, vu = fix.vel_nwu
        ve, vd = -vw, -vu  # NWU → NED (frames.vec_flip)
        ground = math.hypot(vn, ve)
        cog = int(round(math.degrees(math.atan2(ve, vn)) * 100.0)) % 36000 if ground > 0.0 else 0xFFFF
        return self._gps.pack(
            time_usec, fix.lat_e7, fix.lon_e7, fix.alt_mm, _cm_u16(fix.eph), _cm_u16(fix.epv),
            _cm_u16(ground), _cm_i16(vn), _cm_i16(ve), _cm_i16(vd), cog, fix.fix, fix.sats, 0, 0,
        )

    def _aux_fresh(self, time_usec: int, aux: AuxReadout) -> tuple[bool, bool, bool]:
        """(mag, baro, gps) new in the exchange at `time_usec` (stable under a resend)."""
        if time_usec != self._aux_time:
            self._aux_prev = self._aux_cur
            self._aux_time = time_usec
        cur = self._aux_cur = (aux.mag_seq, aux.baro_seq, aux.gps_seq)
        prev = self._aux_prev
        return cur[0] != prev[0], cur[1] != prev[1], cur[2] != prev[2]

    def encode(self, time_usec: int, meas: StateSample, accel: Vec3, gyro: Vec3, true_alt: float,
               force_state: bool = False, battery: object = None,
               aux: AuxReadout | None = None, imu_bits: int = ACCEL_GYRO_BITS) -> bytes:
        """One datagram: HIL_SENSOR (+ HIL_GPS when `aux` has a new fix, + ODOMETRY when the
        state sample is new or forced, + BATTERY_STATUS of `battery` every BATTERY_PERIOD_S or
        when forced).

        `meas` has t, pos, vel, euler, rates in NWU/FLU (the simulator's measurement);
        `accel`/`gyro` are the IMU sample in FLU (`imu_bits`: their fields_updated bits, fewer
        when a sensor fault turned one off); `true_alt` is the height above home [m], used
        only without `aux` (the simulated mag / baro / GPS; see the module docstring).
        """
        ax, ay, az = accel[0], -accel[1], -accel[2]  # FLU → FRD (frames.vec_flip)
        gx, gy, gz = gyro[0], -gyro[1], -gyro[2]
        phi, theta, psi = meas.euler
        q = euler_to_quat(phi, -theta, -psi)  # frames.euler_flip, without the wrap (q is periodic)
        gps_out = b""
        p_alt: float
        p_hpa: float
        temp: float
        if aux is None:
            p_alt = self.home_alt + true_alt
            # ISA barometric pressure at that altitude [hPa]
            p_hpa = _P0_HPA * (1.0 - 2.25577e-5 * p_alt) ** 5.25588 if p_alt < 44000.0 else 0.0
            mx, my, mz = quat_rotate_inverse(q, _MAG_NED)
            temp, bits = 15.0, IMU_FIELDS
        else:
            mag_new, baro_new, gps_new = self._aux_fresh(time_usec, aux)
            p_alt, p_hpa, temp = aux.baro_alt, aux.baro_pressure * 0.01, aux.baro_temp
            mag = aux.mag
            mx, my, mz = mag[0], -mag[1], -mag[2]  # FLU → FRD
            bits = imu_bits | (MAG_BITS if mag_new else 0) | (BARO_BITS if baro_new else 0)
            if gps_new:
                fix = aux.gps
                if fix is not None:
                    gps_out = self.gps_frame(time_usec, fix)
        c = self._sensor
        c.packer.pack_into(c.buf, PAYLOAD, time_usec, ax, ay, az, gx, gy, gz, mx, my, mz, p_hpa,
                           0.0, p_alt, temp, bits, 0)
        out = c.frame() + gps_out
        if battery is not None and (force_state or time_usec >= self._next_bat_usec
                                    or time_usec < self._next_bat_usec - 2 * _BATTERY_PERIOD_USEC):
            out += self.battery_frame(battery)
            self._next_bat_usec = time_usec + _BATTERY_PERIOD_USEC
        t_usec = int(round(meas.t * 1e6))
        if force_state or t_usec != self._last_state_usec:
            pos, vel, rates = meas.pos, meas.vel, meas.rates
            # NWU/FLU → NED/FRD (frames.vec_flip); velocity rotated into the body frame
            vx, vy, vz = quat_rotate_inverse(q, (vel[0], -vel[1], -vel[2]))
            qw, qx, qy, qz = q
            c = self._odom  # the leading fields; the rest is the constant tail
            c.packer.pack_into(c.buf, PAYLOAD, t_usec, pos[0], -pos[1], -pos[2], qw, qx, qy, qz,
                               vx, vy, vz, rates[0], -rates[1], -rates[2])
            self._last_odom = c.frame()
            self._last_state_usec = t_usec
            return out + self._last_odom
        return out


_ID_SENSOR: Final[int] = mavlink.MAVLINK_MSG_ID_HIL_SENSOR
_ID_ODOM: Final[int] = mavlink.MAVLINK_MSG_ID_ODOMETRY
_ID_BATTERY: Final[int] = mavlink.MAVLINK_MSG_ID_BATTERY_STATUS
_ID_GPS: Final[int] = mavlink.MAVLINK_MSG_ID_HIL_GPS


# the used fields of HIL_SENSOR (wire order time_usec, acc[3], gyro[3], mag[3], abs_pressure,
# diff_pressure, pressure_alt, temperature, fields_updated, id)
_SENSOR_USED: Final = struct.Struct("<Q9ff4xffIx")
if _SENSOR_USED.size != mavlink.MAVLink_hil_sensor_message.unpacker.size:  # pragma: no cover
    raise ImportError("HIL_SENSOR layout changed in this pymavlink")
_ODOM_USED: Final = struct.Struct(_ODOM_HEAD)  # the leading fields (FrameCodec.set_constant_tail checks)
_GPS_FIELDS: Final[struct.Struct] = mavlink.MAVLink_hil_gps_message.unpacker
_BAT_FIELDS: Final[struct.Struct] = mavlink.MAVLink_battery_status_message.unpacker


class MeasurementDecoder:
    """Autopilot side: decodes exchanges into one reused measurement (the state persists).

    `factory` makes that measurement (called once, no arguments): any type with the fields of
    `LinkMeasurement` (the decoder writes them by name), e.g. the autopilot's `SensorInput`.
    """

    def __init__(self, factory: Callable[[], Any] = LinkMeasurement) -> None:
        # the ODOMETRY fields it reads are those the encoder packs (raises if the layout moved)
        FrameCodec(mavlink.MAVLink_odometry_message, 0, 0).set_constant_tail(_ODOM_HEAD, _ODOM_TAIL)
        self.m = factory()

    def decode(self, data: bytes) -> Any | None:
        """Update and return the measurement; None when the datagram holds no HIL_SENSOR."""
        m = self.m
        got_clock = False
        for msgid, _i, buf, off in split_frames(data):
            if msgid == _ID_SENSOR:
                # time_usec, acc, gyro, mag, abs_pressure, pressure_alt, temperature, fields_updated
                f = _SENSOR_USED.unpack_from(buf, off)
                m.time_usec = f[0]
                m.accel = (f[1], -f[2], -f[3])  # FRD → FLU
                m.gyro = (f[4], -f[5], -f[6])
                m.pressure_alt = f[11]
                m.mag = (f[7], -f[8], -f[9])
                m.baro_pressure = f[10] * 100.0  # hPa → Pa
                m.baro_temp = f[12]
                bits: int = f[13]
                m.mag_fresh = bits & MAG_BITS != 0
                m.baro_fresh = bits & 0x200 != 0  # abs pressure
                m.gps_fresh = False  # until a HIL_GPS of this exchange
                m.state_fresh = False  # until an ODOMETRY of this exchange
                got_clock = True
            elif msgid == _ID_ODOM:
                f = _ODOM_USED.unpack_from(buf, off)
                # typed floats (compiled: the arithmetic below unboxed)
                qw: float = f[4]  # body FRD → NED, float32 on the wire:
                qx: float = f[5]
                qy: float = f[6]
                qz: float = f[7]
                n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz) or 1.0  # renormalise
                qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
                m.t = f[0] * 1e-6
                m.pos = (f[1], -f[2], -f[3])
                vx, vy, vz = quat_rotate((qw, qx, qy, qz), (f[8], f[9], f[10]))  # body FRD → NED
                m.vel = (vx, -vy, -vz)
                phi, theta, psi = quat_to_euler(qw, qx, qy, qz)
                m.euler = (phi, -theta, -psi)  # frames.euler_flip (ψ stays in (−π, π])
                m.rates = (f[11], -f[12], -f[13])
                m.have_state = True
                m.state_fresh = True
            elif msgid == _ID_GPS:
                # time_usec, lat, lon, alt, eph, epv, vel, vn, ve, vd, cog, fix_type, sats, id, yaw
                f = _GPS_FIELDS.unpack_from(buf, off)
                m.gps_fresh = True
                m.gps_time_usec = f[0]
                m.gps_lat_e7, m.gps_lon_e7, m.gps_alt_mm = f[1], f[2], f[3]
                m.gps_eph = f[4] * 0.01 if f[4] != 0xFFFF else math.nan
                m.gps_epv = f[5] * 0.01 if f[5] != 0xFFFF else math.nan
                m.gps_vel_nwu = (f[7] * 0.01, -f[8] * 0.01, -f[9] * 0.01)  # NED → NWU
                m.gps_fix = f[11]
                m.gps_sats = f[12]
            elif msgid == _ID_BATTERY:
                f = _BAT_FIELDS.unpack_from(buf, off)
                m.battery_consumed_mah = float(f[0])
                m.battery_voltage = f[3] * 1e-3 if f[3] != 0xFFFF else math.nan
                m.battery_current = f[13] * 0.01 if f[13] != -1 else math.nan
                m.battery_remaining = f[17] * 0.01 if f[17] >= 0 else math.nan
        return m if got_clock else None
