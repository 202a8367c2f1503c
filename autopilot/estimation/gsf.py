"""The emergency yaw estimator: a Gaussian sum of yaw hypotheses from the IMU and the GPS
velocity alone, no magnetometer (PX4's EKF-GSF; docs/estimation.md, "Emergency yaw").

Why: a wrong magnetometer (a misaligned mount, an uncalibrated hard iron, a field step) gives
the main filter a confident, wrong yaw; the velocity the GPS measures while the vehicle
accelerates says which way the accelerometer points, whatever the compass says. The main
filter resets its yaw to this estimate when its heading or its GPS fusion fails (ekf.py).

N_MODELS models, each:

- an attitude reference (AHRS): a complementary filter on the gyro with the tilt corrected
  towards gravity, ω_c = k_a (f_g × u_b) / |f_g| (u_b = R(q)ᵀ e_z, the world up in the body;
  f_g ≈ g u_b: the cross product turns the estimated up onto the measured one),
  k_a = TILT_GAIN (1 − min(2 |(|f_g| − g)/g|, 1))² (less trust away from 1 g), a gyro bias
  integrated from ω_c below 10°/s (GYRO_BIAS_GAIN, clamped at ±GYRO_BIAS_LIM);
  q ← q ⊗ exp(Δθ + (ω_c − b) Δt). f_g = f − R(q)ᵀ a: the low-passed specific force with the
  horizontal acceleration a that the GPS velocity measures (differenced between fixes) taken
  out, in each model's own yaw. Ours: PX4 takes f_g = f (a correction for fixed wings only, the
  centripetal acceleration from EKF2_GSF_TAS), and on a rotorcraft, whose specific force is its
  thrust, an acceleration that keeps turning tilts every reference the same way: the composite
  yaw turned by the levelling's phase lead, 10-30° (tests/unit/test_gsf.py);
- a 3-state EKF x = (v_x, v_y, ψ) in the world (NWU) whose yaw is the AHRS's: per IMU sample
  v ← v + w (w = the horizontal part of R(q) Δv), and with δψ the yaw error,
  δv⁺ = δv + ∂(Rz(ψ) d)/∂ψ δψ = δv + (−w_y, w_x) δψ, so F = [[1, 0, −w_y], [0, 1, w_x], [0, 0, 1]]
  and P ← F P Fᵀ + diag(σ_a² Δt², σ_a² Δt², σ_ω² Δt²) (ACCEL_NOISE, doubled on the ground;
  GYRO_NOISE); a GPS velocity z (2-vector, variance r) with H = [I₂ 0]:
  S = P₂₂ + r I, K = P Hᵀ S⁻¹, x ← x − K (Hx − z), P ← P − K H P, the yaw step applied to the
  AHRS about the world z axis (left multiplication), the innovation clipped at 5σ (NIS ≤ 25).

The models start with their yaws spread evenly over (−π, π] (weights 1/N, σ_ψ half the spacing)
at the first GPS velocity, and run once the vehicle is in the air or moving. Each fusion weighs
a model by the likelihood of its innovation, w_i ← w_i · N(ν_i; 0, S_i) =
w_i exp(−ν_iᵀ S_i⁻¹ ν_i / 2) / (2π √det S_i) (floor 1e-5, then normalised): the hypotheses
whose yaw explains the measured velocity change win. The composite yaw is the angle of
Σ w_i (cos ψ_i, sin ψ_i) (no wrap problem) and its variance Σ w_i (P_ψψ,i + (ψ_i − ψ̄)²): small
only when the weight sits on models that agree, i.e. after enough horizontal acceleration.

Constants as PX4's (EKFGSF_yaw.h): 5 models, gyro noise 0.1 rad/s, accel noise 2 m/s², tilt
gain 0.2 /s, gyro bias gain 0.04 /s. Plain floats and one small class per model: it runs at
the EKF's prediction rate (EKF2_PREDICT_US), N_MODELS times (docs/estimation.md, "Cost").
"""

from __future__ import annotations

import math

from autopilot.estimation.quat import Quat, Vec3, qmul, qnorm

N_MODELS = 5
GYRO_NOISE = 0.1  # [rad/s] yaw rate noise of the covariance prediction
ACCEL_NOISE = 2.0  # [m/s²] horizontal acceleration noise of the covariance prediction
TILT_GAIN = 0.2  # [1/s] tilt error → gyro correction of the complementary filters
GYRO_BIAS_GAIN = 0.04  # [1/s] integral of that correction into the gyro bias
GYRO_BIAS_LIM = 0.05  # [rad/s] per axis
MIN_VAR = 1e-6  # floor of each state's variance
MIN_WEIGHT = 1e-5
NIS_CLIP = 25.0  # (5σ)²
G = 9.80665
_SPIN_MAX = math.radians(10.0)  # bias learnt only below this rate
_TWO_PI = 2.0 * math.pi


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


