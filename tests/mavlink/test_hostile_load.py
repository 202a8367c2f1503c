"""Hostile load over real UDP: floods, many unknown peers, oversized missions, request storms.

What must hold: GCS work per control tick stays bounded (datagrams parsed per poll ≤ max_rx per
link), a flooding peer is rate-limited without starving a well-behaved one, the peer table and
every queue stay bounded (unknown peers cannot exhaust memory), and with signing on a key holder
always gets a place in a full peer table.
"""

from __future__ import annotations

import hashlib
import socket
import time

from support.mavlink_harness import GcsClient, M, Vehicle, connect

from autopilot.mavlink import links as links_mod
from autopilot.mavlink import missions as missions_mod
from autopilot.mavlink import telemetry as telemetry_mod
from autopilot.mavlink.params import MAX_PENDING
from autopilot.mavlink.signing import sign_client


def _burst(sock: socket.socket, addr, pkt: bytes, n: int) -> None:
    for _ in range(n):
        try:
            sock.sendto(pkt, addr)
        except BlockingIOError:
            pass


def test_flood_is_rate_limited_and_bounded_per_tick(tmp_path):
    v, (good,) = connect(tmp_path)
    link = v.services.links[0]
    per_poll: list[int] = []
    orig = link.receive

    def counting(now, max_datagrams):
        out = orig(now, max_datagrams)
        per_poll.append(len(out))
        return out

    link.receive = counting
    flood = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    flood.setblocking(False)
    try:
        assert good.recv("HEARTBEAT", 3) is not None
        pkt = GcsClient(sysid=66).pack(M.MAVLink_ping_message(1, 0, 0, 0))
        ex0 = v.exchanges
        # flood for 3 s at least and until the good station has had 10 answers: a loaded
        # machine slows both sides, so the answers are counted, not timed (cap: 60 s)
        t_end, t_cap = time.monotonic() + 3.0, time.monotonic() + 60.0
        answered = 0
        while time.monotonic() < t_end or answered < 10:
            assert time.monotonic() < t_cap, (
                f"the well-behaved ground station was starved by the flood: {answered} answers")
            _burst(flood, good.vehicle, pkt, 400)  # ~ tens of thousands of datagrams per second
            good.send(M.MAVLink_ping_message(int(time.monotonic() * 1e6), 7, 0, 0))
            if good.recv("PING", 0.05, cond=lambda m: m.seq == 7) is not None:
                answered += 1
        st = link.stats
        assert st.rx_rate_limited > 1000, st
        assert max(per_poll) <= v.services.max_rx
        assert answered >= 10, "the well-behaved ground station was starved by the flood"
        assert v.exchanges - ex0 > 1000, "control ticks stalled under the flood"
        print(f"flood: {st.rx_datagrams} datagrams, {st.rx_rate_limited} rate-limited, "
              f"{answered} pings of the good GCS answered, {v.exchanges - ex0} ticks during the flood")
    finally:
        flood.close()
        good.close()
        v.stop()


def test_unknown_peers_cannot_grow_the_peer_table(tmp_path):
    v, (good,) = connect(tmp_path)
    link = v.services.links[0]
    socks = []
    try:
        good.heartbeat()
        assert good.recv("HEARTBEAT", 3) is not None
        hb = GcsClient(sysid=99).pack(
            M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, 0, 0, 0, 0, 3))
        for _ in range(120):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", 0))
            s.sendto(hb, good.vehicle)
            socks.append(s)
            if len(socks) % 10 == 0:
                good.heartbeat()  # the real GCS keeps talking
                good.collect("HEARTBEAT", 0.05)
        good.collect("HEARTBEAT", 0.5)
        assert len(link.peers) <= links_mod.MAX_PEERS
        assert link.stats.rx_peer_refused + link.stats.peers_evicted > 50
        assert good.addr in link.peers or ("127.0.0.1", good.addr[1]) in link.peers
        good.send(M.MAVLink_ping_message(1, 5, 0, 0))
        assert good.recv("PING", 2, cond=lambda m: m.seq == 5) is not None
    finally:
        for s in socks:
            s.close()
        good.close()
        v.stop()


