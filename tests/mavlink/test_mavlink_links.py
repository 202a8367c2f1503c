"""Links: several ground stations, replies to whoever spoke, MAVLink 1 fallback, extra outputs,
and bad input counted while the vehicle keeps flying. Real UDP on 127.0.0.1."""

from __future__ import annotations

import socket
import struct

import pytest
from support.mavlink_harness import GcsClient, M, Vehicle, connect

from autopilot.mavlink import Endpoint, Link, LinkError, parse_endpoint


def test_parse_endpoint():
    assert parse_endpoint("udp:10.0.0.2:14560") == Endpoint("udp:10.0.0.2:14560", None, ("10.0.0.2", 14560))
    assert parse_endpoint("udpin:0.0.0.0:14570").local == ("0.0.0.0", 14570)
    for bad in ("tcp:1.2.3.4:5", "udp:host", "udp:h:0", "udp:h:70000", "udp:h:x", "udp::14550"):
        with pytest.raises(LinkError, match="--mavlink"):
            parse_endpoint(bad)


def test_taken_port_is_a_clear_error():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    try:
        with pytest.raises(LinkError, match=f"^GCS link: UDP port {port} is already in use$"):
            Link(Endpoint("GCS link", ("127.0.0.1", port), None), 1, 1)
    finally:
        s.close()


def test_two_ground_stations_on_one_link_and_replies_to_the_asker(tmp_path):
    a = GcsClient(sysid=255)
    b = GcsClient(sysid=254)
    v = Vehicle(tmp_path, [a.addr])  # a is the link's default remote (like QGC on 14550)
    a.vehicle = b.vehicle = ("127.0.0.1", v.ports[0])
    v.start()
    try:
        b.heartbeat()  # b becomes a peer of the same link by speaking to it
        assert a.recv("HEARTBEAT", 3) is not None
        assert b.recv("HEARTBEAT", 3) is not None
        # both get telemetry
        assert a.recv("ATTITUDE", 2) and b.recv("ATTITUDE", 2)
        # a reply goes only to the asker
        b.send(M.MAVLink_ping_message(42, 1, 0, 0))
        assert b.recv("PING", 2).target_system == 254
        assert a.collect("PING", 0.5) == []
        ack = b.command_long(M.MAV_CMD_REQUEST_MESSAGE, 148)
        assert ack.target_system == 254 and b.recv("AUTOPILOT_VERSION", 2)
        assert a.collect(("COMMAND_ACK", "AUTOPILOT_VERSION"), 0.5) == []
        # a parameter change is told to everyone
        b.send(M.MAVLink_param_set_message(1, 1, b"MPC_XY_VEL_MAX", 4.0, M.MAV_PARAM_TYPE_REAL32))
        cond = lambda m: m.param_id == "MPC_XY_VEL_MAX"  # noqa: E731
        assert b.recv("PARAM_VALUE", 2, cond).param_value == 4.0
        assert a.recv("PARAM_VALUE", 2, cond).param_value == 4.0
    finally:
        a.close()
        b.close()
        v.stop()


def test_mavlink1_peer_gets_mavlink1(tmp_path):
    c = GcsClient(mavlink1=True)
    v = Vehicle(tmp_path, [None])  # no default remote: the link answers whoever speaks
    c.vehicle = ("127.0.0.1", v.ports[0])
    v.start()
    try:
        c.heartbeat()
        c.send(M.MAVLink_param_request_read_message(1, 1, b"", 0))
        assert c.recv("PARAM_VALUE", 3) is not None
        c.collect("HEARTBEAT", 1.2)
        assert c.raw and all(d[0] == M.PROTOCOL_MARKER_V1 for d in c.raw)
        # MAVLink-2-only messages (id > 255) are not sent to it
        assert not [m for m in c.received if m.get_msgId() > 255]
        assert v.services.links[0].stats.tx_skipped_v1 > 0
        # the same vehicle still speaks MAVLink 2 to a MAVLink 2 peer on the same link
        c2 = GcsClient()
        c2.vehicle = c.vehicle
        c2.heartbeat()
        assert c2.recv("ODOMETRY", 3) is not None
        assert all(d[0] == M.PROTOCOL_MARKER_V2 for d in c2.raw)
        c2.close()
    finally:
        c.close()
        v.stop()


