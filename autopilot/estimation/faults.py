"""Faults from the innovations: a sensor the filter cannot explain (docs/estimation.md, "Faults").

One innovation outside its gate (test ratio > 1) is a rejected sample: noise, a glitch, the
gate doing its work. A test ratio that stays above 1 for EST_FAULT_T is something the filter's
model does not contain (a magnetic disturbance, a GPS multipath jump, a baro offset): that
sensor is *faulty*, as PX4's EKF2 declares `cs_gnss_fault` / `cs_baro_fault` / `cs_mag_fault`.
A reset forced by rejection (EKF2_RST_TOUT: the estimate was moved onto the sensor it could
not explain) is a fault at once, whatever EST_FAULT_T: after it the ratio looks fine only
because the estimate now agrees with a sensor that was wrong.

A fault clears once the sensor has passed its gate for CLEAR_T (a fault does not flap with each
sample). The status carries the mask (`EstimatorStatus.faults`); the commander's estimator rows
act on it (autopilot/commander/failsafe_checks.py) and MAVLink / the ULog report it.
"""

from __future__ import annotations

# the bits of `EstimatorStatus.faults` (one per aiding sensor)
FAULT_GPS_POS = 1
FAULT_GPS_VEL = 2
FAULT_BARO = 4  # the barometer as the height reference (EKF2_HGT_REF = Baro)
FAULT_MAG = 8
FAULT_EV = 16  # external vision position or yaw
FAULT_GPS_HGT = 32  # the GPS height as the height reference (EKF2_HGT_REF = GPS)
FAULT_NAMES: tuple[tuple[int, str], ...] = (
    (FAULT_GPS_POS, "GPS position"), (FAULT_GPS_VEL, "GPS velocity"), (FAULT_BARO, "baro height"),
    (FAULT_MAG, "magnetometer heading"), (FAULT_EV, "external vision"), (FAULT_GPS_HGT, "GPS height"))
FAULT_GPS = FAULT_GPS_POS | FAULT_GPS_VEL
FAULT_POSITION = FAULT_GPS | FAULT_EV  # the position aiding (the commander's gps_loss row)
CLEAR_T = 5.0  # [s] passing its gate this long clears a sensor's fault
_NAN = float("nan")


def fault_text(mask: int) -> str:
    """'GPS position, magnetometer heading' for a mask ('' for none)."""
    return ", ".join(name for bit, name in FAULT_NAMES if mask & bit)


class InnovationFaults:
    """Per-sensor timers of the test ratios; `mask` holds the sensors faulty now.

    A plain class of floats and ints (compiled: unboxed), fed once per fusion attempt."""

    def __init__(self, fault_t: float) -> None:
        self.fault_t = fault_t
        self.mask = 0
        self._bad_since = [_NAN] * 6  # ratio > 1 since (NaN: it passes)
        self._good_since = [_NAN] * 6  # a faulty sensor passing since

    def ratio(self, bit: int, t: float, ratio: float) -> None:
        """The test ratio of one fusion attempt of sensor `bit` at (horizon) time t."""
        i = bit.bit_length() - 1
        if not ratio <= 1.0:  # (a NaN ratio does not pass either)
            self._good_since[i] = _NAN
            since = self._bad_since[i]
            if since != since:
                self._bad_since[i] = t
            elif t - since >= self.fault_t:
                self.mask |= bit
            return
        self._bad_since[i] = _NAN
        if self.mask & bit:
            g = self._good_since[i]
            if g != g:
                self._good_since[i] = t
            elif t - g >= CLEAR_T:
                self.mask &= ~bit
                self._good_since[i] = _NAN

    def forced_reset(self, bit: int, t: float) -> None:
        """The estimate was reset onto sensor `bit` after rejecting it: faulty at once."""
        i = bit.bit_length() - 1
        self.mask |= bit
        self._bad_since[i] = _NAN
        self._good_since[i] = _NAN

    def clear(self, bit: int) -> None:
        """Sensor `bit` is no longer fused (timed out): its innovation fault is dropped."""
        i = bit.bit_length() - 1
        self.mask &= ~bit
        self._bad_since[i] = _NAN
        self._good_since[i] = _NAN
