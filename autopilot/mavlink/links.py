"""Ground-station links: bound UDP sockets, peers learned from who speaks, per-peer MAVLink version.

Why one socket per link and a peer table: PX4 SITL sends from a fixed local port (18570, 14580)
to a default remote (QGC on 14550, MAVSDK on 14540), and answers whoever writes to that port.
Several ground stations may share a link; each one gets telemetry, and replies go to the peer
that asked. A peer heard speaking only MAVLink 1 gets MAVLink 1 frames (messages with an id
above 255 cannot be sent to it and are skipped); everyone else gets MAVLink 2.
"""

from __future__ import annotations

import errno
import logging
import math
import socket
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import development as mavlink

from simlink.codec import FrameCodec, crc16

log = logging.getLogger(__name__)

Addr = tuple[str, int]

#: A learned peer that has been silent this long [s] stops receiving telemetry.
PEER_TIMEOUT_S = 10.0
#: Peers (ground-station addresses) per link at most, so unknown senders cannot exhaust memory
#: or multiply the telemetry we send. When full, a new address replaces the least recently heard
#: peer we may drop: with signing on one that has not authenticated, with signing off any
#: learned one. An address itself replaced in the last REJOIN_HOLD_S may only take the place of a
#: peer silent for PEER_EVICT_S: so strangers beating at a few Hz cannot lock a new ground
#: station out (it replaces one of them, and the one replaced cannot push it out again), and
#: cannot push one another round in turn. Otherwise a datagram is dropped and counted.
MAX_PEERS = 8
PEER_EVICT_S = 2.0
REJOIN_HOLD_S = 10.0
MAX_EVICTED_KEPT = 64  # addresses remembered as replaced (oldest forgotten first)
#: frames per datagram of a bulk transfer (`Link.send_bulk`): 12 LOG_DATA frames are 1332 bytes,
#: within an Ethernet MTU
BULK_FRAMES = 12
#: Per-peer receive rate limit (token bucket over frames): sustained rate [1/s] and burst.
#: A ground station sends tens of frames per second (MAVSDK offboard 20 Hz + heartbeat +
#: commands); every frame parsed costs a token and a datagram is read only while the peer has
#: one, so the excess of a flood is dropped before parsing (a recvfrom, not a decode), and
#: frames packed many to a datagram count as what they are: 200 datagrams/s of 66 frames each
#: would otherwise be 13 200 frames/s, twice the link's parse budget, and the real ground
#: station's datagrams would wait behind them in the socket.
PEER_RATE_HZ = 200.0
PEER_BURST = 200.0
#: Largest UDP datagram read at once (MAVLink 2 frames are ≤ 280 bytes; several may share one).
MAX_DATAGRAM = 65535
#: Largest datagram parsed [bytes]; a larger one is dropped unparsed and counted (rx_oversize).
#: Why drop rather than parse it over several polls: ground stations send one frame per datagram
#: (QGC, MAVSDK, MAVProxy), and 2048 bytes hold 7 full MAVLink 2 frames; a 65 KB datagram is
#: only ever an attack, and parsing it in slices would let a 2.6 MB/s sender keep the link's
#: parse budget busy for ever while the real ground station's datagrams pile up behind it.
RX_DATAGRAM_CAP = 2048
#: Parse budget per link per poll (docs/safety.md, "Hostile load"): at most this many frames
#: (good, bad or unknown) and about this many bytes (a frame started is finished, so a poll parses
#: at most RX_BYTE_BUDGET + 279 bytes). Frames of a datagram beyond the budget wait in the
#: peer's parser for the next poll (carried, not lost); datagrams wait in the socket buffer.
#: Why these numbers: parsing costs ≈ 10–20 µs a frame and ≈ 0.1–0.4 µs a byte in pymavlink, so
#: 32 frames / 4096 bytes are ≲ 1 ms of a 5 ms service period, and still 6 400 frames/s per link,
#: a hundred times what a ground station sends.
RX_FRAME_BUDGET = 32
RX_BYTE_BUDGET = 4096



_HDR_V2 = struct.Struct("<BBBBBBBHB")  # magic, len, incompat, compat, seq, sysid, compid, msgid


def _payload_of(mav, crc_extra: int, payload: bytes, force_mavlink1: bool = False) -> tuple[int, bytes]:
    """Stands in for `MAVLink_message._pack` on one message (`frame_v2`): what it was given."""
    return crc_extra, payload


