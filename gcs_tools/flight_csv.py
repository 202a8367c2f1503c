"""Opening a flight's per-tick CSV, plain (`.csv`) or gzip-compressed (`.csv.gz`).

Why its own module: `coax-gcs log list` (durations) and `gcs_tools.plots` (figures) both read
flight CSVs, and `log list` should not import matplotlib to do so.
"""

from __future__ import annotations

import io
import os
import zlib

SUFFIXES = (".csv.gz", ".csv", ".ulg", ".tlog")


def stem(name: str) -> str:
    """A flight log's name without its suffix (`.csv.gz` counts as one)."""
    for suf in SUFFIXES:
        if name.endswith(suf):
            return name[: -len(suf)]
    return os.path.splitext(name)[0]


def open_flight_csv(path: str) -> io.TextIOBase:
    """A flight-log CSV as text, a `.csv.gz` decompressed (`coax-autopilot --csv-gz`).

    Read with zlib rather than `gzip.open`: a `.csv.gz` of a killed autopilot has no gzip
    trailer (gzip.open raises at its end), but every flush was a sync flush, so all it holds
    decompresses; a row cut at the end is dropped by the readers as a row cut by a crash.
    """
    if not path.endswith(".gz"):
        return open(path, encoding="utf-8", newline="")  # noqa: SIM115 - the caller closes it
    with open(path, "rb") as fh:
        try:
            raw = zlib.decompressobj(31).decompress(fh.read())
        except zlib.error as e:
            raise ValueError(f"{path}: not a gzip file ({e})") from None
    return io.StringIO(raw.decode("utf-8", errors="replace"), newline="")
