"""Ground contact as physics: spring–damper normal force and Coulomb friction at each gear point.

docs/model.md#ground-contact-ours (our model; the paper has no ground). Per contact point i at
body position b_i (FLU, from the CoM), world position p_i = ξ + R b_i, velocity
v_i = υ + R (Ω_b × b_i), penetration d_i = h_g(x_i, y_i) − z_i:

    N_i = max(0, k d_i − c v_i,z)                       (pushes, never pulls)
    sticking:  F_t,i = −k_t (p_i − a_i)_xy − c_t v_i,xy, |F_t,i| ≤ μs N_i   (a_i: the anchor)
    sliding:   F_t,i = −μk N_i ŝ_i                       (ŝ_i: the slip direction at the sub-step start)

The wrench Σ F_i (world) and Σ b_i × Rᵀ F_i (body, about the CoM) enters eq. (4) as an extra
external force and torque at every RK4 stage. Anchors and stick/slip switch at sub-step ends: a
sticking point whose spring force exceeds μs N slides; a sliding point slower than `slip_speed`
sticks again with its anchor placed so the force is continuous. A vehicle at rest sleeps
(its state is held exactly; the ground then supplies whatever balances the applied wrench) and
wakes as soon as the applied force or torque changes. Why the slip direction is held over a
sub-step: the kinetic law is stiff at small slip speeds (≈ μk N / |v| per point), held it adds
no stiffness, so the explicit RK4 stays stable at the 1 ms sub-step.
"""

from __future__ import annotations

import math
from typing import Final

from vehicle_sim.rigid_body import VX, VY, VZ, RigidBody, State, Z
from vehicle_sim.rigid_body import P as IP
from vehicle_sim.rigid_body import Q as IQ
from vehicle_sim.rigid_body import R as IR

Vec3 = tuple[float, float, float]
Wrench = tuple[float, float, float, float, float, float]

#: sleep when the speed, rate and accelerations stay below these for SLEEP_TIME
SLEEP_SPEED: Final = 1.0e-3  # [m/s]
SLEEP_RATE: Final = 1.0e-2  # [rad/s]
SLEEP_ACCEL: Final = 1.0e-2  # [m/s²]
SLEEP_ANG_ACCEL: Final = 0.1  # [rad/s²]
SLEEP_TIME: Final = 0.05  # [s]
#: wake when the applied force (world) or torque (body) moves this far from its value at sleep
WAKE_FORCE: Final = 1.0e-3  # [N]
WAKE_TORQUE: Final = 1.0e-5  # [N·m]
#: "at rest" for `landed` (in contact, slower than this)
REST_SPEED: Final = 0.05  # [m/s]
REST_RATE: Final = 0.1  # [rad/s]


class GroundPlane:
    """Flat, level ground at height z0 (world NWU, z up). `height` is the one place a terrain
    (a slope, a height field) would go, with `top` its highest point (the clearance bound); the
    contact takes the normal as world up."""

    __slots__ = ("z0",)

    def __init__(self, z0: float) -> None:
        self.z0 = z0

    def height(self, x: float, y: float) -> float:
        return self.z0

    @property
    def top(self) -> float:
        return self.z0


