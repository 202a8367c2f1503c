"""SET_ATTITUDE_TARGET over UDP (pymavlink framing) on the in-process harness: type_mask, the
NED/FRD → NWU/FLU conversion and the thrust scaling to the commander's attitude target, bad
input refused with a STATUSTEXT and nothing changed."""

from __future__ import annotations

import math
import time

import pytest
from support.mavlink_harness import M

from autopilot.mavlink.offboard import (
    ATT_ATTITUDE_IGNORE,
    ATT_PITCH_RATE_IGNORE,
    ATT_ROLL_RATE_IGNORE,
    ATT_THROTTLE_IGNORE,
    ATT_THRUST_BODY_SET,
    ATT_YAW_RATE_IGNORE,
)
from simlink.frames import euler_to_quat

RATES_IGNORE = ATT_ROLL_RATE_IGNORE | ATT_PITCH_RATE_IGNORE | ATT_YAW_RATE_IGNORE  # MAVSDK set_attitude


def _att(mask, q=(1.0, 0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0), thrust=0.5):
    return M.MAVLink_set_attitude_target_message(0, 1, 1, mask, list(q), *rates, thrust)


def _target(v):
    with v.lock:
        return v.parts.commander.core.modes.offboard.att_setpoint


def _sent(v, c, msg):
    n = v.services.offboard.accepted + v.services.offboard.refused
    c.send(msg)
    end = time.monotonic() + 3
    while v.services.offboard.accepted + v.services.offboard.refused == n:
        assert time.monotonic() < end
        time.sleep(0.005)


def test_attitude_rates_and_thrust_to_the_inner_loop_target(vehicle):
    v, c = vehicle
    tmax = v.parts.airframe.thrust_max
    # roll 30°, pitch 10°, yaw 90° (east) in NED/FRD → NWU/FLU (φ, −θ, −ψ); thrust 0.5 → 0.5 T_max
    q = euler_to_quat(math.radians(30), math.radians(10), math.radians(90))
    _sent(v, c, _att(RATES_IGNORE, q=q, thrust=0.5))
    t = _target(v)
    assert t.use_attitude and not t.use_rates
    assert t.euler == pytest.approx((math.radians(30), -math.radians(10), -math.radians(90)), abs=1e-6)
    assert t.thrust == pytest.approx(0.5 * tmax, rel=1e-6)
    # body rates (attitude ignored): FRD → FLU; throttle ignored: the last thrust is kept
    _sent(v, c, _att(ATT_ATTITUDE_IGNORE | ATT_THROTTLE_IGNORE, rates=(0.1, 0.2, 0.3), thrust=0.9))
    t = _target(v)
    assert t.use_rates and not t.use_attitude
    assert t.rates == pytest.approx((0.1, -0.2, -0.3), abs=1e-6)
    assert t.thrust == pytest.approx(0.5 * tmax, rel=1e-6)
    # the yaw rate ignored: 0
    _sent(v, c, _att(ATT_ATTITUDE_IGNORE | ATT_YAW_RATE_IGNORE, rates=(0.1, 0.2, 0.3), thrust=0.25))
    t = _target(v)
    assert t.rates == pytest.approx((0.1, -0.2, 0.0), abs=1e-6) and t.thrust == pytest.approx(0.25 * tmax)


def test_bad_attitude_setpoints_are_refused_and_change_nothing(vehicle):
    v, c = vehicle
    _sent(v, c, _att(RATES_IGNORE, thrust=0.4))
    good = _target(v)
    before = v.services.offboard.refused
    mark = c.mark()
    bad = (
        _att(RATES_IGNORE, q=(math.nan, 0.0, 0.0, 0.0)),  # NaN quaternion
        _att(RATES_IGNORE, q=(0.5, 0.0, 0.0, 0.0)),  # not a unit quaternion
        _att(RATES_IGNORE, q=(0.0, 0.0, 0.0, 0.0)),
        _att(RATES_IGNORE, thrust=1.5),  # thrust out of [0, 1]
        _att(RATES_IGNORE, thrust=-0.1),
        _att(RATES_IGNORE, thrust=math.nan),
        _att(RATES_IGNORE | ATT_THRUST_BODY_SET),  # 3D thrust
        _att(ATT_ATTITUDE_IGNORE | ATT_ROLL_RATE_IGNORE),  # neither attitude nor roll+pitch rates
        _att(ATT_ATTITUDE_IGNORE, rates=(math.inf, 0.0, 0.0)),
        _att(0x08 | RATES_IGNORE),  # a reserved bit
    )
    for msg in bad:
        _sent(v, c, msg)
    assert v.services.offboard.refused == before + len(bad)
    assert _target(v) == good
    assert c.recv_text(lambda t: "Offboard setpoint refused" in t, 2, since=mark) is not None


