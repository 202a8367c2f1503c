"""GCS load vs control timing: four ground stations pull parameters and missions while a fifth
flies the vehicle in real time.

Setup: ``coax-sitl --speed 1`` (simulator and autopilot as two processes, the autopilot's 500 Hz
loop paced by the simulator in real time). The flyer (gcs_tools.client on the API link) uploads
a 30-item mission once, then flies the same profile 2 × --rounds times, alternating without and
with load: take-off to 2 m, three local go-tos, land. During a loaded flight four more ground
stations on the GCS link loop over the full parameter list and the 30-item mission download, as
fast as the protocols let them.

Measured from the autopilot's own flight logs (one CSV per flight, `coax-sitl --csv`; columns tick_lateness and
ticks_missed, see autopilot.loop): control-tick lateness median / p99 / max and missed ticks,
per flight, medians per condition and the ratio loaded / unloaded measured in the same run; plus how many parameter
lists and mission downloads the loaders completed.

    python bench/gcs_load.py [--instance 40] [--speed 1] [--rounds 3] [--cpu N]
"""

from __future__ import annotations

import argparse
import csv
import glob
import math
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time

from autopilot.geo import GeoOrigin
from gcs_tools.client import GcsError, VehicleClient, WireItem
from simlink.ports import endpoints

HOME = (47.397742, 8.545594, 488.0)
REL = 6  # MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def plan30() -> list[WireItem]:
    o = GeoOrigin(*HOME)
    out = []
    for k in range(30):
        lat, lon, _ = o.to_global(1.5 * (k % 5), -1.0 * (k // 5), 0.0)
        cmd = 22 if k == 0 else (21 if k == 29 else 16)
        out.append(WireItem(command=cmd, frame=REL, param2=0.5, param4=math.nan,
                            x=lat, y=lon, z=2.0))
    return out


def fly(c: VehicleClient) -> None:
    for _ in range(20):
        try:
            c.arm()
            break
        except GcsError:
            c.pump(0.5)
    c.takeoff(2.0)
    c.wait_until(lambda tm: -tm.pos_ned[2] > 1.8, 60, "take-off")
    for n, e in ((2.0, 0.0), (2.0, 2.0), (0.0, 0.0)):
        c.goto_local(n, e, 2.0)
        c.wait_until(lambda tm, n=n, e=e: math.hypot(tm.pos_ned[0] - n, tm.pos_ned[1] - e) < 0.2,
                     60, f"go-to {n},{e}")
    c.land()
    c.wait_landed(90)


class Loader(threading.Thread):
    def __init__(self, port: int, sysid: int, k: int) -> None:
        super().__init__(daemon=True)
        self.c = VehicleClient(f"udpout:127.0.0.1:{port}", sysid, timeout=30,
                               source_system=200 + k)
        self.stop = threading.Event()
        self.lists = self.downloads = self.errors = 0

    def run(self) -> None:
        while not self.stop.is_set():
            try:
                self.c.param_list(timeout=30)
                self.lists += 1
                self.c.mission_download()
                self.downloads += 1
            except GcsError:
                self.errors += 1
        self.c.close()


def tick_stats(path: str) -> dict[str, float]:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    h, body = rows[0], rows[1:]
    late = [float(r[h.index("tick_lateness")]) for r in body]
    late = [x for x in late if math.isfinite(x)]
    missed = [float(r[h.index("ticks_missed")]) for r in body]
    late.sort()
    return {"ticks": len(body), "p50_ms": 1e3 * statistics.median(late),
            "p99_ms": 1e3 * late[int(0.99 * (len(late) - 1))], "max_ms": 1e3 * late[-1],
            "missed": missed[-1] - missed[0]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--instance", type=int, default=40)
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--rounds", type=int, default=3, help="(unloaded, loaded) flight pairs")
    ap.add_argument("--cpu", type=int, default=None,
                    help="run the SITL with --cpu N (both processes on one shared core)")
    a = ap.parse_args(argv)
    ep = endpoints(a.instance)
    with tempfile.TemporaryDirectory() as d:
        logs = os.path.join(d, "logs")
        sitl = subprocess.Popen([sys.executable, "-m", "sitl_tools.sitl", "--speed", str(a.speed),
                                 "--instance", str(a.instance), "--log-dir", logs,
                                 "--log-level", "WARNING", "--csv",
                                 *(["--cpu", str(a.cpu)] if a.cpu is not None else [])], cwd=d,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        loaders: list[Loader] = []
        try:
            c = VehicleClient(f"udpin:127.0.0.1:{ep.api_remote}", ep.sysid, timeout=15)
            c.connect(30)
            c.param_set("COM_DISARM_PRFLT", -1.0)
            c.mission_upload(plan30())
            for r in range(a.rounds):  # alternate, so machine noise hits both conditions alike
                t0 = time.monotonic()
                fly(c)
                print(f"round {r + 1}: flight without load {time.monotonic() - t0:.1f} s",
                      flush=True)
                batch = [Loader(ep.gcs_local, ep.sysid, k) for k in range(4)]
                for ld in batch:
                    ld.start()
                loaders += batch
                time.sleep(2.0)
                t0 = time.monotonic()
                fly(c)
                print(f"round {r + 1}: flight with 4 loaders {time.monotonic() - t0:.1f} s",
                      flush=True)
                for ld in batch:
                    ld.stop.set()
                for ld in batch:
                    ld.join(35)
            c.close()
        finally:
            for ld in loaders:
                ld.stop.set()
                ld.join(35)
            sitl.terminate()
            try:
                sitl.wait(20)
            except subprocess.TimeoutExpired:
                sitl.kill()
        csvs = sorted(glob.glob(os.path.join(logs, "*.csv")), key=os.path.getmtime)
        if len(csvs) < 2 * a.rounds:
            print(f"expected {2 * a.rounds} flight logs, found {len(csvs)}", file=sys.stderr)
            return 1
        stats = [tick_stats(p) for p in csvs[-2 * a.rounds:]]
    print(f"loaders: {sum(ld.lists for ld in loaders)} parameter lists, "
          f"{sum(ld.downloads for ld in loaders)} 30-item mission downloads, "
          f"{sum(ld.errors for ld in loaders)} errors")
    print(f"{'flight':14s} {'ticks':>7s} {'late p50':>9s} {'late p99':>9s} {'late max':>9s} {'missed':>7s}")
    for i, s in enumerate(stats):
        name = f"{i // 2 + 1} {'4 loaders' if i % 2 else 'no load'}"
        print(f"{name:14s} {s['ticks']:7.0f} {s['p50_ms']:7.3f}ms {s['p99_ms']:7.3f}ms "
              f"{s['max_ms']:7.3f}ms {s['missed']:7.0f}")
    med = {k: [statistics.median(s[k] for s in stats[j::2]) for j in (0, 1)]
           for k in ("p50_ms", "p99_ms", "max_ms", "missed")}
    print("median over rounds, no load → 4 loaders: " + ", ".join(
        (f"{k.removesuffix('_ms')} {u:.3f} → {w:.3f} ms" if k != "missed" else
         f"missed {u:.0f} → {w:.0f}") for k, (u, w) in med.items()))
    print(f"ratio loaded/unloaded (medians): p99 ×{med['p99_ms'][1] / max(med['p99_ms'][0], 1e-9):.2f}, "
          f"missed {med['missed'][0]:.0f} → {med['missed'][1]:.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
