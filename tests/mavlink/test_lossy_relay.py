"""Lossy links: the seeded relay itself, then the MAVLink protocols through it at 20 % loss both
ways (plus duplicates, reordering and jitter): the full parameter list, a 30-item mission
uploaded, read back identical and flown to the end, with the autopilot driving the upload's
timeouts and retransmissions (1.5 s, 5 retries)."""

from __future__ import annotations

import math
import socket
import struct
import time

import pytest
from support.mavlink_harness import GcsClient, M, Vehicle
from support.udp_echo import Echo

from autopilot.geo import GeoOrigin
from autopilot.mavlink import Endpoint
from gcs_tools.lossy_relay import Impairment, LossyRelay, RelayError, main

NAN = math.nan
REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
LOSSY = Impairment(loss=0.2, dup=0.03, reorder=0.05, delay_s=0.002, jitter_s=0.004)


# ---------------------------------------------------------------------- the relay alone
def _pump(relay_addr, n: int, pause: float = 0.0005):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    back: list[bytes] = []
    s.setblocking(False)
    for i in range(n):
        s.sendto(b"%05d" % i, relay_addr)
        time.sleep(pause)
        try:  # read as we go: the socket buffer would overflow otherwise
            while True:
                back.append(s.recvfrom(65535)[0])
        except BlockingIOError:
            pass
    s.settimeout(0.3)
    while True:
        try:
            back.append(s.recvfrom(65535)[0])
        except TimeoutError:
            break
    s.close()
    return back


def test_relay_drops_duplicates_reorders_per_direction():
    echo = Echo()
    try:
        with LossyRelay(echo.addr, Impairment(loss=0.2, dup=0.1, reorder=0.1),
                        Impairment(loss=0.5), seed=7) as r:
            back = _pump(r.address, 2000)
            time.sleep(0.1)
        up, down = r.stats["up"], r.stats["down"]
        assert up.received == 2000
        assert 0.16 < up.dropped / 2000 < 0.24
        assert 0.07 < up.duplicated / (2000 - up.dropped) < 0.13
        assert up.reordered > 100
        assert len(echo.got) == up.sent
        seq = [int(x) for x in echo.got]
        assert len(set(seq)) < len(seq), "no duplicate arrived"
        assert any(b < a for a, b in zip(seq, seq[1:], strict=False)), "nothing was reordered"
        # the down direction has its own impairment: half of the answers are lost
        assert down.received == len(echo.got)
        assert 0.44 < down.dropped / down.received < 0.56
        assert len(back) == down.sent
    finally:
        echo.close()


def test_relay_same_seed_same_decisions_and_clients_kept_apart():
    echo = Echo()
    try:
        drops = []
        for _ in range(2):
            with LossyRelay(echo.addr, Impairment(loss=0.3), seed=3) as r:
                echo.got.clear()
                _pump(r.address, 300, pause=0.001)
            drops.append(sorted(int(x) for x in echo.got))
        assert drops[0] == drops[1] and len(drops[0]) < 300
        with LossyRelay(echo.addr, Impairment(), seed=0) as r:
            echo.sources.clear()
            _pump(r.address, 3)
            _pump(r.address, 3)
        assert len(echo.sources) == 2, "two clients must reach the target from two ports"
    finally:
        echo.close()


def test_relay_bad_options_are_named():
    with pytest.raises(RelayError, match="loss"):
        Impairment(loss=1.5)
    with pytest.raises(RelayError, match="delay_s"):
        Impairment(delay_s=math.nan)
    assert main(["--listen", "127.0.0.1:x", "--target", "127.0.0.1:1"]) == 2


# ---------------------------------------------------------------------- MAVLink through it
def _wp(origin, seq, north, east, alt, cmd=M.MAV_CMD_NAV_WAYPOINT):
    lat, lon, _ = origin.to_global(north, -east, 0.0)
    return M.MAVLink_mission_item_int_message(
        1, 1, seq, REL, cmd, 0, 1, 0.0, 0.5, 0.0, NAN, int(round(lat * 1e7)), int(round(lon * 1e7)),
        alt, 0)


