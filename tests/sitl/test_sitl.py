"""Two-process SITL over real UDP on 127.0.0.1: coax-sim + coax-autopilot as subprocesses.

Every test picks its own `--instance` (ports + N) and cleans up its processes. Speed 0. The
tests that check every control tick (or compare two flights bit for bit) ask for the per-tick
CSV (`--csv`); the others read the default record, the .ulg, with pyulog.
"""

from __future__ import annotations

import glob
import json
import math
import os
import re
import signal
import socket
import subprocess
import time
import zlib

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink
from pyulog import ULog
from support.sitl_support import (
    PY,
    Proc,
    column,
    flight_csvs,
    gcs_port_args,
    pick_instance,
    pid_alive,
    read_csv,
    sitl_endpoints,
    stop_all,
    wait_for,
    without_wall,
)

# arms at 2.1 s: coax-sitl flies its EKF by default, which refuses arming until it is aligned
# (≈ 1.5 s simulated); a flight script waits for that as a ground station does (was t=0.1)
ARM_T = 2.0
FLIGHT = "t=2.1 arm; t=2.5 takeoff 2; t=10 goto 1 1 2; t=16 land; t=27 quit"

NOISY_SCENARIO = """\
seed: 11
inertia_scale: 1.5
sensors:
  state:
    noise: {pos: 0.005, vel: 0.005, euler: 0.001, rates: 0.001}
disturbances:
  - {type: paper_force, reading: normalized, onsets: [3, 5, 7]}
"""


def _ulgs(log_dir) -> list[str]:  # oldest first
    return sorted(glob.glob(os.path.join(str(log_dir), "*.ulg")), key=os.path.getmtime)


def _sitl(tmp_path, instance, *extra, name="sitl"):
    return Proc(["-m", "sitl_tools.sitl", "--speed", "0", "--instance", str(instance), *gcs_port_args(instance),
                 "--log-dir", str(tmp_path / f"logs_{name}"), *extra],
                str(tmp_path / f"{name}.log"), cwd=str(tmp_path))


def test_arm_takeoff_hover_land_through_the_command_interface(tmp_path):
    n = pick_instance(60)
    ep = sitl_endpoints(n)
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # a ground station on 14550 + N
    gcs.bind(("127.0.0.1", ep.gcs_remote))
    gcs.settimeout(0.2)
    pr = _sitl(tmp_path, n, "--csv", "--script", FLIGHT)
    heard: list = []
    parser = mavlink.MAVLink(None)
    try:
        deadline = time.monotonic() + 90
        while pr.p.poll() is None and time.monotonic() < deadline:
            try:
                data, addr = gcs.recvfrom(65535)
            except TimeoutError:
                continue
            heard.extend(parser.parse_buffer(data) or [])
            assert addr[1] == ep.gcs_local  # sent from the bound local port 18570 + N
        rc = pr.wait(5)
    finally:
        pr.kill()
        gcs.close()
    out = pr.text()
    assert rc == 0, out[-3000:]
    assert f"udp 127.0.0.1:{ep.gcs_remote}" in out and f"udp 127.0.0.1:{ep.api_remote}" in out
    hb = [m for m in heard if m.get_type() == "HEARTBEAT"]
    assert hb and hb[0].type == mavlink.MAV_TYPE_COAXIAL and hb[0].get_srcSystem() == n + 1
    names = {m.name for m in heard if m.get_type() == "NAMED_VALUE_FLOAT"}
    assert {"TICK_DT", "TICK_CPU", "TICK_LATMX", "TICK_MISS", "TICK_N"} <= names

    csvs = flight_csvs(str(tmp_path / "logs_sitl"))
    assert len(csvs) == 1, "one flight: arm → auto-disarm after landing"
    h, rows = read_csv(csvs[0])
    t, z, x, y = (column(h, rows, c) for c in ("t", "pos_z", "pos_x", "pos_y"))
    assert all(b - a == pytest.approx(0.002, abs=1e-9) for a, b in zip(t, t[1:], strict=False))  # 500 Hz ticks
    hover = [zi for ti, zi in zip(t, z, strict=True) if 6.0 + ARM_T <= ti <= 8.0 + ARM_T]
    assert max(abs(zi - 2.0) for zi in hover) < 0.05
    at_goal = [(xi, yi) for ti, xi, yi in zip(t, x, y, strict=True)
               if 12.5 + ARM_T <= ti <= 14.0 + ARM_T]
    assert max(math.hypot(xi - 1.0, yi + 1.0) for xi, yi in at_goal) < 0.1  # east 1 m = y −1 (NWU)
    assert max(z) < 2.2 and z[-1] < 0.02
    armed = column(h, rows, "armed")
    assert armed[0] == 1 and armed[-1] == 0  # the row of the disarm closes the flight
    assert max(column(h, rows, "sat_roll")) == 0
    tlog = csvs[0][:-4] + ".tlog"
    types = _tlog_types(tlog)
    assert "HEARTBEAT" in types


