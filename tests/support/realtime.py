"""A test file marked ``realtime`` runs with at most one other test file beside it when the
suite runs in parallel (pytest-xdist).

Why: its figures depend on the wall clock (a trajectory streamed by another process to a SITL
at N × real time, tracked to 0.1 m), and on two cores three workers of CPU-bound flights
jitter them past their bounds (a circle at 0.117 m RMS against 0.1 once in a parallel CI run,
while it passes serially). One other file beside it takes at most one core and leaves the other
to the realtime flight, so its figure stays what the docs say it is without loosening it, and
the machine does not idle while it flies (running it alone left one core idle for about two
minutes of every CI run).

How: `flock`ed files in a directory the workers share. Each worker has a slot file, which it
holds while it runs an ordinary test file. A ``realtime`` file first takes the realtime mutex
(one realtime file at a time), then, through the turnstile, every other worker's slot but one
(the lowest-numbered other worker's, which keeps running), from its first test's setup to its
last test's teardown (module fixtures included, since a SITL started by one keeps flying
between its tests). Ordinary files pass the turnstile too, so files that start while a
realtime file waits for the slots queue behind it instead of starving it.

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
    """The run's lock as one worker sees it (see the module docstring); one per worker process.

    `worker` is this worker's index, `workers` how many there are."""

    def __init__(self, directory: Path, worker: int, workers: int) -> None:
        directory.mkdir(parents=True, exist_ok=True)

        def lock_file(name: str) -> IO[bytes]:
            return open(directory / name, "ab")  # noqa: SIM115 (held for the run)

        self._turnstile = lock_file("turnstile.lock")
        self._realtime = lock_file("realtime.lock")
        self._slots = {k: lock_file(f"slot-{k}.lock") for k in range(max(workers, worker + 1))}
        self.worker = worker
        others = sorted(k for k in self._slots if k != worker)
        #: the slots a realtime file on this worker takes: all other workers' but the first's
        self._blocked = others[1:]
        self.held: str | None = None  # "shared" (an ordinary file) | "exclusive" (a realtime one)

    def acquire(self, exclusive: bool) -> None:
        if exclusive:
            fcntl.flock(self._realtime, fcntl.LOCK_EX)
        fcntl.flock(self._turnstile, fcntl.LOCK_EX)
        try:
            # a realtime file waits for the slots inside the turnstile; an ordinary one only
            # passes it (waiting for its slot there would hold back the worker left running)
            for k in (self._blocked if exclusive else []):
                fcntl.flock(self._slots[k], fcntl.LOCK_EX)
        finally:
            fcntl.flock(self._turnstile, fcntl.LOCK_UN)
        if not exclusive:
            fcntl.flock(self._slots[self.worker], fcntl.LOCK_EX)
        self.held = "exclusive" if exclusive else "shared"

    def release(self) -> None:
        if self.held == "exclusive":
            for k in self._blocked:
                fcntl.flock(self._slots[k], fcntl.LOCK_UN)
            fcntl.flock(self._realtime, fcntl.LOCK_UN)
        elif self.held == "shared":
            fcntl.flock(self._slots[self.worker], fcntl.LOCK_UN)
        self.held = None


def _lock_dir(config: pytest.Config) -> Path:
    """One directory for the run, the same in every worker: xdist gives each worker the
    controller's `testrunuid`."""
    uid = getattr(config, "workerinput", {}).get("testrunuid", "serial")
    return Path(tempfile.gettempdir()) / f"coaxpilot-realtime-{uid}"


class RealtimeBeside:
    """The pytest plugin: the lock around each test file's items (see the module docstring)."""

    def __init__(self, config: pytest.Config) -> None:
        worker = int(os.environ["PYTEST_XDIST_WORKER"].removeprefix("gw"))
        workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", worker + 1))
        self._lock = _FileLock(_lock_dir(config), worker, workers)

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
        config.pluginmanager.register(RealtimeBeside(config), "coaxpilot-realtime")
