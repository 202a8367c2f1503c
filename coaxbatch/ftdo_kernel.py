"""The `ftdo` control tick (backstepping + both FTDOs + command filter + mixer) as one compiled
loop over the worlds (numba), optional: `BatchController(..., backend="numba")`.

The scalar core's expressions per world, in their order: `BacksteppingController._control` and
`_commit`, `observers.FTDO.estimate` / `integrate`, `CommandFilter2`, `thrust_and_attitude`,
`Mixer._rotors` / `_mix` (small-angle inverse). Compiled without fast-math, as
`coaxbatch/kernel.py` (why: docs/batch.md#figures); checked against the scalar core by
tests/unit/test_batch_equality.py.

Array rows (all (·, N)): `g` gains K1–K4 (0–11), λ0–λ3 (12–23), σ1, σ2, ωn, ζ, tilt_max,
min_vert_acc (24–29), nominal m, g, Jx, Jy, Jz (30–34), mixer κα, κβ, γ1, γ2, d, Ω²min, Ω²max,
δmax, combined tilt (35–43); `s` states x̂1 (0–2), I1 (3–5), x̂2 (6–8), I2 (9–11), filter x1 φ,
θ, x2 φ, θ (12–15); `out` Ω1, Ω2, δcx, δcy, Tz, τφ, τθ, τψ achieved, ϑ1 (8–10), ϑ2 (11–13), the SAT_* mask (14).
"""

from __future__ import annotations

import math
from typing import Any

from .kernel import numba

AVAILABLE = numba is not None
NG = 44  # rows of the gains array
NS = 16  # rows of the state array
NO = 15  # rows of the output array


def _sig(x: float, s: float) -> float:
    if x > 0.0:
        return math.pow(x, s)
    if x < 0.0:
        return -math.pow(-x, s)
    return 0.0


