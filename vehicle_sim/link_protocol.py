"""The simulator link: what `coax-sim` and `coax-autopilot` must agree on, defined once.

Both sides import this module (design.md, "Packages"): default ports, the message mapping, the
channel map, the frame conversion (through `vehicle_sim.frames`) and a fast MAVLink 2 codec.

Message mapping (one UDP datagram per direction per exchange):

- simulator → autopilot: ``HIL_SENSOR`` then, when the state sample changed, ``ODOMETRY``.
  ``HIL_SENSOR.time_usec`` is the simulator's current time: the lockstep clock of the exchange.
  ``ODOMETRY.time_usec`` is the time the state sample was taken (it lags with a sensor delay or a
  lower sensor rate). ODOMETRY carries float32 position (``MAV_FRAME_LOCAL_NED``), the attitude
  quaternion (body FRD → NED), linear velocity and body rates in ``MAV_FRAME_BODY_FRD`` (the
  MAVLink definition: velocity in the child frame), so nothing is quantised to 1 cm as the
  integer fields of HIL_STATE_QUATERNION would be.
- simulator → autopilot, every `BATTERY_PERIOD_S` of simulated time (and with every forced state):
  ``BATTERY_STATUS`` from the simulated battery (`vehicle_sim.battery`): pack voltage in
  voltages[0] (mV; others UINT16_MAX), current (cA), consumed mAh and hJ, remaining % (floored,
  so a threshold is crossed when the charge really is below it). It is what the autopilot's
  battery failsafe and its BATTERY_STATUS / SYS_STATUS telemetry read.
- autopilot → simulator: ``HIL_ACTUATOR_CONTROLS`` answering the exchange: ``time_usec`` echoes
  the HIL_SENSOR time it answers; ``controls`` per the channel map below, normalized by
  `vehicle_sim.actuators.normalize_command` (Ω/Ω_max ∈ [0, 1], δ/δ_max ∈ [−1, 1]); ``mode`` has
  ``MAV_MODE_FLAG_SAFETY_ARMED`` when armed; ``flags`` bit 0 = lockstep.
- an autopilot announces itself with a ``HEARTBEAT`` to the simulator port; the simulator
  answers whoever spoke last (a restarted autopilot comes from a new port).

Why a hand-rolled codec: pymavlink's objects cost 6–13 µs per pack/parse (design.md, "Time
budgets"), a large share of a 2 ms exchange at 12× real time. The codec here uses pymavlink's
message definitions (struct layout, CRC extra, ids) and pymavlink's CRC, so frames are real
MAVLink 2 that any pymavlink parser reads (tested both ways), with the packers cached and the
header prebuilt.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from vehicle_sim.actuators import denormalize_command, normalize_command
from vehicle_sim.frames import euler_to_quat, quat_to_euler

try:  # pymavlink uses fastcrc when present; same CRC-16/MCRF4XX either way
    from fastcrc.crc16 import mcrf4xx as _mcrf4xx

    def crc16(data: bytes) -> int:
        return _mcrf4xx(data)
except ImportError:  # pragma: no cover - depends on the environment
    from pymavlink.generator.mavcrc import x25crc as _x25crc

    def crc16(data: bytes) -> int:
        return _x25crc(data).crc


Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

# ---------------------------------------------------------------------------------------------
# Ports (PX4 SITL convention, mavlink-notes.md "Ports"); instance N offsets every port by N.
SIM_PORT = 4560  # simulator link, the simulator listens (UDP here; PX4 uses TCP)
GCS_LOCAL_PORT = 18570  # ground-station link: autopilot's bound port ...
GCS_REMOTE_PORT = 14550  # ... sending to QGC / MAVProxy
API_LOCAL_PORT = 14580  # API / offboard link: autopilot's bound port ...
API_REMOTE_PORT = 14540  # ... sending to MAVSDK
LOCALHOST = "127.0.0.1"
MAX_INSTANCE = 99


@dataclass(frozen=True, slots=True)
class Endpoints:
    """Every port of one SITL instance and its MAVLink system id."""

    instance: int
    sim_port: int
    gcs_local: int
    gcs_remote: int
    api_local: int
    api_remote: int
    sysid: int

    def ground_station_lines(self) -> list[str]:
        """What a user connects to (printed by `coax-sitl`)."""
        return [
            f"GCS link: udp {LOCALHOST}:{self.gcs_remote} (vehicle sends from udp port "
            f"{self.gcs_local}; QGroundControl / mavproxy.py --master=udpin:0.0.0.0:{self.gcs_remote})",
            f"API link: udp {LOCALHOST}:{self.api_remote} (vehicle sends from udp port "
            f"{self.api_local}; MAVSDK udpin://0.0.0.0:{self.api_remote})",
            f"simulator link: udp {LOCALHOST}:{self.sim_port}; MAVLink system id {self.sysid}",
        ]


def endpoints(instance: int = 0) -> Endpoints:
    """Ports and sysid of instance N: every port + N, sysid N + 1 (as PX4 multi-vehicle SITL)."""
    if not isinstance(instance, int) or isinstance(instance, bool) or not 0 <= instance <= MAX_INSTANCE:
        raise ValueError(f"--instance must be an integer in [0, {MAX_INSTANCE}], got {instance!r}")
    n = instance
    return Endpoints(
        instance=n,
        sim_port=SIM_PORT + n,
        gcs_local=GCS_LOCAL_PORT + n,
        gcs_remote=GCS_REMOTE_PORT + n,
        api_local=API_LOCAL_PORT + n,
        api_remote=API_REMOTE_PORT + n,
        sysid=n + 1,
    )


# ---------------------------------------------------------------------------------------------
# Channel map of HIL_ACTUATOR_CONTROLS.controls (normalized; see vehicle_sim.actuators)
CH_OMEGA1 = 0  # Ω1, upper rotor, Ω/Ω_max ∈ [0, 1]
CH_OMEGA2 = 1  # Ω2, lower rotor, Ω/Ω_max ∈ [0, 1]
CH_DELTA_CX = 2  # δcx, swashplate, δ/δ_max ∈ [−1, 1]
CH_DELTA_CY = 3  # δcy, swashplate, δ/δ_max ∈ [−1, 1]
MODE_ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED  # 128, in HIL_ACTUATOR_CONTROLS.mode
FLAG_LOCKSTEP = mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP  # 1, in HIL_ACTUATOR_CONTROLS.flags

# Component ids on the simulator link
SIM_COMPID = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER  # 191: the simulator is "another computer"
AUTOPILOT_COMPID = mavlink.MAV_COMP_ID_AUTOPILOT1  # 1

# HIL_SENSOR.fields_updated: accel, gyro, mag, abs pressure, pressure altitude, temperature
IMU_FIELDS = 0x7 | 0x38 | 0x1C0 | 0x200 | 0x800 | 0x1000

__all__ = [
    "API_LOCAL_PORT", "API_REMOTE_PORT", "CH_DELTA_CX", "CH_DELTA_CY", "CH_OMEGA1", "CH_OMEGA2",
    "Endpoints", "FLAG_LOCKSTEP", "FrameCodec", "GCS_LOCAL_PORT", "GCS_REMOTE_PORT",
    "LinkMeasurement", "MODE_ARMED", "SIM_PORT", "ActuatorDecoder", "ActuatorEncoder",
    "ActuatorFrame", "LinkError", "MeasurementDecoder", "MeasurementEncoder", "PortError", "bind_error", "set_realtime_priority", "denormalize_command",
    "endpoints", "euler_to_quat", "iter_frames", "normalize_command", "quat_to_euler",
]


class PortError(RuntimeError):
    """A port a SITL process must bind is taken (or cannot be bound); the message names it."""


def bind_error(what: str, host: str, port: int, err: OSError) -> PortError:
    """One clear line for a failed bind."""
    import errno

    if err.errno == errno.EADDRINUSE:
        return PortError(f"{what}: UDP port {port} is already in use")
    return PortError(f"{what}: cannot bind UDP {host}:{port}: {err.strerror}")


def set_realtime_priority(priority: int, who: str) -> bool:
    """Best effort: SCHED_FIFO at `priority` (1..99) for this process, for paced (real-time) runs.

    Why: on a loaded machine a normal-priority process waits for a core behind other work, and
    that wait is the tick lateness. Needs root or CAP_SYS_NICE; otherwise it logs and returns
    False. The loops sleep between exchanges and spin only briefly, and Linux's RT throttling
    keeps 5 % of each core for everything else.
    """
    import logging
    import os

    if priority <= 0:
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(min(priority, 99)))
    except (PermissionError, AttributeError, OSError) as e:
        logging.getLogger(who).warning("real-time priority %d not available (%s); running at "
                                       "normal priority", priority, e)
        return False
    logging.getLogger(who).info("running with SCHED_FIFO priority %d", priority)
    return True


class LinkError(ValueError):
    """A datagram that is not valid simulator-link MAVLink (bad CRC, truncated, wrong message)."""


# ---------------------------------------------------------------------------------------------
# Attitude helpers (ZYX Euler, body → world), plain floats for the hot path.

def _rot_world_to_body(q: Quat, v: Vec3) -> Vec3:
    """R(q)ᵀ v: a world vector in body axes."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 (q_vec × v); v' = v + w t + q_vec × t, with q conjugated (w, −x, −y, −z)
    tx = 2.0 * (-y * vz + z * vy)
    ty = 2.0 * (-z * vx + x * vz)
    tz = 2.0 * (-x * vy + y * vx)
    return (
        vx + w * tx + (-y * tz + z * ty),
        vy + w * ty + (-z * tx + x * tz),
        vz + w * tz + (-x * ty + y * tx),
    )


