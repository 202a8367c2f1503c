"""The output predictor: the delayed EKF state brought to the current time for the controller
(docs/estimation.md, "Delays").

Why: the filter runs EKF2_GPS_DELAY behind (at its fusion horizon, where the GPS sample is
valid); the controller needs the state now. The predictor integrates every IMU sample (strapdown,
the EKF's bias estimates removed) from its own state and keeps a record of what it output; after
each filter step it compares the filter's state with the record at the horizon and nudges itself
by a fraction Δt/τ of the difference (a complementary filter with time constants EKF2_TAU_VEL for
attitude and velocity, EKF2_TAU_POS for position), so fusions arrive smoothly, not as steps.

A correction applies to the whole record as well (so the next comparison sees it): instead of
rewriting the record, the sum of corrections C is kept and each entry is stored minus C at the
time it was stored (read back plus today's C); for the attitude the same with rotations.
"""

from __future__ import annotations

from collections import deque

from autopilot.estimation.ekf_core import G
from autopilot.estimation.quat import Quat, Vec3, qexp, qmul, qnorm, qrot, rotvec_between


def _conj(q: Quat) -> Quat:
    return (q[0], -q[1], -q[2], -q[3])


class OutputPredictor:
    def __init__(self, tau_vel: float = 0.25, tau_pos: float = 0.25) -> None:
        self.tau_vel = tau_vel
        self.tau_pos = tau_pos
        self.q: Quat = (1.0, 0.0, 0.0, 0.0)
        self.v: Vec3 = (0.0, 0.0, 0.0)
        self.p: Vec3 = (0.0, 0.0, 0.0)
        self.t = 0.0
        self._cq: Quat = (1.0, 0.0, 0.0, 0.0)  # accumulated attitude correction C_q
        self._cv: Vec3 = (0.0, 0.0, 0.0)
        self._cp: Vec3 = (0.0, 0.0, 0.0)
        self._rec: deque[tuple[float, Quat, Vec3, Vec3]] = deque()
        self.error_pos: Vec3 = (0.0, 0.0, 0.0)  # last filter − output at the horizon
        self.error_vel: Vec3 = (0.0, 0.0, 0.0)

    def reset(self, t: float, q: Quat, v: Vec3, p: Vec3) -> None:
        self.t, self.q, self.v, self.p = t, q, v, p
        self._cq = (1.0, 0.0, 0.0, 0.0)
        self._cv = self._cp = (0.0, 0.0, 0.0)
        self._rec.clear()
        self._store()

    def _store(self) -> None:
        cv, cp = self._cv, self._cp
        v, p = self.v, self.p
        self._rec.append((self.t, qmul(_conj(self._cq), self.q),
                          (v[0] - cv[0], v[1] - cv[1], v[2] - cv[2]),
                          (p[0] - cp[0], p[1] - cp[1], p[2] - cp[2])))

    def step(self, t: float, dang: Vec3, dvel: Vec3, dt: float, bg: Vec3, ba: Vec3) -> None:
        """Integrate one IMU sample (bias-corrected) to time t and record the output."""
        da = (dang[0] - bg[0] * dt, dang[1] - bg[1] * dt, dang[2] - bg[2] * dt)
        dv = (dvel[0] - ba[0] * dt, dvel[1] - ba[1] * dt, dvel[2] - ba[2] * dt)
        q1 = qnorm(qmul(self.q, qexp(da)))
        w = qrot(q1, dv)
        v0 = self.v
        v1 = (v0[0] + w[0], v0[1] + w[1], v0[2] + w[2] - G * dt)
        h = 0.5 * dt
        p = self.p
        self.p = (p[0] + h * (v0[0] + v1[0]), p[1] + h * (v0[1] + v1[1]), p[2] + h * (v0[2] + v1[2]))
        self.v, self.q, self.t = v1, q1, t
        self._store()
        rec = self._rec
        if len(rec) > 2000:  # the filter stopped stepping (never in flight): bound the record
            rec.popleft()

    def _at(self, t_h: float) -> tuple[Quat, Vec3, Vec3] | None:
        """The (corrected) output recorded at time t_h; older entries are dropped."""
        rec = self._rec
        while len(rec) > 1 and rec[1][0] <= t_h + 1e-7:
            rec.popleft()
        if not rec or abs(rec[0][0] - t_h) > 0.05:
            return None
        _t, q, v, p = rec[0]
        cv, cp = self._cv, self._cp
        return (qmul(self._cq, q), (v[0] + cv[0], v[1] + cv[1], v[2] + cv[2]),
                (p[0] + cp[0], p[1] + cp[1], p[2] + cp[2]))

    def correct(self, t_h: float, q: Quat, v: Vec3, p: Vec3, dt: float) -> None:
        """Pull the output towards the filter's state (q, v, p) at its horizon t_h."""
        past = self._at(t_h)
        if past is None:
            return
        q_o, v_o, p_o = past
        kv = min(1.0, dt / self.tau_vel)
        kp = min(1.0, dt / self.tau_pos)
        r = rotvec_between(q, q_o)
        dq = qexp((0.5 * kv * r[0], 0.5 * kv * r[1], 0.5 * kv * r[2]))
        ev = (v[0] - v_o[0], v[1] - v_o[1], v[2] - v_o[2])
        ep = (p[0] - p_o[0], p[1] - p_o[1], p[2] - p_o[2])
        self.error_vel, self.error_pos = ev, ep
        self.shift(dq, (kv * ev[0], kv * ev[1], kv * ev[2]), (kp * ep[0], kp * ep[1], kp * ep[2]))

    def shift(self, dq: Quat | None, dv: Vec3, dp: Vec3) -> None:
        """Apply a correction (or a filter reset) to the output and its whole record."""
        if dq is not None:
            self.q = qnorm(qmul(dq, self.q))
            self._cq = qnorm(qmul(dq, self._cq))
        v, p, cv, cp = self.v, self.p, self._cv, self._cp
        self.v = (v[0] + dv[0], v[1] + dv[1], v[2] + dv[2])
        self._cv = (cv[0] + dv[0], cv[1] + dv[1], cv[2] + dv[2])
        self.p = (p[0] + dp[0], p[1] + dp[1], p[2] + dp[2])
        self._cp = (cp[0] + dp[0], cp[1] + dp[1], cp[2] + dp[2])
