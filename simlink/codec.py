"""A fast MAVLink 2 frame codec for the simulator link, from pymavlink's message definitions.

Why hand-rolled: pymavlink's objects cost 6–13 µs per pack/parse (docs/benchmarks.md), a large
share of a 2 ms exchange at 12× real time. The codec here uses pymavlink's message definitions
(struct layout, CRC extra, ids) and pymavlink's CRC, so frames are real MAVLink 2 that any
pymavlink parser reads (tested both ways, and the bytes pinned: tests/unit/test_link_wire.py).

Why it is shaped as it is (the compiled build, docs/benchmarks.md "What keeps compiled code
native"): each frame is packed in place into a buffer that already holds its header (and any
constant fields), its CRC is one call over the packed fields only (the header's CRC per
sequence number and the constant bytes after the fields are precomputed), and frames are read
where they lie in the datagram (`split_frames`), without slicing out payloads.
"""

from __future__ import annotations

import struct
from typing import Any, Final

from fastcrc.crc16 import mcrf4xx as _mcrf4xx  # pymavlink's own CRC-16/MCRF4XX dependency
from pymavlink.dialects.v20 import common as mavlink


def crc16(data: bytes | bytearray | memoryview, crc: int = 0xFFFF) -> int:
    """MAVLink's CRC-16/MCRF4XX (X.25) of `data`, continued from the register value `crc`."""
    out: int = _mcrf4xx(data, crc)
    return out


class LinkError(ValueError):
    """A datagram that is not valid simulator-link MAVLink (bad CRC, truncated, wrong message)."""


PAYLOAD: Final = 10  # offset of the payload in a MAVLink 2 frame (start byte, 9 header bytes)
_HDR: Final = struct.Struct("<BBBBBBBHB")  # magic, len, incompat, compat, seq, sysid, compid, msgid lo16, hi8
_SEQ: Final = 4  # offset of the sequence number
_MAGIC_V2: Final = 0xFD
_MAGIC_V1: Final = 0xFE
_IFLAG_SIGNED: Final = 0x01
_SIGNATURE_LEN: Final = 13


def _fold_tables(after: bytes) -> tuple[list[int], list[int]]:
    """(lo, hi) with crc16(after, c) == lo[c & 0xFF] ^ hi[c >> 8] for every register value c.

    The CRC register after a fixed byte string is affine in the register before it (over GF(2)),
    so two 256-entry tables stand for the CRC of the constant bytes that follow the packed fields
    (CRC_EXTRA, and ODOMETRY's constant tail): exact, whatever their length. Built from the 16
    single-bit registers (linearity), not 512 CRCs."""
    k = crc16(after, 0)
    bit = [crc16(after, 1 << j) ^ k for j in range(16)]  # the linear part, bit by bit
    lo, hi = [k] * 256, [0] * 256
    for b in range(1, 256):
        j = (b & -b).bit_length() - 1  # lowest set bit
        lo[b] = lo[b & (b - 1)] ^ bit[j]
        hi[b] = hi[b & (b - 1)] ^ bit[j + 8]
    return lo, hi


class FrameCodec:
    """Packs one message type as MAVLink 2 frames, with pymavlink's layout and CRC.

    Field order is pymavlink's wire order (``ordered_fieldnames``, arrays flattened). Frames are
    sent untruncated (allowed by MAVLink 2). A hot caller packs the fields itself, in place
    (``c.packer.pack_into(c.buf, PAYLOAD, *fields)``, arguments passed directly), then takes
    ``c.frame()``; `pack` does both for the others.
    """

    __slots__ = (
        "msgid", "crc_extra", "payload", "length", "seq", "packer", "buf", "_sysid", "_end",
        "_view", "_whole", "_hcrc", "_lo", "_hi",
    )

    def __init__(self, msg_cls: type[Any], sysid: int, compid: int) -> None:
        self.msgid: int = msg_cls.id
        self.crc_extra: int = msg_cls.crc_extra
        self.payload: struct.Struct = msg_cls.unpacker
        self.length: int = self.payload.size
        self._sysid = sysid
        self.seq = 0
        msgid = self.msgid
        header = _HDR.pack(_MAGIC_V2, self.length, 0, 0, 0, sysid, compid, msgid & 0xFFFF, msgid >> 16)
        # the frame being built: header, payload, CRC (sequence byte, fields and CRC rewritten)
        self.buf = bytearray(header + bytes(self.length + 2))
        self._end = PAYLOAD + self.length
        # the CRC register after the 9 header bytes, for each sequence number (only seq varies)
        self._hcrc = [crc16(header[1:_SEQ] + bytes((seq,)) + header[_SEQ + 1:]) for seq in range(256)]
        #: what `pack` packs: the whole payload, its leading fields (`set_constant_tail`), or a
        #: caller's Struct of the same size with pad bytes for fields that are always zero
        self.packer: struct.Struct = self.payload
        self._view = memoryview(self.buf)[PAYLOAD:self._end]  # the CRC's packed part
        self._whole = memoryview(self.buf)  # (`tobytes` copies faster than bytes() does)
        self._lo, self._hi = _fold_tables(bytes((self.crc_extra,)))

    @property
    def sysid(self) -> int:
        """The MAVLink system id this codec sends as."""
        return self._sysid

    def set_constant_tail(self, head_format: str, tail: tuple[float | int, ...]) -> None:
        """Fix the wire-order fields after the first ones (e.g. ODOMETRY's 42 covariances), so
        that `packer` is `head_format` (the leading fields) and the rest stays in the buffer.
        """
        head = struct.Struct(head_format)
        n = len(head.unpack(bytes(head.size)))
        probe = tuple(range(1, n + 1))  # distinct small ints survive float32 exactly
        full = self.payload.pack(*probe, *tail)
        if self.payload.unpack(full)[:n] != probe or head.unpack(full[: head.size]) != probe:
            raise ValueError(f"head format {head_format!r} does not match the message layout")
        full = self.payload.pack(*((0,) * n), *tail)
        self._view.release()
        self.buf[PAYLOAD:self._end] = full
        self.packer = head
        self._view = memoryview(self.buf)[PAYLOAD:PAYLOAD + head.size]
        self._lo, self._hi = _fold_tables(full[head.size:] + bytes((self.crc_extra,)))

    def frame(self) -> bytes:
        """The complete frame of the fields packed into `buf`: next sequence number, CRC."""
        buf = self.buf
        seq = self.seq
        self.seq = (seq + 1) & 0xFF
        buf[_SEQ] = seq
        c = crc16(self._view, self._hcrc[seq])
        c = self._lo[c & 0xFF] ^ self._hi[c >> 8]  # + the constant bytes after, and CRC_EXTRA
        end = self._end
        buf[end] = c & 0xFF
        buf[end + 1] = c >> 8
        return self._whole.tobytes()

    def pack(self, *fields: float | int) -> bytes:
        """One complete frame from the fields of `packer` in wire order."""
        self.packer.pack_into(self.buf, PAYLOAD, *fields)
        return self.frame()


