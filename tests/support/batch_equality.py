"""World k of a batch beside the scalar core: the flights and the bound shared by the equality
tests (tests/unit/test_batch_equality.py: a short flight per controller in the fast tier;
tests/closed_loop/test_batch_equality_20s.py: the issue's 20 s per controller). Per controller,
three airborne worlds and one that touches down (its ground on, `ground_world`: feet springs,
friction, then the climb away), so the ground contact is checked for every controller."""

from __future__ import annotations

import functools

import numpy as np

from autopilot.control import CONTROLLER_NAMES, make_controller
from coaxbatch import BatchController, BatchPlant
from coaxbatch.flight import (
    airframe_of,
    circle,
    controllers,
    fly_batch,
    fly_batches,
    fly_scalar,
    ground_world,
    world_configs,
)

RTOL = 1e-9
WORLDS = 4  # per controller: three airborne (world_configs), the last touches the ground (ground_world)


def schedule(k: int) -> list[dict]:
    """A disturbance schedule with every element kind and reading, world k's values (the
    schedule tests of test_batch_equality.py and test_batch_fused.py)."""
    f = 0.1 * k
    return [
        {"type": "paper_force", "reading": "physical", "start": "continuous", "onsets": [0.01 + f, 0.02, 0.03]},
        {"type": "paper_moment", "onsets": [0.02, 0.0, 0.05 - f / 4], "amplitude": [0.3 + f, 0.2, 0.1]},
        {"type": "paper_moment", "reading": "physical", "omega": 3.0 + f},
        {"type": "force_step", "value": [1.0, -2.0 + f, 0.5], "t_start": 0.01 * k, "t_end": 0.07},
        {"type": "torque_ramp", "value": [0.01, 0.02 * (1 + k), -0.01], "t_start": 0.02, "duration": 0.03 * k},
        {"type": "force_sine", "amplitude": [0.5, 0.0, 0.2], "offset": [0.1, 0.0, 0.0], "freq_hz": 7.0 + k, "phase": 0.3},
        {"type": "torque_sine", "amplitude": [0.01, 0.01, 0.0], "freq_hz": 2.0, "t_start": 0.04},
        {"type": "wind", "velocity": [2.0, -1.0 + f, 0.0], "t_start": 0.03},
        {"type": "gust", "sigma": [1.0 + f, 0.5, 0.2], "stream": f"g{k}", "t_end": 0.08},
        {"type": "gust", "sigma": [0.3, 0.2 + f, 0.1]},
    ]


def configs() -> list[dict]:
    """One controller's worlds."""
    return [*world_configs(WORLDS - 1), ground_world(1)]


def rel(a: np.ndarray, b: np.ndarray) -> float:
    """max |a − b| / |b| (0 where both are equal, including 0 = 0)."""
    d = np.abs(a - b)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(d == 0.0, 0.0, d / np.abs(b))
    return float(r.max())


@functools.cache
def scalar(name: str, steps: int) -> list[np.ndarray]:
    """The controller's worlds flown by the scalar core, one after the other (once per run)."""
    return [fly_scalar(c, make_controller(name, airframe_of(c)), steps, circle()) for c in configs()]


def batch_all(steps: int) -> tuple[np.ndarray, BatchPlant]:
    """All controllers' worlds in one plant (the physics stepped once), each controller on its slice."""
    cfgs = configs()
    plant = BatchPlant([c for _ in CONTROLLER_NAMES for c in cfgs])
    parts = [(BatchController(controllers(name, cfgs)), slice(i * WORLDS, (i + 1) * WORLDS))
             for i, name in enumerate(CONTROLLER_NAMES)]
    xs = fly_batches(plant, parts, steps, circle())
    assert xs is not None
    return xs, plant


def batch_numba_ftdo(steps: int) -> tuple[np.ndarray, BatchPlant]:
    """backend 'numba': the compiled plant step and the compiled ftdo tick."""
    cfgs = configs()
    plant = BatchPlant(cfgs, backend="numba")
    xs = fly_batch(plant, BatchController(controllers("ftdo", cfgs), backend="numba"), steps, circle())
    assert xs is not None
    return xs, plant


def check_flights(xs: np.ndarray, plant: BatchPlant, want: list[np.ndarray], first: int, what: str,
                  min_y: float) -> None:
    """Every step of worlds first … first + WORLDS − 1 within RTOL of the scalar flights; the
    worlds really differ, and at the end |y| exceeds `min_y` (they fly the circle)."""
    assert not plant.terminated.any()
    for k in range(WORLDS):
        assert rel(xs[:, :, first + k], want[k]) <= RTOL, f"{what} world {k}"
    # the last world touched down (the CoM below its rest height: the feet compressed) in both
    g = first + WORLDS - 1
    assert want[-1][:, 2].min() < -0.005 and xs[:, 2, g].min() < -0.005, f"{what}: no touchdown"
    assert plant.impact_speed(g) > 1.0 and want[-1][-1, 2] > 0.5  # a real touchdown, then the climb
    assert np.abs(want[0][-1] - want[1][-1]).max() > 1e-4 and np.abs(want[1][-1] - want[2][-1]).max() > 1e-4
    assert abs(xs[-1, 1, first]) > min_y
