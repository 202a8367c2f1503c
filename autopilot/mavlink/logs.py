"""Log download (the MAVLink log protocol, as QGroundControl's log page and MAVProxy's ``log``
module use it): the flights' ``.ulg`` files in the log directory, served over the link the request
came on.

- LOG_REQUEST_LIST(start, end) → one LOG_ENTRY per log in [start, end] (ids 1…N, oldest first,
  ``end = 0xFFFF`` = the last), or one entry with ``num_logs = 0`` when there is none.
- LOG_REQUEST_DATA(id, ofs, count) → LOG_DATA chunks of ≤ 90 bytes from ofs; a chunk with
  ``count = 0`` says "end of file" when the range reaches it (or starts beyond it). Requests for the
  same log queue up (MAVProxy re-asks up to 20 missing ranges at once; a lossy link loses some of
  every kind), a request for another log replaces them.
- LOG_REQUEST_END stops sending; LOG_ERASE deletes every flight's files, refused while armed
  (the flight being written is one of them) with a STATUSTEXT.

Bounded per poll (the services' budget rule, `autopilot.mavlink.services`): at most `per_poll`
LOG_ENTRY messages, and LOG_DATA chunks up to `bulk_per_poll` on the ground (`per_poll` while
armed: the flight comes first) and within `send_budget_s` of wall time, read from the file
`SLICE` chunks at a time. The chunks go out as PX4 sends them over UDP, several frames to a
datagram, packed by the link's fast frame codec (`Link.send_bulk`); a full socket buffer stops
a poll's sending where it is (the rest at the next poll).

Why the time budget and `download_link`: a client such as MAVSDK's log_files asks for 128
chunks (11.5 KB), waits for all of them, then asks for the next: the rate is one request per
round trip (11.5 ms at 1 MB/s), and a request that waits for the next full services pass waits
up to 5 ms of it.
So while a download is under way on the ground the loop reads that one link and sends its
chunks every control tick, after the tick's controls went out (`MavlinkServices.poll_downloads`),
each pass bounded by `send_budget_s`, and not at all while the loop is late (the simulator's
next exchange already waiting: `GcsServices.service`). docs/logs.md.
"""

from __future__ import annotations

import logging
import os
import struct
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pymavlink.dialects.v20 import development as mavlink

from .links import Link, Peer
from .outbox import Outbox
from .statustext import StatusTextService

log = logging.getLogger(__name__)
M = mavlink

CHUNK = 90  # LOG_DATA.data is uint8_t[90]
MAX_QUEUED = 64  # pending data ranges per download
BULK_PER_POLL = 192  # LOG_DATA chunks per poll on the ground (16 datagrams of 12)
SLICE = 48  # chunks per file read and per send_bulk call (4 datagrams), between clock checks
#: wall time a poll may spend sending LOG_DATA [s], about a third of a 500 Hz tick period: the
#: chunks go out after the tick's controls, and a pass ends at the first check (every SLICE
#: chunks) past it
SEND_BUDGET_S = 0.0007
#: a download counts as under way this long after its last LOG_REQUEST_DATA [s] (the client's
#: next request is read every tick meanwhile, not at the next services pass)
ACTIVE_S = 0.5
_DATA_ROW = struct.Struct("<IHB90s")  # LOG_DATA's wire order (ofs, id, count, data): bytes as one field
#: an unknown log id rescans the directory at most this often [s]: a flood of bad ids costs a
#: lookup each, not a directory scan each (docs/safety.md, "Hostile load")
RESCAN_EVERY_S = 1.0
LOG_SUFFIX = ".ulg"
SIBLINGS = (".ulg", ".tlog", ".csv", ".csv.gz")  # a flight's files, erased together


@dataclass(slots=True)
class LogFile:
    id: int
    path: Path
    size: int
    time_utc: int


@dataclass(slots=True)
class _Range:
    link: Link
    peer: Peer
    log_id: int
    ofs: int
    end: int  # exclusive (ofs + count)
    asked: float = 0.0  # LogService.timer() when the request came


