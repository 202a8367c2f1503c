"""Hostile load against a hovering `coax-sitl` in real time, from 127.0.0.1 (docs/safety.md,
"Hostile load"): each attack is flown for a few seconds after a floor of the same length in the
same run, and must leave the autopilot alive, the hover within 0.5 m and the ground station
served. Ticks missed are reported against the floor (this machine is shared, so only a
generous bound is asserted on them) and recorded for docs/safety.md's table
(tests/support/attack_record.py).

One SITL serves the attacks that leave the hover as it was (module fixture); the STATUSTEXT
attack ends in the GCS-loss failsafe and flies its own.
"""

from __future__ import annotations

import errno
import hashlib
import math
import os
import socket
import struct
import time

import pytest
from pymavlink.dialects.v20 import development as mavlink
from support.attack_record import record
from support.attack_sitl import Rig, Sender, Window
from support.sitl_support import pick_instance, wait_for

from autopilot.commander.modes import FlightMode, custom_mode
from autopilot.mavlink import ftp as ftp_mod
from autopilot.mavlink import links as links_mod
from autopilot.mavlink.ftp import Op, Packet
from autopilot.mavlink.telemetry import TX_BUDGET, TX_RATE_HZ

pytestmark = pytest.mark.sitl

M = mavlink
FLOOR_S = 4.0
ATTACK_S = 6.0
#: the loop's tick rate during an attack at least this share of the floor's: a generous bound
#: (on a shared 2-core machine the floor's missed ticks alone range from 0 to 95 %, so the
#: missed-tick figures are reported and recorded, never asserted)
RATE_SHARE = 0.25


def _frames(n: int, unknown: bool = True) -> bytes:
    enc = M.MAVLink(None, srcSystem=66, srcComponent=1)
    names = [f"NOPE_{i}".encode() if unknown else b"MIS_TAKEOFF_ALT" for i in range(n)]
    return b"".join(M.MAVLink_param_request_read_message(0, 0, nm, -1).pack(enc) for nm in names)


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    d = tmp_path_factory.mktemp("attacks")
    r = Rig.start(d, pick_instance(26))
    try:
        r.wait_hover()
        yield r
    finally:
        r.stop()


def _judge(rig: Rig, floor: Window, att: Window, what: str) -> None:
    print(f"{what}: floor {floor.missed}/{floor.ticks} missed ({floor.missed_pct:.1f} %), "
          f"attack {att.missed}/{att.ticks} ({att.missed_pct:.1f} %), hover error "
          f"{att.hover_err_m:.3f} m")
    assert rig.alive, rig.proc.text()[-3000:]
    assert att.hover_err_m < 0.5, att
    assert att.ticks / att.seconds >= RATE_SHARE * floor.ticks / floor.seconds, \
        f"the control loop slowed: {att} against {floor}"


def _figures(floor: Window, att: Window, **kw) -> dict:
    return dict(hover_err_m=att.hover_err_m, missed_pct=att.missed_pct,
                floor_missed_pct=floor.missed_pct, tick_hz=round(att.ticks / att.seconds, 1),
                floor_tick_hz=round(floor.ticks / floor.seconds, 1),
                load1=round(os.getloadavg()[0], 2), **kw)


