"""MAVLink 2 message signing: who may change the vehicle's state.

What signing gives: a message that changes state (a command, a parameter set, a mission write,
an offboard setpoint, a mode change, a new key) is obeyed only when it carries a valid
signature (SHA-256 over the secret key and the frame, truncated to 48 bits) with a timestamp
newer than the last one seen on its stream (link id, sysid, compid), or, for a stream not seen
before, at most one minute behind our clock (so a captured packet cannot be replayed later).
A timestamp more than FUTURE_WINDOW (one minute) *ahead* of the vehicle's own clock is refused
(``Auth.FUTURE``) and never stored: the MAVLink guide has a receiver take the largest timestamp
it accepts as its own, so one frame a day ahead, even from a key holder, would otherwise become
every stream's floor and lock out every honest ground station for a day, across restarts.
A stored timestamp (or stream) found that far ahead at start (an earlier bad run) is repaired to
the clock, said once. The vehicle's clock is the host's wall clock (SITL; a real vehicle would
take GPS time, docs/safety.md#mavlink-2-signing-and-the-security-model).
What it does not give: secrecy (telemetry and parameters still travel in clear and unsigned
peers may read them), protection against someone who holds the key, or against jamming and
floods (those are bounded elsewhere: links.py, services.py).

Key sources, in this order: ``--signing-key FILE`` on the command line (64 hex digits, or any
other text taken as a passphrase and hashed with SHA-256 as MAVProxy does); otherwise the key
stored by an earlier run; SETUP_SIGNING (msg 256) sets, replaces (all-zero key: removes) it.
While signing is off, an (unsigned) SETUP_SIGNING is taken only on a link the operator named
trusted on the command line (``--signing-trusted gcs|api|ENDPOINT``: the MAVLink guide's "keys are
set over a secure link"); from any other link it is refused, counted (``setup_refused``) and said
in a STATUSTEXT, and nothing is stored, so a stranger on the network cannot lock the ground
stations out. Once on, only a correctly signed SETUP_SIGNING changes the key, on any link. The key and the
timestamp high-water mark are stored atomically (``storage.write_atomic``) in the state
directory, mode 0600, with the replay table (last timestamp per stream), so a packet heard
before a restart cannot be replayed after it; both are stored when the key changes, every
PERSIST_EVERY_S while signing is on, and at shutdown (after a SIGKILL, packets of the last
PERSIST_EVERY_S could be replayed once).

Our verification is done here rather than by pymavlink's parser on purpose: pymavlink records a
stream's timestamp before checking the signature, so one forged frame with a far-future
timestamp would lock the real ground station out.
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import time
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path

from pymavlink.dialects.v20 import development as mavlink

from simlink.signing import (
    EPOCH_S,
    SigningError,
    load_key_file,
    now_timestamp,
    parse_key,
    sign_client,
)

from .storage import CorruptFile, load_sealed, quarantine, write_atomic

log = logging.getLogger(__name__)
M = mavlink

#: the key format and the client side are the contract's (`simlink.signing`), shared with the
#: ground station; named here too for the services and tests that read them from this module
__all__ = ["EPOCH_S", "SigningError", "load_key_file", "now_timestamp", "parse_key", "sign_client"]

#: a new stream may start at most this far behind our timestamp (one minute, in 10 µs units)
NEW_STREAM_WINDOW = 60 * 100_000
#: a signed timestamp may be at most this far ahead of our clock (one minute, in 10 µs units)
FUTURE_WINDOW = 60 * 100_000
#: streams (link_id, sysid, compid) remembered; only key holders can create one
MAX_STREAMS = 64
#: the timestamp is stored at most this often while signing is on [s]
PERSIST_EVERY_S = 30.0

#: Messages accepted unsigned while signing is on: they change nothing (the README lists them).
UNSIGNED_OK = frozenset({
    "HEARTBEAT",  # peer discovery only: an unsigned one does not feed the GCS-loss failsafe
    "PING",
    "TIMESYNC",
    "SYSTEM_TIME",
    "RADIO_STATUS",
    "STATUSTEXT",
    "PARAM_REQUEST_LIST",
    "PARAM_REQUEST_READ",
    "MISSION_REQUEST_LIST",
    "MISSION_REQUEST_INT",
    "MISSION_REQUEST",
    "AUTOPILOT_VERSION_REQUEST",
    "FILE_TRANSFER_PROTOCOL",  # the FTP server is read-only (ftp.py): metadata and logs
})
#: Commands accepted unsigned: they only ask for a message to be sent to the asker.
UNSIGNED_COMMANDS = frozenset({
    M.MAV_CMD_REQUEST_MESSAGE,
    M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
    M.MAV_CMD_GET_MESSAGE_INTERVAL,
})


class Auth(IntEnum):
    """What a received frame's signature says."""

    UNSIGNED = 0
    SIGNED = 1  # valid signature, fresh timestamp
    BAD_SIGNATURE = 2  # signed with another key (or corrupted)
    REPLAY = 3  # valid signature, timestamp not newer than the stream's last
    FUTURE = 4  # valid signature, timestamp more than FUTURE_WINDOW ahead of our clock


