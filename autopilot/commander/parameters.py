"""Parameters of the commander, guidance, missions, land detector and offboard (PX4-style names).

Defaults suit the 0.41 kg coaxial of the paper flown by the Table-2 gains (closed-loop poles near
−1 ± i rad/s): gentle accelerations keep the tracking error small. All SI (rad, not degrees).
"""

from __future__ import annotations

from autopilot.guidance.planner import Limits
from autopilot.params import Param, ParamRegistry, param

from .gcs_params import GCS_PARAMS
from .mission import MissionLimits

OBL_HOLD, OBL_LAND, OBL_RETURN = 0, 1, 2

COMMANDER_PARAMS: tuple[Param, ...] = (
    # guidance limits
    param("MPC_XY_CRUISE", float, 5.0, 0.1, 10.0, "m/s", "Horizontal speed for go-to, missions, Return"),
    param("MPC_XY_VEL_MAX", float, 12.0, 0.1, 15.0, "m/s", "Largest horizontal speed (offboard, DO_CHANGE_SPEED)"),
    param("MPC_Z_VEL_MAX_UP", float, 3.0, 0.1, 5.0, "m/s", "Largest climb speed"),
    param("MPC_Z_VEL_MAX_DN", float, 1.5, 0.1, 5.0, "m/s", "Largest descent speed"),
    param("MPC_ACC_HOR", float, 0.8, 0.1, 10.0, "m/s²", "Horizontal acceleration of the references"),
    param("MPC_ACC_VERT", float, 0.8, 0.1, 10.0, "m/s²", "Vertical acceleration of the references"),
    param("MPC_JERK_MAX", float, 3.0, 0.2, 100.0, "m/s³", "Jerk of the references"),
    param("OFB_ACC_FRAC", float, 0.5, 0.1, 1.0, "",
          "Share of the tilt/thrust acceleration envelope an offboard stream may use; beyond, it is slowed along its path"),
    param("MPC_YAWRAUTO_MAX", float, 0.8, 0.05, 6.0, "rad/s", "Yaw rate of the references"),
    param("MPC_YAW_ACC", float, 1.5, 0.05, 20.0, "rad/s²", "Yaw acceleration of the references"),
    param("MPC_TKO_SPEED", float, 1.5, 0.1, 5.0, "m/s", "Take-off climb speed"),
    param("MPC_LAND_SPEED", float, 0.4, 0.05, 2.0, "m/s", "Final landing descent speed"),
    param("MPC_LAND_ALT1", float, 1.5, 0.0, 50.0, "m", "Height above home where the slow landing descent starts"),
    # missions
    param("MIS_TAKEOFF_ALT", float, 2.0, 0.3, 100.0, "m", "Take-off altitude above home (take-off without altitude)"),
    param("MIS_ACC_RAD", float, 0.3, 0.05, 50.0, "m", "Waypoint horizontal acceptance radius (item param2 = 0)"),
    param("MIS_ACC_ALT", float, 0.2, 0.05, 20.0, "m", "Waypoint vertical acceptance"),
    param("MIS_DIST_MAX", float, 1000.0, 1.0, 100000.0, "m", "Mission items farther from home are refused at upload"),
    param("MIS_ALT_MAX", float, 120.0, 1.0, 10000.0, "m", "Mission items higher above home are refused at upload"),
    # return
    param("RTL_RETURN_ALT", float, 5.0, 0.5, 500.0, "m", "Return: climb to at least this height above home"),
    param("RTL_LAND_DELAY", float, 0.0, 0.0, 300.0, "s", "Return: hover above home this long before landing"),
    # arming, disarming, failsafe
    param("COM_DISARM_LAND", float, 2.0, -1.0, 60.0, "s", "Auto-disarm this long after landing (-1: never)"),
    param("COM_DISARM_PRFLT", float, 10.0, -1.0, 600.0, "s", "Auto-disarm if armed on the ground without take-off (-1: never)"),
    param("COM_SPOOLUP_T", float, 1.0, 0.1, 10.0, "s", "Motor spool-up (and spool-down) time before lift-off"),
    param("COM_ARM_TILT", float, 0.35, 0.02, 1.5, "rad", "Arming refused if roll or pitch is larger"),
    param("COM_MEAS_TMO", float, 0.1, 0.005, 10.0, "s", "Arming refused if the measurement is older"),
    param("COM_OF_LOSS_T", float, 0.5, 0.05, 60.0, "s", "Offboard setpoint stream timeout"),
    param("SYS_FAILURE_EN", "enum", 0, unit="",
          description="Failure injection over MAVLink (MAV_CMD_INJECT_FAILURE, into the simulator): "
                      "0 disabled, refused with DENIED (PX4's default), 1 enabled",
          choices={0: "Disabled", 1: "Enabled"}),
    param("COM_OBL_ACT", "enum", OBL_HOLD, unit="", description="Action on offboard loss",
          choices={OBL_HOLD: "Hold", OBL_LAND: "Land", OBL_RETURN: "Return"}),
    # land detector
    param("LND_VZ_MAX", float, 0.25, 0.02, 5.0, "m/s", "Landed: vertical speed below this"),
    param("LND_VXY_MAX", float, 0.5, 0.02, 5.0, "m/s", "Landed: horizontal speed below this"),
    param("LND_THR_FRAC", float, 0.8, 0.05, 1.0, "", "Landed: thrust below this fraction of hover thrust"),
    param("LND_ALT_MAX", float, 0.5, 0.05, 20.0, "m", "Landed: height above home below this"),
    param("LND_TRIG_T", float, 0.5, 0.02, 10.0, "s", "Landed: conditions held this long"),
    # offboard
    param("OFB_FILT_W", float, 4.0, 0.5, 50.0, "rad/s", "Offboard setpoint filter bandwidth ω (poles at −ω)"),
)


