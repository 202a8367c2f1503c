"""Cost of the flight's ULog per control tick, against the tick itself, in the same run.

An in-process flight (take-off, a go-to, land; 500 Hz) in which, after every tick, the ULog topics
of that tick are written (`autopilot.ulog.topics.FlightTopics.on_tick`, into memory) and the CSV
row is formatted, each timed with perf_counter. The tick's own cost is its `tick_compute` (tick
start → controls encoded). Prints the medians, the ratios to the tick, and the ULog bytes per
simulated minute.

    python bench/ulog_tick.py [--duration 30] [--profile 1]   # SDLOG_PROFILE (docs/logs.md)
"""

from __future__ import annotations

import argparse
import statistics
import time

from autopilot.app import build_autopilot
from autopilot.flightlog import _row_format
from autopilot.loop import ROW_COLUMNS
from autopilot.ulog.topics import flight_topics
from sitl_tools.inprocess import run_inprocess

SCRIPT = "t=0 arm; t=0.2 takeoff 2; t=6 goto 2 1 2; t=20 goto 0 0 2; t=26 land"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--duration", type=float, default=30.0)
    p.add_argument("--profile", type=int, default=None, help="SDLOG_PROFILE (default: its default)")
    a = p.parse_args()
    parts = build_autopilot(script=SCRIPT, speed=0.0)
    if a.profile is not None and parts.registry is not None:
        parts.registry.set("SDLOG_PROFILE", a.profile)
    topics = flight_topics(parts)
    buf = bytearray()
    fmt = _row_format(ROW_COLUMNS)
    ic = ROW_COLUMNS.index("tick_compute")
    ulog_s: list[float] = []
    csv_s: list[float] = []
    tick_s: list[float] = []
    csv_bytes = [0]
    perf = time.perf_counter

    def on_row(row: tuple) -> None:
        if topics.w is None:
            topics.begin(buf, row[0])
        t0 = perf()
        topics.on_tick(row)
        t1 = perf()
        line = (fmt % row).encode()
        t2 = perf()
        ulog_s.append(t1 - t0)
        csv_s.append(t2 - t1)
        tick_s.append(row[ic])
        csv_bytes[0] += len(line)

    res = run_inprocess(a.duration, parts=parts, keep_rows=False, on_row=on_row)
    med_u, med_c, med_t = (statistics.median(x) for x in (ulog_s, csv_s, tick_s))
    per_min = 60.0 / res.sim_time
    print(f"{len(tick_s)} ticks over {res.sim_time:.1f} simulated s, SDLOG_PROFILE {topics.profile()}, "
          f"{len(topics.logged())} topics")
    print(f"tick (controls out) median {med_t * 1e6:7.1f} µs")
    print(f"ULog per tick       median {med_u * 1e6:7.1f} µs  = {med_u / med_t:.2f} × the tick")
    print(f"CSV row per tick    median {med_c * 1e6:7.1f} µs  = {med_c / med_t:.2f} × the tick")
    print(f"ULog {len(buf) * per_min / 1e6:.1f} MB per simulated minute, "
          f"CSV {csv_bytes[0] * per_min / 1e6:.1f} MB ({csv_bytes[0] / len(buf):.1f}×)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
