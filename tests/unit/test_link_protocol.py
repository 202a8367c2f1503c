"""Simulator-link codec against pymavlink's own encoder/parser, frames on the wire, ports, channels."""

from __future__ import annotations

import math
import random
from types import SimpleNamespace

import pytest
from pymavlink.dialects.v20 import common as mavlink

from simlink import actuation, channels, codec, frames, measurement, ports
from vehicle_sim.vehicle import load_vehicle


def _parser() -> mavlink.MAVLink:
    p = mavlink.MAVLink(None)
    p.robust_parsing = False
    return p


def _meas(t=0.25, pos=(1.0, -2.0, 3.0), vel=(0.3, -0.2, 0.5), euler=(0.1, -0.2, 2.5),
          rates=(0.01, -0.02, 0.3)):
    return SimpleNamespace(t=t, pos=pos, vel=vel, euler=euler, rates=rates)


def test_measurement_frames_parse_with_pymavlink_in_ned_frd():
    enc = measurement.MeasurementEncoder(sysid=7, home_alt=488.0)
    m = _meas()
    data = enc.encode(250000, m, (0.1, 0.2, 9.81), (0.01, -0.02, 0.3), 3.0)
    msgs = _parser().parse_buffer(data)
    assert [x.get_type() for x in msgs] == ["HIL_SENSOR", "ODOMETRY"]
    sensor, odom = msgs
    assert sensor.get_srcSystem() == 7 and sensor.time_usec == 250000
    # IMU in FRD: y and z flip
    assert sensor.zacc == pytest.approx(-9.81, abs=1e-5)
    assert sensor.ygyro == pytest.approx(0.02, abs=1e-7)
    assert sensor.pressure_alt == pytest.approx(491.0)
    assert odom.frame_id == mavlink.MAV_FRAME_LOCAL_NED
    assert odom.child_frame_id == mavlink.MAV_FRAME_BODY_FRD
    # a climb (z up = 3 m) is negative z (down) on MAVLink
    assert odom.z == pytest.approx(-3.0) and odom.y == pytest.approx(2.0)
    # attitude: NED quaternion of (φ, −θ, −ψ)
    q = frames.euler_to_quat(0.1, 0.2, -2.5)
    assert odom.q == pytest.approx(list(q), abs=1e-7)
    # velocity in body FRD: |v| preserved, and rotating back gives the NED velocity
    v_ned = (0.3, 0.2, -0.5)
    vb = (odom.vx, odom.vy, odom.vz)
    assert math.dist(vb, (0, 0, 0)) == pytest.approx(math.dist(v_ned, (0, 0, 0)), rel=1e-6)
    back = frames.quat_rotate(q, vb)
    assert back == pytest.approx(v_ned, abs=1e-6)
    assert (odom.rollspeed, odom.pitchspeed, odom.yawspeed) == pytest.approx((0.01, 0.02, -0.3), abs=1e-7)
    assert math.isnan(odom.pose_covariance[0]) and odom.quality == 100


def test_nose_right_yaw_is_positive_on_the_wire():
    enc = measurement.MeasurementEncoder()
    # internal NWU yaw of −0.5 rad = nose turned right (clockwise seen from above)
    data = enc.encode(0, _meas(euler=(0.0, 0.0, -0.5), rates=(0.0, 0.0, -0.2)), (0, 0, 9.8), (0, 0, 0), 0.0)
    odom = _parser().parse_buffer(data)[1]
    w, x, y, z = odom.q
    yaw_ned = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    assert yaw_ned == pytest.approx(0.5, abs=1e-6)
    assert odom.yawspeed == pytest.approx(0.2, abs=1e-7)


def test_measurement_round_trip_through_the_decoder():
    rng = random.Random(3)
    enc, dec = measurement.MeasurementEncoder(), measurement.MeasurementDecoder()
    for k in range(200):
        m = _meas(t=k * 0.002,
                  pos=tuple(rng.uniform(-50, 50) for _ in range(3)),
                  vel=tuple(rng.uniform(-5, 5) for _ in range(3)),
                  euler=(rng.uniform(-1, 1), rng.uniform(-1.2, 1.2), rng.uniform(-3.1, 3.1)),
                  rates=tuple(rng.uniform(-3, 3) for _ in range(3)))
        out = dec.decode(enc.encode(k * 2000, m, (0.0, 0.0, 9.8), (0.1, 0.2, 0.3), m.pos[2]))
        assert out is not None and out.time_usec == k * 2000 and out.have_state
        assert out.t == pytest.approx(m.t, abs=1e-9)
        # float32 on the wire: relative precision ~6e-8
        assert out.pos == pytest.approx(m.pos, rel=1e-6, abs=1e-6)
        assert out.vel == pytest.approx(m.vel, abs=2e-6)
        assert out.euler == pytest.approx(m.euler, abs=2e-6)
        assert out.rates == pytest.approx(m.rates, rel=1e-6, abs=1e-7)
        assert out.gyro == pytest.approx((0.1, 0.2, 0.3), rel=1e-6)


