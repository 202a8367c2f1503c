"""The estimator on the ground: no-motion constraints while landed and at rest, and the at-rest
test the realignment needs (docs/estimation.md, "On the ground").

Why: on the ground nothing but the sensors' noise moves the estimate, yet the filter keeps
integrating the IMU; a small tilt error (a touchdown whose levelling the gyro did not see, an
accelerometer offset) turns g into a horizontal acceleration, and within seconds the estimate
runs metres off the vehicle that sits still, the GPS is rejected, aiding is lost. PX4's EKF2
fuses two constraints while the land detector says landed and the IMU says at rest (its "zero
velocity update" and "fake position"); learnt from it, written here for this filter:

- zero velocity: v = 0 on the three axes, R = σ_zv², at every prediction at the fusion horizon;
- position held: the horizontal position at the start of the rest, R = σ_hold², at 5 Hz: weak
  against a GPS fix (which still pulls the estimate), strong enough to hold it without one.

Still: the commander's landed state (passed through `EkfEstimator.set_land_state`, the loop's
typed interface; never the commander's fields) and the IMU quiet (|ω| < GYRO_REST, | |f| − g | <
ACC_REST) for REST_T; the realignment's checks run while still. At rest (the constraints): still,
and the estimate stopped (|v| < V_REST) when the rest begins. The IMU test is kept even when
landed, so a vehicle that is disarmed while it falls (a termination in the air) or tips over is
not constrained. Constants, not parameters: PX4 has none for these either.
"""

from __future__ import annotations

import math

from autopilot.estimation.ekf_core import PO, VE, ErrorStateEkf, G
from autopilot.estimation.quat import Quat, heading_from_mag, qrot_inv, quat_of_euler

Vec3 = tuple[float, float, float]

GYRO_REST = 0.1  # [rad/s] |ω| of a sample at rest (the realistic gyro's noise is far below)
ACC_REST = 1.0  # [m/s²] | |f| − g | of a sample at rest (idle rotors shake the IMU)
V_REST = 0.1  # [m/s] the estimate's speed below which the rest may begin
REST_T = 0.25  # [s] quiet this long: at rest (longer than the fusion horizon's 110 ms)
SIG_ZV = 0.1  # [m/s] zero-velocity observation σ
SIG_HOLD = 0.3  # [m] held-position observation σ
HOLD_PERIOD = 0.2  # [s] between held-position fusions (5 Hz)
TILT_TOL = 0.1  # [rad] estimated tilt against the accelerometer's, still: beyond, inconsistent
V_STILL_TOL = 1.0  # [m/s] the estimate's speed on a still IMU: beyond, inconsistent
AVG_K = 0.02  # per-sample weight of the averaged specific force (the realignment's tilt)
_NO_GATE = 1e9  # the constraints are not gated: they are what the vehicle does


def imu_quiet(gyro: Vec3, accel: Vec3) -> bool:
    """One IMU sample as a vehicle at rest gives it: |ω| < GYRO_REST, | |f| − g | < ACC_REST.
    The start-up alignment and the rest share it; ACC_REST is wide enough for an uncalibrated
    accelerometer's offset (the realistic profiles' turn-on bias is σ 0.2 m/s² an axis: a
    0.5 m/s² bound left one start in about fifty never aligned, found by the landing campaign)."""
    gx, gy, gz = gyro
    ax, ay, az = accel
    return (gx * gx + gy * gy + gz * gz < GYRO_REST * GYRO_REST
            and abs(math.sqrt(ax * ax + ay * ay + az * az) - G) < ACC_REST)


