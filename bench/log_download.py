"""Log size by logging profile and the MAVLink log download rate, measured in one run.

Why one run: docs/logs.md gives the bytes per minute of flight by `SDLOG_PROFILE` and the rate a
ground station downloads them at; both come from the same flights here. For each profile a
`coax-sitl` flies the same 58 s flight as fast as the machine goes (`--speed 0`, the profile
stored in its parameter file), then one `coax-sitl` at real time serves the logs, and
MAVSDK's `log_files` (the native `mavsdk` package) and `coax-gcs log download` fetch each one
over loopback; each copy is compared byte for byte.

    python bench/log_download.py [--instance 23] [--profiles 1,17]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from simlink.ports import endpoints

FLIGHT = "t=2 arm; t=2.2 takeoff 2; t=10 goto 3 2 2; t=30 goto 0 0 2; t=50 land; t=70 quit"
GCS_PORT = 24550  # the SITL's GCS link sends here + instance (the tests' port map)


def _sitl(instance: int, logs: Path, state: Path, speed: str, script: str | None, out: Path) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "sitl_tools.sitl", "--speed", speed, "--instance", str(instance),
           "--gcs-port", str(GCS_PORT + instance), "--log-dir", str(logs), "--state-dir", str(state)]
    if script:
        cmd += ["--script", script]
    return subprocess.Popen(cmd, stdout=out.open("w"), stderr=subprocess.STDOUT)


def _armed_seconds(ulg: Path) -> float:
    """First to last vehicle_status record (logged at arming and at the disarm)."""
    from pyulog import ULog

    st = ULog(str(ulg), ["vehicle_status"]).get_dataset("vehicle_status").data["timestamp"]
    return float(st[-1] - st[0]) * 1e-6


def fly(instance: int, profile: int, root: Path) -> tuple[Path, float]:
    """One flight with SDLOG_PROFILE = profile; its .ulg and armed seconds."""
    logs, state = root / f"logs_{profile}", root / f"state_{profile}"
    logs.mkdir()
    state.mkdir()
    sysid = endpoints(instance).sysid
    (state / f"params-{sysid}.yaml").write_text(f"SDLOG_PROFILE: {profile}\n")
    p = _sitl(instance, logs, state, "0", FLIGHT, root / f"fly_{profile}.txt")
    try:
        p.wait(timeout=600)
    finally:
        if p.poll() is None:
            p.kill()
    (ulg,) = sorted(logs.glob("*.ulg"))
    return ulg, _armed_seconds(ulg)


def mavsdk_download(instance: int, out_dir: Path) -> list[tuple[int, int, float]]:
    """(id, bytes, seconds) of each log MAVSDK's log_files downloads."""
    import mavsdk
    from mavsdk.plugins.log_files import LogFiles, LogFilesResult

    ep = endpoints(instance)
    sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
    sdk.add_any_connection(f"udpin://0.0.0.0:{ep.api_remote}")
    s, end = None, time.monotonic() + 20.0
    while s is None and time.monotonic() < end:  # ours by system id: other SITLs may send here
        s = next((x for x in sdk.get_systems() if x.get_system_id() == ep.sysid), None)
        time.sleep(0.2)
    if s is None:
        raise RuntimeError(f"MAVSDK found no vehicle {ep.sysid}")
    lf = LogFiles(s)
    res = []
    for e in lf.get_entries():
        done = threading.Event()
        result: list[LogFilesResult] = []

        def cb(r, progress, _ud, done=done, result=result):
            if r != LogFilesResult.NEXT:
                result.append(r)
                done.set()

        path = out_dir / f"mavsdk_{e.id}.ulg"
        t0 = time.perf_counter()
        lf.download_log_file_async(e, str(path), cb)
        if not done.wait(300):
            raise RuntimeError(f"MAVSDK: log {e.id} not downloaded in 300 s")
        dt = time.perf_counter() - t0
        if result[0] != LogFilesResult.SUCCESS:
            raise RuntimeError(f"MAVSDK: log {e.id}: {result[0]}")
        res.append((e.id, path.stat().st_size, dt))
    return res


def gcs_download(instance: int, log_id: int, out: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "gcs_tools.cli", "log", "download", str(log_id),
                    "--instance", str(instance), "--out", str(out)], check=True, capture_output=True)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--instance", type=int, default=23)
    ap.add_argument("--profiles", default="1,17")
    a = ap.parse_args()
    profiles = [int(x) for x in a.profiles.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        flights = {pr: fly(a.instance, pr, root) for pr in profiles}
        serve = root / "serve"
        serve.mkdir()
        for i, pr in enumerate(profiles):  # ids in this order: oldest first (modification time)
            ulg = flights[pr][0]
            dst = serve / ulg.name.replace(".ulg", f"_p{pr}.ulg")
            dst.write_bytes(ulg.read_bytes())
            os.utime(dst, (1e9 + i, 1e9 + i))
        for pr, (ulg, armed) in flights.items():
            size = ulg.stat().st_size
            print(f"SDLOG_PROFILE {pr:3d}: {size:10d} B over {armed:5.1f} s armed = "
                  f"{size * 60.0 / armed / 1e6:5.2f} MB per minute of flight")
        state = root / "state_serve"
        state.mkdir()
        p = _sitl(a.instance, serve, state, "1", None, root / "serve.txt")
        try:
            time.sleep(3.0)
            for log_id, size, dt in mavsdk_download(a.instance, root):
                want = sorted(serve.glob("*.ulg"))[log_id - 1].read_bytes()
                same = (root / f"mavsdk_{log_id}.ulg").read_bytes() == want
                print(f"MAVSDK log_files: log {log_id} {size:10d} B in {dt:6.2f} s = "
                      f"{size / dt / 1e6:5.2f} MB/s, byte-exact {same}")
            for log_id in range(1, len(profiles) + 1):
                out = root / f"gcs_{log_id}.ulg"
                dt = gcs_download(a.instance, log_id, out)
                want = sorted(serve.glob("*.ulg"))[log_id - 1].read_bytes()
                print(f"coax-gcs log download: log {log_id} {out.stat().st_size:10d} B in {dt:6.2f} s = "
                      f"{out.stat().st_size / dt / 1e6:5.2f} MB/s (process start included), "
                      f"byte-exact {out.read_bytes() == want}")
        finally:
            p.terminate()
            p.wait(timeout=20)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
