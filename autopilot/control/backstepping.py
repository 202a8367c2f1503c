"""Hierarchical backstepping of the paper with a pluggable disturbance observer.

See docs/controller.md#one-control-tick.

Per tick, internal frame NWU/FLU:
  1. δ1 = ξ − ξd, ρ1 = ξ̇d − K1 δ1, δ2 = υ − ρ1, Ψ1 = ρ̇1 = ξ̈d + K1(ξ̇d − υ)   [FIX sign of Ψ1]
  2. ϑ1 from the translational observer; μξ = Ψ1 − ϑ1 − δ1 − K2 δ2;
     Tz, φd, θd from eq. (34) (atan2 form, guards)
  3. command filter → ηd, η̇d, η̈d (ψd, ψ̇d, ψ̈d from the reference)
  4. w = Ψ^{-1}(η) Ω_b; δ3 = η − ηd (yaw wrapped), ρ3 = η̇d − K3 δ3, δ4 = w − ρ3,
     ρ̇3 = η̈d − K3(w − η̇d), Ψ2 = M^{-1}C w + ρ̇3   [FIX: Ψ2 includes ρ̇3]
  5. ϑ2 from the rotational observer; Γ̄a = Ψ2 − δ3 − ϑ2 − K4 δ4 (53); Γa = M Γ̄a = JΨΓ̄a
  6. mixer (base class) → achieved Tz, Γa
  7. observers and filter advance by explicit Euler with the tick dt, fed with the ACHIEVED
     thrust and torque; the observer integral of a saturated axis is frozen (thrust limit or
     tilt-limit guard → all translational axes; roll/pitch/yaw flag → that rotational axis).

The observer is chosen by the subclass: FTDO (`ftdo`, the paper), none (`none`, case a),
linear ESO (`eso`), adaptive (`adaptive`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import ClassVar, Final

from .attitude_map import thrust_and_attitude
from .base import COMMON_GAINS, Controller
from .command_filter import CommandFilter2
from .gains import GainField, GainValue, scalar, vec3
from .kinematics import euler_rates, minv_coriolis_trig
from .mixer import SAT_PITCH, SAT_ROLL, SAT_THRUST_LOWER, SAT_THRUST_UPPER, SAT_YAW
from .observers import DisturbanceObserver, NullObserver
from .types import AttitudeTarget, Reference, Vec3

# Final: compiled, these are constants in the code instead of module-dictionary lookups (not
# for tuples: this mypyc leaves a Final tuple unset at run time; tuple literals are used instead)
_PI: Final = math.pi
_TWO_PI: Final = 2.0 * math.pi
_SAT_THRUST: Final = SAT_THRUST_UPPER | SAT_THRUST_LOWER
_SAT_TILT_YAW: Final = SAT_ROLL | SAT_PITCH | SAT_YAW
#: acro (body rates alone): the integrated ηd is kept within this of η per axis [rad], so a
#: saturated axis does not wind the attitude error up
_RATE_LEASH: Final = 0.35
#: |φd|, |θd| of an attitude target, and of acro's integrated ηd, are held within this [rad]
#: (69°: θ away from det Ψ = cθ = 0, and no flips, φ and θ being Euler angles)
_ATT_TILT_LIMIT: Final = 1.2

BACKSTEPPING_GAINS: tuple[GainField, ...] = COMMON_GAINS + (
    GainField("K1", 3, 0.0, 1e3, "position error gain K1", lo_open=True),
    GainField("K2", 3, 0.0, 1e3, "velocity error gain K2", lo_open=True),
    GainField("K3", 3, 0.0, 1e3, "attitude error gain K3", lo_open=True),
    GainField("K4", 3, 0.0, 1e3, "Euler-rate error gain K4", lo_open=True),
    GainField("filter_wn", 1, 0.0, 1e3, "command filter ωn [rad/s]", lo_open=True),
    GainField("filter_zeta", 1, 0.0, 10.0, "command filter ζ", lo_open=True),
)


class BacksteppingController(Controller):
    """Backstepping without disturbance estimation (ϑ1 = ϑ2 = 0): the paper's case a."""

    name: ClassVar[str] = "none"
    schema: ClassVar[tuple[GainField, ...]] = BACKSTEPPING_GAINS
    attitude_capable: ClassVar[bool] = True

    def _make_observers(
            self, g: Mapping[str, GainValue]) -> tuple[DisturbanceObserver, DisturbanceObserver]:
        return NullObserver(), NullObserver()

    def _update_observer_gains(self, g: Mapping[str, GainValue]) -> None:
        pass

    def _apply_gains(self, new: Mapping[str, GainValue],
                     old: Mapping[str, GainValue] | None) -> None:
        a = self.airframe
        self._m = a.mass
        self._g = a.g
        self._J = a.J
        self._K1 = vec3(new, "K1")
        self._K2 = vec3(new, "K2")
        self._K3 = vec3(new, "K3")
        self._K4 = vec3(new, "K4")
        if old is None:
            self.obs_t, self.obs_r = self._make_observers(new)
            self.filter = CommandFilter2(scalar(new, "filter_wn"), scalar(new, "filter_zeta"))
            # the attitude path's ψd filter (channel 0; channel 1 unused), same ωn, ζ
            self.yaw_filter = CommandFilter2(scalar(new, "filter_wn"), scalar(new, "filter_zeta"))
            self._att_s: tuple[bool, Vec3, Vec3] = (False, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        else:
            self._update_observer_gains(new)
            for f in (self.filter, self.yaw_filter):
                f.wn = scalar(new, "filter_wn")
                f.zeta = scalar(new, "filter_zeta")

    def _reset(self, t: float, pos: Vec3, vel: Vec3, eta: Vec3, rates: Vec3) -> None:
        from .kinematics import euler_rates

        self.obs_t.reset(vel)  # υ̂(0) = υ(0) ⇔ δ̂2(0) = δ2(0); I1(0) = 0
        self.obs_r.reset(euler_rates(eta, rates))  # ŵ(0) = w(0) ⇔ δ̂4(0) = δ4(0)
        self._need_filter_init = True  # filter starts at the first raw ηd (in _control)
        self.yaw_filter.reset(eta[2], 0.0)
        self._att_s = (False, eta, (0.0, 0.0, 0.0))

    def _control(self, dt: float, pos: Vec3, vel: Vec3, eta: Vec3, rates: Vec3,
                 ref: Reference) -> tuple[float, float, float, float]:
        # gains and reference components unpacked once (same operations, fewer lookups)
        k1x, k1y, k1z = self._K1
        k2x, k2y, k2z = self._K2
        rpx, rpy, rpz = ref.pos
        rvx, rvy, rvz = ref.vel
        rax, ray, raz = ref.acc
        vx, vy, vz = vel
        # Step 1: δ1 = ξ − ξd,  ρ1 = ξ̇d − K1 δ1
        px, py, pz = pos
        d1x = px - rpx
        d1y = py - rpy
        d1z = pz - rpz
        # Step 2: δ2 = υ − ρ1,  Ψ1 = ξ̈d + K1 (ξ̇d − υ)  [FIX]
        d2x = vx - (rvx - k1x * d1x)
        d2y = vy - (rvy - k1y * d1y)
        d2z = vz - (rvz - k1z * d1z)
        p1x = rax + k1x * (rvx - vx)
        p1y = ray + k1y * (rvy - vy)
        p1z = raz + k1z * (rvz - vz)
        th1 = self.obs_t.estimate(vel)  # ϑ1
        # μξ = Ψ1 − ϑ1 − δ1 − K2 δ2  (30)–(31)
        mux = p1x - th1[0] - d1x - k2x * d2x
        muy = p1y - th1[1] - d1y - k2y * d2y
        muz = p1z - th1[2] - d1z - k2z * d2z
        psid = ref.yaw
        tz, phid_raw, thd_raw, limited = thrust_and_attitude(
            mux, muy, muz, psid, self._m, self._g, self._tilt_max, self._min_vert)
        # Step 3: ηd, η̇d, η̈d from the command filter (ψ from the reference)
        filt = self.filter
        if self._need_filter_init:
            filt.reset(phid_raw, thd_raw)  # x1(0) = raw ηd, x2(0) = 0
            self._need_filter_init = False
        phid, thd, dphid, dthd, ddphid, ddthd = filt.evaluate(phid_raw, thd_raw)
        tphi, ttheta, tpsi = self._inner(eta, rates, phid, thd, psid, dphid, dthd, ref.yaw_rate,
                                         ddphid, ddthd, ref.yaw_acc)
        # scratch for _commit, one tuple (one store here, one unpack there)
        self._s = (th1, (d1x, d1y, d1z), (d2x, d2y, d2z), (mux, muy, muz),
                   (phid_raw, thd_raw, psid), limited)
        return tz, tphi, ttheta, tpsi

    def _inner(self, eta: Vec3, rates: Vec3, phid: float, thd: float, psid: float, dphid: float,
               dthd: float, dpsid: float, ddphid: float, ddthd: float,
               ddpsid: float) -> tuple[float, float, float]:
        """Steps 4–5, the inner (attitude) loop: Γa for ηd, η̇d, η̈d, with ϑ2 (eq. (53)).

        Shared by the position path (ηd from eq. (34) and the command filter) and the attitude
        path (`_control_attitude`: ηd from an `AttitudeTarget`)."""
        k3x, k3y, k3z = self._K3
        k4x, k4y, k4z = self._K4
        # w = Ψ^{-1}(η) Ω_b
        phi, th, psi = eta
        # math.sin by its name (compiled: the C call; an alias would be a Python call)
        sphi = math.sin(phi)
        cphi = math.cos(phi)
        sth = math.sin(th)
        cth = math.cos(th)
        tth = sth / cth
        p, q, r = rates
        a = sphi * q + cphi * r
        w0 = p + tth * a
        w1 = cphi * q - sphi * r
        w2 = a / cth
        # δ3 = η − ηd,  ρ3 = η̇d − K3 δ3,  δ4 = w − ρ3
        d3x = phi - phid
        d3y = th - thd
        d3z = (psi - psid + _PI) % _TWO_PI - _PI  # yaw error wrapped to [−π, π)
        d4x = w0 - (dphid - k3x * d3x)
        d4y = w1 - (dthd - k3y * d3y)
        d4z = w2 - (dpsid - k3z * d3z)
        # Ψ2 = M^{-1} C w + ρ̇3,  ρ̇3 = η̈d − K3 (w − η̇d)  [FIX]
        w = (w0, w1, w2)
        mcw = minv_coriolis_trig(sphi, cphi, sth, cth, w0, w1, w2, self._J)  # M^{-1} C w
        p2x = mcw[0] + ddphid - k3x * (w0 - dphid)
        p2y = mcw[1] + ddthd - k3y * (w1 - dthd)
        p2z = mcw[2] + ddpsid - k3z * (w2 - dpsid)
        th2 = self.obs_r.estimate(w)  # ϑ2
        # Γ̄a = Ψ2 − δ3 − ϑ2 − K4 δ4  (53)
        gx = p2x - d3x - th2[0] - k4x * d4x
        gy = p2y - d3y - th2[1] - k4y * d4y
        gz = p2z - d3z - th2[2] - k4z * d4z
        # Γa = M Γ̄a = J Ψ(η) Γ̄a
        jx, jy, jz = self._J
        tphi = jx * (gx - sth * gz)
        ttheta = jy * (cphi * gy + sphi * cth * gz)
        tpsi = jz * (-sphi * gy + cphi * cth * gz)
        self._si = (th2, (d3x, d3y, d3z), (d4x, d4y, d4z), mcw, sphi, cphi, sth, cth,
                    math.sin(psi), math.cos(psi), ddphid, ddthd, (phid, thd, psid))
        return tphi, ttheta, tpsi

    def _control_attitude(self, dt: float, pos: Vec3, vel: Vec3, eta: Vec3, rates: Vec3,
                          target: AttitudeTarget) -> tuple[float, float, float, float]:
        """The attitude path: steps 1–2 skipped (Tz given), ηd from the target, then `_inner`.

        Attitude: raw (φd, θd) held to ±_ATT_TILT_LIMIT, through the command filter as eq. (34)'s
        are; ψd through `yaw_filter` (unwrapped next to its state), so η̇d, η̈d exist. Body
        rates alone (acro): ηd integrated from w_d = Ψ^{-1}(η) Ω_d, η̇d = w_d, η̈d = 0 (the
        integration and the leash in `_commit`). ϑ1 keeps estimating (with δ2 = 0), so a
        return to the position path starts with a current estimate."""
        th1 = self.obs_t.estimate(vel)  # ϑ1
        phi, th, psi = eta
        filt = self.filter
        yf = self.yaw_filter
        entering = not self._att_on
        if entering:  # from the position path (or a reset): ψd continues from the last one
            psi0 = self.internals.eta_d[2] if self._have_last_in else psi
            yf.reset(psi0, 0.0)
        if self._need_filter_init:  # after a reset: the filter starts at the attitude flown
            filt.reset(phi, th)
            self._need_filter_init = False
        limited = False
        if target.use_attitude:
            phr, thr, psr = target.euler
            # not tilt_max: that is the position loop's guard (PX4's MPC_TILT_MAX applies in its
            # position modes only); a mode that wants a tilt limit applies its own
            lim = _ATT_TILT_LIMIT
            if abs(phr) > lim or abs(thr) > lim:
                phr = max(-lim, min(lim, phr))
                thr = max(-lim, min(lim, thr))
                limited = True
            psr = yf.a0 + (psr - yf.a0 + _PI) % _TWO_PI - _PI  # unwrapped next to ψd
            phid, thd, dphid, dthd, ddphid, ddthd = filt.evaluate(phr, thr)
            psid, _, dpsid, _, ddpsid, _ = yf.evaluate(psr, 0.0)
            self._att_s = (False, (phr, thr, psr), (0.0, 0.0, 0.0))
        else:
            # acro: w_d = Ψ^{-1}(η) Ω_d; ηd starts at the filter's (the last flown) attitude
            wd = euler_rates(eta, target.rates)
            rate_before = self._att_s[0] and not entering
            ei = self._att_s[1] if rate_before else (filt.a0, filt.a1, yf.a0)
            phid, thd, psid = ei
            dphid, dthd, dpsid = wd
            ddphid = ddthd = ddpsid = 0.0
            self._att_s = (True, ei, wd)
        tphi, ttheta, tpsi = self._inner(eta, rates, phid, thd, psid, dphid, dthd, dpsid,
                                         ddphid, ddthd, ddpsid)
        self._s = (th1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), self._att_s[1],
                   limited)
        return target.thrust, tphi, ttheta, tpsi

    def _commit(self, dt: float, tz_a: float, tx_a: float, ty_a: float, tp_a: float,
                mask: int) -> None:
        th1, d1, d2, mu, eta_d_raw, limited = self._s
        th2, d3, d4, mcw, sphi, cphi, sth, cth, sps, cps, ddphid, ddthd, eta_d = self._si
        m = self._m
        # translational model with the achieved thrust: f = (Tz/m) R_η e3 − g e3
        k = tz_a / m
        ft = (k * (cphi * sth * cps + sphi * sps), k * (cphi * sth * sps - sphi * cps),
              k * cphi * cth - self._g)
        # rotational model with the achieved torque: f = M^{-1}Γa − M^{-1}Cw = Ψ^{-1}J^{-1}Γa − ·
        jx, jy, jz = self._J
        ux = tx_a / jx
        uy = ty_a / jy
        uz = tp_a / jz
        a = sphi * uy + cphi * uz
        fr = (ux + sth / cth * a - mcw[0], cphi * uy - sphi * uz - mcw[1], a / cth - mcw[2])
        # conditional integration: freeze the saturated axes (thrust limit or tilt guard → all
        # translational axes; roll/pitch/yaw flag → that rotational axis)
        ft_freeze = (mask & _SAT_THRUST) != 0 or limited
        # (freeze all axes or none; tuple literals: a module-level tuple is a lookup per use)
        self.obs_t.integrate(dt, ft, d2, (True, True, True) if ft_freeze else (False, False, False))
        self.obs_r.integrate(dt, fr, d4, (False, False, False) if not mask & _SAT_TILT_YAW else (
            (mask & SAT_ROLL) != 0, (mask & SAT_PITCH) != 0, (mask & SAT_YAW) != 0))
        if not self._att_on:
            self.filter.advance(dt, ddphid, ddthd)
        else:
            self._advance_attitude(dt, ddphid, ddthd, eta_d)
        it = self.internals
        it.delta1 = d1
        it.delta2 = d2
        it.delta3 = d3
        it.delta4 = d4
        it.theta1 = th1
        it.theta2 = th2
        it.eta_d = eta_d
        it.mu = mu
        it.eta_d_raw = eta_d_raw

    def _advance_attitude(self, dt: float, ddphid: float, ddthd: float, eta_d: Vec3) -> None:
        """The attitude path's filters over dt; acro: ηd += dt w_d, held within _RATE_LEASH of η
        (the measured η of this tick: `_si` has sin/cos only, so ηd − δ3)."""
        filt = self.filter
        yf = self.yaw_filter
        acro, ei, wd = self._att_s
        if not acro:
            filt.advance(dt, ddphid, ddthd)
            _, _, _, _, ddpsid, _ = yf.evaluate(ei[2], 0.0)
            yf.advance(dt, ddpsid, 0.0)
        else:
            d3 = self._si[1]
            eta = (eta_d[0] + d3[0], eta_d[1] + d3[1], eta_d[2] + d3[2])  # η = ηd + δ3
            n = [ei[0] + dt * wd[0], ei[1] + dt * wd[1], ei[2] + dt * wd[2]]
            for i in range(3):
                lo, hi = eta[i] - _RATE_LEASH, eta[i] + _RATE_LEASH
                n[i] = lo if n[i] < lo else (hi if n[i] > hi else n[i])
            # roll and pitch within the attitude limit (no flips: φ, θ are Euler angles here)
            n0 = max(-_ATT_TILT_LIMIT, min(_ATT_TILT_LIMIT, n[0]))
            n1 = max(-_ATT_TILT_LIMIT, min(_ATT_TILT_LIMIT, n[1]))
            filt.a0, filt.a1, filt.v0, filt.v1 = n0, n1, wd[0], wd[1]
            yf.a0, yf.v0 = n[2], wd[2]
            self._att_s = (True, (n0, n1, n[2]), wd)
        if yf.a0 > _PI or yf.a0 < -_PI:  # ψd's state kept in [−π, π) (the loop wraps δ3)
            yf.a0 = (yf.a0 + _PI) % _TWO_PI - _PI
