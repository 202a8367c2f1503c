"""Time scaling of an offboard stream the airframe cannot fly as sent.

Why: a stream with feed-forward (position + velocity + acceleration) describes a path *and* a
timing. When its speed or acceleration is past what the vehicle can do (the tilt guard and the
thrust margin, not the planner's comfort limits), cutting the acceleration, as a saturated filter
does, makes the reference leave the path and wander (docs/controller.md). Slowing the stream's
clock keeps the path: the reference is the stream evaluated at a stream time τ that runs at a rate
s = dτ/dt ≤ 1, so

    ξd(t) = p(τ),   ξ̇d = s v(τ),   ξ̈d = s² a(τ) + ṡ v(τ)

with s chosen so that |s v| and |s² a| stay inside the envelope. Received setpoints are kept in a
buffer by arrival time and p(τ) is the latest one before τ extrapolated with its own velocity and
acceleration (no interpolation between samples: a step in the stream stays a step, and the
offboard filter smooths it). Once the stream is feasible again s rises a little above 1 until τ
has caught up with the stream, then the setpoints pass through untouched (bit for bit).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

# the envelope is the contract's: a ground station plans its streams within it (coax-gcs traj)
from simlink.offboard_envelope import G, StreamEnvelope, airframe_accelerations

Vec3 = tuple[float, float, float]

__all__ = ["G", "StreamEnvelope", "StreamRetimer", "StreamSample", "airframe_accelerations"]

#: s follows its target with |ṡ| ≤ S_RATE_MAX [1/s], |s̈| ≤ S_ACC_MAX [1/s²] (gains in 1/s)
S_RATE_MAX = 1.5
S_ACC_MAX = 6.0
S_GAIN = 6.0
S_RATE_GAIN = 20.0
LOOK_AHEAD_S = 0.3  # [s] the speed the stream will have this much later counts already
#: While behind, s may exceed 1 by up to this (catching up, where the envelope allows).
CATCH_UP_MAX = 0.25
CATCH_UP_GAIN = 0.2  # [1/s] s − 1 = gain × lag, up to CATCH_UP_MAX
ON_TIME_S = 1e-3  # [s] a lag below this counts as on time
STREAM_GAP_S = 1.0  # [s] a silence this long ends the stream: the next message starts a new one
MAX_LAG_S = 120.0  # [s] the buffer never holds more than this much of the past stream
SUBSTEP_S = 0.01  # [s] integration step of τ and s


@dataclass(frozen=True)
class StreamSample:
    """One received setpoint of a moving point (NWU; yaw None = not given)."""

    t: float
    pos: Vec3
    vel: Vec3
    acc: Vec3
    yaw: float | None = None
    yaw_rate: float | None = None

    def at(self, tau: float) -> tuple[Vec3, Vec3, Vec3, float | None, float | None]:
        """The point extrapolated to stream time τ with its own velocity and acceleration."""
        d = tau - self.t
        p, v, a = self.pos, self.vel, self.acc
        pos = (p[0] + d * (v[0] + 0.5 * a[0] * d), p[1] + d * (v[1] + 0.5 * a[1] * d),
               p[2] + d * (v[2] + 0.5 * a[2] * d))
        vel = (v[0] + a[0] * d, v[1] + a[1] * d, v[2] + a[2] * d)
        yaw = self.yaw
        if yaw is not None and self.yaw_rate is not None:
            yaw += self.yaw_rate * d
        return pos, vel, a, yaw, self.yaw_rate


class StreamRetimer:
    """Plays a stream of moving-point setpoints on a clock slowed to fit a `StreamEnvelope`."""

    def __init__(self, envelope: StreamEnvelope) -> None:
        self.envelope = envelope
        self._buf: deque[StreamSample] = deque()
        self.tau = 0.0  # stream time being flown [s]
        self.t = 0.0  # the time τ was last advanced to [s]
        self.s = 1.0  # dτ/dt
        self.s_dot = 0.0
        self.binding = ""  # what limits the stream now ("" = nothing)
        self.fit_rate = 1.0  # the rate s is heading for (≤ 1 while the envelope binds)
        self.slowest = 1.0  # smallest s since `take_slowest`

    @property
    def lag(self) -> float:
        """How far behind the stream the reference is [s]."""
        return self.t - self.tau

    @property
    def limited(self) -> bool:
        return self.lag > ON_TIME_S or self.s < 1.0

    def take_slowest(self) -> float:
        """The smallest s since the last call (for a rate-limited report), then start over."""
        s, self.slowest = self.slowest, self.s
        return s

    def push(self, sample: StreamSample) -> StreamSample:
        """Add a received setpoint (at its arrival time) and return what to fly at that time."""
        if not self._buf or sample.t - self._buf[-1].t > STREAM_GAP_S:
            self._restart(sample.t)
        self._buf.append(sample)
        self._advance(sample.t)
        if not self.limited:
            self._buf.clear()
            self._buf.append(sample)
            return sample  # on time and feasible: the setpoint as sent
        pos, vel, acc, yaw, rate = self._current().at(self.tau)
        s, sd = self.s, self.s_dot
        return StreamSample(
            sample.t, pos,
            (s * vel[0], s * vel[1], s * vel[2]),
            (s * s * acc[0] + sd * vel[0], s * s * acc[1] + sd * vel[1], s * s * acc[2] + sd * vel[2]),
            yaw, rate * s if rate is not None else None,
        )

    def reset(self) -> None:
        """Forget the stream (a setpoint that is not a moving point, or a new client)."""
        self._buf.clear()
        self.s, self.s_dot, self.binding = 1.0, 0.0, ""

    # ---- internals -----------------------------------------------------------------------
    def _restart(self, t: float) -> None:
        self.reset()
        self.tau = self.t = t
        self.slowest = 1.0

    def _current(self) -> StreamSample:
        buf = self._buf
        while len(buf) > 1 and buf[1].t <= self.tau:
            buf.popleft()
        return buf[0]

    def _advance(self, t: float) -> None:
        dt_total = t - self.t
        if dt_total <= 0.0:
            return
        if t - self.tau > MAX_LAG_S:
            self.tau = t - MAX_LAG_S
        n = max(1, int(math.ceil(dt_total / SUBSTEP_S - 1e-9)))
        h = dt_total / n
        env = self.envelope
        for k in range(n):
            now = self.t + (k + 1) * h
            _p, vel, acc, _y, _r = self._current().at(self.tau)
            s_fit, why = env.rate_for(vel, acc)
            # where the stream is heading (its speed in LOOK_AHEAD_S): slow down before, not after
            ahead = (vel[0] + acc[0] * LOOK_AHEAD_S, vel[1] + acc[1] * LOOK_AHEAD_S,
                     vel[2] + acc[2] * LOOK_AHEAD_S)
            s_ahead, why_ahead = env.rate_for(ahead, acc)
            if s_ahead < s_fit:
                s_fit, why = s_ahead, why_ahead
            lag = now - self.tau
            s_cap = 1.0 + min(CATCH_UP_MAX, CATCH_UP_GAIN * lag) if lag > ON_TIME_S else 1.0
            target = min(s_fit, s_cap)
            self.binding = why if s_fit < 1.0 else ""
            self.fit_rate = min(1.0, s_fit)
            # s follows its target as a second-order system (ṡ and s̈ bounded), so the tangential
            # term ṡ v of ξ̈d is continuous: √ law on the error, then a rate loop
            e = target - self.s
            speed = math.sqrt(vel[0] ** 2 + vel[1] ** 2 + vel[2] ** 2)
            sd_max = min(S_RATE_MAX, env.a_xy / speed) if speed > 0.0 else S_RATE_MAX
            sd_star = math.copysign(min(S_GAIN * abs(e), math.sqrt(2.0 * S_ACC_MAX * abs(e)),
                                        sd_max), e)
            sdd = max(-S_ACC_MAX, min(S_ACC_MAX, S_RATE_GAIN * (sd_star - self.s_dot)))
            self.s += h * (self.s_dot + 0.5 * h * sdd)
            self.s_dot += h * sdd
            self.tau = min(self.tau + self.s * h, now)
            if self.tau >= now - ON_TIME_S and self.s >= 1.0 and s_fit >= 1.0:
                self.tau, self.s, self.s_dot = now, 1.0, 0.0
            self.slowest = min(self.slowest, self.s)
        self.t = t
