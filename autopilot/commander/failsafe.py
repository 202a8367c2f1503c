"""The failsafe table: every failsafe, its trigger parameters, its action and its clearing rule,
in one place; plus the small per-failsafe state machine the commander runs every tick.

Why a table: a user (and the README's "Safety" section) must be able to read what the vehicle
does when something goes wrong, and a test must be able to walk every row. The commander
computes each row's condition (it knows the state), this module decides when a condition is an
episode, when its action is due, what is announced, and which SYS_STATUS health bits and
HEARTBEAT system_status follow.

Life of one failsafe (one "episode"):

    condition true ──▶ ACTIVE: announced at once (STATUSTEXT at the row's severity, log),
                       health bit cleared, system_status CRITICAL (EMERGENCY for some rows)
    ACTIVE, `delay` elapsed ──▶ the action is applied once (announced)
    condition false ──▶ CLEARED (announced); the action already taken is not undone (the pilot
                        decides what to do next, as in PX4)

Priority: an action is applied only if it is stronger than the failsafe action still in
effect (NONE < WARN < HOLD < RETURN < LAND < Descend < blind descent < TERMINATE), so a GCS loss does
not turn a battery-critical landing back into a Return. The pilot overrides a failsafe action
by commanding another mode; a later, new episode acts again.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from enum import IntEnum

from pymavlink.dialects.v20 import common as mavlink

from autopilot.params import Param, ParamRegistry, param

from .failure_detector import AttitudeDetector

log = logging.getLogger(__name__)
M = mavlink


class Action(IntEnum):
    """What a failsafe does (the value is the parameter value and the priority rank)."""

    NONE = 0
    WARN = 1
    HOLD = 2
    RETURN = 3
    LAND = 4  # for the measurement-loss row: the blind descent
    TERMINATE = 5


ACTION_NAMES = {a.value: a.name.capitalize() for a in Action}
#: rank of the blind descent between LAND and TERMINATE (not a parameter value)
BLIND_RANK = 4.5
#: rank of Descend (the landing without a horizontal position, descend_mode.py): above a Land,
#: which needs the position, below the blind descent, which needs no estimate at all
DESCEND_RANK = 4.2

# SYS_STATUS bits each row clears from onboard_control_sensors_health while active
BIT_GCS = 0  # no MAVLink bit for the telemetry link; announced by system_status and text only
BIT_OFFBOARD = M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
BIT_RC = M.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
BIT_FENCE = M.MAV_SYS_STATUS_GEOFENCE
BIT_BATTERY = M.MAV_SYS_STATUS_SENSOR_BATTERY
BIT_MEAS = (M.MAV_SYS_STATUS_SENSOR_VISION_POSITION | M.MAV_SYS_STATUS_SENSOR_GPS
            | M.MAV_SYS_STATUS_AHRS)
BIT_GPS = M.MAV_SYS_STATUS_SENSOR_GPS
BIT_AHRS = M.MAV_SYS_STATUS_AHRS
BIT_ATTITUDE = M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
BIT_AUTHORITY = (M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
                 | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                 | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)
#: every bit the failsafes report on (the MAVLink layer marks them present and enabled)
MONITORED_BITS = (BIT_OFFBOARD | BIT_FENCE | BIT_BATTERY | BIT_MEAS | BIT_AUTHORITY | BIT_ATTITUDE | BIT_GPS
                  | BIT_AHRS)


@dataclass(frozen=True)
class FailsafeSpec:
    """One row of the table (also the README row)."""

    key: str
    title: str  # announced as "Failsafe: <title>"
    trigger: str
    params: tuple[str, ...]  # trigger parameters
    action_param: str | None  # parameter holding the Action (None: fixed)
    default: str  # default action, for the README
    clearing: str
    health_bit: int
    severity: int  # MAV_SEVERITY of the announcement
    emergency: bool = False  # system_status EMERGENCY rather than CRITICAL
    delay_param: str | None = None  # action applied this long after the trigger (warn first)


_ACT_CHOICES = dict(ACTION_NAMES)

FAILSAFES: tuple[FailsafeSpec, ...] = (
    FailsafeSpec(
        "gcs_loss", "GCS link lost",
        "no GCS HEARTBEAT for COM_DL_LOSS_T while armed and in the air, after a GCS was seen",
        ("COM_DL_LOSS_T",), "NAV_DLL_ACT", "none: disabled, as PX4 (NAV_DLL_ACT = 0; set 3 for Return)",
        "a GCS HEARTBEAT arrives; the action continues until the pilot commands another mode",
        BIT_GCS, M.MAV_SEVERITY_CRITICAL,
    ),
    FailsafeSpec(
        "offboard_loss", "offboard setpoints lost",
        "in Offboard, no setpoint for COM_OF_LOSS_T; still none COM_OBL_RTL_T after the first action",
        ("COM_OF_LOSS_T", "COM_OBL_RTL_T"), "COM_OBL_ACT", "Hold, then Return",
        "the pilot commands a mode (Offboard again needs a fresh stream)",
        BIT_OFFBOARD, M.MAV_SEVERITY_WARNING,
    ),
    FailsafeSpec(
        "rc_loss", "manual control lost",
        "in a mode that flies the sticks (Position with sticks, Altitude), no stick input "
        "(MANUAL_CONTROL) for COM_RC_LOSS_T while flying; still none in the fallback it put us in",
        ("COM_RC_LOSS_T",), "NAV_RCL_ACT", "Return (PX4's values: 0 disabled, 1 Hold, 2 Return, 3 Land, 5 Terminate)",
        "stick input again (\"Manual control regained after … s\"); the action continues until the pilot "
        "commands another mode",
        BIT_RC, M.MAV_SEVERITY_CRITICAL,
    ),
    FailsafeSpec(
        "geofence", "geofence breach",
        "position outside the fence zones, above GF_MAX_VER_DIST or beyond GF_MAX_HOR_DIST from home",
        ("GF_MAX_HOR_DIST", "GF_MAX_VER_DIST"), "GF_ACTION", "Return (Land if above the return altitude limit)",
        "back inside the fence; the action continues until the pilot commands another mode",
        BIT_FENCE, M.MAV_SEVERITY_CRITICAL,
    ),
    FailsafeSpec(
        "battery_low", "battery low",
        "remaining charge below BAT_LOW_THR (warned at once, action after COM_BAT_ACT_T)",
        ("BAT_LOW_THR", "COM_BAT_ACT_T"), "BAT_LOW_ACT", "warn, then Return",
        "latched until disarmed; on the ground it clears when the charge is above the threshold",
        BIT_BATTERY, M.MAV_SEVERITY_WARNING, delay_param="COM_BAT_ACT_T",
    ),
    FailsafeSpec(
        "battery_crit", "battery critical",
        "remaining charge below BAT_CRIT_THR (warned at once, action after COM_BAT_ACT_T)",
        ("BAT_CRIT_THR", "COM_BAT_ACT_T"), "BAT_CRIT_ACT", "Land",
        "latched until disarmed; on the ground it clears when the charge is above the threshold",
        BIT_BATTERY, M.MAV_SEVERITY_CRITICAL, delay_param="COM_BAT_ACT_T",
    ),
    FailsafeSpec(
        "meas_loss", "measurement lost",
        "state measurement older than COM_MEAS_TMO, non-finite, or frozen (unchanged while the IMU "
        "moves) for COM_MEAS_FRZ_T, while flying",
        ("COM_MEAS_TMO", "COM_MEAS_FRZ_T"), "COM_MEAS_ACT", "blind descent (FS_BLIND_THR), disarm on the ground",
        "measurement good again for COM_MEAS_REC_T: the blind descent becomes a normal Land",
        BIT_MEAS, M.MAV_SEVERITY_EMERGENCY, emergency=True,
    ),
    FailsafeSpec(
        "authority", "loss of control authority",
        "the mixer saturated persistently: saturated time (leaky, decays when not) above COM_SAT_T",
        ("COM_SAT_T",), "COM_SAT_ACT", "warn",
        "the leaky saturation time decays back to zero",
        BIT_AUTHORITY, M.MAV_SEVERITY_CRITICAL, emergency=True,
    ),
    FailsafeSpec(
        "attitude", "attitude failure",
        "PX4's failure detector: roll above FD_FAIL_R or pitch above FD_FAIL_P for longer than "
        "FD_FAIL_R_TTRI / FD_FAIL_P_TTRI (an excursion moving from one axis to the other counts as "
        "one), while flying",
        ("FD_FAIL_R", "FD_FAIL_P", "FD_FAIL_R_TTRI", "FD_FAIL_P_TTRI", "COM_LKDOWN_TKO"), "CBRK_FLIGHTTERM",
        "Terminate (motors off, disarm); CBRK_FLIGHTTERM = 121212: warn, but disarm within COM_LKDOWN_TKO "
        "of lift-off",
        "roll and pitch back within the limits; a termination is not undone (HEARTBEAT "
        "MAV_STATE_FLIGHT_TERMINATION, arming refused until the autopilot restarts)",
        BIT_ATTITUDE, M.MAV_SEVERITY_CRITICAL, emergency=True,
    ),
    # the estimator rows (docs/estimation.md): they hold only with the `ekf` estimator
    FailsafeSpec(
        "gps_loss", "position aiding lost",
        "the EKF dead-reckons (no GPS position fused for 1 s), or its GPS (or external vision) "
        "is faulty (innovations rejected for EST_FAULT_T, or a reset forced by them: PX4's "
        "position-invalid failsafe), while flying: warned at once, the action after "
        "COM_GPS_LOSS_T",
        ("COM_GPS_LOSS_T",), "COM_GPS_LOSS_ACT", "warn (the mission flies on), then Land",
        "GPS fused again and not faulty (its innovations in their gate for 5 s; the estimate is "
        "reset to it and guidance shifts by the step)",
        BIT_GPS, M.MAV_SEVERITY_CRITICAL, delay_param="COM_GPS_LOSS_T",
    ),
    FailsafeSpec(
        "pos_invalid", "local position lost",
        "the EKF dead-reckoned longer than EKF2_NOAID_TOUT (PX4: the local position's xy_valid "
        "drops), while armed; it acts in a mode that needs the position (all but Altitude, "
        "Stabilized, Offboard on attitude setpoints), and a Land any row asks for meanwhile is a "
        "Descend",
        ("EKF2_NOAID_TOUT",), None,
        "Descend (PX4's nav_state 12, HEARTBEAT AUTO / LAND): level attitude (the estimate's hover "
        "trim), Land's descent speeds on the height estimate (MPC_Z_VEL_MAX_DN, MPC_LAND_SPEED below "
        "MPC_LAND_ALT1), yaw held, disarm after the touchdown (Land if the controller has no "
        "attitude path)",
        "GPS (or vision) fused again: a Descend in progress becomes a Land there",
        BIT_GPS, M.MAV_SEVERITY_CRITICAL,
    ),
    FailsafeSpec(
        "est_sensor", "estimator sensor fault",
        "the magnetometer heading or the height reference (baro, or GPS height) innovations "
        "rejected for EST_FAULT_T, or a yaw reset forced by them, while armed (PX4: a health "
        "warning in flight, arming refused: COM_ARM_EKF_YAW / _HGT)",
        ("EST_FAULT_T",), None, "warn",
        "its innovations in their gate for 5 s",
        BIT_AHRS, M.MAV_SEVERITY_WARNING,
    ),
    FailsafeSpec(
        "est_fault", "estimator diverged",
        "the EKF's state or covariance is non-finite, or its horizontal position variance is above "
        "EKF2_DIV_VAR while GPS or vision aids it (dead reckoning is the gps_loss row), while armed",
        ("EKF2_DIV_VAR",), "COM_EST_ACT", "Land (the blind descent if the estimate is unusable)",
        "latched until the estimator is healthy again (it is not reset in flight)",
        BIT_AHRS, M.MAV_SEVERITY_EMERGENCY, emergency=True,
    ),
)
SPECS: dict[str, FailsafeSpec] = {s.key: s for s in FAILSAFES}

FAILSAFE_PARAMS: tuple[Param, ...] = (
    # 0 (disabled) as PX4: a ground station that is not always connected (one-shot coax-gcs
    # commands, a script) would otherwise see the vehicle return between its commands
    param("NAV_DLL_ACT", "enum", int(Action.NONE),
          description="Action on GCS link loss (0: disabled, the row does not trigger)",
          choices=_ACT_CHOICES),
    param("COM_DL_LOSS_T", float, 10.0, 1.0, 300.0, "s", "GCS link lost after this long without a GCS HEARTBEAT"),
    param("COM_OBL_RTL_T", float, 5.0, -1.0, 600.0, "s",
          "Offboard loss: Return this long after the first action if the stream is still lost (-1: never)"),
    param("GF_ACTION", "enum", int(Action.RETURN), description="Action on a geofence breach",
          choices=_ACT_CHOICES),
    param("GF_MAX_HOR_DIST", float, 0.0, 0.0, 100000.0, "m", "Geofence: largest distance from home (0: off)"),
    param("GF_MAX_VER_DIST", float, 0.0, 0.0, 10000.0, "m", "Geofence: largest height above home (0: off)"),
    param("BAT_LOW_THR", float, 0.15, 0.05, 0.5, "", "Battery low below this remaining fraction"),
    param("BAT_CRIT_THR", float, 0.07, 0.01, 0.3, "", "Battery critical below this remaining fraction"),
    param("BAT_LOW_ACT", "enum", int(Action.RETURN), description="Action on battery low",
          choices=_ACT_CHOICES),
    param("BAT_CRIT_ACT", "enum", int(Action.LAND), description="Action on battery critical",
          choices=_ACT_CHOICES),
    param("COM_BAT_ACT_T", float, 5.0, 0.0, 60.0, "s", "Battery failsafe: warn, act this long later"),
    param("COM_MEAS_ACT", "enum", int(Action.LAND), description="Action on measurement loss (Land = blind descent)",
          choices={int(Action.WARN): "Warn", int(Action.LAND): "Land", int(Action.TERMINATE): "Terminate"}),
    param("COM_MEAS_FRZ_T", float, 0.2, 0.02, 10.0, "s", "Measurement frozen this long (IMU moving) counts as lost"),
    param("COM_MEAS_REC_T", float, 1.0, 0.05, 60.0, "s", "Measurement good this long ends a blind descent (then Land)"),
    param("FS_BLIND_THR", float, 0.9, 0.5, 1.0, "", "Blind descent: lowest thrust, fraction of hover thrust"),
    param("FS_BLIND_VZ", float, 0.5, 0.1, 3.0, "m/s", "Blind descent: descent speed (held with the barometer)"),
    param("COM_SAT_T", float, 1.0, 0.05, 60.0, "s", "Loss of control authority after this much persistent saturation"),
    param("COM_SAT_ACT", "enum", int(Action.WARN), description="Action on loss of control authority",
          choices=_ACT_CHOICES),
)


def define_failsafe_params(reg: ParamRegistry) -> None:
    reg.define_all(FAILSAFE_PARAMS)


@dataclass(slots=True)
class FailsafeState:
    """Per-row episode bookkeeping."""

    active: bool = False
    since: float = 0.0  # condition onset
    acted: bool = False  # action applied in this episode
    acted_at: float = 0.0
    action: float = 0.0  # the Action applied (or BLIND_RANK for the blind descent)
    detail: str = ""


@dataclass(frozen=True, slots=True)
class Due:
    """An action the commander must apply now."""

    key: str
    action: int  # Action value
    detail: str


class FailsafeMonitor:
    """Runs the episodes of every row; the commander supplies conditions and applies actions."""

    def __init__(self, params: ParamRegistry) -> None:
        define_failsafe_params(params)
        self.params = params
        self.state: dict[str, FailsafeState] = {s.key: FailsafeState() for s in FAILSAFES}
        self.attitude = AttitudeDetector(params)  # the `attitude` row's detector (failure_detector.py)
        self.terminated = False  # a Terminate action was applied (latched: arming is refused after it)
        self._announce: list[tuple[str, int]] = []  # (text, severity) since the last drain

    # ---- conditions in, actions out ---------------------------------------------------------
    def condition(self, key: str, t: float, holds: bool, detail: str = "") -> Due | None:
        """Feed a row's condition at time t; returns the action due now (once per episode)."""
        st = self.state[key]
        if not holds:
            if st.active:
                st.active = False
                st.acted = False
                self._say(f"{SPECS[key].title[0].upper()}{SPECS[key].title[1:]}: cleared",
                          M.MAV_SEVERITY_INFO)
            return None
        spec = SPECS[key]
        if not st.active:
            st.active = True
            st.since = t
            st.acted = False
            st.detail = detail
            self._say(f"Failsafe: {spec.title}" + (f" ({detail})" if detail else ""), spec.severity)
        if st.acted:
            return None
        delay = self.params.get_float(spec.delay_param) if spec.delay_param else 0.0
        if t - st.since < delay:
            return None
        act = int(self.params.get(spec.action_param)) if spec.action_param else int(Action.WARN)
        return Due(key, act, st.detail or detail)

    def set_terminated(self, terminated: bool) -> None:
        """A Terminate was applied (True), or the vehicle was armed again after one (False)."""
        self.terminated = terminated

    def mark_acted(self, key: str, t: float, action: float) -> None:
        st = self.state[key]
        st.acted = True
        st.acted_at = t
        st.action = action

    def escalate_due(self, key: str, t: float, after: float) -> bool:
        """True once `after` seconds passed since the row acted (second-stage timeouts)."""
        st = self.state[key]
        return st.active and st.acted and after >= 0.0 and t - st.acted_at >= after

    def reset(self, key: str | None = None) -> None:
        """Forget episodes (all rows, or one) without announcing (e.g. at disarm)."""
        for k, st in self.state.items():
            if key is None or k == key:
                st.active = st.acted = False

    # ---- what the ground station sees -------------------------------------------------------
    def active(self) -> tuple[str, ...]:
        return tuple(k for k, st in self.state.items() if st.active)

    def unhealthy_bits(self) -> int:
        bits = 0
        for k, st in self.state.items():
            if st.active:
                bits |= SPECS[k].health_bit
        return bits

    def system_status(self) -> int | None:
        """MAV_STATE_FLIGHT_TERMINATION after a Terminate (as PX4), MAV_STATE_EMERGENCY /
        CRITICAL while a row is active, else None (caller decides)."""
        if self.terminated:
            return int(M.MAV_STATE_FLIGHT_TERMINATION)
        status = None
        for k, st in self.state.items():
            if st.active:
                if SPECS[k].emergency:
                    return int(M.MAV_STATE_EMERGENCY)
                status = int(M.MAV_STATE_CRITICAL)
        return status

    def _say(self, text: str, severity: int) -> None:
        log.log(logging.WARNING if severity <= M.MAV_SEVERITY_WARNING else logging.INFO, "failsafe: %s", text)
        self._announce.append((text, severity))

    def drain(self) -> list[tuple[str, int]]:
        out, self._announce = self._announce, []
        return out
