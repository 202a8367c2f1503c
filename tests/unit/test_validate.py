"""The input limits (autopilot/mavlink/validate.py) and the encoders' saturation (fit.py)."""

from __future__ import annotations

import math
import struct

import pytest
from pymavlink.dialects.v20 import development as M

from autopilot.mavlink.fit import FLT_MAX, Fitter
from autopilot.mavlink.missions import check_values
from autopilot.mavlink.validate import (
    ALT_AMSL,
    LAT,
    YAW,
    Reach,
    lat_lon,
    limits_table,
    optional,
    vector,
)


def test_limits_name_the_field_and_the_range():
    assert LAT.check(45.0) is None
    why = ALT_AMSL.check(1e7, "home altitude (param7)")
    assert why is not None and "home altitude (param7)" in why and "20000" in why
    assert LAT.check(math.inf) is not None and LAT.check(math.nan) is not None
    assert optional(YAW, math.nan) is None and optional(YAW, None) is None
    assert optional(YAW, 7.0) is not None
    assert vector(YAW, (0.0, math.nan, 9.0), "v") == YAW.check(9.0, "v z")
    assert lat_lon(90.0, 180.0, "home") is None and "longitude" in lat_lon(0.0, 181.0, "home")
    assert "| latitude | -90 | 90 |" in limits_table()


def test_reach_from_the_vehicle():
    r = Reach(1000.0, 120.0)
    assert r.check("home", (999.0, 0.0, 10.0), (0.0, 0.0, 0.0), "the vehicle") is None
    assert "MIS_DIST_MAX" in r.check("home", (800.0, 800.0, 0.0), (0.0, 0.0, 0.0), "x")
    assert "MIS_ALT_MAX" in r.check("home", (0.0, 0.0, -121.0), (0.0, 0.0, 0.0), "x")
    assert r.check("home", (math.nan, 0.0, 0.0), (0.0, 0.0, 0.0), "x") is not None


def test_fit_clamps_what_pack_cannot_hold():
    """GLOBAL_POSITION_INT.relative_alt of a home 1e7 m up: struct.error before fit, packed after."""
    m = M.MAVLink_global_position_int_message(1, 47 * 10**7, 8 * 10**7, 488000, -10**10, 0, 0, 0, 0)
    mav = M.MAVLink(None, 1, 1)
    with pytest.raises(struct.error):
        m.pack(mav)
    f = Fitter()
    assert f.fit(m) == 1 and m.relative_alt == -(2**31)
    m.pack(mav)
    v = M.MAVLink_named_value_float_message(0, b"X", 1e39)
    assert f.fit(v) == 1 and v.value == FLT_MAX
    v.pack(mav)
    s = M.MAVLink_servo_output_raw_message(0, 0, 70000, -1, 0, 0, 0, 0, 0, 0)
    assert f.fit(s) == 2 and (s.servo1_raw, s.servo2_raw) == (65535, 0)
    assert f.stats.fields == 4 and f.stats.by_message["SERVO_OUTPUT_RAW"] == 2
    ok = M.MAVLink_attitude_message(0, math.nan, math.inf, 0.0, 0.0, 0.0, 0.0)
    assert f.fit(ok) == 0  # NaN and ±inf floats are valid IEEE: untouched


@pytest.mark.parametrize("frame, x, code", [
    (M.MAV_FRAME_MISSION, 1e30, M.MAV_MISSION_INVALID_PARAM5_X),
    (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, 1e30, M.MAV_MISSION_INVALID_PARAM5_X),
    (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, 91.0, M.MAV_MISSION_INVALID_PARAM5_X),
    (M.MAV_FRAME_LOCAL_NED, 3e5, M.MAV_MISSION_INVALID_PARAM5_X),
    (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, 47.0, None),
    (M.MAV_FRAME_MISSION, math.nan, None),
])
def test_mission_item_values(frame, x, code):
    m = M.MAVLink_mission_item_message(1, 1, 0, frame, M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
                                       x, 8.0, 5.0, 0)
    got = check_values(m)
    assert (got[0] if got else None) == code
