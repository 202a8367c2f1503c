"""A hovering `coax-sitl` in real time with a ground station beside it, for the attack tests.

Why a rig of its own: every hostile-load attack is judged the same way (docs/safety.md, "Hostile
load"): the autopilot alive, the hover kept, and the control ticks missed during the attack
against a floor measured in the same run on the same machine (a shared machine's floor moves
from run to run, so only a floor of the same run says what the attack cost). The ticks come
from the vehicle's own counters (NAMED_VALUE_FLOAT ``TICK_MISS`` / ``TICK_N``, 1 Hz), the
hover from LOCAL_POSITION_NED, both read by a ground station on the GCS link's default remote
port (a permanent peer: an attack cannot push it out of the peer table).
"""

from __future__ import annotations

import math
import socket
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from support.sitl_support import Proc, gcs_port_args, pid_alive, sitl_endpoints, wait_for

HOVER_ALT = 2.0
#: arms once the EKF is aligned (≈ 1.5 s simulated), climbs to HOVER_ALT and stays
SCRIPT = f"t=2.1 arm; t=2.5 takeoff {HOVER_ALT:g}"
RCVBUF = 4 * 1024 * 1024
#: answers the rig keeps for `wait_msg` (telemetry is only summarised)
ANSWERS = frozenset({"PING", "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK", "COMMAND_ACK",
                     "FILE_TRANSFER_PROTOCOL", "PARAM_VALUE"})


_WANTED_IDS = frozenset(getattr(mavlink, f"MAVLINK_MSG_ID_{n}") for n in (
    "LOCAL_POSITION_NED", "NAMED_VALUE_FLOAT", "STATUSTEXT", "HEARTBEAT", *ANSWERS))


def _wanted(data: bytes) -> bool:
    """A datagram of one MAVLink 2 frame the rig reads (the vehicle sends one per datagram);
    anything else (MAVLink 1, several frames) is parsed to be safe."""
    if len(data) < 10 or data[0] != mavlink.PROTOCOL_MARKER_V2:
        return True
    if len(data) > 12 + data[1] + (13 if data[2] & 1 else 0):
        return True  # more than one frame
    return (data[7] | data[8] << 8 | data[9] << 16) in _WANTED_IDS


@dataclass(slots=True)
class Window:
    """What one stretch of the hover cost: ticks missed of ticks run, the worst hover error."""

    missed: int
    ticks: int
    hover_err_m: float
    seconds: float

    @property
    def missed_pct(self) -> float:
        return 100.0 * self.missed / self.ticks if self.ticks else math.nan


