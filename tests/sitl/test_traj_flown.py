"""Every `coax-gcs traj` kind flown end to end against `coax-sitl` (two processes, real UDP, the
simulation at 2× real time): tracking figures after the lead-in, the paper's disturbances
switched on mid-path, a path past the vehicle's envelope refused and then flown slowed with
--force, and a bad client's 5 m position step smoothed by the offboard filter."""

from __future__ import annotations

import json
import math
import subprocess
import time

import pytest
from support.gcs_cli import sitl_with_observer
from support.sitl_support import PY, pick_instance

from gcs_tools.client import VehicleClient
from simlink.ports import endpoints

pytestmark = pytest.mark.realtime  # its tracking figures hang on the wall clock (support/realtime.py)

RMS3, MAX = 0.10, 0.30  # [m] on time, no disturbance
# 2× real time: the stream comes from another process at wall-clock times, and at 4× the four
# processes on two cores (simulator, autopilot, coax-gcs, the test's observer) jittered it enough
# to fail a figure now and then (CI dry runs on 12-17)
SPEED = 2


@pytest.fixture(scope="module")
def flying(tmp_path_factory):
    # The full state on ideal sensors: these tests measure the offboard path (what `traj` streams
    # against what the vehicle flies) with the figures of the README's table. The EKF default
    # tracks the line as well (12-17, `traj line --north 6 --speed 1.5` at 2×: 0.058, 0.058,
    # 0.066 m RMS on the EKF against 0.052, 0.066, 0.057 on this full state; in process, without
    # the wall-clock stream, 0.053 against 0.054 m; docs/estimation.md "Offboard streams").
    for g, d, p in sitl_with_observer(tmp_path_factory.mktemp("traj_flown"), pick_instance(75),
                                      ("--estimator", "truth"), speed=SPEED):
        g.run("arm")
        g.run("takeoff", "3", "--wait")
        yield g, d, p


def _traj(g, *args: str) -> dict:
    r = g.json("traj", *args)
    assert r["samples"] >= 20, r
    return r


@pytest.mark.parametrize("args", [
    ("circle", "--radius", "3", "--period", "12", "--duration", "24"),
    ("figure8", "--radius", "3", "--period", "16"),
    ("helix", "--radius", "2", "--climb", "0.2", "--duration", "15"),
    ("line", "--north", "6", "--east", "0", "--alt", "3", "--speed", "1.5"),
], ids=lambda a: a[0])
def test_traj_kinds_track_after_the_lead_in(flying, args):
    g, _d, _p = flying
    r = _traj(g, *args)
    assert r["slowed"] is False
    assert r["rms3_m"] <= RMS3 and r["max_m"] <= MAX, r


def test_traj_csv_table_tracks(flying, tmp_path):
    g, _d, _p = flying
    path = tmp_path / "path.csv"
    rows = ["t,x,y,z"]
    for k in range(21):  # a smooth S in the horizontal plane, 1 m up and back, 20 s,
        t = k * 1.0  # from rest to rest (a table that starts moving starts with an error: the
        s = t / 20.0  # vehicle hovers when the stream begins; 0.32 m once in CI)
        u = s * s * (3.0 - 2.0 * s)  # smoothstep
        rows.append(f"{t},{4.0 * u},{1.5 * math.sin(2 * math.pi * u)},{3.0 + math.sin(math.pi * u)}")
    path.write_text("\n".join(rows) + "\n")
    r = _traj(g, "csv", str(path), "--relative")
    assert r["rms3_m"] <= RMS3 and r["max_m"] <= MAX, r


def test_traj_with_the_papers_disturbances_mid_path(flying):
    g, d, _p = flying
    cmd = [PY, "-m", "gcs_tools.cli", "--instance", str(g.instance), "traj", "circle",
           "--radius", "3", "--period", "12", "--duration", "24", "--json"]
    g.obs.drain()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=d)
    try:
        t_on = None
        deadline = time.monotonic() + 30
        while t_on is None:  # switch on once the lead-in is flown
            assert time.monotonic() < deadline and proc.poll() is None
            g.obs.pump(0.05)
            if g.obs.tm.mode == "Offboard":
                t_on = g.obs.tm.time_boot_s + 8.0
        g.obs.wait_until(lambda tm: tm.time_boot_s >= t_on, 30, "mid-path")
        g.run("disturb", "paper")
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
        g.run("disturb", "off")
    assert proc.returncode == 0, err
    r = json.loads(out)
    assert r["rms3_m"] <= 2 * RMS3 and r["max_m"] <= 2 * MAX, r


