"""Per-flight logs: a ULog (.ulg) of PX4-named topics, a MAVLink telemetry log (.tlog) of the
ground-station traffic and, on request, a CSV with one row per control tick.

A flight starts at arming and ends at disarming. Files go to the logs directory as
``<UTC date_time>_sys<ID>_<N>.ulg``, ``.tlog`` and ``.csv`` (N counts flights of this process; an
existing name is never overwritten). The ULog is the default record; the CSV (≈ 3× larger,
docs/logs.md) is written only with ``csv=True``: `coax-autopilot --csv`, and always by the
scenario tools (`sitl_tools.inprocess`, `sitl_tools.scenario_pilot`), whose metrics read it;
``csv_gzip=True`` (`--csv-gz`) writes it gzip-compressed instead, as ``.csv.gz``.

- ``.ulg``: the record for the field's tools (PX4 Flight Review, PlotJuggler, pyulog, QGC's log
  download): the topics of `autopilot.ulog.topics`, written when the flight log is given a
  `FlightTopics` (docs/logs.md). The ULog writer appends only whole records, and a sync record at
  every flush, so what reached the disk is readable.

- ``.tlog``: the format pymavlink's `mavutil.mavlink_connection` and MAVExplorer read: for every
  packet, an 8-byte big-endian timestamp (µs since the Unix epoch, wall clock) followed by the raw
  MAVLink packet, for traffic in both directions.
- ``.csv``: a header row (`autopilot.loop.ROW_COLUMNS`) then one row per control tick, floats in
  shortest round-trip form (`repr`: exact, so a flight can be replayed and compared bit for bit;
  ≈ 33 µs per row, after the controls went out), internal frame (NWU world, FLU body).
  ``.csv.gz``: the same text as one gzip stream, compressed in the writer thread (level 1:
  ≈ 2.4× smaller, ≈ 0.4 s of CPU per simulated minute, never in a control tick); every flush is
  a zlib sync flush, so what reached the disk decompresses up to the last flush even without
  the gzip trailer a killed autopilot never wrote (`gcs_tools.plots.open_flight_csv` reads it).

Why buffered in memory and handed, at least every `flush_s` (default 0.5 s), in whole records to
a writer thread: a killed autopilot loses at most that much (plus what the thread had not yet
written), a record is never split between two writes, so the file always ends on a record
boundary (readable after SIGKILL), and a slow disk (writeback throttling, fsync) never stalls a
control tick (measured: 40–100 ms stalls in real time when the loop wrote itself). Buffers in
the kernel survive the process; fsync is done only at the end of a flight.
"""

from __future__ import annotations

import logging
import os
import queue
import struct
import threading
import time
import zlib
from collections.abc import Sequence

from autopilot.loop import ROW_COLUMNS
from autopilot.ulog.topics import FlightTopics

log = logging.getLogger(__name__)

_TLOG_TS = struct.Struct(">Q")
GZIP_LEVEL = 1  # zlib level of a .csv.gz: ≈ 2.4× smaller than the text at ≈ 7 MB/s per core


def _row_format(columns: Sequence[str]) -> str:
    return ",".join("%s" if c == "mode" else "%r" for c in columns) + "\n"


