"""EKF2_* values from the parameter store are the ones the running filter uses after a restart
(docs/estimation.md, "Parameters at start"): set over MAVLink (pymavlink PARAM_SET), saved by
the parameter service, loaded by the next autopilot's services after its estimator was built."""

from __future__ import annotations

import pytest
from support.mavlink_harness import M, connect

from autopilot.app import DEFAULT_HOME
from autopilot.estimation import make_estimator
from autopilot.estimation.params import define_estimator_params
from autopilot.geo import GeoOrigin
from autopilot.params import ParamRegistry
from autopilot.sensors import SensorInput

REAL32 = M.MAV_PARAM_TYPE_REAL32


def _set(c, name: str, value: float) -> None:
    c.send(M.MAVLink_param_set_message(1, 1, name.encode(), value, REAL32))
    got = c.recv("PARAM_VALUE", 3, lambda m: m.param_id == name)
    assert got.param_value == pytest.approx(value)


def test_stored_ekf2_values_reach_the_filter_after_a_restart(tmp_path):
    v, (c,) = connect(tmp_path, estimator="ekf")
    try:
        c.recv("HEARTBEAT", 3)
        _set(c, "EKF2_GPS_DELAY", 150.0)
        _set(c, "EKF2_GPS_P_NOISE", 0.03)
        assert c.command_long(M.MAV_CMD_PREFLIGHT_STORAGE, 1).result == M.MAV_RESULT_ACCEPTED
    finally:
        c.close()
        v.stop()
    v2, (c2,) = connect(tmp_path, estimator="ekf")  # a new autopilot on the same state
    try:
        reg = v2.parts.registry
        assert reg.get_float("EKF2_GPS_DELAY") == 150.0  # the list shows it (as before)
        v2.wait_sim(0.5)  # the filter has started on the first IMU samples
        with v2.lock:
            ekf = v2.parts.core.estimator
            s = ekf.settings
            assert ekf.status.initialised
            assert s.gps_delay_s == pytest.approx(0.150) and s.gps_p_noise == pytest.approx(0.03)
            assert ekf._horizon == pytest.approx(0.150)  # the fusion horizon follows the delay
        c2.send(M.MAVLink_param_request_read_message(1, 1, b"EKF2_GPS_DELAY", -1))
        assert c2.recv("PARAM_VALUE", 3, lambda m: m.param_id == "EKF2_GPS_DELAY").param_value == 150.0
    finally:
        c2.close()
        v2.stop()


def test_settings_are_read_at_the_filter_start_not_after():
    """Set before the first IMU sample: used. Set in flight: not (it takes effect at the next
    start, as PX4's stored parameters at boot); a simulator restart is such a start."""
    reg = ParamRegistry()
    define_estimator_params(reg)
    ekf = make_estimator("ekf", reg, GeoOrigin(*DEFAULT_HOME))
    status = ekf.status
    reg.set("EKF2_GPS_DELAY", 80.0)
    m = SensorInput(time_usec=1_000_000, accel=(0.0, 0.0, 9.80665), gyro=(0.0, 0.0, 0.0))
    ekf.update(m)
    assert ekf.settings.gps_delay_s == pytest.approx(0.080)
    reg.set("EKF2_GPS_DELAY", 120.0)
    ekf.update(SensorInput(time_usec=1_002_000, accel=(0.0, 0.0, 9.80665)))
    assert ekf.settings.gps_delay_s == pytest.approx(0.080)
    ekf.update(SensorInput(time_usec=2_000, accel=(0.0, 0.0, 9.80665)))  # time went back
    assert ekf.settings.gps_delay_s == pytest.approx(0.120)
    assert ekf.status is status and status.initialised  # the commander's object, reset in place


def test_stored_est_type_chooses_the_estimator_at_the_next_start(tmp_path):
    """EST_TYPE set over MAVLink and saved applies when coax-autopilot next starts without
    --estimator (as PX4's estimator selection at the next boot); --estimator overrides it for
    one run; without ground-station links (no store) or with a damaged file: ekf."""
    from autopilot.app import build_parser, start_estimator
    from autopilot.mavlink.wiring import param_file_path

    store = param_file_path(tmp_path, 1)
    v, (c,) = connect(tmp_path, estimator="ekf", param_file=store)
    try:
        c.recv("HEARTBEAT", 3)
        _set(c, "EST_TYPE", 0.0)  # truth
        assert c.command_long(M.MAV_CMD_PREFLIGHT_STORAGE, 1).result == M.MAV_RESULT_ACCEPTED
    finally:
        c.close()
        v.stop()

    def chosen(*argv: str) -> str:
        return start_estimator(build_parser().parse_args(["--state-dir", str(tmp_path), *argv]), 1)

    assert chosen() == "truth"
    assert chosen("--estimator", "ekf") == "ekf"
    assert chosen("--no-gcs") == "ekf"
    assert start_estimator(build_parser().parse_args(["--state-dir", str(tmp_path / "none")]), 1) == "ekf"
    store.write_text(store.read_text(encoding="utf-8")[:-20], encoding="utf-8")  # damaged
    assert chosen() == "ekf"
