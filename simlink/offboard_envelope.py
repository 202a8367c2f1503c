"""The Offboard stream's envelope: the largest speeds and accelerations a stream's feed-forward
may ask before the vehicle slows the stream's clock (`autopilot.guidance.stream_timing`).

Why in the contract: a ground station plans its streams within it (``coax-gcs traj`` refuses a
path beyond it unless forced, `gcs_tools.traj_limits`), from the vehicle's own parameters, and
must compute it as the vehicle does without importing the vehicle's code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]
G = 9.81  # [m/s²]


@dataclass(frozen=True)
class StreamEnvelope:
    """The largest speeds and accelerations a stream's feed-forward may ask (all > 0)."""

    v_xy: float  # [m/s]
    v_up: float  # [m/s]
    v_down: float  # [m/s]
    a_xy: float  # [m/s²]
    a_z: float  # [m/s²]

    def rate_for(self, vel: Vec3, acc: Vec3) -> tuple[float, str]:
        """The largest clock rate s (may exceed 1) at which (vel, acc) fit, and what binds."""
        s, why = math.inf, ""
        vxy = math.hypot(vel[0], vel[1])
        if vxy > 0.0 and self.v_xy / vxy < s:
            s, why = self.v_xy / vxy, f"speed {vxy:.2f} > {self.v_xy:.2f} m/s"
        vz_lim = self.v_up if vel[2] > 0.0 else self.v_down
        if vel[2] != 0.0 and vz_lim / abs(vel[2]) < s:
            s, why = vz_lim / abs(vel[2]), f"vertical speed {abs(vel[2]):.2f} > {vz_lim:.2f} m/s"
        axy = math.hypot(acc[0], acc[1])
        if axy > 0.0 and math.sqrt(self.a_xy / axy) < s:
            s, why = math.sqrt(self.a_xy / axy), f"acceleration {axy:.2f} > {self.a_xy:.2f} m/s2"
        if acc[2] != 0.0 and math.sqrt(self.a_z / abs(acc[2])) < s:
            s, why = (math.sqrt(self.a_z / abs(acc[2])),
                      f"vertical acceleration {abs(acc[2]):.2f} > {self.a_z:.2f} m/s2")
        return s, why


def airframe_accelerations(tilt_max: float, thrust_to_weight: float, share: float,
                           g: float = G) -> tuple[float, float]:
    """(a_xy, a_z) [m/s²] a stream may ask: `share` of what the airframe can give.

    Horizontal: the thrust may lean at most by the controller's tilt guard (|φd|, |θd| ≤
    tilt_max; 0 = no guard, the 80° of the attitude map's reach) and at most by acos(W/T_max)
    with the vertical still balanced, so a_xy = share · g · tan(min of both). Vertical: the thrust
    margin above hover, a_z = share · g · (T_max/W − 1). The rest is the controller's margin for
    corrections and disturbances.
    """
    tilt = tilt_max if tilt_max > 0.0 else math.radians(80.0)
    if thrust_to_weight > 1.0:
        tilt = min(tilt, math.acos(1.0 / thrust_to_weight))
        a_z = share * g * (thrust_to_weight - 1.0)
    else:  # unknown or no margin: only the tilt guard is known
        a_z = share * g
    return share * g * math.tan(tilt), a_z
