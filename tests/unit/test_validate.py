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


def test_fit_fast_path_equals_the_per_field_clamp():
    """fit() skips the call for a float or int that fits; every value, edge or not, must come
    out as `_clamp` makes it (random values at and beyond each field's edges, bools, ints in
    float fields, NaN, ±inf), with the same count of changed fields."""
    import random

    from autopilot.mavlink.fit import _clamp, _plan

    rnd = random.Random(31)
    classes = [M.MAVLink_global_position_int_message, M.MAVLink_servo_output_raw_message,
               M.MAVLink_attitude_message, M.MAVLink_sys_status_message,
               M.MAVLink_highres_imu_message, M.MAVLink_vfr_hud_message]
    changed_total = 0
    for _ in range(400):
        cls = rnd.choice(classes)
        msg = cls(*[0] * len(cls.fieldnames))
        want, changed = {}, 0
        for name, lo, hi, is_float, is_array in _plan(cls):
            if is_array:
                continue
            pool = ([0.0, -1.5, FLT_MAX, -FLT_MAX, 1e39, -1e39, math.nan, math.inf, 3, True]
                    if is_float else [lo, hi, lo - 1, hi + 1, 0, True, 2.5, -1e30, math.nan, math.inf])
            v = rnd.choice(pool)
            setattr(msg, name, v)
            want[name] = _clamp(v, lo, hi, is_float)
            changed += want[name] is not v
        assert Fitter().fit(msg) == changed
        for k, w in want.items():
            g = getattr(msg, k)
            assert type(g) is type(w) and (g == w or (g != g and w != w)), (cls.__name__, k, g, w)
        changed_total += changed
    assert changed_total > 100  # the edges were hit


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
