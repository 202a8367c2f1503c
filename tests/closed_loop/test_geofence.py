"""Geofence: fence items → zones (inclusion/exclusion polygons and circles, groups), the
parameter limits, refusals at upload, targets refused when given (go-to, offboard setpoint,
mission item, take-off), and a breach by wind in closed loop → Return."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink
from support.flight import Flight, rel_item
from support.ideal_plant import ORIGIN, IdealPlant, make

from autopilot.commander import FlightMode, MissionItem
from autopilot.commander.geofence import FenceLimits, parse_fence
from autopilot.geo import deg_e7

M = mavlink
G = M.MAV_FRAME_GLOBAL_INT


def _ll(north: float, east: float) -> tuple[int, int]:
    lat, lon, _ = ORIGIN.to_global(north, -east, 0.0)
    return deg_e7(lat), deg_e7(lon)


def poly(first_seq: int, pts_ne, inclusion=True, group=0) -> list[MissionItem]:
    cmd = M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION if inclusion else M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
    out = []
    for k, (n, e) in enumerate(pts_ne):
        x, y = _ll(n, e)
        out.append(MissionItem(first_seq + k, G, cmd, param1=len(pts_ne), param2=group, x=x, y=y,
                               mission_type=M.MAV_MISSION_TYPE_FENCE))
    return out


def circle(seq: int, n: float, e: float, r: float, inclusion=True, group=0) -> MissionItem:
    cmd = M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION if inclusion else M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
    x, y = _ll(n, e)
    return MissionItem(seq, G, cmd, param1=r, param2=group, x=x, y=y, mission_type=M.MAV_MISSION_TYPE_FENCE)


SQUARE = [(-10.0, -10.0), (-10.0, 10.0), (10.0, 10.0), (10.0, -10.0)]  # north, east


def nwu(n: float, e: float, up: float = 2.0) -> tuple[float, float, float]:
    return (n, -e, up)


def test_zones_inclusion_exclusion_and_groups():
    items = poly(0, SQUARE) + [circle(4, 5.0, 5.0, 2.0, inclusion=False)]
    fence, chk = parse_fence(items, ORIGIN)
    assert chk.ok and fence is not None and len(fence.polygons) == 1 and len(fence.circles) == 1
    lim = FenceLimits()
    assert fence.violation(nwu(0, 0), (0, 0, 0), lim) is None
    assert "outside the inclusion" in fence.violation(nwu(12, 0), (0, 0, 0), lim)
    assert "exclusion circle" in fence.violation(nwu(5.5, 5.5), (0, 0, 0), lim)
    # two inclusion groups: inside one is enough; within a group, inside all
    items = poly(0, SQUARE, group=0) + [circle(4, 30.0, 0.0, 5.0, group=1), circle(5, 30.0, 3.0, 5.0, group=1)]
    fence, chk = parse_fence(items, ORIGIN)
    assert chk.ok
    assert fence.violation(nwu(31, 1), None, lim) is None  # in both circles of group 1
    assert fence.violation(nwu(26, -3), None, lim) is not None  # in one circle of group 1 only
    # the parameter limits around home
    lim = FenceLimits(max_hor=8.0, max_ver=4.0)
    assert "GF_MAX_HOR_DIST" in fence.violation(nwu(0, 9), (0, 0, 0), lim)
    assert "GF_MAX_VER_DIST" in fence.violation(nwu(0, 0, 4.5), (0, 0, 0), lim)


def test_zero_radius_circle_accepted_and_not_used_as_px4_does():
    """MAVSDK's geofence example sends a circle of radius 0 at lat/lon 0, 0 (docs/mavlink.md)."""
    c = make()
    zero = MissionItem(4, G, M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, param1=0.0, x=0, y=0,
                       mission_type=M.MAV_MISSION_TYPE_FENCE)
    res, _ = c.set_fence(poly(0, SQUARE) + [zero])
    assert res == M.MAV_MISSION_ACCEPTED and len(c.fence.circles) == 0 and len(c.fence.items) == 5
    assert any("zero-radius circle items 4 ignored" in e.text for e in c.pending_events)
    assert c.fence.violation(nwu(0, 0), (0, 0, 0), FenceLimits()) is None  # the polygon still rules


@pytest.mark.parametrize("items, code", [
    (poly(0, SQUARE[:2]), M.MAV_MISSION_INVALID_PARAM1),  # 2 vertices
    (poly(0, SQUARE)[:3], M.MAV_MISSION_INVALID_PARAM1),  # count 4, 3 items
    ([circle(0, 0, 0, -1.0)], M.MAV_MISSION_INVALID_PARAM1),
    ([MissionItem(0, G, M.MAV_CMD_NAV_WAYPOINT, mission_type=1)], M.MAV_MISSION_UNSUPPORTED),
    ([circle(1, 0, 0, 5.0)], M.MAV_MISSION_INVALID_SEQUENCE),
    ([MissionItem(0, M.MAV_FRAME_BODY_FRD, M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, param1=5.0)],
     M.MAV_MISSION_UNSUPPORTED_FRAME),
])
def test_bad_fences_refused_with_the_mission_result(items, code):
    c = make()
    res, reason = c.set_fence(items)
    assert res == code and reason
    assert not c.fence.items  # the old (empty) fence is kept


