"""MAV_CMD_INJECT_FAILURE the PX4 way against `coax-sitl` (two processes, real UDP): refused
with DENIED while SYS_FAILURE_EN = 0, SYS_FAILURE_EN set as MAVSDK sets it (PARAM_SET INT32,
bytewise), each supported unit × type carried out by the simulator and FAILURE_TYPE_OK
restoring it, bad input refused with PX4's codes and nothing injected, GPS off in flight
answered by the failsafe. Then the same flow with MAVSDK itself (the failure_injection example's
calls), skipped when it is not installed."""

from __future__ import annotations

import time

import pytest
from support.sitl_support import (
    Proc,
    gcs_port_args,
    mavsdk_system,
    pick_instance,
    set_int_as_mavsdk,
    sitl_endpoints,
    wait_for,
)

from gcs_tools.client import VehicleClient

from pymavlink.dialects.v20 import development as M  # isort: skip

NAN = float("nan")
GPS, BARO, MOTOR, SERVO = (M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_UNIT_SENSOR_BARO,
                           M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_UNIT_SYSTEM_SERVO)
GYRO, AIRSPEED, LINK = (M.FAILURE_UNIT_SENSOR_GYRO, M.FAILURE_UNIT_SENSOR_AIRSPEED,
                        M.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL)
OK, OFF, STUCK, WRONG = (M.FAILURE_TYPE_OK, M.FAILURE_TYPE_OFF, M.FAILURE_TYPE_STUCK,
                         M.FAILURE_TYPE_WRONG)


@pytest.fixture(scope="module")
def sitl(tmp_path_factory):
    d = tmp_path_factory.mktemp("failure_inject")
    n = pick_instance(90)
    p = Proc(["-m", "sitl_tools.sitl", "--instance", str(n), *gcs_port_args(n), "--speed", "2",
              "--log-level", "WARNING", "--log-dir", str(d / "logs")], str(d / "sitl.log"), cwd=str(d))
    ep = sitl_endpoints(n)
    c = VehicleClient(f"udpout:127.0.0.1:{ep.api_local}", ep.sysid, timeout=10)
    try:
        c.connect(60.0)
        yield c, p, ep
    finally:
        c.close()
        p.signal(15)
        try:
            p.wait(15)
        finally:
            p.kill()


def inject(c: VehicleClient, unit: float, typ: float, instance: float = 0.0):
    """What MAVSDK's failure.inject sends: COMMAND_LONG to the autopilot, param1..3; the
    MAV_RESULT and every STATUSTEXT of the next second (the simulator's answer follows)."""
    since = time.monotonic()
    r = c.command(M.MAV_CMD_INJECT_FAILURE, unit, typ, instance, check=False)
    c.pump(1.0)
    return r, " | ".join(c.recent_text(since, M.MAV_SEVERITY_DEBUG))


