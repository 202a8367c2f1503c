"""The one place where the internal z-up frames meet MAVLink's NED/FRD.

Inside: world NWU (x north, y west, z up) and body FLU (x forward, y left, z up).
On MAVLink: world NED and body FRD.

Both conversions are the rotation by π about the x axis, T = diag(1, −1, −1), which is its own
inverse, so every function here works in both directions. For ZYX Euler angles,
R_ned = T R_nwu T gives φ_ned = φ, θ_ned = −θ, ψ_ned = −ψ; for a quaternion (w, x, y, z) it gives
(w, x, −y, −z). A climb is +z inside and −z (down) on MAVLink; a nose-right yaw is a negative
rotation about z-up inside and a positive one about z-down in NED.
"""

from __future__ import annotations

import math
from typing import Final

Vec3 = tuple[float, float, float]

# math.atan2 and math.asin have no native form in the compiled build: each call is a Python
# call, and by the module's name also a look-up of the function; these names skip the look-up
_atan2: Final = math.atan2
_asin: Final = math.asin
Quat = tuple[float, float, float, float]


def vec_flip(v: Vec3) -> Vec3:
    """NWU ↔ NED for a world vector, FLU ↔ FRD for a body vector (position, velocity, rates, forces)."""
    return (v[0], -v[1], -v[2])


def euler_flip(eta: Vec3) -> Vec3:
    """ZYX Euler angles (φ, θ, ψ) between NWU/FLU and NED/FRD."""
    return (eta[0], -eta[1], wrap_pi(-eta[2]))


def quat_flip(q: Quat) -> Quat:
    """Attitude quaternion (w, x, y, z), body→world, between NWU/FLU and NED/FRD."""
    return (q[0], q[1], -q[2], -q[3])


def euler_to_quat(phi: float, theta: float, psi: float) -> Quat:
    """q (w, x, y, z) of R = R_ψ R_θ R_φ (ZYX, docs/frames.md), body → world, in either frame pair."""
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def quat_to_euler(w: float, x: float, y: float, z: float) -> Vec3:
    """η = (φ, θ, ψ), ZYX, of a unit quaternion (θ clipped to ±π/2 at gimbal lock)."""
    s = 2.0 * (w * y - z * x)
    s = 1.0 if s > 1.0 else -1.0 if s < -1.0 else s
    return (
        _atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
        _asin(s),
        _atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)),
    )


# ---------------------------------------------------------------------------------------------
# Rotations by R(q) (body → world) and R(q)ᵀ, plain floats for the hot paths.
#
# Three forms, kept apart on purpose: they are the same rotation but not the same floating-point
# operations, and recorded flights depend on each call site's exact operations (a one-ulp change
# in a decoded velocity changes every later tick). `rotate_to_world` / `rotate_to_body` are the
# rotation matrix of q (the plant's form); `quat_rotate` / `quat_rotate_inverse` are
# v + w t + q⃗ × t with t = 2 q⃗ × v (the link codec's form); `euler_world_to_body` builds R(η)
# from the Euler angles (telemetry, which has η, not q).

def rotate_to_world(qw: float, qx: float, qy: float, qz: float, bx: float, by: float, bz: float) -> Vec3:
    """R(q) b for a unit quaternion (matrix form)."""
    return (
        (1.0 - 2.0 * (qy * qy + qz * qz)) * bx + 2.0 * (qx * qy - qw * qz) * by + 2.0 * (qx * qz + qw * qy) * bz,
        2.0 * (qx * qy + qw * qz) * bx + (1.0 - 2.0 * (qx * qx + qz * qz)) * by + 2.0 * (qy * qz - qw * qx) * bz,
        2.0 * (qx * qz - qw * qy) * bx + 2.0 * (qy * qz + qw * qx) * by + (1.0 - 2.0 * (qx * qx + qy * qy)) * bz,
    )


def rotate_to_body(qw: float, qx: float, qy: float, qz: float, wx: float, wy: float, wz: float) -> Vec3:
    """R(q)ᵀ w for a unit quaternion (matrix form)."""
    return (
        (1.0 - 2.0 * (qy * qy + qz * qz)) * wx + 2.0 * (qx * qy + qw * qz) * wy + 2.0 * (qx * qz - qw * qy) * wz,
        2.0 * (qx * qy - qw * qz) * wx + (1.0 - 2.0 * (qx * qx + qz * qz)) * wy + 2.0 * (qy * qz + qw * qx) * wz,
        2.0 * (qx * qz + qw * qy) * wx + 2.0 * (qy * qz - qw * qx) * wy + (1.0 - 2.0 * (qx * qx + qy * qy)) * wz,
    )


def quat_rotate(q: Quat, v: Vec3) -> Vec3:
    """R(q) v: a body vector in world axes (cross-product form)."""
    w, x, y, z = q
    vx, vy, vz = v
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def quat_rotate_inverse(q: Quat, v: Vec3) -> Vec3:
    """R(q)ᵀ v: a world vector in body axes (cross-product form)."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 (q_vec × v); v' = v + w t + q_vec × t, with q conjugated (w, −x, −y, −z)
    tx = 2.0 * (-y * vz + z * vy)
    ty = 2.0 * (-z * vx + x * vz)
    tz = 2.0 * (-x * vy + y * vx)
    return (
        vx + w * tx + (-y * tz + z * ty),
        vy + w * ty + (-z * tx + x * tz),
        vz + w * tz + (-x * ty + y * tx),
    )


def euler_world_to_body(euler: Vec3, v: Vec3) -> Vec3:
    """v_b = R(η)ᵀ v_w with R = R_ψ R_θ R_φ (ZYX, docs/frames.md); in either frame pair."""
    phi, th, psi = euler
    cf, sf, ct, st, cs, ss = (
        math.cos(phi),
        math.sin(phi),
        math.cos(th),
        math.sin(th),
        math.cos(psi),
        math.sin(psi),
    )
    x, y, z = v
    return (
        ct * cs * x + ct * ss * y - st * z,
        (sf * st * cs - cf * ss) * x + (sf * st * ss + cf * cs) * y + sf * ct * z,
        (cf * st * cs + sf * ss) * x + (cf * st * ss - sf * cs) * y + cf * ct * z,
    )


def wrap_pi(a: float) -> float:
    """Angle wrapped to [−π, π)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


# Aliases that say which way a call goes (the reverse is the same flip: `vec_flip`).
nwu_to_ned = vec_flip
flu_to_frd = vec_flip
