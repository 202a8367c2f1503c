"""The plant step of `BatchPlant` as one compiled loop over the worlds (numba), optional.

Why: numpy pays its per-call cost for each of the ≈ 700 array operations of a physics step, so
a batch of 1 024 is bound by that cost, not by the arithmetic (docs/batch.md#figures). This
loop runs the scalar core's expressions (`Actuators.advance`, `Rotor.wrench`,
`Battery.step`, `RigidBody.rk4`) per world, compiled by numba without fast-math (no
reassociation, no fused multiply-add: IEEE operations in the written order), so it is the same
arithmetic as the scalar and the numpy forms; tests/unit/test_batch_equality.py checks it
against the scalar core as it does the numpy form. The disturbance accumulator is still
evaluated by `BatchDisturbances` (numpy) and handed in.

`AVAILABLE` is False when numba is not installed (`pip install 'coaxpilot[batch]'`); the numpy
form is then the only one.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .body_kernel import _deriv_t, numba
from .contact_kernel import ACTIVE, ASLEEP, GON, ZCLEAR
from .contact_kernel import contact_world as _contact_world

AVAILABLE = numba is not None


def _servo(d0: float, dc: float, s: float, e_s: float, tau: float, rmax: float) -> float:
    """`actuators._servo_at`."""
    e0 = dc - d0
    band = rmax * tau
    if -band <= e0 <= band:
        return dc - e0 * e_s
    sgn = 1.0 if e0 > 0.0 else -1.0
    t_sw = (abs(e0) - band) / rmax
    if s <= t_sw:
        return d0 + sgn * rmax * s
    return dc - sgn * band * math.exp(-(s - t_sw) / tau)


def _step(x: Any, act: Any, par: Any, bat: Any, fext: Any, text: Any, air: Any, gn: Any,
          has_air: bool, has_gn: bool, term: Any, h: float, wr_end: Any, t_end: float, pb: Any,
          npt: Any, gp: Any, pa: Any, pf: Any, cf: Any, ci: Any) -> None:
    """One physics step of every world, in place.

    act (17, N): rows 0–3 Ω1, Ω2, δcx, δcy now; 4–7 the held commands; 8–11 the mid-step
    values; 12–15 e^{−h/2τm}, e^{−h/τm}, e^{−h/2τs}, e^{−h/τs}; 16 the servo τ.
    par (17, N): m, g, Jx, Jy, Jz, κα, κβ, d, γ1, γ2, Σ sign, servo rate, c_drag, and the
    battery's capacity [A·s], OCV(0), dOCV, 1/η. bat (8, N): P_av, R_int, charge, consumed mAh,
    Wh, P, V, I. wr_end (6, N): the wrench at the step end, kept for the next step's start.
    t_end: the time at the step end (a crash's time). pb … ci: the ground contact's arrays
    (`contact_kernel`); a world with its ground on that is asleep, in contact or within reach of
    the ground takes `contact_kernel.contact_world` (`Simulator._advance`'s branches) instead of
    the plain RK4 below. A non-finite state terminates the world (frozen on its last state).
    """
    n = x.shape[1]
    sv = np.empty(13)
    wa0, wah, wa1 = np.empty(6), np.empty(6), np.empty(6)
    fea, tea, aira, gna, bp = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(5)
    for i in range(n):
        if term[i]:
            continue
        # actuators (`Actuators.advance`)
        c1, c2 = act[4, i], act[5, i]
        emh, em1, esh, es1, tau = act[12, i], act[13, i], act[14, i], act[15, i], act[16, i]
        hw1 = c1 + (act[0, i] - c1) * emh
        hw2 = c2 + (act[1, i] - c2) * emh
        w1 = c1 + (act[0, i] - c1) * em1
        w2 = c2 + (act[1, i] - c2) * em1
        rmax = par[11, i]
        dx0, dy0, cx, cy = act[2, i], act[3, i], act[6, i], act[7, i]
        hdx = _servo(dx0, cx, 0.5 * h, esh, tau, rmax)
        hdy = _servo(dy0, cy, 0.5 * h, esh, tau, rmax)
        dx = _servo(dx0, cx, h, es1, tau, rmax)
        dy = _servo(dy0, cy, h, es1, tau, rmax)
        act[0, i], act[1, i], act[2, i], act[3, i] = w1, w2, dx, dy
        act[8, i], act[9, i], act[10, i], act[11, i] = hw1, hw2, hdx, hdy
        # rotor wrench at mid-step and end (`Rotor.wrench`)
        ka, kb, d, ga1, ga2, sg = par[5, i], par[6, i], par[7, i], par[8, i], par[9, i], par[10, i]
        w2s = hw2 * hw2
        sx, cxx, sy, cyy = math.sin(hdx), math.cos(hdx), math.sin(hdy), math.cos(hdy)
        ly_ = kb * sy * cxx * w2s
        lx_ = kb * sx * w2s
        h0, h1, h2_, h3, h4, h5 = (-sg * ly_, -sg * lx_, ka * hw1 * hw1 + kb * cxx * cyy * w2s,
                                   -d * lx_, d * ly_, ga1 * hw1 * hw1 - ga2 * w2s)
        w2s = w2 * w2
        sx, cxx, sy, cyy = math.sin(dx), math.cos(dx), math.sin(dy), math.cos(dy)
        ly_ = kb * sy * cxx * w2s
        lx_ = kb * sx * w2s
        e0, e1, e2, e3, e4, e5 = (-sg * ly_, -sg * lx_, ka * w1 * w1 + kb * cxx * cyy * w2s,
                                  -d * lx_, d * ly_, ga1 * w1 * w1 - ga2 * w2s)
        s0, s1, s2, s3, s4, s5 = wr_end[0, i], wr_end[1, i], wr_end[2, i], wr_end[3, i], wr_end[4, i], wr_end[5, i]
        wr_end[0, i], wr_end[1, i], wr_end[2, i], wr_end[3, i], wr_end[4, i], wr_end[5, i] = e0, e1, e2, e3, e4, e5
        # battery (`Battery.step` with the mid-step Ω)
        a1, a2 = abs(hw1), abs(hw2)
        pw = (ga1 * a1 * a1 * a1 + ga2 * a2 * a2 * a2) * par[16, i] + bat[0, i]
        ocv = par[14, i] + par[15, i] * bat[2, i]
        disc = ocv * ocv - 4.0 * pw * bat[1, i]
        v = 0.5 * (ocv + math.sqrt(disc)) if disc > 0.0 else 0.5 * ocv
        cur = pw / v if v > 0.0 else 0.0
        bat[5, i], bat[6, i], bat[7, i] = pw, v, cur
        if bat[2, i] > 0.0:
            bat[3, i] += cur * h / 3.6
            bat[4, i] += pw * h / 3600.0
            c = bat[2, i] - cur * h / par[13, i]
            bat[2, i] = c if c > 0.0 else 0.0
        m, g, jx, jy, jz, cd = par[0, i], par[1, i], par[2, i], par[3, i], par[4, i], par[12, i]
        vz0 = x[5, i]
        if gp[GON, i] != 0.0 and (ci[ACTIVE, i] != 0 or ci[ASLEEP, i] != 0  # ground on: in contact, asleep
                                  or not x[2, i] - gp[ZCLEAR, i] > 2.0 * h * (vz0 if vz0 > 0.0 else -vz0)):  # or near
            for j in range(13):
                sv[j] = x[j, i]
            wa0[0], wa0[1], wa0[2], wa0[3], wa0[4], wa0[5] = s0, s1, s2, s3, s4, s5
            wah[0], wah[1], wah[2], wah[3], wah[4], wah[5] = h0, h1, h2_, h3, h4, h5
            wa1[0], wa1[1], wa1[2], wa1[3], wa1[4], wa1[5] = e0, e1, e2, e3, e4, e5
            for j in range(3):
                fea[j], tea[j], aira[j], gna[j] = fext[j, i], text[j, i], air[j, i], gn[j, i]
            bp[0], bp[1], bp[2], bp[3], bp[4] = m, g, jx, jy, jz
            _contact_world(i, sv, h, wa0, wah, wa1, fea, tea, aira, bp, cd if has_air else 0.0, has_gn,
                           gna, t_end, pb, npt, gp, pa, pf, cf, ci)
            ok = True
            for j in range(13):
                if not math.isfinite(sv[j]):
                    ok = False
            if not ok:
                term[i] = True
                continue
            for j in range(13):
                x[j, i] = sv[j]
            continue
        # rigid body (`RigidBody.rk4`)
        fe0, fe1, fe2 = fext[0, i], fext[1, i], fext[2, i]
        te0, te1, te2 = text[0, i], text[1, i], text[2, i]
        ar0, ar1, ar2 = air[0, i], air[1, i], air[2, i]
        gg1, gg2, gg3 = gn[0, i], gn[1, i], gn[2, i]
        px, py, pz, vx, vy, vz = x[0, i], x[1, i], x[2, i], x[3, i], x[4, i], x[5, i]
        qw, qx, qy, qz, p, q, r = x[6, i], x[7, i], x[8, i], x[9, i], x[10, i], x[11, i], x[12, i]
        hh = 0.5 * h
        k1 = _deriv_t(vx, vy, vz, qw, qx, qy, qz, p, q, r, s0, s1, s2, s3, s4, s5, m, g, jx, jy, jz,
               fe0, fe1, fe2, te0, te1, te2, ar0, ar1, ar2, cd, has_air, has_gn, gg1, gg2, gg3)
        vx2, vy2, vz2 = vx + hh * k1[0], vy + hh * k1[1], vz + hh * k1[2]
        k2 = _deriv_t(vx2, vy2, vz2, qw + hh * k1[3], qx + hh * k1[4], qy + hh * k1[5], qz + hh * k1[6],
               p + hh * k1[7], q + hh * k1[8], r + hh * k1[9], h0, h1, h2_, h3, h4, h5, m, g, jx, jy,
               jz, fe0, fe1, fe2, te0, te1, te2, ar0, ar1, ar2, cd, has_air, has_gn, gg1, gg2, gg3)
        vx3, vy3, vz3 = vx + hh * k2[0], vy + hh * k2[1], vz + hh * k2[2]
        k3 = _deriv_t(vx3, vy3, vz3, qw + hh * k2[3], qx + hh * k2[4], qy + hh * k2[5], qz + hh * k2[6],
               p + hh * k2[7], q + hh * k2[8], r + hh * k2[9], h0, h1, h2_, h3, h4, h5, m, g, jx, jy,
               jz, fe0, fe1, fe2, te0, te1, te2, ar0, ar1, ar2, cd, has_air, has_gn, gg1, gg2, gg3)
        vx4, vy4, vz4 = vx + h * k3[0], vy + h * k3[1], vz + h * k3[2]
        k4 = _deriv_t(vx4, vy4, vz4, qw + h * k3[3], qx + h * k3[4], qy + h * k3[5], qz + h * k3[6],
               p + h * k3[7], q + h * k3[8], r + h * k3[9], e0, e1, e2, e3, e4, e5, m, g, jx, jy,
               jz, fe0, fe1, fe2, te0, te1, te2, ar0, ar1, ar2, cd, has_air, has_gn, gg1, gg2, gg3)
        h6 = h / 6.0
        nw = qw + h6 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3])
        nx = qx + h6 * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4])
        ny = qy + h6 * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5])
        nz = qz + h6 * (k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6])
        inv = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        new = (
            px + h6 * (vx + 2.0 * (vx2 + vx3) + vx4),
            py + h6 * (vy + 2.0 * (vy2 + vy3) + vy4),
            pz + h6 * (vz + 2.0 * (vz2 + vz3) + vz4),
            vx + h6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
            vy + h6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
            vz + h6 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]),
            nw * inv, nx * inv, ny * inv, nz * inv,
            p + h6 * (k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7]),
            q + h6 * (k1[8] + 2.0 * (k2[8] + k3[8]) + k4[8]),
            r + h6 * (k1[9] + 2.0 * (k2[9] + k3[9]) + k4[9]),
        )
        ok = True
        for j in range(13):
            if not math.isfinite(new[j]):
                ok = False
        if not ok:
            term[i] = True
            continue
        for j in range(13):
            x[j, i] = new[j]


if AVAILABLE:
    _servo = numba.njit(cache=True)(_servo)
    step_worlds = numba.njit(cache=True)(_step)
else:  # pragma: no cover
    step_worlds = None
