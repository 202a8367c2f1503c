"""Row-for-row equality of reference flights between this tree and another commit.

Why: a refactor (moving code, splitting classes, renaming) must not change a single bit of a
flight. This script flies the same set of flights in this tree and in a git worktree of `--ref`
(each in its own interpreter, with that tree first on the import path), and compares every
per-tick row except the wall-clock columns, by the repr of each value.

The flights: the paper's cases (`paper_a` … `paper_e`, `paper_d_noise`), `wind_gust` (a
waypoint mission in wind) and case b on the EKF (`paper_b_ekf` with GPS, `paper_b_ev` with
external vision: the estimator's every path) through the scenario runner; a failure flight (measurement dropout →
blind descent, a weakened rotor, a slow servo, with the paper's disturbances); and a mission
flight (a MAVLink-style mission uploaded to the commander: take-off, waypoints, land).

    python bench/flight_equality.py --ref HEAD~3         # compare with that commit
    python bench/flight_equality.py --emit DIR          # only write this tree's rows to DIR
    python bench/flight_equality.py --against DIR       # compare this tree with rows in DIR
    python bench/flight_equality.py --ref HEAD~1 --only paper_b_ekf,paper_b_ev   # those flights

`--quick` flies only the first 15 s of each scenario (after the paper's 10 s onset).

Exit status 0 when every flight is identical, 1 otherwise (the first differing row is printed).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

SCENARIOS = ("paper_a", "paper_b", "paper_c", "paper_d", "paper_d_noise", "paper_e", "wind_gust",
             "paper_b_ekf", "paper_b_ev")
FAILURE_SCRIPT = "t=0 arm; t=0.2 takeoff 2; t=6 goto 2 1 2; t=22 land"
FAILURE_SCENARIO = {
    "disturbances": [{"type": "paper_force"}, {"type": "paper_moment"}],
    "failures": [
        {"type": "meas_dropout", "t_start": 9.0, "duration": 0.6},
        {"type": "rotor_efficiency", "rotor": 1, "efficiency": 0.85, "t_start": 13.0},
        {"type": "servo_slow", "axis": "cx", "rate_max": 1.0, "tau": 0.05, "t_start": 16.0},
    ],
}


# -- the emitter: runs inside the tree under test (imports probed: the layout may differ) --------

def _tools_package() -> str:
    """Where this tree keeps its SITL tools: `sitl_tools`, or `gcs_tools` before the split.

    Decided by the tree's own files, not by trying imports: an installed (editable) copy of
    another tree would answer an import this tree cannot."""
    return "sitl_tools" if os.path.isdir(os.path.join(os.getcwd(), "sitl_tools")) else "gcs_tools"


def _import_runner():
    pkg = _tools_package()
    return (__import__(f"{pkg}.runner", fromlist=["run_scenario"]),
            __import__(f"{pkg}.scenario", fromlist=["find_scenario"]))


def _import_inprocess():
    return __import__(f"{_tools_package()}.inprocess", fromlist=["run_inprocess"])


def _rows_without_wall(columns, rows):
    wall = {"tick_period", "tick_compute", "tick_lateness", "ticks_missed", "wall_time"}
    keep = [i for i, c in enumerate(columns) if c not in wall]
    return [[repr(r[i]) for i in keep] for r in rows], [columns[i] for i in keep]


def _mission_parts():
    from pymavlink.dialects.v20 import common as M

    from autopilot.app import DEFAULT_HOME, build_autopilot
    from autopilot.commander import MissionItem

    parts = build_autopilot(None, "ftdo", None, 500.0, None, speed=0.0, home=DEFAULT_HOME)
    c = parts.commander
    rel = M.MAV_FRAME_LOCAL_NED
    items = [
        MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_TAKEOFF, z=2.0),
        MissionItem(1, rel, M.MAV_CMD_NAV_WAYPOINT, x=3.0, y=0.0, z=-2.0),
        MissionItem(2, rel, M.MAV_CMD_NAV_WAYPOINT, x=3.0, y=3.0, z=-2.5),
        MissionItem(3, rel, M.MAV_CMD_NAV_WAYPOINT, x=0.0, y=3.0, z=-2.0),
        MissionItem(4, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_LAND, z=0.0),
    ]
    result = c.set_mission(items)
    if result[0] != M.MAV_MISSION_ACCEPTED:
        raise RuntimeError(f"mission refused: {result}")
    return parts, c


def emit(out_dir: str, quick: bool = False, only: set[str] | None = None) -> None:
    import dataclasses

    runner, scen = _import_runner()
    os.makedirs(out_dir, exist_ok=True)
    for name in SCENARIOS:
        if only is not None and name not in only:
            continue
        s = scen.load_scenario_file(scen.find_scenario(name))
        if quick:
            s = dataclasses.replace(s, duration=15.0)
        res = runner.run_scenario(s)
        rows, cols = _rows_without_wall(res.columns, res.rows)
        _write(out_dir, name, cols, rows)
    inproc = _import_inprocess()
    if only is not None and "failure_flight" not in only and "mission_flight" not in only:
        return
    res = inproc.run_inprocess(20.0 if quick else 30.0, FAILURE_SCRIPT, scenario=FAILURE_SCENARIO)
    rows, cols = _rows_without_wall(res.columns, res.rows)
    if only is None or "failure_flight" in only:
        _write(out_dir, "failure_flight", cols, rows)
    if only is not None and "mission_flight" not in only:
        return

    parts, c = _mission_parts()
    started = {"done": False}

    def on_row(row: tuple) -> None:  # start the mission and arm once the first tick ran
        if not started["done"]:
            started["done"] = True
            assert c.start_mission().accepted and c.arm().accepted

    res = inproc.run_inprocess(20.0 if quick else 45.0, None, scenario={"disturbances": [{"type": "paper_force"}]},
                               parts=parts, on_row=on_row)
    rows, cols = _rows_without_wall(res.columns, res.rows)
    _write(out_dir, "mission_flight", cols, rows)


def _write(out_dir: str, name: str, cols: list[str], rows: list[list[str]]) -> None:
    with open(os.path.join(out_dir, name + ".json"), "w", encoding="utf-8") as f:
        json.dump({"columns": cols, "rows": rows}, f)
    print(f"{name}: {len(rows)} rows", flush=True)


# -- the comparison ------------------------------------------------------------------------------

def _emit_in(tree: str, out_dir: str, quick: bool, only: str | None) -> None:
    env = dict(os.environ, PYTHONPATH=tree, PYTHONHASHSEED="0")
    cmd = [sys.executable, os.path.join(HERE, "flight_equality.py"), "--emit", out_dir]
    cmd += (["--quick"] if quick else []) + (["--only", only] if only else [])
    subprocess.run(cmd, cwd=tree, env=env, check=True)


def compare(dir_a: str, dir_b: str) -> bool:
    ok = True
    for fn in sorted(os.listdir(dir_a)):
        with open(os.path.join(dir_a, fn), encoding="utf-8") as f:
            a = json.load(f)
        path_b = os.path.join(dir_b, fn)
        if not os.path.exists(path_b):
            print(f"{fn}: missing in the other tree")
            ok = False
            continue
        with open(path_b, encoding="utf-8") as f:
            b = json.load(f)
        name = fn[:-5]
        if a["columns"] != b["columns"]:
            print(f"{name}: columns differ")
            ok = False
            continue
        if len(a["rows"]) != len(b["rows"]):
            print(f"{name}: {len(a['rows'])} rows vs {len(b['rows'])}")
            ok = False
        for i, (ra, rb) in enumerate(zip(a["rows"], b["rows"], strict=False)):
            if ra != rb:
                diff = [c for c, x, y in zip(a["columns"], ra, rb, strict=True) if x != y]
                print(f"{name}: row {i} (t={ra[0]}) differs in {diff[:8]}")
                ok = False
                break
        else:
            if len(a["rows"]) == len(b["rows"]):
                print(f"{name}: {len(a['rows'])} rows identical")
    return ok


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--ref", help="git commit to compare this tree with")
    g.add_argument("--emit", metavar="DIR", help="write this tree's rows to DIR")
    g.add_argument("--against", metavar="DIR", help="compare this tree with rows emitted to DIR")
    p.add_argument("--quick", action="store_true", help="15 s of each scenario, 20 s flights")
    p.add_argument("--keep", action="store_true", help="keep the work directory")
    p.add_argument("--only", help="comma-separated flights (scenario names, failure_flight, "
                   "mission_flight): only these")
    a = p.parse_args()
    only = set(a.only.split(",")) if a.only else None
    if a.emit:
        emit(a.emit, a.quick, only)
        return 0
    work = tempfile.mkdtemp(prefix="flight-eq-")
    if a.against:
        _emit_in(ROOT, os.path.join(work, "this"), a.quick, a.only)
        ok = compare(os.path.join(work, "this"), a.against)
        shutil.rmtree(work, ignore_errors=True)
        print("ALL IDENTICAL" if ok else "DIFFERENCES FOUND")
        return 0 if ok else 1
    ref_tree = os.path.join(work, "ref")
    subprocess.run(["git", "-C", ROOT, "worktree", "add", "--detach", ref_tree, a.ref],
                   check=True, capture_output=True)
    try:
        _emit_in(ROOT, os.path.join(work, "this"), a.quick, a.only)
        _emit_in(ref_tree, os.path.join(work, "ref_rows"), a.quick, a.only)
        ok = compare(os.path.join(work, "this"), os.path.join(work, "ref_rows"))
    finally:
        subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force", ref_tree],
                       check=False, capture_output=True)
        if not a.keep:
            shutil.rmtree(work, ignore_errors=True)
    print("ALL IDENTICAL" if ok else "DIFFERENCES FOUND")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
