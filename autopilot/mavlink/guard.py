"""Exceptions in a service handler, a stream builder or a service's poll: counted, logged once.

Why: one bad value must not end the process that flies the vehicle, and a handler that fails on
every message of a flood must not fill the log either. Each guarded call site records its
exceptions under a name (the message, the stream, the command, the service); the first of each
name is logged with its traceback, the rest are only counted (``counts``; the services' stats,
NAMED_VALUE_FLOAT ``MAV_ERR``).
"""

from __future__ import annotations

import logging

log = logging.getLogger(__name__)


class ErrorCounter:
    """Exceptions by name: call ``record(name)`` inside an ``except`` block."""

    def __init__(self, what: str) -> None:
        self.what = what  # "handler", "stream", ... (the log line's noun)
        self.counts: dict[str, int] = {}

    def record(self, name: str) -> None:
        n = self.counts.get(name, 0)
        self.counts[name] = n + 1
        if n == 0:
            log.exception("%s %s failed (logged once, counted after; the vehicle flies on)",
                          self.what, name)
        else:
            log.debug("%s %s failed again (%d)", self.what, name, n + 1)

    @property
    def total(self) -> int:
        return sum(self.counts.values())
