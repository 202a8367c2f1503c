"""Benchmark: two or more installed builds side by side, e.g. before and after a build change.

    python bench/venv_compare.py VENV_A/bin/python VENV_B/bin/python [--runs 31] [--rounds 6]

Each PYTHON may be `PYTHON:TREE` (TREE first on its path: an in-place build). The simulator step
(`bench/sim_step.py`'s workers, CPU clock per step, the cases alternated run by run between the
builds) and the control tick (`bench/control_tick.py`, alternated round by round; median of the
rounds' per-tick medians). Runs from a temporary directory, so each interpreter imports its
installed build, not this checkout. Prints each build's figure and its ratio to the first.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
CASES = ("hover, ideal sensors", "paper case c", "full: case c + IMU + wind + gust",
         "hover, ground on, 100 m up", "at rest on the ground, disarmed",
         "at rest on the ground, armed idle", "sliding on the ground (2 N push)")
TICK = re.compile(r"^(\w+)\s+([\d.]+)\s+([\d.]+)\s+[\d.]+$", re.M)


def _env(spec: str) -> tuple[str, dict[str, str]]:
    py, _, tree = spec.partition(":")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if tree:
        env["PYTHONPATH"] = tree
    return py, env


def sim_steps(specs: list[str], runs: int, cwd: str) -> dict[str, dict[str, float]]:
    procs = {}
    for s in specs:
        py, env = _env(s)
        procs[s] = subprocess.Popen([py, os.path.join(HERE, "sim_step.py"), "--worker"], cwd=cwd,
                                    env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    t: dict[str, dict[str, list[float]]] = {s: {c: [] for c in CASES} for s in specs}
    for k in range(runs):
        for c in CASES:
            for s in (specs if k % 2 == 0 else specs[::-1]):
                p = procs[s]
                p.stdin.write(json.dumps([c, 3000]) + "\n")  # type: ignore[union-attr]
                p.stdin.flush()  # type: ignore[union-attr]
                t[s][c].append(float(p.stdout.readline()))  # type: ignore[union-attr]
    for p in procs.values():
        p.stdin.close()  # type: ignore[union-attr]
        p.wait()
    return {s: {c: statistics.median(v) for c, v in t[s].items()} for s in specs}


def control_ticks(specs: list[str], rounds: int, cwd: str) -> dict[str, dict[str, float]]:
    res: dict[str, dict[str, list[float]]] = {s: {} for s in specs}
    for k in range(rounds):
        for s in (specs if k % 2 == 0 else specs[::-1]):
            py, env = _env(s)
            out = subprocess.run([py, os.path.join(HERE, "control_tick.py"), "--runs", "3",
                                  "--seconds", "5"], cwd=cwd, env=env, capture_output=True,
                                 text=True, check=True).stdout
            for m in TICK.finditer(out):
                res[s].setdefault(m.group(1), []).append(float(m.group(2)))
    return {s: {c: statistics.median(v) for c, v in res[s].items()} for s in specs}


def _table(title: str, got: dict[str, dict[str, float]], specs: list[str]) -> None:
    print(title)
    for key in got[specs[0]]:
        base = got[specs[0]][key]
        cells = "".join(f"{got[s][key]:9.3f} ({got[s][key] / base:5.3f})" for s in specs)
        print(f"  {key:38s}{cells}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("python", nargs="+", help="PYTHON or PYTHON:TREE, the first the reference")
    ap.add_argument("--runs", type=int, default=31, help="simulator-step runs per case")
    ap.add_argument("--rounds", type=int, default=6, help="control-tick rounds")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as cwd:
        steps = sim_steps(a.python, a.runs, cwd)
        _table(f"simulator step, CPU µs per step (median of {a.runs} alternated runs x 3000 "
               f"steps; ratio to the first); load {os.getloadavg()[0]:.1f}", steps, a.python)
        ticks = control_ticks(a.python, a.rounds, cwd)
        _table(f"control tick, µs (median of {a.rounds} alternated rounds); load "
               f"{os.getloadavg()[0]:.1f}", ticks, a.python)
    for k, s in enumerate(a.python):
        print(f"  [{k}] {s}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
