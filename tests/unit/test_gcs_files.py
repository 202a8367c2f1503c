"""Mission files, parameter files and trajectories of coax-gcs (no vehicle needed)."""

from __future__ import annotations

import json
import math

import pytest
from pymavlink.dialects.v20 import common as M

from gcs_tools import missionfiles as mf
from gcs_tools import trajectories as tr
from gcs_tools.cli.common import CliError
from gcs_tools.cli.params import read_param_file, write_param_file
from sitl_tools.demo import demo_mission_path
from sitl_tools.launcher import DEFAULT_HOME

HOME = tuple(float(v) for v in DEFAULT_HOME.split(","))


def _same(a: list, b: list) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert (x.command, x.autocontinue) == (y.command, y.autocontinue)
        for f in ("param1", "param2", "param3", "param4", "x", "y", "z"):
            u, v = getattr(x, f), getattr(y, f)
            assert (math.isnan(u) and math.isnan(v)) or u == pytest.approx(v, abs=1e-9), f


def test_shipped_demo_files_are_the_yaml_mission_around_the_default_home():
    yml = mf.load(demo_mission_path())
    glob_ = mf.to_global(yml, HOME)
    for ext in ("plan", "waypoints"):
        f = mf.load(demo_mission_path().replace(".yaml", f".{ext}"))
        assert f.home == pytest.approx(HOME)
        _same(f.items, glob_.items)
    # the first corner is 3 m north of home: check through the geodesy, not typed numbers
    from autopilot.geo import GeoOrigin

    wp = glob_.items[2]
    n, e, _ = GeoOrigin(*HOME).to_local_ned(wp.x, wp.y, HOME[2])
    assert (n, e) == pytest.approx((yml.items[2].x, yml.items[2].y), abs=1e-3)


@pytest.mark.parametrize("ext", [".plan", ".waypoints", ".yaml"])
def test_round_trip_every_format(tmp_path, ext):
    src = mf.to_global(mf.load(demo_mission_path()), HOME) if ext != ".yaml" else \
        mf.load(demo_mission_path())
    p = str(tmp_path / f"m{ext}")
    mf.save(src, p)
    back = mf.load(p)
    _same(back.items, src.items)


def test_do_jump_targets_survive_home_line_and_doJumpId(tmp_path):
    items = [mf.WireItem(M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_TAKEOFF, z=2.0),
             mf.WireItem(M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT,
                         x=HOME[0] + 1e-5, y=HOME[1], z=2.0),
             mf.WireItem(M.MAV_FRAME_MISSION, M.MAV_CMD_DO_JUMP, 1.0, 2.0)]
    m = mf.MissionFile(items=items, home=HOME)
    for ext in (".plan", ".waypoints"):
        p = str(tmp_path / f"j{ext}")
        mf.save(m, p)
        back = mf.load(p)
        assert back.items[2].param1 == 1.0, ext  # 0-based item index on the wire
    text = open(tmp_path / "j.waypoints").read().splitlines()
    assert text[4].split("\t")[4] == "2.0"  # in the file, home is item 0: the target is item 2


def test_plan_fence_and_rally(tmp_path):
    doc = json.loads(open(demo_mission_path().replace(".yaml", ".plan")).read())
    doc["geoFence"]["circles"] = [{"circle": {"center": [HOME[0], HOME[1]], "radius": 30.0},
                                   "inclusion": True, "version": 1}]
    doc["geoFence"]["polygons"] = [{"polygon": [[HOME[0], HOME[1]], [HOME[0] + 1e-4, HOME[1]],
                                                [HOME[0], HOME[1] + 1e-4]], "inclusion": False,
                                    "version": 1}]
    doc["rallyPoints"]["points"] = [[HOME[0], HOME[1] + 1e-4, 10.0]]
    p = tmp_path / "f.plan"
    p.write_text(json.dumps(doc))
    f = mf.load(str(p))
    assert [w.command for w in f.fence] == [M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION] * 3 + \
        [M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION]
    assert all(w.mission_type == M.MAV_MISSION_TYPE_FENCE for w in f.fence)
    assert f.fence[3].param1 == 30.0 and f.fence[0].param1 == 3.0
    assert f.rally[0].z == 10.0 and f.rally[0].mission_type == M.MAV_MISSION_TYPE_RALLY
    mf.save(f, str(tmp_path / "g.plan"))
    g = mf.load(str(tmp_path / "g.plan"))
    _same(g.fence, f.fence)
    _same(g.rally, f.rally)