def test_attitude_offboard_flight_as_mavsdk_does(vehicle):
    """offboard_attitude.py's sequence: arm on the ground, one setpoint (level, thrust 0),
    Offboard, then climb at 0.7 and roll 30°: the simulator's attitude follows."""
    v, c = vehicle
    with v.lock:
        v.parts.registry.set("COM_DISARM_PRFLT", -1.0)
        # the harness runs faster than real time (the compiled build ~75×): a 50 Hz wall stream
        # is a setpoint every ~1.5 simulated s there
        v.parts.registry.set("COM_OF_LOSS_T", 20.0)
        tmax = v.parts.airframe.thrust_max
        hover_u = v.parts.airframe.mass * v.parts.airframe.g / tmax
    c.heartbeat()
    assert c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    assert c.command_long(M.MAV_CMD_DO_SET_MODE, 1, 6, 0).result == M.MAV_RESULT_TEMPORARILY_REJECTED
    c.send(_att(RATES_IGNORE, thrust=0.0))  # handled before the command that follows it
    assert c.command_long(M.MAV_CMD_DO_SET_MODE, 1, 6, 0).result == M.MAV_RESULT_ACCEPTED

    def stream(q, thrust, sim_s):
        t_end = v.t + sim_s
        while v.t < t_end:
            c.send(_att(RATES_IGNORE, q=q, thrust=thrust))
            time.sleep(0.02)

    def truth():
        with v.lock:
            r = v.sim.truth_row()
        return r[0:3], r[6:9]

    z0 = truth()[0][2]
    stream((1.0, 0.0, 0.0, 0.0), 0.7, 2.0 + v.parts.registry.get("COM_SPOOLUP_T"))
    assert truth()[0][2] > z0 + 1.0, "no climb at 70 % thrust"
    roll = math.radians(30.0)
    # the paper's inner-loop gains (K3 = K4 = 1) settle in about 3 s
    stream(euler_to_quat(roll, 0.0, 0.0), hover_u / math.cos(roll), 3.0)
    errs = []
    t_end = v.t + 1.0
    while v.t < t_end:
        c.send(_att(RATES_IGNORE, q=euler_to_quat(roll, 0.0, 0.0), thrust=hover_u / math.cos(roll)))
        time.sleep(0.002)
        e = truth()[1]
        errs.append((round(v.t, 2), round(e[0] - roll, 4), round(e[1], 4), round(e[2], 4)))
    errs = [max(abs(x) for x in r[1:]) for r in errs]
    print(f"attitude error over 1 s after 3 s at 30° roll: {max(errs):.4f} rad")
    assert max(errs) < 0.02, f"attitude error {max(errs):.4f} rad"


def test_hold_after_a_fast_attitude_climb_brakes_within_its_limit(vehicle):
    """An attitude stream climbing beyond every speed limit (what offboard_attitude.py does at
    60 %), then Hold: the Hold plan brakes that climb at up to OVERSPEED_ACC_MAX instead of
    MPC_ACC_VERT (a 19 m/s climb rose 330 m more before it)."""
    from autopilot.guidance.planner import OVERSPEED_ACC_MAX

    v, c = vehicle
    with v.lock:
        v.parts.registry.set("COM_DISARM_PRFLT", -1.0)
        v.parts.registry.set("COM_OF_LOSS_T", 20.0)
    c.heartbeat()
    assert c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    c.send(_att(RATES_IGNORE, thrust=0.9))
    assert c.command_long(M.MAV_CMD_DO_SET_MODE, 1, 6, 0).result == M.MAV_RESULT_ACCEPTED

    def truth():
        with v.lock:
            r = v.sim.truth_row()
        return r[2], r[5]  # z, vz (NWU)

    while truth()[1] < 10.0:
        c.send(_att(RATES_IGNORE, thrust=0.9))
        time.sleep(0.01)
        assert v.t < 30.0, "no fast climb"
    assert c.command_long(M.MAV_CMD_DO_SET_MODE, 1, 4, 3).result == M.MAV_RESULT_ACCEPTED  # Hold
    z0, vz0 = truth()
    peak, t_end = z0, v.t + 20.0
    while v.t < t_end:
        z, vz = truth()
        peak = max(peak, z)
        if vz < -0.1:
            break
        time.sleep(0.01)
    # the quartic brake's distance is v0 T / 2 with T ≥ 1.5 v0 / a and √(6 v0 / j_max), plus
    # margin for the tracking lag: 29.3 m from 10.6 m/s measured; 98.7 m at MPC_ACC_VERT
    brake = 0.5 * vz0 * max(1.5 * vz0 / OVERSPEED_ACC_MAX, math.sqrt(6.0 * vz0 / 3.0))
    bound = 1.3 * brake + 0.5 * vz0
    print(f"Hold from a {vz0:.1f} m/s climb: {peak - z0:.1f} m higher (bound {bound:.1f} m)")
    assert peak - z0 < bound