def plan30(origin):
    """Take-off, 28 waypoints zig-zagging over a 6 m × 3 m box, land at home: 30 items."""
    items = [_wp(origin, 0, 0, 0, 2.0, M.MAV_CMD_NAV_TAKEOFF)]
    for k in range(28):
        north = 1.5 * (k % 5)
        east = 1.0 * (k // 5) * (1 if k % 2 else -1) * 0.5
        items.append(_wp(origin, k + 1, north, east, 2.0 + 0.1 * (k % 3)))
    items.append(_wp(origin, 29, 0, 0, 0.0, M.MAV_CMD_NAV_LAND))
    return items


class LossyGcs:
    """A ground station that follows the protocols' own timeouts and retries (as QGC does)."""

    def __init__(self, c: GcsClient) -> None:
        self.c = c
        self.retx = 0
        self._next_hb = 0.0

    def hb(self) -> None:
        if time.monotonic() >= self._next_hb:
            self._next_hb = time.monotonic() + 0.1
            self.c.heartbeat()

    def recv(self, types, timeout, cond=None):
        end = time.monotonic() + timeout
        while True:
            self.hb()
            left = end - time.monotonic()
            if left <= 0:
                return None
            m = self.c.recv(types, min(left, 0.1), cond)
            if m is not None:
                return m

    def command(self, cmd, *p, tries: int = 6):
        for _ in range(tries):
            ack = self.c.command_long(cmd, *p, timeout=0.5, retries=0)  # counted here
            if ack is not None:
                return ack
            self.retx += 1
        raise AssertionError(f"no COMMAND_ACK for {cmd}")

    def param_list(self, timeout: float = 30.0) -> dict[int, tuple[str, float]]:
        c = self.c
        c.send(M.MAVLink_param_request_list_message(1, 1))
        got: dict[int, tuple[str, float]] = {}
        count = None
        end = time.monotonic() + timeout
        while time.monotonic() < end and (count is None or len(got) < count):
            m = self.recv("PARAM_VALUE", 0.5)
            if m is not None:
                count = m.param_count
                got[m.param_index] = (m.param_id, m.param_value)
                continue
            if count is None:
                c.send(M.MAVLink_param_request_list_message(1, 1))
            else:  # QGC: re-request the missing indices by index
                for i in [i for i in range(count) if i not in got][:10]:
                    c.send(M.MAVLink_param_request_read_message(1, 1, b"", i))
            self.retx += 1
        assert count is not None and len(got) == count, f"{len(got)} of {count} parameters"
        return got

    def upload(self, items, mt: int = 0):
        """MISSION_COUNT, answer requests; on 1.5 s silence resend what we sent last."""
        c = self.c
        last = M.MAVLink_mission_count_message(1, 1, len(items), mt)
        c.send(last)
        tries = 0
        while True:
            m = self.recv(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), 1.5,
                          cond=lambda m: m.mission_type == mt)
            if m is None:
                tries += 1
                assert tries <= 5, "vehicle stopped answering the upload"
                c.send(last)
                self.retx += 1
                continue
            if m.get_type() == "MISSION_ACK":
                return m
            tries = 0
            last = items[m.seq]
            c.send(last)

    def download(self, mt: int = 0):
        c = self.c

        def ask(msg, types, cond):
            for _ in range(20):  # the protocol's item timeout (250 ms), as for the vehicle
                c.send(msg)
                m = self.recv(types, 0.25, cond)
                if m is not None:
                    return m
                self.retx += 1
            raise AssertionError(f"no answer to {msg.get_type()}")

        cnt = ask(M.MAVLink_mission_request_list_message(1, 1, mt), "MISSION_COUNT",
                  lambda m: m.mission_type == mt)
        out = [ask(M.MAVLink_mission_request_int_message(1, 1, s, mt), "MISSION_ITEM_INT",
                   lambda m, s=s: m.seq == s and m.mission_type == mt) for s in range(cnt.count)]
        c.send(M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_ACCEPTED, mt))
        return out


