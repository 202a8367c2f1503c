"""MAVLink 2 signing over real UDP: SETUP_SIGNING turns it on; then an unsigned arm is refused
(DENIED, counted), a signed arm is accepted, a replayed signed packet and a packet signed with
another key are refused, read-only requests still work unsigned, unsigned heartbeats no longer
hold off the GCS-loss failsafe; the key survives a restart; --signing-key files."""

from __future__ import annotations

import hashlib
import json

import pytest
from support.mavlink_harness import GcsClient, M, Vehicle

from autopilot.mavlink.signing import (
    Auth,
    SigningError,
    SigningState,
    load_key_file,
    now_timestamp,
    sign_client,
)

KEY = hashlib.sha256(b"coaxpilot test key").digest()
ARM = M.MAV_CMD_COMPONENT_ARM_DISARM


def start(tmp_path, **kw):
    c = GcsClient()
    # the test link is the operator's trusted link: its unsigned SETUP_SIGNING sets the first key
    v = Vehicle(tmp_path, [c.addr], signing_file=tmp_path / "signing.json",
                signing_trusted=("gcs0",), **kw).start()
    c.vehicle = ("127.0.0.1", v.ports[0])
    assert c.recv("HEARTBEAT", 5) is not None
    return v, c


def setup_signing(c: GcsClient, key: bytes) -> None:
    c.send(M.MAVLink_setup_signing_message(1, 1, key, now_timestamp()))


def test_unsigned_refused_signed_accepted_replay_refused(tmp_path):
    v, c = start(tmp_path)
    try:
        with v.lock:
            v.parts.registry.set("COM_DISARM_PRFLT", -1.0)
        c.heartbeat()
        setup_signing(c, KEY)
        assert c.recv_text(lambda t: "signing on" in t, 3) is not None
        st = v.services.signing
        assert st.enabled and (tmp_path / "signing.json").exists()
        # the vehicle now signs what it sends
        hb = c.recv("HEARTBEAT", 3)
        assert hb.get_msgbuf()[2] & M.MAVLINK_IFLAG_SIGNED

        # unsigned arm: DENIED, counted, still disarmed
        ack = c.command_long(ARM, 1, timeout=2)
        assert ack is not None and ack.result == M.MAV_RESULT_DENIED
        assert st.stats.refused >= 1 and not v.parts.core.armed
        # unsigned state changes of every kind are refused
        refused0 = st.stats.refused
        c.send(M.MAVLink_param_set_message(1, 1, b"COM_DISARM_PRFLT", 5.0, M.MAV_PARAM_TYPE_REAL32))
        echo = c.recv("PARAM_VALUE", 2, cond=lambda m: m.param_id == "COM_DISARM_PRFLT")
        assert echo is not None and echo.param_value == -1.0
        c.send(M.MAVLink_mission_count_message(1, 1, 3, 0))
        assert c.recv("MISSION_ACK", 2).type == M.MAV_MISSION_DENIED
        c.send(M.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b110111111000, 1, 1, -2, 0, 0, 0, 0, 0, 0, 0, 0))
        c.collect("HEARTBEAT", 0.3)
        assert st.stats.refused >= refused0 + 3
        assert v.parts.registry.get("COM_DISARM_PRFLT") == -1.0
        # read-only requests still work unsigned
        c.send(M.MAVLink_param_request_read_message(1, 1, b"COM_DISARM_PRFLT", -1))
        assert c.recv("PARAM_VALUE", 2) is not None
        c.send(M.MAVLink_mission_request_list_message(1, 1, 0))
        assert c.recv("MISSION_COUNT", 2) is not None

        # signed arm: accepted; capture the exact bytes for the replay
        sign_client(c.mav, KEY, link_id=3)
        c.heartbeat()
        arm_pkt = c.pack(M.MAVLink_command_long_message(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0))
        c.send_raw(arm_pkt)
        ack = c.recv("COMMAND_ACK", 3, cond=lambda m: m.command == ARM)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        c.collect("HEARTBEAT", 0.3)
        assert v.parts.core.armed
        ack = c.command_long(ARM, 0, 21196, timeout=3)  # signed force-disarm
        assert ack.result == M.MAV_RESULT_ACCEPTED
        c.collect("HEARTBEAT", 0.3)
        assert not v.parts.core.armed
        # the replay: same bytes again, valid signature but an old timestamp
        replayed0 = st.stats.replayed
        c.send_raw(arm_pkt)
        assert c.recv("COMMAND_ACK", 1.0, cond=lambda m: m.command == ARM) is None
        assert st.stats.replayed == replayed0 + 1 and not v.parts.core.armed
        # a replay from another address (a new stream for the peer table) is refused as well
        other = GcsClient()
        other.vehicle = c.vehicle
        other.send_raw(arm_pkt)
        other.collect("HEARTBEAT", 0.5)
        assert st.stats.replayed == replayed0 + 2 and not v.parts.core.armed
        # signed with another key: a bad signature, refused
        sign_client(other.mav, hashlib.sha256(b"wrong").digest())
        other.send(M.MAVLink_command_long_message(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0))
        other.collect("HEARTBEAT", 0.5)
        other.close()
        assert st.stats.bad_signature >= 1 and not v.parts.core.armed
    finally:
        c.close()
        v.stop()


