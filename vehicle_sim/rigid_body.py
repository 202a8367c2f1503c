"""Rigid body of eq. (4), integrated with a unit quaternion (no Euler singularity), RK4, floats.

State (world NWU, body FLU): ξ = (x, y, z), υ = ξ̇ (world), q = (qw, qx, qy, qz) body→world,
Ω_b = (p, q, r) body rates. Equations (docs/model.md#rigid-body-eq-4-integrated-as-a-quaternion):

    ξ̇ = υ
    m υ̇ = R(q) T + F_ext − m g e3 + F_drag          (R(q)T contains Tz R e3 + R ΣΓa, eq. 4)
    J Ω̇_b = Γa + Γext − Ω_b × J Ω_b
    q̇ = ½ q ⊗ (0, Ω_b)

The rotor wrench (T, Γa) comes from the actuator outputs at the RK4 stage times 0, h/2, h;
F_ext (world) and Γext (body) are held over the step; the state-dependent terms, the quadratic
air drag F_drag = −c |υ − w| (υ − w) and a normalized torque J Ψ(η) Γ̄ext, are re-evaluated at
each stage.
Pure Python floats: this runs at 1 kHz, where small numpy arrays cost more than the maths
(docs/benchmarks.md).
"""

from __future__ import annotations

import math
from typing import Final

Wrench = tuple[float, float, float, float, float, float]
Vec3 = tuple[float, float, float]
#: (υ̇, q̇, Ω̇_b): the ten derivatives `RigidBody._f` returns (types let a compiler unbox them)
Deriv = tuple[float, float, float, float, float, float, float, float, float, float]
#: (ξ, υ, q, Ω_b): the 13 state floats as one value (a compiler keeps it unboxed, a list boxes each)
State = tuple[float, float, float, float, float, float, float, float, float, float, float, float, float]

# Indices into the 13-float state (Final: a compiler inlines them).
X: Final = 0
Y: Final = 1
Z: Final = 2
VX: Final = 3
VY: Final = 4
VZ: Final = 5
QW: Final = 6
QX: Final = 7
QY: Final = 8
QZ: Final = 9
P: Final = 10
Q: Final = 11
R: Final = 12


