"""Analytic C² reference trajectories for scenarios: set-point, waypoints, circle, helix,
lemniscate and a CSV table.

Why here and not in `autopilot.guidance`: guidance plans rest-to-rest moves for the commander;
a scenario needs closed-form periodic paths (the paper's case d) and recorded tables, sampled
at absolute simulated time. Waypoints reuse guidance's C² line profiles.

Every reference has `sample(t) -> Reference` (ξd, ξ̇d, ξ̈d, ψd, ψ̇d, ψ̈d) in the internal NWU frame,
evaluated with plain floats (it runs every control tick). The controller's Ψ1 = ξ̈d + K1(ξ̇d − υ)
needs ξ̈d, so every path here is C² in time, including its start: periodic paths are played
along a phase s(t) whose rate ṡ rises from 0 to 1 with a smooth step over `ramp_s` seconds
(ramp_s = 0: the path starts at full speed, the paper's literal reading).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Protocol

from autopilot.control.types import Reference
from autopilot.guidance import Limits, plan_line
from autopilot.guidance.profiles import Chain, HoldPos, PosTraj

Vec3 = tuple[float, float, float]
State1 = tuple[float, float, float]


def line_limits(speed: float) -> Limits:
    """Guidance's default limits with every speed capped at `speed` [m/s] (a line's cruise)."""
    return Limits().with_speed(speed, speed, speed)


# ------------------------------------------------------------------------------------------------
# time warp and yaw
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Phase:
    """s(t) with ṡ = smoothstep: ṡ(0) = 0 → ṡ = 1 after ramp (C² position along any C² curve).

    During the ramp u = t/T: ṡ = 3u² − 2u³, s̈ = 6u(1 − u)/T, s = T(u³ − u⁴/2).
    """

    t0: float = 0.0
    ramp: float = 0.0

    def eval(self, t: float) -> State1:
        tau = t - self.t0
        if tau <= 0.0:
            return (0.0, 0.0, 0.0) if self.ramp > 0.0 else (tau, 1.0, 0.0)
        T = self.ramp
        if tau >= T:
            return (tau - 0.5 * T, 1.0, 0.0)  # s(T) = T/2
        u = tau / T
        return (T * (u ** 3 - 0.5 * u ** 4), u * u * (3.0 - 2.0 * u), 6.0 * u * (1.0 - u) / T)


class PhaseLaw(Protocol):
    """What a curve is played along: s(t) → (s, ṡ, s̈). `Phase`, or e.g. the ramp in and out
    of `gcs_tools.trajectories` (compiled, an attribute typed by a class takes no other class)."""

    def eval(self, t: float) -> State1: ...


@dataclass(frozen=True)
class Yaw:
    """ψd(t) = ψ0 + rate·s + A sin(ω s): constant, constant-rate or oscillating heading."""

    psi0: float = 0.0
    rate: float = 0.0
    amplitude: float = 0.0
    omega: float = 0.0

    def eval(self, s: float, sd: float, sdd: float) -> State1:
        a, w = self.amplitude, self.omega
        sn, cs = math.sin(w * s), math.cos(w * s)
        f = self.psi0 + self.rate * s + a * sn
        f1 = self.rate + a * w * cs  # dψ/ds
        f2 = -a * w * w * sn
        return (f, f1 * sd, f2 * sd * sd + f1 * sdd)


# ------------------------------------------------------------------------------------------------
# references
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SetPoint:
    """Constant ξd (the paper's cases a–c reading,
    docs/controller.md#readings-of-the-ambiguities #14), optionally reached from `start`
    along a minimum-jerk (quintic) blend of `blend_s` seconds: C² with zero ξ̇d, ξ̈d at both ends."""

    pos: Vec3
    yaw: Yaw = Yaw()
    start: Vec3 | None = None
    blend_s: float = 0.0

    def sample(self, t: float) -> Reference:
        psi = self.yaw.eval(t, 1.0, 0.0)
        T = self.blend_s
        if self.start is None or T <= 0.0 or t >= T:
            return Reference(self.pos, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), psi[0], psi[1], psi[2])
        u = max(t, 0.0) / T
        # minimum-jerk blend: b = 10u³ − 15u⁴ + 6u⁵
        b = u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u)
        bd = 30.0 * u * u * (1.0 - u) ** 2 / T
        bdd = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (T * T)
        p0, p1 = self.start, self.pos
        d = (p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2])
        return Reference(
            (p0[0] + b * d[0], p0[1] + b * d[1], p0[2] + b * d[2]),
            (bd * d[0], bd * d[1], bd * d[2]),
            (bdd * d[0], bdd * d[1], bdd * d[2]),
            psi[0], psi[1], psi[2],
        )


@dataclass(frozen=True)
class Curve:
    """Closed-form periodic path along the phase s(t):

    - ``circle``: p(s) = c + r (cos(ωs + φ0) − cos φ0, sin(ωs + φ0) − sin φ0, 0)
    - ``helix``: the circle plus a climb vz·s (the case-d helix of reading #14 is c = 0, r = 1,
      φ0 = 0, ω = 0.5…1, vz = 0.05: xd = cos ωt − 1, yd = sin ωt, zd = 0.5 + 0.05 t)
    - ``lemniscate`` (of Gerono): p(s) = c + (r sin ωs, (r/2) sin 2ωs, 0)

    `c` is where the path starts (s = 0), so a path can begin at the vehicle's initial position.
    """

    kind: str
    start: Vec3
    radius: float
    omega: float
    climb: float = 0.0
    phase0: float = 0.0
    phase: PhaseLaw = Phase()
    yaw: Yaw = Yaw()

    def sample(self, t: float) -> Reference:
        s, sd, sdd = self.phase.eval(t)
        r, w, c = self.radius, self.omega, self.start
        if self.kind == "lemniscate":
            s1, c1 = math.sin(w * s), math.cos(w * s)
            s2, c2 = math.sin(2.0 * w * s), math.cos(2.0 * w * s)
            p = (r * s1, 0.5 * r * s2, 0.0)
            d1 = (r * w * c1, r * w * c2, 0.0)  # dp/ds
            d2 = (-r * w * w * s1, -2.0 * r * w * w * s2, 0.0)  # d²p/ds²
        else:
            a = w * s + self.phase0
            sa, ca = math.sin(a), math.cos(a)
            vz = self.climb if self.kind == "helix" else 0.0
            p = (r * (ca - math.cos(self.phase0)), r * (sa - math.sin(self.phase0)), vz * s)
            d1 = (-r * w * sa, r * w * ca, vz)
            d2 = (-r * w * w * ca, -r * w * w * sa, 0.0)
        # chain rule: ξ̇d = p'(s) ṡ, ξ̈d = p''(s) ṡ² + p'(s) s̈
        sd2 = sd * sd
        psi = self.yaw.eval(s, sd, sdd)
        return Reference(
            (c[0] + p[0], c[1] + p[1], c[2] + p[2]),
            (d1[0] * sd, d1[1] * sd, d1[2] * sd),
            (d2[0] * sd2 + d1[0] * sdd, d2[1] * sd2 + d1[1] * sdd, d2[2] * sd2 + d1[2] * sdd),
            psi[0], psi[1], psi[2],
        )


@dataclass
class Waypoints:
    """Rest-to-rest C² straight legs between points (guidance's smooth-trapezoid line profile),
    holding `hold_s` at each point; the first point is held from t = 0."""

    traj: PosTraj
    yaw: Yaw = Yaw()

    @classmethod
    def plan(cls, points: list[Vec3], hold_s: float, limits: Limits, yaw: Yaw = Yaw(),
             t0: float = 0.0) -> Waypoints:
        pieces: list[PosTraj] = [HoldPos(points[0], t0, t0 + hold_s)]
        t = t0 + hold_s
        for p0, p1 in zip(points[:-1], points[1:], strict=True):
            leg = plan_line(t, p0, p1, limits)
            pieces.append(leg)
            t = leg.t_end
            pieces.append(HoldPos(p1, t, t + hold_s))
            t += hold_s
        return cls(Chain(pieces), yaw)

    def sample(self, t: float) -> Reference:
        p, v, a = self.traj.eval(t)
        psi = self.yaw.eval(t, 1.0, 0.0)
        return Reference(p, v, a, psi[0], psi[1], psi[2])


@dataclass
class Table:
    """A recorded path (t, x, y, z[, yaw]) interpolated by a natural cubic spline per column
    (C²: continuous ξd, ξ̇d, ξ̈d); held at the last sample after the end, first before the start."""

    t: list[float]
    coef: list[list[tuple[float, float, float, float]]]  # per column, per interval: a, b, c, d

    @classmethod
    def fit(cls, t: list[float], columns: list[list[float]]) -> Table:
        from scipy.interpolate import CubicSpline

        coef = []
        for col in columns:
            cs = CubicSpline(t, col, bc_type="natural")
            # scipy's c[k, i] multiplies (x − t_i)^(3−k)
            coef.append([(float(cs.c[3, i]), float(cs.c[2, i]), float(cs.c[1, i]), float(cs.c[0, i]))
                         for i in range(len(t) - 1)])
        return cls(list(t), coef)

    def _eval(self, k: int, i: int, h: float) -> State1:
        a, b, c, d = self.coef[k][i]
        return (a + h * (b + h * (c + h * d)), b + h * (2.0 * c + 3.0 * d * h), 2.0 * c + 6.0 * d * h)

    def sample(self, t: float) -> Reference:
        ts = self.t
        if t <= ts[0] or t >= ts[-1]:
            i = 0 if t <= ts[0] else len(ts) - 2
            h = 0.0 if t <= ts[0] else ts[-1] - ts[-2]
            cols = [(self._eval(k, i, h)[0], 0.0, 0.0) for k in range(len(self.coef))]
        else:
            i = bisect.bisect_right(ts, t) - 1
            h = t - ts[i]
            cols = [self._eval(k, i, h) for k in range(len(self.coef))]
        x, y, z = cols[0], cols[1], cols[2]
        psi = cols[3] if len(cols) > 3 else (0.0, 0.0, 0.0)
        return Reference((x[0], y[0], z[0]), (x[1], y[1], z[1]), (x[2], y[2], z[2]),
                         psi[0], psi[1], psi[2])


__all__ = ["Curve", "Phase", "PhaseLaw", "SetPoint", "Table", "Waypoints", "Yaw"]
