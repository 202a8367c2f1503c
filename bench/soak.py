"""Soak: simulated missions in a loop, as fast as possible, to find slow leaks and drift.

One process holds the real simulator core, the autopilot core (commander, ftdo controller,
parameter registry) and the MAVLink services with their UDP links; a ground station on a real
UDP socket (pymavlink framing) runs in the same loop, clocked by simulated time: heartbeat every
simulated second, upload a 6-item mission (protocol with retries), arm, start it, wait for the
landing and the disarm, again. Nothing is paced: the loop runs as fast as the CPU allows.

Measured per window of --window-min simulated minutes: RSS [MiB] and open file descriptors at
the window's end, missions completed, and per-tick wall times (control: measurement → controls;
gcs: MavlinkServices.poll) as median / p99 / max from a fixed log-scale histogram (so the
measurement itself does not grow memory). Printed: every window, then first vs last window and
their ratios measured in the same run.

    python bench/soak.py                 # one simulated hour (several minutes of wall time)
    python bench/soak.py --sim-hours 0.1 --window-min 1
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import socket
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink.dialects.v20 import development as mavlink

from autopilot.app import DEFAULT_HOME, build_autopilot
from autopilot.geo import GeoOrigin
from autopilot.mavlink import Endpoint, MavlinkServices
from autopilot.mavlink.adapter import CoreSnapshotSource
from autopilot.sensors import SensorInput
from simlink.actuation import ActuatorEncoder
from simlink.measurement import MeasurementDecoder
from simlink.realtime import quiet_gc
from vehicle_sim.server import SimLinkCore
from vehicle_sim.sim_config import load_config
from vehicle_sim.simulator import Simulator

M = mavlink
REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
#: histogram: 200 log-spaced bins from 1 µs to 1 s
H_LO, H_BINS, H_DECADES = 1e-6, 200, 6.0


@dataclass
class Hist:
    bins: list[int] = field(default_factory=lambda: [0] * (H_BINS + 1))
    n: int = 0
    max: float = 0.0

    def add(self, x: float) -> None:
        self.n += 1
        if x > self.max:
            self.max = x
        i = int(math.log10(max(x, H_LO) / H_LO) * H_BINS / H_DECADES)
        self.bins[min(max(i, 0), H_BINS)] += 1

    def q(self, p: float) -> float:
        if not self.n:
            return math.nan
        k = p * self.n
        acc = 0
        for i, c in enumerate(self.bins):
            acc += c
            if acc >= k:
                return H_LO * 10 ** ((i + 0.5) * H_DECADES / H_BINS)
        return self.max


@dataclass
class Window:
    t0: float
    control: Hist = field(default_factory=Hist)
    gcs: Hist = field(default_factory=Hist)
    missions: int = 0
    rss_mib: float = math.nan
    fds: int = 0
    wall: float = 0.0


def rss_mib() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


class Ground:
    """The ground station's state machine (non-blocking socket, simulated-time clock)."""

    def __init__(self, port: int, origin: GeoOrigin) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.addr = self.sock.getsockname()
        self.to = ("127.0.0.1", port)
        self.mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
        self.parser = M.MAVLink(None)
        self.parser.robust_parsing = True
        self.items = self._plan(origin)
        self.state = "upload"
        self.next_hb = 0.0
        self.deadline = 0.0
        self.started_at = 0.0
        self.armed = False
        self.done = 0
        self.failures = 0

    @staticmethod
    def _plan(origin: GeoOrigin) -> list:
        pts = [(0, 0, 2.0, M.MAV_CMD_NAV_TAKEOFF), (3, 0, 2.0, 16), (3, 3, 2.5, 16),
               (0, 3, 2.0, 16), (0, 0, 2.0, 16), (0, 0, 0.0, M.MAV_CMD_NAV_LAND)]
        out = []
        for seq, (n, e, alt, cmd) in enumerate(pts):
            lat, lon, _ = origin.to_global(n, -e, 0.0)
            out.append(M.MAVLink_mission_item_int_message(
                1, 1, seq, REL, cmd, 0, 1, 0, 0.4, 0, math.nan, int(round(lat * 1e7)),
                int(round(lon * 1e7)), alt, 0))
        return out

    def send(self, msg) -> None:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        try:
            self.sock.sendto(buf, self.to)
        except BlockingIOError:
            pass

    def _rx(self) -> list:
        out = []
        while True:
            try:
                data = self.sock.recv(65535)
            except BlockingIOError:
                return out
            out.extend(m for m in (self.parser.parse_buffer(data) or [])
                       if m.get_type() != "BAD_DATA")

    def step(self, t: float) -> None:
        if t >= self.next_hb:
            self.next_hb = t + 1.0
            self.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, 8, 0, 0, 4, 3))
        for m in self._rx():
            ty = m.get_type()
            if ty == "HEARTBEAT" and m.get_srcComponent() == 1:
                self.armed = bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
            if self.state == "upload" and ty in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
                self.send(self.items[m.seq])
                self.deadline = t + 10
            elif self.state == "upload" and ty == "MISSION_ACK":
                self.state = "arm" if m.type == M.MAV_MISSION_ACCEPTED else "upload"
                self.deadline = 0.0
            elif self.state == "arm" and ty == "COMMAND_ACK" and m.command == 400:
                self.state = "start" if m.result == 0 else "arm"
                self.deadline = 0.0
            elif self.state == "start" and ty == "COMMAND_ACK" and m.command == 176:
                self.state = "flying" if m.result == 0 else "start"
                self.started_at = t
                self.deadline = t + 600 if m.result == 0 else 0.0
        if self.state == "flying":
            if not self.armed and t - self.started_at > 10.0:  # landed and disarmed
                self.done += 1
                self.state = "upload"
                self.deadline = 0.0
            elif t > self.deadline:
                self.failures += 1
                self.state = "upload"
                self.deadline = 0.0
        elif t > self.deadline:  # (re)send the state's request
            self.deadline = t + 2.0
            if self.state == "upload":
                self.send(M.MAVLink_mission_count_message(1, 1, len(self.items), 0))
            elif self.state == "arm":
                self.send(M.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
            elif self.state == "start":
                self.send(M.MAVLink_command_long_message(1, 1, 176, 0, 1, 4, 4, 0, 0, 0, 0))


def run(sim_s: float, window_s: float, state_dir: Path) -> list[Window]:
    parts = build_autopilot(home=DEFAULT_HOME)
    parts.registry.set("COM_DISARM_PRFLT", -1.0)
    # a 100 Ah battery (the schema's largest): a battery swap between flights, in effect, so the
    # battery failsafe does not end the soak after 25 min (2.2 Ah default)
    sim = Simulator(load_config({"battery": {"capacity_mah": 100000.0}}))
    sim_core = SimLinkCore(sim, 500.0, 1, DEFAULT_HOME[2])
    dec, enc = MeasurementDecoder(SensorInput), ActuatorEncoder(1)
    src = CoreSnapshotSource(parts.core, parts.commander, DEFAULT_HOME)
    services = MavlinkServices(
        parts.registry, parts.commander, src, [Endpoint("gcs", ("127.0.0.1", 0), None)],
        param_file=state_dir / "params.yaml", mission_file=state_dir / "missions.json",
        signing_file=state_dir / "signing.json", thrust_max=parts.airframe.thrust_max)
    ground = Ground(services.links[0].local_port, GeoOrigin(*DEFAULT_HOME))
    core = parts.core
    perf = time.perf_counter
    windows = [Window(0.0)]
    data = sim_core.measurement(force_state=True)
    w_start = w_win = perf()
    next_report = window_s
    with quiet_gc():
        while sim.t < sim_s:
            w = windows[-1]
            m = dec.decode(data)
            t0 = perf()
            u = core.on_measurement(m, t0)
            ctl = enc.encode(m.time_usec, *u)
            core.after_tick(perf())
            t1 = perf()
            services.poll(t1 - w_start)  # the services' clock: wall time since start
            t2 = perf()
            w.control.add(t1 - t0)
            w.gcs.add(t2 - t1)
            ground.step(sim.t)
            data = sim_core.exchange(ctl)
            if sim.t >= next_report:
                gc.collect()
                w.rss_mib, w.fds, w.missions = rss_mib(), open_fds(), ground.done
                w.wall = perf() - w_win
                w_win = perf()
                ground.done = 0
                report(len(windows), w, window_s)
                windows.append(Window(sim.t))
                next_report += window_s
    services.close()
    if math.isnan(windows[-1].rss_mib):  # a last, partial window is not comparable
        windows.pop()
    print(f"ground-station failures: {ground.failures}")
    return windows


def _us(x: float) -> str:
    return f"{x * 1e6:7.1f}"


def report(i: int, w: Window, window_s: float) -> None:
    print(f"window {i:2d} (t={w.t0 / 60:5.1f}–{(w.t0 + window_s) / 60:5.1f} min, "
          f"{w.wall:6.1f} s wall): RSS {w.rss_mib:6.1f} MiB, fds {w.fds:3d}, missions "
          f"{w.missions:3d}, control µs p50/p99/max {_us(w.control.q(0.5))}/"
          f"{_us(w.control.q(0.99))}/{_us(w.control.max)}, gcs µs p50/p99/max "
          f"{_us(w.gcs.q(0.5))}/{_us(w.gcs.q(0.99))}/{_us(w.gcs.max)}", flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sim-hours", type=float, default=1.0, help="simulated hours (default 1)")
    ap.add_argument("--window-min", type=float, default=10.0,
                    help="simulated minutes per window (default 10)")
    a = ap.parse_args(argv)
    if not (a.sim_hours > 0 and a.window_min > 0):
        print("soak: --sim-hours and --window-min must be > 0", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as d:
        wall0 = time.perf_counter()
        ws = run(a.sim_hours * 3600, a.window_min * 60, Path(d))
        wall = time.perf_counter() - wall0
    print(f"{a.sim_hours * 60:.0f} simulated min in {wall:.0f} s wall "
          f"({a.sim_hours * 3600 / wall:.1f}× real time), {sum(w.missions for w in ws)} missions")
    if len(ws) < 2:
        print("fewer than two full windows: nothing to compare")
        return 0
    f, last = ws[0], ws[-1]
    print(f"first vs last window: RSS {f.rss_mib:.1f} → {last.rss_mib:.1f} MiB "
          f"(+{last.rss_mib - f.rss_mib:.1f}), fds {f.fds} → {last.fds}, missions "
          f"{f.missions} → {last.missions}")
    for name in ("control", "gcs"):
        a_, b_ = getattr(f, name), getattr(last, name)
        print(f"  {name:7s} p50 {_us(a_.q(0.5))} → {_us(b_.q(0.5))} µs (×{b_.q(0.5) / a_.q(0.5):.2f}), "
              f"p99 {_us(a_.q(0.99))} → {_us(b_.q(0.99))} µs (×{b_.q(0.99) / a_.q(0.99):.2f}), "
              f"max {_us(a_.max)} → {_us(b_.max)} µs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