@pytest.mark.parametrize("name, text, needle", [
    ("a.plan", "{not json", "a.plan: line 1: not valid JSON"),
    ("b.plan", json.dumps({"fileType": "Plan", "mission": {"items": [
        {"type": "ComplexItem", "complexItemType": "survey"}]}}),
     "b.plan: mission.items[0]: type 'ComplexItem' is not supported"),
    ("c.plan", json.dumps({"fileType": "Plan", "mission": {"items": [
        {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0]}]}}),
     "c.plan: mission.items[0].params: must be a list of 7 values"),
    ("d.waypoints", "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t488\t1\n1\t0\t3\t16\t0\t0\n",
     "d.waypoints: line 3: expected 12 tab-separated fields"),
    ("e.waypoints", "QGC WPL 110\n0\t0\t3\t16\t0\t0\t0\t0\tabc\t8\t2\t1\n",
     "e.waypoints: line 2: not a number"),
    ("f.waypoints", "hello\n", "f.waypoints: line 1: expected the header 'QGC WPL 110'"),
    ("g.yaml", "items:\n  - {type: waypoint, north: 1, alt: 500}\n",
     "g.yaml: items[0].alt: 500 outside [0.1, 120]"),
    ("h.yaml", "items:\n  - {type: hover}\n", "h.yaml: items[0].type: 'hover' is not one of"),
    ("i.yaml", "items:\n  - {type: waypoint, north: 1, alt: 2, colour: red}\n",
     "i.yaml: items[0].colour: unknown key"),
    ("j.yaml", "items: [\n", "j.yaml: line"),
    ("k.txt", "x", "unknown mission file type '.txt'"),
    ("l.yaml", "items: []\n", "l.yaml: the file has no mission items"),
])
def test_bad_mission_files_name_file_and_place(tmp_path, name, text, needle):
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(mf.MissionFileError) as e:
        mf.load(str(p))
    assert needle in str(e.value)
    assert "\n" not in str(e.value)


def test_missing_file():
    with pytest.raises(mf.MissionFileError, match="nope.plan: cannot read"):
        mf.load("/nonexistent/nope.plan")


# ------------------------------------------------------------------------------ parameter files
def test_param_files_both_formats_round_trip(tmp_path):
    ps = {"MPC_XY_VEL_MAX": 3.5, "FTDO_LAMBDA0": 0.125, "COM_DL_LOSS_T": 10.0}
    for fmt in ("qgc", "mavproxy"):
        p = str(tmp_path / f"p.{fmt}")
        write_param_file(p, ps, fmt, 1)
        assert {n: v for _, n, v in read_param_file(p)} == ps
    q = (tmp_path / "p.qgc").read_text().splitlines()
    assert q[3].split("\t") == ["1", "1", "MPC_XY_VEL_MAX", "3.5", str(M.MAV_PARAM_TYPE_REAL32)]


def test_param_file_errors(tmp_path):
    p = tmp_path / "bad.params"
    p.write_text("# c\nMPC_XY_VEL_MAX 3\nFOO bar\n")
    with pytest.raises(CliError, match=r"bad.params: line 3: FOO: value 'bar' is not a number"):
        read_param_file(str(p))
    p.write_text("A B C\n")
    with pytest.raises(CliError, match="line 1: expected 'NAME VALUE'"):
        read_param_file(str(p))


