"""The attitude part of PX4's failure detector: roll or pitch beyond a limit for longer than a
trigger time is an attitude failure, and the `attitude` row of the failsafe table
(failsafe.FAILSAFES) terminates the flight (motors off, disarm).

Why: a vehicle that has flipped cannot be flown back (a rotor at 80 % in a hover on the EKF goes
from 0.2° to 99° of tilt in 1.2 s, docs/estimation.md "Rotor loss"); left armed it hits the
ground, takes off again spinning and ends up hundreds of metres away. Motors off, it falls where
it flipped.

PX4's semantics (src/modules/commander/failure_detector, failsafe/failsafe.cpp, v1.14–1.17):
|φ| > FD_FAIL_R or |θ| > FD_FAIL_P [deg] (0: that axis off), each through a hysteresis that
sets the flag only after the condition held for FD_FAIL_R_TTRI / FD_FAIL_P_TTRI and clears it
at once. Within COM_LKDOWN_TKO of take-off the flag disarms ("lockdown") whatever the circuit
breaker; later it terminates unless CBRK_FLIGHTTERM = 121212 (then it only warns). Where we
differ (CBRK_FLIGHTTERM 0 by default, the window counted from lift-off, an excursion that moves
from roll to pitch counted as one): docs/safety.md.
"""

from __future__ import annotations

import math

from autopilot.params import Param, ParamRegistry, param

#: the CBRK_FLIGHTTERM value that disables flight termination (PX4's CBRK_FLIGHTTERM_KEY)
FLIGHTTERM_DISABLED = 121212

FD_PARAMS: tuple[Param, ...] = (
    param("FD_FAIL_R", int, 60, 0, 180, "deg", "Attitude failure: largest roll |φ| (0: roll not checked)"),
    param("FD_FAIL_P", int, 60, 0, 180, "deg", "Attitude failure: largest pitch |θ| (0: pitch not checked)"),
    param("FD_FAIL_R_TTRI", float, 0.3, 0.02, 5.0, "s", "Attitude failure: roll beyond FD_FAIL_R for this long"),
    param("FD_FAIL_P_TTRI", float, 0.3, 0.02, 5.0, "s", "Attitude failure: pitch beyond FD_FAIL_P for this long"),
    param("COM_LKDOWN_TKO", float, 3.0, -1.0, 5.0, "s",
          "Attitude failure within this time of lift-off disarms even if CBRK_FLIGHTTERM disables termination (≤ 0: off)"),
    param("CBRK_FLIGHTTERM", int, 0, 0, FLIGHTTERM_DISABLED, "",
          "Flight termination circuit breaker: 121212 disables termination (an attitude failure then only warns)"),
)


def _held(beyond: bool, since: float, t: float, ttri: float) -> tuple[float, bool]:
    """PX4's hysteresis of one condition: (onset time, flag). The flag is set once the condition
    has held for `ttri` and cleared at once; the onset is NaN while it does not hold."""
    if not beyond:
        return math.nan, False
    if since != since:
        since = t
    return since, t - since >= ttri


class AttitudeDetector:
    """The roll and pitch flags with PX4's hysteresis (set after the trigger time, cleared at
    once), the same across the two axes, and the lift-off time for the lockdown window. Limits cached in rad, refreshed when a
    parameter changes (the commander calls `update` every tick)."""

    def __init__(self, params: ParamRegistry) -> None:
        params.define_all(FD_PARAMS)
        self.params = params
        self.max_roll = 0.0  # [rad], 0: off
        self.max_pitch = 0.0
        self.ttri_roll = 0.0  # [s]
        self.ttri_pitch = 0.0
        self.ttri_any = 0.0  # the longer of the two
        self.lockdown_t = 0.0  # COM_LKDOWN_TKO [s]
        self.term_enabled = True  # CBRK_FLIGHTTERM != 121212
        self.roll_since = math.nan  # onset of |φ| > FD_FAIL_R (NaN: not beyond)
        self.pitch_since = math.nan
        self.any_since = math.nan  # onset of either axis beyond its limit
        self.roll = False  # the flags: PX4's per axis, and ours across the axes
        self.pitch = False
        self.either = False
        self.active = False  # was checked on the last tick (flying)
        self.liftoff_t = 0.0  # when the checks became active (lift-off)
        self.phi = 0.0  # the angles of the last tick [rad]
        self.theta = 0.0
        self.refresh()
        params.on_change(None, lambda *_: self.refresh())

    def refresh(self) -> None:
        g = self.params.get_float
        self.max_roll = math.radians(abs(g("FD_FAIL_R")))
        self.max_pitch = math.radians(abs(g("FD_FAIL_P")))
        self.ttri_roll = g("FD_FAIL_R_TTRI")
        self.ttri_pitch = g("FD_FAIL_P_TTRI")
        self.ttri_any = max(self.ttri_roll, self.ttri_pitch)
        self.lockdown_t = g("COM_LKDOWN_TKO")
        self.term_enabled = int(self.params.get("CBRK_FLIGHTTERM")) != FLIGHTTERM_DISABLED

    def update(self, t: float, phi: float, theta: float, active: bool) -> bool:
        """Feed the measured roll φ and pitch θ [rad]; `active`: flying (the check runs only
        then, as PX4's runs only with attitude control). Returns the failure flag."""
        if not active:
            if self.active:
                self.active = False
                self.roll = self.pitch = self.either = False
                self.roll_since = self.pitch_since = self.any_since = math.nan
            return False
        if not self.active:
            self.active = True
            self.liftoff_t = t
        self.phi = phi
        self.theta = theta
        # NaN angles compare False: not beyond (a non-finite measurement is the meas_loss row's)
        self.roll_since, self.roll = _held(self.max_roll > 0.0 and abs(phi) > self.max_roll,
                                           self.roll_since, t, self.ttri_roll)
        self.pitch_since, self.pitch = _held(self.max_pitch > 0.0 and abs(theta) > self.max_pitch,
                                             self.pitch_since, t, self.ttri_pitch)
        # across the axes (ours, not PX4's): a vehicle tumbling while it spins in yaw trades roll
        # for pitch every quarter turn (Euler φ, θ are taken in the heading frame), so neither
        # axis alone stays beyond for its trigger time although the tilt does; counted as one
        # excursion, with the longer of the two trigger times (never earlier than PX4's flags)
        beyond_any = self.roll_since == self.roll_since or self.pitch_since == self.pitch_since
        self.any_since, self.either = _held(beyond_any, self.any_since, t, self.ttri_any)
        return self.roll or self.pitch or self.either

    def in_lockdown_window(self, t: float) -> bool:
        """Within COM_LKDOWN_TKO of lift-off (PX4's "right after take-off")."""
        return self.lockdown_t > 0.0 and t - self.liftoff_t < self.lockdown_t

    def detail(self, t: float) -> str:
        """What tripped, for the STATUSTEXT: the angle, its limit, how long beyond."""
        out = []
        if self.roll:
            out.append(f"roll {math.degrees(self.phi):.0f}° > FD_FAIL_R {math.degrees(self.max_roll):.0f}° "
                       f"for {t - self.roll_since:.2f} s")
        if self.pitch:
            out.append(f"pitch {math.degrees(self.theta):.0f}° > FD_FAIL_P {math.degrees(self.max_pitch):.0f}° "
                       f"for {t - self.pitch_since:.2f} s")
        if not out and self.either:
            out.append(f"roll {math.degrees(self.phi):.0f}°, pitch {math.degrees(self.theta):.0f}°: beyond "
                       f"FD_FAIL_R / FD_FAIL_P for {t - self.any_since:.2f} s")
        return ", ".join(out)
