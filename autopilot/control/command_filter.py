"""Second-order command filter for (φd, θd) → ηd, η̇d, η̈d.

docs/controller.md#one-control-tick, step 4.

The paper never defines η̇d, η̈d; eq. (34) gives only ηd. Per channel:
    ẋ1 = x2,   ẋ2 = −2ζωn x2 − ωn² (x1 − raw)
with x1 used as ηd, x2 as η̇d and ẋ2 as η̈d. Default ωn = 10 rad/s, ζ = 1 (spec: ωn = 40 diverges
with case-c noise, ωn = 5 lags). Explicit Euler with the tick dt; init x1 = raw, x2 = 0.
"""

from __future__ import annotations


class CommandFilter2:
    """Two independent channels (roll, pitch) of the critically damped filter."""

    __slots__ = ("wn", "zeta", "a0", "a1", "v0", "v1")

    def __init__(self, wn: float = 10.0, zeta: float = 1.0) -> None:
        self.wn = wn
        self.zeta = zeta
        self.a0 = self.a1 = 0.0  # x1 (angle)
        self.v0 = self.v1 = 0.0  # x2 (rate)

    def reset(self, raw0: float, raw1: float) -> None:
        self.a0, self.a1 = raw0, raw1
        self.v0 = self.v1 = 0.0

    def evaluate(self, raw0: float, raw1: float) -> tuple[float, float, float, float, float, float]:
        """(x1, x2, ẋ2) for both channels, without advancing."""
        k1 = 2.0 * self.zeta * self.wn
        k0 = self.wn * self.wn
        acc0 = -k1 * self.v0 - k0 * (self.a0 - raw0)
        acc1 = -k1 * self.v1 - k0 * (self.a1 - raw1)
        return self.a0, self.a1, self.v0, self.v1, acc0, acc1

    def advance(self, dt: float, acc0: float, acc1: float) -> None:
        """Explicit Euler step with the accelerations from `evaluate`."""
        self.a0 += dt * self.v0
        self.a1 += dt * self.v1
        self.v0 += dt * acc0
        self.v1 += dt * acc1
