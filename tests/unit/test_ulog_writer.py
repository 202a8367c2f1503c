"""The ULog writer against pyulog's reader: header, flag bits, formats, information, parameters at
start and changed in flight, multi-id subscriptions, logged strings, sync records, and a file cut
anywhere still reads up to the cut (what a SIGKILL leaves)."""

from __future__ import annotations

import struct

import pytest

pyulog = pytest.importorskip("pyulog")

from autopilot.ulog.writer import HEADER_MAGIC, SYNC_MAGIC, Topic, ULogWriter  # noqa: E402

FIELDS = [("float[3]", "xyz"), ("uint8_t", "flag"), ("int32_t", "n"), ("double", "d")]


def _write(path, n=200):
    w = ULogWriter()
    w.start(1_000_000)
    a0 = Topic("sample_topic", FIELDS, multi_id=0)
    a1 = Topic("sample_topic", FIELDS, multi_id=1)
    b = Topic("other_topic", [("uint64_t", "timestamp_sample"), ("bool", "ok")])
    for tp in (a0, a1, b):
        w.define(tp)
    w.info("sys_name", "coaxpilot")
    w.info("ver_sw", "0.1.0")
    w.info("time_ref_utc", 0)
    w.info_multiple("boot_console_output", ["line one\n", "line two\n"])
    w.parameter("MPC_XY_CRUISE", 1.5)
    w.parameter("COM_ARM_CHECK", 3)
    for tp in (a0, a1, b):
        w.subscribe(tp)
    marks = []
    for i in range(n):
        ts = 1_000_000 + 2000 * i
        w.data(a0, ts, 0.1 * i, -0.2 * i, 3.0, i % 2, i, i * 1e-9)
        w.data(a1, ts, 1.0, 2.0, 3.0, 1, -i, 0.0)
        if i % 10 == 0:
            w.data(b, ts, ts - 500, 1)
        if i == 50:
            w.log(4, ts, "Takeoff detected")
            w.parameter("MPC_XY_CRUISE", 2.0)
        if i % 25 == 0:
            w.sync()
            marks.append(len(w.buf))
    path.write_bytes(bytes(w.buf))
    return marks


def test_pyulog_reads_every_kind_of_record(tmp_path):
    p = tmp_path / "t.ulg"
    _write(p)
    raw = p.read_bytes()
    assert raw[:7] == HEADER_MAGIC and raw[7] == 1
    assert struct.unpack("<Q", raw[8:16])[0] == 1_000_000
    assert raw[16:19] == struct.pack("<HB", 40, ord("B"))  # flag bits come first
    u = pyulog.ULog(str(p))
    assert u.start_timestamp == 1_000_000
    assert u.msg_info_dict["sys_name"] == "coaxpilot" and u.msg_info_dict["ver_sw"] == "0.1.0"
    assert "".join(u.msg_info_multiple_dict["boot_console_output"][0]) == "line one\nline two\n"
    assert u.initial_parameters["MPC_XY_CRUISE"] == pytest.approx(1.5)
    assert u.initial_parameters["COM_ARM_CHECK"] == 3
    assert [(c[1], c[2]) for c in u.changed_parameters] == [("MPC_XY_CRUISE", 2.0)]
    d0 = u.get_dataset("sample_topic", 0)
    d1 = u.get_dataset("sample_topic", 1)
    assert len(d0.data["timestamp"]) == len(d1.data["timestamp"]) == 200
    assert d0.data["xyz[1]"][10] == pytest.approx(-2.0)
    assert d0.data["n"][199] == 199 and d1.data["n"][199] == -199
    assert d0.data["d"][7] == 7 * 1e-9  # double kept exactly
    ob = u.get_dataset("other_topic")
    assert list(ob.data["ok"][:3]) == [1, 1, 1] and ob.data["timestamp_sample"][1] == 1_019_500
    assert [(m.log_level_str(), m.message) for m in u.logged_messages] == [("WARNING", "Takeoff detected")]
    assert u.dropouts == []
    assert raw.count(SYNC_MAGIC) == 8


@pytest.mark.parametrize("cut", [0.3, 0.61, 0.97])
def test_a_file_cut_after_any_flush_reads_up_to_the_cut(tmp_path, cut):
    """The flight log hands the writer's buffer over in whole records; a kill keeps a prefix."""
    p = tmp_path / "full.ulg"
    marks = _write(p)
    raw = p.read_bytes()
    end = max(m for m in marks if m <= cut * len(raw))
    q = tmp_path / "cut.ulg"
    q.write_bytes(raw[:end])
    u = pyulog.ULog(str(q))
    n = len(u.get_dataset("sample_topic", 0).data["timestamp"])
    assert 0 < n < 200
    assert u.get_dataset("sample_topic", 0).data["n"][n - 1] == n - 1


def test_formats_after_the_first_subscription_are_refused():
    w = ULogWriter()
    w.start(0)
    w.subscribe(Topic("a", [("float", "x")]))
    with pytest.raises(RuntimeError):
        w.define(Topic("b", [("float", "x")]))


def test_log_profiles_apply_in_px4s_bit_order():
    """SDLOG_PROFILE: bits applied in order, a later profile's interval replacing an earlier's;
    0 = the default set; a topic's records every ceil(interval / tick) ticks."""
    from autopilot.ulog.profiles import (
        DEFAULT,
        HIGH_RATE,
        SYSTEM_IDENTIFICATION,
        every_ticks,
        intervals,
    )

    d = intervals(DEFAULT)
    assert d["vehicle_attitude"] == 50 and d["vehicle_angular_velocity"] == 20
    assert intervals(0) == d
    hr = intervals(DEFAULT | HIGH_RATE)
    assert hr["vehicle_attitude"] == 0 and hr["vehicle_local_position"] == 100
    assert set(intervals(HIGH_RATE)) < set(hr)
    assert intervals(SYSTEM_IDENTIFICATION)["vehicle_angular_velocity"] == 0
    assert [every_ticks(ms, 2000) for ms in (0, 1, 2, 5, 20, 50)] == [1, 1, 1, 3, 10, 25]
