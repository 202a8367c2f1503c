"""QGroundControl's guided actions in process (real pymavlink framing over loopback UDP): the
refusals each gets (COMMAND_ACK result + STATUSTEXT), the orbit's status message, start /
pause / continue of a mission as QGC's PX4 plugin does them, and the emergency stop
(docs/mavlink.md#guided-actions). The flown sequence is in tests/sitl/test_qgc_guided.py."""

from __future__ import annotations

import math

from support.ideal_plant import ORIGIN
from support.mavlink_harness import M

NAN = math.nan
ORBIT = (3 << 16) | (1 << 24)
HOLD, MISSION = 50593792, 67371008


def _set_mode(c, custom_mode: int) -> None:
    """Vehicle::setFlightMode for PX4: SET_MODE with CUSTOM_MODE_ENABLED (no ACK exists)."""
    c.send(M.MAVLink_set_mode_message(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode))


def _mode(c, custom_mode: int, timeout: float = 30.0) -> bool:
    return c.recv("HEARTBEAT", timeout, cond=lambda m: m.custom_mode == custom_mode) is not None


def _take_off(v, c, alt: float = 3.0) -> None:
    # PX4FirmwarePlugin::guidedModeTakeoff, then Vehicle::setArmed
    amsl = v.home[2] + alt
    assert c.command_long(M.MAV_CMD_NAV_TAKEOFF, -1, 0, 0, NAN, NAN, NAN, amsl).result == M.MAV_RESULT_ACCEPTED
    assert c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0).result == M.MAV_RESULT_ACCEPTED
    done = lambda m: m.custom_mode == HOLD and abs(v.sim.pos[2] - alt) < 0.1  # noqa: E731
    assert c.recv("HEARTBEAT", 60, cond=done) is not None


def _orbit(c, radius, lat, lon, alt, p2=NAN, p3=M.ORBIT_YAW_BEHAVIOUR_UNCHANGED):
    """Vehicle::guidedModeOrbit: COMMAND_INT, frame GLOBAL, NaN speed, yaw UNCHANGED, NaN orbits."""
    return c.command_int(M.MAV_CMD_DO_ORBIT, M.MAV_FRAME_GLOBAL, radius, p2, p3, NAN,
                         int(round(lat * 1e7)), int(round(lon * 1e7)), alt)


