"""The mission protocol over real UDP: upload/download (INT and legacy float), fence and rally,
clear, set current, refusals with the commander's code, retries and timeout, persistence, and a
mission flown to the end with MISSION_CURRENT / MISSION_ITEM_REACHED."""

from __future__ import annotations

import math

import pytest
from support.mavlink_harness import M, connect

from autopilot.geo import GeoOrigin
from autopilot.mavlink import missions as missions_mod

NAN = math.nan
REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def _wp(origin, seq, north, east, alt, cmd=M.MAV_CMD_NAV_WAYPOINT, p1=0.0, frame=REL, mt=0):
    lat, lon, _ = origin.to_global(north, -east, 0.0)
    return M.MAVLink_mission_item_int_message(
        1, 1, seq, frame, cmd, 0, 1, p1, 0.5, 0.0, NAN, int(round(lat * 1e7)), int(round(lon * 1e7)), alt, mt
    )


def _plan(origin):
    return [
        _wp(origin, 0, 0, 0, 2.0, M.MAV_CMD_NAV_TAKEOFF),
        _wp(origin, 1, 4, 0, 2.0),
        _wp(origin, 2, 4, 4, 2.0, p1=0.5),
        _wp(origin, 3, 0, 4, 2.5),
        _wp(origin, 4, 0, 0, 0.0, M.MAV_CMD_NAV_LAND),
    ]


def upload(c, items, mt=0, legacy=False):
    """The ground station's side of an upload: answer each request; return the final ack."""
    c.send(M.MAVLink_mission_count_message(1, 1, len(items), mt))
    while True:
        m = c.recv(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), 3)
        assert m is not None, "vehicle stopped asking"
        if m.get_type() == "MISSION_ACK":
            return m
        assert m.mission_type == mt
        it = items[m.seq]
        if legacy or m.get_type() == "MISSION_REQUEST":
            d = dict(zip(it.fieldnames, [getattr(it, f) for f in it.fieldnames], strict=True))
            if it.frame in (REL, M.MAV_FRAME_GLOBAL_INT):
                d["x"], d["y"] = it.x * 1e-7, it.y * 1e-7
            d["frame"] = {REL: M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_INT: M.MAV_FRAME_GLOBAL}.get(it.frame, it.frame)
            c.send(M.MAVLink_mission_item_message(**d))
        else:
            c.send(it)


def download(c, mt=0, legacy=False):
    c.send(M.MAVLink_mission_request_list_message(1, 1, mt))
    cnt = c.recv("MISSION_COUNT", 3, cond=lambda m: m.mission_type == mt)
    out = []
    for seq in range(cnt.count):
        req = M.MAVLink_mission_request_message if legacy else M.MAVLink_mission_request_int_message
        c.send(req(1, 1, seq, mt))
        kind = "MISSION_ITEM" if legacy else "MISSION_ITEM_INT"
        out.append(c.recv(kind, 3, cond=lambda m, s=seq: m.seq == s))
    c.send(M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_ACCEPTED, mt))
    return out


def test_upload_download_int_and_legacy(vehicle):
    v, c = vehicle
    origin = GeoOrigin(*v.home)
    plan = _plan(origin)
    ack = upload(c, plan)
    assert ack.type == M.MAV_MISSION_ACCEPTED and ack.mission_type == 0
    assert len(v.parts.commander.mission) == 5
    got = download(c)
    for a, b in zip(plan, got, strict=True):
        assert (a.seq, a.frame, a.command, a.x, a.y) == (b.seq, b.frame, b.command, b.x, b.y)
        assert a.z == pytest.approx(b.z) and a.param1 == pytest.approx(b.param1)
    assert got[0].current == 1 and not any(m.current for m in got[1:])
    # the same list as legacy float items (degrees)
    legacy = download(c, legacy=True)
    # float32 degrees: one ULP at 47° is 3.8e-6° (0.4 m), why MISSION_INT exists
    assert legacy[1].x == pytest.approx(plan[1].x * 1e-7, abs=4e-6)
    # a legacy peer uploads with MISSION_ITEM (float): accepted the same way
    ack = upload(c, plan[:3], legacy=True)
    assert ack.type == M.MAV_MISSION_ACCEPTED
    back = download(c)
    assert [m.x for m in back] == pytest.approx([m.x for m in plan[:3]], abs=40)  # degE7
    assert c.recv("MISSION_CURRENT", 3).total == 3


