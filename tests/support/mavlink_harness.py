"""Test harness for the MAVLink services: a real vehicle in this process, a real client over UDP.

``Vehicle`` runs the simulator core, the autopilot core (real commander, controller, parameter
registry) and ``MavlinkServices`` in a background thread, exchanging the simulator link's encoded
datagrams through memory (as ``sitl_tools.inprocess``), as fast as it can, with an optional pace.
The ground-station side is ``GcsClient``: a bound UDP socket on 127.0.0.1 speaking pymavlink
MAVLink 2 (or 1), used the way QGroundControl, MAVSDK and MAVProxy use the link.
"""

from __future__ import annotations

import math
import socket
import threading
import time
from pathlib import Path

from pymavlink.dialects.v20 import development as mavlink

from autopilot.app import DEFAULT_HOME, build_autopilot
from autopilot.mavlink import Endpoint, MavlinkServices
from autopilot.mavlink.adapter import CoreSnapshotSource
from autopilot.sensors import SensorInput
from simlink.actuation import ActuatorEncoder
from simlink.measurement import MeasurementDecoder
from vehicle_sim.server import SimLinkCore
from vehicle_sim.sim_config import load_config, load_sim_config
from vehicle_sim.simulator import Simulator

M = mavlink
#: retransmissions of a command that got no COMMAND_ACK (QGroundControl's count); the vehicle
#: answers a repeated command as the first (arm when armed: accepted; the same go-to again)
COMMAND_RETRIES = 3
RCVBUF = 4 * 1024 * 1024  # bytes asked for (the kernel caps it at net.core.rmem_max)