FIELDS = ("seq", "frame", "command", "autocontinue", "param1", "param2", "param3", "x", "y", "z")


def _f32(x):
    """A float as it travels (float32); integers as they are."""
    return struct.unpack("<f", struct.pack("<f", x))[0] if isinstance(x, float) else x


def _same(a, b) -> bool:
    return all(_f32(getattr(a, f)) == getattr(b, f) for f in FIELDS) and (
        a.param4 == b.param4
        or (math.isnan(a.param4) and math.isnan(b.param4)))


@pytest.mark.slow
def test_params_and_30_item_mission_through_20pct_loss_then_flown(tmp_path):
    c = GcsClient()
    v = Vehicle(tmp_path, [], extra=[Endpoint("lossy", ("127.0.0.1", 0), None)])
    relay = LossyRelay(("127.0.0.1", v.ports[0]), LOSSY, seed=20, listen=("127.0.0.1", 0)).start()
    c.vehicle = relay.address
    reached: list[int] = []
    orig = v.services.missions.item_reached
    v.services.missions.item_reached = lambda s: (reached.append(s), orig(s))[1]
    v.start()
    g = LossyGcs(c)
    try:
        with v.lock:
            v.parts.registry.set("COM_DISARM_PRFLT", -1.0)
            # the vehicle flies as fast as it can (≈ 20× real time): a 1.5 s hiccup of this
            # process on a loaded machine (GCS_FRESH_WALL_S) is ≈ 30 simulated seconds without a
            # GCS, which at the default 10 s would start Return mid-mission (seen once in CI).
            # This test is about the protocols through loss, not the GCS-loss failsafe.
            v.parts.registry.set("COM_DL_LOSS_T", 300.0)
        assert g.recv("HEARTBEAT", 5) is not None
        t0 = time.monotonic()
        params = g.param_list()
        print(f"params {time.monotonic() - t0:.1f} s, {g.retx} retransmissions")
        assert len(params) == len(v.parts.registry)
        for i, (name, val) in params.items():
            p = v.parts.registry.by_index(i)
            assert name == p.name
            assert val == pytest.approx(v.parts.registry.get_float(p.name), rel=1e-6, abs=1e-30)

        origin = GeoOrigin(*v.home)
        items = plan30(origin)
        t0 = time.monotonic()
        ack = g.upload(items)
        print(f"upload {time.monotonic() - t0:.1f} s, {g.retx} retransmissions")
        assert ack.type == M.MAV_MISSION_ACCEPTED
        t0 = time.monotonic()
        got = g.download()
        print(f"download {time.monotonic() - t0:.1f} s, {g.retx} retransmissions")
        assert len(got) == 30
        diff = [(a, b) for a, b in zip(items, got, strict=True) if not _same(a, b)]
        assert not diff, "; ".join(
            f"{a.seq}.{f}: {getattr(a, f)!r} != {getattr(b, f)!r}" for a, b in diff[:3]
            for f in FIELDS if _f32(getattr(a, f)) != getattr(b, f))

        assert g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
        assert g.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 4).result == M.MAV_RESULT_ACCEPTED
        seen_current: set[int] = set()
        end = time.monotonic() + 180
        armed_seen = False
        while time.monotonic() < end:
            m = g.recv(("HEARTBEAT", "MISSION_CURRENT"), 1.0)
            if m is None:
                continue
            if m.get_type() == "MISSION_CURRENT":
                seen_current.add(m.seq)
            elif m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED:
                armed_seen = True
            elif armed_seen and 28 in reached:
                break
        else:
            raise AssertionError(f"mission not finished; reached {sorted(set(reached))}")
        assert set(range(1, 29)) <= set(reached), sorted(set(reached))
        assert len(seen_current) > 15, "MISSION_CURRENT hardly came through"
        assert max(seen_current) >= 28
        lp = g.recv("LOCAL_POSITION_NED", 5)
        assert lp is not None and math.hypot(lp.x, lp.y) < 0.5 and abs(lp.z) < 0.3, lp
        s = relay.stats
        assert s["up"].dropped > 0 and s["down"].dropped > 100
        assert g.retx > 0, "the link lost nothing that mattered: the test proves nothing"
    finally:
        relay.close()
        c.close()
        v.stop()


