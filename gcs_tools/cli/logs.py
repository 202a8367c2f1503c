"""`log list`, `log plot`, `log csv` and `log download`: the autopilot's flight logs (docs/logs.md)."""

from __future__ import annotations

import glob
import os
import time

from gcs_tools.cli.common import CliError, print_json
from gcs_tools.flight_csv import open_flight_csv, stem


def cmd_log(a) -> int:
    if a.action == "download":
        return _download(a)
    if a.action == "csv":
        return _to_csv(a)
    if a.action == "list":
        files = sorted((f for ext in ("*.csv", "*.csv.gz", "*.tlog", "*.ulg")
                        for f in glob.glob(os.path.join(a.dir, ext))), key=os.path.getmtime)
        rows = []
        for f in files:
            d = {"file": f, "bytes": os.path.getsize(f),
                 "modified": time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(os.path.getmtime(f)))}
            if f.endswith(".csv"):
                d["duration_s"] = _csv_duration(f)
            elif f.endswith(".csv.gz"):
                d["duration_s"] = _csv_gz_duration(f)
            elif f.endswith(".ulg"):
                d["duration_s"] = _ulg_duration(f)
            rows.append(d)
        if a.json:
            print_json(rows)
        elif not rows:
            print(f"no flight logs in {a.dir}")
        else:
            for d in rows:
                dur = f"{d['duration_s']:8.1f} s" if d.get("duration_s") is not None else " " * 10
                print(f"{d['modified']}  {d['bytes']:>10d} B  {dur}  {d['file']}")
        return 0
    if not a.file:
        raise CliError("log plot needs a FILE (a flight's .ulg, .csv or .csv.gz)")
    if not os.path.isfile(a.file):
        raise CliError(f"{a.file}: no such file")
    from gcs_tools.plots import plot_flight_log

    out = a.out or stem(a.file) + "_plots"
    try:
        paths = plot_flight_log(a.file, out)
    except (ValueError, KeyError) as e:
        raise CliError(f"{a.file}: cannot plot: {e}") from None
    for p in paths:
        print(p)
    return 0


def _csv_duration(path: str) -> float | None:
    try:
        with open(path, "rb") as fh:
            head = fh.readline()
            fh.seek(0, os.SEEK_END)
            size = fh.tell()
            fh.seek(max(0, size - 4096))
            tail = fh.read().splitlines()
        first_line = None
        with open(path, "rb") as fh:
            fh.readline()
            first_line = fh.readline()
        if not tail or not first_line or head.split(b",")[0].strip() != b"t":
            return None
        return float(tail[-1].split(b",")[0]) - float(first_line.split(b",")[0])
    except (OSError, ValueError, IndexError):
        return None


def _ulg_duration(path: str) -> float | None:
    """Seconds from the ULog's start to its last vehicle_status (2 Hz and on every change, so
    the disarm): pyulog reads the whole file but keeps only that topic."""
    from pyulog import ULog

    try:
        u = ULog(path, ["vehicle_status"])
        ts = u.get_dataset("vehicle_status").data["timestamp"]
    except Exception:  # noqa: BLE001 - pyulog raises plain exceptions on a damaged file
        return None
    if len(ts) == 0:
        return None
    return float(ts[-1] - u.start_timestamp) * 1e-6


def _csv_gz_duration(path: str) -> float | None:
    """First to last row of a .csv.gz: decompressed whole (no random access into a gzip)."""
    try:
        with open_flight_csv(path) as fh:
            lines = fh.read().splitlines()
        rows = [ln for ln in lines[1:] if ln.count(",") == lines[0].count(",")]
        if not rows or lines[0].split(",")[0].strip() != "t":
            return None
        return float(rows[-1].split(",")[0]) - float(rows[0].split(",")[0])
    except (OSError, ValueError, IndexError):
        return None


def _to_csv(a) -> int:
    """One CSV per topic of a .ulg (pyulog's ulog2csv: a timestamp column, then the fields)."""
    if not a.file or not a.file.endswith(".ulg"):
        raise CliError("log csv needs a FILE.ulg")
    if not os.path.isfile(a.file):
        raise CliError(f"{a.file}: no such file")
    from pyulog.ulog2csv import convert_ulog2csv

    out = a.out or os.path.splitext(a.file)[0] + "_csv"
    os.makedirs(out, exist_ok=True)
    try:
        convert_ulog2csv(a.file, None, out, ",", None, None)
    except Exception as e:  # pyulog raises plain exceptions on a damaged file
        raise CliError(f"{a.file}: cannot read as ULog: {e}") from None
    for f in sorted(glob.glob(os.path.join(out, "*.csv"))):
        print(f)
    return 0


def _download(a) -> int:
    """Pull a log off the vehicle (`gcs_tools.logdownload`) and write it to --out."""
    from gcs_tools.cli.common import open_client
    from gcs_tools.logdownload import LogDownloader, LogDownloadError

    if a.latest == (a.file is not None):
        raise CliError("log download needs a log number N or --latest (not both)")
    if a.file is not None and not (a.file.isdigit() and int(a.file) >= 1):
        raise CliError(f"log download: N must be a log number ≥ 1, got {a.file!r}")
    with open_client(a) as c:
        dl = LogDownloader(c.send, lambda t: c.pump(t), target=c.target)
        try:
            entries = dl.list(timeout=min(a.timeout, 10.0))
            if not entries:
                raise CliError("the vehicle has no logs")
            if a.latest:
                entry = max(entries, key=lambda e: (e.time_utc, e.id))
            else:
                ids = {e.id: e for e in entries}
                if int(a.file) not in ids:
                    raise CliError(f"no log {a.file} on the vehicle (it has 1..{len(entries)})")
                entry = ids[int(a.file)]
            data, st = dl.download(entry, timeout=max(a.timeout, 30.0 + entry.size / 20_000))
        except LogDownloadError as e:
            raise CliError(str(e)) from None
    out = a.out or f"log_{entry.id}.ulg"
    with open(out, "wb") as fh:
        fh.write(data)
    res = {"id": entry.id, "file": out, "bytes": st.size, "seconds": round(st.seconds, 2),
           "requests": st.requests}
    if a.json:
        print_json(res)
    else:
        print(f"log {entry.id}: {st.size} B in {st.seconds:.1f} s ({st.requests} requests) -> {out}")
    return 0
