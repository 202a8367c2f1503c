"""A full disk answered as a failure (docs/safety.md#crash-safety), over real UDP: a PARAM_SET
whose save fails gets PARAM_VALUE with the old value and a STATUSTEXT; a mission, fence or
clear whose save fails gets MISSION_ACK MAV_MISSION_ERROR and a STATUSTEXT, and the plan in
force, the file and what a download returns are unchanged; a SETUP_SIGNING whose key cannot be
stored changes nothing. The disk is made full by the atomic writer raising ENOSPC, as the
kernel's write(2) does."""

from __future__ import annotations

import errno
import hashlib

import pytest
from support.mavlink_harness import GcsClient, M, Vehicle, connect
from test_mavlink_missions import _plan, _wp, download, upload

from autopilot.geo import GeoOrigin
from autopilot.mavlink import storage
from autopilot.mavlink.params import load_sealed_yaml
from autopilot.mavlink.signing import now_timestamp


class Disk:
    """storage's atomic writer, with a switch that makes every write fail as a full disk."""

    def __init__(self, monkeypatch) -> None:
        self.full = False
        self.refused = 0
        real = storage.write_text_atomic

        def write(path, text, mode=None):
            if self.full:
                self.refused += 1
                raise OSError(errno.ENOSPC, "No space left on device", str(path))
            real(path, text, mode)

        monkeypatch.setattr(storage, "write_text_atomic", write)


@pytest.fixture
def vehicle(tmp_path, monkeypatch):
    disk = Disk(monkeypatch)
    v, (c,) = connect(tmp_path)
    try:
        assert c.recv("HEARTBEAT", 5) is not None
        c.heartbeat()
        yield v, c, disk, tmp_path
    finally:
        c.close()
        v.stop()


def _param_set(c, name: str, value: float):
    mark = c.mark()
    c.send(M.MAVLink_param_set_message(1, 1, name.encode(), value, M.MAV_PARAM_TYPE_REAL32))
    return mark, c.recv("PARAM_VALUE", 3, cond=lambda m: m.param_id == name)


def test_param_set_whose_save_fails_is_answered_with_the_old_value(vehicle):
    v, c, disk, tmp = vehicle
    _, ok = _param_set(c, "MPC_XY_VEL_MAX", 4.0)
    assert ok.param_value == pytest.approx(4.0)
    assert load_sealed_yaml(tmp / "params.yaml")["MPC_XY_VEL_MAX"] == pytest.approx(4.0)
    disk.full = True
    mark, echo = _param_set(c, "MPC_XY_VEL_MAX", 6.0)
    assert echo is not None and echo.param_value == pytest.approx(4.0)  # the first answer: "no"
    text = c.recv_text(lambda t: "not saved" in t, 3, since=mark)
    assert text and "MPC_XY_VEL_MAX" in text and "No space left" in text
    assert v.parts.registry.get("MPC_XY_VEL_MAX") == pytest.approx(4.0)
    assert disk.refused >= 1 and v.services.params.save_failures == 1
    # the vehicle keeps answering; once there is room again a set is saved and answered
    disk.full = False
    _, ok = _param_set(c, "MPC_XY_VEL_MAX", 6.0)
    assert ok.param_value == pytest.approx(6.0)
    assert load_sealed_yaml(tmp / "params.yaml")["MPC_XY_VEL_MAX"] == pytest.approx(6.0)


def test_upload_whose_save_fails_is_answered_error_and_changes_nothing(vehicle):
    v, c, disk, tmp = vehicle
    origin = GeoOrigin(*v.home)
    plan = _plan(origin)
    assert upload(c, plan).type == M.MAV_MISSION_ACCEPTED
    on_disk = (tmp / "missions.json").read_text()
    disk.full = True
    mark = c.mark()
    ack = upload(c, plan[:2])
    assert ack.type == M.MAV_MISSION_ERROR and ack.mission_type == 0
    text = c.recv_text(lambda t: "not saved" in t, 3, since=mark)
    assert text and "No space left" in text
    assert len(v.parts.commander.mission) == 5 and len(download(c)) == 5
    assert (tmp / "missions.json").read_text() == on_disk
    # a fence and a clear likewise
    fence = [_wp(origin, i, n, e, 0.0, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, p1=4,
                 frame=M.MAV_FRAME_GLOBAL_INT, mt=1)
             for i, (n, e) in enumerate(((-50, -50), (50, -50), (50, 50), (-50, 50)))]
    assert upload(c, fence, mt=1).type == M.MAV_MISSION_ERROR
    assert download(c, 1) == [] and not v.parts.commander.fence.items
    c.send(M.MAVLink_mission_clear_all_message(1, 1, M.MAV_MISSION_TYPE_ALL))
    assert c.recv("MISSION_ACK", 3).type == M.MAV_MISSION_ERROR
    assert len(v.parts.commander.mission) == 5 and len(download(c)) == 5
    assert v.services.missions.save_failures == 3
    # room again: the same upload is stored and taken
    disk.full = False
    assert upload(c, plan[:2]).type == M.MAV_MISSION_ACCEPTED
    assert len(v.parts.commander.mission) == 2 and (tmp / "missions.json").read_text() != on_disk


def test_refused_plan_after_the_write_leaves_the_file_with_the_plan_in_force(vehicle):
    v, c, disk, tmp = vehicle
    origin = GeoOrigin(*v.home)
    assert upload(c, _plan(origin)).type == M.MAV_MISSION_ACCEPTED
    bad = [_wp(origin, 0, 0, 0, 2.0, M.MAV_CMD_NAV_TAKEOFF), _wp(origin, 1, 5000, 0, 2.0)]
    assert upload(c, bad).type == M.MAV_MISSION_DENIED  # too far: the commander refuses
    v.services._writer.flush()
    assert len(storage.load_sealed(tmp / "missions.json")["mission"]) == 5


def test_setup_signing_whose_key_cannot_be_stored_changes_nothing(tmp_path, monkeypatch):
    disk = Disk(monkeypatch)
    c = GcsClient()
    v = Vehicle(tmp_path, [c.addr], signing_file=tmp_path / "signing.json",
                signing_trusted=("gcs0",)).start()
    c.vehicle = ("127.0.0.1", v.ports[0])
    try:
        assert c.recv("HEARTBEAT", 5) is not None
        disk.full = True
        c.send(M.MAVLink_setup_signing_message(1, 1, hashlib.sha256(b"k").digest(), now_timestamp()))
        text = c.recv_text(lambda t: "not stored" in t, 3)
        assert text and "No space left" in text
        assert not v.services.signing.enabled and not (tmp_path / "signing.json").exists()
        ack = c.command_long(M.MAV_CMD_REQUEST_MESSAGE, 148, timeout=2)  # still answers unsigned
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
    finally:
        c.close()
        v.stop()
