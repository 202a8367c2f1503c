"""Autopilot → simulator on the link: HIL_ACTUATOR_CONTROLS answering each exchange (``time_usec``
echoes the HIL_SENSOR time it answers; ``controls`` per `simlink.channels`, normalized; ``mode``
has ``MAV_MODE_FLAG_SAFETY_ARMED`` when armed; ``flags`` bit 0 = lockstep), and the HEARTBEAT an
autopilot announces itself with (the simulator answers whoever spoke last).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Final

from pymavlink.dialects.v20 import common as mavlink

from simlink.channels import (
    AUTOPILOT_COMPID,
    CH_DELTA_CX,
    CH_DELTA_CY,
    CH_OMEGA1,
    CH_OMEGA2,
    FLAG_LOCKSTEP,
    MODE_ARMED,
)
from simlink.codec import PAYLOAD, FrameCodec, split_frames

_ID_CONTROLS: Final[int] = mavlink.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS
_ID_HEARTBEAT: Final[int] = mavlink.MAVLINK_MSG_ID_HEARTBEAT
# the channel map's values as this module's own constants (compiled: no look-up at run time)
_ARMED: Final[int] = MODE_ARMED
_LOCKSTEP: Final[int] = FLAG_LOCKSTEP
_AP_COMPID: Final[int] = AUTOPILOT_COMPID


@dataclass(slots=True)
class ActuatorFrame:
    """A decoded HIL_ACTUATOR_CONTROLS: the normalized channels and flags."""

    time_usec: int = 0
    u: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    armed: bool = False
    lockstep: bool = False


# the used fields of HIL_ACTUATOR_CONTROLS (wire order time_usec, flags, controls[16], mode)
_CTL_USED: Final = struct.Struct("<QQ4f48xB")
if _CTL_USED.size != mavlink.MAVLink_hil_actuator_controls_message.unpacker.size:  # pragma: no cover
    raise ImportError("HIL_ACTUATOR_CONTROLS layout changed in this pymavlink")


class ActuatorEncoder:
    """Autopilot side: HIL_ACTUATOR_CONTROLS with the channel map of `simlink.channels`; also the HEARTBEAT."""

    def __init__(self, sysid: int = 1) -> None:
        self._ctl = FrameCodec(mavlink.MAVLink_hil_actuator_controls_message, sysid, AUTOPILOT_COMPID)
        # packed as the used fields: the pad bytes of the 12 unused channels are their zeros
        self._ctl.packer = _CTL_USED
        self._hb = FrameCodec(mavlink.MAVLink_heartbeat_message, sysid, AUTOPILOT_COMPID)

    @property
    def sysid(self) -> int:
        """The MAVLink system id the autopilot speaks as on the link."""
        return self._ctl.sysid

    def encode(self, time_usec: int, u0: float, u1: float, u2: float, u3: float,
               armed: bool, lockstep: bool = True) -> bytes:
        c = self._ctl
        c.packer.pack_into(c.buf, PAYLOAD, time_usec, _LOCKSTEP if lockstep else 0,
                           u0, u1, u2, u3, _ARMED if armed else 0)
        return c.frame()

    def heartbeat(self, armed: bool = False) -> bytes:
        """Announces the autopilot to the simulator (wire order: custom_mode, type, ...)."""
        base = mavlink.MAV_MODE_FLAG_HIL_ENABLED | (MODE_ARMED if armed else 0)
        return self._hb.pack(
            0, mavlink.MAV_TYPE_COAXIAL, mavlink.MAV_AUTOPILOT_GENERIC, base,
            mavlink.MAV_STATE_ACTIVE, 3,
        )


class ActuatorDecoder:
    """Simulator side: finds HIL_ACTUATOR_CONTROLS (and notes HEARTBEATs) in a datagram."""

    def __init__(self) -> None:
        self.frame = ActuatorFrame()

    def decode(self, data: bytes) -> tuple[ActuatorFrame | None, bool]:
        """(controls or None, whether a HEARTBEAT was in the datagram)."""
        ctl = None
        hb = False
        for msgid, i, buf, off in split_frames(data):
            if msgid == _ID_CONTROLS:
                # time_usec, flags, controls[0..3], (controls[4..15] skipped), mode
                f = _CTL_USED.unpack_from(buf, off)
                fr = self.frame
                flags: int = f[1]
                mode: int = f[6]
                fr.time_usec = f[0]
                fr.lockstep = flags & _LOCKSTEP != 0
                fr.u = (f[2 + CH_OMEGA1], f[2 + CH_OMEGA2], f[2 + CH_DELTA_CX], f[2 + CH_DELTA_CY])
                fr.armed = mode & _ARMED != 0
                ctl = fr
            elif msgid == _ID_HEARTBEAT and data[i + 6] == _AP_COMPID:  # not a ground tool's
                hb = True
        return ctl, hb
