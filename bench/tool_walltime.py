"""Benchmark: wall time of the batch tools a user waits for, compiled build against pure Python.

`coax-sitl reproduce` (every scenario × controller, the report and figures) and
`coax-sitl sweep paper_b --runs N --workers K`, each run once on the installed build and once on
the source tree as plain Python (PYTHONPATH=<repo> shadows the installed modules), alternately,
`--rounds` times; prints the median wall seconds of both and the ratio installed / pure (the
issue's target for the compiled build: ≤ 0.5). Alternating makes a loaded machine slow both alike.
`coax-sitl --version` names the installed build (on an editable install both are pure: ratio 1).

    python bench/tool_walltime.py                       # full reproduce, sweep 64 runs, 1 round
    python bench/tool_walltime.py --quick --runs 8      # reproduce --quick, sweep 8 runs
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time

from build_compare import build_env, installed_build  # bench/ is the script's directory


def _timed(args: list[str], source: bool) -> float:
    """Wall seconds of `python -m sitl_tools.sitl ARGS` from a scratch directory."""
    with tempfile.TemporaryDirectory() as cwd:  # not the tree: the installed build is imported
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "sitl_tools.sitl", *args], cwd=cwd,
                       env=build_env(source), check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="reproduce --quick (2 flights)")
    ap.add_argument("--runs", type=int, default=64, help="sweep runs (default 64)")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    w = ["--workers", str(a.workers)]
    cases = {
        f"reproduce{' --quick' if a.quick else ''} --workers {a.workers}":
            ["reproduce", "--out", "rep", *(["--quick"] if a.quick else []), *w],
        f"sweep paper_b --runs {a.runs} --workers {a.workers}":
            ["sweep", "paper_b", "--runs", str(a.runs), *w, "--out", "sweep.json"],
    }
    print(f"installed: {installed_build()}")
    print(f"{'case':44s} installed s   pure s   installed/pure (median of {a.rounds})")
    for title, args in cases.items():
        runs: dict[bool, list[float]] = {False: [], True: []}
        for _ in range(a.rounds):
            for source in (False, True):
                runs[source].append(_timed(args, source))
        inst, pure = statistics.median(runs[False]), statistics.median(runs[True])
        print(f"{title:44s} {inst:10.1f} {pure:8.1f}   {inst / pure:6.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
