"""Atomic file writes off the control thread (missions; parameters use the registry's own save).

Why a worker: an fsync can take tens of milliseconds, longer than a control tick. The newest
content for a path wins; a crash at any moment leaves the old file or the new one, never a torn
one (temp file in the same directory, fsync, rename, fsync of the directory).
"""

from __future__ import annotations

import logging
import os
import tempfile
import threading
from pathlib import Path

log = logging.getLogger(__name__)


def write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    try:
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass


class BackgroundWriter:
    """Queue (path, text); a daemon thread writes the latest text per path atomically."""

    def __init__(self) -> None:
        self._pending: dict[Path, str] = {}
        self._cv = threading.Condition()
        self._stop = False
        self._busy = False
        self.errors = 0
        self._thread = threading.Thread(target=self._run, name="mavlink-storage", daemon=True)
        self._thread.start()

    def write(self, path: Path, text: str) -> None:
        with self._cv:
            self._pending[path] = text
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
                path, text = self._pending.popitem()
                self._busy = True
            try:
                write_atomic(path, text)
            except Exception:
                self.errors += 1
                log.exception("writing %s failed", path)
            with self._cv:
                self._busy = False
                self._cv.notify_all()
