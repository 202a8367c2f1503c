"""Disturbance injection over MAVLink: coax-sim's server on a real UDP socket, the simulator
component answering COMMAND_LONG MAV_CMD_USER_1 (vehicle_sim.injection), the ground side's
SimComponent client, and the true disturbance the plant then applies."""

from __future__ import annotations

import math
import socket
import threading
import time

import pytest
from pymavlink.dialects.v20 import common as M

from autopilot.sensors import SensorInput
from gcs_tools.client import CommandError, SimComponent
from simlink.actuation import ActuatorEncoder
from simlink.measurement import MeasurementDecoder
from vehicle_sim import injection as inj
from vehicle_sim.server import SimLinkCore, SimServer
from vehicle_sim.sim_config import load_config
from vehicle_sim.simulator import Simulator


@pytest.fixture()
def server():
    sim = Simulator(load_config({"initial": {"pos": [0.0, 0.0, 1.0]}}))
    core = SimLinkCore(sim, 500.0, 3, 488.0)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    srv = SimServer(core, port, speed=0.0)
    th = threading.Thread(target=srv.serve, daemon=True)
    th.start()
    sc = SimComponent("127.0.0.1", port, sysid=3)
    yield sim, srv, sc, port
    sc.close()
    srv.stop()
    th.join(5)
    srv.close()


def test_force_torque_wind_and_off(server):
    sim, _srv, sc, _ = server
    m = sim.mass
    text = sc.disturb(inj.FORCE_STEP, 0.2, -0.1, 0.3)
    assert "force step" in text
    d = sim.disturbance
    # NED (0.2, −0.1, 0.3) N → NWU (0.2, 0.1, −0.3) N; F̄ = F/m is what ϑ1 estimates
    assert d.force == pytest.approx((0.2, 0.1, -0.3), rel=1e-6)
    assert d.fbar == pytest.approx((0.2 / m, 0.1 / m, -0.3 / m), rel=1e-6)
    sc.disturb(inj.TORQUE_STEP, 0.01, 0.02, -0.03)
    assert sim.disturbance.torque == pytest.approx((0.01, -0.02, 0.03), rel=1e-6)
    sc.disturb(inj.WIND, 2.0, 0.0, 0.0)
    assert sim.disturbance.air == pytest.approx((2.0, 0.0, 0.0))
    assert sim._c_drag > 0  # drag acts once the schedule has air
    assert "off" in sc.disturb(inj.OFF)
    d = sim.disturbance
    assert d.force == (0.0, 0.0, 0.0) and d.torque == (0.0, 0.0, 0.0) and d.air == (0.0, 0.0, 0.0)


def test_paper_profiles_timed_from_injection(server):
    sim, _srv, sc, _ = server
    sim.t = 5.0  # as if the flight had run 5 s (the server steps only with an autopilot)
    sc.disturb(inj.PAPER_FORCE, 1.0, -1.0, -1.0, math.nan)
    sc.disturb(inj.PAPER_MOMENT, 0.3, -0.3, -0.5, 0.1)
    el_f, el_m = sim.dist.elements[-2], sim.dist.elements[-1]
    acc = [0.0] * 12
    t = 5.0 + 25.0
    el_f.add(t, acc)
    el_m.add(t, acc)
    m = sim.mass
    s = inj.PAPER_FORCE_STAGGER
    # continuous start: sin(ω(t − t_i)) from each onset; x at once, y 20 s later, z not yet
    assert acc[0] == pytest.approx(m * math.sin(0.1 * (25.0 - s[0])))
    assert acc[1] == pytest.approx(m * math.sin(0.1 * (25.0 - s[1])))
    assert acc[2] == 0.0
    assert acc[6:9] == pytest.approx([0.3 * math.sin(2.5), 0.3 * math.sin(2.5), 0.5 * math.sin(2.5)])


def test_duration_and_delay(server):
    sim, _srv, sc, _ = server
    sc.disturb(inj.FORCE_STEP, 1.0, 0.0, 0.0, math.nan, 2.0, 1.0)
    el = sim.dist.elements[-1]
    assert (el.t_start, el.t_end) == pytest.approx((1.0, 3.0))


@pytest.mark.parametrize("args, needle", [
    ((inj.FORCE_STEP, math.inf, 0.0, 0.0), "must be finite"),
    ((inj.FORCE_SINE, 1.0, 0.0, 0.0, 0.0), "frequency"),
    ((inj.GUST, 80.0, 1.0, 1.0), "<= 50"),
    ((42,), "not one of 0..8"),
])
def test_refusals_say_why(server, args, needle):
    _sim, _srv, sc, _ = server
    with pytest.raises(CommandError) as e:
        sc.disturb(*args)
    assert e.value.result == M.MAV_RESULT_DENIED
    assert needle in str(e.value)


def test_other_commands_unsupported_and_other_targets_ignored(server):
    _sim, _srv, _sc, port = server
    mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
    parser = M.MAVLink(None)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.settimeout(1.0)
    try:
        s.sendto(M.MAVLink_command_long_message(3, inj.SIM_COMPID, M.MAV_CMD_NAV_TAKEOFF, 0,
                                                0, 0, 0, 0, 0, 0, 2).pack(mav), ("127.0.0.1", port))
        msgs = parser.parse_buffer(s.recvfrom(4096)[0])
        assert msgs[0].get_type() == "COMMAND_ACK"
        assert msgs[0].result == M.MAV_RESULT_UNSUPPORTED
        assert msgs[0].get_srcComponent() == inj.SIM_COMPID and msgs[0].get_srcSystem() == 3
        # for another system: no answer
        s.sendto(M.MAVLink_command_long_message(9, inj.SIM_COMPID, inj.CMD_DISTURB, 0,
                                                1, 1, 0, 0, 0, 0, 0).pack(mav), ("127.0.0.1", port))
        with pytest.raises(TimeoutError):
            s.recvfrom(4096)
    finally:
        s.close()


def test_a_ground_tool_heartbeat_does_not_take_over_the_sim_link(server):
    """The autopilot stays the simulator's peer when a GCS sends a HEARTBEAT to the port."""
    sim, srv, _sc, port = server
    ap = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    ap.settimeout(2.0)
    try:
        enc = ActuatorEncoder(3)
        dec = MeasurementDecoder(SensorInput)
        ap.sendto(enc.heartbeat(), ("127.0.0.1", port))
        t0 = dec.decode(ap.recvfrom(65535)[0]).time_usec  # (the decoder reuses its object)
        peer = srv.peer
        mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
        gcs.sendto(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, 8, 0, 0, 0, 3).pack(mav),
                   ("127.0.0.1", port))
        time.sleep(0.2)
        assert srv.peer == peer
        ap.sendto(enc.encode(t0, 0.0, 0.0, 0.0, 0.0, False), ("127.0.0.1", port))
        end = time.monotonic() + 2.0
        t_next = t0
        while t_next == t0 and time.monotonic() < end:  # skip re-sends of the pending t0
            t_next = dec.decode(ap.recvfrom(65535)[0]).time_usec
        assert t_next > t0  # lockstep continues with the autopilot
    finally:
        ap.close()
        gcs.close()


def test_no_simulator_is_one_clear_error():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    sc = SimComponent("127.0.0.1", port)
    try:
        with pytest.raises(CommandError, match="no answer from the simulator"):
            sc.disturb(inj.OFF, retries=2, ack_timeout=0.2)
    finally:
        sc.close()
