"""QGroundControl's Fly-view guided actions, byte for byte as its PX4 plugin sends them, against
`coax-sitl` over UDP (faster than real time), once with each identity (docs/mavlink.md#guided-actions).

Each action below names the QGC function it reproduces (src/FirmwarePlugin/PX4/
PX4FirmwarePlugin.cc and src/Vehicle/Vehicle.cc): the same command ids, COMMAND_LONG or
COMMAND_INT, frames, parameters and NaNs. With the generic identity QGC would offer none of the
guided buttons; the same sequence is flown to show that nothing depends on the identity.
"""

from __future__ import annotations

import math
import time

import pytest
from pymavlink import mavutil
from support.sitl_support import Proc, gcs_port_args, pick_instance, sitl_endpoints
from support.ulog_truth import ERR_MAX, estimate_errors, the_ulog, tlog_texts

from autopilot.geo import GeoOrigin

M = mavutil.mavlink
NAN = float("nan")
HOLD, RETURN, LAND = 50593792, 84148224, 100925440  # PX4 custom_mode values
SPEED = 0.0  # as fast as the machine runs (lockstep: the flight is the same at any speed)


class Qgc:
    """A GCS on the vehicle's GCS link: heartbeats while waiting, the last of each message."""

    def __init__(self, port: int) -> None:
        self.c = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255,
                                            source_component=190)
        hb = self.c.wait_heartbeat(timeout=20)
        assert hb is not None
        self.last: dict[str, object] = {"HEARTBEAT": hb}
        self.texts: list[str] = []
        self._hb = 0.0

    def pump(self, seconds: float, cond=None, what: str = "") -> None:
        """Read for up to `seconds` wall (until cond() holds), sending a HEARTBEAT every 0.5 s."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if time.monotonic() - self._hb > 0.5:
                self.c.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                self._hb = time.monotonic()
            m = self.c.recv_match(blocking=True, timeout=0.05)
            if m is not None:
                self.last[m.get_type()] = m
                if m.get_type() == "STATUSTEXT":
                    self.texts.append(m.text)
                self.on_message(m)
            if cond is not None and cond():
                return
        assert cond is None, f"timed out waiting for {what}; texts {self.texts[-6:]}"

    def phase(self, seconds: float, cond, what: str) -> None:
        """`pump` until cond(), printing the wall and simulated time it took (pytest -s)."""
        t0, s0 = time.monotonic(), self.last["GLOBAL_POSITION_INT"].time_boot_ms
        self.pump(seconds, cond, what)
        sim = (self.last["GLOBAL_POSITION_INT"].time_boot_ms - s0) * 1e-3
        print(f"{what}: {time.monotonic() - t0:.1f} s wall, {sim:.1f} s simulated")

    def on_message(self, m) -> None:  # per-message hook (the orbit check sets one)
        pass

    def ack(self, cmd: int, send) -> int:
        send()
        box: list = []

        def got(m=None) -> bool:
            a = self.last.get("COMMAND_ACK")
            if a is not None and a.command == cmd and not box:
                box.append(a)
                self.last.pop("COMMAND_ACK")
            return bool(box)
        self.last.pop("COMMAND_ACK", None)
        self.pump(5, got, f"COMMAND_ACK {cmd}")
        return box[0].result

    def long(self, cmd: int, *p: float) -> int:
        return self.ack(cmd, lambda: self.c.mav.command_long_send(self.c.target_system, 1, cmd, 0, *p))

    def int_(self, cmd: int, frame: int, p1, p2, p3, p4, lat: float, lon: float, z: float) -> int:
        # QGC's sendMavCommandInt: x, y = degrees · 1e7 as integers
        return self.ack(cmd, lambda: self.c.mav.command_int_send(
            self.c.target_system, 1, frame, cmd, 0, 0, p1, p2, p3, p4, int(round(lat * 1e7)), int(round(lon * 1e7)), z))

    def set_mode(self, custom_mode: int) -> None:
        """Vehicle::setFlightMode for PX4: the SET_MODE message (no DO_SET_MODE), base_mode kept
        without its DECODE_POSITION_CUSTOM_MODE bit, plus CUSTOM_MODE_ENABLED."""
        hb = self.last["HEARTBEAT"]
        base = (hb.base_mode & ~M.MAV_MODE_FLAG_DECODE_POSITION_CUSTOM_MODE) | M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        self.c.mav.set_mode_send(self.c.target_system, base, custom_mode)

    # -- what QGC reads from telemetry
    def gp(self):
        return self.last["GLOBAL_POSITION_INT"]

    def amsl(self) -> float:  # vehicle->altitudeAMSL()
        return self.gp().alt * 1e-3

    def rel(self) -> float:  # vehicle->altitudeRelative()
        return self.gp().relative_alt * 1e-3

    def mode(self) -> int:
        return self.last["HEARTBEAT"].custom_mode

    def armed(self) -> bool:
        return bool(self.last["HEARTBEAT"].base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)


def _start(tmp, identity: str) -> tuple[Proc, Qgc, object]:
    n = pick_instance(70)
    ep = sitl_endpoints(n)
    p = Proc(["-m", "sitl_tools.sitl", "--speed", str(SPEED), "--instance", str(n), *gcs_port_args(n), "--identity", identity,
              "--log-dir", str(tmp / "logs")], str(tmp / "sitl.log"), cwd=str(tmp))
    p.wait_text("GCS link", 30)
    return p, Qgc(ep.gcs_remote), ep


@pytest.mark.parametrize("identity", ["px4", "generic"])
def test_qgc_guided_actions_fly(tmp_path, identity):
    """Take off to 10 m, go to, change altitude, change speed, orbit a full turn at 2 m/s,
    pause, change speed, Return, Land, disarmed (generic: without the PX4-only actions)."""
    p, q, _ = _start(tmp_path, identity)
    try:
        # on the EKF (coax-sitl's default) the position and home come once it is aligned, which
        # at full speed can be before the second HEARTBEAT: wait for all three
        q.pump(5, lambda: "GLOBAL_POSITION_INT" in q.last and "HOME_POSITION" in q.last
               and "HEARTBEAT" in q.last, "position")
        want = M.MAV_AUTOPILOT_PX4 if identity == "px4" else M.MAV_AUTOPILOT_GENERIC
        assert q.last["HEARTBEAT"].autopilot == want
        home = q.last["HOME_POSITION"]
        origin = GeoOrigin(home.latitude * 1e-7, home.longitude * 1e-7, home.altitude * 1e-3)
        home_amsl = home.altitude * 1e-3

        # Takeoff — PX4FirmwarePlugin::guidedModeTakeoff: NAV_TAKEOFF (COMMAND_LONG) with the
        # AMSL altitude, then (on ACCEPTED, PX4FirmwarePlugin::_mavCommandResult) Vehicle::setArmed
        alt = q.amsl() + 10.0
        assert q.long(M.MAV_CMD_NAV_TAKEOFF, -1, 0, 0, NAN, NAN, NAN, alt) == M.MAV_RESULT_ACCEPTED
        assert q.long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, 0, 0, 0, 0, 0) == M.MAV_RESULT_ACCEPTED
        q.phase(120, lambda: q.mode() == HOLD and q.rel() > 9.7, "take-off to 10 m")
        assert abs(q.rel() - 10.0) < 0.3

        # a refused action: a plain disarm in the air (QGC's Disarm) → DENIED and a STATUSTEXT
        assert q.long(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0) == M.MAV_RESULT_DENIED
        q.phase(2, lambda: any("in the air" in t for t in q.texts), "the refusal's STATUSTEXT")
        # the flight-mode menu's Altitude (ALTCTL, main mode 2) without a joystick: refused
        # aloud, as PX4 refuses it without manual control input
        q.set_mode(2 << 16)
        q.phase(3, lambda: any(t.startswith("SET_MODE refused: Switching to Altitude") for t in q.texts)
                and any("No manual control input" in t for t in q.texts), "SET_MODE refusal")

        # Go to location — PX4FirmwarePlugin::guidedModeGotoLocation: DO_REPOSITION as COMMAND_INT,
        # frame GLOBAL, param1 −1 (speed unchanged), param2 CHANGE_MODE, NaN yaw, altitude AMSL now
        lat, lon, _ = origin.to_global(8.0, -4.0, 0.0)  # 8 m north, 4 m east of home
        r = q.int_(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL, -1.0, M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE,
                   0.0, NAN, lat, lon, q.amsl())
        assert r == M.MAV_RESULT_ACCEPTED

        q.phase(120, lambda: _at(q, origin, 8.0, 4.0, 0.25), "go to")

        if identity == "px4":
            _change_alt_orbit_pause(q, origin, home_amsl)
        # Return — PX4FirmwarePlugin::guidedModeRTL: Vehicle::setFlightMode (SET_MODE) Return
        q.set_mode(RETURN)
        q.phase(10, lambda: q.mode() == RETURN, "Return")
        q.phase(120, lambda: _at(q, origin, 0.0, 0.0, 0.5), "back above home")
        # Land — PX4FirmwarePlugin::guidedModeLand (SET_MODE Land); auto-disarm after touchdown
        q.set_mode(LAND)
        q.phase(10, lambda: q.mode() == LAND, "Land")
        q.phase(150, lambda: not q.armed(), "landed and disarmed")
        assert q.rel() < 0.3
        q.pump(3, lambda: q.last["EXTENDED_SYS_STATE"].landed_state == M.MAV_LANDED_STATE_ON_GROUND, "on ground")
        _estimate_through_the_landing(q, tmp_path)
    finally:
        q.c.close()
        if p.p.poll() is None:
            p.signal(15)
            try:
                p.p.wait(20)
            except Exception:
                pass
        p.kill()


def _estimate_through_the_landing(q: Qgc, tmp) -> None:
    """Issue 28: the estimate within 0.10 m of the truth through the landing, from the final
    descent's 3 m to the disarm (the ULog's estimate against its groundtruth), and for 5 s of
    simulated time after it (LOCAL_POSITION_NED against the truth at rest, where the log ends);
    no "aiding lost" in the whole flight. The whole flight (to 13 m, an orbit at 2 m/s) is held
    to 0.10 m horizontally, 0.15 m vertically: the barometric height's error at 13 m measured
    0.091-0.095 m on 12-24 (the touchdown is not where it is largest)."""
    seen: list[tuple[float, tuple[float, float, float]]] = []

    def got() -> bool:
        m = q.last.pop("LOCAL_POSITION_NED", None)
        if m is not None:
            seen.append((m.time_boot_ms * 1e-3, (m.x, m.y, m.z)))
        return len(seen) > 1 and seen[-1][0] - seen[0][0] >= 5.0
    q.pump(60, got, "5 s of LOCAL_POSITION_NED after the disarm")
    ulg = the_ulog(str(tmp / "logs"))
    eh, ez, rest = estimate_errors(ulg)
    lh, lz, _rest = estimate_errors(ulg, below=3.0)
    after_h = max(math.hypot(p[0] - rest[0], p[1] - rest[1]) for _t, p in seen)
    after_z = max(abs(p[2] - rest[2]) for _t, p in seen)
    print(f"estimate error: flight {eh:.3f} m / {ez:.3f} m, landing (from 3 m) {lh:.3f} m / {lz:.3f} m, "
          f"5 s after the disarm {after_h:.3f} m / {after_z:.3f} m")
    assert not any("aiding lost" in t for t in q.texts + tlog_texts(ulg)), q.texts
    assert lh <= ERR_MAX and lz <= ERR_MAX, (lh, lz)
    assert eh <= ERR_MAX and ez <= 0.15, (eh, ez)
    assert after_h <= ERR_MAX and after_z <= ERR_MAX, (after_h, after_z)


def _at(q: Qgc, origin: GeoOrigin, n: float, e: float, tol: float) -> bool:
    """Within `tol` of (north, east) of the origin, and nearly stopped (< 15 cm/s)."""
    g = q.gp()
    x, y, _ = origin.to_local(g.lat * 1e-7, g.lon * 1e-7, g.alt * 1e-3)
    return math.hypot(x - n, -y - e) < tol and math.hypot(g.vx, g.vy) < 15


def _change_alt_orbit_pause(q: Qgc, origin: GeoOrigin, home_amsl: float) -> None:
    """The actions only QGC's PX4 plugin offers: change altitude, change speed, orbit, pause."""
    # Change altitude — PX4FirmwarePlugin::guidedModeChangeAltitude (pauseVehicle true):
    # DO_REPOSITION all NaN (pause), then DO_REPOSITION with only the new AMSL altitude
    new_rel = q.rel() + 3.0
    assert q.long(M.MAV_CMD_DO_REPOSITION, -1, M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0,
                  NAN, NAN, NAN, NAN) == M.MAV_RESULT_ACCEPTED
    assert q.long(M.MAV_CMD_DO_REPOSITION, -1, M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0,
                  NAN, NAN, NAN, home_amsl + new_rel) == M.MAV_RESULT_ACCEPTED
    q.phase(120, lambda: abs(q.rel() - new_rel) < 0.15 and abs(q.gp().vz) < 10, "change altitude")

    # Change speed — PX4FirmwarePlugin::guidedModeChangeGroundSpeedMetersSecond: 2 m/s
    assert q.long(M.MAV_CMD_DO_CHANGE_SPEED, 1, 2.0, -1, 0, NAN, NAN, NAN) == M.MAV_RESULT_ACCEPTED

    # Orbit — Vehicle::guidedModeOrbit: DO_ORBIT as COMMAND_INT, frame GLOBAL, radius, NaN
    # speed (the vehicle's: 2 m/s set above), ORBIT_YAW_BEHAVIOUR_UNCHANGED, NaN orbits,
    # centre 6 m south of the vehicle at its AMSL altitude
    g = q.gp()
    here = origin.to_local(g.lat * 1e-7, g.lon * 1e-7, g.alt * 1e-3)
    cx, cy = here[0] - 6.0, here[1]
    clat, clon, _ = origin.to_global(cx, cy, 0.0)
    samples: list[tuple[float, float]] = []

    def on_msg(m):
        if m.get_type() == "GLOBAL_POSITION_INT" and q.mode() == (3 << 16 | 1 << 24):
            x, y, _ = origin.to_local(m.lat * 1e-7, m.lon * 1e-7, m.alt * 1e-3)
            samples.append((x, y))
    q.on_message = on_msg
    assert q.int_(M.MAV_CMD_DO_ORBIT, M.MAV_FRAME_GLOBAL, 6.0, NAN, M.ORBIT_YAW_BEHAVIOUR_UNCHANGED,
                  NAN, clat, clon, q.amsl()) == M.MAV_RESULT_ACCEPTED

    def swept() -> float:
        th = [math.atan2(y - cy, x - cx) for x, y in samples]
        return abs(sum(math.remainder(b - a, 2 * math.pi) for a, b in zip(th[:-1], th[1:], strict=True)))
    q.phase(120, lambda: len(samples) > 10 and swept() >= 2 * math.pi, "a full orbit")
    q.on_message = lambda m: None
    st = q.last.get("ORBIT_EXECUTION_STATUS")
    assert st is not None and st.radius == pytest.approx(6.0) and st.frame == M.MAV_FRAME_GLOBAL
    assert abs(st.x * 1e-7 - clat) < 2e-7 and abs(st.y * 1e-7 - clon) < 2e-7
    errs = [math.hypot(x - cx, y - cy) - 6.0 for x, y in samples]
    rms = math.sqrt(sum(e * e for e in errs) / len(errs))
    print(f"orbit: {len(samples)} samples, radius error {rms:.3f} m RMS")
    assert rms <= 0.3, f"orbit radius error {rms:.3f} m RMS"
    speed = math.hypot(q.gp().vx, q.gp().vy) * 1e-2
    assert speed == pytest.approx(2.0, abs=0.25)

    # Pause — PX4FirmwarePlugin::pauseVehicle: DO_REPOSITION (COMMAND_LONG) all NaN → Hold
    assert q.long(M.MAV_CMD_DO_REPOSITION, -1, M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0,
                  NAN, NAN, NAN, NAN) == M.MAV_RESULT_ACCEPTED
    q.phase(30, lambda: q.mode() == HOLD and math.hypot(q.gp().vx, q.gp().vy) < 5, "pause")
    # Change speed again: 1.5 m/s (the Return flies at it)
    assert q.long(M.MAV_CMD_DO_CHANGE_SPEED, 1, 1.5, -1, 0, NAN, NAN, NAN) == M.MAV_RESULT_ACCEPTED
