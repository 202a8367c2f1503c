"""MAVLink FTP over real UDP against the in-process vehicle (docs/mavlink.md#ftp): listing,
open/read/burst read byte for byte, sequence numbers, the protocol's error codes, a repeated
request answered the same, paths outside the served roots refused, bounded sessions."""

from __future__ import annotations

import errno
import os
import random

import pytest
from support.ftp_client import FtpClient, FtpError
from support.mavlink_harness import GcsClient, M, connect

from autopilot.mavlink import ftp as ftp_mod
from autopilot.mavlink.ftp import DATA_MAX, Err, Op, Packet
from autopilot.mavlink.ftp_files import ServedRoot


@pytest.fixture
def served(tmp_path):
    root = tmp_path / "served"
    (root / "sub").mkdir(parents=True)
    rng = random.Random(7)
    files = {
        "small.txt": b"hello coax\n",
        "big.bin": bytes(rng.randrange(256) for _ in range(20_000)),  # > 2 bursts
        "exact.bin": (bytes(range(256)) * 3)[:DATA_MAX * 3],  # exactly 3 full packets
        "sub/inner.json": b'{"a": 1}',
        ".hidden": b"temporary file of an atomic write",
    }
    for name, data in files.items():
        (root / name).write_bytes(data)
    secret = tmp_path / "secret.txt"
    secret.write_bytes(b"not served")
    os.symlink(secret, root / "link.txt")
    os.symlink(tmp_path, root / "linkdir")
    return root, files, secret


def start(tmp_path, served_root):
    v, (c,) = connect(tmp_path, ftp_roots=[ServedRoot("files", served_root)])
    assert c.recv("HEARTBEAT", 5) is not None
    return v, c


def test_list_and_read_byte_for_byte(tmp_path, served):
    root, files, _ = served
    v, c = start(tmp_path, root)
    try:
        f = FtpClient(c)
        assert f.list("/") == ["Dfiles", "Dmetadata"]  # the test root, the component metadata
        listing = f.list("/files")
        want = ["Fbig.bin\t20000", f"Fexact.bin\t{DATA_MAX * 3}", "Fsmall.txt\t11", "Dsub"]
        assert listing == want  # no hidden file, no links
        assert f.list("/files/sub") == ["Finner.json\t8"]
        for name, data in files.items():
            if name.startswith("."):
                continue
            assert f.read(f"/files/{name}") == data
            assert f.read(f"files/{name}", burst=False) == data  # leading / optional
        assert v.services.ftp.stats.burst_packets > 20_000 // DATA_MAX
        assert not v.services.ftp._sessions  # every session terminated
    finally:
        c.close()
        v.stop()


def test_long_listing_comes_in_pages(tmp_path):
    root = tmp_path / "many"
    root.mkdir()
    names = [f"flight_{i:03d}_with_a_long_name.ulg" for i in range(40)]
    for n in names:
        (root / n).write_bytes(b"x" * 3)
    v, c = start(tmp_path, root)
    try:
        f = FtpClient(c)
        seq0 = f.seq
        listing = f.list("/files")
        assert listing == [f"F{n}\t3" for n in names]
        assert (f.seq - seq0) // 2 >= 40 * len(listing[0]) // DATA_MAX  # several pages
    finally:
        c.close()
        v.stop()


