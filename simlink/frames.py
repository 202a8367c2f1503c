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

Vec3 = tuple[float, float, float]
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
        math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
        math.asin(s),
        math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)),
    )


def wrap_pi(a: float) -> float:
    """Angle wrapped to [−π, π)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


# Aliases that say which way a call goes; the maths is the same flip.
nwu_to_ned = vec_flip
ned_to_nwu = vec_flip
flu_to_frd = vec_flip
frd_to_flu = vec_flip
