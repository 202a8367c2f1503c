"""Input validation at the boundary (autopilot/mavlink/validate.py) over real UDP, and the guards
(guard.py): a value the vehicle cannot represent or fly is refused with the right code and a
STATUSTEXT naming the field and the limit; an exception in any handler, stream builder or
service poll is counted and logged once, and the vehicle keeps answering and flying."""

from __future__ import annotations

import logging
import math

import pytest
from support.mavlink_harness import GcsClient, M, Vehicle, hover

NAN = math.nan
RALLY, FENCE = M.MAV_MISSION_TYPE_RALLY, M.MAV_MISSION_TYPE_FENCE


def _wait_position(c) -> object:
    gp = c.recv("GLOBAL_POSITION_INT", 10)
    assert gp is not None, "no GLOBAL_POSITION_INT"
    return gp


def _denied(c, cmd, *params, needle: str) -> str:
    mark = c.mark()
    ack = c.command_long(cmd, *params)
    assert ack is not None and ack.result == M.MAV_RESULT_DENIED, ack
    text = c.recv_text(lambda t: needle in t, 3, since=mark)
    assert text is not None, f"no STATUSTEXT with {needle!r}"
    return text


def test_set_home_out_of_reach_is_denied_and_telemetry_lives(vehicle):
    """The red-team's DO_SET_HOME param7 = 1e7 was ACCEPTED and GLOBAL_POSITION_INT's
    relative_alt then overflowed int32 and killed the autopilot: now DENIED, said, streamed on."""
    v, c = vehicle
    gp = _wait_position(c)
    lat, lon = gp.lat * 1e-7, gp.lon * 1e-7
    t = _denied(c, M.MAV_CMD_DO_SET_HOME, 0, NAN, NAN, NAN, lat, lon, 1e7, needle="home altitude")
    assert "20000" in t  # the limit is named
    _denied(c, M.MAV_CMD_DO_SET_HOME, 0, NAN, NAN, NAN, 90.0, lon, 1e6, needle="home")
    t = _denied(c, M.MAV_CMD_DO_SET_HOME, 0, NAN, NAN, NAN, lat + 0.1, lon, 490.0, needle="MIS_DIST_MAX")
    assert "from the vehicle" in t
    _denied(c, M.MAV_CMD_DO_SET_HOME, 0, NAN, NAN, NAN, lat, lon, 490.0 + 500.0, needle="MIS_ALT_MAX")
    _denied(c, M.MAV_CMD_DO_SET_HOME, 7, needle="param1")
    ack = c.command_int(M.MAV_CMD_DO_SET_HOME, M.MAV_FRAME_GLOBAL_INT, 0, x=int(91e7), y=gp.lon, z=490.0)
    assert ack.result == M.MAV_RESULT_DENIED
    # inside MIS_DIST_MAX but outside an inclusion circle of 50 m round the vehicle
    fence = M.MAVLink_mission_item_int_message(1, 1, 0, M.MAV_FRAME_GLOBAL_INT,
                                               M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 0, 1, 50.0, 0, 0, 0,
                                               gp.lat, gp.lon, 0.0, FENCE)
    assert _upload_one(c, fence, FENCE).type == M.MAV_MISSION_ACCEPTED
    _denied(c, M.MAV_CMD_DO_SET_HOME, 0, NAN, NAN, NAN, lat + 0.002, lon, 489.0, needle="geofence")
    # a home the vehicle can reach is still taken
    ack = c.command_long(M.MAV_CMD_DO_SET_HOME, 0, NAN, NAN, NAN, lat, lon, 489.0)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    n = len(c.collect("GLOBAL_POSITION_INT", 1.0))
    assert n >= 3 and v.error is None and v._thread.is_alive()
    assert v.services.errors() == {}


def test_commands_beyond_the_limits_are_denied(vehicle):
    v, c = vehicle
    _denied(c, M.MAV_CMD_DO_CHANGE_SPEED, 1, 1e30, needle="speed (param2)")
    _denied(c, M.MAV_CMD_DO_ORBIT, 1e30, needle="radius (param1)")
    _denied(c, M.MAV_CMD_DO_ORBIT, 5.0, 1e3, needle="DO_ORBIT: speed (param2)")
    _denied(c, M.MAV_CMD_DO_ORBIT, 5.0, 1.0, NAN, 1e30, needle="angle (param4)")
    _denied(c, M.MAV_CMD_DO_ORBIT, 5.0, 1.0, NAN, NAN, 47.0, 8.5, 1e9, needle="orbit altitude")
    _denied(c, M.MAV_CMD_DO_REPOSITION, -1, 0, 0, 1e3, NAN, NAN, NAN, needle="yaw (param4)")
    _denied(c, M.MAV_CMD_DO_REPOSITION, -1, 0, 0, NAN, 47.0, 8.5, 1e9, needle="altitude (param7")
    _denied(c, M.MAV_CMD_DO_REPOSITION, -1, 0, 0, NAN, 95.0, 8.5, 490.0, needle="latitude")
    assert v.services.errors() == {}