@dataclass(slots=True)
class SigningStats:
    signed_ok: int = 0
    unsigned: int = 0  # unsigned frames seen while signing is on (accepted or not)
    bad_signature: int = 0
    replayed: int = 0
    future: int = 0  # valid signature, timestamp too far ahead of our clock (not stored)
    refused: int = 0  # state-changing messages refused for want of a valid signature
    keys_set: int = 0
    setup_refused: int = 0  # unsigned SETUP_SIGNING from a link not marked trusted


def setup_refusal_text(link_name: str, sysid: int, compid: int) -> str:
    """The STATUSTEXT for a SETUP_SIGNING refused for want of a trusted link (≤ 50 chars is
    not required: the services split long texts into chunks)."""
    return (f"SETUP_SIGNING from {sysid}/{compid} on {link_name} refused: untrusted link "
            "(key: --signing-key or --signing-trusted)")


class SigningState:
    """The vehicle's key, the replay table and the key file (see module doc)."""

    def __init__(self, path: Path | None = None, key: bytes | None = None,
                 clock=time.time) -> None:
        self.path = path
        self.clock = clock
        self.key: bytes | None = None
        self.timestamp = now_timestamp(clock())
        self.streams: dict[tuple[int, int, int], int] = {}
        self.stats = SigningStats()
        self._saved_at = clock()
        self.problem: str | None = None  # the one message about a bad stored key file
        self.repaired: str | None = None  # the one message about a stored timestamp far ahead
        if path is not None and path.exists():
            self._load(path)
        self.unsaved: str | None = None  # the one message about a key we could not store
        if key is not None:
            try:
                self.set_key(key, 0, source="command line")
            except OSError as e:  # start-up must not need to write (docs/safety.md)
                self.key = key if any(key) else None
                self.streams = {}
                self.unsaved = (f"signing key from the command line not stored ({e.strerror or e}); "
                                "in use until shutdown")
                log.warning("%s", self.unsaved)

    @property
    def enabled(self) -> bool:
        return self.key is not None

    # ------------------------------------------------------------------ key
    def set_key(self, key: bytes, initial_timestamp: int = 0, source: str = "SETUP_SIGNING") -> None:
        """Install ``key`` (32 bytes; all zero = signing off) and store it. Stored first: a
        key that cannot be stored (OSError, e.g. a full disk) is not taken, the old one stays.
        ``initial_timestamp`` counts only up to FUTURE_WINDOW ahead of our clock."""
        key = bytes(key)
        if len(key) != 32:
            raise SigningError(f"{source}: a signing key has 32 bytes, got {len(key)}")
        now = now_timestamp(self.clock())
        new_key = key if any(key) else None
        if source == "command line" and new_key is not None and new_key == self.key:
            log.info("MAVLink signing enabled (%s, the stored key)", source)
            return  # nothing to store: the stored key and replay table stay as they are
        ts = max(self.timestamp, min(int(initial_timestamp), now + FUTURE_WINDOW), now)
        self._write(new_key, ts, {})  # raises OSError: nothing changed
        self.key, self.timestamp, self.streams = new_key, ts, {}
        self._saved_at = self.clock()
        if new_key is None:
            log.warning("MAVLink signing disabled (%s)", source)
        else:
            log.info("MAVLink signing enabled (%s)", source)
        self.stats.keys_set += 1

    def _load(self, path: Path) -> None:
        try:
            data = load_sealed(path)
            if not isinstance(data, dict):
                raise CorruptFile("expected a mapping")
            key = bytes.fromhex(str(data["key"]))
            ts = int(data["timestamp"])
            if len(key) != 32 or ts < 0:
                raise CorruptFile("key must be 32 bytes, timestamp ≥ 0")
            streams = {(int(a), int(b), int(c)): int(t)
                       for a, b, c, t in data.get("streams", [])[:MAX_STREAMS]}
        except (CorruptFile, KeyError, ValueError, TypeError) as e:
            aside = quarantine(path)
            self.problem = (f"{path}: signing key file unreadable ({e}); moved to {aside.name}; "
                            "signing is OFF until a key is set")
            log.error("%s", self.problem)
            return
        self.key = key if any(key) else None
        limit = now_timestamp(self.clock()) + FUTURE_WINDOW
        ahead = [t for t in (ts, *streams.values()) if t > limit]
        if ahead:  # from an earlier run that stored a far-future timestamp: back to the clock
            now = limit - FUTURE_WINDOW
            ts = min(ts, now)
            streams = {k: min(t, now) for k, t in streams.items()}
            self.repaired = (f"{path}: stored signing timestamp {(max(ahead) - now) / 100_000:.0f} s "
                             "ahead of the clock; repaired to the clock")
            log.warning("%s", self.repaired)
        self.timestamp = max(self.timestamp, ts)
        self.streams = streams  # so a packet heard before the restart cannot be replayed after
        log.info("MAVLink signing key loaded from %s (signing %s)", path,
                 "on" if self.key else "off")

    def save(self) -> None:
        """Store key and timestamp atomically (synchronous: rare, and it must not be lost)."""
        self._saved_at = self.clock()
        self._write(self.key, self.timestamp, self.streams)

    def _write(self, key: bytes | None, timestamp: int,
               streams: dict[tuple[int, int, int], int]) -> None:
        if self.path is None:
            return
        data = {"key": (key or bytes(32)).hex(), "timestamp": timestamp,
                "streams": [[*k, t] for k, t in streams.items()]}
        write_atomic(self.path, data, mode=0o600)

    def tick(self, wall: float) -> None:
        """Advance our timestamp with the wall clock; store it now and then."""
        ts = now_timestamp(wall)
        if ts > self.timestamp:
            self.timestamp = ts
        if self.key is not None and wall - self._saved_at > PERSIST_EVERY_S:
            try:
                self.save()
            except OSError as e:
                log.warning("storing the signing timestamp failed: %s", e)
                self._saved_at = wall

    # ------------------------------------------------------------------ verification
    def verify(self, frame: bytes | bytearray) -> Auth:
        """Check one received frame (a whole MAVLink packet as parsed)."""
        if self.key is None:
            return Auth.UNSIGNED
        if len(frame) < 12 + 13 or frame[0] != M.PROTOCOL_MARKER_V2 or not frame[2] & M.MAVLINK_IFLAG_SIGNED:
            self.stats.unsigned += 1
            return Auth.UNSIGNED
        digest = hashlib.sha256(self.key + bytes(frame[:-6])).digest()[:6]
        if not hmac.compare_digest(digest, bytes(frame[-6:])):
            self.stats.bad_signature += 1
            return Auth.BAD_SIGNATURE
        link_id = frame[-13]
        ts = int.from_bytes(frame[-12:-6], "little")
        now = now_timestamp(self.clock())
        if ts > now + FUTURE_WINDOW:  # never a stream's floor, nor ours (module doc)
            self.stats.future += 1
            return Auth.FUTURE
        stream = (link_id, frame[5], frame[6])
        last = self.streams.get(stream)
        if last is not None:
            if ts <= last:
                self.stats.replayed += 1
                return Auth.REPLAY
        elif ts + NEW_STREAM_WINDOW < min(self.timestamp, now):
            self.stats.replayed += 1
            return Auth.REPLAY
        if last is None and len(self.streams) >= MAX_STREAMS:
            oldest = min(self.streams, key=self.streams.__getitem__)
            del self.streams[oldest]
        self.streams[stream] = ts
        if ts > self.timestamp:
            self.timestamp = ts
        self.stats.signed_ok += 1
        return Auth.SIGNED

    # ------------------------------------------------------------------ outgoing
    def apply_to(self, enc: mavlink.MAVLink, link_id: int) -> None:
        """Make a link's encoder sign (or stop signing) with our key and timestamp."""
        s = enc.signing
        s.secret_key = self.key
        s.sign_outgoing = self.key is not None
        s.link_id = link_id & 0xFF
        if self.timestamp > s.timestamp:
            s.timestamp = self.timestamp


def allowed_unsigned(msg) -> bool:
    """True for the messages a peer without the key may still send (UNSIGNED_OK)."""
    name = msg.get_type()
    if name in UNSIGNED_OK:
        return True
    if name in ("COMMAND_LONG", "COMMAND_INT"):
        return msg.command in UNSIGNED_COMMANDS
    return False
