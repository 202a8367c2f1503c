"""The parameter protocol over real UDP against the real registry, and persistence."""

from __future__ import annotations

import math
import struct

import pytest
from support.mavlink_harness import M, connect

from autopilot.mavlink.params import INT32_WIRE

REAL32 = M.MAV_PARAM_TYPE_REAL32


def _is(name):
    return lambda m: m.param_id == name


def test_read_by_name_and_index(vehicle):
    v, c = vehicle
    reg = v.parts.registry
    c.send(M.MAVLink_param_request_read_message(1, 1, b"MIS_TAKEOFF_ALT", -1))
    m = c.recv("PARAM_VALUE", 2, _is("MIS_TAKEOFF_ALT"))
    assert m.param_value == pytest.approx(reg.get_float("MIS_TAKEOFF_ALT"))
    assert m.param_index == reg.index_of("MIS_TAKEOFF_ALT")
    c.send(M.MAVLink_param_request_read_message(1, 1, b"", m.param_index))
    assert c.recv("PARAM_VALUE", 2, _is("MIS_TAKEOFF_ALT")).param_index == m.param_index
    # an int parameter is sent as its value in REAL32
    name = next(p.name for p in reg if p.type.value in ("int", "bool", "enum")
                and p.name not in INT32_WIRE)
    c.send(M.MAVLink_param_request_read_message(1, 1, name.encode(), -1))
    iv = c.recv("PARAM_VALUE", 2, _is(name))
    assert iv.param_type == REAL32 and iv.param_value == float(reg.get(name))
    # unknown name: no PARAM_VALUE, a STATUSTEXT
    c.send(M.MAVLink_param_request_read_message(1, 1, b"NO_SUCH_PARAM", -1))
    assert c.recv_text(lambda t: "NO_SUCH_PARAM" in t, 2) is not None


def _bytewise(v: int) -> float:
    return struct.unpack("<f", struct.pack("<i", v))[0]


