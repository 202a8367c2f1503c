"""Eq. (34): from the virtual acceleration μξ to thrust Tz and desired roll/pitch
(docs/controller.md#one-control-tick, step 3).

μξ = (Tz/m) R(ηd) e3 − g e3, so Tz = m‖μξ + g e3‖,
φd = asin((μx sψd − μy cψd)/‖μξ + g e3‖) and θd = atan2(μx cψd + μy sψd, μz + g)
(the atan2 form of the corrected θd, which divides by cos φd, not cos ψd).
"""

from __future__ import annotations

import math


def thrust_and_attitude(mux: float, muy: float, muz: float, psi_d: float, mass: float, g: float,
                        tilt_max: float = 0.0,
                        min_vert_acc: float = 0.5) -> tuple[float, float, float, bool]:
    """Return (Tz, φd, θd, limited).

    Guards [ASSUMPTION, docs/controller.md#one-control-tick step 3]: μz + g is kept
    ≥ `min_vert_acc` > 0 (the thrust cannot point down); the asin argument is clipped to
    [−1, 1]; with `tilt_max` > 0, |φd|, |θd| ≤ tilt_max and Tz is then chosen to keep the
    vertical acceleration, Tz cφd cθd = m(μz + g) (altitude first).
    `limited` is True when a guard changed the result.
    """
    limited = False
    az = muz + g
    if az < min_vert_acc:
        az = min_vert_acc
        limited = True
    sps = math.sin(psi_d)
    cps = math.cos(psi_d)
    norm = math.sqrt(mux * mux + muy * muy + az * az)
    s = (mux * sps - muy * cps) / norm
    if s > 1.0:
        s = 1.0
    elif s < -1.0:
        s = -1.0
    phi_d = math.asin(s)
    theta_d = math.atan2(mux * cps + muy * sps, az)
    tz = mass * norm
    if tilt_max > 0.0 and (abs(phi_d) > tilt_max or abs(theta_d) > tilt_max):
        phi_d = max(-tilt_max, min(tilt_max, phi_d))
        theta_d = max(-tilt_max, min(tilt_max, theta_d))
        tz = mass * az / (math.cos(phi_d) * math.cos(theta_d))
        limited = True
    return tz, phi_d, theta_d, limited