def test_signed_gcs_gets_a_place_in_a_table_full_of_strangers(tmp_path):
    key = hashlib.sha256(b"hostile").digest()
    strangers = [GcsClient(sysid=100 + i) for i in range(links_mod.MAX_PEERS + 4)]
    v = Vehicle(tmp_path, [None], signing_key=key).start()
    port = v.ports[0]
    friend = GcsClient()
    friend.vehicle = ("127.0.0.1", port)
    try:
        for s in strangers:
            s.vehicle = ("127.0.0.1", port)
            s.heartbeat()
        time.sleep(0.3)
        for s in strangers:  # keep them all fresh
            s.heartbeat()
        time.sleep(0.1)
        link = v.services.links[0]
        assert len(link.peers) == links_mod.MAX_PEERS
        sign_client(friend.mav, key)
        friend.heartbeat()
        ack = friend.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                                  timeout=2)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
        peer = link.peers[("127.0.0.1", friend.addr[1])]
        assert peer.authenticated
    finally:
        for s in strangers:
            s.close()
        friend.close()
        v.stop()


def test_oversized_mission_and_request_storms_stay_bounded(tmp_path):
    v, (c,) = connect(tmp_path)
    try:
        assert c.recv("HEARTBEAT", 3) is not None
        c.send(M.MAVLink_mission_count_message(1, 1, missions_mod.MAX_ITEMS + 1, 0))
        assert c.recv("MISSION_ACK", 2).type == M.MAV_MISSION_NO_SPACE
        c.send(M.MAVLink_mission_count_message(1, 1, 65535, 1))
        assert c.recv("MISSION_ACK", 2).type == M.MAV_MISSION_NO_SPACE
        # a storm of parameter reads: the answer queue stays bounded, answers keep coming
        pkt = c.pack(M.MAVLink_param_request_read_message(1, 1, b"", 0))
        with v.lock:  # all of it lands between two ticks
            for _ in range(3000):
                c.send_raw(pkt)
        c.collect("PARAM_VALUE", 1.0)
        assert len(v.services.params._pending_one) <= MAX_PENDING
        # and a normal request is still served afterwards
        c.send(M.MAVLink_param_request_read_message(1, 1, b"MIS_TAKEOFF_ALT", -1))
        assert c.recv("PARAM_VALUE", 3, cond=lambda m: m.param_id == "MIS_TAKEOFF_ALT") is not None
        # repeated list requests from one peer restart its stream: never more than one per peer
        for _ in range(50):
            c.send(M.MAVLink_param_request_list_message(1, 1))
        c.collect("PARAM_VALUE", 0.3)
        assert len(v.services.params._streams) <= 1
    finally:
        c.close()
        v.stop()


def test_repeated_mission_count_cannot_hold_the_upload_lock(tmp_path):
    """A ground station that only repeats MISSION_COUNT (a new count each time, never an item)
    holds the lock for at most 5 s from its start, and another ground station's upload takes
    over once it has had no item for STALL_S (the holder is told OPERATION_CANCELLED)."""
    v, (hog, good) = connect(tmp_path, n_clients=2)
    ms = v.services.missions
    try:
        assert hog.recv("HEARTBEAT", 3) is not None and good.recv("HEARTBEAT", 3) is not None
        t0 = time.monotonic()
        n = 3
        hog.send(M.MAVLink_mission_count_message(1, 1, n, 0))
        assert hog.recv("MISSION_REQUEST_INT", 2) is not None
        # at once: the other station is refused (the upload is young)
        good.send(M.MAVLink_mission_count_message(1, 1, 1, 0))
        assert good.recv("MISSION_ACK", 2).type == M.MAV_MISSION_DENIED
        # the hog repeats its count every 0.2 s (each re-asks at once), never an item: after 5 s
        # it is cancelled all the same
        cancelled_at = None
        while time.monotonic() - t0 < 8.0 and cancelled_at is None:
            n += 1
            hog.send(M.MAVLink_mission_count_message(1, 1, n, 0))
            ack = hog.recv("MISSION_ACK", 0.2)
            if ack is not None:
                assert ack.type == M.MAV_MISSION_OPERATION_CANCELLED
                cancelled_at = time.monotonic() - t0
        assert cancelled_at is not None and cancelled_at < 5.0 + 1.5, cancelled_at
        # the hog starts again at once; STALL_S later another station takes the lock over
        hog.send(M.MAVLink_mission_count_message(1, 1, 2, 0))
        assert hog.recv("MISSION_REQUEST_INT", 2) is not None
        time.sleep(missions_mod.STALL_S + 0.3)
        origin_item = M.MAVLink_mission_item_int_message(
            1, 1, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_TAKEOFF, 0, 1,
            0.0, 0.0, 0.0, float("nan"), round(v.home[0] * 1e7), round(v.home[1] * 1e7), 2.0, 0)
        good.send(M.MAVLink_mission_count_message(1, 1, 1, 0))
        req = good.recv(("MISSION_REQUEST_INT", "MISSION_ACK"), 2)
        assert req is not None and req.get_type() == "MISSION_REQUEST_INT", req
        assert hog.recv("MISSION_ACK", 2).type == M.MAV_MISSION_OPERATION_CANCELLED
        good.send(origin_item)
        assert good.recv("MISSION_ACK", 2).type == M.MAV_MISSION_ACCEPTED
        print(f"mission lock: hog cancelled after {cancelled_at:.2f} s; taken over after "
              f"{missions_mod.STALL_S} s without an item; {ms.uploads_cancelled} cancelled")
    finally:
        hog.close()
        good.close()
        v.stop()


