"""Benchmark: CPU instructions per exchange of bench (a)'s one-process loop, which do not depend
on the machine's load (the same figure on every run; a shared machine's wall clock does).

Flies `bench/sitl_rtf.py`'s hover (its scenario and script, `run_inprocess`) for 1 and for 2
simulated seconds under valgrind's callgrind and prints the difference per exchange (the set-up
cancels), for the installed build, the source tree as pure Python (PYTHONPATH=<repo>) and each
`--python` interpreter (another venv's installed build, e.g. a reference commit's).

Run: `python bench/loop_instructions.py [--python OTHER_VENV/bin/python]` from outside the tree.
"""

from __future__ import annotations

import argparse
import glob
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _fly(duration: float) -> None:
    """Under callgrind (`--dump-before=os_getppid`): a warm-up flight, then the counted one."""
    sys.path.insert(0, str(ROOT / "bench"))
    import sitl_rtf

    from sitl_tools.inprocess import run_inprocess

    with tempfile.TemporaryDirectory() as d:
        scen = os.path.join(d, "scenario.yaml")
        with open(scen, "w") as fh:
            fh.write(sitl_rtf.SCENARIO)
        run_inprocess(0.2, sitl_rtf.SCRIPT, scen, keep_rows=False)
        os.getppid()
        res = run_inprocess(duration, sitl_rtf.SCRIPT, scen, keep_rows=False)
        os.getppid()
    print(res.exchanges)


def _count(python: str, source: bool, duration: float) -> tuple[int, int]:
    """(instructions of a flight of `duration` s, its exchanges)."""
    sys.path.insert(0, str(ROOT / "bench"))
    from build_compare import build_env

    with tempfile.TemporaryDirectory() as cwd:
        out = subprocess.run(
            ["valgrind", "--tool=callgrind", "--dump-before=os_getppid",
             f"--callgrind-out-file={cwd}/cg.out", python, str(ROOT / "bench" / "loop_instructions.py"),
             "--fly", repr(duration)],
            cwd=cwd, env={**build_env(source), "PYTHONHASHSEED": "0"}, capture_output=True,
            text=True, check=True).stdout
        with open(f"{cwd}/cg.out.2") as fh:  # .1: start-up and warm-up; .2: the flight
            ir = next(int(line.split()[1]) for line in fh if line.startswith(("summary:", "totals:")))
        assert len(glob.glob(f"{cwd}/cg.out.*")) >= 2
    return ir, int(out.split()[-1])


def per_exchange(python: str, source: bool) -> float:
    a, na = _count(python, source, 1.0)
    b, nb = _count(python, source, 2.0)
    return (b - a) / (nb - na)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--python", action="append", default=[],
                    help="another interpreter (venv) whose installed build to count as well")
    ap.add_argument("--fly", type=float, default=0.0, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.fly:
        _fly(a.fly)
        return 0
    rows = [("installed", sys.executable, False), ("pure (the source tree)", sys.executable, True)]
    rows += [(py, py, False) for py in a.python]
    first = None
    for name, py, source in rows:
        ir = per_exchange(py, source)
        first = first or ir
        print(f"  {name:40s} {ir:10.0f} instructions per exchange ({ir / first:.2f}× installed)",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