class GcsClient:
    """A ground station: one UDP socket, pymavlink framing, a receive queue with filters."""

    def __init__(self, sysid: int = 255, compid: int = 190, mavlink1: bool = False) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        # a vehicle running faster than real time streams telemetry faster than real time: a
        # test thread starved by a loaded machine must not lose an ACK to a full default buffer
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.addr = self.sock.getsockname()
        self.mav = M.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.parser = M.MAVLink(None)
        self.parser.robust_parsing = True
        self.mavlink1 = mavlink1
        self.vehicle: tuple[str, int] | None = None
        self.sysid, self.compid = sysid, compid
        self.received: list = []  # everything received, in order (for inspection)
        self._rest: list = []  # the messages of a datagram after the one `recv` returned
        self.raw: list[bytes] = []

    def close(self) -> None:
        self.sock.close()

    def pack(self, msg) -> bytes:
        buf = msg.pack(self.mav, force_mavlink1=self.mavlink1)
        self.mav.seq = (self.mav.seq + 1) % 256
        return buf

    def send(self, msg) -> None:
        self.send_raw(self.pack(msg))

    def send_raw(self, data: bytes) -> None:
        assert self.vehicle is not None
        self.sock.sendto(data, self.vehicle)

    def _read(self) -> list:
        try:
            data, _ = self.sock.recvfrom(65535)
        except (TimeoutError, BlockingIOError):
            return []
        self.raw.append(data)
        out = [m for m in (self.parser.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]
        self.received.extend(out)
        return out

    def recv(self, types: str | tuple[str, ...], timeout: float = 5.0, cond=None):
        """The next message of one of ``types`` (and satisfying ``cond``), or None on timeout."""
        if isinstance(types, str):
            types = (types,)
        end = time.monotonic() + timeout
        while self._rest or time.monotonic() < end:
            batch, self._rest = (self._rest, []) if self._rest else (self._read(), [])
            for i, m in enumerate(batch):
                if m.get_type() in types and (cond is None or cond(m)):
                    self._rest = batch[i + 1:]  # a datagram holds several frames (LOG_DATA)
                    return m
        return None

    def drain(self) -> list:
        """Everything already waiting in the socket, without blocking."""
        self.sock.setblocking(False)
        out, self._rest = self._rest, []
        try:
            while True:
                try:
                    data, _ = self.sock.recvfrom(65535)
                except BlockingIOError:
                    break
                self.raw.append(data)
                msgs = [m for m in (self.parser.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]
                self.received.extend(msgs)
                out.extend(msgs)
        finally:
            self.sock.settimeout(0.05)
        return out

    def mark(self) -> int:
        """A place in ``received``: pass it as ``since`` to look at what came after it."""
        return len(self.received)

    def recv_text(self, cond=None, timeout: float = 5.0, since: int | None = None) -> str | None:
        """The next STATUSTEXT line (chunks reassembled by id) satisfying ``cond``. With
        ``since`` (a ``mark()``), lines already received after that mark count too: a reason
        the vehicle sends beside a COMMAND_ACK may arrive before the ACK that ``recv`` waited
        for (and skipped past)."""
        parts: dict[int, list[str]] = {}
        end = time.monotonic() + timeout
        backlog = list(self.received[since:]) if since is not None else []
        while backlog or time.monotonic() < end:
            batch, backlog = (backlog, []) if backlog else (self._read(), [])
            for m in batch:
                if m.get_type() != "STATUSTEXT":
                    continue
                if m.id == 0:
                    text = m.text
                else:
                    chunk = parts.setdefault(m.id, [])
                    chunk.append(m.text)
                    if len(m.text) == 50:
                        continue
                    text = "".join(parts.pop(m.id))
                if cond is None or cond(text):
                    return text
        return None

    def collect(self, types: str | tuple[str, ...], duration: float, cond=None) -> list:
        if isinstance(types, str):
            types = (types,)
        end = time.monotonic() + duration
        out = []
        while time.monotonic() < end:
            out.extend(
                m for m in self._read() if m.get_type() in types and (cond is None or cond(m))
            )
        return out

    def command_long(self, cmd: int, *params: float, timeout: float = 5.0, target=(1, 1),
                     retries: int = COMMAND_RETRIES):
        """Send COMMAND_LONG and return its COMMAND_ACK (None if none came). As QGroundControl
        does, a command without an ACK within ``timeout`` is sent again, up to ``retries``
        times, with the confirmation field counting the retransmissions (an ACK lost to a full
        socket buffer on a loaded machine is not a failure of the vehicle)."""
        p = list(params) + [0.0] * (7 - len(params))
        for confirmation in range(retries + 1):
            self.send(M.MAVLink_command_long_message(target[0], target[1], cmd, confirmation, *p))
            ack = self.recv("COMMAND_ACK", timeout, cond=lambda m: m.command == cmd)
            if ack is not None:
                return ack
        return None

    def command_int(self, cmd: int, frame: int, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, y=0, z=0.0,
                    timeout: float = 5.0, retries: int = COMMAND_RETRIES):
        """Send COMMAND_INT and return its COMMAND_ACK, retransmitted as ``command_long`` (the
        message has no confirmation field: the same frame again)."""
        for _ in range(retries + 1):
            self.send(M.MAVLink_command_int_message(1, 1, frame, cmd, 0, 0, p1, p2, p3, p4, x, y, z))
            ack = self.recv("COMMAND_ACK", timeout, cond=lambda m: m.command == cmd)
            if ack is not None:
                return ack
        return None

    def heartbeat(self) -> None:
        self.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))