def _prr(c: GcsClient, name: bytes):
    return c.pack(M.MAVLink_param_request_read_message(1, 1, name, -1))


def test_parse_work_per_poll_is_bounded_in_frames_and_bytes(tmp_path):
    """Datagrams packed with frames are parsed at most RX_FRAME_BUDGET frames / RX_BYTE_BUDGET
    bytes per poll, the rest of a datagram carried to the next poll (none of it lost); a peer's
    frames are rate-limited as frames (PEER_BURST, then PEER_RATE_HZ), not as datagrams; a
    datagram over RX_DATAGRAM_CAP is dropped unparsed and counted; the good GCS is served."""
    v, (c,) = connect(tmp_path)
    link = v.services.links[0]
    st = link.stats
    flood = GcsClient(sysid=66)
    flood.vehicle = c.vehicle
    try:
        assert c.recv("HEARTBEAT", 3) is not None
        frame = _prr(flood, b"NO_SUCH_PARAM")
        per = links_mod.RX_DATAGRAM_CAP // len(frame)
        packed = frame * per
        assert len(packed) <= links_mod.RX_DATAGRAM_CAP and per > 2 * links_mod.RX_FRAME_BUDGET
        f0, car0, rl0 = st.rx_frames, st.rx_carried, st.rx_rate_limited
        with v.lock:  # all of it lands between two ticks
            for _ in range(20):
                flood.send_raw(packed)
        c.send(M.MAVLink_ping_message(1, 3, 0, 0))
        assert c.recv("PING", 5, cond=lambda m: m.seq == 3) is not None
        limited = st.rx_rate_limited - rl0
        admitted = 20 - limited
        # the burst admits datagrams while the peer has a token: ⌈PEER_BURST / per⌉ of them
        assert admitted == -(-int(links_mod.PEER_BURST) // per), (admitted, limited)
        assert st.rx_frames - f0 == admitted * per + 1, "frames of an admitted datagram lost"
        assert st.rx_carried - car0 >= admitted
        assert st.rx_poll_frames_max <= links_mod.RX_FRAME_BUDGET
        assert st.rx_poll_bytes_max <= links_mod.RX_BYTE_BUDGET + 280
        # 65 KB datagrams (2 100 frames each): dropped before any parsing
        big = frame * (65000 // len(frame))
        f1, o1 = st.rx_frames, st.rx_oversize
        for k in range(5):  # one at a time: five would overflow the socket's buffer
            c.send_raw(big)
            c.send(M.MAVLink_ping_message(1, 10 + k, 0, 0))
            assert c.recv("PING", 5, cond=lambda m, k=k: m.seq == 10 + k) is not None
        assert st.rx_oversize - o1 == 5
        assert st.rx_frames - f1 == 5  # only the pings were parsed
        print(f"packed: {admitted} of 20 datagrams of {per} frames admitted, {limited} "
              f"rate-limited, carried {st.rx_carried - car0} times; at most "
              f"{st.rx_poll_frames_max} frames / {st.rx_poll_bytes_max} bytes a poll; "
              f"{st.rx_oversize} oversize datagrams dropped")
    finally:
        flood.close()
        c.close()
        v.stop()


def test_output_budget_per_link_under_set_message_interval_overload(tmp_path):
    """Every stream at 2 000 µs: a link still sends at most TX_BUDGET stream messages a poll,
    HEARTBEAT keeps its 1 Hz, every stream keeps going (the most overdue first)."""
    v, (c,) = connect(tmp_path)
    link = v.services.links[0]
    tm = v.services.telemetry
    try:
        assert c.recv("HEARTBEAT", 3) is not None
        ids = [mid for mid in tm._default if mid != M.MAVLINK_MSG_ID_HEARTBEAT
               and tm.build(mid)]
        for mid in ids:
            ack = c.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, mid, 2000, timeout=3)
            assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
        d0 = link.stats.tx_deferred
        c.drain()
        n0, t0 = link.stats.tx_messages, time.monotonic()
        got = c.collect(tuple({M.mavlink_map[mid].msgname for mid in ids} | {"HEARTBEAT"}), 3.0)
        rate = (link.stats.tx_messages - n0) / (time.monotonic() - t0)
        names = [m.get_type() for m in got]
        hb = names.count("HEARTBEAT")
        assert link.stats.tx_poll_streamed_max <= telemetry_mod.TX_BUDGET
        # the per-second bound (TX_RATE_HZ) on top of the per-poll one; a few answers besides
        assert rate <= 1.1 * telemetry_mod.TX_RATE_HZ + 20, f"{rate:.0f} messages/s on one link"
        assert link.stats.tx_deferred - d0 > 100
        assert hb >= 2, "HEARTBEAT starved by the streams"
        missing = {M.mavlink_map[mid].msgname for mid in ids} - set(names)
        assert not missing, f"streams starved: {missing}"
        print(f"{len(ids)} streams at 500 Hz: {len(got)} messages in 3 s, {hb} heartbeats, "
              f"{link.stats.tx_deferred - d0} deferred, {rate:.0f} messages/s, at most "
              f"{link.stats.tx_poll_streamed_max} a poll")
    finally:
        c.close()
        v.stop()


def test_unknown_parameter_flood_cannot_hide_the_vehicles_events(tmp_path):
    """A flood of PARAM_REQUEST_READ for unknown names: its answers are said at most once a
    second (the rest counted), and the vehicle's own events (arming) still reach the GCS."""
    v, (c,) = connect(tmp_path)
    text = v.services.text
    try:
        c.heartbeat()
        assert c.recv("HEARTBEAT", 3) is not None
        since = c.mark()
        n = 0
        t_end = time.monotonic() + 2.0
        armed = None
        while time.monotonic() < t_end:
            pkt = b"".join(_prr(c, f"NOPE_{n + i}".encode()) for i in range(60))
            n += 60
            c.send_raw(pkt)
            if armed is None and time.monotonic() > t_end - 1.5:
                c.heartbeat()
                armed = c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout=2)
            time.sleep(0.02)
        assert armed is not None and armed.result == M.MAV_RESULT_ACCEPTED
        assert c.recv_text(lambda t: t == "Armed", since=since, timeout=3) == "Armed"
        c.collect("STATUSTEXT", 0.5)
        unknown = [m for m in c.received[since:] if m.get_type() == "STATUSTEXT"
                   and "unknown parameter" in m.text]
        assert len(unknown) <= 4, len(unknown)
        assert text.refusals_quiet > 100
        print(f"{n} unknown-name reads: {len(unknown)} STATUSTEXT, {text.refusals_quiet} kept "
              f"quiet, {text.dropped} dropped; 'Armed' reached the GCS")
    finally:
        c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196, timeout=2)
        c.close()
        v.stop()


