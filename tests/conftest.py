"""The test tiers, by directory (see docs/architecture.md#tests):

- ``unit/``: pure functions and objects, flights of a few simulated seconds at most;
- ``closed_loop/``: in-process flights (controller, commander, failsafe on the simulator);
- ``mavlink/``: the MAVLink services in-process through ``support.mavlink_harness``, real UDP;
- ``sitl/``: tests that start processes (coax-sim, coax-autopilot, coax-sitl, coax-gcs, MAVSDK,
  MAVProxy, forked writers) or fly in real time.

Every test under ``sitl/`` gets the ``sitl`` marker here, so ``python -m pytest -m "not sitl"``
is the fast tier and ``python -m pytest -m sitl`` the process tier.

A second marker, ``slow``, set by decorator (``@pytest.mark.slow``), tags the in-process flights
of tens of simulated seconds (the paper's 60 s cases, the long commander and failsafe flights,
the fuzz, the flight through 20 % loss): they keep the ``not sitl`` tier far above a minute, so
``python -m pytest -m "not sitl and not slow"`` is the quick check while working; ``not sitl``
still excludes only the sitl tier. A third, ``realtime`` (set per file, ``pytestmark``), tags a
file whose figures hang on the wall clock: in a parallel run it runs with at most one other
file beside it (``support.realtime``). Shared helpers live in the package ``support`` (tests/
is on the path through pyproject's ``pythonpath``); no test module imports another.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from support import realtime

SITL_DIR = Path(__file__).resolve().parent / "sitl"


def pytest_configure(config: pytest.Config) -> None:
    realtime.register(config)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if SITL_DIR in Path(str(item.path)).resolve().parents:
            item.add_marker(pytest.mark.sitl)