def test_odometry_only_when_the_state_sample_changes():
    enc, dec = measurement.MeasurementEncoder(), measurement.MeasurementDecoder()
    m = _meas(t=0.01)
    first = enc.encode(10000, m, (0, 0, 9.8), (0, 0, 0), 0.0)
    again = enc.encode(12000, m, (0, 0, 9.8), (0, 0, 0), 0.0)  # same sample (lower sensor rate)
    forced = enc.encode(12000, m, (0, 0, 9.8), (0, 0, 0), 0.0, force_state=True)
    assert [x.get_type() for x in _parser().parse_buffer(first)] == ["HIL_SENSOR", "ODOMETRY"]
    assert [x.get_type() for x in _parser().parse_buffer(again)] == ["HIL_SENSOR"]
    assert len(_parser().parse_buffer(forced)) == 2
    dec.decode(first)
    out = dec.decode(again)
    assert out.time_usec == 12000 and out.t == pytest.approx(0.01) and out.pos == pytest.approx(m.pos)


def test_actuator_controls_both_ways_with_pymavlink():
    enc, dec = actuation.ActuatorEncoder(sysid=2), actuation.ActuatorDecoder()
    data = enc.encode(4000, 0.66, 0.70, -0.25, 0.5, armed=True)
    msg = _parser().parse_buffer(data)[0]
    assert msg.get_type() == "HIL_ACTUATOR_CONTROLS"
    assert msg.time_usec == 4000 and msg.flags & mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
    assert msg.mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert msg.controls[channels.CH_OMEGA1] == pytest.approx(0.66) and msg.controls[channels.CH_DELTA_CX] == pytest.approx(-0.25)
    assert all(c == 0.0 for c in msg.controls[4:])
    fr, hb = dec.decode(data)
    assert not hb and fr.time_usec == 4000 and fr.armed and fr.lockstep
    assert fr.u == pytest.approx((0.66, 0.70, -0.25, 0.5))
    # pymavlink-encoded (MAVLink 2 truncates trailing zeros) decodes with ours
    mav = mavlink.MAVLink(None, 1, 1)
    pk = mavlink.MAVLink_hil_actuator_controls_message(77, [0.5, 0.25] + [0.0] * 14, 0, 0).pack(mav)
    assert len(pk) < len(data)
    fr, _ = dec.decode(pk)
    assert fr.time_usec == 77 and fr.u == (0.5, 0.25, 0.0, 0.0) and not fr.armed and not fr.lockstep
    fr, hb = dec.decode(enc.heartbeat())
    assert fr is None and hb


def test_pymavlink_hil_sensor_decodes_with_ours_truncated_or_not():
    """The decoder reads only HIL_SENSOR's time, accel, gyro and pressure altitude; a sender's
    truncated payload (pymavlink drops trailing zeros) gives the same values."""
    mav = mavlink.MAVLink(None, 1, channels.SIM_COMPID)
    full = mavlink.MAVLink_hil_sensor_message(
        123456, 0.5, -1.0, -9.75, 0.01, -0.02, 0.03, 0.2, 0.01, 0.4, 950.0, 0.0, 491.25, 15.0, 0x1FFF, 3)
    cut = mavlink.MAVLink_hil_sensor_message(
        123456, 0.5, -1.0, -9.75, 0.01, -0.02, 0.03, 0.2, 0.01, 0.4, 950.0, 0.0, 491.25, 0.0, 0, 0)
    a, b = full.pack(mav), cut.pack(mav)
    assert len(b) < len(a)  # MAVLink 2 truncated temperature, fields_updated and id
    for data in (a, b):
        m = measurement.MeasurementDecoder().decode(data)
        assert m is not None and m.time_usec == 123456
        assert m.accel == pytest.approx((0.5, 1.0, 9.75))  # FRD → FLU
        assert m.gyro == pytest.approx((0.01, 0.02, -0.03))
        assert m.pressure_alt == 491.25


def test_corrupted_and_truncated_datagrams_raise():
    data = bytearray(actuation.ActuatorEncoder().encode(1, 0.5, 0.5, 0.0, 0.0, True))
    data[20] ^= 0xFF
    with pytest.raises(codec.LinkError, match="CRC"):
        actuation.ActuatorDecoder().decode(bytes(data))
    with pytest.raises(codec.LinkError, match="truncated"):
        actuation.ActuatorDecoder().decode(bytes(data[:30]))
    with pytest.raises(codec.LinkError, match="start byte"):
        actuation.ActuatorDecoder().decode(b"\x00\x01\x02")


