"""Offboard setpoints: SET_POSITION_TARGET_LOCAL_NED, SET_POSITION_TARGET_GLOBAL_INT and
SET_ATTITUDE_TARGET.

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

SET_ATTITUDE_TARGET (docs/mavlink.md#attitude-setpoints) as PX4's receiver reads it: the
attitude quaternion (NED/FRD → NWU/FLU) unless ATTITUDE_IGNORE; else the body rates when roll
and pitch rates are both given (an ignored yaw rate is 0); the thrust, normalized 0..1, is
Tz = thrust · T_max with T_max = (κα + κβ) Ω_max² (VFR_HUD's 100 %), unless THROTTLE_IGNORE
(then the last thrust given is kept). A non-finite or non-unit quaternion (‖q‖ off 1 by more
than ATT_Q_NORM_TOL), non-finite rates, a thrust outside [0, 1], THRUST_BODY_SET (no 3D thrust
on a coaxial vehicle) or a message that sets neither attitude nor rates is refused and counted,
with the same rate-limited STATUSTEXT; the vehicle keeps flying the last accepted setpoint.

A stream of moving points (position + velocity, optionally acceleration) the airframe cannot fly
as sent is slowed along its path (`autopilot.guidance.stream_timing`): its clock runs slower
until its speed and acceleration fit the vehicle's envelope, OFB_ACC_FRAC of what the tilt guard
(CTL_TILT_MAX) and the thrust margin allow, and its speed within MPC_XY_VEL_MAX /
MPC_Z_VEL_MAX_*. The ground station hears a STATUSTEXT saying so, and by how much, at most every
5 s while it lasts, and once when the stream is on time again. A feasible stream passes as sent.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import development as mavlink

from autopilot.guidance.stream_timing import (
    StreamEnvelope,
    StreamRetimer,
    StreamSample,
    airframe_accelerations,
)
from simlink.frames import quat_flip, quat_to_euler, vec_flip, wrap_pi

from .links import Link, Peer
from .statustext import StatusTextService
from .streams import Builders
from .telemetry import TelemetryService
from .validate import ACC, ALT_AMSL, VEL, YAW, YAW_RATE, Reach, first, lat_lon, optional, vector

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


ATT_ROLL_RATE_IGNORE = M.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
ATT_PITCH_RATE_IGNORE = M.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
ATT_YAW_RATE_IGNORE = M.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
ATT_THRUST_BODY_SET = 32  # ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET (MAVLink common; older pymavlink lack it)
ATT_THROTTLE_IGNORE = M.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
ATT_ATTITUDE_IGNORE = M.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
ATT_KNOWN_BITS = (ATT_ROLL_RATE_IGNORE | ATT_PITCH_RATE_IGNORE | ATT_YAW_RATE_IGNORE
                  | ATT_THRUST_BODY_SET | ATT_THROTTLE_IGNORE | ATT_ATTITUDE_IGNORE)
#: |‖q‖ − 1| accepted (then q is normalized): a float32 quaternion from Euler angles is well
#: within it; a quaternion further off is a sender's bug, not an attitude
ATT_Q_NORM_TOL = 1e-2
#: largest body rate accepted [rad/s] (PX4's MC_*RATE_MAX reach 1800 °/s; more is not a command)
ATT_RATE_MAX = math.radians(1800.0)

LIMIT_SAY_PERIOD_S = 5.0  # [s] at most one "stream slowed" STATUSTEXT this often


def stream_envelope(params, thrust_to_weight: float) -> StreamEnvelope:
    """The envelope a stream's feed-forward must fit (see module doc); `params` the registry."""
    g = params.get_float
    tilt = g("CTL_TILT_MAX") if "CTL_TILT_MAX" in params else 0.0
    a_xy, a_z = airframe_accelerations(tilt, thrust_to_weight, g("OFB_ACC_FRAC"))
    return StreamEnvelope(g("MPC_XY_VEL_MAX"), g("MPC_Z_VEL_MAX_UP"), g("MPC_Z_VEL_MAX_DN"), a_xy, a_z)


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
        # Services without a commander (telemetry alone) take no streams: no envelope to keep.
        self._tw = builders.thrust_max / commander.hover_thrust if commander is not None else 1.0
        self.retimer = StreamRetimer(stream_envelope(commander.params, self._tw)
                                     if commander is not None else StreamEnvelope(*(math.inf,) * 5))
        if commander is not None:
            commander.params.on_change(None, self._on_param)
        self._limit_said = -math.inf
        self._was_limited = False
        self.handlers = {
            "SET_POSITION_TARGET_LOCAL_NED": self._on_local,
            "SET_POSITION_TARGET_GLOBAL_INT": self._on_global,
            "SET_ATTITUDE_TARGET": self._on_attitude,
        }

    def _on_param(self, *_args) -> None:
        self.retimer.envelope = stream_envelope(self.commander.params, self._tw)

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
        why = first(vector(VEL, vel, "velocity"), vector(ACC, acc, "acceleration"),
                    optional(YAW, yaw), optional(YAW_RATE, rate))
        if why is not None:
            raise _Refused(why)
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
                snap = self.tm.snapshot
                alt = m.alt + self.builders.home_alt(snap) if GLOBAL_FRAMES[m.coordinate_frame] else m.alt
                why = first(lat_lon(lat, lon, "position"), ALT_AMSL.check(alt, "position altitude AMSL"))
                if why is not None:
                    raise _Refused(why)
                pos_nwu = self.builders.origin(snap).to_local(lat, lon, alt)
            vel, acc, yaw, rate = self._common(m)
        except _Refused as e:
            self._refuse(str(e))
            return
        self._send(pos_nwu, vel, acc, yaw, rate)

    def _on_attitude(self, link: Link, peer: Peer, m) -> None:
        try:
            euler, rates, thrust = self._attitude_fields(m)
        except _Refused as e:
            self._refuse(str(e))
            return
        t = self.tm.snapshot.t
        r = self.commander.offboard_attitude_setpoint(t, euler=euler, rates=rates, thrust=thrust)
        if not r.accepted:
            self._refuse(r.reason)
            return
        self.accepted += 1

    def _attitude_fields(self, m) -> tuple[Vec3 | None, Vec3 | None, float | None]:
        """(ηd NWU/FLU, Ω_d FLU, Tz [N]) of a SET_ATTITUDE_TARGET, None = not given (module doc)."""
        mask = m.type_mask
        if mask & ~ATT_KNOWN_BITS:
            raise _Refused(f"attitude type_mask 0x{mask:x} has bits we do not implement")
        if mask & ATT_THRUST_BODY_SET:
            raise _Refused("3D body thrust (THRUST_BODY_SET) not supported: collective only")
        euler = rates = None
        if not mask & ATT_ATTITUDE_IGNORE:
            q = tuple(float(c) for c in m.q)
            n = math.sqrt(sum(c * c for c in q))
            if not math.isfinite(n) or abs(n - 1.0) > ATT_Q_NORM_TOL:
                raise _Refused(f"attitude quaternion {q} is not a unit quaternion")
            w, x, y, z = quat_flip((q[0] / n, q[1] / n, q[2] / n, q[3] / n))  # NED/FRD → NWU/FLU
            euler = quat_to_euler(w, x, y, z)
        elif not mask & (ATT_ROLL_RATE_IGNORE | ATT_PITCH_RATE_IGNORE):
            yaw_rate = 0.0 if mask & ATT_YAW_RATE_IGNORE else m.body_yaw_rate
            frd = (m.body_roll_rate, m.body_pitch_rate, yaw_rate)
            if not all(math.isfinite(c) and abs(c) <= ATT_RATE_MAX for c in frd):
                raise _Refused(f"body rates {frd} not finite or beyond {ATT_RATE_MAX:.1f} rad/s")
            rates = vec_flip(frd)  # FRD → FLU
        else:
            raise _Refused("attitude setpoint sets neither the attitude nor roll and pitch rates")
        thrust = None
        if not mask & ATT_THROTTLE_IGNORE:
            u = m.thrust
            if not (math.isfinite(u) and 0.0 <= u <= 1.0):
                raise _Refused(f"thrust {u} outside [0, 1]")
            thrust = u * self.builders.thrust_max
        return euler, rates, thrust

    def _send(self, pos_nwu, vel_ned, acc_ned, yaw_ned, rate_ned) -> None:
        if pos_nwu is None and vel_ned is None and acc_ned is None and yaw_ned is None and rate_ned is None:
            self._refuse("nothing set (every field ignored)")
            return
        snap = self.tm.snapshot
        if pos_nwu is not None and self.commander is not None:
            # within the vehicle's reach of home (validate.py): MIS_DIST_MAX, MIS_ALT_MAX
            ref, ref_name = (snap.home.local, "home") if snap.home is not None else (snap.pos, "the vehicle")
            probe = tuple(c if math.isfinite(c) else r for c, r in zip(pos_nwu, ref, strict=True))
            why = Reach.of(self.commander.params).check("position", probe, ref, ref_name)
            if why is not None:
                self._refuse(why)
                return
        t = snap.t
        vel = vec_flip(vel_ned) if vel_ned is not None else None
        acc = vec_flip(acc_ned) if acc_ned is not None else None
        yaw = wrap_pi(-yaw_ned) if yaw_ned is not None else None  # ψ_nwu = −ψ_ned
        rate = -rate_ned if rate_ned is not None else None
        if pos_nwu is not None and vel is not None and all(math.isfinite(c) for c in pos_nwu):
            # a moving point: slowed along its path if the airframe cannot fly it as sent
            out = self.retimer.push(StreamSample(t, pos_nwu, vel, acc or (0.0, 0.0, 0.0), yaw, rate))
            if out.pos is not pos_nwu:
                pos_nwu, vel, yaw, rate = out.pos, out.vel, out.yaw, out.yaw_rate
                acc = out.acc
            self._report_limit()
        else:
            self.retimer.reset()
        r = self.commander.offboard_setpoint(t, pos=pos_nwu, vel=vel, acc=acc, yaw=yaw, yaw_rate=rate)
        if r is not None and not getattr(r, "accepted", True):
            self._refuse(r.reason)
            return
        self.accepted += 1

    def _report_limit(self) -> None:
        """STATUSTEXT: the stream is slowed, and by how much (rate-limited), or on time again."""
        rt = self.retimer
        if rt.limited:
            if self.now - self._limit_said >= LIMIT_SAY_PERIOD_S:
                self._limit_said = self.now
                why = f" ({rt.binding})" if rt.binding else ""
                rate = min(rt.take_slowest(), rt.fit_rate)
                self.text.warning(f"Offboard stream slowed to {100.0 * rate:.0f}% "
                                  f"of its speed{why}, {rt.lag:.1f} s behind")
            self._was_limited = True
        elif self._was_limited:
            self._was_limited = False
            self._limit_said = -math.inf
            self.text.info("Offboard stream on time again")
