"""The compiled build flies the same flights as the pure-Python source it is compiled from.

Short flights run once on the installed build and once on the source tree imported as plain
Python: the paper's case c and a gust in wind (physics, actuators, disturbances, the FTDO
controller, the mixer, the link codec, the commander's tick); a measurement dropout (the
commander's failsafe path: the measurement-loss row, the blind descent, its end and the landing
after it, and that flight's ULog, every topic's fields compared); case b on the EKF with GPS and
with external vision (the estimator: prediction, GPS / baro / mag / vision fusions, the output
predictor)
(PYTHONPATH=<repo>, which shadows the installed modules). The rows must be identical: mypyc
compiles float arithmetic to the same IEEE double operations in the same order (no fused
multiply-add on the default x86-64 target), so no tolerance is needed; if a compiler ever
reorders, this test names the first differing column.

With an editable (pure) install both runs are pure and the test checks only determinism;
CI installs the compiled build and sets COAXPILOT_EXPECT_COMPILED=1, so there it must be.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

FLY = r"""
import dataclasses, json, sys
import vehicle_sim.rigid_body
from sitl_tools.build import build_info
from sitl_tools.runner import run_scenario
from sitl_tools.scenario import find_scenario, load_scenario_file
WALL = {"tick_period", "tick_compute", "tick_lateness", "ticks_missed", "wall_time"}
out = {"build": build_info().kind, "rigid_body": vehicle_sim.rigid_body.__file__, "flights": {}}
for name, duration in (("paper_c", 4.0), ("wind_gust", 4.0), ("paper_b_ekf", 3.0), ("paper_b_ev", 3.0)):
    s = dataclasses.replace(load_scenario_file(find_scenario(name)), duration=duration)
    res = run_scenario(s)
    keep = [i for i, c in enumerate(res.columns) if c not in WALL]
    out["flights"][name] = {"columns": [res.columns[i] for i in keep],
                            "rows": [[repr(r[i]) for i in keep] for r in res.rows]}
import glob, hashlib, tempfile
from pyulog import ULog
from sitl_tools.inprocess import run_inprocess
with tempfile.TemporaryDirectory() as logs:
    res = run_inprocess(12.0, "t=0 arm; t=0.2 takeoff 2", log_dir=logs, scenario={"failures": [
        {"type": "meas_dropout", "t_start": 8.0, "duration": 0.6}]})
    ulg = ULog(glob.glob(logs + "/**/*.ulg", recursive=True)[0])
keep = [i for i, c in enumerate(res.columns) if c not in WALL]
out["flights"]["meas_dropout"] = {"columns": [res.columns[i] for i in keep],
                                  "rows": [[repr(r[i]) for i in keep] for r in res.rows]}
# the flight's ULog topics (the compiled writer and topics), each field by its hash; tick_timing
# and cpuload keep only their timestamps (their values are wall-clock durations and the
# process's own CPU load and memory)
WALL_TOPICS = ("tick_timing", "cpuload")
out["ulog"] = {f"{d.name}.{k}": hashlib.sha256(v.tobytes()).hexdigest() for d in ulg.data_list
               for k, v in d.data.items() if d.name not in WALL_TOPICS or k == "timestamp"}
json.dump(out, sys.stdout)
"""


def _fly(tmp_path: Path, source: bool) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if source:
        env["PYTHONPATH"] = str(ROOT)
    cp = subprocess.run([sys.executable, "-c", FLY], cwd=tmp_path, env=env, capture_output=True,
                        text=True, timeout=280)
    assert cp.returncode == 0, cp.stderr[-3000:]
    return json.loads(cp.stdout)


@pytest.mark.slow
def test_installed_build_flies_as_the_source(tmp_path):
    installed, source = _fly(tmp_path, source=False), _fly(tmp_path, source=True)
    assert source["build"] == "pure" and source["rigid_body"].endswith(".py"), source["rigid_body"]
    if os.environ.get("COAXPILOT_EXPECT_COMPILED") == "1":
        assert installed["build"] == "compiled", installed["rigid_body"]
    for name, a in installed["flights"].items():
        b = source["flights"][name]
        assert a["columns"] == b["columns"]
        assert len(a["rows"]) == len(b["rows"]) > 1000, name
        for k, (ra, rb) in enumerate(zip(a["rows"], b["rows"], strict=True)):
            if ra != rb:
                col = next(c for c, x, y in zip(a["columns"], ra, rb, strict=True) if x != y)
                pytest.fail(f"{name}: row {k} differs first in {col} "
                            f"({installed['build']} vs pure source)")
    assert len(installed["ulog"]) > 100, sorted(installed["ulog"])
    differ = [k for k in source["ulog"] if installed["ulog"].get(k) != source["ulog"][k]]
    assert not differ and installed["ulog"].keys() == source["ulog"].keys(), differ[:10]
    drop = source["flights"]["meas_dropout"]  # the failsafe path ran: the blind descent is Land
    mode = drop["columns"].index("mode")
    assert any(r[mode] == repr("LAND") for r in drop["rows"]), "no blind descent in the dropout flight"
