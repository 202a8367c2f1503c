"""The yaw resets to the emergency yaw estimator (gsf.py) of the `ekf` stage (docs/estimation.md,
"Emergency yaw"): a base class of `EkfEstimator` (ekf.py, through mag3d.py's `MagFusion`), the
state it reads and writes the estimator's (declared here for the type checker).

The GSF runs beside the filter at its horizon: each downsampled IMU sample the filter predicts
with is predicted by the GSF, each GPS velocity the filter fuses is fused by it. Its yaw is
*available* once its variance is below GSF_YAW_ERR_MAX² (PX4's EKFGSF_yaw_err_max, 15°), and
the filter's yaw is *failing* when it is available and the two differ by more than
YAW_FAILURE (PX4's isYawFailure, 25°). In the air with GPS velocity:

- the filter's yaw and the GSF's differ by more than YAW_DISAGREE (15°), steadily (within
  YAW_FAIL_STEADY) for EKF2_RST_TOUT: the yaw goes to the GSF's and the magnetometer is not
  fused until the vehicle lands ("Emergency yaw reset - mag use stopped"; ours: PX4 waits for
  its GPS fusion to fail, which a consistently wrong magnetometer never makes happen);
- the heading rejected for EKF2_RST_TOUT (mag3d.py's reset), the GSF available: the yaw to
  the GSF's if failing, else no reset at all (the magnetometer is the one that is wrong: the
  yaw is not reset *into* a disturbed field); the GSF not available (no horizontal
  acceleration yet): the magnetometer reset as before;
- the GPS failing (velocity rejected for GSF_RESET_DELAY, position for EKF2_RST_TOUT) with
  the yaw failing: the yaw to the GSF's, velocity and position to the receiver's ("GPS
  emergency yaw reset"), as PX4;
- no magnetometer sample (none, timed out) or it stopped: the yaw to the GSF's once and
  whenever failing ("Yaw aligned using IMU and GPS"), and the GSF's yaw fused as the heading.

While stopped, the magnetometer's innovations are still tested (its fault is flagged and
clears). At most GSF_RESET_COUNT_LIMIT resets per filter start, GSF_RESET_INTERVAL apart (PX4's
limits, compiled-in constants there too: PX4 has no parameter for them; EKF2_GSF_TAS, its only
GSF parameter, is the fixed-wing centripetal correction's airspeed, not used by a rotorcraft).
"""

from __future__ import annotations

import math

from autopilot.estimation.ekf_core import TH
from autopilot.estimation.ground import GroundConstraints
from autopilot.estimation.gsf import N_MODELS, YawGsf
from autopilot.estimation.quat import euler_of, qexp, wrap_pi
from autopilot.estimation.vision import VisionFusion

Vec3 = tuple[float, float, float]
GSF_YAW_ERR_MAX = 0.262  # [rad] the GSF's 1σ below which its yaw can be reset to
YAW_FAILURE = math.radians(25.0)  # [rad] the filter's yaw this far from the GSF's: failing
#: [rad] the filter's yaw this far from the GSF's, steadily (within YAW_FAIL_STEADY) for
#: EKF2_RST_TOUT: the heading is wrong (ours; PX4 waits for its GPS fusion to fail)
YAW_DISAGREE = math.radians(15.0)
YAW_FAIL_STEADY = math.radians(5.0)
GSF_RESET_COUNT_LIMIT = 3
GSF_RESET_INTERVAL = 5.0  # [s] between two resets (the GSF improves meanwhile)
GSF_RESET_DELAY = 1.0  # [s] GPS velocity rejected this long (with the yaw failing): reset
GSF_GPS_TIMEOUT = 1.0  # [s] no GPS velocity this long: the GSF starts again at the next one
GSF_YAW_R_MIN = math.radians(2.0) ** 2  # [rad²] floor of its variance as a heading
GSF_YAW_R_SCALE = 10.0  # its variance inflated by this as a heading (10 Hz, correlated ≈ 1 s)
GSF_YAW_GATE = 5.0  # [SD]
MAG_UNUSED_T = 1.0  # [s] no magnetometer sample this long: the yaw is the GSF's to align
#: the STATUSTEXTs (PX4's ECL_WARN / ECL_INFO texts)
TEXT_MAG = "Emergency yaw reset - mag use stopped"
TEXT_GPS = "GPS emergency yaw reset"
TEXT_NO_MAG = "Yaw aligned using IMU and GPS"


