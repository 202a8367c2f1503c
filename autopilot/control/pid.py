"""Baseline `pid`: cascaded position → velocity → attitude → rate PID, as PX4/ArduPilot fly.

    v_sp  = ξ̇d + Kp,pos (ξd − ξ)                      (|v_sp − ξ̇d| ≤ vel_max per axis)
    a_sp  = ξ̈d + Kp,vel e_v + Ki,vel ∫e_v + Kd,vel ė_v,   e_v = v_sp − υ
    Tz, φd, θd from eq. (34) with μξ = a_sp (same map as the paper's controller)
    w_sp  = ηd-rate feedforward (ψ̇d) + Kp,att (ηd − η)   (Euler rates; yaw error wrapped)
    Ω_sp  = Ψ(η) w_sp
    α     = Kp,rate e_Ω + Ki,rate ∫e_Ω − Kd,rate Ω̇_f,   e_Ω = Ω_sp − Ω_b  (D on measurement, low-passed)
    Γa    = J α + Ω_b × J Ω_b                            (nominal inertia: rate gains are in rad/s²)

Anti-windup: the velocity integrators freeze while the thrust saturates or the tilt guard
limits the attitude; each rate integrator freezes while its axis saturates; all integrators
are clamped. Explicit Euler with the tick dt; ė_v and Ω̇ are first-order-filtered differences.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import ClassVar

from .attitude_map import thrust_and_attitude
from .base import COMMON_GAINS, Controller
from .gains import GainField, GainValue
from .mixer import SAT_PITCH, SAT_ROLL, SAT_THRUST_LOWER, SAT_THRUST_UPPER, SAT_YAW
from .types import Reference, Vec3

PID_GAINS: tuple[GainField, ...] = COMMON_GAINS + (
    GainField("pos_p", 3, 0.0, 1e3, "position P [1/s]"),
    GainField("vel_max", 1, 0.0, 100.0, "limit on the velocity correction [m/s]", lo_open=True),
    GainField("vel_p", 3, 0.0, 1e3, "velocity P [1/s]"),
    GainField("vel_i", 3, 0.0, 1e3, "velocity I [1/s²]"),
    GainField("vel_d", 3, 0.0, 1e3, "velocity D [-]"),
    GainField("vel_i_max", 1, 0.0, 100.0, "clamp on the velocity integral term [m/s²]"),
    GainField("att_p", 3, 0.0, 1e3, "attitude P [1/s]"),
    GainField("rate_p", 3, 0.0, 1e4, "rate P [1/s]"),
    GainField("rate_i", 3, 0.0, 1e4, "rate I [1/s²]"),
    GainField("rate_d", 3, 0.0, 1e3, "rate D [-]"),
    GainField("rate_i_max", 1, 0.0, 1e4, "clamp on the rate integral term [rad/s²]"),
    GainField("d_lpf_tau", 1, 0.0, 1.0, "time constant of the D-term filters [s]",
              lo_open=True),
)


def _v3(g: Mapping[str, GainValue], key: str) -> Vec3:
    v = g[key]
    assert isinstance(v, tuple)
    return v


def _clamp(x: float, b: float) -> float:
    return b if x > b else (-b if x < -b else x)


class PidController(Controller):
    name: ClassVar[str] = "pid"
    schema: ClassVar[tuple[GainField, ...]] = PID_GAINS

    def _apply_gains(self, new: Mapping[str, GainValue],
                     old: Mapping[str, GainValue] | None) -> None:
        self._pos_p = _v3(new, "pos_p")
        self._vel_max = float(new["vel_max"])  # type: ignore[arg-type]
        self._vel_p = _v3(new, "vel_p")
        self._vel_d = _v3(new, "vel_d")
        self._vel_imax = float(new["vel_i_max"])  # type: ignore[arg-type]
        self._att_p = _v3(new, "att_p")
        self._rate_p = _v3(new, "rate_p")
        self._rate_d = _v3(new, "rate_d")
        self._rate_imax = float(new["rate_i_max"])  # type: ignore[arg-type]
        self._tau_d = float(new["d_lpf_tau"])  # type: ignore[arg-type]
        # the integral states hold Ki·∫e (the term itself), so an I-gain change is bumpless
        self._vel_i = _v3(new, "vel_i")
        self._rate_i = _v3(new, "rate_i")
        if old is None:
            self._iv = [0.0, 0.0, 0.0]
            self._ir = [0.0, 0.0, 0.0]
            self._ev_prev: list[float] | None = None
            self._om_prev: Vec3 | None = None
            self._dv = [0.0, 0.0, 0.0]
            self._dom = [0.0, 0.0, 0.0]

    def _reset(self, t: float, pos: Vec3, vel: Vec3, eta: Vec3, rates: Vec3) -> None:
        self._iv = [0.0, 0.0, 0.0]
        self._ir = [0.0, 0.0, 0.0]
        self._ev_prev = None
        self._om_prev = None
        self._dv = [0.0, 0.0, 0.0]
        self._dom = [0.0, 0.0, 0.0]

    def _control(self, dt: float, pos: Vec3, vel: Vec3, eta: Vec3, rates: Vec3,
                 ref: Reference) -> tuple[float, float, float, float]:
        a = self.airframe
        kp, kv, kd = self._pos_p, self._vel_p, self._vel_d
        vmax = self._vel_max
        ev = [0.0, 0.0, 0.0]
        acc = [0.0, 0.0, 0.0]
        dv = [0.0, 0.0, 0.0]
        # low-pass factor of the D filters
        kf = dt / (self._tau_d + dt) if dt > 0.0 else 0.0
        for i in range(3):
            vsp = ref.vel[i] + _clamp(kp[i] * (ref.pos[i] - pos[i]), vmax)  # v_sp
            e = vsp - vel[i]
            ev[i] = e
            if self._ev_prev is not None and dt > 0.0:
                dv[i] = self._dv[i] + kf * ((e - self._ev_prev[i]) / dt - self._dv[i])
            else:
                dv[i] = self._dv[i]
            acc[i] = ref.acc[i] + kv[i] * e + self._iv[i] + kd[i] * dv[i]  # a_sp
        tz, phid, thd, limited = thrust_and_attitude(acc[0], acc[1], acc[2], ref.yaw, a.mass, a.g,
                                                     self._tilt_max, self._min_vert)
        phi, th, psi = eta
        ka = self._att_p
        eyaw = (ref.yaw - psi + math.pi) % (2.0 * math.pi) - math.pi
        wsp0 = ka[0] * (phid - phi)
        wsp1 = ka[1] * (thd - th)
        wsp2 = ref.yaw_rate + ka[2] * eyaw
        sphi, cphi = math.sin(phi), math.cos(phi)
        sth, cth = math.sin(th), math.cos(th)
        # Ω_sp = Ψ(η) w_sp
        osp = (wsp0 - sth * wsp2, cphi * wsp1 + sphi * cth * wsp2, -sphi * wsp1 + cphi * cth * wsp2)
        kr, krd = self._rate_p, self._rate_d
        er = [0.0, 0.0, 0.0]
        dom = [0.0, 0.0, 0.0]
        alpha = [0.0, 0.0, 0.0]
        for i in range(3):
            er[i] = osp[i] - rates[i]
            if self._om_prev is not None and dt > 0.0:
                dom[i] = self._dom[i] + kf * ((rates[i] - self._om_prev[i]) / dt - self._dom[i])
            else:
                dom[i] = self._dom[i]
            alpha[i] = kr[i] * er[i] + self._ir[i] - krd[i] * dom[i]
        jx, jy, jz = a.J
        p, q, r = rates
        # Γa = J α + Ω × JΩ
        tphi = jx * alpha[0] + (jz - jy) * q * r
        ttheta = jy * alpha[1] + (jx - jz) * r * p
        tpsi = jz * alpha[2] + (jy - jx) * p * q
        self._s = (ev, dv, er, dom, limited, (phid, thd, ref.yaw), rates, (acc[0], acc[1], acc[2]),
                   (pos[0] - ref.pos[0], pos[1] - ref.pos[1], pos[2] - ref.pos[2]))
        return tz, tphi, ttheta, tpsi

    def _commit(self, dt: float, tz_a: float, tx_a: float, ty_a: float, tp_a: float,
                mask: int) -> None:
        ev, dv, er, dom, limited, etad, rates, mu, d1 = self._s
        freeze_v = bool(mask & (SAT_THRUST_UPPER | SAT_THRUST_LOWER)) or limited
        fr = (bool(mask & SAT_ROLL), bool(mask & SAT_PITCH), bool(mask & SAT_YAW))
        for i in range(3):
            if not freeze_v:
                self._iv[i] = _clamp(self._iv[i] + dt * self._vel_i[i] * ev[i], self._vel_imax)
            if not fr[i]:
                self._ir[i] = _clamp(self._ir[i] + dt * self._rate_i[i] * er[i], self._rate_imax)
        self._ev_prev = ev
        self._om_prev = rates
        self._dv = dv
        self._dom = dom
        it = self.internals
        it.delta1 = d1
        it.delta2 = (-ev[0], -ev[1], -ev[2])
        it.delta3 = (0.0, 0.0, 0.0)
        it.delta4 = (-er[0], -er[1], -er[2])
        it.theta1 = (self._iv[0], self._iv[1], self._iv[2])  # the velocity-loop integral term
        it.theta2 = (self._ir[0], self._ir[1], self._ir[2])  # the rate-loop integral term
        it.eta_d = etad
        it.eta_d_raw = etad
        it.mu = mu
