"""The lock that runs a ``realtime`` test file with at most one other file beside it under
pytest-xdist (support/realtime.py): it waits for the files it holds back and they wait for it, the
lowest-numbered other worker keeps running, realtime files take turns, and a waiting realtime
file holds back files that come after it."""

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


def _workers(tmp_path, n: int = 3) -> list[_FileLock]:
    return [_FileLock(tmp_path, k, n) for k in range(n)]


def test_a_realtime_file_waits_for_the_files_it_holds_back_and_they_wait_for_it(tmp_path):
    gw0, gw1, gw2 = _workers(tmp_path)
    gw2.acquire(exclusive=False)  # an ordinary file on gw2
    w = _acquire_in_thread(gw1, exclusive=True)  # a realtime file on gw1 holds back gw2 only
    assert not w.wait(0.3)
    gw2.release()
    assert w.wait(5) and gw1.held == "exclusive"
    assert _acquire_in_thread(gw0, exclusive=False).wait(5)  # gw0 runs beside it
    gw0.release()
    r = _acquire_in_thread(gw2, exclusive=False)
    assert not r.wait(0.3)  # gw2 waits for the realtime file
    gw1.release()
    assert r.wait(5) and gw2.held == "shared"


def test_on_the_first_worker_the_second_keeps_running(tmp_path):
    gw0, gw1, gw2 = _workers(tmp_path)
    assert _acquire_in_thread(gw0, exclusive=True).wait(5)
    assert _acquire_in_thread(gw1, exclusive=False).wait(5)
    assert not _acquire_in_thread(gw2, exclusive=False).wait(0.3)


def test_a_waiting_realtime_file_holds_back_later_files_but_the_one_left_running(tmp_path):
    gw0, gw1, gw2 = _workers(tmp_path)
    gw2.acquire(exclusive=False)
    w = _acquire_in_thread(gw1, exclusive=True)
    assert not w.wait(0.3)
    late = _acquire_in_thread(gw0, exclusive=False)  # queues at the turnstile behind the writer
    assert not late.wait(0.3)
    gw2.release()
    assert w.wait(5) and late.wait(5)  # gw0 is the worker left running once the writer holds


def test_realtime_files_take_turns(tmp_path):
    gw0, gw1, gw2 = _workers(tmp_path)
    gw0.acquire(exclusive=True)
    second = _acquire_in_thread(gw2, exclusive=True)
    assert not second.wait(0.3)
    gw0.release()
    assert second.wait(5) and gw2.held == "exclusive"


def test_ordinary_files_run_side_by_side(tmp_path):
    gw0, gw1, gw2 = _workers(tmp_path)
    gw0.acquire(exclusive=False)
    assert _acquire_in_thread(gw1, exclusive=False).wait(5)
    assert _acquire_in_thread(gw2, exclusive=False).wait(5)
