"""What the estimator reports of itself: health, aiding, test ratios, resets, the ground
constraints (docs/estimation.md). The commander's arming checks and failsafe rows, the MAVLink
ESTIMATOR_STATUS and the flight log read it; the reset blender follows its reset counters."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from autopilot.estimation.faults import fault_text

Vec3 = tuple[float, float, float]


@dataclass(slots=True)
class EstimatorStatus:
    """What the ground stations, the arming checks and the failsafes read of the estimator."""

    initialised: bool = False
    aligned: bool = False  # attitude aligned at rest (or in flight) for EKF2_ALIGN_T
    gps_ok: bool = False  # the receiver's last fix passes the EKF2_REQ_* checks
    gps_fusing: bool = False  # GPS position fused within the last second
    dead_reckoning: bool = False  # no position aiding for > 1 s after it had been aided
    aiding_lost_s: float = 0.0  # time since the last GPS position fusion [s]
    diverged: bool = False
    mag_ok: bool = False
    baro_ok: bool = False
    # innovation test ratios (ESTIMATOR_STATUS): ≤ 1 passes its gate
    vel_ratio: float = 0.0
    pos_horiz_ratio: float = 0.0
    pos_vert_ratio: float = 0.0
    mag_ratio: float = 0.0
    hgt_ratio: float = 0.0  # the barometer's
    hgt_ref_ratio: float = 0.0  # the height reference's (PX4's hgt_test_ratio): baro or GPS height
    pos_horiz_accuracy: float = math.nan  # 1σ [m]
    pos_vert_accuracy: float = math.nan
    # resets (guidance and the commander shift their references by the deltas)
    pos_reset_count: int = 0
    pos_reset_delta: Vec3 = (0.0, 0.0, 0.0)
    yaw_reset_count: int = 0
    yaw_reset_delta: float = 0.0
    gps_rejects: int = 0  # GPS position fusions refused by the gate
    # external vision (EKF2_EV_CTRL): enabled at all, and which parts fused within the last second
    ev_enabled: bool = False
    ev_pos_fusing: bool = False  # horizontal position
    ev_hgt_fusing: bool = False
    ev_vel_fusing: bool = False
    ev_yaw_fusing: bool = False
    ev_pos_ratio: float = 0.0  # EV innovation test ratios (horizontal position, yaw)
    ev_yaw_ratio: float = 0.0
    ev_rejects: int = 0
    # on the ground (docs/estimation.md, "On the ground")
    landed: bool = False  # the commander's landed state, as handed over by the loop
    at_rest: bool = False  # landed and the IMU quiet: zero velocity and the held position fused
    tilt_error: float = 0.0  # [rad] estimated tilt against the averaged accelerometer, at rest
    inconsistency: str = ""  # at rest: why the estimate disagrees with its sensors ('' : it agrees)
    realign_count: int = 0  # realignments on the ground after an inconsistency (a tumble)
    realign_reason: str = ""
    # the sensor checks' findings (sensor_checks.py), e.g. "Baro #0 fail: TIMEOUT"
    sensor_faults: tuple[str, ...] = ()
    imu_rejects: int = 0  # non-finite IMU samples replaced by the last good one (or refused)
    # non-finite samples of the aiding sensors, refused (a fresh sample with a NaN/inf field)
    gps_nonfinite: int = 0
    baro_nonfinite: int = 0
    mag_nonfinite: int = 0
    ev_nonfinite: int = 0
    # faults from the innovations (faults.py): FAULT_* bits of the sensors faulty now
    faults: int = 0
    # the emergency yaw estimator (gsf.py, emergency_yaw.py), as of its last GPS velocity
    gsf_yaw: float = 0.0  # composite yaw (NWU) [rad]
    gsf_yaw_var: float = math.inf  # [rad²]
    gsf_valid: bool = False  # its variance small enough to reset to
    gsf_yaws: tuple[float, ...] = (0.0,) * 5  # per model: yaw, velocity innovations (x, y), weight
    gsf_innov_x: tuple[float, ...] = (0.0,) * 5
    gsf_innov_y: tuple[float, ...] = (0.0,) * 5
    gsf_weights: tuple[float, ...] = (0.2,) * 5
    gsf_reset_count: int = 0  # yaw resets to it (also counted in yaw_reset_count)
    gsf_reset_text: str = ""  # the last one's STATUSTEXT
    mag_stopped: bool = False  # the magnetometer not fused after an emergency reset (until landed)
    # last innovations (logs, tests)
    gps_pos_innov: Vec3 = (0.0, 0.0, 0.0)
    heading_innov: float = 0.0
    reasons: list[str] = field(default_factory=list)

    def not_ready_reason(self) -> str:
        """Why the estimate is not good enough to arm on ('' if it is)."""
        if not self.initialised:
            return "estimator not initialised (no IMU)"
        if self.diverged:
            return "estimator diverged"
        failed = [f for f in self.sensor_faults if "#0 fail" in f]
        if failed:  # a failed sensor (sensor_checks.py): as PX4's preflight check refuses
            return f"sensor failure: {', '.join(failed)}"
        if not self.aligned:
            return "estimator aligning (keep the vehicle still)"
        if self.inconsistency:
            return f"estimate inconsistent: {self.inconsistency} (realigning)"
        if self.faults:  # PX4 refuses to arm on a failing innovation check too
            return f"estimator sensor fault: {fault_text(self.faults)}"
        if self.ev_pos_fusing:  # external vision aids the position: no GPS needed
            return ""
        if not self.gps_ok:
            if self.ev_enabled:
                return "no position aiding (GPS not usable, external vision not fused)"
            return "GPS not usable (fix, satellites or accuracy)"
        if not self.gps_fusing:
            return "estimator not fusing GPS yet"
        return ""
