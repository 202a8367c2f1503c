"""Euler-angle kinematics of docs/model.md#kinematic-matrices on plain floats (hot path: no numpy).

η = (φ, θ, ψ) ZYX, w = η̇ (Euler rates), Ω_b = Ψ(η) w (body rates, FLU). All singular at
θ = ±π/2 (det Ψ = cθ), which the tilt limit keeps far away.
"""

from __future__ import annotations

import math

Vec3 = tuple[float, float, float]


def euler_rates(eta: Vec3, omega_b: Vec3) -> Vec3:
    """w = Ψ^{-1}(η) Ω_b (docs/model.md#kinematic-matrices)."""
    sphi = math.sin(eta[0])
    cphi = math.cos(eta[0])
    cth = math.cos(eta[1])
    tth = math.sin(eta[1]) / cth
    p, q, r = omega_b
    a = sphi * q + cphi * r
    return (p + tth * a, cphi * q - sphi * r, a / cth)


def body_rates(eta: Vec3, w: Vec3) -> Vec3:
    """Ω_b = Ψ(η) w (docs/model.md#kinematic-matrices)."""
    sphi = math.sin(eta[0])
    cphi = math.cos(eta[0])
    sth = math.sin(eta[1])
    cth = math.cos(eta[1])
    return (w[0] - sth * w[2], cphi * w[1] + sphi * cth * w[2], -sphi * w[1] + cphi * cth * w[2])


def thrust_axis(eta: Vec3) -> Vec3:
    """R(η) e3, the body z axis in the world frame (docs/model.md#kinematic-matrices)."""
    sphi = math.sin(eta[0])
    cphi = math.cos(eta[0])
    sth = math.sin(eta[1])
    cth = math.cos(eta[1])
    sps = math.sin(eta[2])
    cps = math.cos(eta[2])
    return (cphi * sth * cps + sphi * sps, cphi * sth * sps - sphi * cps, cphi * cth)


def minv_coriolis(eta: Vec3, w: Vec3, J: Vec3) -> Vec3:
    """M^{-1} C(η,w) w = Ψ^{-1}(Ψ̇ w + J^{-1}(Ω_b × J Ω_b)), with the corrected C
    (docs/controller.md#corrections-of-the-printed-paper, item 1)."""
    return minv_coriolis_trig(math.sin(eta[0]), math.cos(eta[0]), math.sin(eta[1]),
                              math.cos(eta[1]), w[0], w[1], w[2], J)


def minv_coriolis_trig(sphi: float, cphi: float, sth: float, cth: float, dphi: float,
                       dth: float, dpsi: float, J: Vec3) -> Vec3:
    """`minv_coriolis` from sin/cos of φ, θ already at hand (the control tick has them)."""
    # Ω_b = Ψ w
    p = dphi - sth * dpsi
    q = cphi * dth + sphi * cth * dpsi
    r = -sphi * dth + cphi * cth * dpsi
    jx, jy, jz = J
    # Ψ̇ w + J^{-1}(Ω × JΩ)
    v0 = -cth * dth * dpsi + (jz - jy) * q * r / jx
    v1 = -sphi * dphi * dth + (cphi * cth * dphi - sphi * sth * dth) * dpsi + (jx - jz) * r * p / jy
    v2 = -cphi * dphi * dth + (-sphi * cth * dphi - cphi * sth * dth) * dpsi + (jy - jx) * p * q / jz
    # Ψ^{-1} v
    tth = sth / cth
    a = sphi * v1 + cphi * v2
    return (v0 + tth * a, cphi * v1 - sphi * v2, a / cth)
