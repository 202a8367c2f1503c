"""The mission mode alone on a fake host (no `Commander`): items flown in order, reached
reported once, hold times, DO_CHANGE_SPEED on the way, a Land item's descent, a Return item."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as M
from support.mode_host import FakeHost, fly, hover_ref

from autopilot.commander.mission import MissionItem
from autopilot.commander.mission_mode import MissionMode
from autopilot.commander.mode_base import Liftoff, ModeTick, Phase
from autopilot.sensors import SensorInput

NED = M.MAV_FRAME_LOCAL_NED


def _wp(seq: int, n: float, e: float, alt: float, cmd: int = M.MAV_CMD_NAV_WAYPOINT, **kw) -> MissionItem:
    return MissionItem(seq, NED, cmd, x=n, y=e, z=-alt, **kw)


def _nan_item(seq: int, cmd: int) -> MissionItem:
    return MissionItem(seq, NED, cmd, x=math.nan, y=math.nan, z=math.nan)


def test_a_bad_mission_is_refused_whole_and_the_plan_kept():
    host = FakeHost()
    m = MissionMode(host)
    ok, result, reason = m.accept([_wp(0, 1.0, 0.0, 2.0), MissionItem(1, NED, 9999)])
    assert not ok and result != M.MAV_MISSION_ACCEPTED and reason and not m.plan.items
    assert host.events[-1].startswith("Mission rejected")


def test_a_mission_outside_the_fence_is_refused():
    host = FakeHost()
    host.fence_ceiling = 5.0
    ok, _, reason = MissionMode(host).accept([_wp(0, 1.0, 0.0, 8.0)])
    assert not ok and "geofence" in reason


def test_waypoints_are_flown_in_order_and_reached_once_then_it_holds():
    host = FakeHost()
    m = MissionMode(host)
    items = [_wp(0, 3.0, 0.0, 2.0, param1=0.5), MissionItem(1, NED, M.MAV_CMD_DO_CHANGE_SPEED, param1=1, param2=2.0),
             _wp(2, 3.0, -3.0, 2.5)]
    assert m.accept(items)[0]
    ref = hover_ref()
    m.next_item(0.0, ref)
    assert m.phase is Phase.GOTO and m.target == (3.0, 0.0, 2.0)
    t, ref, _ = fly(m, host, 0.0, 60.0, ref, until=lambda md: "Mission finished" in host.events)
    assert host.reached == [0, 2]
    assert host.speeds.xy == 2.0  # the DO_CHANGE_SPEED between them
    assert abs(ref.pos[0] - 3.0) < 1e-3 and abs(ref.pos[1] - 3.0) < 1e-3  # east −3 m: y = +3 (NWU)
    assert m.phase is Phase.LOITER


def test_a_land_item_descends_and_the_touchdown_finishes_the_mission():
    host = FakeHost()
    m = MissionMode(host)
    assert m.accept([_wp(0, 1.0, 0.0, 2.0), _nan_item(1, M.MAV_CMD_NAV_LAND)])[0]
    ref = hover_ref()
    m.next_item(0.0, ref)
    fly(m, host, 0.0, 30.0, ref, until=lambda md: md.landing)
    assert m.landing and host.landings == 1 and host.reached == [0]
    m.touched_down()
    assert m.plan.finished and host.reached == [0, 1] and host.events[-1] == "Mission finished"


def test_a_return_item_flies_the_return_task():
    host = FakeHost()
    m = MissionMode(host)
    assert m.accept([_wp(0, 4.0, 0.0, 2.0), _nan_item(1, M.MAV_CMD_NAV_RETURN_TO_LAUNCH)])[0]
    ref = hover_ref()
    m.next_item(0.0, ref)
    phases = set()
    fly(m, host, 0.0, 90.0, ref, until=lambda md: phases.add(md.phase) or md.landing)
    assert {Phase.RTL_CLIMB, Phase.RTL_CRUISE, Phase.RTL_DELAY} <= phases and m.landing


def test_lift_off_with_a_takeoff_item_reports_it_reached_and_flies_on():
    host = FakeHost()
    m = MissionMode(host)
    assert m.accept([MissionItem(0, NED, M.MAV_CMD_NAV_TAKEOFF, x=math.nan, y=math.nan, z=-3.0),
                     _wp(1, 2.0, 0.0, 3.0)])[0]
    assert m.liftoff_z() == 3.0
    ground = hover_ref(0.0)
    assert m.lifted_off(0.0, ground, 3.0) == Liftoff.CLIMB
    m.update(ModeTick(20.0, SensorInput(t=20.0), hover_ref(3.0), True))  # the lift-off climb ended
    assert host.reached == [0] and m.plan.current == 1 and m.target == (2.0, 0.0, 3.0)


def test_pause_and_resume_does_not_report_twice():
    host = FakeHost()
    m = MissionMode(host)
    assert m.accept([_wp(0, 1.0, 0.0, 2.0, param1=5.0), _wp(1, 2.0, 0.0, 2.0)])[0]
    ref = hover_ref()
    m.next_item(0.0, ref)
    t, ref, _ = fly(m, host, 0.0, 30.0, ref, until=lambda md: md.phase is Phase.HOLD)
    assert host.reached == [0]
    m.set_paused(True)
    assert m.prepare_start() is True and not m.paused
    m.next_item(t, ref, resume=True)
    fly(m, host, t, t + 30.0, ref, until=lambda md: md.phase is Phase.HOLD)
    assert host.reached == [0]  # the same item, not reported again
