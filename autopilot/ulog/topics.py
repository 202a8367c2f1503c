"""The flight's ULog topics: PX4's names and fields where PX4 has the quantity, our own where not.

Filled once per control tick from the tick's log row (`autopilot.loop.ROW_COLUMNS`, internal
frame) and the loop's last measurement and setpoint. PX4 topics are in PX4's frames (world NED,
body FRD, `simlink.frames`: y and z flip, a quaternion (w, x, −y, −z)); our own topics
(`tracking_errors`, `ftdo_estimates`, `mixer_status`, `tick_timing`) keep the internal frame
(NWU world, FLU body) in which the paper and the CSV define them. Rates: the control topics every
tick at most, each topic at the interval its `SDLOG_PROFILE` gives (PX4's logging profiles,
`autopilot.ulog.profiles`; docs/logs.md has the table).

Which state is which: `vehicle_local_position` / `vehicle_attitude` / `vehicle_angular_velocity`
are what the controller flew on (the row); the `*_groundtruth` topics are the simulator's state
sample (`SensorInput`: ODOMETRY, the truth for the logs). They are equal while the loop flies on
that sample; an estimator makes the first its estimate (see `_estimator_topics`).
"""

from __future__ import annotations

import math
import platform
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from typing import Any, Final

from autopilot.commander.manual_input import ManualInput
from autopilot.estimation.faults import FAULT_BARO, FAULT_EV, FAULT_GPS, FAULT_GPS_HGT, FAULT_MAG
from autopilot.loop import ROW_COLUMNS, AutopilotCore, Row
from autopilot.ulog.health import (
    BARO_DEVICE_ID,
    CPULOAD_US,
    HEALTH_TOPICS,
    IMU_DEVICE_ID,
    MAG_DEVICE_ID,
    SOURCE_MAVLINK_0,
    CpuLoad,
    ImuStats,
    air_density,
)
from autopilot.ulog.profiles import DEFAULT, every_ticks, intervals
from autopilot.ulog.writer import Topic, ULogWriter, unsubscribed_pack
from simlink.frames import euler_to_quat

SLOW_HZ = 10.0  # what the estimator's flags are published at (at most)
STATUS_HZ = 2.0  # vehicle_status, vehicle_land_detected (and on every change)
NAN = math.nan

F, F3, F4, U64, U8, B = "float", "float[3]", "float[4]", "uint64_t", "uint8_t", "bool"

_LPOS = [(U64, "timestamp_sample"), (B, "xy_valid"), (B, "z_valid"), (B, "v_xy_valid"),
         (B, "v_z_valid"), (F, "x"), (F, "y"), (F, "z"), (F, "vx"), (F, "vy"), (F, "vz"),
         (F, "heading"), (B, "xy_global"), (B, "z_global"), (U64, "ref_timestamp"),
         ("double", "ref_lat"), ("double", "ref_lon"), (F, "ref_alt")]
_ATT = [(U64, "timestamp_sample"), (F4, "q")]
_RATES = [(U64, "timestamp_sample"), (F3, "xyz")]

