"""Rotor force and torque in the body frame, exact trigonometric eqs. (2)–(3), and hover trim.

Rotor 1 = upper (no swashplate), rotor 2 = lower (swashplate δcx, δcy), d = CoG→lower hub.

Σ sign (docs/model.md#rotor-force-and-torque-eqs-23): the paper's T = (0, 0, Tz) + Σ Γa with
Σ = (1/d) sk(e3) gives the lateral force (Tx, Ty) = (−τθ/d, τφ/d), exactly eqs. (2)–(3) for any
angle. In a z-up frame that is the lever arm of a hub BELOW the CoG; a hub above the CoG gives
Σ = −(1/d) sk(e3). `sigma_sign` (vehicle file, `rotor.sigma_sign`) multiplies the lateral force
only: +1 = the paper (default), −1 = hub-above physics. The torques are the same for both signs.
"""

from __future__ import annotations

import math

from vehicle_sim.vehicle import RotorParams, VehicleConfig

Wrench = tuple[float, float, float, float, float, float]


class Rotor:
    """The rotor coefficients of one vehicle as plain floats, and the wrench of eqs. (2)–(3).

    Why a class: the simulator evaluates the wrench twice per physics step; reading floats it
    owns is cheaper than six attribute reads of the (uncompiled) `RotorParams` per call.
    """

    __slots__ = ("kappa_alpha", "kappa_beta", "d", "gamma1", "gamma2", "sigma_sign")

    def __init__(self, rp: RotorParams) -> None:
        self.kappa_alpha: float = rp.kappa_alpha  # κα
        self.kappa_beta: float = rp.kappa_beta  # κβ
        self.d: float = rp.d
        self.gamma1: float = rp.gamma1  # γ1
        self.gamma2: float = rp.gamma2  # γ2
        self.sigma_sign: float = float(rp.sigma_sign)  # ±1 (x·±1.0 is exact: same as the int)

    def wrench(self, w1: float, w2: float, dcx: float, dcy: float) -> Wrench:
        """(Tx, Ty, Tz, τφ, τθ, τψ) in body FLU from the ACTUAL Ω1, Ω2, δcx, δcy (eqs. 2–3)."""
        kb = self.kappa_beta
        w2s = w2 * w2
        sx = math.sin(dcx)
        cx = math.cos(dcx)
        sy = math.sin(dcy)
        cy = math.cos(dcy)
        lat_y = kb * sy * cx * w2s  # κβ sin δcy cos δcx Ω2²
        lat_x = kb * sx * w2s  # κβ sin δcx Ω2²
        sg = self.sigma_sign
        return (
            -sg * lat_y,  # Tx = −κβ sin δcy cos δcx Ω2²   (= ΣΓa)x = −τθ/d
            -sg * lat_x,  # Ty = −κβ sin δcx Ω2²           (= ΣΓa)y = τφ/d
            self.kappa_alpha * w1 * w1 + kb * cx * cy * w2s,  # Tz = κα Ω1² + κβ cos δcx cos δcy Ω2²
            -self.d * lat_x,  # τφ = −d κβ sin δcx Ω2²
            self.d * lat_y,  # τθ = d κβ sin δcy cos δcx Ω2²
            self.gamma1 * w1 * w1 - self.gamma2 * w2s,  # τψ = γ1 Ω1² − γ2 Ω2²
        )


def rotor_wrench(rp: RotorParams, w1: float, w2: float, dcx: float, dcy: float) -> Wrench:
    """(Tx, Ty, Tz, τφ, τθ, τψ) in body FLU from the ACTUAL Ω1, Ω2, δcx, δcy (eqs. 2–3)."""
    return Rotor(rp).wrench(w1, w2, dcx, dcy)


def hover_speeds(vc: VehicleConfig, thrust: float | None = None) -> tuple[float, float]:
    """Ω1, Ω2 with δ = 0 giving Tz = thrust (default m g) and yaw balance γ1Ω1² = γ2Ω2²."""
    rp = vc.rotor
    tz = vc.body.mass * vc.body.g if thrust is None else thrust
    # From Remark 1 with τψ = 0: D = κα γ2 + κβ γ1, Ω1² = γ2 Tz / D, Ω2² = γ1 Tz / D.
    d = rp.kappa_alpha * rp.gamma2 + rp.kappa_beta * rp.gamma1
    return math.sqrt(rp.gamma2 * tz / d), math.sqrt(rp.gamma1 * tz / d)

