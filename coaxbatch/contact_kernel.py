"""Ground contact for the compiled plant step (`kernel.step_worlds`): `vehicle_sim.ground_contact`
and `Simulator._contact_step` per world, on arrays (docs/batch.md#ground-contact).

Why a port and not the scalar code itself: `vehicle_sim/ground_contact.py` is compiled by mypyc
on plain floats (the scalar's hot path), and numba cannot compile a mypyc function, nor can it
hold the scalar's per-point lists; the numpy form of the plant calls the scalar
`GroundContact` objects themselves (`coaxbatch.plant`). Each function below is the scalar
method of the same name with the world's arrays for its attributes, the same expressions in
the same order (no fast-math), so the port cannot drift unnoticed: tests/unit/test_batch_equality.py
flies worlds that land, slide, sleep, bounce and tip over beside the scalar `Simulator` for
both forms.

Per-world arrays (column i = world i), built by `ContactArrays.of` from the scalar objects:

- ``pb`` (3, P, N): the contact points b_i (body FLU), feet first; ``npt`` (N): how many;
- ``gp`` (GP_ROWS, N): the gear's constants (k, c, k_t, c_t, μs, μk, v_s, crash speed, cos of the
  crash tilt, the ground's height, z_clear, sub-steps, sleep steps, ground on);
- ``pa`` (4, P, N): anchors (x, y) and slip directions (x, y); ``pf`` (2, P, N): touch, slide;
- ``cf`` (CF_ROWS, N) floats: contact force, torque, the applied wrench at sleep, the inputs of
  the last held step, crash time, fastest touchdown, the impact speed of an impact crash;
- ``ci`` (CI_ROWS, N) ints: active, asleep, quiet steps, touching, crash (0 none, 1 impact,
  2 tip-over), landed, crashed in the last step.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

# the scalar's sleep, wake and rest thresholds, the same constants
from vehicle_sim.ground_contact import (
    REST_RATE,
    REST_SPEED,
    SLEEP_ACCEL,
    SLEEP_ANG_ACCEL,
    SLEEP_RATE,
    SLEEP_SPEED,
    WAKE_FORCE,
    WAKE_TORQUE,
)

from .body_kernel import _deriv, numba

# gp rows
K, C, KT, CT, MUS, MUK, VSLIP, CRASH_V, COS_TILT, Z0, ZCLEAR, NSUB, SLEEP_STEPS, GON = range(14)
GP_ROWS = 14
# cf rows
FC, LC, SLF, SLL, RWR, RF, RT, CRASH_T, IMPACT, CRASH_SPEED = 0, 3, 6, 9, 12, 18, 21, 24, 25, 26
CF_ROWS = 27
# ci rows
ACTIVE, ASLEEP, QUIET, TOUCHING, CRASH, LANDED, NEW_CRASH = range(7)
CI_ROWS = 7


def _reset_points(i: int, s: Any, pb: Any, npt: Any, gp: Any, pa: Any, pf: Any, ci: Any) -> None:
    """`GroundContact.reset_points`."""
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
    z0 = gp[Z0, i]
    for j in range(npt[i]):
        bx, by, bz = pb[0, j, i], pb[1, j, i], pb[2, j, i]
        px = x + r00 * bx + r01 * by + r02 * bz
        py = y + r10 * bx + r11 * by + r12 * bz
        pz = z + r20 * bx + r21 * by + r22 * bz
        pa[0, j, i] = px
        pa[1, j, i] = py
        pf[1, j, i] = 0
        t = z0 - pz > 0.0
        pf[0, j, i] = 1 if t else 0
        if t:
            n += 1
    ci[TOUCHING, i] = n
    ci[ACTIVE, i] = 1


def _wrench(i: int, x: float, y: float, z: float, vx: float, vy: float, vz: float, qw: float,
            qx: float, qy: float, qz: float, p: float, q: float, r: float, out: Any, pb: Any,
            npt: Any, gp: Any, pa: Any, pf: Any) -> None:
    """`GroundContact._wrench` into out[0:6]."""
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
    kn, cn, kt, ct, mu_s, mu_k, z0 = gp[K, i], gp[C, i], gp[KT, i], gp[CT, i], gp[MUS, i], gp[MUK, i], gp[Z0, i]
    for j in range(npt[i]):
        bx, by, bz = pb[0, j, i], pb[1, j, i], pb[2, j, i]
        px = x + r00 * bx + r01 * by + r02 * bz
        py = y + r10 * bx + r11 * by + r12 * bz
        d = z0 - (z + r20 * bx + r21 * by + r22 * bz)
        if d <= 0.0:
            continue
        ux, uy, uz = q * bz - r * by, r * bx - p * bz, p * by - q * bx
        wz = vz + r20 * ux + r21 * uy + r22 * uz
        nf = kn * d - cn * wz
        if nf <= 0.0:
            continue
        if pf[1, j, i] != 0:
            tx = -mu_k * nf * pa[2, j, i]
            ty = -mu_k * nf * pa[3, j, i]
        else:
            wx = vx + r00 * ux + r01 * uy + r02 * uz
            wy = vy + r10 * ux + r11 * uy + r12 * uz
            tx = -kt * (px - pa[0, j, i]) - ct * wx
            ty = -kt * (py - pa[1, j, i]) - ct * wy
            lim = mu_s * nf
            m2 = tx * tx + ty * ty
            if m2 > lim * lim:
                sc = lim / math.sqrt(m2)
                tx *= sc
                ty *= sc
        fx += tx
        fy += ty
        fz += nf
        gx = r00 * tx + r10 * ty + r20 * nf
        gy = r01 * tx + r11 * ty + r21 * nf
        gz = r02 * tx + r12 * ty + r22 * nf
        lx += by * gz - bz * gy
        ly += bz * gx - bx * gz
        lz += bx * gy - by * gx
    out[0], out[1], out[2], out[3], out[4], out[5] = fx, fy, fz, lx, ly, lz


def _end(i: int, s: Any, pb: Any, npt: Any, gp: Any, pa: Any, pf: Any, ci: Any) -> int:
    """`GroundContact._end`: touch flags, anchors, stick/slip switches; returns new touches."""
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
    kn, cn, kt, ct, z0 = gp[K, i], gp[C, i], gp[KT, i], gp[CT, i], gp[Z0, i]
    mu_s, mu_k, v_slip = gp[MUS, i], gp[MUK, i], gp[VSLIP, i]
    for j in range(npt[i]):
        bx, by, bz = pb[0, j, i], pb[1, j, i], pb[2, j, i]
        px = x + r00 * bx + r01 * by + r02 * bz
        py = y + r10 * bx + r11 * by + r12 * bz
        pz = z + r20 * bx + r21 * by + r22 * bz
        d = z0 - pz
        if d <= 0.0:
            pf[0, j, i] = 0
            pf[1, j, i] = 0
            pa[0, j, i] = px
            pa[1, j, i] = py
            continue
        n += 1
        if pf[0, j, i] == 0:
            pf[0, j, i] = 1
            new += 1
        ux, uy, uz = q * bz - r * by, r * bx - p * bz, p * by - q * bx
        wx = vx + r00 * ux + r01 * uy + r02 * uz
        wy = vy + r10 * ux + r11 * uy + r12 * uz
        wz = vz + r20 * ux + r21 * uy + r22 * uz
        nf = kn * d - cn * wz
        if nf < 0.0:
            nf = 0.0
        sp = math.sqrt(wx * wx + wy * wy)
        if pf[1, j, i] != 0:
            if sp < v_slip:
                pf[1, j, i] = 0
                f = mu_k * nf / kt
                pa[0, j, i] = px - f * pa[2, j, i]
                pa[1, j, i] = py - f * pa[3, j, i]
            else:
                pa[2, j, i] = wx / sp
                pa[3, j, i] = wy / sp
        else:
            tx = -kt * (px - pa[0, j, i]) - ct * wx
            ty = -kt * (py - pa[1, j, i]) - ct * wy
            lim = mu_s * nf
            m2 = tx * tx + ty * ty
            if m2 > lim * lim:
                pf[1, j, i] = 1
                if sp > 1.0e-9:
                    pa[2, j, i] = wx / sp
                    pa[3, j, i] = wy / sp
                else:
                    m = math.sqrt(m2)
                    pa[2, j, i] = -tx / m
                    pa[3, j, i] = -ty / m
    ci[TOUCHING, i] = n
    return new


def _rk4(i: int, s: Any, h: float, w0: Any, wh: Any, w1: Any, fe: Any, te: Any, air: Any,
         bp: Any, cd: float, has_gn: bool, gn: Any, contact: bool, pb: Any, npt: Any, gp: Any,
         pa: Any, pf: Any) -> None:
    """`GroundContact._rk4` (contact True) or `RigidBody.rk4` (False) on s in place; w0, wh, w1
    the rotor wrench (6,) at the (sub-)step's start, middle and end; bp: m, g, Jx, Jy, Jz."""
    m, g, jx, jy, jz = bp[0], bp[1], bp[2], bp[3], bp[4]
    g1, g2, g3 = gn[0], gn[1], gn[2]
    a0, a1, a2 = air[0], air[1], air[2]
    k1 = np.empty(10)
    k2 = np.empty(10)
    k3 = np.empty(10)
    k4 = np.empty(10)
    c = np.zeros(6)
    x, y, z, vx, vy, vz = s[0], s[1], s[2], s[3], s[4], s[5]
    qw, qx, qy, qz, p, q, r = s[6], s[7], s[8], s[9], s[10], s[11], s[12]
    h2 = 0.5 * h
    if contact:
        _wrench(i, x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r, c, pb, npt, gp, pa, pf)
    _deriv(k1, vx, vy, vz, qw, qx, qy, qz, p, q, r, w0[0], w0[1], w0[2], w0[3], w0[4], w0[5],
           m, g, jx, jy, jz, fe[0] + c[0], fe[1] + c[1], fe[2] + c[2], te[0] + c[3], te[1] + c[4],
           te[2] + c[5], a0, a1, a2, cd, True, has_gn, g1, g2, g3)
    x2, y2, z2 = x + h2 * vx, y + h2 * vy, z + h2 * vz
    vx2, vy2, vz2 = vx + h2 * k1[0], vy + h2 * k1[1], vz + h2 * k1[2]
    qw2, qx2, qy2, qz2 = qw + h2 * k1[3], qx + h2 * k1[4], qy + h2 * k1[5], qz + h2 * k1[6]
    p2, q2, r2 = p + h2 * k1[7], q + h2 * k1[8], r + h2 * k1[9]
    if contact:
        _wrench(i, x2, y2, z2, vx2, vy2, vz2, qw2, qx2, qy2, qz2, p2, q2, r2, c, pb, npt, gp, pa, pf)
    _deriv(k2, vx2, vy2, vz2, qw2, qx2, qy2, qz2, p2, q2, r2, wh[0], wh[1], wh[2], wh[3], wh[4], wh[5],
           m, g, jx, jy, jz, fe[0] + c[0], fe[1] + c[1], fe[2] + c[2], te[0] + c[3], te[1] + c[4],
           te[2] + c[5], a0, a1, a2, cd, True, has_gn, g1, g2, g3)
    x3, y3, z3 = x + h2 * vx2, y + h2 * vy2, z + h2 * vz2
    vx3, vy3, vz3 = vx + h2 * k2[0], vy + h2 * k2[1], vz + h2 * k2[2]
    qw3, qx3, qy3, qz3 = qw + h2 * k2[3], qx + h2 * k2[4], qy + h2 * k2[5], qz + h2 * k2[6]
    p3, q3, r3 = p + h2 * k2[7], q + h2 * k2[8], r + h2 * k2[9]
    if contact:
        _wrench(i, x3, y3, z3, vx3, vy3, vz3, qw3, qx3, qy3, qz3, p3, q3, r3, c, pb, npt, gp, pa, pf)
    _deriv(k3, vx3, vy3, vz3, qw3, qx3, qy3, qz3, p3, q3, r3, wh[0], wh[1], wh[2], wh[3], wh[4], wh[5],
           m, g, jx, jy, jz, fe[0] + c[0], fe[1] + c[1], fe[2] + c[2], te[0] + c[3], te[1] + c[4],
           te[2] + c[5], a0, a1, a2, cd, True, has_gn, g1, g2, g3)
    x4, y4, z4 = x + h * vx3, y + h * vy3, z + h * vz3
    vx4, vy4, vz4 = vx + h * k3[0], vy + h * k3[1], vz + h * k3[2]
    qw4, qx4, qy4, qz4 = qw + h * k3[3], qx + h * k3[4], qy + h * k3[5], qz + h * k3[6]
    p4, q4, r4 = p + h * k3[7], q + h * k3[8], r + h * k3[9]
    if contact:
        _wrench(i, x4, y4, z4, vx4, vy4, vz4, qw4, qx4, qy4, qz4, p4, q4, r4, c, pb, npt, gp, pa, pf)
    _deriv(k4, vx4, vy4, vz4, qw4, qx4, qy4, qz4, p4, q4, r4, w1[0], w1[1], w1[2], w1[3], w1[4], w1[5],
           m, g, jx, jy, jz, fe[0] + c[0], fe[1] + c[1], fe[2] + c[2], te[0] + c[3], te[1] + c[4],
           te[2] + c[5], a0, a1, a2, cd, True, has_gn, g1, g2, g3)
    h6 = h / 6.0
    nw = qw + h6 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3])
    nx = qx + h6 * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4])
    ny = qy + h6 * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5])
    nz = qz + h6 * (k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6])
    inv = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
    s[0] = x + h6 * (vx + 2.0 * (vx2 + vx3) + vx4)
    s[1] = y + h6 * (vy + 2.0 * (vy2 + vy3) + vy4)
    s[2] = z + h6 * (vz + 2.0 * (vz2 + vz3) + vz4)
    s[3] = vx + h6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0])
    s[4] = vy + h6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])
    s[5] = vz + h6 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2])
    s[6], s[7], s[8], s[9] = nw * inv, nx * inv, ny * inv, nz * inv
    s[10] = p + h6 * (k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7])
    s[11] = q + h6 * (k1[8] + 2.0 * (k2[8] + k3[8]) + k4[8])
    s[12] = r + h6 * (k1[9] + 2.0 * (k2[9] + k3[9]) + k4[9])


