"""The batched core (coaxbatch) equals the scalar core it batches (docs/batch.md#equality).

World k of a batch flies beside the scalar `Simulator` + controller + `Mixer` + `control_tick`
fed the same reference and seed: every physics step's 13 state floats agree to 1e-9 relative
(in fact bit for bit on the builds measured), for every controller, with the paper's profiles,
wind and a Dryden gust on, the worlds differing in mass, inertia, rotor coefficients,
disturbance amplitudes, onsets, gust σ and seed. Here (fast tier) for 2 s, which sees the
force profile's and the moment profile's onsets and the gust; the same check for 20 s is
tests/closed_loop/test_batch_equality_20s.py (marked slow). The five controllers' worlds share
one plant (15 worlds), so the physics is stepped once; with numba installed, the compiled plant
and the compiled ftdo tick fly the ftdo worlds against the same scalar flights.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
from support.batch_equality import (
    RTOL,
    WORLDS,
    batch_all,
    batch_numba_ftdo,
    check_flights,
    rel,
    scalar,
    schedule,
)

from autopilot.control import CONTROLLER_NAMES, make_controller
from autopilot.control.types import Reference
from coaxbatch import BatchController, BatchPlant, BatchReference, kernel
from coaxbatch.flight import airframe_of, circle, controllers, fly_batch, world_configs
from vehicle_sim.simulator import Simulator

STEPS = 2000  # 2 s at 1 kHz: past the force profile's x onsets (1.0–1.9 s) and the moment onset (1.5 s)

BACKENDS = ("numpy", "numba") if kernel.AVAILABLE else ("numpy",)


@pytest.fixture(scope="module")
def batch_flight():
    return batch_all(STEPS)


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_world_k_of_the_batch_flies_as_the_scalar_core_for_2_s(batch_flight, name):
    xs, plant = batch_flight
    check_flights(xs, plant, scalar(name, STEPS), CONTROLLER_NAMES.index(name) * WORLDS, name, 0.3)


@pytest.mark.skipif(not kernel.AVAILABLE, reason="numba not installed (the optional extra 'batch')")
def test_the_compiled_plant_and_ftdo_tick_fly_as_the_scalar_core_for_2_s():
    """backend 'numba': the compiled plant step and the compiled ftdo tick (the only compiled
    controller; the compiled plant under other commands: the plant-alone test below)."""
    xs, plant = batch_numba_ftdo(STEPS)
    check_flights(xs, plant, scalar("ftdo", STEPS), 0, "ftdo (numba)", 0.3)


@pytest.mark.parametrize("backend", BACKENDS)
def test_plant_alone_under_commands_that_rate_limit_the_servos_and_drain_the_battery(backend):
    """Rotor actions only: large swashplate steps (the servo's rate limit), the motors' lag,
    gusts and wind; the state and the battery's charge and voltage equal the scalar's."""
    cfgs = world_configs(4)
    for c in cfgs:
        c["battery"] = {"capacity_mah": 10.0, "initial_charge": 0.1}  # empties: the depleted branch
    plant = BatchPlant(cfgs, backend=backend)
    sims = [Simulator(c) for c in cfgs]
    rng = np.random.default_rng(1)
    got, want = [], []
    for i in range(1000):
        if i % 250 == 0:
            w = rng.uniform(300.0, 520.0, (2, 4))
            d = rng.uniform(-0.3, 0.3, (2, 4))  # beyond δ_max: clamped; big steps: rate-limited
        plant.step(w[0], w[1], d[0], d[1])
        got.append(np.concatenate([plant.x, [plant.charge, plant.voltage, plant.adx, plant.ady]]))
        for s in sims:
            s.step_physical(*(float(v) for v in (*w[:, len(want) % 4], *d[:, len(want) % 4])))
            want.append([*s.s, s.battery.charge, s.battery.voltage, s.act.dx, s.act.dy])
    assert rel(np.array(got).transpose(0, 2, 1).reshape(-1, 17), np.array(want)) <= RTOL
    assert (plant.charge == 0.0).any(), "a battery ran empty"


def _ground_worlds(disturbances: bool) -> list[dict]:
    """Worlds that meet the ground in every way the contact model has."""
    cfgs = world_configs(5, disturbances=disturbances, z0=0.3)
    for c in cfgs:
        c["ground"] = True
    cfgs[1]["initial"]["vel"] = [1.5, -0.5, 0.0]  # lands sliding, then sticks
    cfgs[2]["initial"]["euler"] = [0.6, 0.2, 0.0]  # lands on one side: tips over
    cfgs[3]["initial"]["pos"] = [0.0, 0.0, 1.2]  # falls 1.2 m: an impact crash (> 3 m/s)
    cfgs[4]["initial"]["pos"] = [0.0, 0.0, 0.0]  # starts resting on the ground (asleep)
    return cfgs


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("disturbances", [False, True])
def test_worlds_meeting_the_ground_fly_as_the_scalar_simulator_with_its_contact(backend, disturbances):
    """The ground contact as the scalar has it (docs/batch.md#ground-contact): five worlds with
    rotor commands too weak to hover fall, land, bounce, slide, stick, tip over, crash on
    impact, sleep and, at 2 s, wake and climb
    away at 90 % throttle; every step's state, `landed`, the crash and its time, the contact
    (force ≠ 0) equal the scalar `Simulator`'s (numpy form: each world's scalar `GroundContact`;
    numba: its port, `coaxbatch.contact_kernel`)."""
    cfgs = _ground_worlds(disturbances)
    plant = BatchPlant(cfgs, backend=backend)
    sims = [Simulator(c) for c in cfgs]
    w = np.array([0.3, 0.0, 0.5, 0.0, 0.0]) * plant.wmax
    asleep = [False] * 5
    for i in range(2600):
        ww = w if i < 2000 else 0.9 * plant.wmax
        plant.step(ww, ww, 0.0, 0.0)
        got = plant.x
        for k, s in enumerate(sims):
            s.step_physical(float(ww[k]), float(ww[k]), 0.0, 0.0)
            assert rel(got[:, k], np.array(s.s)) <= RTOL, (i, k)
            asleep[k] |= s.asleep
        assert plant.landed.tolist() == [s.landed for s in sims], i
        assert plant.touched().tolist() == [s.crash != "" or s.contact_force != (0.0, 0.0, 0.0) for s in sims], i
    assert [plant.crash(k) for k in range(5)] == [s.crash for s in sims]
    assert [plant.crash_t(k) for k in range(5)] == [s.crash_t for s in sims]
    assert sims[2].crash == "tip-over" and sims[3].crash.startswith("impact at 4.")
    # (with the gust on, only the lightest worlds rest quietly enough to sleep)
    assert asleep == ([True, True, False, True, True] if not disturbances else [True, False, False, False, True]), asleep
    assert all(s.pos[2] > 0.3 for k, s in enumerate(sims) if k != 2)  # woke and climbed away
    assert not plant.terminated.any()


def test_non_finite_input_holds_that_world_only():
    cfgs = world_configs(2, disturbances=False)
    plant = BatchPlant(cfgs)
    ctl = BatchController(controllers("ftdo", cfgs))
    fly_batch(plant, ctl, 20, circle())
    x = plant.x
    pos = x[0:3].copy()
    pos[0, 1] = np.nan
    before = [a.copy() for a in ctl.law.states()[0]]
    last = ctl.last
    mix = ctl.tick(plant.t, pos, x[3:6], plant.euler(), x[10:13], BatchReference.of(Reference((0.0, 0.0, 20.0))))
    assert ctl.held.tolist() == [False, True]
    assert mix.omega1[1] == last.omega1[1] and mix.delta_cx[1] == last.delta_cx[1]
    assert np.array_equal(ctl.law.obs_t.xh[:, 1], before[0][:, 1])
    assert np.isfinite(mix.omega1).all()


def test_unbatchable_configurations_are_refused_with_the_reason():
    cfgs = world_configs(2)
    other = copy.deepcopy(cfgs)
    other[1]["disturbances"] = other[1]["disturbances"][:2]
    with pytest.raises(ValueError, match="world 1: disturbance schedule"):
        BatchPlant(other)
    rate = copy.deepcopy(cfgs)
    rate[1]["physics_rate_hz"] = 500.0
    with pytest.raises(ValueError, match="same physics step"):
        BatchPlant(rate)
    with pytest.raises(ValueError, match="controllers differ"):
        BatchController([make_controller("ftdo", airframe_of(cfgs[0])), make_controller("pid", airframe_of(cfgs[1]))])
    with pytest.raises(ValueError, match="exact_mixer"):
        BatchController([make_controller("ftdo", airframe_of(cfgs[0]), {"exact_mixer": True})])
    with pytest.raises(ValueError, match="backend must be"):
        BatchPlant(cfgs, backend="jax")
    with pytest.raises(ValueError, match="backend 'numba' is the ftdo controller's"):
        BatchController(controllers("pid", cfgs), backend="numba")
    plant = BatchPlant(cfgs)
    with pytest.raises(ValueError, match="non-finite actuator command in worlds \\[1\\]"):
        plant.step([400.0, np.inf], 400.0, 0.0, 0.0)


def test_every_disturbance_element_evaluates_as_the_scalar_schedule():
    """Steps, ramps, sines, both paper readings and starts, wind and a gust with a named stream:
    the (12, N) accumulator equals each world's scalar `Disturbances.evaluate` at every step."""
    from coaxbatch.disturbances import BatchDisturbances
    from vehicle_sim.disturbances import parse_disturbances
    from vehicle_sim.schema import Node

    n, dt = 3, 0.001
    roots = [Node.root({"disturbances": schedule(k)[:-1]}) for k in range(n)]  # (one gust)
    scalar = [parse_disturbances(r, 1.0 + 0.1 * k, k, dt) for k, r in enumerate(roots)]
    batch = BatchDisturbances([parse_disturbances(r, 1.0 + 0.1 * k, k, dt) for k, r in enumerate(roots)],
                              roots, list(range(n)))
    acc = [0.0] * 12
    for i in range(100):
        t = i * dt + 0.5 * dt
        batch.advance()
        got = batch.evaluate(t)
        for k, d in enumerate(scalar):
            d.advance()
            d.evaluate(t, acc)
            assert got[:, k].tolist() == acc, (i, k)
    assert batch.has_air and batch.has_norm_torque