def test_inject_failure_px4_semantics(sitl):
    c, p, ep = sitl
    c.wait_ready_to_arm(60.0)
    # disabled (the default): DENIED, said, and nothing reaches the simulator
    r, text = inject(c, GPS, OFF)
    assert r == M.MAV_RESULT_DENIED and "SYS_FAILURE_EN = 0" in text
    assert "failure injected at" not in p.text()

    assert set_int_as_mavsdk(c, "SYS_FAILURE_EN", 1) == (M.MAV_PARAM_TYPE_INT32, 1)

    # bad input: PX4's codes, a STATUSTEXT, nothing injected
    for args, code, needle in (
        ((AIRSPEED, OFF), M.MAV_RESULT_UNSUPPORTED, "sensor_airspeed off is not simulated"),
        ((BARO, M.FAILURE_TYPE_SLOW), M.MAV_RESULT_UNSUPPORTED, "sensor_baro slow is not simulated"),
        ((BARO, OFF, 2), M.MAV_RESULT_DENIED, "baro instance 2"),
        ((GPS, M.FAILURE_TYPE_GARBAGE), M.MAV_RESULT_UNSUPPORTED, "sensor_gps garbage is not"),
        ((77, OFF), M.MAV_RESULT_UNSUPPORTED, "77 off is not simulated"),
        ((MOTOR, OFF, 3), M.MAV_RESULT_DENIED, "motor instance 3"),
        ((SERVO, STUCK, 7), M.MAV_RESULT_DENIED, "servo instance 7"),
        ((GPS + 0.5, OFF), M.MAV_RESULT_DENIED, "param1 failure unit 4.5 must be an integer"),
        ((GPS, -1), M.MAV_RESULT_DENIED, "param2 failure type -1"),
        ((GPS, NAN), M.MAV_RESULT_DENIED, "param2 failure type nan"),
    ):
        r, text = inject(c, *args)
        assert r == code and needle in text, (args, r, text)
    assert "failure injected at" not in p.text()

    # every supported unit × type, on the ground: the simulator's account, then OK restores
    for unit, typ, inst, sim_says in (
        (GPS, WRONG, 0, "gps_degrade"),
        (MOTOR, OFF, 1, "rotor_efficiency"),
        (MOTOR, OFF, 0, "rotor_efficiency"),
        (SERVO, STUCK, 2, "servo_stuck"),
        (SERVO, STUCK, 0, "servo_stuck"),
    ):
        r, text = inject(c, unit, typ, inst)
        assert r == M.MAV_RESULT_ACCEPTED and "failure injected" in text, (unit, typ, text)
        assert "simulator: failure #" in text and sim_says in text, text
        r, text = inject(c, unit, OK)
        assert r == M.MAV_RESULT_ACCEPTED and "restored" in text, text
        assert "simulator: failures cleared" in text and sim_says in text, text
        assert "refused" not in text, text  # the OK's clear of a type with nothing: not said
    log = p.text()
    assert log.count("failure injected at") == 5 and log.count("failure cleared at") == 5

    # GPS off in flight (MAVSDK's example flies up first): the estimator's and failsafe's word
    c.arm()
    c.takeoff(3.0)
    c.wait_until(lambda tm: tm.mode == "Hold" and tm.alt_rel > 2.8, 60, "the take-off")
    r, text = inject(c, GPS, OFF)
    assert r == M.MAV_RESULT_ACCEPTED and "gps_loss" in text, text
    since = time.monotonic() - 1.5
    c.wait_until(lambda tm: any("position aiding lost" in t for t in c.recent_text(since)), 20,
                 "the GPS-loss failsafe")
    r, text = inject(c, GPS, OK)
    assert r == M.MAV_RESULT_ACCEPTED and "gps_loss" in text, text
    c.land()
    c.wait_until(lambda tm: not tm.armed, 90, "landed and disarmed")


def test_mavsdk_failure_injection_flow(sitl):
    """MAVSDK's own calls (set_param_int, failure.inject): accepted, the GPS off and back."""
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.plugins.failure import Failure, FailureError, FailureType, FailureUnit
    from mavsdk.plugins.param import Param

    c, p, ep = sitl
    sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection(f"udpin://0.0.0.0:{ep.api_remote}")
        s = mavsdk_system(sdk, ep.sysid)
        prm, fail = Param(s), Failure(s)
        prm.set_param_int("SYS_FAILURE_EN", 0)
        with pytest.raises(FailureError, match="DENIED|DISABLED"):  # MAVSDK: either
            fail.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
        prm.set_param_int("SYS_FAILURE_EN", 1)  # the example's first step (timed out before)
        assert prm.get_param_int("SYS_FAILURE_EN") == 1
        before = p.text().count("failure injected at")
        cleared = p.text().count("failure cleared at")
        end = time.monotonic() + 10
        while True:  # MAVSDK's failure plugin learns SYS_FAILURE_EN = 1 from its param cache,
            try:     # a moment later (the example flies first): DISABLED until then, sent never
                fail.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
                break
            except FailureError as e:
                if "DISABLED" not in str(e) or time.monotonic() > end:
                    raise
                time.sleep(0.2)
        with pytest.raises(FailureError, match="UNSUPPORTED"):
            fail.inject(FailureUnit.SENSOR_AIRSPEED, FailureType.OFF, 0)
        fail.inject(FailureUnit.SENSOR_GPS, FailureType.OK, 0)
        wait_for(lambda: p.text().count("failure cleared at") > cleared, 10, "the GPS back")
        assert p.text().count("failure injected at") == before + 1
        prm.set_param_int("SYS_FAILURE_EN", 0)
    finally:
        del sdk


