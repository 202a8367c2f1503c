"""Offboard on attitude-level setpoints (SET_ATTITUDE_TARGET) in the commander: entry needs the
stream, the target reaches the loop only airborne, a stale stream falls back to Hold, a
position-level setpoint takes over again, bad input changes nothing (ideal plant, no sockets)."""

from __future__ import annotations

import math

from support.ideal_plant import HOVER, IdealPlant, M, make

from autopilot.commander import FlightMode
from autopilot.control.types import AttitudeTarget


def _hovering():
    c = make()
    p = IdealPlant(c)
    c.arm()
    c.takeoff(2.0)
    p.run_until(lambda: c.mode is FlightMode.HOLD, 10.0)
    return c, p


def test_entry_needs_a_stream_then_the_loop_gets_the_target():
    c, p = _hovering()
    r = c.set_mode(FlightMode.OFFBOARD)
    assert not r.accepted and "no recent setpoints" in r.reason
    assert c.offboard_attitude_setpoint(p.t, euler=(0.1, 0.0, 0.2), thrust=4.5).accepted
    assert c.set_mode(FlightMode.OFFBOARD).accepted
    p.run(0.1)
    att = p.sp.attitude
    assert att == AttitudeTarget((0.1, 0.0, 0.2), (0.0, 0.0, 0.0), 4.5, True, False)
    # the reference follows the vehicle (what a switch back to a position mode starts from)
    assert p.sp.reference.pos == p.pos
    # thrust not given: the last one; body rates alone: acro
    assert c.offboard_attitude_setpoint(p.t, rates=(0.0, 0.0, 0.3)).accepted
    p.run(0.02)
    assert p.sp.attitude is not None and p.sp.attitude.use_rates and p.sp.attitude.thrust == 4.5


def test_bad_input_is_refused_and_nothing_changes():
    c, p = _hovering()
    c.offboard_attitude_setpoint(p.t, euler=(0.0, 0.0, 0.0), thrust=HOVER)
    assert c.set_mode(FlightMode.OFFBOARD).accepted
    p.run(0.1)
    before = p.sp.attitude
    for kw in (dict(euler=(math.nan, 0.0, 0.0), thrust=HOVER), dict(euler=(0.0, 0.0, 0.0), thrust=-1.0),
               dict(rates=(0.0, math.inf, 0.0), thrust=HOVER), dict(thrust=HOVER)):
        r = c.offboard_attitude_setpoint(p.t, **kw)
        assert not r.accepted and "offboard attitude refused" in r.reason, kw
    p.run(0.1)
    assert c.mode is FlightMode.OFFBOARD and p.sp.attitude == before


def test_stale_attitude_stream_falls_back_to_hold():
    c, p = _hovering()
    for k in range(20):
        c.offboard_attitude_setpoint(p.t, euler=(0.0, 0.0, 0.0), thrust=HOVER)
        if k == 0:
            assert c.set_mode(FlightMode.OFFBOARD).accepted
        p.run(0.05)
    assert p.sp.attitude is not None
    p.run(c.params.get("COM_OF_LOSS_T") + 0.1)
    assert c.mode is FlightMode.HOLD and p.sp.attitude is None
    assert any("Offboard setpoints lost" in e for e in p.events)


def test_a_position_setpoint_takes_over_from_where_the_vehicle_is():
    c, p = _hovering()
    c.offboard_attitude_setpoint(p.t, euler=(0.0, 0.0, 0.0), thrust=HOVER)
    assert c.set_mode(FlightMode.OFFBOARD).accepted
    p.run(0.2)
    here = p.pos
    assert c.offboard_setpoint(p.t, pos=here).accepted
    p.run(0.1)
    assert p.sp.attitude is None
    assert max(abs(a - b) for a, b in zip(p.sp.reference.pos, here, strict=True)) < 1e-6


def test_on_the_ground_the_target_waits_for_the_lift_off():
    c = make()
    p = IdealPlant(c)
    p.run(1.0)
    c.arm()
    c.offboard_attitude_setpoint(p.t, euler=(0.0, 0.0, 0.0), thrust=0.0)
    assert c.set_mode(FlightMode.OFFBOARD).accepted
    p.run(0.1)
    assert p.sp.attitude is None and p.sp.reset_controller  # spooling up
    t_end = p.t + c.params.get("COM_SPOOLUP_T") + 0.1
    while p.t < t_end:
        c.offboard_attitude_setpoint(p.t, euler=(0.0, 0.0, 0.0), thrust=0.0)
        p.run(0.05)
    assert "Lift-off" in p.events
    assert p.sp.attitude is not None and p.sp.attitude.thrust == 0.0


def test_a_controller_without_an_attitude_path_is_refused():
    """CTL_TYPE naming a controller the registry does not know as attitude-capable (every
    packaged one is): attitude setpoints are refused, entering Offboard on them is denied."""
    from autopilot.control.registry import CONTROLLER_NAMES

    c, p = _hovering()
    c.params.define("CTL_TYPE", "enum", 0, choices={**dict(enumerate(CONTROLLER_NAMES)), 99: "other"})
    assert c.offboard_attitude_setpoint(p.t, euler=(0.0, 0.0, 0.0), thrust=HOVER).accepted
    c.params.set("CTL_TYPE", 99)
    r = c.offboard_attitude_setpoint(p.t, euler=(0.0, 0.0, 0.0), thrust=HOVER)
    assert not r.accepted and "has no attitude path" in r.reason
    r = c.set_mode(FlightMode.OFFBOARD)
    assert not r.accepted and r.mav_result == M.MAV_RESULT_DENIED and "no attitude path" in r.reason
    assert c.mode is FlightMode.HOLD
