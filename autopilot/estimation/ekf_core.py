"""The error-state Kalman filter at the fusion time horizon (docs/estimation.md, "The filter").

Nominal state: attitude q (body FLU → world NWU), velocity v and position p (NWU, local origin at
home), gyro bias b_g [rad/s], accelerometer bias b_a [m/s²], barometer offset b_b [m], the
earth magnetic field m_e (world NWU) and the magnetometer's body bias m_b [gauss] (PX4's mag_I,
mag_B: fused by the 3-axis magnetometer fusion, mag3d.py; random walks, untouched otherwise),
and the GPS receiver's correlated position error b_p [m] (NWU; ours, not PX4's: a first-order
Gauss–Markov process of time constant `gps_b_tau` and stationary variances `gps_b_var_h/_v`,
the part of the receiver's eph/epv above EKF2_GPS_P_NOISE; fused as z = p + b_p + white noise,
so the reported position σ includes the error the receiver's solution wanders by, which
fused as white noise it did not: docs/estimation.md, "Consistency"). With no correlated part
(eph at or below the floor, or the time constant 0) b_p stays 0 with zero variance, and the
filter is the one without it.
Error state (25): δθ (world-frame attitude error), δv, δp, δb_g, δb_a, δb_b, δm_e, δm_b, δb_p;
covariance P (25×25).

Why an error state: the attitude error is a 3-vector without the quaternion's norm constraint,
small by construction, so the linearisation holds between fusions; why a world-frame δθ: its
propagation has no rotation term (F_θθ = I), the heading is δθ_z at level.

Prediction from a downsampled IMU sample (Δθ, Δv over Δt, the delta angle / delta velocity a real
IMU driver integrates), per Δt:
    q ← q ⊗ exp(Δθ − b_g Δt);  v ← v + R (Δv − b_a Δt) + g Δt;  p ← p + ½ (v + v⁺) Δt
    δθ⁺ = δθ − R Δt δb_g;  δv⁺ = δv − [R Δv]× δθ − R Δt δb_a;  δp⁺ = δp + Δt δv
    b_p ← a b_p, δb_p⁺ = a δb_p + w, a = exp(−Δt/τ), Var w = σ_b² (1 − a²)
Observations are fused one scalar at a time (z = h(x) + H δx + n), each gated by its test ratio
innov² / (gate² · S) ≤ 1 (PX4's EKF2_*_GATE in standard deviations).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from autopilot.estimation.quat import Quat, Vec3, qexp, qmul, qnorm, qrot, rotmat

N: Final = 25
# first index of each error block
TH: Final = 0
VE: Final = 3
PO: Final = 6
BG: Final = 9
BA: Final = 12
BB: Final = 15
ME: Final = 16  # earth field, world NWU [gauss]
MB: Final = 19  # magnetometer body bias, FLU [gauss]
GB: Final = 22  # GPS position error (correlated part), world NWU [m]
G: Final = 9.80665  # [m/s²], gravity acts along −z (NWU)
#: a numpy float64 array (Any: mypyc's build environment has no numpy to type it with)
Mat = Any


@dataclass(slots=True)
class ProcessNoise:
    """PX4 semantics: per-prediction variances (σ·Δt)² of the IMU noise and bias random walks."""

    gyro: float = 0.015  # EKF2_GYR_NOISE [rad/s]
    accel: float = 0.35  # EKF2_ACC_NOISE [m/s²]
    gyro_bias: float = 1e-3  # EKF2_GYR_B_NOISE [rad/s²]
    accel_bias: float = 3e-3  # EKF2_ACC_B_NOISE [m/s³]
    baro_bias: float = 0.005  # EKF2_BARO_BNOISE [m/s]
    mag_earth: float = 1e-3  # EKF2_MAG_E_NOISE [gauss/s] (PX4: (σ Δt)² per prediction)
    mag_body: float = 1e-4  # EKF2_MAG_B_NOISE [gauss/s]


class Fusion:
    """The outcome of one scalar (or grouped) fusion: innovation, its variance, test ratio.

    A plain class, not a dataclass: one is built per fusion, and the compiled build calls a
    dataclass's generated `__init__` as interpreted Python (docs/benchmarks.md)."""

    def __init__(self, innov: float = 0.0, var: float = 0.0, ratio: float = 0.0,
                 fused: bool = False) -> None:
        self.innov = innov
        self.var = var
        self.ratio = ratio
        self.fused = fused