def test_fence_rally_clear_and_refusals(vehicle):
    v, c = vehicle
    origin = GeoOrigin(*v.home)
    fence = [
        _wp(origin, i, n, e, 0.0, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, p1=4, frame=M.MAV_FRAME_GLOBAL_INT, mt=1)
        for i, (n, e) in enumerate(((-50, -50), (50, -50), (50, 50), (-50, 50)))
    ]
    rally = [_wp(origin, 0, 10, 10, 5.0, M.MAV_CMD_NAV_RALLY_POINT, mt=2)]
    assert upload(c, fence, mt=1).type == M.MAV_MISSION_ACCEPTED
    assert upload(c, rally, mt=2).type == M.MAV_MISSION_ACCEPTED
    assert [m.x for m in download(c, 1)] == [m.x for m in fence]
    assert download(c, 2)[0].command == M.MAV_CMD_NAV_RALLY_POINT
    # a waypoint in a fence list is refused (UNSUPPORTED), the stored fence is kept
    bad = [_wp(origin, 0, 1, 1, 2.0, mt=1)]
    assert upload(c, bad, mt=1).type == M.MAV_MISSION_UNSUPPORTED
    assert len(download(c, 1)) == 4
    # a plan item the commander cannot fly is refused with its code; the old plan stays
    assert upload(c, _plan(origin)).type == M.MAV_MISSION_ACCEPTED
    far = [_wp(origin, 0, 0, 0, 2.0, M.MAV_CMD_NAV_TAKEOFF), _wp(origin, 1, 50000, 0, 2.0)]
    ack = upload(c, far)
    assert ack.type not in (M.MAV_MISSION_ACCEPTED,)
    assert c.recv_text(lambda t: "Mission" in t and "refused" in t, 2) is not None
    unsupported = [_wp(origin, 0, 0, 0, 2.0, M.MAV_CMD_DO_SET_SERVO)]
    assert upload(c, unsupported).type != M.MAV_MISSION_ACCEPTED
    assert len(download(c)) == 5
    # ±inf in a field: INVALID_PARAMn; NaN where "unset" is fine (param4 yaw above)
    inf_item = _wp(origin, 0, 0, 0, 2.0, M.MAV_CMD_NAV_TAKEOFF)
    inf_item.param2 = math.inf
    assert upload(c, [inf_item]).type == M.MAV_MISSION_INVALID_PARAM2
    # too many items
    c.send(M.MAVLink_mission_count_message(1, 1, 60000, 0))
    assert c.recv("MISSION_ACK", 2).type == M.MAV_MISSION_NO_SPACE
    # out-of-range download request
    c.send(M.MAVLink_mission_request_int_message(1, 1, 99, 0))
    assert c.recv("MISSION_ACK", 2).type == M.MAV_MISSION_INVALID_SEQUENCE
    # set current: jump, and a bad index is refused with a STATUSTEXT
    c.send(M.MAVLink_mission_set_current_message(1, 1, 2))
    assert c.recv("MISSION_CURRENT", 3, cond=lambda m: m.seq == 2) is not None
    c.send(M.MAVLink_mission_set_current_message(1, 1, 42))
    assert c.recv_text(lambda t: "42" in t, 2) is not None
    ack = c.command_long(M.MAV_CMD_DO_SET_MISSION_CURRENT, 1)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    # clear one type, then all
    c.send(M.MAVLink_mission_clear_all_message(1, 1, 2))
    assert c.recv("MISSION_ACK", 2).type == M.MAV_MISSION_ACCEPTED
    assert download(c, 2) == [] and len(download(c, 1)) == 4
    c.send(M.MAVLink_mission_clear_all_message(1, 1, M.MAV_MISSION_TYPE_ALL))
    assert c.recv("MISSION_ACK", 2).type == M.MAV_MISSION_ACCEPTED
    assert download(c, 0) == [] and download(c, 1) == [] and v.parts.commander.mission == []


def test_upload_retries_then_cancels(vehicle, monkeypatch):
    """An unanswered request is repeated (alternating with the legacy request after
    LEGACY_AFTER tries), and after RETRIES the upload is cancelled; the old plan is kept."""
    v, c = vehicle
    monkeypatch.setattr(missions_mod, "TIMEOUT_S", 0.15)
    monkeypatch.setattr(missions_mod, "RETRIES", 5)
    c.send(M.MAVLink_mission_count_message(1, 1, 3, 0))
    reqs = c.collect(("MISSION_REQUEST_INT", "MISSION_REQUEST"), 2.0)
    ack = next((m for m in c.received if m.get_type() == "MISSION_ACK"), None)
    assert len(reqs) == 1 + missions_mod.RETRIES
    assert all(m.seq == 0 for m in reqs)
    assert {m.get_type() for m in reqs} == {"MISSION_REQUEST_INT", "MISSION_REQUEST"}
    assert ack is not None and ack.type == M.MAV_MISSION_OPERATION_CANCELLED
    c.collect("STATUSTEXT", 0.3)
    assert any(m.get_type() == "STATUSTEXT" and "timed out" in m.text for m in c.received)
    # a second ground station cannot start an upload while one is in progress
    c.send(M.MAVLink_mission_count_message(1, 1, 3, 0))
    c.recv(("MISSION_REQUEST_INT",), 2)
    from support.mavlink_harness import GcsClient

    other = GcsClient(sysid=250)
    other.vehicle = c.vehicle
    other.send(M.MAVLink_mission_count_message(1, 1, 2, 0))
    assert other.recv("MISSION_ACK", 2).type == M.MAV_MISSION_DENIED
    other.close()
    # a ground station may cancel its own upload
    c.send(M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_OPERATION_CANCELLED, 0))
    c.collect("MISSION_ACK", 0.2)
    assert v.services.missions.upload is None