@dataclass
class Rig:
    """`coax-sitl --speed 1` on a free instance, hovering, and a ground station (module doc)."""

    instance: int
    proc: Proc
    sock: socket.socket
    mav: mavlink.MAVLink
    beating: bool = True  # send a GCS HEARTBEAT at 1 Hz
    pos: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    samples: list[tuple[float, float]] = field(default_factory=list)  # (wall, hover error)
    ticks: tuple[float, float] = (math.nan, math.nan)  # latest (TICK_MISS, TICK_N)
    texts: list[tuple[float, int, str]] = field(default_factory=list)  # (wall, severity, text)
    custom_mode: int = -1
    inbox: deque = field(default_factory=lambda: deque(maxlen=2000))
    directory: Path | None = None  # the run's directory (coax-state/, logs/ below it)
    _cv: threading.Condition = field(default_factory=threading.Condition)
    _stop: threading.Event = field(default_factory=threading.Event)
    _thread: threading.Thread | None = None

    @property
    def ep(self):
        return sitl_endpoints(self.instance)

    @property
    def vehicle(self) -> tuple[str, int]:
        """The vehicle's GCS link (where an attacker sends)."""
        return ("127.0.0.1", self.ep.gcs_local)

    @classmethod
    def start(cls, tmp_path, instance: int, *extra: str, key: bytes | None = None) -> Rig:
        ep = sitl_endpoints(instance)  # its GCS link to a port of its own (not 14550)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF)
        sock.bind(("127.0.0.1", ep.gcs_remote))
        sock.settimeout(0.1)
        proc = Proc(["-m", "sitl_tools.sitl", "--speed", "1", "--instance", str(instance), *gcs_port_args(instance),
                     "--log-level", "WARNING", "--log-dir", str(tmp_path / "logs"),
                     "--script", SCRIPT, *extra], str(tmp_path / "sitl.log"), cwd=str(tmp_path))
        mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        mav.robust_parsing = True
        if key is not None:
            from autopilot.mavlink.signing import sign_client
            sign_client(mav, key)
        rig = cls(instance, proc, sock, mav, directory=Path(tmp_path))
        rig._thread = threading.Thread(target=rig._run, name="attack-gcs", daemon=True)
        rig._thread.start()
        return rig

    def send(self, msg) -> None:
        self.sock.sendto(msg.pack(self.mav), self.vehicle)

    def _run(self) -> None:
        beat = 0.0
        sysid = self.ep.sysid
        while not self._stop.is_set():
            now = time.monotonic()
            if self.beating and now - beat >= 1.0:
                beat = now
                self.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS,
                                                            mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
            try:
                data, _ = self.sock.recvfrom(65535)
            except (TimeoutError, BlockingIOError):
                continue
            except OSError:
                return
            if not _wanted(data):
                continue  # a stream raised to 500 Hz must not cost this process a parse each
            for m in self.mav.parse_buffer(data) or []:
                if m.get_srcSystem() != sysid:
                    continue
                t = m.get_type()
                if t == "LOCAL_POSITION_NED":
                    self.pos = (m.x, m.y, m.z)
                    self.samples.append((time.monotonic(),
                                         math.dist(self.pos, (0.0, 0.0, -HOVER_ALT))))
                elif t == "NAMED_VALUE_FLOAT" and m.name == "TICK_MISS":
                    self.ticks = (m.value, self.ticks[1])
                elif t == "NAMED_VALUE_FLOAT" and m.name == "TICK_N":
                    self.ticks = (self.ticks[0], m.value)
                elif t == "STATUSTEXT":
                    self.texts.append((time.monotonic(), m.severity, m.text))
                elif t == "HEARTBEAT" and m.get_srcComponent() == 1:
                    self.custom_mode = m.custom_mode
                elif t in ANSWERS:
                    with self._cv:
                        self.inbox.append(m)
                        self._cv.notify_all()

    def wait_msg(self, types: str | tuple[str, ...], timeout: float, cond=None):
        """The first answer of `types` (matching `cond`) since `clear_inbox`, or None."""
        types = (types,) if isinstance(types, str) else types
        end = time.monotonic() + timeout
        with self._cv:
            while True:
                while self.inbox:
                    m = self.inbox.popleft()
                    if m.get_type() in types and (cond is None or cond(m)):
                        return m
                left = end - time.monotonic()
                if left <= 0:
                    return None
                self._cv.wait(left)

    def clear_inbox(self) -> None:
        with self._cv:
            self.inbox.clear()

    def ping(self, seq: int, timeout: float = 2.0) -> bool:
        """A PING answered (the GCS link served, not only streaming)."""
        self.clear_inbox()
        self.send(mavlink.MAVLink_ping_message(int(time.time() * 1e6), seq, 0, 0))
        return self.wait_msg("PING", timeout, lambda m: m.seq == seq) is not None

    def wait_hover(self, timeout: float = 40.0) -> None:
        """Until the vehicle holds HOVER_ALT (within 0.1 m for 1 s) and reports its ticks."""
        held = [math.inf]

        def hovering() -> bool:
            assert self.proc.p.poll() is None, self.proc.text()[-3000:]
            z = self.pos[2]
            if not abs(z + HOVER_ALT) < 0.1:
                held[0] = math.inf
                return False
            held[0] = min(held[0], time.monotonic())
            return time.monotonic() - held[0] > 1.0 and not math.isnan(self.ticks[1])

        wait_for(hovering, timeout, "the hover at 2 m")

    def window(self, seconds: float) -> Window:
        """Measure `seconds` of the hover (whatever runs meanwhile in other threads)."""
        m0, n0 = self._fresh_ticks()
        t0 = time.monotonic()
        time.sleep(seconds)
        m1, n1 = self._fresh_ticks()
        t1 = time.monotonic()
        errs = [e for t, e in self.samples if t0 <= t <= t1]
        return Window(int(m1 - m0), int(n1 - n0), max(errs) if errs else math.inf, t1 - t0)

    def _fresh_ticks(self, timeout: float = 3.0) -> tuple[float, float]:
        """The next TICK_MISS/TICK_N report (1 Hz), so a window starts and ends on a report."""
        old = self.ticks
        wait_for(lambda: self.ticks[1] != old[1] and not math.isnan(self.ticks[0]), timeout,
                 "a TICK_N report")
        return self.ticks

    def texts_since(self, t: float) -> list[str]:
        return [s for w, _, s in self.texts if w >= t]

    @property
    def alive(self) -> bool:
        return self.proc.p.poll() is None and pid_alive(self.proc.pid)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
        self.sock.close()
        if self.proc.p.poll() is None:
            self.proc.signal(15)
            try:
                self.proc.p.wait(10)
            except Exception:
                pass
        self.proc.kill()


class Sender:
    """Sends datagrams from its own socket at a rate in a thread (an attacker)."""

    def __init__(self, target: tuple[str, int], datagrams: list[bytes], rate_hz: float) -> None:
        self.target = target
        self.datagrams = datagrams
        self.rate_hz = rate_hz
        self.sent = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="attacker", daemon=True)

    def __enter__(self) -> Sender:
        self.t0 = time.monotonic()
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.seconds = time.monotonic() - self.t0
        self.sock.close()

    @property
    def achieved_hz(self) -> float:
        return self.sent / self.seconds if getattr(self, "seconds", 0.0) else math.nan

    def _run(self) -> None:
        period = 1.0 / self.rate_hz
        nxt = time.monotonic()
        i = 0
        while not self._stop.is_set():
            try:
                self.sock.sendto(self.datagrams[i % len(self.datagrams)], self.target)
                self.sent += 1
            except (BlockingIOError, ConnectionRefusedError):
                pass
            i += 1
            nxt += period
            delay = nxt - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -1.0:  # far behind (a loaded machine): do not burst to catch up
                nxt = time.monotonic()