def test_attack_oversize_datagram_flood(rig):
    """65 KB datagrams (2 096 PARAM_REQUEST_READ frames each) at 40/s: dropped before parsing."""
    big = _frames(65000 // 31)
    assert len(big) > links_mod.RX_DATAGRAM_CAP
    floor = rig.window(FLOOR_S)
    with Sender(rig.vehicle, [big], 40.0) as s:
        att = rig.window(ATTACK_S)
        served = rig.ping(1)
    _judge(rig, floor, att, "65 KB flood")
    assert served
    record("oversize_datagrams", f"65 KB datagrams of 2 096 PARAM_REQUEST_READ frames, "
           f"{s.achieved_hz:.0f}/s", "dropped unparsed (over the 2 048-byte cap), counted; GCS served",
           **_figures(floor, att, rate_hz=round(s.achieved_hz, 1)))


def test_attack_packed_frames(rig):
    """Datagrams at the cap (66 frames each), 200 a second: the peer's frames are rate-limited
    as frames, ≤ 32 are parsed a poll, and the ground station is still served."""
    packed = _frames(links_mod.RX_DATAGRAM_CAP // 31)
    assert len(packed) <= links_mod.RX_DATAGRAM_CAP
    floor = rig.window(FLOOR_S)
    with Sender(rig.vehicle, [packed], links_mod.PEER_RATE_HZ) as s:
        att = rig.window(ATTACK_S)
        served = rig.ping(2)
    _judge(rig, floor, att, "packed frames")
    assert served
    n = len(packed) // 31
    record("packed_frames", f"{n} PARAM_REQUEST_READ frames a datagram (2 046 bytes), "
           f"{s.achieved_hz:.0f}/s ({n * s.achieved_hz:.0f} frames/s)",
           "the peer's frames rate-limited to 200/s (the rest dropped unparsed), ≤ 32 frames "
           "parsed a poll (the rest of a datagram carried); GCS served",
           **_figures(floor, att, rate_hz=round(s.achieved_hz, 1)))


def test_attack_set_message_interval_overload(rig):
    """Every stream at 2 000 µs on both links: ≤ TX_BUDGET stream messages per link per poll,
    TX_RATE_HZ a second."""
    ids = [M.MAVLINK_MSG_ID_SYS_STATUS, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
           M.MAVLINK_MSG_ID_BATTERY_STATUS, M.MAVLINK_MSG_ID_GPS_RAW_INT,
           M.MAVLINK_MSG_ID_ESTIMATOR_STATUS, M.MAVLINK_MSG_ID_HOME_POSITION,
           M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
           M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
           M.MAVLINK_MSG_ID_ODOMETRY, M.MAVLINK_MSG_ID_VFR_HUD, M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,
           M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS, M.MAVLINK_MSG_ID_MISSION_CURRENT,
           M.MAVLINK_MSG_ID_DEBUG_VECT, M.MAVLINK_MSG_ID_HIGHRES_IMU, M.MAVLINK_MSG_ID_HEARTBEAT,
           M.MAVLINK_MSG_ID_CURRENT_MODE]
    sysid = rig.ep.sysid
    enc = M.MAVLink(None, srcSystem=67, srcComponent=1)

    def intervals(us: float) -> list[bytes]:
        return [M.MAVLink_command_long_message(sysid, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, mid,
                                               us, 0, 0, 0, 0, 0).pack(enc) for mid in ids]

    api = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    floor = rig.window(FLOOR_S)
    try:
        for pkt in intervals(2000):
            gcs.sendto(pkt, rig.vehicle)
            api.sendto(pkt, ("127.0.0.1", rig.ep.api_local))
        att = rig.window(ATTACK_S)
        served = rig.ping(3)
    finally:
        for pkt in intervals(0):  # back to the defaults for the next attack
            gcs.sendto(pkt, rig.vehicle)
            api.sendto(pkt, ("127.0.0.1", rig.ep.api_local))
        time.sleep(0.2)
        gcs.close()
        api.close()
    _judge(rig, floor, att, "SET_MESSAGE_INTERVAL overload")
    assert served
    record("message_interval_overload", f"SET_MESSAGE_INTERVAL 2 000 µs for {len(ids)} streams "
           "on both links", f"≤ {TX_BUDGET} stream messages per link per poll and "
           f"{TX_RATE_HZ:.0f} a second, the most overdue first; HEARTBEAT first inside it, "
           "STATUSTEXT outside it; GCS served", **_figures(floor, att))


def _upload_one(rig: Rig, home: tuple[float, float], timeout: float = 2.0) -> int:
    """One 1-item upload from the rig's ground station: the MISSION_ACK result (-1: none)."""
    sysid = rig.ep.sysid
    rig.clear_inbox()
    rig.send(M.MAVLink_mission_count_message(sysid, 1, 1, 0))
    m = rig.wait_msg(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), timeout)
    if m is None:
        return -1
    if m.get_type() == "MISSION_ACK":
        return m.type
    rig.clear_inbox()
    rig.send(M.MAVLink_mission_item_int_message(
        sysid, 1, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, 0.5,
        0.0, float("nan"), round(home[0] * 1e7), round(home[1] * 1e7), 2.0, 0))
    ack = rig.wait_msg("MISSION_ACK", timeout)
    return ack.type if ack is not None else -1


def test_attack_mission_upload_lock(rig):
    """A ground station repeating MISSION_COUNT every 4 s (never an item) cannot keep another
    one's uploads out: the lock is taken over after 1.5 s without an item."""
    from sitl_tools.launcher import DEFAULT_HOME
    home = tuple(float(v) for v in DEFAULT_HOME.split(","))[:2]
    enc = M.MAVLink(None, srcSystem=68, srcComponent=190)
    counts = [M.MAVLink_mission_count_message(rig.ep.sysid, 1, 3 + i, 0).pack(enc) for i in range(50)]
    floor = rig.window(FLOOR_S)
    results = []
    with Sender(rig.vehicle, counts, 0.25):
        t_end = time.monotonic() + 8.0
        t0 = time.monotonic()
        while time.monotonic() < t_end:
            results.append(_upload_one(rig, home))
            time.sleep(0.5)
        att_ticks = rig.window(2.0)
    accepted = results.count(M.MAV_MISSION_ACCEPTED)
    denied = results.count(M.MAV_MISSION_DENIED)
    print(f"mission lock: {accepted} of {len(results)} uploads accepted, {denied} denied "
          f"in {time.monotonic() - t0:.0f} s")
    _judge(rig, floor, att_ticks, "mission lock")
    assert accepted >= len(results) // 3, results
    record("mission_lock", "one GCS sends MISSION_COUNT every 4 s (new count, never an item); "
           "another uploads every 0.5 s for 8 s", f"{accepted} of {len(results)} uploads "
           f"ACCEPTED ({denied} DENIED while the other's upload was < 1.5 s old)",
           **_figures(floor, att_ticks, accepted=accepted, tried=len(results)))


def _ftp(rig: Rig, seq: int, session: int, op: int, data: bytes = b"") -> Packet | None:
    pkt = Packet(seq, session, op, data=data).pack()
    rig.clear_inbox()
    for _ in range(10):  # FTP's own loss handling: resend until answered
        rig.send(M.MAVLink_file_transfer_protocol_message(0, rig.ep.sysid, 1, list(pkt)))
        m = rig.wait_msg("FILE_TRANSFER_PROTOCOL", 0.3,
                         lambda m: Packet.unpack(bytes(m.payload)).seq == (seq + 1) & 0xFFFF)
        if m is not None:
            return Packet.unpack(bytes(m.payload))
    return None


def test_attack_ftp_sessions_and_open_flood(rig):
    """One peer opening all 8 sessions at the per-peer limit: it holds 2, the flood costs at most
    4 requests a poll, and the ground station still opens and reads a file."""
    path = b"/metadata/general.json\0"
    enc = M.MAVLink(None, srcSystem=69, srcComponent=190)
    opens = [M.MAVLink_file_transfer_protocol_message(
        0, rig.ep.sysid, 1, list(Packet(2 * i, i % ftp_mod.MAX_SESSIONS, Op.OPEN_FILE_RO,
                                        data=path).pack())).pack(enc) for i in range(64)]
    floor = rig.window(FLOOR_S)
    with Sender(rig.vehicle, opens, links_mod.PEER_RATE_HZ) as s:
        att = rig.window(ATTACK_S)
        ack = _ftp(rig, 500, 0, Op.OPEN_FILE_RO, path)
        size = struct.unpack("<I", ack.data[:4])[0] if ack is not None and ack.opcode == Op.ACK else -1
        read = _ftp(rig, 502, 0, Op.READ_FILE) if size > 0 else None
        _ftp(rig, 504, 0, Op.TERMINATE_SESSION)
    _judge(rig, floor, att, "FTP open flood")
    assert ack is not None and ack.opcode == Op.ACK, ack
    assert read is not None and read.opcode == Op.ACK and read.data, read
    record("ftp_open_flood", f"FTP OpenFileRO for sessions 0–7 from one peer, {s.achieved_hz:.0f}/s",
           "the peer holds ≤ 2 sessions (NO_SESSIONS_AVAILABLE beyond), ≤ 4 requests executed a "
           "poll (the rest dropped, counted); the GCS opened and read a file",
           **_figures(floor, att, rate_hz=round(s.achieved_hz, 1)))


def test_attack_ftp_fifo_in_the_served_directory(rig):
    """A FIFO in the directory FTP serves (any local process can make one): an open of it used
    to block the control thread 3 s; now refused with a NAK without being opened, flooded too."""
    fifo = rig.directory / "coax-state" / f"metadata-{rig.ep.sysid}" / "pipe"
    assert fifo.parent.is_dir(), fifo.parent
    os.mkfifo(fifo)
    path = b"/metadata/pipe\0"
    enc = M.MAVLink(None, srcSystem=72, srcComponent=190)
    opens = [M.MAVLink_file_transfer_protocol_message(
        0, rig.ep.sysid, 1, list(Packet(2 * i, 0, Op.OPEN_FILE_RO, data=path).pack())).pack(enc)
        for i in range(64)]
    try:
        floor = rig.window(FLOOR_S)
        with Sender(rig.vehicle, opens, links_mod.PEER_RATE_HZ) as s:
            att = rig.window(ATTACK_S)
            nak = _ftp(rig, 600, 0, Op.OPEN_FILE_RO, path)
            served = rig.ping(7)
    finally:
        fifo.unlink()
    _judge(rig, floor, att, "FTP FIFO open flood")
    assert served
    assert nak is not None and nak.opcode == Op.NAK, nak
    assert tuple(nak.data[:2]) == (ftp_mod.Err.FAIL_ERRNO, errno.EACCES), nak.data
    record("ftp_fifo", f"a FIFO in the served metadata directory, OpenFileRO of it from one peer "
           f"{s.achieved_hz:.0f}/s", "each NAK FAIL_ERRNO EACCES without opening it (lstat "
           "first); the GCS's own open of it NAKed the same; GCS served",
           **_figures(floor, att, rate_hz=round(s.achieved_hz, 1)))


def test_attack_log_request_bad_id_flood(rig):
    """LOG_REQUEST_DATA for logs that do not exist, 10 a datagram at the per-peer limit: a
    rescan and a line at most once a second, and the ground station still served."""
    sysid = rig.ep.sysid
    enc = M.MAVLink(None, srcSystem=71, srcComponent=190)
    packed = [b"".join(M.MAVLink_log_request_data_message(sysid, 1, 1000 + 10 * k + i, 0, 90)
                       .pack(enc) for i in range(10)) for k in range(20)]
    floor = rig.window(FLOOR_S)
    t0 = time.monotonic()
    with Sender(rig.vehicle, packed, links_mod.PEER_RATE_HZ) as s:
        att = rig.window(ATTACK_S)
        served = rig.ping(8)
    t1 = time.monotonic()
    time.sleep(0.5)  # the last line on its way
    said = [text for t, _, text in rig.texts if t0 <= t <= t1 + 0.5 and "does not exist" in text]
    _judge(rig, floor, att, "log request flood")
    assert served
    assert 1 <= len(said) <= math.ceil(t1 - t0) + 1, said
    record("log_bad_id_flood", f"LOG_REQUEST_DATA for ids that do not exist, 10 a datagram, "
           f"{s.achieved_hz:.0f} datagrams/s from one peer", f"{len(said)} 'Log … does not exist' "
           f"lines in {t1 - t0:.0f} s (≤ 1/s, one rescan a second at most); GCS served",
           **_figures(floor, att, rate_hz=round(s.achieved_hz, 1), texts=len(said)))


def test_attack_peer_table_strangers(rig):
    """Seven strangers beating at 3 Hz fill the GCS link's table (with the rig's permanent
    peer: 8): a new ground station still gets in and is answered."""
    strangers = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(links_mod.MAX_PEERS - 1)]
    new = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    new.bind(("127.0.0.1", 0))
    new.settimeout(0.3)
    enc = M.MAVLink(None, srcSystem=70, srcComponent=190)
    hb = M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3).pack(enc)
    dec = M.MAVLink(None)
    dec.robust_parsing = True
    floor = rig.window(FLOOR_S)
    answered = tried = 0
    try:
        for s in strangers:
            s.sendto(hb, rig.vehicle)
        t_end = time.monotonic() + ATTACK_S
        k = 0
        while time.monotonic() < t_end:
            for s in strangers:
                s.sendto(hb, rig.vehicle)
            k += 1
            if k % 3 == 0:  # the new ground station: 1 Hz
                tried += 1
                new.sendto(hb, rig.vehicle)
                new.sendto(M.MAVLink_ping_message(1, tried, 0, 0).pack(enc), rig.vehicle)
                end = time.monotonic() + 0.3
                while time.monotonic() < end:
                    try:
                        data, _ = new.recvfrom(65535)
                    except (TimeoutError, BlockingIOError):
                        break
                    if any(m.get_type() == "PING" and m.seq == tried
                           for m in dec.parse_buffer(data) or []):
                        answered += 1
                        break
            time.sleep(0.33)
        att = rig.window(2.0)
    finally:
        for s in strangers:
            s.close()
        new.close()
    print(f"peer table: the new GCS answered {answered} of {tried} pings")
    _judge(rig, floor, att, "peer table")
    assert answered >= tried // 2 and answered >= 2, (answered, tried)
    record("peer_table_strangers", "7 strangers beating at 3 Hz (signing off) fill the 8-peer "
           "table; a new GCS pings at 1 Hz", f"the new GCS got in and was answered {answered} of "
           f"{tried} times (least-recently-heard eviction; the replaced cannot push back for 10 s)",
           **_figures(floor, att, answered=answered, tried=tried))