def test_key_survives_restart_and_only_signed_setup_changes_it(tmp_path):
    v, c = start(tmp_path)
    try:
        setup_signing(c, KEY)
        assert c.recv_text(lambda t: "signing on" in t, 3) is not None
    finally:
        c.close()
        v.stop()
    stored = json.loads((tmp_path / "signing.json").read_text())
    assert stored["data"]["streams"] == []  # nobody signed anything yet
    assert stored["data"]["key"] == KEY.hex() and stored["data"]["timestamp"] > 0

    v, c = start(tmp_path)
    try:
        st = v.services.signing
        assert st.enabled and st.key == KEY
        assert c.command_long(ARM, 1, timeout=2).result == M.MAV_RESULT_DENIED
        # an unsigned SETUP_SIGNING cannot replace (or remove) the key
        setup_signing(c, bytes(32))
        c.collect("HEARTBEAT", 0.5)
        assert st.key == KEY
        # a signed one can: all-zero key turns signing off
        sign_client(c.mav, KEY)
        c.heartbeat()
        setup_signing(c, bytes(32))
        assert c.recv_text(lambda t: "signing off" in t, 3) is not None
        assert not st.enabled
    finally:
        c.close()
        v.stop()


def test_unsigned_heartbeat_does_not_feed_gcs_loss_failsafe(tmp_path):
    v, c = start(tmp_path, signing_key=KEY)
    try:
        seen: list[float] = []
        v.services._gcs_heartbeat = seen.append
        c.heartbeat()
        c.collect("HEARTBEAT", 0.3)
        assert seen == []
        sign_client(c.mav, KEY)
        c.heartbeat()
        c.collect("HEARTBEAT", 0.3)
        assert len(seen) >= 1  # heard (the services then count it as heard while it is fresh)
    finally:
        c.close()
        v.stop()


def test_key_files_and_state_verify(tmp_path):
    hexfile = tmp_path / "k.hex"
    hexfile.write_text(KEY.hex() + "\n")
    assert load_key_file(hexfile) == KEY
    phrase = tmp_path / "k.txt"
    phrase.write_text("correct horse\n")
    assert load_key_file(phrase) == hashlib.sha256(b"correct horse").digest()
    (tmp_path / "empty").write_text("  \n")
    with pytest.raises(SigningError, match="empty"):
        load_key_file(tmp_path / "empty")
    with pytest.raises(SigningError, match="missing"):
        load_key_file(tmp_path / "missing")
    # verify(): forged frames never move the replay table (one forged far-future timestamp
    # must not lock out the real ground station)
    st = SigningState(None, KEY)
    mav = M.MAVLink(None, 255, 190)
    sign_client(mav, KEY)
    pkt = M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav)
    forged = bytearray(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav))
    forged[-12:-6] = (2**47).to_bytes(6, "little")  # far future, signature now wrong
    assert st.verify(forged) == Auth.BAD_SIGNATURE
    assert st.verify(pkt) == Auth.SIGNED
    assert st.verify(pkt) == Auth.REPLAY
    with pytest.raises(SigningError, match="32 bytes"):
        st.set_key(b"short")
    # a damaged stored key file: moved aside, one message, signing off (the default)
    bad = tmp_path / "signing-bad.json"
    bad.write_text('{"coaxpilot_state": 1, "sha256": "00", "data": {"key": "ab"')
    st2 = SigningState(bad)
    assert not st2.enabled and st2.problem and "moved to" in st2.problem
    assert not bad.exists() and list(tmp_path.glob("signing-bad.json.corrupt-*"))


