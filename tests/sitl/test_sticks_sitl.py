"""Sticks flown closed loop against `coax-sitl` in real time (speed 1: the RC-loss timeout counts
simulated time, the joystick sends at 25 Hz of wall time), with the bytes QGroundControl's
virtual joystick sends: MANUAL_CONTROL from system 255 / component 190, x = pitch·1000, y =
roll·1000, z = throttle·1000 (500 the centre), r = yaw·1000, target the vehicle, every 40 ms
(VirtualJoystick.qml's timer → Vehicle::sendJoystickDataThreadSafe), pymavlink framing over UDP.

Take off (QGC's NAV_TAKEOFF + arm), Position through QGC's SET_MODE, half forward stick for 3 s
(north), centred: brake and hold; full throttle for 2 s: climb, centred: hold the altitude; then
the joystick falls silent: after COM_RC_LOSS_T PX4's "manual control lost" and NAV_RCL_ACT's
Return (docs/safety.md, docs/mavlink.md "Sticks")."""

from __future__ import annotations

import math
import time

from pymavlink import mavutil
from support.sitl_support import Proc, gcs_port_args, pick_instance, sitl_endpoints
from support.ulog_truth import the_ulog

M = mavutil.mavlink
NAN = float("nan")
HOLD, POSCTL, RETURN = 50593792, 3 << 16, 84148224


class Joystick:
    """QGC on the vehicle's GCS link: heartbeats at 1 Hz, MANUAL_CONTROL at 25 Hz while `on`."""

    def __init__(self, port: int) -> None:
        self.c = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
        assert self.c.wait_heartbeat(timeout=20) is not None
        self.last: dict[str, object] = {}
        self.texts: list[tuple[float, str]] = []
        self.sticks = (0.0, 0.0, 0.5, 0.0)  # roll, pitch, throttle, yaw
        self.on = True
        self._hb = self._js = 0.0
        self.sent = 0
        self.t0 = self.last_sent = time.monotonic()

    def pump(self, seconds: float, cond=None, what: str = "") -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            now = time.monotonic()
            if now - self._hb > 1.0:
                self.c.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                self._hb = now
            if self.on and now >= self._js:  # every 40 ms (a late one does not shift the rest)
                roll, pitch, thr, yaw = self.sticks
                self.c.mav.manual_control_send(self.c.target_system, int(pitch * 1000), int(roll * 1000),
                                               int(thr * 1000), int(yaw * 1000), 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)
                self._js = max(self._js + 0.04, now - 0.04)
                self.sent += 1
                self.last_sent = now
            m = self.c.recv_match(blocking=True, timeout=0.01)
            if m is not None:
                self.last[m.get_type()] = m
                if m.get_type() == "STATUSTEXT":
                    self.texts.append((now, m.text))
            if cond is not None and cond():
                return
        assert cond is None, f"timed out waiting for {what}; texts {[t for _, t in self.texts[-8:]]}"

    def ack(self, cmd: int, *p: float) -> int:
        self.last.pop("COMMAND_ACK", None)
        self.c.mav.command_long_send(self.c.target_system, 1, cmd, 0, *p)
        self.pump(5, lambda: getattr(self.last.get("COMMAND_ACK"), "command", None) == cmd, f"ACK {cmd}")
        return self.last["COMMAND_ACK"].result

    def mode(self) -> int:
        return self.last["HEARTBEAT"].custom_mode

    def ned(self) -> tuple[float, float, float]:
        lp = self.last["LOCAL_POSITION_NED"]
        return lp.x, lp.y, lp.z

    def speed(self) -> float:
        lp = self.last["LOCAL_POSITION_NED"]
        return math.sqrt(lp.vx ** 2 + lp.vy ** 2 + lp.vz ** 2)


