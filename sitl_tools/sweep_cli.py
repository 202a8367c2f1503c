"""`coax-sitl sweep`'s command line: the per-process sweep (`sitl_tools.sweep`), the batched one
(`--batched`: `sitl_tools.sweep_batched`) and the robustness map (`--grid`: `sitl_tools.robustness`).
"""

from __future__ import annotations

import argparse
import json
import sys

from sitl_tools.metrics import json_safe
from sitl_tools.robustness import cmd_grid
from sitl_tools.scenario import find_scenario, load_scenario_file
from sitl_tools.sweep import SweepSpec, sweep
from sitl_tools.sweep_batched import sweep_batched
from vehicle_sim.schema import ConfigError


def add_sweep_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="scenario YAML, or the name of a shipped one")
    p.add_argument("--runs", type=int, default=None,
                   help="number of seeded variations (with --grid: per cell, default 4)")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--batched", action="store_true",
                   help="fly the variations as one batch of worlds per worker on the batched core "
                        "(coaxbatch): the controller + plant only, no commander, estimator or link "
                        "(their arithmetic emulated per tick, the same metrics: docs/batch.md); "
                        "refuses an EKF, sensor noise/delay, failures, a ground start")
    p.add_argument("--batch-size", type=int, default=512,
                   help="with --batched: worlds per batch in one process (≈ 7 MB each per minute "
                        "flown; default 512)")
    p.add_argument("--fallback", action="store_true",
                   help="with --batched: fly a world whose plant state became non-finite again per process "
                        "(exact, slow) instead of scoring it as diverged there")
    p.add_argument("--grid", default=None, metavar="KEY=LO:HI:N[,KEY=LO:HI:N]",
                   help="robustness map on the batched core: success rate and RMS per cell of a "
                        "grid over inertia (J_true/J), mass (m_true/m), amplitude (× every "
                        "disturbance), e.g. inertia=0.5:2.0:7,mass=0.8:1.2:5 (docs/batch.md#robustness-map)")
    p.add_argument("--controllers", default=None,
                   help="with --grid: comma-separated controllers (default: the scenario's)")
    p.add_argument("--figure", default=None, help="with --grid: write the PNG map here")
    p.add_argument("--engine", choices=("local", "dask"), default="local")
    p.add_argument("--address", default=None, help="Dask scheduler HOST:PORT (--engine dask)")
    p.add_argument("--seed-base", type=int, default=None, help="first seed (default: the scenario's)")
    p.add_argument("--json", action="store_true", help="print the full result as JSON")
    p.add_argument("--out", default=None, help="write sweep.json here (a file path; with --grid: the map)")


def cmd_sweep(args: argparse.Namespace) -> int:
    if args.grid is not None:
        return cmd_grid(args)
    try:
        if args.runs is None:
            raise ValueError("--runs is required (or --grid)")
        if args.runs < 1 or args.workers < 1 or args.batch_size < 1:
            raise ValueError("--runs, --workers and --batch-size must be ≥ 1")
        scn = load_scenario_file(find_scenario(args.file))
        SweepSpec.from_node(scn.sweep)
        if args.batched:
            r = sweep_batched(scn, args.runs, args.workers, args.engine, args.address, args.seed_base,
                              args.batch_size, args.fallback)
        else:
            r = sweep(scn, args.runs, args.workers, args.engine, args.address, args.seed_base)
    except (ConfigError, ValueError, RuntimeError, OSError) as e:
        print(f"coax-sitl sweep: error: {e}", file=sys.stderr)
        return 2
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            json.dump(json_safe(r), fh, indent=1)
    if args.json:
        print(json.dumps(json_safe(r)))
        return 0
    s = r["summary"]

    def f(v: float | None) -> str:
        return "n/a" if v is None else f"{100 * v:.2f}"

    print(f"{r['scenario']} · {r['controller']}: {s['successes']}/{s['runs']} succeeded "
          f"({100 * s['success_rate']:.0f} %, ‖RMS‖ ≤ {100 * s['success_rms_m']:.1f} cm), "
          f"{s['diverged']} diverged, {r['wall_time_s']:.1f} s wall")
    b = r.get("batched")
    if b is not None:
        how = (f"flown again per process ({len(b['fallback_seeds'])})" if b["fallback_seeds"]
               else "scored as diverged there")
        print(f"  batched: {b['worlds']} worlds on the batched core (with the ground contact); "
              f"{len(b['left_seeds']) + len(b['fallback_seeds'])} terminated (non-finite): {how}")
    for key in ("rms_norm_m", "max_error_m"):
        print(f"  {key[:-2]} [cm]: " + "  ".join(f"{k} {f(v)}" for k, v in s[key].items()))
    return 0


__all__ = ["add_sweep_arguments", "cmd_sweep"]
