"""The estimator stage on synthetic sensor samples of a known trajectory (no simulator):
accuracy, the delay handling, gating and resets, truth pass-through (docs/estimation.md)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from support.synthetic_sensors import SyntheticSensors, hover_trajectory

from autopilot.estimation import EkfEstimator, TruthEstimator, make_estimator
from autopilot.estimation.params import (
    DEFAULT_GPS_DELAY_MS,
    RTK_TUNING,
    EkfSettings,
    define_estimator_params,
)
from autopilot.estimation.quat import euler_of, heading_from_mag, qrot_inv, quat_of_euler
from autopilot.geo import GeoOrigin
from autopilot.params import ParamRegistry
from autopilot.sensors import SensorInput
from simlink.frames import euler_to_quat, quat_to_euler

ORIGIN = GeoOrigin(47.397742, 8.545594, 488.0)


def _fly(syn: SyntheticSensors, duration: float, settings: EkfSettings | None = None,
         t_from: float = 5.0) -> tuple[EkfEstimator, np.ndarray]:
    """Run the filter; rows of (t, pos err[3], vel err[3], att err[3]) after t_from."""
    est = EkfEstimator(settings or EkfSettings(hgt_ref_gps=True, gps_delay_s=syn.gps_delay), ORIGIN)
    rows = []
    for m in syn.samples(duration):
        out = est.update(m)
        t = m.time_usec * 1e-6
        if t >= t_from:
            p, v, e = syn.truth(t)
            rows.append((t, *(out.pos[i] - p[i] for i in range(3)),
                         *(out.vel[i] - v[i] for i in range(3)),
                         *(math.remainder(out.euler[i] - e[i], 2 * math.pi) for i in range(3))))
    return est, np.array(rows)


def _rms(a: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(a * a, axis=0))


def test_euler_convention_matches_the_link():
    """The estimator's ZYX quaternion is the link's (frames.euler_to_quat) in NWU/FLU."""
    for eul in ((0.1, -0.2, 0.3), (-0.5, 0.4, 2.9), (0.0, 0.0, -3.0)):
        q = quat_of_euler(*eul)
        assert euler_of(q) == pytest.approx(eul, abs=1e-12)
        assert quat_to_euler(*euler_to_quat(*eul)) == pytest.approx(euler_of(q), abs=1e-12)


def test_heading_from_a_tilted_magnetometer():
    decl = math.radians(4.0)
    bh, bv = 0.2, 0.43
    mag_w = (bh * math.cos(decl), -bh * math.sin(decl), -bv)  # NWU
    for eul in ((0.0, 0.0, 0.0), (0.3, -0.2, 1.0), (-0.2, 0.25, -2.5)):
        mb = qrot_inv(quat_of_euler(*eul), mag_w)
        assert heading_from_mag(mb, eul[0], eul[1], decl) == pytest.approx(eul[2], abs=1e-9)


def test_hover_with_mag_noise_does_not_walk_the_tilt():
    """In hover, tilt against accelerometer bias is unobservable; noisy heading fusions must not
    walk it off (the heading Jacobian is built from the averaged field, not the sample)."""
    syn = SyntheticSensors(ORIGIN, trajectory=hover_trajectory, accel_bias=(0.1, -0.15, 0.05),
                           gyro_bias=(0.008, -0.006, 0.005), mag_sigma=0.003)
    _, e = _fly(syn, 30.0, t_from=1.0)
    drift = np.abs(e[-1, 7:9] - e[0, 7:9])
    assert np.degrees(np.max(drift)) < 0.3, np.degrees(drift)


def test_rtk_circle_accuracy():
    """A 1.5 m circle at 0.6 m/s, RTK-grade GPS 110 ms late, MEMS-grade IMU with biases: the
    estimate at the current time is within the issue's paper_b_ekf figures, with the RTK
    tuning (RTK_TUNING; on PX4's standard-receiver floor the yaw error was 0.503° on 12-24)."""
    syn = SyntheticSensors(ORIGIN)
    rtk = EkfSettings(hgt_ref_gps=True, gps_delay_s=syn.gps_delay, gps_p_noise=RTK_TUNING["EKF2_GPS_P_NOISE"],
                      gps_v_noise=RTK_TUNING["EKF2_GPS_V_NOISE"])
    est, e = _fly(syn, 30.0, rtk, t_from=10.0)  # the start in motion misaligns the tilt: let it settle
    pos, att = _rms(e[:, 1:4]), _rms(e[:, 7:10])
    assert np.hypot(pos[0], pos[1]) < 0.02 and pos[2] < 0.03, pos
    assert np.degrees(np.max(att)) < 0.5, np.degrees(att)
    assert est.kf.bg[:2] == pytest.approx(syn.gyro_bias[:2], abs=5e-4)
    assert est.kf.bg[2] == pytest.approx(syn.gyro_bias[2], abs=1e-3)  # seen through the mag only
    assert est.kf.bb == pytest.approx(syn.baro_offset, abs=0.05)
    st = est.status
    assert st.gps_fusing and not st.dead_reckoning and not st.diverged
    assert st.pos_reset_count == 0 and st.yaw_reset_count == 0


def test_delay_compensation_matters():
    """Telling the filter the GPS is not late (EKF2_GPS_DELAY = 0) lags the estimate by the
    receiver latency: the along-track error is several times the compensated one."""
    syn = SyntheticSensors(ORIGIN, gps_sigma=0.0, gps_vel_sigma=0.0)
    _, good = _fly(syn, 15.0)
    _, bad = _fly(syn, 15.0, EkfSettings(hgt_ref_gps=True, gps_delay_s=0.0))
    g, b = np.hypot(*_rms(good[:, 1:3])), np.hypot(*_rms(bad[:, 1:3]))
    assert b > 4.0 * g and b > 0.03, (g, b)


def test_alignment_at_rest_then_ready():
    syn = SyntheticSensors(ORIGIN, trajectory=hover_trajectory)
    est = EkfEstimator(EkfSettings(hgt_ref_gps=True, align_t=1.0), ORIGIN)
    reasons = []
    for m in syn.samples(3.0):
        est.update(m)
        reasons.append((m.time_usec * 1e-6, est.status.not_ready_reason()))
    assert reasons[0][1].startswith("estimator aligning")
    ready = [t for t, r in reasons if r == ""]
    assert ready and 1.0 <= ready[0] < 1.5
    assert est.status.aligned


def test_alignment_with_an_uncalibrated_accelerometer_offset():
    """An accelerometer offset of 3σ of the realistic profiles' turn-on bias (0.6 m/s² on z):
    |f| − g is 0.6 at rest, and the vehicle is still; it aligns as any other (a 0.5 m/s² bound on
    the sample never let one start in about fifty arm: bench/landing_campaign.py, seed 144)."""
    syn = SyntheticSensors(ORIGIN, trajectory=hover_trajectory, accel_bias=(0.0, 0.0, 0.6))
    est = EkfEstimator(EkfSettings(hgt_ref_gps=True, align_t=1.0), ORIGIN)
    ready = []
    for m in syn.samples(3.0):
        est.update(m)
        if est.status.not_ready_reason() == "":
            ready.append(m.time_usec * 1e-6)
    assert ready and 1.0 <= ready[0] < 1.5, est.status.not_ready_reason()


def test_gps_outage_dead_reckons_then_resets_without_jumping_the_output():
    """10 s without GPS: the estimate drifts on IMU + baro only (dead reckoning), the output
    stays continuous, and on the GPS's return the position is reset once with the step
    reported (guidance shifts its references by it)."""
    syn = SyntheticSensors(ORIGIN, gps_off=(20.0, 30.0))
    est = EkfEstimator(EkfSettings(hgt_ref_gps=True, gps_delay_s=syn.gps_delay), ORIGIN)
    dr, prev, jumps = [], None, []
    for m in syn.samples(36.0):
        out = est.update(m)
        t = m.time_usec * 1e-6
        if t > 2.0 and est.status.pos_reset_count == 0:
            jumps.append(math.dist(out.pos, prev))
        prev = out.pos
        if 22.0 < t < 30.0:
            dr.append(est.status.dead_reckoning)
            p, _v, _e = syn.truth(t)
            assert math.dist(out.pos, p) < 3.0
    assert all(dr)
    assert max(jumps) < 0.01  # 0.6 m/s × 2 ms plus corrections: no step in the output
    st = est.status
    assert st.pos_reset_count == 1 and not st.dead_reckoning and st.gps_fusing
    assert math.dist(est.kf.p, syn.truth(est.kf.t)[0]) < 0.05


def test_gps_jump_is_gated_then_reset():
    """A 5 m jump of every fix: rejected by the gate (test ratio > 1), then, persisting beyond
    EKF2_RST_TOUT, accepted as a reset with its step reported."""
    syn = SyntheticSensors(ORIGIN, gps_jump=(10.0, (5.0, 0.0, 0.0)))
    est, _ = _fly(syn, 16.0)
    st = est.status
    assert st.gps_rejects >= 5
    assert st.pos_reset_count == 1
    assert st.pos_reset_delta[0] == pytest.approx(5.0, abs=0.2)


def test_mag_heading_reset():
    """A heading 90° off at start-up (the filter starts with a wrong declination, corrected
    live) is first rejected by the gate, then reset and reported."""
    syn = SyntheticSensors(ORIGIN, trajectory=hover_trajectory)
    est = EkfEstimator(EkfSettings(hgt_ref_gps=True), ORIGIN)
    samples = syn.samples(8.0)
    for _ in range(500):
        est.update(next(samples))
    est._decl += math.pi / 2  # noqa: SLF001 (the magnetometer now disagrees by 90°)
    for m in samples:
        est.update(m)
    assert est.status.yaw_reset_count == 1
    assert est.status.yaw_reset_delta == pytest.approx(-math.pi / 2, abs=0.05)


def test_estimate_ignores_the_simulator_state_sample():
    """The EKF reads nothing of the ODOMETRY fields: corrupting them changes nothing."""
    a = SyntheticSensors(ORIGIN)
    ea = EkfEstimator(EkfSettings(hgt_ref_gps=True), ORIGIN)
    eb = EkfEstimator(EkfSettings(hgt_ref_gps=True), ORIGIN)
    for m in a.samples(3.0):
        m2 = replace(m, pos=(9.0, 9.0, 9.0), vel=(1.0, 2.0, 3.0), euler=(1.0, 1.0, 1.0),
                     rates=(5.0, 5.0, 5.0), t=123.0, have_state=True)
        oa, ob = ea.update(m), eb.update(m2)
        assert (oa.pos, oa.vel, oa.euler, oa.rates, oa.t) == (ob.pos, ob.vel, ob.euler, ob.rates, ob.t)
    # plain floats, not numpy scalars: the flight log writes repr() (coax-sitl run --processes)
    assert all(type(x) is float for x in (*oa.pos, *oa.vel, *oa.euler, *oa.rates))


def test_truth_passes_the_same_object():
    m = SensorInput(pos=(1.0, 2.0, 3.0), have_state=True)
    assert TruthEstimator().update(m) is m


def test_made_from_the_registry():
    reg = ParamRegistry()
    define_estimator_params(reg)
    reg.set("EKF2_GPS_DELAY", 150.0)
    est = make_estimator("ekf", reg, ORIGIN)
    assert isinstance(est, EkfEstimator) and est.settings.gps_delay_s == pytest.approx(0.15)
    assert isinstance(make_estimator("truth", reg, ORIGIN), TruthEstimator)
    with pytest.raises(ValueError, match="estimator 'kalman'"):
        make_estimator("kalman", reg, ORIGIN)
    assert reg.get("EKF2_GPS_DELAY") != DEFAULT_GPS_DELAY_MS


def test_defaults_match_the_simulated_sensors():
    """EKF2_GPS_DELAY = the receiver's default latency, EKF2_MAG_DECL = the simulated field's
    declination (the autopilot knows them only through its parameters)."""
    from importlib import resources

    import yaml

    from autopilot.estimation.params import DEFAULT_MAG_DECL_DEG

    veh = yaml.safe_load(resources.files("vehicle_sim").joinpath("data", "glmav.yaml").read_text())
    s = veh["sensors"]
    assert DEFAULT_GPS_DELAY_MS == pytest.approx(1e3 * s["gps"]["latency"])
    assert DEFAULT_MAG_DECL_DEG == pytest.approx(s["mag"]["declination_deg"])


def test_reset_shifts_the_reference_then_blends_it_back():
    """A reset of Δ: at once the reference moves by Δ (the tracking error does not step), then
    back to the true path over COM_RST_BLEND_T with zero velocity and acceleration at both ends."""
    from autopilot.control.types import Reference
    from autopilot.estimation import EstimatorStatus
    from autopilot.estimation.reset_blend import ResetBlender

    st = EstimatorStatus()
    rb = ResetBlender(st, blend_s=2.0)
    ref = Reference((1.0, 2.0, 3.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.5)
    assert rb.apply(0.0, ref) is ref
    st.pos_reset_count, st.pos_reset_delta = 1, (1.5, -0.5, 0.0)
    st.yaw_reset_count, st.yaw_reset_delta = 1, 0.2
    out = [rb.apply(10.0 + k * 0.002, ref) for k in range(1100)]
    assert out[0].pos == pytest.approx((2.5, 1.5, 3.0)) and out[0].yaw == pytest.approx(0.7)
    assert out[0].vel == pytest.approx((0.0, 0.0, 0.0)) and out[0].acc == pytest.approx((0.0, 0.0, 0.0))
    steps = [math.dist(a.pos, b.pos) for a, b in zip(out, out[1:], strict=False)]
    assert max(steps) < 1.6 * 1.875 / 2.0 * 0.002 * 1.01  # peak rate of the smoothstep, no jump
    assert out[-1] is ref  # blended out after 2 s


# -- external vision (EKF2_EV_CTRL) ------------------------------------------------------------
from autopilot.estimation.params import EV_HPOS, EV_VEL, EV_VPOS, EV_YAW  # noqa: E402

EV_POS_YAW = EV_HPOS | EV_VPOS | EV_YAW


def _with_vision(syn: SyntheticSensors, duration: float, delay: float, rate_hz: float = 100.0,
                 sigma: float = 0.0, seed: int = 2):
    """The synthetic sensors plus a motion-capture sample every 1/rate_hz, `delay` old when it
    arrives (m.t its own time, as the simulator's ODOMETRY), position noise σ `sigma`."""
    import random

    g = random.Random(seed).gauss
    period = int(round(syn.rate_hz / rate_hz))
    for k, m in enumerate(syn.samples(duration)):
        tv = m.time_usec * 1e-6 - delay
        if k % period == 0 and tv >= 0.0:
            p, v, e = syn.truth(tv)
            m.t, m.pos, m.vel, m.euler = tv, tuple(x + g(0, sigma) for x in p), v, e
            m.have_state = m.state_fresh = True
        yield m


def _fly_ev(settings: EkfSettings, delay: float, duration: float = 15.0, t_from: float = 5.0,
            **syn_kw) -> tuple[EkfEstimator, np.ndarray]:
    syn = SyntheticSensors(ORIGIN, **syn_kw)
    est = EkfEstimator(settings, ORIGIN)
    rows = []
    for m in _with_vision(syn, duration, delay):
        out = est.update(m)
        t = m.time_usec * 1e-6
        if t >= t_from:
            p, v, e = syn.truth(t)
            rows.append((t, *(out.pos[i] - p[i] for i in range(3)),
                         *(out.vel[i] - v[i] for i in range(3)),
                         *(math.remainder(out.euler[i] - e[i], 2 * math.pi) for i in range(3))))
    return est, np.array(rows)


NO_GPS = {"gps_off": (-1.0, 1e9)}
EV_ONLY = EkfSettings(ev_ctrl=EV_POS_YAW, ev_delay_s=0.05, gps_delay_s=0.0, evp_noise=0.001,
                      eva_noise=0.002)


def test_external_vision_alone_circle_accuracy():
    """No GPS, mocap position and yaw 50 ms late: the estimate now is within millimetres, its
    yaw within 0.05° on the 0.6 m/s circle; vision (not GPS) is what aids it."""
    est, e = _fly_ev(EV_ONLY, 0.05, **NO_GPS)
    pos, att = _rms(e[:, 1:4]), _rms(e[:, 7:10])
    assert np.max(pos) < 0.005, pos
    assert np.degrees(att[2]) < 0.05, np.degrees(att)  # yaw: the vision's
    assert np.degrees(np.max(att[:2])) < 0.5, np.degrees(att)  # tilt: as on RTK (accel bias)
    st = est.status
    assert st.ev_pos_fusing and st.ev_hgt_fusing and st.ev_yaw_fusing and not st.ev_vel_fusing
    assert not st.gps_fusing and not st.dead_reckoning and not st.diverged
    assert st.pos_reset_count == 0 and st.yaw_reset_count == 0 and st.ev_rejects == 0


def test_external_vision_delay_in_the_horizon_matters():
    """The samples are 50 ms old when they arrive: with EKF2_EV_DELAY = 50 ms they are fused at
    their own time; with 0 the horizon is now and they are fused late (at arrival), which lags
    the estimate along the track by several times the compensated error."""
    _, good = _fly_ev(EV_ONLY, 0.05, **NO_GPS)
    _, bad = _fly_ev(replace(EV_ONLY, ev_delay_s=0.0), 0.05, **NO_GPS)
    g, b = np.hypot(*_rms(good[:, 1:3])), np.hypot(*_rms(bad[:, 1:3]))
    assert b > 4.0 * g and b > 0.005, (g, b)


def test_external_vision_with_gps_and_velocity():
    """EV (position, velocity, yaw) and RTK GPS together: both fused, no reset, the estimate
    at least as good as on the GPS alone."""
    s = EkfSettings(hgt_ref_gps=True, ev_ctrl=EV_POS_YAW | EV_VEL, ev_delay_s=0.02,
                    evp_noise=0.005, evv_noise=0.02, eva_noise=0.005)
    est, e = _fly_ev(s, 0.02, duration=20.0, t_from=10.0)
    _, e_gps = _fly(SyntheticSensors(ORIGIN), 20.0, t_from=10.0)
    st = est.status
    assert st.gps_fusing and st.ev_pos_fusing and st.ev_vel_fusing and st.ev_yaw_fusing
    assert st.pos_reset_count == 0 and st.yaw_reset_count == 0
    assert np.hypot(*_rms(e[:, 1:3])) < np.hypot(*_rms(e_gps[:, 1:3]))


def test_external_vision_jump_is_gated_then_reset():
    """The vision frame jumps 0.5 m (a mocap re-origin): rejected by EKF2_EV_GATE, then the
    position is reset to it after EKF2_RST_TOUT and the step reported."""
    syn = SyntheticSensors(ORIGIN, **NO_GPS)
    est = EkfEstimator(replace(EV_ONLY, rst_tout=1.0), ORIGIN)
    for m in _with_vision(syn, 12.0, 0.05):
        if m.state_fresh and m.t >= 8.0:
            m.pos = (m.pos[0] + 0.5, m.pos[1], m.pos[2])
        est.update(m)
    st = est.status
    assert st.ev_rejects > 0 and st.pos_reset_count == 1
    assert st.pos_reset_delta[0] == pytest.approx(0.5, abs=0.02)
    assert est.out.p[0] - syn.truth(12.0)[0][0] == pytest.approx(0.5, abs=0.01)


def test_external_vision_on_reads_the_state_sample():
    """The counterpart of the leak test: with EKF2_EV_CTRL on, a corrupted state sample does
    change the estimate (so the leak test above can tell)."""
    outs = []
    for off in (0.0, 0.3):
        est = EkfEstimator(EV_ONLY, ORIGIN)
        for m in _with_vision(SyntheticSensors(ORIGIN, **NO_GPS), 3.0, 0.05):
            if m.state_fresh:
                m.pos = (m.pos[0] + off, m.pos[1], m.pos[2])
            est.update(m)
        outs.append(est.out.p)
    assert abs(outs[1][0] - outs[0][0] - 0.3) < 0.01


def test_external_vision_off_ignores_fresh_state_samples():
    """EKF2_EV_CTRL = 0: fresh state samples (state_fresh) are not read."""
    ea = EkfEstimator(EkfSettings(hgt_ref_gps=True), ORIGIN)
    eb = EkfEstimator(EkfSettings(hgt_ref_gps=True), ORIGIN)
    syn = SyntheticSensors(ORIGIN)
    for m, m2 in zip(syn.samples(3.0), _with_vision(SyntheticSensors(ORIGIN), 3.0, 0.02), strict=True):
        m2.pos = (9.0, 9.0, 9.0)
        oa, ob = ea.update(m), eb.update(m2)
        assert (oa.pos, oa.vel, oa.euler) == (ob.pos, ob.vel, ob.euler)


def test_external_vision_parameters():
    """PX4's names, off by default, ranges enforced, the registry's values reach the filter."""
    from autopilot.params import ParamError

    reg = ParamRegistry()
    define_estimator_params(reg)
    assert reg.get("EKF2_EV_CTRL") == 0 and EkfSettings.from_registry(reg).ev_ctrl == 0
    for name, bad in (("EKF2_EV_CTRL", 16), ("EKF2_EV_CTRL", -1), ("EKF2_EV_DELAY", 301.0),
                      ("EKF2_EV_DELAY", -1.0), ("EKF2_EVP_NOISE", 0.0), ("EKF2_EVV_NOISE", 11.0),
                      ("EKF2_EVA_NOISE", 0.0), ("EKF2_EV_GATE", 0.5)):
        with pytest.raises(ParamError):
            reg.set(name, bad)
    for name, v in (("EKF2_EV_CTRL", 15), ("EKF2_EV_DELAY", 20.0), ("EKF2_EVP_NOISE", 0.001),
                    ("EKF2_EVV_NOISE", 0.05), ("EKF2_EVA_NOISE", 0.002), ("EKF2_EV_GATE", 3.0)):
        reg.set(name, v)
    s = EkfSettings.from_registry(reg)
    assert (s.ev_ctrl, s.ev_delay_s, s.evp_noise, s.evv_noise, s.eva_noise, s.ev_gate) == \
        (15, pytest.approx(0.02), 0.001, 0.05, 0.002, 3.0)
    assert EV_HPOS | EV_VPOS | EV_VEL | EV_YAW == 15


# -- EKF2_GPS_CTRL ---------------------------------------------------------------------------
from autopilot.estimation.params import GPS_HGT, GPS_HPOS  # noqa: E402


def test_gps_ctrl_zero_ignores_the_receiver_and_its_delay():
    """EKF2_GPS_CTRL = 0 (indoors, vision only, as PX4 is set up): a receiver with a fix is not
    fused, its delay is not in the fusion horizon, and vision alone aids the estimate (within
    millimetres, as with no receiver); with the receiver's bits on, the GPS's 110 ms would set the
    horizon."""
    s = replace(EV_ONLY, gps_delay_s=DEFAULT_GPS_DELAY_MS * 1e-3, gps_ctrl=0)
    est, e = _fly_ev(s, 0.05)  # the synthetic receiver is on
    assert est._horizon == pytest.approx(0.05)  # EKF2_EV_DELAY's, not EKF2_GPS_DELAY's 110 ms
    st = est.status
    assert st.gps_ok and not st.gps_fusing and st.ev_pos_fusing and st.gps_rejects == 0
    assert np.max(_rms(e[:, 1:4])) < 0.005
    assert EkfEstimator(replace(s, gps_ctrl=7), ORIGIN)._horizon == pytest.approx(0.110)


def test_gps_ctrl_without_velocity_still_holds_the_position():
    """Bits 1 + 2 (position and height, no GPS velocity): the circle stays within RTK figures,
    and no velocity innovation is fused (its test ratio stays 0)."""
    syn = SyntheticSensors(ORIGIN)
    s = EkfSettings(hgt_ref_gps=True, gps_delay_s=syn.gps_delay, gps_ctrl=GPS_HPOS | GPS_HGT)
    est, e = _fly(syn, 30.0, s, t_from=10.0)
    pos = _rms(e[:, 1:4])
    assert np.hypot(pos[0], pos[1]) < 0.03 and pos[2] < 0.04, pos
    assert est.status.gps_fusing and est.status.vel_ratio == 0.0


def test_gps_ctrl_default_is_pxs_and_is_read_from_the_registry():
    reg = ParamRegistry()
    define_estimator_params(reg)
    assert EkfSettings.from_registry(reg).gps_ctrl == 7 == EkfSettings().gps_ctrl
    reg.set("EKF2_GPS_CTRL", 0)
    assert EkfSettings.from_registry(reg).gps_ctrl == 0
