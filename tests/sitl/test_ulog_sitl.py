"""The ULog end to end, two processes over real UDP: a SIGKILL in flight leaves a .ulg pyulog reads
up to ≤ 1 s before the kill; MAVProxy's `log list` / `log download latest` (non-interactive)
fetches the latest flight byte for byte, directly and through the 20 % lossy relay; `coax-gcs log
download --latest` does the same."""

from __future__ import annotations

import glob
import importlib.util
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from support.sitl_support import (
    Proc,
    gcs_port_args,
    pick_instance,
    sitl_endpoints,
    stop_all,
    wait_for,
)

from gcs_tools.lossy_relay import Impairment, LossyRelay

pyulog = pytest.importorskip("pyulog")


def _ulgs(d: Path) -> list[str]:  # oldest first
    return sorted(glob.glob(str(d / "*.ulg")), key=os.path.getmtime)


def test_sigkill_in_flight_leaves_a_readable_ulog(tmp_path):
    n = pick_instance(52)
    logs = tmp_path / "logs"
    sim = Proc(["-m", "vehicle_sim.server", "--speed", "1", "--instance", str(n),
                "--hold-after", "0.3"], str(tmp_path / "sim.log"), cwd=str(tmp_path))
    ap = Proc(["-m", "autopilot.app", "--speed", "1", "--instance", str(n), *gcs_port_args(n), "--no-gcs",
               "--log-dir", str(logs), "--script", "t=2.1 arm; t=2.5 takeoff 2"],  # once the EKF aligned
              str(tmp_path / "ap.log"), cwd=str(tmp_path))
    try:
        wait_for(lambda: len(_ulgs(logs)) == 1 and os.path.getsize(_ulgs(logs)[0]) > 200_000, 90,
                 "5 s of flight in the .ulg (the default profile: ≈ 37 kB/s)")
        ap.p.kill()
        ap.p.wait()
        text = sim.wait_text("holding at t=", 10)
        t_kill = float(re.search(r"holding at t=([0-9.]+) s", text).group(1))
        u = pyulog.ULog(_ulgs(logs)[0])
        assert u.dropouts == []
        att = u.get_dataset("vehicle_attitude").data["timestamp"]
        assert t_kill - att[-1] * 1e-6 <= 1.0  # flushed every 0.5 s of wall time (speed 1)
        lp = u.get_dataset("vehicle_local_position").data
        assert lp["z"].min() < -1.0  # flying (NED: up is −z)
        assert "vehicle_status" in {d.name for d in u.data_list}
    finally:
        stop_all(ap, sim)


