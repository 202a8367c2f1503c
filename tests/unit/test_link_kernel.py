"""The batched sweep's simulator link on arrays (`sweep_batched.link_measurement`) is the real
codec's arithmetic: each world's sample equals what `MeasurementEncoder` → `MeasurementDecoder`
make of that state, bit for bit; the compiled form (`link_kernel.link_io`) equals the numpy one."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from simlink.measurement import LinkMeasurement, MeasurementDecoder, MeasurementEncoder
from sitl_tools import link_kernel
from sitl_tools.sweep_batched import _euler_q, link_measurement


def _states(n: int = 64) -> np.ndarray:
    rng = np.random.default_rng(7)
    x = np.empty((13, n))
    x[0:3] = rng.normal(0.0, 3.0, (3, n))
    x[3:6] = rng.normal(0.0, 2.0, (3, n))
    q = rng.normal(size=(4, n))
    q[:, 0] = (math.cos(0.7), 0.0, math.sin(0.7), 0.0)  # θ = 1.4 rad, near the gimbal lock
    q[:, 1] = (1.0, 0.0, 0.0, 0.0)
    x[6:10] = q / np.linalg.norm(q, axis=0)
    x[10:13] = rng.normal(0.0, 1.0, (3, n))
    return x


def test_the_array_form_is_the_codec():
    x = _states()
    pos, vel, eta, rates, _q = link_measurement(x)
    enc, dec = MeasurementEncoder(), MeasurementDecoder(LinkMeasurement)
    phi, th, psi = _euler_q(x[6], x[7], x[8], x[9])
    for k in range(x.shape[1]):
        s = SimpleNamespace(t=0.5, pos=tuple(x[0:3, k]), vel=tuple(x[3:6, k]),
                            euler=(phi[k], th[k], psi[k]), rates=tuple(x[10:13, k]))
        m = dec.decode(enc.encode(500_000 + k, s, (0.0, 0.0, 9.8), (0.0, 0.0, 0.0), 1.0, force_state=True))
        assert m is not None and m.state_fresh
        assert m.pos == tuple(pos[:, k]) and m.vel == tuple(vel[:, k]), k
        assert m.euler == tuple(eta[:, k]) and m.rates == tuple(rates[:, k]), k
    assert not np.array_equal(pos, x[0:3])  # float32 on the wire: not the double state


@pytest.mark.skipif(not link_kernel.AVAILABLE, reason="numba not installed (pip install '.[batch]')")
def test_the_compiled_form_gives_the_same_bits():
    x = _states()
    n = x.shape[1]
    meas, xm, teul = np.empty((12, n)), np.empty((13, n)), np.empty((3, n))
    link_kernel.link_io(x, meas, xm, teul)
    pos, vel, eta, rates, q = link_measurement(x)
    assert np.array_equal(meas, np.concatenate([pos, vel, eta, rates]))
    assert np.array_equal(teul, np.array(_euler_q(x[6], x[7], x[8], x[9])))
    assert np.array_equal(xm, np.concatenate([pos, vel, q[0:2], -q[2:4], rates]))
