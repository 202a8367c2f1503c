"""The paper's Euler-angle form of eq. (4), kept as a TEST ORACLE for the quaternion plant.

    m υ̇ = R_η T − m g e3 + F_ext           (R_η T = Tz R_η e3 + R_η Σ Γa)
    M(η) ẇ = Γa − C(η, w) w + Γext,          M = J Ψ(η),  w = η̇

with the corrected Coriolis-like term (docs/controller.md#corrections-of-the-printed-paper,
item 1; the printed sign reverses the gyroscopic term):

    C(η, w) = J Ψ̇(η, w) + sk(Ψ(η) w) J Ψ(η)

numpy is fine here: this module is never on the hot path. Singular at θ = ±π/2 (det Ψ = cθ).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def rot(eta: np.ndarray) -> np.ndarray:
    """R(η) = R_ψ R_θ R_φ, body → inertial (docs/model.md#kinematic-matrices)."""
    phi, th, psi = eta
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(th), np.sin(th)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.array(
        [
            [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
            [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
            [-st, sf * ct, cf * ct],
        ]
    )


def psi_mat(eta: np.ndarray) -> np.ndarray:
    """Ψ(η): Ω_b = Ψ(η) η̇ (docs/model.md#kinematic-matrices)."""
    phi, th, _ = eta
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(th), np.sin(th)
    return np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])


def psi_dot(eta: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Ψ̇(η, η̇) (docs/model.md#kinematic-matrices)."""
    phi, th, _ = eta
    dphi, dth, _ = w
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(th), np.sin(th)
    return np.array(
        [
            [0.0, 0.0, -ct * dth],
            [0.0, -sf * dphi, cf * ct * dphi - sf * st * dth],
            [0.0, -cf * dphi, -sf * ct * dphi - cf * st * dth],
        ]
    )


def sk(b: np.ndarray) -> np.ndarray:
    """sk(β) a = β × a."""
    return np.array([[0.0, -b[2], b[1]], [b[2], 0.0, -b[0]], [-b[1], b[0], 0.0]])


def m_mat(J: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """M(η) = J Ψ(η)."""
    out: np.ndarray = J @ psi_mat(eta)
    return out


def c_mat(J: np.ndarray, eta: np.ndarray, w: np.ndarray) -> np.ndarray:
    """C(η, w) = J Ψ̇ + sk(Ψ w) J Ψ, corrected (docs/controller.md, correction 1)."""
    ps = psi_mat(eta)
    out: np.ndarray = J @ psi_dot(eta, w) + sk(ps @ w) @ J @ ps
    return out


def sigma_mat(d: float, sigma_sign: int = 1) -> np.ndarray:
    """Σ = sigma_sign · (1/d) sk(e3) (docs/model.md#rotor-force-and-torque-eqs-23)."""
    out: np.ndarray = sigma_sign * sk(np.array([0.0, 0.0, 1.0])) / d
    return out


def euler_rhs(
    mass: float,
    g: float,
    J: np.ndarray,
    wrench: Callable[[float], np.ndarray],
    f_ext: Callable[[float], np.ndarray] | None = None,
    g_ext: Callable[[float], np.ndarray] | None = None,
) -> Callable[[float, np.ndarray], np.ndarray]:
    """ẏ for y = (ξ, υ, η, w) ∈ R¹²; wrench(t) = (Tx, Ty, Tz, τφ, τθ, τψ) in body."""
    e3 = np.array([0.0, 0.0, 1.0])

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        eta, w = y[6:9], y[9:12]
        wr = wrench(t)
        fe = np.zeros(3) if f_ext is None else f_ext(t)
        ge = np.zeros(3) if g_ext is None else g_ext(t)
        acc = (rot(eta) @ wr[:3] + fe) / mass - g * e3
        wdot = np.linalg.solve(m_mat(J, eta), wr[3:] - c_mat(J, eta, w) @ w + ge)
        return np.concatenate([y[3:6], acc, w, wdot])

    return rhs
