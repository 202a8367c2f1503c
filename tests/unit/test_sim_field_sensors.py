"""The `field` sensor suite (issue 29 item 1; docs/model.md#field-sensors): each effect measured
from the sensor's output against the figure the vehicle file configures: the M8-class GPS CEP,
its Gauss–Markov correlation at τ, multipath bursts, latency jitter, RTK float/fix/dropout;
the IMU's broadband vibration (growing with rotor speed, aliased at the IMU rate) and its
scale-factor / cross-axis errors; the magnetometer's hard iron, soft iron and current slope;
the barometer's dynamic-pressure and prop-wash error. The other profiles gain none of it."""

from __future__ import annotations

import math
import random
import statistics as st
from dataclasses import replace

import numpy as np
import pytest

from autopilot.geo import GeoOrigin
from simlink.home import DEFAULT_HOME
from vehicle_sim.gps import FIX_NONE, FIX_RTK_FIXED, FIX_RTK_FLOAT, GpsConfig, GpsReceiver
from vehicle_sim.mag_baro import Barometer, Magnetometer, isa_pressure
from vehicle_sim.rng import NormalStream, stream
from vehicle_sim.sensor_config import SENSOR_PROFILES
from vehicle_sim.sensors import Imu, ImuConfig
from vehicle_sim.sim_config import load_config, load_sim_config
from vehicle_sim.simulator import Simulator

FIELD = load_config({"sensors": {"suite": "field"}})
FIELD_RTK = load_config({"sensors": {"suite": "field", "gps": "field_rtk"}})
ORIGIN = GeoOrigin(*DEFAULT_HOME)


def _receiver(cfg: GpsConfig, seed: int, phys: float = 1000.0) -> GpsReceiver:
    every = round(phys / cfg.rate_hz)
    return GpsReceiver(cfg, every, round(cfg.latency * phys), DEFAULT_HOME,
                       {k: NormalStream(seed, f"sensors.gps.{k}") for k in ("white", "markov", "vel")},
                       stream(seed, "sensors.gps.events"))