class RigidBody:
    """Parameters and the RK4 step of the 13-float state: a tuple (`rk4`) or the caller's list (`rk4_step`)."""

    __slots__ = ("m", "g", "jx", "jy", "jz")

    def __init__(self, mass: float, g: float, inertia: tuple[float, float, float]) -> None:
        self.m = mass
        self.g = g
        self.jx, self.jy, self.jz = inertia

    def derivative(
        self,
        s: list[float],
        wr: Wrench,
        f_ext: tuple[float, float, float],
        t_ext: tuple[float, float, float],
        air: tuple[float, float, float],
        c_drag: float,
        g_norm: tuple[float, float, float] | None = None,
    ) -> tuple[float, ...]:
        """ṡ (13 floats) at state s (for tests and diagnostics)."""
        d = self._f(s[VX], s[VY], s[VZ], s[QW], s[QX], s[QY], s[QZ], s[P], s[Q], s[R], wr, f_ext, t_ext, air, c_drag, g_norm)
        return (s[VX], s[VY], s[VZ], *d)

    def _f(
        self, vx: float, vy: float, vz: float, qw: float, qx: float, qy: float, qz: float,
        p: float, q: float, r: float, wr: Wrench, f_ext: Vec3, t_ext: Vec3, air: Vec3,
        c_drag: float, g_norm: Vec3 | None,
    ) -> Deriv:
        """(υ̇, q̇, Ω̇_b) as a 10-tuple; the position derivative is υ itself."""
        fx, fy, fz, lx, ly, lz = wr
        m = self.m
        # R(q) T, world: `simlink.frames.rotate_to_world` inlined, same operations. Kept inline
        # for speed: the call costs +5.6 % per step hovering (+2.8 % case c, +1.9 % full),
        # bench/sim_step.py cases A/B in one run, medians of 31 runs.
        qyy, qzz, qxx = qy * qy, qz * qz, qx * qx
        qxy, qxz, qyz = qx * qy, qx * qz, qy * qz
        qwx, qwy, qwz = qw * qx, qw * qy, qw * qz
        ax = (1.0 - 2.0 * (qyy + qzz)) * fx + 2.0 * (qxy - qwz) * fy + 2.0 * (qxz + qwy) * fz + f_ext[0]
        ay = 2.0 * (qxy + qwz) * fx + (1.0 - 2.0 * (qxx + qzz)) * fy + 2.0 * (qyz - qwx) * fz + f_ext[1]
        az = 2.0 * (qxz - qwy) * fx + 2.0 * (qyz + qwx) * fy + (1.0 - 2.0 * (qxx + qyy)) * fz + f_ext[2]
        if c_drag != 0.0:
            # F_drag = −c |υ − w| (υ − w)
            rx, ry, rz = vx - air[0], vy - air[1], vz - air[2]
            k = -c_drag * math.sqrt(rx * rx + ry * ry + rz * rz)
            ax += k * rx
            ay += k * ry
            az += k * rz
        jx, jy, jz = self.jx, self.jy, self.jz
        if g_norm is not None:
            # Γext += J Ψ(η) Γ̄ext, with the third row of R = (−sθ, sφcθ, cφcθ) giving Ψ(η)
            r20 = 2.0 * (qxz - qwy)
            r21 = 2.0 * (qyz + qwx)
            r22 = 1.0 - 2.0 * (qxx + qyy)
            ct = math.sqrt(r21 * r21 + r22 * r22)
            g1, g2, g3 = g_norm
            lx = lx + jx * (g1 + r20 * g3)  # Γ̄1 − sθ Γ̄3
            ly = ly + jy * ((r22 * g2) / ct + r21 * g3)  # cφ Γ̄2 + sφcθ Γ̄3
            lz = lz + jz * ((-r21 * g2) / ct + r22 * g3)  # −sφ Γ̄2 + cφcθ Γ̄3
        # J Ω̇ = Γ − Ω × JΩ
        hx, hy, hz = jx * p, jy * q, jz * r
        return (
            ax / m,
            ay / m,
            az / m - self.g,
            0.5 * (-qx * p - qy * q - qz * r),
            0.5 * (qw * p + qy * r - qz * q),
            0.5 * (qw * q + qz * p - qx * r),
            0.5 * (qw * r + qx * q - qy * p),
            (lx + t_ext[0] - (q * hz - r * hy)) / jx,
            (ly + t_ext[1] - (r * hx - p * hz)) / jy,
            (lz + t_ext[2] - (p * hy - q * hx)) / jz,
        )

    def rk4_step(
        self,
        s: list[float],
        h: float,
        wr0: Wrench,
        wrh: Wrench,
        wr1: Wrench,
        f_ext: tuple[float, float, float],
        t_ext: tuple[float, float, float],
        air: tuple[float, float, float],
        c_drag: float,
        g_norm: tuple[float, float, float] | None = None,
    ) -> None:
        """Advance the state list s in place by h (`rk4` on its 13 floats)."""
        x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r = self.rk4(
            (s[X], s[Y], s[Z], s[VX], s[VY], s[VZ], s[QW], s[QX], s[QY], s[QZ], s[P], s[Q], s[R]),
            h, wr0, wrh, wr1, f_ext, t_ext, air, c_drag, g_norm)
        s[X], s[Y], s[Z], s[VX], s[VY], s[VZ] = x, y, z, vx, vy, vz
        s[QW], s[QX], s[QY], s[QZ], s[P], s[Q], s[R] = qw, qx, qy, qz, p, q, r

    def rk4(
        self,
        st: State,
        h: float,
        wr0: Wrench,
        wrh: Wrench,
        wr1: Wrench,
        f_ext: Vec3,
        t_ext: Vec3,
        air: Vec3,
        c_drag: float,
        g_norm: Vec3 | None,
    ) -> State:
        """The state after h with classical RK4; q renormalized afterwards.

        g_norm: a normalized torque Γ̄ext (rad/s², η-coordinates) applied as J Ψ(η) Γ̄ext at each
        stage (the paper's normalized moment reading), or None.
        """
        x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r = st
        h2 = 0.5 * h
        a1, b1, c1, w1, i1, j1, k1, p1, q1, r1 = self._f(vx, vy, vz, qw, qx, qy, qz, p, q, r, wr0, f_ext, t_ext, air, c_drag, g_norm)
        vx2, vy2, vz2 = vx + h2 * a1, vy + h2 * b1, vz + h2 * c1
        a2, b2, c2, w2, i2, j2, k2, p2, q2, r2 = self._f(
            vx2, vy2, vz2, qw + h2 * w1, qx + h2 * i1, qy + h2 * j1, qz + h2 * k1,
            p + h2 * p1, q + h2 * q1, r + h2 * r1, wrh, f_ext, t_ext, air, c_drag, g_norm,
        )
        vx3, vy3, vz3 = vx + h2 * a2, vy + h2 * b2, vz + h2 * c2
        a3, b3, c3, w3, i3, j3, k3, p3, q3, r3 = self._f(
            vx3, vy3, vz3, qw + h2 * w2, qx + h2 * i2, qy + h2 * j2, qz + h2 * k2,
            p + h2 * p2, q + h2 * q2, r + h2 * r2, wrh, f_ext, t_ext, air, c_drag, g_norm,
        )
        vx4, vy4, vz4 = vx + h * a3, vy + h * b3, vz + h * c3
        a4, b4, c4, w4, i4, j4, k4, p4, q4, r4 = self._f(
            vx4, vy4, vz4, qw + h * w3, qx + h * i3, qy + h * j3, qz + h * k3,
            p + h * p3, q + h * q3, r + h * r3, wr1, f_ext, t_ext, air, c_drag, g_norm,
        )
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
            p + h6 * (p1 + 2.0 * (p2 + p3) + p4),
            q + h6 * (q1 + 2.0 * (q2 + q3) + q4),
            r + h6 * (r1 + 2.0 * (r2 + r3) + r4),
        )
