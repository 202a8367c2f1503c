"""`log list` and `log plot`: the autopilot's flight logs."""

from __future__ import annotations

import glob
import os
import time

from gcs_tools.cli.common import CliError, _print_json


def cmd_log(a) -> int:
    if a.action == "list":
        files = sorted(glob.glob(os.path.join(a.dir, "*.csv")) + glob.glob(os.path.join(a.dir, "*.tlog")),
                       key=os.path.getmtime)
        rows = []
        for f in files:
            d = {"file": f, "bytes": os.path.getsize(f),
                 "modified": time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(os.path.getmtime(f)))}
            if f.endswith(".csv"):
                d["duration_s"] = _csv_duration(f)
            rows.append(d)
        if a.json:
            _print_json(rows)
        elif not rows:
            print(f"no flight logs in {a.dir}")
        else:
            for d in rows:
                dur = f"{d['duration_s']:8.1f} s" if d.get("duration_s") is not None else " " * 10
                print(f"{d['modified']}  {d['bytes']:>10d} B  {dur}  {d['file']}")
        return 0
    if not a.file:
        raise CliError("log plot needs a FILE (a flight's .csv)")
    if not os.path.isfile(a.file):
        raise CliError(f"{a.file}: no such file")
    from gcs_tools.plots import plot_flight_log

    out = a.out or os.path.splitext(a.file)[0] + "_plots"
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
