"""Turn targets into C² references within speed, acceleration and jerk limits.

Every plan starts from the reference state the vehicle is flying *now* (ξd, ξ̇d, ξ̈d, ψd, ψ̇d,
ψ̈d), so switching target or mode never makes the reference jump. If that state is moving, the
plan first brakes it smoothly to rest (a quartic, see profiles.Quartic1), then flies a
rest-to-rest straight line. Horizontal and vertical limits are separate (as PX4's MPC_XY_* and
MPC_Z_*); along a slanted line the tighter one governs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from autopilot.control.types import Reference
from simlink.frames import wrap_pi

from .profiles import (
    ZERO3,
    Brake3,
    Chain,
    HoldPos,
    LineMove,
    PosTraj,
    Quartic1,
    ScalarTraj,
    SmoothTrapezoid,
    Vec3,
    VelocityRamp,
    YawBrake,
    YawConst,
    YawMove,
)

REST_EPS = 1e-6


@dataclass(frozen=True)
class Limits:
    """Kinematic limits of the references (all positive)."""

    v_xy: float = 1.0  # [m/s] horizontal speed
    v_up: float = 1.0  # [m/s] climb
    v_down: float = 0.7  # [m/s] descent
    a_xy: float = 1.0  # [m/s²] horizontal acceleration
    a_z: float = 1.0  # [m/s²] vertical acceleration
    j_max: float = 4.0  # [m/s³] jerk
    yaw_rate: float = 0.8  # [rad/s]
    yaw_acc: float = 1.5  # [rad/s²]

    def __post_init__(self) -> None:
        for k in ("v_xy", "v_up", "v_down", "a_xy", "a_z", "j_max", "yaw_rate", "yaw_acc"):
            v = getattr(self, k)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"guidance limit {k}={v!r} must be finite and > 0")

    def with_speed(self, v_xy: float | None = None, v_up: float | None = None,
                   v_down: float | None = None) -> Limits:
        return Limits(
            v_xy if v_xy is not None else self.v_xy,
            v_up if v_up is not None else self.v_up,
            v_down if v_down is not None else self.v_down,
            self.a_xy, self.a_z, self.j_max, self.yaw_rate, self.yaw_acc,
        )


SETTLE_MARGIN_S = 1e-6


@dataclass
class Trajectory:
    """A position trajectory and a yaw trajectory sampled together into a `Reference`.

    Once both have settled (their last pieces are constant from then on, `settles`), the
    Reference is computed once and handed out again: a hovering vehicle samples the same state
    500 times a second. Nothing mutates a Reference, so sharing one is safe.
    """

    pos: PosTraj
    yaw: ScalarTraj
    _settle_t: float = field(default=math.inf, init=False, repr=False, compare=False)
    _settled: Reference | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if getattr(self.pos, "settles", False) and getattr(self.yaw, "settles", False):
            # + 1 µs: past t_end = t0 + T a piece may still be a rounding error short of T
            self._settle_t = max(_last_t0(self.pos), _last_t0(self.yaw), self.t_end) + SETTLE_MARGIN_S

    @property
    def t_end(self) -> float:
        return max(self.pos.t_end, self.yaw.t_end)

    def done(self, t: float) -> bool:
        return t >= self.t_end

    def sample(self, t: float) -> Reference:
        if t >= self._settle_t:
            ref = self._settled
            if ref is None:
                ref = self._settled = self._eval(t)
            return ref
        return self._eval(t)

    def _eval(self, t: float) -> Reference:
        p, v, a = self.pos.eval(t)
        psi, r, al = self.yaw.eval(t)
        # ψd is wrapped to [−π, π) like the measured ψ; the controller wraps ψ − ψd.
        return Reference(p, v, a, wrap_pi(psi), r, al)


def _last_t0(traj: PosTraj | ScalarTraj) -> float:
    """When the piece that plays last starts (a Chain's last piece, or the trajectory itself)."""
    pieces = getattr(traj, "pieces", None)
    return pieces[-1].t0 if pieces else traj.t0  # type: ignore[attr-defined]


def _norm2(x: float, y: float) -> float:
    return math.hypot(x, y)


def at_rest(ref: Reference) -> bool:
    return (
        max(abs(c) for c in ref.vel) < REST_EPS
        and max(abs(c) for c in ref.acc) < REST_EPS
    )


def yaw_at_rest(ref: Reference) -> bool:
    return abs(ref.yaw_rate) < REST_EPS and abs(ref.yaw_acc) < REST_EPS


# ------------------------------------------------------------------------------------------------
#: a reference faster than OVERSPEED × the speed limits (what only the inner loop flies: an
#: attitude-level Offboard stream handing over to Hold or Land) is braked at that many times the
#: acceleration limit, so it stops in the time it would from the limit speed, up to
#: OVERSPEED_ACC_MAX (PX4's MPC_ACC_UP_MAX default): from a 19 m/s climb 67 m instead of 330 m
OVERSPEED = 1.5
OVERSPEED_ACC_MAX = 4.0  # [m/s²]


def _overspeed_limits(v: Vec3, lim: Limits) -> Limits:
    """`lim` with the acceleration of an axis group raised for a speed beyond OVERSPEED × its
    limit (see OVERSPEED); `lim` itself otherwise."""
    vxy = _norm2(v[0], v[1])
    vz_lim = lim.v_up if v[2] > 0.0 else lim.v_down
    a_xy, a_z = lim.a_xy, lim.a_z
    if vxy > OVERSPEED * lim.v_xy:
        a_xy = max(a_xy, min(OVERSPEED_ACC_MAX, a_xy * vxy / lim.v_xy))
    if abs(v[2]) > OVERSPEED * vz_lim:
        a_z = max(a_z, min(OVERSPEED_ACC_MAX, a_z * abs(v[2]) / vz_lim))
    if a_xy == lim.a_xy and a_z == lim.a_z:
        return lim
    return Limits(lim.v_xy, lim.v_up, lim.v_down, a_xy, a_z, lim.j_max, lim.yaw_rate, lim.yaw_acc)


def plan_brake(t: float, ref: Reference, lim: Limits) -> Brake3 | None:
    """Smoothest stop from the current reference state, or None if already at rest."""
    if at_rest(ref):
        return None
    v, a = ref.vel, ref.acc
    over = _overspeed_limits(v, lim)
    if over is not lim:  # beyond the speed limits: each axis group stops in its own time
        return _brake_split(t, ref, over)
    vxy, vz = _norm2(v[0], v[1]), abs(v[2])
    speed = math.sqrt(vxy * vxy + vz * vz)
    T = max(
        1.5 * vxy / lim.a_xy,  # peak deceleration of the a0 = 0 quartic is 1.5 v0/T
        1.5 * vz / lim.a_z,
        math.sqrt(6.0 * speed / lim.j_max),
        math.sqrt(_norm2(a[0], a[1]) ** 2 + a[2] ** 2) / lim.j_max * 2.0,
        0.05,
    )
    for _ in range(80):
        axes = tuple(Quartic1.brake(ref.pos[i], v[i], a[i], T) for i in range(3))
        if _brake_ok(axes, lim, T):  # type: ignore[arg-type]
            break
        T *= 1.1
    return Brake3(t, axes)  # type: ignore[arg-type]


def _brake_split(t: float, ref: Reference, lim: Limits) -> Brake3:
    """An overspeed brake (OVERSPEED): the horizontal pair and the vertical axis each braked in
    the shortest time within their own acceleration and the jerk limit (one shared time would
    stretch a fast climb's stop to a slow drift's)."""
    p, v, a = ref.pos, ref.vel, ref.acc
    T_xy = _group_time((p[0], p[1]), (v[0], v[1]), (a[0], a[1]), lim.a_xy, lim.j_max)
    T_z = _group_time((p[2],), (v[2],), (a[2],), lim.a_z, lim.j_max)
    return Brake3(t, (Quartic1.brake(p[0], v[0], a[0], T_xy), Quartic1.brake(p[1], v[1], a[1], T_xy),
                      Quartic1.brake(p[2], v[2], a[2], T_z)))


def _group_time(p: tuple[float, ...], v: tuple[float, ...], a: tuple[float, ...], a_lim: float,
                j_max: float) -> float:
    """The shortest quartic-brake time of one axis group within a_lim and j_max (as plan_brake)."""
    speed = math.sqrt(sum(c * c for c in v))
    acc = math.sqrt(sum(c * c for c in a))
    T = max(1.5 * speed / a_lim, math.sqrt(6.0 * speed / j_max), acc / j_max * 2.0, 0.05)
    for _ in range(80):
        qs = [Quartic1.brake(p[i], v[i], a[i], T) for i in range(len(p))]
        lim_a = max(a_lim, math.sqrt(sum((q.c[2] * 2.0) ** 2 for q in qs))) * 1.001
        ok = all(math.sqrt(sum(q.eval(T * k / 40)[2] ** 2 for q in qs)) <= lim_a for k in range(41))
        for tau in (0.0, T):
            j = math.sqrt(sum((6 * q.c[3] + 24 * q.c[4] * tau) ** 2 for q in qs))
            ok = ok and j <= j_max * 1.001
        if ok:
            return T
        T *= 1.1
    return T


def _brake_ok(axes: tuple[Quartic1, Quartic1, Quartic1], lim: Limits, T: float) -> bool:
    n = 40
    a_xy_lim = max(lim.a_xy, math.hypot(axes[0].c[2], axes[1].c[2]) * 2.0) * 1.001
    a_z_lim = max(lim.a_z, abs(axes[2].c[2]) * 2.0) * 1.001
    for k in range(n + 1):
        tau = T * k / n
        ax, ay, az = axes[0].eval(tau)[2], axes[1].eval(tau)[2], axes[2].eval(tau)[2]
        if math.hypot(ax, ay) > a_xy_lim or abs(az) > a_z_lim:
            return False
    # jerk is linear in τ for a quartic: check both ends
    for tau in (0.0, T):
        j = [6 * q.c[3] + 24 * q.c[4] * tau for q in axes]
        if math.sqrt(j[0] ** 2 + j[1] ** 2 + j[2] ** 2) > lim.j_max * 1.001:
            return False
    return True


def plan_yaw_brake(t: float, ref: Reference, lim: Limits) -> YawBrake | None:
    if yaw_at_rest(ref):
        return None
    r, al = ref.yaw_rate, ref.yaw_acc
    T = max(1.5 * abs(r) / lim.yaw_acc, abs(al) / lim.yaw_acc * 2.0, 0.05)
    for _ in range(80):
        q = Quartic1.brake(ref.yaw, r, al, T)
        peak = max(abs(q.eval(T * k / 40)[2]) for k in range(41))
        if peak <= max(lim.yaw_acc, abs(al)) * 1.001:
            break
        T *= 1.1
    return YawBrake(t, q)


def line_limits(u: Vec3, lim: Limits) -> tuple[float, float]:
    """Largest speed and acceleration along unit direction u within the per-axis-group limits."""
    uxy, uz = _norm2(u[0], u[1]), abs(u[2])
    v = math.inf
    a = math.inf
    if uxy > 1e-9:
        v = min(v, lim.v_xy / uxy)
        a = min(a, lim.a_xy / uxy)
    if uz > 1e-9:
        v = min(v, (lim.v_up if u[2] > 0 else lim.v_down) / uz)
        a = min(a, lim.a_z / uz)
    return v, a


def plan_line(t: float, p0: Vec3, p1: Vec3, lim: Limits) -> PosTraj:
    d = (p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2])
    dist = math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
    if dist < 1e-9:
        return HoldPos(p1, t, t)
    u = (d[0] / dist, d[1] / dist, d[2] / dist)
    v, a = line_limits(u, lim)
    return LineMove(t, p0, p1, SmoothTrapezoid.plan(dist, v, a, lim.j_max), u)


