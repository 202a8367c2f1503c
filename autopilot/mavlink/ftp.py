"""MAVLink FTP (FILE_TRANSFER_PROTOCOL, msg 110), read-only: list, open, read, burst read.

Why read-only and this small: a ground station needs FTP to fetch the component metadata
(QGroundControl's parameter descriptions, `metadata.py`) and the flight logs; nothing on the
vehicle is written over the air. Which files are reachable is `ftp_files.py`'s job.

The protocol as implemented (docs/mavlink.md#ftp): every request is answered by one ACK or NAK
whose ``seq`` is the request's + 1 and whose ``req_opcode`` names the request; a NAK carries an
error code (and, for ``FailErrno``, the errno) in its data. A request that arrives again
byte for byte (the client's retransmission after a lost answer) gets the same answer again
from a small cache instead of being executed twice, so a repeated TerminateSession is still
ACKed and a repeated OpenFileRO does not open a second session. The session number is the
one the client put in OpenFileRO (ArduPilot's convention, which MAVProxy relies on; QGC sends
0 and reads it back from the ACK, as PX4 assigns it), scoped per link and peer. BurstReadFile
streams up to BURST_PACKETS data packets, the last with ``burst_complete``; the client asks
again from where it is (and fills gaps with ReadFile).

Bounded work (the budget rule of services.py): a request costs a few system calls and at
most one reply; burst packets are sent from ``poll`` at most BURST_PER_POLL per call over all
sessions; at most REQUESTS_PER_POLL requests are executed per poll (the excess is dropped and
counted: the client retransmits); sessions (MAX_SESSIONS, MAX_SESSIONS_PER_PEER per peer) and
the retransmission cache (MAX_CACHED) are bounded and idle sessions expire (SESSION_IDLE_S).
A served path that is not a regular file (FIFO, device, socket) is refused without being opened.
"""

from __future__ import annotations

import errno
import logging
import os
import struct
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

from pymavlink.dialects.v20 import development as mavlink

from .ftp_files import PathRefused, ServedFiles, ServedRoot
from .links import Link, Peer
from .outbox import Outbox

log = logging.getLogger(__name__)
M = mavlink

#: payload: seq u16, session u8, opcode u8, size u8, req_opcode u8, burst_complete u8, pad, offset u32
HEADER = struct.Struct("<HBBBBBxI")
PAYLOAD_LEN = 251
DATA_MAX = PAYLOAD_LEN - HEADER.size  # 239
MAX_SESSIONS = 8
#: sessions one peer (link and address) may hold, so one peer cannot take all MAX_SESSIONS
MAX_SESSIONS_PER_PEER = 2
#: requests executed per poll over all peers; the excess is dropped unanswered and counted
#: (the client retransmits: FTP's own loss handling), so an open/burst flood costs a bounded
#: slice of a tick (an open is a walk of several system calls)
REQUESTS_PER_POLL = 4
MAX_CACHED = 16
SESSION_IDLE_S = 10.0  # wall-clock seconds without a request before a session is closed
BURST_PACKETS = 32
BURST_PER_POLL = 8


class Op(IntEnum):
    NONE = 0
    TERMINATE_SESSION = 1
    RESET_SESSIONS = 2
    LIST_DIRECTORY = 3
    OPEN_FILE_RO = 4
    READ_FILE = 5
    BURST_READ_FILE = 15
    ACK = 128
    NAK = 129


class Err(IntEnum):
    NONE = 0
    FAIL = 1
    FAIL_ERRNO = 2
    INVALID_DATA_SIZE = 3
    INVALID_SESSION = 4
    NO_SESSIONS_AVAILABLE = 5
    EOF = 6
    UNKNOWN_COMMAND = 7
    FILE_EXISTS = 8
    FILE_PROTECTED = 9
    FILE_NOT_FOUND = 10


@dataclass(slots=True)
class Packet:
    """One FILE_TRANSFER_PROTOCOL payload."""

    seq: int
    session: int
    opcode: int
    req_opcode: int = 0
    offset: int = 0
    data: bytes = b""
    burst_complete: int = 0
    size: int = 0  # the size field as received (a read's requested length; data is empty)

    def pack(self) -> bytes:
        head = HEADER.pack(self.seq & 0xFFFF, self.session, self.opcode, len(self.data),
                           self.req_opcode, self.burst_complete, self.offset & 0xFFFFFFFF)
        return (head + self.data).ljust(PAYLOAD_LEN, b"\0")

    @classmethod
    def unpack(cls, payload: bytes) -> Packet:
        seq, session, opcode, size, req, burst, offset = HEADER.unpack_from(payload)
        data = bytes(payload[HEADER.size:HEADER.size + min(size, DATA_MAX)])
        return cls(seq, session, opcode, req, offset, data, burst, size)


