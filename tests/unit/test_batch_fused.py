"""The fused FTDO loop (coaxbatch/fused_kernel.py, docs/batch.md#figures) flies the same bits as
the stepwise numba loop it replaces: the disturbance schedule's port equals the numpy schedule
element by element, and a flight across block boundaries with every disturbance and a world
touching the ground leaves the same states, actuators, battery, estimates and schedule. The
scalar-core equality of the fused loop is tests/unit/test_batch_equality.py's numba test."""

from __future__ import annotations

import numpy as np
import pytest
from support.batch_equality import configs, schedule

from coaxbatch import BatchController, BatchPlant, fused_kernel
from coaxbatch import flight as fl

pytestmark = pytest.mark.skipif(not fused_kernel.AVAILABLE, reason="numba not installed (extra 'batch')")


def test_the_compiled_schedule_equals_the_numpy_schedule_for_every_element():
    from coaxbatch.disturbances import GUST_BLOCK, BatchDisturbances
    from vehicle_sim.disturbances import parse_disturbances
    from vehicle_sim.schema import Node

    n, dt = 3, 0.001
    roots = [Node.root({"disturbances": schedule(k)}) for k in range(n)]

    def batch() -> BatchDisturbances:
        return BatchDisturbances([parse_disturbances(r, 1.0 + 0.1 * k, k, dt) for k, r in enumerate(roots)],
                                 roots, list(range(n)))

    want, got = batch(), batch()
    kind, off, cont, dp = got.packed()
    steps = 120  # past every onset, window start and end
    gu = np.array([g.u for g in got.gusts])
    acc = np.zeros((12, n))
    nonzero = np.zeros(12, dtype=bool)
    for j in range(steps):
        t = j * dt + 0.5 * dt
        want.advance()
        ref = want.evaluate(t)
        if got.gusts[0]._i >= GUST_BLOCK:  # the fused loop's refill (flight.fly_fused)
            for g in got.gusts:
                g._refill()
        fused_kernel._schedule(t, 3 * got.gusts[0]._i, kind, off, cont, dp, gu, got.gbuf, acc)
        for g in got.gusts:
            g._i += 1
        assert np.array_equal(acc, ref), j
        nonzero |= (ref != 0.0).any(axis=1)
    assert nonzero.all()  # every row of the accumulator was exercised
    assert np.array_equal(gu, np.array([g.u for g in want.gusts]))


def test_the_fused_loop_flies_the_stepwise_loops_bits_across_blocks():
    """Four worlds (one touching the ground) for 2.3 s: blocks of FUSED_BLOCK steps, the calls cut
    where the gusts' blocks of normals end (GUST_BLOCK), through the force profile's first onset
    (1.0 s); the fused path is the one taken."""
    cfgs = configs()
    steps = 2300
    runs = []
    for fused in (False, True):
        plant = BatchPlant(cfgs, backend="numba")
        ctl = BatchController(fl.controllers("ftdo", cfgs), backend="numba")
        assert fl._fusable(plant, [(ctl, slice(0, plant.n))])
        xs = fl.fly_batch(plant, ctl, 3, fl.circle(), fused=fused)  # an odd start: ticks stay on the loop's phase
        xs2 = fl.fly_batch(plant, ctl, steps, fl.circle(), fused=fused)
        runs.append((np.concatenate([xs, xs2]), plant, ctl))
    (a, pa, ca), (b, pb, cb) = runs
    assert np.array_equal(a, b)
    assert np.abs(a[-1] - a[0]).max() > 0.1 and a[:, 2, -1].min() < -0.005  # it flew; the last world touched down
    for name in ("aw1", "aw2", "adx", "ady", "cw1", "cdy", "hw2", "hdx", "charge", "consumed_mah", "voltage",
                 "current", "fext", "text", "air", "k", "t", "terminated"):
        assert np.array_equal(getattr(pa, name), getattr(pb, name)), name
    assert np.array_equal(np.array(pa.wr_end), np.array(pb.wr_end))
    assert np.array_equal(pa.gnd.arrays.cf, pb.gnd.arrays.cf, equal_nan=True) and np.array_equal(pa.gnd.arrays.ci, pb.gnd.arrays.ci)
    assert np.array_equal(ca.theta1, cb.theta1) and np.array_equal(ca.theta2, cb.theta2)
    assert np.array_equal(ca._ks, cb._ks) and ca._t_last == cb._t_last
    assert np.array_equal(ca.last.omega1, cb.last.omega1) and np.array_equal(ca.last.mask, cb.last.mask)
    assert pa.impact_speed(3) == pb.impact_speed(3) > 1.0


def test_a_batch_the_fused_loop_cannot_fly_takes_the_stepwise_loop():
    cfgs = configs()
    plant = BatchPlant(cfgs, backend="numba")
    half = BatchController(fl.controllers("ftdo", cfgs[:2]), backend="numba")
    assert not fl._fusable(plant, [(half, slice(0, 2))])  # a slice of the worlds
    numpy_ctl = BatchController(fl.controllers("ftdo", cfgs))
    assert not fl._fusable(plant, [(numpy_ctl, slice(0, plant.n))])  # the numpy tick
    assert not fl._fusable(BatchPlant(cfgs), [(BatchController(fl.controllers("ftdo", cfgs), backend="numba"),
                                               slice(0, 4))])  # the numpy plant