def _flat_index(r0: int, c0: int) -> list[int]:
    """Flat indices into an N×N row-major matrix of the 3×3 block at (r0, c0)."""
    return [(r0 + i) * N + c0 + j for i in range(3) for j in range(3)]


#: where `predict` writes the coupling blocks of F (−R Δt, −[R Δv]×, −R Δt, then Δt on δp/δv),
#: in the order of the values it writes
_F_INDEX = (_flat_index(TH, BG) + _flat_index(VE, TH) + _flat_index(VE, BA)
            + [(PO + i) * N + VE + i for i in range(3)])


class ErrorStateEkf:
    """The delayed-horizon filter: nominal state + covariance, predict and scalar fusions.

    P is a numpy N×N (its F P Fᵀ is two BLAS products); the error δx accumulated between
    injections, the innovations and the gains are plain floats. The numpy calls per prediction
    and fusion are few (each costs about a microsecond whatever its size): F is written by one
    scatter, the products go into arrays kept for them, and Q is added through a view of the
    diagonal (docs/estimation.md, "Cost")."""

    def __init__(self, noise: ProcessNoise | None = None) -> None:
        self.noise = noise or ProcessNoise()
        self.q: Quat = (1.0, 0.0, 0.0, 0.0)
        self.v: Vec3 = (0.0, 0.0, 0.0)
        self.p: Vec3 = (0.0, 0.0, 0.0)
        self.bg: Vec3 = (0.0, 0.0, 0.0)
        self.ba: Vec3 = (0.0, 0.0, 0.0)
        self.bb = 0.0
        self.me: Vec3 = (0.0, 0.0, 0.0)
        self.mb: Vec3 = (0.0, 0.0, 0.0)
        self.bp: Vec3 = (0.0, 0.0, 0.0)  # the GPS position error b_p
        # its Gauss–Markov time constant [s] (0: no correlated error) and stationary variances
        # [m²] horizontal / vertical (`set_gps_bias`, from each fix's eph/epv)
        self.gps_b_tau = 0.0
        self.gps_b_var_h = 0.0
        self.gps_b_var_v = 0.0
        # |each gyro bias axis| learnt at most this (PX4's EKF2_GYR_B_LIM): a larger rate offset
        # is a gyro fault the heading innovations must show, not a bias to absorb
        self.bg_lim = math.inf
        self.P: Mat = np.zeros((N, N))
        self.t = 0.0  # time of the state (the fusion horizon) [s]
        self._dx: list[float] = [0.0] * N  # error accumulated by one sensor's fusions, not yet injected
        self._F: Mat = np.eye(N)
        self._F_flat: Mat = self._F.reshape(-1)  # a view: writing it writes F
        self._F_T: Mat = self._F.T  # a view, follows F
        self._F_index = np.array(_F_INDEX)
        self._FP: Mat = np.zeros((N, N))  # F P
        self._FPF: Mat = np.zeros((N, N))  # F P Fᵀ (+ Q on the diagonal)
        self._FPF_T: Mat = self._FPF.T
        self._FPF_diag: Mat = self._FPF.reshape(-1)[::N + 1]  # a view of its diagonal
        self._q_dt = math.nan
        self._q_bh = self._q_bv = 0.0  # the b_p variances `_q` was computed with
        self._q: Mat = np.zeros(N)

    # -- set-up -------------------------------------------------------------------------------
    def initialise(self, t: float, q: Quat, p: Vec3, v: Vec3, bb: float, sig_att: float,
                   sig_pos: Vec3, sig_vel: float, sig_bg: float, sig_ba: float,
                   sig_bb: float, me: Vec3 = (0.0, 0.0, 0.0), sig_me: float = 0.0,
                   mb: Vec3 = (0.0, 0.0, 0.0), sig_mb: float = 0.0) -> None:
        self.t, self.q, self.p, self.v, self.bb = t, qnorm(q), p, v, bb
        self.bg = self.ba = (0.0, 0.0, 0.0)
        self.me, self.mb = me, mb
        self.bp = (0.0, 0.0, 0.0)  # its variance from the next fix (`set_gps_bias`)
        d = np.zeros(N)
        d[TH:TH + 3] = sig_att ** 2
        d[VE:VE + 3] = sig_vel ** 2
        d[PO:PO + 3] = np.square(sig_pos)
        d[BG:BG + 3] = sig_bg ** 2
        d[BA:BA + 3] = sig_ba ** 2
        d[BB] = sig_bb ** 2
        d[ME:ME + 3] = sig_me ** 2
        d[MB:MB + 3] = sig_mb ** 2
        self.P = np.diag(d)
        self._dx = [0.0] * N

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
        # covariance: P ← F P Fᵀ + Q, F = I + the coupling blocks (−R Δt twice, −[R Δv]×)
        r0, r1, r2 = rotmat(qm)
        a0, a1, a2 = -(r0[0] * dt), -(r0[1] * dt), -(r0[2] * dt)
        b0, b1, b2 = -(r1[0] * dt), -(r1[1] * dt), -(r1[2] * dt)
        c0, c1, c2 = -(r2[0] * dt), -(r2[1] * dt), -(r2[2] * dt)
        x, y, z = dvw
        self._F_flat[self._F_index] = [
            a0, a1, a2, b0, b1, b2, c0, c1, c2,
            -0.0, z, -y, -z, -0.0, x, y, -x, -0.0,  # −[R Δv]× (its zeros negated too)
            a0, a1, a2, b0, b1, b2, c0, c1, c2,
            dt, dt, dt]
        FPF = self._FPF
        np.matmul(self._F, self.P, out=self._FP)
        np.matmul(self._FP, self._F_T, out=FPF)
        diag = self._FPF_diag
        np.add(diag, self._qdiag(dt), out=diag)
        P = np.add(FPF, self._FPF_T)
        P *= 0.5
        self.P = P

    def _qdiag(self, dt: float) -> Mat:
        """The diagonal of Q for a prediction over dt (kept for the next one: dt is the EKF
        period, give or take the last bit of the summed IMU intervals)."""
        bh, bv = self.gps_b_var_h, self.gps_b_var_v
        if dt != self._q_dt or bh != self._q_bh or bv != self._q_bv:
            n = self.noise
            a, v = (n.gyro * dt) ** 2, (n.accel * dt) ** 2
            g, b, z = n.gyro_bias ** 2 * dt, n.accel_bias ** 2 * dt, n.baro_bias ** 2 * dt
            e, m = (n.mag_earth * dt) ** 2, (n.mag_body * dt) ** 2
            tau = self.gps_b_tau
            ab = math.exp(-dt / tau) if tau > 0.0 else 1.0  # b_p's decay per prediction
            for i in range(GB, GB + 3):
                self._F[i, i] = ab
            wb = 1.0 - ab * ab
            self._q_dt, self._q_bh, self._q_bv = dt, bh, bv
            self._q = np.array((a, a, a, v, v, v, 0.0, 0.0, 0.0, g, g, g, b, b, b, z,
                                e, e, e, m, m, m, bh * wb, bh * wb, bv * wb))
        return self._q

    # -- fusion -------------------------------------------------------------------------------
    def fuse(self, h: tuple[tuple[int, float], ...], innov: float, r: float, gate: float,
             force: bool = False) -> Fusion:
        """Fuse one scalar observation with sparse H (index, coefficient) and innovation
        z − h(x̂) (computed from the nominal state: the accumulated error δx is added here).
        Rejected when its test ratio exceeds 1, unless `force`."""
        P = self.P
        dx = self._dx
        hdx = 0.0
        for i, c in h:
            hdx = hdx + c * dx[i]
        innov = innov - hdx
        ph = [0.0] * N  # P Hᵀ
        for i, c in h:
            col: list[float] = P[:, i].tolist()
            for j in range(N):
                ph[j] = ph[j] + c * col[j]
        s = 0.0
        for i, c in h:
            s = s + c * ph[i]
        s = s + r
        out = Fusion(innov, s, innov * innov / (gate * gate * s) if s > 0 else math.inf)
        if not (s > 0.0) or (out.ratio > 1.0 and not force):
            return out
        k = [0.0] * N
        for j in range(N):
            kj = ph[j] / s
            k[j] = kj
            dx[j] = dx[j] + kj * innov
        kph = np.multiply.outer(k, ph)
        self.P = np.subtract(P, kph, out=kph)
        out.fused = True
        return out

    def gate_ratio(self, h: tuple[tuple[int, float], ...], innov: float, r: float,
                   gate: float) -> float:
        """The test ratio of an observation without fusing it (to gate a group together)."""
        P = self.P
        dx = self._dx
        hdx = 0.0
        for i, c in h:
            hdx = hdx + c * dx[i]
        innov = innov - hdx
        s = 0.0
        for i, c in h:
            hp = 0.0
            for j, c2 in h:
                pji: float = P[j, i]
                hp = hp + c2 * pji
            s = s + c * hp
        s = s + r
        # (a Python float: in the pure build P's elements are numpy scalars, and a numpy bool
        # of `ratio > 1` is no integer to the ULog's record packer)
        return float(innov * innov / (gate * gate * s)) if s > 0 else math.inf

    def inject(self) -> None:
        """Move the accumulated error into the nominal state (after one sensor's fusions)."""
        dx = self._dx
        zero = True
        for e in dx:
            if e != 0.0:  # (NaN too, as numpy's any())
                zero = False
                break
        if zero:
            return
        self.q = qnorm(qmul(qexp((dx[0], dx[1], dx[2])), self.q))
        self.v = (self.v[0] + dx[3], self.v[1] + dx[4], self.v[2] + dx[5])
        self.p = (self.p[0] + dx[6], self.p[1] + dx[7], self.p[2] + dx[8])
        lim = self.bg_lim
        self.bg = (min(lim, max(-lim, self.bg[0] + dx[9])), min(lim, max(-lim, self.bg[1] + dx[10])),
                   min(lim, max(-lim, self.bg[2] + dx[11])))
        self.ba = (self.ba[0] + dx[12], self.ba[1] + dx[13], self.ba[2] + dx[14])
        self.bb += dx[15]
        self.me = (self.me[0] + dx[16], self.me[1] + dx[17], self.me[2] + dx[18])
        self.mb = (self.mb[0] + dx[19], self.mb[1] + dx[20], self.mb[2] + dx[21])
        self.bp = (self.bp[0] + dx[22], self.bp[1] + dx[23], self.bp[2] + dx[24])
        self._dx = [0.0] * N
        P = self.P
        S = np.add(P, P.T)
        S *= 0.5
        self.P = S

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

    def set_gps_bias(self, var_h: float, var_v: float) -> None:
        """The stationary variances of b_p [m²] from the fix being fused: its process noise;
        an axis that had none (zero variance) starts from them, uncorrelated."""
        self.gps_b_var_h, self.gps_b_var_v = var_h, var_v
        P = self.P
        for i, var in ((GB, var_h), (GB + 1, var_h), (GB + 2, var_v)):
            pii: float = P[i, i]
            if var > 0.0 and pii <= 0.0:
                P[i, i] = var

    def reset_gps_bias(self, xy: bool, z: bool) -> None:
        """b_p set to 0 on the axes whose position was just reset to a fix (`reset_position`):
        the position then carries the fix's whole error, of which b_p is the correlated part
        (Var δp = σ_w² + σ_b², Var δb_p = σ_b², Cov = −σ_b²: p = z − b_p − w)."""
        bp = self.bp
        self.bp = (0.0 if xy else bp[0], 0.0 if xy else bp[1], 0.0 if z else bp[2])
        P = self.P
        for k, on, var in ((0, xy, self.gps_b_var_h), (1, xy, self.gps_b_var_h), (2, z, self.gps_b_var_v)):
            if on:
                i = GB + k
                P[i, :] = 0.0
                P[:, i] = 0.0
                P[i, i] = var
                P[PO + k, i] = P[i, PO + k] = -var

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

    def reset_mag(self, me: Vec3, sig_me: float, mb: Vec3, sig_mb: float) -> None:
        """Set the earth field and the body bias states, their correlations cleared (the start
        of 3-axis fusion, a yaw reset: PX4's resetMagStates)."""
        self.me, self.mb = me, mb
        for i in range(ME, MB + 3):
            self.P[i, :] = 0.0
            self.P[:, i] = 0.0
            self.P[i, i] = (sig_me if i < MB else sig_mb) ** 2

    # -- health -------------------------------------------------------------------------------
    def variances(self) -> Mat:
        return np.diag(self.P)

    def diagonal(self) -> list[float]:
        """The variances of the error state, as floats."""
        d: list[float] = self.P.diagonal().tolist()
        return d

    def healthy(self, diag: list[float] | None = None) -> bool:
        """Finite state and a covariance that has not blown up (divergence check); `diag`:
        P's diagonal if the caller has it already."""
        for x in diag if diag is not None else self.diagonal():
            if not (math.isfinite(x) and x >= -1e-9):
                return False
        return math.isfinite(self.p[0] + self.v[0] + self.q[0])
