"""GPS off at 20 m: how far from where it was does the vehicle land, with Descend and without?

Flies tests/sitl/test_descend_sitl.py's flight (`coax-sitl --speed 0 --seed N`, take-off to
20 m, MAV_CMD_INJECT_FAILURE GPS off, wait for the disarm) per seed twice: as it is (Descend after
EKF2_NOAID_TOUT), and with EKF2_NOAID_TOUT = 60 s, which keeps the `pos_invalid` row and the
EKF's fake position off (the behaviour before Descend: Land on the dead-reckoned estimate after
COM_GPS_LOSS_T). The drift is the truth's (ULog `vehicle_local_position_groundtruth`) from the
first record of the estimator's dead reckoning (`estimator_status_flags`, 1 s after the GPS went
off) to where it came to rest. docs/safety.md "Descend" has the figures.

    python bench/descend_drift.py --seeds 1,2,3
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import statistics
import sys
import tempfile

import numpy as np
import pyulog

_TESTS = pathlib.Path(__file__).resolve().parents[1] / "tests"
sys.path[:0] = [str(_TESTS), str(_TESTS / "sitl")]

from test_descend_sitl import descend_flight  # noqa: E402


def drift(ulg: str) -> tuple[float, list[int]]:
    """(the truth's horizontal drift [m] from the dead reckoning's start to the end, nav states)."""
    u = pyulog.ULog(ulg)
    tru = u.get_dataset("vehicle_local_position_groundtruth").data
    fl = u.get_dataset("estimator_status_flags").data
    dr = fl["timestamp"][fl["cs_inertial_dead_reckoning"] != 0]
    if not len(dr):
        raise AssertionError(f"{ulg}: no dead reckoning")
    i0 = int(np.searchsorted(tru["timestamp"], dr[0]))
    nav = sorted({int(x) for x in u.get_dataset("vehicle_status").data["nav_state"]})
    return math.hypot(float(tru["x"][-1] - tru["x"][i0]), float(tru["y"][-1] - tru["y"][i0])), nav


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", default="1,2,3")
    a = p.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    out: dict[str, list[float]] = {"descend": [], "before": []}
    for seed in seeds:
        for name, params in (("descend", None), ("before", {"EKF2_NOAID_TOUT": 60.0})):
            d = pathlib.Path(tempfile.mkdtemp(prefix=f"descend-{name}-{seed}-"))
            m, nav = drift(descend_flight(d, seed, params))
            out[name].append(m)
            print(f"seed {seed} {name:8s}: {m:6.2f} m  nav states {nav}  load {os.getloadavg()[0]:.1f}",
                  flush=True)
    for name, xs in out.items():
        sd = statistics.stdev(xs) if len(xs) > 1 else 0.0
        print(f"{name:8s}: mean {statistics.mean(xs):.2f} m ± {sd:.2f} (sample σ), "
              f"{min(xs):.2f}–{max(xs):.2f} m over seeds {seeds}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