class _Mavproxy:
    """MAVProxy as a process, fed commands on stdin, its output collected by a thread."""

    def __init__(self, master: str, cwd: Path, home: Path) -> None:
        # its module, not the `mavproxy.py` on PATH: under pyenv that is a shell shim, which
        # this Python cannot run (MAVProxy then printed nothing at all)
        if importlib.util.find_spec("MAVProxy") is None:
            pytest.skip("MAVProxy not installed")
        self.p = subprocess.Popen(
            [sys.executable, "-m", "MAVProxy.mavproxy", f"--master={master}", "--default-modules=log",
             f"--state-basedir={cwd / 'mp'}"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env={**os.environ, "HOME": str(home)}, cwd=str(cwd))
        self.out: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.p.stdout:  # type: ignore[union-attr]
            self.out.append(line)

    def text(self) -> str:
        return "".join(self.out)

    def cmd(self, line: str) -> None:
        self.p.stdin.write(line + "\n")  # type: ignore[union-attr]
        self.p.stdin.flush()  # type: ignore[union-attr]

    def wait_for(self, needle: str, timeout: float) -> None:
        wait_for(lambda: needle in self.text(), timeout, f"{needle!r} from MAVProxy:\n{self.text()[-2000:]}")

    def close(self) -> None:
        if self.p.poll() is None:
            self.p.kill()
        self.p.wait()


def _fetch(mp: _Mavproxy, which: str, out: Path, timeout: float) -> str:
    """`log list`, then `log download WHICH OUT`. Each is typed again (as a user would) while
    its first answer has not come: MAVProxy re-asks missing data, not a lost request itself."""
    mp.wait_for("Detected vehicle", 30)
    for _ in range(8):  # both entries in: "latest" is the highest id MAVProxy has heard of
        mp.cmd("log list")
        try:
            wait_for(lambda: all(re.search(rf"Log {i}\s+numLogs 2", mp.text()) for i in (1, 2)), 4,
                     "both LOG_ENTRYs")
            break
        except AssertionError:
            continue
    time.sleep(1.0)  # every LOG_ENTRY in
    end = time.monotonic() + timeout
    while "Finished downloading" not in mp.text():
        assert time.monotonic() < end, f"no download from MAVProxy:\n{mp.text()[-2000:]}"
        mp.cmd(f"log download {which} {out}")
        t_cmd = time.monotonic()
        while "Finished downloading" not in mp.text() and time.monotonic() < end:
            time.sleep(0.2)
            if time.monotonic() - t_cmd > 3.0 and (not out.exists() or out.stat().st_size == 0):
                break  # the request was lost: nothing came
    return mp.text()


def _settled(path: str) -> None:
    sizes = [-1]

    def written() -> bool:  # the writer thread has written the last of it
        time.sleep(0.5)
        sizes.append(os.path.getsize(path))
        return sizes[-1] == sizes[-2]

    wait_for(written, 10, f"{path} to stop growing")


def test_mavproxy_and_coax_gcs_download_flights(tmp_path):
    """Flight 1 a hop to 0.5 m, flight 2 0.3 s armed on the ground: the one MAVProxy fetches
    through the lossy relay (it re-asks at most 20 ranges per 0.7 s of silence: ~100 s for a
    0.7 MB log at 20 % loss; our own client through the relay: tests/mavlink/test_mavlink_logs.py)."""
    n = pick_instance(56)
    ep = sitl_endpoints(n)
    logs = tmp_path / "logs"
    home = tmp_path / "home"
    home.mkdir()
    # the first arming once the EKF (coax-sitl's default) is aligned, ≈ 1.5 s (was t=0)
    script = "t=2 arm; t=2.2 takeoff 0.5; t=5 land; t=14 arm; t=14.3 disarm"
    sitl = Proc(["-m", "sitl_tools.sitl", "--speed", "2", "--instance", str(n), *gcs_port_args(n),
                 "--log-dir", str(logs), "--script", script],
                str(tmp_path / "sitl.log"), cwd=str(tmp_path))
    try:
        wait_for(lambda: sitl.text().count("logs closed") == 2, 90, "two flights")
        hop, ground = _ulgs(logs)
        _settled(ground)
        assert not glob.glob(str(logs / "*.csv"))  # the default record is the .ulg: no CSV without --csv
        want1, want2 = Path(hop).read_bytes(), Path(ground).read_bytes()
        assert len(want1) > 100_000 and pyulog.ULog(hop).get_dataset(
            "vehicle_local_position").data["z"].min() < -0.4  # it flew (NED: up is −z)

        mp = _Mavproxy(f"udpin:0.0.0.0:{ep.gcs_remote}", tmp_path, home)
        try:
            _fetch(mp, "1", tmp_path / "direct.ulg", 90)
        finally:
            mp.close()
        assert (tmp_path / "direct.ulg").read_bytes() == want1

        with LossyRelay(("127.0.0.1", ep.gcs_local), Impairment(loss=0.2), seed=11) as relay:
            mp = _Mavproxy(f"udpout:127.0.0.1:{relay.address[1]}", tmp_path, home)
            try:
                text = _fetch(mp, "latest", tmp_path / "lossy.ulg", 150)
            finally:
                mp.close()
            assert (tmp_path / "lossy.ulg").read_bytes() == want2
            assert re.search(r"\((\d+) bytes .* (\d+) retries\)", text).group(2) != "0"
            assert relay.stats["down"].dropped > 20

        r = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "--instance", str(n), "log",
                            "download", "--latest", "--out", str(tmp_path / "gcs.ulg")],
                           capture_output=True, text=True, timeout=120, cwd=str(tmp_path))
        assert r.returncode == 0, r.stderr
        assert (tmp_path / "gcs.ulg").read_bytes() == want2
        u = pyulog.ULog(hop)
        assert u.dropouts == [] and len(u.logged_messages) >= 1  # STATUSTEXTs of the flight
    finally:
        stop_all(sitl)
