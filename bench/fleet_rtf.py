"""`coax-sitl --count N` as a user runs it: does every vehicle keep its clock and its tick?

Starts `coax-sitl --count N --speed S` (the installed build, from a scratch directory), listens on
the ground-station port 14550 as QGroundControl does, takes every vehicle off to an altitude of
its own with `coax-gcs --instance K takeoff ALT --wait` (all at once), hovers, then stops the set
with one SIGINT and reads each vehicle's ULog. Prints per vehicle: the system id the listener
saw, the altitude it reached, the speed its simulated clock kept against the wall (ATTITUDE's
time_boot_ms over wall time, after the take-offs), and the control tick's lateness median / p99
/ max from its ULog (`tick_timing`, every record the log profile keeps). docs/cli.md
"Several vehicles" has the figures.

    python bench/fleet_rtf.py --count 10 --speed 1 --hover 20
    python bench/fleet_rtf.py --count 10 --speed 4 --hover 20
"""

from __future__ import annotations

import argparse
import glob
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time

import pyulog
from pymavlink import mavutil

GCS_PORT = 14550  # PX4's: every instance's ground-station link sends here


def _bin(name: str) -> str:
    """The console script beside this interpreter (the install under test), else on PATH."""
    here = os.path.join(os.path.dirname(sys.executable), name)
    return here if os.path.exists(here) else (shutil.which(name) or name)


class Listener:
    """One UDP socket on 14550: per system id, the last ATTITUDE time and altitude."""

    def __init__(self, sysids: range) -> None:
        self.sysids = sysids  # ours only: other SITLs on this machine send to 14550 too
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("0.0.0.0", GCS_PORT))
        self.sock.settimeout(0.2)
        self.mav = mavutil.mavlink.MAVLink(None, srcSystem=254, srcComponent=190)
        self.mav.robust_parsing = True
        self.boot_ms: dict[int, tuple[float, int]] = {}  # sysid → (wall, time_boot_ms)
        self.alt: dict[int, float] = {}

    def pump(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                data, _ = self.sock.recvfrom(65535)
            except TimeoutError:
                continue
            for m in self.mav.parse_buffer(data) or []:
                sid = m.get_srcSystem()
                if sid not in self.sysids:
                    continue
                if m.get_type() == "ATTITUDE":
                    self.boot_ms[sid] = (time.monotonic(), m.time_boot_ms)
                elif m.get_type() == "GLOBAL_POSITION_INT":
                    self.alt[sid] = m.relative_alt / 1000.0


def _lateness(ulg: str) -> tuple[float, float, float, int]:
    """(median, p99, max) lateness [ms] and the record count of one log's tick_timing."""
    d = pyulog.ULog(ulg, ["tick_timing"]).get_dataset("tick_timing").data["lateness_us"]
    xs = sorted(float(x) / 1000.0 for x in d)
    return statistics.median(xs), xs[min(len(xs) - 1, int(0.99 * len(xs)))], xs[-1], len(xs)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--count", type=int, default=10)
    p.add_argument("--speed", type=float, default=1.0)
    p.add_argument("--hover", type=float, default=20.0, help="wall seconds of hover measured")
    p.add_argument("--instance", type=int, default=0,
                   help="the first instance (default 0; another for ports of their own)")
    p.add_argument("--rt-priority", type=int, default=0,
                   help="coax-sitl --rt-priority (root: SCHED_FIFO, for a machine loaded by other jobs)")
    a = p.parse_args()
    work = tempfile.mkdtemp(prefix="fleet-rtf-")
    logs = os.path.join(work, "logs")
    lis = Listener(range(a.instance + 1, a.instance + a.count + 1))
    sitl = subprocess.Popen([_bin("coax-sitl"), "--count", str(a.count), "--speed", str(a.speed),
                             "--instance", str(a.instance), "--rt-priority", str(a.rt_priority),
                             "--log-dir", logs], cwd=work, stdout=subprocess.DEVNULL,
                            stderr=open(os.path.join(work, "sitl.log"), "wb"))
    try:
        end = time.monotonic() + 90
        while len(lis.boot_ms) < a.count and time.monotonic() < end:
            lis.pump(0.5)
        seen = sorted(lis.boot_ms)
        print(f"listener on {GCS_PORT}: system ids {seen}")
        gcs = [subprocess.Popen([_bin("coax-gcs"), "--instance", str(a.instance + k), "takeoff",
                                 f"{1.0 + 0.5 * k:g}",
                                 "--wait"], cwd=work, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True) for k in range(a.count)]
        while any(g.poll() is None for g in gcs):
            lis.pump(0.5)
        rcs = [g.returncode for g in gcs]
        for k, g in enumerate(gcs):
            if g.returncode != 0:
                print(f"instance {a.instance + k}: coax-gcs takeoff rc {g.returncode}: {(g.stdout.read() or '').strip()}")
        t0 = dict(lis.boot_ms)
        lis.pump(a.hover)
        t1 = dict(lis.boot_ms)
        sitl.send_signal(signal.SIGINT)
        sitl.wait(60)
        ulgs = sorted(glob.glob(os.path.join(logs, "*.ulg")))
        print(f"coax-sitl --count {a.count} --speed {a.speed:g}: take-offs rc {rcs}; {len(ulgs)} logs; "
              f"load {os.getloadavg()[0]:.1f}")
        print("sysid  alt [m]  speed  lateness median / p99 / max [ms]  (records)")
        for sid in seen:
            (w0, b0), (w1, b1) = t0[sid], t1[sid]
            speed = (b1 - b0) / 1000.0 / (w1 - w0) if w1 > w0 else float("nan")
            mine = [u for u in ulgs if f"_sys{sid}_" in os.path.basename(u)]
            lat = _lateness(mine[-1]) if mine else (float("nan"),) * 3 + (0,)
            print(f"{sid:5d}  {lis.alt.get(sid, float('nan')):7.2f}  {speed:5.2f}  "
                  f"{lat[0]:6.3f} / {lat[1]:6.3f} / {lat[2]:6.3f}  ({lat[3]})")
        return 0 if all(r == 0 for r in rcs) and len(seen) == a.count else 1
    finally:
        if sitl.poll() is None:
            sitl.kill()
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
