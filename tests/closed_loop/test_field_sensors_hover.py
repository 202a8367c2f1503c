"""A hover on the `field` sensors (docs/model.md#field-sensors) with the EKF in the loop: the
M8-class GPS with its correlated error and multipath, vibration, scale / cross-axis errors,
soft iron and current interference, the barometer's prop-wash. What is asserted is that the
vehicle flies, the estimate stays finite and near the truth within the receiver's figures; how
well the filter does on these sensors (its σ against its error) is the estimator's issue-29
work, recorded here as a figure, not tuned away in the sensors."""

from __future__ import annotations

import math

import pytest
from support.flight import Flight

from autopilot.commander import FlightMode

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("gps", ["field", "field_rtk"])
def test_hover_on_field_sensors_stays_finite_and_flies(gps):
    f = Flight({"sensors": {"suite": "field", "gps": gps}}, estimator="ekf")
    c = f.cmdr
    f.run(1.8)
    assert c.arm().accepted, f.events[-3:]
    assert c.takeoff(2.0).accepted
    f.until(lambda: c.mode is FlightMode.HOLD, 30.0)
    err, alt, hor, finite = [], [], [], []

    def each(fl: Flight) -> None:
        m, p = fl.ap.measurement, fl.sim.pos
        finite.append(all(math.isfinite(v) for v in (*m.pos, *m.vel, *m.euler, *m.rates)))
        err.append(math.hypot(m.pos[0] - p[0], m.pos[1] - p[1]))
        alt.append(p[2])
        hor.append(math.hypot(p[0], p[1]))

    f.run(15.0, each=each)
    es = f.ap.estimator.status
    assert all(finite) and not es.diverged and f.sim.crash == ""
    assert c.mode is FlightMode.HOLD and c.armed
    assert 1.0 < min(alt) and max(alt) < 3.0, (min(alt), max(alt))  # the baro's prop-wash: ≈ 0.35 m low
    lim = 3.0 * 2.5 if gps == "field" else 0.5  # the receiver's CEP × 3 / RTK with float episodes
    assert max(hor) < lim and max(err) < lim, (max(hor), max(err))
