"""A flight's .ulg as the per-tick table our plots read (`gcs_tools.plots`), in the internal frame.

Why: `coax-gcs log plot` draws the paper's figures from CSV columns (pos, ref_pos, roll_d, Ω, δ,
ϑ). The ULog has the same quantities under PX4's topics in NED/FRD (docs/logs.md); this maps them
back (y, z, pitch and yaw flip) on the 100 Hz grid of `vehicle_local_position`, taking the
control-rate topics at the same timestamps.
"""

from __future__ import annotations

import numpy as np


def _euler(q0, q1, q2, q3):
    """ZYX angles of a quaternion (w, x, y, z)."""
    roll = np.arctan2(2 * (q0 * q1 + q2 * q3), 1 - 2 * (q1 * q1 + q2 * q2))
    pitch = np.arcsin(np.clip(2 * (q0 * q2 - q3 * q1), -1.0, 1.0))
    yaw = np.arctan2(2 * (q0 * q3 + q1 * q2), 1 - 2 * (q2 * q2 + q3 * q3))
    return roll, pitch, yaw


def read_ulog_table(path: str) -> dict[str, list]:
    """The columns of `autopilot.loop.ROW_COLUMNS` the figures use, from a .ulg."""
    from pyulog import ULog

    try:
        u = ULog(path, ["vehicle_local_position", "vehicle_local_position_setpoint",
                        "vehicle_attitude", "vehicle_attitude_setpoint", "mixer_status",
                        "ftdo_estimates"])
    except Exception as e:  # pyulog raises plain exceptions on a file that is not a ULog
        raise ValueError(f"{path}: not a readable ULog ({e})") from None
    try:
        lp = u.get_dataset("vehicle_local_position").data
    except (KeyError, IndexError, ValueError):
        raise ValueError(f"{path}: no vehicle_local_position topic") from None
    ts = lp["timestamp"]
    out: dict[str, np.ndarray] = {"t": ts * 1e-6}
    for k, s in (("x", 1), ("y", -1), ("z", -1)):
        out[f"pos_{k}"] = s * lp[k]
        out[f"vel_{k}"] = s * lp["v" + k]

    def at(topic: str):
        d = u.get_dataset(topic).data
        i = np.clip(np.searchsorted(d["timestamp"], ts), 0, len(d["timestamp"]) - 1)
        return {k: v[i] for k, v in d.items()}

    sp = at("vehicle_local_position_setpoint")
    for k, s in (("x", 1), ("y", -1), ("z", -1)):
        out[f"ref_pos_{k}"] = s * sp[k]
        out[f"ref_vel_{k}"] = s * sp["v" + k]
    att = at("vehicle_attitude")
    r, p, y = _euler(*(att[f"q[{k}]"] for k in range(4)))
    out["roll"], out["pitch"], out["yaw"] = r, -p, -y
    asp = at("vehicle_attitude_setpoint")
    r, p, y = _euler(*(asp[f"q_d[{k}]"] for k in range(4)))
    out["roll_d"], out["pitch_d"], out["yaw_d"] = r, -p, -y
    mx = at("mixer_status")
    out["omega1_cmd"], out["omega2_cmd"] = mx["omega_cmd[0]"], mx["omega_cmd[1]"]
    out["delta_cx_cmd"], out["delta_cy_cmd"] = mx["delta_c_cmd[0]"], mx["delta_c_cmd[1]"]
    fe = at("ftdo_estimates")
    for j in (1, 2):
        for i, k in enumerate("xyz"):
            out[f"theta{j}_{k}"] = fe[f"theta{j}[{i}]"]
    return {k: v.tolist() for k, v in out.items()}