def frame_v2(msg, seq: int, sysid: int, compid: int) -> bytes:
    """`msg` as the unsigned MAVLink 2 frame pymavlink's `pack` makes, byte for byte, without
    its generic `_pack` (a header object, a bytearray grown three times, a CRC object).

    Why: every streamed message is packed, ≈ 350 a second per vehicle at real time, and that
    generic part was most of pymavlink's packing time (docs/benchmarks.md, "Ten vehicles at real
    time"). Each generated `pack` packs its own payload and hands it to `self._pack`: an instance
    attribute of that name, set for this one call, receives it. tests/unit/test_mavlink_frame.py
    compares the bytes with pymavlink's for every message the services stream.
    """
    msg._pack = _payload_of
    try:
        crc_extra, payload = msg.pack(None)
    finally:
        del msg._pack
    p = payload.rstrip(b"\0") or payload[:1]  # MAVLink 2 drops trailing zeros (one kept)
    mid = msg.get_msgId()
    head = _HDR_V2.pack(0xFD, len(p), 0, 0, seq, sysid, compid, mid & 0xFFFF, mid >> 16)
    crc = crc16(bytes((crc_extra,)), crc16(p, crc16(head[1:])))
    return head + p + struct.pack("<H", crc)


class LinkError(RuntimeError):
    """A link could not be opened (port taken, bad endpoint spec)."""


@dataclass(frozen=True, slots=True)
class Endpoint:
    """Where a link listens and where it sends by default.

    ``local`` None = an ephemeral port; ``remote`` None = no default remote (answer whoever speaks).
    """

    name: str
    local: Addr | None
    remote: Addr | None


def parse_endpoint(spec: str, name: str | None = None) -> Endpoint:
    """Parse ``udp:HOST:PORT`` (send to HOST:PORT from an ephemeral port) or
    ``udpin:HOST:PORT`` (listen on HOST:PORT, answer whoever speaks), as for ``--mavlink``."""
    parts = spec.split(":")
    if len(parts) != 3 or parts[0] not in ("udp", "udpin", "udpout"):
        raise LinkError(
            f"--mavlink {spec!r}: expected udp:HOST:PORT (send to) or udpin:HOST:PORT (listen on)"
        )
    kind, host, port_s = parts
    try:
        port = int(port_s)
    except ValueError:
        port = -1
    if not 1 <= port <= 65535:
        raise LinkError(f"--mavlink {spec!r}: port must be an integer in 1..65535, got {port_s!r}")
    if not host:
        raise LinkError(f"--mavlink {spec!r}: empty host")
    label = name or spec
    if kind == "udpin":
        return Endpoint(label, (host, port), None)
    return Endpoint(label, None, (host, port))


@dataclass(slots=True)
class Peer:
    """One ground station (address) on a link, and what we know about it."""

    addr: Addr
    permanent: bool = False  # the link's default remote: never expires
    sysid: int = 0
    compid: int = 0
    heard_v1: bool = False
    heard_v2: bool = False
    last_heard: float = -math.inf
    parser: mavlink.MAVLink | None = None
    speaks_int: bool = False  # sent MISSION_ITEM_INT / MISSION_REQUEST_INT (never ask it legacy)
    authenticated: bool = False  # sent a validly signed message (signing on)
    tokens: float = PEER_BURST  # rate-limit bucket
    tokens_t: float = -math.inf

    @property
    def mavlink1(self) -> bool:
        """True when the peer has only ever spoken MAVLink 1 (so it gets MAVLink 1 frames)."""
        return self.heard_v1 and not self.heard_v2


@dataclass(slots=True)
class LinkStats:
    """Counters for a link; bad input is counted, never silently dropped."""

    rx_datagrams: int = 0
    rx_messages: int = 0
    rx_bad: int = 0  # bad CRC, bad length, bad prefix, unpack errors
    rx_unknown: int = 0  # well-framed packets with a message id we do not know
    rx_truncated: int = 0  # a datagram ending in the middle of a frame
    tx_messages: int = 0
    tx_bytes: int = 0
    tx_errors: int = 0
    tx_skipped_v1: int = 0  # MAVLink-2-only message not sent to a MAVLink 1 peer
    tx_deferred: int = 0  # due stream messages put off to a later poll (the output budget)
    tx_poll_streamed_max: int = 0  # the most stream messages one poll built for this link
    rx_rate_limited: int = 0  # datagrams over a peer's rate, dropped unparsed
    rx_oversize: int = 0  # datagrams over RX_DATAGRAM_CAP, dropped unparsed
    rx_frames: int = 0  # frames parsed (good, bad and unknown)
    rx_bytes: int = 0  # bytes parsed
    rx_carried: int = 0  # polls that left part of a datagram for the next poll (budget out)
    rx_poll_frames_max: int = 0  # the most frames one poll parsed (≤ RX_FRAME_BUDGET)
    rx_poll_bytes_max: int = 0  # the most bytes one poll parsed (≤ RX_BYTE_BUDGET + 279)
    rx_peer_refused: int = 0  # datagrams from a new address while the peer table was full
    peers_evicted: int = 0
    tx_muted: int = 0  # messages not sent: the link was down (MAVLink signal failure injected)


