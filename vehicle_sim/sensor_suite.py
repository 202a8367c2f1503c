"""The simulated magnetometer, barometer and GPS receiver of one run, and the readout the link
encoder sends (`simlink.measurement.AuxReadout`: latest samples + per-sensor counters).

Sampling: each sensor at its own rate on physics steps (k multiple of `every`), from the TRUE
state of that step; the GPS output `delay_steps` later. An ideal barometer (rate None) is sampled
at every readout instead, so its pressure altitude is the true altitude of the exchange, as the
link carried it before the sensor models. Streams: ``sensors.mag``, ``sensors.baro.noise``,
``sensors.baro.drift``, ``sensors.gps.{white,markov,vel}`` (vehicle_sim.rng), each its own, and
``sensors.gps.events`` (a `random.Random`, only for a receiver with `field` events). The `field`
magnetometer reads the battery current and the barometer the body air-relative velocity: both
are `step` arguments (0 and still air by default).
"""

from __future__ import annotations

import math
from typing import Final

from simlink.frames import rotate_to_body
from simlink.measurement import GpsFix
from vehicle_sim.gps import GpsDegradation, GpsReceiver
from vehicle_sim.mag_baro import Barometer, Magnetometer
from vehicle_sim.rigid_body import State
from vehicle_sim.rng import NormalStream, stream
from vehicle_sim.sensor_config import SuiteConfig

Vec3 = tuple[float, float, float]
NEVER: Final = 1 << 62


class SensorSuite:
    """Owns the aux sensors; `step(k, ...)` on every physics step, `readout(...)` per exchange."""

    __slots__ = ("cfg", "mag_dev", "baro_dev", "gps_dev", "_every", "next_k", "_nan3", "_read_t", "_airflow")

    def __init__(self, cfg: SuiteConfig, home: Vec3, seed: int, phys: float) -> None:
        self.cfg = cfg
        dt = 1.0 / phys
        mc, bc, gc = cfg.mag, cfg.baro, cfg.gps
        self.mag_dev: Magnetometer | None = Magnetometer(mc, NormalStream(seed, "sensors.mag")) if mc.enabled else None
        self.baro_dev: Barometer | None = None
        if bc.enabled:
            every_b = 1 if bc.rate_hz is None else round(phys / bc.rate_hz)
            self.baro_dev = Barometer(bc, home[2], NormalStream(seed, "sensors.baro.noise"),
                                      NormalStream(seed, "sensors.baro.drift"), every_b * dt)
        self.gps_dev: GpsReceiver | None = None
        if gc.enabled:
            self.gps_dev = GpsReceiver(gc, round(phys / gc.rate_hz), round(gc.latency * phys), home,
                                       {k: NormalStream(seed, f"sensors.gps.{k}") for k in ("white", "markov", "vel")},
                                       stream(seed, "sensors.gps.events") if gc.field_events else None)
        self._airflow: bool = bc.enabled and bc.airflow
        self._every: tuple[int, int, int] = (
            round(phys / mc.rate_hz) if self.mag_dev else 0,
            round(phys / bc.rate_hz) if self.baro_dev and bc.rate_hz is not None else 0,
            self.gps_dev.every if self.gps_dev else 0,
        )
        self._nan3: Vec3 = (math.nan, math.nan, math.nan)
        self._read_t = -1.0
        self.next_k: int = 0  # the first sample is at step 0 (`step` at reset)

    def step(self, k: int, s: State, thrust_frac: float, current: float = 0.0, air: Vec3 = (0.0, 0.0, 0.0)) -> None:
        """Sample what is due at step k from the 13-float state s (pos, vel, q, rates), the
        battery current [A] and the air's velocity (world) [m/s]."""
        em, eb, eg = self._every
        m = self.mag_dev
        if m is not None and em and k % em == 0:
            m.sample((s[6], s[7], s[8], s[9]), current)
        b = self.baro_dev
        if b is not None and eb and k % eb == 0:
            if self._airflow:
                vb = rotate_to_body(s[6], s[7], s[8], s[9], s[3] - air[0], s[4] - air[1], s[5] - air[2])
                b.sample(s[2], thrust_frac, vb)
            else:
                b.sample(s[2], thrust_frac)
        g = self.gps_dev
        if g is not None:
            if k % eg == 0:
                g.push(k, (s[0], s[1], s[2]), (s[3], s[4], s[5]))
            g.release(k)
        nxt = NEVER
        if em:
            nxt = min(nxt, (k // em + 1) * em)
        if eb:
            nxt = min(nxt, (k // eb + 1) * eb)
        if eg:
            nxt = min(nxt, (k // eg + 1) * eg)
        if g is not None:
            nxt = min(nxt, g.next_output())
        self.next_k = nxt

    def readout(self, t: float, z: float, thrust_frac: float) -> SensorSuite:
        """The suite as the encoder reads it at exchange time t (samples an ideal barometer)."""
        b = self.baro_dev
        if b is not None and self._every[1] == 0 and t != self._read_t:
            b.sample(z, thrust_frac)
        self._read_t = t
        return self

    def set_gps_degradation(self, d: GpsDegradation) -> None:
        if self.gps_dev is not None:
            self.gps_dev.degradation = d

    # ---- simlink.measurement.AuxReadout -------------------------------------------------------
    @property
    def mag(self) -> Vec3:
        return self.mag_dev.mag if self.mag_dev is not None else self._nan3

    @property
    def mag_seq(self) -> int:
        return self.mag_dev.seq if self.mag_dev is not None else 0

    @property
    def baro_pressure(self) -> float:
        return self.baro_dev.pressure if self.baro_dev is not None else math.nan

    @property
    def baro_temp(self) -> float:
        return self.baro_dev.temp if self.baro_dev is not None else math.nan

    @property
    def baro_alt(self) -> float:
        return self.baro_dev.alt if self.baro_dev is not None else math.nan

    @property
    def baro_seq(self) -> int:
        return self.baro_dev.seq if self.baro_dev is not None else 0

    @property
    def gps(self) -> GpsFix | None:
        return self.gps_dev.gps if self.gps_dev is not None else None

    @property
    def gps_seq(self) -> int:
        return self.gps_dev.seq if self.gps_dev is not None else 0
