"""The estimator knows when it is wrong (issue 29): no truth in its output after a rejected
sample, non-finite samples refused and counted, sustained test ratios above 1 are a sensor
fault (docs/estimation.md, "Faults"). Synthetic sensor streams, no simulator."""

from __future__ import annotations

import math
from dataclasses import fields, replace

import pytest
from support.synthetic_sensors import SyntheticSensors, hover_trajectory

from autopilot.estimation import EkfEstimator
from autopilot.estimation.ekf import IMU_HOLD_MAX
from autopilot.estimation.faults import (
    CLEAR_T,
    FAULT_GPS_POS,
    FAULT_MAG,
    InnovationFaults,
)
from autopilot.estimation.params import EkfSettings
from autopilot.estimation.quat import euler_of
from autopilot.geo import GeoOrigin
from autopilot.sensors import SensorInput

ORIGIN = GeoOrigin(47.397742, 8.545594, 488.0)
NAN3 = (math.nan, math.nan, math.nan)
# the simulator's ODOMETRY as the decoder leaves it in every exchange: values no estimate has
TRUTH = {"t": 777.0, "pos": (91.0, 92.0, 93.0), "vel": (4.1, 4.2, 4.3), "euler": (0.71, 0.72, 0.73),
         "rates": (5.1, 5.2, 5.3), "have_state": True, "state_fresh": True}
STATE_FIELDS = ("t", "pos", "vel", "euler", "rates", "have_state")


def _with_truth(m: SensorInput, **over: object) -> SensorInput:
    return replace(m, **{**TRUTH, **over})


def _flat(v: object) -> tuple:
    return tuple(v) if isinstance(v, tuple) else (v,)


def _no_truth_anywhere(out: SensorInput) -> None:
    """No field of the output holds a value of the simulator's state sample."""
    sentinels = {x for k, v in TRUTH.items() if k not in ("have_state", "state_fresh") for x in _flat(v)}
    for f in fields(SensorInput):
        leaked = sentinels.intersection(x for x in _flat(getattr(out, f.name)) if isinstance(x, float))
        assert not leaked, (f.name, getattr(out, f.name))


def _same(a: tuple, b: tuple) -> bool:
    return all((x == y) or (x != x and y != y) for x, y in zip(a, b, strict=True))


def test_no_truth_in_any_field_when_the_first_imu_sample_is_not_finite():
    """Before the filter has started there is no estimate: NaN and have_state False, not the
    ODOMETRY the decoder left in the fields (the loop and the ground station read them)."""
    est = EkfEstimator(EkfSettings(hgt_ref_gps=True), ORIGIN)
    m = next(SyntheticSensors(ORIGIN).samples(0.01))
    out = est.update(_with_truth(m, accel=(math.nan, 0.0, 9.8)))
    assert est.status.imu_rejects == 1 and not est.status.initialised
    _no_truth_anywhere(out)
    assert out.have_state is False and out.t == m.time_usec * 1e-6
    for k in ("pos", "vel", "euler", "rates"):
        assert _same(getattr(out, k), NAN3), k


@pytest.mark.parametrize("bad", ["accel", "gyro"])
def test_no_truth_in_any_field_after_rejected_imu_samples(bad):
    """A held sample (one glitch) and an IMU lost (more than IMU_HOLD_MAX in a row): every
    output field is what the filter had (its output predictor, the last good gyro less the
    estimated bias), never the simulator's state sample."""
    est = EkfEstimator(EkfSettings(hgt_ref_gps=True), ORIGIN)
    stream = SyntheticSensors(ORIGIN).samples(10.0)
    for _ in range(1500):
        est.update(next(stream))
    nan = (math.nan, math.nan, math.nan)
    for k in range(IMU_HOLD_MAX + 5):
        m = next(stream)
        out = est.update(_with_truth(m, **{bad: nan}))
        _no_truth_anywhere(out)
        f, o = est.out, est.kf
        g = est._imu_last[1]  # noqa: SLF001 (the last good gyro sample)
        want = {"t": m.time_usec * 1e-6, "pos": f.p, "vel": f.v, "euler": euler_of(f.q),
                "rates": (g[0] - o.bg[0], g[1] - o.bg[1], g[2] - o.bg[2]),
                "have_state": k < IMU_HOLD_MAX}  # held: an estimate; lost: none
        for name in STATE_FIELDS:
            assert getattr(out, name) == want[name], (k, name)
    assert est.status.imu_rejects == IMU_HOLD_MAX + 5


def test_non_finite_aiding_samples_are_refused_and_counted():
    """A NaN in a GPS velocity, a barometer or a magnetometer sample is refused (nothing NaN
    reaches the filter) and counted per sensor."""
    est = EkfEstimator(EkfSettings(hgt_ref_gps=True), ORIGIN)
    n = {"gps": 0, "baro": 0, "mag": 0}
    for k, m in enumerate(SyntheticSensors(ORIGIN).samples(12.0)):
        if k > 2500 and k % 97 == 0:
            if m.gps_fresh:
                m.gps_vel_nwu = (0.0, math.nan, 0.0)
                n["gps"] += 1
            if m.baro_fresh:
                m.pressure_alt = math.inf
                n["baro"] += 1
            if m.mag_fresh:
                m.mag = (m.mag[0], m.mag[1], math.nan)
                n["mag"] += 1
        out = est.update(m)
    st = est.status
    assert min(n.values()) > 0, n
    assert (st.gps_nonfinite, st.baro_nonfinite, st.mag_nonfinite) == (n["gps"], n["baro"], n["mag"])
    assert all(math.isfinite(x) for x in (*out.pos, *out.vel, *out.euler))
    assert not st.diverged and st.faults == 0


