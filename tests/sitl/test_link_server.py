"""coax-sim's lockstep over real UDP, driven by a bare pymavlink client (no autopilot code)."""

from __future__ import annotations

import socket

import pytest
from pymavlink.dialects.v20 import common as mavlink
from support.sitl_support import Proc, pick_instance, stop_all

from simlink.ports import endpoints


class Client:
    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(5.0)
        self.addr = ("127.0.0.1", port)
        self.enc = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.parser = mavlink.MAVLink(None)

    def send(self, msg) -> None:
        self.sock.sendto(msg.pack(self.enc), self.addr)

    def heartbeat(self) -> None:
        self.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_COAXIAL, 0, 0, 0, 0, 3))

    def controls(self, t_usec: int, u=(0.0, 0.0, 0.0, 0.0), armed=False) -> None:
        self.send(mavlink.MAVLink_hil_actuator_controls_message(
            t_usec, [*u] + [0.0] * 12, mavlink.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0, 1))

    def exchange(self) -> dict:
        data = self.sock.recv(65535)
        return {m.get_type(): m for m in self.parser.parse_buffer(data)}

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def sim(tmp_path):
    n = pick_instance(80)
    pr = Proc(["-m", "vehicle_sim.server", "--speed", "0", "--instance", str(n), "--hold-after", "0.2",
               "--peer-timeout", "0.5"],
              str(tmp_path / "sim.log"), cwd=str(tmp_path))
    pr.wait_text("waiting for the autopilot", 20)
    c = Client(endpoints(n).sim_port)
    yield pr, c
    c.close()
    stop_all(pr)


def test_time_advances_only_with_controls_for_the_pending_time(sim):
    pr, c = sim
    c.heartbeat()
    first = c.exchange()
    assert first["HIL_SENSOR"].time_usec == 0
    assert first["ODOMETRY"].z == 0.0  # resting on the ground before anyone flies
    # nobody answers: the simulator re-sends the same pending time, then says it holds
    again = c.exchange()
    assert again["HIL_SENSOR"].time_usec == 0
    pr.wait_text("holding at t=0.000 s", 5)
    c.controls(123456)  # not the pending time: ignored
    assert c.exchange()["HIL_SENSOR"].time_usec == 0
    c.controls(0)
    nxt = c.exchange()
    while nxt["HIL_SENSOR"].time_usec == 0:  # a re-send may have been in flight
        nxt = c.exchange()
    assert nxt["HIL_SENSOR"].time_usec == 2000  # two 1 kHz physics steps per exchange
    assert nxt["ODOMETRY"].time_usec == 2000
    pr.wait_text("resuming at t=0.000 s", 5)


def test_lockstep_flight_of_many_exchanges_and_a_new_client_takes_over(sim):
    pr, c = sim
    c.heartbeat()
    t = c.exchange()["HIL_SENSOR"].time_usec
    for _ in range(500):  # 1 s of simulated time, full thrust: it must climb
        c.controls(t, (0.9, 0.9, 0.0, 0.0), armed=True)
        m = c.exchange()
        assert m["HIL_SENSOR"].time_usec == t + 2000
        t = m["HIL_SENSOR"].time_usec
    assert m["ODOMETRY"].z < -0.1  # NED: climbing is negative z
    c2 = Client(c.addr[1])  # another source while the first is alive: ignored
    try:
        c2.heartbeat()
        c2.controls(t, (0.0, 0.0, 0.0, 0.0))
        for _ in range(50):  # the first keeps the vehicle: its controls, its measurements
            c.controls(t, (0.9, 0.9, 0.0, 0.0), armed=True)
            m = c.exchange()
            assert m["HIL_SENSOR"].time_usec == t + 2000
            t = m["HIL_SENSOR"].time_usec
        c2.sock.setblocking(False)
        with pytest.raises(BlockingIOError):
            c2.sock.recv(65535)  # nothing was sent to the stranger
        c2.sock.setblocking(True)
        pr.wait_text("ignoring 127.0.0.1:", 5)
        # the first goes silent (a killed autopilot): after --peer-timeout a restarted one, from
        # another port, takes over and continues the held time
        c2.sock.settimeout(0.2)
        for _ in range(50):
            c2.heartbeat()
            try:
                m2 = c2.exchange()
                break
            except TimeoutError:
                continue
        assert m2["HIL_SENSOR"].time_usec == t  # continues the held time
        c2.sock.settimeout(5.0)
        c2.controls(t)
        nxt = c2.exchange()
        while nxt["HIL_SENSOR"].time_usec == t:  # a re-send may have been in flight
            nxt = c2.exchange()
        assert nxt["HIL_SENSOR"].time_usec == t + 2000
        pr.wait_text("autopilot now at", 5)
        assert pr.text().count("ignoring 127.0.0.1:") == 1  # one line per stranger
    finally:
        c2.close()


def test_paced_releases_are_never_early_when_slept_to(tmp_path):
    """--speed 1 with the default --release-spin 0: the simulator sleeps to each release time
    instead of busy-waiting its last 0.3 ms (docs/benchmarks.md, "Ten vehicles at real time").
    A sleep that returned early would release an exchange before its wall-clock time: no
    exchange may arrive before anchor + t_sim (late ones are the machine's load, allowed)."""
    import time

    n = pick_instance(80)
    pr = Proc(["-m", "vehicle_sim.server", "--speed", "1", "--instance", str(n)],
              str(tmp_path / "sim.log"), cwd=str(tmp_path))
    try:
        pr.wait_text("waiting for the autopilot", 20)
        c = Client(endpoints(n).sim_port)
        try:
            w0 = time.monotonic()  # before the simulator anchors its clock at our heartbeat
            c.heartbeat()
            t = c.exchange()["HIL_SENSOR"].time_usec
            c.controls(t)
            early = []
            for _ in range(250):  # 0.5 s of simulated time at real time
                m = c.exchange()
                arrived = time.monotonic() - w0
                t = m["HIL_SENSOR"].time_usec
                if arrived < t * 1e-6:  # released at anchor + t, the anchor after w0
                    early.append((t, arrived))
                c.controls(t)
            assert not early, f"released early: {early[:5]}"
            assert t == 500_000
        finally:
            c.close()
    finally:
        stop_all(pr)
