"""`autopilot.control.pid.PidController` (cascaded position → velocity → attitude → rate PID)
for N worlds: the same per-axis expressions on (N,) arrays, the clamps as `np.where`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from autopilot.control.mixer import SAT_PITCH, SAT_ROLL, SAT_THRUST_LOWER, SAT_THRUST_UPPER, SAT_YAW
from autopilot.control.pid import PidController

from .backstepping import thrust_and_attitude

F64 = NDArray[np.float64]
B = NDArray[np.bool_]


def _vec(vals: Sequence[Any]) -> F64:
    return np.array(vals, dtype=np.float64).T.copy()


def _col(vals: Sequence[float]) -> F64:
    return np.array(vals, dtype=np.float64)


def _clamp(x: F64, b: F64) -> F64:
    """`pid._clamp`: b if x > b else (−b if x < −b else x)."""
    return np.where(x > b, b, np.where(x < -b, -b, x))


class BatchPid:
    """The control law of N `PidController`s."""

    def __init__(self, ctls: Sequence[PidController]) -> None:
        gs = [c.gains for c in ctls]
        af = [c.airframe for c in ctls]
        self.m = _col([a.mass for a in af])
        self.g = _col([a.g for a in af])
        self.jx = _col([a.J[0] for a in af])
        self.jy = _col([a.J[1] for a in af])
        self.jz = _col([a.J[2] for a in af])
        self.tilt_max = _col([float(g["tilt_max"]) for g in gs])
        self.min_vert = _col([float(g["min_vert_acc"]) for g in gs])
        self.pos_p, self.vel_p, self.vel_d, self.vel_i, self.att_p, self.rate_p, self.rate_d, self.rate_i = (
            _vec([g[k] for g in gs]) for k in ("pos_p", "vel_p", "vel_d", "vel_i", "att_p", "rate_p",
                                               "rate_d", "rate_i"))
        self.vel_max = _col([float(g["vel_max"]) for g in gs])  # type: ignore[arg-type]
        self.vel_imax = _col([float(g["vel_i_max"]) for g in gs])  # type: ignore[arg-type]
        self.rate_imax = _col([float(g["rate_i_max"]) for g in gs])  # type: ignore[arg-type]
        self.tau_d = _col([float(g["d_lpf_tau"]) for g in gs])  # type: ignore[arg-type]
        self.n = len(ctls)
        self.reset(None, None, None, None)

    def reset(self, pos: Any, vel: Any, eta: Any, rates: Any) -> None:
        z = np.zeros((3, self.n))
        self.iv, self.ir = z.copy(), z.copy()  # Ki,vel ∫e_v, Ki,rate ∫e_Ω
        self.have_prev = False
        self.ev_prev, self.om_prev = z.copy(), z.copy()
        self.dv, self.dom = z.copy(), z.copy()
        self._s: tuple[Any, ...] = ()

    def control(self, dt: F64, pos: F64, vel: F64, eta: F64, rates: F64, ref: Any) -> tuple[F64, F64, F64, F64]:
        # low-pass factor of the D filters (dt is common in value to every world here)
        kf = np.where(dt > 0.0, dt / (self.tau_d + dt), 0.0)
        have = self.have_prev and bool((dt > 0.0).all())
        kp, kv, kd, vmax = self.pos_p, self.vel_p, self.vel_d, self.vel_max
        ev, de, acc = [], [], []
        for i in range(3):
            vsp = ref.vel[i] + _clamp(kp[i] * (ref.pos[i] - pos[i]), vmax)  # v_sp
            e = vsp - vel[i]
            d = self.dv[i] + kf * ((e - self.ev_prev[i]) / dt - self.dv[i]) if have else self.dv[i]
            ev.append(e)
            de.append(d)
            acc.append(ref.acc[i] + kv[i] * e + self.iv[i] + kd[i] * d)  # a_sp
        tz, phid, thd, limited = thrust_and_attitude(acc[0], acc[1], acc[2], ref.yaw, self.m, self.g,
                                                     self.tilt_max, self.min_vert)
        phi, th, psi = eta
        ka = self.att_p
        eyaw = (ref.yaw - psi + math.pi) % (2.0 * math.pi) - math.pi
        wsp0 = ka[0] * (phid - phi)
        wsp1 = ka[1] * (thd - th)
        wsp2 = ref.yaw_rate + ka[2] * eyaw
        sphi, cphi = np.sin(phi), np.cos(phi)
        sth, cth = np.sin(th), np.cos(th)
        # Ω_sp = Ψ(η) w_sp
        osp = (wsp0 - sth * wsp2, cphi * wsp1 + sphi * cth * wsp2, -sphi * wsp1 + cphi * cth * wsp2)
        er, dom, al = [], [], []
        for i in range(3):
            e = osp[i] - rates[i]
            d = self.dom[i] + kf * ((rates[i] - self.om_prev[i]) / dt - self.dom[i]) if have else self.dom[i]
            er.append(e)
            dom.append(d)
            al.append(self.rate_p[i] * e + self.ir[i] - self.rate_d[i] * d)
        p, q, r = rates
        jx, jy, jz = self.jx, self.jy, self.jz
        # Γa = J α + Ω × JΩ
        tphi = jx * al[0] + (jz - jy) * q * r
        ttheta = jy * al[1] + (jx - jz) * r * p
        tpsi = jz * al[2] + (jy - jx) * p * q
        self._s = (np.array(ev), np.array(de), np.array(er), np.array(dom), limited, np.array(rates))
        self.theta1, self.theta2 = self.iv, self.ir
        return tz, tphi, ttheta, tpsi

    def commit(self, dt: F64, tz_a: F64, tx_a: F64, ty_a: F64, tp_a: F64, mask: Any) -> None:
        ev, de, er, dom, limited, rates = self._s
        freeze_v = ((mask & (SAT_THRUST_UPPER | SAT_THRUST_LOWER)) != 0) | limited
        iv = self.iv
        ivn = _clamp(iv + dt * self.vel_i * ev, self.vel_imax)
        self.iv = np.where(freeze_v, iv, ivn)
        ir = self.ir
        irn = _clamp(ir + dt * self.rate_i * er, self.rate_imax)
        frz = np.array([(mask & SAT_ROLL) != 0, (mask & SAT_PITCH) != 0, (mask & SAT_YAW) != 0])
        self.ir = np.where(frz, ir, irn)
        self.have_prev = True
        self.ev_prev = ev
        self.om_prev = rates
        self.dv = de
        self.dom = dom

    def states(self) -> list[Any]:
        return [self.iv, self.ir, self.ev_prev, self.om_prev, self.dv, self.dom]

    def restore(self, old: list[Any], hold: B) -> None:
        self.iv, self.ir, self.ev_prev, self.om_prev, self.dv, self.dom = (
            np.where(hold, o, c) for o, c in zip(old, self.states(), strict=True))