@dataclass(slots=True)
class FtpStats:
    requests: int = 0
    retransmissions: int = 0  # byte-identical requests answered from the cache
    naks: int = 0
    refused_paths: int = 0  # `..`, absolute, hidden, linked
    burst_packets: int = 0
    sessions_expired: int = 0
    dropped: int = 0  # requests over REQUESTS_PER_POLL, dropped unanswered


SessionKey = tuple[int, tuple[str, int], int]  # (link id, peer address, session number)


@dataclass(slots=True)
class _Session:
    key: SessionKey
    fd: int
    size: int
    path: str
    link: Link
    peer: Peer
    last_used: float
    burst_offset: int = -1  # next burst packet's offset; -1 = no burst running
    burst_left: int = 0
    burst_seq: int = 0
    burst_chunk: int = DATA_MAX


class FtpService:
    """The read-only FTP server over every link (see module doc)."""

    def __init__(self, outbox: Outbox, roots: Sequence[ServedRoot] = ()) -> None:
        self.out = outbox
        self.files = ServedFiles(roots)
        self.stats = FtpStats()
        self.now = 0.0
        self._sessions: dict[SessionKey, _Session] = {}
        self._cache: OrderedDict[SessionKey, tuple[bytes, bytes]] = OrderedDict()
        self._budget = REQUESTS_PER_POLL  # requests left until the next poll
        self.handlers = {"FILE_TRANSFER_PROTOCOL": self._on_ftp}

    def add_root(self, root: ServedRoot) -> None:
        self.files.add(root)

    # ------------------------------------------------------------------ requests
    def _on_ftp(self, link: Link, peer: Peer, msg) -> None:
        if msg.target_network != 0:
            return
        raw = bytes(msg.payload)
        if len(raw) < HEADER.size:
            return
        if self._budget <= 0:
            self.stats.dropped += 1
            return
        self._budget -= 1
        self.stats.requests += 1
        req = Packet.unpack(raw)
        key: SessionKey = (id(link), peer.addr, req.session)
        cached = self._cache.get(key)
        if cached is not None and cached[0] == raw and req.opcode != Op.BURST_READ_FILE:
            self.stats.retransmissions += 1
            self._send(link, peer, cached[1])
            return
        reply = self._execute(link, peer, key, req)
        if reply is None:  # a burst: its packets follow from poll()
            return
        if reply.opcode == Op.NAK:
            self.stats.naks += 1
        reply.seq = req.seq + 1
        reply.req_opcode = req.opcode
        reply.session = req.session
        payload = reply.pack()
        self._cache[key] = (raw, payload)
        self._cache.move_to_end(key)
        while len(self._cache) > MAX_CACHED:
            self._cache.popitem(last=False)
        self._send(link, peer, payload)

    def _execute(self, link: Link, peer: Peer, key: SessionKey, req: Packet) -> Packet | None:
        op = req.opcode
        if op == Op.NONE:
            return _ack()
        if op == Op.TERMINATE_SESSION:
            return _ack() if self._close(key) else _nak(Err.INVALID_SESSION)
        if op == Op.RESET_SESSIONS:
            for k in [k for k in self._sessions if k[:2] == key[:2]]:
                self._close(k)
            return _ack()
        if op == Op.LIST_DIRECTORY:
            return self._list(req)
        if op == Op.OPEN_FILE_RO:
            return self._open(link, peer, key, req)
        if op in (Op.READ_FILE, Op.BURST_READ_FILE):
            s = self._sessions.get(key)
            if s is None:
                return _nak(Err.INVALID_SESSION)
            s.last_used = self.now
            if req.offset >= s.size:
                return _nak(Err.EOF)
            chunk = _chunk(req)
            if op == Op.READ_FILE:
                return Packet(0, 0, Op.ACK, offset=req.offset, data=os.pread(s.fd, chunk, req.offset))
            s.burst_offset, s.burst_left = req.offset, BURST_PACKETS
            s.burst_seq, s.burst_chunk = req.seq + 1, chunk
            return None
        return _nak(Err.UNKNOWN_COMMAND)  # every write opcode: the server is read-only

    def _path(self, req: Packet) -> str:
        return req.data.split(b"\0", 1)[0].decode("utf-8", errors="strict")

    def _list(self, req: Packet) -> Packet:
        try:
            entries = self.files.list_dir(self._path(req))
        except (PathRefused, OSError, UnicodeDecodeError) as e:
            return self._path_error(e)
        if req.offset >= len(entries):
            return _nak(Err.EOF)
        data = b""
        for e in entries[req.offset:]:
            item = e.encode() + b"\0"
            if len(item) > DATA_MAX:
                item = b"S\0"  # a name too long for one packet: listed as skipped
            if len(data) + len(item) > DATA_MAX:
                break
            data += item
        return Packet(0, 0, Op.ACK, offset=req.offset, data=data)

    def _open(self, link: Link, peer: Peer, key: SessionKey, req: Packet) -> Packet:
        try:
            fd, size = self.files.open_file(self._path(req))
        except (PathRefused, OSError, UnicodeDecodeError) as e:
            return self._path_error(e)
        self._close(key)  # the same session number again: the client starts over
        if len(self._sessions) >= MAX_SESSIONS:
            self.expire(self.now)
        own = sum(1 for k in self._sessions if k[:2] == key[:2])
        if len(self._sessions) >= MAX_SESSIONS or own >= MAX_SESSIONS_PER_PEER:
            os.close(fd)
            return _nak(Err.NO_SESSIONS_AVAILABLE)
        self._sessions[key] = _Session(key, fd, size, self._path(req), link, peer, self.now)
        return Packet(0, 0, Op.ACK, data=struct.pack("<I", size))

    def _path_error(self, e: Exception) -> Packet:
        if isinstance(e, PathRefused):
            self.stats.refused_paths += 1
            log.info("FTP path refused: %s", e)
            return _nak(Err.FAIL_ERRNO, e.errno)
        if isinstance(e, UnicodeDecodeError):
            return _nak(Err.FAIL_ERRNO, errno.EINVAL)
        if isinstance(e, (FileNotFoundError, NotADirectoryError)) or e.errno in (errno.ENOENT,
                                                                                 errno.ENOTDIR):
            return _nak(Err.FILE_NOT_FOUND)
        return _nak(Err.FAIL_ERRNO, e.errno or errno.EIO)

    def _close(self, key: SessionKey) -> bool:
        s = self._sessions.pop(key, None)
        if s is None:
            return False
        os.close(s.fd)
        return True

    # ------------------------------------------------------------------ per tick
    def poll(self, now: float) -> None:
        """Send due burst packets (at most BURST_PER_POLL) and expire idle sessions."""
        self.now = now
        self._budget = REQUESTS_PER_POLL
        budget = BURST_PER_POLL
        for s in list(self._sessions.values()):
            while budget > 0 and s.burst_offset >= 0:
                data = os.pread(s.fd, s.burst_chunk, s.burst_offset)
                s.burst_left -= 1
                last = not data or s.burst_offset + len(data) >= s.size or s.burst_left <= 0
                pkt = Packet(s.burst_seq, s.key[2], Op.ACK, Op.BURST_READ_FILE, s.burst_offset,
                             data, burst_complete=int(last))
                self._send(s.link, s.peer, pkt.pack())
                self.stats.burst_packets += 1
                budget -= 1
                s.burst_seq += 1
                s.burst_offset = -1 if last else s.burst_offset + len(data)
                s.last_used = now
        self.expire(now)

    def expire(self, now: float, idle_s: float = SESSION_IDLE_S) -> None:
        for k in [k for k, s in self._sessions.items() if now - s.last_used > idle_s]:
            self._close(k)
            self.stats.sessions_expired += 1

    def close(self) -> None:
        for k in list(self._sessions):
            self._close(k)

    def _send(self, link: Link, peer: Peer, payload: bytes) -> None:
        self.out.reply(link, peer, M.MAVLink_file_transfer_protocol_message(
            0, peer.sysid, peer.compid, list(payload)))


def _chunk(req: Packet) -> int:
    """Bytes per data packet: the request's size field (MAVProxy's burst size), else the most."""
    size = req.size
    return DATA_MAX if size == 0 or size > DATA_MAX else size


def _ack() -> Packet:
    return Packet(0, 0, Op.ACK)


def _nak(err: Err, code: int | None = None) -> Packet:
    data = bytes([err]) if code is None else bytes([err, code & 0xFF])
    return Packet(0, 0, Op.NAK, data=data)
