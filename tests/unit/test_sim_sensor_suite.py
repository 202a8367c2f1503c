"""The simulated IMU, magnetometer, barometer and GPS receiver (issue 15): statistics against the
configured figures, bit-reproducibility per seed, GPS latency and outages as the link carries
them (real pymavlink framing through the encoder and decoder), clipping."""

from __future__ import annotations

import math
import statistics as st

import pytest

from autopilot.geo import GeoOrigin
from simlink.home import DEFAULT_HOME
from simlink.measurement import MeasurementDecoder
from vehicle_sim.geodesy import LocalToGlobal
from vehicle_sim.server import SimLinkCore
from vehicle_sim.sim_config import ConfigError, load_config
from vehicle_sim.simulator import Simulator

REAL = {"suite": "realistic"}


def _rest(sensors: dict, seconds: float, seed: int = 0, **extra) -> tuple[Simulator, list]:
    """Readouts of a vehicle resting on the ground, one per 2 ms exchange."""
    sim = Simulator({"seed": seed, "sensors": sensors, **extra})
    sim.set_home(DEFAULT_HOME)
    out = []
    for _ in range(int(round(seconds * 500))):
        sim.step_held(0.0, 0.0, 0.0, 0.0, False, 2)
        r = sim.sensor_readout()
        out.append((sim.imu.accel, sim.imu.gyro, r.mag, r.mag_seq, r.baro_pressure, r.baro_alt, r.baro_seq,
                    r.gps, r.gps_seq))
    return sim, out


def test_same_seed_same_samples_other_seed_other_samples():
    _, a = _rest({**REAL, "gps": "standard"}, 1.0, seed=4)
    _, b = _rest({**REAL, "gps": "standard"}, 1.0, seed=4)
    _, c = _rest({**REAL, "gps": "standard"}, 1.0, seed=5)
    assert repr(a) == repr(b)
    assert a[-1][0] != c[-1][0] and a[-1][2] != c[-1][2] and a[-1][4] != c[-1][4] and a[-1][7] != c[-1][7]


def test_turning_one_sensor_off_changes_no_other_stream():
    _, a = _rest({**REAL, "gps": "standard"}, 0.5, seed=2)
    _, b = _rest({**REAL, "gps": "off", "mag": "off"}, 0.5, seed=2)
    assert [x[:2] for x in a] == [x[:2] for x in b]  # IMU
    assert [x[4:7] for x in a] == [x[4:7] for x in b]  # barometer
    assert all(math.isnan(x[2][0]) and x[7] is None for x in b)


def test_imu_white_noise_and_turn_on_bias_match_the_figures():
    cfg = load_config({"sensors": REAL})
    imu = cfg.imu
    assert imu.accel_noise == pytest.approx(6.9e-4 * math.sqrt(1000.0))  # density × √f
    sim, rows = _rest({**REAL, "imu": {"accel_bias_walk": 0.0, "gyro_bias_walk": 0.0}}, 4.0, seed=1)
    ax = [r[0][0] for r in rows]
    gz = [r[1][2] for r in rows]
    assert st.stdev(ax) == pytest.approx(imu.accel_noise, rel=0.1)
    assert st.stdev(gz) == pytest.approx(imu.gyro_noise, rel=0.1)
    assert st.mean(ax) == pytest.approx(sim._imu.ab[0], abs=4 * imu.accel_noise / math.sqrt(len(ax)))
    assert st.mean([r[0][2] for r in rows]) == pytest.approx(9.81 + sim._imu.ab[2], abs=0.005)
    # the turn-on biases are drawn with the configured σ: over many seeds their spread is σ
    biases = [Simulator({"seed": s, "sensors": REAL})._imu.gb[0] for s in range(200)]
    assert st.stdev(biases) == pytest.approx(0.0087, rel=0.15)


def test_imu_bias_random_walk_grows_as_sqrt_time():
    ends = []
    for seed in range(40):
        sim = Simulator({"seed": seed, "sensors": {"imu": {"gyro_bias_walk": 1e-3, "gyro_range": 30.0}}})
        b0 = sim._imu.gb[0]
        for _ in range(500):  # 1 s
            sim.step_held(0.0, 0.0, 0.0, 0.0, False, 2)
        ends.append(sim._imu.gb[0] - b0)
    assert st.pstdev(ends) == pytest.approx(1e-3, rel=0.3)  # σ_rw √t, t = 1 s


