"""A fast MAVLink 2 frame codec for the simulator link, from pymavlink's message definitions.

Why hand-rolled: pymavlink's objects cost 6–13 µs per pack/parse (docs/benchmarks.md), a large
share of a 2 ms exchange at 12× real time. The codec here uses pymavlink's message definitions
(struct layout, CRC extra, ids) and pymavlink's CRC, so frames are real MAVLink 2 that any
pymavlink parser reads (tested both ways), with the packers cached and the header prebuilt.
"""

from __future__ import annotations

import struct
from typing import Any

from fastcrc.crc16 import mcrf4xx as _mcrf4xx  # pymavlink's own CRC-16/MCRF4XX dependency
from pymavlink.dialects.v20 import common as mavlink


def crc16(data: bytes) -> int:
    crc: int = _mcrf4xx(data)
    return crc



class LinkError(ValueError):
    """A datagram that is not valid simulator-link MAVLink (bad CRC, truncated, wrong message)."""



_HDR = struct.Struct("<BBBBBBBHB")  # magic, len, incompat, compat, seq, sysid, compid, msgid lo16, hi8
_CRC = struct.Struct("<H")
_MAGIC_V2 = 0xFD
_MAGIC_V1 = 0xFE
_IFLAG_SIGNED = 0x01
_SIGNATURE_LEN = 13


class FrameCodec:
    """Packs and unpacks one message type as MAVLink 2 frames, with pymavlink's layout and CRC.

    Field order is pymavlink's wire order (``ordered_fieldnames``, arrays flattened). Frames are
    sent untruncated (allowed by MAVLink 2); received payloads that a sender truncated are
    zero-padded before unpacking, as the protocol requires.
    """

    __slots__ = (
        "msgid", "crc_extra", "payload", "length", "_extra", "_sysid", "seq",
        "_head", "_tail", "_tail_extra", "_headers",
    )

    def __init__(self, msg_cls: type[Any], sysid: int, compid: int) -> None:
        self.msgid: int = msg_cls.id
        self.crc_extra: int = msg_cls.crc_extra
        self.payload: struct.Struct = msg_cls.unpacker
        self.length: int = msg_cls.unpacker.size
        self._extra = bytes((self.crc_extra,))
        self._sysid = sysid
        self.seq = 0
        self._head: struct.Struct | None = None
        self._tail = b""
        self._tail_extra = self._extra
        # the 9 header bytes after the start byte for each sequence number (only seq varies)
        self._headers = [
            _HDR.pack(_MAGIC_V2, self.length, 0, 0, seq, sysid, compid, self.msgid & 0xFFFF,
                      self.msgid >> 16)[1:]
            for seq in range(256)
        ]

    @property
    def sysid(self) -> int:
        """The MAVLink system id this codec sends as."""
        return self._sysid

    def set_constant_tail(self, head_format: str, tail: tuple[float | int, ...]) -> None:
        """Fix the wire-order fields after the first ones (e.g. ODOMETRY's 42 covariances), so
        `pack_head` packs only the leading fields given by `head_format` (cached bytes for the rest).
        """
        head = struct.Struct(head_format)
        n = len(head.unpack(bytes(head.size)))
        probe = tuple(range(1, n + 1))  # distinct small ints survive float32 exactly
        full = self.payload.pack(*probe, *tail)
        if self.payload.unpack(full)[:n] != probe or head.unpack(full[: head.size]) != probe:
            raise ValueError(f"head format {head_format!r} does not match the message layout")
        full = self.payload.pack(*((0,) * n), *tail)
        self._head = head
        self._tail = full[head.size:]
        self._tail_extra = self._tail + self._extra

    def _header(self) -> bytes:
        """The header after the start byte, with the next sequence number."""
        seq = self.seq
        self.seq = (seq + 1) & 0xFF
        return self._headers[seq]

    def pack(self, *fields: float | int) -> bytes:
        """One complete frame (header, payload, CRC) from the fields in wire order."""
        body = self._header() + self.payload.pack(*fields)
        return b"\xfd" + body + _CRC.pack(crc16(body + self._extra))

    def pack_head(self, *fields: float | int) -> bytes:
        """As `pack`, with only the leading fields; the rest is the constant tail."""
        body = self._header() + self._head.pack(*fields)  # type: ignore[union-attr]
        return b"\xfd" + body + self._tail + _CRC.pack(crc16(body + self._tail_extra))

    def unpack_head(self, payload: bytes) -> tuple[Any, ...]:
        """The leading fields only (see `set_constant_tail`)."""
        head = self._head
        if len(payload) < head.size:  # type: ignore[union-attr]
            payload = payload + bytes(head.size - len(payload))  # type: ignore[union-attr]
        return head.unpack_from(payload)  # type: ignore[union-attr]

    def unpack(self, payload: bytes) -> tuple[Any, ...]:
        """Fields in wire order from a (possibly truncated) payload."""
        if len(payload) < self.length:
            payload = payload + bytes(self.length - len(payload))
        return self.payload.unpack_from(payload)


_EXTRA_BYTE: dict[int, bytes] = {mid: bytes((cls.crc_extra,)) for mid, cls in mavlink.mavlink_map.items()}
_HDR_REST = struct.Struct("<BBBBBBHB")  # the header after the start byte


def iter_frames(data: bytes) -> list[tuple[int, int, int, bytes]]:
    """Split a datagram into MAVLink frames, checking each CRC: [(msgid, sysid, compid, payload)].

    Unknown message ids and MAVLink 1 frames are skipped (counted by the caller as unparsed);
    a bad CRC or a truncated frame raises LinkError, because on this link it means corruption.
    """
    out: list[tuple[int, int, int, bytes]] = []
    n = len(data)
    i = 0
    unpack_hdr = _HDR_REST.unpack_from
    extras = _EXTRA_BYTE
    while i < n:
        magic = data[i]
        if magic == _MAGIC_V2:
            if i + 10 > n:
                raise LinkError("truncated MAVLink 2 header")
            plen, iflags, _cf, _seq, sysid, compid, lo, hi = unpack_hdr(data, i + 1)
            end = i + 10 + plen
            sig = _SIGNATURE_LEN if iflags & _IFLAG_SIGNED else 0
            if end + 2 + sig > n:
                raise LinkError("truncated MAVLink 2 frame")
            msgid = lo | (hi << 16)
            extra = extras.get(msgid)
            if extra is not None:
                if crc16(data[i + 1:end] + extra) != (data[end] | (data[end + 1] << 8)):
                    raise LinkError(f"bad CRC on message id {msgid}")
                out.append((msgid, sysid, compid, data[i + 10:end]))
            i = end + 2 + sig
        elif magic == _MAGIC_V1:
            if i + 1 >= n:
                raise LinkError("truncated MAVLink 1 frame")
            i += 8 + data[i + 1]
        else:
            raise LinkError(f"bad MAVLink start byte 0x{magic:02x} at offset {i}")
    return out