#: name → fields (after the leading uint64_t timestamp): the topics table of docs/logs.md
TOPICS: dict[str, list[tuple[str, str]]] = {
    # -- every control tick
    "vehicle_attitude": _ATT,
    "vehicle_angular_velocity": _RATES,
    "vehicle_attitude_setpoint": [(F, "yaw_sp_move_rate"), (F4, "q_d"), (F3, "thrust_body")],
    "vehicle_rates_setpoint": [(F, "roll"), (F, "pitch"), (F, "yaw"), (F3, "thrust_body")],
    "mixer_status": [("float[2]", "omega_cmd"), ("float[2]", "delta_c_cmd"), (F, "thrust"),
                     (F3, "torque"), (F, "thrust_achieved"), (F3, "torque_achieved"),
                     (B, "sat_thrust_upper"), (B, "sat_thrust_lower"), (B, "sat_roll"),
                     (B, "sat_pitch"), (B, "sat_yaw"), (B, "held_last_command")],
    # -- slower (docs/logs.md: each topic's interval by profile)
    "actuator_outputs": [("uint32_t", "noutputs"), ("float[16]", "output")],
    "tracking_errors": [(F3, "delta1"), (F3, "delta2"), (F3, "delta3"), (F3, "delta4")],
    "ftdo_estimates": [(F3, "theta1"), (F3, "theta2")],
    "tick_timing": [(F, "period_us"), (F, "compute_us"), (F, "lateness_us"),
                    ("uint32_t", "ticks_missed")],
    "vehicle_local_position": _LPOS,
    "vehicle_local_position_setpoint": [(F, "x"), (F, "y"), (F, "z"), (F, "yaw"),
                                        (F, "yawspeed"), (F, "vx"), (F, "vy"), (F, "vz"),
                                        (F3, "acceleration"), (F3, "thrust")],
    "trajectory_setpoint": [(F3, "position"), (F3, "velocity"), (F3, "acceleration"),
                            (F3, "jerk"), (F, "yaw"), (F, "yawspeed")],
    "vehicle_local_position_groundtruth": _LPOS,
    "vehicle_attitude_groundtruth": _ATT,
    "vehicle_angular_velocity_groundtruth": _RATES,
    "sensor_combined": [(F3, "gyro_rad"), ("uint32_t", "gyro_integral_dt"),
                        ("int32_t", "accelerometer_timestamp_relative"),
                        (F3, "accelerometer_m_s2"), ("uint32_t", "accelerometer_integral_dt")],
    # -- slower
    "battery_status": [(B, "connected"), (F, "voltage_v"), (F, "voltage_filtered_v"),
                       (F, "current_a"), (F, "current_filtered_a"), (F, "discharged_mah"),
                       (F, "remaining")],
    "vehicle_global_position": [(U64, "timestamp_sample"), ("double", "lat"), ("double", "lon"),
                                (F, "alt"), (F, "eph"), (F, "epv")],
    "vehicle_gps_position": [("int32_t", "lat"), ("int32_t", "lon"), ("int32_t", "alt"),
                             (F, "eph"), (F, "epv"), (F, "vel_m_s"), (F, "vel_n_m_s"),
                             (F, "vel_e_m_s"), (F, "vel_d_m_s"), (F, "cog_rad"),
                             ("int32_t", "noise_per_ms"), ("int32_t", "jamming_indicator"),
                             (B, "vel_ned_valid"), (U8, "fix_type"), (U8, "satellites_used"),
                             (F, "hdop"), (F, "vdop"), (F, "s_variance_m_s")],
    "vehicle_status": [(U64, "armed_time"), (U8, "arming_state"), (U8, "nav_state"),
                       (U8, "vehicle_type"), (B, "is_vtol"), (B, "in_transition_mode"),
                       (B, "failsafe"), (B, "rc_signal_lost"), (B, "failsafe_and_user_took_over")],
    "vehicle_land_detected": [(B, "landed"), (B, "maybe_landed"), (B, "ground_contact"),
                              (B, "freefall")],
    # -- SLOW_HZ, the EKF only (EST_TYPE = ekf; the `truth` pass-through has nothing to log)
    "estimator_status": [(U64, "timestamp_sample"), (F, "vel_test_ratio"), (F, "pos_test_ratio"),
                         (F, "hgt_test_ratio"), (F, "hdg_test_ratio"),  # PX4: the heading (mag) ratio
                         (F, "pos_horiz_accuracy"), (F, "pos_vert_accuracy"),
                         (U8, "reset_count_pos_ne"), (U8, "reset_count_quat"), (F, "time_slip"),
                         (U8, "health_flags"), (U8, "timeout_flags")],
    "estimator_status_flags": [(B, "cs_tilt_align"), (B, "cs_yaw_align"), (B, "cs_gps"),
                               (B, "cs_baro_hgt"), (B, "cs_mag_hdg"),
                               (B, "cs_inertial_dead_reckoning"), (B, "fs_bad_pos"),
                               ("uint32_t", "reject_hor_pos"), (B, "cs_ev_pos"), (B, "cs_ev_hgt"),
                               (B, "cs_ev_vel"), (B, "cs_ev_yaw"),
                               # the faults from the innovations (PX4's names; estimation/faults.py)
                               (B, "cs_gnss_fault"), (B, "cs_baro_fault"), (B, "cs_mag_fault"),
                               (B, "cs_gnss_hgt_fault"), (B, "cs_ev_fault"), (B, "reject_hor_vel"),
                               (B, "reject_ver_pos"), (B, "reject_yaw")],
    # the emergency yaw estimator (estimation/gsf.py), once it runs: PX4's EKF-GSF record
    "yaw_estimator_status": [(U64, "timestamp_sample"), (F, "yaw_composite"), (F, "yaw_variance"),
                             (B, "yaw_composite_valid"), ("float[5]", "yaw"), ("float[5]", "innov_vn"),
                             ("float[5]", "innov_ve"), ("float[5]", "weight")],
}
TOPICS.update(HEALTH_TOPICS)  # the sensors, controls, CPU and failsafe flags (health.py)

