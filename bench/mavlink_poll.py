"""Cost of the MAVLink services per control tick: what `MavlinkServices.poll` adds to
each 2 ms tick of the 500 Hz loop.

Setup: the real autopilot parts (commander, ftdo controller, registry) and the snapshot adapter,
the GCS and API links on 127.0.0.1 with a ground station listening on each, default stream
rates. The vehicle state is a snapshot of a hovering vehicle (updated each tick), and polls are
clocked on a simulated wall clock at 500 Hz, so every stream fires at its real rate.

Cases (µs per poll: mean, median, p99, max; medians over the runs; and the mean's share of
the 2 ms tick):
  idle      no ground-station traffic (the normal case: telemetry only);
  params    a PARAM_REQUEST_LIST being streamed, bounded per poll;
  flood     2000 PINGs waiting in the socket (a flood): the poll is bounded by max_rx.
  big       a 65 KB datagram of 2 096 PARAM_REQUEST_READ frames 40 times a second: dropped
            unparsed (over links.RX_DATAGRAM_CAP);
  packed    a 2 KB datagram of 70 such frames 250 times a second from one peer: parsed at most
            RX_FRAME_BUDGET frames a poll, the peer's frames rate-limited;
  intervals SET_MESSAGE_INTERVAL 2 000 µs for every stream on both links: at most TX_BUDGET
            stream messages per link per poll.

    python bench/mavlink_poll.py [--seconds 10] [--runs 5] [--cases idle,big,...] [--clock cpu]
"""

from __future__ import annotations

import argparse
import socket
import statistics
import time

from pymavlink.dialects.v20 import development as mavlink

from autopilot.app import DEFAULT_HOME, build_autopilot
from autopilot.control.types import ActuatorCommand
from autopilot.mavlink import Endpoint, MavlinkServices, VehicleSnapshot
from autopilot.mavlink.wiring import thrust_max

TICK_S = 0.002


class Ground:
    """A listening ground station that drains what it is sent (so buffers never fill)."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.addr = self.sock.getsockname()
        self.mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self.received = 0

    def drain(self) -> None:
        while True:
            try:
                self.sock.recv(65535)
            except BlockingIOError:
                return
            self.received += 1

    def send(self, msg, port: int, n: int = 1) -> None:
        buf = msg.pack(self.mav)
        for _ in range(n):
            try:
                self.sock.sendto(buf, ("127.0.0.1", port))
            except BlockingIOError:
                break


def build():
    parts = build_autopilot(home=DEFAULT_HOME)
    g1, g2 = Ground(), Ground()
    snap = VehicleSnapshot(valid=True, armed=True, origin=DEFAULT_HOME,
                           internals=parts.controller.internals,
                           actuators=ActuatorCommand(230.0, 232.0, 0.01, -0.01),
                           battery_voltage=11.8, battery_current=6.0, battery_consumed_mah=120.0,
                           battery_remaining=0.9)
    clock = [0.0]
    svc = MavlinkServices(parts.registry, parts.commander, lambda: snap,
                          [Endpoint("GCS", ("127.0.0.1", 0), g1.addr), Endpoint("API", ("127.0.0.1", 0), g2.addr)],
                          thrust_max=thrust_max(parts.airframe), clock=lambda: clock[0])
    return svc, snap, clock, (g1, g2)


def _reads(n: int, g: Ground) -> bytes:
    return b"".join(mavlink.MAVLink_param_request_read_message(1, 1, f"NOPE_{i}".encode(), -1)
                    .pack(g.mav) for i in range(n))


def run_case(case: str, seconds: float, perf=time.perf_counter) -> float:
    svc, snap, clock, (g1, g2) = build()
    port = svc.links[0].local_port
    big, packed = _reads(2096, g1), _reads(70, g1)
    if case == "intervals":
        for ln, g in zip(svc.links, (g1, g2), strict=True):
            for mid in list(svc.telemetry._default):
                g.send(mavlink.MAVLink_command_long_message(
                    1, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, mid, 2000, 0, 0, 0, 0, 0),
                    ln.local_port)
        svc.poll()
    n = int(seconds / TICK_S)
    times = []
    for k in range(n):
        if case == "params" and k % 250 == 0:
            g1.send(mavlink.MAVLink_param_request_list_message(1, 1), port)
        if case == "flood" and k % 100 == 0:
            g1.send(mavlink.MAVLink_ping_message(1, 1, 0, 0), port, 200)
        if case == "big" and k % 12 == 0:
            g1.sock.sendto(big, ("127.0.0.1", port))
        if case == "packed" and k % 2 == 0:
            g1.sock.sendto(packed, ("127.0.0.1", port))
        clock[0] += TICK_S
        snap.t = clock[0]
        snap.pos = (0.001 * k % 1.0, 0.0, 2.0)
        t0 = perf()
        svc.poll()
        times.append(perf() - t0)
        if k % 10 == 0:
            g1.drain()
            g2.drain()
    svc.close()
    times.sort()
    return (statistics.mean(times) * 1e6, times[len(times) // 2] * 1e6,
            times[int(0.99 * len(times))] * 1e6, times[-1] * 1e6)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--cases", default="idle,params,flood,big,packed,intervals",
                    help="comma-separated (idle first: the others are given as × idle)")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                    help="time a poll by the wall clock (default) or by this thread's CPU time "
                         "(on a shared, loaded machine: the time other processes run is not "
                         "counted)")
    a = ap.parse_args()
    perf = time.perf_counter if a.clock == "wall" else time.thread_time
    print(f"MavlinkServices.poll at 500 Hz, {a.seconds:g} s × {a.runs} runs "
          f"(µs per poll, {a.clock} clock)")
    print(f"{'case':8s} {'mean':>8s} {'median':>8s} {'p99':>8s} {'max':>8s} {'mean/tick':>10s}")
    base = None
    for case in a.cases.split(","):
        runs = [run_case(case, a.seconds, perf) for _ in range(a.runs)]
        mean = statistics.median(r[0] for r in runs)
        med = statistics.median(r[1] for r in runs)
        p99 = statistics.median(r[2] for r in runs)
        mx = statistics.median(r[3] for r in runs)
        base = base or mean
        print(f"{case:8s} {mean:8.1f} {med:8.1f} {p99:8.1f} {mx:8.1f} {mean / (TICK_S * 1e6):9.1%}"
              + ("" if case == "idle" else f"   ({mean / base:.2f}× idle)"))


if __name__ == "__main__":
    main()
