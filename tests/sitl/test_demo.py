"""`coax-sitl demo` end to end: it starts both processes, flies the built-in mission through the
coax-gcs client with the paper's disturbances switched on mid-flight, prints its summary table
and writes the figures; exit 0. Its flight log: the estimate within 0.10 m of the truth from
lift-off to the disarm, no "aiding lost" (issue 28: the touchdown used to break it)."""

from __future__ import annotations

import os
import re
import subprocess

from support.sitl_support import PY, pick_instance
from support.ulog_truth import ERR_MAX, estimate_errors, the_ulog, tlog_texts


def test_demo_flies_and_reports(tmp_path):
    n = pick_instance(80)
    out = tmp_path / "demo"
    cp = subprocess.run([PY, "-m", "sitl_tools.sitl", "demo", "--instance", str(n), "--out", str(out)],
                        capture_output=True, text=True, timeout=400, cwd=str(tmp_path))
    assert cp.returncode == 0, cp.stdout[-3000:] + cp.stderr[-3000:]
    text = cp.stdout
    assert "disturbance on at item 2: inject[0] paper force" in text
    assert "inject[1] paper moment" in text
    m = re.search(r"mission items reached\s*\|\s*(\d+) / (\d+)", text)
    assert m and m.group(1) == m.group(2) == "7"
    rms = re.search(r"tracking error RMS 3-D\s*\|\s*([\d.]+) cm", text)
    assert rms and 0.0 < float(rms.group(1)) < 10.0
    peak = re.search(r"peak \|ϑ1\| N/E/D \(FTDO\)\s*\|\s*([\d.]+) / ([\d.]+) / ([\d.]+)", text)
    # the paper's F̄ext reaches about its 1 m/s² amplitude on x within the flight: ϑ1 follows it
    assert peak and 0.3 < float(peak.group(1)) < 1.3
    figs = [ln.split("figure ", 1)[1] for ln in text.splitlines() if "demo: figure " in ln]
    assert figs and all(os.path.getsize(f) > 1000 and f.endswith(".png") for f in figs)
    assert os.path.isdir(out / "logs") and any(f.endswith(".ulg") for f in os.listdir(out / "logs"))
    assert f"demo: flight log {out / 'logs'}" in text and ".ulg" in text.split("flight log ")[-1]
    ulg = the_ulog(str(out / "logs"))
    eh, ez, _rest = estimate_errors(ulg)
    texts = tlog_texts(ulg)
    print(f"demo estimate error lift-off to disarm: {eh:.3f} m horizontal, {ez:.3f} m vertical")
    assert texts and not any("aiding lost" in t for t in texts), texts
    assert eh <= ERR_MAX and ez <= ERR_MAX, (eh, ez)
