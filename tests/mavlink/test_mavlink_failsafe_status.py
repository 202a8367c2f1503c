"""Failsafes reach the ground station: HEARTBEAT system_status and SYS_STATUS health bits."""

from __future__ import annotations

from support.mavlink_harness import M, connect

from autopilot.commander.failsafe import BIT_BATTERY, BIT_MEAS, MONITORED_BITS


def _status(c):
    hb = c.recv("HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1)
    ss = c.recv("SYS_STATUS")
    return hb, ss


def test_healthy_vehicle_reports_standby_and_all_monitored_bits_healthy(tmp_path):
    v, (c,) = connect(tmp_path)
    try:
        c.heartbeat()
        v.wait_sim(1.0)
        hb, ss = _status(c)
        assert hb.system_status == M.MAV_STATE_STANDBY
        assert ss.onboard_control_sensors_present & MONITORED_BITS == MONITORED_BITS
        assert ss.onboard_control_sensors_health & MONITORED_BITS == MONITORED_BITS
    finally:
        v.stop()


def test_low_battery_on_the_ground_is_critical_and_clears_the_battery_bit(tmp_path):
    v, (c,) = connect(tmp_path, scenario={"battery": {"initial_charge": 0.10}})
    try:
        c.heartbeat()
        v.wait_sim(2.0)
        hb = c.recv("HEARTBEAT", cond=lambda m: m.system_status == M.MAV_STATE_CRITICAL,
                    timeout=10.0)
        assert hb is not None
        ss = c.recv("SYS_STATUS", cond=lambda m: not m.onboard_control_sensors_health & BIT_BATTERY,
                    timeout=10.0)
        assert ss is not None
        assert ss.onboard_control_sensors_health & BIT_MEAS == BIT_MEAS  # only the battery is bad
        ack = c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert ack.result == M.MAV_RESULT_DENIED  # arming refused while the condition holds
    finally:
        v.stop()


def test_measurement_loss_in_flight_is_an_emergency_not_boot(tmp_path):
    v, (c,) = connect(tmp_path)
    try:
        c.heartbeat()
        v.wait_sim(1.0)
        with v.lock:
            assert v.parts.commander.arm().accepted
            assert v.parts.commander.takeoff(2.0).accepted
        v.wait_sim(8.0)
        with v.lock:
            v.sim.inject_failure({"type": "meas_dropout"})
        hb = c.recv("HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1
                    and m.system_status == M.MAV_STATE_EMERGENCY, timeout=10.0)
        assert hb is not None  # a stale measurement must not read as MAV_STATE_BOOT
        ss = c.recv("SYS_STATUS", cond=lambda m: not m.onboard_control_sensors_health & BIT_MEAS,
                    timeout=10.0)
        assert ss is not None
    finally:
        v.stop()
