"""Land detector: has the vehicle come to rest on the ground?

From the state only (no contact sensor): low vertical and horizontal speed, low thrust (the
descending reference keeps pushing the thrust down once the ground carries the weight), and
near the ground (height above home). All must hold for a trigger time, so a slow hover or a
single quiet sample is not a landing. The opposite transition, ground → air, is decided by the
commander when it starts a take-off, because on the ground an idling vehicle may show any
thrust.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class LandDetectorConfig:
    vz_max: float = 0.25  # LND_VZ_MAX [m/s]
    vxy_max: float = 0.5  # LND_VXY_MAX [m/s]
    thrust_frac: float = 0.8  # LND_THR_FRAC (of hover thrust)
    alt_max: float = 0.5  # LND_ALT_MAX [m] above home
    trigger_time: float = 0.5  # LND_TRIG_T [s]


class LandDetector:
    def __init__(self, cfg: LandDetectorConfig | None = None) -> None:
        self.cfg = cfg or LandDetectorConfig()
        self._since: float | None = None  # time the conditions started to hold

    def reset(self) -> None:
        self._since = None

    def conditions(self, alt_rel: float, vel: tuple[float, float, float], thrust: float,
                   hover_thrust: float) -> bool:
        c = self.cfg
        return (
            abs(vel[2]) < c.vz_max
            and (vel[0] * vel[0] + vel[1] * vel[1]) < c.vxy_max * c.vxy_max
            and thrust < c.thrust_frac * hover_thrust
            and alt_rel < c.alt_max
        )

    def update(self, t: float, alt_rel: float, vel: tuple[float, float, float], thrust: float,
               hover_thrust: float) -> bool:
        """True once the landed conditions have held for the trigger time."""
        c = self.cfg  # the test of `conditions`, inlined: this runs every airborne tick
        if not (abs(vel[2]) < c.vz_max
                and (vel[0] * vel[0] + vel[1] * vel[1]) < c.vxy_max * c.vxy_max
                and thrust < c.thrust_frac * hover_thrust
                and alt_rel < c.alt_max):
            self._since = None
            return False
        if self._since is None:
            self._since = t
        return t - self._since >= self.cfg.trigger_time
