"""coax-gcs end to end: the CLI as a process against `coax-sitl` (two processes, real UDP,
as fast as the machine allows), one SITL for the module on a free `--instance`."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys

import pytest
from support.gcs_cli import HOME, MASS, Gcs, sitl_with_observer
from support.sitl_support import PY, pick_instance

from gcs_tools import missionfiles as mf

pytestmark = pytest.mark.realtime  # its tracking figures hang on the wall clock (support/realtime.py)


@pytest.fixture(scope="module")
def sitl(tmp_path_factory):
    yield from sitl_with_observer(tmp_path_factory.mktemp("gcs_sitl"), pick_instance(60))


@pytest.fixture(scope="module")
def sitl_truth(tmp_path_factory):
    """The same SITL flying the simulator's full state (`--estimator truth --sensors ideal`):
    for the test that measures the disturbance observer and the lean angle against the injected
    force, which the EKF's tilt error (the uncalibrated accelerometer's, up to ≈ 1°,
    docs/estimation.md#observability) would blur."""
    yield from sitl_with_observer(tmp_path_factory.mktemp("gcs_sitl_truth"), pick_instance(66),
                                  ("--estimator", "truth", "--sensors", "ideal"))


def test_no_vehicle_is_one_line(tmp_path):
    g = Gcs(pick_instance(75), str(tmp_path))
    g.fails("status", "--timeout", "1", needle="no vehicle (system")


def test_bad_input_is_one_line_before_or_from_the_vehicle(sitl, tmp_path):
    g, _d, _p = sitl
    (tmp_path / "bad.plan").write_text("{oops")
    g.fails("fly", str(tmp_path / "bad.plan"), needle="bad.plan: line 1: not valid JSON")
    (tmp_path / "bad.waypoints").write_text("QGC WPL 110\n0\t1\t0\t16\t0\n")
    g.fails("mission", "upload", str(tmp_path / "bad.waypoints"), needle="bad.waypoints: line 2")
    g.fails("mode", "acro", needle="unknown mode 'acro'; modes: Position, Hold")
    g.fails("takeoff", "500", needle="take-off altitude must be in (0, 120]")
    g.fails("param", "get", "NO_SUCH_PARAM", needle="NO_SUCH_PARAM: no answer")
    g.fails("param", "set", "MPC_XY_VEL_MAX", "1e6", needle="out of range")
    g.fails("traj", "circle", needle="must be flying")
    g.fails("disturb", "gust", "--sigma", "80", needle="simulator refused the disturbance (DENIED)")


def test_status_json(sitl):
    g, _d, _p = sitl
    s = g.json("status")
    assert s["mode"] in ("Hold", "Position") and s["armed"] is False
    assert s["landed_state"] == "ON_GROUND"
    # the home is where the vehicle stands by its EKF (coax-sitl's default): horizontally within
    # the RTK receiver's centimetres, the height within the barometer's decimetre (was 1e-6 on
    # the full state)
    assert s["home"][:2] == pytest.approx(list(HOME[:2]), abs=1e-6)
    assert s["home"][2] == pytest.approx(HOME[2], abs=0.15)
    for k in ("ftdo_theta1_mps2", "ftdo_theta2_radps2", "tracking_error_ned_m", "tick_cpu_ms",
              "tick_late_max_ms"):  # a paced SITL: its lateness is a number (was always nan)
        assert s[k] is not None, k
    w = g.run("watch", "--count", "3", "--rate", "5").stdout
    assert w.count("FTDO ϑ1") == 3
    assert re.search(r"late max \d+\.\d{3} ms", w), w


