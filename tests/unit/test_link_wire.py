"""The simulator link's bytes and decoded values, pinned: a fixed sequence of exchanges (every
message, resends, the sequence number wrapping, truncated and foreign frames) encoded and decoded,
and the SHA-256 of the datagrams and of every decoded field compared with the digests recorded
from the codec of 696610b. A rewrite of the codec (for speed) must give the same wire bytes and
the same decoded measurement to the last bit; the tests in test_link_protocol.py check that the
bytes are the MAVLink that pymavlink reads.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import random
import struct
from types import SimpleNamespace

from pymavlink.dialects.v20 import common as mavlink
from pymavlink.generator.mavcrc import x25crc

from simlink import actuation, channels, codec, measurement

# recorded with the codec of 696610b (`_datagrams()` and `_decoded()` as below)
WIRE_SHA256 = "b3261e4b815050ed3a81017d698841e1332c3b776ae48de8945dd964f31b50e9"
DECODED_SHA256 = "2a52a54206600dc46601faa8ee4ef49b3de8a47b46e296175bd47c46c117ec9d"
CONTROLS_SHA256 = "f748031312e28973570e72ab7ff36e108a20170f4fa3837370f1a42cbced3d7e"


def _exchanges() -> list[bytes]:
    """Measurement datagrams of 600 exchanges with every optional frame and input path."""
    rng = random.Random(20261221)
    enc = measurement.MeasurementEncoder(sysid=5, home_alt=488.0)
    u = rng.uniform
    seqs = [0, 0, 0]
    out = []
    for k in range(600):
        t_usec = 1_000_000 + 2000 * k
        meas = SimpleNamespace(
            t=(t_usec - 2000 * (k % 3 == 0)) * 1e-6,  # the state sample repeats (no ODOMETRY)
            pos=(u(-50, 50), u(-50, 50), u(0, 120)), vel=(u(-5, 5), u(-5, 5), u(-3, 3)),
            euler=(u(-0.6, 0.6), u(-0.6, 0.6), u(-math.pi, math.pi)),
            rates=(u(-2, 2), u(-2, 2), u(-2, 2)))
        bat = SimpleNamespace(voltage=u(9.0, 12.6), current=u(-1.0, 40.0), charge=u(-0.01, 1.0),
                              consumed_mah=u(0, 3000), consumed_wh=u(0, 30))
        for i in range(3):
            seqs[i] += rng.random() < (0.5, 0.25, 0.05)[i]
        fix = measurement.GpsFix(
            lat_e7=rng.randint(-900_000_000, 900_000_000), lon_e7=rng.randint(-1_800_000_000, 1_800_000_000),
            alt_mm=rng.randint(-10_000, 3_000_000), vel_nwu=(u(-20, 20), u(-20, 20), u(-5, 5)) if k % 7 else (0.0, 0.0, 0.0),
            eph=u(0.01, 5.0) if k % 5 else math.nan, epv=u(0.01, 9.0), fix=rng.choice((1, 3, 5, 6)),
            sats=rng.randint(0, 30))
        aux = SimpleNamespace(
            mag=(u(-0.5, 0.5), u(-0.5, 0.5), u(-0.5, 0.5)), mag_seq=seqs[0], baro_pressure=u(80e3, 101e3),
            baro_temp=u(-20, 40), baro_alt=u(0, 2000), baro_seq=seqs[1], gps=fix if k > 3 else None,
            gps_seq=seqs[2])
        accel, gyro = (u(-20, 20), u(-20, 20), u(-20, 20)), (u(-3, 3), u(-3, 3), u(-3, 3))
        out.append(enc.encode(t_usec, meas, accel, gyro, u(0, 100), force_state=k % 97 == 0,
                              battery=bat if k % 4 else None, aux=aux if k % 11 else None))
        if k % 53 == 0:  # a resend of the same exchange (lost datagram)
            out.append(enc.encode(t_usec, meas, accel, gyro, 1.0, True, bat, aux))
    return out


def _foreign() -> list[bytes]:
    """Datagrams from pymavlink's packer: truncated payloads, MAVLink 1, unknown and signed frames."""
    mav = mavlink.MAVLink(None, 1, channels.SIM_COMPID)
    sensor = mavlink.MAVLink_hil_sensor_message(
        5000, 0.25, -1.5, -9.75, 0.01, -0.02, 0.0, 0.1, 0.2, 0.3, 1000.0, 0.0, 100.0, 0.0, 0x3F, 0)
    gps = mavlink.MAVLink_hil_gps_message(
        5000, 3, -338688000, -1512093000, 58_000, 0xFFFF, 120, 300, -300, 20, 10, 0xFFFF, 9, 0, 0)
    nan21 = [math.nan] + [0.0] * 20
    odom = mavlink.MAVLink_odometry_message(
        4000, 1, 12, 1.0, -2.0, 0.0, [0.5, 0.5, -0.5, 0.5], 0.1, 0.0, -0.3, 0.01, 0.0, 0.0,
        nan21, nan21, 0, 6, 100)
    bat = mavlink.MAVLink_battery_status_message(0, 0, 0, 32767, [11100] + [0xFFFF] * 9, -1, 250, 0, -1)
    text = mavlink.MAVLink_statustext_message(6, b"foreign")
    v1 = b"\xfe\x09\x00\x01\x01\x00" + bytes(9) + b"\x00\x00"  # a MAVLink 1 HEARTBEAT (skipped)
    # a signed frame: incompat flag 1, the CRC over the flagged header, 13 signature bytes after it
    raw = bytearray(sensor.pack(mav))
    raw[2] = 0x01
    crc = x25crc(bytes(raw[1:-2]))
    crc.accumulate(bytes((mavlink.MAVLink_hil_sensor_message.crc_extra,)))
    signed = bytes(raw[:-2]) + struct.pack("<H", crc.crc) + bytes(range(13))
    unknown = bytearray(text.pack(mav))
    unknown[7:10] = b"\xff\xff\x7f"  # a message id of no dialect we know (CRC not checked)
    return [sensor.pack(mav) + gps.pack(mav) + odom.pack(mav) + bat.pack(mav),
            text.pack(mav) + sensor.pack(mav), odom.pack(mav),
            mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav) + v1 + signed + bytes(unknown)]


