"""Where one exchange of the one-process SITL goes, counted in bytecodes: a figure that does not
depend on how busy the machine is.

Why: this machine's speed changes by 1.3× from one day to the next and by ±30 % between runs
(bench/sitl_rtf.py), more than most changes to the hot path. The CPython bytecodes executed per
exchange are the same on every run of the same tree, so two trees can be compared exactly, and
the table says which functions the simulated seconds per wall second are spent in.

Flight: that of bench/sitl_rtf.py (1 kHz physics, 500 Hz control, the paper's
normalized force and moment disturbances, take-off to 1.5 m and hover). Counted over the
exchanges whose simulated time is in [--start, --start + --seconds), by default 11–12 s, after
every disturbance onset but the 30 s and 40 s force axes (sys.settrace with opcode events;
the run is ~100× slower than normal).

    python bench/hot_path_opcodes.py               # total and the 30 costliest functions
    python bench/hot_path_opcodes.py --top 0       # total and the per-part sums only
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import tempfile
from pathlib import Path
from types import CodeType, FrameType
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(1, str(ROOT))  # this tree's packages, even where another tree is installed

from sitl_rtf import SCENARIO, SCRIPT  # noqa: E402  (bench/sitl_rtf.py's flight; bench/ is sys.path[0])

# which part of the exchange a file belongs to (first matching prefix)
PARTS = (
    ("simlink/", "link codec"),
    ("vehicle_sim/server.py", "link codec"),
    ("vehicle_sim/", "physics"),
    ("autopilot/control/", "controller"),
    ("autopilot/commander/", "commander"),
    ("autopilot/guidance/", "guidance"),
    ("autopilot/", "loop"),
    ("gcs_tools/", "loop"),
)


def part_of(path: str) -> str:
    for prefix, name in PARTS:
        if path.startswith(prefix):
            return name
    return "other (stdlib, dataclass __init__)"


def count(start: float, seconds: float) -> tuple[int, collections.Counter[CodeType]]:
    """(exchanges counted, bytecodes executed per code object over them)."""
    from sitl_tools.inprocess import run_inprocess
    from vehicle_sim import server

    counts: collections.Counter[CodeType] = collections.Counter()
    on = [False]
    exchanges = [0]

    def tracer(frame: FrameType, event: str, arg: Any) -> Any:
        if event == "call":
            frame.f_trace_opcodes = True
            frame.f_trace_lines = False
        elif event == "opcode" and on[0]:
            counts[frame.f_code] += 1
        return tracer

    plain = server.SimLinkCore.exchange

    def exchange(self: Any, data: bytes) -> Any:
        on[0] = start <= self.sim.t < start + seconds
        exchanges[0] += on[0]
        return plain(self, data)

    server.SimLinkCore.exchange = exchange  # type: ignore[method-assign]
    try:
        with tempfile.TemporaryDirectory() as d:
            scen = os.path.join(d, "scenario.yaml")
            with open(scen, "w") as fh:
                fh.write(SCENARIO)
            sys.settrace(tracer)
            try:
                run_inprocess(start + seconds, SCRIPT, scen, keep_rows=False)
            finally:
                sys.settrace(None)
    finally:
        server.SimLinkCore.exchange = plain  # type: ignore[method-assign]
    return exchanges[0], counts


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--start", type=float, default=11.0, help="simulated s where counting starts")
    ap.add_argument("--seconds", type=float, default=1.0, help="simulated s counted")
    ap.add_argument("--top", type=int, default=30, help="functions listed (0: none)")
    args = ap.parse_args()
    n, counts = count(args.start, args.seconds)
    if n == 0:
        print("no exchange in the counted window", file=sys.stderr)
        return 1
    root = str(ROOT) + os.sep
    total = sum(counts.values())
    print(f"{n} exchanges counted ({args.start:g}–{args.start + args.seconds:g} s): "
          f"{total / n:.0f} bytecodes per exchange")
    parts: collections.Counter[str] = collections.Counter()
    for code, v in counts.items():
        parts[part_of(code.co_filename.replace(root, ""))] += v
    for name, v in parts.most_common():
        print(f"  {name:36s} {v / n:7.0f}  {100.0 * v / total:5.1f} %")
    for code, v in counts.most_common(args.top):
        where = f"{code.co_filename.replace(root, '')}:{code.co_firstlineno}"
        print(f"  {v / n:7.1f}  {100.0 * v / total:5.1f} %  {code.co_name}  ({where})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
