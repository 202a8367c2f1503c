"""CPU cost of one vehicle pair at real time: CPU seconds per simulated second of each process.

Why CPU time and not wall clock: `coax-sitl --count 10` holds real time only while the twenty
processes' CPU fits in the 2 cores, and a process's CPU time (utime + stime, /proc/PID/stat) is
far less sensitive to the machine's other load than any wall-clock figure.

Each run starts `coax-sitl --instance K --speed S` (no ground-station listener needed: the API
link's ATTITUDE (14540 + K) gives the simulated clock), takes off with `coax-gcs takeoff ALT
--wait` (unless `--ground`), waits `--settle` s, then reads both children's CPU time and the
simulated time at the start and the end of a `--window` s window. Variants (`--tree DIR`: that
source tree on PYTHONPATH, pure Python; `--python PY`: that interpreter's installed build) are
alternated in `--rounds` rounds; the medians and each variant's ratio to the first are printed.
`--profile DIR` records both processes with py-spy over the window instead (an extra run per
variant; its CPU figures include py-spy's sampling and are not printed as measurements).

    python bench/pair_cpu.py --rounds 3 --window 20
    python bench/pair_cpu.py --rounds 3 --tree /tmp/ref --tree .     # before / after, same run
    python bench/pair_cpu.py --rounds 1 --profile /tmp/prof           # where the time goes
    python bench/pair_cpu.py --rounds 3 --tree /tmp/ref --tree . --rt-priority 10   # loaded machine
"""

from __future__ import annotations

import argparse
import glob
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass

import pyulog
from pymavlink.dialects.v20 import common as M

from simlink.ports import endpoints

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TICK = os.sysconf("SC_CLK_TCK")


@dataclass
class Variant:
    """One build to measure: its interpreter and, for a source tree, its PYTHONPATH."""

    label: str
    python: str
    tree: str | None = None

    def env(self) -> dict[str, str]:
        env = dict(os.environ)
        if self.tree is not None:
            env["PYTHONPATH"] = self.tree
        return env


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (its threads included) [s]."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def children(pid: int) -> dict[str, int]:
    """The coax-sim and coax-autopilot children of a coax-sitl process, by role."""
    out: dict[str, int] = {}
    with open(f"/proc/{pid}/task/{pid}/children") as fh:
        kids = [int(x) for x in fh.read().split()]
    for k in kids:
        with open(f"/proc/{k}/cmdline", "rb") as fh:
            argv = fh.read().split(b"\0")
        if b"vehicle_sim.server" in argv:
            out["sim"] = k
        elif b"autopilot.app" in argv:
            out["autopilot"] = k
    return out