class LogService:
    """LOG_* handlers and the bounded sender (see module docstring)."""

    def __init__(self, log_dir: str | Path | None, outbox: Outbox, text: StatusTextService,
                 armed: Callable[[], bool], per_poll: int = 12,
                 bulk_per_poll: int = BULK_PER_POLL, send_budget_s: float = SEND_BUDGET_S) -> None:
        self.dir = Path(log_dir) if log_dir is not None else None
        self._out = outbox
        self._text = text
        self._armed = armed
        self.per_poll = per_poll
        self.bulk_per_poll = bulk_per_poll
        self.send_budget_s = send_budget_s
        self.timer: Callable[[], float] = time.perf_counter  # the send budget's clock
        self._active: tuple[Link, float] | None = None  # the link of the last data request, when
        #: request → its last chunk sent [s], per range served since the last end of file (said
        #: in the log at the end of each file: how long a client waited on us, docs/logs.md)
        self.serve_times: list[float] = []
        self.deferred = 0  # per-tick download passes skipped: the loop was late (since the last file)
        self._logs: list[LogFile] = []
        self._entries: deque[tuple[Link, Peer, LogFile | None]] = deque()
        self._ranges: deque[_Range] = deque()
        self._fd: tuple[int, int] | None = None  # (log id, open fd)
        self.sent_data = 0
        self.bad_ids = 0  # LOG_REQUEST_DATA for a log that does not exist
        self.scans = 0  # directory scans (a list request, an unknown id at most once a second)
        self.clock: Callable[[], float] = time.monotonic
        self._scanned = -1e18  # clock of the last rescan for an unknown id
        self.handlers = {
            "LOG_REQUEST_LIST": self._on_list,
            "LOG_REQUEST_DATA": self._on_data,
            "LOG_REQUEST_END": self._on_end,
            "LOG_ERASE": self._on_erase,
        }

    # -- the files ------------------------------------------------------------------------------
    def scan(self) -> list[LogFile]:
        """The stored logs, oldest first (modification time, then name), ids from 1."""
        self.scans += 1
        if self.dir is None or not self.dir.is_dir():
            self._logs = []
            return []
        found = []
        for e in os.scandir(self.dir):
            if e.name.endswith(LOG_SUFFIX) and e.is_file():
                st = e.stat()
                found.append((st.st_mtime, e.name, st.st_size))
        found.sort()
        self._logs = [LogFile(i + 1, self.dir / name, size, int(mt))
                      for i, (mt, name, size) in enumerate(found)]
        return self._logs

    def _log(self, log_id: int) -> LogFile | None:
        for lf in self._logs:
            if lf.id == log_id:
                return lf
        return None

    # -- handlers -------------------------------------------------------------------------------
    def _on_list(self, link: Link, peer: Peer, msg) -> None:
        logs = self.scan()
        self._entries.clear()
        if not logs:
            self._entries.append((link, peer, None))
            return
        last = len(logs) if msg.end == 0xFFFF else min(msg.end, len(logs))
        for lf in logs[max(1, msg.start) - 1:last]:
            self._entries.append((link, peer, lf))

    def _on_data(self, link: Link, peer: Peer, msg) -> None:
        if self._log(msg.id) is None and self.clock() - self._scanned >= RESCAN_EVERY_S:
            self._scanned = self.clock()
            self.scan()  # a client that listed before this process started
        lf = self._log(msg.id)
        if lf is None:
            self.bad_ids += 1
            self._text.refusal("log data", f"Log {msg.id} does not exist")
            return
        if self._ranges and self._ranges[0].log_id != msg.id:
            self._ranges.clear()
        if len(self._ranges) >= MAX_QUEUED:
            self._ranges.popleft()
        end = msg.ofs + msg.count if msg.count else msg.ofs
        self._ranges.append(_Range(link, peer, msg.id, msg.ofs, min(end, 1 << 40), self.timer()))
        self._active = (link, self.clock())

    def download_link(self) -> Link | None:
        """The link a download is under way on, on the ground (chunks queued, or a data request
        within ACTIVE_S); None otherwise, and always while armed."""
        if self._active is None or self._armed():
            return None
        link, at = self._active
        if self._ranges or self.clock() - at < ACTIVE_S:
            return link
        self._active = None
        return None

    def _on_end(self, link: Link, peer: Peer, msg) -> None:
        self._ranges.clear()
        self._active = None
        self._close()

    def _on_erase(self, link: Link, peer: Peer, msg) -> None:
        if self._armed():
            self._text.warning("Log erase refused: armed (the flight's log is being written)")
            return
        self._ranges.clear()
        self._close()
        n = 0
        for lf in self.scan():
            for ext in SIBLINGS:
                p = lf.path.with_suffix(ext)
                try:
                    p.unlink()
                    n += ext == LOG_SUFFIX
                except FileNotFoundError:
                    pass
                except OSError as e:
                    self._text.error(f"Log erase: {p.name}: {e.strerror}")
        self.scan()
        self._text.info(f"Erased {n} logs")

    # -- the bounded sender -------------------------------------------------------------------
    def poll(self) -> None:
        budget = self.per_poll
        n = len(self._logs)
        while self._entries and budget > 0:
            link, peer, lf = self._entries.popleft()
            if lf is None:
                m = M.MAVLink_log_entry_message(0, 0, 0, 0, 0)
            else:
                m = M.MAVLink_log_entry_message(lf.id, n, n, lf.time_utc, lf.size)
            self._out.reply(link, peer, m)
            budget -= 1
        # the entries sent count against the chunks too (one budget of messages per poll)
        budget = (self.per_poll if self._armed() else self.bulk_per_poll) - (self.per_poll - budget)
        if not self._ranges or budget <= 0:
            return
        deadline = self.timer() + self.send_budget_s
        while self._ranges and budget > 0:
            budget = self._send_data(self._ranges[0], budget)
            if self.timer() >= deadline:
                break

    def _send_data(self, r: _Range, budget: int) -> int:
        """Send up to min(`budget`, SLICE) chunks of the range (one read); return the budget
        left (0: the link took no more this poll)."""
        fd = self._open(r.log_id)
        if fd is None:
            self._ranges.popleft()
            return budget
        size = os.fstat(fd).st_size
        stop = min(r.end, size)
        want = min(stop - r.ofs, min(budget, SLICE) * CHUNK) if r.ofs < stop else 0
        data = os.pread(fd, want, r.ofs) if want > 0 else b""
        ofs, log_id = r.ofs, r.log_id
        rows = [(ofs + i, log_id, len(part), part)
                for i, part in ((i, data[i:i + CHUNK]) for i in range(0, len(data), CHUNK))]
        sent = self._out.reply_bulk(r.link, r.peer, M.MAVLink_log_data_message, _DATA_ROW, rows,
                                    _data_message) if rows else 0
        self.sent_data += sent
        budget -= sent
        if sent < len(rows):  # the link is full: this chunk and the rest at the next poll
            r.ofs = rows[sent][0]
            return 0
        r.ofs += len(data)
        if r.ofs >= stop:
            if r.ofs >= size and len(data) % CHUNK == 0:  # no short chunk said "end"
                if budget == 0:
                    return 0  # the end-of-file chunk at the next poll
                self._reply(r, r.ofs, b"")  # end of file: a chunk of 0 bytes
                budget -= 1
            self._ranges.popleft()
            self._served(r, size)
        return budget

    def _served(self, r: _Range, size: int) -> None:
        """A range is sent: keep its serve time; at the end of the file, say them once."""
        times = self.serve_times
        if len(times) < 100_000:
            times.append(self.timer() - r.asked)
        if r.ofs >= size and times:
            times.sort()
            log.info("log %d: sent to its end (%d B); %d requests, request to its last chunk "
                     "sent %.2f ms (median), %.2f ms (max); %d tick passes left out (the loop was "
                     "late)", r.log_id, size, len(times), times[len(times) // 2] * 1e3,
                     times[-1] * 1e3, self.deferred)
            times.clear()
            self.deferred = 0

    def _reply(self, r: _Range, ofs: int, part: bytes) -> None:
        buf = part + bytes(CHUNK - len(part))
        self._out.reply(r.link, r.peer, M.MAVLink_log_data_message(r.log_id, ofs, len(part), buf))
        self.sent_data += 1

    def _open(self, log_id: int) -> int | None:
        if self._fd is not None and self._fd[0] == log_id:
            return self._fd[1]
        self._close()
        lf = self._log(log_id)
        if lf is None:
            return None
        try:
            fd = os.open(lf.path, os.O_RDONLY)
        except OSError as e:
            self._text.error(f"Log {log_id}: {e.strerror}")
            return None
        self._fd = (log_id, fd)
        return fd

    def _close(self) -> None:
        if self._fd is not None:
            os.close(self._fd[1])
            self._fd = None

    def close(self) -> None:
        self._close()


def _data_message(ofs: int, log_id: int, count: int, part: bytes):
    """A row of `_DATA_ROW` as pymavlink's message (Link.send_bulk's slow path)."""
    return M.MAVLink_log_data_message(log_id, ofs, count, part + bytes(CHUNK - len(part)))
