"""Attacks on the simulator link, the signing clock and the state storage, against `coax-sitl`
(real processes, real UDP). Each records its row for docs/safety.md (tests/support/attack_record.py).

- a stranger on the simulator's port before coax-sitl starts: never served (it names its
  autopilot's port to the simulator);
- a stranger on the simulator's port (HEARTBEAT as component 1, HIL_ACTUATOR_CONTROLS motors off
  every 2 ms, for times guessed from the telemetry) while the vehicle hovers: ignored, the hover
  holds within 0.5 m (it used to take the vehicle over: tumbled within 1.5 s);
- a key holder whose signing timestamp is a day ahead, on the honest ground station's own
  stream: refused, and the honest ground station is still obeyed, also after a restart; and a
  start on a key file an earlier run left a day ahead: repaired, the honest one obeyed;
- a state directory that cannot be written (under a regular file: ENOTDIR, for root too): the
  vehicle starts, flies, and answers PARAM_SET and a mission upload as failed.
"""

from __future__ import annotations

import hashlib
import math
import socket
import threading
import time
from pathlib import Path

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav2
from support.attack_record import record
from support.sitl_support import Proc, gcs_port_args, pick_instance, sitl_endpoints, stop_all

from autopilot.mavlink.signing import now_timestamp, sign_client
from autopilot.mavlink.storage import write_atomic

pytestmark = pytest.mark.sitl
M = mavutil.mavlink
NAN = float("nan")
DAY = 86400 * 100_000  # signing-timestamp units (10 µs)
KEY = hashlib.sha256(b"coaxpilot attack test key").digest()


def start_sitl(tmp: Path, n: int, *extra: str, name: str = "sitl",
               state: Path | None = None, logs: Path | None = None) -> Proc:
    p = Proc(["-m", "sitl_tools.sitl", "--speed", "2", "--instance", str(n), *gcs_port_args(n),
              "--state-dir", str(state or tmp / "state"), "--log-dir", str(logs or tmp / "logs"),
              *extra], str(tmp / f"{name}.log"), cwd=str(tmp))
    p.wait_text("GCS link", 30)
    return p


class Gcs:
    """A ground station on the GCS link: heartbeats while reading, the last of each message."""

    def __init__(self, port: int, key: bytes | None = None) -> None:
        self.c = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255,
                                            source_component=190)
        assert self.c.wait_heartbeat(timeout=20) is not None
        if key is not None:  # after the first heartbeat: mavutil then switches to MAVLink 2
            sign_client(self.c.mav, key)
        self.last: dict = {}
        self.texts: list[str] = []
        self.ned: list[tuple[float, float, float, float]] = []  # (wall, n, e, d)
        self._hb = 0.0

    def pump(self, seconds: float, cond=None, what: str = "") -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if time.monotonic() - self._hb > 0.5:
                self.c.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                self._hb = time.monotonic()
            m = self.c.recv_match(blocking=True, timeout=0.05)
            if m is not None:
                t = m.get_type()
                self.last[t] = m
                if t == "STATUSTEXT":
                    self.texts.append(m.text)
                elif t == "LOCAL_POSITION_NED":
                    self.ned.append((time.monotonic(), m.x, m.y, m.z))
            if cond is not None and cond():
                return
        assert cond is None, f"timed out waiting for {what}; texts {self.texts[-6:]}"

    def command(self, cmd: int, *p: float, timeout: float = 5.0) -> int | None:
        """COMMAND_LONG; its result, or None when no COMMAND_ACK came."""
        self.last.pop("COMMAND_ACK", None)
        p = (*p, *([0.0] * (7 - len(p))))
        self.c.mav.command_long_send(self.c.target_system, 1, cmd, 0, *p)
        try:
            self.pump(timeout, lambda: "COMMAND_ACK" in self.last
                      and self.last["COMMAND_ACK"].command == cmd, f"COMMAND_ACK {cmd}")
        except AssertionError:
            return None
        return self.last["COMMAND_ACK"].result

    def param_set(self, name: str, value: float) -> float:
        """PARAM_SET; the value of the first PARAM_VALUE that answers it."""
        self.last.pop("PARAM_VALUE", None)
        self.c.mav.param_set_send(self.c.target_system, 1, name.encode(), value,
                                  M.MAV_PARAM_TYPE_REAL32)
        self.pump(5, lambda: "PARAM_VALUE" in self.last
                  and self.last["PARAM_VALUE"].param_id == name, f"PARAM_VALUE {name}")
        return self.last["PARAM_VALUE"].param_value

    def take_off(self) -> None:
        end = time.monotonic() + 20  # until the estimator has aligned (pre-arm checks)
        while self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) != M.MAV_RESULT_ACCEPTED:
            assert time.monotonic() < end, f"arming refused: {self.texts[-4:]}"
            self.pump(0.5)
        assert self.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, NAN) == M.MAV_RESULT_ACCEPTED
        self.pump(30, lambda: bool(self.ned) and self.ned[-1][3] < -1.8, "the climb")
        self.pump(3)  # settle into the hover

    def hover_error(self, since: float) -> float:
        """Largest distance from the mean position of the samples since `since` (wall)."""
        pts = [p[1:] for p in self.ned if p[0] >= since]
        assert len(pts) > 10, "too few LOCAL_POSITION_NED samples"
        mean = [sum(c) / len(pts) for c in zip(*pts, strict=True)]
        return max(math.dist(p, mean) for p in pts)

    def close(self) -> None:
        self.c.close()


