"""Orbit: a C² circle reference around a centre (MAV_CMD_DO_ORBIT, docs/mavlink.md#orbit).

The angle θ about the centre follows a smooth-step angular speed change θ̇: ω0 → ω1 over `ta`
(θ̈ continuous and zero at both ends), then constant ω1; a finite orbit (`angle` > 0) ramps back
down to rest after sweeping `angle`. On the circle

    ξd  = c + r (cos θ, sin θ, 0)
    ξ̇d  = r θ̇ (−sin θ, cos θ, 0)
    ξ̈d  = r θ̈ (−sin θ, cos θ, 0) − r θ̇² (cos θ, sin θ, 0)

so (ξd, ξ̇d, ξ̈d) are continuous wherever θ, θ̇, θ̈ are; a circle started at rest (ω0 = 0) joins
a go-to that stopped on the circle without a jump. Internal frame NWU: θ counter-clockwise seen
from above, so MAVLink's clockwise orbit (positive radius) is ω < 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from .planner import Limits, Trajectory, plan_goto
from .profiles import Chain, State1, State3, Vec3, smoothstep_speed

#: ORBIT_YAW_BEHAVIOUR values (MAVLink common)
YAW_TO_CENTRE, YAW_INITIAL, YAW_UNCONTROLLED, YAW_TANGENT, YAW_RC, YAW_UNCHANGED = range(6)
RAMP_MIN_S = 1.0  # [s] shortest angular-speed ramp (keeps the jerk small at low speed)


def orbit_speed_limit(radius: float, a_xy: float) -> float:
    """Largest tangential speed v whose centripetal acceleration v²/r is within a_xy."""
    return math.sqrt(a_xy * abs(radius))


@dataclass
class AngleProfile:
    """θ(τ) − θ0: ω0 → ω1 over ta, cruise, and (finite orbit) ω1 → 0 over ta at the end."""

    omega0: float
    omega1: float
    ta: float
    t_cruise_end: float = math.inf  # τ where the final ramp down starts (inf: forever)

    def eval(self, tau: float) -> State1:
        if tau <= self.t_cruise_end:
            return smoothstep_speed(self.omega0, self.omega1, self.ta, tau)
        th, _, _ = smoothstep_speed(self.omega0, self.omega1, self.ta, self.t_cruise_end)
        d, w, a = smoothstep_speed(self.omega1, 0.0, self.ta, tau - self.t_cruise_end)
        return (th + d, w, a)

    @property
    def duration(self) -> float:
        return self.t_cruise_end + self.ta


@dataclass
class OrbitPos:
    """The circle (PosTraj): centre (cx, cy) at height z, radius r > 0, from angle θ0 at t0."""

    settles: ClassVar[bool] = False  # replaced by the finite variant's own flag below

    t0: float
    centre: tuple[float, float]
    z: float
    r: float
    theta0: float
    prof: AngleProfile

    @property
    def t_end(self) -> float:
        return self.t0 + self.prof.duration if math.isfinite(self.prof.t_cruise_end) else math.inf

    def angle(self, t: float) -> State1:
        """(θ, θ̇, θ̈) at t."""
        th, w, a = self.prof.eval(max(t - self.t0, 0.0))
        if t >= self.t_end:
            w = a = 0.0
        return (self.theta0 + th, w, a)

    def eval(self, t: float) -> State3:
        th, w, al = self.angle(t)
        c, s, r = math.cos(th), math.sin(th), self.r
        return (
            (self.centre[0] + r * c, self.centre[1] + r * s, self.z),
            (-r * w * s, r * w * c, 0.0),
            (-r * al * s - r * w * w * c, r * al * c - r * w * w * s, 0.0),
        )


@dataclass
class FiniteOrbitPos(OrbitPos):
    settles: ClassVar[bool] = True  # at rest on the circle after t_end


@dataclass
class OrbitYaw:
    """ψd on the circle: θ + offset (towards the centre: π; along the track: ±π/2), or constant."""

    settles: ClassVar[bool] = False
    circle: OrbitPos
    offset: float | None  # None: keep `psi_const`
    psi_const: float = 0.0

    @property
    def t0(self) -> float:
        return self.circle.t0

    @property
    def t_end(self) -> float:
        return self.circle.t_end

    def eval(self, t: float) -> State1:
        if self.offset is None:
            return (self.psi_const, 0.0, 0.0)
        th, w, a = self.circle.angle(t)
        return (th + self.offset, w, a)


@dataclass
class FiniteOrbitYaw(OrbitYaw):
    settles: ClassVar[bool] = True


def yaw_offset(behaviour: int, omega: float) -> float | None:
    """ψ − θ for a yaw behaviour (None: hold the heading)."""
    if behaviour == YAW_TO_CENTRE:
        return math.pi
    if behaviour == YAW_TANGENT:
        return math.copysign(math.pi / 2, omega) if omega != 0.0 else math.pi / 2
    return None


def ramp_time(v_from: float, v_to: float, lim: Limits) -> float:
    """Ramp so the tangential acceleration (peak 1.5 Δv / ta) stays within half of a_xy."""
    return max(RAMP_MIN_S, 3.0 * abs(v_to - v_from) / lim.a_xy)


def circle_from(t: float, centre: tuple[float, float], z: float, r: float, theta0: float,
                omega0: float, omega1: float, angle: float, lim: Limits) -> OrbitPos:
    """The circle from θ0 at angular speed ω0, changing to ω1; `angle` > 0 ends after that sweep."""
    ta = ramp_time(r * omega0, r * omega1, lim)
    if angle > 0.0 and omega1 != 0.0:
        # sweep of the two ramps ≈ (ω0 + ω1)/2 ta + ω1/2 ta; cruise fills the rest
        ramps = 0.5 * (omega0 + omega1) * ta + 0.5 * omega1 * ta
        cruise = (math.copysign(angle, omega1) - ramps) / omega1
        prof = AngleProfile(omega0, omega1, ta, ta + max(cruise, 0.0))
        return FiniteOrbitPos(t, centre, z, r, theta0, prof)
    return OrbitPos(t, centre, z, r, theta0, AngleProfile(omega0, omega1, ta))


def orbit_trajectory(circle: OrbitPos, yaw: OrbitYaw, approach: Trajectory | None) -> Trajectory:
    """The circle (after the approach go-to, if any) as one Trajectory."""
    if approach is None:
        return Trajectory(circle, yaw)
    return Trajectory(Chain([approach.pos, circle]), Chain([approach.yaw, yaw]))


def entry_point(pos: Vec3, centre: tuple[float, float], r: float, heading: float) -> float:
    """θ of the point of the circle nearest `pos` (from the centre: behind the heading)."""
    dx, dy = pos[0] - centre[0], pos[1] - centre[1]
    if math.hypot(dx, dy) < 1e-3:
        return heading + math.pi
    return math.atan2(dy, dx)


def plan_orbit(t: float, ref, centre: tuple[float, float], z: float, radius: float, speed: float,
               behaviour: int, angle: float, lim: Limits
               ) -> tuple[Trajectory, OrbitPos, OrbitYaw]:
    """Fly to the nearest point of the circle (stopping there, facing as the orbit will), then
    go round it. `radius` > 0 clockwise seen from above (MAVLink), < 0 counter-clockwise."""
    r = abs(radius)
    omega = -speed / r if radius > 0 else speed / r
    th0 = entry_point(ref.pos, centre, r, ref.yaw)
    off = yaw_offset(behaviour, omega)
    target = (centre[0] + r * math.cos(th0), centre[1] + r * math.sin(th0), z)
    approach = plan_goto(t, ref, target, None if off is None else th0 + off, lim)
    t1 = approach.t_end
    psi_hold = approach.yaw.eval(t1)[0]
    circle = circle_from(t1, centre, z, r, th0, 0.0, omega, angle, lim)
    yaw_cls = FiniteOrbitYaw if circle.settles else OrbitYaw
    yaw = yaw_cls(circle, off, psi_hold)
    return orbit_trajectory(circle, yaw, approach), circle, yaw


def replan_speed(t: float, circle: OrbitPos, yaw: OrbitYaw, speed: float, lim: Limits
                 ) -> tuple[Trajectory, OrbitPos, OrbitYaw]:
    """Change the tangential speed on the circle, continuing from the angle and rate now."""
    th, w, _ = circle.angle(t)
    omega1 = math.copysign(speed / circle.r, w if w != 0.0 else circle.prof.omega1 or 1.0)
    new = circle_from(t, circle.centre, circle.z, circle.r, th, w, omega1, 0.0, lim)
    ny = OrbitYaw(new, yaw.offset, yaw.psi_const)
    return Trajectory(new, ny), new, ny
