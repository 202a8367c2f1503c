"""The flight log's groundtruth is the simulator's truth, and a clean hover raises no estimator
fault (issue 29): one in-process flight on the EKF each, the ULog read back with pyulog."""

from __future__ import annotations

import numpy as np
import pytest

pyulog = pytest.importorskip("pyulog")

from autopilot.app import build_autopilot  # noqa: E402
from simlink.frames import euler_to_quat  # noqa: E402
from sitl_tools.inprocess import run_inprocess  # noqa: E402


class RecordingEstimator:
    """The loop's estimator stage, recording every fresh ODOMETRY sample (the simulator's
    truth, as the decoder hands it over) before the EKF writes its estimate into the fields."""

    def __init__(self, inner, seen: dict[int, tuple]) -> None:
        self.inner, self.seen = inner, seen
        self.name, self.status = inner.name, inner.status

    def update(self, m):
        if m.state_fresh:
            self.seen[int(round(m.t * 1e6))] = (m.pos, m.vel, m.euler, m.rates)
        return self.inner.update(m)

    def set_land_state(self, landed: bool, armed: bool) -> None:
        self.inner.set_land_state(landed, armed)


def test_groundtruth_is_the_simulator_truth_with_a_100_hz_state_sample(tmp_path):
    """State sample at 100 Hz, exchanges at 500 Hz: before the fix, 399 of 500 records held the
    EKF's previous estimate (the decoder's object is reused). Now every groundtruth record is
    one of the simulator's samples, at its own time, and each sample is logged (once)."""
    parts = build_autopilot(script="t=2 arm; t=2.2 takeoff 1.5", speed=0.0, estimator="ekf")
    seen: dict[int, tuple] = {}
    parts.core.estimator = RecordingEstimator(parts.core.estimator, seen)
    scenario = {"sensors": {"suite": "realistic", "gps": "rtk", "state": {"rate_hz": 100}}}
    res = run_inprocess(6.0, parts=parts, scenario=scenario, log_dir=str(tmp_path), keep_rows=False)
    u = pyulog.ULog(res.log_paths[0][0][:-4] + ".ulg")
    lp = u.get_dataset("vehicle_local_position_groundtruth").data
    att = u.get_dataset("vehicle_attitude_groundtruth").data
    rate = u.get_dataset("vehicle_angular_velocity_groundtruth").data
    # the default log profile: position groundtruth every 20 ms, attitude and rates every 10 ms
    # (PX4's SYS_HITL intervals): 50 and 100 records a second of a 100 Hz sample, each one fresh
    for data, per_s in ((lp, 50), (att, 100), (rate, 100)):
        ts = data["timestamp_sample"]
        assert len(ts) > 3.8 * per_s and len(set(ts)) == len(ts)  # from arming (2 s) to 6 s, none twice
        assert set(ts) <= set(seen), "a groundtruth record at a time the simulator sent no sample"
        in_range = len([k for k in seen if ts[0] <= k <= ts[-1]])
        assert len(ts) >= 0.98 * in_range * per_s / 100
    truth = [seen[int(k)] for k in lp["timestamp_sample"]]
    pos = np.array([p for p, _v, _e, _w in truth])
    vel = np.array([v for _p, v, _e, _w in truth])
    np.testing.assert_allclose(lp["x"], pos[:, 0], atol=1e-5)  # NWU → NED
    np.testing.assert_allclose(lp["y"], -pos[:, 1], atol=1e-5)
    np.testing.assert_allclose(lp["z"], -pos[:, 2], atol=1e-5)
    np.testing.assert_allclose(lp["vz"], -vel[:, 2], atol=1e-5)
    q = np.array([euler_to_quat(*seen[int(k)][2]) for k in att["timestamp_sample"]])
    np.testing.assert_allclose(att["q[0]"], q[:, 0], atol=1e-6)
    np.testing.assert_allclose(att["q[3]"], -q[:, 3], atol=1e-6)
    w = np.array([seen[int(k)][3] for k in rate["timestamp_sample"]])
    np.testing.assert_allclose(rate["xyz[0]"], w[:, 0], atol=1e-6)
    # and the estimate is not the truth (the records are the EKF's in vehicle_local_position)
    est = u.get_dataset("vehicle_local_position").data
    assert not np.array_equal(est["z"][-100:], lp["z"][-100:])


def test_a_clean_hover_on_standard_sensors_raises_no_estimator_fault():
    """60 s: take-off, hover at 1.5 m on the `standard` receiver: no sensor fault, no
    estimator failsafe, no fault STATUSTEXT."""
    parts = build_autopilot(script="t=2 arm; t=2.2 takeoff 1.5", speed=0.0, estimator="ekf")
    seen_faults: list[int] = []
    active: set[str] = set()
    fs = parts.commander.core.supervisor.monitor  # the failsafe table's episodes

    def on_row(row) -> None:
        st = parts.core.estimator.status
        if st.faults:
            seen_faults.append(st.faults)
        active.update(fs.active())

    run_inprocess(60.0, parts=parts, scenario={"sensors": {"suite": "realistic", "gps": "standard"}},
                  keep_rows=False, on_row=on_row)
    st = parts.core.estimator.status
    assert st.initialised and not st.diverged and st.gps_fusing
    assert seen_faults == []
    assert active == set()