def test_imu_clips_at_its_range():
    sim, rows = _rest({**REAL, "imu": {"accel_range": 5.0}}, 0.2)
    assert max(r[0][2] for r in rows) == 5.0 and sim._imu.clipped == 2 * len(rows) + 1  # every sample
    sim, rows = _rest(REAL, 0.2)
    assert sim._imu.clipped == 0


def test_magnetometer_field_noise_and_hard_iron():
    sim, rows = _rest({**REAL, "mag": {"hard_iron": [0.05, 0.0, 0.0]}}, 2.0)
    samples = {r[3]: r[2] for r in rows}  # one per magnetometer sample (100 Hz)
    assert len(samples) == pytest.approx(200, abs=2)
    mx = [m[0] for m in samples.values()]
    my = [m[1] for m in samples.values()]
    assert st.stdev(mx) == pytest.approx(0.003, rel=0.2)
    decl, incl, f = math.radians(3.0), math.radians(63.5), 0.48
    assert st.mean(mx) == pytest.approx(f * math.cos(incl) * math.cos(decl) + 0.05, abs=0.001)
    assert st.mean(my) == pytest.approx(-f * math.cos(incl) * math.sin(decl), abs=0.001)  # FLU: east is −y
    # heading from the level magnetometer: −declination in NWU yaw (true north is ψ = 0)
    assert math.atan2(-st.mean(my), st.mean(mx) - 0.05) == pytest.approx(decl, abs=0.01)


def test_barometer_isa_noise_and_drift():
    _, rows = _rest({**REAL, "baro": {"drift": 0.0}}, 4.0)
    samples = {r[6]: (r[4], r[5]) for r in rows}
    p = [s[0] for s in samples.values()]
    p_true = 101325.0 * (1.0 - 2.25577e-5 * 488.0) ** 5.25588
    assert st.stdev(p) == pytest.approx(1.2, rel=0.15) and st.mean(p) == pytest.approx(p_true, abs=0.3)
    assert st.mean(s[1] for s in samples.values()) == pytest.approx(488.0, abs=0.03)
    # drift: the offset is a random walk, σ √t after t seconds, over seeds
    ends = []
    for seed in range(30):
        sim = Simulator({"seed": seed, "sensors": {**REAL, "baro": {"noise": 0.0, "drift": 1.0}}})
        for _ in range(500):
            sim.step_held(0.0, 0.0, 0.0, 0.0, False, 2)
        ends.append(sim.aux.baro_dev.offset)
    assert st.pstdev(ends) == pytest.approx(1.0, rel=0.35)


def test_ideal_barometer_reports_the_true_altitude_every_exchange():
    sim, rows = _rest({}, 0.1)
    assert all(r[5] == 488.0 for r in rows) and rows[-1][6] - rows[0][6] == len(rows) - 1


def test_gps_profile_spread_and_reported_accuracy():
    # the standard profile's errors, with a short correlation time so 60 s show the full spread
    sim, rows = _rest({**REAL, "gps": {"profile": "standard", "gm_tau": 0.2}}, 60.0, seed=3)
    origin = GeoOrigin(*DEFAULT_HOME)
    fixes = {r[8]: r[7] for r in rows if r[7] is not None}
    assert len(fixes) == pytest.approx(600, abs=2)
    loc = [origin.to_local(f.lat_e7 * 1e-7, f.lon_e7 * 1e-7, f.alt_mm * 1e-3) for f in fixes.values()]
    sig_h = math.hypot(0.3, 0.6)
    assert st.pstdev(p[0] for p in loc) == pytest.approx(sig_h, rel=0.15)
    assert st.pstdev(p[1] for p in loc) == pytest.approx(sig_h, rel=0.15)
    assert st.pstdev(p[2] for p in loc) == pytest.approx(math.hypot(0.5, 1.0), rel=0.15)
    f = next(iter(fixes.values()))
    assert f.fix == 3 and f.sats == 14 and f.eph == pytest.approx(sig_h)
    rtk = load_config({"sensors": {**REAL, "gps": "rtk"}}).sensor_suite.gps
    assert rtk.eph == pytest.approx(0.0094, abs=0.001) and rtk.epv == pytest.approx(0.018, abs=0.001)


def test_local_to_global_agrees_with_the_autopilots_conversion():
    to_g, origin = LocalToGlobal(*DEFAULT_HOME), GeoOrigin(*DEFAULT_HOME)
    for p in ((0.0, 0.0, 0.0), (1000.0, -250.0, 30.0), (-3000.0, 4000.0, 120.0)):
        assert origin.to_local(*to_g(p)) == pytest.approx(p, abs=1e-6)


