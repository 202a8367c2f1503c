"""Land detector: has the vehicle come to rest on the ground? (docs/safety.md, "Land detector")

From the estimate and the controller's thrust only (no contact sensor), in PX4's multicopter
stages, each a condition that must hold without a break (a hysteresis that sets after its
time and clears at once), so an impact's spike in the estimated velocity only restarts the
count, and a slow hover or a single quiet sample is not a landing:

- ground contact: no horizontal motion (|v_xy| < LND_VXY_MAX), near the ground (below
  LND_ALT_MAX above home), and either low thrust (Tz < LND_THR_FRAC × hover: the descending
  reference keeps pushing the thrust down once the ground carries the weight) with no vertical
  motion (|v_z| < LND_VZ_MAX), or PX4's "hit ground": the reference descends (faster than
  1.1 × LND_VZ_MAX) and the vehicle does not (|v_z| below half of 0.9 × that descent speed, at
  most LND_VZ_MAX), which holds at touchdown before the thrust has come down (a slow descent
  lands on nearly hover thrust);
- maybe landed: ground contact for LND_TRIG_T / 3, and no rotation (|Ω| < 0.35 rad/s, PX4's
  LNDMC_ROT_MAX of 20°/s);
- landed: maybe landed for the rest of LND_TRIG_T (2/3 of it).

So a touchdown is landed LND_TRIG_T after the estimate has settled. The opposite transition,
ground → air, is decided by the commander when it starts a take-off, because on the ground an
idling vehicle may show any thrust.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]


@dataclass
class LandDetectorConfig:
    vz_max: float = 0.25  # LND_VZ_MAX [m/s]
    vxy_max: float = 0.5  # LND_VXY_MAX [m/s]
    thrust_frac: float = 0.8  # LND_THR_FRAC (of hover thrust)
    alt_max: float = 0.5  # LND_ALT_MAX [m] above home
    trigger_time: float = 0.5  # LND_TRIG_T [s]
    rot_max: float = 0.35  # [rad/s] no rotation below this (PX4's LNDMC_ROT_MAX, 20°/s; not a parameter)


class LandDetector:
    def __init__(self, cfg: LandDetectorConfig | None = None) -> None:
        self.cfg = cfg or LandDetectorConfig()
        self._contact_since = math.nan  # onset of ground contact (NaN: no contact)
        self._still_since = math.nan  # onset of no rotation (within a ground contact)
        self.ground_contact = False  # the stages of the last update (the flight log)
        self.maybe_landed = False
        self.landed = False

    def configure(self, cfg: LandDetectorConfig) -> None:
        """New thresholds (the LND_* parameters changed)."""
        self.cfg = cfg

    def reset(self) -> None:
        self._contact_since = self._still_since = math.nan
        self.ground_contact = self.maybe_landed = self.landed = False

    def conditions(self, alt_rel: float, vel: Vec3, thrust: float, hover_thrust: float) -> bool:
        """The ground-contact conditions (arming reads the motion part of them)."""
        c = self.cfg
        return (
            abs(vel[2]) < c.vz_max
            and (vel[0] * vel[0] + vel[1] * vel[1]) < c.vxy_max * c.vxy_max
            and thrust < c.thrust_frac * hover_thrust
            and alt_rel < c.alt_max
        )

    def update(self, t: float, alt_rel: float, vel: Vec3, thrust: float,
               hover_thrust: float, rates: Vec3 = (0.0, 0.0, 0.0), ref_vz: float = 0.0,
               vxy_valid: bool = True) -> bool:
        """True once landed (the three stages held for LND_TRIG_T in all); `ref_vz` is the
        reference's vertical velocity [m/s, up] (the "hit ground" contact); without a valid
        horizontal velocity (`vxy_valid` False: the estimator dead-reckons) the horizontal test is
        left out, as PX4's detector does: an unaided velocity drifts once the gear carries the
        vehicle, and the landing was never detected."""
        c = self.cfg  # runs every airborne tick: plain comparisons
        vz = abs(vel[2])
        contact = ((not vxy_valid or (vel[0] * vel[0] + vel[1] * vel[1]) < c.vxy_max * c.vxy_max)
                   and alt_rel < c.alt_max)
        if contact:
            if thrust < c.thrust_frac * hover_thrust:
                contact = vz < c.vz_max
            else:  # hit ground: pushed down, not moving down (PX4's threshold, half the descent)
                contact = ref_vz < -1.1 * c.vz_max and vz < min(c.vz_max, 0.45 * -ref_vz)
        if not contact:
            if self.ground_contact or self._contact_since == self._contact_since:
                self.reset()
            return False
        if self._contact_since != self._contact_since:
            self._contact_since = t
        self.ground_contact = True
        p, q, r = rates
        if not p * p + q * q + r * r < c.rot_max * c.rot_max:
            self._still_since = math.nan
            self.maybe_landed = self.landed = False
            return False
        if self._still_since != self._still_since:
            self._still_since = t
        third = c.trigger_time / 3.0
        # maybe landed from the later of: contact held a third of LND_TRIG_T, no rotation
        onset = max(self._contact_since + third, self._still_since)
        self.maybe_landed = t >= onset
        self.landed = t - onset >= c.trigger_time - third
        return self.landed
