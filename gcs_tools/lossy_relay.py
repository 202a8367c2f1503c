"""A seeded UDP relay that drops, duplicates, reorders and delays datagrams in each direction.

Why: a radio link loses and reorders packets; the MAVLink protocols (parameters, missions,
commands) must survive that, and a test must be able to show it over real sockets. The relay
sits between a ground station and the vehicle:

    ground station ──► relay listen port ──► (per-client socket) ──► target (the vehicle)
    ground station ◄── relay listen port ◄── (per-client socket) ◄── target

Each client address seen on the listen port gets its own upstream socket (as a NAT would), so
the vehicle still tells several ground stations apart. The number of clients is bounded.

Impairments are per direction ("up" = client → target, "down" = target → client), each from
its own ``random.Random`` seeded with (seed, direction), so one seed gives one decision
sequence per direction:

- loss: the datagram is dropped with probability ``loss``;
- duplicate: a second copy is sent ``dup_delay_s`` later with probability ``dup``;
- reorder: the datagram is held back ``reorder_delay_s`` extra with probability ``reorder``,
  so the ones after it overtake it;
- delay: every datagram waits ``delay_s`` plus a uniform jitter in [0, ``jitter_s``].

Usable from tests (``LossyRelay(...).start()`` in a thread) and from the command line:

    python -m gcs_tools.lossy_relay --listen 127.0.0.1:14551 --target 127.0.0.1:18570 \
        --loss 0.2 --dup 0.02 --reorder 0.05 --delay-ms 5 --jitter-ms 10 --seed 1
"""

from __future__ import annotations

import argparse
import heapq
import logging
import math
import random
import selectors
import socket
import sys
import threading
import time
from dataclasses import dataclass, field

log = logging.getLogger(__name__)

Addr = tuple[str, int]

#: Largest datagram relayed.
MAX_DATAGRAM = 65535
#: Upstream sockets (client addresses) kept at most; the longest-silent one is replaced.
MAX_CLIENTS = 16


class RelayError(ValueError):
    """A bad relay option (names the option and the allowed range)."""