def test_attack_statustext_hiding_flood(tmp_path):
    """Signing on, a flood of unsigned PARAM_REQUEST_READ for unknown names (allowed unsigned):
    mode-change texts and "Failsafe: GCS link lost" still reach the signed ground station."""
    key = hashlib.sha256(b"attack statustext").digest()
    (tmp_path / "key").write_text(key.hex())
    r = Rig.start(tmp_path, pick_instance(36), "--signing-key", str(tmp_path / "key"), key=key)
    sysid = r.ep.sysid
    try:
        r.wait_hover()
        r.clear_inbox()
        # the GCS-loss failsafe on (NAV_DLL_ACT 3 = Return; PX4's default 0 is off), after 2 s
        # Position needs stick input (PX4): one centred MANUAL_CONTROL before each switch, and
        # the RC-loss action off (NAV_RCL_ACT 0) so Position holds once the sticks stop
        for name, value in ((b"NAV_DLL_ACT", 3.0), (b"COM_DL_LOSS_T", 2.0), (b"NAV_RCL_ACT", 0.0)):
            r.send(M.MAVLink_param_set_message(sysid, 1, name, value, M.MAV_PARAM_TYPE_REAL32))
            pid = name.decode()
            pv = r.wait_msg("PARAM_VALUE", 3, lambda m, n=pid: m.param_id == n)
            assert pv is not None and pv.param_value == value, (name, pv)
        flood = [_frames(60) for _ in range(4)]
        floor = r.window(FLOOR_S)
        modes = [FlightMode.POSITION, FlightMode.HOLD] * 2
        with Sender(r.vehicle, flood, 40.0) as s:
            t0 = time.monotonic()
            for mode in modes:
                r.clear_inbox()
                r.send(M.MAVLink_manual_control_message(sysid, 0, 0, 500, 0, 0))
                r.send(M.MAVLink_command_long_message(sysid, 1, M.MAV_CMD_DO_SET_MODE, 0, 1,
                                                      float(custom_mode(mode)), 0, 0, 0, 0, 0))
                ack = r.wait_msg("COMMAND_ACK", 2, lambda m: m.command == M.MAV_CMD_DO_SET_MODE)
                assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, ack
                time.sleep(0.3)
            att = r.window(FLOOR_S)
            r.beating = False  # the GCS falls silent: COM_DL_LOSS_T = 2 s later, the failsafe
            wait_for(lambda: any(t.startswith("Failsafe: GCS link lost")
                                 for t in r.texts_since(t0)), 15.0, "the GCS-loss failsafe text")
            time.sleep(0.5)
        texts = r.texts_since(t0)
        mode_texts = [t for t in texts if t in ("Mode Position", "Mode Hold")]
        failsafe = [t for t in texts if t.startswith("Failsafe: GCS link lost")]
        unknown = [t for t in texts if "unknown parameter" in t]
        print(f"statustext flood: {len(mode_texts)} of {len(modes)} mode texts, failsafe "
              f"{failsafe}, {len(unknown)} 'unknown parameter' texts in {s.seconds:.0f} s")
        _judge(r, floor, att, "statustext flood")
        assert len(mode_texts) == len(modes), texts
        assert failsafe, texts
        assert "Mode Return" in texts, texts
        assert len(unknown) <= s.seconds + 2
        record("statustext_hiding", f"signing on; unsigned PARAM_REQUEST_READ of unknown names, "
               f"60 a datagram, {s.achieved_hz:.0f} datagrams/s; mode changes; then GCS silent",
               f"{len(mode_texts)}/{len(modes)} mode texts and 'Failsafe: GCS link lost' reached "
               f"the signed GCS; {len(unknown)} 'unknown parameter' texts (≤ 1/s)",
               **_figures(floor, att, mode_texts=len(mode_texts), unknown_texts=len(unknown)))
    finally:
        r.stop()
