"""`coax-sim`: the simulator served over the simulator link (UDP, `simlink`).

Lockstep: the simulator publishes the measurement for time t and never steps past t until it
has HIL_ACTUATOR_CONTROLS for t; then it runs the physics steps up to the next exchange
(1 kHz physics, 500 Hz exchanges by default: two steps, commands held) and publishes again.

- Speed: 1 = real time (each exchange is released at its wall-clock time), N = N× real time,
  0 = as fast as the autopilot answers.
- Before an autopilot speaks, time does not advance: the vehicle rests where the scenario puts
  it (on the ground by default). The simulator serves the first autopilot that speaks and
  ignores every other source until that one is gone (silent for `--peer-timeout`, default 2 s;
  `vehicle_sim.peer_gate`); then the next one takes over, so a restarted autopilot (new port)
  continues the flight.
- If the autopilot goes silent, the simulator re-sends the pending measurement, holds time,
  logs once that it is holding and waits; when controls for the pending time arrive it resumes.

`SimLinkCore` (`vehicle_sim.link_core`, compiled in the compiled build) is the transport-free
part (also used by `sitl_tools.inprocess`); `SimServer` puts it on a UDP socket.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import select as _select
import signal
import socket
import struct
import sys
import time
from typing import Any

from simlink.build import BuildVersion
from simlink.codec import LinkError
from simlink.home import DEFAULT_HOME, format_home, parse_home
from simlink.ports import LOCALHOST, PortError, bind_error, endpoints
from simlink.realtime import pin_to_cpu, quiet_gc, set_realtime_priority, tight_timer_slack
from vehicle_sim.injection import DisturbanceInjector
from vehicle_sim.link_core import DEFAULT_EXCHANGE_HZ, SimLinkCore
from vehicle_sim.peer_gate import PeerGate, Verdict
from vehicle_sim.schema import ConfigError
from vehicle_sim.sensor_config import DEFAULT_SENSOR_PROFILE, SENSOR_PROFILES, resolve_sensors
from vehicle_sim.sim_config import load_sim_config
from vehicle_sim.simulator import Simulator

log = logging.getLogger("coax-sim")

__all__ = ["DEFAULT_EXCHANGE_HZ", "SimLinkCore", "SimServer", "build_parser", "main"]


class SimServer:
    """`SimLinkCore` on a UDP socket; see the module docstring for the protocol."""

    def __init__(self, core: SimLinkCore, port: int, host: str = LOCALHOST, speed: float = 1.0,
                 hold_after: float = 1.0, resend_s: float = 0.1, spin_s: float = 0.0003,
                 shared_core: bool = False, peer_timeout: float = 2.0,
                 autopilot_port: int | None = None, release_spin_s: float = 0.0) -> None:
        if not (math.isfinite(speed) and speed >= 0):
            raise ValueError(f"--speed must be ≥ 0 (0 = as fast as possible), got {speed!r}")
        # who is served; strangers are ignored (vehicle_sim.peer_gate); checks peer_timeout
        self.gate = PeerGate(peer_timeout, only=None if autopilot_port is None
                             else (LOCALHOST, autopilot_port))
        self.core = core
        self.injector = DisturbanceInjector(core.sim, core.sysid)  # vehicle_sim.injection
        self.speed = speed
        self.hold_after = hold_after
        self.resend_s = resend_s
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, port))
        except OSError as e:
            self.sock.close()
            raise bind_error("coax-sim: simulator link", host, port, e) from None
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.setblocking(False)  # waits are select() calls in serve()
        self.port = port
        # Busy-poll this long for the controls before blocking: the autopilot answers within
        # ~100 µs, and a blocked process pays a scheduler wake-up per exchange.
        self.spin_s = spin_s
        # Sharing one core with the autopilot (`--cpu`, simlink.realtime.pin_to_cpu): never
        # sleep, hand the core over with sched_yield while waiting (also for the paced release).
        self.shared_core = shared_core
        # Paced: busy-wait this long before each release time, after sleeping to it. Default
        # 0: sleep to the release itself (with a 1 µs timer slack, simlink.realtime), since a
        # busy-wait of 0.3 ms per 2 ms period was 15 % of a core per vehicle, and ten vehicles'
        # twenty processes spinning left the machine no core for the work (docs/benchmarks.md,
        # "Ten vehicles at real time").
        self.release_spin_s = release_spin_s
        if shared_core:
            self.spin_s = max(spin_s, resend_s)
        self.peer: tuple[str, int] | None = None
        self.holding = False
        self.stopping = False
        self.overruns = 0  # exchanges released later than their wall-clock time (paced runs)

    def stop(self, *_: Any) -> None:
        self.stopping = True

    def serve(self, duration: float | None = None) -> None:
        """Serve until `stop()` (or SIGTERM/SIGINT via main) or until sim time ≥ duration."""
        core = self.core
        sock = self.sock
        recvfrom = sock.recvfrom
        sendto = sock.sendto
        spin_s = self.spin_s
        mono = time.monotonic
        dontwait = socket.MSG_DONTWAIT

        resend_s = self.resend_s
        select = _select.select

        # unpaced: yield the core while spinning (throughput under load); paced on a core of
        # its own: do not (sched_yield can lose the core for a whole scheduler slice: jitter);
        # sharing the core with the autopilot: yield, the autopilot is who needs it
        sched_yield = getattr(os, "sched_yield", None) if self.speed == 0.0 or self.shared_core else None
        shared = self.shared_core
        # paced on cores of its own choosing (no --cpu), wait for the controls asleep, without
        # spinning: the kernel often puts the autopilot that computes them on this very vCPU,
        # where a spin held off the wake-up it waited for (many ticks 0.3 ms late, the spin's
        # length; docs/benchmarks.md). The wait is not critical: the next release is most of
        # a period away.
        reply_spin = spin_s if self.speed == 0.0 or shared else 0.0

        if reply_spin <= 0.0:
            # paced: one blocking recvfrom per exchange, bounded by the kernel's receive
            # timeout, instead of a select() and then a recvfrom (a system call costs 5–7 µs of
            # CPU here, bench/gcs_send.py: docs/benchmarks.md, "Ten vehicles at real time")
            sock.setblocking(True)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO,
                            struct.pack("ll", int(resend_s), int((resend_s - int(resend_s)) * 1e6)))

        def recv_spin() -> tuple[bytes, Any]:
            """Next datagram: busy-poll for reply_spin, then sleep in select() up to resend_s
            (paced: a blocking recvfrom, the socket's receive timeout resend_s)."""
            if reply_spin <= 0.0:
                try:
                    return recvfrom(65535)
                except BlockingIOError:
                    raise TimeoutError from None
            if reply_spin > 0.0:
                until = mono() + reply_spin
                while True:
                    try:
                        return recvfrom(65535, dontwait)
                    except BlockingIOError:
                        if mono() >= until:
                            break
                        if sched_yield is not None:
                            sched_yield()
            if not select([sock], [], [], resend_s)[0]:
                raise TimeoutError
            return recvfrom(65535, dontwait)

        decode = core.decoder.decode
        speed = self.speed
        release_spin = self.release_spin_s
        log.info("simulator link on udp %s:%d; waiting for the autopilot (t=%.3f s)",
                 *sock.getsockname(), core.t)
        last_heard = time.monotonic()
        anchor_wall = 0.0
        anchor_t = 0.0
        next_status = time.monotonic() + 10.0
        status_t = core.t
        pending = b""
        while not self.stopping:
            if duration is not None and core.t >= duration - 1e-9:
                log.info("reached t=%.3f s; stopping", core.t)
                break
            try:
                data, addr = recv_spin()
            except TimeoutError:
                self._on_silence(last_heard, pending)
                continue
            except (ConnectionRefusedError, BlockingIOError, InterruptedError):
                continue
            t_pending = core.t
            try:
                frame, hb = decode(data)
            except LinkError as e:
                log.warning("dropped a bad datagram from %s:%d (%s)", *addr, e)
                continue
            if addr != self.peer:
                if frame is None and not hb:
                    # not the autopilot: maybe a ground tool talking to the simulator component
                    for reply in self.injector.handle(data):
                        sendto(reply, addr)
                    continue
                if self.gate.admit(addr, mono()) is Verdict.STRANGER:
                    self._stranger(addr)
                    continue
                if self.peer is None:
                    log.info("autopilot connected from %s:%d at t=%.3f s", *addr, core.t)
                else:
                    log.warning("autopilot now at %s:%d (was %s:%d); continuing at t=%.3f s",
                                *addr, *self.peer, core.t)
                self.peer = addr
                self.holding = False
                last_heard = time.monotonic()
                anchor_wall, anchor_t = time.monotonic(), core.t
                if frame is None or not core.apply(frame):
                    pending = core.measurement(force_state=True)
                    sendto(pending, addr)
                    continue
            else:
                last_heard = time.monotonic()
                self.gate.heard(addr, last_heard)
                if frame is None or not core.apply(frame):
                    if hb and frame is None:  # re-announce of a waiting autopilot
                        sendto(core.measurement(force_state=True), addr)
                    continue
            if self.holding:
                log.info("autopilot answered again; resuming at t=%.3f s", t_pending)
                self.holding = False
                anchor_wall, anchor_t = time.monotonic(), core.t
            pending = core.measurement()
            if speed > 0.0:
                due = anchor_wall + (core.t - anchor_t) / speed
                now = mono()
                if due > now and shared:
                    while mono() < due:  # the autopilot may use the core meanwhile
                        sched_yield()  # type: ignore[misc]
                elif due > now:
                    # sleep to the release time (or to release_spin before it, then poll the
                    # clock); the timer slack set in main() keeps the sleep's overshoot to the
                    # wake-up itself
                    if due - now > release_spin:
                        time.sleep(due - now - release_spin)
                    while mono() < due:
                        pass
                elif now - due > 0.002:
                    self.overruns += 1
            sendto(pending, addr)
            now = time.monotonic()
            if now >= next_status:
                log.info("t=%.1f s, %.2f× real time", core.t, (core.t - status_t) / (now - next_status + 10.0))
                next_status = now + 10.0
                status_t = core.t

    def _stranger(self, addr: tuple[str, int]) -> None:
        """A source other than the served autopilot spoke the autopilot's side: ignored, said
        once per address and then as a count at most every 10 s (vehicle_sim.peer_gate)."""
        gate = self.gate
        if not gate.name_stranger(addr):
            self._stranger_summary()
        elif gate.only is not None:
            log.warning("ignoring %s:%d: serving only the autopilot at %s:%d (--autopilot-port)",
                        *addr, *gate.only)
        else:
            log.warning("ignoring %s:%d: serving the autopilot at %s:%d (another source is "
                        "served only after %.1f s of its silence)", *addr, *self.peer or ("?", 0),
                        gate.gone_after_s)

    def _stranger_summary(self) -> None:
        n = self.gate.summary_due(time.monotonic())
        if n:
            log.warning("ignored %d datagrams from other sources (%d in total)", n,
                        self.gate.ignored)

    def _on_silence(self, last_heard: float, pending: bytes) -> None:
        """No datagram for `resend_s`: re-send the pending exchange; say once that we hold."""
        self._stranger_summary()
        if self.peer is None:
            return
        silent = time.monotonic() - last_heard
        if silent >= self.hold_after and not self.holding:
            self.holding = True
            log.warning("no actuator controls from the autopilot for %.1f s: holding at t=%.3f s "
                        "and waiting for it", silent, self.core.t)
        try:
            self.sock.sendto(self.core.measurement(force_state=True), self.peer)
        except OSError:
            pass

    def close(self) -> None:
        self.sock.close()


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="coax-sim", description=__doc__.split("\n")[0])
    p.add_argument("--version", action=BuildVersion)  # which build: asked by coax-sitl --version
    p.add_argument("--instance", type=int, default=0, help="SITL instance N: port 4560+N, sysid N+1")
    p.add_argument("--port", type=int, default=None, help="UDP port (default 4560 + instance)")
    p.add_argument("--host", default=LOCALHOST, help="address to bind (default 127.0.0.1)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="1 = real time, N = N× real time, 0 = as fast as possible (default 1)")
    p.add_argument("--scenario", default=None, help="scenario YAML (vehicle_sim.sim_config keys)")
    p.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    p.add_argument("--sensors", default=None, choices=tuple(SENSOR_PROFILES),
                   help="simulated sensors: field (the realistic choice: every sensor as a flying "
                        "vehicle's, an M8-class GPS with correlated error and multipath), field_rtk "
                        "(the same with RTK float/fix and dropouts), rtk or standard (the datasheet "
                        "suite with that GPS receiver) or ideal (noise-free); default: the scenario's, "
                        f"{DEFAULT_SENSOR_PROFILE} without --scenario")
    p.add_argument("--home", default=format_home(DEFAULT_HOME), help="LAT,LON,ALT of the origin")
    p.add_argument("--rate", type=float, default=DEFAULT_EXCHANGE_HZ,
                   help="exchanges per simulated second (must divide the physics rate; default 500)")
    p.add_argument("--hold-after", type=float, default=1.0,
                   help="seconds of autopilot silence before the simulator says it holds")
    p.add_argument("--peer-timeout", type=float, default=2.0,
                   help="seconds of silence after which the served autopilot is gone and another "
                        "source may take over (default 2; docs/architecture.md)")
    p.add_argument("--autopilot-port", type=int, default=None,
                   help="serve only the autopilot at 127.0.0.1 on this UDP port, no other source "
                        "ever (coax-sitl passes it; coax-autopilot --sim-local-port); default: "
                        "the first that speaks")
    p.add_argument("--duration", type=float, default=None, help="stop at this simulated time [s]")
    p.add_argument("--rt-priority", type=int, default=0,
                   help="SCHED_FIFO priority 1..99 for paced runs (needs root/CAP_SYS_NICE; 0 = off)")
    p.add_argument("--cpu", type=int, default=None,
                   help="run on this CPU only, busy-waiting with sched_yield instead of sleeping "
                        "(give the autopilot the same --cpu: lowest jitter in real time)")
    p.add_argument("--spin", type=float, default=0.0003,
                   help="busy-poll for the controls this long [s] before sleeping, in unpaced "
                        "and --cpu runs (default 0.0003)")
    p.add_argument("--release-spin", type=float, default=0.0,
                   help="paced: wake this long [s] before each release and busy-wait to it "
                        "(default 0: sleep to the release, with a 1 µs timer slack)")
    p.add_argument("--log-level", default="INFO")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=args.log_level.upper(), stream=sys.stderr,
                        format="%(asctime)s coax-sim %(levelname)s %(message)s")
    try:
        pin_to_cpu(args.cpu, "coax-sim")
        ep = endpoints(args.instance)
        home = parse_home(args.home)
        sensors = resolve_sensors(args.scenario, args.sensors)
        sim = Simulator(load_sim_config(args.scenario, args.seed, sensors))
        log.info("simulated sensors: %s", sensors or f"the scenario's ({sim.cfg.sensor_suite.suite} "
                 f"suite, GPS {sim.cfg.sensor_suite.gps.profile})")
        core = SimLinkCore(sim, args.rate, ep.sysid, home[2], home)
        server = SimServer(core, args.port if args.port is not None else ep.sim_port, args.host,
                           args.speed, args.hold_after, spin_s=args.spin,
                           shared_core=args.cpu is not None, peer_timeout=args.peer_timeout,
                           autopilot_port=args.autopilot_port, release_spin_s=args.release_spin)
    except (ConfigError, ValueError, PortError, OSError) as e:
        msg = str(e)
        print(msg if msg.startswith("coax-sim") else f"coax-sim: error: {msg}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, server.stop)
    signal.signal(signal.SIGINT, server.stop)
    set_realtime_priority(args.rt_priority, "coax-sim")
    if args.speed > 0 and args.cpu is None:
        tight_timer_slack("coax-sim")
    try:
        with quiet_gc():
            server.serve(args.duration)
    finally:
        server.close()
    log.info("stopped at t=%.3f s after %d exchanges", core.t, core.exchanges)
    return 0


if __name__ == "__main__":
    sys.exit(main())