class GroundConstraints:
    """At-rest state and the two fusions (zero velocity, held position)."""

    def __init__(self) -> None:
        self.landed = False  # the commander's landed state, as last told
        self.still = False  # landed and the IMU quiet for REST_T (the realignment's checks)
        self.at_rest = False  # still, and stopped when it began: the constraints are fused
        self.quiet_since = math.nan  # start of the current quiet IMU stretch (NaN: not quiet)
        self.hold: Vec3 = (math.nan, math.nan, math.nan)  # position held while at rest
        self._hold_t = -math.inf
        self.zv_fusions = 0  # zero-velocity fusions (tests, logs)
        self.f_avg: Vec3 = (0.0, 0.0, G)  # specific force averaged over the quiet stretch [m/s²]

    def imu_sample(self, t: float, gyro: Vec3, accel: Vec3, vel: Vec3) -> None:
        """Classify one IMU sample (the current time, before the horizon steps); `vel` is the
        estimate's velocity now: a vehicle still sliding after its touchdown (a wind on the
        ground, a landing with horizontal speed) reads a quiet IMU (friction's deceleration
        hardly changes |f|), but it is not at rest until the estimate has come to a stop."""
        ax, ay, az = accel
        quiet = imu_quiet(gyro, accel)
        if not quiet:
            self.quiet_since = math.nan
        elif self.quiet_since != self.quiet_since:
            self.quiet_since = t
            self.f_avg = accel
        else:  # a first-order average, τ = 1 / (AVG_K · 500 Hz) = 0.1 s
            f, k = self.f_avg, AVG_K
            self.f_avg = (f[0] + k * (ax - f[0]), f[1] + k * (ay - f[1]), f[2] + k * (az - f[2]))
        still = self.still = self.landed and quiet and t - self.quiet_since >= REST_T
        if still and not self.at_rest:  # (once at rest, the zero velocity holds it there)
            vx, vy, vz = vel
            still = vx * vx + vy * vy + vz * vz < V_REST * V_REST
        if not still:
            self.hold = (math.nan, math.nan, math.nan)
        self.at_rest = still

    def fuse(self, kf: ErrorStateEkf, t: float) -> None:
        """The constraints at the fusion horizon t (after its prediction), if at rest."""
        if not self.at_rest:
            return
        v = kf.v
        r = SIG_ZV * SIG_ZV
        for i in range(3):
            kf.fuse(((VE + i, 1.0),), -v[i], r, _NO_GATE, force=True)
        self.zv_fusions += 1
        kf.inject()
        h = self.hold
        if h[0] != h[0]:  # the rest began: hold where the filter is now
            self.hold = kf.p
            self._hold_t = t
            return
        if t - self._hold_t >= HOLD_PERIOD:
            self._hold_t = t
            p = kf.p
            rh = SIG_HOLD * SIG_HOLD
            kf.fuse(((PO, 1.0),), h[0] - p[0], rh, _NO_GATE, force=True)
            kf.fuse(((PO + 1, 1.0),), h[1] - p[1], rh, _NO_GATE, force=True)
            kf.inject()


def tilt_error(q: Quat, f: Vec3, ba: Vec3) -> float:
    """The angle [rad] between the estimate's "up" in the body, R(q)ᵀ e₃, and the averaged
    specific force f minus the accelerometer offset b_a (at rest f = R(q)ᵀ g e₃ + b_a)."""
    fx, fy, fz = f[0] - ba[0], f[1] - ba[1], f[2] - ba[2]
    n = math.sqrt(fx * fx + fy * fy + fz * fz)
    if not n > 0.0:
        return 0.0
    ux, uy, uz = qrot_inv(q, (0.0, 0.0, 1.0))
    return math.acos(max(-1.0, min(1.0, (ux * fx + uy * fy + uz * fz) / n)))


def attitude_at_rest(f: Vec3, mag: Vec3, decl: float, psi: float) -> Quat:
    """The start-up alignment's attitude: tilt from the averaged specific force f (≈ −g in the
    body), heading from the magnetometer (else the yaw `psi` kept)."""
    phi = math.atan2(f[1], f[2])
    theta = math.atan2(-f[0], math.hypot(f[1], f[2]))
    if math.isfinite(mag[0]):
        psi = heading_from_mag(mag, phi, theta, decl)
    return quat_of_euler(phi, theta, psi)


def disagreement(tilt_err: float, v: Vec3, gps_off: bool, gps_innov: Vec3, baro_off: bool) -> str:
    """Why a still vehicle's estimate disagrees with its sensors ('' : it agrees): its tilt with
    the accelerometer's, its speed with a still IMU, its position with the GPS gate (`gps_off`),
    its height with the barometer's gate (`baro_off`)."""
    speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if tilt_err > TILT_TOL:
        return f"tilt {math.degrees(tilt_err):.0f}° off the accelerometer"
    if speed > V_STILL_TOL:
        return f"moving {speed:.1f} m/s on a still IMU"
    if gps_off:
        return f"position {math.hypot(gps_innov[0], gps_innov[1]):.1f} m off the GPS"
    if baro_off:
        return "height off the barometer"
    return ""