def test_path_past_the_envelope_refused_then_flown_slowed(flying):
    g, _d, _p = flying
    line = g.fails("traj", "circle", "--radius", "5", "--period", "4", needle="cannot fly")
    assert "horizontal acceleration 12.34 m/s²" in line and "CTL_TILT_MAX" in line, line
    n = g.instance
    watch = VehicleClient(f"udpout:127.0.0.1:{endpoints(n).gcs_local}", endpoints(n).sysid)
    watch.connect(30.0)
    since = time.monotonic()
    proc = subprocess.Popen([PY, "-m", "gcs_tools.cli", "--instance", str(n), "traj",
                             "circle", "--radius", "5", "--period", "4", "--force", "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=_d)
    try:
        while proc.poll() is None:  # the observer hears the vehicle's STATUSTEXT meanwhile
            watch.pump(0.05)
        out, err = proc.communicate(timeout=5)
    finally:
        if proc.poll() is None:
            proc.kill()
        said = " | ".join(watch.recent_text(since))
        watch.close()
    assert proc.returncode == 0, err
    r = json.loads(out)
    assert r["slowed"] is True
    # Off the path: RMS ≈ 0.15 m on a quiet machine; the setpoint stream comes from another
    # process at wall-clock times, so a loaded machine's jitter shows here (0.34 and 0.41 m in two
    # runs beside other test runs on 12-17). The largest figure is where the slowed stream stops:
    # braking at the envelope's edge (OFB_ACC_FRAC of the tilt the airframe has), the vehicle
    # overshoots the path's end by 0.2–0.5 m (8 runs on 12-17; 0.53 once in CI). A stream cut
    # across, as before the time scaling, is metres off (4.4 m on the r = 3 m circle), so 0.6 m
    # RMS and 1 m still tell them apart.
    assert r["rms3_m"] <= 0.6 and r["max_m"] <= 1.0, r
    assert r["flown_s"] > 2.0 * r["duration_s"], r  # slowed along the path, not cut across
    assert "Offboard stream slowed to" in said and "% of its speed" in said, said
    s = g.json("status")  # no divergence: holding, still, on its reference
    assert math.hypot(*s["velocity_ned_mps"]) < 0.2, s
    assert math.dist(s["position_ned_m"], s["reference_ned_m"]) < 0.1, s


def test_bad_client_position_step_is_smoothed(flying):
    """A pymavlink client steps its position setpoint by 5 m north (no velocity): the filter
    brakes it in time (overshoot ≤ 10 %) and the actuators saturate, if at all, no longer than
    the filter takes to settle."""
    g, _d, _p = flying
    n = g.instance
    c = VehicleClient(f"udpout:127.0.0.1:{endpoints(n).gcs_local}", endpoints(n).sysid)
    try:
        c.connect(30.0)
        c.snapshot(2.0)
        p0 = c.tm.pos_ned
        goal = (p0[0] + 5.0, p0[1], p0[2])
        track: list[tuple[float, float, float]] = []  # (t, north, CTL_SAT)

        def on(m) -> None:
            if m.get_type() == "LOCAL_POSITION_NED":
                track.append((m.time_boot_ms * 1e-3, m.x, c.tm.values.get("CTL_SAT", 0.0)))

        c.listeners.append(on)
        target = {"p": p0, "next": 0.0}

        def stream() -> None:  # 50 Hz of wall time: 25 Hz of the vehicle's at 2×
            if time.monotonic() >= target["next"]:
                target["next"] = time.monotonic() + 0.02
                c.send_setpoint(target["p"], None, None, 0.0)

        c.tickers.append(stream)
        c.pump(0.3)
        c.set_mode("Offboard")
        c.wait_until(lambda tm: tm.mode == "Offboard", 3.0, "Offboard")
        t_step = c.tm.time_boot_s
        target["p"] = goal
        c.wait_until(lambda tm: tm.time_boot_s > t_step + 14.0, 30.0, "the step to settle")
        c.tickers.clear()
        c.hold()
    finally:
        c.close()
    after = [(t, x, sat) for t, x, sat in track if t >= t_step]
    overshoot = (max(x for _t, x, _s in after) - goal[0]) / 5.0
    assert overshoot <= 0.10, overshoot
    settled = next(t for t, x, _s in after if abs(x - goal[0]) < 0.1) - t_step
    assert abs(after[-1][1] - goal[0]) < 0.05
    longest, since = 0.0, None
    for t, _x, sat in after:
        if sat and since is None:
            since = t
        elif not sat and since is not None:
            longest, since = max(longest, t - since), None
    assert longest <= settled, (longest, settled)
