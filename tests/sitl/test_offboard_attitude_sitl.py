"""Attitude offboard against `coax-sitl` (two processes, real UDP, real time): a pymavlink client
streams SET_ATTITUDE_TARGET at 20 Hz as MAVSDK's offboard plugin does (attitude + thrust, then
body rates + thrust), and the simulator's attitude (the flight ULog's groundtruth) tracks it
within a measured bound; bad setpoints in the stream are refused with a STATUSTEXT and change
nothing. Native MAVSDK's `set_attitude_rate` flies the rate path too (skipped without mavsdk)."""

from __future__ import annotations

import math
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil
from support.sitl_support import (
    Proc,
    gcs_port_args,
    mavsdk_system,
    pick_instance,
    sitl_endpoints,
    wait_for,
)
from support.ulog_truth import the_ulog

from simlink.frames import euler_to_quat, quat_to_euler

M = mavutil.mavlink
OFFBOARD = 6 << 16
RATES_IGNORE = 7  # ATTITUDE_TARGET_TYPEMASK_BODY_{ROLL,PITCH,YAW}_RATE_IGNORE (MAVSDK set_attitude)
ATTITUDE_IGNORE = 128

def _hover_u() -> float:
    """m g / T_max of the packaged airframe: SET_ATTITUDE_TARGET's hover thrust (docs/mavlink.md)."""
    from autopilot.app import _vehicle_dict
    from autopilot.control import AirframeModel

    af = AirframeModel.from_dict(_vehicle_dict(None)[0])
    return af.mass * af.g / af.thrust_max


HOVER_U = _hover_u()
#: the paper's inner-loop gains (K3 = K4 = 1) settle a 20° step in ~3 s, the 40° reversal in
#: ~4 s (measured: docs/mavlink.md#attitude-setpoints): the error is measured over each phase's
#: last SETTLED_S
PHASE_S = 5.0
SETTLED_S = 0.5
ATT_ERR_MAX = 0.03  # [rad]
RATE_ERR_MAX = 0.05  # [rad/s]


def _start(tmp: Path, n: int) -> Proc:
    p = Proc(["-m", "sitl_tools.sitl", "--speed", "1", "--instance", str(n), *gcs_port_args(n),
              "--log-dir", str(tmp / "logs"), "--state-dir", str(tmp / "state")],
             str(tmp / "sitl.log"), cwd=str(tmp))
    p.wait_text("GCS link", 30)
    return p


def _stop(p: Proc) -> None:
    if p.p.poll() is None:
        p.signal(15)
        try:
            p.p.wait(20)
        except subprocess.TimeoutExpired:
            pass
    p.kill()


def _att(c, mask, q=(1.0, 0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0), thrust=HOVER_U):
    c.mav.set_attitude_target_send(0, c.target_system, c.target_component, mask, list(q), *rates, thrust)


def _span(heard: list) -> tuple[float, float]:
    """The vehicle's boot time [s] at the first and the last message heard that carries it."""
    ts = [m.time_boot_ms * 1e-3 for m in heard if m.get_type() == "ATTITUDE"]
    assert ts, "no ATTITUDE heard"
    return ts[0], ts[-1]


def _stream(c, seconds: float, **kw) -> list:
    """SET_ATTITUDE_TARGET at 20 Hz for `seconds` (wall, = simulated at speed 1); the messages
    heard meanwhile."""
    heard = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        _att(c, **kw)
        t_next = time.monotonic() + 0.05
        while (m := c.recv_match(blocking=True, timeout=max(0.0, t_next - time.monotonic()))) is not None:
            heard.append(m)
            if time.monotonic() >= t_next:
                break
    return heard


def _truth(ulg: str):
    import pyulog

    u = pyulog.ULog(ulg)
    a = u.get_dataset("vehicle_attitude_groundtruth").data
    w = u.get_dataset("vehicle_angular_velocity_groundtruth").data
    eul = np.array([quat_to_euler(*q) for q in zip(a["q[0]"], a["q[1]"], a["q[2]"], a["q[3]"], strict=True)])
    rates = np.stack([w["xyz[0]"], w["xyz[1]"], w["xyz[2]"]], axis=1)
    return a["timestamp"] * 1e-6, eul, w["timestamp"] * 1e-6, rates  # NED/FRD, as PX4 logs


