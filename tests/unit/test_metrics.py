"""Metrics (sitl_tools.metrics) on synthetic tables whose answers are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl_tools.metrics import compute_metrics, settling_time
from sitl_tools.scenario import MetricsSpec

N = 1001  # t = 0, 0.01, …, 10 s


def _table(ex, ey, ez, roll=0.0, pitch=0.0, sat_every=0, truth=True):
    t = [0.01 * k for k in range(N)]
    cols = {"t": t}
    ref = (1.0, 2.0, 3.0)
    errs = (ex, ey, ez)
    for i, a in enumerate("xyz"):
        cols[f"ref_pos_{a}"] = [ref[i]] * N
        e = [errs[i](tk) for tk in t]
        key = "true_pos" if truth else "pos"
        cols[f"{key}_{a}"] = [ref[i] + v for v in e]
        if truth:  # a measured position that is off by noise must not be what is scored
            cols[f"pos_{a}"] = [ref[i] + v + 0.5 for v in e]
    cols["true_roll" if truth else "roll"] = [roll] * N
    cols["true_pitch" if truth else "pitch"] = [pitch] * N
    for c in ("sat_thr_hi", "sat_thr_lo", "sat_pitch", "sat_yaw"):
        cols[c] = [0] * N
    cols["sat_roll"] = [1 if sat_every and k % sat_every == 0 else 0 for k in range(N)]
    return cols


def test_rms_max_and_window_use_the_true_position():
    # e_x = 0.02 sin(2π t): RMS 0.02/√2 over whole periods; e_y constant 0.01; e_z a 1 m spike
    # outside the window only
    cols = _table(lambda t: 0.02 * math.sin(2 * math.pi * t), lambda t: 0.01,
                  lambda t: 1.0 if t < 1.0 else 0.0)
    m = compute_metrics(cols, MetricsSpec((2.0, 10.0)), has_estimates=False)
    assert m["rms_error_m"][0] == pytest.approx(0.02 / math.sqrt(2), rel=2e-3)
    assert m["rms_error_m"][1] == pytest.approx(0.01)
    assert m["rms_error_m"][2] == 0.0
    assert m["max_error_m"] == pytest.approx(math.hypot(0.02, 0.01), rel=1e-3)
    assert m["max_error_axes_m"][0] == pytest.approx(0.02, rel=1e-3)
    assert m["diverged"] is False and m["disturbance_estimate_rms"] is None
    assert m["ticks"] == N and m["sim_time_s"] == pytest.approx(10.0)


def test_settling_time_is_the_last_exit_from_the_band():
    # ‖e‖ = e^{−t}: inside 0.05 from t = ln 20 ≈ 2.996 s on
    cols = _table(lambda t: math.exp(-t), lambda t: 0.0, lambda t: 0.0)
    m = compute_metrics(cols, MetricsSpec((5.0, 10.0), settle_band=0.05))
    assert m["settling_time_s"] == pytest.approx(math.log(20.0), abs=0.011)
    # leaving the band again at 8 s moves the settling time past it
    cols2 = _table(lambda t: math.exp(-t) + (0.2 if 8.0 <= t < 8.5 else 0.0), lambda t: 0.0,
                   lambda t: 0.0)
    assert compute_metrics(cols2, MetricsSpec((5.0, 10.0)))["settling_time_s"] == pytest.approx(8.5, abs=0.011)
    # never inside: None
    assert settling_time(np.array([0.0, 1.0]), np.array([1.0, 1.0]), 0.05) is None


def test_tilt_saturation_and_divergence():
    cols = _table(lambda t: 0.0, lambda t: 0.0, lambda t: 0.0, roll=0.3, pitch=0.4, sat_every=4)
    m = compute_metrics(cols, MetricsSpec((0.0, 10.0)), stopped="")
    assert m["max_tilt_rad"] == pytest.approx(math.acos(math.cos(0.3) * math.cos(0.4)))
    assert m["saturation_fraction"] == pytest.approx(251 / N)
    m2 = compute_metrics(cols, MetricsSpec((0.0, 10.0)), stopped="diverged at t=3 s")
    assert m2["diverged"] is True and m2["settling_time_s"] is None
    cols["true_pos_x"][500] = math.nan
    assert compute_metrics(cols, MetricsSpec((0.0, 10.0)))["diverged"] is True


def test_disturbance_estimate_rms_against_the_injected_truth():
    cols = _table(lambda t: 0.0, lambda t: 0.0, lambda t: 0.0)
    t = cols["t"]
    for i, a in enumerate("xyz"):
        cols[f"fbar_{a}"] = [math.sin(0.1 * tk) for tk in t]
        cols[f"theta1_{a}"] = [math.sin(0.1 * tk) + 0.1 * (i + 1) for tk in t]  # constant offsets
        cols[f"gbar_{a}"] = [0.0] * N
        cols[f"theta2_{a}"] = [0.3 * math.sin(2 * math.pi * tk) for tk in t]
    m = compute_metrics(cols, MetricsSpec((0.0, 10.0)), wall_time=2.0)
    est = m["disturbance_estimate_rms"]
    assert est["force_mps2"] == pytest.approx([0.1, 0.2, 0.3])
    assert est["moment_radps2"] == pytest.approx([0.3 / math.sqrt(2)] * 3, rel=2e-3)
    assert m["realtime_factor"] == pytest.approx(5.0)


def test_a_plain_flight_log_is_scored_on_the_measured_position():
    cols = _table(lambda t: 0.03, lambda t: 0.0, lambda t: 0.0, truth=False)
    m = compute_metrics(cols, MetricsSpec((0.0, 10.0)))
    assert m["rms_error_m"][0] == pytest.approx(0.03)
    assert m["disturbance_estimate_rms"] is None