def _tlog_types(path: str) -> list[str]:
    m = mavutil.mavlink_connection(path)
    out = []
    while True:
        msg = m.recv_match()
        if msg is None:
            return out
        out.append(msg.get_type())


def test_lockstep_same_seed_same_log_and_one_process_equivalence(tmp_path):
    from sitl_tools.inprocess import run_inprocess

    scen = tmp_path / "noisy.yaml"
    scen.write_text(NOISY_SCENARIO)
    script = "t=0.1 arm; t=0.5 takeoff 1.5; t=6 goto 0.5 -0.5 1.5; t=30 quit"
    logs = []
    for k in range(2):
        n = pick_instance(64)
        # the full state: the one-process reference below (run_inprocess) flies it
        pr = _sitl(tmp_path, n, "--csv", "--scenario", str(scen), "--script", script, "--estimator", "truth",
                   name=f"run{k}")
        try:
            assert pr.wait(120) == 0, pr.text()[-3000:]
        finally:
            pr.kill()
        (csv_path,) = flight_csvs(str(tmp_path / f"logs_run{k}"))
        logs.append(read_csv(csv_path))
    (h0, r0), (h1, r1) = logs
    assert len(r0) > 14000 and without_wall(h0, r0) == without_wall(h1, r1)

    # one process, same scenario and script: same encoded messages through memory
    res = run_inprocess(31.0, script, str(scen))
    assert res.columns == tuple(h0)
    ix = [res.columns.index(c) for c in ("pos_x", "pos_y", "pos_z")]
    udp = {round(float(r[0]), 6): r for r in r0}
    common = [row for row in res.rows if round(row[0], 6) in udp]
    assert len(common) >= 14000  # 30 s of flight at 500 Hz (flight logs start at arming)
    dmax = max(abs(row[i] - float(udp[round(row[0], 6)][i])) for row in common for i in ix)
    assert dmax <= 1e-6
    z = [row[ix[2]] for row in common]
    assert max(z) > 1.3  # it did fly, with noise and the paper's force disturbance


