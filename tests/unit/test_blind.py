"""The blind descent's landed test against a vertical point mass (autopilot/commander/blind.py)."""

from __future__ import annotations

import pytest

from autopilot.commander.blind import BlindConfig, BlindDescent
from autopilot.commander.gyro_bias import GyroBias

G = 9.81
DT = 0.002  # the control tick
BARO_EVERY = 10  # 50 Hz barometer


def _descend(vz: float, h0: float = 3.0, seconds: float = 60.0) -> tuple[float | None, float | None]:
    """(time of touchdown, time landed) of a descent from a hover at h0 [m], mass 1 kg: in the
    air the accelerometer reads the thrust over the mass, on the ground g (the ground carries it)."""
    bd = BlindDescent(hover_thrust=G, g=G)
    bd.start(0.0, (0.0, 0.0, 0.0), 0.0, BlindConfig(vz=vz))
    h, v, f = h0, 0.0, G
    touchdown = None
    for k in range(int(seconds / DT)):
        t = k * DT
        tz, *_ = bd.step(t, (0.0, 0.0, 0.0), (0.0, 0.0, f), h, k % BARO_EVERY == 0)
        if bd.landed:
            return touchdown, t
        if touchdown is None:
            v += (tz - G) * DT
            h += v * DT
            f = tz
            if h <= 0.0:
                h, v, f, touchdown = 0.0, 0.0, G, t
    return touchdown, None


@pytest.mark.parametrize("vz", [0.1, 0.2, 0.5, 1.0])
def test_landed_only_after_the_touchdown(vz):
    """A slow FS_BLIND_VZ (0.1 m/s) asks for a thrust within 2 % of hover: at the start, the
    climb rate still ≈ 0, it read as resting and disarmed 3 m up; landed only on the ground now."""
    touchdown, landed = _descend(vz)
    assert touchdown is not None, f"never reached the ground at {vz} m/s"
    assert landed is not None and landed > touchdown, (touchdown, landed)
    assert landed - touchdown < 6.0, (touchdown, landed)


def test_the_gyro_bias_of_the_good_measurements_is_taken_out():
    """A turn-on gyro bias of 0.75°/s integrated for 30 s is 22° of believed-level tilt (a GPS-off
    descent flew 900 m away); the bias the good measurements implied (gyro − Ω) is subtracted."""
    bias = (0.002, 0.013, -0.004)
    tracker = GyroBias()
    for k in range(5000):  # 10 s of good measurements: the vehicle level and still
        tracker.update(k * DT, bias, (0.0, 0.0, 0.0))
    tracker.update(10.0, (float("nan"),) * 3, (0.0, 0.0, 0.0))  # a non-finite sample is not taken in
    assert tracker.bias == pytest.approx(bias)
    bd = BlindDescent(hover_thrust=G, g=G)
    bd.start(10.0, (0.0, 0.0, 0.0), 0.0, BlindConfig(), tracker.bias)
    for k in range(15000):  # 30 s blind, the vehicle held level (the gyro reads its bias only)
        _, a_phi, a_theta, _ = bd.step(10.0 + k * DT, bias, (0.0, 0.0, G), 3.0, k % BARO_EVERY == 0)
    assert abs(bd.euler[0]) < 1e-6 and abs(bd.euler[1]) < 1e-6
    assert abs(a_phi) < 1e-4 and abs(a_theta) < 1e-4
