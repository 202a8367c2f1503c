"""Failure injection over MAVLink: coax-sim's server on a real UDP socket, the simulator
component answering COMMAND_LONG MAV_CMD_USER_2 "inject failure" (vehicle_sim.failure_command),
the ground side's SimComponent client and the `coax-gcs disturb failure` CLI, and the failure
the simulator then has (type, values, frames, timing), its log line and its clearing."""

from __future__ import annotations

import logging
import math
import re
import socket
import threading

import pytest
from pymavlink.dialects.v20 import common as M

from gcs_tools import cli
from gcs_tools.client import CommandError, SimComponent
from vehicle_sim import failure_command as fc
from vehicle_sim import injection as inj
from vehicle_sim.server import SimLinkCore, SimServer
from vehicle_sim.sim_config import load_config
from vehicle_sim.simulator import Simulator

NAN = math.nan
SYSID = 3


@pytest.fixture()
def server():
    sim = Simulator(load_config({"initial": {"pos": [0.0, 0.0, 1.0]},
                                 "failures": [{"type": "meas_noise", "name": "scenario noise",
                                               "pos": 0.01, "t_start": 100.0}]}))
    core = SimLinkCore(sim, 500.0, SYSID, 488.0)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    srv = SimServer(core, port, speed=0.0)
    th = threading.Thread(target=srv.serve, daemon=True)
    th.start()
    sc = SimComponent("127.0.0.1", port, sysid=SYSID)
    yield sim, sc, port
    sc.close()
    srv.stop()
    th.join(5)
    srv.close()


def _only(sim: Simulator, index: int):
    (f,) = [f for f in sim.failures.failures if f.index == index]
    return f


def _number(text: str) -> int:
    m = re.search(r"failure #(\d+) ", text)
    assert m, text
    return int(m.group(1))


def test_rotor_and_servo_failures_reach_the_plant(server, caplog):
    sim, sc, _ = server
    with caplog.at_level(logging.INFO):
        text = sc.failure(fc.ROTOR_EFFICIENCY, 1, 0.64)
        assert re.fullmatch(r"failure #1 rotor_efficiency: rotor 1 efficiency 0.64 from t=0.000 s",
                            text), text
        # eqs. 2–3 see Ω√e: thrust and drag torque of rotor 1 × 0.64
        assert sim.failures.gain1 == pytest.approx(0.8) and sim.failures.gain2 == 1.0
        n = _number(sc.failure(fc.SERVO_STUCK, 2, 0.1))
        assert _only(sim, n).stuck_at == {"cy": pytest.approx(0.1)}
        n = _number(sc.failure(fc.SERVO_SLOW, NAN, 0.5, 0.2))
        f = _only(sim, n)
        assert f.axes == ("cx", "cy") and (f.rate_max, f.tau) == pytest.approx((0.5, 0.2))
        assert sim.failures.servo_on
    # logged by the simulator with its time when they act, by the injector with the command
    assert "failure injected at t=0.000 s: rotor_efficiency#1 (rotor 1 efficiency 0.64)" in caplog.text
    assert "failure injected at t=0.000 s: servo_stuck#2" in caplog.text


def test_measurement_failures_in_mavlink_frames(server):
    sim, sc, _ = server
    true = sim.sensor.latest
    # bias: position NED (1, 2, 3) m and rates FRD (0.1, 0.2, 0.3) rad/s → NWU/FLU (x, −y, −z)
    sc.failure(fc.MEAS_BIAS, 1, 1.0, 2.0, 3.0)
    sc.failure(fc.MEAS_BIAS, 4, 0.1, 0.2, 0.3)
    m = sim.measurement
    assert m.pos == pytest.approx((true.pos[0] + 1.0, true.pos[1] - 2.0, true.pos[2] - 3.0), abs=1e-12)
    assert m.rates == pytest.approx((true.rates[0] + 0.1, true.rates[1] - 0.2, true.rates[2] - 0.3),
                                    abs=1e-7)  # (float32 params)
    assert m.vel == pytest.approx(true.vel, abs=1e-12)
    n = _number(sc.failure(fc.MEAS_NOISE, 3, 0.01, 0.02, 0.03))
    f = _only(sim, n)
    assert f.vectors == {"euler": pytest.approx((0.01, 0.02, 0.03))} and f.stream is not None
    sc.failure(fc.CLEAR)
    n = _number(sc.failure(fc.MEAS_DROPOUT, 0.0, 0.0, 0.0, 0.0))  # values ignored (tools send 0)
    assert [f.type for f in sim.failures.active] == ["meas_dropout"]
    sc.failure(fc.CLEAR, n)
    sc.failure(fc.MEAS_FROZEN)
    assert [f.type for f in sim.failures.active] == ["meas_frozen"]