def test_kill_restart_autopilot_while_simulator_holds_and_logs_survive_sigkill(tmp_path):
    n = pick_instance(68)
    logs = tmp_path / "logs"
    sim = Proc(["-m", "vehicle_sim.server", "--speed", "0", "--instance", str(n),
                "--hold-after", "0.3", "--sensors", "ideal"], str(tmp_path / "sim.log"),
               cwd=str(tmp_path))
    # the full state on the ideal sensors (the SITL as before the EKF default): the second
    # autopilot takes over a vehicle in the air, where an EKF would have to align in flight
    # first (not what this test is about); the full state on the realistic IMU would trip the
    # frozen-measurement check on the ground (the state stands still while the noisy IMU moves)
    ap_args = ["-m", "autopilot.app", "--speed", "0", "--instance", str(n), *gcs_port_args(n), "--log-dir", str(logs),
               "--estimator", "truth", "--csv"]
    ap1 = Proc([*ap_args, "--script", "t=0.1 arm; t=0.5 takeoff 2"], str(tmp_path / "ap1.log"), cwd=str(tmp_path))
    ap2 = None
    try:
        # let it fly for a while (several log flushes), then SIGKILL it in flight
        def flying_and_flushed() -> bool:
            csvs = flight_csvs(str(logs))
            return (len(csvs) == 1 and os.path.getsize(csvs[0]) > 2_000_000
                    and os.path.getsize(csvs[0][:-4] + ".tlog") > 0)

        wait_for(flying_and_flushed, 60, "the first flight's CSV and tlog to be flushed")
        ap1.p.kill()
        ap1.p.wait()
        sim.wait_text("holding", 10)
        (csv1,) = flight_csvs(str(logs))
        h, rows1 = read_csv(csv1)
        # written in whole rows; only the last can be cut, by a kill that lands in the middle of
        # the writer thread's write (the kernel ends a write at a page when the process is
        # killed): the readers drop it (gcs_tools/flight_csv.py, docs/logs.md#crash-safety)
        if len(rows1[-1]) != len(h):
            rows1 = rows1[:-1]
        assert rows1 and all(len(r) == len(h) for r in rows1)
        t1 = column(h, rows1, "t")
        assert max(column(h, rows1, "pos_z")) > 1.0
        types = _tlog_types(csv1[:-4] + ".tlog")  # readable after SIGKILL
        assert types.count("HEARTBEAT") >= 1
        # the simulator holds: time does not advance while nobody answers
        time.sleep(0.5)
        assert "autopilot connected" in sim.text() and sim.p.poll() is None

        ap2 = Proc([*ap_args, "--script", "t=2 arm; t=2.5 takeoff 1; t=8 land; t=14 quit"],
                   str(tmp_path / "ap2.log"), cwd=str(tmp_path))
        assert ap2.wait(90) == 0, ap2.text()[-3000:]
        assert "autopilot now at" in sim.text()
        csvs = flight_csvs(str(logs))
        assert len(csvs) == 2
        h2, rows2 = read_csv(csvs[1])
        t2 = column(h2, rows2, "t")
        # the new autopilot continues the held simulated time, not a fresh one
        assert t2[0] > t1[-1]
        z2 = column(h2, rows2, "pos_z")
        assert max(z2) > 0.8 and z2[-1] < 0.05
    finally:
        stop_all(*(p for p in (ap1, ap2, sim) if p is not None))


