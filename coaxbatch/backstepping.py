"""`autopilot.control.backstepping.BacksteppingController._control` / `_commit` for N worlds,
with a pluggable batched observer pair (FTDO: the paper; none; ESO; adaptive).

The same steps as the scalar module's docstring (docs/controller.md#one-control-tick), each
expression the scalar one on (N,) arrays; the guards of eq. (34) (`thrust_and_attitude`) and the
command filter are here too, as `np.where` on both branches.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from autopilot.control.backstepping import BacksteppingController
from autopilot.control.mixer import SAT_PITCH, SAT_ROLL, SAT_THRUST_LOWER, SAT_THRUST_UPPER, SAT_YAW

from .observers import batch_observer

F64 = NDArray[np.float64]
B = NDArray[np.bool_]
_SAT_THRUST = SAT_THRUST_UPPER | SAT_THRUST_LOWER


def _vec(vals: Sequence[Sequence[float]]) -> F64:
    return np.array(vals, dtype=np.float64).T.copy()


def _col(vals: Sequence[float]) -> F64:
    return np.array(vals, dtype=np.float64)


def thrust_and_attitude(mux: F64, muy: F64, muz: F64, psi_d: Any, mass: F64, g: F64, tilt_max: F64,
                        min_vert: F64) -> tuple[F64, F64, F64, B]:
    """Eq. (34) with its guards (`autopilot.control.attitude_map.thrust_and_attitude`) per world."""
    az = muz + g
    limited = az < min_vert
    az = np.where(limited, min_vert, az)
    sps = np.sin(psi_d)
    cps = np.cos(psi_d)
    norm = np.sqrt(mux * mux + muy * muy + az * az)
    s = np.clip((mux * sps - muy * cps) / norm, -1.0, 1.0)
    phi_d = np.arcsin(s)
    theta_d = np.arctan2(mux * cps + muy * sps, az)
    tz = mass * norm
    tl = (tilt_max > 0.0) & ((np.abs(phi_d) > tilt_max) | (np.abs(theta_d) > tilt_max))
    if tl.any():
        pc = np.maximum(-tilt_max, np.minimum(tilt_max, phi_d))
        tc = np.maximum(-tilt_max, np.minimum(tilt_max, theta_d))
        phi_d = np.where(tl, pc, phi_d)
        theta_d = np.where(tl, tc, theta_d)
        tz = np.where(tl, mass * az / (np.cos(pc) * np.cos(tc)), tz)
        limited = limited | tl
    return tz, phi_d, theta_d, limited


class BatchBackstepping:
    """The control law of N `BacksteppingController`s (one class: ftdo, none, eso or adaptive)."""

    def __init__(self, ctls: Sequence[BacksteppingController]) -> None:
        n = len(ctls)
        af = [c.airframe for c in ctls]
        self.m = _col([a.mass for a in af])
        self.g = _col([a.g for a in af])
        self.jx = _col([a.J[0] for a in af])
        self.jy = _col([a.J[1] for a in af])
        self.jz = _col([a.J[2] for a in af])
        gs = [c.gains for c in ctls]
        self.K1, self.K2, self.K3, self.K4 = (_vec([g[k] for g in gs]) for k in ("K1", "K2", "K3", "K4"))  # type: ignore[misc]
        self.tilt_max = _col([float(g["tilt_max"]) for g in gs])
        self.min_vert = _col([float(g["min_vert_acc"]) for g in gs])
        self.wn = _col([c.filter.wn for c in ctls])
        self.zeta = _col([c.filter.zeta for c in ctls])
        self.obs_t = batch_observer([c.obs_t for c in ctls])
        self.obs_r = batch_observer([c.obs_r for c in ctls])
        z = np.zeros(n)
        self.fa0, self.fa1, self.fv0, self.fv1 = z.copy(), z.copy(), z.copy(), z.copy()  # filter x1, x2
        self._need_filter_init: Any = True
        self._s: tuple[Any, ...] = ()
        #: (T, φd, θd) arrays of N replacing eq. (34)'s output: the inner (attitude) loop flies a
        #: commanded thrust and attitude (the Gymnasium envs' ``attitude`` actions); None: eq. (34)
        self.attitude: tuple[F64, F64, F64] | None = None

    def reset(self, pos: F64, vel: F64, eta: F64, rates: F64) -> None:
        self.obs_t.reset(vel)  # υ̂(0) = υ(0)
        phi, th = eta[0], eta[1]
        sphi, cphi, cth = np.sin(phi), np.cos(phi), np.cos(th)
        tth = np.sin(th) / cth
        p, q, r = rates
        a = sphi * q + cphi * r
        self.obs_r.reset(np.array([p + tth * a, cphi * q - sphi * r, a / cth]))  # ŵ(0) = w(0)
        self._need_filter_init = True

    def control(self, dt: F64, pos: F64, vel: F64, eta: F64, rates: F64, ref: Any) -> tuple[F64, F64, F64, F64]:
        k1x, k1y, k1z = self.K1
        k2x, k2y, k2z = self.K2
        k3x, k3y, k3z = self.K3
        k4x, k4y, k4z = self.K4
        rpx, rpy, rpz = ref.pos
        rvx, rvy, rvz = ref.vel
        rax, ray, raz = ref.acc
        vx, vy, vz = vel
        px, py, pz = pos
        # Step 1: δ1 = ξ − ξd; step 2: δ2 = υ − ρ1, Ψ1 = ξ̈d + K1 (ξ̇d − υ)
        d1x, d1y, d1z = px - rpx, py - rpy, pz - rpz
        d2x = vx - (rvx - k1x * d1x)
        d2y = vy - (rvy - k1y * d1y)
        d2z = vz - (rvz - k1z * d1z)
        p1x = rax + k1x * (rvx - vx)
        p1y = ray + k1y * (rvy - vy)
        p1z = raz + k1z * (rvz - vz)
        th1 = self.obs_t.estimate(vel)  # ϑ1
        # μξ = Ψ1 − ϑ1 − δ1 − K2 δ2
        mux = p1x - th1[0] - d1x - k2x * d2x
        muy = p1y - th1[1] - d1y - k2y * d2y
        muz = p1z - th1[2] - d1z - k2z * d2z
        psid = ref.yaw
        tz, phid_raw, thd_raw, limited = thrust_and_attitude(
            mux, muy, muz, psid, self.m, self.g, self.tilt_max, self.min_vert)
        if self.attitude is not None:
            tz, phid_raw, thd_raw = self.attitude
        # Step 3: the command filter (x1 = ηd, x2 = η̇d, ẋ2 = η̈d)
        init = self._need_filter_init  # True (every world) or a mask of restarted worlds
        if init is True:
            self.fa0, self.fa1 = phid_raw, thd_raw
            self.fv0, self.fv1 = np.zeros_like(phid_raw), np.zeros_like(thd_raw)
        elif init is not False:
            self.fa0, self.fa1 = np.where(init, phid_raw, self.fa0), np.where(init, thd_raw, self.fa1)
            self.fv0, self.fv1 = np.where(init, 0.0, self.fv0), np.where(init, 0.0, self.fv1)
        self._need_filter_init = False
        kf1 = 2.0 * self.zeta * self.wn
        kf0 = self.wn * self.wn
        ddphid = -kf1 * self.fv0 - kf0 * (self.fa0 - phid_raw)
        ddthd = -kf1 * self.fv1 - kf0 * (self.fa1 - thd_raw)
        phid, thd, dphid, dthd = self.fa0, self.fa1, self.fv0, self.fv1
        # w = Ψ⁻¹(η) Ω_b
        phi, th, psi = eta
        sphi = np.sin(phi)
        cphi = np.cos(phi)
        sth = np.sin(th)
        cth = np.cos(th)
        tth = sth / cth
        p, q, r = rates
        a = sphi * q + cphi * r
        w0 = p + tth * a
        w1 = cphi * q - sphi * r
        w2 = a / cth
        # δ3 = η − ηd (yaw wrapped), δ4 = w − ρ3
        d3x = phi - phid
        d3y = th - thd
        d3z = (psi - psid + math.pi) % (2.0 * math.pi) - math.pi
        dpsid = ref.yaw_rate
        d4x = w0 - (dphid - k3x * d3x)
        d4y = w1 - (dthd - k3y * d3y)
        d4z = w2 - (dpsid - k3z * d3z)
        # Ψ2 = M⁻¹ C w + ρ̇3 (`kinematics.minv_coriolis_trig`)
        mcw = self._minv_coriolis(sphi, cphi, sth, cth, w0, w1, w2)
        p2x = mcw[0] + ddphid - k3x * (w0 - dphid)
        p2y = mcw[1] + ddthd - k3y * (w1 - dthd)
        p2z = mcw[2] + ref.yaw_acc - k3z * (w2 - dpsid)
        th2 = self.obs_r.estimate(np.array([w0, w1, w2]))  # ϑ2
        # Γ̄a = Ψ2 − δ3 − ϑ2 − K4 δ4 (53); Γa = J Ψ(η) Γ̄a
        gx = p2x - d3x - th2[0] - k4x * d4x
        gy = p2y - d3y - th2[1] - k4y * d4y
        gz = p2z - d3z - th2[2] - k4z * d4z
        tphi = self.jx * (gx - sth * gz)
        ttheta = self.jy * (cphi * gy + sphi * cth * gz)
        tpsi = self.jz * (-sphi * gy + cphi * cth * gz)
        self._s = (np.array([d2x, d2y, d2z]), np.array([d4x, d4y, d4z]), mcw, sphi, cphi, sth, cth,
                   np.sin(psi), np.cos(psi), ddphid, ddthd, limited)
        self.theta1, self.theta2 = th1, th2
        return tz, tphi, ttheta, tpsi

    def _minv_coriolis(self, sphi: F64, cphi: F64, sth: F64, cth: F64, dphi: F64, dth: F64,
                       dpsi: F64) -> tuple[F64, F64, F64]:
        p = dphi - sth * dpsi
        q = cphi * dth + sphi * cth * dpsi
        r = -sphi * dth + cphi * cth * dpsi
        jx, jy, jz = self.jx, self.jy, self.jz
        v0 = -cth * dth * dpsi + (jz - jy) * q * r / jx
        v1 = -sphi * dphi * dth + (cphi * cth * dphi - sphi * sth * dth) * dpsi + (jx - jz) * r * p / jy
        v2 = -cphi * dphi * dth + (-sphi * cth * dphi - cphi * sth * dth) * dpsi + (jy - jx) * p * q / jz
        tth = sth / cth
        a = sphi * v1 + cphi * v2
        return (v0 + tth * a, cphi * v1 - sphi * v2, a / cth)

    def commit(self, dt: F64, tz_a: F64, tx_a: F64, ty_a: F64, tp_a: F64, mask: Any) -> None:
        d2, d4, mcw, sphi, cphi, sth, cth, sps, cps, ddphid, ddthd, limited = self._s
        k = tz_a / self.m
        ft = np.array([k * (cphi * sth * cps + sphi * sps), k * (cphi * sth * sps - sphi * cps),
                       k * cphi * cth - self.g])
        ux = tx_a / self.jx
        uy = ty_a / self.jy
        uz = tp_a / self.jz
        a = sphi * uy + cphi * uz
        fr = np.array([ux + sth / cth * a - mcw[0], cphi * uy - sphi * uz - mcw[1], a / cth - mcw[2]])
        ft_freeze = ((mask & _SAT_THRUST) != 0) | limited
        self.obs_t.integrate(dt, ft, d2, np.broadcast_to(ft_freeze, ft.shape))
        self.obs_r.integrate(dt, fr, d4, np.array([(mask & SAT_ROLL) != 0, (mask & SAT_PITCH) != 0,
                                                   (mask & SAT_YAW) != 0]))
        # CommandFilter2.advance
        self.fa0 = self.fa0 + dt * self.fv0
        self.fa1 = self.fa1 + dt * self.fv1
        self.fv0 = self.fv0 + dt * ddphid
        self.fv1 = self.fv1 + dt * ddthd

    def states(self) -> list[Any]:
        return [self.obs_t.states(), self.obs_r.states(), (self.fa0, self.fa1, self.fv0, self.fv1)]

    def restore(self, old: list[Any], hold: B) -> None:
        self.obs_t.restore(old[0], hold)
        self.obs_r.restore(old[1], hold)
        self.fa0, self.fa1, self.fv0, self.fv1 = (np.where(hold, o, c) for o, c in zip(
            old[2], (self.fa0, self.fa1, self.fv0, self.fv1), strict=True))
