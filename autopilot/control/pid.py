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
from .types import AttitudeTarget, Reference, Vec3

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


def _filtered_rate(d: float, kf: float, x: float, x_prev: float, dt: float, have_prev: bool) -> float:
    """One first-order-filtered difference: d + kf ((x − x_prev)/dt − d) (held without a previous
    sample)."""
    return d + kf * ((x - x_prev) / dt - d) if have_prev else d


def _velocity_axis(ref_p: float, ref_v: float, ref_a: float, p: float, v: float, kp: float,
                   kv: float, kd: float, vmax: float, iv: float, d: float, e_prev: float, kf: float,
                   dt: float, have_prev: bool) -> tuple[float, float, float]:
    """(e_v, ė_v filtered, a_sp) of one axis of the position → velocity loops."""
    vsp = ref_v + _clamp(kp * (ref_p - p), vmax)  # v_sp
    e = vsp - v
    de = _filtered_rate(d, kf, e, e_prev, dt, have_prev)
    return e, de, ref_a + kv * e + iv + kd * de  # a_sp


def _rate_axis(osp: float, rate: float, kr: float, ki_term: float, krd: float, d: float,
               rate_prev: float, kf: float, dt: float, have_prev: bool) -> tuple[float, float, float]:
    """(e_Ω, Ω̇ filtered, α) of one axis of the rate loop (D on the measurement)."""
    er = osp - rate
    dom = _filtered_rate(d, kf, rate, rate_prev, dt, have_prev)
    return er, dom, kr * er + ki_term - krd * dom


_ZERO3: Vec3 = (0.0, 0.0, 0.0)
_ATT_TILT_LIMIT = 1.2  # [rad] |φd|, |θd| of an attitude target (backstepping.py's)