def _fixes(cfg: GpsConfig, seed: int, n: int) -> list:
    """n fixes of a receiver at rest at the origin, in output order (NO_FIX ones included)."""
    rx = _receiver(cfg, seed)
    out = []
    for i in range(n):
        rx.push(i * rx.every, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        rx.release(1 << 60)
        out.append(rx.gps)
    return out


def _errors(fixes: list) -> list[tuple[float, float, float]]:
    return [ORIGIN.to_local(f.lat_e7 * 1e-7, f.lon_e7 * 1e-7, f.alt_mm * 1e-3) for f in fixes]


def test_the_profiles_and_the_new_figures_of_the_old_profiles():
    assert SENSOR_PROFILES["field"] == {"suite": "field", "gps": "field"}
    for name in ("rtk", "standard"):
        c = load_sim_config(None, None, name)
        g, i, m, b = c.sensor_suite.gps, c.imu, c.sensor_suite.mag, c.sensor_suite.baro
        assert not g.field_events and not i.calibrated and not i.broadband and not b.airflow
        assert m.current_coeff == (0.0, 0.0, 0.0) and m.soft_iron == (1, 0, 0, 0, 1, 0, 0, 0, 1)
    g = FIELD.sensor_suite.gps
    assert g.profile == "field" and g.field_events and FIELD.imu.broadband and FIELD.sensor_suite.baro.airflow


def test_field_gps_cep_is_the_m8_datasheets_2_5_m():
    # 1 Hz fixes (the Gauss–Markov step is exact for any rate): 60 receivers × 10 min, multipath on
    cfg = replace(FIELD.sensor_suite.gps, rate_hz=1.0)
    radial = []
    for seed in range(60):
        radial += [math.hypot(e[0], e[1]) for e in _errors(_fixes(cfg, seed, 600))]
    cep = st.median(radial)
    assert cep == pytest.approx(2.5, rel=0.10), cep


def test_field_gps_gauss_markov_sigma_and_autocorrelation_at_tau():
    g = FIELD.sensor_suite.gps
    cfg = replace(g, rate_hz=1.0, white_h=0.0, white_v=0.0, multipath_rate=0.0, jitter=0.0)
    lag = int(round(g.gm_tau))
    x0, x1 = [], []
    for seed in range(400):
        e = _errors(_fixes(cfg, seed, lag + 1))
        x0 += [e[0][0], e[0][1]]
        x1 += [e[lag][0], e[lag][1]]
    s0 = math.sqrt(st.mean(v * v for v in x0))
    assert s0 == pytest.approx(g.gm_h, rel=0.10)
    rho = st.mean(a * b for a, b in zip(x0, x1, strict=True)) / st.mean(v * v for v in x0)
    assert rho == pytest.approx(math.exp(-1.0), abs=0.08), rho


def test_field_gps_multipath_bursts_rate_length_and_size():
    g = FIELD.sensor_suite.gps
    cfg = replace(g, rate_hz=1.0, white_h=0.0, white_v=0.0, gm_h=0.0, gm_v=0.0, jitter=0.0)
    rx = _receiver(cfg, 7)
    n = 30_000
    off = []
    for i in range(n):
        rx.push(i * rx.every, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        rx.release(1 << 60)
        f = rx.gps
        off.append(ORIGIN.to_local(f.lat_e7 * 1e-7, f.lon_e7 * 1e-7, f.alt_mm * 1e-3))
    hit = [abs(e[0]) > 0.02 or abs(e[1]) > 0.02 for e in off]
    runs = sum(1 for i in range(n) if hit[i] and (i == 0 or not hit[i - 1]))
    expect = n * g.multipath_rate / (1.0 + g.multipath_rate * g.multipath_duration)
    assert rx.bursts == pytest.approx(expect, rel=0.2)
    assert runs == pytest.approx(rx.bursts, rel=0.05)  # back-to-back bursts merge
    assert sum(hit) / runs == pytest.approx(g.multipath_duration, rel=0.25)
    rms = math.sqrt(st.mean(e[0] ** 2 for e, h in zip(off, hit, strict=True) if h))
    assert rms == pytest.approx(g.multipath_sigma, rel=0.25)
    assert rx.gps.eph == pytest.approx(0.0)  # eph does not report multipath


def test_field_gps_latency_jitter_keeps_the_order():
    g = FIELD.sensor_suite.gps
    rx = _receiver(g, 3)
    pushed, lat = [], []
    for k in range(600_000):
        if k % rx.every == 0:
            rx.push(k, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
            pushed.append(k)
        seq = rx.seq
        rx.release(k)
        if rx.seq != seq:
            assert rx.seq == seq + 1  # one fix per step at most here
            lat.append(k - pushed[len(lat)])
    js = round(g.jitter * 1000)
    assert min(lat) >= 110 - js and max(lat) <= 110 + js
    assert st.mean(lat) == pytest.approx(110, abs=2)
    assert st.pstdev(lat) == pytest.approx(js / math.sqrt(3.0), rel=0.15)
    assert len(lat) >= len(pushed) - 2


def test_field_rtk_float_fix_transitions_and_dropouts():
    g = FIELD_RTK.sensor_suite.gps
    cfg = replace(g, rate_hz=1.0, jitter=0.0)
    rx = _receiver(cfg, 11)
    types, err = [], []
    for i in range(40_000):
        rx.push(i * rx.every, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        rx.release(1 << 60)
        f = rx.gps
        types.append(f.fix)
        if f.fix == FIX_RTK_FLOAT:
            err.append(ORIGIN.to_local(f.lat_e7 * 1e-7, f.lon_e7 * 1e-7, f.alt_mm * 1e-3)[0])
            assert f.eph > g.eph
    assert set(types) == {FIX_RTK_FIXED, FIX_RTK_FLOAT, FIX_NONE}
    floats = sum(1 for i in range(1, len(types)) if types[i] == FIX_RTK_FLOAT and types[i - 1] != FIX_RTK_FLOAT)
    drops = sum(1 for i in range(1, len(types)) if types[i] == FIX_NONE and types[i - 1] != FIX_NONE)
    assert drops == pytest.approx(40_000 * g.rtk_dropout_rate, rel=0.35)
    assert types.count(FIX_RTK_FLOAT) / floats == pytest.approx(g.rtk_float_duration, rel=0.25)
    assert types.count(FIX_NONE) / drops == pytest.approx(g.rtk_dropout_duration, rel=0.35)
    assert st.pstdev(err) == pytest.approx(g.rtk_float_h, rel=0.35)
    assert not load_config({"sensors": {"suite": "realistic", "gps": "rtk"}}).sensor_suite.gps.field_events


def _vib_imu(every: int, **kw) -> Imu:
    cfg = ImuConfig(accel_vibration_bb=FIELD.imu.accel_vibration_bb, gyro_vibration_bb=FIELD.imu.gyro_vibration_bb,
                    vibration_bandwidth=FIELD.imu.vibration_bandwidth, **kw)
    rngs = {k: NormalStream(5, f"sensors.imu.{k}") for k in ("accel", "gyro", "bias", "bias_walk", "vibration",
                                                            "broadband")}
    return Imu(cfg, every, rngs, 0.001)


def _vib_run(imu: Imu, omega: float, steps: int) -> np.ndarray:
    """The IMU's accel samples with the physics stepping the vibration every 1 ms step."""
    out = []
    for k in range(1, steps + 1):
        imu.vib_step(omega, 340.0)
        if k % imu.every == 0:
            imu.sample_extended(k * 0.001, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), omega, 340.0)
            out.append(imu.latest.accel)
    return np.array(out)


def test_imu_broadband_vibration_grows_with_rotor_speed():
    sig = FIELD.imu.accel_vibration_bb
    rms = {w: float(np.sqrt(np.mean(_vib_run(_vib_imu(1), w, 40_000)[:, 0] ** 2))) for w in (170.0, 240.0, 340.0)}
    assert rms[340.0] == pytest.approx(sig, rel=0.1)
    assert rms[240.0] == pytest.approx(sig * (240 / 340) ** 2, rel=0.1)
    assert rms[170.0] < rms[240.0] < rms[340.0]


def test_imu_vibration_is_aliased_at_the_imu_rate():
    # a 100 Hz IMU point-samples the 1 kHz signal: the whole σ (not the 20 % of the power below
    # its 50 Hz Nyquist that an anti-aliased sensor would keep), folded into near-white samples
    a = _vib_run(_vib_imu(10), 340.0, 200_000)[:, 0]
    sig = FIELD.imu.accel_vibration_bb
    assert float(np.std(a)) == pytest.approx(sig, rel=0.1)
    inband = sig * math.sqrt(2.0 / math.pi * math.atan(50.0 / FIELD.imu.vibration_bandwidth))
    assert float(np.std(a)) > 1.8 * inband
    assert abs(float(np.corrcoef(a[:-1], a[1:])[0, 1])) < 0.05  # exp(−2π·150·0.01) ≈ 0
    # the 1/rev tone at 54.1 Hz appears at its alias 100 − 54.1 = 45.9 Hz
    imu = Imu(ImuConfig(accel_vibration=1.0), 10, {k: NormalStream(1, k) for k in
                                                   ("accel", "gyro", "bias", "bias_walk", "vibration")}, 0.001)
    x = _vib_run(imu, 340.0, 100_000)[:, 0]
    f = np.fft.rfftfreq(len(x), 0.01)[np.argmax(np.abs(np.fft.rfft(x - x.mean())))]
    assert f == pytest.approx(100.0 - 340.0 / (2 * math.pi), abs=0.1)


def test_imu_scale_factor_and_cross_axis_errors():
    c = FIELD.imu
    scale, cross = [], []
    for seed in range(150):
        cfg = ImuConfig(accel_scale_sigma=c.accel_scale_sigma, accel_cross_sigma=c.accel_cross_sigma,
                        gyro_scale_sigma=c.gyro_scale_sigma, gyro_cross_sigma=c.gyro_cross_sigma, accel_range=1e3)
        rngs = {k: NormalStream(seed, f"sensors.imu.{k}") for k in ("accel", "gyro", "bias", "bias_walk",
                                                                   "vibration", "calib")}
        imu = Imu(cfg, 1, rngs, 0.001)
        for ax in range(3):
            e = tuple(10.0 if i == ax else 0.0 for i in range(3))
            imu.sample_extended(0.0, e, e, 0.0, 340.0)  # type: ignore[arg-type]
            out = imu.latest.accel
            scale.append(out[ax] / 10.0 - 1.0)
            cross += [out[i] / 10.0 for i in range(3) if i != ax]
            g = imu.latest.gyro
            assert g[ax] != 10.0 and g[ax] == pytest.approx(10.0, rel=0.05)
    assert st.pstdev(scale) == pytest.approx(c.accel_scale_sigma, rel=0.15)
    assert st.pstdev(cross) == pytest.approx(c.accel_cross_sigma, rel=0.15)
    assert abs(st.mean(scale)) < 3 * c.accel_scale_sigma / math.sqrt(len(scale))


def _random_q(r: random.Random) -> tuple[float, float, float, float]:
    q = [r.gauss(0.0, 1.0) for _ in range(4)]
    n = math.sqrt(sum(v * v for v in q))
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def test_magnetometer_hard_iron_soft_iron_and_current_slope():
    from simlink.frames import rotate_to_body

    mc = FIELD.sensor_suite.mag
    mag = Magnetometer(mc, NormalStream(2, "sensors.mag"))
    r = random.Random(1)
    rows, ys = [], []
    for _ in range(3000):
        q = _random_q(r)
        cur = r.uniform(0.0, 15.0)
        mag.sample(q, cur)
        rows.append([*rotate_to_body(*q, *mag.b_world), cur, 1.0])
        ys.append(mag.mag)
    coef, *_ = np.linalg.lstsq(np.array(rows), np.array(ys), rcond=None)  # m = W b + k I + b_hi
    w = coef[:3].T
    assert w == pytest.approx(np.array(mc.soft_iron).reshape(3, 3), abs=0.003)
    assert coef[3] == pytest.approx(np.array(mc.current_coeff), abs=2e-4)
    assert coef[4] == pytest.approx(np.array(mc.hard_iron), abs=0.002)
    resid = np.array(ys) - np.array(rows) @ coef
    assert float(np.std(resid)) == pytest.approx(mc.noise, rel=0.1)


def test_the_simulator_feeds_the_battery_current_to_the_magnetometer():
    a = Simulator(load_config({"sensors": {"suite": "field", "mag": {"noise": 0.0}}, "initial": {"pos": [0, 0, 5]}}))
    b = Simulator(load_config({"sensors": {"suite": "field", "mag": {"noise": 0.0, "current_coeff": [0, 0, 0]}},
                               "initial": {"pos": [0, 0, 5]}}))
    for s in (a, b):
        for _ in range(200):
            s.step_physical(s.act.w1, s.act.w2, 0.0, 0.0, True)
    i = a.battery.current
    assert i > 2.0
    d = np.subtract(a.sensor_readout().mag, b.sensor_readout().mag)
    assert d == pytest.approx(np.multiply(FIELD.sensor_suite.mag.current_coeff, i), rel=0.02)


def test_barometer_dynamic_pressure_with_speed_and_propwash_with_thrust():
    bc = FIELD.sensor_suite.baro
    h0 = DEFAULT_HOME[2]
    rho = isa_pressure(h0) / (287.05 * (288.15 - 0.0065 * h0))

    def mean_dp(thrust: float, v: tuple[float, float, float]) -> float:
        b = Barometer(bc, h0, NormalStream(0, "n"), NormalStream(0, "d"), 0.02)
        ps = []
        for _ in range(400):
            b.sample(0.0, thrust, v)
            ps.append(b.pressure - b.offset)
        return st.mean(ps) - isa_pressure(h0)

    se = 3 * bc.noise / math.sqrt(400)
    assert mean_dp(0.0, (0.0, 0.0, 0.0)) == pytest.approx(0.0, abs=se)
    for u in (5.0, 10.0):
        assert mean_dp(0.0, (u, 0.0, 0.0)) == pytest.approx(0.5 * rho * bc.pcoef_x * u * u, abs=se)
        assert mean_dp(0.0, (0.0, 0.0, u)) == pytest.approx(0.5 * rho * bc.pcoef_z * u * u, abs=se)
    assert mean_dp(1.0, (0.0, 0.0, 0.0)) == pytest.approx(bc.propwash_dp, abs=se)
    # forward flight at 10 m/s: the pressure altitude reads high (K < 0), by Δp/(ρ g)
    b = Barometer(replace(bc, noise=0.0, drift=0.0), h0, NormalStream(0, "n"), NormalStream(0, "d"), 0.02)
    b.sample(0.0, 0.0, (10.0, 0.0, 0.0))
    assert b.alt - h0 == pytest.approx(-0.5 * rho * bc.pcoef_x * 100.0 / (rho * 9.80665), rel=0.02)


def test_field_keys_are_validated_and_a_scenario_overrides_them():
    from vehicle_sim.sim_config import ConfigError

    for bad, key in (({"mag": {"soft_iron": [1, 0, 0, 0, 1, 0, 0, 0]}}, "sensors.mag.soft_iron"),
                     ({"gps": {"profile": "field", "multipath_rate": -1}}, "sensors.gps.multipath_rate"),
                     ({"gps": {"profile": "field_rtk", "jitter": 3.0}}, "sensors.gps.jitter"),
                     ({"baro": {"pcoef_x": 2.0}}, "sensors.baro.pcoef_x"),
                     ({"imu": {"accel_scale_sigma": -0.1}}, "sensors.imu.accel_scale_sigma")):
        with pytest.raises(ConfigError) as e:
            load_config({"sensors": {"suite": "field", **bad}})
        assert e.value.key == key, (bad, e.value)
    c = load_config({"sensors": {"suite": "field", "gps": {"multipath_rate": 0.0}, "mag": {"current_coeff": [0, 0, 0]},
                                 "imu": {"accel_vibration_bb": 0.0, "gyro_vibration_bb": 0.0}}})
    assert c.sensor_suite.gps.profile == "field" and c.sensor_suite.gps.multipath_rate == 0.0
    assert c.sensor_suite.gps.jitter == FIELD.sensor_suite.gps.jitter  # the other field keys stay
    assert c.sensor_suite.mag.current_coeff == (0.0, 0.0, 0.0) and not c.imu.broadband and c.imu.calibrated


def _readouts(sensors: dict, steps: int = 3000) -> list[tuple]:
    sim = Simulator(load_config({"seed": 4, "sensors": sensors, "initial": {"pos": [0, 0, 5]}}))
    sim.set_home(DEFAULT_HOME)
    out = []
    for i in range(steps):
        sim.step_physical(sim.act.w1 + (20.0 if i > 500 else 0.0), sim.act.w2, 0.02, 0.0, True)
        r = sim.sensor_readout()
        out.append((repr((sim.imu.accel, sim.imu.gyro)), repr(r.mag), repr((r.baro_pressure, r.baro_alt)),
                    repr((r.gps, r.gps_seq))))
    return out


def test_a_field_effect_on_or_off_shifts_no_other_sensor():
    base = _readouts({"suite": "field"})
    no_imu = _readouts({"suite": "field", "imu": {"accel_scale_sigma": 0.0, "gyro_scale_sigma": 0.0,
                                                  "accel_cross_sigma": 0.0, "gyro_cross_sigma": 0.0,
                                                  "accel_vibration_bb": 0.0, "gyro_vibration_bb": 0.0}})
    no_gps = _readouts({"suite": "field", "gps": {"multipath_rate": 0.0, "jitter": 0.0}})
    for i in (1, 2, 3):  # the IMU's field errors off: mag, baro, GPS as they were
        assert [r[i] for r in base] == [r[i] for r in no_imu]
    assert [r[0] for r in base] != [r[0] for r in no_imu]
    for i in (0, 1, 2):  # the receiver's events off: IMU, mag, baro as they were
        assert [r[i] for r in base] == [r[i] for r in no_gps]
    assert [r[3] for r in base] != [r[3] for r in no_gps]
