"""The connection: one MAVLink link to one vehicle (``udpin:HOST:PORT`` listens, as
QGroundControl does on 14550; ``udpout:HOST:PORT`` / ``udp:HOST:PORT`` sends first), our
HEARTBEAT, the receive loop that feeds the telemetry and the STATUSTEXT log, and the waits every
service builds on (`gcs_tools.client.VehicleClient` composes the services over it).

Timeouts are wall-clock seconds (a ground station's clock), whatever the SITL speed.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from collections.abc import Callable

from pymavlink import mavutil

from gcs_tools.mavlink.errors import GcsError, M, NoVehicle, wire_text
from gcs_tools.mavlink.telemetry import SNAPSHOT_TYPES, Telemetry, update

log = logging.getLogger(__name__)

DEFAULT_CONNECT = "udpin:0.0.0.0:14550"
GCS_SYSID, GCS_COMPID = 255, 190  # what QGroundControl uses


class Connection:
    """One vehicle's MAVLink link: send, receive into `tm`, wait (see module doc)."""

    def __init__(self, connect: str = DEFAULT_CONNECT, sysid: int = 1, compid: int = 1,
                 timeout: float = 10.0, source_system: int = GCS_SYSID,
                 source_component: int = GCS_COMPID) -> None:
        self.url = connect
        self.sysid = sysid
        self.compid = compid
        self.timeout = timeout
        try:
            self.conn = mavutil.mavlink_connection(
                connect, source_system=source_system, source_component=source_component,
                dialect="development", autoreconnect=False)
        except OSError as e:
            raise GcsError(f"cannot open {connect}: {e.strerror or e}") from None
        except Exception as e:  # mavutil raises bare exceptions for a bad device string
            raise GcsError(f"cannot open {connect}: {e}") from None
        self.mav = self.conn.mav
        self.tm = Telemetry()
        self.texts: deque[tuple[float, int, str]] = deque(maxlen=200)  # (wall, severity, text)
        self.listeners: list[Callable[[object], None]] = []
        # called at every pump iteration (≥ every 50 ms, also while a command waits for its
        # ack): what must keep flowing, e.g. an offboard setpoint stream
        self.tickers: list[Callable[[], None]] = []
        self._text_parts: dict[int, list[str]] = {}
        self._last_seq: dict[int, int] = {}
        self._next_hb = 0.0
        # Our HEARTBEAT period [wall s]. 0.2 s, not QGC's 1 s: the vehicle's GCS-loss failsafe
        # (COM_DL_LOSS_T = 10 s) counts simulated time, and the SITL may run 10× real time or more.
        self.heartbeat_s = 0.2
        self.ticker_s = 0.005  # longest blocking read while tickers are registered
        self._waiting: deque = deque(maxlen=2000)  # messages not yet consumed by a wait

    def close(self) -> None:
        try:
            self.conn.close()
        except OSError:
            pass

    @property
    def target(self) -> tuple[int, int]:
        return (self.sysid, self.compid)

    def send(self, msg) -> None:
        self.conn.mav.send(msg)

    def _heartbeat_due(self) -> None:
        now = time.monotonic()
        if now >= self._next_hb:
            self._next_hb = now + self.heartbeat_s
            self.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0,
                                                  M.MAV_STATE_ACTIVE, 3))

    def pump(self, timeout: float = 0.0) -> list:
        """Receive what arrives within `timeout` s (at least one read); update the telemetry.

        Returns the messages of our vehicle (any component), in order."""
        out = []
        end = time.monotonic() + timeout
        while True:
            self._heartbeat_due()
            for fn in self.tickers:
                fn()
            left = end - time.monotonic()
            if self.tickers:
                left = min(left, self.ticker_s)
            try:
                m = self.conn.recv_match(blocking=left > 0, timeout=max(left, 0.0))
            except OSError:  # ICMP port unreachable surfaces as ECONNREFUSED on udpout
                m = None
            if m is None:
                if time.monotonic() >= end:
                    return out
                continue
            if m.get_type() == "BAD_DATA" or m.get_srcSystem() != self.sysid:
                continue
            self._ingest(m)
            out.append(m)
            if time.monotonic() >= end and not out:
                return out

    def drain(self, max_s: float = 2.0) -> int:
        """Process everything already waiting in the socket (a backlog after a pause), so the
        telemetry is current; returns how many messages that was."""
        import select

        n = 0
        end = time.monotonic() + max_s
        sock = getattr(self.conn, "port", None)
        while time.monotonic() < end:
            try:
                m = self.conn.recv_match(blocking=False)
            except OSError:
                break
            if m is None:
                # a datagram without a whole message for us: stop only when the socket is empty
                if sock is None or not select.select([sock], [], [], 0)[0]:
                    break
                continue
            if m.get_type() != "BAD_DATA" and m.get_srcSystem() == self.sysid:
                self._ingest(m)
                n += 1
        return n

    def _ingest(self, m) -> None:
        tm = self.tm
        src_c = m.get_srcComponent()
        key = src_c
        seq = m.get_seq()
        last = self._last_seq.get(key)
        if last is not None:
            gap = (seq - last - 1) & 0xFF
            if gap < 128:  # a reordered or repeated packet is not a loss
                tm.rx_lost += gap
        self._last_seq[key] = seq
        tm.rx_messages += 1
        for fn in self.listeners:
            fn(m)
        if src_c != self.compid:
            return
        update(self.tm, m)
        if m.get_type() == "STATUSTEXT":
            self._on_statustext(m)

    def _on_statustext(self, m) -> None:
        text = wire_text(m.text)
        mid = getattr(m, "id", 0)
        if mid:
            parts = self._text_parts.setdefault(mid, [])
            parts.append(text)
            if len(text) == 50:  # more chunks follow
                return
            text = "".join(self._text_parts.pop(mid))
        self.texts.append((time.monotonic(), m.severity, text))
        log.info("vehicle: %s", text)

    def wait(self, pred: Callable[[object], bool], timeout: float, what: str):
        """The first message satisfying `pred` within `timeout` s, or GcsError naming `what`."""
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0:
                raise GcsError(f"no {what} within {timeout:g} s")
            for m in self.pump(min(left, 0.1)):
                if pred(m):
                    return m

    def wait_until(self, cond: Callable[[Telemetry], bool], timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while not cond(self.tm):
            if time.monotonic() > end:
                raise GcsError(f"timed out after {timeout:g} s waiting for {what}")
            self.pump(0.05)

    def wait_ready_to_arm(self, timeout: float, on_wait: Callable[[], None] | None = None) -> bool:
        """Wait (up to `timeout` s) until the vehicle's SYS_STATUS says its pre-arm checks pass
        (MAV_SYS_STATUS_PREARM_CHECK healthy), as QGroundControl's "Ready To Fly" and MAVSDK's
        `health().is_armable`; on the EKF that is once the estimator is aligned and fuses GPS.
        True at once when armed or when the vehicle does not report the bit (then the arming
        command itself says yes or no); `on_wait` is called once if it has to wait. False on
        timeout (the caller sends its command anyway: the refusal names the reason)."""
        if self.tm.prearm_ok is None and not self.tm.armed:
            self.pump(1.2)  # SYS_STATUS is a 1 Hz stream
        end = time.monotonic() + timeout
        told = False
        while not self.tm.armed and self.tm.prearm_ok is False:
            if time.monotonic() > end:
                return False
            if not told and on_wait is not None:
                on_wait()
                told = True
            self.pump(0.1)
        return True

    def from_vehicle(self, m, type_: str | tuple[str, ...]) -> bool:
        types = (type_,) if isinstance(type_, str) else type_
        return m.get_type() in types and m.get_srcComponent() == self.compid

    def connect(self, timeout: float | None = None):
        """Wait for the vehicle's HEARTBEAT; then ask for a little telemetry to be safe."""
        timeout = self.timeout if timeout is None else timeout
        try:
            hb = self.wait(lambda m: self.from_vehicle(m, "HEARTBEAT"), timeout, "heartbeat")
        except GcsError:
            raise NoVehicle(f"no vehicle (system {self.sysid}) heard on {self.url} within "
                            f"{timeout:g} s; is coax-sitl running?") from None
        # udpin learns the vehicle's address from its first packet; send our heartbeat at once
        self._next_hb = 0.0
        self._heartbeat_due()
        return hb

    def recent_text(self, since: float, min_severity: int = M.MAV_SEVERITY_INFO) -> list[str]:
        return [t for w, s, t in self.texts if w >= since and s <= min_severity]

    def reason(self, since: float, keyword: str = "", wait_s: float = 0.3) -> str:
        """The vehicle's STATUSTEXT explaining a refusal (arrives just after the ack)."""
        end = time.monotonic() + wait_s
        while True:
            lines = [t for t in self.recent_text(since, M.MAV_SEVERITY_WARNING)]
            if keyword:
                hit = [t for t in lines if keyword.lower() in t.lower()]
                lines = hit or lines
            if lines:
                return lines[-1]
            if time.monotonic() >= end:
                return ""
            self.pump(0.05)

    def snapshot(self, wait_s: float = 1.5) -> Telemetry:
        """Pump for up to `wait_s` until position, attitude and the landed state have arrived."""
        end = time.monotonic() + wait_s
        if self.tm.home is None:  # HOME_POSITION streams slowly: ask for it (as MAVSDK does)
            self.send(M.MAVLink_command_long_message(
                *self.target, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_HOME_POSITION,
                0, 0, 0, 0, 0, 0))
        while time.monotonic() < end:
            if SNAPSHOT_TYPES <= self.tm.seen and self.tm.home is not None:
                break
            self.pump(0.05)
        return self.tm

    def wait_landed(self, timeout: float) -> None:
        self.wait_until(lambda tm: tm.landed_state == M.MAV_LANDED_STATE_ON_GROUND
                        and not tm.armed, timeout, "landed and disarmed")

