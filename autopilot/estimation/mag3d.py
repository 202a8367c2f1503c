"""Magnetometer fusion of the `ekf` stage (docs/estimation.md, "Heading"): a base class of
`EkfEstimator` (ekf.py), its own module to keep the estimator's file under 600 lines; the state
it reads and writes is the estimator's (declared here for the type checker).

Two modes (EKF2_MAG_TYPE):

- heading (1): the sample's horizontal angle in the world against EKF2_MAG_DECL, one scalar;
- 3-axis (0, PX4's in flight): the body-frame sample m = R(q)ᵀ m_e + m_b, three scalars on the
  attitude, the earth field m_e (world NWU) and the body bias m_b (ekf_core's ME / MB states).
  The earth field starts at the world magnetic model's at home (wmm.py), the bias at what the
  first sample leaves over; a bias step (a hard iron that moved, a motor current) goes into
  m_b, where it stays, instead of into the yaw. Each sample is first checked against the model
  (EKF2_MAG_CHECK: strength within EKF2_MAG_CHK_STR, inclination within EKF2_MAG_CHK_INC, of
  the bias-corrected sample): a failing one is not fused and counts as a failed magnetometer
  test, so a field the filter cannot explain is a fault after EST_FAULT_T (faults.py). Rejected
  for EKF2_RST_TOUT: the yaw is reset to the bias-corrected heading and the field states to the
  model (PX4's yaw / mag-state reset), once; a fault at once.
"""

from __future__ import annotations

import math

from autopilot.estimation.ekf_core import MB, ME, TH
from autopilot.estimation.emergency_yaw import EmergencyYaw
from autopilot.estimation.faults import FAULT_MAG
from autopilot.estimation.quat import qexp, qrot, qrot_inv, rotmat, wrap_pi

Vec3 = tuple[float, float, float]
_FIELD_TAU = 10.0  # [s] averaging of the world-frame field that the heading Jacobian uses
#: 1σ of the earth field states at their start [gauss]: the world magnetic model's own error
#: (NOAA's WMM2025 report: ≈ 150 nT in strength, 0.3-0.5° in declination at mid latitudes,
#: i.e. 0.0015-0.002 G) with a margin for local anomalies; loose earth-field states let a body
#: bias step rotate the world field instead of going into the bias
ME_SIGMA = 0.005
MAG_3D = 0  # EKF2_MAG_TYPE values
MAG_HEADING = 1