def test_compressed_csv_survives_sigkill_and_coax_gcs_reads_it(tmp_path):
    """`--csv-gz`: the per-tick CSV as a .csv.gz beside the .ulg; after a SIGKILL in flight (no
    gzip trailer) every flushed row reads back whole, and `coax-gcs log list` / `log plot` take
    the file as they take a .csv."""
    n = pick_instance(68)
    logs = tmp_path / "logs"
    sim = Proc(["-m", "vehicle_sim.server", "--speed", "0", "--instance", str(n),
                "--hold-after", "0.3"], str(tmp_path / "sim.log"), cwd=str(tmp_path))
    ap = Proc(["-m", "autopilot.app", "--speed", "0", "--instance", str(n), *gcs_port_args(n), "--log-dir", str(logs),
               "--csv-gz", "--script", "t=2 arm; t=2.4 takeoff 2"],  # armed once the EKF is aligned
              str(tmp_path / "ap.log"), cwd=str(tmp_path))

    def gzs() -> list[str]:
        return glob.glob(str(logs / "*.csv.gz"))

    seen = {"size": 0, "top": -math.inf}

    def climbed() -> bool:
        """The flushed rows reach 1.2 m (read again each time 200 kB more are flushed: how many
        rows a size holds, and how far they reach, depend on the rows' content and the pace)."""
        if len(gzs()) != 1 or os.path.getsize(gzs()[0]) < seen["size"] + 200_000:
            return False
        seen["size"] = os.path.getsize(gzs()[0])
        try:
            h, rows = read_csv(gzs()[0])
            seen["top"] = max(float(r[h.index("pos_z")]) for r in rows if len(r) == len(h))
        except (OSError, EOFError, ValueError, zlib.error):  # a block being written: next time
            pass
        return seen["top"] > 1.2

    try:
        wait_for(climbed, 60, "the .csv.gz to hold the climb past 1.2 m")
        ap.p.kill()
        ap.p.wait()
        sim.wait_text("holding", 10)
    finally:
        stop_all(ap, sim)
    (gz,) = gzs()
    assert not flight_csvs(str(logs)) and len(_ulgs(logs)) == 1  # the .ulg beside it, no .csv
    h, rows = read_csv(gz)
    assert all(len(r) == len(h) for r in rows)  # whole rows: every flush is a sync flush
    t = column(h, rows, "t")
    assert len(t) > 1500 and all(b - a == pytest.approx(0.002, abs=1e-9)
                                 for a, b in zip(t, t[1:], strict=False))  # every tick
    assert max(column(h, rows, "pos_z")) > 1.0
    gcs = [PY, "-m", "gcs_tools.cli"]
    cp = subprocess.run([*gcs, "log", "list", "--dir", str(logs), "--json"], capture_output=True,
                        text=True, timeout=60, cwd=str(tmp_path))
    assert cp.returncode == 0, cp.stderr
    (entry,) = [e for e in json.loads(cp.stdout) if e["file"] == gz]
    assert entry["duration_s"] == pytest.approx(t[-1] - t[0], abs=1e-6)
    cp = subprocess.run([*gcs, "log", "plot", gz, "--out", str(tmp_path / "fig")],
                        capture_output=True, text=True, timeout=120, cwd=str(tmp_path))
    assert cp.returncode == 0, cp.stderr
    figs = cp.stdout.split()
    assert figs and all(f.endswith(".png") and os.path.getsize(f) > 1000 for f in figs)
    assert all(".csv" not in os.path.basename(f) for f in figs)  # named after the flight


_PIDS = re.compile(r"pids coax-sim=(\d+) coax-autopilot=(\d+)\n")


def _child_pids(pr: Proc) -> list[int]:
    """The children's pids from the launcher's `pids` line (once the whole line is there)."""
    wait_for(lambda: _PIDS.search(pr.text()) is not None, 20, "the launcher's pids line")
    return [int(x) for x in _PIDS.search(pr.text()).groups()]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_clean_shutdown_leaves_no_orphans(tmp_path, sig):
    n = pick_instance(72)
    pr = _sitl(tmp_path, n, "--script", "t=2.1 arm; t=2.5 takeoff 2")  # after the EKF aligned
    try:
        pids = _child_pids(pr)
        assert len(pids) == 2 and all(pid_alive(p) for p in pids)
        wait_for(lambda: len(_ulgs(tmp_path / "logs_sitl")) == 1, 30, "the flight to start")
        # and a flush of flight records after the file's first (a signal right at the start
        # left one attitude record: CI on 12-24, a loaded run)
        size0 = os.path.getsize(_ulgs(tmp_path / "logs_sitl")[0])
        wait_for(lambda: os.path.getsize(_ulgs(tmp_path / "logs_sitl")[0]) > size0, 30,
                 "the flight's records to reach the file")
        pr.signal(sig)
        assert pr.wait(10) == 0
        wait_for(lambda: not any(pid_alive(p) for p in pids), 5, "both children to exit")
    finally:
        pr.kill()
    # the launcher's stop closed the flight's logs cleanly: the default record only, whole
    assert not flight_csvs(str(tmp_path / "logs_sitl"))  # no CSV without --csv
    (ulg,) = _ulgs(tmp_path / "logs_sitl")
    u = ULog(ulg)
    assert not u.file_corruption and u.dropouts == []
    att = u.get_dataset("vehicle_attitude").data["timestamp"]
    assert len(att) > 1 and u.last_timestamp >= att[-1]


