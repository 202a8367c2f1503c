"""Log download over MAVLink against the in-process vehicle (real UDP, pymavlink framing): the
list, byte-for-byte downloads (a size on a chunk boundary ends with an empty LOG_DATA), queued
re-asked ranges through a 20 % lossy relay, erase (refused while armed), an unknown id, and the
per-poll budget, the send time budget and a download served between the services' passes."""

from __future__ import annotations

import os
import random
import time
from collections.abc import Callable

import pytest
from support.mavlink_harness import GcsClient, M, Vehicle, connect

from autopilot.mavlink.logs import ACTIVE_S, CHUNK, SLICE, LogService
from autopilot.mavlink.outbox import Outbox
from autopilot.mavlink.statustext import StatusTextService
from gcs_tools.logdownload import LogDownloader, LogDownloadError
from gcs_tools.lossy_relay import Impairment, LossyRelay

SIZES = {"a": 9 * CHUNK, "b": 1234, "c": 61_111}  # a: exactly 9 chunks


def _logs(d):
    d.mkdir()
    rnd = random.Random(7)
    files = {}
    for i, (name, size) in enumerate(SIZES.items()):
        p = d / f"2026-12-17_07-0{i}-00_sys1_1{name}.ulg"
        p.write_bytes(bytes(rnd.getrandbits(8) for _ in range(size)))
        os.utime(p, (1_800_000_000 + 60 * i, 1_800_000_000 + 60 * i))
        (d / (p.stem + (".csv.gz" if i % 2 else ".csv"))).write_text("t\n")  # --csv / --csv-gz
        files[name] = p
    return files


def _dl(c: GcsClient) -> LogDownloader:
    def recv(timeout: float) -> list:
        end = time.monotonic() + timeout
        out = c._read()
        while not out and time.monotonic() < end:
            out = c._read()
        return out
    return LogDownloader(c.send, recv)


@pytest.fixture
def logged(tmp_path):
    files = _logs(tmp_path / "logs")
    v, (c,) = connect(tmp_path, log_dir=tmp_path / "logs")
    c.recv("HEARTBEAT", 3)
    yield v, c, files
    c.close()
    v.stop()


def test_list_and_byte_for_byte_downloads(logged):
    v, c, files = logged
    dl = _dl(c)
    entries = dl.list()
    assert [e.id for e in entries] == [1, 2, 3]
    assert [e.size for e in entries] == list(SIZES.values())  # oldest first; .csv not listed
    assert entries[2].time_utc == 1_800_000_120
    for e, p in zip(entries, files.values(), strict=True):
        data, st = dl.download(e, timeout=30)
        assert data == p.read_bytes()


def test_a_size_on_a_chunk_boundary_ends_with_an_empty_chunk(logged):
    v, c, files = logged
    c.send(M.MAVLink_log_request_list_message(1, 1, 0, 0xFFFF))
    c.recv("LOG_ENTRY", 3)
    c.send(M.MAVLink_log_request_data_message(1, 1, 1, 0, 0xFFFFFFFF))
    got = [c.recv("LOG_DATA", 3) for _ in range(10)]
    assert [m.count for m in got] == [CHUNK] * 9 + [0]
    assert got[-1].ofs == 9 * CHUNK
    # a request that starts at the end answers "end" at once
    c.send(M.MAVLink_log_request_data_message(1, 1, 2, 5000, 90))
    m = c.recv("LOG_DATA", 3)
    assert (m.id, m.ofs, m.count) == (2, 5000, 0)


