"""A MINIMAL ground-station output, as PX4 SITL's: bound UDP sockets, HEARTBEAT at 1 Hz, the loop's
tick statistics as NAMED_VALUE_FLOAT, every packet handed to a tap (the flight's .tlog).

Links (instance N adds N to every port; sysid N + 1):
- GCS link: local 18570, sends to 127.0.0.1:14550 (QGroundControl, MAVProxy);
- API link: local 14580, sends to 127.0.0.1:14540 (MAVSDK).
Each link also answers the last peer that wrote to it. The full MAVLink services (params,
commands, missions, telemetry: `autopilot.mavlink`) build on these sockets: `poll` hands them
the received messages, bounded per call so a flood never delays the control tick.

NAMED_VALUE_FLOAT names (values over the last report window, milliseconds unless stated):
``TICK_DT`` mean tick period, ``TICK_DTMX`` max period, ``TICK_CPU`` mean compute time,
``TICK_CPUMX`` max compute time, ``TICK_LATMX`` max lateness (NaN when unpaced), ``TICK_MISS``
missed ticks since start (count), ``TICK_N`` ticks since start (count).
"""

from __future__ import annotations

import logging
import math
import socket
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from autopilot.loop import TickStats
from vehicle_sim.link_protocol import LOCALHOST, Endpoints, PortError, bind_error

log = logging.getLogger(__name__)

Addr = tuple[str, int]
MAX_RX_PER_POLL = 16  # bound on GCS work per control tick


@dataclass(slots=True)
class _Udp:
    name: str
    sock: socket.socket
    remote: Addr
    peer: Addr | None = None  # last address that wrote to us
    parser: mavlink.MAVLink | None = None


def bind_udp(host: str, port: int, what: str) -> socket.socket:
    """A non-blocking UDP socket bound to host:port, or PortError naming `what` and the port."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind((host, port))
    except OSError as e:
        s.close()
        raise bind_error(what, host, port, e) from None
    s.setblocking(False)
    return s


class GcsLink:
    """The GCS and API links of one autopilot instance."""

    def __init__(self, ep: Endpoints, tap: Callable[[bytes], None] | None = None,
                 bind_host: str = "0.0.0.0", report_s: float = 1.0) -> None:
        self.sysid = ep.sysid
        self.tap = tap
        self.report_s = report_s
        self._mav = mavlink.MAVLink(None, srcSystem=ep.sysid, srcComponent=mavlink.MAV_COMP_ID_AUTOPILOT1)
        self.links: list[_Udp] = []
        try:
            for name, local, remote in (("GCS link", ep.gcs_local, ep.gcs_remote),
                                        ("API link", ep.api_local, ep.api_remote)):
                s = bind_udp(bind_host, local, f"autopilot {name}")
                p = mavlink.MAVLink(None)
                p.robust_parsing = True
                self.links.append(_Udp(name, s, (LOCALHOST, remote), parser=p))
        except PortError:
            self.close()
            raise
        self._next_report = -math.inf
        self.sent = 0
        self.received = 0

    def send(self, msg: mavlink.MAVLink_message) -> None:
        """Encode once and send on every link, to the default remote and the last peer."""
        pkt = msg.pack(self._mav)
        self._mav.seq = (self._mav.seq + 1) & 0xFF
        if self.tap is not None:
            self.tap(pkt)
        for ln in self.links:
            for addr in {ln.remote, ln.peer} - {None}:
                try:
                    ln.sock.sendto(pkt, addr)  # type: ignore[arg-type]
                except OSError:  # nobody listening (ECONNREFUSED) or buffer full: drop, as UDP
                    pass
        self.sent += 1

    def poll(self, max_msgs: int = MAX_RX_PER_POLL) -> list[mavlink.MAVLink_message]:
        """Received messages, at most `max_msgs` datagrams in total (non-blocking)."""
        out: list[mavlink.MAVLink_message] = []
        budget = max_msgs
        for ln in self.links:
            while budget > 0:
                try:
                    data, addr = ln.sock.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:  # ICMP errors surface here on some kernels
                    break
                budget -= 1
                ln.peer = addr
                if self.tap is not None:
                    self.tap(data)
                try:
                    msgs = ln.parser.parse_buffer(data) or []  # type: ignore[union-attr]
                except mavlink.MAVError:
                    continue
                self.received += len(msgs)
                out.extend(msgs)
        return out

    def report_now(self) -> None:
        """Send the heartbeat and statistics at the next `service` (e.g. on arming: the flight's
        .tlog then starts with a HEARTBEAT showing the armed state)."""
        self._next_report = -math.inf

    def service(self, wall: float, t_boot: float, stats: TickStats, armed: bool,
                custom_mode: int = 0, system_status: int | None = None) -> None:
        """Send the 1 Hz heartbeat and tick statistics when due (wall clock)."""
        if wall < self._next_report:
            return
        self._next_report = wall + self.report_s
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
        status = system_status if system_status is not None else (
            mavlink.MAV_STATE_ACTIVE if armed else mavlink.MAV_STATE_STANDBY)
        self.send(mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_COAXIAL, mavlink.MAV_AUTOPILOT_GENERIC, base, custom_mode, status, 3))
        ms = int(t_boot * 1000.0) & 0xFFFFFFFF
        w = stats.window
        n = max(w.n, 1)
        late = w.late_max * 1e3 if stats.speed > 0.0 else math.nan
        for name, value in (
            ("TICK_DT", w.period_sum / w.n_periods * 1e3 if w.n_periods else math.nan),
            ("TICK_DTMX", w.period_max * 1e3),
            ("TICK_CPU", w.compute_sum / n * 1e3),
            ("TICK_CPUMX", w.compute_max * 1e3),
            ("TICK_LATMX", late),
            ("TICK_MISS", float(stats.missed)),
            ("TICK_N", float(stats.ticks)),
        ):
            self.send(mavlink.MAVLink_named_value_float_message(ms, name.encode(), value))
        w.reset()

    def close(self) -> None:
        for ln in self.links:
            ln.sock.close()
        self.links = []
