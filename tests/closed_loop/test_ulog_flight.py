"""One in-process flight's ULog read by pyulog: the topics, no dropouts, the PX4 frames (NED/FRD)
against the same flight's CSV rows, parameters at start and changed in flight, and the fields PX4
Flight Review's plotting code reads (its `configured_plots.py`: the position, attitude, rate,
actuator, battery, GPS and status plots)."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

pyulog = pytest.importorskip("pyulog")

from autopilot.app import build_autopilot  # noqa: E402
from autopilot.ulog.topics import TOPICS  # noqa: E402
from sitl_tools.inprocess import run_inprocess  # noqa: E402

SCRIPT = "t=0 arm; t=0.2 takeoff 2; t=4 goto 2 1 2; t=9 land"

#: topic → fields Flight Review's plots read (configured_plots.py, plotting helpers)
FLIGHT_REVIEW_FIELDS = {
    "vehicle_local_position": ["x", "y", "z", "vx", "vy", "vz"],  # position, velocity plots
    "vehicle_local_position_setpoint": ["x", "y", "z", "vx", "vy", "vz"],
    "vehicle_local_position_groundtruth": ["x", "y", "z", "vx", "vy", "vz"],
    "vehicle_attitude": ["q[0]", "q[1]", "q[2]", "q[3]"],  # roll/pitch/yaw computed from q
    "vehicle_attitude_setpoint": ["q_d[0]", "q_d[1]", "q_d[2]", "q_d[3]", "yaw_sp_move_rate"],
    "vehicle_attitude_groundtruth": ["q[0]", "q[1]", "q[2]", "q[3]"],
    "vehicle_angular_velocity": ["xyz[0]", "xyz[1]", "xyz[2]"],  # rate plots, FFT, PSD
    "vehicle_angular_velocity_groundtruth": ["xyz[0]", "xyz[1]", "xyz[2]"],
    "vehicle_rates_setpoint": ["roll", "pitch", "yaw"],
    "actuator_outputs": ["noutputs", "output[0]", "output[1]", "output[2]", "output[3]"],
    "sensor_combined": ["accelerometer_m_s2[0]", "accelerometer_m_s2[1]",
                        "accelerometer_m_s2[2]", "gyro_rad[0]", "gyro_rad[1]", "gyro_rad[2]"],
    "battery_status": ["voltage_v", "voltage_filtered_v", "current_a", "discharged_mah",
                       "remaining"],
    "vehicle_gps_position": ["lat", "lon", "alt", "eph", "epv", "satellites_used", "fix_type",
                             "noise_per_ms", "jamming_indicator", "vel_m_s"],
    "vehicle_global_position": ["lat", "lon", "alt"],
    "vehicle_status": ["nav_state", "arming_state", "is_vtol", "vehicle_type",
                       "in_transition_mode", "rc_signal_lost"],
}


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    d = tmp_path_factory.mktemp("ulog_flight")
    parts = build_autopilot(script=SCRIPT, speed=0.0)
    n = [0]

    def on_row(row):
        n[0] += 1
        if n[0] == 3000:  # a parameter change in flight (6 s)
            parts.registry.set("MPC_XY_CRUISE", 1.25)

    res = run_inprocess(12.0, parts=parts, log_dir=str(d), keep_rows=False, on_row=on_row)
    csv_path, _ = res.log_paths[0]
    ulg = csv_path[:-4] + ".ulg"
    with open(csv_path, newline="") as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], rows[1:]
    cols = {c: np.array([float(r[i]) if c != "mode" else 0.0 for r in body])
            for i, c in enumerate(head) if c != "mode"}
    return pyulog.ULog(ulg), cols, ulg


EKF_ONLY = {"estimator_status", "estimator_status_flags", "yaw_estimator_status"}
STICKS_ONLY = {"manual_control_setpoint", "manual_control_switches"}  # logged once sticks arrive


def test_every_topic_is_there_without_dropouts(flight):
    u, cols, _ = flight
    names = {d.name for d in u.data_list}
    assert names == set(TOPICS) - EKF_ONLY - STICKS_ONLY  # on the truth, no sticks
    assert u.dropouts == []
    assert u.msg_info_dict["sys_name"] == "coaxpilot"
    assert {"ver_sw", "ver_hw", "sys_airframe"} <= set(u.msg_info_dict)
    att = u.get_dataset("vehicle_attitude").data["timestamp"]
    # the default profile (SDLOG_PROFILE 1): PX4's 50 ms for vehicle_attitude, 20 ms for the rates
    assert np.all(np.diff(att) == 50000) and att[0] == round(cols["t"][0] * 1e6)
    assert np.all(np.diff(u.get_dataset("vehicle_angular_velocity").data["timestamp"]) == 20000)
    assert np.all(np.diff(u.get_dataset("vehicle_local_position").data["timestamp"]) == 100000)


def test_default_profile_is_within_px4s_size(flight):
    """≤ 3 MB per minute of flight (docs/logs.md, "Sizes"): this flight is 12 s."""
    _, cols, ulg = flight
    import os

    per_min = os.path.getsize(ulg) * 60.0 / (cols["t"][-1] - cols["t"][0])
    assert per_min <= 3e6, per_min


def test_high_rate_profile_logs_the_control_topics_every_tick(tmp_path):
    """SDLOG_PROFILE 1 + 16 (PX4's high-rate bit): the control topics every tick, the rest at
    the default's rates; bit 16 alone: only the high-rate topics (PX4's logger does the same)."""
    for profile, rest in ((17, True), (16, False)):
        parts = build_autopilot(script="t=0 arm; t=0.2 takeoff 1; t=2 land", speed=0.0)
        parts.registry.set("SDLOG_PROFILE", profile)
        d = tmp_path / str(profile)
        res = run_inprocess(3.0, parts=parts, log_dir=str(d), keep_rows=False)
        u = pyulog.ULog(res.log_paths[0][0][:-4] + ".ulg")
        names = {x.name for x in u.data_list}
        for topic in ("vehicle_attitude", "vehicle_rates_setpoint", "mixer_status", "sensor_combined"):
            assert np.all(np.diff(u.get_dataset(topic).data["timestamp"]) == 2000), (profile, topic)
        assert ("vehicle_local_position" in names) == rest, profile
        assert ("vehicle_status" in names) == rest, profile


def test_parameters_at_start_and_the_change_in_flight(flight):
    u, _, _ = flight
    reg = build_autopilot().registry
    assert set(reg.names()) <= set(u.initial_parameters)
    assert u.initial_parameters["MPC_XY_CRUISE"] == pytest.approx(reg.get("MPC_XY_CRUISE"))
    ch = [(name, v) for _, name, v in u.changed_parameters]
    assert ch == [("MPC_XY_CRUISE", pytest.approx(1.25))]


def _at(cols, ts):
    """CSV row index of each ULog timestamp [µs]."""
    t_us = np.round(cols["t"] * 1e6).astype(np.int64)
    idx = np.searchsorted(t_us, ts)
    assert np.array_equal(t_us[idx], ts)
    return idx


@pytest.mark.parametrize("topic", ["vehicle_local_position", "vehicle_local_position_groundtruth"])
def test_local_position_is_the_csv_flipped_to_ned(flight, topic):
    u, cols, _ = flight
    d = u.get_dataset(topic).data
    i = _at(cols, d["timestamp"])
    # the default profile: PX4's 100 ms for the estimate, its SYS_HITL 20 ms for the truth
    assert len(i) >= (600 if topic.endswith("groundtruth") else 120) - 1
    for ned, nwu, sign in (("x", "pos_x", 1), ("y", "pos_y", -1), ("z", "pos_z", -1),
                           ("vx", "vel_x", 1), ("vy", "vel_y", -1), ("vz", "vel_z", -1)):
        np.testing.assert_allclose(d[ned], sign * cols[nwu][i], atol=1e-5, rtol=1e-6)
    assert d["z"].min() < -1.8  # climbed to 2 m: up is −z in NED
    assert d["x"].max() > 1.8 and d["y"].max() > 0.8  # `goto 2 1 2`: 2 m north, 1 m east
    np.testing.assert_allclose(d["heading"], -cols["yaw"][i], atol=1e-6)


def test_attitude_quaternion_is_frd_to_ned(flight):
    u, cols, _ = flight
    d = u.get_dataset("vehicle_attitude").data
    i = _at(cols, d["timestamp"])
    w, x, y, z = (d[f"q[{k}]"] for k in range(4))
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    np.testing.assert_allclose(roll, cols["roll"][i], atol=1e-5)
    np.testing.assert_allclose(pitch, -cols["pitch"][i], atol=1e-5)
    dy = np.angle(np.exp(1j * (yaw + cols["yaw"][i])))
    assert np.max(np.abs(dy)) < 1e-5
    r = u.get_dataset("vehicle_angular_velocity").data
    np.testing.assert_allclose(r["xyz[1]"], -cols["rate_y"][_at(cols, r["timestamp"])], atol=1e-5)


def test_the_fields_flight_review_plots(flight):
    u, _, _ = flight
    for topic, fields in FLIGHT_REVIEW_FIELDS.items():
        d = u.get_dataset(topic).data
        missing = [f for f in fields if f not in d]
        assert not missing, f"{topic} lacks {missing}"
        assert all(np.all(np.isfinite(d[f])) for f in fields), topic
    out = u.get_dataset("actuator_outputs").data
    assert out["noutputs"][0] == 4 and np.ptp(out["output[0]"]) > 0  # not constant: plotted
    st = u.get_dataset("vehicle_status").data
    assert {2} <= set(st["arming_state"]) and 17 in set(st["nav_state"])  # armed, takeoff
    gps = u.get_dataset("vehicle_gps_position").data
    assert abs(gps["lat"][0] * 1e-7 - 47.397742) < 1e-4
    assert not math.isnan(float(u.get_dataset("battery_status").data["voltage_v"][0]))


def test_log_plot_and_log_csv_read_the_ulg(flight, tmp_path):
    """`coax-gcs log plot FILE.ulg` maps the topics back to the CSV's frame; `log csv` writes
    one CSV per topic."""
    from gcs_tools.cli import main
    from gcs_tools.ulog_table import read_ulog_table

    u, cols, ulg = flight
    tab = read_ulog_table(ulg)
    i = _at(cols, np.round(np.array(tab["t"]) * 1e6).astype(np.int64))
    for c in ("pos_y", "pos_z", "ref_pos_y", "pitch", "yaw", "pitch_d", "omega1_cmd", "theta1_z"):
        np.testing.assert_allclose(tab[c], cols[c][i], atol=1e-4, err_msg=c)
    assert main(["log", "plot", ulg, "--out", str(tmp_path / "plots")]) == 0
    assert len(list((tmp_path / "plots").glob("*.png"))) >= 3
    assert main(["log", "csv", ulg, "--out", str(tmp_path / "csv")]) == 0
    names = {p.name.split("_sys1_1_", 1)[1] for p in (tmp_path / "csv").glob("*.csv")}
    assert {"vehicle_local_position_0.csv", "tracking_errors_0.csv"} <= names


def test_on_the_ekf_the_estimate_and_its_status_are_logged(tmp_path):
    """EST_TYPE = ekf on the realistic sensors: estimator_status at 5 Hz (PX4's 200 ms), its
    flags at 10 Hz, and
    vehicle_local_position is the estimate (close to, but not, the groundtruth)."""
    parts = build_autopilot(script="t=2 arm; t=2.2 takeoff 1.5", speed=0.0, estimator="ekf")
    res = run_inprocess(8.0, parts=parts, scenario={"sensors": {"suite": "realistic", "gps": "rtk"}},
                        log_dir=str(tmp_path), keep_rows=False)
    u = pyulog.ULog(res.log_paths[0][0][:-4] + ".ulg")
    st = u.get_dataset("estimator_status").data
    fl = u.get_dataset("estimator_status_flags").data
    assert 28 <= len(st["timestamp"]) <= 32  # 5 Hz from arming (t = 2 s) to 8 s
    assert 55 <= len(fl["timestamp"]) <= 65  # 10 Hz
    assert np.all(np.isfinite(st["pos_test_ratio"])) and np.all(st["pos_test_ratio"] < 1.0)
    assert fl["cs_tilt_align"][-1] == 1 and fl["cs_gps"][-1] == 1
    assert fl["cs_inertial_dead_reckoning"][-1] == 0
    est = u.get_dataset("vehicle_local_position").data
    tru = u.get_dataset("vehicle_local_position_groundtruth").data
    same = np.isin(tru["timestamp"], est["timestamp"])  # the truth's 20 ms grid holds the 100 ms one
    assert same.sum() == len(est["timestamp"])
    dz = est["z"][-10:] - tru["z"][same][-10:]
    assert np.all(np.abs(dz) < 0.1)  # (PX4's EKF2 GPS noise: ≈ 5 cm just after the climb) and np.any(dz != 0.0)
    assert tru["z"][-1] < -1.3  # NED: 1.5 m up, flown on the estimate
    # the receiver's fixes as they arrive (10 Hz, the rtk profile's noise), not the state
    gps = u.get_dataset("vehicle_gps_position").data
    assert 55 <= len(gps["timestamp"]) <= 65 and set(gps["fix_type"]) == {6}  # RTK fixed
    assert np.all(gps["eph"] > 0) and np.all(gps["eph"] < 0.1)
    lat = gps["lat"] * 1e-7
    assert 0 < np.std(lat[-20:]) * 111_000 < 0.1  # metres: noisy, at the centimetre level
    # the emergency yaw estimator once it runs (in the air): 1 Hz, its weights a distribution,
    # and in a hover it does not claim to know the yaw (not valid: no horizontal acceleration)
    gsf = u.get_dataset("yaw_estimator_status").data
    assert 3 <= len(gsf["timestamp"]) <= 7 and np.all(np.diff(gsf["timestamp"]) == 1_000_000)
    w = np.column_stack([gsf[f"weight[{i}]"] for i in range(5)])
    assert np.allclose(w.sum(axis=1), 1.0, atol=1e-5) and not gsf["yaw_composite_valid"].any()


def test_sticks_are_logged_as_pxs_manual_control_setpoint(tmp_path):
    """MANUAL_CONTROL's axes (here handed to the commander every 40 ms from 3 s to 5 s) in
    manual_control_setpoint at PX4's 200 ms, valid until COM_RC_LOSS_T after the last one; the
    switches once (Flight Review's "Manual Control Inputs" reads both)."""
    parts = build_autopilot(script="t=0 arm; t=0.2 takeoff 2", speed=0.0)
    last = [-1.0]

    def on_row(row):
        t = row[0]
        if 3.0 <= t <= 5.0 and t - last[0] >= 0.04 - 1e-9:
            last[0] = t
            assert parts.commander.manual_control(t, 200, 300, 750, -100).accepted

    res = run_inprocess(7.0, parts=parts, log_dir=str(tmp_path), keep_rows=False, on_row=on_row)
    u = pyulog.ULog(res.log_paths[0][0][:-4] + ".ulg")
    m = u.get_dataset("manual_control_setpoint").data
    assert np.all(np.diff(m["timestamp"]) == 200000)
    on = m["valid"] == 1
    assert np.all(m["roll"] == np.float32(0.3)) and np.all(m["pitch"] == np.float32(0.2))
    assert np.all(m["yaw"] == np.float32(-0.1)) and np.all(m["throttle"] == np.float32(0.5))
    assert np.all(m["data_source"] == 2) and np.all(m["sticks_moving"] == 1)
    t_on = m["timestamp"][on] * 1e-6
    assert 3.0 <= t_on.min() and t_on.max() <= 5.5 and not on[-1]  # lost 0.5 s after 5 s
    sw = u.get_dataset("manual_control_switches").data
    assert len(sw["timestamp"]) == 1 and sw["mode_slot"][0] == 0 and sw["kill_switch"][0] == 0