def _yaw_to(t: float, psi0: float, target: float, lim: Limits) -> ScalarTraj:
    delta = wrap_pi(target - psi0)  # shortest way
    if abs(delta) < 1e-9:
        return YawConst(psi0, t, t)
    prof = SmoothTrapezoid.plan(abs(delta), lim.yaw_rate, lim.yaw_acc, lim.yaw_acc * 8.0)
    return YawMove(t, psi0, delta, prof)


def plan_yaw(t: float, ref: Reference, target: float | None, lim: Limits) -> ScalarTraj:
    """Yaw trajectory from the current yaw state to `target` (None: stop and keep heading)."""
    brake = plan_yaw_brake(t, ref, lim)
    if brake is None:
        psi0, t1 = ref.yaw, t
        first: list[ScalarTraj] = []
    else:
        psi0, t1 = brake.q.eval(brake.q.T)[0], brake.t_end
        first = [brake]
    tail = YawConst(psi0, t1, t1) if target is None else _yaw_to(t1, psi0, target, lim)
    pieces = first + [tail]
    return pieces[0] if len(pieces) == 1 else Chain(pieces)


def plan_goto(
    t: float, ref: Reference, target: Vec3, yaw: float | None, lim: Limits
) -> Trajectory:
    """Fly from the current reference state to `target` (NWU) and stop; turn to `yaw` if given."""
    brake = plan_brake(t, ref, lim)
    if brake is None:
        line = plan_line(t, ref.pos, target, lim)
        pos: PosTraj = line
    else:
        line = plan_line(brake.t_end, brake.p_stop, target, lim)
        pos = Chain([brake, line])
    return Trajectory(pos, plan_yaw(t, ref, yaw, lim))