def test_autopilot_cli_rejects_unreadable_key_file(tmp_path, capsys):
    from autopilot.app import main

    assert main(["--no-logs", "--state-dir", str(tmp_path), "--signing-key",
                 str(tmp_path / "nope.key"), "--instance", "37"]) == 2
    err = capsys.readouterr().err
    assert "--signing-key" in err and "nope.key" in err and "cannot read" in err


def test_packet_heard_before_a_restart_cannot_be_replayed_after_it(tmp_path):
    v, c = start(tmp_path, signing_key=KEY)
    try:
        with v.lock:
            v.parts.registry.set("COM_DISARM_PRFLT", -1.0)
        sign_client(c.mav, KEY)
        c.heartbeat()
        pkt = c.pack(M.MAVLink_command_long_message(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0))
        c.send_raw(pkt)
        assert c.recv("COMMAND_ACK", 3, cond=lambda m: m.command == ARM).result == M.MAV_RESULT_ACCEPTED
    finally:
        c.close()
        v.stop()  # a clean stop stores the replay table
    v, c = start(tmp_path)
    try:
        assert v.services.signing.enabled and v.services.signing.streams
        c.send_raw(pkt)
        assert c.recv("COMMAND_ACK", 1.0, cond=lambda m: m.command == ARM) is None
        assert v.services.signing.stats.replayed == 1 and not v.parts.core.armed
    finally:
        c.close()
        v.stop()


DAY = 86400 * 100_000  # one day in signing-timestamp units (10 µs)


def _signed(key: bytes, ts: int, sysid: int = 255, compid: int = 190, link_id: int = 0) -> bytes:
    mav = M.MAVLink(None, sysid, compid)
    sign_client(mav, key, link_id)
    mav.signing.timestamp = ts
    return M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav)


def test_a_key_holder_a_day_ahead_is_refused_and_moves_no_floor(tmp_path):
    st = SigningState(tmp_path / "s.json", KEY)
    floor = st.timestamp
    # the same stream an honest ground station uses (255/190 link 0), a day ahead
    assert st.verify(_signed(KEY, now_timestamp() + DAY)) == Auth.FUTURE
    assert st.stats.future == 1 and not st.streams and st.timestamp < floor + 60 * 100_000
    # honest streams, new and old, are still accepted
    assert st.verify(_signed(KEY, now_timestamp())) == Auth.SIGNED
    assert st.verify(_signed(KEY, now_timestamp())) == Auth.SIGNED
    assert st.verify(_signed(KEY, now_timestamp(), compid=191)) == Auth.SIGNED
    # 50 s ahead is within the window (clocks differ a little): accepted
    assert st.verify(_signed(KEY, now_timestamp() + 50 * 100_000, compid=192)) == Auth.SIGNED
    # a SETUP_SIGNING's initial timestamp a day ahead counts only up to the window
    st.set_key(KEY, now_timestamp() + DAY)
    assert st.timestamp <= now_timestamp() + 60 * 100_000


def test_a_stored_timestamp_a_day_ahead_is_repaired_at_start(tmp_path):
    from autopilot.mavlink.storage import load_sealed, write_atomic

    path = tmp_path / "s.json"
    ahead = now_timestamp() + DAY
    write_atomic(path, {"key": KEY.hex(), "timestamp": ahead, "streams": [[0, 255, 190, ahead]]})
    st = SigningState(path)
    assert st.enabled and st.repaired and "ahead of the clock; repaired" in st.repaired
    assert st.timestamp <= now_timestamp() + 1 and st.streams[(0, 255, 190)] <= now_timestamp()
    assert st.verify(_signed(KEY, now_timestamp())) == Auth.SIGNED  # the honest stream goes on
    st.save()
    assert load_sealed(path)["timestamp"] < ahead  # and the repair is what is stored


def test_a_key_that_cannot_be_stored_is_not_taken(tmp_path, monkeypatch):
    import errno

    from autopilot.mavlink import signing

    st = SigningState(tmp_path / "s.json", KEY)

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(signing, "write_atomic", full)
    other = hashlib.sha256(b"other").digest()
    with pytest.raises(OSError):
        st.set_key(other)
    assert st.key == KEY  # the old key stays, in memory and on disk
    # a --signing-key that cannot be stored at start: used from memory, said once
    st2 = SigningState(tmp_path / "t.json", other)
    assert st2.key == other and st2.unsaved and "not stored" in st2.unsaved