def _tick(x: Any, ref: Any, g: Any, s: Any, out: Any, held: Any, dt: Any, init: bool) -> None:
    """One tick of every world in place (`ref`: ξd, ξ̇d, ξ̈d, ψd, ψ̇d, ψ̈d, common)."""
    n = x.shape[1]
    rpx, rpy, rpz, rvx, rvy, rvz, rax, ray, raz = ref[0], ref[1], ref[2], ref[3], ref[4], ref[5], ref[6], ref[7], ref[8]
    psid, dpsid, ddpsid = ref[9], ref[10], ref[11]
    sps0 = math.sin(psid)  # ψd is every world's: its sine and cosine once per tick
    cps0 = math.cos(psid)
    for i in range(n):
        h = dt[i]
        px, py, pz, vx, vy, vz = x[0, i], x[1, i], x[2, i], x[3, i], x[4, i], x[5, i]
        qw, qx, qy, qz, p, q, r = x[6, i], x[7, i], x[8, i], x[9, i], x[10, i], x[11, i], x[12, i]
        # η from q (`StateSensor.push_state`)
        sinp = 2.0 * (qw * qy - qz * qx)
        sinp = 1.0 if sinp > 1.0 else -1.0 if sinp < -1.0 else sinp
        phi = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
        th = math.asin(sinp)
        psi = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        chk = (px + py + pz + vx + vy + vz + phi + th + psi + p + q + r)
        if chk - chk != 0.0:
            held[i] = True
            continue
        if init:  # `_reset`: x̂1 = υ, x̂2 = w, integrals 0
            sphi0, cphi0, cth0 = math.sin(phi), math.cos(phi), math.cos(th)
            tth0 = math.sin(th) / cth0
            a0 = sphi0 * q + cphi0 * r
            s[0, i], s[1, i], s[2, i] = vx, vy, vz
            s[6, i], s[7, i], s[8, i] = p + tth0 * a0, cphi0 * q - sphi0 * r, a0 / cth0
            for j in (3, 4, 5, 9, 10, 11):
                s[j, i] = 0.0
        k1x, k1y, k1z, k2x, k2y, k2z = g[0, i], g[1, i], g[2, i], g[3, i], g[4, i], g[5, i]
        k3x, k3y, k3z, k4x, k4y, k4z = g[6, i], g[7, i], g[8, i], g[9, i], g[10, i], g[11, i]
        d1x, d1y, d1z = px - rpx, py - rpy, pz - rpz
        d2x = vx - (rvx - k1x * d1x)
        d2y = vy - (rvy - k1y * d1y)
        d2z = vz - (rvz - k1z * d1z)
        p1x = rax + k1x * (rvx - vx)
        p1y = ray + k1y * (rvy - vy)
        p1z = raz + k1z * (rvz - vz)
        # ϑ1 (FTDO estimate)
        s1, s2 = g[24, i], g[25, i]
        e0, e1, e2 = vx - s[0, i], vy - s[1, i], vz - s[2, i]
        t10 = g[12, i] * _sig(e0, s1) + g[15, i] * s[3, i]
        t11 = g[13, i] * _sig(e1, s1) + g[16, i] * s[4, i]
        t12 = g[14, i] * _sig(e2, s1) + g[17, i] * s[5, i]
        mux = p1x - t10 - d1x - k2x * d2x
        muy = p1y - t11 - d1y - k2y * d2y
        muz = p1z - t12 - d1z - k2z * d2z
        # eq. (34) with its guards
        m, gg, tilt, minv = g[30, i], g[31, i], g[28, i], g[29, i]
        limited = False
        az = muz + gg
        if az < minv:
            az = minv
            limited = True
        norm = math.sqrt(mux * mux + muy * muy + az * az)
        sa = (mux * sps0 - muy * cps0) / norm
        sa = 1.0 if sa > 1.0 else (-1.0 if sa < -1.0 else sa)
        phid_raw = math.asin(sa)
        thd_raw = math.atan2(mux * cps0 + muy * sps0, az)
        tz = m * norm
        if tilt > 0.0 and (abs(phid_raw) > tilt or abs(thd_raw) > tilt):
            phid_raw = max(-tilt, min(tilt, phid_raw))
            thd_raw = max(-tilt, min(tilt, thd_raw))
            tz = m * az / (math.cos(phid_raw) * math.cos(thd_raw))
            limited = True
        # command filter
        if init:
            s[12, i], s[13, i], s[14, i], s[15, i] = phid_raw, thd_raw, 0.0, 0.0
        wn, zeta = g[26, i], g[27, i]
        kf1 = 2.0 * zeta * wn
        kf0 = wn * wn
        phid, thd, dphid, dthd = s[12, i], s[13, i], s[14, i], s[15, i]
        ddphid = -kf1 * dphid - kf0 * (phid - phid_raw)
        ddthd = -kf1 * dthd - kf0 * (thd - thd_raw)
        sphi = math.sin(phi)
        cphi = math.cos(phi)
        sth = math.sin(th)
        cth = math.cos(th)
        tth = sth / cth
        a = sphi * q + cphi * r
        w0 = p + tth * a
        w1 = cphi * q - sphi * r
        w2 = a / cth
        d3x = phi - phid
        d3y = th - thd
        d3z = (psi - psid + math.pi) % (2.0 * math.pi) - math.pi
        d4x = w0 - (dphid - k3x * d3x)
        d4y = w1 - (dthd - k3y * d3y)
        d4z = w2 - (dpsid - k3z * d3z)
        # M⁻¹ C w (`minv_coriolis_trig`)
        jx, jy, jz = g[32, i], g[33, i], g[34, i]
        bp = w0 - sth * w2
        bq = cphi * w1 + sphi * cth * w2
        br = -sphi * w1 + cphi * cth * w2
        v0 = -cth * w1 * w2 + (jz - jy) * bq * br / jx
        v1 = -sphi * w0 * w1 + (cphi * cth * w0 - sphi * sth * w1) * w2 + (jx - jz) * br * bp / jy
        v2 = -cphi * w0 * w1 + (-sphi * cth * w0 - cphi * sth * w1) * w2 + (jy - jx) * bp * bq / jz
        am = sphi * v1 + cphi * v2
        mc0, mc1, mc2 = v0 + tth * am, cphi * v1 - sphi * v2, am / cth
        p2x = mc0 + ddphid - k3x * (w0 - dphid)
        p2y = mc1 + ddthd - k3y * (w1 - dthd)
        p2z = mc2 + ddpsid - k3z * (w2 - dpsid)
        # ϑ2
        f0, f1, f2 = w0 - s[6, i], w1 - s[7, i], w2 - s[8, i]
        t20 = g[18, i] * _sig(f0, s1) + g[21, i] * s[9, i]
        t21 = g[19, i] * _sig(f1, s1) + g[22, i] * s[10, i]
        t22 = g[20, i] * _sig(f2, s1) + g[23, i] * s[11, i]
        gx = p2x - d3x - t20 - k4x * d4x
        gy = p2y - d3y - t21 - k4y * d4y
        gz = p2z - d3z - t22 - k4z * d4z
        tphi = jx * (gx - sth * gz)
        ttheta = jy * (cphi * gy + sphi * cth * gz)
        tpsi = jz * (-sphi * gy + cphi * cth * gz)
        u = tz + tphi + ttheta + tpsi
        if u - u != 0.0:
            held[i] = True
            continue
        held[i] = False
        # mixer (`Mixer._rotors`, `_mix`)
        ka, kb, g1, g2, dd = g[35, i], g[36, i], g[37, i], g[38, i], g[39, i]
        lo, hi, dmax = g[40, i], g[41, i], g[42, i]
        mask = 0
        tmax = (ka + kb) * hi
        tmin = (ka + kb) * lo
        tzc = tz
        if tzc > tmax:
            tzc = tmax
            mask |= 1
        elif not tzc >= tmin:
            tzc = tmin
            mask |= 2
        D = ka * g2 + kb * g1
        ymin = max((D * lo - g2 * tzc) / kb, (g1 * tzc - D * hi) / ka)
        ymax = min((D * hi - g2 * tzc) / kb, (g1 * tzc - D * lo) / ka)
        yc = tpsi
        if yc > ymax:
            yc = ymax
            mask |= 16
        elif yc < ymin:
            yc = ymin
            mask |= 16
        o1 = (g2 * tzc + kb * yc) / D
        o2 = (g1 * tzc - ka * yc) / D
        o1 = lo if o1 < lo else (hi if o1 > hi else o1)
        o2 = lo if o2 < lo else (hi if o2 > hi else o2)
        dkb = dd * kb
        dcx = -tphi / (dkb * o2)
        dcy = ttheta / (dkb * o2)
        if dcx > dmax:
            dcx = dmax
            mask |= 4
        elif dcx < -dmax:
            dcx = -dmax
            mask |= 4
        if dcy > dmax:
            dcy = dmax
            mask |= 8
        elif dcy < -dmax:
            dcy = -dmax
            mask |= 8
        if g[43, i] != 0.0:
            n2 = dcx * dcx + dcy * dcy
            if n2 > dmax * dmax:
                kk = dmax / math.sqrt(n2)
                dcx *= kk
                dcy *= kk
                mask |= 12
        sx = math.sin(dcx)
        cx = math.cos(dcx)
        tz_a = ka * o1 + kb * cx * math.cos(dcy) * o2
        tx_a = -dkb * sx * o2
        ty_a = dkb * math.sin(dcy) * cx * o2
        tp_a = g1 * o1 - g2 * o2
        out[0, i], out[1, i], out[2, i], out[3, i] = math.sqrt(o1), math.sqrt(o2), dcx, dcy
        out[4, i], out[5, i], out[6, i], out[7, i] = tz_a, tx_a, ty_a, tp_a
        out[8, i], out[9, i], out[10, i] = t10, t11, t12
        out[11, i], out[12, i], out[13, i] = t20, t21, t22
        out[14, i] = float(mask)
        # commit: the observers with the achieved wrench, the filter
        sps, cps = math.sin(psi), math.cos(psi)
        kt = tz_a / m
        ft0 = kt * (cphi * sth * cps + sphi * sps)
        ft1 = kt * (cphi * sth * sps - sphi * cps)
        ft2 = kt * cphi * cth - gg
        ux = tx_a / jx
        uy = ty_a / jy
        uz = tp_a / jz
        au = sphi * uy + cphi * uz
        fr0 = ux + sth / cth * au - mc0
        fr1 = cphi * uy - sphi * uz - mc1
        fr2 = au / cth - mc2
        s[0, i] = s[0, i] + h * (ft0 + t10)
        s[1, i] = s[1, i] + h * (ft1 + t11)
        s[2, i] = s[2, i] + h * (ft2 + t12)
        if not ((mask & 3) != 0 or limited):
            s[3, i] = s[3, i] + h * _sig(e0, s2)
            s[4, i] = s[4, i] + h * _sig(e1, s2)
            s[5, i] = s[5, i] + h * _sig(e2, s2)
        s[6, i] = s[6, i] + h * (fr0 + t20)
        s[7, i] = s[7, i] + h * (fr1 + t21)
        s[8, i] = s[8, i] + h * (fr2 + t22)
        if not mask & 4:
            s[9, i] = s[9, i] + h * _sig(f0, s2)
        if not mask & 8:
            s[10, i] = s[10, i] + h * _sig(f1, s2)
        if not mask & 16:
            s[11, i] = s[11, i] + h * _sig(f2, s2)
        s[12, i] = phid + h * dphid
        s[13, i] = thd + h * dthd
        s[14, i] = dphid + h * ddphid
        s[15, i] = dthd + h * ddthd


if AVAILABLE:
    _sig = numba.njit(cache=True)(_sig)
    ftdo_tick = numba.njit(cache=True)(_tick)
else:  # pragma: no cover
    ftdo_tick = None