def test_param_set_save_load_round_trip(sitl, tmp_path):
    g, _d, _p = sitl
    before = g.json("param", "get", "MPC_XY_VEL_MAX")["MPC_XY_VEL_MAX"]
    for fmt in ("qgc", "mavproxy"):
        f = str(tmp_path / f"saved.{fmt}")
        g.run("param", "save", f, "--format", fmt)
        assert "MPC_XY_VEL_MAX" in open(f).read()
        new = before / 2
        assert f"MPC_XY_VEL_MAX = {new:.9g}" in g.run("param", "set", "MPC_XY_VEL_MAX", repr(new)).stdout
        assert g.obs.param_get("MPC_XY_VEL_MAX") == pytest.approx(new)  # (the observer asks)
        out = g.run("param", "load", f).stdout
        assert "(1 changed)" in out
        assert g.obs.param_get("MPC_XY_VEL_MAX") == pytest.approx(before)
    everything = g.json("param", "list")
    assert len(everything) > 10 and everything["MPC_XY_VEL_MAX"] == pytest.approx(before)
    (tmp_path / "typo.params").write_text("MPC_XY_VEL_MAXX 2.0\n")
    g.fails("param", "load", str(tmp_path / "typo.params"),
            needle="typo.params: line 1: MPC_XY_VEL_MAXX: no such parameter")


def _wait_state(g: Gcs, cond, timeout: float, what: str) -> dict:
    """Wait (with the observer) until `cond(status dict)` holds; returns that status."""
    box: dict = {}

    def ok(tm) -> bool:
        box["s"] = tm.as_dict()
        return cond(box["s"])

    g.obs.drain()  # the backlog since the last wait: judge the current state only
    g.obs.wait_until(ok, timeout, what)
    return box["s"]


def test_takeoff_goto_traj_disturb_land(sitl_truth):
    g, _d, _p = sitl_truth
    # arm and takeoff are two CLI processes: at SPEED × real time the preflight auto-disarm
    # (10 s simulated) leaves them 2.5 s of wall time, which a loaded CI machine has missed
    g.run("param", "set", "COM_DISARM_PRFLT", "60")
    g.run("arm")
    g.run("takeoff", "2", "--wait")
    s = g.json("status")
    assert s["global"]["alt_rel"] == pytest.approx(2.0, abs=0.1) and s["landed_state"] == "IN_AIR"
    g.run("goto", "--north", "2", "--east", "1", "--alt", "2.5", "--wait")
    s = g.json("status")
    home = s["home"]
    assert s["position_ned_m"] == pytest.approx([2.0, 1.0, -2.5], abs=0.15)
    assert home[2] == pytest.approx(HOME[2], abs=0.05)

    # traj circle: streamed with feed-forward, the reported RMS is its own measurement
    r = g.json("traj", "circle", "--radius", "1", "--period", "8", "--duration", "16")
    assert r["samples"] >= 20
    assert 0.0 < r["rms3_m"] < 0.10 and r["max_m"] < 0.25
    assert r["rms3_m"] == pytest.approx(math.sqrt(sum(v * v for v in r["rms_m"])), rel=1e-9)
    s = _wait_state(g, lambda s: s["mode"] == "Hold" and math.hypot(*s["velocity_ned_mps"]) < 0.1,
                    30, "hold after the trajectory")

    # disturb: a 0.2 N north force step; the vehicle leans against it, ϑ1 estimates F/m
    f = 0.2
    att_before = s["attitude_rad"]
    said = g.run("disturb", "force", "--north", repr(f)).stdout
    m = re.search(r"force step from t=([\d.]+) s", said)  # the simulator's time of injection
    assert m, said
    t_on = float(m.group(1))

    def settled(s):
        th = s["ftdo_theta1_mps2"]
        return s["time_s"] > t_on + 8.0 and abs(th[0] - f / MASS) < 0.05 * f / MASS

    s = _wait_state(g, settled, 60, "ϑ1 to follow the injected force")
    assert abs(s["ftdo_theta1_mps2"][1]) < 0.05 and abs(s["ftdo_theta1_mps2"][2]) < 0.1
    # the flight changed: to hold position against a +north force its thrust axis leans south
    # by atan(F / m g): the body z axis (down, R e3 in NED) gets a +north component
    def lean(att):
        phi, th, psi = att
        n = math.cos(phi) * math.sin(th) * math.cos(psi) + math.sin(phi) * math.sin(psi)
        e = math.cos(phi) * math.sin(th) * math.sin(psi) - math.sin(phi) * math.cos(psi)
        d = math.cos(phi) * math.cos(th)
        return math.atan2(n, d), math.atan2(e, d)

    assert max(abs(v) for v in lean(att_before)) < 0.005
    north, east = lean(s["attitude_rad"])
    assert north == pytest.approx(math.atan2(f, MASS * 9.81), rel=0.1) and abs(east) < 0.005
    assert math.dist(s["position_ned_m"], s["reference_ned_m"]) < 0.05  # and still holds
    g.run("disturb", "off")
    _wait_state(g, lambda s: abs(s["ftdo_theta1_mps2"][0]) < 0.05 * f / MASS
                and abs(s["attitude_rad"][1]) < 0.01, 60, "ϑ1 back to 0")
    # global goto: back above home, with a heading
    g.run("goto", "--lat", repr(home[0]), "--lon", repr(home[1]), "--alt", "2", "--yaw", "90")
    s = _wait_state(g, lambda s: math.dist(s["position_ned_m"], [0.0, 0.0, -2.0]) < 0.1
                    and math.hypot(*s["velocity_ned_mps"]) < 0.1, 60, "the global goto")
    assert s["attitude_rad"][2] == pytest.approx(math.pi / 2, abs=0.05)
    g.run("land", "--wait")
    s = g.json("status")
    assert s["armed"] is False and s["landed_state"] == "ON_GROUND"