class EmergencyYaw(VisionFusion):
    """The GSF beside the filter, and the resets to its yaw (module doc)."""

    gsf: YawGsf
    gsf_on: bool  # the GSF runs (False: bench/estimator_tick.py's cost without it, nothing else)
    ground: GroundConstraints
    _gsf_last_vel: float  # time of the last GPS velocity given to the GSF
    _gsf_reset_t: float  # time of the last reset to the GSF
    _gsf_aligned: bool  # the yaw was set from the GSF once (the magnetometer-less alignment)
    _mag_stopped: bool  # not fused after an emergency reset, until landed
    _last_mag_fuse: float
    _last_mag_sample: float  # the last magnetometer sample at the horizon (fused or not)
    _vel_reject_since: float  # GPS velocity rejected since (NaN: it passes)
    _yaw_fail_since: float  # the filter's yaw failing (against the GSF's) since (NaN: it is not)
    _yaw_fail_d: float  # the disagreement then [rad]
    _gps_reject_since: float | None

    def _gsf_start(self) -> None:
        self.gsf = YawGsf()
        self._gsf_last_vel = -math.inf
        self._gsf_reset_t = -math.inf
        self._gsf_aligned = False
        self._mag_stopped = False
        self._last_mag_fuse = self._last_mag_sample = -math.inf
        self._vel_reject_since = math.nan
        self._yaw_fail_since = self._yaw_fail_d = math.nan

    def _gsf_predict(self, dang: Vec3, dvel: Vec3, dt: float) -> None:
        """With the filter's prediction (the same downsampled sample, at the horizon)."""
        if not self.gsf_on:
            return
        g = self.gsf
        # the filter's gyro bias until the models start, and whenever at rest (PX4's): taken
        # later it would carry the filter's own error (a trial took it until the GSF was
        # usable: a wrong magnetometer's pull on the filter's z bias then turned the GSF 0.7°/s)
        # (ours: only once the filter is aligned, at rest for EKF2_ALIGN_T: a filter started in
        # motion has a bias transient of 0.04 rad/s in its first second, which the GSF would
        # keep and turn every model by)
        if self.status.aligned:
            g.set_gyro_bias(self.kf.bg, force=self.ground.at_rest)
        # the raw Δv, as PX4: the filter's accelerometer bias would carry the filter's own yaw
        # error into the GSF (a trial took it out: the GSF then 10-14° off on 3-axis fusion)
        g.predict(dang, dvel, dt, not self.ground.landed)

    def _gsf_fuse(self, t: float, vel: Vec3) -> None:
        """A GPS velocity (world NWU) at the horizon time t."""
        if not (self.gsf_on and vel[0] - vel[0] == 0.0 and vel[1] - vel[1] == 0.0):
            return
        g = self.gsf
        if t - self._gsf_last_vel > GSF_GPS_TIMEOUT:
            g.reset()
        self._gsf_last_vel = t
        g.fuse_velocity(t, vel[0], vel[1], self.settings.gps_v_noise, not self.ground.landed)
        st = self.status
        st.gsf_yaw, st.gsf_yaw_var = g.yaw, g.yaw_var
        st.gsf_valid = self._gsf_available()
        ms = g.models
        st.gsf_yaws = tuple(ms[i].yaw for i in range(N_MODELS))
        st.gsf_innov_x = tuple(ms[i].innov_x for i in range(N_MODELS))
        st.gsf_innov_y = tuple(ms[i].innov_y for i in range(N_MODELS))
        st.gsf_weights = tuple(g.weights)
        self._fuse_gsf_yaw(t)

    # -- the checks -----------------------------------------------------------------------------
    def _gsf_available(self) -> bool:
        g = self.gsf
        return g.active and g.yaw_var < GSF_YAW_ERR_MAX * GSF_YAW_ERR_MAX

    def _yaw_failing(self) -> bool:
        if not self._gsf_available():
            return False
        return abs(wrap_pi(euler_of(self.kf.q)[2] - self.gsf.yaw)) > YAW_FAILURE

    def _gsf_reset_allowed(self, t: float) -> bool:
        """In the air, the GPS velocity fresh, under the count limit and the interval."""
        return (not self.ground.landed and t - self._gsf_last_vel < GSF_GPS_TIMEOUT
                and self.status.gsf_reset_count < GSF_RESET_COUNT_LIMIT
                and t - self._gsf_reset_t >= GSF_RESET_INTERVAL)

    def _mag_rejected_reset(self, t: float) -> bool:
        """The heading was rejected for EKF2_RST_TOUT: True when the GSF decides (the yaw reset to
        it when the filter's yaw is failing, else kept: the magnetometer is the one that is
        wrong), False (the GSF not available, on the ground, no GPS velocity) when the
        magnetometer's own reset is to be done."""
        if not self._gsf_available() or self.ground.landed or \
                t - self._gsf_last_vel >= GSF_GPS_TIMEOUT:
            return False
        if self._yaw_failing() and self._gsf_reset_allowed(t):
            self._reset_yaw_to_gsf(t, TEXT_MAG)
            self._mag_stopped = True
        return True

    def _gsf_checks(self, t: float) -> None:
        """After each horizon step: the magnetometer-less alignment and the persistent yaw
        disagreement (module doc)."""
        if self.ground.landed:
            self._mag_stopped = False  # a new flight: the magnetometer fused again
            self._yaw_fail_since = math.nan
            return
        failing = self._yaw_failing()
        d = wrap_pi(euler_of(self.kf.q)[2] - self.gsf.yaw)
        if not (self._gsf_available() and abs(d) > YAW_DISAGREE):
            self._yaw_fail_since = math.nan
        elif self._yaw_fail_since != self._yaw_fail_since or \
                abs(wrap_pi(d - self._yaw_fail_d)) > YAW_FAIL_STEADY:
            # (a disagreement that drifts is the GSF's own error, not a wrong heading: a wrong
            # magnetometer's is steady)
            self._yaw_fail_since, self._yaw_fail_d = t, d
        if not self._gsf_reset_allowed(t) or not self._gsf_available():
            return
        if self._no_mag(t):
            if not self._gsf_aligned or failing:
                self._reset_yaw_to_gsf(t, TEXT_NO_MAG)
        elif t - self._yaw_fail_since > self.settings.rst_tout:  # (NaN compares False)
            # (ours: PX4 waits for the GPS fusion to fail; a magnetometer that is consistently
            # wrong, a mis-set rotation, never makes it fail while the filter is pinned to it)
            self._reset_yaw_to_gsf(t, TEXT_MAG)
            self._mag_stopped = True
            self._yaw_fail_since = math.nan

    def _no_mag(self, t: float) -> bool:
        """No magnetometer heading: none arrives, or it is stopped after an emergency reset."""
        return self._mag_stopped or t - self._last_mag_sample > MAG_UNUSED_T

    def _fuse_gsf_yaw(self, t: float) -> None:
        """Without a magnetometer heading, once aligned to it: the GSF's yaw fused as a heading
        (ArduPilot's EK3_SRC1_YAW = GSF does so; PX4 only resets to it). Its errors are
        correlated over the seconds its models take to move, so its variance is inflated by
        GSF_YAW_R_SCALE (the GPS rate: one independent heading a second)."""
        if not (self._gsf_aligned and self._gsf_available() and self._no_mag(t)):
            return
        kf = self.kf
        innov = wrap_pi(self.gsf.yaw - euler_of(kf.q)[2])
        r = max(self.gsf.yaw_var, GSF_YAW_R_MIN) * GSF_YAW_R_SCALE
        kf.fuse(((TH + 2, 1.0),), innov, r, GSF_YAW_GATE)
        kf.inject()

    def _gsf_gps_check(self, t: float, pos: Vec3, vel: Vec3, eph: float, epv: float) -> bool:
        """After a GPS fusion: its velocity rejected for GSF_RESET_DELAY, or its position for
        EKF2_RST_TOUT, with the yaw failing → the yaw to the GSF's, velocity and position to
        the receiver's (True: reset)."""
        since_v = self._vel_reject_since
        since_p = self._gps_reject_since
        bad = (since_v == since_v and t - since_v >= GSF_RESET_DELAY
               or since_p is not None and t - since_p > self.settings.rst_tout)
        if not bad or not self._gsf_reset_allowed(t) or not self._yaw_failing():
            return False
        self._reset_yaw_to_gsf(t, TEXT_GPS)
        self._mag_stopped = True  # (PX4: the magnetometer dragged the yaw off)
        self._reset_position(pos, vel, eph, epv)
        self._vel_reject_since = math.nan
        self._gps_reject_since = None
        return True

    def _reset_position(self, pos: Vec3, vel: Vec3, eph: float, epv: float) -> None:
        raise NotImplementedError  # (the estimator's: ekf.py)

    def _reset_yaw_to_gsf(self, t: float, text: str) -> None:
        kf, st = self.kf, self.status
        kf.inject()
        dpsi = wrap_pi(self.gsf.yaw - euler_of(kf.q)[2])
        kf.reset_yaw(dpsi, math.sqrt(self.gsf.yaw_var))
        self.out.shift(qexp((0.0, 0.0, dpsi)), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        st.yaw_reset_count += 1
        st.yaw_reset_delta = dpsi
        st.gsf_reset_count += 1
        st.gsf_reset_text = text
        self._gsf_reset_t = t
        self._gsf_aligned = True