def _rot_body_to_world(q: Quat, v: Vec3) -> Vec3:
    """R(q) v: a body vector in world axes."""
    w, x, y, z = q
    vx, vy, vz = v
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


# ---------------------------------------------------------------------------------------------
# MAVLink 2 framing from pymavlink's definitions

_HDR = struct.Struct("<BBBBBBBHB")  # magic, len, incompat, compat, seq, sysid, compid, msgid lo16, hi8
_CRC = struct.Struct("<H")
_MAGIC_V2 = 0xFD
_MAGIC_V1 = 0xFE
_IFLAG_SIGNED = 0x01
_SIGNATURE_LEN = 13


class FrameCodec:
    """Packs and unpacks one message type as MAVLink 2 frames, with pymavlink's layout and CRC.

    Field order is pymavlink's wire order (``ordered_fieldnames``, arrays flattened). Frames are
    sent untruncated (allowed by MAVLink 2); received payloads that a sender truncated are
    zero-padded before unpacking, as the protocol requires.
    """

    __slots__ = (
        "msgid", "crc_extra", "payload", "length", "_extra", "_sysid", "seq",
        "_head", "_tail", "_tail_extra", "_headers",
    )

    def __init__(self, msg_cls: type, sysid: int, compid: int) -> None:
        self.msgid: int = msg_cls.id
        self.crc_extra: int = msg_cls.crc_extra
        self.payload: struct.Struct = msg_cls.unpacker
        self.length: int = msg_cls.unpacker.size
        self._extra = bytes((self.crc_extra,))
        self._sysid = sysid
        self.seq = 0
        self._head: struct.Struct | None = None
        self._tail = b""
        self._tail_extra = self._extra
        # the 9 header bytes after the start byte for each sequence number (only seq varies)
        self._headers = [
            _HDR.pack(_MAGIC_V2, self.length, 0, 0, seq, sysid, compid, self.msgid & 0xFFFF,
                      self.msgid >> 16)[1:]
            for seq in range(256)
        ]

    def set_constant_tail(self, head_format: str, tail: tuple) -> None:
        """Fix the wire-order fields after the first ones (e.g. ODOMETRY's 42 covariances), so
        `pack_head` packs only the leading fields given by `head_format` (cached bytes for the rest).
        """
        head = struct.Struct(head_format)
        n = len(head.unpack(bytes(head.size)))
        probe = tuple(range(1, n + 1))  # distinct small ints survive float32 exactly
        full = self.payload.pack(*probe, *tail)
        if self.payload.unpack(full)[:n] != probe or head.unpack(full[: head.size]) != probe:
            raise ValueError(f"head format {head_format!r} does not match the message layout")
        full = self.payload.pack(*((0,) * n), *tail)
        self._head = head
        self._tail = full[head.size:]
        self._tail_extra = self._tail + self._extra

    def _header(self) -> bytes:
        """The header after the start byte, with the next sequence number."""
        seq = self.seq
        self.seq = (seq + 1) & 0xFF
        return self._headers[seq]

    def pack(self, *fields: float | int) -> bytes:
        """One complete frame (header, payload, CRC) from the fields in wire order."""
        body = self._header() + self.payload.pack(*fields)
        return b"\xfd" + body + _CRC.pack(crc16(body + self._extra))

    def pack_head(self, *fields: float | int) -> bytes:
        """As `pack`, with only the leading fields; the rest is the constant tail."""
        body = self._header() + self._head.pack(*fields)  # type: ignore[union-attr]
        return b"\xfd" + body + self._tail + _CRC.pack(crc16(body + self._tail_extra))

    def unpack_head(self, payload: bytes) -> tuple:
        """The leading fields only (see `set_constant_tail`)."""
        head = self._head
        if len(payload) < head.size:  # type: ignore[union-attr]
            payload = payload + bytes(head.size - len(payload))  # type: ignore[union-attr]
        return head.unpack_from(payload)  # type: ignore[union-attr]

    def unpack(self, payload: bytes) -> tuple:
        """Fields in wire order from a (possibly truncated) payload."""
        if len(payload) < self.length:
            payload = payload + bytes(self.length - len(payload))
        return self.payload.unpack_from(payload)