class Clock:
    """The vehicle's simulated clock, from the API link's ATTITUDE.time_boot_ms."""

    def __init__(self, port: int, sysid: int) -> None:
        self.sysid = sysid  # the bounded port map shares 14540 + N with another instance
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.1)
        self.mav = M.MAVLink(None)
        self.mav.robust_parsing = True
        self.boot_ms = -1

    def pump(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                data = self.sock.recv(65535)
            except TimeoutError:
                continue
            for m in self.mav.parse_buffer(data) or []:
                if m.get_type() == "ATTITUDE" and m.get_srcSystem() == self.sysid:
                    self.boot_ms = m.time_boot_ms

    def now(self) -> float:
        """The latest simulated time [s], read fresh (the datagrams already queued drained)."""
        self.pump(0.05)
        return self.boot_ms / 1000.0

    def close(self) -> None:
        self.sock.close()


def lateness(logs: str, t0: float, t1: float) -> tuple[float, float, int]:
    """(p50, p99 [ms], ticks missed) of the autopilot's tick_timing records within [t0, t1] s."""
    ulgs = sorted(glob.glob(os.path.join(logs, "*.ulg")))
    if not ulgs:
        return float("nan"), float("nan"), -1
    d = pyulog.ULog(ulgs[-1], ["tick_timing"]).get_dataset("tick_timing").data
    keep = [i for i, ts in enumerate(d["timestamp"]) if t0 <= ts * 1e-6 <= t1]
    if not keep:
        return float("nan"), float("nan"), -1
    xs = sorted(float(d["lateness_us"][i]) / 1000.0 for i in keep)
    missed = int(d["ticks_missed"][keep[-1]]) - int(d["ticks_missed"][keep[0]])
    return xs[len(xs) // 2], xs[min(len(xs) - 1, int(0.99 * len(xs)))], missed


def run_once(v: Variant, a: argparse.Namespace, profile: str | None = None) -> dict[str, float]:
    """One flight of variant `v`: {'sim': CPU s per sim s, 'autopilot': ..., 'speed': sim/wall}."""
    work = tempfile.mkdtemp(prefix="pair-cpu-")
    ep = endpoints(a.instance)
    api = ep.api_remote  # PX4's map: 14540 + N, bounded (simlink/ports.py)
    clock = Clock(api, ep.sysid)
    env = v.env()
    sitl = subprocess.Popen([v.python, "-m", "sitl_tools.sitl", "--instance", str(a.instance),
                             "--speed", str(a.speed), "--rt-priority", str(a.rt_priority),
                             "--log-dir", os.path.join(work, "logs"),
                             "--state-dir", os.path.join(work, "state")], cwd=work, env=env,
                            stdout=subprocess.DEVNULL, stderr=open(os.path.join(work, "sitl.log"), "wb"))
    try:
        end = time.monotonic() + 60
        while clock.boot_ms < 0 and time.monotonic() < end:
            clock.pump(0.5)
        if clock.boot_ms < 0:
            raise RuntimeError(f"{v.label}: no ATTITUDE on {api} in 60 s")
        if not a.ground:
            rc = subprocess.run([v.python, "-m", "gcs_tools.cli", "--instance", str(a.instance),
                                 "takeoff", "2", "--wait"], cwd=work, env=env, timeout=120,
                                capture_output=True, text=True)
            if rc.returncode != 0:
                raise RuntimeError(f"{v.label}: takeoff rc {rc.returncode}: {rc.stdout.strip()}")
        clock.pump(a.settle)
        kids = children(sitl.pid)
        prof = []
        if profile is not None:
            os.makedirs(profile, exist_ok=True)
            for role, pid in kids.items():
                out = os.path.join(profile, f"{v.label.replace('/', '_')}-{role}.txt")
                prof.append(subprocess.Popen(
                    ["py-spy", "record", "--pid", str(pid), "--duration", str(int(a.window)),
                     "--rate", "500", "--format", "raw", "--nonblocking", "--output", out],
                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        c0 = {r: cpu_seconds(p) for r, p in kids.items()}
        t0, w0 = clock.now(), time.monotonic()
        clock.pump(a.window)
        c1 = {r: cpu_seconds(p) for r, p in kids.items()}
        t1, w1 = clock.now(), time.monotonic()
        for p in prof:
            p.wait(60)
        sim_s = t1 - t0
        res = {r: (c1[r] - c0[r]) / sim_s for r in kids}
        res["speed"] = sim_s / (w1 - w0)
        sitl.send_signal(signal.SIGINT)
        sitl.wait(30)
        res["p50"], res["p99"], res["missed"] = lateness(os.path.join(work, "logs"), t0, t1)
        return res
    finally:
        if sitl.poll() is None:
            sitl.send_signal(signal.SIGINT)
            try:
                sitl.wait(30)
            except subprocess.TimeoutExpired:
                sitl.kill()
        clock.close()
        shutil.rmtree(work, ignore_errors=True)


def summarize_profile(path: str, top: int = 25) -> str:
    """py-spy's raw (collapsed) stacks → the share of samples under each function (inclusive)
    and as the innermost frame (self), the `top` largest."""
    incl: dict[str, int] = {}
    self_: dict[str, int] = {}
    total = 0
    with open(path) as fh:
        for line in fh:
            stack, _, n = line.rstrip("\n").rpartition(" ")
            if not stack:
                continue
            k = int(n)
            total += k
            frames = [f.split(" (")[0] + " (" + f.split(" (")[1].split(":")[0].rsplit("/", 1)[-1] + ")"
                      if " (" in f else f for f in stack.split(";")]
            for f in set(frames):
                incl[f] = incl.get(f, 0) + k
            self_[frames[-1]] = self_.get(frames[-1], 0) + k
    rows = [f"  {total} samples; inclusive % / self %  function"]
    for f, k in sorted(incl.items(), key=lambda kv: -kv[1])[:top]:
        rows.append(f"  {100.0 * k / total:5.1f} / {100.0 * self_.get(f, 0) / total:5.1f}  {f}")
    return "\n".join(rows)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--tree", action="append", default=[], help="a source tree to run (PYTHONPATH)")
    p.add_argument("--python", action="append", default=[], help="an interpreter's installed build")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--window", type=float, default=20.0, help="wall seconds measured per run")
    p.add_argument("--settle", type=float, default=3.0, help="seconds after the take-off")
    p.add_argument("--speed", type=float, default=1.0)
    p.add_argument("--instance", type=int, default=37, help="ports of their own (default 37)")
    p.add_argument("--ground", action="store_true", help="stay on the ground (no take-off)")
    p.add_argument("--rt-priority", type=int, default=0,
                   help="coax-sitl --rt-priority (root): SCHED_FIFO ahead of the machine's other "
                        "jobs, so that a loaded machine gives the pair a core when it wakes, as a "
                        "quiet one does (its waits then spin as they would there)")
    p.add_argument("--profile", default=None, metavar="DIR", help="py-spy both processes instead")
    a = p.parse_args()
    vs = [Variant(f"tree:{t}", sys.executable, os.path.abspath(t)) for t in a.tree]
    vs += [Variant(f"python:{py}", py) for py in a.python]
    if not vs:
        vs = [Variant(f"tree:{HERE}", sys.executable, HERE)]
    if a.profile is not None:
        for v in vs:
            run_once(v, a, a.profile)
            for role in ("autopilot", "sim"):
                f = os.path.join(a.profile, f"{v.label.replace('/', '_')}-{role}.txt")
                if os.path.exists(f):
                    print(f"{v.label} {role}:\n{summarize_profile(f)}")
        return 0
    got: dict[str, list[dict[str, float]]] = {v.label: [] for v in vs}
    for r in range(a.rounds):
        for v in vs:
            res = run_once(v, a)
            got[v.label].append(res)
            print(f"round {r + 1} {v.label}: autopilot {res['autopilot']:.4f}, sim {res['sim']:.4f} "
                  f"CPU s per sim s, speed {res['speed']:.3f}, lateness p50 {res['p50']:.3f} p99 "
                  f"{res['p99']:.3f} ms, missed {res['missed']} (load {os.getloadavg()[0]:.1f})",
                  flush=True)
    base = None
    print(f"medians of {a.rounds} ({a.window:g} s windows, --speed {a.speed:g}, "
          f"{'ground' if a.ground else 'hover at 2 m'}):")
    for v in vs:
        med = {k: statistics.median(x[k] for x in got[v.label])
               for k in ("autopilot", "sim", "speed", "p99", "missed")}
        pair = med["autopilot"] + med["sim"]
        if base is None:
            base = pair
        print(f"  {v.label}: autopilot {med['autopilot']:.4f} + sim {med['sim']:.4f} = {pair:.4f} "
              f"CPU s per sim s (speed {med['speed']:.3f}, lateness p99 {med['p99']:.3f} ms, missed "
              f"{med['missed']:g}); pair / first {pair / base:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