def _applied(s: Any, wr: Any, fe: Any, air: Any, cd: float, out: Any) -> None:
    """`ground_contact.applied_force` into out[0:3]."""
    qw, qx, qy, qz = s[6], s[7], s[8], s[9]
    fx, fy, fz = wr[0], wr[1], wr[2]
    ax = ((1.0 - 2.0 * (qy * qy + qz * qz)) * fx + 2.0 * (qx * qy - qw * qz) * fy
          + 2.0 * (qx * qz + qw * qy) * fz + fe[0])
    ay = (2.0 * (qx * qy + qw * qz) * fx + (1.0 - 2.0 * (qx * qx + qz * qz)) * fy
          + 2.0 * (qy * qz - qw * qx) * fz + fe[1])
    az = (2.0 * (qx * qz - qw * qy) * fx + 2.0 * (qy * qz + qw * qx) * fy
          + (1.0 - 2.0 * (qx * qx + qy * qy)) * fz + fe[2])
    if cd != 0.0:
        rx, ry, rz = s[3] - air[0], s[4] - air[1], s[5] - air[2]
        k = -cd * math.sqrt(rx * rx + ry * ry + rz * rz)
        ax += k * rx
        ay += k * ry
        az += k * rz
    out[0], out[1], out[2] = ax, ay, az


