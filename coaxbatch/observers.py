"""The disturbance observers of `autopilot.control.observers` for N worlds: (3, N) states.

Same interface as the scalar observers (`estimate(x)` → ϑ, then `integrate(dt, f, err, freeze)`
by explicit Euler), each axis an array row; `freeze` is a (3, N) bool array. Built from the
scalar observer objects of each world's controller, so the gains are read where they were
validated.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from autopilot.control.observers import (
    FTDO,
    AdaptiveEstimator,
    DisturbanceObserver,
    LinearESO,
    NullObserver,
)

F64 = NDArray[np.float64]
B = NDArray[np.bool_]


def _vec(vals: Sequence[Sequence[float]]) -> F64:
    """(3, N) from N 3-sequences."""
    return np.array(vals, dtype=np.float64).T.copy()


def sig(x: F64, s: F64) -> F64:
    """sig^s(x) = |x|^s sign(x), sig(0) = 0 (also for s = 0): `observers.sig` per element.

    sign(x)·|x|^s is −pow(−x, s) for x < 0 exactly (a product by ±1 is exact)."""
    return np.sign(x) * np.power(np.abs(x), s)


class BatchObserver:
    """ϑ ≡ 0 (`NullObserver`); the base of the batched observers."""

    def __init__(self, n: int) -> None:
        self.theta: F64 = np.zeros((3, n))

    def reset(self, x: F64) -> None:
        """x̂(0) = x(0), integrals zero."""

    def estimate(self, x: F64) -> F64:
        return self.theta

    def integrate(self, dt: F64, f: F64, err: F64, freeze: B) -> None:
        """Advance by dt (explicit Euler) with the known part f of the channel."""

    def states(self) -> list[F64]:
        """The arrays a held world keeps unchanged (`BatchController` restores them)."""
        return []

    def restore(self, old: list[F64], hold: B) -> None:
        pass


class BatchFTDO(BatchObserver):
    """`observers.FTDO`: ϑ = λa sig^σ1(x̃) + λb I, İ = sig^σ2(x̃), x̂̇ = f + ϑ."""

    def __init__(self, obs: Sequence[FTDO]) -> None:
        super().__init__(len(obs))
        self.la = _vec([o._la for o in obs])  # noqa: SLF001 - the validated gains
        self.lb = _vec([o._lb for o in obs])  # noqa: SLF001
        self.s1 = np.array([o.sigma1 for o in obs])
        self.s2 = np.array([o.sigma2 for o in obs])
        self.xh: F64 = np.zeros((3, len(obs)))
        self.I: F64 = np.zeros((3, len(obs)))
        self._e: F64 = np.zeros((3, len(obs)))

    def reset(self, x: F64) -> None:
        self.xh = np.array(x, dtype=np.float64)
        self.I = np.zeros_like(self.xh)
        self._e = np.zeros_like(self.xh)
        self.theta = np.zeros_like(self.xh)

    def estimate(self, x: F64) -> F64:
        e = self._e = x - self.xh  # x̃ = x − x̂
        self.theta = self.la * sig(e, self.s1) + self.lb * self.I
        return self.theta

    def integrate(self, dt: F64, f: F64, err: F64, freeze: B) -> None:
        self.xh = self.xh + dt * (f + self.theta)
        self.I = np.where(freeze, self.I, self.I + dt * sig(self._e, self.s2))

    def states(self) -> list[F64]:
        return [self.xh, self.I]

    def restore(self, old: list[F64], hold: B) -> None:
        self.xh = np.where(hold, old[0], self.xh)
        self.I = np.where(hold, old[1], self.I)


class BatchESO(BatchObserver):
    """`observers.LinearESO`: x̂̇ = f + ẑ + β1 x̃, ẑ̇ = β2 x̃, ϑ = ẑ."""

    def __init__(self, obs: Sequence[LinearESO]) -> None:
        super().__init__(len(obs))
        self.b1 = _vec([o._b1 for o in obs])  # noqa: SLF001
        self.b2 = _vec([o._b2 for o in obs])  # noqa: SLF001
        self.xh: F64 = np.zeros((3, len(obs)))
        self._e: F64 = np.zeros((3, len(obs)))

    def reset(self, x: F64) -> None:
        self.xh = np.array(x, dtype=np.float64)
        self.theta = np.zeros_like(self.xh)

    def estimate(self, x: F64) -> F64:
        self._e = x - self.xh
        return self.theta

    def integrate(self, dt: F64, f: F64, err: F64, freeze: B) -> None:
        e, z = self._e, self.theta
        self.xh = self.xh + dt * (f + z + self.b1 * e)
        self.theta = np.where(freeze, z, z + dt * self.b2 * e)

    def states(self) -> list[F64]:
        return [self.xh, self.theta]

    def restore(self, old: list[F64], hold: B) -> None:
        self.xh = np.where(hold, old[0], self.xh)
        self.theta = np.where(hold, old[1], self.theta)


class BatchAdaptive(BatchObserver):
    """`observers.AdaptiveEstimator`: ϑ̂̇ = γ (δ − ε ϑ̂), projected on |ϑ̂| ≤ b."""

    def __init__(self, obs: Sequence[AdaptiveEstimator]) -> None:
        super().__init__(len(obs))
        self.g = _vec([o._g for o in obs])  # noqa: SLF001
        self.leak = np.array([o._leak for o in obs])  # noqa: SLF001
        self.bound = np.array([o._bound for o in obs])  # noqa: SLF001

    def reset(self, x: F64) -> None:
        self.theta = np.zeros_like(np.asarray(x, dtype=np.float64))

    def integrate(self, dt: F64, f: F64, err: F64, freeze: B) -> None:
        z, b = self.theta, self.bound
        zn = z + dt * self.g * (err - self.leak * z)  # `_adapt`: z += dt g (err − ε z)
        zn = np.where(zn > b, b, np.where(zn < -b, -b, zn))
        self.theta = np.where(freeze, z, zn)

    def states(self) -> list[F64]:
        return [self.theta]

    def restore(self, old: list[F64], hold: B) -> None:
        self.theta = np.where(hold, old[0], self.theta)


def batch_observer(obs: Sequence[DisturbanceObserver]) -> BatchObserver:
    """The batched form of N scalar observers of one type."""
    kinds = {type(o) for o in obs}
    if len(kinds) != 1:
        raise ValueError(f"the worlds' observers differ in type: {sorted(k.__name__ for k in kinds)}")
    o0 = obs[0]
    if isinstance(o0, FTDO):
        return BatchFTDO([o for o in obs if isinstance(o, FTDO)])
    if isinstance(o0, LinearESO):
        return BatchESO([o for o in obs if isinstance(o, LinearESO)])
    if isinstance(o0, AdaptiveEstimator):
        return BatchAdaptive([o for o in obs if isinstance(o, AdaptiveEstimator)])
    if isinstance(o0, NullObserver):
        return BatchObserver(len(obs))
    raise ValueError(f"observer {type(o0).__name__} is not batched")
