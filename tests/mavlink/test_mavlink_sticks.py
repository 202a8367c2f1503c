"""MANUAL_CONTROL in process, over real UDP with pymavlink framing (autopilot/mavlink/sticks.py):
Position, Altitude and Stabilized refused without stick input and accepted with it (as PX4),
Acro refused by name, sticks outside PX4's ranges or for another system ignored with nothing changed
(docs/mavlink.md "Sticks"). The flown sticks are tests/sitl/test_sticks_sitl.py."""

from __future__ import annotations

from support.mavlink_harness import M

POSCTL, ALTCTL = 3 << 16, 2 << 16


def _sticks(c, x=0, y=0, z=500, r=0, target=1) -> None:
    # QGroundControl's Vehicle::sendJoystickDataThreadSafe: MAVLink 2 with the extension fields
    c.send(M.MAVLink_manual_control_message(target, x, y, z, r, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))


def test_modes_need_sticks_and_bad_sticks_change_nothing(vehicle):
    v, c = vehicle
    with v.lock:
        v.parts.registry.set("COM_RC_LOSS_T", 35.0)  # the harness runs faster than real time
    manual = v.parts.commander.core.manual
    # no sticks yet: PX4's refusal, ACK and STATUSTEXT
    mark = c.mark()
    ack = c.command_long(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 3, 0)
    assert ack.result == M.MAV_RESULT_DENIED
    assert "No manual control input" in c.recv_text(lambda t: "Position" in t, since=mark)
    # Stabilized (main 7) without sticks: PX4's refusal; Acro (main 5): named, refused
    mark = c.mark()
    ack = c.command_long(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 7, 0)
    assert ack.result == M.MAV_RESULT_DENIED
    assert "No manual control input" in c.recv_text(lambda t: "Stabilized" in t, since=mark)
    mark = c.mark()
    ack = c.command_long(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 5, 0)
    assert ack.result == M.MAV_RESULT_DENIED
    assert c.recv_text(lambda t: "Acro mode not supported" in t, since=mark) is not None
    # out of range (x beyond ±1000, throttle below 0, INT16_MAX "unused"): ignored, said once
    mark = c.mark()
    for bad in ({"x": 1500}, {"z": -200}, {"r": 32767}):
        _sticks(c, **bad)
    assert "manual control ignored: x 1500" in c.recv_text(lambda t: "manual control" in t, since=mark)
    _sticks(c, target=7)  # another system's sticks
    c.collect("HEARTBEAT", 0.3)
    assert manual.latest is None and v.parts.commander.mode.value == "Hold"
    assert v.services.sticks.refused == 3 and v.services.sticks.other_target == 1
    # sticks flowing: Position, Altitude and Stabilized accepted, the HEARTBEAT shows PX4's custom mode
    _sticks(c, x=100, y=-200, z=600, r=300)
    c.collect("HEARTBEAT", 0.2)
    inp = manual.latest
    assert inp is not None and (inp.pitch, inp.roll, inp.throttle, inp.yaw) == (0.1, -0.2, 0.6, 0.3)
    for main, custom in ((3, POSCTL), (2, ALTCTL), (7, 7 << 16)):
        _sticks(c)
        ack = c.command_long(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, 0)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        hb = c.recv("HEARTBEAT", 3, cond=lambda m, cm=custom: m.custom_mode == cm)
        assert hb is not None and hb.base_mode & M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED  # as PX4