def test_launcher_sigkill_takes_the_children_down(tmp_path):
    n = pick_instance(72)
    pr = _sitl(tmp_path, n)
    try:
        pids = _child_pids(pr)
        pr.p.kill()
        pr.p.wait()
        wait_for(lambda: not any(pid_alive(p) for p in pids), 10, "children to follow the launcher")
    finally:
        pr.kill()


def test_taken_port_gives_one_clear_line(tmp_path):
    n = pick_instance(76)
    ep = sitl_endpoints(n)
    blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    blocker.bind(("127.0.0.1", ep.gcs_local))
    try:
        pr = _sitl(tmp_path, n)
        rc = pr.wait(20)
        out = pr.text().strip().splitlines()
        assert rc != 0
        assert len(out) == 1 and f"UDP port {ep.gcs_local} is already in use" in out[0]
        # the processes alone say the same
        sim_blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sim_blocker.bind(("127.0.0.1", ep.sim_port))
        try:
            sim = Proc(["-m", "vehicle_sim.server", "--instance", str(n)], str(tmp_path / "s.log"), cwd=str(tmp_path))
            assert sim.wait(20) == 2
            assert f"UDP port {ep.sim_port} is already in use" in sim.text()
        finally:
            sim_blocker.close()
        ap = Proc(["-m", "autopilot.app", "--instance", str(n)], str(tmp_path / "a.log"), cwd=str(tmp_path))
        assert ap.wait(20) == 2
        line = ap.text().strip().splitlines()[-1]
        assert str(ep.gcs_local) in line and "in use" in line
    finally:
        blocker.close()


def test_a_dying_child_ends_the_launcher_non_zero(tmp_path):
    n = pick_instance(76)
    pr = _sitl(tmp_path, n)
    try:
        sim_pid = _child_pids(pr)[0]
        os.kill(sim_pid, signal.SIGKILL)
        assert pr.wait(10) == 1
        assert "coax-sim" in pr.text() and "died (killed by signal 9)" in pr.text()
    finally:
        pr.kill()


def test_a_refused_script_command_ends_the_launcher_non_zero(tmp_path):
    """A flight script that cannot do what it says is not a success: the EKF refuses an arm at
    t=0 (still aligning), the script runs on to its quit, the autopilot says which command was
    refused and why and exits EXIT_REFUSED, coax-sitl says so in one line and exits 1."""
    n = pick_instance(76)
    pr = _sitl(tmp_path, n, "--script", "t=0 arm; t=1 quit")
    try:
        assert pr.wait(60) == 1
        text = pr.text()
        assert "script: 1 of 2 commands refused (first: t=0 arm at t=0.000: Arming denied" in text
        assert "coax-autopilot's flight script had refused commands" in text
        assert "died" not in text
    finally:
        pr.kill()


