"""The lock that runs a ``realtime`` test file alone under pytest-xdist (support/realtime.py):
exclusive against shared both ways, and a waiting writer holds back readers that come after it."""

from __future__ import annotations

import threading

from support.realtime import _FileLock


def _acquire_in_thread(lock: _FileLock, exclusive: bool) -> threading.Event:
    done = threading.Event()

    def run() -> None:
        lock.acquire(exclusive)
        done.set()

    threading.Thread(target=run, daemon=True).start()
    return done


def test_a_realtime_file_waits_for_the_others_and_they_wait_for_it(tmp_path):
    reader, writer, late_reader = (_FileLock(tmp_path) for _ in range(3))
    reader.acquire(exclusive=False)
    w = _acquire_in_thread(writer, exclusive=True)
    assert not w.wait(0.3)  # a shared holder keeps the writer out
    r = _acquire_in_thread(late_reader, exclusive=False)
    assert not r.wait(0.3)  # the writer waits on the turnstile's far side: a later reader queues
    reader.release()
    assert w.wait(5) and writer.held == "exclusive"
    assert not r.wait(0.3)  # the realtime file runs alone
    writer.release()
    assert r.wait(5) and late_reader.held == "shared"


def test_readers_share(tmp_path):
    a, b = _FileLock(tmp_path), _FileLock(tmp_path)
    a.acquire(exclusive=False)
    assert _acquire_in_thread(b, exclusive=False).wait(5)