# ---------------------------------------------------------------------------------- trajectories
def _check_c2(traj: tr.NedTrajectory, t_hi: float, h: float = 1e-4) -> None:
    """velocity and acceleration feed-forward are the derivatives of the position."""
    for k in range(1, 40):
        t = t_hi * k / 40
        a, b, c = traj.sample(t - h), traj.sample(t), traj.sample(t + h)
        for i in range(3):
            assert (c.pos[i] - a.pos[i]) / (2 * h) == pytest.approx(b.vel[i], abs=1e-5)
            assert (c.vel[i] - a.vel[i]) / (2 * h) == pytest.approx(b.acc[i], abs=1e-4)


@pytest.mark.parametrize("kind", ["circle", "figure8", "helix"])
def test_curves_start_at_the_vehicle_at_rest_and_are_c2(kind):
    start = (2.0, -1.0, -3.0)
    traj = tr.curve(kind, start, 0.5, radius=1.5, period=6.0, duration=12.0, climb=0.2)
    s0 = traj.sample(0.0)
    assert s0.pos == pytest.approx(start)
    assert s0.vel == pytest.approx((0, 0, 0)) and s0.acc == pytest.approx((0, 0, 0))
    assert s0.yaw == pytest.approx(0.5)
    _check_c2(traj, 12.0)
    # after the ramp the speed on the circle is r·2π/period
    if kind == "circle":
        v = traj.sample(9.0).vel
        assert math.hypot(v[0], v[1]) == pytest.approx(1.5 * 2 * math.pi / 6.0, rel=1e-9)
    if kind == "helix":
        assert traj.sample(12.0).pos[2] < start[2]  # climbing = z down more negative


def test_line_reaches_the_end_at_rest():
    traj = tr.line((0.0, 0.0, -2.0), (3.0, 4.0, -2.5), 0.0, speed=1.0)
    end = traj.sample(traj.duration)
    assert end.pos == pytest.approx((3.0, 4.0, -2.5), abs=1e-9)
    assert end.vel == pytest.approx((0, 0, 0), abs=1e-9)
    assert traj.duration > 5.0  # 5 m at ≤ 1 m/s
    _check_c2(traj, traj.duration)


def test_csv_table(tmp_path):
    p = tmp_path / "path.csv"
    rows = ["t,x,y,z,yaw"] + [f"{t},{math.cos(t) - 1},{math.sin(t)},{2 + 0.1 * t},{10 * t}"
                              for t in range(0, 11)]
    p.write_text("\n".join(rows) + "\n")
    traj = tr.from_csv(str(p))
    s = traj.sample(3.0)
    assert s.pos == pytest.approx((math.cos(3) - 1, math.sin(3), -(2 + 0.3)), abs=1e-9)
    assert s.yaw == pytest.approx(math.radians(30.0))
    _check_c2(traj, 9.9)
    rel = tr.from_csv(str(p), start_ned=(5.0, 5.0, -1.0))
    assert rel.sample(0.0).pos == pytest.approx((5.0, 5.0, -1.0))


@pytest.mark.parametrize("text, needle", [
    ("t,x,y\n0,0,0\n", "line 1: header must name columns t, x, y, z"),
    ("t,x,y,z\n0,0,0,1\n1,0,a,1\n", "line 3: expected numbers"),
    ("t,x,y,z\n0,0,0,1\n0,1,0,1\n", "line 3: t = 0 is not after 0"),
    ("t,x,y,z\n0,0,0,1\n", "needs at least 2 rows"),
])
def test_csv_errors(tmp_path, text, needle):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(tr.TrajectoryError, match=needle):
        tr.from_csv(str(p))


def test_bad_curve_options():
    with pytest.raises(tr.TrajectoryError, match="--radius must be a positive number"):
        tr.curve("circle", (0, 0, -2), 0.0, radius=-1, period=5, duration=5)
