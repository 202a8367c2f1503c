"""The emergency yaw reset end to end (`coax-sitl`: the simulator and the autopilot as two
processes over real UDP, a ground station's socket hearing the STATUSTEXTs): a magnetometer
with a large uncalibrated hard iron (0.2 G across the body: the heading about 43° wrong at the
start) on the `rtk` sensors, the default heading fusion, a flight script with horizontal legs.
The GSF finds the yaw from the legs' accelerations; the autopilot says PX4's text once and the
flight log carries PX4's `yaw_estimator_status` (autopilot/estimation/gsf.py, emergency_yaw.py;
docs/estimation.md#emergency-yaw)."""

from __future__ import annotations

import glob
import math
import socket
import time

import numpy as np
from pymavlink.dialects.v20 import common as mavlink
from pyulog import ULog
from support.sitl_support import Proc, gcs_port_args, pick_instance, sitl_endpoints

SCENARIO = "sensors:\n  mag: {hard_iron: [0.0, 0.2, 0.0]}\n"
SCRIPT = ("t=12 arm; t=12.5 takeoff 3; t=20 goto 6 0 3; t=25 goto 6 6 3; t=30 goto 0 6 3; "
          "t=35 goto 0 0 3; t=40 land; t=60 quit")
#: the GSF resets' texts (PX4's): which one fires first depends on the flight (the heading's
#: steady disagreement, or the GPS velocity rejected with the yaw failing)
TEXTS = ("Emergency yaw reset - mag use stopped", "GPS emergency yaw reset")


def test_a_wrong_heading_is_reset_to_the_gsf_and_said(tmp_path):
    scen = tmp_path / "hard_iron.yaml"
    scen.write_text(SCENARIO)
    n = pick_instance(170)
    ep = sitl_endpoints(n)
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # a ground station on 14550 + N
    gcs.bind(("127.0.0.1", ep.gcs_remote))
    gcs.settimeout(0.2)
    pr = Proc(["-m", "sitl_tools.sitl", "--speed", "0", "--instance", str(n), *gcs_port_args(n),
               "--sensors", "rtk", "--scenario", str(scen), "--script", SCRIPT,
               "--log-dir", str(tmp_path / "logs")], str(tmp_path / "sitl.log"), cwd=str(tmp_path))
    texts: list[str] = []
    parser = mavlink.MAVLink(None)
    try:
        deadline = time.monotonic() + 240
        while pr.p.poll() is None and time.monotonic() < deadline:
            try:
                data, _addr = gcs.recvfrom(65535)
            except TimeoutError:
                continue
            texts += [m.text for m in parser.parse_buffer(data) or [] if m.get_type() == "STATUSTEXT"]
        rc = pr.wait(5)
    finally:
        pr.kill()
        gcs.close()
    assert rc == 0, pr.text()[-3000:]
    said = [t for t in texts if t in TEXTS]
    assert len(said) == 1, texts  # one reset, said once, over MAVLink
    assert "Take-off complete" in texts and texts.index(said[0]) > texts.index("Take-off complete")
    (ulg,) = glob.glob(str(tmp_path / "logs" / "**" / "*.ulg"), recursive=True)
    u = ULog(ulg)
    assert any(said[0] in m.message for m in u.logged_messages)
    gsf = u.get_dataset("yaw_estimator_status").data
    valid = gsf["yaw_composite_valid"].astype(bool)
    assert valid.any() and not valid[0]  # not valid in the hover, valid once the legs began
    # after the reset the flown yaw (vehicle_attitude, NED) is the GSF's, and the GSF's is
    # the truth's (vehicle_attitude_groundtruth), within a few degrees
    t_valid = gsf["timestamp"][valid]
    att = u.get_dataset("vehicle_attitude").data
    tru = u.get_dataset("vehicle_attitude_groundtruth").data

    def yaw(d, i):
        w, x, y, z = (d[f"q[{k}]"][i] for k in range(4))
        return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))

    late = t_valid[t_valid > t_valid[-1] - 5e6]  # the last 5 s of the GSF's valid records
    errs = []
    for ts in late:
        i = int(np.searchsorted(att["timestamp"], ts))
        j = int(np.searchsorted(tru["timestamp"], ts))
        d = yaw(att, min(i, len(att["timestamp"]) - 1)) - yaw(tru, min(j, len(tru["timestamp"]) - 1))
        errs.append(abs(math.degrees(math.remainder(d, 2.0 * math.pi))))
    print(f"SITL: {said[0]!r} at STATUSTEXT {texts.index(said[0])}; the flown yaw's error over the "
          f"GSF's last 5 s: max {max(errs):.2f}°")
    assert max(errs) < 7.0, errs