def _wake(i: int, cf: Any, ci: Any) -> None:
    """`GroundContact.wake`."""
    ci[ASLEEP, i] = 0
    ci[QUIET, i] = 0
    cf[RWR, i] = math.nan
    for j in range(1, 6):
        cf[RWR + j, i] = 0.0


def _hold(i: int, fa: Any, bp: Any, cf: Any) -> None:
    """`GroundContact.hold`."""
    cf[FC, i] = -fa[0]
    cf[FC + 1, i] = -fa[1]
    cf[FC + 2, i] = bp[0] * bp[1] - fa[2]


def _maybe_sleep(i: int, s: Any, wr: Any, fe: Any, te: Any, air: Any, bp: Any, cd: float,
                 npt: Any, gp: Any, pf: Any, cf: Any, ci: Any) -> None:
    """`GroundContact._maybe_sleep` (s is changed in place when it falls asleep)."""
    if ci[TOUCHING, i] < 3:
        ci[QUIET, i] = 0
        return
    for j in range(npt[i]):
        if pf[1, j, i] != 0:
            ci[QUIET, i] = 0
            return
    v2 = s[3] * s[3] + s[4] * s[4] + s[5] * s[5]
    w2 = s[10] * s[10] + s[11] * s[11] + s[12] * s[12]
    if v2 > SLEEP_SPEED * SLEEP_SPEED or w2 > SLEEP_RATE * SLEEP_RATE:
        ci[QUIET, i] = 0
        return
    d = np.empty(10)
    _deriv(d, s[3], s[4], s[5], s[6], s[7], s[8], s[9], s[10], s[11], s[12], wr[0], wr[1], wr[2],
           wr[3], wr[4], wr[5], bp[0], bp[1], bp[2], bp[3], bp[4], fe[0] + cf[FC, i],
           fe[1] + cf[FC + 1, i], fe[2] + cf[FC + 2, i], te[0] + cf[LC, i], te[1] + cf[LC + 1, i],
           te[2] + cf[LC + 2, i], air[0], air[1], air[2], cd, True, False, 0.0, 0.0, 0.0)
    a2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    e2 = d[7] * d[7] + d[8] * d[8] + d[9] * d[9]
    if a2 > SLEEP_ACCEL * SLEEP_ACCEL or e2 > SLEEP_ANG_ACCEL * SLEEP_ANG_ACCEL:
        ci[QUIET, i] = 0
        return
    ci[QUIET, i] += 1
    if ci[QUIET, i] < gp[SLEEP_STEPS, i]:
        return
    s[3] = s[4] = s[5] = 0.0
    s[10] = s[11] = s[12] = 0.0
    fa = np.empty(3)
    _applied(s, wr, fe, air, cd, fa)
    ci[ASLEEP, i] = 1
    cf[SLF, i], cf[SLF + 1, i], cf[SLF + 2, i] = fa[0], fa[1], fa[2]
    cf[SLL, i], cf[SLL + 1, i], cf[SLL + 2, i] = wr[3] + te[0], wr[4] + te[1], wr[5] + te[2]
    _hold(i, fa, bp, cf)


