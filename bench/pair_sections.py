"""Where one vehicle pair's CPU goes at real time: µs of CPU per exchange in each section of
each process's loop (`bench/pair_sections_hook/sitecustomize.py` times them in the children).

Starts `coax-sitl --instance K` with the hook folder on PYTHONPATH, takes off to 2 m, hovers,
then (SIGUSR1 to both children) measures a `--window` s window: each section's CPU time
(time.thread_time, the main thread), the process's whole CPU time (/proc: every thread) and the
simulated time. Sections are timed with a clock call around each, ≈ 0.3 µs apiece (pure Python).

    python bench/pair_sections.py --window 20
    python bench/pair_sections.py --window 20 --tree /tmp/ref     # another source tree
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pair_cpu import HERE, Clock, children, cpu_seconds  # noqa: E402

from simlink.ports import endpoints  # noqa: E402

HOOK = os.path.join(os.path.dirname(os.path.abspath(__file__)), "pair_sections_hook")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--tree", default=HERE, help="the source tree to run (default this one)")
    p.add_argument("--python", default=sys.executable)
    p.add_argument("--window", type=float, default=20.0)
    p.add_argument("--speed", type=float, default=1.0)
    p.add_argument("--instance", type=int, default=37)
    p.add_argument("--cprofile", action="store_true",
                   help="also cProfile gcs.service (CPU clock) and print its top functions")
    p.add_argument("--rt-priority", type=int, default=0,
                   help="coax-sitl --rt-priority (root): as bench/pair_cpu.py's, for a loaded machine")
    p.add_argument("--gcs-parts", action="store_true",
                   help="also time the parts of gcs.service (listed indented, inside its total)")
    a = p.parse_args()
    work = tempfile.mkdtemp(prefix="pair-sections-")
    env = dict(os.environ, PAIR_SECTIONS_OUT=work, PAIR_SECTIONS_CPROFILE="1" if a.cprofile else "",
               PAIR_SECTIONS_GCS="1" if a.gcs_parts else "",
               PYTHONPATH=os.pathsep.join([HOOK, os.path.abspath(a.tree)]))
    ep = endpoints(a.instance)
    clock = Clock(ep.api_remote, ep.sysid)
    sitl = subprocess.Popen([a.python, "-m", "sitl_tools.sitl", "--instance", str(a.instance),
                             "--speed", str(a.speed), "--rt-priority", str(a.rt_priority),
                             "--log-dir", os.path.join(work, "logs"),
                             "--state-dir", os.path.join(work, "state")], cwd=work, env=env,
                            stdout=subprocess.DEVNULL, stderr=open(os.path.join(work, "sitl.log"), "wb"))
    try:
        end = time.monotonic() + 60
        while clock.boot_ms < 0 and time.monotonic() < end:
            clock.pump(0.5)
        rc = subprocess.run([a.python, "-m", "gcs_tools.cli", "--instance", str(a.instance),
                             "takeoff", "2", "--wait"], cwd=work, env=env, timeout=120,
                            capture_output=True, text=True)
        if rc.returncode != 0:
            raise RuntimeError(f"takeoff rc {rc.returncode}: {rc.stdout.strip()}")
        clock.pump(3.0)
        kids = children(sitl.pid)
        for pid in kids.values():
            os.kill(pid, signal.SIGUSR1)
        c0 = {r: cpu_seconds(pid) for r, pid in kids.items()}
        t0 = clock.now()
        clock.pump(a.window)
        c1 = {r: cpu_seconds(pid) for r, pid in kids.items()}
        t1 = clock.now()
        sitl.send_signal(signal.SIGINT)
        sitl.wait(60)
        sim_s = t1 - t0
        n = sim_s * 500.0  # exchanges in the window (500 Hz)
        print(f"{a.tree}, --speed {a.speed:g}, hover at 2 m, {a.window:g} s window "
              f"(load {os.getloadavg()[0]:.1f}):")
        for role in ("autopilot", "sim"):
            path = os.path.join(work, f"{role}.json")
            if not os.path.exists(path):
                print(f"  {role}: no sections written")
                continue
            with open(path) as fh:
                d = json.load(fh)
            proc = (c1[role] - c0[role]) / sim_s
            main_cpu = d["cpu_total"] / d["sim_s"] if d["sim_s"] > 0 else float("nan")
            print(f"  {role}: {proc:.4f} CPU s per sim s (whole process, /proc), main thread "
                  f"{main_cpu:.4f}; µs per exchange:")
            covered = 0.0
            for name, v in sorted(d["sections"].items(), key=lambda kv: (kv[0].startswith(" "), -kv[1])):
                covered += 0.0 if name.startswith(" ") else v
                print(f"    {1e6 * v / (d['sim_s'] * 500.0):8.1f}  {name}")
            rest = d["cpu_total"] - covered
            print(f"    {1e6 * rest / (d['sim_s'] * 500.0):8.1f}  (the rest of the main thread's loop)")
            print(f"    {1e6 * (proc * sim_s - d['cpu_total'] * sim_s / d['sim_s']) / n:8.1f}  "
                  "(other threads)")
        prof = os.path.join(work, "gcs.prof")
        if os.path.exists(prof):
            import pstats

            print("  gcs.service under cProfile (CPU clock; its own overhead included):")
            st = pstats.Stats(prof, stream=sys.stdout)
            st.sort_stats("tottime").print_stats(25)
            st.sort_stats("cumulative").print_stats(40)
        return 0
    finally:
        if sitl.poll() is None:
            sitl.kill()
        clock.close()
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
