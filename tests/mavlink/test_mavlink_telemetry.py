"""Stream scheduling on a simulated wall clock: default rates, SET_MESSAGE_INTERVAL,
REQUEST_DATA_STREAM per link; STATUSTEXT chunking; the MAVProxy mode map. Real UDP sockets."""

from __future__ import annotations

import json
import time
from collections import Counter
from pathlib import Path

import pytest
from support.mavlink_harness import GcsClient, M

from autopilot.mavlink import DEFAULT_RATES_HZ, Endpoint, MavlinkServices, VehicleSnapshot
from autopilot.mavlink.modes import ModeTable
from autopilot.params import ParamRegistry

RATE_HZ = 500.0  # polls per simulated second, as the control loop


class Bench:
    """MavlinkServices over two links, polled at 500 Hz on a fake clock (no commander needed)."""

    def __init__(self, tmp: Path) -> None:
        self.a, self.b = GcsClient(), GcsClient()
        self.snap = VehicleSnapshot(valid=True, battery_voltage=11.9, battery_current=0.2,
                                    battery_consumed_mah=12.0, battery_remaining=0.97)
        self.now = 0.0
        self.svc = MavlinkServices(
            ParamRegistry(),
            None,
            lambda: self.snap,
            [Endpoint("A", ("127.0.0.1", 0), self.a.addr), Endpoint("B", ("127.0.0.1", 0), self.b.addr)],
            mission_file=None,
            clock=lambda: self.now,
        )
        self.a.vehicle = ("127.0.0.1", self.svc.links[0].local_port)
        self.b.vehicle = ("127.0.0.1", self.svc.links[1].local_port)

    def run(self, seconds: float) -> None:
        n = int(seconds * RATE_HZ)
        for _ in range(n):
            self.now += 1.0 / RATE_HZ
            self.snap.t = self.now
            self.svc.poll()

    def deliver(self) -> None:
        """Let sent datagrams arrive, then poll once to take them in."""
        time.sleep(0.05)
        self.run(1.0 / RATE_HZ)

    def counts(self, client: GcsClient, seconds: float) -> Counter:
        """Message counts on one client over `seconds` of the fake clock (read as they come,
        so the socket buffer never overflows)."""
        self.a.drain()
        self.b.drain()
        start = len(client.received)
        for _ in range(int(seconds * 20)):
            self.run(0.05)
            time.sleep(0.001)
            self.a.drain()
            self.b.drain()
        time.sleep(0.02)
        client.drain()
        return Counter(m.get_type() for m in client.received[start:])

    def close(self) -> None:
        self.svc.close()
        self.a.close()
        self.b.close()


@pytest.fixture
def bench(tmp_path):
    b = Bench(tmp_path)
    yield b
    b.close()


def test_default_rates(bench):
    bench.run(0.5)
    c = bench.counts(bench.a, 4.0)
    for msgid, hz in DEFAULT_RATES_HZ.items():
        name = M.mavlink_map[msgid].msgname
        per = 6 if name == "DEBUG_VECT" else (5 if name == "NAMED_VALUE_FLOAT" else 1)
        if name in ("HOME_POSITION", "ESTIMATOR_STATUS"):
            continue  # no home, no estimator status (truth) in this snapshot
        if name == "NAMED_VALUE_FLOAT":
            assert c[name] == 0  # no controller, no loop statistics in this snapshot
            continue
        if name == "DEBUG_VECT":
            assert c[name] == 0  # no controller internals: nothing to show
            continue
        assert abs(c[name] - hz * 4.0 * per) <= per, (name, c[name])
    assert abs(c["HEARTBEAT"] - 4) <= 1


def test_set_message_interval_is_per_link(bench):
    a, b = bench.a, bench.b
    a.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                          M.MAVLINK_MSG_ID_ATTITUDE, 100000, 0, 0, 0, 0, 0))
    a.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                          M.MAVLINK_MSG_ID_VFR_HUD, -1, 0, 0, 0, 0, 0))
    bench.deliver()
    assert a.recv("COMMAND_ACK", 1).result == M.MAV_RESULT_ACCEPTED
    ca, cb = bench.counts(a, 3.0), bench.counts(b, 3.0)
    assert abs(ca["ATTITUDE"] - 30) <= 1 and ca["VFR_HUD"] == 0
    assert abs(cb["ATTITUDE"] - 60) <= 1 and abs(cb["VFR_HUD"] - 12) <= 1
    # GET_MESSAGE_INTERVAL reports it; 0 restores the default
    a.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_GET_MESSAGE_INTERVAL, 0,
                                          M.MAVLINK_MSG_ID_ATTITUDE, 0, 0, 0, 0, 0, 0))
    bench.deliver()
    assert a.recv("MESSAGE_INTERVAL", 1).interval_us == 100000
    a.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                          M.MAVLINK_MSG_ID_ATTITUDE, 0, 0, 0, 0, 0, 0))
    bench.deliver()
    assert abs(bench.counts(a, 2.0)["ATTITUDE"] - 40) <= 1
    # an unknown message id cannot be streamed
    a.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 9999, 1000, 0, 0, 0, 0, 0))
    bench.deliver()
    assert a.recv("COMMAND_ACK", 1, cond=lambda m: m.command == M.MAV_CMD_SET_MESSAGE_INTERVAL).result == M.MAV_RESULT_UNSUPPORTED


