"""Log size by logging profile and the MAVLink log download rate, measured in one run.

Why one run: docs/logs.md gives the bytes per minute of flight by `SDLOG_PROFILE` and the rate a
ground station downloads them at; both come from the same flights here. For each profile a
`coax-sitl` flies the same 58 s flight as fast as the machine goes (`--speed 0`, the profile
stored in its parameter file), then one `coax-sitl` at real time serves the logs, and
MAVSDK's `log_files` (the native `mavsdk` package) and `coax-gcs log download` fetch each one
over loopback; each copy is compared byte for byte.

    python bench/log_download.py [--instance 23] [--profiles 1,17]

`--serve FILE` (repeatable; `random:BYTES` for random bytes) skips the flights and serves those
files; `--repeat N` downloads each N times with MAVSDK (the median is printed); `--no-gcs` skips
`coax-gcs`; `--ideal` then downloads the first file from `bench/log_serve_ideal.py` (a process
that only answers) while the SITL idles: the ceiling MAVSDK and the machine allow at that
moment. While MAVSDK downloads, a pymavlink listener on the GCS link reads the autopilot's own
tick statistics (NAMED_VALUE_FLOAT `TICK_LATMX`, `TICK_MISS`, `TICK_N`) and /proc the CPU of the
SITL's processes, so the control loop's lateness and ticks per second during a download are
measured in the same run; the autopilot's serve times (its log, at each file's end) are printed
at the end. docs/logs.md, "Sizes", was made with `--repeat 3 --ideal`.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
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


def mavsdk_download(port: int, sysid: int, out_dir: Path, repeat: int = 1,
                    on_start: Callable[[], object] | None = None,
                    ) -> Iterator[tuple[int, int, float, float, float]]:
    """(id, bytes, seconds, wall start, wall end) of each download by MAVSDK's log_files, as
    each one ends: every log, `repeat` times each."""
    import mavsdk
    from mavsdk.plugins.log_files import LogFiles, LogFilesResult

    sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
    sdk.add_any_connection(f"udpin://0.0.0.0:{port}")
    s, end = None, time.monotonic() + 20.0
    while s is None and time.monotonic() < end:  # ours by system id: other SITLs may send here
        s = next((x for x in sdk.get_systems() if x.get_system_id() == sysid), None)
        time.sleep(0.2)
    if s is None:
        raise RuntimeError(f"MAVSDK found no vehicle {sysid}")
    lf = LogFiles(s)
    res: list[tuple[int, int, float, float, float]] = []
    for e in lf.get_entries():
        for _k in range(repeat):
            done = threading.Event()
            result: list[LogFilesResult] = []

            def cb(r, progress, _ud, done=done, result=result):
                if r != LogFilesResult.NEXT:
                    result.append(r)
                    done.set()

            path = out_dir / f"mavsdk_{sysid}_{e.id}.ulg"
            path.unlink(missing_ok=True)
            if on_start is not None:
                on_start()
            w0 = time.monotonic()
            t0 = time.perf_counter()
            lf.download_log_file_async(e, str(path), cb)
            if not done.wait(300):
                raise RuntimeError(f"MAVSDK: log {e.id} not downloaded in 300 s")
            dt = time.perf_counter() - t0
            if result[0] != LogFilesResult.SUCCESS:
                raise RuntimeError(f"MAVSDK: log {e.id}: {result[0]}")
            res.append((e.id, path.stat().st_size, dt, w0, time.monotonic()))
            yield res[-1]
            time.sleep(1.0)  # the tick statistics of the next download start after this one's


class TickWatch:
    """The autopilot's tick lateness while it serves a download: its TICK_LATMX (max lateness
    over each report window, ms) and TICK_MISS (missed ticks since start) on the GCS link."""

    def __init__(self, instance: int) -> None:
        from pymavlink import mavutil

        ep = endpoints(instance)
        self._m = mavutil.mavlink_connection(f"udpout:127.0.0.1:{ep.gcs_local}", source_system=250)
        self.samples: list[tuple[float, float, float, float]] = []  # (wall, latmx ms, missed, ticks)
        self._miss = math.nan
        self._ticks = math.nan
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        last_hb = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now - last_hb > 0.5:
                self._m.mav.heartbeat_send(6, 8, 0, 0, 0)
                last_hb = now
            m = self._m.recv_match(type="NAMED_VALUE_FLOAT", blocking=True, timeout=0.2)
            if m is None:
                continue
            name = m.name if isinstance(m.name, str) else m.name.decode()
            if name.startswith("TICK_MISS"):
                self._miss = m.value
            elif name.startswith("TICK_N"):
                self._ticks = m.value
            elif name.startswith("TICK_LATMX"):
                self.samples.append((time.monotonic(), m.value, self._miss, self._ticks))

    def between(self, t0: float, t1: float) -> str:
        """The loop within [t0, t1]: max lateness, the median of the report windows' max,
        ticks missed, ticks per wall second."""
        got = [s for s in self.samples if t0 <= s[0] <= t1 and s[3] == s[3]]
        if len(got) < 2:
            return "no tick statistics"
        lat = [s[1] for s in got]
        rate = (got[-1][3] - got[0][3]) / (got[-1][0] - got[0][0])
        return (f"tick lateness max {max(lat):.2f} ms (median of the report windows' max "
                f"{statistics.median(lat):.2f} ms), {int(got[-1][2] - got[0][2])} ticks missed, "
                f"{rate:.0f} ticks per second")

    def close(self) -> None:
        self._stop.set()
        self._t.join(2.0)
        self._m.close()


class ProcCpu:
    """CPU time of a SITL's processes (its children: the simulator and the autopilot), from
    /proc: what a download costs each, next to the tick statistics."""

    def __init__(self, sitl_pid: int) -> None:
        self.pid = sitl_pid
        self._tick = os.sysconf("SC_CLK_TCK")
        self.at_start: dict[str, float] = {}

    def _children(self) -> dict[str, int]:
        try:
            kids = Path(f"/proc/{self.pid}/task/{self.pid}/children").read_text().split()
        except OSError:
            return {}
        out = {}
        for k in kids:
            try:
                cmd = Path(f"/proc/{k}/cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            out["autopilot" if "autopilot.app" in cmd else "simulator" if "vehicle_sim" in cmd else k] = int(k)
        return out

    def sample(self) -> dict[str, float]:
        """CPU seconds so far, per process name, and the wall time ("wall")."""
        out = {"wall": time.monotonic()}
        for name, pid in self._children().items():
            try:
                f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            out[name] = (int(f[11]) + int(f[12])) / self._tick  # utime + stime
        return out

    @staticmethod
    def share(a: dict[str, float], b: dict[str, float]) -> str:
        """CPU of each process between two samples, in % of a core."""
        dt = b["wall"] - a["wall"]
        return ", ".join(f"{k} {100 * (b[k] - a[k]) / dt:.0f} % of a core"
                         for k in sorted(b) if k in a and k != "wall")

    def start(self) -> None:
        self.at_start = self.sample()


IDEAL_PORT = 24999  # where bench/log_serve_ideal.py sends (MAVSDK listens)
IDEAL_SYSID = 77


def ideal_download(file: Path, root: Path, repeat: int, watch: TickWatch, cpu: ProcCpu) -> None:
    """MAVSDK's log_files from the reference server (bench/log_serve_ideal.py), `repeat` times,
    while the SITL idles: the rate a server that answers at once gets on this machine now."""
    srv = subprocess.Popen([sys.executable, str(Path(__file__).with_name("log_serve_ideal.py")),
                            str(file), str(IDEAL_PORT), str(IDEAL_SYSID)])
    try:
        rates = []
        for _id, size, dt, w0, w1 in mavsdk_download(IDEAL_PORT, IDEAL_SYSID, root, repeat, cpu.start):
            c1 = cpu.sample()
            same = (root / f"mavsdk_{IDEAL_SYSID}_1.ulg").read_bytes() == file.read_bytes()
            rates.append(size / dt / 1e6)
            print(f"MAVSDK log_files from the reference server: {size:10d} B in {dt:6.2f} s = "
                  f"{size / dt / 1e6:5.2f} MB/s, byte-exact {same}; the SITL meanwhile: "
                  f"{watch.between(w0, w1)}; {cpu.share(cpu.at_start, c1)}", flush=True)
        print(f"MAVSDK log_files from the reference server: median of {len(rates)}: "
              f"{statistics.median(rates):5.2f} MB/s", flush=True)
    finally:
        srv.terminate()
        srv.wait(timeout=10)


def gcs_download(instance: int, log_id: int, out: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "gcs_tools.cli", "log", "download", str(log_id),
                    "--instance", str(instance), "--out", str(out)], check=True, capture_output=True)
    return time.perf_counter() - t0


def _served(a: argparse.Namespace, root: Path, serve: Path) -> list[Path]:
    """The files the SITL serves, ids in this order (oldest first: modification time)."""
    out = []
    if a.serve:
        for i, src in enumerate(a.serve):
            dst = serve / f"served_{i + 1}.ulg"
            if src.startswith("random:"):
                dst.write_bytes(os.urandom(int(src.split(":", 1)[1])))
            else:
                dst.write_bytes(Path(src).read_bytes())
            out.append(dst)
    else:
        profiles = [int(x) for x in a.profiles.split(",")]
        flights = {pr: fly(a.instance, pr, root) for pr in profiles}
        for pr, (ulg, armed) in flights.items():
            size = ulg.stat().st_size
            print(f"SDLOG_PROFILE {pr:3d}: {size:10d} B over {armed:5.1f} s armed = "
                  f"{size * 60.0 / armed / 1e6:5.2f} MB per minute of flight", flush=True)
            dst = serve / ulg.name.replace(".ulg", f"_p{pr}.ulg")
            dst.write_bytes(ulg.read_bytes())
            out.append(dst)
    for i, dst in enumerate(out):
        os.utime(dst, (1e9 + i, 1e9 + i))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--instance", type=int, default=23)
    ap.add_argument("--profiles", default="1,17")
    ap.add_argument("--serve", action="append", help="a file to serve instead of the flights "
                    "(repeatable; random:BYTES for random bytes)")
    ap.add_argument("--repeat", type=int, default=1, help="MAVSDK downloads per log")
    ap.add_argument("--idle", type=float, default=5.0, help="seconds of tick statistics before "
                    "the downloads (the loop's lateness without one)")
    ap.add_argument("--ideal", action="store_true", help="then the first file from "
                    "bench/log_serve_ideal.py (MAVSDK's ceiling), the SITL idling meanwhile")
    ap.add_argument("--no-gcs", action="store_true", help="skip coax-gcs log download")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        serve = root / "serve"
        serve.mkdir()
        files = _served(a, root, serve)
        state = root / "state_serve"
        state.mkdir()
        serve_log = root / "serve.txt"
        p = _sitl(a.instance, serve, state, "1", None, serve_log)
        watch = None
        try:
            time.sleep(3.0)
            watch = TickWatch(a.instance)
            cpu = ProcCpu(p.pid)
            time.sleep(1.0)
            w0, c0 = time.monotonic(), cpu.sample()
            time.sleep(a.idle)
            print(f"no download, {a.idle:.0f} s: {watch.between(w0, time.monotonic())}; "
                  f"{cpu.share(c0, cpu.sample())}", flush=True)
            rates: dict[int, list[float]] = {}
            ep = endpoints(a.instance)
            for log_id, size, dt, w0, w1 in mavsdk_download(ep.api_remote, ep.sysid, root, a.repeat,
                                                            cpu.start):
                c1 = cpu.sample()
                same = (root / f"mavsdk_{ep.sysid}_{log_id}.ulg").read_bytes() == files[log_id - 1].read_bytes()
                rates.setdefault(log_id, []).append(size / dt / 1e6)
                print(f"MAVSDK log_files: log {log_id} {size:10d} B in {dt:6.2f} s = "
                      f"{size / dt / 1e6:5.2f} MB/s, byte-exact {same}; {watch.between(w0, w1)}; "
                      f"{cpu.share(cpu.at_start, c1)}", flush=True)
            for log_id, r in rates.items():
                print(f"MAVSDK log_files: log {log_id} median of {len(r)}: "
                      f"{statistics.median(r):5.2f} MB/s", flush=True)
            if a.ideal:
                ideal_download(files[0], root, a.repeat, watch, cpu)
            for log_id in ([] if a.no_gcs else range(1, len(files) + 1)):
                out = root / f"gcs_{log_id}.ulg"
                dt = gcs_download(a.instance, log_id, out)
                want = files[log_id - 1].read_bytes()
                print(f"coax-gcs log download: log {log_id} {out.stat().st_size:10d} B in {dt:6.2f} s = "
                      f"{out.stat().st_size / dt / 1e6:5.2f} MB/s (process start included), "
                      f"byte-exact {out.read_bytes() == want}", flush=True)
        finally:
            if watch is not None:
                watch.close()
            p.terminate()
            p.wait(timeout=20)
        for line in serve_log.read_text(errors="replace").splitlines():  # the autopilot's own view
            if "sent to its end" in line:
                print("autopilot:", line.split("INFO", 1)[-1].strip(" :"), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