def test_sequence_numbers_and_error_codes(tmp_path, served):
    root, files, _ = served
    v, c = start(tmp_path, root)
    try:
        f = FtpClient(c, session=3)
        f.seq = 1000
        r = f.request(Op.OPEN_FILE_RO, 0, b"/files/big.bin\0")
        assert r.opcode == Op.ACK and r.session == 3 and r.req_opcode == Op.OPEN_FILE_RO
        # burst packets: seq counts on from the request's, offsets tile the file, the last says so
        raw = f.send(Op.BURST_READ_FILE, 0, size=DATA_MAX)
        req_seq = Packet.unpack(raw).seq
        pkts = [Packet.unpack(bytes(m.payload)) for m in c.collect("FILE_TRANSFER_PROTOCOL", 1.0)]
        pkts = [p for p in pkts if p.req_opcode == Op.BURST_READ_FILE]
        assert len(pkts) == ftp_mod.BURST_PACKETS
        assert [p.seq for p in pkts] == list(range(req_seq + 1, req_seq + 1 + len(pkts)))
        assert [p.offset for p in pkts] == [i * DATA_MAX for i in range(len(pkts))]
        assert [p.burst_complete for p in pkts] == [0] * (len(pkts) - 1) + [1]
        f.seq += 1

        def nak(op, offset=0, data=b"", size=None) -> FtpError:
            with pytest.raises(FtpError) as e:
                f.request(op, offset, data, size)
            return e.value

        assert nak(Op.READ_FILE, len(files["big.bin"]), size=10).code == Err.EOF
        assert nak(Op.BURST_READ_FILE, 10**6, size=DATA_MAX).code == Err.EOF
        assert nak(Op.OPEN_FILE_RO, 0, b"/files/nope.json\0").code == Err.FILE_NOT_FOUND
        e = nak(Op.OPEN_FILE_RO, 0, b"/files/sub\0")
        assert (e.code, e.errno) == (Err.FAIL_ERRNO, errno.EISDIR)
        assert nak(Op.LIST_DIRECTORY, 0, b"/files/small.txt\0").code == Err.FILE_NOT_FOUND
        for write_op in (6, 7, 8, 9, 10, 11, 12, 13, 14):  # create, write, remove, ..., crc
            assert nak(write_op, 0, b"/files/small.txt\0").code == Err.UNKNOWN_COMMAND
        assert (root / "small.txt").read_bytes() == files["small.txt"]
        f.terminate()
        assert nak(Op.READ_FILE, 0, size=10).code == Err.INVALID_SESSION
        assert nak(Op.TERMINATE_SESSION).code == Err.INVALID_SESSION
    finally:
        c.close()
        v.stop()


def test_a_repeated_request_gets_the_same_answer(tmp_path, served):
    root, files, _ = served
    v, c = start(tmp_path, root)
    try:
        f = FtpClient(c, session=5)
        answers = []
        raw = f.send(Op.OPEN_FILE_RO, 0, b"/files/small.txt\0")
        answers.append(f.wait(f.seq, Op.OPEN_FILE_RO, 2))
        f.send_raw(raw)  # the client's retransmission: the ACK was "lost"
        answers.append(f.wait(f.seq, Op.OPEN_FILE_RO, 2))
        assert answers[0] == answers[1] and answers[0].opcode == Op.ACK
        assert len(v.services.ftp._sessions) == 1  # not opened twice
        f.seq += 2
        raw = f.send(Op.TERMINATE_SESSION)
        first = f.wait(f.seq, Op.TERMINATE_SESSION, 2)
        f.send_raw(raw)
        again = f.wait(f.seq, Op.TERMINATE_SESSION, 2)
        assert first == again and first.opcode == Op.ACK  # not INVALID_SESSION the 2nd time
        assert v.services.ftp.stats.retransmissions == 2
    finally:
        c.close()
        v.stop()


@pytest.mark.parametrize("path", [
    "/files/../secret.txt", "../secret.txt", "/files/sub/../../secret.txt",
    "/etc/passwd", "ABSOLUTE", "/files/link.txt", "/files/linkdir/secret.txt",
    "/files/.hidden", "/files\\..\\secret.txt",
])
def test_paths_outside_the_roots_are_refused(tmp_path, served, path):
    root, _, secret = served
    if path == "ABSOLUTE":
        path = str(secret)  # the file's real host path
    v, c = start(tmp_path, root)
    try:
        f = FtpClient(c)
        for op in (Op.OPEN_FILE_RO, Op.LIST_DIRECTORY):
            with pytest.raises(FtpError) as e:
                f.request(op, 0, path.encode() + b"\0")
            want = errno.EINVAL if "\\" in path else errno.EACCES
            assert (e.value.code, e.value.errno) == (Err.FAIL_ERRNO, want), (op, path)
        assert v.services.ftp.stats.refused_paths >= (2 if "\\" not in path else 0)
        assert not v.services.ftp._sessions
    finally:
        c.close()
        v.stop()


