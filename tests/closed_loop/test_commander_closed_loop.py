"""Closed loop, one process: the simulator core (1 kHz physics) and the autopilot core (500 Hz:
commander → guidance → FTDO controller → mixer) exchanging the real simulator-link datagrams,
the vehicle starting on the ground. These are issue 5's "What must show" flights."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink
from support.flight import Flight, rel_item

from autopilot.commander import FlightMode, LandedState, MissionItem

M = mavlink


def test_takeoff_to_2m_overshoot_below_10cm():
    f = Flight()
    f.take_off(2.0)
    i0 = len(f.rows)
    f.run(5.0)
    zs = [r[1][2] for r in f.rows]
    assert max(zs) - 2.0 <= 0.10
    assert abs(f.rows[-1][1][2] - 2.0) < 0.03
    hold = [r[1][2] for r in f.rows[i0:]]
    assert max(abs(z - 2.0) for z in hold) < 0.05
    assert "Lift-off" in f.events and "Take-off complete" in f.events
    # motors spooled up before the wheels left the ground
    lift = next(i for i, r in enumerate(f.rows) if r[1][2] > 0.01)
    assert f.rows[lift][0] >= 1.0 + 0.2


@pytest.mark.slow
def test_goto_10m_within_limits_and_close_to_reference():
    f = Flight()
    f.take_off(2.0)
    f.run(1.0)
    i0 = len(f.rows)
    assert f.cmdr.goto_local(10.0, 0.0, 2.0).accepted
    f.run(18.0)
    seg = f.rows[i0:]
    p = f.cmdr.params
    assert max(math.hypot(r[3][0], r[3][1]) for r in seg) <= p.get("MPC_XY_CRUISE") + 1e-9
    assert max(math.hypot(r[4][0], r[4][1]) for r in seg) <= p.get("MPC_ACC_HOR") + 1e-9
    assert max(abs(r[3][2]) for r in seg) <= p.get("MPC_Z_VEL_MAX_UP") + 1e-9
    err = max(math.dist(r[1], r[2]) for r in seg)
    assert err <= 0.2
    assert math.dist(f.rows[-1][1], (10.0, 0.0, 2.0)) < 0.05


@pytest.mark.slow
def test_square_mission_with_jump_lands_and_disarms():
    f = Flight()
    items = [
        MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_TAKEOFF, z=2.0),
        rel_item(1, 3, 0, 2.0, param1=1.0),
        rel_item(2, 3, 3, 2.0, param1=1.0),
        rel_item(3, 0, 3, 2.0, param1=0.5),
        rel_item(4, 0, 0, 2.0, param1=0.5),
        MissionItem(5, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_JUMP, param1=1, param2=1),
        MissionItem(6, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_LAND, x=0, y=0, z=0.0),
    ]
    assert f.cmdr.set_mission(items) == (M.MAV_MISSION_ACCEPTED, "")
    f.run(0.2)
    assert f.cmdr.start_mission().accepted
    assert f.cmdr.arm().accepted
    f.until(lambda: not f.cmdr.armed, 150.0)
    assert f.reached == [0, 1, 2, 3, 4, 1, 2, 3, 4, 6]
    assert "Landed" in f.events and any(e.startswith("Disarmed") for e in f.events)
    assert f.sim.landed and math.hypot(*f.sim.pos[:2]) < 0.3
    # holds: the vehicle stayed at waypoint 1 for its hold time (1 s) at least once
    at_wp1 = [r[0] for r in f.rows if math.dist(r[1], (3.0, 0.0, 2.0)) < 0.1]
    assert at_wp1 and max(at_wp1) - min(at_wp1) > 1.0


@pytest.mark.slow
def test_return_from_20m_away():
    f = Flight()
    f.take_off(2.0)
    f.cmdr.goto_local(20.0, 0.0, 2.0)
    f.until(lambda: math.dist(f.sim.pos, (20.0, 0.0, 2.0)) < 0.05, 40.0)
    assert f.cmdr.return_to_launch().accepted
    i0 = len(f.rows)
    f.until(lambda: not f.cmdr.armed, 90.0)
    seg = f.rows[i0:]
    z_ret = f.cmdr.params.get("RTL_RETURN_ALT")
    assert max(r[1][2] for r in seg) == pytest.approx(z_ret, abs=0.1)  # climbed first
    far = [r for r in seg if r[1][0] > 15.0]
    assert far and far[-1][1][2] > z_ret - 0.2  # left at return altitude
    assert LandedState.LANDING in {r[6] for r in seg}
    assert f.sim.landed and math.hypot(*f.sim.pos[:2]) < 0.3


@pytest.mark.slow
def test_offboard_circle_then_stale_to_hold():
    f = Flight()
    f.take_off(2.0)
    R, w = 1.5, 0.6
    f.cmdr.goto_local(R, 0.0, 2.0)
    f.run(8.0)
    t0 = f.t
    errs: list[float] = []
    state = {"next": 0.0, "on": True}

    def circle(t):
        a = w * (t - t0)
        return ((R * math.cos(a), R * math.sin(a), 2.0),
                (-R * w * math.sin(a), R * w * math.cos(a), 0.0),
                (-R * w * w * math.cos(a), -R * w * w * math.sin(a), 0.0))

    def stream(fl: Flight) -> None:
        if state["on"] and fl.t >= state["next"]:  # 20 Hz, like MAVSDK
            p, v, a = circle(fl.t)
            assert fl.cmdr.offboard_setpoint(fl.t, pos=p, vel=v, acc=a, yaw=0.0).accepted
            state["next"] = fl.t + 0.05
        if fl.t - t0 > 12.0 and fl.cmdr.mode is FlightMode.OFFBOARD:
            errs.append(math.dist(fl.sim.pos, circle(fl.t)[0]))

    f.run(0.06, stream)
    assert f.cmdr.set_mode(FlightMode.OFFBOARD).accepted
    f.run(2.0 * math.pi / w + 12.0, stream)  # converge from rest, then one full lap
    rms = math.sqrt(sum(e * e for e in errs) / len(errs))
    assert rms <= 0.05
    state["on"] = False
    t_stop = f.t
    f.run(2.0, stream)
    assert f.cmdr.mode is FlightMode.HOLD
    assert any("Offboard setpoints lost" in e for e in f.events)
    switch = next(r[0] for r in f.rows if r[0] > t_stop and r[5] is FlightMode.HOLD)
    assert switch - t_stop == pytest.approx(f.cmdr.params.get("COM_OF_LOSS_T"), abs=0.06)
    p0 = f.sim.pos
    f.run(3.0)
    assert math.dist(f.sim.pos, p0) < 0.5 and abs(f.sim.pos[2] - 2.0) < 0.1  # holding


def test_unsupported_item_rejected_at_upload_on_the_ground():
    f = Flight()
    f.run(0.2)
    items = [
        MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_TAKEOFF, z=2.0),
        MissionItem(1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_SPLINE_WAYPOINT, z=2.0),
    ]
    code, reason = f.cmdr.set_mission(items)
    assert code == M.MAV_MISSION_UNSUPPORTED and "SPLINE_WAYPOINT" in reason
    assert not f.cmdr.start_mission().accepted  # nothing was accepted


def test_arming_refusals_in_the_loop():
    # falling, tilted, and without a geodetic origin: the loop's measurement shows all three
    f = Flight({"initial": {"pos": [0.0, 0.0, 3.0], "euler": [0.4, 0.0, 0.0]}})
    f.cmdr.set_origin(None)
    f.run(0.3)
    r = f.cmdr.arm()
    assert not r.accepted and r.mav_result == M.MAV_RESULT_DENIED
    for needle in ("not landed", "vehicle not level", "no home"):
        assert needle in r.reason
    assert not f.cmdr.armed and not f.ap.armed
    f.run(0.1)
    assert not f.ap.armed  # motors stay off