_EXTRA_BYTE: dict[int, bytes] = {mid: bytes((cls.crc_extra,)) for mid, cls in mavlink.mavlink_map.items()}
_HDR_REST = struct.Struct("<BBBBBBHB")  # the header after the start byte


def iter_frames(data: bytes) -> list[tuple[int, int, int, bytes]]:
    """Split a datagram into MAVLink frames, checking each CRC: [(msgid, sysid, compid, payload)].

    Unknown message ids and MAVLink 1 frames are skipped (counted by the caller as unparsed);
    a bad CRC or a truncated frame raises LinkError, because on this link it means corruption.
    """
    out: list[tuple[int, int, int, bytes]] = []
    n = len(data)
    i = 0
    unpack_hdr = _HDR_REST.unpack_from
    extras = _EXTRA_BYTE
    while i < n:
        magic = data[i]
        if magic == _MAGIC_V2:
            if i + 10 > n:
                raise LinkError("truncated MAVLink 2 header")
            plen, iflags, _cf, _seq, sysid, compid, lo, hi = unpack_hdr(data, i + 1)
            end = i + 10 + plen
            sig = _SIGNATURE_LEN if iflags & _IFLAG_SIGNED else 0
            if end + 2 + sig > n:
                raise LinkError("truncated MAVLink 2 frame")
            msgid = lo | (hi << 16)
            extra = extras.get(msgid)
            if extra is not None:
                if crc16(data[i + 1:end] + extra) != (data[end] | (data[end + 1] << 8)):
                    raise LinkError(f"bad CRC on message id {msgid}")
                out.append((msgid, sysid, compid, data[i + 10:end]))
            i = end + 2 + sig
        elif magic == _MAGIC_V1:
            if i + 1 >= n:
                raise LinkError("truncated MAVLink 1 frame")
            i += 8 + data[i + 1]
        else:
            raise LinkError(f"bad MAVLink start byte 0x{magic:02x} at offset {i}")
    return out


