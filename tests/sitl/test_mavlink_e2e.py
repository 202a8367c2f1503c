"""End to end against `coax-sitl` (two processes over real UDP) with real clients:
MAVSDK (the native 4.x binding), MAVProxy (non-interactive), a pymavlink script doing what
QGroundControl does, and persistence across an autopilot restart.

The MAVSDK and MAVProxy tests are skipped when the package is not installed
(`pip install mavsdk MAVProxy`)."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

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
from support.ulog_truth import ERR_MAX, estimate_errors, the_ulog, tlog_texts

from autopilot.geo import GeoOrigin

M = mavutil.mavlink
HOME = (47.397742, 8.545594, 488.0)
REPO = Path(__file__).resolve().parents[2]


def start_sitl(tmp: Path, n: int, speed: float = 2.0, name: str = "sitl", identity: str | None = None) -> Proc:
    """coax-sitl with its state (parameters, mission) and logs in `tmp`."""
    extra = ["--identity", identity] if identity else []
    p = Proc(["-m", "sitl_tools.sitl", "--speed", str(speed), "--instance", str(n), *gcs_port_args(n),
              "--log-dir", str(tmp / "logs"), *extra], str(tmp / f"{name}.log"), cwd=str(tmp))
    p.wait_text("GCS link", 30)
    return p


def stop(p: Proc) -> None:
    if p.p.poll() is None:
        p.signal(15)
        try:
            p.p.wait(20)
        except subprocess.TimeoutExpired:
            pass
    p.kill()


# ------------------------------------------------------------------------------------ MAVSDK
@pytest.mark.parametrize("identity", ["px4", "generic"])
def test_mavsdk_flies_everything(tmp_path, identity):
    """MAVSDK takes PX4 paths for MAV_AUTOPILOT_PX4 and "pure MAVLink" ones for generic: both fly."""
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.mission_raw import MissionItem, MissionRaw
    from mavsdk.plugins.offboard import Offboard, PositionNedYaw
    from mavsdk.plugins.telemetry import FlightMode, Telemetry

    n = pick_instance(20)
    ep = sitl_endpoints(n)
    sitl = start_sitl(tmp_path, n, identity=identity)
    sdk = None
    try:
        sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
        sdk.add_any_connection(f"udpin://0.0.0.0:{ep.api_remote}")
        s = mavsdk_system(sdk, ep.sysid)
        tel, act = Telemetry(s), Action(s)
        wait_for(lambda: tel.health().is_home_position_ok and tel.health().is_global_position_ok, 20, "health")
        h = tel.health()
        assert h.is_gyrometer_calibration_ok and h.is_local_position_ok and h.is_armable
        pos = tel.position()
        assert pos.latitude_deg == pytest.approx(HOME[0], abs=1e-5)
        assert pos.absolute_altitude_m == pytest.approx(HOME[2], abs=0.2)
        assert abs(tel.attitude_euler().roll_deg) < 2.0
        assert tel.flight_mode() == FlightMode.HOLD and not tel.armed()

        # arm, take off to 2 m (MAVSDK sends param7 relative to home)
        act.set_takeoff_altitude(2.0)
        act.arm()
        wait_for(tel.armed, 5, "armed")
        act.takeoff()
        wait_for(lambda: tel.flight_mode() == FlightMode.TAKEOFF, 5, "Takeoff mode")
        wait_for(lambda: abs(tel.position().relative_altitude_m - 2.0) < 0.15 and tel.in_air(), 30, "2 m")

        # goto_location: DO_REPOSITION with an AMSL altitude
        origin = GeoOrigin(*HOME)
        lat, lon, _ = origin.to_global(5.0, 0.0, 0.0)
        act.goto_location(lat, lon, HOME[2] + 3.0, 0.0)
        wait_for(lambda: math.dist((tel.position().latitude_deg, tel.position().longitude_deg), (lat, lon)) < 2e-6
                 and abs(tel.position().relative_altitude_m - 3.0) < 0.2, 40, "goto target")

        # a mission with MissionRaw: three waypoints, flown to the end with progress seen
        pts = [(5.0, -4.0, 3.0), (0.0, -4.0, 2.5), (0.0, 0.0, 2.5)]  # north, west, up
        items = []
        for i, (x, y, z) in enumerate(pts):
            la, lo, _ = origin.to_global(x, y, 0.0)
            items.append(MissionItem(i, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT,
                                     1 if i == 0 else 0, 1, 0.0, 0.3, 0.0, float("nan"),
                                     int(round(la * 1e7)), int(round(lo * 1e7)), z, 0))
        mission = MissionRaw(s)
        mission.upload_mission(items)
        back = mission.download_mission()
        assert [(m.x, m.y) for m in back] == [(m.x, m.y) for m in items]
        mission.start_mission()
        seen = set()

        def finished() -> bool:
            p = mission.mission_progress()
            seen.add(p.current)
            return p.total == 3 and p.current == 3

        wait_for(finished, 60, "mission progress to the end")
        assert {1, 2} <= seen
        wait_for(lambda: math.hypot(*origin.to_local(tel.position().latitude_deg, tel.position().longitude_deg, HOME[2])[:2]) < 0.3,
                 30, "last waypoint")

        # Offboard position setpoints (MAVSDK streams them at 20 Hz)
        off = Offboard(s)
        target = PositionNedYaw(2.0, 2.0, -3.0, 0.0)
        off.set_position_ned(target)
        off.start()
        wait_for(lambda: tel.flight_mode() == FlightMode.OFFBOARD, 5, "Offboard mode")
        wait_for(lambda: math.dist(_ned(tel), (2.0, 2.0, -3.0)) < 0.15, 40, "offboard target")
        off.stop()
        wait_for(lambda: tel.flight_mode() == FlightMode.HOLD, 5, "Hold after offboard")

        # return to launch, land, disarmed
        act.return_to_launch()
        wait_for(lambda: tel.flight_mode() == FlightMode.RETURN_TO_LAUNCH, 5, "Return mode")
        wait_for(lambda: not tel.armed(), 90, "landed and disarmed")
        p = tel.position()
        assert abs(p.relative_altitude_m) < 0.1
        assert math.hypot(*origin.to_local(p.latitude_deg, p.longitude_deg, HOME[2])[:2]) < 0.3
        # the estimate through the flight and the landing (issue 28), from its ULog and .tlog
        time.sleep(1.0)  # the flight log is flushed every 0.5 s
        ulg = the_ulog(str(tmp_path / "logs"))
        eh, ez, _rest = estimate_errors(ulg)
        texts = tlog_texts(ulg)
        print(f"MAVSDK flight estimate error lift-off to disarm: {eh:.3f} m / {ez:.3f} m")
        assert texts and not any("aiding lost" in t for t in texts), texts
        assert eh <= ERR_MAX and ez <= ERR_MAX, (eh, ez)
    finally:
        if sdk is not None:
            sdk.destroy()
        stop(sitl)


SLOW = 0.1  # a tenth of real time: the EKF's ≈ 1.2 s of simulated alignment lasts ≈ 12 s of wall


def test_mavsdk_health_ok_only_after_the_ekf_aligned(tmp_path):
    """coax-sitl on its defaults (the EKF on the rtk sensors): MAVSDK's health says position
    not ok and not armable (and arming is refused) until the estimator is aligned and fuses
    GPS, then ok, home known, armable, and arming is accepted. MAVSDK's rules (its telemetry
    plugin): global and local position from SYS_STATUS's GPS bit, armable from its pre-arm
    bit, home from HOME_POSITION. At --speed 0.1, so MAVSDK is connected before alignment ends."""
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.telemetry import Telemetry

    n = pick_instance(24)
    ep = sitl_endpoints(n)
    sitl = start_sitl(tmp_path, n, speed=SLOW)
    sdk = None
    try:
        sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
        sdk.add_any_connection(f"udpin://0.0.0.0:{ep.api_remote}")
        s = mavsdk_system(sdk, ep.sysid)
        tel, act = Telemetry(s), Action(s)
        # a SYS_STATUS has been read once the gyro is reported calibrated
        wait_for(lambda: tel.health().is_gyrometer_calibration_ok, 15, "a SYS_STATUS")
        h = tel.health()
        assert not h.is_global_position_ok and not h.is_local_position_ok and not h.is_armable, h
        assert not h.is_home_position_ok, h
        refused = False
        try:
            act.arm()
        except Exception:  # MAVSDK raises its ActionError for a denied command
            refused = True
        assert refused and not tel.armed()

        t0 = time.monotonic()
        wait_for(lambda: tel.health().is_global_position_ok and tel.health().is_home_position_ok
                 and tel.health().is_armable, 40, "health ok after alignment")
        h = tel.health()
        assert h.is_local_position_ok and h.is_accelerometer_calibration_ok
        assert h.is_magnetometer_calibration_ok
        assert time.monotonic() - t0 < 40
        act.arm()
        wait_for(tel.armed, 10, "armed")
        act.disarm()
        wait_for(lambda: not tel.armed(), 10, "disarmed")
    finally:
        if sdk is not None:
            sdk.destroy()
        stop(sitl)


def _ned(tel) -> tuple[float, float, float]:
    pv = tel.position_velocity_ned().position
    return (pv.north_m, pv.east_m, pv.down_m)


# ---------------------------------------------------------------------------------- MAVProxy
WPL = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488.0\t1
1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t2.0\t1
2\t0\t3\t16\t0\t0.5\t0\t0\t47.397780\t8.545594\t2.0\t1
3\t0\t3\t16\t0\t0.5\t0\t0\t47.397780\t8.545650\t2.5\t1
4\t0\t3\t21\t0\t0\t0\t0\t0\t0\t0\t1
"""


