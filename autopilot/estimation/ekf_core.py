"""The error-state Kalman filter at the fusion time horizon (docs/estimation.md, "The filter").

Nominal state: attitude q (body FLU → world NWU), velocity v and position p (NWU, local origin at
home), gyro bias b_g [rad/s], accelerometer bias b_a [m/s²], barometer offset b_b [m]. Error
state (16): δθ (world-frame attitude error), δv, δp, δb_g, δb_a, δb_b; covariance P (16×16).

Why an error state: the attitude error is a 3-vector without the quaternion's norm constraint,
small by construction, so the linearisation holds between fusions; why a world-frame δθ: its
propagation has no rotation term (F_θθ = I), the heading is δθ_z at level.

Prediction from a downsampled IMU sample (Δθ, Δv over Δt, the delta angle / delta velocity a real
IMU driver integrates), per Δt:
    q ← q ⊗ exp(Δθ − b_g Δt);  v ← v + R (Δv − b_a Δt) + g Δt;  p ← p + ½ (v + v⁺) Δt
    δθ⁺ = δθ − R Δt δb_g;  δv⁺ = δv − [R Δv]× δθ − R Δt δb_a;  δp⁺ = δp + Δt δv
Observations are fused one scalar at a time (z = h(x) + H δx + n), each gated by its test ratio
innov² / (gate² · S) ≤ 1 (PX4's EKF2_*_GATE in standard deviations).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.estimation.quat import Quat, Vec3, qexp, qmul, qnorm, qrot, rotmat

N = 16
TH, VE, PO, BG, BA, BB = 0, 3, 6, 9, 12, 15  # first index of each error block
G = 9.80665  # [m/s²], gravity acts along −z (NWU)


@dataclass(slots=True)
class ProcessNoise:
    """PX4 semantics: per-prediction variances (σ·Δt)² of the IMU noise and bias random walks."""

    gyro: float = 0.015  # EKF2_GYR_NOISE [rad/s]
    accel: float = 0.35  # EKF2_ACC_NOISE [m/s²]
    gyro_bias: float = 1e-3  # EKF2_GYR_B_NOISE [rad/s²]
    accel_bias: float = 3e-3  # EKF2_ACC_B_NOISE [m/s³]
    baro_bias: float = 0.005  # EKF2_BARO_BNOISE [m/s]


@dataclass(slots=True)
class Fusion:
    """The outcome of one scalar (or grouped) fusion: innovation, its variance, test ratio."""

    innov: float = 0.0
    var: float = 0.0
    ratio: float = 0.0
    fused: bool = False


def _skew(a: Vec3) -> np.ndarray:
    x, y, z = a
    return np.array(((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0)))


class ErrorStateEkf:
    """The delayed-horizon filter: nominal state + covariance, predict and scalar fusions."""

    def __init__(self, noise: ProcessNoise | None = None) -> None:
        self.noise = noise or ProcessNoise()
        self.q: Quat = (1.0, 0.0, 0.0, 0.0)
        self.v: Vec3 = (0.0, 0.0, 0.0)
        self.p: Vec3 = (0.0, 0.0, 0.0)
        self.bg: Vec3 = (0.0, 0.0, 0.0)
        self.ba: Vec3 = (0.0, 0.0, 0.0)
        self.bb = 0.0
        self.P = np.zeros((N, N))
        self.t = 0.0  # time of the state (the fusion horizon) [s]
        self._dx = np.zeros(N)  # error accumulated by the fusions of one sensor, not yet injected
        self._F = np.eye(N)
        self._q_dt = math.nan
        self._q = np.zeros(N)

    # -- set-up -------------------------------------------------------------------------------
    def initialise(self, t: float, q: Quat, p: Vec3, v: Vec3, bb: float, sig_att: float,
                   sig_pos: Vec3, sig_vel: float, sig_bg: float, sig_ba: float,
                   sig_bb: float) -> None:
        self.t, self.q, self.p, self.v, self.bb = t, qnorm(q), p, v, bb
        self.bg = self.ba = (0.0, 0.0, 0.0)
        d = np.zeros(N)
        d[TH:TH + 3] = sig_att ** 2
        d[VE:VE + 3] = sig_vel ** 2
        d[PO:PO + 3] = np.square(sig_pos)
        d[BG:BG + 3] = sig_bg ** 2
        d[BA:BA + 3] = sig_ba ** 2
        d[BB] = sig_bb ** 2
        self.P = np.diag(d)
        self._dx[:] = 0.0

    # -- prediction ---------------------------------------------------------------------------
    def predict(self, dang: Vec3, dvel: Vec3, dt: float) -> None:
        """Advance by one IMU sample (delta angle [rad], delta velocity [m/s], over dt [s])."""
        bg, ba = self.bg, self.ba
        da = (dang[0] - bg[0] * dt, dang[1] - bg[1] * dt, dang[2] - bg[2] * dt)
        dv = (dvel[0] - ba[0] * dt, dvel[1] - ba[1] * dt, dvel[2] - ba[2] * dt)
        q0 = self.q
        q1 = qnorm(qmul(q0, qexp(da)))
        qm = qnorm((q0[0] + q1[0], q0[1] + q1[1], q0[2] + q1[2], q0[3] + q1[3]))  # mid-interval
        dvw = qrot(qm, dv)
        v0 = self.v
        v1 = (v0[0] + dvw[0], v0[1] + dvw[1], v0[2] + dvw[2] - G * dt)
        p0 = self.p
        h = 0.5 * dt
        self.p = (p0[0] + h * (v0[0] + v1[0]), p0[1] + h * (v0[1] + v1[1]), p0[2] + h * (v0[2] + v1[2]))
        self.v = v1
        self.q = q1
        self.t += dt
        # covariance: P ← F P Fᵀ + Q (F = I + the coupling blocks, written in place)
        R = np.array(rotmat(qm))
        Rdt = R * dt
        F = self._F
        F[TH:TH + 3, BG:BG + 3] = -Rdt
        F[VE:VE + 3, TH:TH + 3] = -_skew(dvw)
        F[VE:VE + 3, BA:BA + 3] = -Rdt
        F[PO, VE] = F[PO + 1, VE + 1] = F[PO + 2, VE + 2] = dt
        P = F @ self.P @ F.T
        P.flat[::N + 1] += self._qdiag(dt)
        self.P = 0.5 * (P + P.T)

    def _qdiag(self, dt: float) -> np.ndarray:
        """The diagonal of Q for a prediction over dt (cached: dt is the constant EKF period)."""
        if dt != self._q_dt:
            n = self.noise
            q = np.zeros(N)
            q[TH:TH + 3] = (n.gyro * dt) ** 2
            q[VE:VE + 3] = (n.accel * dt) ** 2
            q[BG:BG + 3] = n.gyro_bias ** 2 * dt
            q[BA:BA + 3] = n.accel_bias ** 2 * dt
            q[BB] = n.baro_bias ** 2 * dt
            self._q_dt, self._q = dt, q
        return self._q

    # -- fusion -------------------------------------------------------------------------------
    def fuse(self, h: tuple[tuple[int, float], ...], innov: float, r: float, gate: float,
             force: bool = False) -> Fusion:
        """Fuse one scalar observation with sparse H (index, coefficient) and innovation
        z − h(x̂) (computed from the nominal state: the accumulated error δx is added here).
        Rejected when its test ratio exceeds 1, unless `force`."""
        P = self.P
        dx = self._dx
        innov = float(innov - sum(c * dx[i] for i, c in h))
        ph = sum(c * P[:, i] for i, c in h)
        s = float(sum(c * ph[i] for i, c in h) + r)
        out = Fusion(innov, s, innov * innov / (gate * gate * s) if s > 0 else math.inf)
        if not (s > 0.0) or (out.ratio > 1.0 and not force):
            return out
        k = ph / s
        dx += k * innov
        self.P = P - np.outer(k, ph)
        out.fused = True
        return out

    def gate_ratio(self, h: tuple[tuple[int, float], ...], innov: float, r: float,
                   gate: float) -> float:
        """The test ratio of an observation without fusing it (to gate a group together)."""
        P = self.P
        innov = float(innov - sum(c * self._dx[i] for i, c in h))
        s = float(sum(c * sum(c2 * P[j, i] for j, c2 in h) for i, c in h) + r)
        return innov * innov / (gate * gate * s) if s > 0 else math.inf

    def inject(self) -> None:
        """Move the accumulated error into the nominal state (after one sensor's fusions)."""
        if not self._dx.any():
            return
        dx = self._dx.tolist()  # plain floats: the estimate goes into logs and messages
        self.q = qnorm(qmul(qexp((dx[0], dx[1], dx[2])), self.q))
        self.v = (self.v[0] + dx[3], self.v[1] + dx[4], self.v[2] + dx[5])
        self.p = (self.p[0] + dx[6], self.p[1] + dx[7], self.p[2] + dx[8])
        self.bg = (self.bg[0] + dx[9], self.bg[1] + dx[10], self.bg[2] + dx[11])
        self.ba = (self.ba[0] + dx[12], self.ba[1] + dx[13], self.ba[2] + dx[14])
        self.bb += dx[15]
        self._dx[:] = 0.0
        self.P = 0.5 * (self.P + self.P.T)

    # -- resets -------------------------------------------------------------------------------
    def reset_position(self, xy: tuple[float, float] | None, z: float | None,
                       sig_xy: float, sig_z: float) -> Vec3:
        """Set the horizontal and/or vertical position (a GPS jump, the end of an outage); its
        correlations cleared. Returns the step Δp applied."""
        p = self.p
        nx, ny = xy if xy is not None else (p[0], p[1])
        nz = z if z is not None else p[2]
        d = (nx - p[0], ny - p[1], nz - p[2])
        self.p = (nx, ny, nz)
        for i, on, s in ((PO, xy is not None, sig_xy), (PO + 1, xy is not None, sig_xy),
                         (PO + 2, z is not None, sig_z)):
            if on:
                self.P[i, :] = 0.0
                self.P[:, i] = 0.0
                self.P[i, i] = s * s
        return d

    def reset_velocity(self, v: Vec3, sig: float) -> None:
        self.v = v
        for i in range(VE, VE + 3):
            self.P[i, :] = 0.0
            self.P[:, i] = 0.0
            self.P[i, i] = sig * sig

    def reset_yaw(self, dpsi: float, sig: float) -> None:
        """Turn the attitude by dpsi about the world z axis (a yaw reset), its variance set."""
        self.q = qnorm(qmul(qexp((0.0, 0.0, dpsi)), self.q))
        i = TH + 2
        self.P[i, :] = 0.0
        self.P[:, i] = 0.0
        self.P[i, i] = sig * sig

    # -- health -------------------------------------------------------------------------------
    def variances(self) -> np.ndarray:
        return np.diag(self.P)

    def healthy(self) -> bool:
        """Finite state and a covariance that has not blown up (divergence check)."""
        d = np.diag(self.P)
        return bool(np.all(np.isfinite(d)) and np.all(d >= -1e-9) and math.isfinite(self.p[0] + self.v[0] + self.q[0]))
