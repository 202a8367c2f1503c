"""External vision (motion capture) fusion of the `ekf` stage (docs/estimation.md, "External
vision"): a base class of `EkfEstimator` (ekf.py), its own module to keep the estimator's file
readable; the state it reads and writes is the estimator's (declared here for the type checker).
"""

from __future__ import annotations

import math

from autopilot.estimation.ekf_core import PO, TH, VE, ErrorStateEkf
from autopilot.estimation.faults import FAULT_EV, InnovationFaults
from autopilot.estimation.output_predictor import OutputPredictor
from autopilot.estimation.params import EV_HPOS, EV_VEL, EV_VPOS, EV_YAW, EkfSettings
from autopilot.estimation.quat import qexp, rotmat, wrap_pi
from autopilot.estimation.status import EstimatorStatus

Vec3 = tuple[float, float, float]


class VisionFusion:
    """Position, height, velocity and yaw from the vision sample, gated, with resets."""

    kf: ErrorStateEkf
    out: OutputPredictor
    settings: EkfSettings
    status: EstimatorStatus
    faults: InnovationFaults
    _ev: int
    _aided_once: bool
    _last_gps_fuse: float
    _last_ev_pos: float
    _last_ev_hgt: float
    _last_ev_vel: float
    _last_ev_yaw: float
    _ev_reject_since: float | None
    _ev_yaw_reject_since: float | None

    def _fuse_ev(self, t: float, pos: Vec3, vel: Vec3, yaw: float) -> None:
        """External vision (motion capture): position, velocity and yaw in the local frame
        (the vision frame is the EKF's NWU world, its origin at home), gated by EKF2_EV_GATE,
        with resets as for GPS (back after EKF2_NOAID_TOUT, rejected for EKF2_RST_TOUT)."""
        kf, s, st = self.kf, self.settings, self.status
        ctl = self._ev
        if ctl & (EV_HPOS | EV_VPOS) and math.isfinite(pos[0] + pos[1] + pos[2]):
            r = s.evp_noise ** 2
            p = kf.p
            since = t - max(self._last_gps_fuse, self._last_ev_pos)
            if ctl & EV_HPOS and self._aided_once and since > s.noaid_tout:
                self._reset_to_ev(t, pos, vel)
            else:
                if ctl & EV_HPOS:
                    innov = (pos[0] - p[0], pos[1] - p[1])
                    rx = kf.gate_ratio(((PO, 1.0),), innov[0], r, s.ev_gate)
                    ry = kf.gate_ratio(((PO + 1, 1.0),), innov[1], r, s.ev_gate)
                    st.ev_pos_ratio = max(rx, ry)
                    self.faults.ratio(FAULT_EV, t, st.ev_pos_ratio)
                    if st.ev_pos_ratio <= 1.0:  # x and y gated together, as the GPS
                        kf.fuse(((PO, 1.0),), innov[0], r, s.ev_gate, force=True)
                        kf.fuse(((PO + 1, 1.0),), innov[1], r, s.ev_gate, force=True)
                        self._last_ev_pos = t
                        self._aided_once = True
                        self._ev_reject_since = None
                    else:
                        st.ev_rejects += 1
                        if self._ev_reject_since is None:
                            self._ev_reject_since = t
                        elif t - self._ev_reject_since > s.rst_tout:  # a jump that persists
                            self.faults.forced_reset(FAULT_EV, t)
                            self._reset_to_ev(t, pos, vel)
                            return
                if ctl & EV_VPOS:
                    if kf.fuse(((PO + 2, 1.0),), pos[2] - p[2], r, s.ev_gate).fused:
                        self._last_ev_hgt = t
        if ctl & EV_VEL and math.isfinite(vel[0] + vel[1] + vel[2]):
            r = s.evv_noise ** 2
            v = kf.v
            fused = [kf.fuse(((VE + i, 1.0),), vel[i] - v[i], r, s.ev_gate).fused for i in range(3)]
            if all(fused):
                self._last_ev_vel = t
        if ctl & EV_YAW and math.isfinite(yaw):
            self._fuse_ev_yaw(t, yaw)

    def _fuse_ev_yaw(self, t: float, yaw: float) -> None:
        """ψ_ev against the ZYX yaw of the estimate, ψ = atan2(R₁₀, R₀₀). With q = exp(δθ) q̂
        (δR = [δθ]× R): δψ = δθ_z − R₂₀ (R₀₀ δθ_x + R₁₀ δθ_y) / (R₀₀² + R₁₀²)."""
        kf, s, st = self.kf, self.settings, self.status
        R = rotmat(kf.q)
        r00, r10, r20 = R[0][0], R[1][0], R[2][0]
        h2 = r00 * r00 + r10 * r10
        if not h2 > 1e-6:  # pitched ±90°: the yaw is undefined
            return
        innov = wrap_pi(yaw - math.atan2(r10, r00))
        h = ((TH, -r20 * r00 / h2), (TH + 1, -r20 * r10 / h2), (TH + 2, 1.0))
        f = kf.fuse(h, innov, s.eva_noise ** 2, s.ev_gate)
        st.ev_yaw_ratio = f.ratio
        st.heading_innov = innov
        if f.fused:
            self._last_ev_yaw = t
            self._ev_yaw_reject_since = None
        elif self._ev_yaw_reject_since is None:
            self._ev_yaw_reject_since = t
        elif t - self._ev_yaw_reject_since > s.rst_tout:  # yaw inconsistent: reset it to EV
            self.faults.forced_reset(FAULT_EV, t)
            kf.inject()
            kf.reset_yaw(innov, s.eva_noise)
            self.out.shift(qexp((0.0, 0.0, innov)), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
            st.yaw_reset_count += 1
            st.yaw_reset_delta = innov
            self._ev_yaw_reject_since = None
            self._last_ev_yaw = t

    def _reset_to_ev(self, t: float, pos: Vec3, vel: Vec3) -> None:
        """Position (and velocity with EV velocity on) reset to the vision sample."""
        kf, s, st = self.kf, self.settings, self.status
        kf.inject()
        d = kf.reset_position((pos[0], pos[1]), pos[2] if self._ev & EV_VPOS else None,
                              s.evp_noise, s.evp_noise)
        dv = (0.0, 0.0, 0.0)
        if self._ev & EV_VEL and math.isfinite(vel[0] + vel[1] + vel[2]):
            v0 = kf.v
            kf.reset_velocity(vel, s.evv_noise)
            dv = (vel[0] - v0[0], vel[1] - v0[1], vel[2] - v0[2])
        self.out.shift(None, dv, d)
        st.pos_reset_count += 1
        st.pos_reset_delta = d
        self._ev_reject_since = None
        self._last_ev_pos = t