def test_extra_output_endpoint(tmp_path):
    """--mavlink udp:HOST:PORT: telemetry to an extra address from an ephemeral port."""
    c = GcsClient()
    extra = parse_endpoint(f"udp:127.0.0.1:{c.addr[1]}")
    v = Vehicle(tmp_path, [], extra=[extra])
    v.start()
    try:
        hb = c.recv("HEARTBEAT", 3)
        assert hb is not None and hb.type == M.MAV_TYPE_COAXIAL
    finally:
        c.close()
        v.stop()


def test_bad_input_is_counted_and_the_vehicle_keeps_flying(tmp_path):
    v, (c,) = connect(tmp_path)
    try:
        c.recv("HEARTBEAT", 3)
        svc = v.services
        link = svc.links[0]
        good = c.pack(M.MAVLink_param_request_read_message(1, 1, b"MPC_XY_VEL_MAX", -1))
        bad_crc = bytearray(good)
        bad_crc[-1] ^= 0xFF
        c.send_raw(b"\x00garbage that is not mavlink\xff" * 3)  # bad prefix
        c.send_raw(bytes(bad_crc))  # bad CRC
        c.send_raw(good[:-5])  # truncated
        # a well-framed packet with an unknown message id (MAVLink 2, id 0xABCDE)
        hdr = struct.pack("<BBBBBBBHB", 0xFD, 1, 0, 0, 0, 255, 190, 0xBCDE, 0x0A)
        c.send_raw(hdr + b"\x01" + b"\x00\x00")
        # messages for another system, or another component of ours, are ignored
        c.send(M.MAVLink_command_long_message(7, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
        c.send(M.MAVLink_command_long_message(1, 99, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
        # a message we do not handle
        c.send(M.MAVLink_rc_channels_override_message(1, 1, *([1500] * 8)))
        # NaN / out-of-range fields
        c.send(M.MAVLink_param_set_message(1, 1, b"MPC_XY_VEL_MAX", float("nan"), 9))
        c.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 7.0)  # param1 neither 0 nor 1 → DENIED
        # the good message after all that still gets its answer
        c.send_raw(good)
        assert c.recv("PARAM_VALUE", 3, cond=lambda m: m.param_id == "MPC_XY_VEL_MAX") is not None
        assert c.recv("COMMAND_ACK", 0.1) is None  # the other-target commands got no ack
        s = link.stats
        assert s.rx_bad >= 2 and s.rx_truncated >= 1 and s.rx_unknown >= 1
        assert svc.stats.rx_other_target == 2
        assert svc.stats.rx_unhandled >= 1
        assert svc.params.refused >= 1
        assert not v.parts.commander.armed
        t0 = v.t
        v.wait_sim(t0 + 1.0)  # still stepping
        ss = c.recv("SYS_STATUS", 3)
        assert ss.errors_comm >= 3 and ss.drop_rate_comm > 0
    finally:
        c.close()
        v.stop()


def test_flood_is_bounded_per_poll(tmp_path):
    """A burst of requests is served a bounded number per tick, and each one is answered."""
    v, (c,) = connect(tmp_path)
    try:
        c.recv("HEARTBEAT", 3)
        pkt = c.pack(M.MAVLink_ping_message(1, 1, 0, 0))
        link = v.services.links[0]
        with v.lock:  # send the whole burst while the loop is between ticks
            ex0 = v.exchanges
            rx0 = link.stats.rx_datagrams
            for _ in range(150):
                c.send_raw(pkt)
        pongs = c.collect("PING", 3.0)
        got = link.stats.rx_datagrams - rx0  # the kernel may drop some of a burst (UDP)
        assert got >= 100
        assert len(pongs) == got
        # n datagrams at ≤ max_rx per poll need ≥ n / max_rx control ticks
        assert v.exchanges - ex0 >= got // v.services.max_rx
    finally:
        c.close()
        v.stop()
