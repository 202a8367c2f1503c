"""`coax-sitl reproduce --quick`: the report and the figures are written."""

from __future__ import annotations

import json
import subprocess
import sys


def test_reproduce_quick_writes_report_and_figures(tmp_path):
    out = tmp_path / "rep"
    p = subprocess.run([sys.executable, "-m", "sitl_tools.sitl", "reproduce", "--quick", "--out", str(out)],
                       capture_output=True, text=True, timeout=300, check=False)
    assert p.returncode == 0, p.stderr
    assert "2/2" in p.stderr  # the progress bar reached the end
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "| paper_b | ftdo |" in report and "| paper_b | none |" in report
    assert "normalized" in report  # the readings of the ambiguities are stated
    figs = ["fig03_case_a_position.png", "fig04_case_b_position.png", "fig05_case_b_attitude_d.png",
            "fig06_case_b_actuators.png", "fig_estimates_case_b.png"]
    for f in figs:
        data = (out / f).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, f
        assert f"]({f})" in report
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    by = {r["controller"]: r for r in results}
    assert max(by["ftdo"]["rms_error_m"]) <= 0.02 < min(by["none"]["rms_error_m"])