class MagFusion(EmergencyYaw):
    """Heading-only and 3-axis magnetometer fusion, with the field checks and the yaw reset.
    (A chain of bases, not two: the compiled build's classes take one non-trait base.)"""

    _decl: float
    _mag_reject_since: float | None
    _have_field: bool
    _field: Vec3
    _field_t: float
    _ref_nwu: Vec3  # the model's field at home (world NWU) [gauss]
    _ref_incl: float  # its inclination [rad], down positive
    _ref_strength: float  # [gauss]
    _mag3d_started: bool  # the ME / MB states hold a field (set at the first 3-axis sample)

    def _fuse_mag(self, t: float, mag: Vec3) -> None:
        self._last_mag_sample = t
        if t - self._last_ev_yaw < 1.0:  # external vision gives the yaw: mag not fused
            return
        if self.settings.mag_type == MAG_3D:
            self._fuse_mag3d(t, mag)
        else:
            self._fuse_heading(t, mag)

    # -- 3-axis -------------------------------------------------------------------------------
    def _start_mag3d(self, mag: Vec3) -> None:
        """Earth field from the model (σ ME_SIGMA), the bias what the sample leaves over (σ
        EKF2_MAG_NOISE): PX4's resetMagStates with the model's field."""
        kf, s = self.kf, self.settings
        e = self._ref_nwu
        pb = qrot_inv(kf.q, e)
        kf.reset_mag(e, ME_SIGMA, (mag[0] - pb[0], mag[1] - pb[1], mag[2] - pb[2]), s.mag_noise)
        self._mag3d_started = True

    def _field_check(self, mag: Vec3) -> float:
        """The field checks' ratio (> 1: a check fails): the bias-corrected sample's strength and
        inclination against the model's, each over its tolerance (EKF2_MAG_CHECK bits)."""
        kf, s = self.kf, self.settings
        b = kf.mb
        c = (mag[0] - b[0], mag[1] - b[1], mag[2] - b[2])
        ratio = 0.0
        if s.mag_check & 1 and s.mag_chk_str > 0.0:
            f = math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2])
            ratio = max(ratio, abs(f - self._ref_strength) / s.mag_chk_str)
        if s.mag_check & 2 and s.mag_chk_inc_deg > 0.0:
            w = qrot(kf.q, c)
            incl = math.atan2(-w[2], math.hypot(w[0], w[1]))
            ratio = max(ratio, abs(incl - self._ref_incl) / math.radians(s.mag_chk_inc_deg))
        return ratio

    def _fuse_mag3d(self, t: float, mag: Vec3) -> None:
        kf, s, st = self.kf, self.settings, self.status
        if not self._mag3d_started:
            self._start_mag3d(mag)
        check = self._field_check(mag)
        r0, r1, r2 = rotmat(kf.q)
        e, b = kf.me, kf.mb
        ex, ey, ez = e
        r = s.mag_noise * s.mag_noise
        rows: list[tuple[tuple[int, float], ...]] = []
        innovs: list[float] = []
        ratio = check
        for i in range(3):
            c0, c1, c2 = r0[i], r1[i], r2[i]  # row i of Rᵀ
            pred = c0 * ex + c1 * ey + c2 * ez + b[i]
            # m = R̂ᵀ (m_e − δθ × m_e) + m_b: ∂/∂δθ = row i of R̂ᵀ [m_e]×
            h = ((TH, c1 * ez - c2 * ey), (TH + 1, c2 * ex - c0 * ez), (TH + 2, c0 * ey - c1 * ex),
                 (ME, c0), (ME + 1, c1), (ME + 2, c2), (MB + i, 1.0))
            rows.append(h)
            innovs.append(mag[i] - pred)
            ratio = max(ratio, kf.gate_ratio(h, innovs[i], r, s.mag_gate))
        w = qrot(kf.q, (mag[0] - b[0], mag[1] - b[1], mag[2] - b[2]))
        st.heading_innov = wrap_pi(math.atan2(w[1], w[0]) - math.atan2(self._ref_nwu[1], self._ref_nwu[0]))
        st.mag_ratio = ratio
        self.faults.ratio(FAULT_MAG, t, ratio)
        if self._mag_stopped:  # after an emergency yaw reset: tested, not fused
            return
        if ratio <= 1.0:  # all three pass (PX4 fuses the axes together or not at all)
            for i in range(3):
                kf.fuse(rows[i], innovs[i], r, s.mag_gate, force=True)
            self._mag_reject_since = None
            self._last_mag_fuse = t
            return
        if self._mag_reject_since is None:
            self._mag_reject_since = t
        elif t - self._mag_reject_since > s.rst_tout and self._mag_rejected_reset(t):
            self._mag_reject_since = None  # the GSF decided (emergency_yaw.py)
        elif t - self._mag_reject_since > s.rst_tout and check <= 1.0:
            # the innovations, not the field, are wrong for EKF2_RST_TOUT: yaw to the corrected
            # heading, the field states to the model (a field that fails its checks is not a
            # heading to reset to)
            self.faults.forced_reset(FAULT_MAG, t)
            self._reset_yaw(-st.heading_innov)
            self._start_mag3d(mag)
            self._mag_reject_since = None

    def _reset_yaw(self, dpsi: float) -> None:
        kf, st = self.kf, self.status
        kf.inject()
        kf.reset_yaw(dpsi, self.settings.head_noise)
        self.out.shift(qexp((0.0, 0.0, dpsi)), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        st.yaw_reset_count += 1
        st.yaw_reset_delta = dpsi

    # -- heading only -------------------------------------------------------------------------
    def _fuse_heading(self, t: float, mag: Vec3) -> None:
        """Heading from the magnetometer: the sample is rotated into the world by the estimated
        attitude, m_w = R(q̂) m_b; its horizontal angle α should be −D (declination D east).
        With q = exp(δθ) q̂, m_w = B − δθ × B, so the residual r = α + D = (B_x B_z δθ_x +
        B_y B_z δθ_y)/B_h² − δθ_z: a tilt error moves the measured heading through the large
        vertical field, and H says so (a yaw-only H would let the heading fusion pull roll and
        pitch off). B in H is an average of m_w, not the sample: an H made of the noisy sample
        correlates with the innovation's noise and walks the unobservable tilt /
        accelerometer-bias direction off in hover."""
        kf, s, st = self.kf, self.settings, self.status
        mx, my, mz = qrot(kf.q, mag)
        if not mx * mx + my * my > 1e-6:
            return
        if not self._have_field:
            b = (mx, my, mz)
            self._have_field = True
        else:
            b = self._field
            a = min(1.0, (t - self._field_t) / _FIELD_TAU)
            b = (b[0] + a * (mx - b[0]), b[1] + a * (my - b[1]), b[2] + a * (mz - b[2]))
        self._field, self._field_t = b, t
        bx, by, bz = b
        h2 = bx * bx + by * by
        innov = wrap_pi(math.atan2(my, mx) + self._decl)
        st.heading_innov = innov
        h = ((TH, bx * bz / h2), (TH + 1, by * bz / h2), (TH + 2, -1.0))
        if self._mag_stopped:  # after an emergency yaw reset: tested, not fused
            st.mag_ratio = kf.gate_ratio(h, innov, s.head_noise ** 2, s.hdg_gate)
            self.faults.ratio(FAULT_MAG, t, st.mag_ratio)
            return
        f = kf.fuse(h, innov, s.head_noise ** 2, s.hdg_gate)
        st.mag_ratio = f.ratio
        self.faults.ratio(FAULT_MAG, t, f.ratio)
        if f.fused:
            self._mag_reject_since = None
            self._last_mag_fuse = t
        elif self._mag_reject_since is None:
            self._mag_reject_since = t
        elif t - self._mag_reject_since > s.rst_tout and self._mag_rejected_reset(t):
            self._mag_reject_since = None  # the GSF decided (emergency_yaw.py)
        elif t - self._mag_reject_since > s.rst_tout:  # heading inconsistent: reset the yaw
            self.faults.forced_reset(FAULT_MAG, t)
            self._reset_yaw(-innov)
            self._mag_reject_since = None