def test_sessions_are_bounded_in_all_and_per_peer(tmp_path, served):
    """One peer holds at most MAX_SESSIONS_PER_PEER sessions (so one unsigned peer cannot take
    them all), all peers together MAX_SESSIONS."""
    root, _, _ = served
    v, (c,) = connect(tmp_path, n_clients=1, ftp_roots=[ServedRoot("files", root)])
    n_peers = ftp_mod.MAX_SESSIONS // ftp_mod.MAX_SESSIONS_PER_PEER
    others = [GcsClient(sysid=200 + i) for i in range(n_peers)]
    try:
        assert c.recv("HEARTBEAT", 5) is not None
        for o in others:
            o.vehicle = c.vehicle
        mine = [FtpClient(c, session=s) for s in range(ftp_mod.MAX_SESSIONS_PER_PEER + 1)]
        for i, f in enumerate(mine):
            f.seq = 100 * i
            if i < ftp_mod.MAX_SESSIONS_PER_PEER:
                assert f.open("/files/small.txt") == len(b"hello coax\n")
            else:  # this peer's third: refused, though the table has room
                with pytest.raises(FtpError) as e:
                    f.open("/files/small.txt")
                assert e.value.code == Err.NO_SESSIONS_AVAILABLE
        assert len(v.services.ftp._sessions) == ftp_mod.MAX_SESSIONS_PER_PEER
        for j, o in enumerate(others):  # the other peers fill the table ...
            for s in range(ftp_mod.MAX_SESSIONS_PER_PEER):
                f = FtpClient(o, session=s)
                f.seq = 1000 + 100 * s
                if j < n_peers - 1:
                    assert f.open("/files/small.txt") == len(b"hello coax\n")
                else:  # ... and the last one finds it full
                    with pytest.raises(FtpError) as e:
                        f.open("/files/small.txt")
                    assert e.value.code == Err.NO_SESSIONS_AVAILABLE
        assert len(v.services.ftp._sessions) == ftp_mod.MAX_SESSIONS
        mine[0].request(Op.RESET_SESSIONS)  # this peer's sessions, all of them, not the others'
        assert len(v.services.ftp._sessions) == ftp_mod.MAX_SESSIONS - ftp_mod.MAX_SESSIONS_PER_PEER
    finally:
        for o in others:
            o.close()
        c.close()
        v.stop()


def test_ftp_is_answered_unsigned_with_signing_on(tmp_path, served):
    """Read-only: like a parameter read, FTP changes nothing, so it needs no key."""
    import hashlib
    root, files, _ = served
    v, (c,) = connect(tmp_path, ftp_roots=[ServedRoot("files", root)],
                      signing_key=hashlib.sha256(b"k").digest())
    try:
        assert FtpClient(c).read("/files/small.txt") == files["small.txt"]
    finally:
        c.close()
        v.stop()


def test_vehicle_advertises_ftp():
    from autopilot.mavlink.identity import CAPABILITIES
    assert CAPABILITIES & M.MAV_PROTOCOL_CAPABILITY_FTP


def _fly(v, ticks: int, each_tick=None) -> list:
    """Step the in-process vehicle ``ticks`` control ticks in this thread (Vehicle._run's body),
    calling ``each_tick(i)`` before each; the actuator commands of every tick."""
    import time

    core = v.parts.core
    data = v.sim_core.measurement(force_state=True)
    out = []
    for i in range(ticks):
        if each_tick is not None:
            each_tick(i)
        m = v.dec.decode(data)
        u = core.on_measurement(m, time.perf_counter())
        out.append(tuple(u))
        core.after_tick(time.perf_counter())
        v.services.poll(time.monotonic())
        data = v.sim_core.exchange(v.enc.encode(m.time_usec, *u))
    return out


