"""STATUSTEXT: every event and every refusal said in words to every ground station.

Why a queue: events come from anywhere (commander, refused parameter sets, mission errors), and
sending is bounded per poll so a burst of events cannot delay a control tick. Text longer than
the 50-character field is split into chunks with a shared ``id`` and ``chunk_seq``, as MAVLink 2
specifies, so QGroundControl reassembles it.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable

from pymavlink.dialects.v20 import development as mavlink

from .outbox import Outbox

log = logging.getLogger(__name__)

CHUNK = 50  # STATUSTEXT.text is char[50]
MAX_QUEUE = 64


class StatusTextService:
    """Queue of (severity, text) lines sent as STATUSTEXT, a few per poll."""

    def __init__(self, outbox: Outbox, per_poll: int = 2) -> None:
        self._out = outbox
        self._q: deque[tuple[int, str]] = deque(maxlen=MAX_QUEUE)
        self._per_poll = per_poll
        self._next_id = 1
        self.sent = 0
        self.dropped = 0
        #: called with (severity, text) of every line said (the flight's ULog logs them)
        self.listeners: list[Callable[[int, str], None]] = []

    def say(self, severity: int, text: str) -> None:
        """Queue one line (severity a MAV_SEVERITY value)."""
        if len(self._q) == self._q.maxlen:
            self.dropped += 1
        self._q.append((int(severity), str(text)))
        log.info("STATUSTEXT[%d] %s", severity, text)
        for fn in self.listeners:
            fn(int(severity), str(text))

    def info(self, text: str) -> None:
        self.say(mavlink.MAV_SEVERITY_INFO, text)

    def warning(self, text: str) -> None:
        self.say(mavlink.MAV_SEVERITY_WARNING, text)

    def error(self, text: str) -> None:
        self.say(mavlink.MAV_SEVERITY_ERROR, text)

    def poll(self) -> None:
        for _ in range(self._per_poll):
            if not self._q:
                return
            sev, text = self._q.popleft()
            for m in self.encode(sev, text):
                self._out.broadcast(m)
            self.sent += 1

    def encode(self, severity: int, text: str) -> list:
        """STATUSTEXT messages for one line (several chunks when longer than 50 chars)."""
        raw = text.encode("utf-8", "replace")
        if len(raw) <= CHUNK:
            return [mavlink.MAVLink_statustext_message(severity, raw, 0, 0)]
        tid = self._next_id
        self._next_id = self._next_id % 65535 + 1
        chunks = [raw[i : i + CHUNK] for i in range(0, len(raw), CHUNK)]
        if len(raw) % CHUNK == 0:
            chunks.append(b"")  # an empty chunk marks the end when the last one is full
        return [
            mavlink.MAVLink_statustext_message(severity, c, tid, i) for i, c in enumerate(chunks)
        ]
