"""HIGHRES_IMU (the samples the autopilot receives, bias included) and the SYS_STATUS health
bits on the EKF (not healthy until the estimator is aligned and fuses GPS), against the real
autopilot, simulator and MAVLink services in one process, over real UDP sockets."""

from __future__ import annotations

import math
import statistics

import pytest
from support.mavlink_harness import GcsClient, M, Vehicle

from autopilot.mavlink import Endpoint
from autopilot.mavlink.services import API_LINK_NAME

G = 9.80665
# the realistic suite with a known, constant IMU bias (no turn-on offset, no walk): the
# HIGHRES_IMU mean at rest must be g plus exactly this bias
ACC_BIAS = (0.3, -0.2, 0.1)  # FLU [m/s²]
GYRO_BIAS = (0.01, -0.02, 0.005)  # FLU [rad/s]
BIASED = {"sensors": {"suite": "realistic", "gps": "rtk",
                      "imu": {"accel_bias": list(ACC_BIAS), "gyro_bias": list(GYRO_BIAS),
                              "accel_bias_sigma": 0.0, "gyro_bias_sigma": 0.0,
                              "accel_bias_walk": 0.0, "gyro_bias_walk": 0.0}}}


def _vehicle(tmp_path, scenario: dict, pace: float = 0.0):
    """A vehicle on the EKF with a GCS link (gcs0) and an API link (PX4's onboard table)."""
    gcs, api = GcsClient(), GcsClient()
    v = Vehicle(tmp_path, [gcs.addr], scenario=scenario, estimator="ekf", pace=pace,
                extra=[Endpoint(API_LINK_NAME, ("127.0.0.1", 0), api.addr)])
    gcs.vehicle = ("127.0.0.1", v.ports[0])
    api.vehicle = ("127.0.0.1", v.ports[1])
    v.start()
    return v, gcs, api


def _wall_collect(client: GcsClient, types: str, seconds: float) -> list:
    """What arrives in the next `seconds` of wall time (what was queued before is dropped)."""
    client.drain()
    return client.collect(types, seconds)


def test_highres_imu_is_the_received_imu_with_its_bias(tmp_path):
    v, gcs, api = _vehicle(tmp_path, BIASED)
    try:
        gcs.heartbeat()
        api.heartbeat()
        v.wait_sim(1.0)
        msgs = _wall_collect(api, "HIGHRES_IMU", 2.0)
        on_gcs = [m for m in gcs.drain() if m.get_type() == "HIGHRES_IMU"]
    finally:
        v.stop()
        gcs.close()
        api.close()
    # 50 Hz of wall time on the API link (PX4's onboard mode), none on the GCS link by default
    assert 60 <= len(msgs) <= 110, len(msgs)
    assert on_gcs == []
    times = [m.time_usec for m in msgs]
    assert times == sorted(times) and len(set(times)) > len(times) // 2
    # at rest on the ground: specific force g up plus the bias, FLU → FRD (y, z flipped)
    mean = [statistics.fmean(getattr(m, k) for m in msgs) for k in ("xacc", "yacc", "zacc")]
    assert mean == pytest.approx([ACC_BIAS[0], -ACC_BIAS[1], -(G + ACC_BIAS[2])], abs=0.02)
    gmean = [statistics.fmean(getattr(m, k) for m in msgs) for k in ("xgyro", "ygyro", "zgyro")]
    assert gmean == pytest.approx([GYRO_BIAS[0], -GYRO_BIAS[1], -GYRO_BIAS[2]], abs=0.002)
    # the noise is there too (samples, not an average or the estimate)
    assert statistics.pstdev(m.xacc for m in msgs) > 0.005
    # magnetometer ≈ the 0.48 gauss field, barometer ≈ the home's pressure; flagged as updated
    # (mag 100 Hz, baro 50 Hz of simulated time: faster than the 50 Hz of wall time here)
    for m in msgs:
        assert m.fields_updated & 0x3F == 0x3F  # accel and gyro in every message
        assert math.hypot(m.xmag, m.ymag, m.zmag) == pytest.approx(0.48, abs=0.03)
        assert 900.0 < m.abs_pressure < 1000.0  # hPa at 488 m
        assert m.pressure_alt == pytest.approx(488.0, abs=1.5)
        assert m.fields_updated & 0x400 == 0  # no differential pressure sensor
    assert sum(1 for m in msgs if m.fields_updated & 0x1C0 == 0x1C0) > len(msgs) // 2
    assert sum(1 for m in msgs if m.fields_updated & 0xA00 == 0xA00) > len(msgs) // 2


