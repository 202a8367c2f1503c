"""Which source the simulator serves: one autopilot at a time (docs/architecture.md, "Simulator link").

Why: the link used to answer whoever spoke last, so any local process that sent a HEARTBEAT and
answered each HIL_SENSOR took the vehicle over (it tumbled within 1.5 s). Now the first
autopilot that speaks (a HEARTBEAT or HIL_ACTUATOR_CONTROLS) is *the* peer; every other source
is a stranger and is ignored until the peer is **gone**: nothing heard from it for
`gone_after_s` (default 2 s, `coax-sim --peer-timeout`). Then the next source that speaks takes
over, which is how a restarted autopilot (a new UDP port) continues the held flight. A gate
with `only` set (`coax-sim --autopilot-port`, which `coax-sitl` passes) serves that address
and no other, ever: no start-up race, no take-over after a silence.

Strangers are reported one line each (first datagram of a new address, at most `MAX_NAMED`
addresses), plus at most one summary line per `summary_s` of how many datagrams were ignored:
a flood cannot flood the log.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

Addr = tuple[str, int]

#: strangers named one line each; beyond that only the periodic summary counts them
MAX_NAMED = 32


class Verdict(Enum):
    PEER = "peer"  # the served autopilot
    FIRST = "first"  # no autopilot yet: this one is now the peer
    TAKEOVER = "takeover"  # the old peer is gone: this one is now the peer
    STRANGER = "stranger"  # ignored


@dataclass
class PeerGate:
    """The served peer and the bookkeeping of ignored strangers (no I/O: the server logs)."""

    gone_after_s: float = 2.0
    summary_s: float = 10.0
    only: Addr | None = None  # the one autopilot address served (None: the first that speaks)
    peer: Addr | None = None
    last_heard: float = -math.inf
    ignored: int = 0  # datagrams from strangers, in total
    _named: set[Addr] = field(default_factory=set)
    _since_summary: int = 0
    _next_summary: float = -math.inf  # -inf: no stranger yet

    def __post_init__(self) -> None:
        if not (math.isfinite(self.gone_after_s) and self.gone_after_s > 0):
            raise ValueError(f"--peer-timeout must be > 0 s, got {self.gone_after_s!r}")

    def gone(self, now: float) -> bool:
        """No peer, or nothing heard from it for `gone_after_s`."""
        return self.peer is None or now - self.last_heard >= self.gone_after_s

    def admit(self, addr: Addr, now: float) -> Verdict:
        """Classify a datagram from `addr` that speaks the autopilot's side of the link."""
        if addr == self.peer:
            self.last_heard = now
            return Verdict.PEER
        if (self.only is None or addr == self.only) and self.gone(now):
            first = self.peer is None
            self.peer = addr
            self.last_heard = now
            self._named.discard(addr)
            return Verdict.FIRST if first else Verdict.TAKEOVER
        self.ignored += 1
        self._since_summary += 1
        if self._next_summary == -math.inf:  # the first stranger is named, not summed up
            self._next_summary = now + self.summary_s
        return Verdict.STRANGER

    def heard(self, addr: Addr, now: float) -> None:
        """Any datagram from the peer keeps it alive (e.g. a stale or malformed one)."""
        if addr == self.peer:
            self.last_heard = now

    def name_stranger(self, addr: Addr) -> bool:
        """True the first time a stranger's address is seen (the server logs it once)."""
        if addr in self._named or len(self._named) >= MAX_NAMED:
            return False
        self._named.add(addr)
        return True

    def summary_due(self, now: float) -> int:
        """Strangers' datagrams ignored since the last summary, when a summary is due, else 0."""
        if self._since_summary == 0 or now < self._next_summary:
            return 0
        n = self._since_summary
        self._since_summary = 0
        self._next_summary = now + self.summary_s
        return n