def _wpl_rows(text: str) -> list[list[float]]:
    return [[float(v) for v in line.split("\t")] for line in text.strip().splitlines()[1:]]


def test_mavproxy_params_wp_load_and_back_and_mode_names(tmp_path):
    exe = shutil.which("mavproxy.py") or str(Path(sys.executable).with_name("mavproxy.py"))
    if not os.path.exists(exe):
        pytest.skip("MAVProxy not installed")
    n = pick_instance(40)
    ep = sitl_endpoints(n)
    home = tmp_path / "home"
    (home / ".pymavlink").mkdir(parents=True)
    shutil.copy(REPO / "gcs_tools" / "data" / "mavproxy_modes.json", home / ".pymavlink" / "custom_mode_map.json")
    (tmp_path / "wp.txt").write_text(WPL)
    back = tmp_path / "back.txt"
    sitl = start_sitl(tmp_path, n, speed=1.0, identity="generic")  # the mode-map file is for generic
    try:
        mp = subprocess.Popen(
            [sys.executable, exe, f"--master=udpin:0.0.0.0:{ep.gcs_remote}", "--cmd=param fetch",
             f"--state-basedir={tmp_path / 'mp'}", "--default-modules=wp,param,mode"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env={**os.environ, "HOME": str(home)}, cwd=str(tmp_path))
        script = [(6, f"wp load {tmp_path / 'wp.txt'}"), (4, "wp list"), (4, f"wp save {back}"),
                  (2, "mode LAND"), (2, "param show MIS_TAKEOFF_ALT"), (2, "")]
        try:
            for delay, cmd in script:
                time.sleep(delay)
                mp.stdin.write(cmd + "\n")
                mp.stdin.flush()
            out, _ = mp.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            mp.kill()
            out, _ = mp.communicate()
        m = [line for line in out.splitlines() if "Received" in line and "parameters" in line]
        assert m, out[-3000:]
        count = int(m[0].split()[1])
        assert count >= 30
        assert "Got MISSION_ACK: TYPE_MISSION: ACCEPTED" in out, out[-4000:]
        assert "HOLD>" in out  # the mode map names the heartbeat's custom_mode
        assert "Mode LAND" in out and "DO_SET_MODE: ACCEPTED" in out
        assert "MIS_TAKEOFF_ALT" in out
        got, sent = _wpl_rows(back.read_text()), _wpl_rows(WPL)
        assert len(got) == len(sent)
        for a, b in zip(got, sent, strict=True):
            assert a == pytest.approx(b, abs=1e-6)
    finally:
        stop(sitl)


def test_mavproxy_px4_mode_names_without_a_map_file(tmp_path):
    """PX4 identity: MAVProxy and pymavlink name the modes with their PX4 map, no file in HOME."""
    exe = shutil.which("mavproxy.py") or str(Path(sys.executable).with_name("mavproxy.py"))
    if not os.path.exists(exe):
        pytest.skip("MAVProxy not installed")
    n = pick_instance(85)
    ep = sitl_endpoints(n)
    home = tmp_path / "home"
    home.mkdir()
    sitl = start_sitl(tmp_path, n, speed=1.0, identity="px4")
    try:
        mp = subprocess.Popen(
            [sys.executable, exe, f"--master=udpin:0.0.0.0:{ep.gcs_remote}",
             f"--state-basedir={tmp_path / 'mp'}", "--default-modules=mode,cmdlong"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env={**os.environ, "HOME": str(home)}, cwd=str(tmp_path))
        # `mode POSCTL` goes through pymavlink's set_mode with px4_map's tuple, which this
        # pymavlink cannot pack (struct.error, a client bug); `long DO_SET_MODE` is the same
        # command by hand: base mode 1, main mode 3 (POSCTL: denied, as PX4 without manual
        # control input, said in a STATUSTEXT), then 4/3 (AUTO.LOITER: Hold)
        script = [(12, "mode"), (2, "mode POSCTL"), (3, "long DO_SET_MODE 1 3 0"), (4, ""),
                  (1, "long DO_SET_MODE 1 4 3"), (4, "")]
        try:
            for delay, cmd in script:
                time.sleep(delay)
                mp.stdin.write(cmd + "\n")
                mp.stdin.flush()
            out, _ = mp.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            mp.kill()
            out, _ = mp.communicate()
        assert "LOITER>" in out, out[-3000:]  # Hold in pymavlink's PX4 names, from the HEARTBEAT
        assert "POSCTL, LOITER, MISSION, RTL, LAND" in out  # `mode` lists pymavlink's px4_map
        assert "DO_SET_MODE: DENIED" in out and "No manual control input" in out
        assert "DO_SET_MODE: ACCEPTED" in out
        c = _connect(ep)  # pymavlink itself: set_mode by PX4 name, as a script would
        c.set_mode("LOITER")
        hb = c.recv_match(type="HEARTBEAT", blocking=True, timeout=5,
                          condition="HEARTBEAT.custom_mode==50593792")
        assert hb is not None and c.flightmode == "LOITER"
        c.close()
    finally:
        stop(sitl)


# ------------------------------------------------------------- QGC-like script, persistence
def _connect(ep) -> mavutil.mavfile:
    c = mavutil.mavlink_connection(f"udpin:127.0.0.1:{ep.gcs_remote}", source_system=255, source_component=190)
    assert c.wait_heartbeat(timeout=15) is not None
    return c


def _ack(c, cmd, *p):
    p = list(p) + [0.0] * (7 - len(p))
    c.mav.command_long_send(c.target_system, 1, cmd, 0, *p)
    return c.recv_match(type="COMMAND_ACK", blocking=True, timeout=5, condition=f"COMMAND_ACK.command=={cmd}")


def test_qgc_script_refusals_and_persistence_across_restart(tmp_path):
    n = pick_instance(55)
    ep = sitl_endpoints(n)
    sitl = start_sitl(tmp_path, n, speed=1.0)
    try:
        c = _connect(ep)
        hb = c.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
        assert hb.type == M.MAV_TYPE_COAXIAL and hb.autopilot == M.MAV_AUTOPILOT_PX4  # the default
        assert _ack(c, M.MAV_CMD_REQUEST_MESSAGE, 148).result == M.MAV_RESULT_ACCEPTED
        assert c.recv_match(type="AUTOPILOT_VERSION", blocking=True, timeout=5).capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        assert _ack(c, M.MAV_CMD_REQUEST_MESSAGE, 435, 0).result == M.MAV_RESULT_ACCEPTED
        c.mav.param_request_list_send(c.target_system, 1)
        first = c.recv_match(type="PARAM_VALUE", blocking=True, timeout=5)
        total = first.param_count
        got = {first.param_index}
        while len(got) < total:
            m = c.recv_match(type="PARAM_VALUE", blocking=True, timeout=5)
            assert m is not None
            got.add(m.param_index)
        for mt in (0, 1, 2):
            c.mav.mission_request_list_send(c.target_system, 1, mt)
            assert c.recv_match(type="MISSION_COUNT", blocking=True, timeout=5).count == 0
        # refused commands come back with their result
        assert _ack(c, M.MAV_CMD_DO_SET_SERVO, 1, 1500).result == M.MAV_RESULT_UNSUPPORTED
        assert _ack(c, M.MAV_CMD_NAV_RETURN_TO_LAUNCH).result == M.MAV_RESULT_DENIED
        assert _ack(c, M.MAV_CMD_COMPONENT_ARM_DISARM, 5).result == M.MAV_RESULT_DENIED
        # a parameter set, and a mission, then a restart
        c.mav.param_set_send(c.target_system, 1, b"MIS_TAKEOFF_ALT", 4.5, M.MAV_PARAM_TYPE_REAL32)
        assert c.recv_match(type="PARAM_VALUE", blocking=True, timeout=5,
                            condition='PARAM_VALUE.param_id=="MIS_TAKEOFF_ALT"').param_value == 4.5
        c.mav.param_set_send(c.target_system, 1, b"MIS_TAKEOFF_ALT", 1e6, M.MAV_PARAM_TYPE_REAL32)
        assert c.recv_match(type="PARAM_VALUE", blocking=True, timeout=5,
                            condition='PARAM_VALUE.param_id=="MIS_TAKEOFF_ALT"').param_value == 4.5
        origin = GeoOrigin(*HOME)
        lat, lon, _ = origin.to_global(3.0, 0.0, 0.0)
        c.mav.mission_count_send(c.target_system, 1, 2, 0)
        for seq, cmd in ((0, M.MAV_CMD_NAV_TAKEOFF), (1, M.MAV_CMD_NAV_WAYPOINT)):
            req = c.recv_match(type="MISSION_REQUEST_INT", blocking=True, timeout=5)
            assert req.seq == seq
            c.mav.mission_item_int_send(c.target_system, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, 0, 1,
                                        0, 0, 0, float("nan"), int(lat * 1e7), int(lon * 1e7), 2.0, 0)
        assert c.recv_match(type="MISSION_ACK", blocking=True, timeout=5).type == M.MAV_MISSION_ACCEPTED
        c.close()
    finally:
        stop(sitl)
    assert "MIS_TAKEOFF_ALT: 4.5" in next((tmp_path / "coax-state").glob("params-*.yaml")).read_text()
    sitl = start_sitl(tmp_path, n, speed=1.0, name="sitl2")
    try:
        c = _connect(ep)
        c.mav.param_request_read_send(c.target_system, 1, b"MIS_TAKEOFF_ALT", -1)
        assert c.recv_match(type="PARAM_VALUE", blocking=True, timeout=5).param_value == 4.5
        c.mav.mission_request_list_send(c.target_system, 1, 0)
        assert c.recv_match(type="MISSION_COUNT", blocking=True, timeout=5).count == 2
        c.close()
    finally:
        stop(sitl)