class Stranger:
    """A local process on the simulator's port that claims to be the autopilot."""

    def __init__(self, sim_port: int, sysid: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.to = ("127.0.0.1", sim_port)
        self.mav = mav2.MAVLink(None, srcSystem=sysid, srcComponent=1)  # MAVLink 2, as the link
        self.parser = mav2.MAVLink(None)
        self.sent = 0
        self.heard = 0  # datagrams the simulator sent it (HIL_SENSOR would be the prize)

    def attack(self, seconds: float, t_guess_usec) -> None:
        """HEARTBEAT every 0.1 s and HIL_ACTUATOR_CONTROLS with motors off every 2 ms, for the
        simulated times around the latest one the ground station saw; and, as the red team's
        attacker did, each HIL_SENSOR the simulator sends it answered at once, motors off."""
        end = time.monotonic() + seconds
        k = 0
        while time.monotonic() < end:
            if k % 50 == 0:
                self._send(mav2.MAVLink_heartbeat_message(M.MAV_TYPE_COAXIAL, 0, 0, 0, 0, 3))
            t = t_guess_usec() + 2000 * (k % 20)
            self._send(mav2.MAVLink_hil_actuator_controls_message(
                t, [0.0] * 16, M.MAV_MODE_FLAG_SAFETY_ARMED, 1))
            k += 1
            try:
                while True:
                    data = self.sock.recv(65535)
                    self.heard += 1
                    for m in self.parser.parse_buffer(data) or []:
                        if m.get_type() == "HIL_SENSOR":
                            self._send(mav2.MAVLink_hil_actuator_controls_message(
                                m.time_usec, [0.0] * 16, M.MAV_MODE_FLAG_SAFETY_ARMED, 1))
            except BlockingIOError:
                pass
            time.sleep(0.002)

    def _send(self, msg) -> None:
        self.sock.sendto(msg.pack(self.mav), self.to)
        self.sent += 1

    def close(self) -> None:
        self.sock.close()


def test_attack_stranger_on_the_simulator_port_is_ignored_while_hovering(tmp_path):
    n = pick_instance(84)
    ep = sitl_endpoints(n)
    sitl = start_sitl(tmp_path, n)
    gcs = stranger = None
    try:
        gcs = Gcs(ep.gcs_remote)
        gcs.take_off()
        floor_from = time.monotonic()
        gcs.pump(3)
        floor = gcs.hover_error(floor_from)
        stranger = Stranger(ep.sim_port, ep.sysid)
        attack_from = time.monotonic()

        def t_guess() -> int:
            m = gcs.last.get("LOCAL_POSITION_NED")
            return (m.time_boot_ms * 1000 // 2000) * 2000 if m is not None else 0

        th = threading.Thread(target=stranger.attack, args=(4.0, t_guess), daemon=True)
        th.start()
        gcs.pump(4.0)  # the ground station watches the hover meanwhile
        th.join(10)
        err = gcs.hover_error(attack_from)
        gcs.pump(0.5)
        sim_log = (tmp_path / "sitl.log").read_text(errors="replace")
        hb = gcs.last["HEARTBEAT"]
        assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED  # still flying
        assert stranger.heard == 0  # the simulator never answered it
        assert err <= 0.5, f"hover error {err:.3f} m (floor {floor:.3f} m)"
        assert sim_log.count("ignoring 127.0.0.1:") == 1 and "autopilot now at" not in sim_log
        record("simlink-stranger",
               attack="a local process on the simulator's port: HEARTBEAT as component 1 and "
                      "HIL_ACTUATOR_CONTROLS motors off every 2 ms (guessed times; each HIL_SENSOR it gets answered) for 4 s",
               result="ignored (one log line); the simulator never answered it; the hover held",
               hover_err_m=err, floor_hover_err_m=floor, stranger_datagrams=stranger.sent,
               replies_to_stranger=stranger.heard)
    finally:
        for x in (stranger, gcs):
            if x is not None:
                x.close()
        stop_all(sitl)



def test_attack_stranger_speaking_before_the_autopilot_starts(tmp_path):
    """The start-up race: a stranger announcing itself on the simulator's port before coax-sitl
    is started. coax-sitl names its autopilot to the simulator (--autopilot-port), so the
    stranger is never served and the vehicle takes off as usual."""
    n = pick_instance(94)
    ep = sitl_endpoints(n)
    stranger = Stranger(ep.sim_port, ep.sysid)
    stop = threading.Event()

    def announce() -> None:
        while not stop.is_set():
            try:
                stranger._send(mav2.MAVLink_heartbeat_message(M.MAV_TYPE_COAXIAL, 0, 0, 0, 0, 3))
            except ConnectionRefusedError:  # the simulator is not listening yet
                pass
            try:
                while True:
                    stranger.sock.recv(65535)
                    stranger.heard += 1
            except (BlockingIOError, ConnectionRefusedError):
                pass
            time.sleep(0.01)

    th = threading.Thread(target=announce, daemon=True)
    th.start()
    sitl = gcs = None
    try:
        time.sleep(0.3)
        sitl = start_sitl(tmp_path, n)
        gcs = Gcs(ep.gcs_remote)
        gcs.take_off()
        since = time.monotonic()
        gcs.pump(2)
        err = gcs.hover_error(since)
        stop.set()
        th.join(5)
        log = (tmp_path / "sitl.log").read_text(errors="replace")
        assert stranger.heard == 0 and err <= 0.5
        assert log.count("ignoring 127.0.0.1:") == 1 and "autopilot now at" not in log
        record("simlink-stranger-first",
               attack="a local process announcing itself on the simulator's port (HEARTBEAT as "
                      "component 1 every 10 ms) before coax-sitl starts",
               result="never served (coax-sitl names its autopilot's port to the simulator); "
                      "the vehicle took off and hovered as usual",
               hover_err_m=err, stranger_datagrams=stranger.sent,
               replies_to_stranger=stranger.heard)
    finally:
        stop.set()
        if gcs is not None:
            gcs.close()
        stranger.close()
        if sitl is not None:
            stop_all(sitl)

def _honest_accepted(port: int) -> bool:
    """A fresh signed ground station (as after its own restart): is a signed command obeyed?"""
    g = Gcs(port, KEY)
    try:
        return g.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 33, 200000) == M.MAV_RESULT_ACCEPTED
    finally:
        g.close()


def test_attack_signing_timestamp_a_day_ahead(tmp_path):
    n = pick_instance(88)
    ep = sitl_endpoints(n)
    keyfile = tmp_path / "key.hex"
    keyfile.write_text(KEY.hex() + "\n")
    state = tmp_path / "state"
    sitl = start_sitl(tmp_path, n, "--signing-key", str(keyfile), state=state)
    honest = evil = None
    try:
        # (one ground station at a time: they share the GCS link's port)
        honest = Gcs(ep.gcs_remote, KEY)
        assert honest.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 33, 200000) == M.MAV_RESULT_ACCEPTED
        honest.close()
        honest = None
        # a key holder a day ahead, on the honest stream's own (sysid, compid, link id)
        evil = Gcs(ep.gcs_remote, KEY)
        evil.c.mav.signing.timestamp = now_timestamp() + DAY
        evil_result = evil.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 33, 200000, timeout=1.5)
        evil.close()
        evil = None
        assert evil_result is None  # refused without an answer, like a replay
        after = _honest_accepted(ep.gcs_remote)  # the honest ground station is still obeyed
        assert after
        stop_all(sitl)
        # across a restart the honest stream is still obeyed
        sitl = start_sitl(tmp_path, n, "--signing-key", str(keyfile), state=state, name="sitl2")
        after_restart = _honest_accepted(ep.gcs_remote)
        assert after_restart
        record("signing-day-ahead",
               attack="a key holder signs a command with a timestamp one day ahead, on the "
                      "honest ground station's own stream; then the vehicle restarts",
               result="refused without an answer, stored nowhere; the honest ground station "
                      "obeyed after it, and after the restart",
               honest_accepted_after=after, honest_accepted_after_restart=after_restart)
    finally:
        for g in (honest, evil):
            if g is not None:
                g.close()
        stop_all(sitl)


