"""`sweep_batched.link_measurement` and the truth's Euler angles as one compiled loop over the
worlds (numba, optional: `coaxbatch.kernel.AVAILABLE`).

Why: in a batched sweep the state sample's trip through the simulator link (≈ 120 array
operations per control tick) cost as much as the compiled plant's two physics steps; per world
it is a few dozen floats. The same expressions as the numpy form, in its order, compiled without
fast-math (IEEE operations as written, as `coaxbatch/kernel.py`); tests/unit/test_link_kernel.py
checks both forms give the same bits.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from coaxbatch.kernel import numba

AVAILABLE = numba is not None


def _f32(v: float) -> float:
    return np.float64(np.float32(v))


def _io(x: Any, meas: Any, xm: Any, teul: Any) -> None:
    """Per world k of the true state x (13, N): meas (12, N) = decoded pos, vel, euler, rates;
    xm (13, N) = that sample as a state (q back in NWU/FLU) for `ftdo_kernel`; teul (3, N) = the
    true η (`frames.quat_to_euler`)."""
    n = x.shape[1]
    for i in range(n):
        qw, qx, qy, qz = x[6, i], x[7, i], x[8, i], x[9, i]
        s = 2.0 * (qw * qy - qz * qx)
        s = 1.0 if s > 1.0 else -1.0 if s < -1.0 else s
        phi = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
        theta = math.asin(s)
        psi = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        teul[0, i], teul[1, i], teul[2, i] = phi, theta, psi
        th, ps = -theta, -psi  # euler_to_quat(φ, −θ, −ψ)
        cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
        cp, sp = math.cos(0.5 * th), math.sin(0.5 * th)
        cy, sy = math.cos(0.5 * ps), math.sin(0.5 * ps)
        w = cr * cp * cy + sr * sp * sy
        ex = sr * cp * cy - cr * sp * sy
        ey = cr * sp * cy + sr * cp * sy
        ez = cr * cp * sy - sr * sp * cy
        vx, vy, vz = x[3, i], -x[4, i], -x[5, i]  # quat_rotate_inverse
        tx = 2.0 * (-ey * vz + ez * vy)
        ty = 2.0 * (-ez * vx + ex * vz)
        tz = 2.0 * (-ex * vy + ey * vx)
        bx = vx + w * tx + (-ey * tz + ez * ty)
        by = vy + w * ty + (-ez * tx + ex * tz)
        bz = vz + w * tz + (-ex * ty + ey * tx)
        # ODOMETRY's float32 fields, decoded
        p0, p1, p2 = _f32(x[0, i]), _f32(-x[1, i]), _f32(-x[2, i])
        dw, dx, dy, dz = _f32(w), _f32(ex), _f32(ey), _f32(ez)
        ux, uy, uz = _f32(bx), _f32(by), _f32(bz)
        r0, r1, r2 = _f32(x[10, i]), _f32(-x[11, i]), _f32(-x[12, i])
        nn = math.sqrt(dw * dw + dx * dx + dy * dy + dz * dz)
        if nn == 0.0:
            nn = 1.0
        dw, dx, dy, dz = dw / nn, dx / nn, dy / nn, dz / nn
        tx = 2.0 * (dy * uz - dz * uy)  # quat_rotate
        ty = 2.0 * (dz * ux - dx * uz)
        tz = 2.0 * (dx * uy - dy * ux)
        wx = ux + dw * tx + (dy * tz - dz * ty)
        wy = uy + dw * ty + (dz * tx - dx * tz)
        wz = uz + dw * tz + (dx * ty - dy * tx)
        s = 2.0 * (dw * dy - dz * dx)
        s = 1.0 if s > 1.0 else -1.0 if s < -1.0 else s
        e0 = math.atan2(2.0 * (dw * dx + dy * dz), 1.0 - 2.0 * (dx * dx + dy * dy))
        e1 = math.asin(s)
        e2 = math.atan2(2.0 * (dw * dz + dx * dy), 1.0 - 2.0 * (dy * dy + dz * dz))
        vals = (p0, -p1, -p2, wx, -wy, -wz, e0, -e1, -e2, r0, -r1, -r2)
        for j in range(12):
            meas[j, i] = vals[j]
        xm[0, i], xm[1, i], xm[2, i] = p0, -p1, -p2
        xm[3, i], xm[4, i], xm[5, i] = wx, -wy, -wz
        xm[6, i], xm[7, i], xm[8, i], xm[9, i] = dw, dx, -dy, -dz
        xm[10, i], xm[11, i], xm[12, i] = r0, -r1, -r2


if AVAILABLE:
    _f32 = numba.njit(cache=True)(_f32)
    link_io = numba.njit(cache=True)(_io)
else:  # pragma: no cover - the optional extra
    link_io = None

__all__ = ["AVAILABLE", "link_io"]
