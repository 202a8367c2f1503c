"""A test file marked ``realtime`` runs alone when the suite runs in parallel (pytest-xdist).

Why: its figures depend on the wall clock (a trajectory streamed by another process to a SITL
at N × real time, tracked to 0.1 m), and on two cores three workers of CPU-bound flights
jitter them past their bounds (a circle at 0.117 m RMS against 0.1 once in a parallel CI run,
while it passes serially). Running such a file alone keeps its figure what the docs say it is,
without loosening it.

How: one readers-writer lock over the whole run, built from two `flock`ed files in a directory
the workers share. Every other test file holds the lock shared while it runs; a ``realtime``
file holds it exclusive from its first test's setup to its last test's teardown (module
fixtures included, since a SITL started by one keeps flying between its tests). A writer takes
the turnstile first, so files that start after it wait for it instead of starving it.

Serial runs (no ``PYTEST_XDIST_WORKER``) take no lock. docs/architecture.md ("Tests").
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path
from typing import IO

import pytest

MARKER = "realtime"


class _FileLock:
    """The run's readers-writer lock (see the module docstring); one per worker process."""

    def __init__(self, directory: Path) -> None:
        directory.mkdir(parents=True, exist_ok=True)
        self._turnstile: IO[bytes] = open(directory / "turnstile.lock", "ab")  # noqa: SIM115
        self._rw: IO[bytes] = open(directory / "rw.lock", "ab")  # noqa: SIM115
        self.held: str | None = None  # "shared" | "exclusive" while a file runs

    def acquire(self, exclusive: bool) -> None:
        fcntl.flock(self._turnstile, fcntl.LOCK_EX)
        try:
            fcntl.flock(self._rw, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        finally:
            fcntl.flock(self._turnstile, fcntl.LOCK_UN)
        self.held = "exclusive" if exclusive else "shared"

    def release(self) -> None:
        fcntl.flock(self._rw, fcntl.LOCK_UN)
        self.held = None


def _lock_dir(config: pytest.Config) -> Path:
    """One directory for the run, the same in every worker: xdist gives each worker the
    controller's `testrunuid`."""
    uid = getattr(config, "workerinput", {}).get("testrunuid", "serial")
    return Path(tempfile.gettempdir()) / f"coaxpilot-realtime-{uid}"


class RealtimeAlone:
    """The pytest plugin: the lock around each test file's items (see the module docstring)."""

    def __init__(self, config: pytest.Config) -> None:
        self._lock = _FileLock(_lock_dir(config))

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(self, item: pytest.Item, nextitem: pytest.Item | None):
        exclusive = item.get_closest_marker(MARKER) is not None
        want = "exclusive" if exclusive else "shared"
        if self._lock.held != want:
            if self._lock.held is not None:
                self._lock.release()
            self._lock.acquire(exclusive)
        yield
        if nextitem is None or nextitem.path != item.path:
            self._lock.release()  # the file's last test (its module fixtures are torn down)


def register(config: pytest.Config) -> None:
    """Install the plugin in an xdist worker (a serial run needs no lock)."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        config.pluginmanager.register(RealtimeAlone(config), "coaxpilot-realtime")