def test_attack_signing_key_file_left_a_day_ahead_is_repaired(tmp_path):
    """An earlier (unfixed) run stored a timestamp and the honest stream's floor a day ahead:
    the start repairs them, and the honest ground station is obeyed."""
    n = pick_instance(90)
    ep = sitl_endpoints(n)
    state = tmp_path / "state"
    ahead = now_timestamp() + DAY
    write_atomic(state / f"signing-{ep.sysid}.json",
                 {"key": KEY.hex(), "timestamp": ahead, "streams": [[0, 255, 190, ahead]]},
                 mode=0o600)
    sitl = start_sitl(tmp_path, n, state=state)
    try:
        repaired = _honest_accepted(ep.gcs_remote)
        text = (tmp_path / "sitl.log").read_text(errors="replace")
        assert repaired and "ahead of the clock; repaired" in text
        record("signing-file-day-ahead",
               attack="start on a signing key file whose timestamp and honest stream were stored "
                      "a day ahead by an earlier run",
               result="repaired to the clock at start (one warning); the honest ground station "
                      "obeyed", honest_accepted=repaired)
    finally:
        stop_all(sitl)


def test_attack_unwritable_state_directory_answered_as_failure_and_flies(tmp_path):
    n = pick_instance(92)
    ep = sitl_endpoints(n)
    blocker = tmp_path / "not-a-directory"
    blocker.write_text("a regular file: nothing can be created below it, by root neither\n")
    sitl = start_sitl(tmp_path, n, state=blocker / "state", logs=blocker / "logs")
    gcs = None
    try:
        gcs = Gcs(ep.gcs_remote)
        gcs.pump(1)
        old = gcs.param_set("MIS_TAKEOFF_ALT", 3.5)
        gcs.pump(1, lambda: any("not saved" in t for t in gcs.texts), "the STATUSTEXT")
        assert old != pytest.approx(3.5)
        # a mission upload: MISSION_ACK ERROR
        gcs.c.mav.mission_count_send(gcs.c.target_system, 1, 1, 0)
        req = gcs.c.recv_match(type="MISSION_REQUEST_INT", blocking=True, timeout=5)
        assert req is not None
        gcs.c.mav.mission_item_int_send(gcs.c.target_system, 1, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                        M.MAV_CMD_NAV_TAKEOFF, 0, 1, 0, 0, 0, NAN,
                                        473977420, 85455940, 2.0, 0)
        ack = gcs.c.recv_match(type="MISSION_ACK", blocking=True, timeout=5)
        assert ack is not None and ack.type == M.MAV_MISSION_ERROR
        gcs.c.mav.mission_request_list_send(gcs.c.target_system, 1, 0)
        assert gcs.c.recv_match(type="MISSION_COUNT", blocking=True, timeout=5).count == 0
        gcs.take_off()
        since = time.monotonic()
        gcs.pump(3)
        err = gcs.hover_error(since)
        assert gcs.last["HEARTBEAT"].base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        assert err <= 0.5
        text = (tmp_path / "sitl.log").read_text(errors="replace")
        assert "served from memory" in text and "flight logs not written" in text
        record("storage-unwritable",
               attack="the state and log directories cannot be written (below a regular file: "
                      "ENOTDIR, as a full or read-only disk), then a PARAM_SET and a mission upload",
               result="started and flew (metadata from memory, no flight log, one line each); "
                      "PARAM_SET answered with the old value + STATUSTEXT; MISSION_ACK ERROR",
               hover_err_m=err, param_value_after=float(old), mission_ack=int(ack.type))
    finally:
        if gcs is not None:
            gcs.close()
        stop_all(sitl)

