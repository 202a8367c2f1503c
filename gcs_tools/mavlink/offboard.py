"""Offboard: SET_POSITION_TARGET_LOCAL_NED with position, velocity and acceleration
feed-forward (NED, as on the wire)."""

from __future__ import annotations

import time

from gcs_tools.mavlink.connection import Connection
from gcs_tools.mavlink.errors import M

Vec3 = tuple[float, float, float]


class OffboardService:
    """Setpoints streamed to one vehicle."""

    def __init__(self, link: Connection) -> None:
        self.link = link

    def send_setpoint(self, pos: Vec3 | None, vel: Vec3 | None = None, acc: Vec3 | None = None,
                      yaw: float | None = None) -> None:
        """SET_POSITION_TARGET_LOCAL_NED (MAV_FRAME_LOCAL_NED); None groups are ignored."""
        mask = M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
        z3 = (0.0, 0.0, 0.0)
        if pos is None:
            mask |= 7
        if vel is None:
            mask |= 7 << 3
        if acc is None:
            mask |= 7 << 6
        if yaw is None:
            mask |= M.POSITION_TARGET_TYPEMASK_YAW_IGNORE
        p, v, a = pos or z3, vel or z3, acc or z3
        ms = int(time.monotonic() * 1000) & 0xFFFFFFFF
        self.link.send(M.MAVLink_set_position_target_local_ned_message(
            ms, self.link.sysid, self.link.compid, M.MAV_FRAME_LOCAL_NED, mask, p[0], p[1], p[2],
            v[0], v[1], v[2], a[0], a[1], a[2], yaw if yaw is not None else 0.0, 0.0))