def test_a_flood_of_ftp_requests_leaves_the_control_tick_unaffected(tmp_path, served):
    """Counted, not timed: the same ticks give the same commands with and without the flood,
    and the FTP work done in one poll stays within its budget."""
    import time

    from support.mavlink_harness import GcsClient, Vehicle

    root, _, _ = served
    ticks = 600
    quiet = Vehicle(tmp_path / "a", [None], ftp_roots=[ServedRoot("files", root)])
    loud = Vehicle(tmp_path / "b", [None], ftp_roots=[ServedRoot("files", root)])
    flooder = GcsClient(sysid=66)
    flooder.vehicle = ("127.0.0.1", loud.ports[0])
    clients = [FtpClient(flooder, session=s) for s in range(ftp_mod.MAX_SESSIONS)]
    sent_per_poll: list[int] = []
    ftp = loud.services.ftp
    orig_send, orig_poll = ftp._send, loud.services.poll
    count = [0]

    def counting_send(*a):
        count[0] += 1
        orig_send(*a)

    def counting_poll(now):
        count[0] = 0
        orig_poll(now)
        sent_per_poll.append(count[0])

    ftp._send, loud.services.poll = counting_send, counting_poll

    def flood(i: int) -> None:
        for f in clients:  # every session bursting the big file, plus listings, every tick
            if i == 0:
                f.send(Op.OPEN_FILE_RO, 0, b"/files/big.bin\0")
            else:
                f.send(Op.BURST_READ_FILE, (i * 977) % 20_000, size=DATA_MAX)
            f.send(Op.LIST_DIRECTORY, 0, b"/files\0")
            f.seq += 1
        time.sleep(0.0002)  # let the datagrams reach the socket before the poll reads it
        flooder.drain()

    try:
        u_quiet = _fly(quiet, ticks)
        u_loud = _fly(loud, ticks, flood)
        assert len(u_loud) == len(u_quiet) == ticks
        assert u_loud == u_quiet  # bit for bit: GCS load does not reach the controller
        max_rx = loud.services.max_rx
        assert max(sent_per_poll) <= max_rx + ftp_mod.BURST_PER_POLL
        assert ftp.stats.requests >= 100 and ftp.stats.burst_packets >= 100  # it was served
        print(f"flood: {ftp.stats.requests} requests, {ftp.stats.burst_packets} burst packets "
              f"over {ticks} ticks, at most {max(sent_per_poll)} FTP messages in one poll")
    finally:
        flooder.close()
        quiet.services.close()
        loud.services.close()


def test_fifo_and_socket_are_refused_without_blocking(tmp_path, served):
    """A FIFO without a writer blocks an O_RDONLY open for ever (the control thread with it),
    a socket or device is not a file: refused with a NAK, never opened, never listed."""
    import socket as socket_mod
    root, _, _ = served
    os.mkfifo(root / "pipe")
    unix = socket_mod.socket(socket_mod.AF_UNIX, socket_mod.SOCK_STREAM)
    unix.bind(str(root / "sock"))
    v, c = start(tmp_path, root)
    try:
        f = FtpClient(c, retries=3)
        for name in ("pipe", "sock"):
            with pytest.raises(FtpError) as e:
                f.open(f"/files/{name}")
            assert (e.value.code, e.value.errno) == (Err.FAIL_ERRNO, errno.EACCES), name
        assert not v.services.ftp._sessions
        assert not any(e.startswith(("Fpipe", "Fsock")) for e in f.list("/files"))
        c.send(M.MAVLink_ping_message(1, 9, 0, 0))  # the vehicle kept running
        assert c.recv("PING", 3, cond=lambda m: m.seq == 9) is not None
    finally:
        unix.close()
        c.close()
        v.stop()


def test_request_flood_is_bounded_per_poll(tmp_path, served):
    """An open flood (each open a walk of system calls) is executed at most REQUESTS_PER_POLL
    per poll; the excess is dropped and counted, and a client still gets its file."""
    root, files, _ = served
    v, c = start(tmp_path, root)
    ftp = v.services.ftp
    per_poll: list[int] = []
    orig = ftp.poll

    def counting(now):
        per_poll.append(ftp.stats.requests)
        orig(now)

    ftp.poll = counting
    try:
        flood = FtpClient(c, session=3)
        with v.lock:  # all of it lands between two ticks
            for i in range(300):
                flood.seq = 2 * i
                flood.send(Op.OPEN_FILE_RO, 0, b"/files/sub/inner.json\0")
        c.collect("FILE_TRANSFER_PROTOCOL", 1.0)
        steps = [b - a for a, b in zip(per_poll, per_poll[1:], strict=False)]
        assert max(steps) <= ftp_mod.REQUESTS_PER_POLL, max(steps)
        assert ftp.stats.dropped > 0
        assert FtpClient(c).read("/files/small.txt") == files["small.txt"]
        print(f"FTP open flood: {ftp.stats.requests} executed, {ftp.stats.dropped} dropped, "
              f"at most {max(steps)} per poll")
    finally:
        c.close()
        v.stop()
