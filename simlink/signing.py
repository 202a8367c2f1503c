"""MAVLink 2 signing as both ends must read it: the key format, the signing clock and a
ground station's signing set-up.

Why in the contract: ``coax-autopilot --signing-key FILE`` and ``coax-gcs --signing-key FILE``
must turn the same file into the same 32 bytes, and a ground station must not import the
vehicle's code to do so. The vehicle's verification (replay table, stored key) stays onboard
(`autopilot.mavlink.signing`).
"""

from __future__ import annotations

import hashlib
import os
import time
from pathlib import Path
from typing import Any

#: 1 January 2015 00:00 UTC: the signing timestamp's epoch (units of 10 µs).
EPOCH_S = 1420070400


class SigningError(ValueError):
    """A bad key file (names the file and what is wrong)."""


def now_timestamp(wall: float | None = None) -> int:
    """The signing clock: 10 µs units since 2015-01-01 UTC."""
    return int(((time.time() if wall is None else wall) - EPOCH_S) * 100_000)


def parse_key(text: str, source: str) -> bytes:
    """64 hex digits → those 32 bytes; other non-empty text → SHA-256 of it (MAVProxy's way)."""
    t = text.strip()
    if not t:
        raise SigningError(f"{source}: empty signing key")
    if len(t) == 64:
        try:
            return bytes.fromhex(t)
        except ValueError:
            pass
    return hashlib.sha256(t.encode("utf-8")).digest()


def load_key_file(path: str | os.PathLike[str]) -> bytes:
    """Read ``--signing-key FILE`` (see parse_key); SigningError naming the file on failure."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise SigningError(f"--signing-key {p}: cannot read: {getattr(e, 'strerror', None) or e}") from None
    return parse_key(text, f"--signing-key {p}")


def sign_client(mav: Any, key: bytes, link_id: int = 0) -> None:
    """Make a ground station's pymavlink object (`mavutil`'s `.mav`) sign everything it packs with ``key``. It
    still accepts unsigned messages (a vehicle with signing off, a simulator component):
    pymavlink would otherwise drop them once it holds a key."""
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id
    mav.signing.timestamp = max(mav.signing.timestamp, now_timestamp())
    mav.signing.allow_unsigned_callback = lambda _mav, _msgid: True
