"""STATUSTEXT: every event and every refusal said in words to every ground station.

Why a queue: events come from anywhere (commander, refused parameter sets, mission errors), and
sending is bounded per poll so a burst of events cannot delay a control tick. Text longer than
the 50-character field is split into chunks with a shared ``id`` and ``chunk_seq``, as MAVLink 2
specifies, so QGroundControl reassembles it.

Why three queues (docs/safety.md, "Hostile load"): a ground station can make the vehicle say
things (an answer to each bad request), so a flood of answers must never hide what the vehicle
itself says. Lines go to one of three bounded queues, sent highest first:

- URGENT: the vehicle's own events (failsafes, mode changes, arming: ``event``) and anything of
  severity CRITICAL or worse; never dropped for the others.
- WARN: ERROR and WARNING (mostly refusals of requests).
- LOW: NOTICE, INFO, DEBUG.

A line repeating the last one waiting in its queue is not queued again (``coalesced``); a full
queue drops its own oldest line (``dropped``), never one of a higher queue.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from collections.abc import Callable

from pymavlink.dialects.v20 import development as mavlink

from .outbox import Outbox

log = logging.getLogger(__name__)

CHUNK = 50  # STATUSTEXT.text is char[50]
MAX_QUEUE = 64  # lines per queue (URGENT); WARN and LOW hold MAX_QUEUE // 2
#: an answer to a bad request (``refusal``) is said at most once per this many seconds per kind
REFUSAL_EVERY_S = 1.0
URGENT, WARN, LOW = 0, 1, 2


def tier_of(severity: int, event: bool) -> int:
    """The queue of a line: URGENT for the vehicle's events and CRITICAL or worse."""
    if event or severity <= mavlink.MAV_SEVERITY_CRITICAL:
        return URGENT
    if severity <= mavlink.MAV_SEVERITY_WARNING:
        return WARN
    return LOW


class StatusTextService:
    """Queues of (severity, text) lines sent as STATUSTEXT, a few per poll, urgent first."""

    def __init__(self, outbox: Outbox, per_poll: int = 2) -> None:
        self._out = outbox
        self._queues: tuple[deque[tuple[int, str]], ...] = (
            deque(), deque(), deque())
        self._limits = (MAX_QUEUE, MAX_QUEUE // 2, MAX_QUEUE // 2)
        self._per_poll = per_poll
        self._next_id = 1
        self.sent = 0
        self.dropped = 0
        self.coalesced = 0
        #: per queue (URGENT, WARN, LOW): lines dropped because that queue was full
        self.dropped_by_tier = [0, 0, 0]
        self.refusals_quiet = 0  # refusals only counted (another of their kind said < 1 s ago)
        self._refusal_t: dict[str, tuple[float, int]] = {}  # kind → (said at, quiet since)
        self._refusal_sev: dict[str, int] = {}  # kind → severity of its last refusal
        self.clock: Callable[[], float] = time.monotonic
        #: called with (severity, text) of every line said (the flight's ULog logs them)
        self.listeners: list[Callable[[int, str], None]] = []

    def say(self, severity: int, text: str, event: bool = False) -> None:
        """Queue one line (severity a MAV_SEVERITY value; ``event`` for the vehicle's own
        events: failsafes, mode changes, arming)."""
        sev, line = int(severity), str(text)
        tier = tier_of(sev, event)
        q = self._queues[tier]
        if q and q[-1] == (sev, line):  # the same line just queued, not sent yet: once is enough
            # (only the last: "Mode Hold", "Mode Position", "Mode Hold" must stay three lines)
            self.coalesced += 1
            return
        if len(q) >= self._limits[tier]:
            q.popleft()
            self.dropped += 1
            self.dropped_by_tier[tier] += 1
        q.append((sev, line))
        log.info("STATUSTEXT[%d] %s", sev, line)
        for fn in self.listeners:
            fn(sev, line)

    def refusal(self, kind: str, text: str, severity: int = mavlink.MAV_SEVERITY_WARNING) -> None:
        """The answer to a bad request, said at most every REFUSAL_EVERY_S per ``kind`` (e.g.
        "param read"): a flood of bad requests costs a counter, not a line each; the next line
        of the kind says how many were kept quiet (or, if none comes, ``poll`` does once the
        second is over: "param read: 12 more refused")."""
        now = self.clock()
        last, quiet = self._refusal_t.get(kind, (-1e18, 0))
        if now - last < REFUSAL_EVERY_S:
            self.refusals_quiet += 1
            self._refusal_t[kind] = (last, quiet + 1)
            self._refusal_sev[kind] = severity
            return
        if len(self._refusal_t) > 64:  # kinds are a handful of literals; a bound anyway
            self._refusal_t.clear()
            self._refusal_sev.clear()
        self._refusal_t[kind] = (now, 0)
        self._refusal_sev.pop(kind, None)
        self.say(severity, f"{text} (+{quiet} more)" if quiet else text)

    def event(self, severity: int, text: str) -> None:
        """One of the vehicle's own events (URGENT: never hidden by answers to requests)."""
        self.say(severity, text, event=True)

    def info(self, text: str) -> None:
        self.say(mavlink.MAV_SEVERITY_INFO, text)

    def warning(self, text: str) -> None:
        self.say(mavlink.MAV_SEVERITY_WARNING, text)

    def error(self, text: str) -> None:
        self.say(mavlink.MAV_SEVERITY_ERROR, text)

    def pending(self) -> list[tuple[int, str]]:
        """The lines waiting, in the order they will be sent."""
        return [line for q in self._queues for line in q]

    def _flush_refusals(self) -> None:
        """Say how many refusals of a kind were kept quiet once its second is over, so a flood
        that stops is still reported whole (not only at its kind's next refusal)."""
        now = self.clock()
        for kind, sev in list(self._refusal_sev.items()):
            last, quiet = self._refusal_t.get(kind, (now, 0))
            if now - last >= REFUSAL_EVERY_S:
                del self._refusal_sev[kind]
                self._refusal_t[kind] = (now, 0)
                self.say(sev, f"{kind}: {quiet} more refused")

    def poll(self) -> None:
        if self._refusal_sev:
            self._flush_refusals()
        for _ in range(self._per_poll):
            q = next((q for q in self._queues if q), None)
            if q is None:
                return
            sev, text = q.popleft()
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