class GroundContact:
    """The contact points' state (anchors, stick/slip), the contact-aware RK4, sleep and crashes."""

    def __init__(self, body: RigidBody, points: list[Vec3], n_feet: int, ground: GroundPlane,
                 stiffness: float, damping: float, k_t: float, c_t: float, mu_s: float, mu_k: float,
                 slip_speed: float, max_step: float, crash_speed: float, crash_tilt: float,
                 dt: float) -> None:
        self.body = body
        self.ground = ground
        self.n: int = len(points)
        self.n_feet: int = n_feet
        self.bx: list[float] = [p[0] for p in points]
        self.by: list[float] = [p[1] for p in points]
        self.bz: list[float] = [p[2] for p in points]
        self.reach: float = max(math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) for p in points)
        self.z_clear: float = ground.top + self.reach + 0.02  # see `clear`
        self.k = stiffness
        self.c = damping
        self.kt = k_t
        self.ct = c_t
        self.mu_s = mu_s
        self.mu_k = mu_k
        self.v_slip = slip_speed
        self.crash_speed = crash_speed
        self.cos_tilt: float = math.cos(crash_tilt)
        self.nsub: int = max(1, int(math.ceil(dt / max_step - 1e-9)))
        self.sleep_steps: int = max(1, int(round(SLEEP_TIME / dt)))
        zero = [0.0] * self.n
        self.ax: list[float] = list(zero)  # anchors (world x, y) of sticking points
        self.ay: list[float] = list(zero)
        self.sdx: list[float] = list(zero)  # slip direction of sliding points (unit, world)
        self.sdy: list[float] = list(zero)
        self.touch: list[bool] = [False] * self.n
        self.slide: list[bool] = [False] * self.n
        self.active = False  # point states valid (near the ground since the last reset_points)
        self.asleep = False
        self.quiet = 0
        self.touching = 0  # points below the ground at the last step end
        self.force: Vec3 = (0.0, 0.0, 0.0)  # the contact force now, world [N] (the IMU feels it)
        self.torque: Vec3 = (0.0, 0.0, 0.0)  # about the CoM, body [N·m]
        self.sleep_f: Vec3 = (0.0, 0.0, 0.0)  # applied force (world) / torque (body) when it slept
        self.sleep_l: Vec3 = (0.0, 0.0, 0.0)
        # the inputs (rotor wrench, F_ext, Γext) of the last step held asleep: the same again is
        # the same step (the simulator's fast path); NaN: never equal
        nan = math.nan
        self.rest_wr: Wrench = (nan, 0.0, 0.0, 0.0, 0.0, 0.0)
        self.rest_f: Vec3 = (nan, 0.0, 0.0)
        self.rest_t: Vec3 = (nan, 0.0, 0.0)
        self.crash = ""  # why it crashed ("" none), latched
        self.crash_t = 0.0
        self.impact_speed = 0.0  # the fastest touchdown seen [m/s] (downwards positive)
        self.new_crash = False  # set by `step` when the crash happened in it (for the caller's log)

    # ------------------------------------------------------------------ queries
    def clear(self, s: State, h: float) -> bool:
        """True when no point can touch the ground within this step (the plain airborne step):
        the CoM higher than the ground's top + the gear's reach + 2 cm + 2h|υz|."""
        return s[Z] - self.z_clear > 2.0 * h * abs(s[VZ])

    def at_rest(self, s: State) -> bool:
        """In contact and still: the simulator's `landed`."""
        if self.touching == 0:
            return False
        if self.asleep:
            return True
        v2 = s[VX] * s[VX] + s[VY] * s[VY] + s[VZ] * s[VZ]
        w2 = s[IP] * s[IP] + s[IQ] * s[IQ] + s[IR] * s[IR]
        return v2 < REST_SPEED * REST_SPEED and w2 < REST_RATE * REST_RATE

    def leave(self) -> None:
        """Clear of the ground: no contact force, point states to be set up again."""
        if self.active:
            self.active = False
            self.touching = 0
            self.quiet = 0
            self.force = (0.0, 0.0, 0.0)
            self.torque = (0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ sleep
    def sleep_with(self, s: State, fa: Vec3, la: Vec3) -> None:
        """Rest here (a level start on the ground): anchors at the feet, applied wrench fa, la."""
        self.reset_points(s)
        self.asleep = True
        self.sleep_f = fa
        self.sleep_l = la
        self.hold(fa)

    def hold(self, fa: Vec3) -> None:
        """Asleep: the ground supplies m g e3 − F_applied (υ̇ = 0), what the IMU then feels."""
        b = self.body
        self.force = (-fa[0], -fa[1], b.m * b.g - fa[2])

    def wakes(self, fa: Vec3, la: Vec3) -> bool:
        """Asleep: has the applied wrench moved enough from its value at sleep to move it?"""
        f0, l0 = self.sleep_f, self.sleep_l
        if (abs(fa[0] - f0[0]) > WAKE_FORCE or abs(fa[1] - f0[1]) > WAKE_FORCE
                or abs(fa[2] - f0[2]) > WAKE_FORCE or abs(la[0] - l0[0]) > WAKE_TORQUE
                or abs(la[1] - l0[1]) > WAKE_TORQUE or abs(la[2] - l0[2]) > WAKE_TORQUE):
            self.wake()
            return True
        return False

    def wake(self) -> None:
        """Integrate again from the held state."""
        self.asleep = False
        self.quiet = 0
        self.rest_wr = (math.nan, 0.0, 0.0, 0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ stepping
    def reset_points(self, s: State) -> None:
        """Anchors at the points' current positions, none sliding; touch flags from the state."""
        x, y, z, qw, qx, qy, qz = s[0], s[1], s[2], s[6], s[7], s[8], s[9]
        r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
        r01 = 2.0 * (qx * qy - qw * qz)
        r02 = 2.0 * (qx * qz + qw * qy)
        r10 = 2.0 * (qx * qy + qw * qz)
        r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
        r12 = 2.0 * (qy * qz - qw * qx)
        r20 = 2.0 * (qx * qz - qw * qy)
        r21 = 2.0 * (qy * qz + qw * qx)
        r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
        n = 0
        for i in range(self.n):
            bx, by, bz = self.bx[i], self.by[i], self.bz[i]
            px = x + r00 * bx + r01 * by + r02 * bz
            py = y + r10 * bx + r11 * by + r12 * bz
            pz = z + r20 * bx + r21 * by + r22 * bz
            self.ax[i] = px
            self.ay[i] = py
            self.slide[i] = False
            t = self.ground.height(px, py) - pz > 0.0
            self.touch[i] = t
            if t:
                n += 1
        self.touching = n
        self.active = True

    def step(self, s: State, h: float, wr0: Wrench, wrh: Wrench, wr1: Wrench, f_ext: Vec3,
             t_ext: Vec3, air: Vec3, c_drag: float, g_norm: Vec3 | None, g_on: bool, t: float) -> State:
        """The state after h with the contact wrench in every RK4 stage (`nsub` sub-steps; the
        rotor wrench between the three samples is the quadratic through them). g_on: the
        normalized torque g_norm is not zero now (then it does not sleep)."""
        if not self.active:
            self.reset_points(s)
        vz0 = s[VZ]
        before = self.touching
        n = self.nsub
        if n == 1:
            s = self._rk4(s, h, wr0, wrh, wr1, f_ext, t_ext, air, c_drag, g_norm)
            new = self._end(s)
        else:
            hs = h / n
            new = 0
            for j in range(n):
                a = j / n
                s = self._rk4(s, hs, _wr_at(wr0, wrh, wr1, a), _wr_at(wr0, wrh, wr1, a + 0.5 / n),
                              _wr_at(wr0, wrh, wr1, a + 1.0 / n), f_ext, t_ext, air, c_drag, g_norm)
                new += self._end(s)
        cw = self._wrench(s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[9], s[10], s[11], s[12])
        self.force = (cw[0], cw[1], cw[2])
        self.torque = (cw[3], cw[4], cw[5])
        self.new_crash = False
        if new > 0 and before == 0 and -vz0 > self.impact_speed:
            self.impact_speed = -vz0
        if self.crash == "":
            if new > 0 and -vz0 > self.crash_speed:
                self._crashed(f"impact at {-vz0:.2f} m/s", t)
            elif self.touching > 0 and 1.0 - 2.0 * (s[7] * s[7] + s[8] * s[8]) < self.cos_tilt:
                self._crashed("tip-over", t)
        if g_on:
            self.quiet = 0
            return s
        return self._maybe_sleep(s, wr1, f_ext, t_ext, air, c_drag)

    def _crashed(self, why: str, t: float) -> None:
        self.crash = why
        self.crash_t = t
        self.new_crash = True

    def _maybe_sleep(self, s: State, wr: Wrench, f_ext: Vec3, t_ext: Vec3, air: Vec3,
                     c_drag: float) -> State:
        """Count quiet steps (in contact, sticking, slow, unaccelerated); after SLEEP_TIME, sleep."""
        if self.touching < 3:
            self.quiet = 0
            return s
        for i in range(self.n):
            if self.slide[i]:
                self.quiet = 0
                return s
        v2 = s[3] * s[3] + s[4] * s[4] + s[5] * s[5]
        w2 = s[10] * s[10] + s[11] * s[11] + s[12] * s[12]
        if v2 > SLEEP_SPEED * SLEEP_SPEED or w2 > SLEEP_RATE * SLEEP_RATE:
            self.quiet = 0
            return s
        fc, lc = self.force, self.torque
        d = self.body._f(s[3], s[4], s[5], s[6], s[7], s[8], s[9], s[10], s[11], s[12], wr,
                         (f_ext[0] + fc[0], f_ext[1] + fc[1], f_ext[2] + fc[2]),
                         (t_ext[0] + lc[0], t_ext[1] + lc[1], t_ext[2] + lc[2]), air, c_drag, None)
        a2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        e2 = d[7] * d[7] + d[8] * d[8] + d[9] * d[9]
        if a2 > SLEEP_ACCEL * SLEEP_ACCEL or e2 > SLEEP_ANG_ACCEL * SLEEP_ANG_ACCEL:
            self.quiet = 0
            return s
        self.quiet += 1
        if self.quiet < self.sleep_steps:
            return s
        s = (s[0], s[1], s[2], 0.0, 0.0, 0.0, s[6], s[7], s[8], s[9], 0.0, 0.0, 0.0)
        fa = applied_force(s, wr, f_ext, air, c_drag)
        self.asleep = True
        self.sleep_f = fa
        self.sleep_l = (wr[3] + t_ext[0], wr[4] + t_ext[1], wr[5] + t_ext[2])
        self.hold(fa)
        return s

    def _end(self, s: State) -> int:
        """Sub-step end: touch flags, anchors and stick/slip switches; returns new touches."""
        x, y, z, vx, vy, vz = s[0], s[1], s[2], s[3], s[4], s[5]
        qw, qx, qy, qz, p, q, r = s[6], s[7], s[8], s[9], s[10], s[11], s[12]
        r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
        r01 = 2.0 * (qx * qy - qw * qz)
        r02 = 2.0 * (qx * qz + qw * qy)
        r10 = 2.0 * (qx * qy + qw * qz)
        r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
        r12 = 2.0 * (qy * qz - qw * qx)
        r20 = 2.0 * (qx * qz - qw * qy)
        r21 = 2.0 * (qy * qz + qw * qx)
        r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
        new = 0
        n = 0
        kt, ct = self.kt, self.ct
        for i in range(self.n):
            bx, by, bz = self.bx[i], self.by[i], self.bz[i]
            px = x + r00 * bx + r01 * by + r02 * bz
            py = y + r10 * bx + r11 * by + r12 * bz
            pz = z + r20 * bx + r21 * by + r22 * bz
            d = self.ground.height(px, py) - pz
            if d <= 0.0:
                self.touch[i] = False
                self.slide[i] = False
                self.ax[i] = px
                self.ay[i] = py
                continue
            n += 1
            if not self.touch[i]:
                self.touch[i] = True
                new += 1
            ux, uy, uz = q * bz - r * by, r * bx - p * bz, p * by - q * bx  # Ω_b × b_i
            wx = vx + r00 * ux + r01 * uy + r02 * uz
            wy = vy + r10 * ux + r11 * uy + r12 * uz
            wz = vz + r20 * ux + r21 * uy + r22 * uz
            nf = self.k * d - self.c * wz
            if nf < 0.0:
                nf = 0.0
            sp = math.sqrt(wx * wx + wy * wy)
            if self.slide[i]:
                if sp < self.v_slip:  # sticks again: anchor where the spring gives the force now
                    self.slide[i] = False
                    f = self.mu_k * nf / kt
                    self.ax[i] = px - f * self.sdx[i]
                    self.ay[i] = py - f * self.sdy[i]
                else:
                    self.sdx[i] = wx / sp
                    self.sdy[i] = wy / sp
            else:
                tx = -kt * (px - self.ax[i]) - ct * wx
                ty = -kt * (py - self.ay[i]) - ct * wy
                lim = self.mu_s * nf
                m2 = tx * tx + ty * ty
                if m2 > lim * lim:  # breaks away
                    self.slide[i] = True
                    if sp > 1.0e-9:
                        self.sdx[i] = wx / sp
                        self.sdy[i] = wy / sp
                    else:
                        m = math.sqrt(m2)
                        self.sdx[i] = -tx / m
                        self.sdy[i] = -ty / m
        self.touching = n
        return new

    def _wrench(self, x: float, y: float, z: float, vx: float, vy: float, vz: float, qw: float,
                qx: float, qy: float, qz: float, p: float, q: float, r: float) -> Wrench:
        """The contact force (world) and torque about the CoM (body) at this state."""
        r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
        r01 = 2.0 * (qx * qy - qw * qz)
        r02 = 2.0 * (qx * qz + qw * qy)
        r10 = 2.0 * (qx * qy + qw * qz)
        r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
        r12 = 2.0 * (qy * qz - qw * qx)
        r20 = 2.0 * (qx * qz - qw * qy)
        r21 = 2.0 * (qy * qz + qw * qx)
        r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
        fx = fy = fz = lx = ly = lz = 0.0
        kt, ct, mu_s, mu_k = self.kt, self.ct, self.mu_s, self.mu_k
        for i in range(self.n):
            bx, by, bz = self.bx[i], self.by[i], self.bz[i]
            px = x + r00 * bx + r01 * by + r02 * bz
            py = y + r10 * bx + r11 * by + r12 * bz
            d = self.ground.height(px, py) - (z + r20 * bx + r21 * by + r22 * bz)
            if d <= 0.0:
                continue
            ux, uy, uz = q * bz - r * by, r * bx - p * bz, p * by - q * bx  # Ω_b × b_i
            wz = vz + r20 * ux + r21 * uy + r22 * uz
            nf = self.k * d - self.c * wz  # N_i = k d − c ḋ... pushing only
            if nf <= 0.0:
                continue
            if self.slide[i]:
                tx = -mu_k * nf * self.sdx[i]
                ty = -mu_k * nf * self.sdy[i]
            else:
                wx = vx + r00 * ux + r01 * uy + r02 * uz
                wy = vy + r10 * ux + r11 * uy + r12 * uz
                tx = -kt * (px - self.ax[i]) - ct * wx
                ty = -kt * (py - self.ay[i]) - ct * wy
                lim = mu_s * nf
                m2 = tx * tx + ty * ty
                if m2 > lim * lim:  # at most μs N until the sub-step end switches it to sliding
                    sc = lim / math.sqrt(m2)
                    tx *= sc
                    ty *= sc
            fx += tx
            fy += ty
            fz += nf
            gx = r00 * tx + r10 * ty + r20 * nf  # Rᵀ F_i: the force in the body frame
            gy = r01 * tx + r11 * ty + r21 * nf
            gz = r02 * tx + r12 * ty + r22 * nf
            lx += by * gz - bz * gy  # b_i × Rᵀ F_i
            ly += bz * gx - bx * gz
            lz += bx * gy - by * gx
        return (fx, fy, fz, lx, ly, lz)

    def _rk4(self, st: State, h: float, wr0: Wrench, wrh: Wrench, wr1: Wrench, f_ext: Vec3,
             t_ext: Vec3, air: Vec3, c_drag: float, g_norm: Vec3 | None) -> State:
        """`RigidBody.rk4` with the contact wrench evaluated at each stage's state."""
        f = self.body._f
        x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r = st
        h2 = 0.5 * h
        c = self._wrench(x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r)
        a1, b1, c1, w1, i1, j1, k1, p1, q1, r1 = f(
            vx, vy, vz, qw, qx, qy, qz, p, q, r, wr0, _add(f_ext, c[0], c[1], c[2]),
            _add(t_ext, c[3], c[4], c[5]), air, c_drag, g_norm)
        x2, y2, z2 = x + h2 * vx, y + h2 * vy, z + h2 * vz
        vx2, vy2, vz2 = vx + h2 * a1, vy + h2 * b1, vz + h2 * c1
        qw2, qx2, qy2, qz2 = qw + h2 * w1, qx + h2 * i1, qy + h2 * j1, qz + h2 * k1
        p2, q2, r2 = p + h2 * p1, q + h2 * q1, r + h2 * r1
        c = self._wrench(x2, y2, z2, vx2, vy2, vz2, qw2, qx2, qy2, qz2, p2, q2, r2)
        a2, b2, c2, w2, i2, j2, k2, p2d, q2d, r2d = f(
            vx2, vy2, vz2, qw2, qx2, qy2, qz2, p2, q2, r2, wrh, _add(f_ext, c[0], c[1], c[2]),
            _add(t_ext, c[3], c[4], c[5]), air, c_drag, g_norm)
        x3, y3, z3 = x + h2 * vx2, y + h2 * vy2, z + h2 * vz2
        vx3, vy3, vz3 = vx + h2 * a2, vy + h2 * b2, vz + h2 * c2
        qw3, qx3, qy3, qz3 = qw + h2 * w2, qx + h2 * i2, qy + h2 * j2, qz + h2 * k2
        p3, q3, r3 = p + h2 * p2d, q + h2 * q2d, r + h2 * r2d
        c = self._wrench(x3, y3, z3, vx3, vy3, vz3, qw3, qx3, qy3, qz3, p3, q3, r3)
        a3, b3, c3, w3, i3, j3, k3, p3d, q3d, r3d = f(
            vx3, vy3, vz3, qw3, qx3, qy3, qz3, p3, q3, r3, wrh, _add(f_ext, c[0], c[1], c[2]),
            _add(t_ext, c[3], c[4], c[5]), air, c_drag, g_norm)
        x4, y4, z4 = x + h * vx3, y + h * vy3, z + h * vz3
        vx4, vy4, vz4 = vx + h * a3, vy + h * b3, vz + h * c3
        qw4, qx4, qy4, qz4 = qw + h * w3, qx + h * i3, qy + h * j3, qz + h * k3
        p4, q4, r4 = p + h * p3d, q + h * q3d, r + h * r3d
        c = self._wrench(x4, y4, z4, vx4, vy4, vz4, qw4, qx4, qy4, qz4, p4, q4, r4)
        a4, b4, c4, w4, i4, j4, k4, p4d, q4d, r4d = f(
            vx4, vy4, vz4, qw4, qx4, qy4, qz4, p4, q4, r4, wr1, _add(f_ext, c[0], c[1], c[2]),
            _add(t_ext, c[3], c[4], c[5]), air, c_drag, g_norm)
        h6 = h / 6.0
        nw = qw + h6 * (w1 + 2.0 * (w2 + w3) + w4)
        nx = qx + h6 * (i1 + 2.0 * (i2 + i3) + i4)
        ny = qy + h6 * (j1 + 2.0 * (j2 + j3) + j4)
        nz = qz + h6 * (k1 + 2.0 * (k2 + k3) + k4)
        inv = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        return (
            x + h6 * (vx + 2.0 * (vx2 + vx3) + vx4),
            y + h6 * (vy + 2.0 * (vy2 + vy3) + vy4),
            z + h6 * (vz + 2.0 * (vz2 + vz3) + vz4),
            vx + h6 * (a1 + 2.0 * (a2 + a3) + a4),
            vy + h6 * (b1 + 2.0 * (b2 + b3) + b4),
            vz + h6 * (c1 + 2.0 * (c2 + c3) + c4),
            nw * inv, nx * inv, ny * inv, nz * inv,
            p + h6 * (p1 + 2.0 * (p2d + p3d) + p4d),
            q + h6 * (q1 + 2.0 * (q2d + q3d) + q4d),
            r + h6 * (r1 + 2.0 * (r2d + r3d) + r4d),
        )


def applied_force(s: State, wr: Wrench, f_ext: Vec3, air: Vec3, c_drag: float) -> Vec3:
    """Every non-contact, non-gravity force on the vehicle at state s, world: R T + F_ext + F_drag."""
    qw, qx, qy, qz = s[6], s[7], s[8], s[9]
    fx, fy, fz = wr[0], wr[1], wr[2]
    ax = ((1.0 - 2.0 * (qy * qy + qz * qz)) * fx + 2.0 * (qx * qy - qw * qz) * fy
          + 2.0 * (qx * qz + qw * qy) * fz + f_ext[0])
    ay = (2.0 * (qx * qy + qw * qz) * fx + (1.0 - 2.0 * (qx * qx + qz * qz)) * fy
          + 2.0 * (qy * qz - qw * qx) * fz + f_ext[1])
    az = (2.0 * (qx * qz - qw * qy) * fx + 2.0 * (qy * qz + qw * qx) * fy
          + (1.0 - 2.0 * (qx * qx + qy * qy)) * fz + f_ext[2])
    if c_drag != 0.0:
        rx, ry, rz = s[VX] - air[0], s[VY] - air[1], s[VZ] - air[2]
        k = -c_drag * math.sqrt(rx * rx + ry * ry + rz * rz)
        ax += k * rx
        ay += k * ry
        az += k * rz
    return (ax, ay, az)


def _add(v: Vec3, a: float, b: float, c: float) -> Vec3:
    return (v[0] + a, v[1] + b, v[2] + c)


def _wr_at(w0: Wrench, wh: Wrench, w1: Wrench, a: float) -> Wrench:
    """The quadratic through the rotor wrench at 0, ½ and 1 of the step, at fraction a."""
    l0 = 2.0 * (a - 0.5) * (a - 1.0)
    lh = -4.0 * a * (a - 1.0)
    l1 = 2.0 * a * (a - 0.5)
    return (l0 * w0[0] + lh * wh[0] + l1 * w1[0], l0 * w0[1] + lh * wh[1] + l1 * w1[1],
            l0 * w0[2] + lh * wh[2] + l1 * w1[2], l0 * w0[3] + lh * wh[3] + l1 * w1[3],
            l0 * w0[4] + lh * wh[4] + l1 * w1[4], l0 * w0[5] + lh * wh[5] + l1 * w1[5])