def plan_hold(t: float, ref: Reference, lim: Limits, yaw: float | None = None) -> Trajectory:
    """Stop smoothly and hold where the stop ends."""
    brake = plan_brake(t, ref, lim)
    pos: PosTraj = HoldPos(ref.pos, t, t) if brake is None else brake
    return Trajectory(pos, plan_yaw(t, ref, yaw, lim))


def plan_descent(
    t: float,
    ref: Reference,
    lim: Limits,
    v_land: float,
    slow_z: float | None = None,
) -> Trajectory:
    """Stop, descend fast (lim.v_down) to `slow_z` if above it, then descend at `v_land` forever.

    The reference keeps going down below the ground on purpose: it lowers the thrust once the
    vehicle sits on the ground, which is what the land detector looks for.
    """
    pieces: list[PosTraj] = []
    brake = plan_brake(t, ref, lim)
    p, t1 = ref.pos, t
    if brake is not None:
        pieces.append(brake)
        p, t1 = brake.p_stop, brake.t_end
    if slow_z is not None and p[2] > slow_z + 0.05:
        line = plan_line(t1, p, (p[0], p[1], slow_z), lim)
        pieces.append(line)
        p, t1 = (p[0], p[1], slow_z), line.t_end
    dv = abs(v_land)
    t_ramp = max(1.5 * dv / lim.a_z, math.sqrt(6.0 * dv / lim.j_max))
    pieces.append(VelocityRamp(t1, p, ZERO3, (0.0, 0.0, -dv), t_ramp))
    pos: PosTraj = pieces[0] if len(pieces) == 1 else Chain(pieces)
    return Trajectory(pos, plan_yaw(t, ref, None, lim))