def _decoded(grams: list[bytes]) -> bytes:
    dec = measurement.MeasurementDecoder()
    out = []
    for g in grams:
        m = dec.decode(g)
        out.append(repr(None if m is None else dataclasses.astuple(m)))
    return "\n".join(out).encode()


def _controls() -> bytes:
    rng = random.Random(3)
    enc = actuation.ActuatorEncoder(sysid=2)
    dec = actuation.ActuatorDecoder()
    out = []
    for k in range(300):
        u = (rng.uniform(-1, 1), rng.uniform(0, 1), rng.uniform(-1, 1), rng.uniform(-1, 1))
        g = enc.encode(2000 * k, *u, armed=k % 3 != 0, lockstep=k % 5 != 0)
        if k % 17 == 0:
            g = enc.heartbeat(armed=k % 2 == 0) + g
        fr, hb = dec.decode(g)
        assert fr is not None
        out.append(g + repr((fr.time_usec, fr.u, fr.armed, fr.lockstep, hb)).encode())
    return b"".join(out)


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def test_measurement_datagrams_are_the_recorded_bytes():
    assert _sha(b"".join(_exchanges())) == WIRE_SHA256


def test_decoded_measurements_are_the_recorded_values():
    assert _sha(_decoded(_exchanges() + _foreign())) == DECODED_SHA256


def test_actuator_controls_are_the_recorded_bytes_and_values():
    assert _sha(_controls()) == CONTROLS_SHA256


def test_foreign_frames_decode_as_pymavlink_reads_them():
    """The frames that no datagram of ours has (truncated, unknown, MAVLink 1): what the decoder
    takes from them is what pymavlink parses from the same bytes."""
    first = _foreign()[0]
    m = measurement.MeasurementDecoder().decode(first)
    msgs = mavlink.MAVLink(None).parse_buffer(first)
    assert [x.get_type() for x in msgs] == ["HIL_SENSOR", "HIL_GPS", "ODOMETRY", "BATTERY_STATUS"]
    sensor, gps, odom, bat = msgs
    assert m.time_usec == sensor.time_usec and m.accel == (sensor.xacc, -sensor.yacc, -sensor.zacc)
    assert m.gps_epv == gps.epv * 0.01 and math.isnan(m.gps_eph)
    assert m.t == odom.time_usec * 1e-6 and m.pos == (odom.x, -odom.y, -odom.z)
    assert m.battery_voltage == bat.voltages[0] * 1e-3 and math.isnan(m.battery_current)
    assert m.state_fresh and m.gps_fresh
    with_text = measurement.MeasurementDecoder().decode(_foreign()[1])
    assert with_text is not None and with_text.time_usec == 5000 and not with_text.have_state
    assert measurement.MeasurementDecoder().decode(_foreign()[2]) is None  # no HIL_SENSOR
    frames = codec.iter_frames(_foreign()[3])  # HEARTBEAT, MAVLink 1 (skipped), signed, unknown id
    assert [f[0] for f in frames] == [0, mavlink.MAVLINK_MSG_ID_HIL_SENSOR]
    assert frames[1][3] == codec.iter_frames(_foreign()[0])[0][3]  # the payload, signed or not