# ---------------------------------------------------------------------------------------------
# Simulator → autopilot

@dataclass(slots=True)
class LinkMeasurement:
    """What the autopilot decodes from one exchange, in the internal frames (NWU world, FLU body).

    Same field names as `autopilot.control.types.Measurement` (t, pos, vel, euler, rates), so it
    can be handed to a controller as is; plus the exchange clock and the IMU sample.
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
        """BATTERY_STATUS of a `vehicle_sim.battery.Battery` (wire order: current_consumed,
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
        mx, my, mz = _rot_world_to_body(q, _MAG_NED)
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
            vx, vy, vz = _rot_world_to_body(q, (vel[0], -vel[1], -vel[2]))
            self._last_odom = self._odom.pack_head(
                t_usec, pos[0], -pos[1], -pos[2], q[0], q[1], q[2], q[3], vx, vy, vz,
                rates[0], -rates[1], -rates[2],
            )
            self._last_state_usec = t_usec
            return out + self._last_odom
        return out


_ID_SENSOR = mavlink.MAVLINK_MSG_ID_HIL_SENSOR
_ID_ODOM = mavlink.MAVLINK_MSG_ID_ODOMETRY
_ID_CONTROLS = mavlink.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS
_ID_HEARTBEAT = mavlink.MAVLINK_MSG_ID_HEARTBEAT
_ID_BATTERY = mavlink.MAVLINK_MSG_ID_BATTERY_STATUS


# the used fields of HIL_SENSOR (wire order time_usec, acc[3], gyro[3], mag[3], abs_pressure,
# diff_pressure, pressure_alt, temperature, fields_updated, id)
_SENSOR_USED = struct.Struct("<Q6f20xf9x")
if _SENSOR_USED.size != mavlink.MAVLink_hil_sensor_message.unpacker.size:  # pragma: no cover
    raise ImportError("HIL_SENSOR layout changed in this pymavlink")


class MeasurementDecoder:
    """Autopilot side: decodes exchanges into one reused LinkMeasurement (the state persists)."""

    def __init__(self) -> None:
        self._odom = FrameCodec(mavlink.MAVLink_odometry_message, 0, 0)
        self._odom.set_constant_tail(_ODOM_HEAD, _ODOM_TAIL)
        self._bat = FrameCodec(mavlink.MAVLink_battery_status_message, 0, 0)
        self.m = LinkMeasurement()

    def decode(self, data: bytes) -> LinkMeasurement | None:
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
                vn = _rot_body_to_world(q, (f[8], f[9], f[10]))  # body FRD velocity → NED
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


# ---------------------------------------------------------------------------------------------
# Autopilot → simulator

@dataclass(slots=True)
class ActuatorFrame:
    """A decoded HIL_ACTUATOR_CONTROLS: the normalized channels and flags."""

    time_usec: int = 0
    u: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    armed: bool = False
    lockstep: bool = False


_ZERO12 = (0.0,) * 12


class ActuatorEncoder:
    """Autopilot side: HIL_ACTUATOR_CONTROLS with the channel map above; also the HEARTBEAT."""

    def __init__(self, sysid: int = 1) -> None:
        self._ctl = FrameCodec(mavlink.MAVLink_hil_actuator_controls_message, sysid, AUTOPILOT_COMPID)
        self._hb = FrameCodec(mavlink.MAVLink_heartbeat_message, sysid, AUTOPILOT_COMPID)

    def encode(self, time_usec: int, u0: float, u1: float, u2: float, u3: float,
               armed: bool, lockstep: bool = True) -> bytes:
        return self._ctl.pack(
            time_usec, FLAG_LOCKSTEP if lockstep else 0, u0, u1, u2, u3, *_ZERO12,
            MODE_ARMED if armed else 0,
        )

    def heartbeat(self, armed: bool = False) -> bytes:
        """Announces the autopilot to the simulator (wire order: custom_mode, type, ...)."""
        base = mavlink.MAV_MODE_FLAG_HIL_ENABLED | (MODE_ARMED if armed else 0)
        return self._hb.pack(
            0, mavlink.MAV_TYPE_COAXIAL, mavlink.MAV_AUTOPILOT_GENERIC, base,
            mavlink.MAV_STATE_ACTIVE, 3,
        )


# the used fields of HIL_ACTUATOR_CONTROLS (wire order time_usec, flags, controls[16], mode)
_CTL_USED = struct.Struct("<QQ4f48xB")
if _CTL_USED.size != mavlink.MAVLink_hil_actuator_controls_message.unpacker.size:  # pragma: no cover
    raise ImportError("HIL_ACTUATOR_CONTROLS layout changed in this pymavlink")


class ActuatorDecoder:
    """Simulator side: finds HIL_ACTUATOR_CONTROLS (and notes HEARTBEATs) in a datagram."""

    def __init__(self) -> None:
        self._ctl = FrameCodec(mavlink.MAVLink_hil_actuator_controls_message, 0, 0)
        self.frame = ActuatorFrame()

    def decode(self, data: bytes) -> tuple[ActuatorFrame | None, bool]:
        """(controls or None, whether a HEARTBEAT was in the datagram)."""
        ctl = None
        hb = False
        for msgid, _s, _c, payload in iter_frames(data):
            if msgid == _ID_CONTROLS:
                if len(payload) < _CTL_USED.size:  # MAVLink 2 truncated trailing zeros
                    payload = payload + bytes(_CTL_USED.size - len(payload))
                # time_usec, flags, controls[0..3], (controls[4..15] skipped), mode
                f = _CTL_USED.unpack_from(payload)
                fr = self.frame
                fr.time_usec = f[0]
                fr.lockstep = bool(f[1] & FLAG_LOCKSTEP)
                fr.u = (f[2 + CH_OMEGA1], f[2 + CH_OMEGA2], f[2 + CH_DELTA_CX], f[2 + CH_DELTA_CY])
                fr.armed = bool(f[6] & MODE_ARMED)
                ctl = fr
            elif msgid == _ID_HEARTBEAT and _c == AUTOPILOT_COMPID:  # not a ground tool's
                hb = True
        return ctl, hb
