"""b̂g, the gyro bias the good measurements imply, kept for the blind descent to take out.

Why a module of its own: the failsafe supervisor updates it on every tick with a good
measurement, so it is compiled with the commander's per-tick path (interpreted it cost ≈ 2 µs a
call, a fifth of a compiled `Commander.update`; docs/benchmarks.md). Why the blind descent needs
it: without it 0.75°/s of turn-on bias tilted a 37 s descent by 22° (blind.py's docstring).
"""

from __future__ import annotations

import math

Vec3 = tuple[float, float, float]

GYRO_BIAS_TAU = 5.0  # [s] averaging of gyro − Ω over the good measurements


class GyroBias:
    """b̂g: gyro − Ω of the good measurements averaged over GYRO_BIAS_TAU (the EKF's own bias
    estimate; bias + noise against a truth measurement)."""

    def __init__(self) -> None:
        self.bias: Vec3 = (0.0, 0.0, 0.0)
        self._t = 0.0
        self._started = False  # a flag beside _t, not `float | None`: a compiled float stays unboxed

    def update(self, t: float, gyro: Vec3 | None, rates: Vec3) -> None:
        if gyro is None:
            return
        ex = gyro[0] - rates[0]
        ey = gyro[1] - rates[1]
        ez = gyro[2] - rates[2]
        if not (math.isfinite(ex) and math.isfinite(ey) and math.isfinite(ez)):
            return
        if not self._started:
            self.bias = (ex, ey, ez)
            self._started = True
        else:
            k = min(1.0, max(0.0, t - self._t) / GYRO_BIAS_TAU)  # b̂g += k (gyro − Ω − b̂g)
            b = self.bias
            self.bias = (b[0] + k * (ex - b[0]), b[1] + k * (ey - b[1]), b[2] + k * (ez - b[2]))
        self._t = t