def test_queued_ranges_are_all_served(logged):
    """MAVProxy asks for up to 20 missing ranges at once: each one is answered."""
    v, c, files = logged
    c.send(M.MAVLink_log_request_list_message(1, 1, 0, 0xFFFF))
    c.recv("LOG_ENTRY", 3)
    for k in (3, 40, 100, 500):
        c.send(M.MAVLink_log_request_data_message(1, 1, 3, k * CHUNK, 2 * CHUNK))
    got = {c.recv("LOG_DATA", 3).ofs // CHUNK for _ in range(8)}
    assert got == {3, 4, 40, 41, 100, 101, 500, 501}
    raw = files["c"].read_bytes()
    c.send(M.MAVLink_log_request_data_message(1, 1, 3, 679 * CHUNK, CHUNK))
    m = c.recv("LOG_DATA", 3, cond=lambda m: m.ofs == 679 * CHUNK)
    assert bytes(m.data[:m.count]) == raw[679 * CHUNK:]  # the short last chunk


def test_download_through_a_20_percent_lossy_relay(tmp_path):
    files = _logs(tmp_path / "logs")
    v = Vehicle(tmp_path, [None], log_dir=tmp_path / "logs").start()
    c = GcsClient()
    try:
        with LossyRelay(("127.0.0.1", v.ports[0]), Impairment(loss=0.2), seed=5) as relay:
            c.vehicle = relay.address
            c.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, 8, 0, 0, 0, 3))
            dl = _dl(c)
            for _ in range(5):  # LOG_ENTRYs lost on the way are asked for again: the whole list
                entries = dl.list(timeout=10)
                assert [e.id for e in entries] == [1, 2, 3]
            data, st = dl.download(entries[2], timeout=60)
            assert data == files["c"].read_bytes()
            assert st.requests > 1  # chunks were lost and asked for again
            assert relay.stats["down"].dropped > 0
    finally:
        c.close()
        v.stop()


def test_erase_refused_while_armed_then_erases_every_flight(logged):
    v, c, files = logged
    armed = [True]
    v.services.logs._armed = lambda: armed[0]
    since = c.mark()
    c.send(M.MAVLink_log_erase_message(1, 1))
    assert "refused" in c.recv_text(lambda t: "erase" in t.lower(), since=since)
    assert all(p.exists() for p in files.values())
    armed[0] = False
    since = c.mark()
    c.send(M.MAVLink_log_erase_message(1, 1))
    assert c.recv_text(lambda t: "Erased" in t, since=since) == "Erased 3 logs"
    assert not any(p.exists() or p.with_suffix(".csv").exists() or p.with_suffix(".csv.gz").exists()
                   for p in files.values())
    assert _dl(c).list() == []


def test_an_unknown_log_says_so(logged):
    v, c, files = logged
    since = c.mark()
    c.send(M.MAVLink_log_request_data_message(1, 1, 9, 0, 90))
    assert c.recv_text(lambda t: "Log 9" in t, since=since) == "Log 9 does not exist"


def test_a_bad_id_flood_costs_a_lookup_not_a_scan_each(logged):
    """LOG_REQUEST_DATA for ids that do not exist, many a poll: the directory is rescanned at
    most once a second and the refusal said at most once a second (the rest counted)."""
    v, c, files = logged
    logs, text = v.services.logs, v.services.text
    scans0, quiet0 = logs.scans, text.refusals_quiet
    since = c.mark()
    n = 150
    t0 = time.monotonic()
    for i in range(n):
        c.send(M.MAVLink_log_request_data_message(1, 1, 100 + i, 0, 90))
    c.collect("STATUSTEXT", 1.0)
    wall = time.monotonic() - t0
    said = [m for m in c.received[since:] if m.get_type() == "STATUSTEXT" and "does not exist" in m.text]
    assert logs.bad_ids >= n - 1
    assert logs.scans - scans0 <= 1 + wall, (logs.scans - scans0, wall)
    assert 1 <= len(said) <= 1 + wall, [m.text for m in said]
    assert text.refusals_quiet - quiet0 >= n - len(said) - 1
    # and a real download still works after the flood
    dl = _dl(c)
    entry = dl.list()[0]
    assert dl.download(entry, timeout=30)[0] == files["a"].read_bytes()


