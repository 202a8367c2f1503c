"""The issue's bound in full: world k of a batch flies as the scalar core for 20 s, for every
controller (docs/batch.md#equality). The fast tier's test_batch_equality.py flies the same
worlds for 2 s; this is the long flight (15 scalar flights of 20 s, pure Python: tens of
seconds), so it is marked slow and left out of the quick check, not out of CI."""

from __future__ import annotations

import pytest
from support.batch_equality import WORLDS, batch_all, batch_numba_ftdo, check_flights, scalar

from autopilot.control import CONTROLLER_NAMES
from coaxbatch import kernel

STEPS = 20_000  # 20 s at 1 kHz


@pytest.fixture(scope="module")
def batch_flight():
    return batch_all(STEPS)


@pytest.mark.slow
@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_world_k_of_the_batch_flies_as_the_scalar_core_for_20_s(batch_flight, name):
    xs, plant = batch_flight
    check_flights(xs, plant, scalar(name, STEPS), CONTROLLER_NAMES.index(name) * WORLDS, name, 0.3)


@pytest.mark.slow
@pytest.mark.skipif(not kernel.AVAILABLE, reason="numba not installed (the optional extra 'batch')")
def test_the_compiled_plant_and_ftdo_tick_fly_as_the_scalar_core_for_20_s():
    xs, plant = batch_numba_ftdo(STEPS)
    check_flights(xs, plant, scalar("ftdo", STEPS), 0, "ftdo (numba)", 0.3)
