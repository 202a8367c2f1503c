"""Builders: one VehicleSnapshot (NWU/FLU inside) → the telemetry messages (NED/FRD on the wire).

Every frame change goes through ``simlink.frames`` and every global position through
``autopilot.geo``: these builders only pick fields and scale units. What each message carries:

- ATTITUDE / ATTITUDE_QUATERNION: η and Ω_b flipped to NED/FRD.
- LOCAL_POSITION_NED / ODOMETRY: ξ, υ in NED about the geodetic origin; ODOMETRY velocity is in
  the child frame BODY_FRD, as the message defines; covariances unknown (NaN first element).
- GLOBAL_POSITION_INT / GPS_RAW_INT: the same state through the WGS84 tangent plane; with the
  `truth` estimator the GPS is the simulator's state (3D fix, 12 satellites, HDOP 0.8); with
  `ekf` GPS_RAW_INT is the simulated receiver's last fix (its noise, eph/epv, fix, satellites).
- ESTIMATOR_STATUS (`ekf` only): flags, innovation test ratios, accuracies (docs/estimation.md).
- HIGHRES_IMU: the IMU, magnetometer and barometer samples the autopilot received (what its
  sensors give it, noise and bias included, not the estimate), FRD; fields_updated says which
  are new (streamed at 50 Hz on the API link, as PX4's onboard mode; requestable on any link).
- SERVO_OUTPUT_RAW: the four actuator channels of the simulator link as 1000..2000 µs
  (Ω normalised 0..1, δ normalised −1..1); ACTUATOR_OUTPUT_STATUS: the physical values
  [Ω1 rad/s, Ω2 rad/s, δcx rad, δcy rad].
- The controller made visible (DEBUG_VECT, NED/FRD signs):
  ``FTDO_TH1`` ϑ1 [m/s²], ``FTDO_TH2`` ϑ2 [rad/s²], ``ERR_POS`` δ1 = ξ − ξd [m],
  ``ERR_VEL`` δ2 = υ − ρ1 [m/s], ``ERR_ATT`` δ3 = η − ηd [rad], ``ERR_RATE`` δ4 = w − ρ3 [rad/s];
  NAMED_VALUE_FLOAT ``CTL_SAT`` saturation bits (1 thrust up, 2 thrust down, 4 roll, 8 pitch,
  16 yaw, 32 held last command), ``CTL_TZ`` Tz [N], and the loop's tick statistics over the
  last report window (ms unless stated): ``TICK_DT``
  mean period, ``TICK_DTMX`` max period, ``TICK_CPU`` mean compute, ``TICK_CPUMX`` max compute,
  ``TICK_LATMX`` max lateness (NaN when unpaced), ``TICK_MISS`` missed ticks and ``TICK_N``
  ticks since start (counts); ``MAV_ERR`` exceptions the MAVLink services caught (guard.py)
  and ``MAV_SAT`` telemetry fields saturated to their wire range (fit.py), both since start.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import development as mavlink

from autopilot.commander.failsafe import MONITORED_BITS
from autopilot.estimation.faults import FAULT_GPS
from autopilot.geo import GeoOrigin
from simlink.frames import euler_flip, euler_to_quat, euler_world_to_body, vec_flip

from .modes import ModeTable
from .vehicle import VehicleSnapshot

M = mavlink

SENSORS = (
    M.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | M.MAV_SYS_STATUS_SENSOR_3D_MAG
    | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | M.MAV_SYS_STATUS_SENSOR_GPS
    | M.MAV_SYS_STATUS_AHRS
    | M.MAV_SYS_STATUS_SENSOR_BATTERY
)
CONTROL = (
    M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | M.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | M.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
)
PREARM = M.MAV_SYS_STATUS_PREARM_CHECK
#: the health bit of each sensor the estimator's sensor checks name ("Baro #0 fail: TIMEOUT")
SENSOR_BIT = {"Accel": M.MAV_SYS_STATUS_SENSOR_3D_ACCEL, "Gyro": M.MAV_SYS_STATUS_SENSOR_3D_GYRO,
              "Mag": M.MAV_SYS_STATUS_SENSOR_3D_MAG, "Baro": M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE,
              "GPS": M.MAV_SYS_STATUS_SENSOR_GPS}
VISION = M.MAV_SYS_STATUS_SENSOR_VISION_POSITION  # the simulator's state sample (truth only)

# HIGHRES_IMU fields_updated groups
IMU_UPDATED = (M.HIGHRES_IMU_UPDATED_XACC | M.HIGHRES_IMU_UPDATED_YACC | M.HIGHRES_IMU_UPDATED_ZACC
               | M.HIGHRES_IMU_UPDATED_XGYRO | M.HIGHRES_IMU_UPDATED_YGYRO | M.HIGHRES_IMU_UPDATED_ZGYRO)
MAG_UPDATED = M.HIGHRES_IMU_UPDATED_XMAG | M.HIGHRES_IMU_UPDATED_YMAG | M.HIGHRES_IMU_UPDATED_ZMAG
BARO_UPDATED = (M.HIGHRES_IMU_UPDATED_ABS_PRESSURE | M.HIGHRES_IMU_UPDATED_PRESSURE_ALT
                | M.HIGHRES_IMU_UPDATED_TEMPERATURE)

NAN21 = [math.nan] + [0.0] * 20


def _i16(x: float) -> int:
    return max(-32768, min(32767, int(round(x))))


def _ms(t: float) -> int:
    return int(t * 1000.0) & 0xFFFFFFFF


def _us(t: float) -> int:
    return max(0, int(round(t * 1e6)))


class Builders:
    """Message builders that share the geodetic origin, the battery and the mode table."""

    def __init__(self, modes: ModeTable, thrust_max: float) -> None:
        self.modes = modes
        self.autopilot_type = M.MAV_AUTOPILOT_GENERIC  # HEARTBEAT.autopilot (identity.py sets it)
        self.thrust_max = thrust_max  # [N], for VFR_HUD throttle
        self._origin: GeoOrigin | None = None
        self._origin_key: tuple | None = None
        self._global_t = math.nan
        self._global: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.comm_drop = 0  # 0.01 % units, set by the services from the link counters
        self.comm_errors = 0
        self.service_errors = 0  # exceptions caught in the services (guard.py), set by them
        self.saturated_fields = 0  # fields the encoders clamped (fit.py), set by the services
        self._hr_mag_samples = 0  # sample counts at the previous HIGHRES_IMU
        self._hr_baro_samples = 0

    # ---- shared conversions -----------------------------------------------------------------
    def origin(self, snap: VehicleSnapshot) -> GeoOrigin:
        key = snap.origin
        if key != self._origin_key:
            self._origin = GeoOrigin(*key)
            self._origin_key = key
            self._global_t = math.nan
        assert self._origin is not None
        return self._origin

    def global_pos(self, snap: VehicleSnapshot) -> tuple[float, float, float]:
        """(lat°, lon°, alt AMSL m) of ξ, cached per snapshot time (several messages use it)."""
        if snap.t != self._global_t:
            self._global = self.origin(snap).to_global(*snap.pos)
            self._global_t = snap.t
        return self._global

    @staticmethod
    def battery(snap: VehicleSnapshot) -> tuple[int, int, int]:
        """(voltage mV, current cA, remaining %) with MAVLink's "unknown" values for NaN."""
        v, i, r = snap.battery_voltage, snap.battery_current, snap.battery_remaining
        return (
            min(65534, int(v * 1000.0)) if v == v else 65535,
            _i16(i * 100.0) if i == i else -1,
            max(0, min(100, int(r * 100.0 + 1e-6))) if r == r else -1,
        )

    def home_alt(self, snap: VehicleSnapshot) -> float:
        return snap.home.alt if snap.home is not None else snap.origin[2]

    # ---- identity ---------------------------------------------------------------------------
    def heartbeat(self, snap: VehicleSnapshot):
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | self.modes.base_mode_flags(snap.custom_mode)
        if snap.armed:
            base |= M.MAV_MODE_FLAG_SAFETY_ARMED
        if snap.system_status is not None:  # a failsafe's demand first: a stale measurement
            status = snap.system_status  # (measurement loss) also makes the snapshot invalid
        elif not snap.valid:
            status = M.MAV_STATE_BOOT
        elif snap.failsafe:
            status = M.MAV_STATE_CRITICAL
        elif snap.armed:
            status = M.MAV_STATE_ACTIVE
        else:
            status = M.MAV_STATE_STANDBY
        return M.MAVLink_heartbeat_message(
            M.MAV_TYPE_COAXIAL, self.autopilot_type, base, snap.custom_mode, status, 3
        )

    def current_mode(self, snap: VehicleSnapshot):
        return M.MAVLink_current_mode_message(
            self.modes.standard_of(snap.custom_mode),
            snap.custom_mode,
            snap.intended_custom_mode or snap.custom_mode,
        )

    # ---- status -----------------------------------------------------------------------------
    def sys_status(self, snap: VehicleSnapshot):
        present = SENSORS | CONTROL | PREARM | MONITORED_BITS
        enabled = SENSORS | PREARM | MONITORED_BITS | (CONTROL if snap.armed else 0)
        # the failsafes clear the bits of what they found wrong (autopilot.commander.failsafe)
        health = ((SENSORS | CONTROL | MONITORED_BITS) & ~snap.unhealthy_bits) if snap.valid else 0
        if snap.prearm_ok:
            health |= PREARM
        es = snap.estimator
        if es is not None and not es.ev_enabled:
            # on the EKF without external vision the simulator's state sample is not a position
            # source (the estimate is made of the IMU, GPS, baro, mag alone): no "vision
            # position" to report, so that MAVSDK's local position health follows the GPS bit
            present &= ~VISION
            enabled &= ~VISION
            health &= ~VISION
        elif es is not None and not (es.ev_pos_fusing and not es.diverged):
            health &= ~VISION  # EKF2_EV_CTRL on: healthy while vision is fused
        if es is not None and es.sensor_faults:  # a failed sensor (estimation/sensor_checks.py)
            for f in es.sensor_faults:
                if "#0 fail" in f:
                    health &= ~SENSOR_BIT.get(f.split(" ", 1)[0], 0)
        mv, ca, pct = self.battery(snap)
        load = 0
        if snap.tick_period > 0.0:
            load = min(1000, int(1000.0 * snap.tick_compute / snap.tick_period))
        return M.MAVLink_sys_status_message(
            present,
            enabled,
            health,
            load,
            mv,
            ca,
            pct,
            min(10000, self.comm_drop),
            min(65535, self.comm_errors),
            0,
            0,
            0,
            0,
        )

    def extended_sys_state(self, snap: VehicleSnapshot):
        return M.MAVLink_extended_sys_state_message(M.MAV_VTOL_STATE_UNDEFINED, snap.landed_state)

    def battery_status(self, snap: VehicleSnapshot):
        mv, ca, pct = self.battery(snap)
        if pct < 0:
            return None  # the simulator has not sent a battery yet
        mah = snap.battery_consumed_mah
        return M.MAVLink_battery_status_message(
            0,
            M.MAV_BATTERY_FUNCTION_ALL,
            M.MAV_BATTERY_TYPE_LIPO,
            32767,  # temperature unknown
            [mv] + [65535] * 9,  # pack voltage in voltages[0], as the simulator sends it
            ca,
            int(mah) if mah == mah else -1,
            -1,  # energy consumed: unknown
            pct,
            0,
            M.MAV_BATTERY_CHARGE_STATE_OK if pct > 15 else M.MAV_BATTERY_CHARGE_STATE_LOW,
            [0, 0, 0, 0],
            0,
            0,
        )

    # ---- attitude and position --------------------------------------------------------------
    def attitude(self, snap: VehicleSnapshot):
        r, p, y = euler_flip(snap.euler)
        wx, wy, wz = vec_flip(snap.rates)
        return M.MAVLink_attitude_message(_ms(snap.t), r, p, y, wx, wy, wz)

    def attitude_quaternion(self, snap: VehicleSnapshot):
        q = euler_to_quat(*euler_flip(snap.euler))
        wx, wy, wz = vec_flip(snap.rates)
        return M.MAVLink_attitude_quaternion_message(
            _ms(snap.t), q[0], q[1], q[2], q[3], wx, wy, wz, [0.0, 0.0, 0.0, 0.0]
        )

    def local_position_ned(self, snap: VehicleSnapshot):
        if not snap.position_valid:
            return None  # no valid estimate yet (PX4 sends none either)
        x, y, z = vec_flip(snap.pos)
        vx, vy, vz = vec_flip(snap.vel)
        return M.MAVLink_local_position_ned_message(_ms(snap.t), x, y, z, vx, vy, vz)

    def global_position_int(self, snap: VehicleSnapshot):
        if not snap.position_valid:
            return None  # no valid estimate yet (PX4 sends none either)
        lat, lon, alt = self.global_pos(snap)
        vx, vy, vz = vec_flip(snap.vel)
        hdg = int(round(math.degrees(euler_flip(snap.euler)[2]) * 100.0)) % 36000
        return M.MAVLink_global_position_int_message(
            _ms(snap.t),
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            int(round(alt * 1000.0)),
            int(round((alt - self.home_alt(snap)) * 1000.0)),
            _i16(vx * 100.0),
            _i16(vy * 100.0),
            _i16(vz * 100.0),
            hdg,
        )

    def gps_raw_int(self, snap: VehicleSnapshot):
        g = snap.gps
        if g is not None:
            return self._gps_raw_receiver(snap.t, g)
        lat, lon, alt = self.global_pos(snap)
        vn, ve = snap.vel[0], -snap.vel[1]
        gs = math.hypot(vn, ve)
        cog = int(round(math.degrees(math.atan2(ve, vn)) * 100.0)) % 36000 if gs > 0.1 else 65535
        fix = M.GPS_FIX_TYPE_3D_FIX if snap.valid else M.GPS_FIX_TYPE_NO_FIX
        return M.MAVLink_gps_raw_int_message(
            _us(snap.t),
            fix,
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            int(round(alt * 1000.0)),
            80,
            120,
            min(65534, int(gs * 100.0)),
            cog,
            12,
        )

    @staticmethod
    def _gps_raw_receiver(t: float, g) -> object:
        """GPS_RAW_INT of the receiver's last fix (a SensorInput's gps_* fields)."""
        vn, vw, _vu = g.gps_vel_nwu
        ve = -vw
        ok = math.isfinite(vn) and math.isfinite(ve)
        gs = math.hypot(vn, ve) if ok else 0.0
        cog = int(round(math.degrees(math.atan2(ve, vn)) * 100.0)) % 36000 if ok and gs > 0.1 else 65535

        def cm(x: float) -> int:
            return min(65534, int(round(x * 100.0))) if math.isfinite(x) else 65535

        return M.MAVLink_gps_raw_int_message(
            g.gps_time_usec, g.gps_fix, g.gps_lat_e7, g.gps_lon_e7, g.gps_alt_mm,
            cm(g.gps_eph), cm(g.gps_epv), cm(gs) if ok else 65535, cog, g.gps_sats,
        )

    def highres_imu(self, snap: VehicleSnapshot):
        """HIGHRES_IMU of the samples the autopilot received (FRD): the IMU of the last exchange
        (its noise and bias included; flagged updated in every message, the IMU comes with every
        exchange), the magnetometer and barometer flagged only when a new sample arrived since
        the previous HIGHRES_IMU (on any link; the values are the last sample's either way)."""
        m = snap.imu
        if m is None:
            return None
        ax, ay, az = vec_flip(m.accel)
        gx, gy, gz = vec_flip(m.gyro)
        updated = IMU_UPDATED
        mx, my, mz = (0.0, 0.0, 0.0)
        if all(math.isfinite(v) for v in m.mag):
            mx, my, mz = vec_flip(m.mag)
            if snap.mag_samples != self._hr_mag_samples:
                updated |= MAG_UPDATED
        press = alt = temp = 0.0
        if math.isfinite(m.baro_pressure):
            press, alt = m.baro_pressure * 0.01, m.pressure_alt
            temp = m.baro_temp if math.isfinite(m.baro_temp) else 0.0
            if snap.baro_samples != self._hr_baro_samples:
                updated |= BARO_UPDATED if math.isfinite(m.baro_temp) else BARO_UPDATED & ~M.HIGHRES_IMU_UPDATED_TEMPERATURE
        self._hr_mag_samples, self._hr_baro_samples = snap.mag_samples, snap.baro_samples
        return M.MAVLink_highres_imu_message(
            max(0, int(m.time_usec)), ax, ay, az, gx, gy, gz, mx, my, mz, press, 0.0, alt, temp,
            updated, 0,
        )

    def estimator_status(self, snap: VehicleSnapshot):
        es = snap.estimator
        if es is None:
            return None
        flags = 0
        if es.initialised and not es.diverged:
            flags |= M.ESTIMATOR_ATTITUDE | M.ESTIMATOR_VELOCITY_VERT | M.ESTIMATOR_POS_VERT_ABS
            if es.gps_fusing:
                flags |= (M.ESTIMATOR_VELOCITY_HORIZ | M.ESTIMATOR_POS_HORIZ_REL
                          | M.ESTIMATOR_POS_HORIZ_ABS | M.ESTIMATOR_PRED_POS_HORIZ_REL
                          | M.ESTIMATOR_PRED_POS_HORIZ_ABS)
            elif es.ev_pos_fusing:  # external vision: a relative (local) position only
                flags |= (M.ESTIMATOR_POS_HORIZ_REL | M.ESTIMATOR_PRED_POS_HORIZ_REL
                          | (M.ESTIMATOR_VELOCITY_HORIZ if es.ev_vel_fusing else 0))
            elif es.dead_reckoning:
                flags |= M.ESTIMATOR_CONST_POS_MODE
        # PX4's rule: a GPS position or velocity test ratio above 1 is a glitch; and while the
        # GPS is declared faulty (docs/estimation.md, "Faults")
        if es.pos_horiz_ratio > 1.0 or es.vel_ratio > 1.0 or es.faults & FAULT_GPS:
            flags |= M.ESTIMATOR_GPS_GLITCH

        def f(x: float) -> float:
            return float(x) if math.isfinite(x) else 0.0

        return M.MAVLink_estimator_status_message(
            _us(snap.t), flags, f(es.vel_ratio), f(es.pos_horiz_ratio), f(es.hgt_ref_ratio),
            f(es.mag_ratio), 0.0, 0.0, f(es.pos_horiz_accuracy), f(es.pos_vert_accuracy),
        )

    def vfr_hud(self, snap: VehicleSnapshot):
        _, _, alt = self.global_pos(snap)
        gs = math.hypot(snap.vel[0], snap.vel[1])
        hdg = int(round(math.degrees(euler_flip(snap.euler)[2]))) % 360
        thrust = snap.internals.thrust_achieved if snap.internals is not None else 0.0
        throttle = int(round(100.0 * thrust / self.thrust_max)) if snap.armed else 0
        return M.MAVLink_vfr_hud_message(gs, gs, hdg, max(0, min(100, throttle)), alt, snap.vel[2])

    def home_position(self, snap: VehicleSnapshot):
        h = snap.home
        if h is None:
            return None
        x, y, z = vec_flip(h.local)
        return M.MAVLink_home_position_message(
            int(round(h.lat * 1e7)),
            int(round(h.lon * 1e7)),
            int(round(h.alt * 1000.0)),
            x,
            y,
            z,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
            _us(snap.t),
        )

    def odometry(self, snap: VehicleSnapshot):
        if not snap.position_valid:
            return None  # no valid estimate yet (PX4 sends none either)
        x, y, z = vec_flip(snap.pos)
        e_ned = euler_flip(snap.euler)
        q = euler_to_quat(*e_ned)
        vb = euler_world_to_body(e_ned, vec_flip(snap.vel))  # child frame BODY_FRD
        wx, wy, wz = vec_flip(snap.rates)
        return M.MAVLink_odometry_message(
            _us(snap.t),
            M.MAV_FRAME_LOCAL_NED,
            M.MAV_FRAME_BODY_FRD,
            x,
            y,
            z,
            list(q),
            vb[0],
            vb[1],
            vb[2],
            wx,
            wy,
            wz,
            NAN21,
            NAN21,
            0,
            M.MAV_ESTIMATOR_TYPE_UNKNOWN,
            100,
        )

    # ---- actuators --------------------------------------------------------------------------
    def servo_output_raw(self, snap: VehicleSnapshot):
        u = snap.actuators_norm if snap.armed else (0.0, 0.0, 0.0, 0.0)
        pwm = (
            int(1000 + 1000 * max(0.0, min(1.0, u[0]))),
            int(1000 + 1000 * max(0.0, min(1.0, u[1]))),
            int(1500 + 500 * max(-1.0, min(1.0, u[2]))),
            int(1500 + 500 * max(-1.0, min(1.0, u[3]))),
        )
        return M.MAVLink_servo_output_raw_message(
            _us(snap.t) & 0xFFFFFFFF, 0, *pwm, 0, 0, 0, 0, *([0] * 8)
        )

    def actuator_output_status(self, snap: VehicleSnapshot):
        a = snap.actuators
        vals = [a.omega1, a.omega2, a.delta_cx, a.delta_cy] + [0.0] * 28
        return M.MAVLink_actuator_output_status_message(_us(snap.t), 4, vals)

    # ---- the controller made visible ----------------------------------------------------------
    def controller_vectors(self, snap: VehicleSnapshot):
        c = snap.internals
        if c is None:
            return None
        t = _us(snap.t)
        out = []
        for name, v in (
            (b"FTDO_TH1", c.theta1),
            (b"FTDO_TH2", c.theta2),
            (b"ERR_POS", c.delta1),
            (b"ERR_VEL", c.delta2),
            (b"ERR_ATT", c.delta3),
            (b"ERR_RATE", c.delta4),
        ):
            x, y, z = vec_flip(v)
            out.append(M.MAVLink_debug_vect_message(name, t, x, y, z))
        return out

    def controller_values(self, snap: VehicleSnapshot):
        ms = _ms(snap.t)
        out = []
        c = snap.internals
        if c is not None:
            s = c.saturation
            bits = (
                (1 if s.thrust_upper else 0)
                | (2 if s.thrust_lower else 0)
                | (4 if s.roll else 0)
                | (8 if s.pitch else 0)
                | (16 if s.yaw else 0)
                | (32 if c.held_last_command else 0)
            )
            out.append(M.MAVLink_named_value_float_message(ms, b"CTL_SAT", float(bits)))
            out.append(M.MAVLink_named_value_float_message(ms, b"CTL_TZ", c.thrust))
        st = snap.tick_stats
        if st is None:
            return out
        w = st.window
        n = max(w.n, 1)
        for name, value in (
            (b"TICK_DT", w.period_sum / (w.n - 1) * 1e3 if w.n > 1 else math.nan),
            (b"TICK_DTMX", w.period_max * 1e3),
            (b"TICK_CPU", w.compute_sum / n * 1e3),
            (b"TICK_CPUMX", w.compute_max * 1e3),
            (b"TICK_LATMX", w.late_max * 1e3 if st.speed > 0.0 else math.nan),
            (b"TICK_MISS", float(st.missed)),
            (b"TICK_N", float(st.ticks)),
            (b"MAV_ERR", float(self.service_errors)),
            (b"MAV_SAT", float(self.saturated_fields)),
        ):
            out.append(M.MAVLink_named_value_float_message(ms, name, value))
        w.reset()  # the next report covers the next window
        return out

    def mission_current(self, snap: VehicleSnapshot):
        in_mission = 1 if self.modes.is_mission(snap.custom_mode) else 0
        return M.MAVLink_mission_current_message(
            snap.mission_seq, snap.mission_total, snap.mission_state, in_mission
        )