def _reset_parser(p: mavlink.MAVLink) -> None:
    """Drop a partial frame: a UDP datagram is self-contained, so leftovers never complete."""
    p.buf = bytearray()
    p.buf_index = 0
    p.expected_length = mavlink.HEADER_LEN_V1 + 2


class Link:
    """One bound, non-blocking UDP socket with a peer table and a MAVLink encoder."""

    def __init__(
        self,
        endpoint: Endpoint,
        sysid: int,
        compid: int,
        tap: Callable[[bytes], None] | None = None,
    ) -> None:
        self.name = endpoint.name
        self.endpoint = endpoint
        self.stats = LinkStats()
        self.peers: dict[Addr, Peer] = {}
        self.tap = tap  # called with every packet sent or received (for the .tlog)
        self.signing = None  # signing.SigningState shared by all links (set by the services)
        self.link_id = 0  # our signing link id on this link
        self.max_peers = MAX_PEERS
        self.muted = False  # the link is down (failure injection): nothing is sent
        self._carry: list[Peer] = []  # peers whose parser holds the rest of a datagram
        self._evicted: dict[Addr, float] = {}  # address → when it was replaced (insertion order)
        self._enc = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._codecs: dict[int, FrameCodec] = {}  # message id → its fast packer (send_bulk)
        self._sysid = sysid
        self._compid = compid
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            if endpoint.local is not None:
                self.sock.bind(endpoint.local)
            else:
                self.sock.bind(("0.0.0.0", 0))
        except OSError as e:
            self.sock.close()
            host, port = endpoint.local if endpoint.local is not None else ("0.0.0.0", 0)
            if e.errno == errno.EADDRINUSE:
                raise LinkError(f"{endpoint.name}: UDP port {port} is already in use") from None
            raise LinkError(f"{endpoint.name}: cannot bind UDP {host}:{port}: {e.strerror}") from None
        self.sock.setblocking(False)
        if endpoint.remote is not None:
            self.peers[endpoint.remote] = Peer(endpoint.remote, permanent=True)

    @property
    def encoder(self) -> mavlink.MAVLink:
        """This link's MAVLink encoder (its sequence numbers and signing state), read-only."""
        return self._enc

    @property
    def local_port(self) -> int:
        return self.sock.getsockname()[1]

    def close(self) -> None:
        self.sock.close()

    # ------------------------------------------------------------------ receive
    def receive(self, now: float, max_datagrams: int) -> list[tuple[Peer, object]]:
        """Read at most ``max_datagrams`` datagrams and parse at most RX_FRAME_BUDGET frames /
        RX_BYTE_BUDGET bytes; return the decoded (peer, message) pairs.

        Bounded so a flood cannot hold up the control tick: the cost of a poll is bounded by
        what it parses, whatever the datagrams hold. The rest of a datagram waits in its peer's
        parser (parsed first at the next poll), further datagrams wait in the socket buffer.
        """
        out: list[tuple[Peer, object]] = []
        signing = self.signing if self.signing is not None and self.signing.enabled else None
        budget = [RX_FRAME_BUDGET, RX_BYTE_BUDGET]
        st = self.stats
        f0, b0 = st.rx_frames, st.rx_bytes
        carry, self._carry = self._carry, []
        for peer in carry:  # datagrams begun at an earlier poll first, in arrival order
            if budget[0] <= 0 or budget[1] <= 0:
                self._carry.append(peer)
                continue
            self._parse(peer, b"", now, signing, budget, out)
        parsed = 0
        # Reads are bounded too: dropped (rate-limited) datagrams cost a read, not a parse.
        for _ in range(4 * max_datagrams):
            if parsed >= max_datagrams or budget[0] <= 0 or budget[1] <= 0 or self._carry:
                break
            try:
                data, addr = self.sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as e:  # e.g. ICMP port unreachable reported on a connected path
                if e.errno in (errno.ECONNREFUSED, errno.ECONNRESET):
                    continue
                raise
            st.rx_datagrams += 1
            addr = (addr[0], addr[1])
            peer = self.peers.get(addr)
            if peer is None:
                peer = self._new_peer(addr, now, signing is not None)
                if peer is None:
                    st.rx_peer_refused += 1
                    continue
            # token bucket: PEER_RATE_HZ sustained, PEER_BURST at once
            tok = peer.tokens + (now - peer.tokens_t) * PEER_RATE_HZ
            peer.tokens_t = now
            if tok > PEER_BURST:
                tok = PEER_BURST
            if tok < 1.0:
                peer.tokens = tok
                st.rx_rate_limited += 1
                continue
            if len(data) > RX_DATAGRAM_CAP:
                peer.tokens = tok - 1.0
                st.rx_oversize += 1
                continue
            peer.tokens = tok  # each frame parsed takes one (_parse)
            parsed += 1
            self._parse(peer, data, now, signing, budget, out)
        st.rx_poll_frames_max = max(st.rx_poll_frames_max, st.rx_frames - f0)
        st.rx_poll_bytes_max = max(st.rx_poll_bytes_max, st.rx_bytes - b0)
        return out

    def _parse(self, peer: Peer, data: bytes, now: float, signing, budget: list[int],
               out: list[tuple[Peer, object]]) -> None:
        """Parse frames of ``data`` (after what the peer's parser still holds) while the
        budget [frames, bytes] lasts; a datagram not finished is carried to the next poll."""
        p = peer.parser
        if p is None:
            p = peer.parser = mavlink.MAVLink(None)
            p.robust_parsing = True
        st = self.stats
        feed = data
        while True:
            if budget[0] <= 0 or budget[1] <= 0:
                if p.buf_len() > 0:
                    st.rx_carried += 1
                    self._carry.append(peer)
                return
            before = p.buf_len() + len(feed)
            m = p.parse_char(feed)
            feed = b""
            used = before - p.buf_len()
            st.rx_bytes += used
            budget[1] -= used
            if m is None:
                if p.buf_len() > 0:  # a datagram ending in the middle of a frame
                    st.rx_truncated += 1
                    _reset_parser(p)
                return
            st.rx_frames += 1
            budget[0] -= 1
            peer.tokens -= 1.0  # may go below 0 within a datagram: its next one waits longer
            self._accept(peer, m, now, signing, out)

    def _accept(self, peer: Peer, m, now: float, signing, out: list[tuple[Peer, object]]) -> None:
        """One parsed frame: counted, the peer's identity and version learned, signature checked."""
        mtype = m.get_type()
        if mtype == "BAD_DATA":
            self.stats.rx_bad += 1
            return
        if mtype.startswith("UNKNOWN_"):
            self.stats.rx_unknown += 1
            return
        self.stats.rx_messages += 1
        peer.last_heard = now
        hdr = m.get_header()
        peer.sysid = hdr.srcSystem
        peer.compid = hdr.srcComponent
        buf = m.get_msgbuf()
        if buf[0] == mavlink.PROTOCOL_MARKER_V2:
            peer.heard_v2 = True
        else:
            peer.heard_v1 = True
        if signing is not None:
            auth = signing.verify(buf)
            m._coax_auth = auth
            if auth == 1:  # Auth.SIGNED
                peer.authenticated = True
        if self.tap is not None:
            self.tap(bytes(m.get_msgbuf()))
        out.append((peer, m))

    def _new_peer(self, addr: Addr, now: float, signing_on: bool) -> Peer | None:
        """A peer for a new address, or None when the table is full of peers we keep
        (the eviction rule: MAX_PEERS)."""
        if len(self.peers) >= self.max_peers:
            held = now - self._evicted.get(addr, -math.inf) < REJOIN_HOLD_S
            cands = [p for p in self.peers.values() if not p.permanent
                     and not (signing_on and p.authenticated)
                     and (not held or now - p.last_heard > PEER_EVICT_S)]
            if not cands:
                return None
            victim = min(cands, key=lambda p: p.last_heard)
            del self.peers[victim.addr]
            self._evicted.pop(victim.addr, None)
            self._evicted[victim.addr] = now
            while len(self._evicted) > MAX_EVICTED_KEPT:
                del self._evicted[next(iter(self._evicted))]
            self.stats.peers_evicted += 1
            log.info("link %s: peer table full; %s:%d replaced by %s:%d", self.name,
                     victim.addr[0], victim.addr[1], addr[0], addr[1])
        peer = Peer(addr, tokens_t=now)
        self.peers[addr] = peer
        log.info("link %s: new peer %s:%d", self.name, addr[0], addr[1])
        return peer

    def expire_peers(self, now: float) -> None:
        """Forget learned peers that have been silent for PEER_TIMEOUT_S."""
        stale = [
            a
            for a, p in self.peers.items()
            if not p.permanent and now - p.last_heard > PEER_TIMEOUT_S
        ]
        for a in stale:
            log.info("link %s: peer %s:%d timed out", self.name, a[0], a[1])
            del self.peers[a]

    # ------------------------------------------------------------------ send
    def _pack(self, msg, v1: bool) -> bytes | None:
        if v1 and msg.get_msgId() > 255:
            self.stats.tx_skipped_v1 += 1
            return None
        enc = self._enc
        if v1 or enc.signing.sign_outgoing:
            buf = msg.pack(enc, force_mavlink1=v1)
        else:
            buf = frame_v2(msg, enc.seq, enc.srcSystem, enc.srcComponent)
        enc.seq = (enc.seq + 1) % 256
        return buf

    def send_bulk(self, peer: Peer, msg_cls: type[Any], packer: struct.Struct,
                  rows: Sequence[tuple[Any, ...]], build: Callable[..., Any]) -> int:
        """Send one `msg_cls` per row of fields (wire order, laid out by `packer`: the message's
        payload size) to `peer`, `BULK_FRAMES` frames to a
        datagram, as PX4 fills a UDP datagram; return how many went out (a full socket buffer
        stops it: the rest is for a later poll). Why: a bulk transfer (LOG_DATA) at a frame per
        datagram through pymavlink costs ≈ 60 µs a frame; packed by a FrameCodec with this link's
        sequence numbers, a few µs. A MAVLink 1 peer or a signing link gets pymavlink's frames
        (`build(*row)` is the message), still several to a datagram."""
        enc = self._enc
        slow = peer.mavlink1 or enc.signing.sign_outgoing
        codec = self._codecs.get(msg_cls.id)
        if codec is None or codec.packer is not packer:
            codec = self._codecs[msg_cls.id] = FrameCodec(msg_cls, self._sysid, self._compid)
            codec.packer = packer
        frames: list[bytes] = []
        for row in rows:
            if slow:
                buf = self._pack(build(*row), peer.mavlink1)
                if buf is None:
                    continue
            else:
                codec.seq = enc.seq
                buf = codec.pack(*row)
                enc.seq = codec.seq
            frames.append(buf)
        sent = 0
        for i in range(0, len(frames), BULK_FRAMES):
            group = frames[i:i + BULK_FRAMES]
            if self.muted:
                self.stats.tx_muted += len(group)
                sent += len(group)
                continue
            data = b"".join(group)
            try:
                self.sock.sendto(data, peer.addr)
            except OSError as e:  # full: the rest waits (never stops the autopilot)
                self.stats.tx_errors += 1
                log.debug("link %s: bulk send to %s stopped: %s", self.name, peer.addr, e)
                break
            self.stats.tx_messages += len(group)
            self.stats.tx_bytes += len(data)
            if self.tap is not None:
                for f in group:
                    self.tap(f)
            sent += len(group)
        return sent

    def _sendto(self, buf: bytes, addr: Addr) -> None:
        if self.muted:  # MAVLink signal failure injected (failure_inject.py): nothing leaves
            self.stats.tx_muted += 1
            return
        try:
            self.sock.sendto(buf, addr)
        except OSError as e:
            # A full buffer or an unreachable peer must never stop the autopilot.
            self.stats.tx_errors += 1
            log.debug("link %s: send to %s failed: %s", self.name, addr, e)
            return
        self.stats.tx_messages += 1
        self.stats.tx_bytes += len(buf)
        if self.tap is not None:
            self.tap(buf)

    def send(self, msg, peer: Peer | None = None) -> None:
        """Send to one peer, or (peer None) to every peer of this link."""
        if peer is not None:
            buf = self._pack(msg, peer.mavlink1)
            if buf is not None:
                self._sendto(buf, peer.addr)
            return
        buf2: bytes | None = None
        buf1: bytes | None = None
        for p in self.peers.values():
            if p.mavlink1:
                if buf1 is None:
                    buf1 = self._pack(msg, True)
                    if buf1 is None:
                        continue
                self._sendto(buf1, p.addr)
            else:
                if buf2 is None:
                    buf2 = self._pack(msg, False)
                self._sendto(buf2, p.addr)
