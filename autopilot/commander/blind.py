"""Blind controlled descent: what the vehicle does when its state measurement is lost in the air.

Why not the paper's controller: backstepping needs ξ, υ, η, w; without them its output is
meaningless. What is still there on the simulator link is the IMU (gyro, accelerometer) and the
barometric altitude of HIL_SENSOR, so the descent uses only those:

- attitude: Euler angles η̂ integrated from the gyro from the last good measurement
  (η̂̇ = Ψ⁻¹(η̂) (Ω_gyro − b̂g), docs/model.md), b̂g the gyro bias the good measurements implied
  (gyro_bias.py: gyro − Ω averaged over GYRO_BIAS_TAU: the EKF's own bias estimate, or bias + noise against
  a truth measurement; without it 0.75°/s of turn-on bias tilted a 37 s descent by 22° and it
  flew 900 m away), held level by an angular-acceleration demand
  α = −kp η̂ − kd Ω (roll, pitch; yaw rate damped only); the loop turns α into torque with the
  nominal J (Γa ≈ J α near level flight);
- vertical: the climb rate v̂z of a third-order complementary filter (height ĥ, v̂z, accelerometer
  offset b̂): between barometer samples v̂z integrates the accelerometer's vertical specific
  force (rotated by η̂) minus g, ĥ integrates v̂z; at each fresh barometer sample the
  innovation e = h_baro − ĥ corrects them over the real time since the previous sample Δt_s:
  ĥ += 3ω e Δt_s, v̂z += 3ω² e Δt_s, b̂ −= ω³ e Δt_s (poles at −ω, ω = BARO_W). Why not the
  difference of the barometer at the tick rate: the barometer samples at 50 Hz and is held in
  between, so a 500 Hz difference is a spike of Δh / 2 ms at each sample and zero otherwise,
  and its ≈ 10 cm noise differentiated over 20 ms is metres per second: on the ground it read
  up to 3.3 m/s and the descent lifted off again and again. The offset state takes out an
  uncalibrated accelerometer (a constant offset costs no climb-rate error in steady state).
  v̂z is held at −FS_BLIND_VZ by Tz = m g (1 + kv (v_d − v̂z)/g) / (cφ cθ), clamped to
  [FS_BLIND_THR, 1.1] × hover thrust, so the descent never pushes harder than "reduced hover
  thrust" downwards;
- without a barometer: the reduced thrust FS_BLIND_THR × hover, held.

Landed: for LND_TRIG_T, |v̂z| < LND_VZ_MAX and the accelerometer reading the resting specific
force, |f| ≈ g averaged over 0.1 s (not the gyro: the rotors' vibration at 90 % hover thrust
reads 0.4 rad/s on the realistic IMU of a vehicle sitting still): in the air the thrust is all the specific
force there is, FS_BLIND_THR·g at the lower clamp, and near g only while the vehicle is
braking a descent of ≈ FS_BLIND_VZ, never with |v̂z| small (the thrust demand at the clamp was the
test before; on a vehicle resting on its gear it stayed a hair above the clamp with the noise of
v̂z, and the descent never ended). Without an accelerometer, |v̂z| small with the demand at the
clamp; without a barometer, the accelerometer test with a still gyro. Then the commander disarms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]

KP = 16.0  # attitude loop: ωn = 4 rad/s ...
KD = 6.4  # ... ζ = 0.8  (α = −KP η̂ − KD Ω)
KD_YAW = 2.0  # yaw-rate damping [1/s]
KV = 2.0  # vertical-speed loop gain [1/s]
BARO_W = 1.5  # [rad/s] the climb-rate filter's poles (−ω, triple): its bandwidth
THR_MAX = 1.1  # upper thrust clamp, fraction of hover
REST_TOL = 0.03  # |f|/g − 1 tolerance for "resting" (the ground carries the weight)
TAU_F = 0.1  # [s] averaging of |f| for that test (the IMU's noise and the rotors' vibration)
GYRO_STILL = 0.05  # [rad/s]


def vz_demand(hover: float, g: float, vz_d: float, vz: float) -> float:
    """The level thrust [N] that holds the climb rate vz_d against v̂z [m/s, up]:
    m g (1 + KV (vz_d − v̂z) / g). Shared with Descend (descend_mode.py), which flies it on the
    estimator's climb rate instead of this module's filter; divide by cφ cθ when tilted."""
    return hover * (1.0 + KV * (vz_d - vz) / g)


@dataclass(frozen=True)
class BlindConfig:
    thr_min: float = 0.9  # FS_BLIND_THR
    vz: float = 0.5  # FS_BLIND_VZ [m/s]
    vz_landed: float = 0.25  # LND_VZ_MAX
    trigger_time: float = 0.5  # LND_TRIG_T


class BlindDescent:
    """State of one blind descent; `step` returns (Tz [N], αφ, αθ, αψ [rad/s²])."""

    def __init__(self, hover_thrust: float, g: float = 9.81) -> None:
        self.hover = hover_thrust
        self.g = g
        self.cfg = BlindConfig()
        self.euler: Vec3 = (0.0, 0.0, 0.0)
        self._t: float | None = None
        self._alt: float | None = None  # the filter's height ĥ (None: no barometer sample yet)
        self._baro_t = 0.0  # time of the last barometer sample
        self._acc_off = 0.0  # b̂: the accelerometer's vertical offset [m/s²]
        self._f_avg = math.nan  # |f| averaged [m/s²] (NaN: no accelerometer sample yet)
        self.vz = 0.0
        self.thrust = hover_thrust
        self._rest_since: float | None = None
        self.landed = False
        self.uses_baro = False
        self.gyro_bias: Vec3 = (0.0, 0.0, 0.0)  # b̂g [rad/s], from the start's GyroBias

    def start(self, t: float, euler: Vec3, vz: float, cfg: BlindConfig,
              gyro_bias: Vec3 = (0.0, 0.0, 0.0)) -> None:
        """Begin from the last good attitude and climb rate, and the gyro bias they implied."""
        self.cfg = cfg
        self.gyro_bias = gyro_bias
        self.euler = (euler[0], euler[1], 0.0) if all(map(math.isfinite, euler)) else (0.0, 0.0, 0.0)
        self.vz = vz if math.isfinite(vz) else 0.0
        self._t = t
        self._alt = None
        self._acc_off = 0.0
        self._f_avg = math.nan
        self._rest_since = None
        self.landed = False
        self.thrust = self.hover

    def step(self, t: float, gyro: Vec3 | None, accel: Vec3 | None,
             baro_alt: float, baro_fresh: bool = True) -> tuple[float, float, float, float]:
        dt = 0.0 if self._t is None else max(0.0, t - self._t)
        self._t = t
        c = self.cfg
        if gyro is None or not (math.isfinite(gyro[0]) and math.isfinite(gyro[1]) and math.isfinite(gyro[2])):
            gyro = self.gyro_bias  # (no rate: Ω = 0)
        bg = self.gyro_bias
        p, q, r = gyro[0] - bg[0], gyro[1] - bg[1], gyro[2] - bg[2]
        phi, theta, _ = self.euler
        # η̂̇ = Ψ⁻¹(η̂) Ω_b (roll and pitch rows)
        sf, cf = math.sin(phi), math.cos(phi)
        ct = math.cos(theta)
        tt = math.tan(theta) if abs(ct) > 1e-6 else 0.0
        phi += dt * (p + sf * tt * q + cf * tt * r)
        theta += dt * (cf * q - sf * r)
        self.euler = (phi, theta, 0.0)
        a_phi = -KP * phi - KD * p
        a_theta = -KP * theta - KD * q
        a_psi = -KD_YAW * r
        tilt = max(0.5, math.cos(phi) * math.cos(theta))
        lo = c.thr_min * self.hover
        # the specific force |f| averaged (τ = TAU_F): g when the ground carries the vehicle,
        # FS_BLIND_THR·g .. 1.1 g in the air (the thrust over the mass), NaN without an accelerometer
        if accel is not None and accel[0] - accel[0] == 0.0 and accel[1] - accel[1] == 0.0 \
                and accel[2] - accel[2] == 0.0:
            f = math.sqrt(accel[0] * accel[0] + accel[1] * accel[1] + accel[2] * accel[2])
            fa = self._f_avg
            self._f_avg = f if fa != fa else fa + min(1.0, dt / TAU_F) * (f - fa)
        carried = abs(self._f_avg / self.g - 1.0) < REST_TOL
        if math.isfinite(baro_alt):
            self.uses_baro = True
            self._climb_rate(t, dt, phi, theta, accel, baro_alt, baro_fresh)
            demand = vz_demand(self.hover, self.g, -c.vz, self.vz)  # the thrust wanted, level
            tz = demand / tilt
            tz = lo if tz < lo else min(tz, THR_MAX * self.hover)
            # "not descending": below LND_VZ_MAX and below half the descent's own speed (a slow
            # FS_BLIND_VZ, e.g. 0.1 m/s, asks for a thrust within REST_TOL of hover: at the
            # start of the descent, v̂z still ≈ 0, it read as resting and disarmed in the air)
            vz_rest = min(c.vz_landed, 0.5 * c.vz)
            if self._f_avg == self._f_avg:  # not descending, and the ground carries it
                resting = abs(self.vz) < vz_rest and carried
            else:  # no accelerometer: not descending although the demand is at the clamp
                resting = abs(self.vz) < vz_rest and demand <= lo * (1.0 + 1e-9)
        else:  # (no climb rate: a still gyro too, the vehicle is not tumbling down)
            tz = lo
            resting = (carried and abs(p) < GYRO_STILL and abs(q) < GYRO_STILL
                       and abs(r) < GYRO_STILL)
        self.thrust = tz
        if resting:
            if self._rest_since is None:
                self._rest_since = t
            if t - self._rest_since >= c.trigger_time:
                self.landed = True
        else:
            self._rest_since = None
        return (tz, a_phi, a_theta, a_psi)

    def _climb_rate(self, t: float, dt: float, phi: float, theta: float, accel: Vec3 | None,
                    baro_alt: float, fresh: bool) -> None:
        """The complementary filter of the module docstring: predict ĥ, v̂z with the
        accelerometer, correct at a fresh barometer sample over its real interval."""
        if self._alt is None:  # the first barometer sample: the filter starts there
            self._alt = baro_alt
            self._baro_t = t
            return
        if dt > 0.0:
            az = 0.0  # vertical acceleration (0 without an accelerometer: baro only)
            if accel is not None and accel[0] - accel[0] == 0.0 and accel[1] - accel[1] == 0.0 \
                    and accel[2] - accel[2] == 0.0:
                ct = math.cos(theta)
                fz = (-math.sin(theta) * accel[0] + math.sin(phi) * ct * accel[1]
                      + math.cos(phi) * ct * accel[2])  # world z of the specific force (NWU)
                az = fz - self.g - self._acc_off
            self._alt += dt * (self.vz + 0.5 * az * dt)
            self.vz += dt * az
        if fresh:
            ds = t - self._baro_t
            self._baro_t = t
            if 0.0 < ds < 1.0:  # (a gap longer than a second: restart from the sample)
                e, w = baro_alt - self._alt, BARO_W
                self._alt += 3.0 * w * e * ds
                self.vz += 3.0 * w * w * e * ds
                self._acc_off -= w * w * w * e * ds
            else:
                self._alt = baro_alt
