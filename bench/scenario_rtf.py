"""Benchmark: the `realtime_factor` a user sees from `coax-sitl run SCENARIO --json`, in one
process and with `--processes`, on each given interpreter (a venv with a build installed),
alternately, so every build sees the same machine load; prints the median per build and the
ratio of each to the first.

Why beside bench/sitl_rtf.py: that bench flies a bare hover loop; `coax-sitl run` also records
every tick's row with the plant's truth, and with `--processes` hands the pilot's rows over to the
runner (docs/benchmarks.md, "The scenario path"). This is the figure the issue asks for.

    python bench/scenario_rtf.py --python /tmp/new/bin/python --python /tmp/old/bin/python
    python bench/scenario_rtf.py --runs 3 --scenario paper_b_ekf --one-process-only

Each run is a fresh `python -m sitl_tools.sitl run …` from a scratch directory (so the installed
build is imported, not a source tree); `coax-sitl --version` of each interpreter names its build.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile


def realtime_factor(python: str, scenario: str, processes: bool) -> float:
    args = [python, "-m", "sitl_tools.sitl", "run", scenario, "--json"]
    if processes:
        args.append("--processes")
    with tempfile.TemporaryDirectory() as cwd:
        out = subprocess.run(args, cwd=cwd, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed:\n{out.stderr[-2000:]}")
    return float(json.loads(out.stdout.strip().splitlines()[-1])["realtime_factor"])


def build_name(python: str) -> str:
    out = subprocess.run([python, "-m", "sitl_tools.sitl", "--version"], cwd=tempfile.gettempdir(),
                         capture_output=True, text=True, check=True)
    line = out.stdout.strip()  # "coaxpilot X, compiled build: 32 hot modules …" / "…, pure-Python build (…"
    return line.split(", ", 1)[-1].split(":")[0].split(" (")[0]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--python", action="append", default=[],
                    help="an interpreter with coaxpilot installed (repeatable; default: this one)")
    ap.add_argument("--scenario", default="paper_b")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--one-process-only", action="store_true", help="skip --processes")
    a = ap.parse_args()
    pythons = a.python or [sys.executable]
    modes = (False,) if a.one_process_only else (False, True)
    got: dict[tuple[str, bool], list[float]] = {(p, m): [] for p in pythons for m in modes}
    for p in pythons:
        print(f"{p}: {build_name(p)}", flush=True)
    for k in range(a.runs):
        for m in modes:
            for p in pythons:
                got[(p, m)].append(realtime_factor(p, a.scenario, m))
        print(f"run {k + 1}: " + "  ".join(
            f"{'--processes' if m else 'one process'} {p}: {got[(p, m)][-1]:.2f}×"
            for m in modes for p in pythons), flush=True)
    for m in modes:
        first = statistics.median(got[(pythons[0], m)])
        for p in pythons:
            v = got[(p, m)]
            med = statistics.median(v)
            print(f"{a.scenario} {'--processes' if m else 'one process'}: {p}: median {med:.2f}× "
                  f"(runs {min(v):.2f}–{max(v):.2f}); ratio to the first: {med / first:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