# per message id: CRC_EXTRA as the byte the CRC ends with, and the full payload length
_EXTRA: Final[dict[int, bytes]] = {mid: bytes((c.crc_extra,)) for mid, c in mavlink.mavlink_map.items()}
_LENGTH: Final[dict[int, int]] = {mid: cls.unpacker.size for mid, cls in mavlink.mavlink_map.items()}
_LOW_IDS: Final = 512  # the ids below it looked up in lists (b"": an id unknown here)
_EXTRA_LOW: Final[list[bytes]] = [_EXTRA.get(mid, b"") for mid in range(_LOW_IDS)]
_LENGTH_LOW: Final[list[int]] = [_LENGTH.get(mid, 0) for mid in range(_LOW_IDS)]


def split_frames(data: bytes) -> list[tuple[int, int, bytes, int]]:
    """The MAVLink frames of a datagram, every CRC checked first: [(msgid, start, buffer,
    offset)]. A frame's fields are read in place with ``unpack_from(buffer, offset)``: `buffer`
    is the datagram itself, or a copy of a payload that its sender truncated (MAVLink 2 drops
    trailing zeros) zero-padded to the message's full length. Its header is at data[start:].

    Unknown message ids and MAVLink 1 frames are skipped (counted by the caller as unparsed);
    a bad CRC or a truncated frame raises LinkError, because on this link it means corruption
    (before any frame is decoded: a datagram is taken whole or not at all).
    """
    out: list[tuple[int, int, bytes, int]] = []
    n = len(data)
    i = 0
    while i < n:
        magic = data[i]
        if magic == _MAGIC_V2:
            if i + 10 > n:
                raise LinkError("truncated MAVLink 2 header")
            plen = data[i + 1]
            end = i + PAYLOAD + plen
            after = end + 2 + (_SIGNATURE_LEN if data[i + 2] & _IFLAG_SIGNED else 0)
            if after > n:
                raise LinkError("truncated MAVLink 2 frame")
            msgid = data[i + 7] | (data[i + 8] << 8) | (data[i + 9] << 16)
            if msgid < _LOW_IDS:
                extra = _EXTRA_LOW[msgid]
                full = _LENGTH_LOW[msgid]
            else:
                extra = _EXTRA.get(msgid, b"")
                full = _LENGTH.get(msgid, 0)
            if extra:
                # (appending the byte costs less than folding it in by arithmetic on the pure
                # build, where every int above 256 is an allocation)
                c: int = _mcrf4xx(data[i + 1:end] + extra)
                if c != data[end] | (data[end + 1] << 8):
                    raise LinkError(f"bad CRC on message id {msgid}")
                if plen >= full:
                    out.append((msgid, i, data, i + PAYLOAD))
                else:
                    out.append((msgid, i, data[i + PAYLOAD:end] + bytes(full - plen), 0))
            i = after
        elif magic == _MAGIC_V1:
            if i + 1 >= n:
                raise LinkError("truncated MAVLink 1 frame")
            i += 8 + data[i + 1]
        else:
            raise LinkError(f"bad MAVLink start byte 0x{magic:02x} at offset {i}")
    return out


def iter_frames(data: bytes) -> list[tuple[int, int, int, bytes]]:
    """Split a datagram into MAVLink frames, checking each CRC: [(msgid, sysid, compid, payload)]
    (the payload as sent; skipped frames and errors as `split_frames`)."""
    return [(msgid, data[i + 5], data[i + 6], data[i + PAYLOAD:i + PAYLOAD + data[i + 1]])
            for msgid, i, _buf, _off in split_frames(data)]