def _mag_step(step_at: float, step: tuple[float, float, float], duration: float,
              settings: EkfSettings) -> tuple[EkfEstimator, float | None, list[float], str]:
    """Hover; from `step_at` the body field offset by `step` [gauss]. (estimator, time the mag
    fault was first flagged, times any fault was flagged before the step, the arming refusal
    then)."""
    est = EkfEstimator(settings, ORIGIN)
    first, early, reason = None, [], ""
    for m in SyntheticSensors(ORIGIN, trajectory=hover_trajectory).samples(duration):
        t = m.time_usec * 1e-6
        if t >= step_at:
            m.mag = (m.mag[0] + step[0], m.mag[1] + step[1], m.mag[2] + step[2])
        est.update(m)
        if est.status.faults:
            if t < step_at:
                early.append(t)
            elif first is None and est.status.faults & FAULT_MAG:
                first = t
                reason = est.status.not_ready_reason()
    return est, first, early, reason


@pytest.mark.parametrize("settings", [EkfSettings(hgt_ref_gps=True),
                                      EkfSettings(hgt_ref_gps=True, fault_t=8.0)],
                         ids=["EST_FAULT_T=2", "EST_FAULT_T=8"])
def test_a_magnetometer_step_the_filter_cannot_explain_is_flagged_within_5_s(settings):
    """A 0.3 G body-field step at 20 s turns the measured heading by ≈ 68°: rejected, flagged
    within 5 s (after EST_FAULT_T of rejection, or at the yaw reset EKF2_RST_TOUT forces,
    whichever comes first), nothing flagged in the 20 s before."""
    est, first, early, reason = _mag_step(20.0, (0.0, 0.3, 0.0), 30.0, settings)
    assert early == []
    assert first is not None and first - 20.0 < 5.0, first
    assert reason == "estimator sensor fault: magnetometer heading"


def test_a_clean_hover_raises_no_fault_over_60_s():
    est, first, early, _ = _mag_step(1e9, (0.0, 0.0, 0.0), 60.0, EkfSettings(hgt_ref_gps=True))
    assert early == [] and est.status.faults == 0
    assert est.status.mag_ratio < 1.0


def test_a_gps_jump_is_a_gps_position_fault():
    syn = SyntheticSensors(ORIGIN, gps_jump=(12.0, (5.0, 0.0, 0.0)))
    est = EkfEstimator(EkfSettings(hgt_ref_gps=True), ORIGIN)
    flagged = None
    for m in syn.samples(16.0):
        est.update(m)
        if flagged is None and est.status.faults & FAULT_GPS_POS:
            flagged = m.time_usec * 1e-6
    assert flagged is not None and 12.0 < flagged < 12.0 + 0.11 + 2.5, flagged


def test_fault_timers():
    """Above 1 for fault_t → faulty; passing for CLEAR_T → cleared; a NaN ratio fails."""
    f = InnovationFaults(2.0)
    for k in range(30):
        f.ratio(FAULT_MAG, 0.1 * k, 1.5)
    assert f.mask == FAULT_MAG
    t0 = 3.0
    f.ratio(FAULT_MAG, t0, 0.5)
    f.ratio(FAULT_MAG, t0 + CLEAR_T - 0.1, 0.5)
    assert f.mask == FAULT_MAG
    f.ratio(FAULT_MAG, t0 + CLEAR_T, 0.5)
    assert f.mask == 0
    g = InnovationFaults(2.0)
    g.ratio(FAULT_GPS_POS, 0.0, math.nan)
    g.ratio(FAULT_GPS_POS, 2.0, math.nan)
    assert g.mask == FAULT_GPS_POS
    h = InnovationFaults(60.0)
    h.forced_reset(FAULT_MAG, 1.0)
    assert h.mask == FAULT_MAG


def test_the_reference_field_is_the_world_magnetic_models_at_home():
    """WMM2025 at the default home (Zurich; NOAA's calculator: D ≈ 3.7° E, I ≈ 63.5°, F ≈ 48 400
    nT in 2026), the field the 3-axis fusion starts from and checks against (mag3d.py)."""
    from autopilot.estimation.wmm import reference_field
    from simlink.home import DEFAULT_HOME

    r = reference_field(DEFAULT_HOME[0], DEFAULT_HOME[1], DEFAULT_HOME[2], 2026.0)
    assert 3.0 < r.decl_deg < 4.5 and 63.0 < r.incl_deg < 64.0 and 0.47 < r.strength < 0.50
    n, w, u = r.nwu
    assert math.hypot(n, w, u) == pytest.approx(r.strength)
    assert math.degrees(math.atan2(-w, n)) == pytest.approx(r.decl_deg)  # east of north
    assert u < 0.0  # the field points down in the northern hemisphere