def _wr_at(w0: Any, wh: Any, w1: Any, a: float, out: Any) -> None:
    """`ground_contact._wr_at`: the quadratic through the three samples, at fraction a."""
    l0 = 2.0 * (a - 0.5) * (a - 1.0)
    lh = -4.0 * a * (a - 1.0)
    l1 = 2.0 * a * (a - 0.5)
    for j in range(6):
        out[j] = l0 * w0[j] + lh * wh[j] + l1 * w1[j]


def _gc_step(i: int, s: Any, h: float, w0: Any, wh: Any, w1: Any, fe: Any, te: Any, air: Any,
             bp: Any, cd: float, has_gn: bool, gn: Any, g_on: bool, t: float, pb: Any, npt: Any,
             gp: Any, pa: Any, pf: Any, cf: Any, ci: Any) -> None:
    """`GroundContact.step` on s in place."""
    if ci[ACTIVE, i] == 0:
        _reset_points(i, s, pb, npt, gp, pa, pf, ci)
    vz0 = s[5]
    before = ci[TOUCHING, i]
    n = int(gp[NSUB, i])
    if n == 1:
        _rk4(i, s, h, w0, wh, w1, fe, te, air, bp, cd, has_gn, gn, True, pb, npt, gp, pa, pf)
        new = _end(i, s, pb, npt, gp, pa, pf, ci)
    else:
        hs = h / n
        new = 0
        ua, ub, uc = np.empty(6), np.empty(6), np.empty(6)
        for j in range(n):
            a = j / n
            _wr_at(w0, wh, w1, a, ua)
            _wr_at(w0, wh, w1, a + 0.5 / n, ub)
            _wr_at(w0, wh, w1, a + 1.0 / n, uc)
            _rk4(i, s, hs, ua, ub, uc, fe, te, air, bp, cd, has_gn, gn, True, pb, npt, gp, pa, pf)
            new += _end(i, s, pb, npt, gp, pa, pf, ci)
    cw = np.empty(6)
    _wrench(i, s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[9], s[10], s[11], s[12], cw,
            pb, npt, gp, pa, pf)
    for j in range(6):
        cf[FC + j, i] = cw[j]  # FC, then LC = FC + 3
    ci[NEW_CRASH, i] = 0
    if new > 0 and before == 0 and -vz0 > cf[IMPACT, i]:
        cf[IMPACT, i] = -vz0
    if ci[CRASH, i] == 0:
        if new > 0 and -vz0 > gp[CRASH_V, i]:
            ci[CRASH, i] = 1
            cf[CRASH_SPEED, i] = -vz0
            cf[CRASH_T, i] = t
            ci[NEW_CRASH, i] = 1
        elif ci[TOUCHING, i] > 0 and 1.0 - 2.0 * (s[7] * s[7] + s[8] * s[8]) < gp[COS_TILT, i]:
            ci[CRASH, i] = 2
            cf[CRASH_T, i] = t
            ci[NEW_CRASH, i] = 1
    if g_on:
        ci[QUIET, i] = 0
        return
    _maybe_sleep(i, s, w1, fe, te, air, bp, cd, npt, gp, pf, cf, ci)


