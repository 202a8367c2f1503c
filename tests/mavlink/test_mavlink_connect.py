"""What QGroundControl and MAVSDK do on connect, over real UDP against the real autopilot."""

from __future__ import annotations

import math

import pytest
from support.mavlink_harness import M, connect

from autopilot.geo import GeoOrigin
from autopilot.mavlink.identity import CAPABILITIES, PX4_DIALECT, SW_VERSION
from autopilot.mavlink.params import INT32_WIRE


@pytest.fixture
def vehicle(tmp_path):
    v, (c,) = connect(tmp_path)
    yield v, c
    c.close()
    v.stop()


def test_qgc_connect_sequence_gets_every_answer(vehicle):
    v, c = vehicle
    hb = c.recv("HEARTBEAT", 3)
    assert hb is not None
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == M.MAV_COMP_ID_AUTOPILOT1
    # the default identity is PX4's (docs/mavlink.md#identity): QGC loads its PX4 plugin
    assert hb.type == M.MAV_TYPE_COAXIAL and hb.autopilot == M.MAV_AUTOPILOT_PX4
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == (4 << 16) | (3 << 24)  # Hold (AUTO.LOITER) in PX4's layout
    assert hb.system_status == M.MAV_STATE_STANDBY
    c.heartbeat()

    # 1. AUTOPILOT_VERSION: ack then the message, with the capability bits QGC looks at
    ack = c.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack.result == M.MAV_RESULT_ACCEPTED and ack.target_system == 255
    ver = c.recv("AUTOPILOT_VERSION", 2)
    for bit in (
        M.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
        M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
        M.MAV_PROTOCOL_CAPABILITY_MAVLINK2,
        M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE,
        M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY,
        M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED,
        M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT,
    ):
        assert ver.capabilities & bit
    assert ver.capabilities & M.MAV_PROTOCOL_CAPABILITY_FTP  # read-only FTP (ftp.py)
    assert ver.capabilities == CAPABILITIES
    # QGC's PX4 plugin warns on every connect below PX4 1.4.1 (major.minor.patch in bytes 3..1)
    sw = ver.flight_sw_version
    assert (sw >> 24 & 0xFF, sw >> 16 & 0xFF, sw >> 8 & 0xFF) >= (1, 4, 1) and sw == PX4_DIALECT
    assert ver.middleware_sw_version == SW_VERSION  # our own version

    # 2. AVAILABLE_MODES, all (param2 = 0) and one by index
    ack = c.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AVAILABLE_MODES, 0)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    modes = c.collect("AVAILABLE_MODES", 0.5)
    assert len(modes) == modes[0].number_modes == 10
    assert [m.mode_index for m in modes] == list(range(1, 11))
    names = {m.mode_name for m in modes}
    assert {"Position", "Hold", "Takeoff", "Land", "Return", "Mission", "Offboard", "Orbit", "Altitude",
            "Stabilized"} == names
    orbit = next(m for m in modes if m.mode_name == "Orbit")  # PX4's POSCTL sub mode 1
    assert orbit.custom_mode == (3 << 16) | (1 << 24)
    assert orbit.properties & M.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE
    mission = next(m for m in modes if m.mode_name == "Mission")
    assert mission.custom_mode == 67371008 and mission.standard_mode == M.MAV_STANDARD_MODE_MISSION
    ack = c.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AVAILABLE_MODES, 3)
    one = c.recv("AVAILABLE_MODES", 2)
    assert one.mode_index == 3

    # 3. component information (the older request): the general metadata file's URI and CRC
    ack = c.command_long(M.MAV_CMD_REQUEST_MESSAGE, 395)  # COMPONENT_INFORMATION
    assert ack.result == M.MAV_RESULT_ACCEPTED
    info = c.recv("COMPONENT_INFORMATION", 2)
    assert info is not None and info.general_metadata_uri.startswith("mftp://")
    # a message the vehicle does not have: UNSUPPORTED at once (never silence)
    ack = c.command_long(M.MAV_CMD_REQUEST_MESSAGE, 396)  # COMPONENT_INFORMATION_BASIC
    assert ack.result == M.MAV_RESULT_UNSUPPORTED

    # 4. all parameters, consistent count and 0-based indices, REAL32 but PX4's INT32 ones
    #    MAVSDK sets as integers (params.INT32_WIRE)
    c.send(M.MAVLink_param_request_list_message(1, 1))
    first = c.recv("PARAM_VALUE", 3)
    n = first.param_count
    got = {first.param_index: first}
    while len(got) < n:
        m = c.recv("PARAM_VALUE", 3)
        assert m is not None, f"only {len(got)} of {n} parameters arrived"
        got[m.param_index] = m
    assert sorted(got) == list(range(n))
    assert all(m.param_type == (M.MAV_PARAM_TYPE_INT32 if m.param_id in INT32_WIRE
                                else M.MAV_PARAM_TYPE_REAL32) and m.param_count == n
               for m in got.values())
    assert INT32_WIRE <= {m.param_id for m in got.values()}
    assert len({m.param_id for m in got.values()}) == n
    assert n == len(v.parts.registry)

    # 5. mission, fence, rally download: a count each (empty), then our ack
    for mt in (0, 1, 2):
        c.send(M.MAVLink_mission_request_list_message(1, 1, mt))
        cnt = c.recv("MISSION_COUNT", 2, cond=lambda m, mt=mt: m.mission_type == mt)
        assert cnt is not None and cnt.count == 0
        c.send(M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_ACCEPTED, mt))

    # PING with target 0/0 gets a reply addressed to us, same seq and time
    c.send(M.MAVLink_ping_message(123456, 7, 0, 0))
    pong = c.recv("PING", 2)
    assert (pong.time_usec, pong.seq, pong.target_system, pong.target_component) == (123456, 7, 255, 190)
    # TIMESYNC request (tc1 = 0) is answered with ts1 echoed
    c.send(M.MAVLink_timesync_message(0, 987654321))
    ts = c.recv("TIMESYNC", 2, cond=lambda m: m.tc1 != 0)
    assert ts.ts1 == 987654321


