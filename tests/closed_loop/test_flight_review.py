"""PX4 Flight Review's own plotting code on one of our flights (optional tier: skipped unless
Flight Review and a Python with its requirements are given).

    FLIGHT_REVIEW_DIR=/path/to/flight_review FLIGHT_REVIEW_PYTHON=/path/to/venv/bin/python \\
        python -m pytest tests/closed_loop/test_flight_review.py

(`git clone https://github.com/PX4/flight_review`; the venv: its app/requirements.txt, bokeh
3.8.2, pyfftw.) An EKF flight on the realistic sensors, so that every multicopter plot whose data
the vehicle has is drawn by `configured_plots.generate_plots`, and nothing it reads is missing
except what the vehicle has no sensor for (docs/logs.md, "Flight Review").
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from autopilot.app import build_autopilot
from sitl_tools.inprocess import run_inprocess

FR_DIR = os.environ.get("FLIGHT_REVIEW_DIR", "")
FR_PY = os.environ.get("FLIGHT_REVIEW_PYTHON", "")
RUNNER = Path(__file__).resolve().parents[1] / "support" / "flight_review_plots.py"
pytestmark = pytest.mark.skipif(
    not (os.path.isdir(os.path.join(FR_DIR, "app", "plot_app")) and os.path.isfile(FR_PY)),
    reason="Flight Review not given (FLIGHT_REVIEW_DIR, FLIGHT_REVIEW_PYTHON)")

#: the multicopter plots whose data the vehicle has (configured_plots.py titles)
EXPECTED = {
    "Altitude Estimate", "Roll Angle", "Roll Angular Rate", "Pitch Angle", "Pitch Angular Rate",
    "Yaw Angle", "Yaw Angular Rate", "Local Position X", "Local Position Y", "Local Position Z",
    "Velocity", "Actuator Controls", "Motor Outputs", "Servo Outputs", "Raw Acceleration",
    "Vibration Metrics", "Acceleration Power Spectral Density", "Raw Angular Speed (Gyroscope)",
    "Raw Magnetic Field Strength", "GPS Uncertainty", "GPS Noise & Jamming",
    "Thrust and Magnetic Field", "Power", "Temperature", "Estimator Flags", "Failsafe Flags",
    "CPU & RAM", "Sampling Regularity of Sensor Data", "Manual Control Inputs (Radio or Joystick)",
}
#: what it looks for and the vehicle has no sensor for: a range finder, a battery thermometer
NO_SENSOR = ("'dist_bottom'", "(battery_status): 'temperature'")


def test_flight_review_draws_every_plot_the_vehicle_has_data_for(tmp_path):
    parts = build_autopilot(script="t=2 arm; t=2.2 takeoff 2; t=5 goto 2 1 2; t=9 land", speed=0.0,
                            estimator="ekf")
    last = [-1.0]

    def sticks(row):  # a joystick at QGC's 25 Hz, centred (a go-to is not taken over)
        t = row[0]
        if 3.0 <= t <= 8.0 and t - last[0] >= 0.04 - 1e-9:
            last[0] = t
            parts.commander.manual_control(t, 0, 0, 500, 0)

    res = run_inprocess(14.0, parts=parts, scenario={"sensors": {"suite": "realistic", "gps": "rtk"}},
                        log_dir=str(tmp_path), keep_rows=False, on_row=sticks)
    ulg = res.log_paths[0][0][:-4] + ".ulg"
    cp = subprocess.run([FR_PY, str(RUNNER), ulg], capture_output=True, text=True, timeout=280,
                        env=dict(os.environ, FLIGHT_REVIEW_DIR=FR_DIR))
    assert cp.returncode == 0, cp.stderr[-3000:]
    out = json.loads(cp.stdout.strip().splitlines()[-1])
    missing = EXPECTED - set(out["plots"])
    assert not missing, (missing, out["output"])
    # a field it reads that is not there ("KeyError") is a plot drawn without a line
    key_errors = [ln for ln in out["output"] if "KeyError" in ln and not any(s in ln for s in NO_SENSOR)]
    assert not key_errors, key_errors
    assert not [ln for ln in out["output"] if ln.startswith("Error in")], out["output"]