def test_delay_and_duration_in_simulated_time(server):
    sim, sc, _ = server
    sim.t = 4.0  # as if it had flown 4 s (the server steps only with an autopilot)
    text = sc.failure(fc.MEAS_DROPOUT, NAN, NAN, NAN, NAN, 1.5, 2.0)
    assert "from t=5.500 s for 2 s" in text
    f = _only(sim, _number(text))
    assert (f.t_start, f.t_end) == pytest.approx((5.5, 7.5)) and not f.active
    f = _only(sim, _number(sc.failure(fc.ROTOR_EFFICIENCY, 2, 0.5, NAN, NAN, NAN, 0.0)))
    assert f.t_end == math.inf and f.active  # duration 0 = until cleared


def test_clear_by_number_by_type_and_all(server):
    sim, sc, _ = server
    a = _number(sc.failure(fc.ROTOR_EFFICIENCY, 1, 0.5))
    b = _number(sc.failure(fc.MEAS_BIAS, 2, 0.1, 0.0, 0.0))
    c = _number(sc.failure(fc.MEAS_BIAS, 1, 0.1, 0.0, 0.0))
    assert f"rotor_efficiency#{a}" in sc.failure(fc.CLEAR, a)
    assert sim.failures.gain1 == 1.0
    text = sc.failure(fc.CLEAR, NAN, fc.MEAS_BIAS)
    assert f"meas_bias#{b}" in text and f"meas_bias#{c}" in text
    assert [f.name for f in sim.failures.failures] == ["scenario noise"]
    with pytest.raises(CommandError) as e:
        sc.failure(fc.CLEAR, a)  # already gone: say so, and what there is
    assert e.value.result == M.MAV_RESULT_DENIED
    assert f"no failure #{a} (failures: #0 scenario noise)" in str(e.value)
    assert "scenario noise" in sc.failure(fc.CLEAR)  # all: the scenario's schedule too
    assert sim.failures.failures == []
    assert sc.failure(fc.CLEAR) == "no failures to clear"