def test_mavsdk_connect_sequence(vehicle):
    v, c = vehicle
    c.recv("HEARTBEAT", 3)
    assert c.command_long(M.MAV_CMD_REQUEST_MESSAGE, 148).result == M.MAV_RESULT_ACCEPTED
    ack = c.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 1e6)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    # MAVSDK sends unset params as NaN
    nan = math.nan
    ack = c.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION, nan, nan, nan, nan, nan, nan)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    home = c.recv("HOME_POSITION", 2)
    assert abs(home.latitude * 1e-7 - v.home[0]) < 1e-5 and abs(home.longitude * 1e-7 - v.home[1]) < 1e-5
    ess = c.recv("EXTENDED_SYS_STATE", 3)
    assert ess.landed_state == M.MAV_LANDED_STATE_ON_GROUND
    # health as MAVSDK computes it: gyro, accel, mag present + healthy, global/local position ok
    ss = c.recv("SYS_STATUS", 3)
    need = M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL | M.MAV_SYS_STATUS_SENSOR_3D_MAG
    assert ss.onboard_control_sensors_present & need == need
    assert ss.onboard_control_sensors_health & need == need
    assert ss.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK  # ready to arm
    # the simulator's battery, as the sim link carries it
    meas = v.parts.core.measurement
    assert ss.voltage_battery == pytest.approx(meas.battery_voltage * 1000, abs=50)
    assert ss.battery_remaining == int(meas.battery_remaining * 100 + 1e-6) > 50