class _Writer:
    """The one thread that does the file I/O, so a slow disk never stalls a control tick.

    The loop hands over whole-record chunks; the thread writes each with `os.write` (the GIL is
    released during the syscall) and does the fsync + close at the end of a flight.
    """

    def __init__(self) -> None:
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self._t = threading.Thread(target=self._run, name="flightlog-writer", daemon=True)
        self._t.start()
        self.errors = 0

    def write(self, fd: int, data: bytes, z: zlib._Compress | None = None) -> None:
        """Append `data` to `fd`; with a compressor `z`, its output up to a sync flush."""
        self._q.put((fd, data, z))

    def close_fd(self, fd: int, z: zlib._Compress | None = None) -> None:
        """Finish `z`'s stream (the gzip trailer), fsync and close `fd`."""
        self._q.put((fd, None, z))

    def drain(self) -> None:
        """Block until everything handed over so far is written."""
        done = threading.Event()
        self._q.put((-1, done, None))
        done.wait()

    def stop(self) -> None:
        self._q.put(None)
        self._t.join()

    def _run(self) -> None:
        while True:
            item = self._q.get()
            if item is None:
                return
            fd, data, z = item
            try:
                if fd < 0:
                    data.set()
                elif data is None:
                    try:
                        if z is not None:
                            self._write_all(fd, z.flush(zlib.Z_FINISH))
                        os.fsync(fd)
                    finally:
                        os.close(fd)
                else:
                    if z is not None:  # zlib releases the GIL while it compresses
                        data = z.compress(data) + z.flush(zlib.Z_SYNC_FLUSH)
                    self._write_all(fd, data)
            except OSError as e:  # disk full, ...: count and say so, keep flying
                self.errors += 1
                log.error("flight log write failed: %s", e)

    @staticmethod
    def _write_all(fd: int, data: bytes) -> None:
        view = memoryview(data)
        while view:  # a regular file takes it in one write; loop for completeness
            view = view[os.write(fd, view):]


class _RecordFile:
    """An append-only file filled in whole records (see module docstring)."""

    def __init__(self, path: str, writer: _Writer, header: bytes = b"",
                 gzip: bool = False) -> None:
        self.path = path
        self.fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self.buf = bytearray(header)
        self.bytes_written = 0  # before compression
        self._w = writer
        # wbits 31: a gzip stream (header, deflate, CRC-32 + size trailer), as gzip(1) reads it
        self._z = zlib.compressobj(GZIP_LEVEL, zlib.DEFLATED, 31) if gzip else None

    def flush(self) -> None:
        if self.buf:
            self._w.write(self.fd, bytes(self.buf), self._z)
            self.bytes_written += len(self.buf)
            self.buf.clear()

    def close(self) -> None:
        self.flush()
        self._w.close_fd(self.fd, self._z)


