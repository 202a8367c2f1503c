"""A MAVLink FTP client for the tests, over a ``GcsClient`` (real pymavlink framing, real UDP).

It does what QGroundControl's FTPManager does: one request at a time, the reply matched by
``seq`` (request + 1) and ``req_opcode``, a request without a reply sent again byte for byte
(the same ``seq``), a file read by BurstReadFile from the first byte still missing (and, with
``burst=False``, by ReadFile), TerminateSession at the end. Burst packets are taken by their
``seq`` (QGC's check), so a late packet of an earlier transfer under the same session number
cannot be mistaken for this one's.
"""

from __future__ import annotations

import struct

from autopilot.mavlink.ftp import DATA_MAX, Err, Op, Packet
from support.mavlink_harness import GcsClient, M


class FtpError(Exception):
    def __init__(self, reply: Packet) -> None:
        self.code = reply.data[0] if reply.data else -1
        self.errno = reply.data[1] if len(reply.data) > 1 else None
        super().__init__(f"NAK {Err(self.code).name if self.code in list(Err) else self.code}"
                         f"{'' if self.errno is None else f' errno {self.errno}'}")


class FtpClient:
    def __init__(self, gcs: GcsClient, timeout: float = 0.3, retries: int = 40,
                 session: int = 0) -> None:
        self.gcs = gcs
        self.timeout = timeout
        self.retries = retries
        self.session = session
        self.seq = 0
        self.retransmissions = 0

    def _payload(self, op: int, offset: int, data: bytes, size: int | None) -> bytes:
        pkt = Packet(self.seq, self.session, op, offset=offset, data=data)
        raw = bytearray(pkt.pack())
        if size is not None:
            raw[4] = size  # a read's requested length: the size field without data
        return bytes(raw)

    def send(self, op: int, offset: int = 0, data: bytes = b"", size: int | None = None) -> bytes:
        """Send one request (no wait); the raw payload, for a byte-identical resend."""
        raw = self._payload(op, offset, data, size)
        self.send_raw(raw)
        return raw

    def send_raw(self, raw: bytes) -> None:
        self.gcs.send(M.MAVLink_file_transfer_protocol_message(0, 1, 1, list(raw)))

    def wait(self, seq: int, op: int, timeout: float) -> Packet | None:
        def mine(m) -> bool:
            p = Packet.unpack(bytes(m.payload))
            return m.target_system == self.gcs.sysid and p.seq == (seq + 1) & 0xFFFF \
                and p.req_opcode == op
        m = self.gcs.recv("FILE_TRANSFER_PROTOCOL", timeout, cond=mine)
        return None if m is None else Packet.unpack(bytes(m.payload))

    def request(self, op: int, offset: int = 0, data: bytes = b"", size: int | None = None,
                check: bool = True) -> Packet:
        """One request and its reply (resent unchanged until answered); FtpError on a NAK."""
        raw = self._payload(op, offset, data, size)
        for attempt in range(self.retries + 1):
            if attempt:
                self.retransmissions += 1
            self.send_raw(raw)
            reply = self.wait(self.seq, op, self.timeout)
            if reply is not None:
                self.seq = (self.seq + 2) & 0xFFFF
                if check and reply.opcode == Op.NAK:
                    raise FtpError(reply)
                return reply
        raise TimeoutError(f"FTP opcode {op}: no reply after {self.retries} resends")

    # ------------------------------------------------------------------ operations
    def list(self, path: str) -> list[str]:
        out: list[str] = []
        while True:
            r = self.request(Op.LIST_DIRECTORY, len(out), path.encode() + b"\0", check=False)
            if r.opcode == Op.NAK:
                if r.data[:1] == bytes([Err.EOF]):
                    return out
                raise FtpError(r)
            names = [e.decode() for e in r.data.split(b"\0") if e]
            assert names, "an ACK with no entries"
            out += names

    def open(self, path: str) -> int:
        r = self.request(Op.OPEN_FILE_RO, 0, path.encode() + b"\0")
        assert r.session == self.session and len(r.data) == 4
        return struct.unpack("<I", r.data)[0]

    def terminate(self) -> None:
        self.request(Op.TERMINATE_SESSION)

    def read(self, path: str, burst: bool = True) -> bytes:
        size = self.open(path)
        have: dict[int, bytes] = {}
        stalls = 0
        while (nxt := _first_missing(have, size)) < size:
            if not burst:
                have[nxt] = self.request(Op.READ_FILE, nxt, size=DATA_MAX).data
                continue
            got = self._burst(nxt, have)
            stalls = 0 if got else stalls + 1
            assert stalls <= self.retries, "burst read stalled"
        self.terminate()
        data = b"".join(have[o] for o in sorted(have))
        assert len(data) == size
        return data

    def _burst(self, offset: int, have: dict[int, bytes]) -> int:
        """One BurstReadFile from ``offset``: packets until burst_complete or silence."""
        req_seq = self.seq
        self.send(Op.BURST_READ_FILE, offset, size=DATA_MAX)
        self.seq = (self.seq + 1) & 0xFFFF
        got = 0

        def mine(m) -> bool:
            # this burst's packets only (seq counts on from the request's): a late packet of an
            # earlier burst, of another file opened under the same session number, is not
            p = Packet.unpack(bytes(m.payload))
            return p.req_opcode == Op.BURST_READ_FILE and p.session == self.session \
                and 0 < (p.seq - req_seq) & 0xFFFF <= 64

        while True:
            m = self.gcs.recv("FILE_TRANSFER_PROTOCOL", self.timeout, cond=mine)
            if m is None:
                return got
            p = Packet.unpack(bytes(m.payload))
            if p.opcode == Op.NAK:
                return got
            if p.offset not in have:
                have[p.offset] = p.data
                got += 1
            if p.burst_complete:
                return got


def _first_missing(have: dict[int, bytes], size: int) -> int:
    pos = 0
    for off in sorted(have):
        if off > pos:
            return pos
        pos = max(pos, off + len(have[off]))
    return pos if pos < size else size
