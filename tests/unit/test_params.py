"""Parameter registry: typing, ranges, order, callbacks, persistence (atomic), Markdown."""

from __future__ import annotations

import json
import os

import pytest

from autopilot.params import ParamError, ParamRegistry, ParamType, param


def make() -> ParamRegistry:
    r = ParamRegistry()
    r.define("MPC_XY_VEL_MAX", float, 3.0, 0.1, 15.0, "m/s", "max horizontal speed")
    r.define("MIS_ITEMS", int, 10, 0, 100, "", "an int")
    r.define("COM_FLAG", bool, False, description="a flag")
    r.define("CTL_TYPE", "enum", 0, description="controller", choices={0: "ftdo", 1: "pid"})
    return r


def test_define_get_set_and_types():
    r = make()
    assert r.get("MPC_XY_VEL_MAX") == 3.0
    assert r.set("MPC_XY_VEL_MAX", 5) == 5.0 and isinstance(r.get("MPC_XY_VEL_MAX"), float)
    assert r.set("MIS_ITEMS", 7.0) == 7 and isinstance(r.get("MIS_ITEMS"), int)
    assert r.set("COM_FLAG", 1.0) is True
    assert r.set("CTL_TYPE", "pid") == 1
    assert r.spec("CTL_TYPE").type is ParamType.ENUM
    assert r.get_float("COM_FLAG") == 1.0


@pytest.mark.parametrize(
    "name,value,needle",
    [
        ("MPC_XY_VEL_MAX", 20.0, "[0.1, 15]"),
        ("MPC_XY_VEL_MAX", float("nan"), "not finite"),
        ("MIS_ITEMS", 3.5, "not an integer"),
        ("MIS_ITEMS", -1, "[0, 100]"),
        ("COM_FLAG", 2, "0 or 1"),
        ("CTL_TYPE", 5, "0 (ftdo), 1 (pid)"),
        ("MPC_XY_VEL_MAX", "fast", "not a number"),
    ],
)
def test_out_of_range_refused_old_value_kept(name, value, needle):
    r = make()
    old = r.get(name)
    with pytest.raises(ParamError) as e:
        r.set(name, value)
    assert name in str(e.value) and needle in str(e.value)
    assert r.get(name) == old


def test_bad_definitions():
    r = make()
    with pytest.raises(ParamError, match="16"):
        r.define("A_NAME_LONGER_THAN_16", float, 1.0)
    with pytest.raises(ParamError, match="characters"):
        r.define("lower_case", float, 1.0)
    with pytest.raises(ParamError, match="out of range"):
        r.define("BAD_DEFAULT", float, 5.0, 0.0, 1.0)
    with pytest.raises(ParamError, match="already defined"):
        r.define("MIS_ITEMS", int, 11, 0, 100)
    r.define("MIS_ITEMS", int, 10, 0, 100, "", "an int")  # identical: no-op
    with pytest.raises(ParamError, match="unknown parameter"):
        r.get("NOPE")


def test_stable_index_order():
    r = make()
    names = r.names()
    assert [r.index_of(n) for n in names] == list(range(len(r)))
    assert [r.by_index(i).name for i in range(len(r))] == names
    r.set("MIS_ITEMS", 3)
    r.define("ZZZ_NEW", float, 0.0)
    assert r.names()[: len(names)] == names and r.index_of("ZZZ_NEW") == len(names)
    with pytest.raises(ParamError):
        r.by_index(len(r))


def test_change_callbacks():
    r = make()
    seen, any_seen = [], []
    remove = r.on_change("MPC_XY_VEL_MAX", lambda n, o, v: seen.append((n, o, v)))
    r.on_change(None, lambda n, o, v: any_seen.append(n))
    r.set("MPC_XY_VEL_MAX", 4.0)
    r.set("MPC_XY_VEL_MAX", 4.0)  # unchanged: no call
    with pytest.raises(ParamError):
        r.set("MPC_XY_VEL_MAX", 99.0)  # refused: no call
    r.set("MIS_ITEMS", 2)
    assert seen == [("MPC_XY_VEL_MAX", 3.0, 4.0)]
    assert any_seen == ["MPC_XY_VEL_MAX", "MIS_ITEMS"]
    remove()
    r.set("MPC_XY_VEL_MAX", 5.0)
    assert len(seen) == 1