def test_accepted_mission_survives_restart(tmp_path):
    v, (c,) = connect(tmp_path)
    try:
        c.recv("HEARTBEAT", 3)
        origin = GeoOrigin(*v.home)
        assert upload(c, _plan(origin)).type == M.MAV_MISSION_ACCEPTED
        fence = [_wp(origin, 0, 0, 0, 30.0, M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, p1=100, frame=M.MAV_FRAME_GLOBAL_INT, mt=1)]
        assert upload(c, fence, mt=1).type == M.MAV_MISSION_ACCEPTED
    finally:
        c.close()
        v.stop()
    v2, (c2,) = connect(tmp_path)
    try:
        assert len(v2.parts.commander.mission) == 5  # handed to the commander at start
        assert len(download(c2, 0)) == 5
        assert download(c2, 1)[0].param1 == 100
    finally:
        c2.close()
        v2.stop()


@pytest.mark.slow
def test_mission_flown_to_the_end(vehicle):
    """MAVSDK's MissionRaw flow: upload, arm, DO_SET_MODE(4,4), progress, land, disarmed."""
    v, c = vehicle
    with v.lock:
        v.parts.registry.set("COM_DISARM_PRFLT", -1.0)
    origin = GeoOrigin(*v.home)
    assert upload(c, _plan(origin)).type == M.MAV_MISSION_ACCEPTED
    assert c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    assert c.command_long(M.MAV_CMD_DO_SET_MODE, 1, 4, 4).result == M.MAV_RESULT_ACCEPTED
    assert c.recv("HEARTBEAT", 3, cond=lambda m: m.custom_mode == 67371008) is not None
    reached = set()
    current = set()
    done = False
    for _ in range(4000):
        m = c.recv(("MISSION_ITEM_REACHED", "MISSION_CURRENT", "HEARTBEAT"), 60)
        assert m is not None
        if m.get_type() == "MISSION_ITEM_REACHED":
            reached.add(m.seq)
        elif m.get_type() == "MISSION_CURRENT":
            current.add(m.seq)
            assert m.total == 5
        elif not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED and reached:
            done = True
            break
    assert done, "did not land and disarm"
    assert {1, 2, 3} <= reached
    assert {1, 2, 3, 4} <= current
    lp = c.recv("LOCAL_POSITION_NED", 3)
    assert math.hypot(lp.x, lp.y) < 0.3 and abs(lp.z) < 0.2


def test_fence_uploaded_over_the_protocol_refuses_a_goto_outside(vehicle):
    """Issue 9: a fence uploaded through the mission protocol; a go-to outside it is refused
    when it is given (COMMAND_ACK DENIED), one inside is accepted."""
    v, c = vehicle
    origin = GeoOrigin(*v.home)
    fence = [
        _wp(origin, i, n, e, 0.0, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, p1=4,
            frame=M.MAV_FRAME_GLOBAL_INT, mt=1)
        for i, (n, e) in enumerate(((-20, -20), (20, -20), (20, 20), (-20, 20)))
    ]
    assert upload(c, fence, mt=1).type == M.MAV_MISSION_ACCEPTED
    c.heartbeat()
    assert c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    assert c.command_long(M.MAV_CMD_NAV_TAKEOFF, *([math.nan] * 6), 2.0).result == (
        M.MAV_RESULT_ACCEPTED)
    v.wait_sim(v.t + 8.0)

    def goto(north: float, east: float):
        lat, lon, _ = origin.ned_to_global(north, east, -2.0)
        c.heartbeat()
        return c.command_int(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                             -1.0, 0.0, 0.0, math.nan, int(round(lat * 1e7)),
                             int(round(lon * 1e7)), 2.0)

    mark = c.mark()
    assert goto(50.0, 0.0).result == M.MAV_RESULT_DENIED
    assert c.recv_text(lambda t: "fence" in t.lower(), 10, since=mark) is not None
    assert goto(5.0, 5.0).result == M.MAV_RESULT_ACCEPTED
