"""Offboard setpoint filter: any subset of position, velocity, acceleration, yaw, yaw rate in,
a C² reference (ξd, ξ̇d, ξ̈d, ψd, ψ̇d, ψ̈d) out.

Why a filter: external setpoints arrive at ~20 Hz as steps and may name only some quantities
(MAVLink SET_POSITION_TARGET_* type_mask). The controller needs a continuous ξ̈d, so each axis
runs a jerk-driven chain p̈' = j whose state (p, v, a) is the reference; a is the integral of a
bounded jerk, hence continuous (C² position). The jerk comes from a cascade in which only the
*corrections* are held to the planner's limits (MPC_XY_VEL_MAX, MPC_ACC_HOR, ...):

    e  = p_sp − p
    v* = v_ff + ê · min(kp |e|, √(2 a_b |e|), v_max)      (position given; a_b = ½ a_max)
    a* = a_ff + sat(kv (v* − v), a_max)
    j  = sat(ka (a* − a), j_max)

with kp = ω/3, kv = ω, ka = 3ω: in the linear region the characteristic polynomial is (s + ω)³
(critically damped), and the √ law brakes a large step in time, so a step of any size settles
without overshoot. The stream's own feed-forward (v_ff, a_ff) passes unlimited, as in PX4's
offboard: a smooth stream (e.g. a circle) is followed with error O((ω_sp/ω)³) whatever its
acceleration; what the airframe cannot fly is slowed along the path upstream
(`autopilot.guidance.stream_timing`), not cut here. A velocity-only stream names the speed
itself, so its speed is held to v_max.
A setpoint that carries a velocity (and acceleration) describes a moving point, so between
stream messages it is extrapolated, p_sp(τ) = p + v τ + ½ a τ², instead of being held (a held
20 Hz circle setpoint would lag by half a message period); after `max_extrapolation` without a
new message the point is held where it got to, without feed-forward (a gap is smoothed, not
flown on forever). Yaw uses the same chain on the wrapped yaw error. Integration is exact for
a constant jerk over each sub-step (≤ 2 ms), plain floats only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.control.types import Reference

from .planner import Limits, wrap_pi

Vec3 = tuple[float, float, float]
SUBSTEP = 0.002  # [s]
#: Share of the planner acceleration a position correction brakes with (√(2 a e) law), so
#: the jerk-limited chain still stops it without overshoot.
BRAKE_SHARE = 0.5
#: The stream's jerk is estimated from the accelerations of two messages at most JFF_MAX_GAP [s]
#: apart and passed as feed-forward up to JFF_MAX [m/s³] (more is a jump for the filter to smooth).
JFF_MAX_GAP = 0.25
JFF_MAX = 30.0


@dataclass
class OffboardTarget:
    """The latest setpoint; None means "not given" (masked out in type_mask)."""

    pos: Vec3 | None = None
    vel: Vec3 | None = None
    acc: Vec3 | None = None
    yaw: float | None = None
    yaw_rate: float | None = None

    def __post_init__(self) -> None:
        for name in ("pos", "vel", "acc"):
            v = getattr(self, name)
            if v is not None:
                if len(v) != 3 or not all(math.isfinite(c) for c in v):
                    raise ValueError(f"offboard {name} {v!r} must be 3 finite numbers")
                setattr(self, name, (float(v[0]), float(v[1]), float(v[2])))
        for name in ("yaw", "yaw_rate"):
            v = getattr(self, name)
            if v is not None and not math.isfinite(v):
                raise ValueError(f"offboard {name} {v!r} must be finite")
        if self.pos is None and self.vel is None and self.acc is None and self.yaw is None \
                and self.yaw_rate is None:
            raise ValueError("offboard setpoint gives nothing (all fields masked)")


def _sat(x: float, lim: float) -> float:
    return lim if x > lim else (-lim if x < -lim else x)


class OffboardFilter:
    """Jerk-limited tracker of offboard setpoints (see module doc)."""

    def __init__(self, limits: Limits, omega: float = 4.0) -> None:
        if not (math.isfinite(omega) and omega > 0.0):
            raise ValueError(f"offboard filter bandwidth {omega!r} must be > 0")
        self.limits = limits
        self.omega = omega
        self.p = [0.0, 0.0, 0.0]
        self.v = [0.0, 0.0, 0.0]
        self.a = [0.0, 0.0, 0.0]
        self.psi = 0.0
        self.r = 0.0
        self.ra = 0.0
        self.t = 0.0
        self.target = OffboardTarget(pos=(0.0, 0.0, 0.0))
        self._t_sp = 0.0  # when the current setpoint was given
        self.max_extrapolation = 1.0  # [s] (the commander's stream timeout is shorter)
        self._hold_yaw = 0.0
        self._jff: Vec3 = (0.0, 0.0, 0.0)  # the stream's jerk, from its last two accelerations

    def reset(self, t: float, ref: Reference) -> None:
        """Start from the reference being flown now, so entering Offboard is seamless."""
        self.t = t
        self.p = list(ref.pos)
        self.v = list(ref.vel)
        self.a = list(ref.acc)
        self.psi, self.r, self.ra = ref.yaw, ref.yaw_rate, ref.yaw_acc
        self._hold_yaw = ref.yaw

    def set_target(self, target: OffboardTarget, t: float | None = None) -> None:
        """Replace the setpoint. Masked-out fields are ignored (MAVLink type_mask semantics):
        without a position the axes follow velocity/acceleration; without yaw or yaw rate the
        heading at this moment is held."""
        t_sp = self.t if t is None else t
        prev, prev_t = self.target, self._t_sp
        self._jff = (0.0, 0.0, 0.0)
        if (target.acc is not None and target.vel is not None and prev.acc is not None
                and prev.vel is not None and 0.0 < t_sp - prev_t <= JFF_MAX_GAP):
            dt = t_sp - prev_t
            j = [(target.acc[i] - prev.acc[i]) / dt for i in range(3)]
            n = math.sqrt(j[0] ** 2 + j[1] ** 2 + j[2] ** 2)
            if n > JFF_MAX:  # a jump, not a smooth stream: mostly the filter's to smooth
                j = [c * JFF_MAX / n for c in j]
            self._jff = (j[0], j[1], j[2])
        self.target = target
        self._t_sp = t_sp
        if target.yaw is None and target.yaw_rate is None:
            self._hold_yaw = self.psi

    def step(self, t: float) -> Reference:
        """Advance to time t and return the reference there."""
        dt_total = t - self.t
        if dt_total > 0.0:
            n = max(1, int(math.ceil(dt_total / SUBSTEP - 1e-9)))
            h = dt_total / n
            for k in range(n):
                tau = min(max(self.t + k * h - self._t_sp, 0.0), self.max_extrapolation)
                self._advance(h, tau)
            self.t = t
        return Reference(
            (self.p[0], self.p[1], self.p[2]),
            (self.v[0], self.v[1], self.v[2]),
            (self.a[0], self.a[1], self.a[2]),
            wrap_pi(self.psi),
            self.r,
            self.ra,
        )

    # ---- internals -----------------------------------------------------------------------
    def _advance(self, h: float, tau: float) -> None:
        w = self.omega
        kp, kv, ka = w / 3.0, w, 3.0 * w
        lim = self.limits
        tg = self.target
        # a moving point not renewed for max_extrapolation: hold where it got to, no feed-forward
        stale = tg.pos is not None and tg.vel is not None and tau >= self.max_extrapolation
        vff = [0.0, 0.0, 0.0]
        aff = [0.0, 0.0, 0.0]
        jff = self._jff if not stale else (0.0, 0.0, 0.0)
        perr = [0.0, 0.0, 0.0]  # p_sp(τ) − p
        for i in range(3):
            a_i = tg.acc[i] if tg.acc is not None else 0.0
            j_i = jff[i]
            if tg.vel is not None:
                vff[i] = tg.vel[i] + tau * (a_i + 0.5 * j_i * tau)
            if tg.acc is not None:
                aff[i] = a_i + j_i * tau
            if tg.pos is not None:
                psp = tg.pos[i]
                if tg.vel is not None:  # the setpoint moves: p + v τ + ½ a τ² + ⅙ j τ³
                    psp += tau * (tg.vel[i] + tau * (0.5 * a_i + j_i * tau / 6.0))
                perr[i] = psp - self.p[i]
        if stale:
            vff = [0.0, 0.0, 0.0]
            aff = [0.0, 0.0, 0.0]
        # Only the corrections (a step, a gap, a start away from the stream) are held to the
        # planner's limits; the stream's own feed-forward passes untouched (as PX4's offboard
        # does): a smooth stream is the reference, its feasibility is the sender's business
        # (and the time scaling's upstream, autopilot.guidance.stream_timing).
        vstar = [0.0, 0.0, 0.0]
        if tg.pos is not None:
            ucorr = [0.0, 0.0, 0.0]
            ab_xy, ab_z = BRAKE_SHARE * lim.a_xy, BRAKE_SHARE * lim.a_z
            exy = math.hypot(perr[0], perr[1])
            if exy > 0.0:
                u = min(kp * exy, math.sqrt(2.0 * ab_xy * exy), lim.v_xy) / exy
                ucorr[0], ucorr[1] = u * perr[0], u * perr[1]
            ez = abs(perr[2])
            if ez > 0.0:
                vz_lim = lim.v_up if perr[2] > 0.0 else lim.v_down
                ucorr[2] = math.copysign(min(kp * ez, math.sqrt(2.0 * ab_z * ez), vz_lim), perr[2])
            for i in range(3):
                vstar[i] = vff[i] + ucorr[i]
        elif tg.vel is not None:
            vstar = vff
        else:
            vstar = list(self.v)  # acceleration-only: velocity follows the integral
        if tg.pos is None and tg.vel is not None:
            # a velocity-only stream names the speed itself: the planner's speed limits apply
            _limit_xy(vstar, lim.v_xy)
            vstar[2] = min(max(vstar[2], -lim.v_down), lim.v_up)
        acorr = [0.0, 0.0, 0.0]
        if tg.pos is not None or tg.vel is not None:
            for i in range(3):
                acorr[i] = kv * (vstar[i] - self.v[i])
        elif tg.acc is not None:
            acorr = list(aff)  # acceleration only: a bare command, limited like a correction
            aff = [0.0, 0.0, 0.0]
        _limit_xy(acorr, lim.a_xy)
        acorr[2] = _sat(acorr[2], lim.a_z)
        for i in range(3):
            # the stream's own jerk passes; the chain's correction of it is held to j_max
            j = jff[i] + _sat(ka * (aff[i] + acorr[i] - self.a[i]) - jff[i], lim.j_max)
            self._integrate(i, j, h)
        # yaw: same chain on the wrapped yaw error
        if tg.yaw is not None:
            rstar = (tg.yaw_rate or 0.0) + kp * wrap_pi(tg.yaw - self.psi)
        elif tg.yaw_rate is not None:
            rstar = tg.yaw_rate
        else:
            rstar = kp * wrap_pi(self._hold_yaw - self.psi)
        rstar = _sat(rstar, lim.yaw_rate)
        rastar = _sat(kv * (rstar - self.r), lim.yaw_acc)
        jy = ka * (rastar - self.ra)
        self.psi += h * (self.r + h * (0.5 * self.ra + h * jy / 6.0))
        self.r += h * (self.ra + 0.5 * h * jy)
        self.ra += h * jy
        # keep ψ bounded without changing its meaning
        if self.psi > math.pi or self.psi < -math.pi:
            self.psi = wrap_pi(self.psi)

    def _integrate(self, i: int, j: float, h: float) -> None:
        p, v, a = self.p[i], self.v[i], self.a[i]
        self.p[i] = p + h * (v + h * (0.5 * a + h * j / 6.0))
        self.v[i] = v + h * (a + 0.5 * h * j)
        self.a[i] = a + h * j


def _limit_xy(vec: list[float], lim: float) -> None:
    n = math.hypot(vec[0], vec[1])
    if n > lim:
        s = lim / n
        vec[0] *= s
        vec[1] *= s
