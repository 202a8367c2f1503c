"""The estimate against the truth in one flight's ULog (issue 28: "the estimate through every
landing"): `vehicle_local_position` (what the controller flew on) against
`vehicle_local_position_groundtruth`, from lift-off to the end of the log (the disarm)."""

from __future__ import annotations

import glob
import os

import numpy as np

ERR_MAX = 0.10  # [m] horizontally and vertically, lift-off to 5 s after the disarm


def estimate_errors(ulg: str, below: float | None = None) -> tuple[float, float, tuple[float, float, float]]:
    """(max horizontal, max vertical error [m] from lift-off to the end of the log, and the
    truth's resting north, east, down at the end) of one ULog. `below` [m]: from the last time
    the truth was that high instead (the final descent and the landing only)."""
    import pyulog

    u = pyulog.ULog(ulg)
    est = u.get_dataset("vehicle_local_position").data
    tru = u.get_dataset("vehicle_local_position_groundtruth").data
    i = np.searchsorted(tru["timestamp"], est["timestamp"]).clip(0, len(tru["timestamp"]) - 1)
    up = tru["z"][i] < -0.05  # NED: above the ground
    if not up.any():
        raise AssertionError(f"{ulg}: the truth never leaves the ground")
    t_lift = est["timestamp"][np.argmax(up)]
    if below is not None:
        high = np.flatnonzero(tru["z"][i] < -below)
        if not len(high):
            raise AssertionError(f"{ulg}: the truth never reaches {below} m")
        t_lift = est["timestamp"][high[-1]]
    sel = est["timestamp"] >= t_lift
    dh = np.hypot(est["x"][sel] - tru["x"][i][sel], est["y"][sel] - tru["y"][i][sel])
    dz = np.abs(est["z"][sel] - tru["z"][i][sel])
    return float(dh.max()), float(dz.max()), (float(tru["x"][-1]), float(tru["y"][-1]), float(tru["z"][-1]))


def the_ulog(log_dir: str) -> str:
    """The one flight log in `log_dir` (a test flies one flight per process)."""
    logs = glob.glob(os.path.join(str(log_dir), "*.ulg"))
    if len(logs) != 1:
        raise AssertionError(f"expected one .ulg in {log_dir}, found {logs}")
    return logs[0]


def tlog_texts(ulg: str) -> list[str]:
    """The STATUSTEXTs of the flight's telemetry log (the .tlog beside the .ulg), chunks joined."""
    from pymavlink import mavutil

    c = mavutil.mavlink_connection(ulg[: -len(".ulg")] + ".tlog")
    texts: list[str] = []
    parts: dict[int, list[str]] = {}
    try:
        while (m := c.recv_match(type="STATUSTEXT")) is not None:
            mid = getattr(m, "id", 0)
            if not mid:
                texts.append(m.text)
                continue
            parts.setdefault(mid, []).append(m.text)
            if len(m.text) < 50:
                texts.append("".join(parts.pop(mid)))
    finally:
        c.close()
    return texts