def define_commander_params(reg: ParamRegistry) -> None:
    """Add every commander/guidance parameter to `reg` (idempotent)."""
    reg.define_all(COMMANDER_PARAMS)
    reg.define_all(GCS_PARAMS)  # identity and what QGC reads (gcs_params.py)


def limits_from(reg: ParamRegistry, v_xy: float | None = None, v_up: float | None = None,
                v_down: float | None = None) -> Limits:
    """Guidance limits from the parameters (speeds can be overridden, e.g. DO_CHANGE_SPEED)."""
    g = reg.get_float
    cruise = min(g("MPC_XY_CRUISE"), g("MPC_XY_VEL_MAX"))  # never above the maximum
    return Limits(
        v_xy=cruise if v_xy is None else v_xy,
        v_up=g("MPC_Z_VEL_MAX_UP") if v_up is None else v_up,
        v_down=g("MPC_Z_VEL_MAX_DN") if v_down is None else v_down,
        a_xy=g("MPC_ACC_HOR"),
        a_z=g("MPC_ACC_VERT"),
        j_max=g("MPC_JERK_MAX"),
        yaw_rate=g("MPC_YAWRAUTO_MAX"),
        yaw_acc=g("MPC_YAW_ACC"),
    )


def offboard_limits(reg: ParamRegistry) -> Limits:
    """Offboard may fly up to the maximum speeds (the stream decides the speed)."""
    return limits_from(reg, v_xy=reg.get_float("MPC_XY_VEL_MAX"))


def mission_limits(reg: ParamRegistry) -> MissionLimits:
    g = reg.get_float
    return MissionLimits(
        dist_max=g("MIS_DIST_MAX"),
        alt_max=g("MIS_ALT_MAX"),
        speed_max=g("MPC_XY_VEL_MAX"),
        climb_max=g("MPC_Z_VEL_MAX_UP"),
        descent_max=g("MPC_Z_VEL_MAX_DN"),
    )
