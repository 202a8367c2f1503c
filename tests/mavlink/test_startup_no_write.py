"""Start-up needs no write (docs/safety.md#crash-safety): a second start on unchanged state
writes nothing, and a vehicle whose state directory cannot be written (a full disk; a path no
one can create, which holds for root too) starts, serves its component metadata from memory,
arms, takes off, answers a PARAM_SET as failed, and flies on."""

from __future__ import annotations

import errno
from pathlib import Path

import pytest
from support.ftp_client import FtpClient
from support.mavlink_harness import M, connect
from test_storage_failure import Disk, _param_set

from autopilot.mavlink.component_messages import MAVLINK_MSG_ID_COMPONENT_METADATA
from autopilot.mavlink.metadata import crc32_mavlink

ARM, TAKEOFF = M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_NAV_TAKEOFF


def _state(d: Path) -> dict:
    return dict(param_file=d / "params.yaml", mission_file=d / "missions.json",
                signing_file=d / "signing.json", metadata_dir=d / "metadata-1")


def _writes_fail(monkeypatch, under: Path) -> list[str]:
    """Every write the services could make below `under` fails as on a full disk (the state
    files through the atomic writer, the metadata files through Path.write_bytes); returns the
    metadata paths they tried."""
    tried: list[str] = []
    Disk(monkeypatch).full = True
    real = Path.write_bytes

    def write_bytes(self: Path, data) -> int:
        if self.is_relative_to(under):
            tried.append(str(self))
            raise OSError(errno.ENOSPC, "No space left on device", str(self))
        return real(self, data)

    monkeypatch.setattr(Path, "write_bytes", write_bytes)
    return tried


def _fly(v, c) -> None:
    c.heartbeat()
    with v.lock:
        v.parts.registry.set("COM_DISARM_PRFLT", -1.0)
    assert c.command_long(ARM, 1, timeout=5).result == M.MAV_RESULT_ACCEPTED
    assert c.command_long(TAKEOFF, 0, 0, 0, float("nan"), float("nan"), float("nan"), 2.0,
                          timeout=5).result == M.MAV_RESULT_ACCEPTED
    v.wait_sim(v.t + 8.0)
    assert v.parts.core.armed and v.sim.pos[2] > 1.5


def test_second_start_on_unchanged_state_writes_nothing(tmp_path, monkeypatch):
    v, (c,) = connect(tmp_path, **_state(tmp_path))
    try:
        assert c.recv("HEARTBEAT", 5) is not None
        assert v.services.metadata.written == 2
    finally:
        c.close()
        v.stop()
    before = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*") if p.is_file()}
    tried = _writes_fail(monkeypatch, tmp_path)
    v, (c,) = connect(tmp_path, **_state(tmp_path))
    try:
        assert c.recv("HEARTBEAT", 5) is not None
        assert v.services.metadata.written == 0 and v.services.metadata.problem is None
        assert tried == []
        _fly(v, c)
    finally:
        c.close()
        v.stop()
    assert {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*") if p.is_file()} == before


@pytest.mark.parametrize("how", ["full disk", "unwritable path"])
def test_unwritable_state_directory_starts_flies_and_answers(tmp_path, monkeypatch, how):
    if how == "full disk":
        state = tmp_path / "state"
        _writes_fail(monkeypatch, state)
    else:
        blocker = tmp_path / "not-a-directory"
        blocker.write_text("a file where the state directory's parent should be\n")
        state = blocker / "state"  # mkdir fails with ENOTDIR, for root too
    v, (c,) = connect(tmp_path, **_state(state))
    try:
        assert c.recv("HEARTBEAT", 5) is not None
        md = v.services.metadata
        assert md.problem and "served from memory" in md.problem and md.available
        # the metadata is still served (from the private directory), CRC as announced
        ack = c.command_long(M.MAV_CMD_REQUEST_MESSAGE, MAVLINK_MSG_ID_COMPONENT_METADATA)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        meta = c.recv("COMPONENT_METADATA", 3)
        assert crc32_mavlink(FtpClient(c).read("/metadata/general.json")) == meta.file_crc
        _fly(v, c)
        mark, echo = _param_set(c, "MPC_XY_VEL_MAX", 6.0)
        old = v.parts.registry.spec("MPC_XY_VEL_MAX").default
        assert echo.param_value == pytest.approx(old)
        assert c.recv_text(lambda t: "not saved" in t, 3, since=mark)
        v.wait_sim(v.t + 2.0)
        assert v.parts.core.armed and v.sim.pos[2] > 1.5  # still flying
    finally:
        c.close()
        v.stop()
    assert not [p for p in state.rglob("*") if p.is_file()] if state.is_dir() else True