#: our FlightMode names → PX4 vehicle_status.nav_state (what Flight Review colours modes by)
NAV_STATE = {"ALTITUDE": 1, "POSITION": 2, "MISSION": 3, "HOLD": 4, "RETURN": 5, "OFFBOARD": 14,
             "STABILIZED": 15, "TAKEOFF": 17, "LAND": 18, "ORBIT": 21, "DESCEND": 12}
ARMING_STATE_STANDBY, ARMING_STATE_ARMED = 1, 2
VEHICLE_TYPE_ROTARY_WING = 1

_I = {c: i for i, c in enumerate(ROW_COLUMNS)}
# where each quantity starts in the row (a vector's components follow): integer indices, so that
# compiled (docs/benchmarks.md, "Compiled build"), every read is one tuple item, not a slice.
# Attitudes go out as PX4's body FRD → NED quaternion of the internal-frame ZYX angles:
# (w, x, −y, −z) of euler_to_quat (docs/frames.md)
_POS: Final = _I["pos_x"]
_VEL: Final = _I["vel_x"]
_EUL: Final = _I["roll"]
_RATE: Final = _I["rate_x"]
_RPOS: Final = _I["ref_pos_x"]
_RVEL: Final = _I["ref_vel_x"]
_RACC: Final = _I["ref_acc_x"]
_D1: Final = _I["delta1_x"]
_TH1: Final = _I["theta1_x"]
_ETAD: Final = _I["roll_d"]
_TQ: Final = _I["torque_x"]
_TQA: Final = _I["torque_ach_x"]
_CMD: Final = _I["omega1_cmd"]
_U: Final = _I["u0"]
_SAT: Final = _I["sat_thr_hi"]
_T: Final = _I["t"]
_TM: Final = _I["t_meas"]
_REFYAW: Final = _I["ref_yaw"]
_REFYR: Final = _I["ref_yaw_rate"]
_THR: Final = _I["thrust"]
_THRA: Final = _I["thrust_ach"]
_ARMED: Final = _I["armed"]
_MON: Final = _I["motors_on"]
_MODE: Final = _I["mode"]
_TICK: Final = _I["tick_period"]
_ZERO12: Final = (0.0,) * 12
_NAN10: Final = (NAN,) * 10  # actuator_motors' unused controls
_NAN6: Final = (NAN,) * 6  # actuator_servos' unused controls
# the row's blocks that are logged as they are (δ1..δ4 and ϑ1, ϑ2 follow each other in the row)
if ROW_COLUMNS[_D1:_D1 + 12] != tuple(f"delta{k}_{a}" for k in (1, 2, 3, 4) for a in "xyz") or \
        ROW_COLUMNS[_TH1:_TH1 + 6] != tuple(f"theta{k}_{a}" for k in (1, 2) for a in "xyz"):
    raise ImportError("ROW_COLUMNS no longer has δ1..δ4 and ϑ1, ϑ2 in a row")  # pragma: no cover


def _us(t: float) -> int:
    return int(round(t * 1e6))


@dataclass
class UlogContext:
    """What the topics read besides the row: the loop core (last measurement and setpoint),
    the commander's geodetic origin, the thrust that is 100 %, identity for the info records."""

    core: AutopilotCore  # its last measurement, setpoint, period, estimator, truth sample
    origin: Callable[[], Any]  # → GeoOrigin | None
    thrust_max: float
    airframe: str = ""
    registry: Any = None  # ParamRegistry: all parameters at start, changes in flight


