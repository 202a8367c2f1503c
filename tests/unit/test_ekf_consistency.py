"""The EKF's GPS position error states (ekf_core b_p, EKF2_GPS_B_TAU) and the NEES bounds
(sitl_tools.consistency): a receiver whose error is correlated over a minute, fused as white
noise, makes the filter report centimetres while it is metres off; with the states its σ is
true (docs/estimation.md, "Consistency").

The Monte Carlo here is the filter core alone, at rest: the position fixes carry a first-order
Gauss–Markov error (τ 60 s, σ 2.06 m, the `field` receiver's correlated part above PX4's 0.5 m
floor) plus white noise, the velocity fixes white noise of the σ the filter is told, as the simulator's receiver draws
them (vehicle_sim/gps.py): the model matches, so the NEES must average 2 (horizontal). The closed-loop figures are bench/estimator_seeds.py --nees's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.estimation.ekf_core import GB, PO, VE, ErrorStateEkf, G
from autopilot.estimation.params import EkfSettings
from sitl_tools.consistency import bounds

TAU, SIG_B, SIG_W, SIG_V = 60.0, 2.06, 0.5, 0.3
RATE = 10.0  # fixes per second, one prediction per fix


def _filter(tau: float) -> ErrorStateEkf:
    kf = ErrorStateEkf()
    kf.gps_b_tau = tau
    kf.initialise(0.0, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, sig_att=0.01,
                  sig_pos=(2.12, 2.12, 2.12), sig_vel=0.3, sig_bg=1e-4, sig_ba=1e-3, sig_bb=0.01)
    return kf


def _run(seed: int, tau: float, seconds: float = 150.0) -> tuple[float, float]:
    """(time-averaged horizontal position NEES (2 dof) after the first 50 s, mean σ_x [m])."""
    rng = np.random.default_rng(seed)
    kf = _filter(tau)
    dt = 1.0 / RATE
    a = math.exp(-dt / TAU)
    g = rng.normal(0.0, SIG_B, 2)  # the receiver's correlated error, from its stationary law
    var_b = SIG_B ** 2 if tau > 0.0 else 0.0
    r = SIG_W ** 2 if tau > 0.0 else SIG_W ** 2 + SIG_B ** 2  # white: the whole eph
    n = int(seconds * RATE)
    nees, sig = [], []
    for k in range(n):
        kf.predict((0.0, 0.0, 0.0), (0.0, 0.0, G * dt), dt)  # at rest: the IMU reads −g
        g = a * g + math.sqrt(1.0 - a * a) * SIG_B * rng.normal(0.0, 1.0, 2)
        z = g + SIG_W * rng.normal(0.0, 1.0, 2)
        kf.set_gps_bias(var_b, 0.0)
        p, bp = kf.p, kf.bp
        for i in range(2):
            kf.fuse(((PO + i, 1.0), (GB + i, 1.0)), z[i] - p[i] - bp[i], r, 5.0, force=True)
        for i in range(3):
            kf.fuse(((VE + i, 1.0),), SIG_V * rng.normal() - kf.v[i], SIG_V ** 2, 5.0, force=True)
        kf.inject()
        if k >= int(50.0 * RATE):
            e = np.array(kf.p[:2])  # the truth is the origin
            nees.append(float(e @ np.linalg.solve(kf.P[PO:PO + 2, PO:PO + 2], e)))
            sig.append(math.sqrt(kf.P[PO, PO]))
    return float(np.mean(nees)), float(np.mean(sig))


def test_bounds_are_the_chi2_quantiles_of_the_mean():
    lo, hi = bounds(20)
    assert lo == pytest.approx(40.48 / 20, abs=0.01) and hi == pytest.approx(83.30 / 20, abs=0.01)
    lo1, hi1 = bounds(1)
    assert lo1 == pytest.approx(0.216, abs=1e-3) and hi1 == pytest.approx(9.348, abs=1e-3)


def test_correlated_receiver_error_makes_the_white_filter_overconfident_and_the_states_true():
    seeds = range(1, 9)
    lo, hi = bounds(len(seeds), dof=2)
    with_states = [_run(s, TAU) for s in seeds]
    white = [_run(s, 0.0) for s in (1, 2)]
    m_states = float(np.mean([x[0] for x in with_states]))
    m_white = float(np.mean([x[0] for x in white]))
    assert lo <= m_states <= hi, (m_states, (lo, hi), with_states)
    assert m_white > 5.0 * hi, (m_white, white)  # centimetres reported, metres off
    # the σ the states report is of the receiver's correlated error (less than it: the fixes
    # of the last minutes are averaged), the white filter's a small fraction of it
    s_states, s_white = np.mean([x[1] for x in with_states]), np.mean([x[1] for x in white])
    assert s_states > 0.4 * SIG_B and s_states > 5.0 * s_white, (s_states, s_white)


def test_bias_states_stay_out_without_a_correlated_part():
    kf = _filter(TAU)
    for _ in range(50):
        kf.predict((0.0, 0.0, 0.0), (0.0, 0.0, G * 0.1), 0.1)
        kf.set_gps_bias(0.0, 0.0)  # eph at or below the floor (an RTK fix): all white
        kf.fuse(((PO, 1.0), (GB, 1.0)), 0.3 - kf.p[0], 0.01, 5.0, force=True)
        kf.inject()
    assert not np.any(kf.P[GB:GB + 3, :]) and not np.any(kf.P[:, GB:GB + 3])
    assert kf.bp == (0.0, 0.0, 0.0)


def test_reset_to_a_fix_moves_the_error_into_the_position_and_keeps_p_positive():
    kf = _filter(TAU)
    kf.set_gps_bias(4.0, 9.0)
    kf.bp = (1.0, -2.0, 3.0)
    kf.reset_position((5.0, 6.0), None, math.sqrt(4.25), math.sqrt(9.25))
    kf.reset_gps_bias(True, False)
    assert kf.bp == (0.0, 0.0, 3.0)
    P = kf.P
    assert P[GB, GB] == pytest.approx(4.0) and P[PO, GB] == pytest.approx(-4.0)
    assert P[GB + 2, GB + 2] == pytest.approx(9.0)  # height not reset: its state kept
    assert np.min(np.linalg.eigvalsh(P)) > -1e-9
    kf.reset_mag((0.2, 0.0, 0.4), 0.05, (0.0, 0.0, 0.0), 0.01)  # the field reset leaves b_p alone
    assert P is kf.P and kf.P[GB, GB] == pytest.approx(4.0)


def test_the_time_constant_is_a_parameter_with_an_off_value():
    assert EkfSettings().gps_b_tau == 60.0
    from autopilot.estimation import define_estimator_params
    from autopilot.params import ParamRegistry

    reg = ParamRegistry()
    define_estimator_params(reg)
    reg.set("EKF2_GPS_B_TAU", 0.0)
    assert EkfSettings.from_registry(reg).gps_b_tau == 0.0