def test_int32_set_as_mavsdk_sets_it(vehicle):
    """MAVSDK's set_param_int: PARAM_SET INT32 with the int's bytes in the float. Decoded
    bytewise for any parameter; SYS_FAILURE_EN (PX4's INT32) answered INT32, twice to the
    asker (MAVSDK's subscribers hear only the second); an out-of-range int refused."""
    v, c = vehicle
    reg = v.parts.registry
    c.send(M.MAVLink_param_set_message(1, 1, b"SYS_FAILURE_EN", _bytewise(1), M.MAV_PARAM_TYPE_INT32))
    got = c.collect("PARAM_VALUE", 1.0, _is("SYS_FAILURE_EN"))
    assert reg.get("SYS_FAILURE_EN") == 1 and len(got) == 2
    assert all(m.param_type == M.MAV_PARAM_TYPE_INT32 and m.param_value == _bytewise(1) for m in got)
    c.send(M.MAVLink_param_set_message(1, 1, b"SYS_FAILURE_EN", _bytewise(7), M.MAV_PARAM_TYPE_INT32))
    assert c.recv("PARAM_VALUE", 2, _is("SYS_FAILURE_EN")).param_value == _bytewise(1)
    assert reg.get("SYS_FAILURE_EN") == 1
    # an integer PARAM_SET of a REAL32 parameter: its value, not the float of its bytes
    c.send(M.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", _bytewise(3), M.MAV_PARAM_TYPE_INT32))
    assert c.recv("PARAM_VALUE", 2, _is("MIS_TAKEOFF_ALT")).param_value == 3.0
    assert reg.get("MIS_TAKEOFF_ALT") == 3.0


def test_set_in_range_and_refused_out_of_range(vehicle):
    v, c = vehicle
    reg = v.parts.registry
    p = reg.spec("MPC_XY_VEL_MAX")
    c.send(M.MAVLink_param_set_message(1, 1, b"MPC_XY_VEL_MAX", 3.5, REAL32))
    assert c.recv("PARAM_VALUE", 2, _is("MPC_XY_VEL_MAX")).param_value == 3.5
    assert reg.get("MPC_XY_VEL_MAX") == 3.5
    # out of range: the old value is echoed, the registry keeps it, STATUSTEXT says the range
    c.send(M.MAVLink_param_set_message(1, 1, b"MPC_XY_VEL_MAX", p.max + 100.0, REAL32))
    echo = c.recv("PARAM_VALUE", 2, _is("MPC_XY_VEL_MAX"))
    assert echo.param_value == 3.5 and reg.get("MPC_XY_VEL_MAX") == 3.5
    st = c.recv_text(lambda t: "MPC_XY_VEL_MAX" in t, 2)
    assert "out of range [0.1, 15]" in st
    # NaN and inf are refused the same way
    for bad in (math.nan, math.inf):
        c.send(M.MAVLink_param_set_message(1, 1, b"MPC_XY_VEL_MAX", bad, REAL32))
        assert c.recv("PARAM_VALUE", 2, _is("MPC_XY_VEL_MAX")).param_value == 3.5
    # unknown parameter: refused with a STATUSTEXT, no PARAM_VALUE
    c.send(M.MAVLink_param_set_message(1, 1, b"NOPE", 1.0, REAL32))
    assert c.recv_text(lambda t: "NOPE" in t, 2) is not None
    # a bound arriving as its float32 neighbour is accepted as the bound
    c.send(M.MAVLink_param_set_message(1, 1, b"MPC_XY_VEL_MAX", p.max, REAL32))
    c.recv("PARAM_VALUE", 2, _is("MPC_XY_VEL_MAX"))
    assert reg.get("MPC_XY_VEL_MAX") == p.max


def test_values_persist_across_a_restart(tmp_path):
    v, (c,) = connect(tmp_path)
    try:
        c.recv("HEARTBEAT", 3)
        c.send(M.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", 3.25, REAL32))
        assert c.recv("PARAM_VALUE", 2, _is("MIS_TAKEOFF_ALT")).param_value == 3.25
        # PREFLIGHT_STORAGE write: saved synchronously, ACK after
        ack = c.command_long(M.MAV_CMD_PREFLIGHT_STORAGE, 1)
        assert ack.result == M.MAV_RESULT_ACCEPTED
    finally:
        c.close()
        v.stop()
    text = (tmp_path / "params.yaml").read_text()
    assert "MIS_TAKEOFF_ALT: 3.25" in text
    assert not list(tmp_path.glob(".params.yaml.*"))  # no temp file left
    v2, (c2,) = connect(tmp_path)  # a new autopilot with the same parameter file
    try:
        assert v2.parts.registry.get("MIS_TAKEOFF_ALT") == 3.25
        c2.send(M.MAVLink_param_request_read_message(1, 1, b"MIS_TAKEOFF_ALT", -1))
        assert c2.recv("PARAM_VALUE", 3, _is("MIS_TAKEOFF_ALT")).param_value == 3.25
        # a change that was never saved is undone by reading the file (param1 = 0)
        reg = v2.parts.registry
        with v2.lock:
            reg.set("MIS_TAKEOFF_ALT", 5.0)
        assert c2.command_long(M.MAV_CMD_PREFLIGHT_STORAGE, 0).result == M.MAV_RESULT_ACCEPTED
        assert reg.get("MIS_TAKEOFF_ALT") == 3.25
        # defaults (param1 = 2)
        assert c2.command_long(M.MAV_CMD_PREFLIGHT_STORAGE, 2).result == M.MAV_RESULT_ACCEPTED
        assert reg.get("MIS_TAKEOFF_ALT") == reg.spec("MIS_TAKEOFF_ALT").default
        assert c2.command_long(M.MAV_CMD_PREFLIGHT_STORAGE, 7).result == M.MAV_RESULT_DENIED
    finally:
        c2.close()
        v2.stop()


def test_background_save_after_set(tmp_path):
    """Every accepted PARAM_SET is saved without PREFLIGHT_STORAGE (off the control thread)."""
    v, (c,) = connect(tmp_path)
    try:
        c.recv("HEARTBEAT", 3)
        c.send(M.MAVLink_param_set_message(1, 1, b"MPC_Z_VEL_MAX_UP", 1.5, REAL32))
        c.recv("PARAM_VALUE", 2, _is("MPC_Z_VEL_MAX_UP"))
    finally:
        c.close()
        v.stop()  # flushes the pending save
    assert "MPC_Z_VEL_MAX_UP: 1.5" in (tmp_path / "params.yaml").read_text()
