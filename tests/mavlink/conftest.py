"""Fixtures shared by the MAVLink tier: a vehicle on the in-process harness with one client."""

from __future__ import annotations

import pytest
from support.mavlink_harness import connect


@pytest.fixture
def vehicle(tmp_path):
    """(vehicle, client): the harness vehicle and a ground-station client that heard it."""
    v, (c,) = connect(tmp_path)
    c.recv("HEARTBEAT", 3)
    yield v, c
    c.close()
    v.stop()