def test_telemetry_content_in_ned(vehicle):
    v, c = vehicle
    gp = c.recv("GLOBAL_POSITION_INT", 3)
    lp = c.recv("LOCAL_POSITION_NED", 3)
    att = c.recv("ATTITUDE", 3)
    q = c.recv("ATTITUDE_QUATERNION", 3)
    odo = c.recv("ODOMETRY", 3)
    gps = c.recv("GPS_RAW_INT", 3)
    hud = c.recv("VFR_HUD", 3)
    bat = c.recv("BATTERY_STATUS", 3)
    act = c.recv("ACTUATOR_OUTPUT_STATUS", 3)
    srv = c.recv("SERVO_OUTPUT_RAW", 3)
    dv = c.collect("DEBUG_VECT", 0.5)
    nv = c.collect("NAMED_VALUE_FLOAT", 1.5)
    # at rest on the ground at home: global position = home, local ≈ 0, level
    origin = GeoOrigin(*v.home)
    lat, lon, alt = origin.to_global(lp.x, -lp.y, -lp.z)
    assert abs(gp.lat * 1e-7 - lat) < 2e-7 and abs(gp.lon * 1e-7 - lon) < 2e-7
    assert abs(gp.alt * 1e-3 - alt) < 0.01
    assert gp.lat != 0 and gp.lon != 0
    assert abs(att.roll) < 0.05 and abs(att.pitch) < 0.05
    assert abs(q.q1 ** 2 + q.q2 ** 2 + q.q3 ** 2 + q.q4 ** 2 - 1.0) < 1e-5
    assert odo.frame_id == M.MAV_FRAME_LOCAL_NED and odo.child_frame_id == M.MAV_FRAME_BODY_FRD
    assert math.isnan(odo.pose_covariance[0])
    assert gps.fix_type >= M.GPS_FIX_TYPE_3D_FIX and gps.satellites_visible > 0
    assert abs(hud.alt - alt) < 0.05 and hud.throttle == 0
    assert bat.battery_remaining > 50 and bat.voltages[0] > 9000 and bat.voltages[1] == 65535
    assert act.active == 4 and act.actuator[0] == 0.0  # disarmed: rotors stopped
    assert srv.servo1_raw == 1000
    assert {m.name for m in dv} == {"FTDO_TH1", "FTDO_TH2", "ERR_POS", "ERR_VEL", "ERR_ATT", "ERR_RATE"}
    assert {"CTL_SAT", "CTL_TZ", "TICK_DT", "TICK_CPU", "TICK_LATMX", "TICK_MISS", "TICK_N"} <= {m.name for m in nv}
    assert c.recv("CURRENT_MODE", 3).custom_mode == 50593792
    assert c.recv("MISSION_CURRENT", 3).total == 0


def test_generic_identity_by_parameter(vehicle):
    """MAV_IDENTITY = generic: HEARTBEAT and AUTOPILOT_VERSION as before the PX4 identity."""
    v, c = vehicle
    c.send(M.MAVLink_param_set_message(1, 1, b"MAV_IDENTITY", 0.0, M.MAV_PARAM_TYPE_REAL32))
    assert c.recv("PARAM_VALUE", 2, cond=lambda m: m.param_id == "MAV_IDENTITY").param_value == 0.0
    assert c.recv("HEARTBEAT", 3, cond=lambda m: m.autopilot == M.MAV_AUTOPILOT_GENERIC) is not None
    c.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    ver = c.recv("AUTOPILOT_VERSION", 2)
    assert ver.flight_sw_version == SW_VERSION and ver.middleware_sw_version == 0


#: what QGC's PX4 plugin reads by name on connect and in its setup, safety and battery pages
QGC_PX4_PARAMS = ("SYS_AUTOSTART", "CAL_ACC0_ID", "CAL_GYRO0_ID", "CAL_MAG0_ID", "COM_RC_IN_MODE",
                  "MIS_TAKEOFF_ALT", "MPC_XY_VEL_MAX", "RTL_RETURN_ALT", "RTL_DESCEND_ALT",
                  "RTL_LAND_DELAY", "COM_RC_LOSS_T", "COM_LOW_BAT_ACT", "NAV_RCL_ACT", "NAV_DLL_ACT",
                  "BAT_LOW_THR", "BAT_CRIT_THR", "BAT_EMERGEN_THR")


def test_qgc_px4_plugin_parameters_answered(vehicle):
    v, c = vehicle
    for name in QGC_PX4_PARAMS:
        c.send(M.MAVLink_param_request_read_message(1, 1, name.encode(), -1))
        m = c.recv("PARAM_VALUE", 2, cond=lambda m, name=name: m.param_id == name)
        assert m is not None, f"{name} not answered"
    # the setup checks count as done (non-zero ids); the stick input as PX4's default (3: RC or
    # joystick, the first seen), the RC-loss action PX4's (2: Return)
    reg = v.parts.registry
    assert reg.get_float("SYS_AUTOSTART") != 0 and reg.get("COM_RC_IN_MODE") == 3 and reg.get("NAV_RCL_ACT") == 2
    # a fixed one refuses another value (old value echoed, STATUSTEXT says why)
    c.send(M.MAVLink_param_set_message(1, 1, b"COM_LOW_BAT_ACT", 1.0, M.MAV_PARAM_TYPE_REAL32))
    assert c.recv("PARAM_VALUE", 2, cond=lambda m: m.param_id == "COM_LOW_BAT_ACT").param_value == 3.0
    assert c.recv("STATUSTEXT", 2, cond=lambda m: "COM_LOW_BAT_ACT" in m.text) is not None