class _CountingOutbox(Outbox):
    def __init__(self) -> None:
        super().__init__([])
        self.sent: list = []

    def reply(self, link, peer, msg) -> None:
        self.sent.append(msg)

    def reply_bulk(self, link, peer, msg_cls, packer, rows, build) -> int:
        self.sent.extend(build(*row) for row in rows)
        return len(rows)


def test_at_most_per_poll_messages_per_poll(tmp_path):
    files = _logs(tmp_path / "logs")
    out = _CountingOutbox()
    svc = LogService(tmp_path / "logs", out, StatusTextService(out), lambda: False, per_poll=5,
                     bulk_per_poll=5)
    svc.handlers["LOG_REQUEST_LIST"](None, None, M.MAVLink_log_request_list_message(1, 1, 0, 0xFFFF))
    svc.handlers["LOG_REQUEST_DATA"](None, None, M.MAVLink_log_request_data_message(1, 1, 3, 0, 0xFFFFFFFF))
    counts = []
    for _ in range(200):
        n0 = len(out.sent)
        svc.poll()
        counts.append(len(out.sent) - n0)
        if not svc._ranges:
            break
    assert max(counts) == 5
    data = b"".join(bytes(m.data[:m.count]) for m in out.sent if m.get_type() == "LOG_DATA")
    assert data == files["c"].read_bytes()


def test_a_list_still_partial_at_the_timeout_is_an_error_not_a_shorter_list():
    """An entry that never arrives must not make "the latest" an older flight."""
    asked = []

    def recv(timeout: float) -> list:
        time.sleep(timeout)
        if not asked:
            return []
        first, last = asked.pop()
        ids = range(1, 4) if last == 0xFFFF else range(first, last + 1)
        return [M.MAVLink_log_entry_message(i, 3, 3, 1_800_000_000, 100) for i in ids if i != 3]

    dl = LogDownloader(lambda m: asked.append((m.start, m.end)), recv)
    with pytest.raises(LogDownloadError, match="2 of 3 entries"):
        dl.list(timeout=1.5, round_s=0.2)


class _Clock:
    """A clock a test moves: the send budget's timer advances `step` per reading."""

    def __init__(self, step: float = 0.0) -> None:
        self.t = 0.0
        self.step = step

    def __call__(self) -> float:
        self.t += self.step
        return self.t


def test_a_poll_sends_within_its_time_budget(tmp_path, caplog):
    """The chunks of a pass stop at the send budget (checked every SLICE chunks): a big download
    takes at most that from the loop per pass, however many chunks the count budget allows."""
    files = _logs(tmp_path / "logs")
    out = _CountingOutbox()
    svc = LogService(tmp_path / "logs", out, StatusTextService(out), lambda: False,
                     bulk_per_poll=10_000, send_budget_s=0.001)
    svc.timer = _Clock(step=0.0004)  # each slice "takes" 0.4 ms: the third ends the pass
    svc.handlers["LOG_REQUEST_LIST"](None, None, M.MAVLink_log_request_list_message(1, 1, 0, 0xFFFF))
    svc.handlers["LOG_REQUEST_DATA"](None, None, M.MAVLink_log_request_data_message(1, 1, 3, 0, 0xFFFFFFFF))

    def data() -> list:
        return [m for m in out.sent if m.get_type() == "LOG_DATA"]

    svc.poll()
    assert len(data()) == 3 * SLICE  # 1.2 ms: the pass ended at the first check past 1 ms
    svc.timer = _Clock(step=0.0)  # a budget never reached: the rest (679 chunks) in one pass
    with caplog.at_level("INFO", logger="autopilot.mavlink.logs"):
        svc.poll()
    assert not svc._ranges
    assert b"".join(bytes(m.data[:m.count]) for m in data()) == files["c"].read_bytes()
    # the serve times are said once, at the end of the file (their values are the test clocks')
    (said,) = [r.getMessage() for r in caplog.records if "sent to its end" in r.getMessage()]
    assert "log 3: sent to its end (61111 B); 1 requests" in said
    assert not svc.serve_times