def test_qgc_virtual_joystick_flies_position_and_rc_loss_returns(tmp_path):
    n = pick_instance(2)
    ep = sitl_endpoints(n)
    p = Proc(["-m", "sitl_tools.sitl", "--speed", "1", "--instance", str(n), *gcs_port_args(n),
              "--log-dir", str(tmp_path / "logs")], str(tmp_path / "sitl.log"), cwd=str(tmp_path))
    try:
        p.wait_text("GCS link", 30)
        q = Joystick(ep.gcs_remote)
        q.pump(20, lambda: {"LOCAL_POSITION_NED", "HOME_POSITION", "HEARTBEAT"} <= set(q.last), "position")
        amsl = q.last["GLOBAL_POSITION_INT"].alt * 1e-3
        assert q.ack(M.MAV_CMD_NAV_TAKEOFF, -1, 0, 0, NAN, NAN, NAN, amsl + 5.0) == M.MAV_RESULT_ACCEPTED
        q.pump(30, lambda: q.ack(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, 0, 0, 0, 0, 0) == M.MAV_RESULT_ACCEPTED,
               "armed")
        q.pump(60, lambda: q.mode() == HOLD and q.ned()[2] < -4.8 and q.speed() < 0.1, "hover at 5 m")
        # QGC's flight-mode menu: SET_MODE, base mode kept + CUSTOM_MODE_ENABLED
        hb = q.last["HEARTBEAT"]
        q.c.mav.set_mode_send(q.c.target_system, (hb.base_mode & ~M.MAV_MODE_FLAG_DECODE_POSITION_CUSTOM_MODE)
                              | M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, POSCTL)
        q.pump(5, lambda: q.mode() == POSCTL, "Position")
        start = q.ned()
        q.sticks = (0.0, 0.5, 0.5, 0.0)  # half forward: north (the vehicle heads north)
        q.pump(3.0)
        moving = q.last["LOCAL_POSITION_NED"]
        assert moving.vx > 0.5 and abs(moving.vy) < 0.3, (moving.vx, moving.vy)
        q.sticks = (0.0, 0.0, 0.5, 0.0)
        t_release = time.monotonic()
        q.pump(20, lambda: q.speed() < 0.05, "braked")
        t_brake = time.monotonic() - t_release
        stop = q.ned()
        q.pump(3.0)
        held = q.ned()
        drift = math.dist(stop, held)
        print(f"Position: north {stop[0] - start[0]:.2f} m after 3 s of half stick (vx {moving.vx:.2f} m/s), "
              f"braked in {t_brake:.1f} s, then {drift * 100:.1f} cm in 3 s; altitude change "
              f"{(stop[2] - start[2]) * 100:.1f} cm")
        assert stop[0] - start[0] > 1.0 and drift < 0.1 and abs(stop[2] - start[2]) < 0.3
        q.sticks = (0.0, 0.0, 1.0, 0.0)  # full throttle: climb
        q.pump(2.0)
        assert q.last["LOCAL_POSITION_NED"].vz < -0.5
        q.sticks = (0.0, 0.0, 0.5, 0.0)
        q.pump(20, lambda: abs(q.last["LOCAL_POSITION_NED"].vz) < 0.05, "altitude held")
        z_hold = q.ned()[2]
        q.pump(3.0)
        print(f"climb: {start[2] - z_hold:.2f} m above the start, then {abs(q.ned()[2] - z_hold) * 100:.1f} cm in 3 s")
        assert z_hold < start[2] - 0.5 and abs(q.ned()[2] - z_hold) < 0.1
        # the joystick falls silent: COM_RC_LOSS_T (0.5 s) later, the failsafe and Return
        q.on = False
        t_off = q.last_sent
        q.pump(5, lambda: q.mode() == RETURN, "Return on RC loss")
        def said(text: str) -> list[float]:
            return [t for t, s in q.texts if t > t_off and s.startswith(text)]

        q.pump(3, lambda: said("Manual control lost: Return") and said("Failsafe: manual control lost"),
               "the failsafe's STATUSTEXTs")
        t_lost = min(said("Manual control lost: Return") + said("Failsafe: manual control lost"))
        print(f"RC loss: failsafe {t_lost - t_off:.2f} s after the last MANUAL_CONTROL; "
              f"{q.sent} MANUAL_CONTROL sent at {q.sent / (t_off - q.t0):.1f} Hz")
        assert 0.4 < t_lost - t_off < 1.5
        q.ack(M.MAV_CMD_NAV_LAND, 0, 0, 0, NAN, NAN, NAN, NAN)
        q.pump(60, lambda: not q.last["HEARTBEAT"].base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED, "landed")
    finally:
        p.signal(15)
        try:
            p.p.wait(20)
        except Exception:
            p.kill()
    import pyulog

    u = pyulog.ULog(the_ulog(str(tmp_path / "logs")))
    names = {d.name for d in u.data_list}
    assert "vehicle_local_position_groundtruth" in names


def test_coax_gcs_sticks_flies_a_script_in_position(tmp_path):
    """`coax-gcs sticks` as a process: half forward stick for 3 s in Position (switched once the
    sticks flow), Hold at the end; 25 messages a second; a bad script is one line, exit 1."""
    import re

    from support.gcs_cli import sitl_with_observer

    gen = sitl_with_observer(tmp_path, pick_instance(2), speed=1.0)
    g, _d, _p = next(gen)
    try:
        g.fails("sticks", "--script", "t=0 pitch=2", needle="--script: pitch=2 not in [-1, 1]")
        g.fails("sticks", "--script", "t=0 pitch=0.1; t=1 speed=3", needle="unknown key 'speed'")
        g.run("takeoff", "3", "--wait")
        before = g.json("status")
        out = g.run("sticks", "--script", "t=0 pitch=0.5; t=3 pitch=0", "--mode", "position",
                    "--duration", "7").stdout
        after = g.json("status")
        sent = int(re.search(r"sent (\d+) MANUAL_CONTROL in ([\d.]+) s", out).group(1))
        north = after["position_ned_m"][0] - before["position_ned_m"][0]
        print(f"coax-gcs sticks: {sent} messages, {north:.2f} m north, then {after['mode']}")
        assert "mode Position" in out and "mode Hold" in out and after["mode"] == "Hold"
        assert 150 <= sent <= 195 and north > 2.0 and after["armed"]  # 25 Hz over 7.3 s
    finally:
        gen.close()