def test_failing_callback_does_not_undo_change():
    r = make()

    def boom(*_):
        raise RuntimeError("listener bug")

    r.on_change("MIS_ITEMS", boom)
    r.set("MIS_ITEMS", 4)
    assert r.get("MIS_ITEMS") == 4


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_save_load_roundtrip(tmp_path, suffix):
    r = make()
    r.set("MPC_XY_VEL_MAX", 2.5)
    r.set("MIS_ITEMS", 42)
    r.set("COM_FLAG", True)
    r.set("CTL_TYPE", 1)
    path = tmp_path / f"params{suffix}"
    r.save(path)
    r2 = make()
    assert r2.load(path) == []
    assert r2.values() == r.values()
    assert [p for p in os.listdir(tmp_path) if p.endswith(".tmp")] == []


def test_save_only_changed_keeps_other_defaults_open(tmp_path):
    r = make()
    r.set("MPC_XY_VEL_MAX", 2.5)
    path = tmp_path / "params.yaml"
    r.save(path, only_changed=True)
    r2 = make()
    r2.set("CTL_TYPE", 1)  # e.g. a start-up option, not something a ground station set
    assert r2.load(path) == []
    assert r2.get("MPC_XY_VEL_MAX") == 2.5 and r2.get("CTL_TYPE") == 1


def test_load_strict_names_file_and_key(tmp_path):
    path = tmp_path / "p.json"
    path.write_text(json.dumps({"MPC_XY_VEL_MAX": 99.0, "MIS_ITEMS": 5, "GONE": 1}))
    r = make()
    with pytest.raises(ParamError) as e:
        r.load(path)
    msg = str(e.value)
    assert str(path) in msg and "'MPC_XY_VEL_MAX'" in msg and "[0.1, 15]" in msg and "'GONE'" in msg
    assert r.get("MIS_ITEMS") == 10  # all-or-nothing
    problems = r.load(path, strict=False)
    assert len(problems) == 2 and r.get("MIS_ITEMS") == 5 and r.get("MPC_XY_VEL_MAX") == 3.0


def test_load_bad_syntax(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("MPC_XY_VEL_MAX: [1, 2\n")
    with pytest.raises(ParamError, match="p.yaml"):
        make().load(path)


def test_atomic_save_keeps_old_file_on_failure(tmp_path, monkeypatch):
    r = make()
    path = tmp_path / "params.yaml"
    r.save(path)
    before = path.read_bytes()
    r.set("MIS_ITEMS", 77)

    def fail(*a, **k):
        raise OSError("disk full at rename")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError):
        r.save(path)
    assert path.read_bytes() == before
    assert [p for p in os.listdir(tmp_path) if p != "params.yaml"] == []


def test_atomic_save_fsyncs_before_rename(tmp_path, monkeypatch):
    calls = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(os, "fsync", lambda fd: (calls.append("fsync"), real_fsync(fd))[1])
    monkeypatch.setattr(os, "replace", lambda a, b: (calls.append("replace"), real_replace(a, b))[1])
    make().save(tmp_path / "p.yaml")
    assert calls[:2] == ["fsync", "replace"]


def test_markdown_table():
    r = make()
    md = r.to_markdown()
    lines = md.strip().splitlines()
    assert lines[0].startswith("| Name | Type | Default | Min | Max | Unit | Description |")
    assert len(lines) == 2 + len(r)
    assert "| `MPC_XY_VEL_MAX` | float | 3 | 0.1 | 15 | m/s | max horizontal speed |" in md
    assert "0 (ftdo), 1 (pid)" in md
    assert r.to_markdown(prefix="MIS_").count("`") == 2


def test_param_helper_table():
    p = param("MIS_ACC_RAD", float, 0.3, 0.05, 50.0, "m", "acceptance")
    r = ParamRegistry()
    r.define_all([p])
    assert r.get("MIS_ACC_RAD") == 0.3
