"""Closed-loop tests (issue 3): the paper's cases with the simulator core in one process.

1 kHz physics, 500 Hz control with ZOH, our actuators (docs/model.md#actuators-ours), J_true = 1.5 J, ξ(0) = [0, 0, 0.5],
ψ(0) = 0.3, set-point [1, 1, 1]; normalized disturbances unless `physical`. Each flight runs once
per module (fixture); `-s` prints the RMS table.
"""

from __future__ import annotations

import math

import pytest
from support.closed_loop import FlightResult, fly

from autopilot.control import CONTROLLER_NAMES

pytestmark = pytest.mark.slow  # a 60 s flight per case and controller, in the module fixture

FLIGHTS = [("ftdo", "b"), ("none", "b"), ("ftdo", "c"), ("ftdo", "physical")] + [
    (n, "b") for n in CONTROLLER_NAMES if n not in ("ftdo", "none")]


@pytest.fixture(scope="module")
def flights() -> dict[tuple[str, str], FlightResult]:
    out = {key: fly(key[0], key[1], t_final=60.0, record_every=5) for key in FLIGHTS}
    print("\ncontroller case  RMS 15–60 s x / y / z [mm]   peak after 10 s [m]")
    for (name, case), r in out.items():
        rms = r.rms(15.0, 60.0)
        print(f"{name:10s} {case:8s} " + " / ".join(f"{1000 * v:8.1f}" for v in rms)
              + f"   {r.peak(10.0, 60.0):.3f}"
              + (f"  DIVERGED at {r.t_end:.2f} s" if r.diverged else ""))
    return out


def test_case_b_ftdo_within_2cm(flights):
    r = flights[("ftdo", "b")]
    assert not r.diverged and r.t_end == pytest.approx(60.0)
    rms = r.rms(15.0, 60.0)
    assert all(v <= 0.02 for v in rms), rms
    assert r.peak(10.0, 60.0) < 0.5
    assert r.held_ticks == 0 and r.limit_violations == 0


def test_case_b_ftdo_estimates_the_force(flights):
    """ϑ1 converges to the lumped F̄ext (the paper's force profile dominates it)."""
    r = flights[("ftdo", "b")]
    for i in range(3):
        errs = [th[i] - fb[i] for t, th, fb in zip(r.t, r.theta1, r.fbar, strict=True)
                if 45.0 <= t <= 60.0]
        rms = math.sqrt(sum(e * e for e in errs) / len(errs))
        amp = max(abs(fb[i]) for t, fb in zip(r.t, r.fbar, strict=True) if 45.0 <= t <= 60.0)
        assert amp > 0.3  # the disturbance is on in this window
        assert rms < 0.1 * amp, (i, rms, amp)


def test_case_a_is_at_least_5x_worse(flights):
    a = flights[("none", "b")].rms(15.0, 60.0)
    b = flights[("ftdo", "b")].rms(15.0, 60.0)
    assert not flights[("none", "b")].diverged
    for i in range(3):
        assert a[i] >= 5.0 * b[i], (i, a, b)


def test_case_c_noise_bounded(flights):
    r = flights[("ftdo", "c")]
    assert not r.diverged and r.t_end == pytest.approx(60.0)
    rms = r.rms(15.0, 60.0)
    assert all(v <= 0.05 for v in rms), rms
    assert r.limit_violations == 0


def test_physical_moments_raise_saturation_flags(flights):
    """0.3/0.3/0.5 N·m exceeds the swashplate authority: the mixer reports saturation from the
    onset (10 s) instead of issuing impossible commands; every command stays within the limits."""
    r = flights[("ftdo", "physical")]
    assert r.first_saturation is not None and r.first_saturation >= 10.0
    assert r.sat_roll_pitch_ticks > 0
    assert r.limit_violations == 0
    assert all(math.isfinite(v) for c in r.commands for v in c)


@pytest.mark.parametrize("name", [n for n in CONTROLLER_NAMES if n not in ("ftdo", "none")])
def test_every_baseline_flies_case_b(flights, name):
    r = flights[(name, "b")]
    assert not r.diverged and r.t_end == pytest.approx(60.0), name
    assert r.limit_violations == 0
    assert all(math.isfinite(v) for v in r.rms(15.0, 60.0))
