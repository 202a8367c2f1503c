"""Summarise the Stabilized phase of a stick flight from its ULog (the simulator's truth against
the attitude setpoint the sticks made): how long, the attitude error, the roll and pitch flown,
the height range. docs/mavlink.md "Sticks".

    python bench/stabilized_flight.py LOG_DIR        (the newest .ulg there)
"""

from __future__ import annotations

import glob
import sys

import numpy as np
import pyulog

NAV_STATE_STAB = 15  # PX4's vehicle_status.nav_state for Stabilized


def _euler(q: np.ndarray) -> np.ndarray:
    """ZYX roll, pitch, yaw [rad] of quaternions (w, x, y, z) in rows."""
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=1)


def main() -> int:
    f = sorted(glob.glob(sys.argv[1] + "/*.ulg"))[-1]
    u = pyulog.ULog(f)

    def d(name: str) -> dict:
        return u.get_dataset(name).data

    st, gt, sp, pos = (d("vehicle_status"), d("vehicle_attitude_groundtruth"),
                       d("vehicle_attitude_setpoint"), d("vehicle_local_position_groundtruth"))
    stab_t = st["timestamp"][st["nav_state"] == NAV_STATE_STAB]
    if len(stab_t) == 0:
        print(f"{f}: no Stabilized phase")
        return 1
    t0, t1 = stab_t[0], stab_t[-1]
    qd = np.stack([sp[f"q_d[{i}]"] for i in range(4)], axis=1)
    qt = np.stack([gt[f"q[{i}]"] for i in range(4)], axis=1)
    inside = (sp["timestamp"] >= t0) & (sp["timestamp"] <= t1)
    # the truth at each setpoint's time (nearest sample)
    k = np.clip(np.searchsorted(gt["timestamp"], sp["timestamp"][inside]), 0, len(qt) - 1)
    dot = np.abs(np.sum(qd[inside] * qt[k], axis=1))
    err = np.degrees(2 * np.arccos(np.clip(dot, -1, 1)))  # the angle between the two attitudes
    e_true, e_sp = np.degrees(_euler(qt[k])), np.degrees(_euler(qd[inside]))
    p_in = (pos["timestamp"] >= t0) & (pos["timestamp"] <= t1)
    h = -pos["z"][p_in]
    print(f"{f}\nStabilized for {(t1 - t0) * 1e-6:.2f} s: attitude error median {np.median(err):.2f}°, "
          f"p95 {np.percentile(err, 95):.2f}°, max {err.max():.2f}°; roll flown [{e_true[:, 0].min():.1f}, "
          f"{e_true[:, 0].max():.1f}]° (asked [{e_sp[:, 0].min():.1f}, {e_sp[:, 0].max():.1f}]), pitch "
          f"[{e_true[:, 1].min():.1f}, {e_true[:, 1].max():.1f}]° (asked [{e_sp[:, 1].min():.1f}, "
          f"{e_sp[:, 1].max():.1f}]); height [{h.min():.2f}, {h.max():.2f}] m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