class FlightTopics:
    """Writes one flight's topics into a `ULogWriter` (begin → on_tick … → end)."""

    def __init__(self, ctx: UlogContext) -> None:
        self.ctx = ctx
        rate = 1e6 / ctx.core.period_usec
        self._every_slow = max(1, int(round(rate / SLOW_HZ)))
        self._every_status = max(1, int(round(rate / STATUS_HZ)))
        # topic → ticks between its records, 0 = not logged: the flight's SDLOG_PROFILE (begin)
        self._every: dict[str, int] = {}
        self._gps_interval_us = 0
        self._gps_last = -(1 << 62)
        self._imu = ImuStats()
        self._cpu = CpuLoad()
        self._switches_logged = False  # manual_control_switches written (once, at the first sticks)
        self._every_cpu = max(1, -(-CPULOAD_US // ctx.core.period_usec))
        self.w: ULogWriter | None = None
        # built once (their record structs), subscribed anew by each flight's writer
        self.t: dict[str, Topic] = {name: Topic(name, fields) for name, fields in TOPICS.items()}
        # read once here, not at arming: reading the package metadata takes milliseconds (its
        # first call imports the email parser), which would make the arming tick miss ticks
        try:
            self._version = metadata.version("coaxpilot")
        except metadata.PackageNotFoundError:
            self._version = "unknown"
        self._n = 0
        self._ts = 0
        self._status_key: tuple[Any, Any, int] | None = None
        self._armed_time = 0
        # the control-rate records' packers, bound at `begin` (docs/logs.md: cost per tick)
        self._att: Callable[..., bytes] = unsubscribed_pack
        self._rates: Callable[..., bytes] = unsubscribed_pack
        self._att_sp: Callable[..., bytes] = unsubscribed_pack
        self._rates_sp: Callable[..., bytes] = unsubscribed_pack
        self._mixer: Callable[..., bytes] = unsubscribed_pack
        self._e_att = self._e_rates = self._e_att_sp = self._e_rates_sp = self._e_mixer = 0
        self._truth_logged: dict[str, int] = {}  # topic → timestamp_sample of its last groundtruth record [µs]

    # -- start / end ---------------------------------------------------------------------------
    def profile(self) -> int:
        """SDLOG_PROFILE now (the default set without a registry: a scenario's run)."""
        reg = self.ctx.registry
        if reg is None or "SDLOG_PROFILE" not in reg:
            return DEFAULT
        return int(reg.get("SDLOG_PROFILE"))

    def _plan(self) -> None:
        """Which topics this flight logs, every how many ticks (PX4's logger: a record when the
        topic's interval passed since its last one)."""
        period = self.ctx.core.period_usec
        ms = intervals(self.profile())
        self._every = {name: every_ticks(ms[name], period) if name in ms else 0 for name in self.t}
        self._every["estimator_status_flags"] = (max(self._every["estimator_status_flags"], self._every_slow)
                                                 if self._every["estimator_status_flags"] else 0)
        self._gps_interval_us = ms.get("vehicle_gps_position", 0) * 1000
        self._gps_last = -(1 << 62)
        e = self._every
        self._e_att, self._e_rates = e["vehicle_attitude"], e["vehicle_angular_velocity"]
        self._e_att_sp, self._e_rates_sp = e["vehicle_attitude_setpoint"], e["vehicle_rates_setpoint"]
        self._e_mixer = e["mixer_status"]

    def logged(self) -> list[str]:
        """The topics of the flight being written (the SDLOG_PROFILE read at its start)."""
        return [name for name, k in self._every.items() if k > 0]

    def begin(self, buf: bytearray, t0: float) -> None:
        w = self.w = ULogWriter(buf)
        self._n = 0
        self._ts = _us(t0)
        self._truth_logged = {}
        self._switches_logged = False
        self._status_key = None
        self._armed_time = self._ts
        self._plan()
        topics = [tp for tp in self.t.values() if self._every[tp.name] > 0]
        for tp in self.t.values():
            tp.pack = unsubscribed_pack  # a topic of an earlier flight's profile: not this one's
        w.start(self._ts)
        for tp in topics:
            w.define(tp)
        w.info("sys_name", "coaxpilot")
        w.info("ver_sw", self._version)
        w.info("ver_hw", "COAXPILOT_SITL")
        w.info("sys_os_name", platform.system())
        w.info("sys_toolchain", f"CPython {platform.python_version()}")
        w.info("sys_airframe", self.ctx.airframe or "coaxial")
        w.info("sys_mav_type", 3)  # MAV_TYPE_COAXIAL
        w.info("time_ref_utc", 0)
        reg = self.ctx.registry
        if reg is not None:
            for name, value in reg.values().items():
                w.parameter(name, value)
        for tp in topics:
            w.subscribe(tp)
        t = self.t  # the control-rate records, bound once (docs/logs.md: cost per tick)
        self._att = t["vehicle_attitude"].pack
        self._rates = t["vehicle_angular_velocity"].pack
        self._att_sp = t["vehicle_attitude_setpoint"].pack
        self._rates_sp = t["vehicle_rates_setpoint"].pack
        self._mixer = t["mixer_status"].pack

    def end(self) -> None:
        if self.w is not None:
            self.w.sync()
        self.w = None

    # -- in flight -----------------------------------------------------------------------------
    def _writer(self) -> ULogWriter:
        w = self.w
        if w is None:
            raise RuntimeError("ULog topics written outside a flight (begin … end)")
        return w

    def statustext(self, severity: int, text: str) -> None:
        if self.w is not None:
            self.w.log(severity, self._ts, text)

    def parameter_changed(self, name: str, value: int | float) -> None:
        if self.w is not None:
            self.w.parameter(name, value)

    def on_tick(self, r: Row) -> None:
        """Every control tick: the control topics; every k-th tick the slower ones."""
        w = self.w
        if w is None:
            return
        buf = w.buf
        ts = _us(r[_T])
        self._ts = ts
        tm = _us(r[_TM])
        n = self._n
        self._n = n + 1
        phi: float = r[_EUL]
        theta: float = r[_EUL + 1]
        p: float = r[_RATE]
        q: float = r[_RATE + 1]
        rr: float = r[_RATE + 2]
        e = self._e_att
        if e and n % e == 0:
            qw, qx, qy, qz = euler_to_quat(phi, theta, r[_EUL + 2])
            buf += self._att(ts, tm, qw, qx, -qy, -qz)
        e = self._e_rates
        if e and n % e == 0:
            buf += self._rates(ts, tm, p, -q, -rr)
        thr = -r[_THRA] / self.ctx.thrust_max
        e = self._e_att_sp
        if e and n % e == 0:
            qw, qx, qy, qz = euler_to_quat(r[_ETAD], r[_ETAD + 1], r[_ETAD + 2])
            buf += self._att_sp(ts, -r[_REFYR], qw, qx, -qy, -qz, 0.0, 0.0, thr)
        e = self._e_rates_sp
        if e and n % e == 0:
            # the backstepping's virtual rate ρ3 = w − δ4 (Euler-angle rates) in body axes:
            # Ω_d = Ω − W(η) δ4, with Ω = W(η) η̇ (ZYX) (docs/logs.md)
            d4x: float = r[_D1 + 9]
            d4y: float = r[_D1 + 10]
            d4z: float = r[_D1 + 11]
            sp, cp = math.sin(phi), math.cos(phi)
            st, ct = math.sin(theta), math.cos(theta)
            wx = d4x - st * d4z
            wy = cp * d4y + sp * ct * d4z
            wz = -sp * d4y + cp * ct * d4z
            buf += self._rates_sp(ts, p - wx, wy - q, wz - rr, 0.0, 0.0, thr)
        e = self._e_mixer
        if e and n % e == 0:
            c, a, b = _CMD, _TQ, _TQA
            buf += self._mixer(ts, r[c], r[c + 1], r[c + 2], r[c + 3], r[_THR], r[a], r[a + 1],
                               r[a + 2], r[_THRA], r[b], r[b + 1], r[b + 2], r[_SAT], r[_SAT + 1],
                               r[_SAT + 2], r[_SAT + 3], r[_SAT + 4], r[_SAT + 5])
        self._position(r, ts, tm, n)
        self._slow(r, ts, n)
        self._gps(ts)
        if self._every["vehicle_status"]:
            self._status(r, ts, n % self._every_status == 0)
        self._estimator_topics(ts, n)
        self._health(r, ts, tm, n)

    def _due(self, name: str, n: int) -> bool:
        """Whether tick `n` writes a record of `name` (logged, and its interval passed)."""
        e = self._every[name]
        return e > 0 and n % e == 0

    def _local_position(self, topic: Topic, ts: int, tsample: int, x: float, y: float,
                        z: float, vx: float, vy: float, vz: float, yaw: float,
                        valid: bool) -> None:
        o = self.ctx.origin()
        lat, lon, alt = (o.lat, o.lon, o.alt) if o is not None else (NAN, NAN, NAN)
        v = 1 if valid else 0
        g = 1 if o is not None else 0
        self._writer().data(topic, ts, tsample, v, v, v, v, x, -y, -z, vx, -vy, -vz, -yaw, g, g,
                            self._armed_time, lat, lon, alt)

    def _position(self, r: Row, ts: int, tm: int, n: int) -> None:
        t = self.t
        data = self._writer().data
        due = self._due
        ps, vs = _POS, _VEL
        if due("vehicle_local_position", n):
            self._local_position(t["vehicle_local_position"], ts, tm, r[ps], r[ps + 1], r[ps + 2],
                                 r[vs], r[vs + 1], r[vs + 2], r[_EUL + 2], True)
        sp, traj = due("vehicle_local_position_setpoint", n), due("trajectory_setpoint", n)
        if sp or traj:
            p, v, a = _RPOS, _RVEL, _RACC
            px, py, pz = r[p], -r[p + 1], -r[p + 2]  # NWU → NED
            vx, vy, vz = r[v], -r[v + 1], -r[v + 2]
            ax, ay, az = r[a], -r[a + 1], -r[a + 2]
            yaw, yr = -r[_REFYAW], -r[_REFYR]
            if sp:
                data(t["vehicle_local_position_setpoint"], ts, px, py, pz, yaw, yr, vx, vy, vz,
                     ax, ay, az, NAN, NAN, NAN)
            if traj:
                data(t["trajectory_setpoint"], ts, px, py, pz, vx, vy, vz, ax, ay, az, NAN, NAN,
                     NAN, yaw, yr)
        u = _U
        if due("actuator_outputs", n):
            data(t["actuator_outputs"], ts, 4, r[u], r[u + 1], r[u + 2], r[u + 3], *_ZERO12)
        if due("tracking_errors", n):
            data(t["tracking_errors"], ts, *r[_D1:_D1 + 12])  # δ1..δ4
        if due("ftdo_estimates", n):
            data(t["ftdo_estimates"], ts, *r[_TH1:_TH1 + 6])  # ϑ1, ϑ2
        k = _TICK
        if due("tick_timing", n):
            data(t["tick_timing"], ts, r[k] * 1e6, r[k + 1] * 1e6, r[k + 2] * 1e6, r[k + 3])
        core = self.ctx.core
        m = core.measurement
        if m is None:
            return
        # the simulator's state sample: the measurement itself on `truth`, the sample the
        # loop kept before the EKF replaced it with its estimate; each sample logged once per
        # topic (a state sample slower than the log: only the records that have a new one)
        g = m if core.estimator.name == "truth" else core.truth_sample
        if g is not None:
            mt = _us(g.t)
            gp, gv, ge, gw = g.pos, g.vel, g.euler, g.rates
            seen = self._truth_logged
            name = "vehicle_local_position_groundtruth"
            if due(name, n) and seen.get(name) != mt:
                seen[name] = mt
                self._local_position(t[name], ts, mt, gp[0], gp[1], gp[2], gv[0], gv[1], gv[2],
                                     ge[2], g.have_state)
            name = "vehicle_attitude_groundtruth"
            if due(name, n) and seen.get(name) != mt:
                seen[name] = mt
                qw, qx, qy, qz = euler_to_quat(ge[0], ge[1], ge[2])
                data(t[name], ts, mt, qw, qx, -qy, -qz)
            name = "vehicle_angular_velocity_groundtruth"
            if due(name, n) and seen.get(name) != mt:
                seen[name] = mt
                data(t[name], ts, mt, gw[0], -gw[1], -gw[2])
        if due("sensor_combined", n):
            gy, ac = m.gyro, m.accel
            dt = core.period_usec * self._every["sensor_combined"]
            data(t["sensor_combined"], ts, gy[0], -gy[1], -gy[2], dt, 0, ac[0], -ac[1], -ac[2], dt)

    def _slow(self, r: Row, ts: int, n: int) -> None:
        t = self.t
        data = self._writer().data
        m = self.ctx.core.measurement
        if m is not None and m.battery_voltage == m.battery_voltage and self._due("battery_status", n):
            data(t["battery_status"], ts, 1, m.battery_voltage, m.battery_voltage,
                 m.battery_current, m.battery_current, m.battery_consumed_mah, m.battery_remaining)
        if not self._due("vehicle_global_position", n):
            return
        o = self.ctx.origin()
        if o is None:
            return
        lat, lon, alt = o.to_global(r[_POS], r[_POS + 1], r[_POS + 2])
        data(t["vehicle_global_position"], ts, _us(r[_TM]), lat, lon, alt, 0.8, 1.2)

    def _gps(self, ts: int) -> None:
        """vehicle_gps_position: each fix of the simulated receiver as it arrives (its rate, its
        noise and latency, what the EKF fuses); nothing when the simulator has no receiver."""
        m = self.ctx.core.measurement
        if m is None or not m.gps_fresh or not self._every["vehicle_gps_position"] \
                or ts - self._gps_last < self._gps_interval_us:
            return
        self._gps_last = ts
        vn, ve, vd = m.gps_vel_nwu[0], -m.gps_vel_nwu[1], -m.gps_vel_nwu[2]  # NWU → NED
        valid = vn == vn
        gs = math.hypot(vn, ve) if valid else NAN
        self._writer().data(
            self.t["vehicle_gps_position"], ts, m.gps_lat_e7,
            m.gps_lon_e7, m.gps_alt_mm, m.gps_eph, m.gps_epv, gs, vn, ve, vd,
            math.atan2(ve, vn) if valid else NAN, 0, 0, valid, m.gps_fix, m.gps_sats,
            m.gps_eph, m.gps_epv, NAN)  # HIL_GPS' eph / epv are its HDOP / VDOP (× 100 on the wire)

    def _status(self, r: Row, ts: int, due: bool) -> None:
        armed = r[_ARMED]
        mode = r[_MODE]
        sp = self.ctx.core.setpoint
        landed = 1 if (sp is None or sp.reset_controller or not r[_MON]) else 0
        key = (armed, mode, landed)
        if key == self._status_key and not due:
            return
        if armed and (self._status_key is None or not self._status_key[0]):
            self._armed_time = ts
        self._status_key = key
        data = self._writer().data
        data(self.t["vehicle_status"], ts, self._armed_time,
             ARMING_STATE_ARMED if armed else ARMING_STATE_STANDBY, NAV_STATE.get(mode, 4),
             VEHICLE_TYPE_ROTARY_WING, 0, 0, 0, 0, 0)
        if self._every["vehicle_land_detected"]:
            data(self.t["vehicle_land_detected"], ts, landed, landed, landed, 0)

    def _health(self, r: Row, ts: int, tm: int, n: int) -> None:
        """The topics of `autopilot.ulog.health`: controls, sensors, IMU vibration, CPU, flags."""
        t, due = self.t, self._due
        data = self._writer().data
        tmax = self.ctx.thrust_max
        if due("vehicle_thrust_setpoint", n):
            data(t["vehicle_thrust_setpoint"], ts, tm, 0.0, 0.0, -r[_THR] / tmax)  # FRD: up is −z
        if due("vehicle_torque_setpoint", n):  # [N·m] as the mixer got them (not normalized), FRD
            a = _TQ
            data(t["vehicle_torque_setpoint"], ts, tm, r[a], -r[a + 1], -r[a + 2])
        u = _U
        if due("actuator_motors", n):  # the two rotors' normalized channels
            data(t["actuator_motors"], ts, tm, 0, r[u], r[u + 1], *_NAN10)
        if due("actuator_servos", n):  # the two swashplate servos'
            data(t["actuator_servos"], ts, tm, r[u + 2], r[u + 3], *_NAN6)
        m = self.ctx.core.measurement
        if m is None:
            return
        self._imu.add(m.accel, m.gyro)
        if due("vehicle_imu_status", n):
            ma, mg, va, vg = self._imu.take()
            rate = 1e6 / self.ctx.core.period_usec
            data(t["vehicle_imu_status"], ts, IMU_DEVICE_ID, IMU_DEVICE_ID, 0, 0, 0, 0, 0, 0, 0, 0,
                 rate, rate, rate, rate, self._imu.accel_vib, self._imu.gyro_vib, 0.0,
                 ma[0], -ma[1], -ma[2], mg[0], -mg[1], -mg[2], va[0], va[1], va[2], vg[0], vg[1],
                 vg[2], m.baro_temp, m.baro_temp)
        mg3 = m.mag
        if mg3[0] == mg3[0] and due("vehicle_magnetometer", n):
            data(t["vehicle_magnetometer"], ts, tm, MAG_DEVICE_ID, mg3[0], -mg3[1], -mg3[2], 0)
        p, tc = m.baro_pressure, m.baro_temp
        if p == p:
            if due("vehicle_air_data", n):
                data(t["vehicle_air_data"], ts, tm, BARO_DEVICE_ID, m.pressure_alt, p, tc, 1,
                     air_density(p, tc), 0)
            if due("sensor_baro", n):
                data(t["sensor_baro"], ts, tm, BARO_DEVICE_ID, p, tc, 0)
        if self._every["cpuload"] and n % self._every_cpu == 0:
            load, ram = self._cpu.sample()
            data(t["cpuload"], ts, load, ram)
        sp = self.ctx.core.setpoint
        if sp is not None and sp.sticks is not None:
            self._sticks(r, ts, n, sp.sticks)
        if self._every["failsafe_flags"] and n % self._every_status == 0:
            s = self.ctx.core.estimator.status
            ekf = self.ctx.core.estimator.name != "truth"
            att_bad = 1 if ekf and not s.aligned else 0
            pos_bad = 1 if ekf and (s.diverged or not s.aligned) else 0
            data(t["failsafe_flags"], ts, att_bad, att_bad, pos_bad, pos_bad, pos_bad, pos_bad,
                 1 if self.ctx.origin() is None else 0, 0, 0, 0, 0, 0, 0)

    def _sticks(self, r: Row, ts: int, n: int, s: ManualInput) -> None:
        """manual_control_setpoint (PX4's axes, throttle 2 z − 1; valid within COM_RC_LOSS_T), the switches once."""
        data = self._writer().data
        if not self._switches_logged and self._every["manual_control_switches"]:
            self._switches_logged = True
            data(self.t["manual_control_switches"], ts, _us(s.t), 0, 0, 0)
        if not self._due("manual_control_setpoint", n):
            return
        reg = self.ctx.registry
        have = reg is not None and "COM_RC_LOSS_T" in reg
        valid = r[_T] - s.t <= (reg.get_float("COM_RC_LOSS_T") if have else 0.5)
        dz = reg.get_float("MPC_HOLD_DZ") if have else 0.1  # out of the deadzone: "moving"
        moving = max(abs(s.roll), abs(s.pitch), abs(s.yaw), abs(s.climb)) > dz
        data(self.t["manual_control_setpoint"], ts, _us(s.t), valid, SOURCE_MAVLINK_0, s.roll, s.pitch,
             s.yaw, s.climb, NAN, NAN, NAN, moving)

    def _estimator_topics(self, ts: int, n: int) -> None:
        """estimator_status (test ratios, accuracies, reset counters) and its flags, at
        SLOW_HZ, while the loop flies on the EKF; the estimate itself is vehicle_local_position
        and vehicle_attitude (the row), the truth the *_groundtruth topics."""
        est = self.ctx.core.estimator
        if est.name == "truth":
            return
        s = est.status
        f: int = s.faults
        data = self._writer().data
        if self._due("estimator_status", n):
            data(self.t["estimator_status"], ts, ts, s.vel_ratio, s.pos_horiz_ratio, s.hgt_ref_ratio,
                 s.mag_ratio, s.pos_horiz_accuracy, s.pos_vert_accuracy,
                 s.pos_reset_count & 0xFF, s.yaw_reset_count & 0xFF, 0.0, 0, 0)  # EKF2 logs the LPE flags 0
        if self._due("yaw_estimator_status", n) and s.gsf_yaw_var < math.inf:
            # NED yaw (clockwise) and east innovations: the NWU values' signs flipped
            data(self.t["yaw_estimator_status"], ts, ts, -s.gsf_yaw, s.gsf_yaw_var, s.gsf_valid,
                 *[-y for y in s.gsf_yaws], *s.gsf_innov_x, *[-v for v in s.gsf_innov_y],
                 *s.gsf_weights)
        if not self._due("estimator_status_flags", n):
            return
        data(self.t["estimator_status_flags"], ts, s.aligned,
             s.aligned and (s.mag_ok or s.ev_yaw_fusing), s.gps_fusing, s.baro_ok,
             s.mag_ok and not s.ev_yaw_fusing, s.dead_reckoning, s.diverged,
             s.gps_rejects & 0xFFFFFFFF, s.ev_pos_fusing, s.ev_hgt_fusing, s.ev_vel_fusing,
             s.ev_yaw_fusing, f & FAULT_GPS != 0, f & FAULT_BARO != 0, f & FAULT_MAG != 0,
             f & FAULT_GPS_HGT != 0, f & FAULT_EV != 0, s.vel_ratio > 1.0, s.hgt_ref_ratio > 1.0,
             s.mag_ratio > 1.0)


def _self_check() -> None:  # every topic's record packs (fields ↔ struct codes)
    for name, fields in TOPICS.items():
        Topic(name, fields)


_self_check()
__all__ = ["FlightTopics", "TOPICS", "UlogContext"]


def flight_topics(parts: Any) -> FlightTopics:
    """The topics of an `AutopilotParts` (core, commander's origin, registry, airframe)."""
    af = parts.airframe
    src = getattr(af, "source", "") or ""
    return FlightTopics(UlogContext(
        core=parts.core, origin=lambda: getattr(parts.commander, "origin", None),
        thrust_max=af.thrust_max, airframe=str(src).rsplit("/", 1)[-1], registry=parts.registry))