def test_highres_imu_without_a_magnetometer_flags_none_and_can_be_requested_on_gcs(tmp_path):
    scn = {"sensors": {"suite": "realistic", "gps": "rtk", "mag": "off"}}
    v, gcs, api = _vehicle(tmp_path, scn)
    try:
        gcs.heartbeat()
        v.wait_sim(0.5)
        ack = gcs.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HIGHRES_IMU, 1e5)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
        msgs = _wall_collect(gcs, "HIGHRES_IMU", 1.5)
    finally:
        v.stop()
        gcs.close()
        api.close()
    assert 5 <= len(msgs) <= 20, len(msgs)  # 10 Hz asked for (a loaded machine polls late)
    for m in msgs:
        assert m.fields_updated & 0x1C0 == 0 and (m.xmag, m.ymag, m.zmag) == (0.0, 0.0, 0.0)
        assert m.fields_updated & 0x3F == 0x3F


GPS, AHRS, MAG, BARO = (M.MAV_SYS_STATUS_SENSOR_GPS, M.MAV_SYS_STATUS_AHRS,
                        M.MAV_SYS_STATUS_SENSOR_3D_MAG, M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE)
PREARM = M.MAV_SYS_STATUS_PREARM_CHECK


def test_sys_status_health_waits_for_the_ekf_then_home_and_arming(tmp_path):
    """Before alignment: AHRS, GPS and pre-arm not healthy, no HOME_POSITION and no
    LOCAL_POSITION_NED (what MAVSDK's health reads: is_global/local_position_ok from the GPS bit
    and from LOCAL_POSITION_NED arriving, is_armable from pre-arm); after: all healthy, home and
    position published, arming accepted."""
    v, gcs, api = _vehicle(tmp_path, {"sensors": {"suite": "realistic", "gps": "rtk"}}, pace=0.25)
    try:
        gcs.heartbeat()
        ack = gcs.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_SYS_STATUS, 5e4)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
        rows: list[tuple[float, int]] = []
        homes: list[float] = []
        local: list[float] = []  # MAVSDK counts any LOCAL_POSITION_NED as a valid local position
        for _ in range(120):  # up to 12 s of wall time = 3 s simulated
            for m in gcs.collect(("SYS_STATUS", "HOME_POSITION", "LOCAL_POSITION_NED"), 0.1):
                if m.get_type() == "SYS_STATUS":
                    rows.append((v.t, m.onboard_control_sensors_health))
                elif m.get_type() == "HOME_POSITION":
                    homes.append(v.t)
                else:
                    local.append(v.t)
            if rows and rows[-1][1] & PREARM and homes:
                break
        ack = gcs.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0)
        armed = ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
        gcs.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0)
        status = v.parts.core.estimator.status
        aligned = status.aligned and status.gps_fusing
    finally:
        v.stop()
        gcs.close()
        api.close()
    assert aligned and armed
    early = [h for t, h in rows if t < 0.5]  # EKF2_ALIGN_T = 1 s: surely not aligned yet
    assert early, rows[:5]
    for h in early:
        assert not h & GPS and not h & AHRS and not h & PREARM
        assert h & M.MAV_SYS_STATUS_SENSOR_3D_GYRO  # the IMU itself is fine
    t_ok = next(t for t, h in rows if h & GPS and h & AHRS and h & PREARM)
    assert 1.0 <= t_ok <= 3.0, t_ok
    assert all(h & (GPS | AHRS | MAG | BARO) == GPS | AHRS | MAG | BARO for t, h in rows if t > t_ok + 0.1)
    assert homes and min(homes) >= 1.0  # HOME_POSITION only once the position is valid
    assert local and min(local) >= 1.0  # and the position streams too, as PX4
