"""Estimate errors of a scenario over several seeds, mean ± spread (docs/estimation.md,
"Defaults"): the sensor-noise streams change with the seed, nothing else of the scenario does.

    python bench/estimator_seeds.py paper_b_ekf hover_gps --seeds 5
    python bench/estimator_seeds.py paper_b_ekf --seeds 5 --set EKF2_BARO_NOISE=0.3
    python bench/estimator_seeds.py paper_b_ekf hover_gps --seeds 5 --old-defaults
    python bench/estimator_seeds.py --table "before=a.json" "after=b.json"   # docs' table
    python bench/estimator_seeds.py paper_b_ekf hover_gps --seeds 20 --sensors field --nees
    python bench/estimator_seeds.py --nees-table "after=c.json"               # the NEES table

Each run is `coax-sitl run NAME --json` of the scenario with `seed: S` (S = 1 … N, or from
--seed-base) in one process; --set gives EKF2_* values over the scenario's own
`estimator.params`, which win over --old-defaults (as they win over the registry's defaults). --old-defaults flies the EKF2_* defaults as they were before they took
PX4's values (`OLD_DEFAULTS`), for the before/after table. Spread: the sample standard
deviation over the seeds. --sensors NAME replaces the scenario's `sensors.suite` and
`sensors.gps` with the profile's (vehicle_sim.sensor_config.SENSOR_PROFILES, as `coax-sitl
--sensors` does) and keeps its other sensor keys; --duration shortens the flight (the metrics
window is clipped to it). --nees flies each seed through `sitl_tools.consistency.nees_flight`
(the same one-process flight, with a hook reading the filter's covariance) and adds the run's
time-averaged NEES of position and velocity, the reported σ and the actual error; the summary
then has the mean NEES over the seeds against the 95 % χ²(3N)/N bounds (docs/estimation.md,
"Consistency").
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

from sitl_tools.consistency import bounds, nees_flight
from sitl_tools.metrics import json_safe
from sitl_tools.runner import run_scenario
from sitl_tools.scenario import find_scenario, load_scenario, load_scenario_file
from vehicle_sim.sensor_config import SENSOR_PROFILES

#: the EKF2_* defaults before issue 29 that are PX4's now (docs/estimation.md, "EKF2 defaults")
OLD_DEFAULTS: dict[str, float] = {
    "EKF2_GPS_P_NOISE": 0.01, "EKF2_GPS_V_NOISE": 0.05,
    "EKF2_HEAD_NOISE": 0.05, "EKF2_HDG_GATE": 3.0, "EKF2_GYR_B_NOISE": 1e-4,
    "EKF2_ACC_B_NOISE": 6e-3, "EKF2_GBIAS_INIT": 0.01, "EKF2_EVA_NOISE": 0.05,
}


def scenario_with(name: str, seed: int, params: dict[str, float], over: dict[str, float],
                  sensors: str | None = None, duration: float | None = None) -> Any:
    """The shipped scenario `name` with `seed`, the EKF2_* values `params` under its own and
    `over` above them; `sensors` a SENSOR_PROFILES name over its suite and receiver."""
    scn = load_scenario_file(find_scenario(name))
    d = copy.deepcopy(scn.data)
    d["seed"] = seed
    if sensors is not None:
        d["sensors"] = {**(d.get("sensors") or {}), **SENSOR_PROFILES[sensors]}
    if duration is not None and duration < d.get("duration", 60.0):
        d["duration"] = duration
        met = dict(d.get("metrics") or {})
        if "window" in met:
            met["window"] = [min(met["window"][0], duration / 2), min(met["window"][1], duration)]
        d["metrics"] = met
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


def measure(name: str, seeds: list[int], params: dict[str, float], over: dict[str, float],
            sensors: str | None = None, nees: bool = False,
            duration: float | None = None) -> dict[str, Any]:
    """Per-seed estimate errors (and NEES) and their mean ± spread."""
    runs = []
    for s in seeds:
        t0 = time.perf_counter()
        scn = scenario_with(name, s, params, over, sensors, duration)
        extra: dict[str, Any] = {}
        if nees:
            nr = nees_flight(scn)
            m = nr.metrics
            extra = nr.as_dict()
            extra.pop("samples")
        else:
            m = run_scenario(scn, keep_rows=False).metrics
        e = m["estimate_error_rms"]
        p, v, a = e["position_m"], e["velocity_mps"], e["attitude_rad"]
        runs.append({
            "seed": s, "pos_h_m": math.hypot(p[0], p[1]), "pos_z_m": p[2],
            "vel_h_mps": math.hypot(v[0], v[1]), "vel_z_mps": v[2],
            "yaw_deg": math.degrees(a[2]), "tilt_deg": math.degrees(math.hypot(a[0], a[1])),
            "track_rms_m": math.sqrt(sum(x * x for x in m["rms_error_m"])),
            "horizontal_error_p95_m": m["horizontal_error_p95_m"],
            **extra, "diverged": bool(m["diverged"] or m.get("crashed")),
            "wall_s": time.perf_counter() - t0,
        })
        print(f"{name} seed {s}: {json.dumps(json_safe(runs[-1]))}", file=sys.stderr)
    keys = [k for k in runs[0] if k not in ("seed", "diverged", "wall_s")]
    out = {"scenario": name, "seeds": seeds, "params": {**params, **over}, "runs": runs,
           "sensors": sensors, "duration_s": scn.duration,
           "diverged": sum(r["diverged"] for r in runs),
           "summary": {k: _stats([r[k] for r in runs]) for k in keys}}
    if nees:
        lo, hi = bounds(len(runs))
        out["nees_bounds_95"] = [lo, hi]
        out["nees_inside"] = {k: bool(lo <= out["summary"][k]["mean"] <= hi) for k in ("nees_pos", "nees_vel")}
    return out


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


NEES_KEYS = (("nees_pos", 1.0, "NEES position (3 dof)"), ("nees_vel", 1.0, "NEES velocity (3 dof)"),
             ("sigma_h_m", 100.0, "reported horizontal σ [cm]"), ("err_h_rms_m", 100.0, "actual horizontal error RMS [cm]"),
             ("sigma_vh_mps", 100.0, "reported horizontal velocity σ [cm/s]"),
             ("err_vh_rms_mps", 100.0, "actual horizontal velocity error RMS [cm/s]"),
             ("track_rms_m", 100.0, "tracking RMS, true [cm]"))


def nees_table(files: list[tuple[str, str]]) -> str:
    """The NEES table of `--nees` runs: mean ± spread over the seeds and the 95 % bounds."""
    head = ("| scenario | sensors | filter | seeds | " + " | ".join(k[2] for k in NEES_KEYS)
            + " | 95 % bounds of the mean NEES | inside (pos, vel) | crashed or diverged |")
    out = [head, "|" + "---|" * (len(NEES_KEYS) + 7)]
    for label, path in files:
        with open(path, encoding="utf-8") as fh:
            res = json.load(fh)
        for r in res["results"]:
            cells = []
            for k, scale, _ in NEES_KEYS:
                st = r["summary"][k]
                cells.append(f"{st['mean'] * scale:.2f} ± {st['std'] * scale:.2f}")
            lo, hi = r["nees_bounds_95"]
            ins = r["nees_inside"]
            yn = {True: "yes", False: "no"}
            out.append(f"| `{r['scenario']}` ({r['duration_s']:g} s) | {r['sensors']} | {label} | {len(r['seeds'])} | "
                       + " | ".join(cells) + f" | [{lo:.2f}, {hi:.2f}] | {yn[ins['nees_pos']]}, {yn[ins['nees_vel']]}"
                       + f" | {r['diverged']} of {len(r['seeds'])} |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    if argv is None:
        argv = sys.argv[1:]
    if argv and argv[0] == "--table":  # --table LABEL=FILE ...: the markdown table of earlier runs
        print(table([tuple(a.split("=", 1)) for a in argv[1:]]))  # type: ignore[misc]
        return 0
    if argv and argv[0] == "--nees-table":
        print(nees_table([tuple(a.split("=", 1)) for a in argv[1:]]))  # type: ignore[misc]
        return 0
    p.add_argument("scenarios", nargs="+")
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--seed-base", type=int, default=1)
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--old-defaults", action="store_true", help="the EKF2_* defaults before issue 29")
    p.add_argument("--sensors", choices=sorted(SENSOR_PROFILES), default=None,
                   help="fly this sensor profile instead of the scenario's suite and receiver")
    p.add_argument("--nees", action="store_true", help="also the NEES of position and velocity")
    p.add_argument("--duration", type=float, default=None, help="shorten each flight to this [s]")
    p.add_argument("--out", default=None, help="write the JSON here")
    a = p.parse_args(argv)
    params: dict[str, float] = dict(OLD_DEFAULTS) if a.old_defaults else {}
    over: dict[str, float] = {}
    for kv in a.set:
        k, _, v = kv.partition("=")
        over[k.strip()] = float(v)
    seeds = list(range(a.seed_base, a.seed_base + a.seeds))
    res = {"old_defaults": a.old_defaults,
           "results": [measure(n, seeds, params, over, a.sensors, a.nees, a.duration)
                       for n in a.scenarios]}
    for r in res["results"]:
        for k, s in r["summary"].items():
            print(f"{r['scenario']:12s} {k:24s} {s['mean']:.4f} ± {s['std']:.4f}  [{s['min']:.4f}, {s['max']:.4f}]")
        if "nees_bounds_95" in r:
            lo, hi = r["nees_bounds_95"]
            print(f"{r['scenario']:12s} NEES 95 % bounds of the mean over {len(r['seeds'])} seeds "
                  f"[{lo:.3f}, {hi:.3f}]; inside: {r['nees_inside']}")
    if a.out:
        with open(a.out, "w", encoding="utf-8") as fh:
            json.dump(json_safe(res), fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