@pytest.mark.parametrize("ext", [".plan", ".waypoints"])
def test_fly_mission_file(sitl, tmp_path, ext):
    g, _d, _p = sitl
    s = g.json("status")
    # where the vehicle stands now (an earlier test moved it): a 1.5 m hop north and back
    lat, lon = s["global"]["lat"], s["global"]["lon"]
    local = mf.parse_yaml(
        "items:\n  - {type: takeoff, alt: 1.5}\n"
        "  - {type: waypoint, north: 1.5, east: 0, alt: 1.5, hold: 1}\n"
        "  - {type: waypoint, north: 0, east: 0, alt: 1.5}\n  - {type: land}\n")
    path = str(tmp_path / f"hop{ext}")
    mf.save(mf.to_global(local, (lat, lon, s["home"][2])), path)
    out = g.json("fly", path, timeout=240)
    assert out["items_reached"] == out["items_total"] == 4
    assert out["duration_s"] > 5.0
    assert 0.0 < out["tracking_rms3_m"] < 0.1
    assert out["tracking_max_m"] >= out["tracking_rms3_m"]
    down = g.run("mission", "download", str(tmp_path / f"back{ext}")).stdout
    assert "saved 4 items" in down
    back = mf.load(str(tmp_path / f"back{ext}"))
    assert [w.command for w in back.items] == [w.command for w in mf.load(path).items]
    s = g.json("status")
    assert s["armed"] is False and s["landed_state"] == "ON_GROUND"
    st = g.json("mission", "status")
    assert st["total"] == 4 and st["state"] == "COMPLETE"
    if ext == ".waypoints":
        g.run("mission", "clear")
        assert g.json("mission", "status")["total"] == 0


def test_log_list_and_plot(sitl, tmp_path):
    g, d, _p = sitl
    logs = g.json("log", "list", "--dir", str(d / "logs"))
    ulgs = [e for e in logs if e["file"].endswith(".ulg")]
    # the two mission flights so far (the disturbance flight has its own SITL), each with its
    # .ulg and .tlog, no CSV by default
    assert len(ulgs) >= 2
    assert len([e for e in logs if e["file"].endswith(".tlog")]) == len(ulgs)
    assert not [e for e in logs if e["file"].endswith(".csv")]
    assert all(e["duration_s"] and e["duration_s"] > 0 for e in ulgs)
    out = g.run("log", "plot", ulgs[-1]["file"], "--out", str(tmp_path / "fig")).stdout.split()
    assert out and all(p.endswith(".png") and os.path.getsize(p) > 1000 for p in out)
    for p in out:
        with open(p, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    g.fails("log", "plot", str(tmp_path / "missing.csv"), needle="missing.csv: no such file")


def test_help_lists_every_command():
    cp = subprocess.run([PY, "-m", "gcs_tools.cli", "--help"], capture_output=True, text=True,
                        timeout=30)
    assert cp.returncode == 0
    for c in ("status", "watch", "arm", "disarm", "takeoff", "land", "rtl", "hold", "mode", "goto",
              "mission", "fly", "traj", "param", "disturb", "log", "sticks"):
        assert c in cp.stdout
    assert sys.executable  # (PY is this interpreter)