class PidController(Controller):
    """Why the per-axis functions and the scalar state: compiled, a tuple indexed by a loop
    variable is boxed at every access and lists of floats box every element, which made this tick
    1.9× faster than pure Python against the paper's controller's 10× (docs/benchmarks.md)."""

    name: ClassVar[str] = "pid"
    schema: ClassVar[tuple[GainField, ...]] = PID_GAINS
    attitude_capable: ClassVar[bool] = True  # the attitude → rate loops (`_control_attitude`)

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
            self._reset_states()

    def _reset_states(self) -> None:
        self._iv: Vec3 = _ZERO3  # Ki,vel ∫e_v
        self._ir: Vec3 = _ZERO3  # Ki,rate ∫e_Ω
        self._have_prev = False  # a previous tick's e_v and Ω_b (for the D terms)
        self._ev_prev: Vec3 = _ZERO3
        self._om_prev: Vec3 = _ZERO3
        self._dv: Vec3 = _ZERO3  # ė_v, filtered
        self._dom: Vec3 = _ZERO3  # Ω̇_b, filtered
        # this tick's values, kept from _control for _commit
        self._ev: Vec3 = _ZERO3
        self._er: Vec3 = _ZERO3
        self._dv_new: Vec3 = _ZERO3
        self._dom_new: Vec3 = _ZERO3
        self._limited = False
        self._etad: Vec3 = _ZERO3
        self._rates: Vec3 = _ZERO3
        self._mu: Vec3 = _ZERO3
        self._d1: Vec3 = _ZERO3

    def _reset(self, t: float, pos: Vec3, vel: Vec3, eta: Vec3, rates: Vec3) -> None:
        self._reset_states()

    def _control(self, dt: float, pos: Vec3, vel: Vec3, eta: Vec3, rates: Vec3,
                 ref: Reference) -> tuple[float, float, float, float]:
        a = self.airframe
        kp, kv, kd = self._pos_p, self._vel_p, self._vel_d
        vmax = self._vel_max
        # low-pass factor of the D filters
        kf = dt / (self._tau_d + dt) if dt > 0.0 else 0.0
        have = self._have_prev and dt > 0.0
        rp, rv, ra = ref.pos, ref.vel, ref.acc
        iv, dv, evp = self._iv, self._dv, self._ev_prev
        ex, dx, ax = _velocity_axis(rp[0], rv[0], ra[0], pos[0], vel[0], kp[0], kv[0], kd[0], vmax,
                                    iv[0], dv[0], evp[0], kf, dt, have)
        ey, dy, ay = _velocity_axis(rp[1], rv[1], ra[1], pos[1], vel[1], kp[1], kv[1], kd[1], vmax,
                                    iv[1], dv[1], evp[1], kf, dt, have)
        ez, dz, az = _velocity_axis(rp[2], rv[2], ra[2], pos[2], vel[2], kp[2], kv[2], kd[2], vmax,
                                    iv[2], dv[2], evp[2], kf, dt, have)
        tz, phid, thd, limited = thrust_and_attitude(ax, ay, az, ref.yaw, a.mass, a.g,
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
        osp0 = wsp0 - sth * wsp2
        osp1 = cphi * wsp1 + sphi * cth * wsp2
        osp2 = -sphi * wsp1 + cphi * cth * wsp2
        tphi, ttheta, tpsi = self._rate_loop(osp0, osp1, osp2, rates, kf, dt, have)
        self._ev, self._dv_new = (ex, ey, ez), (dx, dy, dz)
        self._limited = limited
        self._etad = (phid, thd, ref.yaw)
        self._rates = rates
        self._mu = (ax, ay, az)
        self._d1 = (pos[0] - rp[0], pos[1] - rp[1], pos[2] - rp[2])
        return tz, tphi, ttheta, tpsi

    def _rate_loop(self, osp0: float, osp1: float, osp2: float, rates: Vec3, kf: float,
                   dt: float, have: bool) -> tuple[float, float, float]:
        """α = rate PID of Ω_sp − Ω_b, then Γa = J α + Ω × JΩ (both paths share it)."""
        a = self.airframe
        kr, krd = self._rate_p, self._rate_d
        ir, dom, omp = self._ir, self._dom, self._om_prev
        p, q, r = rates
        erx, dpx, al0 = _rate_axis(osp0, p, kr[0], ir[0], krd[0], dom[0], omp[0], kf, dt, have)
        ery, dpy, al1 = _rate_axis(osp1, q, kr[1], ir[1], krd[1], dom[1], omp[1], kf, dt, have)
        erz, dpz, al2 = _rate_axis(osp2, r, kr[2], ir[2], krd[2], dom[2], omp[2], kf, dt, have)
        jx, jy, jz = a.J
        self._er, self._dom_new = (erx, ery, erz), (dpx, dpy, dpz)
        # Γa = J α + Ω × JΩ
        return (jx * al0 + (jz - jy) * q * r, jy * al1 + (jx - jz) * r * p,
                jz * al2 + (jy - jx) * p * q)

    def _control_attitude(self, dt: float, pos: Vec3, vel: Vec3, eta: Vec3, rates: Vec3,
                          target: AttitudeTarget) -> tuple[float, float, float, float]:
        """The attitude and rate loops alone: ηd from the target (w_sp = Kp,att (ηd − η)) or,
        body rates alone, Ω_sp = Ω_d; Tz as given. The velocity loop's states stay as they were
        (its integrators frozen), so a return to the position path continues from them."""
        kf = dt / (self._tau_d + dt) if dt > 0.0 else 0.0
        have = self._have_prev and dt > 0.0
        phi, th, psi = eta
        if target.use_attitude:
            phid, thd, psid = target.euler
            lim = _ATT_TILT_LIMIT  # as the backstepping's attitude path (not the position loop's tilt_max)
            phid = max(-lim, min(lim, phid))
            thd = max(-lim, min(lim, thd))
            ka = self._att_p
            wsp0 = ka[0] * (phid - phi)
            wsp1 = ka[1] * (thd - th)
            wsp2 = ka[2] * ((psid - psi + math.pi) % (2.0 * math.pi) - math.pi)
            sphi, cphi = math.sin(phi), math.cos(phi)
            sth, cth = math.sin(th), math.cos(th)
            osp0 = wsp0 - sth * wsp2  # Ω_sp = Ψ(η) w_sp
            osp1 = cphi * wsp1 + sphi * cth * wsp2
            osp2 = -sphi * wsp1 + cphi * cth * wsp2
        else:
            phid, thd, psid = eta
            osp0, osp1, osp2 = target.rates
        tphi, ttheta, tpsi = self._rate_loop(osp0, osp1, osp2, rates, kf, dt, have)
        self._ev, self._dv_new = self._ev_prev, self._dv  # the velocity loop as it was
        self._limited = True  # (freezes its integrators in _commit)
        self._etad = (phid, thd, psid)
        self._rates = rates
        self._mu = _ZERO3
        self._d1 = _ZERO3
        return target.thrust, tphi, ttheta, tpsi

    def _commit(self, dt: float, tz_a: float, tx_a: float, ty_a: float, tp_a: float,
                mask: int) -> None:
        ev, er = self._ev, self._er
        freeze_v = bool(mask & (SAT_THRUST_UPPER | SAT_THRUST_LOWER)) or self._limited
        iv, ki, vmax = self._iv, self._vel_i, self._vel_imax
        if not freeze_v:
            iv = (_clamp(iv[0] + dt * ki[0] * ev[0], vmax), _clamp(iv[1] + dt * ki[1] * ev[1], vmax),
                  _clamp(iv[2] + dt * ki[2] * ev[2], vmax))
        ir, kr, rmax = self._ir, self._rate_i, self._rate_imax
        ir = (ir[0] if mask & SAT_ROLL else _clamp(ir[0] + dt * kr[0] * er[0], rmax),
              ir[1] if mask & SAT_PITCH else _clamp(ir[1] + dt * kr[1] * er[1], rmax),
              ir[2] if mask & SAT_YAW else _clamp(ir[2] + dt * kr[2] * er[2], rmax))
        self._iv, self._ir = iv, ir
        self._have_prev = True
        self._ev_prev = ev
        self._om_prev = self._rates
        self._dv = self._dv_new
        self._dom = self._dom_new
        it = self.internals
        it.delta1 = self._d1
        it.delta2 = (-ev[0], -ev[1], -ev[2])
        it.delta3 = (0.0, 0.0, 0.0)
        it.delta4 = (-er[0], -er[1], -er[2])
        it.theta1 = iv  # the velocity-loop integral term
        it.theta2 = ir  # the rate-loop integral term
        it.eta_d = self._etad
        it.eta_d_raw = self._etad
        it.mu = self._mu
