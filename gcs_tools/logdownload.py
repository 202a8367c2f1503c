"""Pull flight logs off the vehicle with the MAVLink log protocol (LOG_REQUEST_LIST / LOG_ENTRY /
LOG_REQUEST_DATA / LOG_DATA / LOG_REQUEST_END), over any link, lossy ones included.

Why the re-asking: on a lossy link LOG_DATA chunks go missing. The downloader keeps a map of the
90-byte chunks it has; when nothing arrives for `idle_s` it asks again for the missing ranges (at
most `max_ranges` per round: the vehicle queues up to 64), until every chunk of the listed size
is there. The vehicle side is `autopilot.mavlink.logs`; docs/logs.md.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import development as M

CHUNK = 90


class LogDownloadError(RuntimeError):
    pass


@dataclass(frozen=True, slots=True)
class LogEntry:
    id: int
    size: int
    time_utc: int


@dataclass(slots=True)
class DownloadStats:
    size: int
    seconds: float
    requests: int  # LOG_REQUEST_DATA sent (1 + the re-asks)
    chunks: int  # LOG_DATA received (duplicates included)


class LogDownloader:
    """`send(msg)` sends to the vehicle; `recv(timeout)` returns the vehicle's messages that
    arrived within `timeout` s (a possibly empty list)."""

    def __init__(self, send: Callable[[object], None], recv: Callable[[float], list],
                 target: tuple[int, int] = (1, 1), idle_s: float = 0.4, max_ranges: int = 60) -> None:
        self.send = send
        self.recv = recv
        self.target = target
        self.idle_s = idle_s
        self.max_ranges = max_ranges

    def list(self, timeout: float = 5.0, round_s: float = 1.0) -> list[LogEntry]:
        """Every log on the vehicle, oldest first ([] if none). Entries lost on the way are
        asked for again (the ids still missing, as a LOG_REQUEST_LIST range) until the count
        the vehicle gives is in; a list still partial after `timeout` is an error, since it
        would make "the latest" an older flight. A round ends 0.3 s after the last entry, or
        after `round_s` of silence. At 20 % loss each way about half the rounds miss an entry,
        so the rounds are bounded by the time, not by a count."""
        got: dict[int, LogEntry] = {}
        total = None
        first, last = 0, 0xFFFF
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.send(M.MAVLink_log_request_list_message(*self.target, first, last))
            end = min(deadline, time.monotonic() + round_s)
            while time.monotonic() < end:
                for m in self.recv(0.05):
                    if m.get_type() != "LOG_ENTRY":
                        continue
                    if m.num_logs == 0:
                        return []
                    total = m.num_logs
                    got[m.id] = LogEntry(m.id, m.size, m.time_utc)
                    # the rest follow within a few polls: 0.3 s of silence and the ones still
                    # missing were lost
                    end = min(deadline, time.monotonic() + 0.3)
                if total is not None and len(got) >= total:
                    return sorted(got.values(), key=lambda e: e.id)
            if total is not None:  # ask again for the ids not heard (ids are 1..num_logs)
                missing = [i for i in range(1, total + 1) if i not in got]
                first, last = (missing[0], missing[-1]) if missing else (0, 0xFFFF)
        if total is None:
            raise LogDownloadError("no LOG_ENTRY from the vehicle (does it serve logs?)")
        raise LogDownloadError(f"log list incomplete: {len(got)} of {total} entries after "
                               f"{timeout:.0f} s")

    def download(self, entry: LogEntry, timeout: float = 120.0,
                 progress: Callable[[int, int], None] | None = None) -> tuple[bytes, DownloadStats]:
        """The whole log (its listed size) as bytes."""
        n_chunks = (entry.size + CHUNK - 1) // CHUNK
        buf = bytearray(entry.size)
        have = bytearray(n_chunks)  # 1 = chunk received
        missing = n_chunks
        t0 = time.monotonic()
        requests = chunks = 0
        if n_chunks:
            self.send(M.MAVLink_log_request_data_message(*self.target, entry.id, 0, 0xFFFFFFFF))
            requests = 1
        last_rx = time.monotonic()
        while missing:
            now = time.monotonic()
            if now - t0 > timeout:
                self.send(M.MAVLink_log_request_end_message(*self.target))
                raise LogDownloadError(f"log {entry.id}: {missing} of {n_chunks} chunks missing "
                                       f"after {timeout:.0f} s")
            if now - last_rx > self.idle_s:
                requests += self._ask_missing(entry.id, have)
                last_rx = now
            for m in self.recv(0.05):
                if m.get_type() != "LOG_DATA" or m.id != entry.id or m.count == 0:
                    continue
                chunks += 1
                last_rx = time.monotonic()
                k, r = divmod(m.ofs, CHUNK)
                if r or k >= n_chunks or have[k]:
                    continue
                n = min(m.count, entry.size - m.ofs)
                buf[m.ofs:m.ofs + n] = bytes(m.data[:n])
                have[k] = 1
                missing -= 1
                if progress is not None:
                    progress(n_chunks - missing, n_chunks)
        self.send(M.MAVLink_log_request_end_message(*self.target))
        return bytes(buf), DownloadStats(entry.size, time.monotonic() - t0, requests, chunks)

    def _ask_missing(self, log_id: int, have: bytearray) -> int:
        """LOG_REQUEST_DATA for up to `max_ranges` runs of missing chunks; returns how many."""
        sent = 0
        k, n = 0, len(have)
        while k < n and sent < self.max_ranges:
            if have[k]:
                k += 1
                continue
            j = k
            while j < n and not have[j]:
                j += 1
            self.send(M.MAVLink_log_request_data_message(*self.target, log_id, k * CHUNK,
                                                         (j - k) * CHUNK))
            sent += 1
            k = j
        return sent
