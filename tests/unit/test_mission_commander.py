"""Mission items flown by the commander on the ideal plant: loiter time/unlimited, waypoint yaw
and acceptance radius, DO_CHANGE_SPEED, LOCAL_NED and AMSL frames, autocontinue, Return item;
plus offboard from the ground and the offboard-loss Land action."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink
from support.ideal_plant import ORIGIN, IdealPlant, make, rel_item

from autopilot.commander import FlightMode, MissionItem
from autopilot.geo import deg_e7

M = mavlink
TKO = MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_TAKEOFF, z=2.0)


def fly(items, seconds=None, until_disarmed=True, setup=None):
    c = make()
    if setup:
        setup(c)
    p = IdealPlant(c)
    assert c.set_mission(items)[0] == M.MAV_MISSION_ACCEPTED
    assert c.start_mission().accepted
    assert c.arm().accepted
    if seconds is not None:
        p.run(seconds)
    if until_disarmed:
        p.run_until(lambda: not c.armed, 200.0)
    return c, p


def test_loiter_time_holds_for_its_time():
    items = [TKO, rel_item(1, 2, 0, 2.0, cmd=M.MAV_CMD_NAV_LOITER_TIME, param1=4.0),
             MissionItem(2, 3, M.MAV_CMD_NAV_LAND, z=0.0)]
    c, p = fly(items, until_disarmed=False)
    p.run_until(lambda: 1 in p.reached, 30.0)
    t_reached = p.t
    p.run_until(lambda: "Landing" in p.events, 30.0)
    assert p.t - t_reached == pytest.approx(4.0, abs=0.05)


def test_loiter_unlimited_until_set_current():
    items = [TKO, rel_item(1, 2, 0, 2.0, cmd=M.MAV_CMD_NAV_LOITER_UNLIM),
             MissionItem(2, 3, M.MAV_CMD_NAV_LAND, z=0.0)]
    c, p = fly(items, seconds=60.0, until_disarmed=False)
    assert p.reached == [0, 1] and c.armed and p.pos == pytest.approx((2.0, 0.0, 2.0), abs=0.02)
    assert c.set_current_item(2).accepted
    p.run_until(lambda: not c.armed, 40.0)
    assert p.reached == [0, 1, 2]


def test_waypoint_yaw_and_autocontinue_off():
    # param4 = 90° compass (east) → ψ = −π/2 in NWU
    wp = rel_item(1, 3, 0, 2.0, param4=90.0)
    wp.autocontinue = 0
    items = [TKO, wp, MissionItem(2, 3, M.MAV_CMD_NAV_LAND, z=0.0)]
    c, p = fly(items, seconds=40.0, until_disarmed=False)
    assert p.sp.reference.yaw == pytest.approx(-math.pi / 2, abs=1e-6)
    assert p.reached == [0, 1] and c.armed  # waiting: autocontinue off
    assert any("autocontinue off" in e for e in p.events)


def test_do_change_speed_in_mission():
    items = [TKO, MissionItem(1, 2, M.MAV_CMD_DO_CHANGE_SPEED, param1=1, param2=0.4),
             rel_item(2, 6, 0, 2.0), MissionItem(3, 3, M.MAV_CMD_NAV_LAND, z=0.0)]
    c = make()
    p = IdealPlant(c)
    c.set_mission(items)
    c.start_mission()
    c.arm()
    vmax = 0.0
    while c.armed and p.t < 200:
        p.run(0.05)
        vmax = max(vmax, math.hypot(*p.vel[:2]))
    assert vmax == pytest.approx(0.4, rel=1e-3)
    assert p.reached == [0, 2, 3]


def test_local_ned_and_amsl_frames():
    lat, lon, _ = ORIGIN.to_global(0.0, 2.0, 0.0)  # 2 m west = east −2
    items = [
        TKO,
        MissionItem(1, M.MAV_FRAME_LOCAL_NED, M.MAV_CMD_NAV_WAYPOINT, x=2.0, y=1.0, z=-3.0),
        MissionItem(2, M.MAV_FRAME_GLOBAL_INT, M.MAV_CMD_NAV_WAYPOINT, x=deg_e7(lat), y=deg_e7(lon), z=ORIGIN.alt + 2.5),
        MissionItem(3, 3, M.MAV_CMD_NAV_LAND, z=0.0),
    ]
    seen = []
    c = make()
    p = IdealPlant(c)
    c.set_mission(items)
    c.start_mission()
    c.arm()
    while c.armed and p.t < 200:
        p.run(0.05)
        if p.reached and p.reached[-1] not in [s for s, _ in seen]:
            seen.append((p.reached[-1], p.pos))
    pos = dict(seen)
    assert pos[1] == pytest.approx((2.0, -1.0, 3.0), abs=0.02)  # NED → NWU
    assert pos[2] == pytest.approx((0.0, 2.0, 2.5), abs=0.02)


@pytest.mark.parametrize("radius,reached", [(0.5, True), (0.0, False)])
def test_acceptance_radius(radius, reached):
    """The vehicle flies 0.4 m off the reference: reached within param2 = 0.5 m, not within
    MIS_ACC_RAD = 0.3 m (param2 = 0 means MIS_ACC_RAD)."""
    c = make()
    p = IdealPlant(c)
    c.arm()
    c.takeoff(2.0)
    p.run_until(lambda: c.mode is FlightMode.HOLD, 10.0)
    c.set_mission([rel_item(0, 4, 0, 2.0, param2=radius), rel_item(1, 4, 4, 2.0)])
    c.start_mission()
    p.offset = (0.0, 0.4, 0.0)
    p.run(20.0)
    assert (0 in p.reached) is reached


def test_return_item_in_mission():
    items = [TKO, rel_item(1, 5, 5, 2.0), MissionItem(2, 2, M.MAV_CMD_NAV_RETURN_TO_LAUNCH)]
    c, p = fly(items)
    assert p.reached == [0, 1, 2] and p.pos == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)
    assert "Returning home" in p.events


def test_offboard_from_the_ground_and_loss_action_land():
    c = make()
    c.params.set("COM_OBL_ACT", "Land")
    p = IdealPlant(c)
    c.arm()
    for k in range(200):
        c.offboard_setpoint(p.t, pos=(0.0, 0.0, 1.5))
        if k == 0:
            assert c.set_mode(FlightMode.OFFBOARD).accepted
        p.run(0.05)
    assert "Spooling up" in p.events and p.pos[2] == pytest.approx(1.5, abs=1e-3)
    p.run_until(lambda: not c.armed, 30.0)
    assert c.mode is FlightMode.LAND and any("lost: Land" in e for e in p.events)