def test_channel_normalization_uses_the_vehicle_limits():
    lim = load_vehicle().actuators
    u = channels.normalize_command(lim, 238.3, 225.8, 0.1, -0.3)
    assert u[0] == pytest.approx(238.3 / lim.omega_max) and u[3] == -1.0  # clamped at δ_max
    back = channels.denormalize_command(lim, *u)
    assert back[:3] == pytest.approx((238.3, 225.8, 0.1)) and back[3] == -lim.delta_max


def test_endpoints_offset_by_instance():
    e0, e3 = ports.endpoints(0), ports.endpoints(3)
    assert (e0.sim_port, e0.gcs_local, e0.gcs_remote, e0.api_local, e0.api_remote, e0.sysid) == (
        4560, 18570, 14550, 14580, 14540, 1)
    assert (e3.sim_port, e3.gcs_local, e3.gcs_remote, e3.api_local, e3.api_remote, e3.sysid) == (
        4563, 18573, 14550, 14583, 14543, 4)  # PX4: every GCS link sends to 14550
    for bad in (-1, 250, 1.5, True):
        with pytest.raises(ValueError, match="instance"):
            ports.endpoints(bad)


def test_quaternion_euler_round_trip():
    rng = random.Random(1)
    for _ in range(500):
        e = (rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3.1, 3.1))
        assert frames.quat_to_euler(*frames.euler_to_quat(*e)) == pytest.approx(e, abs=1e-9)


class _Recorder:
    """Records every attribute the decoder writes (and gives back what it wrote)."""

    def __init__(self) -> None:
        object.__setattr__(self, "written", set())

    def __setattr__(self, name, value):
        self.written.add(name)
        object.__setattr__(self, name, value)


def test_sensor_input_has_every_field_the_decoder_writes_with_the_links_defaults():
    """The autopilot hands the decoder its own `SensorInput`: it must take every field the
    decoder writes, with the same defaults as the link's `LinkMeasurement`."""
    import dataclasses

    from autopilot.sensors import SensorInput

    bat = SimpleNamespace(voltage=11.1, current=3.2, charge=0.8, consumed_mah=120.0, consumed_wh=1.3)
    enc = measurement.MeasurementEncoder()
    dec = measurement.MeasurementDecoder(_Recorder)
    assert dec.decode(enc.encode(2000, _meas(), (0.0, 0.0, 9.8), (0.0, 0.0, 0.0), 1.0,
                                 force_state=True, battery=bat, aux=_aux())) is not None
    written = dec.m.written
    assert {"battery_remaining", "have_state", "gps_sats", "mag_fresh"} <= written  # every message

    def defaults(cls):
        return {f.name: f.default for f in dataclasses.fields(cls)}

    link, ours = defaults(measurement.LinkMeasurement), defaults(SensorInput)
    assert written <= set(link), written - set(link)
    assert written <= set(ours), f"SensorInput lacks {sorted(written - set(ours))}"
    def same(a, b):
        if isinstance(a, tuple) and isinstance(b, tuple):
            return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
        return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))

    assert set(link) == set(ours), set(link) ^ set(ours)  # the contract's fields, both sides
    for name in link:
        assert same(link[name], ours[name]), name
    # and the autopilot's type works as the decoder's target
    m = measurement.MeasurementDecoder(SensorInput).decode(
        enc.encode(4000, _meas(), (0.0, 0.0, 9.8), (0.0, 0.0, 0.0), 1.0, force_state=True))
    assert isinstance(m, SensorInput) and m.have_state and m.time_usec == 4000


def _aux(seq=(1, 1, 1), mag=(0.2, -0.01, -0.43), gps=None):
    """A sensor readout as the simulator's sensor suite exposes it."""
    fix = gps or measurement.GpsFix(lat_e7=473977420, lon_e7=85455940, alt_mm=491_250,
                                    vel_nwu=(1.25, -0.5, 0.3), eph=0.02, epv=0.035, fix=6, sats=17)
    return SimpleNamespace(mag=mag, mag_seq=seq[0], baro_pressure=95_512.5, baro_temp=12.5,
                           baro_alt=491.2, baro_seq=seq[1], gps=fix, gps_seq=seq[2])