class MagStep:
    """The estimator stage with a magnetic disturbance on the sensor: from `t_step` the body
    field read by the magnetometer is offset by `step` [gauss] (what a current-carrying wire
    next to the compass does), before the EKF sees it."""

    def __init__(self, inner, t_step: float, step: tuple[float, float, float]) -> None:
        self.inner, self.t_step, self.step = inner, t_step, step
        self.name, self.status = inner.name, inner.status

    def update(self, m):
        if m.mag_fresh and m.time_usec * 1e-6 >= self.t_step:
            b, s = m.mag, self.step
            m.mag = (b[0] + s[0], b[1] + s[1], b[2] + s[2])
        return self.inner.update(m)

    def set_land_state(self, landed: bool, armed: bool) -> None:
        self.inner.set_land_state(landed, armed)


def test_a_magnetometer_step_in_flight_is_announced_once_and_the_vehicle_flies_on():
    """Hover on the EKF (rtk); a 0.3 G step on the magnetometer: within 5 s the commander's
    `est_sensor` row announces it (one STATUSTEXT), PX4's reaction is a warning: the vehicle
    holds on, armed, in Hold."""
    from support.flight import Flight

    from autopilot.commander import FlightMode
    from vehicle_sim.sensor_config import SENSOR_PROFILES

    f = Flight({"sensors": dict(SENSOR_PROFILES["rtk"])}, estimator="ekf")
    f.take_off(1.5, wait=2.0)
    f.run(2.0)
    t_step = f.t + 0.5
    f.ap.estimator = MagStep(f.ap.estimator, t_step, (0.0, 0.3, 0.0))
    n0 = len(f.events)
    flagged: list[float] = []
    f.run(8.0, each=lambda fl: flagged.append(fl.t) if fl.ap.estimator.status.faults else None)
    said = [e for e in f.events[n0:] if "estimator sensor fault" in e]
    assert said == ["Failsafe: estimator sensor fault (magnetometer heading innovations rejected)"], f.events[n0:]
    assert flagged and flagged[0] - t_step < 5.0
    assert f.cmdr.armed and f.cmdr.mode is FlightMode.HOLD


def test_a_gps_jump_in_flight_is_a_gps_fault_on_mavlink_and_the_position_loss_row():
    """Hover on the EKF (rtk); the receiver's fixes jump 5 m north (the simulator's gps_degrade
    failure): the GPS position is declared faulty, ESTIMATOR_STATUS carries GPS_GLITCH and the
    commander's position-aiding-lost row (PX4's position-invalid failsafe) warns once; once the
    estimate has been reset onto the fixes and they pass their gate for 5 s the fault clears
    and so does the row."""
    from pymavlink.dialects.v20 import common as mavlink
    from support.flight import Flight

    from autopilot.app import DEFAULT_HOME
    from autopilot.estimation.faults import FAULT_GPS_POS
    from autopilot.mavlink.adapter import CoreSnapshotSource
    from autopilot.mavlink.modes import ModeTable
    from autopilot.mavlink.streams import Builders
    from vehicle_sim.sensor_config import SENSOR_PROFILES

    f = Flight({"sensors": dict(SENSOR_PROFILES["rtk"])}, estimator="ekf")
    src = CoreSnapshotSource(f.ap, f.cmdr, DEFAULT_HOME)
    b = Builders(ModeTable(), 10.0)
    f.take_off(1.5, wait=2.0)
    f.run(2.0)
    assert not b.estimator_status(src()).flags & mavlink.ESTIMATOR_GPS_GLITCH
    n0 = len(f.events)
    f.sim.inject_failure({"type": "gps_degrade", "name": "jump", "offset": [5.0, 0.0, 0.0], "noise_scale": 1.0})
    glitch: list[float] = []
    t0 = f.t

    def each(fl) -> None:
        if fl.ap.estimator.status.faults & FAULT_GPS_POS and b.estimator_status(src()).flags & mavlink.ESTIMATOR_GPS_GLITCH:
            glitch.append(fl.t)

    f.run(4.0, each=each)
    assert glitch and glitch[0] - t0 < 0.11 + 2.5, glitch[:1]  # the latency, then EST_FAULT_T
    said = [e for e in f.events[n0:] if e.startswith("Failsafe: position aiding lost")]
    # one episode: it opens with the dead reckoning (no fix fused for 1 s), the fault keeps it
    assert len(said) == 1, f.events[n0:]
    f.run(8.0)
    assert f.ap.estimator.status.faults == 0 and "Position aiding lost: cleared" in f.events[n0:]
    assert f.cmdr.armed