def _link_run(scenario: dict, seconds: float) -> list[tuple[float, object, tuple]]:
    """(exchange time, decoded measurement copy of the GPS fields, true position) per exchange."""
    sim = Simulator(scenario)
    core = SimLinkCore(sim, 500.0, 1, home=DEFAULT_HOME)
    dec = MeasurementDecoder()
    out = []
    for _ in range(int(round(seconds * 500))):
        m = dec.decode(core.measurement())
        out.append((sim.t, m.gps_fresh, m.gps_time_usec, m.gps_lat_e7, m.gps_lon_e7, m.gps_alt_mm, m.gps_fix,
                    m.gps_vel_nwu, sim.pos))
        core.sim.step_held(0.5, 0.5, 0.0, 0.0, False, 2)
        core.time_usec = int(round(sim.t * 1e6))
    return out


def test_gps_latency_on_the_wire():
    """A vehicle gliding at 2 m/s (no ground, hovering rotors, ideal receiver): each HIL_GPS
    carries the true position of its output time minus the latency (110 ms)."""
    rows = _link_run({"ground": False, "initial": {"pos": [0, 0, 10], "vel": [2.0, 0.0, 0.0]}}, 1.0)
    origin = GeoOrigin(*DEFAULT_HOME)
    truth = {round(r[0] * 1e6): r[8] for r in rows}
    fixes = [r for r in rows if r[1]]
    assert len(fixes) == 9 and fixes[0][2] == 110_000  # 10 Hz, first output at 0.11 s
    for r in fixes:
        assert r[2] == round(r[0] * 1e6)  # stamped with the output (exchange) time
        x, y, _z = origin.to_local(r[3] * 1e-7, r[4] * 1e-7, r[5] * 1e-3)
        then = truth[r[2] - 110_000]
        assert x == pytest.approx(then[0], abs=0.01) and y == pytest.approx(then[1], abs=0.01)  # degE7 ≈ 1 cm
        assert abs(x - r[8][0]) > 0.15  # not the current position (2 m/s × 0.11 s = 0.22 m)
        assert r[7][0] == pytest.approx(2.0, abs=0.01)


def test_gps_outage_and_degradation_through_the_failure_system():
    fails = [{"type": "gps_loss", "t_start": 0.3, "t_end": 0.6},
             {"type": "gps_loss", "silent": True, "t_start": 1.0, "t_end": 1.3},
             {"type": "gps_degrade", "offset": [5.0, 0.0, 0.0], "fix_type": 3, "t_start": 1.5}]
    rows = _link_run({"sensors": {"gps": "ideal"}, "failures": fails}, 2.0)
    fixes = {r[2]: r for r in rows if r[1]}
    # a failure acts on the steps after its start: fixes of validity 0.4–0.6 s (outputs
    # 0.51–0.71 s) say NO_FIX; of 1.1–1.3 s (outputs 1.21–1.41 s) are not sent at all
    assert [fixes[t][6] for t in (410_000, 510_000, 610_000, 710_000, 810_000)] == [6, 1, 1, 1, 6]
    assert fixes[510_000][3] == 0
    assert not {1_210_000, 1_310_000, 1_410_000} & set(fixes) and fixes[1_110_000][6] == 6
    assert fixes[1_510_000][6] == 6
    origin = GeoOrigin(*DEFAULT_HOME)
    x = origin.to_local(fixes[1_710_000][3] * 1e-7, fixes[1_710_000][4] * 1e-7, 488.0)[0]
    assert x == pytest.approx(5.0, abs=0.02) and fixes[1_710_000][6] == 3
    sim = Simulator({"sensors": {"gps": "ideal"}})
    sim.inject_failure({"type": "gps_loss"})
    assert sim.aux.gps_dev.degradation.lost
    sim.clear_failure("gps_loss")
    assert not sim.aux.gps_dev.degradation.lost


def test_sensor_keys_are_validated():
    for bad, key in (({"gps": "gallileo"}, "sensors.gps"), ({"mag": "maybe"}, "sensors.mag"),
                     ({"suite": "perfect"}, "sensors.suite"), ({"baro": {"rate_hz": 30}}, "sensors.baro.rate_hz"),
                     ({"gps": {"latency": 0.1005}}, "sensors.gps"),
                     ({"imu": {"accel_noise": 0.1, "accel_noise_density": 1e-3}}, "sensors.imu.accel_noise")):
        with pytest.raises(ConfigError) as e:
            load_config({"sensors": bad})
        assert e.value.key == key, (bad, e.value)
    with pytest.raises(ConfigError, match="silent"):
        load_config({"failures": [{"type": "gps_loss", "silent": 2}]})