def test_offboard_setpoints_beyond_the_limits_are_refused(vehicle):
    v, c = vehicle
    ofb = v.services.offboard
    pos_only = 0b1101_1111_1000  # position given, the rest ignored (bit 9, force, clear)
    vel_only = 0b1101_1100_0111
    cases = ((pos_only, (5000.0, 0.0, -2.0), (0.0, 0.0, 0.0), "MIS_DIST_MAX"),
             (pos_only, (0.0, 0.0, -1000.0), (0.0, 0.0, 0.0), "MIS_ALT_MAX"),
             (vel_only, (0.0, 0.0, 0.0), (1e30, 0.0, 0.0), "velocity x"))
    for mask, pos, vel, needle in cases:
        r0 = ofb.refused
        ofb._last_warn = -math.inf  # each refusal said (the 5 s rate limit is tested elsewhere)
        mark = c.mark()
        c.send(M.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, M.MAV_FRAME_LOCAL_NED, mask, *pos, *vel, 0.0, 0.0, 0.0, 0.0, 0.0))
        assert c.recv_text(lambda t, n=needle: n in t, 3, since=mark) is not None, needle
        assert ofb.refused == r0 + 1
    ofb._last_warn = -math.inf  # before the send: the compiled vehicle answers at once
    c.send(M.MAVLink_set_position_target_global_int_message(
        0, 1, 1, M.MAV_FRAME_GLOBAL_INT, pos_only, int(47.3977e7), int(8.5456e7), 1e9,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    assert c.recv_text(lambda t: "altitude AMSL" in t, 3) is not None
    assert ofb.accepted == 0 and v.services.errors() == {}


def _legacy_item(seq, frame, cmd, x, y, z, mt):
    return M.MAVLink_mission_item_message(1, 1, seq, frame, cmd, 0, 1, 0, 0, 0, 0, x, y, z, mt)


def _upload_one(c, item, mt):
    """A one-item upload answered with `item` whatever the request type; the final ack."""
    c.send(M.MAVLink_mission_count_message(1, 1, 1, mt))
    req = c.recv(("MISSION_REQUEST_INT", "MISSION_REQUEST"), 3, cond=lambda m: m.mission_type == mt)
    assert req is not None and req.seq == 0
    c.send(item)
    return c.recv("MISSION_ACK", 3, cond=lambda m: m.mission_type == mt)


@pytest.mark.parametrize("mt, frame, cmd", [
    (RALLY, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_RALLY_POINT),
    (FENCE, M.MAV_FRAME_GLOBAL, M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION),
    (M.MAV_MISSION_TYPE_MISSION, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED),
])
def test_legacy_item_x_1e30_refused_and_the_plan_still_downloads(vehicle, mt, frame, cmd):
    """A legacy MISSION_ITEM x = 1e30 was saved and the list could no longer be served as
    MISSION_ITEM_INT: now INVALID_PARAM5_X with the reason; the old list stays downloadable."""
    v, c = vehicle
    mark = c.mark()
    ack = _upload_one(c, _legacy_item(0, frame, cmd, 1e30, 8.5, 5.0, mt), mt)
    assert ack is not None and ack.type == M.MAV_MISSION_INVALID_PARAM5_X
    assert c.recv_text(lambda t: "refused" in t and "x (" in t, 3, since=mark) is not None
    ack = _upload_one(c, _legacy_item(0, frame, cmd, 3.0, 1e30, 5.0, mt), mt)
    assert ack.type == M.MAV_MISSION_INVALID_PARAM6_Y
    ack = _upload_one(c, _legacy_item(0, frame, cmd, 3.0, 8.0, 1e30, mt), mt)
    assert ack.type == M.MAV_MISSION_INVALID_PARAM7
    assert v.services.missions.store.lists[mt] == []
    # download of the (empty) list works; nothing raised
    c.send(M.MAVLink_mission_request_list_message(1, 1, mt))
    assert c.recv("MISSION_COUNT", 3, cond=lambda m: m.mission_type == mt).count == 0
    assert v.services.errors() == {}


def test_an_item_stored_before_validation_is_still_served(vehicle):
    """Defence in depth (fit.py): an item already on file with x = 1e30 (saved by an older
    version) is served clamped instead of raising in the encoder, and counted."""
    from autopilot.commander.mission import MissionItem

    v, c = vehicle
    bad = MissionItem(seq=0, frame=M.MAV_FRAME_MISSION, command=M.MAV_CMD_NAV_RALLY_POINT, current=0,
                      autocontinue=1, param1=0.0, param2=0.0, param3=0.0, param4=0.0, x=1e30, y=0.0,
                      z=5.0, mission_type=RALLY)
    with v.lock:
        v.services.missions.store.lists[RALLY] = [bad]
    c.send(M.MAVLink_mission_request_int_message(1, 1, 0, RALLY))
    it = c.recv("MISSION_ITEM_INT", 3)
    assert it is not None and it.x == 2**31 - 1
    assert v.services.telemetry.fit.stats.by_message["MISSION_ITEM_INT"] >= 1


def test_a_saved_list_with_an_unservable_item_is_not_restored(tmp_path):
    """A missions file written before the checks, with a rally point at x = 1e30: the list is
    dropped at start with a STATUSTEXT (the rest loads), not served clamped."""
    from autopilot.commander.mission import MissionItem
    from autopilot.mavlink.missions import MissionStore
    from autopilot.mavlink.storage import BackgroundWriter

    mf = tmp_path / "missions.json"
    w = BackgroundWriter()
    store = MissionStore(mf, w)
    good = MissionItem(seq=0, frame=M.MAV_FRAME_GLOBAL_INT, command=M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
                       param1=50.0, x=473977420, y=85455940, z=0.0, mission_type=FENCE)
    bad = MissionItem(seq=0, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT, command=M.MAV_CMD_NAV_RALLY_POINT,
                      x=1e30, y=85455940, z=5.0, mission_type=RALLY)
    store.set(FENCE, [good])
    store.set(RALLY, [bad])
    w.close()
    v = Vehicle(tmp_path, [None], mission_file=mf)
    try:
        lists = v.services.missions.store.lists
        assert lists[RALLY] == [] and len(lists[FENCE]) == 1
        assert v.services.missions.store.problem is None
    finally:
        v.stop()


def _one_of_each(name: str):
    """A valid frame of message `name` aimed at the vehicle (zeros; targets 1/1)."""
    cls = next(c for c in M.mavlink_map.values() if c.msgname == name)
    args = []
    for f, t in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        n = cls.array_lengths[cls.ordered_fieldnames.index(f)]
        v: object = 1 if f in ("target_system", "target_component") else (b"" if t == "char" else 0)
        if f == "type" and name == "HEARTBEAT":
            v = M.MAV_TYPE_GCS
        args.append([0] * n if n and t != "char" else v)
    return cls(*args)


@pytest.mark.slow
def test_every_handler_builder_and_poll_that_raises_is_counted_and_the_vehicle_flies(tmp_path, caplog, monkeypatch):
    """Each service's handler, each stream builder and each service poll is made to raise in
    turn while the vehicle hovers: each failure is counted under its name and logged once, the
    vehicle answers a COMMAND_LONG after each, and the hover holds."""
    caplog.set_level(logging.ERROR)
    ctl = GcsClient()
    v = Vehicle(tmp_path, [ctl.addr]).start()
    ctl.vehicle = ("127.0.0.1", v.ports[0])
    try:
        home = hover(v, ctl)
        svc = v.services

        def boom(*_a, **_k):
            raise RuntimeError("injected")

        # 1. every message handler, each hit twice (logged once, counted twice)
        in_dialect = {c.msgname for c in M.mavlink_map.values()}
        names = [n for n in sorted(svc.handlers) if n in in_dialect]  # not: other dialects' names
        assert len(names) >= 25
        for name in names:
            with monkeypatch.context() as mp:
                mp.setitem(svc.handlers, name, boom)
                for _ in range(2):
                    ctl.send(_one_of_each(name))
                ctl.heartbeat()
                assert ctl.recv("HEARTBEAT", 3) is not None
                if name not in ("COMMAND_LONG",):
                    ack = ctl.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
                    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, name
                for _ in range(50):
                    if svc.handler_failures.counts.get(name, 0) >= 2:
                        break
                    ctl.collect("HEARTBEAT", 0.05)
            assert svc.handler_failures.counts.get(name, 0) >= 2, name
        # 2. every stream builder
        for msgid in list(svc.telemetry._builders):
            with monkeypatch.context() as mp:
                mp.setitem(svc.telemetry._builders, msgid, boom)
                ctl.command_long(M.MAV_CMD_REQUEST_MESSAGE, msgid)
            cls = M.mavlink_map.get(msgid)
            assert svc.telemetry.errors.counts.get(cls.msgname if cls else f"message {msgid}"), msgid
        # 3. every service's poll
        for name, obj in (("identity", svc.identity), ("missions", svc.missions), ("params", svc.params),
                          ("ftp", svc.ftp), ("logs", svc.logs), ("statustext", svc.text),
                          ("telemetry", svc.telemetry)):
            with monkeypatch.context() as mp:
                mp.setattr(obj, "poll", boom)
                ctl.collect("HEARTBEAT", 0.3)
            assert svc.poll_failures.counts.get(name, 0) >= 1, name
        # after all of it: alive, answering, streaming the counters, hovering where it was
        assert v._thread.is_alive() and v.error is None, v.error
        ack = ctl.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        nv = ctl.recv("NAMED_VALUE_FLOAT", 5, cond=lambda m: m.name == "MAV_ERR" and m.value > 0)
        assert nv is not None
        assert nv.value >= len(names) * 2
        assert svc.stats.errors_caught == sum(svc.errors().values()) >= nv.value
        assert math.dist(v.sim.pos, home) < 0.5 and v.parts.core.armed
        errors = svc.errors()
        assert all(k.split(" ", 1)[0] in ("handler", "stream", "command", "service") for k in errors)
        # logged once per name: one record with a traceback per name, not one per failure
        traced = [r for r in caplog.records if r.exc_info]
        assert len(traced) == len(errors), (len(traced), len(errors))
    finally:
        ctl.close()
        v.stop()