def test_attitude_and_rate_setpoints_are_tracked(tmp_path):
    n = pick_instance(40)
    ep = sitl_endpoints(n)
    sitl = _start(tmp_path, n)
    c = mavutil.mavlink_connection(f"udpin:127.0.0.1:{ep.gcs_remote}", source_system=255, source_component=190)
    phases: list[tuple[str, float, float, tuple[float, float, float]]] = []  # (kind, t0, t1, target)
    try:
        assert c.wait_heartbeat(timeout=20) is not None
        c.target_system, c.target_component = ep.sysid, 1
        c.mav.param_set_send(ep.sysid, 1, b"COM_DISARM_PRFLT", -1.0, M.MAV_PARAM_TYPE_REAL32)
        deadline = time.monotonic() + 60
        while True:  # armable once the EKF has aligned
            c.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            c.mav.command_long_send(ep.sysid, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            ack = c.recv_match(type="COMMAND_ACK", blocking=True, timeout=1)
            if ack is not None and ack.command == M.MAV_CMD_COMPONENT_ARM_DISARM and ack.result == 0:
                break
            assert time.monotonic() < deadline, "never armable"
        # Offboard refused without a stream, accepted once it streams (as PX4)
        c.mav.command_long_send(ep.sysid, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, 6, 0, 0, 0, 0, 0)
        ack = c.recv_match(type="COMMAND_ACK", blocking=True, timeout=3)
        assert ack is not None and ack.result == M.MAV_RESULT_TEMPORARILY_REJECTED
        _stream(c, 0.5, mask=RATES_IGNORE, thrust=0.0)
        c.mav.command_long_send(ep.sysid, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, 6, 0, 0, 0, 0, 0)
        heard = _stream(c, 0.3, mask=RATES_IGNORE, thrust=0.0)
        acks = [m for m in heard if m.get_type() == "COMMAND_ACK" and m.command == M.MAV_CMD_DO_SET_MODE]
        assert acks and acks[0].result == M.MAV_RESULT_ACCEPTED
        # spool-up, then climb at 0.6 for 2 s
        _stream(c, 2.0 + 2.0, mask=RATES_IGNORE, thrust=0.6)
        for roll, pitch in ((20.0, 0.0), (-20.0, 0.0), (0.0, 15.0), (0.0, 0.0)):
            r, p = math.radians(roll), math.radians(pitch)
            q = euler_to_quat(r, p, 0.0)  # NED/FRD, yaw north
            heard = _stream(c, PHASE_S, mask=RATES_IGNORE, q=q, thrust=HOVER_U / (math.cos(r) * math.cos(p)))
            phases.append(("att", *_span(heard), (r, p, 0.0)))
        # bad setpoints in the stream: refused, STATUSTEXT, the vehicle keeps the last good one
        bad = [dict(mask=RATES_IGNORE, q=(math.nan, 0.0, 0.0, 0.0)), dict(mask=RATES_IGNORE, thrust=1.5)]
        heard = []
        for kw in bad:
            _att(c, **kw)
            heard += _stream(c, 0.5, mask=RATES_IGNORE)
        texts = [m.text for m in heard if m.get_type() == "STATUSTEXT"]
        assert any("Offboard setpoint refused" in t for t in texts), texts
        assert not any(m.get_type() == "HEARTBEAT" and m.custom_mode != OFFBOARD for m in heard
                       if m.get_srcSystem() == ep.sysid and m.get_srcComponent() == 1)
        # body rates + thrust (acro): yaw at 0.5 rad/s (FRD: clockwise seen from above)
        heard = _stream(c, PHASE_S, mask=ATTITUDE_IGNORE, rates=(0.0, 0.0, 0.5))
        phases.append(("rate", *_span(heard), (0.0, 0.0, 0.5)))
        c.mav.command_long_send(ep.sysid, 1, M.MAV_CMD_NAV_LAND, 0, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
        hb = c.recv_match(type="HEARTBEAT", blocking=True, timeout=5,
                          condition=f"HEARTBEAT.custom_mode!={OFFBOARD}")
        assert hb is not None
    finally:
        c.close()
        _stop(sitl)
    ta, eul, tw, rates = _truth(the_ulog(str(tmp_path / "logs")))
    report = []
    for kind, _t0, t1, target in phases:
        if kind == "att":
            sel = (ta >= t1 - SETTLED_S) & (ta <= t1)
            err = np.abs(eul[sel][:, :2] - np.array(target[:2])).max()
            report.append(f"attitude {np.degrees(target[0]):+.0f}°/{np.degrees(target[1]):+.0f}°: {err:.4f} rad")
            assert sel.sum() > 25 and err < ATT_ERR_MAX, report
        else:
            sel = (tw >= t1 - SETTLED_S) & (tw <= t1)
            err = np.abs(rates[sel] - np.array(target)).max()
            report.append(f"body rates {target}: {err:.4f} rad/s")
            assert sel.sum() > 25 and err < RATE_ERR_MAX, report
    print("; ".join(report))


def test_mavsdk_set_attitude_rate(tmp_path):
    """Native MAVSDK's Offboard: set_attitude_rate (the SET_ATTITUDE_TARGET body-rate path) with
    its own 20 Hz resend, started as MAVSDK starts Offboard."""
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.offboard import AttitudeRate, Offboard
    from mavsdk.plugins.telemetry import FlightMode, Telemetry

    n = pick_instance(45)
    ep = sitl_endpoints(n)
    sitl = _start(tmp_path, n)
    sdk = None
    try:
        sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
        sdk.add_any_connection(f"udpin://0.0.0.0:{ep.api_remote}")
        s = mavsdk_system(sdk, ep.sysid)
        tel, act, ofb = Telemetry(s), Action(s), Offboard(s)
        wait_for(lambda: tel.health().is_armable, 60, "armable")
        act.arm()
        ofb.set_attitude_rate(AttitudeRate(0.0, 0.0, 0.0, 0.0))
        ofb.start()
        wait_for(lambda: tel.flight_mode() == FlightMode.OFFBOARD, 5, "Offboard")
        ofb.set_attitude_rate(AttitudeRate(0.0, 0.0, 0.0, 0.6))
        time.sleep(4.0)  # spool-up, climb
        assert tel.position().relative_altitude_m > 1.0
        ofb.set_attitude_rate(AttitudeRate(0.0, 0.0, 30.0, HOVER_U))  # yaw 30 °/s
        time.sleep(4.0)
        rates = []
        for _ in range(5):
            rates.append(tel.attitude_angular_velocity_body().yaw_rad_s)
            time.sleep(0.2)
        assert min(rates) > math.radians(25.0) and max(rates) < math.radians(35.0), rates
        ofb.stop()
        act.land()
    finally:
        sdk = None
        _stop(sitl)
