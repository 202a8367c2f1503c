"""Process tuning shared by the serving loops of both sides (`coax-sim`, `coax-autopilot`, the
one-process runner). Here because `vehicle_sim` is the package both sides may import."""

from __future__ import annotations

import contextlib
import gc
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