def test_download_link_is_the_requests_link_on_the_ground_only(tmp_path):
    _logs(tmp_path / "logs")
    out = _CountingOutbox()
    armed = [False]
    svc = LogService(tmp_path / "logs", out, StatusTextService(out), lambda: armed[0])
    now = [100.0]
    svc.clock = lambda: now[0]
    link = object()
    assert svc.download_link() is None
    svc.handlers["LOG_REQUEST_LIST"](None, None, M.MAVLink_log_request_list_message(1, 1, 0, 0xFFFF))
    svc.handlers["LOG_REQUEST_DATA"](link, None, M.MAVLink_log_request_data_message(1, 1, 1, 0, 90))
    assert svc.download_link() is link
    armed[0] = True
    assert svc.download_link() is None  # in flight the 5 ms passes serve it (12 a pass)
    armed[0] = False
    svc.poll()  # the range is sent: the link stays watched for the client's next request
    assert not svc._ranges and svc.download_link() is link
    now[0] += ACTIVE_S + 0.01
    assert svc.download_link() is None


def test_a_download_is_served_by_poll_downloads_alone(tmp_path):
    """Real UDP: after one full services pass, LOG_REQUEST_DATA is read and answered by the
    per-tick `poll_downloads`, which reads nothing when no download is under way."""
    files = _logs(tmp_path / "logs")
    c = GcsClient()
    v = Vehicle(tmp_path, [c.addr], log_dir=tmp_path / "logs")
    c.vehicle = ("127.0.0.1", v.ports[0])
    try:
        svc = v.services
        svc.poll()
        c.send(M.MAVLink_log_request_list_message(1, 1, 0, 0xFFFF))
        assert not svc.poll_downloads()  # no download: the request waits for the full pass
        end = time.monotonic() + 5
        while not any(m.get_type() == "LOG_ENTRY" for m in c._read()):
            svc.poll()
            assert time.monotonic() < end
        want = files["c"].read_bytes()
        c.send(M.MAVLink_log_request_data_message(1, 1, 3, 0, len(want)))
        got: dict[int, bytes] = {}
        end = time.monotonic() + 10
        served = 0
        while sum(len(b) for b in got.values()) < len(want):
            assert time.monotonic() < end
            if not svc.logs.download_link():
                svc.poll()  # only until the request is read
            else:
                served += svc.poll_downloads()
            for m in c._read():
                if m.get_type() == "LOG_DATA":
                    got[m.ofs] = bytes(m.data[:m.count])
        assert served > 0
        assert b"".join(got[k] for k in sorted(got)) == want
        # a loop that is late (the simulator's next exchange waits) leaves the extra pass out;
        # the service's clock stands still, so the download stays "under way" however slow
        # this machine is
        svc.logs.clock = lambda: 1e6

        def log_data() -> list:  # every datagram waiting
            out, end = [], time.monotonic() + 0.2
            while time.monotonic() < end:
                got = c._read()
                out += got
                if not got:
                    break
            return [m for m in out if m.get_type() == "LOG_DATA"]

        def one_chunk(serve: Callable[[], object]) -> list:
            c.send(M.MAVLink_log_request_data_message(1, 1, 3, CHUNK, CHUNK))
            time.sleep(0.05)
            serve()
            time.sleep(0.05)
            return log_data()

        assert len(one_chunk(svc.poll)) == 1  # a full pass: the download is under way again
        assert len(one_chunk(lambda: svc.poll_downloads(behind=lambda: False))) == 1
        assert one_chunk(lambda: svc.poll_downloads(behind=lambda: True)) == []
        assert svc.logs.deferred == 1  # the request is left in the socket
        assert svc.poll_downloads(behind=lambda: False)
        time.sleep(0.05)
        assert len(log_data()) == 1  # served at the next pass with time to spare
    finally:
        c.close()
        v.services.close()