def test_lost_final_ack_is_repeated_for_the_resent_last_item(tmp_path):
    """The ground station resends its last item when the MISSION_ACK is lost: same ACK again."""
    c = GcsClient()
    v = Vehicle(tmp_path, [c.addr]).start()
    c.vehicle = ("127.0.0.1", v.ports[0])
    try:
        plan = plan30(GeoOrigin(*v.home))
        items = [plan[0], plan[1], plan[-1]]
        items[2].seq = 2
        ack = LossyGcs(c).upload(items)
        assert ack.type == M.MAV_MISSION_ACCEPTED
        c.send(items[-1])
        again = c.recv("MISSION_ACK", 2)
        assert again is not None and again.type == M.MAV_MISSION_ACCEPTED
        assert v.services.missions.acks_resent == 1
        c.send(items[0])  # not the last item: a stray, no answer
        assert c.recv("MISSION_ACK", 0.5) is None
    finally:
        c.close()
        v.stop()


@pytest.mark.slow
def test_coax_gcs_client_through_20pct_loss(tmp_path):
    """gcs_tools.client (what coax-gcs uses) through the relay: parameter list, a 30-item
    upload (its last item resent when the ACK is lost) and an identical download."""
    from gcs_tools.client import VehicleClient, WireItem

    v = Vehicle(tmp_path, [], extra=[Endpoint("lossy", ("127.0.0.1", 0), None)]).start()
    relay = LossyRelay(("127.0.0.1", v.ports[0]), LOSSY, seed=21).start()
    try:
        with VehicleClient(f"udpout:127.0.0.1:{relay.address[1]}", 1, timeout=30) as c:
            c.connect(10)
            assert len(c.param_list()) == len(v.parts.registry)
            wire = [WireItem.from_msg(m) for m in plan30(GeoOrigin(*v.home))]
            c.mission_upload(wire)
            back = c.mission_download()
            assert [(w.command, w.x, w.y, _f32(w.z)) for w in wire] == \
                [(b.command, b.x, b.y, b.z) for b in back]
        assert relay.stats["down"].dropped > 0 and relay.stats["up"].dropped > 0
    finally:
        relay.close()
        v.stop()


def test_vehicle_retransmits_requests_every_250ms_then_cancels_after_5s(tmp_path):
    """The unpatched protocol timing: a request every TIMEOUT_S (250 ms), 1 + RETRIES (20)
    requests, then OPERATION_CANCELLED, 5 s after the last answer."""
    from autopilot.mavlink import missions as missions_mod

    c = GcsClient()
    v = Vehicle(tmp_path, [c.addr]).start()
    c.vehicle = ("127.0.0.1", v.ports[0])
    try:
        assert c.recv("HEARTBEAT", 3) is not None
        c.send(M.MAVLink_mission_item_int_message(1, 1, 0, 0, 16, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0))
        c.send(M.MAVLink_mission_count_message(1, 1, 3, 0))
        t0 = time.monotonic()
        times = []
        ack = None
        while time.monotonic() - t0 < 8 and ack is None:
            for m in c.drain():
                if m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
                    times.append(time.monotonic())
                    assert m.get_type() == "MISSION_REQUEST_INT", "an INT speaker asked legacy"
                elif m.get_type() == "MISSION_ACK":
                    ack = m
            time.sleep(0.005)
        assert ack is not None and ack.type == M.MAV_MISSION_OPERATION_CANCELLED
        assert len(times) == 1 + missions_mod.RETRIES == 20
        gaps = sorted(b - a for a, b in zip(times, times[1:], strict=False))
        assert 0.2 < gaps[len(gaps) // 2] < 0.4, gaps
        assert v.services.missions.store.lists[0] == []
    finally:
        c.close()
        v.stop()
