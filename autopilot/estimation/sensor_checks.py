"""The estimator's checks of its sensors: each one's timeout, a stale (stuck) output, and the
innovation tests that fail for as long as a sensor reads wrong (docs/estimation.md, "Sensor
checks").

Why in the estimator: it is what a failing IMU, magnetometer or barometer hurts, and what PX4's
sensor validators and EKF2 report from (``Accel #0 fail: TIMEOUT!``, ``STALE``, an innovation
test failure). The results are strings in `EstimatorStatus.sensor_faults`, which the commander
announces when they appear and when they clear; `baro_lost` switches the height to the GPS
(PX4's EKF2 height-source fallback).

- timeout: no sample (the accelerometer and gyro: a non-finite one, the link's way of saying
  "absent"; mag and baro: no new sample) for `TIMEOUT_S`;
- stale: `STALE_SAMPLES` consecutive samples all equal, for a sensor whose noise made its first
  `NOISY_SAMPLES` samples differ (an ideal, noise-free sensor at rest repeats itself honestly);
- innovation: not timed here. The innovation faults (`faults.py`: a test ratio above 1 for
  EST_FAULT_T, or a reset forced by rejection) are the one mechanism; this module only names
  the faulty sensors' bits for the commander (``Mag heading innovation test failed``) and drops
  the bit of a sensor that timed out (its timeout is the fault then, and it has no innovations
  to pass its gate with and clear it).
"""

from __future__ import annotations

import math

from autopilot.estimation.faults import (
    FAULT_BARO,
    FAULT_EV,
    FAULT_GPS_HGT,
    FAULT_GPS_POS,
    FAULT_GPS_VEL,
    FAULT_MAG,
    InnovationFaults,
)
from autopilot.estimation.status import EstimatorStatus
from autopilot.sensors import SensorInput

#: no sample this long [s]: the sensor has timed out (IMU at the exchange rate, mag / baro ≥ 20 Hz)
TIMEOUT_S = {"Accel": 0.1, "Gyro": 0.1, "Mag": 0.5, "Baro": 0.5, "GPS": math.inf}
STALE_SAMPLES = 100  # PX4's data validator: this many equal samples in a row are stale
NOISY_SAMPLES = 50  # of the first samples, this many must differ for the stale check to apply
#: (fault bit, what it tests) of the innovation faults, in the order they are said
INNOVATIONS = ((FAULT_BARO, "Baro height"), (FAULT_MAG, "Mag heading"),
               (FAULT_GPS_VEL, "GPS velocity"), (FAULT_GPS_POS, "GPS position"),
               (FAULT_GPS_HGT, "GPS height"), (FAULT_EV, "External vision"))


class _Sensor:
    """One sensor's timeout and stale state."""

    __slots__ = ("name", "last_t", "value", "same", "seen", "changed", "fault")

    def __init__(self, name: str) -> None:
        self.name = name
        self.last_t = math.nan  # time of the last sample (NaN: none yet)
        self.value: object = None
        self.same = 0  # consecutive equal samples
        self.seen = 0  # samples seen (counted up to NOISY_SAMPLES)
        self.changed = 0  # of those, how many differed from the one before
        self.fault = ""

    def sample(self, t: float, value: object) -> None:
        if value == self.value:
            self.same += 1
        else:
            self.same = 0
            if self.seen < NOISY_SAMPLES:
                self.changed += 1
        if self.seen < NOISY_SAMPLES:
            self.seen += 1
        self.value = value
        self.last_t = t

    def check(self, t: float) -> str:
        if self.last_t == self.last_t and t - self.last_t > TIMEOUT_S[self.name]:
            self.fault = f"{self.name} #0 fail: TIMEOUT"
        elif self.same >= STALE_SAMPLES and self.changed >= NOISY_SAMPLES - 1:
            self.fault = f"{self.name} #0 fail: STALE"
        else:
            self.fault = ""
        return self.fault


class SensorChecks:
    """Per-exchange checks of one estimator's sensors (module doc)."""

    def __init__(self, faults: InnovationFaults) -> None:
        self.sensors = {n: _Sensor(n) for n in TIMEOUT_S}
        self.faults = faults  # the estimator's innovation faults (named here, timed there)
        self.baro_lost = False  # the barometer timed out: the height from the GPS

    def update(self, t: float, m: SensorInput, st: EstimatorStatus) -> None:
        """Feed the exchange's samples (before the estimator holds a bad IMU sample) and write
        `st.sensor_faults` (the innovation faults as the previous filter step left them)."""
        s = self.sensors
        a, g = m.accel, m.gyro
        if a[0] - a[0] == 0.0 and a[1] - a[1] == 0.0 and a[2] - a[2] == 0.0:
            s["Accel"].sample(t, a)
        if g[0] - g[0] == 0.0 and g[1] - g[1] == 0.0 and g[2] - g[2] == 0.0:
            s["Gyro"].sample(t, g)
        if m.mag_fresh and math.isfinite(m.mag[0]):
            s["Mag"].sample(t, m.mag)
        if m.baro_fresh and math.isfinite(m.pressure_alt):
            s["Baro"].sample(t, m.pressure_alt)
        if m.gps_fresh and m.gps_fix >= 3:  # (its loss is the GPS-loss path, not a timeout)
            s["GPS"].sample(t, (m.gps_lat_e7, m.gps_lon_e7, m.gps_alt_mm, m.gps_vel_nwu))
        faults = [f for f in (x.check(t) for x in s.values()) if f]
        self.baro_lost = s["Baro"].fault.endswith("TIMEOUT")
        if self.baro_lost:
            self.faults.clear(FAULT_BARO)
        if s["Mag"].fault.endswith("TIMEOUT"):
            self.faults.clear(FAULT_MAG)
        mask = self.faults.mask
        faults += [f"{what} innovation test failed" for bit, what in INNOVATIONS if mask & bit]
        if self.baro_lost:
            faults.append("EKF height source: GPS (baro lost)")
        st.sensor_faults = tuple(faults)
