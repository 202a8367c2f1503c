"""Benchmark: the compiled build against the pure-Python source, in the same run.

Runs `bench/sim_step.py` (physics step) and `bench/control_tick.py` (control tick) once on the
installed build and once on the source tree as plain Python (PYTHONPATH=<repo> shadows the
installed modules), alternately, `--rounds` times, and prints for each case the median µs of
both and the ratio pure / compiled. Alternating makes a loaded machine slow both alike.
`coax-sitl --version` names the installed build (on an editable install both are pure: ratio 1).

Run: `python bench/build_compare.py [--rounds 5]` from any directory.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIM = re.compile(r"^\s+(.+?)\s+([\d.]+) µs/step")
CTL = re.compile(r"^(\w+)\s+([\d.]+)\s+[\d.]+\s+[\d.]+$")
BENCHES = (("physics step", "sim_step.py", ["--runs", "3", "--steps", "2000"], SIM),
           ("control tick", "control_tick.py", ["--runs", "3", "--seconds", "2"], CTL))


def build_env(source: bool) -> dict[str, str]:
    """The environment of a child run: the installed build, or (`source`) the tree as pure
    Python shadowing it. Run it from a scratch directory, not the tree."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if source:
        env["PYTHONPATH"] = str(ROOT)
    return env


def _run(script: str, args: list[str], pattern: re.Pattern[str], source: bool) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as cwd:  # not the tree: the installed build is imported
        out = subprocess.run([sys.executable, str(ROOT / "bench" / script), *args], cwd=cwd,
                             env=build_env(source), capture_output=True, text=True,
                             check=True).stdout
    return {m.group(1): float(m.group(2)) for line in out.splitlines() if (m := pattern.match(line))}


def installed_build() -> str:
    with tempfile.TemporaryDirectory() as cwd:
        return subprocess.run([sys.executable, "-m", "sitl_tools.sitl", "--version"], cwd=cwd,
                              capture_output=True, text=True).stdout.strip()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    print(f"installed: {installed_build()}")
    for title, script, args, pattern in BENCHES:
        runs: dict[bool, list[dict[str, float]]] = {False: [], True: []}
        for _ in range(a.rounds):
            for source in (False, True):
                runs[source].append(_run(script, args, pattern, source))
        print(f"\n{title} (median of {a.rounds} rounds, µs)   installed      pure   pure/installed")
        for case in runs[False][0]:
            inst = statistics.median(r[case] for r in runs[False])
            pure = statistics.median(r[case] for r in runs[True])
            print(f"  {case:38s} {inst:9.2f} {pure:9.2f}   {pure / inst:6.2f}×")
    return 0


if __name__ == "__main__":
    sys.exit(main())
