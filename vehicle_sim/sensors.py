"""Sensor models: a full-state measurement and an IMU, each with its own seeded noise streams.

State sensor (what the paper's controller uses): ξ, υ (world), η (ZYX Euler), Ω_b (body rates),
sampled every `rate_hz` (a divisor of the physics rate), corrupted by per-channel white Gaussian
noise, and delivered `delay` seconds later (a whole number of physics steps). The measurement's
`t` is the time the true state was SAMPLED, so with a delay `sim.t − meas.t = delay`.
The paper's case c (docs/model.md#sensors; reading #11 of docs/controller.md): σ = 0.1 on
position and velocity, σ = 0.01 on attitude and rates, a new sample every step (preset
``paper_c``). We add the rate noise to the BODY rates Ω_b (the measurement carries body rates);
the paper says "attitude velocity", Euler rates η̇ = Ψ⁻¹Ω_b, which coincide with Ω_b at
hover to first order.

IMU: specific force f_b = R(q)ᵀ (υ̇ + g e3) (reads +g along body z when resting level) and gyro
Ω_b, each + constant bias + white noise; biases are the configured value plus an optional
seeded turn-on offset (std `*_bias_sigma`). No delay. The realistic IMU (docs/model.md#sensors)
adds a bias random walk b_{k+1} = b_k + σ_rw √Δt w_k (own stream), a vibration at the upper
rotor's once-per-revolution frequency with amplitude ∝ (Ω1/Ω_max)² (seeded phases per axis),
and clipping at the sensor's full-scale range; with those off the sample is the plain one above,
operation for operation. The `field` IMU (docs/model.md#field-sensors) adds a sensor transfer
matrix I + S + C (seeded per-axis scale-factor errors S, σ `*_scale_sigma`, and cross-axis /
misalignment terms C, σ `*_cross_sigma`, own stream ``calib``) applied to the true input, and a
broadband vibration: per axis a first-order low-pass (cut-off `vibration_bandwidth`, white
when 0) of white noise GENERATED AT THE PHYSICS RATE (`vib_step` every physics step, own
stream ``broadband``), stationary σ `*_vibration_bb` × (Ω1/Ω_max)², which the IMU point-samples
at its own rate: what lies above the IMU's Nyquist frequency aliases into its band, as in an
IMU without an anti-alias filter.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Final

from vehicle_sim.rigid_body import State
from vehicle_sim.rng import NormalStream

Vec3 = tuple[float, float, float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)  # not Final: a Final tuple read as a default argument was unset (mypyc)
TWO_PI: Final = 2.0 * math.pi


class StateMeasurement:
    """Same field names as `autopilot.control.types.Measurement` (duck-type compatible).

    A plain class, not a dataclass: one is made every physics step, and a compiled dataclass is
    only partly native (its generated `__init__` is a Python call).
    """

    __slots__ = ("t", "pos", "vel", "euler", "rates")

    def __init__(self, t: float = 0.0, pos: Vec3 = (0.0, 0.0, 0.0), vel: Vec3 = (0.0, 0.0, 0.0),
                 euler: Vec3 = (0.0, 0.0, 0.0), rates: Vec3 = (0.0, 0.0, 0.0)) -> None:
        self.t = t  # sample time [s]
        self.pos = pos  # ξ [m], world NWU
        self.vel = vel  # υ [m/s], world
        self.euler = euler  # η = (φ, θ, ψ) [rad], ZYX, ψ wrapped to [−π, π)
        self.rates = rates  # Ω_b [rad/s], body FLU

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, StateMeasurement):
            return NotImplemented
        return (self.t == other.t and self.pos == other.pos and self.vel == other.vel
                and self.euler == other.euler and self.rates == other.rates)

    def __repr__(self) -> str:
        return (f"StateMeasurement(t={self.t!r}, pos={self.pos!r}, vel={self.vel!r}, "
                f"euler={self.euler!r}, rates={self.rates!r})")


class ImuSample:
    """One IMU output (a plain class for the same reason as `StateMeasurement`)."""

    __slots__ = ("t", "accel", "gyro")

    def __init__(self, t: float = 0.0, accel: Vec3 = (0.0, 0.0, 0.0), gyro: Vec3 = (0.0, 0.0, 0.0)) -> None:
        self.t = t
        self.accel = accel  # specific force, body FLU [m/s²]
        self.gyro = gyro  # body rate [rad/s]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ImuSample):
            return NotImplemented
        return self.t == other.t and self.accel == other.accel and self.gyro == other.gyro

    def __repr__(self) -> str:
        return f"ImuSample(t={self.t!r}, accel={self.accel!r}, gyro={self.gyro!r})"


@dataclass(frozen=True, slots=True)
class StateSensorConfig:
    rate_hz: float | None = None  # None = every physics step
    delay: float = 0.0  # [s]
    noise_pos: Vec3 = ZERO3  # σ per axis
    noise_vel: Vec3 = ZERO3
    noise_euler: Vec3 = ZERO3
    noise_rates: Vec3 = ZERO3


PAPER_C = StateSensorConfig(
    noise_pos=(0.1, 0.1, 0.1), noise_vel=(0.1, 0.1, 0.1),
    noise_euler=(0.01, 0.01, 0.01), noise_rates=(0.01, 0.01, 0.01),
)


@dataclass(frozen=True, slots=True)
class ImuConfig:
    rate_hz: float | None = None
    accel_noise: float = 0.0  # σ [m/s²]
    gyro_noise: float = 0.0  # σ [rad/s]
    accel_bias: Vec3 = ZERO3
    gyro_bias: Vec3 = ZERO3
    accel_bias_sigma: float = 0.0  # seeded turn-on bias std
    gyro_bias_sigma: float = 0.0
    accel_bias_walk: float = 0.0  # bias random walk σ_rw [m/s²/√s] (0: constant bias)
    gyro_bias_walk: float = 0.0  # [rad/s/√s]
    accel_vibration: float = 0.0  # vibration amplitude at Ω_max [m/s²] (0: none)
    gyro_vibration: float = 0.0  # [rad/s]
    accel_range: float = math.inf  # full scale [m/s²]: the sample clips at ±range
    gyro_range: float = math.inf  # [rad/s]
    accel_scale_sigma: float = 0.0  # σ of each axis' scale-factor error (fraction)
    gyro_scale_sigma: float = 0.0
    accel_cross_sigma: float = 0.0  # σ of each cross-axis / misalignment term (fraction)
    gyro_cross_sigma: float = 0.0
    accel_vibration_bb: float = 0.0  # broadband vibration σ at Ω_max [m/s²] (0: none)
    gyro_vibration_bb: float = 0.0  # [rad/s]
    vibration_bandwidth: float = 0.0  # its first-order cut-off [Hz] (0: white at the physics rate)

    @property
    def calibrated(self) -> bool:
        """Scale-factor or cross-axis errors configured (the ``calib`` stream)."""
        return (self.accel_scale_sigma != 0.0 or self.gyro_scale_sigma != 0.0 or self.accel_cross_sigma != 0.0
                or self.gyro_cross_sigma != 0.0)

    @property
    def broadband(self) -> bool:
        """Broadband vibration configured (the ``broadband`` stream, `vib_step` every physics step)."""
        return self.accel_vibration_bb != 0.0 or self.gyro_vibration_bb != 0.0

    @property
    def extended(self) -> bool:
        """Bias walk, vibration, clipping or the field errors configured (the realistic sample path)."""
        return (self.accel_bias_walk != 0.0 or self.gyro_bias_walk != 0.0 or self.accel_vibration != 0.0
                or self.gyro_vibration != 0.0 or math.isfinite(self.accel_range) or math.isfinite(self.gyro_range)
                or self.calibrated or self.broadband)


def _any_nonzero(v: Vec3) -> bool:
    return v[0] != 0.0 or v[1] != 0.0 or v[2] != 0.0


def _add_scaled(b: Vec3, s: float, d: Vec3) -> Vec3:
    """b + s·d per axis (the turn-on bias: configured value plus σ times a draw)."""
    return (b[0] + s * d[0], b[1] + s * d[1], b[2] + s * d[2])


def _transfer(scale: float, cross: float, d: list[float]) -> tuple[float, ...]:
    """I + S + C row-major from 9 draws: 3 scale errors (diagonal), 6 cross terms."""
    return (1.0 + scale * d[0], cross * d[3], cross * d[4],
            cross * d[5], 1.0 + scale * d[1], cross * d[6],
            cross * d[7], cross * d[8], 1.0 + scale * d[2])


def _mul(m: tuple[float, ...], v: Vec3) -> Vec3:
    return (m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
            m[6] * v[0] + m[7] * v[1] + m[8] * v[2])


def _outside(v: Vec3, r: float) -> bool:
    return v[0] > r or v[0] < -r or v[1] > r or v[1] < -r or v[2] > r or v[2] < -r


def _clip3(v: Vec3, r: float) -> Vec3:
    return (r if v[0] > r else -r if v[0] < -r else v[0],
            r if v[1] > r else -r if v[1] < -r else v[1],
            r if v[2] > r else -r if v[2] < -r else v[2])


class StateSensor:
    """Sample / noise / delay pipeline for the full-state measurement."""

    __slots__ = ("cfg", "every", "delay_steps", "_q", "latest", "_rng", "_on")

    def __init__(self, cfg: StateSensorConfig, every: int, delay_steps: int, rngs: dict[str, NormalStream]) -> None:
        self.cfg = cfg
        self.every = every
        self.delay_steps = delay_steps
        self._q: deque[tuple[int, StateMeasurement]] = deque()
        self._rng = (rngs["pos"], rngs["vel"], rngs["euler"], rngs["rates"])
        self._on = (_any_nonzero(cfg.noise_pos), _any_nonzero(cfg.noise_vel),
                    _any_nonzero(cfg.noise_euler), _any_nonzero(cfg.noise_rates))
        self.latest = StateMeasurement()

    def _make(self, t: float, pos: Vec3, vel: Vec3, euler: Vec3, rates: Vec3) -> StateMeasurement:
        c, on, r = self.cfg, self._on, self._rng
        if on[0]:
            sg = c.noise_pos
            n0, n1, n2 = r[0].three()
            pos = (pos[0] + sg[0] * n0, pos[1] + sg[1] * n1, pos[2] + sg[2] * n2)
        if on[1]:
            sg = c.noise_vel
            n0, n1, n2 = r[1].three()
            vel = (vel[0] + sg[0] * n0, vel[1] + sg[1] * n1, vel[2] + sg[2] * n2)
        if on[2]:
            sg = c.noise_euler
            n0, n1, n2 = r[2].three()
            euler = (euler[0] + sg[0] * n0, euler[1] + sg[1] * n1, (euler[2] + sg[2] * n2 + math.pi) % TWO_PI - math.pi)
        if on[3]:
            sg = c.noise_rates
            n0, n1, n2 = r[3].three()
            rates = (rates[0] + sg[0] * n0, rates[1] + sg[1] * n1, rates[2] + sg[2] * n2)
        return StateMeasurement(t, pos, vel, euler, rates)

    @property
    def noisy(self) -> bool:
        """True if a sample draws noise (so every sample must be made, for the streams)."""
        on = self._on
        return on[0] or on[1] or on[2] or on[3]

    def prime(self, t: float, pos: Vec3, vel: Vec3, euler: Vec3, rates: Vec3) -> None:
        """Initial sample at reset: available at once (the state is taken as constant before t0)."""
        self._q.clear()
        self.latest = self._make(t, pos, vel, euler, rates)

    def push_state(self, k: int, t: float, s: State) -> None:
        """Sample at step k (time t) from the simulator's 13-float state (Euler angles from the
        quaternion); it becomes `latest` at step k + delay_steps."""
        qw, qx, qy, qz = s[6], s[7], s[8], s[9]
        sinp = 2.0 * (qw * qy - qz * qx)
        sinp = 1.0 if sinp > 1.0 else -1.0 if sinp < -1.0 else sinp
        euler = (
            math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy)),
            math.asin(sinp),
            math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)),
        )
        m = self._make(t, (s[0], s[1], s[2]), (s[3], s[4], s[5]), euler, (s[10], s[11], s[12]))
        if self.delay_steps == 0:
            self.latest = m
        else:
            self._q.append((k + self.delay_steps, m))

    def release(self, k: int) -> None:
        q = self._q
        while q and q[0][0] <= k:
            self.latest = q.popleft()[1]


class Imu:
    """IMU sample from the true specific force and body rate."""

    __slots__ = ("cfg", "every", "ab", "gb", "_ra", "_rg", "latest", "_rw", "_dt", "_phase",
                 "_vib_phase0", "_vib_phase1", "clipped", "ma", "mg", "_rb", "_bb", "_bb_a", "_bb_b", "_load")

    def __init__(self, cfg: ImuConfig, every: int, rngs: dict[str, NormalStream], dt: float = 0.0) -> None:
        self.cfg = cfg
        self.every = every
        self._ra = rngs["accel"]
        self._rg = rngs["gyro"]
        self._rw: NormalStream | None = rngs.get("bias_walk")  # the extended sample's streams (None: not extended)
        self._dt = dt * every  # time between samples [s]
        self._phase = 0.0  # upper-rotor angle [rad] (vibration)
        vib = rngs.get("vibration")
        # uniform phases per axis: the angle of a standard normal pair is uniform on (−π, π]
        ph = [math.atan2(vib.one(), vib.one()) for _ in range(6)] if vib is not None else [0.0] * 6
        self._vib_phase0: Vec3 = (ph[0], ph[1], ph[2])  # accel axes
        self._vib_phase1: Vec3 = (ph[3], ph[4], ph[5])  # gyro axes
        self.clipped = 0  # samples with a clipped axis (a test and a log read it)
        cal = rngs.get("calib")
        # the transfer matrices (None: identity); all 18 draws whenever the stream is given
        self.ma: tuple[float, ...] | None = None
        self.mg: tuple[float, ...] | None = None
        if cal is not None:
            d = [cal.one() for _ in range(18)]
            self.ma = _transfer(cfg.accel_scale_sigma, cfg.accel_cross_sigma, d[:9])
            self.mg = _transfer(cfg.gyro_scale_sigma, cfg.gyro_cross_sigma, d[9:])
        self._rb: NormalStream | None = rngs.get("broadband")
        self._bb: list[float] = [0.0] * 6  # unit-σ broadband states (accel x y z, gyro x y z)
        fc = cfg.vibration_bandwidth
        self._bb_a = math.exp(-TWO_PI * fc * dt) if fc > 0.0 and dt > 0.0 else 0.0
        self._bb_b = math.sqrt(1.0 - self._bb_a * self._bb_a)
        self._load = 0.0  # (Ω1/Ω_max)² at the last `vib_step`
        rb = rngs["bias"]
        sa, sg = cfg.accel_bias_sigma, cfg.gyro_bias_sigma
        # Turn-on biases are drawn even when σ = 0 so that changing σ never shifts other streams.
        da = rb.three()
        dg = rb.three()
        self.ab: Vec3 = _add_scaled(cfg.accel_bias, sa, da)
        self.gb: Vec3 = _add_scaled(cfg.gyro_bias, sg, dg)
        self.latest = ImuSample()

    @property
    def noisy(self) -> bool:
        """True if a sample draws noise (so every sample must be made, for the streams)."""
        return self.cfg.accel_noise != 0.0 or self.cfg.gyro_noise != 0.0

    def vib_step(self, omega1: float, omega_max: float) -> None:
        """Advance the broadband vibration by one PHYSICS step (called every step, whatever
        the IMU rate: the IMU samples the physics-rate signal, and so aliases it)."""
        rb = self._rb
        if rb is None:
            return
        a, b, x = self._bb_a, self._bb_b, self._bb
        for i in range(6):
            x[i] = a * x[i] + b * rb.one()
        self._load = (omega1 / omega_max) ** 2 if omega_max > 0.0 else 0.0

    def sample_extended(self, t: float, f_body: Vec3, rates: Vec3, omega1: float, omega_max: float) -> None:
        """The realistic sample: the transfer matrix, the plain sample, then bias walk,
        vibration and clipping."""
        c = self.cfg
        if self.ma is not None and self.mg is not None:
            f_body = _mul(self.ma, f_body)
            rates = _mul(self.mg, rates)
        rw = self._rw
        if rw is not None and (c.accel_bias_walk != 0.0 or c.gyro_bias_walk != 0.0):
            sq = math.sqrt(self._dt)
            sa, sg = c.accel_bias_walk * sq, c.gyro_bias_walk * sq
            a0, a1, a2 = rw.three()
            g0, g1, g2 = rw.three()
            ab, gb = self.ab, self.gb
            self.ab = (ab[0] + sa * a0, ab[1] + sa * a1, ab[2] + sa * a2)
            self.gb = (gb[0] + sg * g0, gb[1] + sg * g1, gb[2] + sg * g2)
        self.sample(t, f_body, rates)
        s = self.latest
        acc, gyr = s.accel, s.gyro
        if c.accel_vibration != 0.0 or c.gyro_vibration != 0.0:
            self._phase = (self._phase + omega1 * self._dt) % TWO_PI  # once per revolution
            load = (omega1 / omega_max) ** 2 if omega_max > 0.0 else 0.0
            va, vg, ph, p0 = c.accel_vibration * load, c.gyro_vibration * load, self._phase, self._vib_phase0
            p1 = self._vib_phase1
            acc = (acc[0] + va * math.sin(ph + p0[0]), acc[1] + va * math.sin(ph + p0[1]),
                   acc[2] + va * math.sin(ph + p0[2]))
            gyr = (gyr[0] + vg * math.sin(ph + p1[0]), gyr[1] + vg * math.sin(ph + p1[1]),
                   gyr[2] + vg * math.sin(ph + p1[2]))
        if self._rb is not None:
            x, ld = self._bb, self._load
            va, vg = c.accel_vibration_bb * ld, c.gyro_vibration_bb * ld
            acc = (acc[0] + va * x[0], acc[1] + va * x[1], acc[2] + va * x[2])
            gyr = (gyr[0] + vg * x[3], gyr[1] + vg * x[4], gyr[2] + vg * x[5])
        ra, rg = c.accel_range, c.gyro_range
        if _outside(acc, ra) or _outside(gyr, rg):  # an axis is clipped (NaN never is)
            self.clipped += 1
        ca = _clip3(acc, ra)
        cg = _clip3(gyr, rg)
        self.latest = ImuSample(t, ca, cg)

    def sample(self, t: float, f_body: Vec3, rates: Vec3) -> None:
        c, ab, gb = self.cfg, self.ab, self.gb
        an, gn = c.accel_noise, c.gyro_noise
        if an != 0.0:
            n0, n1, n2 = self._ra.three()
            acc = (f_body[0] + ab[0] + an * n0, f_body[1] + ab[1] + an * n1, f_body[2] + ab[2] + an * n2)
        else:
            acc = (f_body[0] + ab[0], f_body[1] + ab[1], f_body[2] + ab[2])
        if gn != 0.0:
            n0, n1, n2 = self._rg.three()
            gyr = (rates[0] + gb[0] + gn * n0, rates[1] + gb[1] + gn * n1, rates[2] + gb[2] + gn * n2)
        else:
            gyr = (rates[0] + gb[0], rates[1] + gb[1], rates[2] + gb[2])
        self.latest = ImuSample(t, acc, gyr)