def test_orbit_refusals_status_and_emergency_stop(vehicle):
    v, c = vehicle
    lat, lon, _ = ORIGIN.to_global(5.0, 0.0, 0.0)
    # on the ground: temporarily rejected, said in a STATUSTEXT
    mark = c.mark()
    assert _orbit(c, 5.0, lat, lon, v.home[2] + 3).result == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert "not flying" in c.recv_text(lambda t: "ORBIT" in t, since=mark)
    assert _orbit(c, 5.0, lat, lon, NAN, p3=9).result == M.MAV_RESULT_DENIED  # no such yaw behaviour
    _take_off(v, c)
    # the flight-mode menu cannot pick Orbit (QGC lists it as not settable): said why
    mark = c.mark()
    _set_mode(c, ORBIT)
    assert "DO_ORBIT" in c.recv_text(lambda t: "SET_MODE refused" in t, since=mark)
    # a circle reaching beyond MIS_DIST_MAX: denied with the reason
    far_lat, far_lon, _ = ORIGIN.to_global(995.0, 0.0, 0.0)
    mark = c.mark()
    assert _orbit(c, 10.0, far_lat, far_lon, NAN).result == M.MAV_RESULT_DENIED
    assert "MIS_DIST_MAX" in c.recv_text(lambda t: "ORBIT" in t, since=mark)
    # accepted: mode Orbit, ORBIT_EXECUTION_STATUS with the radius and the centre
    assert _orbit(c, 5.0, lat, lon, v.home[2] + 3).result == M.MAV_RESULT_ACCEPTED
    assert _mode(c, ORBIT)
    st = c.recv("ORBIT_EXECUTION_STATUS", 3)
    assert st.radius == 5.0 and st.frame == M.MAV_FRAME_GLOBAL
    assert abs(st.x - round(lat * 1e7)) <= 1 and abs(st.y - round(lon * 1e7)) <= 1
    assert abs(st.z - (v.home[2] + 3)) < 0.05
    # a new DO_ORBIT with NaN radius and no centre (INT32_MAX) keeps the orbit's, changes the speed
    i32 = 2**31 - 1
    assert c.command_int(M.MAV_CMD_DO_ORBIT, M.MAV_FRAME_GLOBAL, NAN, 1.0, NAN, NAN, i32, i32,
                         NAN).result == M.MAV_RESULT_ACCEPTED
    assert v.parts.commander.orbit_status().speed == 1.0
    # a plain disarm in the air is refused; QGC's Emergency Stop (Vehicle::emergencyStop: the
    # magic 21196) disarms at once
    assert c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0).result == M.MAV_RESULT_DENIED
    assert c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196).result == M.MAV_RESULT_ACCEPTED
    assert c.recv("HEARTBEAT", 3, cond=lambda m: not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
    c.drain()
    assert c.recv("ORBIT_EXECUTION_STATUS", 1.5) is None  # no longer orbiting: not streamed



# MAVSDK-Python's examples/do_orbit.py: this centre, 10 m radius, 2 m/s, nose to the centre,
# at the AMSL altitude read off telemetry on the ground + 10 m.
MAVSDK_ORBIT_CENTRE = (47.398036222362471, 8.5450146439425509)


def _mavsdk_do_orbit(c, radius, speed, yaw, lat, lon, amsl):
    """ActionImpl::do_orbit_async: a COMMAND_INT with MavlinkCommandSender's default frame
    GLOBAL_RELATIVE_ALT, current/autocontinue 0, param4 NaN (reserved), x/y degE7 rounded,
    z = absolute_altitude_m (AMSL although the frame says relative)."""
    msg = M.MAVLink_command_int_message(1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_DO_ORBIT, 0, 0,
                                        radius, speed, float(yaw), NAN, int(round(lat * 1e7)),
                                        int(round(lon * 1e7)), amsl)
    c.send(msg)
    return c.recv("COMMAND_ACK", 5, cond=lambda m: m.command == M.MAV_CMD_DO_ORBIT)


def test_orbit_altitude_read_as_px4_from_mavsdk_and_qgc(vehicle):
    """param7 / z of DO_ORBIT is AMSL in every frame (PX4's FlightTaskOrbit: centre z =
    alt0 − param7): MAVSDK's frame-RELATIVE_ALT COMMAND_INT, QGC's frame-GLOBAL COMMAND_INT
    and its COMMAND_LONG fallback all put the centre 10 m above the 488 m home."""
    v, c = vehicle
    home = v.home[2]
    _take_off(v, c)
    lat, lon = MAVSDK_ORBIT_CENTRE
    ack = _mavsdk_do_orbit(c, 10.0, 2.0, M.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TO_CIRCLE_CENTER, lat, lon, home + 10.0)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
    assert _mode(c, ORBIT)
    o = v.parts.commander.orbit_status()
    assert abs(o.centre[2] - 10.0) < 0.01 and o.radius == 10.0 and o.speed == 2.0
    st = c.recv("ORBIT_EXECUTION_STATUS", 3)
    assert abs(st.z - (home + 10.0)) < 0.05
    assert abs(st.x - round(lat * 1e7)) <= 1 and abs(st.y - round(lon * 1e7)) <= 1
    # QGC without COMMAND_INT capability: the same fields in a COMMAND_LONG (AMSL param7)
    lat2, lon2, _ = ORIGIN.to_global(5.0, 0.0, 0.0)
    assert c.command_long(M.MAV_CMD_DO_ORBIT, 6.0, NAN, M.ORBIT_YAW_BEHAVIOUR_UNCHANGED, NAN,
                          lat2, lon2, home + 7.0).result == M.MAV_RESULT_ACCEPTED
    o = v.parts.commander.orbit_status()
    assert abs(o.centre[2] - 7.0) < 0.01 and o.radius == 6.0
    # QGC's frame-GLOBAL COMMAND_INT (Vehicle::guidedModeOrbit)
    assert _orbit(c, 6.0, lat2, lon2, home + 8.0).result == M.MAV_RESULT_ACCEPTED
    assert abs(v.parts.commander.orbit_status().centre[2] - 8.0) < 0.01
    # NaN altitude: the current orbit's (PX4: centre z kept when param7 is not finite)
    assert _mavsdk_do_orbit(c, 6.0, 2.0, 0, lat2, lon2, NAN).result == M.MAV_RESULT_ACCEPTED
    assert abs(v.parts.commander.orbit_status().centre[2] - 8.0) < 0.01


def test_orbit_bad_centre_refused_and_nothing_changed(vehicle):
    """A centre 100 km away (MAVSDK's bytes), an infinite altitude, a relative-looking
    altitude (10 m AMSL: 478 m below home): DENIED with a STATUSTEXT each, and the orbit
    flown before is the one flown after."""
    v, c = vehicle
    home = v.home[2]
    _take_off(v, c)
    lat, lon, _ = ORIGIN.to_global(5.0, 0.0, 0.0)
    assert _orbit(c, 5.0, lat, lon, home + 3.0).result == M.MAV_RESULT_ACCEPTED
    before = v.parts.commander.orbit_status()
    far_lat, far_lon, _ = ORIGIN.to_global(100_000.0, 0.0, 0.0)
    for args, needle in (((far_lat, far_lon, home + 10.0), "MIS_DIST_MAX"),
                         ((lat, lon, math.inf), "param7 is infinite"),
                         ((lat, lon, 10.0), "above home not in")):
        mark = c.mark()
        ack = _mavsdk_do_orbit(c, 10.0, 2.0, 0, *args)
        assert ack is not None and ack.result == M.MAV_RESULT_DENIED, args
        text = c.recv_text(lambda t: "ORBIT" in t, since=mark)
        assert text is not None and needle in text, (args, text)
        assert v.parts.commander.orbit_status() == before
    assert _mode(c, ORBIT, 3)

def test_start_pause_continue_mission_as_qgc(vehicle):
    v, c = vehicle
    items = [(M.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0), (M.MAV_CMD_NAV_WAYPOINT, 20.0, 0.0),
             (M.MAV_CMD_NAV_LAND, 20.0, 0.0)]
    c.send(M.MAVLink_mission_count_message(1, 1, len(items), 0))
    for seq, (cmd, n, e) in enumerate(items):
        req = c.recv("MISSION_REQUEST_INT", 3)
        assert req.seq == seq
        lat, lon, _ = ORIGIN.to_global(n, -e, 0.0)
        c.send(M.MAVLink_mission_item_int_message(1, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, 0, 1,
                                                  0, 0, 0, NAN, int(lat * 1e7), int(lon * 1e7), 3.0, 0))
    assert c.recv("MISSION_ACK", 3).type == M.MAV_MISSION_ACCEPTED
    # PX4FirmwarePlugin::startMission: Mission mode, then arm
    _set_mode(c, MISSION)
    assert _mode(c, MISSION, 5)
    assert c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0).result == M.MAV_RESULT_ACCEPTED
    c.recv("MISSION_CURRENT", 60, cond=lambda m: m.seq == 1)
    # PX4FirmwarePlugin::pauseVehicle on the way to the waypoint: Hold, the mission paused
    assert c.command_long(M.MAV_CMD_DO_REPOSITION, -1, M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0,
                          NAN, NAN, NAN, NAN).result == M.MAV_RESULT_ACCEPTED
    assert _mode(c, HOLD, 5) and v.parts.commander.status().mission_paused
    # Continue: Mission mode again resumes the current item, then lands at its end
    _set_mode(c, MISSION)
    assert _mode(c, MISSION, 5)
    assert c.recv("MISSION_ITEM_REACHED", 60, cond=lambda m: m.seq == 1) is not None
    assert c.recv("HEARTBEAT", 60, cond=lambda m: not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
    assert math.hypot(v.sim.pos[0] - 20.0, v.sim.pos[1]) < 0.5
