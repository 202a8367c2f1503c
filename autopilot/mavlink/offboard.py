"""Offboard setpoints: SET_POSITION_TARGET_LOCAL_NED and SET_POSITION_TARGET_GLOBAL_INT.

Why type_mask matters: MAVSDK and other offboard clients name only the quantities they set
(position, velocity, acceleration, yaw, yaw rate); the rest is "ignore". Each given group is
converted NED → NWU (``simlink.frames``; global positions through ``autopilot.geo``) and
handed to the commander's offboard stream, whose filter turns any subset into a C² reference.
The setpoint stream is forwarded in every mode (clients stream before switching to Offboard, as
PX4 requires); the commander decides when it is used.

Frames: LOCAL_NED; LOCAL_OFFSET_NED (position relative to the vehicle); BODY_NED, BODY_OFFSET_NED
and BODY_FRD (vectors rotated by the current yaw; positions relative to the vehicle for the
offset/FRD frames). Global: GLOBAL_INT (AMSL), GLOBAL_RELATIVE_ALT_INT (above home). Anything
else, a force setpoint, or a field that is ±inf (or NaN in only part of a vector) is refused and
counted, with a STATUSTEXT at most every 5 s.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import development as mavlink

from simlink.frames import vec_flip, wrap_pi

from .links import Link, Peer
from .statustext import StatusTextService
from .streams import Builders
from .telemetry import TelemetryService

M = mavlink
Vec3 = tuple[float, float, float]

POS_IGNORE = (
    M.POSITION_TARGET_TYPEMASK_X_IGNORE
    | M.POSITION_TARGET_TYPEMASK_Y_IGNORE
    | M.POSITION_TARGET_TYPEMASK_Z_IGNORE
)
VEL_IGNORE = (
    M.POSITION_TARGET_TYPEMASK_VX_IGNORE
    | M.POSITION_TARGET_TYPEMASK_VY_IGNORE
    | M.POSITION_TARGET_TYPEMASK_VZ_IGNORE
)
ACC_IGNORE = (
    M.POSITION_TARGET_TYPEMASK_AX_IGNORE
    | M.POSITION_TARGET_TYPEMASK_AY_IGNORE
    | M.POSITION_TARGET_TYPEMASK_AZ_IGNORE
)
YAW_IGNORE = M.POSITION_TARGET_TYPEMASK_YAW_IGNORE
RATE_IGNORE = M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
FORCE = M.POSITION_TARGET_TYPEMASK_FORCE_SET
KNOWN_BITS = POS_IGNORE | VEL_IGNORE | ACC_IGNORE | YAW_IGNORE | RATE_IGNORE | FORCE

LOCAL_FRAMES = {
    M.MAV_FRAME_LOCAL_NED: (False, False),  # (rotate by yaw, position relative to vehicle)
    M.MAV_FRAME_LOCAL_OFFSET_NED: (False, True),
    M.MAV_FRAME_BODY_NED: (True, False),
    M.MAV_FRAME_BODY_OFFSET_NED: (True, True),
    M.MAV_FRAME_BODY_FRD: (True, True),
}
GLOBAL_FRAMES = {M.MAV_FRAME_GLOBAL_INT: False, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: True}


class _Refused(ValueError):
    pass


def _group(mask: int, bits: int, v: Vec3, what: str) -> Vec3 | None:
    """The vector when its group is given, None when ignored (or all NaN)."""
    if mask & bits == bits:
        return None
    if mask & bits:
        raise _Refused(f"{what}: partial type_mask 0x{mask:x} not supported")
    if all(math.isnan(c) for c in v):
        return None
    if not all(math.isfinite(c) for c in v):
        raise _Refused(f"{what}: non-finite value {v}")
    return v


def _scalar(mask: int, bit: int, v: float, what: str) -> float | None:
    if mask & bit or math.isnan(v):
        return None
    if not math.isfinite(v):
        raise _Refused(f"{what}: non-finite value {v}")
    return v


def _rot_yaw(psi_ned: float, v: Vec3) -> Vec3:
    """A vector in a yaw-aligned NED frame → NED (rotation about down by ψ)."""
    c, s = math.cos(psi_ned), math.sin(psi_ned)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


class OffboardService:
    def __init__(self, commander, text: StatusTextService, telemetry: TelemetryService, builders: Builders) -> None:
        self.commander = commander
        self.text = text
        self.tm = telemetry
        self.builders = builders
        self.accepted = 0
        self.refused = 0
        self._last_warn = -math.inf
        self.now = 0.0
        self.handlers = {
            "SET_POSITION_TARGET_LOCAL_NED": self._on_local,
            "SET_POSITION_TARGET_GLOBAL_INT": self._on_global,
        }

    def _refuse(self, why: str) -> None:
        self.refused += 1
        if self.now - self._last_warn >= 5.0:
            self._last_warn = self.now
            self.text.warning(f"Offboard setpoint refused: {why}")

    def _common(self, m) -> tuple[Vec3 | None, Vec3 | None, float | None, float | None]:
        mask = m.type_mask
        if mask & ~KNOWN_BITS:
            raise _Refused(f"type_mask 0x{mask:x} has bits we do not implement")
        if mask & FORCE:
            raise _Refused("force setpoints are not supported")
        vel = _group(mask, VEL_IGNORE, (m.vx, m.vy, m.vz), "velocity")
        acc = _group(mask, ACC_IGNORE, (m.afx, m.afy, m.afz), "acceleration")
        yaw = _scalar(mask, YAW_IGNORE, m.yaw, "yaw")
        rate = _scalar(mask, RATE_IGNORE, m.yaw_rate, "yaw rate")
        return vel, acc, yaw, rate

    def _on_local(self, link: Link, peer: Peer, m) -> None:
        try:
            if m.coordinate_frame not in LOCAL_FRAMES:
                raise _Refused(f"frame {m.coordinate_frame} not supported")
            rotate, relative = LOCAL_FRAMES[m.coordinate_frame]
            pos = _group(m.type_mask, POS_IGNORE, (m.x, m.y, m.z), "position")
            vel, acc, yaw, rate = self._common(m)
        except _Refused as e:
            self._refuse(str(e))
            return
        snap = self.tm.snapshot
        psi_ned = -snap.euler[2]
        if rotate:
            pos = _rot_yaw(psi_ned, pos) if pos is not None else None
            vel = _rot_yaw(psi_ned, vel) if vel is not None else None
            acc = _rot_yaw(psi_ned, acc) if acc is not None else None
            if yaw is not None:
                yaw = yaw + psi_ned
        pos_nwu = vec_flip(pos) if pos is not None else None
        if relative and pos_nwu is not None:
            pos_nwu = (snap.pos[0] + pos_nwu[0], snap.pos[1] + pos_nwu[1], snap.pos[2] + pos_nwu[2])
        self._send(pos_nwu, vel, acc, yaw, rate)

    def _on_global(self, link: Link, peer: Peer, m) -> None:
        try:
            if m.coordinate_frame not in GLOBAL_FRAMES:
                raise _Refused(f"frame {m.coordinate_frame} not supported")
            mask = m.type_mask
            pos_nwu = None
            if mask & POS_IGNORE != POS_IGNORE:
                if mask & POS_IGNORE:
                    raise _Refused(f"position: partial type_mask 0x{mask:x} not supported")
                if not math.isfinite(m.alt):
                    raise _Refused(f"position: non-finite altitude {m.alt}")
                lat, lon = m.lat_int * 1e-7, m.lon_int * 1e-7
                if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
                    raise _Refused(f"position: latitude/longitude {lat}, {lon} out of range")
                snap = self.tm.snapshot
                alt = m.alt + self.builders.home_alt(snap) if GLOBAL_FRAMES[m.coordinate_frame] else m.alt
                pos_nwu = self.builders.origin(snap).to_local(lat, lon, alt)
            vel, acc, yaw, rate = self._common(m)
        except _Refused as e:
            self._refuse(str(e))
            return
        self._send(pos_nwu, vel, acc, yaw, rate)

    def _send(self, pos_nwu, vel_ned, acc_ned, yaw_ned, rate_ned) -> None:
        if pos_nwu is None and vel_ned is None and acc_ned is None and yaw_ned is None and rate_ned is None:
            self._refuse("nothing set (every field ignored)")
            return
        r = self.commander.offboard_setpoint(
            self.tm.snapshot.t,
            pos=pos_nwu,
            vel=vec_flip(vel_ned) if vel_ned is not None else None,
            acc=vec_flip(acc_ned) if acc_ned is not None else None,
            yaw=wrap_pi(-yaw_ned) if yaw_ned is not None else None,  # ψ_nwu = −ψ_ned
            yaw_rate=-rate_ned if rate_ned is not None else None,
        )
        if r is not None and not getattr(r, "accepted", True):
            self._refuse(r.reason)
            return
        self.accepted += 1
