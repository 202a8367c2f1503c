"""Cost of the failsafe table per control tick, against the whole commander update.

A vehicle is flown in one process (simulator core + autopilot core) to a hover in Hold with a
geofence, a GCS heartbeat and the battery on the link; then, on that live state, the
supervisor's tick (`CommanderCore.failsafe_tick`), the gyro-bias tracker it updates on every
good tick (`GyroBias.update`) and the full `Commander.update` are timed. Prints medians of
several runs and the shares measured in the same run.
Usage: python bench/failsafe_tick.py [--runs 7] [--n 20000]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
sys.path.append(str(Path(__file__).resolve().parents[1]))  # after site-packages: an installed build first

from pymavlink.dialects.v20 import common as mavlink  # noqa: E402
from support.flight import Flight  # noqa: E402

from autopilot.commander import FlightMode, MissionItem  # noqa: E402


def _compiled(cls: type) -> bool:
    """A mypyc class's module is an extension (.so), not a .py file."""
    mod = sys.modules[cls.__module__]
    return not str(getattr(mod, "__file__", "")).endswith(".py")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--n", type=int, default=20000)
    a = ap.parse_args()
    f = Flight()
    c = f.cmdr
    M = mavlink
    fence = [MissionItem(0, M.MAV_FRAME_LOCAL_NED, M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, param1=50.0,
                         mission_type=M.MAV_MISSION_TYPE_FENCE)]
    assert c.set_fence(fence)[0] == M.MAV_MISSION_ACCEPTED
    f.run(0.2, lambda fl: c.gcs_heartbeat())
    c.arm()
    c.takeoff(2.0)
    f.until(lambda: c.mode is FlightMode.HOLD, 20.0)
    m = f.dec.m
    t = c.t
    core = c._core  # noqa: SLF001 (a bench looks inside)
    bias = core.supervisor.gyro_bias
    gyro, rates = (m.gyro or (0.0, 0.0, 0.0)), m.rates
    fs, gb, upd = [], [], []
    for _ in range(a.runs):
        t0 = time.perf_counter()
        for _ in range(a.n):
            core.failsafe_tick(t, m)
        fs.append((time.perf_counter() - t0) / a.n)
        t0 = time.perf_counter()
        for _ in range(a.n):
            bias.update(t, gyro, rates)
        gb.append((time.perf_counter() - t0) / a.n)
        t0 = time.perf_counter()
        for _ in range(a.n):
            c.update(t, m, True, 4.0, False)
        upd.append((time.perf_counter() - t0) / a.n)
    mf, mg, mu = statistics.median(fs), statistics.median(gb), statistics.median(upd)
    print(f"failsafe tick: {mf * 1e6:.2f} µs   gyro bias update: {mg * 1e6:.2f} µs   "
          f"commander update: {mu * 1e6:.2f} µs   shares of the update: {100 * mf / mu:.0f} %, "
          f"{100 * mg / mu:.0f} %   (median of {a.runs} × {a.n}; {type(bias).__module__} "
          f"{'compiled' if _compiled(type(bias)) else 'pure'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
