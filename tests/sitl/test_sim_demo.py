"""The headless demo runs as a real process and reports a hover that holds."""

from __future__ import annotations

import re
import subprocess
import sys


def test_demo_process_prints_summary() -> None:
    out = subprocess.run([sys.executable, "-m", "vehicle_sim.demo", "--duration", "2"],
                         capture_output=True, text=True, timeout=60, check=True).stdout
    assert "sim time       2.000 s (2000 steps at 1000 Hz)" in out
    drift = float(re.search(r"drift ([0-9.e+-]+) m", out).group(1))
    assert drift < 1e-6
    assert "landed         False" in out
    assert float(re.search(r"real-time x\s+([0-9.]+)", out).group(1)) > 0


def test_demo_bad_input_exits_nonzero_with_one_line(tmp_path) -> None:
    sc = tmp_path / "bad.yaml"
    sc.write_text("physics_rate_hz: 5\n")
    r = subprocess.run([sys.executable, "-m", "vehicle_sim.demo", "--scenario", str(sc)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip() == f"coax-sim-demo: {sc}: physics_rate_hz: must be in [50, 100000], got 5"