def test_bad_options_give_one_line_and_start_nothing(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("inertia_scale: -1\n")
    for args, needle in ((["--scenario", str(bad)], "inertia_scale: must be in (0, 100]"),
                         (["--script", "t=0 jump"], "unknown command 'jump'"),
                         (["--home", "91,0,0"], "lat must be in [-90, 90]"),
                         (["--speed", "-2"], "--speed must be ≥ 0"),
                         (["--cpu", "4096"], "--cpu 4096: not one of"),
                         (["--controller", "ftd0"], "--controller: unknown controller 'ftd0'"),
                         (["--scenario", "nope"], "nope: no such file, and not a shipped scenario")):
        pr = Proc(["-m", "sitl_tools.sitl", *args], str(tmp_path / "bad.log"), cwd=str(tmp_path))
        assert pr.wait(20) == 2
        out = pr.text().strip().splitlines()
        pr.kill()
        assert len(out) == 1 and needle in out[0], out


def test_scenario_by_name_flies_its_plant_half(tmp_path):
    """`--scenario wind_gust` (a name, as `coax-sitl run` takes): the shipped scenario's plant
    half is what coax-sim gets (before: "no such file")."""
    n = pick_instance(96)
    pr = Proc(["-m", "sitl_tools.sitl", "--speed", "0", "--duration", "1", "--instance", str(n),
               *gcs_port_args(n), "--scenario", "wind_gust", "--log-dir", str(tmp_path / "logs")],
              str(tmp_path / "sitl.log"), cwd=str(tmp_path))
    try:
        assert pr.wait(60) == 0, pr.text()[-2000:]
    finally:
        pr.kill()
    plant = (tmp_path / "logs" / "wind_gust.plant.yaml").read_text()
    assert "disturbances" in plant and "vehicle" in plant


def test_shared_core_real_time_pins_both_children_and_flies(tmp_path):
    """`--cpu N`: both children run on CPU N only (threads too) and fly a paced flight."""
    cpu = min(os.sched_getaffinity(0))
    n = pick_instance(88)
    pr = Proc(["-m", "sitl_tools.sitl", "--speed", "1", "--cpu", str(cpu), "--instance", str(n), *gcs_port_args(n),
               "--log-dir", str(tmp_path / "logs"), "--script", "t=2 arm; t=2.3 takeoff 1; t=6 quit"],  # arm once the EKF aligned
              str(tmp_path / "sitl.log"), cwd=str(tmp_path))
    try:
        pids = _child_pids(pr)
        wait_for(lambda: pr.text().count("pinned to CPU") == 2, 20, "both children pinned")
        for pid in pids:
            for tid in os.listdir(f"/proc/{pid}/task"):
                assert os.sched_getaffinity(int(tid)) == {cpu}
        assert pr.wait(60) == 0, pr.text()[-2000:]
    finally:
        pr.kill()
    (ulg,) = _ulgs(tmp_path / "logs")  # the default record (no --csv)
    u = ULog(ulg)
    z = -u.get_dataset("vehicle_local_position").data["z"]  # NED: up is −z
    assert max(z) > 0.9 and abs(z[-1] - 1.0) < 0.05  # took off to 1 m and holds it
    late = [v for v in u.get_dataset("tick_timing").data["lateness_us"] if v == v]
    # paced ticks were timed (lateness is NaN only when unpaced); the default log profile keeps
    # tick_timing every 100 ms: ≈ 40 records over the 4 s flown after the take-off command
    assert len(late) >= 30, len(late)


def test_shared_core_autopilot_started_before_the_simulator_finds_it(tmp_path):
    """`--cpu`: the autopilot busy-polls through its whole receive timeout; its first announce
    found no simulator, so it must announce again then, or the two wait for each other forever."""
    cpu = min(os.sched_getaffinity(0))
    n = pick_instance(92)
    ap = Proc(["-m", "autopilot.app", "--speed", "1", "--cpu", str(cpu), "--instance", str(n), *gcs_port_args(n),
               "--estimator", "truth", "--log-dir", str(tmp_path / "logs"), "--duration", "2"],
              str(tmp_path / "ap.log"), cwd=str(tmp_path))
    sim = None
    try:
        ap.wait_text("simulator link to udp", 20)
        time.sleep(1.0)  # its announce was refused: nobody listened yet
        sim = Proc(["-m", "vehicle_sim.server", "--speed", "1", "--cpu", str(cpu), "--instance",
                    str(n)], str(tmp_path / "sim.log"), cwd=str(tmp_path))
        assert ap.wait(30) == 0, ap.text()[-2000:]
        assert "simulator connected" in ap.text()
    finally:
        stop_all(*(p for p in (ap, sim) if p is not None))