class Vehicle:
    """Simulator + autopilot + MAVLink services stepping in a background thread."""

    def __init__(self, tmp: Path, remotes: list[tuple[str, int] | None], *, pace: float = 0.0,
                 scenario: dict | None = None, param_file: Path | None = None,
                 mission_file: Path | None = None, extra: list[Endpoint] | None = None,
                 sysid: int = 1, estimator: str = "truth", **services_kw) -> None:
        self.home = DEFAULT_HOME
        self.parts = build_autopilot(home=self.home, estimator=estimator)
        self.sim = Simulator(load_sim_config(None, None) if scenario is None else
                             load_config(scenario))
        self.sim_core = SimLinkCore(self.sim, 500.0, sysid, self.home[2])
        self.dec = MeasurementDecoder(SensorInput)
        self.enc = ActuatorEncoder(sysid)
        core = self.parts.core
        src = CoreSnapshotSource(core, self.parts.commander, self.home)
        links = [Endpoint(f"gcs{i}", ("127.0.0.1", 0), r) for i, r in enumerate(remotes)]
        links += list(extra or [])
        self.services = MavlinkServices(
            self.parts.registry,
            self.parts.commander,
            src,
            links,
            sysid=sysid,
            param_file=param_file if param_file is not None else tmp / "params.yaml",
            mission_file=mission_file if mission_file is not None else tmp / "missions.json",
            thrust_max=self.parts.airframe.thrust_max,
            **services_kw,  # e.g. signing_file, signing_key
        )
        self.pace = pace  # simulated seconds per wall second (0 = as fast as possible)
        self.lock = threading.Lock()  # held while the loop runs one exchange
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None
        self.exchanges = 0

    @property
    def ports(self) -> list[int]:
        return [ln.local_port for ln in self.services.links]

    @property
    def t(self) -> float:
        return self.sim.t

    def start(self) -> Vehicle:
        self._thread = threading.Thread(target=self._run, name="vehicle", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        try:
            core = self.parts.core
            data = self.sim_core.measurement(force_state=True)
            w0 = time.monotonic()
            t0 = self.sim.t
            while not self._stop.is_set():
                with self.lock:
                    m = self.dec.decode(data)
                    w = time.perf_counter()
                    u = core.on_measurement(m, w)
                    ctl = self.enc.encode(m.time_usec, *u)
                    core.after_tick(time.perf_counter())
                    self.services.poll(time.monotonic())
                    data = self.sim_core.exchange(ctl)
                    self.exchanges += 1
                if self.pace > 0:
                    ahead = (self.sim.t - t0) / self.pace - (time.monotonic() - w0)
                    if ahead > 0:
                        time.sleep(ahead)
                elif self.exchanges % 50 == 0:
                    time.sleep(0)  # let the client thread run
        except BaseException as e:  # surfaced by stop()
            self.error = e
            raise

    def wait_sim(self, t: float, timeout: float = 60.0) -> None:
        end = time.monotonic() + timeout
        while self.sim.t < t:
            if time.monotonic() > end:
                raise TimeoutError(f"simulation did not reach t={t}")
            time.sleep(0.01)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)
        self.services.close()
        if self.error is not None:
            raise self.error


def connect(tmp: Path, n_clients: int = 1, mavlink1: bool = False, **kw):
    """Start a vehicle with one link per client; return (vehicle, clients)."""
    clients = [GcsClient(mavlink1=mavlink1) for _ in range(n_clients)]
    v = Vehicle(tmp, [c.addr for c in clients], **kw)
    for c, port in zip(clients, v.ports, strict=False):
        c.vehicle = ("127.0.0.1", port)
    v.start()
    return v, clients


def hover(v: Vehicle, ctl: GcsClient, alt: float = 2.0, timeout: float = 60.0) -> tuple[float, float, float]:
    """Arm, take off to `alt` and wait for a settled hover (the client's heartbeats keep the
    GCS-loss failsafe quiet); return the hover position (the simulator's, NWU)."""
    with v.lock:
        v.parts.registry.set("COM_DISARM_PRFLT", -1.0)
    ctl.heartbeat()
    assert ctl.recv("HEARTBEAT", 30) is not None
    t_end = time.monotonic() + timeout
    while True:
        assert time.monotonic() < t_end, "not armed"
        ctl.heartbeat()
        ack = ctl.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout=0.5)
        if ack is not None and ack.result == M.MAV_RESULT_ACCEPTED:
            break
    ack = ctl.command_long(M.MAV_CMD_NAV_TAKEOFF, *([math.nan] * 6), alt)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
    t_end = time.monotonic() + timeout
    t_min = v.sim.t + 6.0
    while not (v.sim.t > t_min and abs(v.sim.pos[2] - alt) < 0.05 and math.hypot(*v.sim.vel) < 0.05):
        assert time.monotonic() < t_end, f"no hover: pos {v.sim.pos}"
        ctl.heartbeat()
        ctl.collect("HEARTBEAT", 0.1)
    return v.sim.pos
