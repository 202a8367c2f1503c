"""Benchmark: `pip install SRC` in a fresh virtual environment: wall time, CPU time, load average.

    python bench/install_time.py SRC [SRC ...] [--venv-dir /tmp]

Each SRC (a tree, e.g. `git archive REV | tar -x -C /tmp/rev`) is copied first without its
`build/`, `*.egg-info` and `.mypy_cache` (pip builds in the tree: an earlier build's objects
would be reused) and gets its own fresh venv (`pip` upgraded and `setuptools>=77` first, not
timed), then `pip install COPY` is timed, one after the other (back to back, so the shared
machine's load is alike). The CPU time (pip and every compiler it starts) is
the figure a loaded machine does not change much; the wall time is what a user waits.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import time
import venv
from pathlib import Path


def children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def time_install(src: str, env_dir: Path) -> dict[str, float]:
    shutil.rmtree(env_dir, ignore_errors=True)
    venv.create(env_dir, with_pip=True)
    pip = str(env_dir / "bin" / "pip")
    subprocess.run([pip, "install", "-q", "-U", "pip", "setuptools>=77"], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    copy = Path(f"{env_dir}.src")
    shutil.rmtree(copy, ignore_errors=True)
    shutil.copytree(src, copy, ignore=shutil.ignore_patterns("build", "*.egg-info", ".mypy_cache"))
    load0 = os.getloadavg()[0]
    c0, t0 = children_cpu(), time.perf_counter()
    with open(f"{env_dir}.log", "w", encoding="utf-8") as log:
        subprocess.run([pip, "install", str(copy)], check=True, stdout=log,
                       stderr=subprocess.STDOUT, cwd=env_dir.parent)
    return {"wall_s": time.perf_counter() - t0, "cpu_s": children_cpu() - c0,
            "load_start": load0, "load_end": os.getloadavg()[0]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src", nargs="+", help="source trees to install, in this order")
    ap.add_argument("--venv-dir", default="/tmp", help="where the fresh venvs go (default /tmp)")
    a = ap.parse_args()
    for k, src in enumerate(a.src):
        env_dir = Path(a.venv_dir) / f"install_time_{k}"
        r = time_install(os.path.abspath(src), env_dir)
        print(f"{src}: wall {r['wall_s']:.1f} s, CPU {r['cpu_s']:.1f} s "
              f"({r['cpu_s'] / r['wall_s']:.2f} cores), load {r['load_start']:.1f} -> "
              f"{r['load_end']:.1f}; venv {env_dir} (log {env_dir}.log)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