def test_sensor_suite_frames_parse_with_pymavlink_and_round_trip():
    """HIL_SENSOR's mag / baro with fields_updated and HIL_GPS, read by pymavlink's own parser
    (NED/FRD, MAVLink units) and by our decoder (NWU/FLU, SI), with the freshness per exchange."""
    enc, dec = measurement.MeasurementEncoder(sysid=3), measurement.MeasurementDecoder()
    data = enc.encode(300_000, _meas(), (0.1, 0.2, 9.81), (0.01, 0.02, 0.03), 0.0, aux=_aux())
    msgs = _parser().parse_buffer(data)
    assert [x.get_type() for x in msgs] == ["HIL_SENSOR", "HIL_GPS", "ODOMETRY"]
    sensor, gps = msgs[0], msgs[1]
    assert (sensor.xmag, sensor.ymag, sensor.zmag) == pytest.approx((0.2, 0.01, 0.43), abs=1e-7)
    assert sensor.abs_pressure == pytest.approx(955.125) and sensor.temperature == 12.5
    assert sensor.pressure_alt == pytest.approx(491.2)
    assert sensor.fields_updated == 0x1FFF & ~0x400  # all but diff pressure
    assert gps.time_usec == 300_000 and gps.get_srcSystem() == 3
    assert (gps.lat, gps.lon, gps.alt) == (473977420, 85455940, 491_250)
    assert (gps.eph, gps.epv, gps.fix_type, gps.satellites_visible) == (2, 4, 6, 17)  # cm (rounded)
    assert (gps.vn, gps.ve, gps.vd) == (125, 50, -30)  # NWU (1.25, −0.5, 0.3) m/s → NED cm/s
    assert gps.vel == round(100 * math.hypot(1.25, 0.5))
    assert gps.cog == round(100 * math.degrees(math.atan2(0.5, 1.25)))
    m = dec.decode(data)
    assert m.mag == pytest.approx((0.2, -0.01, -0.43), abs=1e-7) and m.mag_fresh
    assert m.baro_pressure == pytest.approx(95_512.5, rel=1e-7) and m.baro_temp == 12.5 and m.baro_fresh
    assert m.pressure_alt == pytest.approx(491.2)
    assert m.gps_fresh and m.gps_time_usec == 300_000
    assert (m.gps_lat_e7, m.gps_lon_e7, m.gps_alt_mm, m.gps_fix, m.gps_sats) == (473977420, 85455940, 491_250, 6, 17)
    assert m.gps_vel_nwu == pytest.approx((1.25, -0.5, 0.3)) and m.gps_eph == 0.02 and m.gps_epv == 0.04
    # resending the same exchange (lost datagram) carries the same samples, flagged the same
    again = enc.encode(300_000, _meas(), (0.1, 0.2, 9.81), (0.01, 0.02, 0.03), 0.0, force_state=True, aux=_aux())
    assert [x.get_type() for x in _parser().parse_buffer(again)] == ["HIL_SENSOR", "HIL_GPS", "ODOMETRY"]
    # next exchange, nothing new: values held, every flag down, no HIL_GPS
    quiet = enc.encode(302_000, _meas(), (0.1, 0.2, 9.81), (0.01, 0.02, 0.03), 0.0, aux=_aux())
    msgs = _parser().parse_buffer(quiet)
    assert [x.get_type() for x in msgs] == ["HIL_SENSOR"] and msgs[0].fields_updated == 0x3F
    m = dec.decode(quiet)
    assert not (m.mag_fresh or m.baro_fresh or m.gps_fresh) and m.gps_sats == 17 and m.mag[0] == pytest.approx(0.2)
    # a new baro sample only
    m = dec.decode(enc.encode(304_000, _meas(), (0, 0, 9.8), (0, 0, 0), 0.0, aux=_aux(seq=(1, 2, 1))))
    assert m.baro_fresh and not m.mag_fresh and not m.gps_fresh


def test_hil_gps_from_pymavlink_decodes_with_ours_and_unknowns_are_nan():
    """A HIL_GPS packed by pymavlink (MAVLink 2 truncates the zero yaw extension), with
    eph/epv unknown (UINT16_MAX) and a southern, western fix."""
    mav = mavlink.MAVLink(None, 1, channels.SIM_COMPID)
    dec = measurement.MeasurementDecoder()
    sensor = mavlink.MAVLink_hil_sensor_message(
        5000, 0.0, 0.0, -9.8, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3, 1000.0, 0.0, 100.0, 20.0, 0x3F, 0).pack(mav)
    gps = mavlink.MAVLink_hil_gps_message(
        5000, 3, -338688000, -1512093000, 58_000, 0xFFFF, 0xFFFF, 300, -300, 20, 10, 0xFFFF, 9, 0, 0).pack(mav)
    m = dec.decode(sensor + gps)
    assert m.gps_fresh and m.gps_fix == 3 and m.gps_sats == 9
    assert (m.gps_lat_e7, m.gps_lon_e7, m.gps_alt_mm) == (-338688000, -1512093000, 58_000)
    assert math.isnan(m.gps_eph) and math.isnan(m.gps_epv)
    assert m.gps_vel_nwu == pytest.approx((-3.0, -0.2, -0.1))
    assert not m.mag_fresh and not m.baro_fresh  # fields_updated: accel and gyro only
    assert m.mag == pytest.approx((0.1, -0.2, -0.3)) and m.baro_pressure == pytest.approx(1e5)
    assert not dec.decode(sensor).gps_fresh  # the next exchange without HIL_GPS