def test_request_data_stream(bench):
    """MAVProxy's habit: REQUEST_DATA_STREAM ALL at 4 Hz; then stop EXTRA1."""
    a, b = bench.a, bench.b
    a.send(M.MAVLink_request_data_stream_message(1, 1, M.MAV_DATA_STREAM_ALL, 4, 1))
    a.send(M.MAVLink_request_data_stream_message(1, 1, M.MAV_DATA_STREAM_EXTRA1, 0, 0))
    bench.deliver()
    ca = bench.counts(a, 3.0)
    assert abs(ca["GLOBAL_POSITION_INT"] - 12) <= 1 and abs(ca["SYS_STATUS"] - 12) <= 1
    assert ca["ATTITUDE"] == 0 and ca["ATTITUDE_QUATERNION"] == 0
    assert abs(ca["HEARTBEAT"] - 3) <= 1  # not a data stream: unchanged
    assert abs(bench.counts(b, 3.0)["ATTITUDE"] - 60) <= 1  # the other link is untouched


def test_request_message_for_any_stream_and_unavailable(bench):
    a = bench.a
    a.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_BATTERY_STATUS, 0, 0, 0, 0, 0, 0))
    bench.deliver()
    assert a.recv("COMMAND_ACK", 1).result == M.MAV_RESULT_ACCEPTED
    assert a.recv("BATTERY_STATUS", 1) is not None
    # HOME_POSITION without a home: PX4's DENIED, and no STATUSTEXT (MAVSDK asks again every
    # 2 s until home is set: five requests at start-up put five lines on the ground station)
    for _ in range(5):
        a.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0))
        bench.deliver()
        ack = a.recv("COMMAND_ACK", 1)
        assert ack.command == M.MAV_CMD_REQUEST_MESSAGE and ack.result == M.MAV_RESULT_DENIED
    bench.run(0.05)
    assert a.recv_text(timeout=0.5) is None
    # the harness does see a STATUSTEXT sent at this point (the check above can fail)
    bench.svc.statustext(M.MAV_SEVERITY_WARNING, "marker")
    bench.run(0.01)
    assert a.recv_text(timeout=1) == "marker"


def test_statustext_chunks(bench):
    text = "x" * 49 + "y" * 60 + "z"  # 110 characters: three chunks with one id
    bench.svc.statustext(M.MAV_SEVERITY_WARNING, text)
    short = "short line"
    bench.svc.statustext(M.MAV_SEVERITY_INFO, short)
    bench.run(0.01)
    assert bench.a.recv_text(timeout=1) == text
    assert bench.a.recv_text(timeout=1) == short


def test_battery_from_the_simulator_and_unknown_without(bench):
    """BATTERY_STATUS / SYS_STATUS carry the simulator's battery; none sent → MAVLink's unknowns."""
    a = bench.a
    bench.run(1.2)
    time.sleep(0.05)
    a.drain()
    bat = next(m for m in reversed(a.received) if m.get_type() == "BATTERY_STATUS")
    assert (bat.voltages[0], bat.current_battery, bat.current_consumed, bat.battery_remaining) == (11900, 20, 12, 97)
    nan = float("nan")
    bench.snap.battery_voltage = bench.snap.battery_current = nan
    bench.snap.battery_consumed_mah = bench.snap.battery_remaining = nan
    start = len(a.received)
    bench.run(2.2)
    time.sleep(0.05)
    a.drain()
    new = a.received[start:]
    assert not [m for m in new if m.get_type() == "BATTERY_STATUS"]
    ss = next(m for m in reversed(new) if m.get_type() == "SYS_STATUS")
    assert (ss.voltage_battery, ss.current_battery, ss.battery_remaining) == (65535, -1, -1)


def test_mavproxy_mode_map_file_matches_the_mode_table():
    path = Path(__file__).resolve().parents[2] / "gcs_tools" / "data" / "mavproxy_modes.json"
    data = json.loads(path.read_text())
    assert data == ModeTable().mavproxy_map()
    names = set(data[str(M.MAV_TYPE_COAXIAL)].values())
    assert {"HOLD", "POSITION", "MISSION", "RETURN", "LAND", "OFFBOARD", "TAKEOFF", "ORBIT", "ALTITUDE",
            "STABILIZED"} == names
