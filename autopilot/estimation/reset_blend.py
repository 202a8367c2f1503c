"""References shifted by the estimator's resets, then blended back (docs/estimation.md, "Resets").

Why: a reset steps the estimate by Δ (the GPS returning after an outage, a GPS jump, a yaw
reset). Left alone, the tracking error steps by Δ and so do the commands. Instead the reference
handed to the controller is shifted by the same Δ at the reset (the error does not change) and
the shift is blended back to zero over COM_RST_BLEND_T with a quintic smoothstep, whose first
and second derivatives (added to the reference's velocity and acceleration) are zero at both
ends: the vehicle returns to the true path without a step in velocity or acceleration.
"""

from __future__ import annotations

from autopilot.control.types import Reference
from autopilot.estimation.status import EstimatorStatus

Vec3 = tuple[float, float, float]


class ResetBlender:
    def __init__(self, status: EstimatorStatus, blend_s: float = 3.0) -> None:
        self.status = status
        self.blend_s = blend_s
        self._pos_n = 0
        self._yaw_n = 0
        self._dp: Vec3 = (0.0, 0.0, 0.0)  # shift left at the start of the current blend
        self._dyaw = 0.0
        self._t0 = 0.0
        self.active = False

    def _remaining(self, t: float) -> tuple[float, float, float]:
        """(share of the shift left, its rate [1/s], its second derivative [1/s²])."""
        T = self.blend_s
        s = (t - self._t0) / T
        if s >= 1.0:
            return 0.0, 0.0, 0.0
        s2 = s * s
        return (1.0 - s2 * s * (10.0 - 15.0 * s + 6.0 * s2),
                -30.0 * s2 * (1.0 - s) ** 2 / T, -60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (T * T))

    def apply(self, t: float, ref: Reference) -> Reference:
        """The reference the controller should track at t (the same object when no shift)."""
        st = self.status
        if st.pos_reset_count != self._pos_n or st.yaw_reset_count != self._yaw_n:
            w, _, _ = self._remaining(t) if self.active else (0.0, 0.0, 0.0)
            dp, dy = self._dp, self._dyaw
            dp = (w * dp[0], w * dp[1], w * dp[2])  # what is still shifted, plus the new step
            dy *= w
            if st.pos_reset_count != self._pos_n:
                d = st.pos_reset_delta
                dp = (dp[0] + d[0], dp[1] + d[1], dp[2] + d[2])
                self._pos_n = st.pos_reset_count
            if st.yaw_reset_count != self._yaw_n:
                dy += st.yaw_reset_delta
                self._yaw_n = st.yaw_reset_count
            self._dp, self._dyaw, self._t0, self.active = dp, dy, t, True
        if not self.active:
            return ref
        w, wd, wdd = self._remaining(t)
        if w == 0.0:
            self.active = False
            return ref
        dp, dy = self._dp, self._dyaw
        p, v, a = ref.pos, ref.vel, ref.acc
        return Reference((p[0] + w * dp[0], p[1] + w * dp[1], p[2] + w * dp[2]),
                         (v[0] + wd * dp[0], v[1] + wd * dp[1], v[2] + wd * dp[2]),
                         (a[0] + wdd * dp[0], a[1] + wdd * dp[1], a[2] + wdd * dp[2]),
                         ref.yaw + w * dy, ref.yaw_rate + wd * dy, ref.yaw_acc + wdd * dy)
