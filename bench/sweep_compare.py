"""Compare two `coax-sitl sweep --out` results over the seeds they share (docs/batch.md#batched-sweeps).

    coax-sitl sweep paper_b --runs 1024 --batched --workers 2 --out b1024.json
    coax-sitl sweep paper_b --runs 64 --workers 2 --out p64.json
    python bench/sweep_compare.py b1024.json p64.json

Prints the summary (`sweep.summarise`) of each over the common seeds, side by side, then per run:
how many runs agree in every metric within 1e-6 relative (wall-clock fields aside), and for the
runs the batch terminated (a non-finite state), what the second result's flight did.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from sitl_tools.sweep import SweepSpec, summarise

WALL = ("wall_time_s", "realtime_factor")


def differs(a: Any, b: Any, path: str = "") -> list[str]:
    """Paths where a and b differ (floats by more than 1e-6 relative; None = JSON's NaN)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for k in a if k not in WALL for d in differs(a[k], b.get(k), f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True)) for d in differs(x, y, f"{path}[{i}]")]
    if isinstance(a, float) and isinstance(b, float):
        return [] if abs(a - b) <= 1e-6 * max(abs(a), abs(b)) else [path]
    return [] if a == b else [path]


def _nan(rs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{**r, "rms_norm_m": math.nan if r["rms_norm_m"] is None else r["rms_norm_m"]} for r in rs]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("a", help="sweep.json (e.g. the batched one)")
    p.add_argument("b", help="sweep.json (e.g. the per-process one)")
    args = p.parse_args()
    with open(args.a, encoding="utf-8") as fh:
        ra = json.load(fh)
    with open(args.b, encoding="utf-8") as fh:
        rb = json.load(fh)
    seeds = [r["seed"] for r in rb["results"]]
    common = set(seeds) & {r["seed"] for r in ra["results"]}
    xa = [r for r in ra["results"] if r["seed"] in common]
    xb = [r for r in rb["results"] if r["seed"] in common]
    spec = SweepSpec(**ra["spec"])
    sa, sb = summarise(_nan(xa), spec), summarise(_nan(xb), spec)
    print(f"{len(common)} common seeds; {args.a} | {args.b}")
    for k in ("successes", "success_rate", "diverged"):
        print(f"  {k}: {sa[k]} | {sb[k]}")
    for key in ("rms_norm_m", "max_error_m"):
        for q in sa[key]:
            va, vb = sa[key][q], sb[key][q]
            rel = abs(va - vb) / max(abs(vb), 1e-300) if va is not None and vb is not None else None
            print(f"  {key} {q}: {va} | {vb}" + ("" if rel is None else f"  (rel {rel:.2g})"))
    left = set((ra.get("batched") or {}).get("left_seeds", []))  # terminated by the batch (non-finite)
    same, other = 0, []
    for x, y in zip(xa, xb, strict=True):
        if x["seed"] in left:
            print(f"  seed {x['seed']}: non-finite in {args.a}; in {args.b}: success {y['success']}, "
                  f"diverged {y['diverged']}, crashed {y.get('crashed')}, ‖RMS‖ {y['rms_norm_m']}")
        elif differs(y, x):
            other.append(x["seed"])
        else:
            same += 1
    crashed = sum(1 for y in xb if y.get("crashed"))
    print(f"  runs: {same} equal in every metric within 1e-6, {len(other)} differ {other[:10]}; "
          f"terminated by the batch {len(left & common)}; crashed in {args.b}: {crashed}")
    print(f"  wall: {ra['wall_time_s']:.1f} s ({len(ra['results'])} runs) | {rb['wall_time_s']:.1f} s "
          f"({len(rb['results'])} runs)")


if __name__ == "__main__":
    main()
