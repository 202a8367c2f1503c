"""Commands over real UDP against the real commander: results, refusals, and a flight
(arm, take off, reposition, return, land, disarmed) flown through MAVLink only."""

from __future__ import annotations

import math

import pytest
from support.mavlink_harness import M

from autopilot.geo import GeoOrigin
from autopilot.mavlink.commands import CommandArgs

NAN = math.nan
ARMED = M.MAV_MODE_FLAG_SAFETY_ARMED


def _args(p7, frame=None):
    return CommandArgs(M.MAV_CMD_NAV_TAKEOFF, (NAN, NAN, NAN, NAN, NAN, NAN, p7), frame)


def test_takeoff_altitude_rule(vehicle):
    """param7: MAVSDK's metres above home and QGC's AMSL both give 2 m above a 488 m home."""
    v, _ = vehicle
    a = v.services.actions
    home = a.b.home_alt(a.tm.snapshot)
    assert home == pytest.approx(488.0, abs=0.5)
    assert a.takeoff_altitude(_args(2.0)) == 2.0  # MAVSDK
    assert a.takeoff_altitude(_args(home + 2.0)) == pytest.approx(2.0)  # QGC (AMSL)
    assert a.takeoff_altitude(_args(NAN)) is None  # default MIS_TAKEOFF_ALT
    assert a.takeoff_altitude(_args(3.0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)) == 3.0
    assert a.takeoff_altitude(_args(home + 3.0, M.MAV_FRAME_GLOBAL_INT)) == pytest.approx(3.0)
    with pytest.raises(ValueError):
        a.takeoff_altitude(_args(2.0, M.MAV_FRAME_LOCAL_NED))


def test_unsupported_and_refused_commands_get_their_result(vehicle):
    v, c = vehicle
    # a command nobody implements: UNSUPPORTED, never silence
    assert c.command_long(M.MAV_CMD_DO_SET_SERVO, 1, 1500).result == M.MAV_RESULT_UNSUPPORTED
    assert c.command_long(M.MAV_CMD_DO_DIGICAM_CONTROL).result == M.MAV_RESULT_UNSUPPORTED
    # bad parameters: DENIED with a STATUSTEXT saying why
    assert c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 3).result == M.MAV_RESULT_DENIED
    assert "param1" in c.recv_text(lambda t: "ARM" in t, 2)
    assert c.command_long(M.MAV_CMD_DO_SET_MODE, 1, 9, 0).result == M.MAV_RESULT_DENIED
    assert c.command_long(M.MAV_CMD_DO_SET_STANDARD_MODE, M.MAV_STANDARD_MODE_ORBIT).result == M.MAV_RESULT_DENIED
    assert c.command_long(M.MAV_CMD_NAV_TAKEOFF, *([NAN] * 6), math.inf).result == M.MAV_RESULT_DENIED
    # refused by the commander: its result code and reason
    ack = c.command_int(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL_INT, -1, 1, 0, NAN,
                        int(47.3978 * 1e7), int(8.5456 * 1e7), 495.0)
    assert ack.result == M.MAV_RESULT_TEMPORARILY_REJECTED  # not flying
    assert c.command_long(M.MAV_CMD_NAV_RETURN_TO_LAUNCH).result == M.MAV_RESULT_DENIED  # no home
    assert "no home" in c.recv_text(lambda t: "RETURN" in t, 2)
    assert c.command_long(M.MAV_CMD_MISSION_START).result == M.MAV_RESULT_DENIED  # no mission
    assert "no mission" in c.recv_text(lambda t: "MISSION_START" in t, 2)
    assert c.command_long(M.MAV_CMD_DO_PAUSE_CONTINUE, 1).result == M.MAV_RESULT_TEMPORARILY_REJECTED
    # COMMAND_INT for a command handled only as such still gets an answer
    ack = c.command_int(M.MAV_CMD_DO_SET_ROI_LOCATION, M.MAV_FRAME_GLOBAL_INT)
    assert ack.result == M.MAV_RESULT_UNSUPPORTED
    assert v.services.commands.unsupported >= 3