class FlightLog:
    """Opens a log pair at arming, closes it at disarming; flushes at least every `flush_s`."""

    def __init__(self, log_dir: str, sysid: int, columns: Sequence[str] = ROW_COLUMNS,
                 flush_s: float = 0.5, enabled: bool = True, csv: bool = False,
                 ulog: FlightTopics | None = None, csv_gzip: bool = False) -> None:
        self.log_dir = log_dir
        self.sysid = sysid
        self.columns = tuple(columns)
        self.flush_s = flush_s
        self.enabled = enabled
        self._fmt = _row_format(self.columns)
        self.csv = csv or csv_gzip
        self.csv_gzip = csv_gzip
        self.ulog = ulog
        self._csv: _RecordFile | None = None
        self._tlog: _RecordFile | None = None
        self._ulg: _RecordFile | None = None
        self._active = False
        self._last_flush = 0.0
        self._writer: _Writer | None = None
        self.flights = 0
        self.errors_opening = 0  # flights whose log files could not be created
        self.paths: list[tuple[str, str]] = []  # (csv, tlog) of every flight ("" = not written)
        self.ulog_paths: list[str] = []  # the .ulg of every flight
        if ulog is not None and ulog.ctx.registry is not None:
            ulog.ctx.registry.on_change(None, self.parameter_changed)

    @property
    def active(self) -> bool:
        return self._active

    def _open(self, t0: float) -> None:
        os.makedirs(self.log_dir, exist_ok=True)
        self.flights += 1
        stamp = time.strftime("%Y-%m-%d_%H-%M-%S", time.gmtime())
        base = os.path.join(self.log_dir, f"{stamp}_sys{self.sysid}_{self.flights}")
        k = 0
        name = base
        while any(os.path.exists(name + ext) for ext in (".csv", ".csv.gz", ".tlog", ".ulg")):
            k += 1
            name = f"{base}-{k}"
        header = (",".join(self.columns) + "\n").encode()
        if self._writer is None:
            self._writer = _Writer()
        if self.csv:
            self._csv = _RecordFile(name + (".csv.gz" if self.csv_gzip else ".csv"), self._writer,
                                    header, gzip=self.csv_gzip)
        self._tlog = _RecordFile(name + ".tlog", self._writer)
        if self.ulog is not None:
            self._ulg = _RecordFile(name + ".ulg", self._writer)
            self.ulog.begin(self._ulg.buf, t0)
            self.ulog_paths.append(self._ulg.path)
        self._active = True
        self.paths.append((self._csv.path if self._csv else "", self._tlog.path))
        log.info("flight %d: logging to %s.{%s}", self.flights, name,
                 ",".join(e for e, f in (("ulg", self._ulg), ("csv.gz" if self.csv_gzip else "csv",
                                                              self._csv), ("tlog", 1)) if f))

    def _unopened(self, e: OSError) -> None:
        """A flight whose logs could not be created: say so once, close what was opened, and
        record nothing until disarming (docs/logs.md): a log must never keep a vehicle down."""
        self.errors_opening += 1
        log.error("flight %d: flight logs not written (%s: %s)", self.flights,
                  getattr(e, "filename", None) or self.log_dir, e.strerror or e)
        for f in (self._csv, self._tlog, self._ulg):
            if f is not None:
                try:
                    f.close()
                except OSError:
                    pass
        self._csv = self._tlog = self._ulg = None
        self._active = True  # the flight goes on; disarming ends it as usual

    def _close(self) -> None:
        if self._ulg is not None and self.ulog is not None:
            self.ulog.end()
        for f in (self._csv, self._tlog, self._ulg):
            if f is not None:
                f.close()
        log.info("flight %d: logs closed", self.flights)
        self._csv = self._tlog = self._ulg = None
        self._active = False

    def on_tick(self, row: tuple, armed: bool, wall: float) -> None:
        """Record a tick; arming opens a flight, disarming writes the row and closes it."""
        if not self.enabled:
            return
        if not self._active:
            if not armed:
                return
            try:
                self._open(row[0])
            except OSError as e:  # an unwritable or full log directory: fly without logs
                self._unopened(e)
            self._last_flush = wall
        if self._csv is not None:
            self._csv.buf += (self._fmt % row).encode()
        if self._ulg is not None:
            self.ulog.on_tick(row)  # type: ignore[union-attr]
        if not armed:
            self._close()
            return
        if wall - self._last_flush >= self.flush_s:
            self.flush()
            self._last_flush = wall

    def tap(self, packet: bytes) -> None:
        """Called with every ground-station packet sent or received (only logged in flight)."""
        f = self._tlog
        if f is not None:
            f.buf += _TLOG_TS.pack(int(time.time() * 1e6))
            f.buf += packet

    def statustext(self, severity: int, text: str) -> None:
        """Every STATUSTEXT the vehicle says, as a logged string of the flight's ULog."""
        if self._ulg is not None and self.ulog is not None:
            self.ulog.statustext(severity, text)

    def parameter_changed(self, name: str, old: object, new: object) -> None:
        """A registry change callback: the new value as a ULog parameter record in flight."""
        if self._ulg is not None and self.ulog is not None:
            self.ulog.parameter_changed(name, new)  # type: ignore[arg-type]

    def flush(self) -> None:
        if self._ulg is not None and self.ulog is not None and self.ulog.w is not None:
            self.ulog.w.sync()
        for f in (self._csv, self._tlog, self._ulg):
            if f is not None:
                f.flush()

    def drain(self) -> None:
        """Wait until everything flushed so far is on disk (for readers in the same process)."""
        if self._writer is not None:
            self._writer.drain()

    def close(self) -> None:
        """End of the process: close an open flight (its last rows are kept), finish writing."""
        if self._active:
            self._close()
        if self._writer is not None:
            self._writer.stop()
            self._writer = None