@pytest.mark.parametrize("args, needle", [
    ((fc.ROTOR_EFFICIENCY, 1, 1.5), "param3 efficiency 1.5 must be in [0, 1]"),
    ((fc.ROTOR_EFFICIENCY, 3, 0.5), "param2 rotor 3 is not one of 0, 1, 2"),
    ((fc.ROTOR_EFFICIENCY, 1), "param3 efficiency is required"),
    ((fc.SERVO_STUCK, 5, 0.0), "param2 axis"),
    ((fc.SERVO_STUCK, 1, 2.0), "param3 angle [rad] 2 must be in [-1.5708, 1.5708]"),
    ((fc.SERVO_SLOW, 1), "servo slow needs param3 rate limit"),
    ((fc.SERVO_SLOW, 1, -1.0), "param3 rate limit [rad/s] -1 must be in (0, 1000]"),
    ((fc.MEAS_BIAS, NAN, 1.0), "param2 channel (1 pos, 2 vel, 3 euler, 4 rates) is required"),
    ((fc.MEAS_BIAS, 1, math.inf), "param3 bias inf must be in [-1000, 1000]"),
    ((fc.MEAS_NOISE, 2, 0.1, -0.1), "param4 noise sigma -0.1 must be in [0, 100]"),
    ((fc.MEAS_DROPOUT, NAN, NAN, NAN, NAN, -1.0), "param6 delay [s] -1 must be in [0, 1e+06]"),
    ((fc.MEAS_FROZEN, NAN, NAN, NAN, NAN, NAN, math.inf), "param7 duration"),
    ((11,), "type 11 is not one of 0..10"),
    ((1.5,), "kind 1.5 is not 0..10"),
    ((fc.SENSOR_FAULT, 7, 1), "param2 sensor (1 accel, 2 gyro, 3 mag, 4 baro, 5 battery, 6 gps) 7 is not"),
    ((fc.SENSOR_FAULT, NAN, 1), "param2 sensor (1 accel, 2 gyro, 3 mag, 4 baro, 5 battery, 6 gps) is required"),
    ((fc.SENSOR_FAULT, 6, 1), "param3 mode (1 off, 2 stuck, 3 wrong) 1 is not one of 2"),
    ((fc.SENSOR_FAULT, 5, 2), "param3 mode (1 off, 2 stuck, 3 wrong) 2 is not one of 1, 3"),
    ((fc.SENSOR_FAULT, 4, 1, 1e5), "param4 magnitude 100000 must be in [-10000, 10000]"),
    ((fc.CLEAR, NAN, fc.SENSOR_FAULT, 9), "param4 sensor 9 is not one of 1, 2, 3, 4, 5, 6"),
    ((fc.CLEAR, NAN, fc.SENSOR_FAULT, 4), "no failure sensor_fault baro"),
    ((fc.GPS_LOSS, 2), "param2 silent (1: no HIL_GPS, 0: NO_FIX) 2 is not one of 0, 1"),
    ((fc.GPS_DEGRADE, -1.0), "param2 noise scale -1 must be in [0, 1000]"),
    ((fc.CLEAR, 2.5), "param2 failure number 2.5 must be an integer >= 0"),
    ((fc.CLEAR, NAN, 11), "param3 type 11 is not one of 1, 2, 3, 4, 5, 6, 7, 8, 9, 10"),
])
def test_refusals_say_why(server, args, needle):
    sim, sc, _ = server
    with pytest.raises(CommandError) as e:
        sc.failure(*args)
    assert e.value.result == M.MAV_RESULT_DENIED
    assert "simulator refused the failure (DENIED): failure refused" in str(e.value) or \
        "failure: kind" in str(e.value)
    assert needle in str(e.value), str(e.value)
    assert len(sim.failures.failures) == 1  # nothing added: only the scenario's


def test_next_user_command_is_unsupported(server):
    _sim, sc, _ = server
    with pytest.raises(CommandError) as e:
        sc.command(M.MAV_CMD_USER_3, "thing", (1.0, 0, 0, 0, 0, 0, 0))
    assert e.value.result == M.MAV_RESULT_UNSUPPORTED
    assert inj.CMD_FAILURE == 31011


# ------------------------------------------------------------------ the CLI
def _gcs(port: int, *args: str) -> list[str]:
    return ["--sim", f"127.0.0.1:{port}", "--sysid", str(SYSID), "disturb", *args]


def test_cli_failure_and_failure_off(server, capsys):
    sim, _sc, port = server
    assert cli.main(_gcs(port, "failure", "bias", "--pos", "1", "0", "0", "--euler", "0", "0", "90",
                         "--duration", "3")) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2 and all("meas_bias" in line and "for 3 s" in line for line in out)
    euler = [f for f in sim.failures.failures if "euler" in f.vectors][0]
    assert euler.vectors["euler"] == pytest.approx((0.0, 0.0, -math.pi / 2))  # NED yaw 90° → NWU −π/2
    assert cli.main(_gcs(port, "failure", "servo-stuck", "--axis", "cx", "--angle", "5")) == 0
    n = _number(capsys.readouterr().out)
    assert _only(sim, n).stuck_at == {"cx": pytest.approx(math.radians(5))}
    assert cli.main(_gcs(port, "failure", "servo-slow", "--rate-max", "30")) == 0
    capsys.readouterr()
    assert cli.main(_gcs(port, "failure-off", f"servo_stuck#{n}")) == 0
    assert f"servo_stuck#{n}" in capsys.readouterr().out
    assert cli.main(_gcs(port, "failure-off", "bias")) == 0
    assert [f.type for f in sim.failures.failures] == ["meas_noise", "servo_slow"]
    assert cli.main(_gcs(port, "failure-off")) == 0
    assert sim.failures.failures == []


