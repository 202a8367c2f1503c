"""The autopilot's end of the simulator link over UDP (protocol: the `simlink` package).

The autopilot announces itself with a HEARTBEAT to the simulator's port (every `announce_s`
while nothing arrives, so a simulator started later, or one that lost us, finds us), then
answers every exchange (HIL_SENSOR [+ ODOMETRY]) with HIL_ACTUATOR_CONTROLS for the same time.
"""

from __future__ import annotations

import logging
import os
import select
import socket
import struct
import time

from autopilot.sensors import SensorInput
from simlink.actuation import ActuatorEncoder
from simlink.codec import LinkError
from simlink.measurement import MeasurementDecoder
from simlink.ports import LOCALHOST, bind_error

log = logging.getLogger(__name__)

_DONTWAIT = socket.MSG_DONTWAIT
sched_yield = getattr(os, "sched_yield", lambda: None)


class SimLinkClient:
    """UDP socket to the simulator, decoding measurements and encoding actuator controls."""

    def __init__(self, sim_port: int, sysid: int = 1, sim_host: str = LOCALHOST,
                 announce_s: float = 0.25, spin_s: float = 0.0, spin_yield: bool = True,
                 local_port: int = 0) -> None:
        self.sim_addr = (sim_host, sim_port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        host = LOCALHOST if sim_host == LOCALHOST else "0.0.0.0"
        try:  # local_port: the port a simulator told `--autopilot-port` serves (0 = any)
            self.sock.bind((host, local_port))
        except OSError as e:
            self.sock.close()
            raise bind_error("simulator link (--sim-local-port)", host, local_port, e) from None
        self.sock.connect(self.sim_addr)  # only the simulator's datagrams reach us
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.decoder = MeasurementDecoder(SensorInput)
        self.encoder = ActuatorEncoder(sysid)
        self.announce_s = announce_s
        # Busy-poll this long before sleeping in select(): in an unpaced lockstep run the reply
        # comes within ~100 µs, and a sleeping process pays a scheduler wake-up per exchange.
        self.spin_s = spin_s
        # Unpaced runs yield the core while spinning (a peer, or another process, may need it:
        # throughput); paced runs do not (sched_yield can lose the core for a whole slice: jitter).
        self.spin_yield = spin_yield
        self._last_announce = -1e18
        self.bad_datagrams = 0
        # No poll at all (paced on cores of its own): one blocking recv per exchange, bounded
        # by the kernel's receive timeout (the announce period), instead of a select() and then
        # a recv: a system call costs 5–7 µs of CPU on this virtual machine (bench/gcs_send.py),
        # and an exchange made seven of them (docs/benchmarks.md, "Ten vehicles at real time")
        self._blocking = spin_s <= 0.0
        if self._blocking:
            whole = int(announce_s)
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO,
                                 struct.pack("ll", whole, int((announce_s - whole) * 1e6)))
        self._recv = self.sock.recv
        self._send = self.sock.send

    def announce(self, armed: bool = False) -> None:
        try:
            self._send(self.encoder.heartbeat(armed))
        except ConnectionRefusedError:  # simulator not (yet) listening
            pass
        self._last_announce = time.monotonic()

    def receive(self, timeout: float, expect_at: float | None = None) -> SensorInput | None:
        """The next exchange's measurement, or None after `timeout` s (announcing meanwhile).

        `expect_at` (time.monotonic) is when a paced simulator will release it: sleep until
        `spin_s` before, then busy-poll, so the tick starts without a scheduler wake-up delay.
        """
        if self._blocking:
            return self._receive_blocking(timeout)
        sock = self.sock
        recv = self._recv
        now = time.monotonic
        t = now()
        deadline = t + timeout
        spin = self.spin_s
        yield_ = self.spin_yield
        if expect_at is not None and spin > 0.0 and expect_at - spin > t:
            select.select([sock], [], [], min(expect_at - spin - t, timeout))  # early if data
            spin_until = now() + 2.0 * spin
        elif expect_at is not None and spin <= 0.0 and expect_at > t:
            # paced, no poll: asleep until the datagram comes (or the next announce is due),
            # so the recv below finds it instead of failing once per exchange first
            select.select([sock], [], [], max(0.0, min(deadline, self._last_announce + self.announce_s) - t))
            spin_until = t
        else:
            spin_until = t + spin
        data: bytes | None
        while True:
            try:
                data = recv(65535, _DONTWAIT)
            except BlockingIOError:
                data = None
                if now() < spin_until:
                    if yield_:
                        sched_yield()
                    continue
            except ConnectionRefusedError:  # ICMP: the simulator's port is closed right now
                data = None
            if data is not None:
                m = self._decode(data)
                if m is not None:
                    return m
                continue
            t = now()
            # before the deadline's return: a `--cpu` client spins through its whole timeout,
            # and one whose first announce found no simulator yet must still be found by it
            if t - self._last_announce >= self.announce_s:
                self.announce()
            if t >= deadline:
                return None
            wait = min(deadline, self._last_announce + self.announce_s) - t
            select.select([sock], [], [], max(wait, 0.0))

    def _decode(self, data: bytes) -> SensorInput | None:
        """A datagram's measurement, or None: not one (a reply), or a bad datagram (counted)."""
        try:
            return self.decoder.decode(data)
        except LinkError as e:
            self.bad_datagrams += 1
            log.warning("simulator link: dropped a bad datagram (%s)", e)
            return None

    def _receive_blocking(self, timeout: float) -> SensorInput | None:
        """`receive` without a poll: blocking recvs of at most `announce_s` each (announcing
        after each that timed out), until a measurement or `timeout` (rounded up to the next
        announce period)."""
        recv = self._recv
        now = time.monotonic
        deadline = now() + timeout
        data: bytes | None
        while True:
            try:
                data = recv(65535)
            except (BlockingIOError, ConnectionRefusedError):  # the receive timeout, or ICMP
                data = None
            if data is not None:
                m = self._decode(data)
                if m is not None:
                    return m
                continue
            t = now()
            if t - self._last_announce >= self.announce_s:
                self.announce()
            if t >= deadline:
                return None

    def send_controls(self, time_usec: int, u0: float, u1: float, u2: float, u3: float,
                      armed: bool) -> None:
        try:
            self._send(self.encoder.encode(time_usec, u0, u1, u2, u3, armed))
        except ConnectionRefusedError:
            pass

    def close(self) -> None:
        self.sock.close()