def _flying(fence_items=None):
    c = make()
    p = IdealPlant(c)
    if fence_items is not None:
        assert c.set_fence(fence_items)[0] == M.MAV_MISSION_ACCEPTED
    c.arm()
    c.takeoff(2.0)
    p.run_until(lambda: c.mode is FlightMode.HOLD, 10.0)
    return c, p


def test_targets_outside_the_fence_refused_when_given():
    fence = poly(0, SQUARE) + [circle(4, 5.0, 5.0, 2.0, inclusion=False)]
    c, p = _flying(fence)
    r = c.goto_local(15.0, 0.0, 2.0)
    assert not r.accepted and r.mav_result == M.MAV_RESULT_DENIED and "geofence" in r.reason
    r = c.goto_local(5.0, 5.0, 2.0)  # in the exclusion circle
    assert not r.accepted and "exclusion" in r.reason
    assert c.goto_local(5.0, -5.0, 2.0).accepted
    assert not c.offboard_setpoint(p.t, pos=nwu(0.0, 12.0)).accepted
    assert c.offboard_setpoint(p.t, pos=nwu(0.0, 3.0)).accepted
    code, reason = c.set_mission([rel_item(0, 2.0, 2.0, 2.0), rel_item(1, 20.0, 0.0, 2.0)])
    assert code == M.MAV_MISSION_DENIED and "item 1" in reason and "geofence" in reason
    c.params.set("GF_MAX_VER_DIST", 10.0)
    code, reason = c.set_mission([rel_item(0, 2.0, 2.0, 12.0)])
    assert code == M.MAV_MISSION_INVALID_PARAM7
    assert not c.takeoff(11.0).accepted
    assert c.set_mission([rel_item(0, 2.0, 2.0, 5.0)])[0] == M.MAV_MISSION_ACCEPTED


def test_arming_refused_outside_the_fence():
    c = make()
    IdealPlant(c)
    assert c.set_fence([circle(0, 30.0, 0.0, 5.0)])[0] == M.MAV_MISSION_ACCEPTED
    assert any("outside the geofence" in r for r in c.arming_refusals())
    assert not c.arm().accepted


def test_vertical_breach_lands_instead_of_returning():
    c, p = _flying()
    c.params.set("GF_MAX_VER_DIST", 3.0)
    p.offset = (0.0, 0.0, 1.5)  # measured 1.5 m higher than flown: above the ceiling
    p.run(0.5)
    assert c.mode is FlightMode.LAND
    assert any(e.startswith("Failsafe: geofence breach") for e in p.events)
    assert "Geofence breach: Land" in p.events


@pytest.mark.slow
def test_wind_push_across_the_fence_returns_home():
    # hover 0.25 m inside a 6 m inclusion circle around home, then a 7 m/s wind from the south
    f = Flight({"disturbances": [{"type": "wind", "velocity": [7.0, 0.0, 0.0], "t_start": 14.0}]})
    c = f.cmdr
    assert c.set_fence([circle(0, 0.0, 0.0, 6.0)])[0] == M.MAV_MISSION_ACCEPTED
    f.run(0.2)
    assert c.arm().accepted and c.takeoff(2.0).accepted
    f.until(lambda: c.mode is FlightMode.HOLD, 20.0)
    assert c.goto_local(5.75, 0.0, 2.0).accepted
    f.until(lambda: f.t >= 14.0, 20.0)
    assert c.mode is FlightMode.POSITION and not c.status().failsafes
    f.until(lambda: c.mode is FlightMode.RETURN, 5.0)
    assert any(e.startswith("Failsafe: geofence breach (outside the inclusion fence)") for e in f.events)
    assert math.hypot(*f.sim.pos[:2]) > 6.0
    assert c.status().unhealthy_bits & M.MAV_SYS_STATUS_GEOFENCE
    touchdown: list[tuple[float, float]] = []

    def first_contact(fl: Flight) -> None:
        gc = fl.sim._gc
        if not touchdown and gc is not None and gc.touching:
            touchdown.append(fl.sim.pos[:2])

    t0 = f.t
    while c.armed:
        assert f.t - t0 < 60.0
        f.run(0.1, first_contact)
    # it came home: it touched down there. Then the 7 m/s wind, 1.2 N of drag, carries it on
    # its legs (docs/model.md#ground-contact-ours: friction μ N, and the legs carry little
    # while the rotors still give hover thrust, until the land detector says landed)
    assert touchdown and math.hypot(*touchdown[0]) < 0.5 and f.sim.landed
    assert "Geofence breach: cleared" in f.events
