"""C² trajectory primitives: each gives position, velocity and acceleration as continuous
functions of time (the controller's Ψ1 = ξ̈d + K1(ξ̇d − υ) needs ξ̈d, so a jump in ξ̈d would be a
jump in thrust and attitude demand).

Primitives start and end either at rest or at a constant velocity, so chaining them where one
ends and the next begins keeps (ξd, ξ̇d, ξ̈d) continuous. Evaluation is plain float maths (it runs
every control tick); planning (choosing durations against limits) happens once per target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

Vec3 = tuple[float, float, float]
State3 = tuple[Vec3, Vec3, Vec3]  # (p, v, a)
State1 = tuple[float, float, float]  # (x, ẋ, ẍ)
ZERO3: Vec3 = (0.0, 0.0, 0.0)


class PosTraj(Protocol):
    @property
    def t0(self) -> float: ...

    @property
    def t_end(self) -> float: ...  # after t_end the trajectory is at rest (or at constant velocity)

    def eval(self, t: float) -> State3: ...


class ScalarTraj(Protocol):
    @property
    def t0(self) -> float: ...

    @property
    def t_end(self) -> float: ...

    def eval(self, t: float) -> State1: ...


# ------------------------------------------------------------------------------------------------
# 1-D building blocks
# ------------------------------------------------------------------------------------------------
@dataclass
class SmoothTrapezoid:
    """Rest-to-rest move over distance D ≥ 0: smooth-step speed up, cruise, smooth-step down.

    Speed during the ramps is V·(3u² − 2u³), u = τ/Ta, so acceleration 6V/Ta·u(1−u) is continuous
    and zero at the ends (C² position), peaks at 1.5·V/Ta, and jerk is at most 6V/Ta². A short move
    lowers V so that the two ramps alone cover D (no cruise).
    """

    dist: float
    v_cruise: float
    t_ramp: float
    t_cruise: float

    @classmethod
    def plan(cls, dist: float, v_max: float, a_max: float, j_max: float) -> SmoothTrapezoid:
        if dist <= 1e-9:
            return cls(0.0, 0.0, 0.0, 0.0)

        def ramp(v: float) -> float:
            # Ta from the acceleration (1.5 V/Ta ≤ A) and jerk (6 V/Ta² ≤ J) limits
            return max(1.5 * v / a_max, math.sqrt(6.0 * v / j_max))

        v = v_max
        ta = ramp(v)
        if v * ta > dist:  # both ramps (distance V·Ta) too long: find V with V·Ta(V) = D
            lo, hi = 0.0, v_max
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if mid * ramp(mid) > dist:
                    hi = mid
                else:
                    lo = mid
            v = lo
            ta = ramp(v)
            if v <= 0.0:
                return cls(0.0, 0.0, 0.0, 0.0)
            ta = dist / v  # exact closure of the distance
        tc = max(0.0, (dist - v * ta) / v)
        return cls(dist, v, ta, tc)

    @property
    def duration(self) -> float:
        return 2.0 * self.t_ramp + self.t_cruise

    def eval(self, tau: float) -> State1:
        """(s, ṡ, s̈) at τ seconds after the start."""
        v, ta, tc, d = self.v_cruise, self.t_ramp, self.t_cruise, self.dist
        if ta <= 0.0 or tau <= 0.0:
            return (0.0, 0.0, 0.0)
        if tau < ta:
            u = tau / ta
            return (v * ta * (u**3 - 0.5 * u**4), v * (3 * u * u - 2 * u**3), 6 * v / ta * u * (1 - u))
        if tau < ta + tc:
            return (0.5 * v * ta + v * (tau - ta), v, 0.0)
        rem = self.duration - tau
        if rem <= 0.0:
            return (d, 0.0, 0.0)
        u = rem / ta
        return (
            d - v * ta * (u**3 - 0.5 * u**4),
            v * (3 * u * u - 2 * u**3),
            -6 * v / ta * u * (1 - u),
        )


@dataclass
class Quartic1:
    """x(τ) = c0 + c1 τ + c2 τ² + c3 τ³ + c4 τ⁴ on [0, T], then at rest at x(T).

    Used as the smoothest brake from (x0, ẋ0, ẍ0) to rest (ẋ = ẍ = 0) with a free end point:
    the minimum-jerk solution with free final position has zero fifth derivative, i.e. a quartic:
    c4 = (ẋ0 + ẍ0 T/2)/(2T³), c3 = −(ẍ0 + 12 c4 T²)/(6T).
    """

    c: tuple[float, float, float, float, float]
    T: float

    @classmethod
    def brake(cls, x0: float, v0: float, a0: float, T: float) -> Quartic1:
        c4 = (v0 + 0.5 * a0 * T) / (2.0 * T**3)
        c3 = -(a0 + 12.0 * c4 * T * T) / (6.0 * T)
        return cls((x0, v0, 0.5 * a0, c3, c4), T)

    def eval(self, tau: float) -> State1:
        tau = min(max(tau, 0.0), self.T)
        c0, c1, c2, c3, c4 = self.c
        x = c0 + tau * (c1 + tau * (c2 + tau * (c3 + tau * c4)))
        v = c1 + tau * (2 * c2 + tau * (3 * c3 + tau * 4 * c4))
        a = 2 * c2 + tau * (6 * c3 + tau * 12 * c4)
        return (x, v, a)


def smoothstep_speed(v0: float, v1: float, ta: float, tau: float) -> State1:
    """Displacement, speed, acceleration of a smooth-step speed change v0 → v1 over ta seconds."""
    dv = v1 - v0
    if ta <= 0.0:
        return (v1 * tau, v1, 0.0)
    if tau < ta:
        u = max(tau, 0.0) / ta
        return (v0 * tau + dv * ta * (u**3 - 0.5 * u**4), v0 + dv * (3 * u * u - 2 * u**3), 6 * dv / ta * u * (1 - u))
    return (v0 * ta + 0.5 * dv * ta + v1 * (tau - ta), v1, 0.0)


# ------------------------------------------------------------------------------------------------
# 3-D position trajectories
# ------------------------------------------------------------------------------------------------
@dataclass
class HoldPos:
    """Stay at p: the reference of a vehicle holding position."""

    settles: ClassVar[bool] = True  # constant from max(t0, t_end) on (Trajectory.sample)

    p: Vec3
    t0: float = 0.0
    t_end: float = 0.0

    def eval(self, t: float) -> State3:
        return (self.p, ZERO3, ZERO3)


@dataclass
class LineMove:
    """Rest-to-rest straight line p0 → p1 along a SmoothTrapezoid profile."""

    settles: ClassVar[bool] = True  # constant from max(t0, t_end) on (Trajectory.sample)

    t0: float
    p0: Vec3
    p1: Vec3
    prof: SmoothTrapezoid
    u: Vec3  # unit direction

    @property
    def t_end(self) -> float:
        return self.t0 + self.prof.duration

    def eval(self, t: float) -> State3:
        s, sd, sdd = self.prof.eval(t - self.t0)
        if t - self.t0 >= self.prof.duration:
            return (self.p1, ZERO3, ZERO3)
        u, p0 = self.u, self.p0
        return (
            (p0[0] + u[0] * s, p0[1] + u[1] * s, p0[2] + u[2] * s),
            (u[0] * sd, u[1] * sd, u[2] * sd),
            (u[0] * sdd, u[1] * sdd, u[2] * sdd),
        )


@dataclass
class Brake3:
    """Smooth stop from any (p, v, a): one Quartic1 per axis, all with the same duration (but
    an overspeed brake, planner.plan_brake: the horizontal pair and the vertical axis each their
    own; the stop ends with the longer)."""

    settles: ClassVar[bool] = True  # constant from max(t0, t_end) on (Trajectory.sample)

    t0: float
    axes: tuple[Quartic1, Quartic1, Quartic1]

    @property
    def t_end(self) -> float:
        a = self.axes
        return self.t0 + max(a[0].T, a[2].T)  # (the horizontal pair shares one duration)

    @property
    def p_stop(self) -> Vec3:
        return tuple(q.eval(q.T)[0] for q in self.axes)  # type: ignore[return-value]

    def eval(self, t: float) -> State3:
        tau = t - self.t0
        x, y, z = self.axes[0].eval(tau), self.axes[1].eval(tau), self.axes[2].eval(tau)
        return ((x[0], y[0], z[0]), (x[1], y[1], z[1]), (x[2], y[2], z[2]))


@dataclass
class VelocityRamp:
    """From p0 at constant velocity v0, change smoothly to v1 over t_ramp and keep v1 forever
    (a landing descent: the reference keeps going down until the land detector triggers)."""

    settles: ClassVar[bool] = False  # v1 is kept forever: the position keeps moving

    t0: float
    p0: Vec3
    v0: Vec3
    v1: Vec3
    t_ramp: float

    @property
    def t_end(self) -> float:
        return self.t0 + self.t_ramp

    def eval(self, t: float) -> State3:
        tau = max(t - self.t0, 0.0)
        ax = [smoothstep_speed(self.v0[i], self.v1[i], self.t_ramp, tau) for i in range(3)]
        p0 = self.p0
        return (
            (p0[0] + ax[0][0], p0[1] + ax[1][0], p0[2] + ax[2][0]),
            (ax[0][1], ax[1][1], ax[2][1]),
            (ax[0][2], ax[1][2], ax[2][2]),
        )


@dataclass
class Chain:
    """Pieces played one after another; piece k takes over at its own t0 (C² by construction:
    each piece starts in the state the previous one ends in). Position pieces (PosTraj) or yaw
    pieces (ScalarTraj) alike: `eval` returns whatever the pieces return."""

    pieces: list[Any]

    @property
    def settles(self) -> bool:
        return bool(self.pieces[-1].settles)

    @property
    def t0(self) -> float:
        return self.pieces[0].t0

    @property
    def t_end(self) -> float:
        return self.pieces[-1].t_end

    def eval(self, t: float) -> State3:
        cur = self.pieces[0]
        for p in self.pieces[1:]:
            if t >= p.t0:
                cur = p
            else:
                break
        return cur.eval(t)


# ------------------------------------------------------------------------------------------------
# Yaw
# ------------------------------------------------------------------------------------------------
@dataclass
class YawConst:
    settles: ClassVar[bool] = True  # constant from max(t0, t_end) on (Trajectory.sample)

    psi: float
    t0: float = 0.0
    t_end: float = 0.0

    def eval(self, t: float) -> State1:
        return (self.psi, 0.0, 0.0)


@dataclass
class YawMove:
    """Rest-to-rest yaw change by `delta` (already the shortest way) along a SmoothTrapezoid."""

    settles: ClassVar[bool] = True  # constant from max(t0, t_end) on (Trajectory.sample)

    t0: float
    psi0: float
    delta: float
    prof: SmoothTrapezoid

    @property
    def t_end(self) -> float:
        return self.t0 + self.prof.duration

    def eval(self, t: float) -> State1:
        s, sd, sdd = self.prof.eval(t - self.t0)
        sgn = 1.0 if self.delta >= 0.0 else -1.0
        return (self.psi0 + sgn * s, sgn * sd, sgn * sdd)


@dataclass
class YawBrake:
    settles: ClassVar[bool] = True  # constant from max(t0, t_end) on (Trajectory.sample)
    t0: float
    q: Quartic1

    @property
    def t_end(self) -> float:
        return self.t0 + self.q.T

    def eval(self, t: float) -> State1:
        return self.q.eval(t - self.t0)


