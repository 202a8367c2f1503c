"""`RigidBody._f` (eq. 4's derivatives) for the compiled plant step, one world at a time: the
function `kernel` and `contact_kernel` both integrate with (its own module so that neither
imports the other). numba is optional: without it `numba` is None and the function stays Python.
"""

from __future__ import annotations

import math
from typing import Any

try:
    import numba
except ImportError:  # pragma: no cover - the optional extra
    numba = None


def _deriv_t(vx: float, vy: float, vz: float, qw: float, qx: float, qy: float, qz: float,
           p: float, q: float, r: float, fx: float, fy: float, fz: float, lx: float, ly: float,
           lz: float, m: float, g: float, jx: float, jy: float, jz: float, fe0: float, fe1: float,
           fe2: float, te0: float, te1: float, te2: float, a0: float, a1: float, a2: float,
           c_drag: float, has_air: bool, has_gn: bool, g1: float, g2: float,
           g3: float) -> tuple[float, float, float, float, float, float, float, float, float, float]:
    """`RigidBody._f`: (υ̇, q̇, Ω̇_b), returned by value (no array argument: a compiled call
    with an array pays its reference counting, ≈ 50 ns a call in the plant step's loop)."""
    qyy, qzz, qxx = qy * qy, qz * qz, qx * qx
    qxy, qxz, qyz = qx * qy, qx * qz, qy * qz
    qwx, qwy, qwz = qw * qx, qw * qy, qw * qz
    ax = (1.0 - 2.0 * (qyy + qzz)) * fx + 2.0 * (qxy - qwz) * fy + 2.0 * (qxz + qwy) * fz + fe0
    ay = 2.0 * (qxy + qwz) * fx + (1.0 - 2.0 * (qxx + qzz)) * fy + 2.0 * (qyz - qwx) * fz + fe1
    az = 2.0 * (qxz - qwy) * fx + 2.0 * (qyz + qwx) * fy + (1.0 - 2.0 * (qxx + qyy)) * fz + fe2
    if has_air and c_drag != 0.0:
        rx, ry, rz = vx - a0, vy - a1, vz - a2
        k = -c_drag * math.sqrt(rx * rx + ry * ry + rz * rz)
        ax += k * rx
        ay += k * ry
        az += k * rz
    if has_gn:
        r20 = 2.0 * (qxz - qwy)
        r21 = 2.0 * (qyz + qwx)
        r22 = 1.0 - 2.0 * (qxx + qyy)
        ct = math.sqrt(r21 * r21 + r22 * r22)
        lx = lx + jx * (g1 + r20 * g3)
        ly = ly + jy * ((r22 * g2) / ct + r21 * g3)
        lz = lz + jz * ((-r21 * g2) / ct + r22 * g3)
    hx, hy, hz = jx * p, jy * q, jz * r
    return (ax / m, ay / m, az / m - g,
            0.5 * (-qx * p - qy * q - qz * r),
            0.5 * (qw * p + qy * r - qz * q),
            0.5 * (qw * q + qz * p - qx * r),
            0.5 * (qw * r + qx * q - qy * p),
            (lx + te0 - (q * hz - r * hy)) / jx,
            (ly + te1 - (r * hx - p * hz)) / jy,
            (lz + te2 - (p * hy - q * hx)) / jz)


def _deriv(out: Any, vx: float, vy: float, vz: float, qw: float, qx: float, qy: float, qz: float,
           p: float, q: float, r: float, fx: float, fy: float, fz: float, lx: float, ly: float,
           lz: float, m: float, g: float, jx: float, jy: float, jz: float, fe0: float, fe1: float,
           fe2: float, te0: float, te1: float, te2: float, a0: float, a1: float, a2: float,
           c_drag: float, has_air: bool, has_gn: bool, g1: float, g2: float, g3: float) -> None:
    """`_deriv_t` into out[0:10] (the ground contact's form)."""
    d = _deriv_t(vx, vy, vz, qw, qx, qy, qz, p, q, r, fx, fy, fz, lx, ly, lz, m, g, jx, jy, jz, fe0,
                 fe1, fe2, te0, te1, te2, a0, a1, a2, c_drag, has_air, has_gn, g1, g2, g3)
    for j in range(10):
        out[j] = d[j]

if numba is not None:
    _deriv_t = numba.njit(cache=True)(_deriv_t)
    _deriv = numba.njit(cache=True)(_deriv)