@dataclass(frozen=True, slots=True)
class Impairment:
    """What one direction does to datagrams (probabilities in [0, 1], times in seconds)."""

    loss: float = 0.0
    dup: float = 0.0
    reorder: float = 0.0
    delay_s: float = 0.0
    jitter_s: float = 0.0
    reorder_delay_s: float = 0.03
    dup_delay_s: float = 0.002

    def __post_init__(self) -> None:
        for name in ("loss", "dup", "reorder"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and 0.0 <= v <= 1.0):
                raise RelayError(f"impairment {name}={v!r}: allowed range 0..1")
        for name in ("delay_s", "jitter_s", "reorder_delay_s", "dup_delay_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and 0.0 <= v <= 10.0):
                raise RelayError(f"impairment {name}={v!r}: allowed range 0..10 s")


@dataclass(slots=True)
class DirectionStats:
    received: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    sent: int = 0
    send_errors: int = 0


@dataclass(slots=True)
class _Direction:
    imp: Impairment
    rng: random.Random
    stats: DirectionStats = field(default_factory=DirectionStats)

    def schedule(self, now: float) -> list[float]:
        """Send times for one received datagram (empty = dropped). Always draws the same
        number of random numbers per datagram, so decisions do not shift with the outcome."""
        r = self.rng
        u_loss, u_dup, u_re, u_jit = r.random(), r.random(), r.random(), r.random()
        self.stats.received += 1
        if u_loss < self.imp.loss:
            self.stats.dropped += 1
            return []
        t = now + self.imp.delay_s + u_jit * self.imp.jitter_s
        if u_re < self.imp.reorder:
            self.stats.reordered += 1
            t += self.imp.reorder_delay_s
        times = [t]
        if u_dup < self.imp.dup:
            self.stats.duplicated += 1
            times.append(t + self.imp.dup_delay_s)
        return times


@dataclass(slots=True)
class _Client:
    addr: Addr
    sock: socket.socket
    last: float


class LossyRelay:
    """The relay (see module doc). ``start()`` runs it in a daemon thread; ``close()`` stops it."""

    def __init__(self, target: Addr, up: Impairment, down: Impairment | None = None, *,
                 listen: Addr = ("127.0.0.1", 0), seed: int = 0,
                 max_clients: int = MAX_CLIENTS) -> None:
        self.target = (target[0], int(target[1]))
        self.up = _Direction(up, random.Random(f"{seed}:up"))
        self.down = _Direction(down if down is not None else up, random.Random(f"{seed}:down"))
        self.max_clients = max_clients
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(listen)
        except OSError as e:
            self.sock.close()
            raise RelayError(f"--listen {listen[0]}:{listen[1]}: cannot bind: {e.strerror}") from None
        self.sock.setblocking(False)
        self._sel = selectors.DefaultSelector()
        self._sel.register(self.sock, selectors.EVENT_READ, None)
        self._clients: dict[Addr, _Client] = {}
        self._queue: list[tuple[float, int, socket.socket, bytes, Addr, _Direction]] = []
        self._n = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None

    @property
    def address(self) -> Addr:
        """Where ground stations send (the listen socket's address)."""
        host, port = self.sock.getsockname()[:2]
        return (host, port)

    @property
    def stats(self) -> dict[str, DirectionStats]:
        return {"up": self.up.stats, "down": self.down.stats}

    # ------------------------------------------------------------------ running
    def start(self) -> LossyRelay:
        self._thread = threading.Thread(target=self._run_safe, name="lossy-relay", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        for c in self._clients.values():
            c.sock.close()
        self._clients.clear()
        self._sel.close()
        self.sock.close()

    def __enter__(self) -> LossyRelay:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _run_safe(self) -> None:
        try:
            self.run()
        except BaseException as e:  # surfaced to the owner through .error
            self.error = e
            log.exception("relay stopped")

    def run(self) -> None:
        """The relay loop (blocking) until close()."""
        while not self._stop.is_set():
            now = time.monotonic()
            self._flush(now)
            wait = 0.05
            if self._queue:
                wait = min(wait, max(0.0, self._queue[0][0] - now))
            for key, _ in self._sel.select(wait):
                client = key.data
                self._drain(key.fileobj, client)

    def _drain(self, sock: socket.socket, client: _Client | None) -> None:
        for _ in range(256):  # bounded: the other sockets get their turn
            try:
                data, addr = sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # ICMP port unreachable from a gone peer: not our problem
                continue
            now = time.monotonic()
            if client is None:  # from a ground station: forward up from its own socket
                c = self._client((addr[0], addr[1]), now)
                if c is None:
                    continue
                c.last = now
                self._push(self.up, now, c.sock, data, self.target)
            else:  # from the target: forward down to that client
                client.last = now
                self._push(self.down, now, self.sock, data, client.addr)

    def _client(self, addr: Addr, now: float) -> _Client | None:
        c = self._clients.get(addr)
        if c is not None:
            return c
        if len(self._clients) >= self.max_clients:
            oldest = min(self._clients.values(), key=lambda x: x.last)
            self._sel.unregister(oldest.sock)
            oldest.sock.close()
            del self._clients[oldest.addr]
            log.info("relay: client table full, dropped %s:%d", *oldest.addr)
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind((self.address[0], 0))
        s.setblocking(False)
        c = _Client(addr, s, now)
        self._clients[addr] = c
        self._sel.register(s, selectors.EVENT_READ, c)
        log.info("relay: client %s:%d via local port %d", addr[0], addr[1], s.getsockname()[1])
        return c

    def _push(self, d: _Direction, now: float, sock: socket.socket, data: bytes, to: Addr) -> None:
        for t in d.schedule(now):
            self._n += 1
            heapq.heappush(self._queue, (t, self._n, sock, data, to, d))

    def _flush(self, now: float) -> None:
        q = self._queue
        while q and q[0][0] <= now:
            _, _, sock, data, to, d = heapq.heappop(q)
            try:
                sock.sendto(data, to)
                d.stats.sent += 1
            except OSError:
                d.stats.send_errors += 1


# ---------------------------------------------------------------------- command line
def _addr(text: str, opt: str) -> Addr:
    host, _, port_s = text.rpartition(":")
    try:
        port = int(port_s)
    except ValueError:
        port = -1
    if not host or not 0 <= port <= 65535:
        raise RelayError(f"{opt} {text!r}: expected HOST:PORT with PORT in 0..65535")
    return (host, port)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The relay's options (shared by ``python -m gcs_tools.lossy_relay`` and ``coax-gcs relay``)."""
    p.add_argument("--listen", default="127.0.0.1:14551",
                   help="where ground stations send (default 127.0.0.1:14551)")
    p.add_argument("--target", default=None,
                   help="the vehicle's MAVLink port (default 127.0.0.1:18570 + instance, the GCS "
                        "link of SITL instance N; coax-gcs relay --instance N)")
    p.add_argument("--loss", type=float, default=0.2, help="drop probability, both ways (0..1)")
    p.add_argument("--dup", type=float, default=0.0, help="duplicate probability (0..1)")
    p.add_argument("--reorder", type=float, default=0.0, help="reorder probability (0..1)")
    p.add_argument("--delay-ms", type=float, default=0.0, help="fixed delay [ms]")
    p.add_argument("--jitter-ms", type=float, default=0.0, help="uniform extra delay [ms]")
    p.add_argument("--up-loss", type=float, default=None, help="loss ground → vehicle (overrides --loss)")
    p.add_argument("--down-loss", type=float, default=None, help="loss vehicle → ground (overrides --loss)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--stats-every", type=float, default=10.0,
                   help="print counters every N s (0 = only at exit)")


def relay_from_args(a: argparse.Namespace) -> LossyRelay:
    def imp(loss: float | None) -> Impairment:
        return Impairment(loss=a.loss if loss is None else loss, dup=a.dup, reorder=a.reorder,
                          delay_s=a.delay_ms * 1e-3, jitter_s=a.jitter_ms * 1e-3)

    target = a.target
    if target is None:  # the GCS link's bound port of --instance N (coax-gcs relay has it)
        from simlink.ports import LOCALHOST, endpoints

        try:
            target = f"{LOCALHOST}:{endpoints(getattr(a, 'instance', 0)).gcs_local}"
        except ValueError as e:
            raise RelayError(str(e)) from None
    return LossyRelay(_addr(target, "--target"), imp(a.up_loss), imp(a.down_loss),
                      listen=_addr(a.listen, "--listen"), seed=a.seed)


def _stats_line(r: LossyRelay) -> str:
    parts = []
    for name, s in r.stats.items():
        parts.append(f"{name}: {s.received} in, {s.dropped} dropped, {s.duplicated} dup, "
                     f"{s.reordered} reordered, {s.sent} out")
    return "; ".join(parts)


def run(a: argparse.Namespace) -> int:
    """Run the relay in the foreground until Ctrl-C."""
    try:
        r = relay_from_args(a)
    except RelayError as e:
        print(f"lossy_relay: error: {e}", file=sys.stderr)
        return 2
    h, p = r.address
    try:  # announced inside the try: a Ctrl-C right after the line still prints the counters
        r.start()
        print(f"relay {h}:{p} <-> {r.target[0]}:{r.target[1]} (seed {a.seed}); Ctrl-C stops",
              flush=True)
        while r._thread is not None and r._thread.is_alive():
            time.sleep(a.stats_every if a.stats_every > 0 else 0.5)
            if a.stats_every > 0:
                print(_stats_line(r), flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        r.close()
    print(_stats_line(r), flush=True)
    return 1 if r.error is not None else 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gcs_tools.lossy_relay",
                                description=__doc__.split("\n")[0])
    add_arguments(p)
    return run(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
