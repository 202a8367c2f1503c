"""The `ekf` estimator stage: IMU, GPS, barometer and magnetometer → the state the loop flies on
(docs/estimation.md).

Per control tick (one `SensorInput`):
1. the IMU sample drives the output predictor (current time) and is accumulated into a
   downsampled delta-angle / delta-velocity sample every EKF2_PREDICT_US;
2. new GPS / baro / mag samples are buffered by their time of validity (GPS: output time −
   EKF2_GPS_DELAY, baro and mag: now − their delays);
3. the filter (`ErrorStateEkf`) runs at the fusion horizon, now − the largest delay: each
   buffered IMU sample older than the horizon is predicted, then the observations valid by then
   are fused, gated, and the output predictor is pulled towards the filter;
4. on the ground (the landed state handed over, `set_land_state`) the no-motion constraints and
   the consistency checks that realign a tumbled estimate (`ground.py`);
5. the estimate is written into the state-sample fields of the same `SensorInput`, returned
   (every sensor is checked first: `sensor_checks.py`).

Nothing of the simulator's state sample (ODOMETRY: pos, vel, euler, rates, t, have_state) is
read here unless external vision is enabled (EKF2_EV_CTRL ≠ 0: the sample is then fused as a
motion-capture measurement, valid at its own time t), and the estimate overwrites it before any
other stage runs: with EV off the loop flies only on what a real vehicle's sensors give (in
place: no copy of ~30 fields per tick).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

from autopilot.estimation.ekf_core import BB, GB, PO, TH, VE, ErrorStateEkf, G, ProcessNoise
from autopilot.estimation.faults import (
    FAULT_BARO,
    FAULT_GPS_HGT,
    FAULT_GPS_POS,
    FAULT_GPS_VEL,
    InnovationFaults,
)
from autopilot.estimation.ground import (
    HOLD_PERIOD,
    GroundConstraints,
    attitude_at_rest,
    disagreement,
    imu_quiet,
    tilt_error,
)
from autopilot.estimation.mag3d import MAG_3D, MagFusion
from autopilot.estimation.output_predictor import OutputPredictor
from autopilot.estimation.params import (
    EV_HPOS,
    EV_VPOS,
    EV_YAW,
    GPS_HPOS,
    GPS_VEL,
    EkfSettings,
)
from autopilot.estimation.quat import (
    euler_of,
    heading_from_mag,
    quat_of_euler,
)
from autopilot.estimation.sensor_checks import SensorChecks
from autopilot.estimation.status import EstimatorStatus
from autopilot.estimation.wmm import reference_field
from autopilot.geo import GeoOrigin
from autopilot.sensors import SensorInput

Vec3 = tuple[float, float, float]
REALIGN_T = 1.0  # [s] inconsistent this long at rest while disarmed: realign
IMU_HOLD_MAX = 50  # non-finite IMU samples in a row bridged by the last good one (0.1 s at 500 Hz)
_NAN3: Vec3 = (math.nan, math.nan, math.nan)


class EkfEstimator(MagFusion):
    """The estimator stage of `AutopilotCore` (`EstimatorStage`)."""

    name = "ekf"

    def __init__(self, settings: EkfSettings, origin: GeoOrigin,
                 settings_source: Callable[[], EkfSettings] | None = None) -> None:
        self.origin = origin
        # where the EKF2_* values are read when the filter starts (its first IMU sample, and
        # again after a simulator restart): the registry, so that the values a parameter store
        # loads after this object is built are the ones it flies with, as PX4 applies stored
        # parameters at boot. None: `settings` as given.
        self._settings_source = settings_source
        self.status = EstimatorStatus()
        self.gsf_on = True
        self._start(settings)

    def _start(self, settings: EkfSettings) -> None:
        """(Re)build the filter from `settings`. The status object is kept, its fields reset:
        the commander and the reset blender hold it."""
        s = self.settings = settings
        self.kf = ErrorStateEkf(ProcessNoise(s.gyr_noise, s.acc_noise, s.gyr_b_noise,
                                             s.acc_b_noise, s.baro_b_noise, s.mag_e_noise,
                                             s.mag_b_noise))
        self.kf.bg_lim = s.gyr_b_lim
        self.kf.gps_b_tau = s.gps_b_tau
        self.out = OutputPredictor(s.tau_vel, s.tau_pos)
        self.status.__init__()  # type: ignore[misc]  # every field to its default, in place
        self.faults = InnovationFaults(s.fault_t)
        self.checks = SensorChecks(self.faults)  # timeouts, stale samples; the faults' texts
        self._decl = math.radians(s.mag_decl_deg)
        self._mag3d_started = False
        self._ref_nwu, self._ref_incl, self._ref_strength = (0.0, 0.0, 0.0), 0.0, 0.0
        if s.mag_type == MAG_3D:  # the world magnetic model at home: the field and declination
            ref = reference_field(self.origin.lat, self.origin.lon, self.origin.alt)
            self._ref_nwu, self._ref_strength = ref.nwu, ref.strength
            self._ref_incl = math.radians(ref.incl_deg)
            self._decl = math.radians(ref.decl_deg)
        # the fusion horizon: the largest delay fused (EKF2_GPS_DELAY with GPS, _EV_DELAY with EV on)
        self._horizon = max(s.gps_delay_s if s.gps_ctrl else 0.0, s.baro_delay_s, s.mag_delay_s,
                            s.ev_delay_s if s.ev_ctrl else 0.0)
        self._ev = s.ev_ctrl
        self.status.ev_enabled = bool(s.ev_ctrl)
        self._predict_s = s.predict_s - 1e-7  # a downsampled sample is complete at this Δt
        # (plain floats and flags, not `float | None`, for what is written per tick: typed
        # floats stay unboxed in the compiled build)
        self._t_prev = 0.0  # time of the last sample (set with the first one, `_initialise`)
        # Δθ, Δv and Δt of the IMU sample being downsampled
        self._acc_dang: Vec3 = (0.0, 0.0, 0.0)
        self._acc_dvel: Vec3 = (0.0, 0.0, 0.0)
        self._acc_dt = 0.0
        self._imu: deque[tuple[float, Vec3, Vec3, float]] = deque()
        # one buffer per sensor (time of validity first): each is in time-of-validity order,
        # the sensors' delays differ
        self._gps_obs: deque[tuple[float, Vec3, Vec3, float, float]] = deque()  # pos, vel, eph, epv
        self._baro_obs: deque[tuple[float, float]] = deque()  # height above the origin
        self._mag_obs: deque[tuple[float, Vec3]] = deque()  # body field
        self._ev_obs: deque[tuple[float, Vec3, Vec3, float]] = deque()  # pos, vel, yaw
        self._last_gps_fuse = -math.inf
        # the last external vision fusions: horizontal position, height, velocity, yaw
        self._last_ev_pos = self._last_ev_hgt = self._last_ev_vel = self._last_ev_yaw = -math.inf
        self._ev_reject_since: float | None = None
        self._ev_yaw_reject_since: float | None = None
        self._aided_once = False
        # PX4's fake position in the air (`_fuse_fake_pos`): where it is held (NaN: not held)
        self._fake_x = self._fake_y = math.nan
        self._fake_t = -math.inf
        self._gps_reject_since: float | None = None
        self._mag_reject_since: float | None = None
        self._still = False  # at rest since `_still_since`
        self._still_since = 0.0
        self._have_field = False
        self.ground = GroundConstraints()
        self._armed = False
        self._imu_bad = 0  # consecutive non-finite IMU samples
        self._imu_last: tuple[Vec3, Vec3] = ((0.0, 0.0, G), (0.0, 0.0, 0.0))  # last good (f, ω)
        self._inconsistent_since = math.nan
        self._gps_fix_pos: Vec3 = (math.nan, math.nan, math.nan)  # the last usable fix, local
        self._baro_rest = math.nan  # barometric height above the origin averaged at rest [m]
        self._bb_consistent = math.nan  # the baro offset when the estimate began to disagree
        self._field: Vec3 = (0.0, 0.0, 0.0)  # averaged world-frame magnetic field [gauss]
        self._field_t = 0.0
        self._gsf_start()  # the emergency yaw estimator (emergency_yaw.py)

    # -- the stage ----------------------------------------------------------------------------
    def update(self, m: SensorInput) -> SensorInput:
        t = m.time_usec * 1e-6
        st = self.status
        ax, ay, az = m.accel
        gx, gy, gz = m.gyro
        self.checks.update(t, m, st)
        if not (ax - ax == 0.0 and ay - ay == 0.0 and az - az == 0.0 and gx - gx == 0.0
                and gy - gy == 0.0 and gz - gz == 0.0):  # a non-finite IMU sample
            st.imu_rejects += 1
            self._imu_bad += 1
            if not st.initialised or self._imu_bad > IMU_HOLD_MAX:  # no sample to hold, or
                return self._no_estimate(t, m)  # the IMU is lost (the measurement-loss row)
            # one bad sample (a driver glitch): the last good one stands in, so the prediction
            # and the output predictor go on; one NaN would make P NaN and latch `diverged`
            m.accel, m.gyro = self._imu_last
            (ax, ay, az), (gx, gy, gz) = self._imu_last
        else:
            self._imu_bad = 0
            self._imu_last = (m.accel, m.gyro)
        if not st.initialised:
            if self._settings_source is not None:  # the EKF2_* values now, at the filter's start
                self._start(self._settings_source())
            self._initialise(t, m)
            self._t_prev = t
            return self._output(t, m)
        dt = t - self._t_prev
        self._t_prev = t
        if dt < 0.0:  # the simulator was restarted: start again from its first sample
            self._start(self.settings)  # (re-read from the source in update: not initialised)
            return self.update(m)
        if dt == 0.0 or dt > 0.1:  # a resent or a resumed exchange: no integration
            return self._output(t, m)
        dang = (gx * dt, gy * dt, gz * dt)
        dvel = (ax * dt, ay * dt, az * dt)
        kf = self.kf
        self.out.step(t, dang, dvel, dt, kf.bg, kf.ba)
        sa, sv = self._acc_dang, self._acc_dvel
        # (0.0 + the first sample: the sums start from zero, as they always did)
        sa = (sa[0] + dang[0], sa[1] + dang[1], sa[2] + dang[2])
        sv = (sv[0] + dvel[0], sv[1] + dvel[1], sv[2] + dvel[2])
        sdt = self._acc_dt + dt
        if sdt >= self._predict_s:
            self._imu.append((t, sa, sv, sdt))
            sa = sv = (0.0, 0.0, 0.0)
            sdt = 0.0
        self._acc_dang, self._acc_dvel, self._acc_dt = sa, sv, sdt
        self._buffer_observations(t, m)
        self.ground.imu_sample(t, m.gyro, m.accel, self.out.v)
        self._alignment(t, m)
        self._run_horizon(t)
        self._ground_checks(t, m)
        return self._output(t, m)

    def _no_estimate(self, t: float, m: SensorInput) -> SensorInput:
        """No estimate for this exchange (no IMU sample to predict with): have_state False and
        the filter's last output (NaN before it started) in the state-sample fields, never the
        simulator's ODOMETRY that the decoder left in them (the loop flies on these fields)."""
        if self.status.initialised:
            out, bg, g = self.out, self.kf.bg, self._imu_last[1]
            m.pos, m.vel, m.euler = out.p, out.v, euler_of(out.q)
            m.rates = (g[0] - bg[0], g[1] - bg[1], g[2] - bg[2])
        else:
            m.pos = m.vel = m.euler = m.rates = _NAN3
        m.t = t
        m.have_state = False
        return m

    def set_land_state(self, landed: bool, armed: bool) -> None:
        """The commander's landed state and arming of the last tick (the loop hands them over,
        `EstimatorStage`): the ground constraints and the realignment run only while landed."""
        self.ground.landed = landed
        self._armed = armed
        self.status.landed = landed

    # -- parts --------------------------------------------------------------------------------
    def _initialise(self, t: float, m: SensorInput) -> None:
        """Tilt from the accelerometer (specific force ≈ −g in the body), heading from the
        magnetometer, position from the GPS (else home horizontally, baro height)."""
        ax, ay, az = m.accel
        phi = math.atan2(ay, az)
        theta = math.atan2(-ax, math.hypot(ay, az))
        psi = 0.0
        mx = m.mag[0]
        ev = self._ev and m.state_fresh and m.have_state
        if ev and self._ev & EV_YAW:  # heading from external vision (mocap yaw)
            psi = m.euler[2]
        elif math.isfinite(mx):
            psi = heading_from_mag(m.mag, phi, theta, self._decl)
        q = quat_of_euler(phi, theta, psi)
        h_baro = m.pressure_alt - self.origin.alt if math.isfinite(m.pressure_alt) else 0.0
        pos, sig_xy = (0.0, 0.0, h_baro), 1.0
        gps = self.settings.gps_ctrl
        if m.gps_fresh and m.gps_fix >= 3 and gps & GPS_HPOS:
            g = self._gps_local(m)
            pos, sig_xy = (g[0], g[1], g[2] if self.settings.gps_height else h_baro), \
                max(m.gps_eph, self.settings.gps_p_noise)
        if ev and self._ev & (EV_HPOS | EV_VPOS):  # position from external vision
            e = m.pos
            if self._ev & EV_HPOS:
                pos, sig_xy = (e[0], e[1], pos[2]), self.settings.evp_noise
            if self._ev & EV_VPOS:
                pos = (pos[0], pos[1], e[2])
        bb = h_baro - pos[2]
        self.kf.initialise(t, q, pos, (0.0, 0.0, 0.0), bb, sig_att=0.05,
                           sig_pos=(sig_xy, sig_xy, 0.5), sig_vel=0.5, sig_bg=self.settings.gbias_init,
                           sig_ba=self.settings.abias_init,
                           sig_bb=0.5 if self.settings.hgt_ref_gps else 0.01)
        self.out.reset(t, q, (0.0, 0.0, 0.0), pos)
        self._mag3d_started = False  # (the field states from the next sample)
        self.status.initialised = True

    def _ground_checks(self, t: float, m: SensorInput) -> None:
        """At rest: tilt against the averaged accelerometer, position against the GPS gate, height
        against the baro gate (docs/estimation.md, "On the ground"); inconsistent for REALIGN_T
        while disarmed (a tumble, a termination) → realign. Arming reads `inconsistency`."""
        st = self.status
        st.at_rest = self.ground.at_rest
        if not self.ground.still:
            self._inconsistent_since = math.nan
            st.inconsistency = ""
            return
        kf = self.kf
        st.tilt_error = tilt_error(kf.q, self.ground.f_avg, kf.ba)
        gps_off = st.gps_ok and bool(self.settings.gps_ctrl & GPS_HPOS) and st.pos_horiz_ratio > 1.0
        why = st.inconsistency = disagreement(st.tilt_error, kf.v, gps_off, st.gps_pos_innov,
                                              st.baro_ok and st.hgt_ratio > 1.0)
        if not why or self._armed:
            self._inconsistent_since = math.nan
            return
        if self._inconsistent_since != self._inconsistent_since:
            self._inconsistent_since = t
            self._bb_consistent = kf.bb
        elif t - self._inconsistent_since >= REALIGN_T:
            self._realign(t, m, why)

    def _realign(self, t: float, m: SensorInput, why: str) -> None:
        """Start again where it stands (as `_initialise`, aligned after EKF2_ALIGN_T at rest);
        not a flight reset (no reference shift): the vehicle is disarmed on the ground."""
        kf, st, s = self.kf, self.status, self.settings
        q = attitude_at_rest(self.ground.f_avg, m.mag, self._decl, euler_of(kf.q)[2])
        pos = p = kf.p
        if self._gps_fix_pos[0] == self._gps_fix_pos[0] and s.gps_ctrl & GPS_HPOS:
            g = self._gps_fix_pos
            pos = (g[0], g[1], g[2] if s.gps_height else p[2])
        # the barometer's offset as it was when the disagreement began (a wrong tilt pulls the
        # offset along with the height while it lasts), and the height back to the barometer
        bb = self._bb_consistent if self._bb_consistent == self._bb_consistent else kf.bb
        if not s.gps_height and self._baro_rest == self._baro_rest:
            pos = (pos[0], pos[1], self._baro_rest - bb)
        kf.initialise(kf.t, q, pos, (0.0, 0.0, 0.0), bb, sig_att=0.05,
                      sig_pos=(0.5, 0.5, 0.5), sig_vel=0.1, sig_bg=s.gbias_init,
                      sig_ba=s.abias_init, sig_bb=0.5 if s.hgt_ref_gps else 0.01)
        self.out.reset(t, q, (0.0, 0.0, 0.0), pos)
        self._mag3d_started = False  # (the field states from the next sample)
        for b in (self._imu, self._gps_obs, self._baro_obs, self._mag_obs):
            b.clear()  # (the samples between the horizon and now are not re-predicted)
        self._acc_dang, self._acc_dvel, self._acc_dt = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0
        self.ground.hold = (math.nan, math.nan, math.nan)
        st.aligned = self._still = False
        st.realign_count += 1
        st.realign_reason = why
        self._inconsistent_since = math.nan

    def _gps_local(self, m: SensorInput) -> Vec3:
        return self.origin.to_local(m.gps_lat_e7 * 1e-7, m.gps_lon_e7 * 1e-7, m.gps_alt_mm * 1e-3)

    def _buffer_observations(self, t: float, m: SensorInput) -> None:
        s = self.settings
        st = self.status
        if m.gps_fresh:
            gv = m.gps_vel_nwu
            finite = (m.gps_eph - m.gps_eph == 0.0 and m.gps_epv - m.gps_epv == 0.0
                      and gv[0] - gv[0] == 0.0 and gv[1] - gv[1] == 0.0 and gv[2] - gv[2] == 0.0)
            if not finite:
                st.gps_nonfinite += 1
            ok = (finite and m.gps_fix >= 3 and m.gps_sats >= s.req_nsats and m.gps_eph <= s.req_eph
                  and m.gps_epv <= s.req_epv)
            st.gps_ok = ok
            if ok:
                self._gps_fix_pos = self._gps_local(m)
            if ok and s.gps_ctrl:
                self._gps_obs.append((m.gps_time_usec * 1e-6 - s.gps_delay_s, self._gps_local(m),
                                      m.gps_vel_nwu, m.gps_eph, m.gps_epv))
        if m.baro_fresh and not math.isfinite(m.pressure_alt):
            st.baro_nonfinite += 1
        elif m.baro_fresh:
            h = m.pressure_alt - self.origin.alt
            self._baro_obs.append((t - s.baro_delay_s, h))
            st.baro_ok = True
            # averaged while at rest (the realignment's height; τ ≈ 0.4 s at 50 Hz)
            a = self._baro_rest
            self._baro_rest = a + 0.05 * (h - a) if self.ground.at_rest and a == a else h
        mb = m.mag
        if m.mag_fresh and not math.isfinite(mb[0] + mb[1] + mb[2]):
            st.mag_nonfinite += 1
        elif m.mag_fresh:
            self._mag_obs.append((t - s.mag_delay_s, mb))
            st.mag_ok = True
        if self._ev and m.state_fresh and m.have_state:
            ep, ev = m.pos, m.vel
            if not math.isfinite(ep[0] + ep[1] + ep[2] + ev[0] + ev[1] + ev[2] + m.euler[2]):
                st.ev_nonfinite += 1  # (the fusion skips the parts that are not finite)
            # the state sample is valid at its own time t (ODOMETRY.time_usec, the time the
            # vehicle was seen); it arrives EKF2_EV_DELAY later, which the horizon allows for
            self._ev_obs.append((m.t, m.pos, m.vel, m.euler[2]))
        # the horizon stopped (never in flight): bound the buffers
        for b in (self._gps_obs, self._baro_obs, self._mag_obs, self._ev_obs):
            if len(b) > 200:
                b.popleft()

    def _alignment(self, t: float, m: SensorInput) -> None:
        """Aligned once the attitude has been estimated for EKF2_ALIGN_T: at rest (gyro quiet,
        specific force ≈ g) or in flight with the heading fused."""
        st = self.status
        if st.aligned:
            return
        still = imu_quiet(m.gyro, m.accel)
        if not still:
            self._still = False
            return
        if not self._still:
            self._still, self._still_since = True, t
        if t - self._still_since >= self.settings.align_t and self.kf.P[TH + 2, TH + 2] < 0.1 ** 2:
            st.aligned = True

    def _run_horizon(self, t: float) -> None:
        kf = self.kf
        imu = self._imu
        gps, baro, mag, ev = self._gps_obs, self._baro_obs, self._mag_obs, self._ev_obs
        horizon = t - self._horizon
        stepped = False
        while imu and imu[0][0] <= horizon + 1e-7:
            te, dang, dvel, dt = imu.popleft()
            kf.predict(dang, dvel, dt)
            self._gsf_predict(dang, dvel, dt)
            kf.t = te
            lim = te + 1e-7
            while gps and gps[0][0] <= lim:
                _, g_pos, g_vel, eph, epv = gps.popleft()
                self._fuse_gps(te, g_pos, g_vel, eph, epv)
                kf.inject()
            while baro and baro[0][0] <= lim:
                self._fuse_baro(te, baro.popleft()[1])
                kf.inject()
            while mag and mag[0][0] <= lim:
                self._fuse_mag(te, mag.popleft()[1])
                kf.inject()
            while ev and ev[0][0] <= lim:  # (a sample older than the horizon: fused late, here)
                _, e_pos, e_vel, e_yaw = ev.popleft()
                self._fuse_ev(te, e_pos, e_vel, e_yaw)
                kf.inject()
            self.ground.fuse(kf, te)
            self._fuse_fake_pos(te)
            self.out.correct(te, kf.q, kf.v, kf.p, dt)
            stepped = True
        if stepped:
            self._gsf_checks(kf.t)
            self._health(t)

    def _fuse_fake_pos(self, t: float) -> None:
        """PX4's EKF2 fake position (controlFakePosFusion): unaided for longer than
        EKF2_NOAID_TOUT in the air, the horizontal position where that began is fused at 5 Hz
        with σ = EKF2_NOAID_NOISE. Why: unaided, nothing observes the horizontal velocity, and
        with it the tilt and the accelerometer offsets; tried without (a GPS off in a 20 m
        hover, tests/closed_loop/test_sensor_faults.py), the velocity estimate ran to −51 m/s
        and the attitude estimate 20° off the truth within 43 s, and the vehicle tipped over on
        landing. Weak (10 m): it holds the estimate's drift, not the vehicle; GPS back resets."""
        s = self.settings
        since = t - max(self._last_gps_fuse, self._last_ev_pos)
        if not self._aided_once or since <= s.noaid_tout or self.ground.at_rest:
            self._fake_x = self._fake_y = math.nan
            return
        kf = self.kf
        p = kf.p
        if self._fake_x != self._fake_x:
            self._fake_x, self._fake_y = p[0], p[1]
            self._fake_t = t
            return
        if t - self._fake_t < HOLD_PERIOD:
            return
        self._fake_t = t
        r = s.noaid_noise * s.noaid_noise
        kf.fuse(((PO, 1.0),), self._fake_x - p[0], r, 1e9, force=True)
        kf.fuse(((PO + 1, 1.0),), self._fake_y - p[1], r, 1e9, force=True)
        kf.inject()

    def _gps_split(self, acc: float) -> tuple[float, float]:
        """(white variance R, correlated variance σ_b²) [m²] of a fix of accuracy `acc` (eph or
        epv, 1σ): EKF2_GPS_P_NOISE is the white part, what the receiver reports above it the
        correlated part the b_p states carry (EKF2_GPS_B_TAU 0: all white, as PX4 fuses it)."""
        floor = self.settings.gps_p_noise
        if self.settings.gps_b_tau > 0.0 and acc > floor:
            return floor * floor, acc * acc - floor * floor
        a = max(acc, floor)
        return a * a, 0.0

    def _fuse_gps(self, t: float, pos: Vec3, vel: Vec3, eph: float, epv: float) -> None:
        kf, s, st = self.kf, self.settings, self.status
        r_h, b_h = self._gps_split(eph)
        r_v, b_v = self._gps_split(epv)
        kf.set_gps_bias(b_h, b_v)
        self._gsf_fuse(t, vel)
        if self._gsf_gps_check(t, pos, vel, eph, epv):
            return  # the yaw reset to the GSF's, velocity and position to the fix
        p, bp = kf.p, kf.bp  # the fix observes p + b_p
        innov = (pos[0] - p[0] - bp[0], pos[1] - p[1] - bp[1], pos[2] - p[2] - bp[2])
        st.gps_pos_innov = innov
        if not s.gps_ctrl & GPS_VEL:
            vel = (math.nan, math.nan, math.nan)  # neither fused nor reset from
        if s.gps_ctrl & GPS_HPOS:
            if self._fuse_gps_horizontal(t, pos, vel, eph, epv, innov, r_h):
                return  # the position was reset to the fix
        if s.gps_height or self.checks.baro_lost:  # (the barometer lost: PX4's GPS fallback)
            st.pos_vert_ratio = st.hgt_ref_ratio = kf.fuse(((PO + 2, 1.0), (GB + 2, 1.0)), innov[2], r_v,
                                                           s.gps_p_gate).ratio
            self.faults.ratio(FAULT_GPS_HGT, t, st.pos_vert_ratio)
        else:  # the barometer is the height reference: the GPS height is only monitored
            st.pos_vert_ratio = kf.gate_ratio(((PO + 2, 1.0), (GB + 2, 1.0)), innov[2], r_v, s.gps_p_gate)
        if math.isfinite(vel[0]):
            r = s.gps_v_noise ** 2
            v = kf.v
            ratios = [kf.fuse(((VE + i, 1.0),), vel[i] - v[i], r, s.gps_v_gate).ratio for i in range(3)]
            st.vel_ratio = max(ratios)
            self.faults.ratio(FAULT_GPS_VEL, t, st.vel_ratio)
            if st.vel_ratio <= 1.0:
                self._vel_reject_since = math.nan
            elif self._vel_reject_since != self._vel_reject_since:
                self._vel_reject_since = t

    def _fuse_gps_horizontal(self, t: float, pos: Vec3, vel: Vec3, eph: float, epv: float,
                             innov: Vec3, r_h: float) -> bool:
        """The fix's horizontal position: fused, gated, or a reset (True: reset, nothing more
        to fuse from this fix)."""
        kf, s, st = self.kf, self.settings, self.status
        since = t - max(self._last_gps_fuse, self._last_ev_pos)  # any position aiding
        if self._aided_once and since > s.noaid_tout:
            # back after a long outage: reset to the receiver rather than pull the estimate
            # across the drift (guidance shifts its references by the reported step)
            self._reset_position(pos, (vel[0], vel[1], vel[2]), eph, epv)
            self._last_gps_fuse = t
            return True
        hx, hy = ((PO, 1.0), (GB, 1.0)), ((PO + 1, 1.0), (GB + 1, 1.0))
        rx = kf.gate_ratio(hx, innov[0], r_h, s.gps_p_gate)
        ry = kf.gate_ratio(hy, innov[1], r_h, s.gps_p_gate)
        st.pos_horiz_ratio = max(rx, ry)
        self.faults.ratio(FAULT_GPS_POS, t, st.pos_horiz_ratio)
        if st.pos_horiz_ratio <= 1.0:
            kf.fuse(hx, innov[0], r_h, s.gps_p_gate, force=True)
            kf.fuse(hy, innov[1], r_h, s.gps_p_gate, force=True)
            self._last_gps_fuse = t
            self._aided_once = True
            self._gps_reject_since = None
        else:
            st.gps_rejects += 1
            if self._gps_reject_since is None:
                self._gps_reject_since = t
            elif t - self._gps_reject_since > s.rst_tout:  # a GPS jump that persists
                self.faults.forced_reset(FAULT_GPS_POS, t)
                self._reset_position(pos, vel, eph, epv)
                self._gps_reject_since = None
                self._last_gps_fuse = t
                return True
        return False

    def _reset_position(self, pos: Vec3, vel: Vec3, eph: float, epv: float) -> None:
        kf, s, st = self.kf, self.settings, self.status
        kf.inject()
        d = kf.reset_position((pos[0], pos[1]), pos[2] if s.gps_height else None,
                              max(eph, s.gps_p_noise), max(epv, s.gps_p_noise))
        kf.reset_gps_bias(True, s.gps_height)  # the position now carries the fix's whole error
        dv = (0.0, 0.0, 0.0)
        if math.isfinite(vel[0]):
            v0 = kf.v
            kf.reset_velocity(vel, s.gps_v_noise)
            dv = (vel[0] - v0[0], vel[1] - v0[1], vel[2] - v0[2])
        self.out.shift(None, dv, d)
        st.pos_reset_count += 1
        st.pos_reset_delta = d

    def _fuse_baro(self, t: float, h: float) -> None:
        kf, s, st = self.kf, self.settings, self.status
        f = kf.fuse(((PO + 2, 1.0), (BB, 1.0)), h - (kf.p[2] + kf.bb), s.baro_noise ** 2, s.baro_gate)
        st.hgt_ratio = f.ratio
        if not s.gps_height:  # the barometer is the height reference
            st.hgt_ref_ratio = f.ratio
            self.faults.ratio(FAULT_BARO, t, f.ratio)

    def _health(self, t: float) -> None:
        kf, st = self.kf, self.status
        d = kf.diagonal()
        last_aid = max(self._last_gps_fuse, self._last_ev_pos)
        st.aiding_lost_s = max(0.0, kf.t - last_aid) if self._aided_once else math.inf
        st.gps_fusing = kf.t - self._last_gps_fuse < 1.0
        if self._ev:
            st.ev_pos_fusing = kf.t - self._last_ev_pos < 1.0
            st.ev_hgt_fusing = kf.t - self._last_ev_hgt < 1.0
            st.ev_vel_fusing = kf.t - self._last_ev_vel < 1.0
            st.ev_yaw_fusing = kf.t - self._last_ev_yaw < 1.0
        st.dead_reckoning = self._aided_once and not (st.gps_fusing or st.ev_pos_fusing)
        st.faults = self.faults.mask
        st.mag_stopped = self._mag_stopped
        vh = d[PO] + d[PO + 1]
        st.pos_horiz_accuracy = math.sqrt(max(vh, 0.0))
        st.pos_vert_accuracy = math.sqrt(max(d[PO + 2], 0.0))
        # an aided filter whose horizontal variance passes EKF2_DIV_VAR has diverged; an unaided one
        # is dead reckoning, whose variance grows by design (the gps_loss row acts on it: declaring
        # it diverged made the measurement unusable and the blind descent fly on gyro attitude)
        if not kf.healthy(d) or (vh > self.settings.div_var and not st.dead_reckoning):
            st.diverged = True

    def _output(self, t: float, m: SensorInput) -> SensorInput:
        o = m
        out, kf = self.out, self.kf
        o.t = t
        o.pos = out.p
        o.vel = out.v
        o.euler = euler_of(out.q)
        bg = kf.bg
        g = m.gyro
        o.rates = (g[0] - bg[0], g[1] - bg[1], g[2] - bg[2])
        o.have_state = self.status.initialised and not self.status.diverged
        return o
