"""`autopilot.control.mixer.Mixer` for N worlds: Remark 1's inverse with the saturation priority
thrust > yaw > roll/pitch, and the achieved wrench through the exact eqs. (2)–(3).

The small-angle inverse only (`exact_mixer` false): the exact form's fixed-point iteration stops
at a different pass per world, which this module does not batch (a controller with
`exact_mixer` true is refused by `BatchController`). `combined_tilt` is per world.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from autopilot.control.airframe import AirframeModel
from autopilot.control.mixer import SAT_PITCH, SAT_ROLL, SAT_THRUST_LOWER, SAT_THRUST_UPPER, SAT_YAW

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


@dataclass
class BatchMix:
    """The mixer's output per world (the fields of `MixResult`, arrays of N)."""

    omega1: F64
    omega2: F64
    delta_cx: F64
    delta_cy: F64
    thrust: F64  # Tz achieved [N]
    tau_phi: F64  # Γa achieved [N·m]
    tau_theta: F64
    tau_psi: F64
    mask: I64  # SAT_* bits


def _col(vals: Sequence[float]) -> F64:
    return np.array(vals, dtype=np.float64)


class BatchMixer:
    """The inverse input map with limits for N airframes (one per world)."""

    def __init__(self, airframes: Sequence[AirframeModel], combined_tilt: Sequence[bool]) -> None:
        a = airframes
        self.ka = _col([x.kappa_alpha for x in a])
        self.kb = _col([x.kappa_beta for x in a])
        self.g1 = _col([x.gamma1 for x in a])
        self.g2 = _col([x.gamma2 for x in a])
        self.d = _col([x.d for x in a])
        self.w2min = _col([x.omega_min * x.omega_min for x in a])
        self.w2max = _col([x.omega_max * x.omega_max for x in a])
        self.dmax = _col([x.delta_max for x in a])
        self.combined = np.array(combined_tilt, dtype=bool)
        self.any_combined = bool(self.combined.any())

    def _rotors(self, tz: F64, tpsi: F64, kb: F64) -> tuple[F64, F64, I64]:
        """Ω1², Ω2² and the mask of `Mixer._rotors`."""
        ka, g1, g2 = self.ka, self.g1, self.g2
        lo, hi = self.w2min, self.w2max
        tmax = (ka + kb) * hi
        tmin = (ka + kb) * lo
        up = tz > tmax
        low = ~up & ~(tz >= tmin)
        tz = np.where(up, tmax, np.where(low, tmin, tz))
        mask = np.where(up, SAT_THRUST_UPPER, 0) | np.where(low, SAT_THRUST_LOWER, 0)
        D = ka * g2 + kb * g1  # D = κα γ2 + κβ γ1
        ymin = np.maximum((D * lo - g2 * tz) / kb, (g1 * tz - D * hi) / ka)
        ymax = np.minimum((D * hi - g2 * tz) / kb, (g1 * tz - D * lo) / ka)
        yh = tpsi > ymax
        yl = ~yh & (tpsi < ymin)
        tpsi = np.where(yh, ymax, np.where(yl, ymin, tpsi))
        mask = mask | np.where(yh | yl, SAT_YAW, 0)
        w1 = (g2 * tz + kb * tpsi) / D  # Ω1² (corrected sign)
        w2 = (g1 * tz - ka * tpsi) / D  # Ω2²
        return np.clip(w1, lo, hi), np.clip(w2, lo, hi), mask

    def mix(self, tz: F64, tphi: F64, ttheta: F64, tpsi: F64) -> BatchMix:
        """`Mixer._mix` (small-angle inverse) per world."""
        kb0 = self.kb
        dkb = self.d * kb0
        dmax = self.dmax
        w1, w2, mask = self._rotors(tz, tpsi, kb0)
        dcx = -tphi / (dkb * w2)  # δcx = −τφ/(d κβ Ω2²)
        dcy = ttheta / (dkb * w2)  # δcy = τθ/(d κβ Ω2²)
        rs = (dcx > dmax) | (dcx < -dmax)
        ps = (dcy > dmax) | (dcy < -dmax)
        dcx = np.clip(dcx, -dmax, dmax)
        dcy = np.clip(dcy, -dmax, dmax)
        mask = mask | np.where(rs, SAT_ROLL, 0) | np.where(ps, SAT_PITCH, 0)
        if self.any_combined:
            n2 = dcx * dcx + dcy * dcy
            c = self.combined & (n2 > dmax * dmax)
            k = dmax / np.sqrt(np.where(c, n2, 1.0))
            dcx = np.where(c, dcx * k, dcx)
            dcy = np.where(c, dcy * k, dcy)
            mask = mask | np.where(c, SAT_ROLL | SAT_PITCH, 0)
        sx = np.sin(dcx)
        cx = np.cos(dcx)
        tz_a = self.ka * w1 + kb0 * cx * np.cos(dcy) * w2
        tphi_a = -dkb * sx * w2
        ttheta_a = dkb * np.sin(dcy) * cx * w2
        tpsi_a = self.g1 * w1 - self.g2 * w2
        return BatchMix(np.sqrt(w1), np.sqrt(w2), dcx, dcy, tz_a, tphi_a, ttheta_a, tpsi_a, mask)
