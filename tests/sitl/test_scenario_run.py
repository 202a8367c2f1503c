"""`coax-sitl run`: the paper's case b/a bounds through the real autopilot path, and the same
metrics over UDP lockstep (two processes) as in one process."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import yaml

from autopilot.loop import WALL_COLUMNS
from sitl_tools.runner import COLUMNS, run_scenario
from sitl_tools.scenario import find_scenario, load_scenario_file

WALL_KEYS = ("wall_time_s", "realtime_factor")


def _run_json(*args: str) -> dict:
    p = subprocess.run([sys.executable, "-m", "sitl_tools.sitl", "run", *args, "--json"],
                       capture_output=True, text=True, timeout=300, check=False)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_case_b_ftdo_within_2cm_and_case_a_at_least_5x_worse():
    b = _run_json("paper_b")
    a = _run_json("paper_a")
    for key in ("rms_error_m", "max_error_m", "settling_time_s", "max_tilt_rad",
                "saturation_fraction", "diverged", "disturbance_estimate_rms", "wall_time_s",
                "realtime_factor"):
        assert key in b and key in a
    assert b["controller"] == "ftdo" and a["controller"] == "none"
    assert b["window_s"] == [15.0, 60.0] and not b["diverged"] and b["full_window"]
    assert all(v <= 0.02 for v in b["rms_error_m"]), b["rms_error_m"]
    assert all(va >= 5.0 * vb for va, vb in zip(a["rms_error_m"], b["rms_error_m"], strict=True)), \
        (a["rms_error_m"], b["rms_error_m"])
    # the FTDO's translational estimate tracks the injected F̄ext (sin(0.1 t) m/s² steps)
    assert all(v < 0.1 for v in b["disturbance_estimate_rms"]["force_mps2"])
    assert a["disturbance_estimate_rms"] is None  # ϑ = 0 is no estimate


def test_bad_scenario_is_one_line_and_exit_code_2(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("reference: {type: setpoint, pos: [1, 1]}\n", encoding="utf-8")
    r = subprocess.run([sys.executable, "-m", "sitl_tools.sitl", "run", str(p)],
                       capture_output=True, text=True, timeout=60, check=False)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "reference.pos" in r.stderr and str(p) in r.stderr


@pytest.mark.parametrize("name", ["paper_c",  # noise: the streams must agree as well
                                  "paper_b_ev"])  # the EKF fusing the state sample as vision
def test_processes_give_the_same_flight_and_metrics_as_one_process(tmp_path, name):
    src = load_scenario_file(find_scenario(name))
    d = dict(src.data)
    d.update(duration=12.0, metrics={"window": [5.0, 12.0]})
    path = tmp_path / f"short_{name}.yaml"
    path.write_text(yaml.safe_dump(d), encoding="utf-8")
    scn = load_scenario_file(str(path))
    one = run_scenario(scn)
    two = run_scenario(scn, processes=True, out_dir=str(tmp_path / "out"), plots=False)
    keep = [i for i, c in enumerate(COLUMNS) if c not in WALL_COLUMNS]
    assert len(one.rows) == len(two.rows) == 6000
    assert [tuple(r[i] for i in keep) for r in one.rows] == [tuple(r[i] for i in keep) for r in two.rows]
    m1 = {k: v for k, v in one.metrics.items() if k not in WALL_KEYS}
    m2 = {k: v for k, v in two.metrics.items() if k not in WALL_KEYS}
    assert m1 == m2
    assert two.csv_path is not None and two.csv_path.endswith(f"{name}_ftdo.csv")


def test_processes_wall_time_is_the_pilots_flight_time(tmp_path):
    """`--processes` reports the flight (first exchange to last) as the pilot process timed it,
    not the two interpreters' start-up: the figure comparable with the one-process run's."""
    from sitl_tools.runner import run_two_processes
    from sitl_tools.scenario_pilot import FLIGHT_TIME_FILE

    d = dict(load_scenario_file(find_scenario("paper_b")).data)
    d.update(duration=3.0, metrics={"window": [1.0, 3.0]})
    path = tmp_path / "short_b.yaml"
    path.write_text(yaml.safe_dump(d), encoding="utf-8")
    _rows, wall = run_two_processes(load_scenario_file(str(path)), str(tmp_path / "work"))
    timed = json.loads((tmp_path / "work" / "autopilot_logs" / FLIGHT_TIME_FILE).read_text())
    assert wall == timed["wall_s"] > 0
    assert abs(timed["sim_s"] - 3.0) < 0.01  # first exchange at t = 0 to the last at t = 3 s
