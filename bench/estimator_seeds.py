"""Estimate errors of a scenario over several seeds, mean ± spread (docs/estimation.md,
"Defaults"): the sensor-noise streams change with the seed, nothing else of the scenario does.

    python bench/estimator_seeds.py paper_b_ekf hover_gps --seeds 5
    python bench/estimator_seeds.py paper_b_ekf --seeds 5 --set EKF2_BARO_NOISE=0.3
    python bench/estimator_seeds.py paper_b_ekf hover_gps --seeds 5 --old-defaults
    python bench/estimator_seeds.py --table "before=a.json" "after=b.json"   # docs' table

Each run is `coax-sitl run NAME --json` of the scenario with `seed: S` (S = 1 … N, or from
--seed-base) in one process; --set gives EKF2_* values over the scenario's own
`estimator.params`, which win over --old-defaults (as they win over the registry's defaults). --old-defaults flies the EKF2_* defaults as they were before they took
PX4's values (`OLD_DEFAULTS`), for the before/after table. Spread: the sample standard
deviation over the seeds.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import statistics
import sys
import time
from typing import Any

from sitl_tools.metrics import json_safe
from sitl_tools.runner import run_scenario
from sitl_tools.scenario import find_scenario, load_scenario, load_scenario_file

#: the EKF2_* defaults before issue 29 that are PX4's now (docs/estimation.md, "EKF2 defaults")
OLD_DEFAULTS: dict[str, float] = {
    "EKF2_GPS_P_NOISE": 0.01, "EKF2_GPS_V_NOISE": 0.05,
    "EKF2_HEAD_NOISE": 0.05, "EKF2_HDG_GATE": 3.0, "EKF2_GYR_B_NOISE": 1e-4,
    "EKF2_ACC_B_NOISE": 6e-3, "EKF2_GBIAS_INIT": 0.01, "EKF2_EVA_NOISE": 0.05,
}


def scenario_with(name: str, seed: int, params: dict[str, float], over: dict[str, float]) -> Any:
    """The shipped scenario `name` with `seed`, the EKF2_* values `params` under its own and
    `over` above them."""
    scn = load_scenario_file(find_scenario(name))
    d = copy.deepcopy(scn.data)
    d["seed"] = seed
    est = d.get("estimator", "ekf")
    est = {"type": est} if isinstance(est, str) else dict(est)
    est["params"] = {**params, **(est.get("params") or {}), **over}
    d["estimator"] = est
    return load_scenario(d, scn.file, scn.base_dir)


def _stats(xs: list[float]) -> dict[str, float]:
    ok = [x for x in xs if math.isfinite(x)]
    if not ok:
        return {"mean": math.nan, "std": math.nan, "min": math.nan, "max": math.nan}
    return {"mean": statistics.fmean(ok), "std": statistics.stdev(ok) if len(ok) > 1 else 0.0,
            "min": min(ok), "max": max(ok)}


def measure(name: str, seeds: list[int], params: dict[str, float],
            over: dict[str, float]) -> dict[str, Any]:
    """Per-seed estimate errors and their mean ± spread."""
    runs = []
    for s in seeds:
        t0 = time.perf_counter()
        m = run_scenario(scenario_with(name, s, params, over), keep_rows=False).metrics
        e = m["estimate_error_rms"]
        p, v, a = e["position_m"], e["velocity_mps"], e["attitude_rad"]
        runs.append({
            "seed": s, "pos_h_m": math.hypot(p[0], p[1]), "pos_z_m": p[2],
            "vel_h_mps": math.hypot(v[0], v[1]), "vel_z_mps": v[2],
            "yaw_deg": math.degrees(a[2]), "tilt_deg": math.degrees(math.hypot(a[0], a[1])),
            "track_rms_m": math.sqrt(sum(x * x for x in m["rms_error_m"])),
            "horizontal_error_p95_m": m["horizontal_error_p95_m"], "diverged": m["diverged"],
            "wall_s": time.perf_counter() - t0,
        })
        print(f"{name} seed {s}: {json.dumps(json_safe(runs[-1]))}", file=sys.stderr)
    keys = [k for k in runs[0] if k not in ("seed", "diverged", "wall_s")]
    return {"scenario": name, "seeds": seeds, "params": {**params, **over}, "runs": runs,
            "diverged": sum(r["diverged"] for r in runs),
            "summary": {k: _stats([r[k] for r in runs]) for k in keys}}


TABLE_KEYS = (("pos_h_m", 100.0, "position horizontal [cm]"), ("pos_z_m", 100.0, "vertical [cm]"),
              ("vel_h_mps", 100.0, "velocity horizontal [cm/s]"), ("vel_z_mps", 100.0, "vertical [cm/s]"),
              ("tilt_deg", 1.0, "tilt [°]"), ("yaw_deg", 1.0, "yaw [°]"),
              ("track_rms_m", 100.0, "tracking RMS, true [cm]"))


def table(files: list[tuple[str, str]]) -> str:
    """A markdown table, one row per (label, JSON file of this script) and scenario: mean ± spread."""
    head = "| scenario | defaults | " + " | ".join(k[2] for k in TABLE_KEYS) + " | crashed or diverged |"
    out = [head, "|" + "---|" * (len(TABLE_KEYS) + 3)]
    for label, path in files:
        with open(path, encoding="utf-8") as fh:
            res = json.load(fh)
        for r in res["results"]:
            cells = []
            for k, scale, _ in TABLE_KEYS:
                st = r["summary"][k]
                cells.append(f"{st['mean'] * scale:.2f} ± {st['std'] * scale:.2f}")
            out.append(f"| `{r['scenario']}` | {label} | " + " | ".join(cells)
                       + f" | {r['diverged']} of {len(r['seeds'])} |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    if argv is None:
        argv = sys.argv[1:]
    if argv and argv[0] == "--table":  # --table LABEL=FILE ...: the markdown table of earlier runs
        print(table([tuple(a.split("=", 1)) for a in argv[1:]]))  # type: ignore[misc]
        return 0
    p.add_argument("scenarios", nargs="+")
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--seed-base", type=int, default=1)
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--old-defaults", action="store_true", help="the EKF2_* defaults before issue 29")
    p.add_argument("--out", default=None, help="write the JSON here")
    a = p.parse_args(argv)
    params: dict[str, float] = dict(OLD_DEFAULTS) if a.old_defaults else {}
    over: dict[str, float] = {}
    for kv in a.set:
        k, _, v = kv.partition("=")
        over[k.strip()] = float(v)
    seeds = list(range(a.seed_base, a.seed_base + a.seeds))
    res = {"old_defaults": a.old_defaults,
           "results": [measure(n, seeds, params, over) for n in a.scenarios]}
    for r in res["results"]:
        for k, s in r["summary"].items():
            print(f"{r['scenario']:12s} {k:24s} {s['mean']:.4f} ± {s['std']:.4f}  [{s['min']:.4f}, {s['max']:.4f}]")
    if a.out:
        with open(a.out, "w", encoding="utf-8") as fh:
            json.dump(json_safe(res), fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