def test_strangers_beating_at_3_hz_cannot_lock_a_new_gcs_out(tmp_path):
    """Signing off, the table full of strangers heard 3 times a second: a new ground station
    still gets in (the least recently heard stranger is replaced) and stays in at 1 Hz (the
    replaced one cannot push back in)."""
    v, (c,) = connect(tmp_path)
    link = v.services.links[0]
    strangers = [GcsClient(sysid=100 + i) for i in range(links_mod.MAX_PEERS)]
    newcomer = GcsClient(sysid=42)
    try:
        assert c.recv("HEARTBEAT", 3) is not None
        for s in strangers + [newcomer]:
            s.vehicle = c.vehicle
        t_end = time.monotonic() + 4.0
        k = 0
        answered = 0
        while time.monotonic() < t_end:
            for s in strangers:
                s.heartbeat()
            if k % 3 == 0:  # the newcomer: 1 Hz heartbeats and a ping
                newcomer.heartbeat()
                newcomer.send(M.MAVLink_ping_message(1, k, 0, 0))
                if newcomer.recv("PING", 0.3, cond=lambda m, k=k: m.seq == k) is not None:
                    answered += 1
            k += 1
            time.sleep(0.33)
        assert len(link.peers) <= links_mod.MAX_PEERS
        assert ("127.0.0.1", newcomer.addr[1]) in link.peers
        assert answered >= 3, f"the new ground station was answered {answered} times of 4"
        print(f"new GCS answered {answered} times; {link.stats.peers_evicted} evicted, "
              f"{link.stats.rx_peer_refused} datagrams of strangers refused")
    finally:
        for s in strangers + [newcomer]:
            s.close()
        c.close()
        v.stop()