def _at_rest(i: int, s: Any, ci: Any) -> bool:
    """`GroundContact.at_rest`."""
    if ci[TOUCHING, i] == 0:
        return False
    if ci[ASLEEP, i] != 0:
        return True
    v2 = s[3] * s[3] + s[4] * s[4] + s[5] * s[5]
    w2 = s[10] * s[10] + s[11] * s[11] + s[12] * s[12]
    return v2 < REST_SPEED * REST_SPEED and w2 < REST_RATE * REST_RATE


def contact_world(i: int, s: Any, h: float, w0: Any, wh: Any, w1: Any, fe: Any, te: Any, air: Any,
                  bp: Any, cd: float, has_gn: bool, gn: Any, t: float, pb: Any, npt: Any, gp: Any,
                  pa: Any, pf: Any, cf: Any, ci: Any) -> None:
    """World i's step when its ground matters (asleep, in contact, or within reach of the ground):
    `Simulator._advance`'s asleep fast path, then `Simulator._contact_step`, on s (13,) in place.
    t: the time at the step end."""
    gn_on = has_gn and (gn[0] != 0.0 or gn[1] != 0.0 or gn[2] != 0.0)
    if (ci[ASLEEP, i] != 0 and w1[0] == cf[RWR, i] and w1[1] == cf[RWR + 1, i] and w1[2] == cf[RWR + 2, i]
            and w1[3] == cf[RWR + 3, i] and w1[4] == cf[RWR + 4, i] and w1[5] == cf[RWR + 5, i]
            and fe[0] == cf[RF, i] and fe[1] == cf[RF + 1, i] and fe[2] == cf[RF + 2, i]
            and te[0] == cf[RT, i] and te[1] == cf[RT + 1, i] and te[2] == cf[RT + 2, i] and not gn_on):
        return  # asleep and every input as in the last step: the same state
    vz = s[5]
    if ci[ACTIVE, i] == 0 and s[2] - gp[ZCLEAR, i] > 2.0 * h * (vz if vz > 0.0 else -vz):
        _rk4(i, s, h, w0, wh, w1, fe, te, air, bp, cd, has_gn, gn, False, pb, npt, gp, pa, pf)
        return
    # Simulator._contact_step
    if ci[ASLEEP, i] != 0 and gn_on:
        _wake(i, cf, ci)
    if ci[ASLEEP, i] != 0:
        fa = np.empty(3)
        _applied(s, w1, fe, air, cd, fa)
        l0, l1, l2 = w1[3] + te[0], w1[4] + te[1], w1[5] + te[2]
        if (abs(fa[0] - cf[SLF, i]) > WAKE_FORCE or abs(fa[1] - cf[SLF + 1, i]) > WAKE_FORCE
                or abs(fa[2] - cf[SLF + 2, i]) > WAKE_FORCE or abs(l0 - cf[SLL, i]) > WAKE_TORQUE
                or abs(l1 - cf[SLL + 1, i]) > WAKE_TORQUE or abs(l2 - cf[SLL + 2, i]) > WAKE_TORQUE):
            _wake(i, cf, ci)
        else:
            _hold(i, fa, bp, cf)
            for j in range(6):
                cf[RWR + j, i] = w1[j]
            for j in range(3):
                cf[RF + j, i] = fe[j]
                cf[RT + j, i] = te[j]
            if cd != 0.0:
                cf[RF, i], cf[RF + 1, i], cf[RF + 2, i] = math.nan, 0.0, 0.0
            return
    if s[2] - gp[ZCLEAR, i] > 2.0 * h * abs(s[5]):  # GroundContact.clear: leave
        if ci[ACTIVE, i] != 0:
            ci[ACTIVE, i] = 0
            ci[TOUCHING, i] = 0
            ci[QUIET, i] = 0
            for j in range(6):
                cf[FC + j, i] = 0.0
        ci[LANDED, i] = 0
        _rk4(i, s, h, w0, wh, w1, fe, te, air, bp, cd, has_gn, gn, False, pb, npt, gp, pa, pf)
        return
    _gc_step(i, s, h, w0, wh, w1, fe, te, air, bp, cd, has_gn, gn, gn_on, t, pb, npt, gp, pa, pf, cf, ci)
    ci[LANDED, i] = 1 if _at_rest(i, s, ci) else 0


if numba is not None:
    _reset_points = numba.njit(cache=True)(_reset_points)
    _wrench = numba.njit(cache=True)(_wrench)
    _end = numba.njit(cache=True)(_end)
    _rk4 = numba.njit(cache=True)(_rk4)
    _applied = numba.njit(cache=True)(_applied)
    _wake = numba.njit(cache=True)(_wake)
    _hold = numba.njit(cache=True)(_hold)
    _maybe_sleep = numba.njit(cache=True)(_maybe_sleep)
    _wr_at = numba.njit(cache=True)(_wr_at)
    _gc_step = numba.njit(cache=True)(_gc_step)
    _at_rest = numba.njit(cache=True)(_at_rest)
    contact_world = numba.njit(cache=True)(contact_world)
