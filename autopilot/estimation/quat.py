"""Quaternion helpers of the estimator, in plain floats (the output predictor runs every tick).

Convention (docs/estimation.md): q = (w, x, y, z) rotates body FLU vectors into the world NWU
frame, v_w = R(q) v_b; attitude errors are small rotations δθ of the WORLD frame
(q_true = exp(δθ) ⊗ q), so the error does not rotate with the vehicle.
"""

from __future__ import annotations

import math

Quat = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]


def qmul(a: Quat, b: Quat) -> Quat:
    """Hamilton product a ⊗ b."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def qexp(r: Vec3) -> Quat:
    """The unit quaternion of the rotation vector r [rad]."""
    x, y, z = r
    a = math.sqrt(x * x + y * y + z * z)
    if a < 1e-12:
        return (1.0, 0.5 * x, 0.5 * y, 0.5 * z)
    s = math.sin(0.5 * a) / a
    return (math.cos(0.5 * a), x * s, y * s, z * s)


def qnorm(q: Quat) -> Quat:
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    return (w / n, x / n, y / n, z / n)


def qrot(q: Quat, v: Vec3) -> Vec3:
    """R(q) v (body → world)."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 q_vec × v; v' = v + w t + q_vec × t
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (vx + w * tx + y * tz - z * ty,
            vy + w * ty + z * tx - x * tz,
            vz + w * tz + x * ty - y * tx)


def qrot_inv(q: Quat, v: Vec3) -> Vec3:
    """R(q)ᵀ v (world → body)."""
    w, x, y, z = q
    return qrot((w, -x, -y, -z), v)


def rotmat(q: Quat) -> tuple[Vec3, Vec3, Vec3]:
    """R(q) as three rows."""
    w, x, y, z = q
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def euler_of(q: Quat) -> Vec3:
    """ZYX Euler angles η = (φ, θ, ψ) of q (NWU/FLU, ψ in (−π, π])."""
    w, x, y, z = q
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    theta = math.asin(1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (phi, theta, psi)


def quat_of_euler(phi: float, theta: float, psi: float) -> Quat:
    """q = Rz(ψ) Ry(θ) Rx(φ)."""
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def rotvec_between(q_to: Quat, q_from: Quat) -> Vec3:
    """The world-frame rotation vector δθ with q_to = exp(δθ) ⊗ q_from (small-angle form)."""
    w, x, y, z = qmul(q_to, (q_from[0], -q_from[1], -q_from[2], -q_from[3]))
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    return (2.0 * x, 2.0 * y, 2.0 * z)


def wrap_pi(a: float) -> float:
    """a in (−π, π]."""
    if -math.pi < a <= math.pi:
        return a
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    return (a + math.pi if a <= 0.0 else a - math.pi) if a == a else a


def heading_from_mag(mag_b: Vec3, phi: float, theta: float, declination: float) -> float:
    """Yaw ψ (NWU, counter-clockwise from north) of a body-FLU field sample, tilt-compensated by
    (φ, θ); `declination` [rad] east of true north positive (docs/estimation.md, "Heading").

    The horizontal field points at −D in NWU (D east = −y), and the body frame seen after the
    tilt is turned by ψ, so the field's angle in the levelled body frame is −D − ψ."""
    mx, my, mz = mag_b
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    # level the sample: Ry(θ) Rx(φ) m_b
    hx = ct * mx + st * (sf * my + cf * mz)
    hy = cf * my - sf * mz
    return wrap_pi(-declination - math.atan2(hy, hx))
