"""Mission validation at upload (result codes, reasons) and sequencing (DO_JUMP, DO_CHANGE_SPEED)."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.mission import (
    FrameContext,
    MissionItem,
    MissionLimits,
    MissionPlan,
    item_target,
    validate_mission,
)
from autopilot.geo import GeoOrigin, deg_e7

M = mavlink
ORIGIN = GeoOrigin(47.397742, 8.545594, 488.0)
CTX = FrameContext(ORIGIN, (0.0, 0.0, 0.0), 488.0)
LIM = MissionLimits()


def wp(seq, north=0.0, east=0.0, alt=2.0, cmd=M.MAV_CMD_NAV_WAYPOINT, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, **kw):
    lat, lon, _ = ORIGIN.to_global(north, -east, 0.0)
    return MissionItem(seq, frame, cmd, x=deg_e7(lat), y=deg_e7(lon), z=alt, **kw)


def square():
    return [
        MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_TAKEOFF, z=2.0),
        wp(1, 3, 0, param1=1.0),
        wp(2, 3, 3, param1=1.0),
        MissionItem(3, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_JUMP, param1=1, param2=1),
        MissionItem(4, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_LAND, x=0, y=0, z=0.0),
    ]


def test_good_mission_accepted():
    chk = validate_mission(square(), CTX, LIM)
    assert chk.ok and chk.result == M.MAV_MISSION_ACCEPTED


@pytest.mark.parametrize(
    "mutate,code,needle",
    [
        (lambda m: m.__setitem__(1, MissionItem(1, 3, M.MAV_CMD_DO_SET_SERVO)), M.MAV_MISSION_UNSUPPORTED, "DO_SET_SERVO not supported"),
        (lambda m: setattr(m[1], "frame", M.MAV_FRAME_BODY_FRD), M.MAV_MISSION_UNSUPPORTED_FRAME, "BODY_FRD"),
        (lambda m: setattr(m[2], "seq", 7), M.MAV_MISSION_INVALID_SEQUENCE, "seq 7"),
        (lambda m: setattr(m[3], "param1", 9), M.MAV_MISSION_INVALID_PARAM1, "jump target"),
        (lambda m: setattr(m[3], "param1", 3), M.MAV_MISSION_INVALID_PARAM1, "itself"),
        (lambda m: setattr(m[3], "param2", 1.5), M.MAV_MISSION_INVALID_PARAM2, "repeat"),
        (lambda m: setattr(m[1], "param1", -1.0), M.MAV_MISSION_INVALID_PARAM1, "hold time"),
        (lambda m: setattr(m[1], "param2", math.inf), M.MAV_MISSION_INVALID_PARAM2, "acceptance"),
        (lambda m: setattr(m[1], "x", 95 * 10**7), M.MAV_MISSION_INVALID_PARAM5_X, "latitude"),
        (lambda m: setattr(m[1], "z", math.nan), M.MAV_MISSION_INVALID_PARAM7, "altitude"),
        (lambda m: setattr(m[1], "z", -3.0), M.MAV_MISSION_INVALID_PARAM7, "below home"),
        (lambda m: m.__setitem__(2, wp(2, 5000, 0)), M.MAV_MISSION_DENIED, "MIS_DIST_MAX"),
        (lambda m: setattr(m[1], "z", 500.0), M.MAV_MISSION_INVALID_PARAM7, "MIS_ALT_MAX"),
        (lambda m: m.__setitem__(3, MissionItem(3, 2, M.MAV_CMD_DO_CHANGE_SPEED, param1=1, param2=0.0)), M.MAV_MISSION_INVALID_PARAM2, "speed"),
    ],
)
def test_rejections(mutate, code, needle):
    m = square()
    mutate(m)
    chk = validate_mission(m, CTX, LIM)
    assert chk.result == code, chk
    assert needle in chk.reason


def test_global_needs_origin():
    chk = validate_mission(square(), FrameContext(None, (0, 0, 0), 0.0), LIM)
    assert chk.result == M.MAV_MISSION_DENIED and "origin" in chk.reason


def test_too_many_items():
    items = [wp(i, 1, 0) for i in range(501)]
    assert validate_mission(items, CTX, LIM).result == M.MAV_MISSION_NO_SPACE


def test_item_target_frames():
    rel = item_target(wp(0, 3.0, 4.0, 2.0), CTX)
    assert rel == pytest.approx((3.0, -4.0, 2.0), abs=0.02)  # east 4 m = y −4 m (NWU)
    lat, lon, _ = ORIGIN.to_global(3.0, -4.0, 0.0)
    amsl = item_target(MissionItem(0, M.MAV_FRAME_GLOBAL_INT, 16, x=deg_e7(lat), y=deg_e7(lon), z=490.0), CTX)
    assert amsl == pytest.approx((3.0, -4.0, 2.0), abs=0.02)
    loc = item_target(MissionItem(0, M.MAV_FRAME_LOCAL_NED, 16, x=3.0, y=4.0, z=-2.0), CTX)
    assert loc == (3.0, -4.0, 2.0)
    here = item_target(MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_TAKEOFF, z=2.5), CTX)
    assert math.isnan(here[0]) and math.isnan(here[1]) and here[2] == pytest.approx(2.5, abs=1e-6)
    # relative altitude is above home, not above the origin
    ctx2 = FrameContext(ORIGIN, (0.0, 0.0, 1.0), 489.0)
    assert item_target(wp(0, 3.0, 0.0, 2.0), ctx2)[2] == pytest.approx(3.0, abs=0.01)


def test_speed_above_the_maximum_accepted_as_px4_does():
    """MAVSDK's mission example asks 10 m/s: accepted, flown at MPC_XY_VEL_MAX (docs/mavlink.md)."""
    m = square()
    m[3] = MissionItem(3, 2, M.MAV_CMD_DO_CHANGE_SPEED, param1=1, param2=99.0)
    assert validate_mission(m, CTX, LIM).result == M.MAV_MISSION_ACCEPTED


def test_sequencing_do_jump_repeat_and_speed():
    items = [
        MissionItem(0, 3, M.MAV_CMD_NAV_TAKEOFF, z=2.0),
        MissionItem(1, 2, M.MAV_CMD_DO_CHANGE_SPEED, param1=1, param2=0.5),
        wp(2, 1, 0),
        wp(3, 1, 1),
        MissionItem(4, 2, M.MAV_CMD_DO_JUMP, param1=2, param2=2),
        MissionItem(5, 3, M.MAV_CMD_NAV_LAND),
    ]
    plan = MissionPlan(items)
    order, speeds = [], []
    while True:
        idx, sp = plan.resolve()
        speeds += [s.seq for s in sp]
        if idx is None:
            break
        order.append(idx)
        plan.current = idx + 1
    assert order == [0, 2, 3, 2, 3, 2, 3, 5]  # the loop flown 1 + 2 repeats
    assert speeds == [1]
    assert plan.finished


def test_jump_forever_is_bounded_per_resolve():
    items = [wp(0, 1, 0), MissionItem(1, 2, M.MAV_CMD_DO_JUMP, param1=0, param2=-1)]
    plan = MissionPlan(items)
    seen = []
    for _ in range(5):
        idx, _ = plan.resolve()
        seen.append(idx)
        plan.current = idx + 1
    assert seen == [0] * 5
