"""A streaming ULog writer: whole records appended to a byte buffer the caller flushes.

Why our own: pyulog reads ULog (its `write_ulog` rewrites a whole parsed log held in memory), and
no maintained package on PyPI streams one while flying. The format is PX4's ULog file format
(docs/logs.md): a 16-byte header, then records of `uint16 size | uint8 type | payload`, little
endian. The definitions section (flag bits 'B', formats 'F', information 'I' / 'M', initial
parameters 'P') must come before the first subscription 'A'; after it come data 'D', logged
strings 'L', parameter changes 'P' and sync markers 'S'.

Every method appends one or more *complete* records to `buf`, so whatever prefix of `buf` the
caller has written out is a readable ULog (docs/logs.md, crash safety).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

HEADER_MAGIC = b"ULog\x01\x12\x35"
FILE_VERSION = 1
#: the sync record's payload: a reader that lost its place searches for it
SYNC_MAGIC = bytes((0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12))

#: ULog type name → struct code (bool packed as a byte: callers pass 0/1)
TYPE_CODES: dict[str, str] = {
    "int8_t": "b", "uint8_t": "B", "int16_t": "h", "uint16_t": "H", "int32_t": "i",
    "uint32_t": "I", "int64_t": "q", "uint64_t": "Q", "float": "f", "double": "d",
    "bool": "B", "char": "c",
}

_HDR = struct.Struct("<HB")


def _field_code(ftype: str) -> tuple[str, int]:
    """'float[4]' → ('f', 4); 'uint64_t' → ('Q', 1)."""
    if ftype.endswith("]"):
        base, n = ftype[:-1].split("[")
        return TYPE_CODES[base], int(n)
    return TYPE_CODES[ftype], 1


def unsubscribed_pack(*values: Any) -> bytes:
    raise RuntimeError("ULog topic packed before it was subscribed")


class Topic:
    """One subscription: a format (name + fields) and its data record layout.

    `fields` excludes the leading ``uint64_t timestamp`` every ULog data format starts with.
    Once subscribed, `pack(timestamp_us, *values)` gives one complete 'D' record (array fields
    flattened): a C-level partial of the record's struct, the cheapest call per tick.
    """

    def __init__(self, name: str, fields: Sequence[tuple[str, str]], multi_id: int = 0,
                 msg_id: int = -1) -> None:
        self.name = name
        self.fields = fields  # (ULog type, field name)
        self.multi_id = multi_id
        self.msg_id = msg_id
        codes = "".join(c * n for c, n in (_field_code(t) for t, _ in fields))
        self.n_values = len(codes)
        self.record = struct.Struct("<HBHQ" + codes)
        self.pack: Callable[..., bytes] = unsubscribed_pack

    def __repr__(self) -> str:
        return f"Topic({self.name!r}, multi_id={self.multi_id}, msg_id={self.msg_id})"

    @property
    def format_text(self) -> str:
        return f"{self.name}:uint64_t timestamp;" + "".join(f"{t} {n};" for t, n in self.fields)


def _rec(kind: bytes, payload: bytes) -> bytes:
    if len(payload) > 0xFFFF:
        raise ValueError(f"ULog record of {len(payload)} bytes (at most 65535)")
    return _HDR.pack(len(payload), kind[0]) + payload


def _info_value(value: str | int | float) -> tuple[str, bytes]:
    """(ULog type, encoded value) of an information / parameter value."""
    if isinstance(value, str):
        b = value.encode("utf-8")
        return f"char[{len(b)}]", b
    if isinstance(value, bool) or isinstance(value, int):
        return "int32_t", struct.pack("<i", int(value))
    return "float", struct.pack("<f", float(value))


class ULogWriter:
    """Appends ULog records to `buf` (see module docstring for the order rules)."""

    def __init__(self, buf: bytearray | None = None) -> None:
        self.buf = buf if buf is not None else bytearray()
        self._topics: list[Topic] = []
        self._formats: set[str] = set()
        self._in_data = False

    # -- header and definitions -----------------------------------------------------------
    def start(self, timestamp_us: int) -> None:
        """File header (timestamp = the logging start, µs) and the flag bits (none set: no
        appended data, no default parameters)."""
        self.buf += HEADER_MAGIC + bytes((FILE_VERSION,)) + struct.pack("<Q", timestamp_us)
        self.buf += _rec(b"B", bytes(16) + struct.pack("<3Q", 0, 0, 0))

    def define(self, topic: Topic) -> None:
        """The topic's format record (once per name)."""
        if self._in_data:
            raise RuntimeError("ULog formats belong in the definitions section")
        if topic.name not in self._formats:
            self._formats.add(topic.name)
            self.buf += _rec(b"F", topic.format_text.encode("ascii"))

    def info(self, key: str, value: str | int | float) -> None:
        """An information record ('I'): ``sys_name``, ``ver_sw``, ..."""
        t, v = _info_value(value)
        k = f"{t} {key}".encode("ascii")
        self.buf += _rec(b"I", bytes((len(k),)) + k + v)

    def info_multiple(self, key: str, chunks: Sequence[str]) -> None:
        """An information value in several records ('M', is_continued set after the first)."""
        for i, chunk in enumerate(chunks):
            t, v = _info_value(chunk)
            k = f"{t} {key}".encode("ascii")
            self.buf += _rec(b"M", bytes((1 if i else 0, len(k))) + k + v)

    def parameter(self, name: str, value: int | float) -> None:
        """A parameter ('P'): its initial value in the definitions section, a change after the
        first subscription. Integers as int32_t, the rest as float (PX4's two types)."""
        t, v = _info_value(value if isinstance(value, (int, float)) else float(value))
        k = f"{t} {name}".encode("ascii")
        self.buf += _rec(b"P", bytes((len(k),)) + k + v)

    # -- data section -----------------------------------------------------------------------
    def subscribe(self, topic: Topic) -> Topic:
        """Add-logged record ('A'): assigns the topic its msg_id; ends the definitions."""
        if topic.name not in self._formats:
            self.define(topic)
        self._in_data = True
        topic.msg_id = len(self._topics)
        topic.pack = partial(topic.record.pack, topic.record.size - 3, 0x44, topic.msg_id)
        self._topics.append(topic)
        name = topic.name.encode("ascii")
        self.buf += _rec(b"A", struct.pack("<BH", topic.multi_id, topic.msg_id) + name)
        return topic

    def data(self, topic: Topic, timestamp_us: int, *values: Any) -> None:
        """One data record ('D'): the values in the topic's field order, arrays flattened."""
        self.buf += topic.pack(timestamp_us, *values)

    def log(self, level: int, timestamp_us: int, text: str) -> None:
        """A logged string ('L'); level 0..7 as MAVLink/syslog severities, stored as ASCII '0'..'7'
        as PX4 does."""
        lv = 0x30 + min(7, max(0, int(level)))
        self.buf += _rec(b"L", struct.pack("<BQ", lv, timestamp_us) + text.encode("utf-8", "replace"))

    def sync(self) -> None:
        self.buf += _rec(b"S", SYNC_MAGIC)

    def dropout(self, duration_ms: int) -> None:
        """A dropout record ('O'): data of that long was lost (the writer fell behind)."""
        self.buf += _rec(b"O", struct.pack("<H", min(0xFFFF, max(0, int(duration_ms)))))
