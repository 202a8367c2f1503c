"""Process tuning shared by the serving loops of both sides (`coax-sim`, `coax-autopilot`, the
one-process runner): fewer GC passes, CPU pinning, SCHED_FIFO. Here because `simlink` is the
package both sides import."""

from __future__ import annotations

import contextlib
import gc
import logging
import os
from collections.abc import Iterator


@contextlib.contextmanager
def quiet_gc(gen0: int = 100_000) -> Iterator[None]:
    """Fewer cyclic-GC passes in a hot loop (restored on exit).

    The loops allocate many short-lived tuples but no reference cycles, so the collector's
    frequent young-generation passes (every 700 allocations by default) only cost time (~10 %
    of an exchange, measured with bench/sitl_rtf.py). Objects created during setup are frozen
    out of the collector's view. Reference counting still frees everything at once.
    """
    old = gc.get_threshold()
    gc.collect()
    gc.freeze()
    gc.set_threshold(gen0, old[1], old[2])
    try:
        yield
    finally:
        gc.set_threshold(*old)
        gc.unfreeze()


def pin_to_cpu(cpu: int | None, who: str) -> None:
    """Run this process (all its threads, present and future) on CPU `cpu` only (None: no-op).

    Why: on a virtual machine a vCPU that goes idle is descheduled by the host and wakes up late
    (0.3 ms sleeps overshoot by 2–9 ms a few times a second, measured here), and two busy
    vCPUs lose time to the host too. Lockstep is strictly sequential, so `coax-sitl --cpu N`
    puts the simulator and the autopilot on one core that they hand to each other
    (busy-waiting with `sched_yield`, never sleeping): that core never idles and the other
    stays free for the ground stations and the rest of the machine. The processes' own threads
    (the flight log's writer among them) run on that core too.
    Raises ValueError (one line) if the CPU is not available to this process.
    """
    if cpu is None:
        return
    check_cpu(cpu)
    for tid in os.listdir("/proc/self/task"):  # threads started before us (none, usually)
        os.sched_setaffinity(int(tid), {cpu})
    logging.getLogger(who).info("pinned to CPU %d (shared-core real time: busy-wait, no sleep)", cpu)


def check_cpu(cpu: int) -> None:
    """ValueError (one line) unless this process may run on CPU `cpu`."""
    allowed = sorted(os.sched_getaffinity(0))
    if cpu not in allowed:
        raise ValueError(f"--cpu {cpu}: not one of this machine's usable CPUs {allowed}")


def set_realtime_priority(priority: int, who: str) -> bool:
    """Best effort: SCHED_FIFO at `priority` (1..99) for this process, for paced (real-time) runs.

    Why: on a loaded machine a normal-priority process waits for a core behind other work, and
    that wait is the tick lateness. Needs root or CAP_SYS_NICE; otherwise it logs and returns
    False. The loops sleep between exchanges and spin only briefly, and Linux's RT throttling
    keeps 5 % of each core for everything else.
    """
    if priority <= 0:
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(min(priority, 99)))
    except (PermissionError, AttributeError, OSError) as e:
        logging.getLogger(who).warning("real-time priority %d not available (%s); running at "
                                       "normal priority", priority, e)
        return False
    logging.getLogger(who).info("running with SCHED_FIFO priority %d", priority)
    return True


#: prctl(2) option that sets the calling thread's timer slack [ns]
PR_SET_TIMERSLACK = 29


def tight_timer_slack(who: str, slack_ns: int = 1000) -> bool:
    """Best effort: this thread's timer slack to `slack_ns` (Linux; default 50 µs), for paced loops.

    Why: a paced loop that sleeps to each release time (instead of busy-waiting the last 0.3 ms,
    15 % of a core at 500 Hz) wakes up to the slack late on top of the wake-up itself: with
    50 µs, every release would be 50 µs or more late, and jitter with it. Returns False where
    prctl is not available.
    """
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        ok = libc.prctl(PR_SET_TIMERSLACK, ctypes.c_ulong(slack_ns), 0, 0, 0) == 0
    except (OSError, AttributeError):
        ok = False
    if ok:
        logging.getLogger(who).debug("timer slack %d ns", slack_ns)
    return ok