def _said(c: VehicleClient, needle: str, since: float, timeout: float, what: str) -> None:
    c.wait_until(lambda tm: any(needle in t for t in c.recent_text(since, M.MAV_SEVERITY_DEBUG)),
                 timeout, what)


def test_baro_off_gyro_wrong_and_link_off_in_flight(sitl):
    """In a hover: the barometer off (its timeout said, the height kept from GPS, OK: recovered),
    the gyro wrong (the heading innovations fail), the MAVLink signal off (nothing arrives on the
    link, the GCS-loss failsafe acts as on a real loss: Return; OK: the link is back)."""
    c, p, ep = sitl
    c.pump(1.0)  # (the PARAM_VALUEs of the test before)
    assert set_int_as_mavsdk(c, "SYS_FAILURE_EN", 1)[1] == 1
    assert c.param_set("NAV_DLL_ACT", 3.0) == 3.0  # Return on a GCS loss (PX4's default: off)
    assert c.param_set("COM_DL_LOSS_T", 3.0) == 3.0  # (simulated s: the SITL may lag --speed)
    c.wait_ready_to_arm(60.0)
    c.arm()
    c.takeoff(3.0)
    c.wait_until(lambda tm: tm.mode == "Hold" and tm.alt_rel > 2.8, 60, "the take-off")

    since = time.monotonic()
    r, text = inject(c, BARO, OFF)
    assert r == M.MAV_RESULT_ACCEPTED and "sensor_fault: baro off" in text, text
    _said(c, "Baro #0 fail: TIMEOUT", since, 10, "the barometer's timeout")
    _said(c, "EKF height source: GPS", since, 10, "the GPS height fallback")
    baro = M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    health = [m.onboard_control_sensors_health for m in c.pump(3.0) if m.get_type() == "SYS_STATUS"]
    assert health and not health[-1] & baro, health  # SYS_STATUS: the barometer unhealthy
    assert abs(c.tm.alt_rel - 3.0) < 0.5, c.tm.alt_rel  # held on the GPS height
    since = time.monotonic()
    r, text = inject(c, BARO, OK)
    assert r == M.MAV_RESULT_ACCEPTED and "restored" in text, text
    _said(c, "Baro #0 recovered", since, 10, "the barometer back")
    health = [m.onboard_control_sensors_health for m in c.pump(1.5) if m.get_type() == "SYS_STATUS"]
    assert health and health[-1] & baro, health

    since = time.monotonic()
    r, text = inject(c, GYRO, WRONG)
    assert r == M.MAV_RESULT_ACCEPTED and "sensor_fault: gyro wrong" in text, text
    _said(c, "Mag heading innovation test failed", since, 15, "the heading innovations")
    r, text = inject(c, GYRO, OK)
    assert r == M.MAV_RESULT_ACCEPTED and "restored" in text, text
    c.pump(2.0)

    r, text = inject(c, LINK, OFF)  # the ACK and its STATUSTEXT leave before the cut
    assert r == M.MAV_RESULT_ACCEPTED and "failure injected: system_mavlink_signal off" in text
    c.pump(0.5)
    heard = c.pump(6.0)  # > COM_DL_LOSS_T
    assert heard == [], [m.get_type() for m in heard][:10]
    r = c.command(M.MAV_CMD_INJECT_FAILURE, LINK, OK, 0, check=False)
    assert r == M.MAV_RESULT_ACCEPTED
    c.pump(1.0)
    assert c.tm.mode == "Return", c.tm.mode  # the GCS-loss failsafe acted
    c.land()
    c.wait_until(lambda tm: not tm.armed, 90, "landed and disarmed")
    assert c.param_set("NAV_DLL_ACT", 0.0) == 0.0
    assert c.param_set("COM_DL_LOSS_T", 10.0) == 10.0