@pytest.mark.parametrize("args, needle", [
    (("failure",), "disturb failure needs a TYPE: one of rotor, servo-stuck"),
    (("failure", "melt"), "disturb failure needs a TYPE 'melt'"),
    (("failure", "rotor"), "needs --efficiency"),
    (("failure", "bias"), "needs --pos, --vel, --euler and/or --rates"),
    (("failure", "servo-slow"), "needs --rate-max DEG/S and/or --tau S"),
    (("failure-off", "x#y"), "expected #N"),
    (("force", "rotor"), "disturb force takes no TYPE argument"),
    (("failure", "rotor", "--efficiency", "1.2"),
     "simulator refused the failure (DENIED): failure refused: param3 efficiency 1.2 must be in [0, 1]"),
    (("failure-off", "#7"), "no failure #7 (failures: #0 scenario noise)"),
])
def test_cli_errors_are_one_line(server, capsys, args, needle):
    _sim, _sc, port = server
    assert cli.main(_gcs(port, *args)) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("coax-gcs: error: ") and needle in err[0], err


def test_cli_gps_loss_and_degradation_reach_the_receiver(server, capsys):
    """`disturb failure gps-loss` / `gps-degrade`: the simulated receiver loses its fix or
    degrades (offset NED → NWU), through the real "inject failure" command."""
    sim, _sc, port = server
    assert cli.main(_gcs(port, "failure", "gps-loss", "--silent", "--duration", "10")) == 0
    assert "gps_loss" in capsys.readouterr().out
    d = sim.aux.gps_dev.degradation
    assert d.lost and d.silent
    assert cli.main(_gcs(port, "failure-off", "gps-loss")) == 0
    capsys.readouterr()
    assert not sim.aux.gps_dev.degradation.lost
    assert cli.main(_gcs(port, "failure", "gps-degrade", "--noise-scale", "4", "--pos", "1", "2", "3")) == 0
    capsys.readouterr()
    d = sim.aux.gps_dev.degradation
    assert d.noise_scale == 4.0 and d.offset == pytest.approx((1.0, -2.0, -3.0)) and not d.lost


def test_cli_sensor_faults_reach_the_link(server, capsys):
    """`disturb failure sensor --sensor S --mode M [--magnitude X]`: the simulator's sensor fault
    (what MAV_CMD_INJECT_FAILURE's sensor units send), active for the link; `failure-off
    sensor` clears every one. Bad combinations are refused by the simulator in one line."""
    sim, _sc, port = server
    assert cli.main(_gcs(port, "failure", "sensor", "--sensor", "baro", "--mode", "wrong",
                         "--magnitude", "7")) == 0
    assert "sensor_fault: baro wrong 7" in capsys.readouterr().out
    assert sim.failures.sensor_active == {"baro": ("wrong", 7.0)}
    assert cli.main(_gcs(port, "failure", "sensor", "--sensor", "gyro", "--mode", "off")) == 0
    capsys.readouterr()
    assert set(sim.failures.sensor_active) == {"baro", "gyro"}
    assert cli.main(_gcs(port, "failure-off", "sensor")) == 0
    assert "failures cleared" in capsys.readouterr().out
    assert sim.failures.sensor_active == {}
    assert cli.main(_gcs(port, "failure", "sensor", "--sensor", "battery", "--mode", "stuck")) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "param3 mode (1 off, 2 stuck, 3 wrong) 2 is not one of 1, 3" in err[0], err
    assert cli.main(_gcs(port, "failure", "sensor", "--mode", "off")) == 1
    assert "needs --sensor" in capsys.readouterr().err