def test_arm_disarm_and_force(vehicle):
    v, c = vehicle
    with v.lock:  # no auto-disarm while this test looks (the vehicle runs faster than real time)
        v.parts.registry.set("COM_DISARM_PRFLT", -1.0)
    assert c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    hb = c.recv("HEARTBEAT", 3, cond=lambda m: m.base_mode & ARMED)
    assert hb.system_status == M.MAV_STATE_ACTIVE
    assert c.recv_text(lambda t: t == "Armed", 2) is not None  # the commander's event
    assert c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == M.MAV_RESULT_ACCEPTED
    assert c.recv("HEARTBEAT", 3, cond=lambda m: not m.base_mode & ARMED) is not None
    # force (param2 = 21196) is passed through: arming and disarming forced
    ack = c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    assert c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196).result == M.MAV_RESULT_ACCEPTED


def _rel_alt(c):
    return c.recv("GLOBAL_POSITION_INT", 3).relative_alt * 1e-3


def _wait(c, pred, what, timeout=30.0, types="GLOBAL_POSITION_INT"):
    m = c.recv(types, timeout, cond=pred)
    assert m is not None, f"timed out waiting for {what}"
    return m


@pytest.mark.slow
def test_flight_through_mavlink(vehicle):
    """Arm, take off (QGC-style AMSL p7), reposition 6 m north (COMMAND_INT), Return, land."""
    v, c = vehicle
    home = c.recv("HOME_POSITION", 3)
    home_amsl = home.altitude * 1e-3
    assert c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    ack = c.command_long(M.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, home_amsl + 2.0)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    _wait(c, lambda m: m.custom_mode == 33816576, "Takeoff mode", types="HEARTBEAT")
    _wait(c, lambda m: m.landed_state == M.MAV_LANDED_STATE_IN_AIR, "in air", types="EXTENDED_SYS_STATE")
    _wait(c, lambda m: abs(m.relative_alt * 1e-3 - 2.0) < 0.1, "2 m above home")
    # after take-off the commander holds: Hold (AUTO.LOITER) in the heartbeat
    _wait(c, lambda m: m.custom_mode == 50593792, "Hold after take-off", types="HEARTBEAT")
    # DO_REPOSITION as MAVSDK's goto_location sends it: COMMAND_INT, degE7, AMSL, yaw NaN
    origin = GeoOrigin(*v.home)
    lat, lon, _ = origin.to_global(6.0, 0.0, 0.0)
    ack = c.command_int(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL_INT, -1, 1, 0, NAN,
                        int(round(lat * 1e7)), int(round(lon * 1e7)), home_amsl + 3.0)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    lp = _wait(c, lambda m: abs(m.x - 6.0) < 0.2 and abs(m.y) < 0.2 and abs(m.z + 3.0) < 0.2,
               "reposition target", types="LOCAL_POSITION_NED")
    assert lp.vx ** 2 + lp.vy ** 2 < 1.0
    # a refused command in flight: take-off above MIS_ALT_MAX
    ack = c.command_long(M.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, 1000.0 + home_amsl)
    assert ack.result == M.MAV_RESULT_DENIED
    # Return as MAVSDK sends it: DO_SET_MODE main 4, sub 5
    assert c.command_long(M.MAV_CMD_DO_SET_MODE, 1, 4, 5).result == M.MAV_RESULT_ACCEPTED
    _wait(c, lambda m: m.custom_mode == 84148224, "Return mode", types="HEARTBEAT")
    _wait(c, lambda m: abs(m.x) < 0.3 and abs(m.y) < 0.3, "back over home", 40.0, "LOCAL_POSITION_NED")
    _wait(c, lambda m: m.landed_state == M.MAV_LANDED_STATE_ON_GROUND, "landed", 40.0, "EXTENDED_SYS_STATE")
    _wait(c, lambda m: not m.base_mode & ARMED, "auto-disarm", 30.0, "HEARTBEAT")
    # the controller's internals were visible in flight
    assert any(m.get_type() == "DEBUG_VECT" and m.name == "FTDO_TH1" for m in c.received)
    assert any(m.get_type() == "MISSION_CURRENT" for m in c.received)