class YawModel:
    """One hypothesis: its AHRS (q, gyro bias) and its 3-state EKF (v_x, v_y, ψ; P upper half)."""

    def __init__(self) -> None:
        self.q: Quat = (1.0, 0.0, 0.0, 0.0)
        self.bx = self.by = self.bz = 0.0
        self.vx = self.vy = self.yaw = 0.0
        self.p00 = self.p01 = self.p02 = self.p11 = self.p12 = self.p22 = 0.0
        self.innov_x = self.innov_y = 0.0
        self.nis = 0.0
        self.s_det_inv = 0.0


class YawGsf:
    """The bank of models and their Gaussian sum (module doc)."""

    def __init__(self) -> None:
        self.models = [YawModel() for _ in range(N_MODELS)]
        self.weights = [1.0 / N_MODELS] * N_MODELS
        self.yaw = 0.0  # composite yaw (NWU, counter-clockwise from north) [rad]
        self.yaw_var = math.inf  # its variance [rad²] (inf: not running)
        self.tilt_aligned = False
        self.active = False  # the EKFs run (velocity fused, in the air or moving)
        self._fx = self._fy = self._fz = 0.0  # low-passed specific force (body) [m/s²]
        # low-passed horizontal acceleration from the GPS velocity (world) [m/s²], the time and
        # velocity of the last fix (ours: the tilt correction's manoeuvre compensation)
        self._awx = self._awy = 0.0
        self._v_t = -1.0
        self._vx = self._vy = 0.0

    def reset(self) -> None:
        """Stop the EKF part (GPS lost): it starts again, hypotheses spread, at the next fix."""
        self.active = False
        self.yaw_var = math.inf

    def set_gyro_bias(self, b: Vec3, force: bool = False) -> None:
        """The main filter's gyro bias, taken until the models run, or whenever `force` (a
        large z bias would turn every hypothesis alike before the velocity can tell)."""
        if self.active and self.tilt_aligned and not force:
            return
        for m in self.models:
            m.bx, m.by, m.bz = b

    # -- prediction -----------------------------------------------------------------------------
    def predict(self, dang: Vec3, dvel: Vec3, dt: float, in_air: bool) -> None:
        """One downsampled IMU sample (Δθ [rad], Δv [m/s] over dt [s], body FLU)."""
        if dt <= 0.001:
            return
        ax, ay, az = dvel[0] / dt, dvel[1] / dt, dvel[2] / dt
        c = min(10.0 * dt * TILT_GAIN, 1.0)  # low pass at 1/10 of the tilt time constant
        fx = self._fx = self._fx + c * (ax - self._fx)
        fy = self._fy = self._fy + c * (ay - self._fy)
        fz = self._fz = self._fz + c * (az - self._fz)
        fn = math.sqrt(fx * fx + fy * fy + fz * fz)
        if not self.tilt_aligned:
            lo, hi = (0.9 * G) ** 2, (1.1 * G) ** 2
            n2 = ax * ax + ay * ay + az * az
            if not (lo < n2 < hi and lo < fn * fn < hi):
                return
            self._align_tilt(ax, ay, az)
            self.tilt_aligned = True
        dvar = ((ACCEL_NOISE if in_air else 2.0 * ACCEL_NOISE) * dt) ** 2
        avar = (GYRO_NOISE * dt) ** 2
        active = self.active
        awx, awy = (self._awx, self._awy) if active else (0.0, 0.0)
        for m in self.models:
            self._predict_model(m, dang, dvel, dt, fx, fy, fz, awx, awy, active, dvar, avar)

    def _predict_model(self, m: YawModel, dang: Vec3, dvel: Vec3, dt: float, fx: float,
                       fy: float, fz: float, awx: float, awy: float, active: bool, dvar: float,
                       avar: float) -> None:
        w, x, y, z = m.q
        # the world up in the body: R(q)ᵀ e_z, the third row of R
        ux, uy, uz = 2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)
        if awx != 0.0 or awy != 0.0:
            # the manoeuvre's acceleration taken out of the specific force (in this model's
            # body: its own yaw), so that what is levelled on is gravity: the first two rows of
            # R make Rᵀ a for a horizontal a
            fx -= (1.0 - 2.0 * (y * y + z * z)) * awx + 2.0 * (x * y + w * z) * awy
            fy -= 2.0 * (x * y - w * z) * awx + (1.0 - 2.0 * (x * x + z * z)) * awy
            fz -= 2.0 * (x * z + w * y) * awx + 2.0 * (y * z - w * x) * awy
        fn = math.sqrt(fx * fx + fy * fy + fz * fz)
        gain = TILT_GAIN * (1.0 - min(2.0 * abs(fn - G) / G, 1.0)) ** 2
        k = gain / fn if fn > 1e-3 else 0.0
        cx, cy, cz = k * (fy * uz - fz * uy), k * (fz * ux - fx * uz), k * (fx * uy - fy * ux)
        rx, ry, rz = dang[0] / dt - m.bx, dang[1] / dt - m.by, dang[2] / dt - m.bz
        if rx * rx + ry * ry + rz * rz < _SPIN_MAX * _SPIN_MAX:
            g = GYRO_BIAS_GAIN * dt
            lim = GYRO_BIAS_LIM
            m.bx = min(lim, max(-lim, m.bx - cx * g))
            m.by = min(lim, max(-lim, m.by - cy * g))
            m.bz = min(lim, max(-lim, m.bz - cz * g))
        # q ← q ⊗ exp(δ), first order (|δ| ≤ a few mrad per EKF step: the error is O(|δ|³)),
        # written out: the function calls cost more than the arithmetic here
        hx = 0.5 * (dang[0] + (cx - m.bx) * dt)
        hy = 0.5 * (dang[1] + (cy - m.by) * dt)
        hz = 0.5 * (dang[2] + (cz - m.bz) * dt)
        qw = w - x * hx - y * hy - z * hz
        qx = x + w * hx + y * hz - z * hy
        qy = y + w * hy - x * hz + z * hx
        qz = z + w * hz + x * hy - y * hx
        n = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        q = (qw * n, qx * n, qy * n, qz * n)
        m.q = q
        if not active:
            return
        w, x, y, z = q
        r00, r01, r02 = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)
        r10, r11, r12 = 2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)
        m.yaw = math.atan2(r10, r00)  # ZYX yaw of the AHRS (the EKF's yaw is the AHRS's)
        wx = r00 * dvel[0] + r01 * dvel[1] + r02 * dvel[2]
        wy = r10 * dvel[0] + r11 * dvel[1] + r12 * dvel[2]
        a, b = -wy, wx  # F's yaw column (module doc)
        p02, p12, p22 = m.p02, m.p12, m.p22
        m.p00 = max(m.p00 + 2.0 * a * p02 + a * a * p22 + dvar, MIN_VAR)
        m.p01 = m.p01 + a * p12 + b * p02 + a * b * p22
        m.p11 = max(m.p11 + 2.0 * b * p12 + b * b * p22 + dvar, MIN_VAR)
        m.p02 = p02 + a * p22
        m.p12 = p12 + b * p22
        m.p22 = max(p22 + avar, MIN_VAR)
        m.vx += wx
        m.vy += wy

    def _align_tilt(self, ax: float, ay: float, az: float) -> None:
        """Every AHRS levelled on the specific force (yaw 0: set per model when the EKFs start):
        the rotation taking the measured up (f/|f|, body) onto the world's e_z."""
        n = math.sqrt(ax * ax + ay * ay + az * az)
        ux, uy, uz = ax / n, ay / n, az / n
        # q with R(q) u = e_z: axis u × e_z, angle acos(u · e_z); half-angle form
        qw, qx, qy = 1.0 + uz, uy, -ux
        q = qnorm((qw, qx, qy, 0.0)) if qw > 1e-6 else (0.0, 1.0, 0.0, 0.0)
        for m in self.models:
            m.q = q

    # -- velocity fusion ------------------------------------------------------------------------
    def fuse_velocity(self, t: float, vx: float, vy: float, accuracy: float, in_air: bool) -> None:
        """A GPS horizontal velocity valid at t [s] (world NWU [m/s], 1σ accuracy [m/s])."""
        if not self.tilt_aligned:
            return
        r = max(accuracy, 0.01) ** 2
        dtv = t - self._v_t
        if 0.0 < dtv < 0.5:  # the acceleration between the last two fixes, held until the next
            # (not low-passed: the body-frame specific force of a rotorcraft is its thrust, along
            # body z whatever the manoeuvre, so its low pass does not lag the manoeuvre, and a
            # lagged acceleration would turn the tilt correction by the lag's phase; its noise,
            # σ_v √2 / Δt, is averaged by the 5 s of the tilt gain)
            self._awx = (vx - self._vx) / dtv
            self._awy = (vy - self._vy) / dtv
        else:
            self._awx = self._awy = 0.0
        self._v_t, self._vx, self._vy = t, vx, vy
        if not self.active:
            self._start(vx, vy, r)
            if in_air or vx * vx + vy * vy > accuracy * accuracy:
                self.active = True
            return
        for m in self.models:
            if not self._update_model(m, vx, vy, r):
                return  # (a degenerate S: no weights from this sample)
        total = 0.0
        ws = self.weights
        for i, m in enumerate(self.models):
            wi = max(ws[i] * math.sqrt(m.s_det_inv) * math.exp(-0.5 * m.nis) / _TWO_PI, MIN_WEIGHT)
            ws[i] = wi
            total += wi
        cs = sn = 0.0
        for i in range(N_MODELS):
            ws[i] /= total
            cs += ws[i] * math.cos(self.models[i].yaw)
            sn += ws[i] * math.sin(self.models[i].yaw)
        yaw = self.yaw = math.atan2(sn, cs)
        var = 0.0
        for i, m in enumerate(self.models):
            d = _wrap(m.yaw - yaw)
            var += ws[i] * (m.p22 + d * d)
        if var > 0.0 and math.isfinite(var):
            self.yaw_var = var
        else:
            self.reset()

    def _update_model(self, m: YawModel, zx: float, zy: float, r: float) -> bool:
        p00, p01, p02, p11, p12, p22 = m.p00, m.p01, m.p02, m.p11, m.p12, m.p22
        s00, s01, s11 = p00 + r, p01, p11 + r
        det = s00 * s11 - s01 * s01
        if not det > 1e-12:
            return False
        di = 1.0 / det
        i00, i01, i11 = s11 * di, -s01 * di, s00 * di  # S⁻¹
        k00, k01 = p00 * i00 + p01 * i01, p00 * i01 + p01 * i11  # K = P Hᵀ S⁻¹ (rows: vx, vy, ψ)
        k10, k11 = p01 * i00 + p11 * i01, p01 * i01 + p11 * i11
        k20, k21 = p02 * i00 + p12 * i01, p02 * i01 + p12 * i11
        # P − K H P (H P: the first two rows of P)
        m.p00 = max(p00 - (k00 * p00 + k01 * p01), MIN_VAR)
        m.p01 = p01 - (k00 * p01 + k01 * p11)
        m.p02 = p02 - (k00 * p02 + k01 * p12)
        m.p11 = max(p11 - (k10 * p01 + k11 * p11), MIN_VAR)
        m.p12 = p12 - (k10 * p02 + k11 * p12)
        m.p22 = max(p22 - (k20 * p02 + k21 * p12), MIN_VAR)
        nx, ny = m.vx - zx, m.vy - zy
        nis = nx * (i00 * nx + i01 * ny) + ny * (i01 * nx + i11 * ny)
        if nis > NIS_CLIP:  # a spike: the innovation shortened to 5σ
            s = math.sqrt(NIS_CLIP / nis)
            nx, ny, nis = nx * s, ny * s, NIS_CLIP
        m.innov_x, m.innov_y, m.nis, m.s_det_inv = nx, ny, nis, di
        m.vx -= k00 * nx + k01 * ny
        m.vy -= k10 * nx + k11 * ny
        dpsi = -(k20 * nx + k21 * ny)
        m.yaw = _wrap(m.yaw + dpsi)
        h = 0.5 * dpsi  # the same turn of the AHRS, about the world z axis
        m.q = qnorm(qmul((math.cos(h), 0.0, 0.0, math.sin(h)), m.q))
        return True

    def _start(self, vx: float, vy: float, r: float) -> None:
        """Hypotheses spread evenly over the circle, each AHRS turned to its yaw."""
        step = _TWO_PI / N_MODELS
        self.weights = [1.0 / N_MODELS] * N_MODELS
        self.yaw, self.yaw_var = 0.0, (0.5 * math.pi) ** 2
        for i, m in enumerate(self.models):
            m.yaw = -math.pi + 0.5 * step + i * step
            m.vx, m.vy = vx, vy
            m.p00 = m.p11 = r
            m.p01 = m.p02 = m.p12 = 0.0
            m.p22 = (0.5 * step) ** 2
            m.innov_x = m.innov_y = m.nis = 0.0
            w, x, y, z = m.q  # keep the tilt, set the yaw: q = Rz(ψ_i) ⊗ (q without its yaw)
            h = -0.5 * math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
            q0 = qmul((math.cos(h), 0.0, 0.0, math.sin(h)), m.q)
            h = 0.5 * m.yaw
            m.q = qnorm(qmul((math.cos(h), 0.0, 0.0, math.sin(h)), q0))
