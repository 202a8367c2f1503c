"""Crash-safe state files: atomic writes (off the control thread), seals, and quarantine.

Why a worker: an fsync can take tens of milliseconds, longer than a control tick. The newest
content for a path wins; a crash at any moment leaves the old file or the new one, never a torn
one (temp file in the same directory, fsync, rename, fsync of the directory).

Why a seal: the rename makes a torn write impossible, but a file can still be damaged outside
our control (a copied-in file, a disk error). Every JSON state file is written as
``{"coaxpilot_state": 1, "sha256": ..., "data": ...}`` with the SHA-256 of the canonical JSON of
``data``; a file that does not parse or whose digest differs is ``CorruptFile``. On start a
corrupt file is moved aside (``quarantine``: ``NAME.corrupt-YYYYmmdd-HHMMSS``), said once, and
the defaults are used: never half a mission. Temp files left by a killed writer are removed
(``remove_stale_temps``).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from autopilot.atomicfile import write_text_atomic

log = logging.getLogger(__name__)

SEAL_KEY = "coaxpilot_state"


class CorruptFile(ValueError):
    """A state file that cannot be trusted (unparsable, bad seal, wrong shape)."""


def _canonical(data: Any) -> str:
    return json.dumps(data, sort_keys=True, allow_nan=True, separators=(",", ":"))


def seal(data: Any) -> str:
    """The sealed JSON text of ``data`` (see module doc)."""
    digest = hashlib.sha256(_canonical(data).encode("utf-8")).hexdigest()
    return json.dumps({SEAL_KEY: 1, "sha256": digest, "data": data}, indent=1,
                      allow_nan=True) + "\n"


def unseal(text: str, source: str = "state file", legacy_ok: bool = False) -> Any:
    """``data`` of a sealed text; CorruptFile naming ``source`` otherwise. ``legacy_ok``: a
    well-formed JSON file without a seal (written before seals existed) is returned as is."""
    try:
        doc = json.loads(text)
    except ValueError as e:
        raise CorruptFile(f"{source}: not valid JSON ({e})") from None
    if not (isinstance(doc, dict) and SEAL_KEY in doc):
        if legacy_ok:
            return doc
        raise CorruptFile(f"{source}: no {SEAL_KEY!r} seal")
    data = doc.get("data")
    digest = hashlib.sha256(_canonical(data).encode("utf-8")).hexdigest()
    if doc.get("sha256") != digest:
        raise CorruptFile(f"{source}: checksum mismatch (damaged file)")
    return data


def load_sealed(path: Path, legacy_ok: bool = False) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise CorruptFile(f"{path}: cannot read ({getattr(e, 'strerror', None) or e})") from None
    return unseal(text, str(path), legacy_ok)


def quarantine(path: Path) -> Path:
    """Move a bad file aside (kept for inspection); return where it went."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    dest = path.with_name(f"{path.name}.corrupt-{stamp}")
    n = 1
    while dest.exists():
        dest = path.with_name(f"{path.name}.corrupt-{stamp}-{n}")
        n += 1
    try:
        os.replace(path, dest)
    except OSError as e:
        log.error("cannot move %s aside: %s", path, e)
        return path
    return dest


def remove_stale_temps(path: Path) -> int:
    """Delete temp files a killed writer left next to ``path``; return how many."""
    n = 0
    try:
        for p in path.parent.glob(f".{path.name}.*.tmp"):
            try:
                p.unlink()
                n += 1
            except OSError:
                pass
    except OSError:
        pass
    return n


def write_atomic(path: Path, text: str | Any, mode: int | None = None) -> None:
    """Write ``text`` (a str, or any JSON data, which is sealed) to ``path`` atomically."""
    write_text_atomic(path, text if isinstance(text, str) else seal(text), mode)


#: called from the writer thread when a write is done: None (stored) or the error's text
WriteDone = Callable[[str | None], None]


class BackgroundWriter:
    """Queue (path, text); a daemon thread writes the latest text per path atomically.

    ``on_done`` hears whether the file now holds that text or a newer one queued after it (a
    superseded text's callbacks get the result of the write that replaced it), so a caller can
    answer a save as failed (docs/safety.md#crash-safety)."""

    def __init__(self) -> None:
        self._pending: dict[Path, tuple[str, list[WriteDone]]] = {}
        self._cv = threading.Condition()
        self._stop = False
        self._busy = False
        self.errors = 0
        self._thread = threading.Thread(target=self._run, name="mavlink-storage", daemon=True)
        self._thread.start()

    def write(self, path: Path, text: str, on_done: WriteDone | None = None) -> None:
        with self._cv:
            old = self._pending.get(path)
            waiting = old[1] if old is not None else []
            if on_done is not None:
                waiting.append(on_done)
            self._pending[path] = (text, waiting)
            self._cv.notify()

    def flush(self, timeout: float = 5.0) -> None:
        """Wait until everything queued so far is on disk."""
        with self._cv:
            self._cv.wait_for(lambda: not self._pending and not self._busy, timeout)

    def close(self) -> None:
        self.flush()
        with self._cv:
            self._stop = True
            self._cv.notify()
        self._thread.join(timeout=2.0)

    def _run(self) -> None:
        while True:
            with self._cv:
                self._cv.wait_for(lambda: self._pending or self._stop)
                if self._stop and not self._pending:
                    return
                path, (text, waiting) = self._pending.popitem()
                self._busy = True
            err: str | None = None
            try:
                write_atomic(path, text)
            except Exception as e:
                self.errors += 1
                err = f"{getattr(e, 'strerror', None) or e}"
                log.exception("writing %s failed", path)
            for done in waiting:
                try:
                    done(err)
                except Exception:
                    log.exception("a write's callback failed")
            with self._cv:
                self._busy = False
                self._cv.notify_all()
