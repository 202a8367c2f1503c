"""Disturbance observers on a 3-axis first-order channel ẋ = f + ϑ (velocity form).

Every observer here estimates the lumped disturbance ϑ of a channel whose known part f is
supplied each tick (computed with the ACHIEVED actuator values). The translational channel has
x = υ, f = (Tz/m) R_η e3 − g e3; the rotational channel has x = w = η̇, f = M^{-1}(Γa − C w).
This "velocity form" equals the paper's error form (δ̂2 = υ̂ − ρ1, δ̂4 = ŵ − ρ3; see
docs/controller.md#the-two-ftdos) when ρ1, ρ3 are differentiable, and it stays calm when a
set-point jumps.

Interface (the base class `DisturbanceObserver`), one tick: `estimate(x)` → ϑ (uses the state
only), then `integrate(dt, f, err, freeze)` advances the state by explicit Euler with the tick dt; `err` is
the backstepping error (δ2 or δ4) that the adaptive law needs; `freeze[i]` stops the integral of
axis i (conditional-integration anti-windup while that axis is saturated).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import ClassVar

Vec3 = tuple[float, float, float]
Freeze = tuple[bool, bool, bool]
NO_FREEZE: Freeze = (False, False, False)
ZERO3: Vec3 = (0.0, 0.0, 0.0)


def sig(x: float, s: float) -> float:
    """sig^s(x) = |x|^s sign(x); sig^0 = sign with sign(0) = 0 (docs/controller.md)."""
    # math.pow: float ** float is typed Any (it may be complex); here the base is > 0
    if x > 0.0:
        return math.pow(x, s)
    if x < 0.0:
        return -math.pow(-x, s)
    return 0.0


class DisturbanceObserver:
    """What the backstepping controllers call on their two observers; ϑ ≡ 0 by default.

    A base class rather than a Protocol: compiled, the controller's calls then go straight to
    the observer's compiled method with unboxed tuples (a call through a Protocol is a Python
    call that boxes every argument and result).
    """

    name: ClassVar[str] = "base"

    def __init__(self) -> None:
        self.theta: Vec3 = ZERO3  # ϑ, the last estimate

    def reset(self, x: Vec3) -> None:
        """x̂(0) = x(0), integrals zero."""

    def estimate(self, x: Vec3) -> Vec3:
        """ϑ at the measured channel state x (the state is not advanced)."""
        return self.theta

    def integrate(self, dt: float, f: Vec3, err: Vec3, freeze: Freeze = NO_FREEZE) -> None:
        """Advance the state by dt (explicit Euler) with the known part f of the channel."""


class NullObserver(DisturbanceObserver):
    """ϑ ≡ 0: backstepping without disturbance estimation (the paper's case a)."""

    name: ClassVar[str] = "none"

    def estimate(self, x: Vec3) -> Vec3:
        return (0.0, 0.0, 0.0)  # a literal: compiled, no module lookup per tick


class FTDO(DisturbanceObserver):
    """Finite-time disturbance observer, eqs. (12)–(17) / (44)–(50), componentwise.

        x̃ = x − x̂
        ϑ  = λa ∘ sig^{σ1}(x̃) + λb ∘ I,     İ = sig^{σ2}(x̃),   σ2 = 2σ1 − 1
        x̂̇ = f + ϑ

    so x̃̇ = d − ϑ: with z1 = x̃, z2 = d − λb I this is ż1 = −λa sig^{σ1}(z1) + z2,
    ż2 = −λb sig^{σ2}(z1) + ḋ. σ1 = ½ is the super-twisting algorithm (exact in finite time);
    σ1 ∈ (½, 1) converges to a neighbourhood when ḋ ≠ 0. Init x̂(0) = x(0), I(0) = 0 (ϑ(0) = 0).
    """

    name: ClassVar[str] = "ftdo"

    def __init__(self, lam_a: Sequence[float], lam_b: Sequence[float], sigma1: float) -> None:
        super().__init__()
        self.set_gains(lam_a, lam_b, sigma1)
        self.xh: Vec3 = ZERO3
        self.I: Vec3 = ZERO3
        self._e: Vec3 = ZERO3

    def set_gains(self, lam_a: Sequence[float], lam_b: Sequence[float], sigma1: float) -> None:
        """Change gains keeping ϑ continuous: λb I is preserved by rescaling I."""
        old = getattr(self, "_lb", None)
        if old is not None:
            i0, i1, i2 = (i * o / n for i, o, n in zip(self.I, old, lam_b, strict=True))
            self.I = (i0, i1, i2)
        self._la = (float(lam_a[0]), float(lam_a[1]), float(lam_a[2]))
        self._lb = (float(lam_b[0]), float(lam_b[1]), float(lam_b[2]))
        self.sigma1 = float(sigma1)
        self.sigma2 = 2.0 * self.sigma1 - 1.0  # σ2 = 2σ1 − 1

    def reset(self, x: Vec3) -> None:
        self.xh = (x[0], x[1], x[2])
        self.I = ZERO3
        self._e = ZERO3
        self.theta = ZERO3

    def estimate(self, x: Vec3) -> Vec3:
        s1 = self.sigma1
        la = self._la
        lb = self._lb
        xh = self.xh
        I = self.I
        e0 = x[0] - xh[0]  # x̃ = x − x̂
        e1 = x[1] - xh[1]
        e2 = x[2] - xh[2]
        self._e = (e0, e1, e2)
        # sig^{σ1}(x̃) componentwise, `sig` inlined (hot path): |x̃|^σ1 sign(x̃), sig(0) = 0.
        # math.pow, not **: the same libm pow for a base > 0, but float ** float is typed Any
        # (it may be complex), so compiled it would box both operands and the result; and
        # spelt math.pow, not an alias, which the compiler would call as a Python object
        g0 = math.pow(e0, s1) if e0 > 0.0 else (-math.pow(-e0, s1) if e0 < 0.0 else 0.0)
        g1 = math.pow(e1, s1) if e1 > 0.0 else (-math.pow(-e1, s1) if e1 < 0.0 else 0.0)
        g2 = math.pow(e2, s1) if e2 > 0.0 else (-math.pow(-e2, s1) if e2 < 0.0 else 0.0)
        # ϑ = λa sig^{σ1}(x̃) + λb I
        th = (la[0] * g0 + lb[0] * I[0],
              la[1] * g1 + lb[1] * I[1],
              la[2] * g2 + lb[2] * I[2])
        self.theta = th
        return th

    def integrate(self, dt: float, f: Vec3, err: Vec3, freeze: Freeze = NO_FREEZE) -> None:
        xh = self.xh
        th = self.theta
        self.xh = (xh[0] + dt * (f[0] + th[0]),  # x̂̇ = f + ϑ
                   xh[1] + dt * (f[1] + th[1]),
                   xh[2] + dt * (f[2] + th[2]))
        s2 = self.sigma2
        e0, e1, e2 = self._e
        I = self.I
        # İ = sig^{σ2}(x̃), `sig` inlined as in `estimate`
        self.I = (I[0] if freeze[0] else I[0] + dt * (
                      math.pow(e0, s2) if e0 > 0.0 else (-math.pow(-e0, s2) if e0 < 0.0 else 0.0)),
                  I[1] if freeze[1] else I[1] + dt * (
                      math.pow(e1, s2) if e1 > 0.0 else (-math.pow(-e1, s2) if e1 < 0.0 else 0.0)),
                  I[2] if freeze[2] else I[2] + dt * (
                      math.pow(e2, s2) if e2 > 0.0 else (-math.pow(-e2, s2) if e2 < 0.0 else 0.0)))


class LinearESO(DisturbanceObserver):
    """Linear extended-state observer (bandwidth form, as in ref. [1] / Gao 2003).

        x̃ = x − x̂,   x̂̇ = f + ẑ + β1 x̃,   ẑ̇ = β2 x̃,   β1 = 2ω0, β2 = ω0²
    so the estimation error has the double pole −ω0 per axis; ϑ = ẑ. Init x̂(0) = x(0), ẑ(0) = 0.
    """

    name: ClassVar[str] = "eso"

    def __init__(self, omega0: Sequence[float]) -> None:
        super().__init__()
        self.set_gains(omega0)
        self.xh: Vec3 = ZERO3
        self._e: Vec3 = ZERO3

    def set_gains(self, omega0: Sequence[float]) -> None:
        w0, w1, w2 = float(omega0[0]), float(omega0[1]), float(omega0[2])
        self._b1: Vec3 = (2.0 * w0, 2.0 * w1, 2.0 * w2)  # β1 = 2ω0 (three floats: unboxed)
        self._b2: Vec3 = (w0 * w0, w1 * w1, w2 * w2)  # β2 = ω0²

    def reset(self, x: Vec3) -> None:
        self.xh = (x[0], x[1], x[2])
        self.theta = ZERO3

    def estimate(self, x: Vec3) -> Vec3:
        xh = self.xh
        self._e = (x[0] - xh[0], x[1] - xh[1], x[2] - xh[2])
        return self.theta

    def integrate(self, dt: float, f: Vec3, err: Vec3, freeze: Freeze = NO_FREEZE) -> None:
        e = self._e
        b1 = self._b1
        b2 = self._b2
        xh = self.xh
        z = self.theta
        self.xh = (xh[0] + dt * (f[0] + z[0] + b1[0] * e[0]),
                   xh[1] + dt * (f[1] + z[1] + b1[1] * e[1]),
                   xh[2] + dt * (f[2] + z[2] + b1[2] * e[2]))
        self.theta = (z[0] if freeze[0] else z[0] + dt * b2[0] * e[0],
                      z[1] if freeze[1] else z[1] + dt * b2[1] * e[1],
                      z[2] if freeze[2] else z[2] + dt * b2[2] * e[2])


def _adapt(z: float, dt: float, g: float, err: float, eps: float, b: float) -> float:
    """One axis of ϑ̂̇ = γ (δ − ε ϑ̂), explicit Euler, projected on |ϑ̂| ≤ b."""
    z += dt * g * (err - eps * z)
    return b if z > b else (-b if z < -b else z)


class AdaptiveEstimator(DisturbanceObserver):
    """Lyapunov-based adaptive disturbance estimate (reconstruction of Drouot et al. 2014).

    With δ̇ = −δ_prev − K δ + (d − ϑ̂) and V = ½‖δ_prev‖² + ½‖δ‖² + ½ Σ (d_i − ϑ̂_i)²/γ_i,
    the update ϑ̂̇ = γ ∘ (δ − ε ϑ̂) gives V̇ = −δ_prev^T K δ_prev − δ^T K δ − ε Σ ϑ̃_i ϑ̂_i ≤ … for
    constant d (ε = 0: V̇ ≤ 0, LaSalle), and the ε-leakage (σ-modification) plus a projection
    |ϑ̂_i| ≤ ϑ_max keep it bounded when d varies or the loop is saturated. `err` is δ2 (or δ4).
    """

    name: ClassVar[str] = "adaptive"

    def __init__(self, gamma: Sequence[float], leak: float, bound: float) -> None:
        super().__init__()
        self.set_gains(gamma, leak, bound)

    def set_gains(self, gamma: Sequence[float], leak: float, bound: float) -> None:
        self._g = (float(gamma[0]), float(gamma[1]), float(gamma[2]))
        self._leak = float(leak)
        self._bound = float(bound)

    def reset(self, x: Vec3) -> None:
        self.theta = ZERO3

    def integrate(self, dt: float, f: Vec3, err: Vec3, freeze: Freeze = NO_FREEZE) -> None:
        g = self._g
        eps = self._leak
        b = self._bound
        z = self.theta
        # per axis, unrolled (a loop index into a tuple would box it when compiled)
        self.theta = (z[0] if freeze[0] else _adapt(z[0], dt, g[0], err[0], eps, b),
                      z[1] if freeze[1] else _adapt(z[1], dt, g[1], err[1], eps, b),
                      z[2] if freeze[2] else _adapt(z[2], dt, g[2], err[2], eps, b))

