"""Offboard: type_mask and frame handling (to the commander's NWU setpoint), refusals counted,
and an Offboard flight as MAVSDK does it (stream first, then DO_SET_MODE main 6)."""

from __future__ import annotations

import math
import time

import pytest
from support.mavlink_harness import M

from autopilot.geo import GeoOrigin
from autopilot.mavlink.offboard import ACC_IGNORE, POS_IGNORE, RATE_IGNORE, VEL_IGNORE, YAW_IGNORE

NAN = math.nan
OFFBOARD = 6 << 16
POS_ONLY = VEL_IGNORE | ACC_IGNORE | RATE_IGNORE  # position + yaw (MAVSDK set_position_ned)


def _local(frame, mask, pos=(0, 0, 0), vel=(0, 0, 0), acc=(0, 0, 0), yaw=0.0, rate=0.0):
    return M.MAVLink_set_position_target_local_ned_message(0, 1, 1, frame, mask, *pos, *vel, *acc, yaw, rate)


def _target(v):
    """The commander's last offboard target (internal NWU)."""
    with v.lock:
        return v.parts.commander.offboard_target


def _sent(v, c, msg):
    n = v.services.offboard.accepted + v.services.offboard.refused
    c.send(msg)
    end = time.monotonic() + 3
    while v.services.offboard.accepted + v.services.offboard.refused == n:
        assert time.monotonic() < end
        time.sleep(0.005)


def test_type_mask_and_frames_to_nwu(vehicle):
    v, c = vehicle
    # LOCAL_NED position + yaw: north 1, east 2, down −3, yaw 90° (east) → NWU (1, −2, 3), ψ −π/2
    _sent(v, c, _local(M.MAV_FRAME_LOCAL_NED, POS_ONLY, pos=(1, 2, -3), yaw=math.pi / 2))
    t = _target(v)
    assert t.pos == pytest.approx((1, -2, 3)) and t.yaw == pytest.approx(-math.pi / 2)
    assert t.vel is None and t.acc is None and t.yaw_rate is None
    # velocity + yaw rate only
    _sent(v, c, _local(M.MAV_FRAME_LOCAL_NED, POS_IGNORE | ACC_IGNORE | YAW_IGNORE, vel=(0.5, -1, 0.2), rate=0.3))
    t = _target(v)
    assert t.pos is None and t.vel == pytest.approx((0.5, 1, -0.2)) and t.yaw_rate == pytest.approx(-0.3)
    # BODY_NED velocity rotates with the vehicle's yaw (≈ 0 at rest) and NaN yaw = not given
    _sent(v, c, _local(M.MAV_FRAME_BODY_NED, POS_IGNORE | ACC_IGNORE | RATE_IGNORE, vel=(1, 0, 0), yaw=NAN))
    t = _target(v)
    psi_ned = -v.services.telemetry.snapshot.euler[2]
    assert t.vel == pytest.approx((math.cos(psi_ned), -math.sin(psi_ned), 0), abs=1e-6) and t.yaw is None
    # LOCAL_OFFSET_NED position: relative to the vehicle
    p0 = v.services.telemetry.snapshot.pos
    _sent(v, c, _local(M.MAV_FRAME_LOCAL_OFFSET_NED, POS_ONLY | YAW_IGNORE, pos=(1, 0, -1)))
    assert _target(v).pos == pytest.approx((p0[0] + 1, p0[1], p0[2] + 1), abs=0.05)
    # GLOBAL_RELATIVE_ALT_INT position through the geodetic origin
    origin = GeoOrigin(*v.home)
    lat, lon, _ = origin.to_global(5.0, -3.0, 0.0)
    c.send(M.MAVLink_set_position_target_global_int_message(
        0, 1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, POS_ONLY | YAW_IGNORE,
        int(round(lat * 1e7)), int(round(lon * 1e7)), 2.0, 0, 0, 0, 0, 0, 0, 0, 0))
    time.sleep(0.3)
    t = _target(v)
    assert t.pos[0] == pytest.approx(5.0, abs=0.02) and t.pos[1] == pytest.approx(-3.0, abs=0.02)
    home_z = v.services.telemetry.snapshot.home.local[2]
    assert t.pos[2] == pytest.approx(home_z + 2.0, abs=0.02)
    # refused and counted: unknown frame, force, partial mask, inf, nothing set
    before = v.services.offboard.refused
    for bad in (
        _local(M.MAV_FRAME_GLOBAL, POS_ONLY, pos=(1, 1, 1)),
        _local(M.MAV_FRAME_LOCAL_NED, POS_IGNORE | VEL_IGNORE | M.POSITION_TARGET_TYPEMASK_FORCE_SET),
        _local(M.MAV_FRAME_LOCAL_NED, M.POSITION_TARGET_TYPEMASK_X_IGNORE | VEL_IGNORE | ACC_IGNORE),
        _local(M.MAV_FRAME_LOCAL_NED, POS_ONLY, pos=(math.inf, 0, 0)),
        _local(M.MAV_FRAME_LOCAL_NED, POS_IGNORE | VEL_IGNORE | ACC_IGNORE | YAW_IGNORE | RATE_IGNORE),
    ):
        _sent(v, c, bad)
    assert v.services.offboard.refused == before + 5
    assert c.recv_text(lambda t: "Offboard setpoint refused" in t, 2) is not None


def test_offboard_flight_as_mavsdk_does(vehicle):
    v, c = vehicle
    with v.lock:
        v.parts.registry.set("COM_DISARM_PRFLT", -1.0)
        # the harness runs ~10x faster than real time: a 20 Hz (wall) stream is ~2 Hz simulated
        v.parts.registry.set("COM_OF_LOSS_T", 5.0)
    assert c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    assert c.command_long(M.MAV_CMD_NAV_TAKEOFF, *([NAN] * 6), 2.0).result == M.MAV_RESULT_ACCEPTED
    assert c.recv("GLOBAL_POSITION_INT", 30, cond=lambda m: abs(m.relative_alt - 2000) < 100) is not None
    home_z = v.services.telemetry.snapshot.home.local[2]
    # start() refused without a setpoint stream
    ack = c.command_long(M.MAV_CMD_DO_SET_MODE, 1, 6, 0)
    assert ack.result == M.MAV_RESULT_TEMPORARILY_REJECTED
    # stream at ~20 Hz, then switch
    target_ned = (2.0, 1.0, -(home_z + 3.0))
    msg = _local(M.MAV_FRAME_LOCAL_NED, POS_ONLY, pos=target_ned, yaw=0.0)
    for _ in range(5):
        c.send(msg)
        time.sleep(0.05)
    assert c.command_long(M.MAV_CMD_DO_SET_MODE, 1, 6, 0).result == M.MAV_RESULT_ACCEPTED
    hb = c.recv("HEARTBEAT", 3, cond=lambda m: m.custom_mode == OFFBOARD)
    assert hb is not None and hb.base_mode & M.MAV_MODE_FLAG_GUIDED_ENABLED
    end = time.monotonic() + 30
    reached = None
    while time.monotonic() < end and reached is None:
        c.send(msg)
        lp = c.recv("LOCAL_POSITION_NED", 0.05)
        if lp is not None and math.dist((lp.x, lp.y, lp.z), target_ned) < 0.15:
            reached = lp
    assert reached is not None, "offboard target not reached"
    # stop streaming: the commander's stale-stream timeout leaves Offboard for Hold
    assert c.recv("HEARTBEAT", 30, cond=lambda m: m.custom_mode == 50593792) is not None
